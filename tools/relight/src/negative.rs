//! Negative radiance in a relit image. Radiance is never negative, but a band-limited or
//! truncated model of it can be: spherical harmonics ring (the Gibbs phenomenon of a truncated
//! expansion: a bright sun in SH order L overshoots below zero on the far side; Sloan, Kautz and
//! Snyder 2002, §8), and dropped wavelet or PCA terms leave signed errors. The image keeps the
//! values as computed (clamping would hide the error a comparison measures); relight says how
//! many there are in its summary line and records them in the image sidecar's statistics.

use formats::image::RgbImage;
use serde::Serialize;

/// The negative values of an image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct NegativeRadiance {
    /// Negative channel values (a pixel counts up to three).
    pub values: usize,
    /// Pixels with at least one negative channel.
    pub pixels: usize,
    /// The most negative value (0 when there is none).
    pub most_negative: f32,
}

impl NegativeRadiance {
    pub fn of(image: &RgbImage) -> NegativeRadiance {
        let mut found = NegativeRadiance::default();
        for pixel in &image.pixels {
            let negative = pixel.iter().filter(|&&v| v < 0.0).count();
            found.values += negative;
            found.pixels += usize::from(negative > 0);
            found.most_negative = pixel.iter().fold(found.most_negative, |m, &v| m.min(v));
        }
        found
    }

    /// The clause the summary line ends with: the count, also when it is zero (so that a
    /// comparison of windows or models reads it from every run).
    pub fn summary(&self) -> String {
        if self.values == 0 {
            return "0 negative pixel(s)".into();
        }
        format!(
            "{} negative value(s) in {} pixel(s), most negative {:.4e} (ringing or truncation of the model)",
            self.values, self.pixels, self.most_negative
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_values_and_pixels_and_finds_the_most_negative() {
        let mut image = RgbImage::new(3, 2);
        assert_eq!(NegativeRadiance::of(&image), NegativeRadiance::default());
        assert_eq!(NegativeRadiance::default().summary(), "0 negative pixel(s)");
        image.pixels[1] = [-0.5, 0.2, -0.25];
        image.pixels[4] = [1.0, -0.75, 0.0];
        image.pixels[5] = [-0.0, 0.0, 3.0]; // −0 is not negative radiance
        let found = NegativeRadiance::of(&image);
        assert_eq!(found, NegativeRadiance { values: 3, pixels: 2, most_negative: -0.75 });
        let line = found.summary();
        assert!(line.starts_with("3 negative value(s) in 2 pixel(s), most negative -7.5000e-1"), "{line}");
    }
}
