//! # relume-compare: how far a render is from its reference
//!
//! The library behind the `img-compare` tool, the end-to-end tests and the DTIT benches: one
//! definition of the metric, so that a figure in a test, a bench and a user's shell agree.
//!
//! The metric of the reference renders (`assets/README.md`): inside a mask, the relative RMSE
//! is the RMSE over the mask pixels' RGB values divided by the mean reference value over the
//! same pixels. Renders and references are box-filtered pixel averages, so a reference of
//! k× the test's resolution is reduced by averaging k×k blocks — exact, not an approximation —
//! and a mask pixel is kept only if all k×k pixels below it are.

use formats::image::RgbImage;
use serde::Serialize;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CompareError {
    #[error("image sizes {0}×{1} and {2}×{3} are not equal or an integer factor apart")]
    Size(usize, usize, usize, usize),
    #[error("the mask selects no pixel")]
    EmptyMask,
    #[error("the reference is zero over the mask: relative error undefined")]
    ZeroReference,
}

/// The figures of one comparison.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// Pixels compared (inside the mask).
    pub pixels: usize,
    pub rmse: f64,
    pub mean_reference: f64,
    pub rel_rmse: f64,
    pub max_abs: f64,
    /// Mean of test / mean of reference over the mask (a bias indicator: 1 is unbiased).
    pub mean_ratio: f64,
}

/// Averages `factor`×`factor` blocks (exact for box-filtered pixel averages).
pub fn downsample_box(image: &RgbImage, factor: usize) -> RgbImage {
    let (w, h) = (image.width / factor, image.height / factor);
    let mut out = RgbImage::new(w, h);
    let norm = 1.0 / (factor * factor) as f64;
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0f64; 3];
            for dy in 0..factor {
                for dx in 0..factor {
                    let p = image.get(x * factor + dx, y * factor + dy);
                    for c in 0..3 {
                        acc[c] += p[c] as f64;
                    }
                }
            }
            out.set(x, y, acc.map(|a| (a * norm) as f32));
        }
    }
    out
}

/// Reduces a mask by `factor`: a pixel stays selected only if every pixel below it is.
pub fn downsample_mask(mask: &RgbImage, factor: usize) -> RgbImage {
    let (w, h) = (mask.width / factor, mask.height / factor);
    let mut out = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let all =
                (0..factor * factor).all(|k| mask.get(x * factor + k % factor, y * factor + k / factor)[0] >= 0.5);
            out.set(x, y, if all { [1.0; 3] } else { [0.0; 3] });
        }
    }
    out
}

fn factor_between(small: &RgbImage, large: &RgbImage) -> Result<usize, CompareError> {
    let err = || CompareError::Size(small.width, small.height, large.width, large.height);
    if small.width == 0 || small.height == 0 || !large.width.is_multiple_of(small.width) {
        return Err(err());
    }
    let f = large.width / small.width;
    if large.height != small.height * f {
        return Err(err());
    }
    Ok(f)
}

/// Brings the reference (and mask) to the test image's resolution by exact box reduction.
pub fn match_resolution(
    test: &RgbImage,
    reference: &RgbImage,
    mask: Option<&RgbImage>,
) -> Result<(RgbImage, Option<RgbImage>), CompareError> {
    let f = factor_between(test, reference)?;
    let reference = if f == 1 { reference.clone() } else { downsample_box(reference, f) };
    let mask = match mask {
        None => None,
        Some(m) => {
            let fm = factor_between(test, m)?;
            Some(if fm == 1 { m.clone() } else { downsample_mask(m, fm) })
        }
    };
    Ok((reference, mask))
}

/// Compares `test` with `reference` (same size) over the pixels where `mask` is ≥ ½ (all
/// pixels without a mask).
pub fn compare(test: &RgbImage, reference: &RgbImage, mask: Option<&RgbImage>) -> Result<Comparison, CompareError> {
    if test.width != reference.width || test.height != reference.height {
        return Err(CompareError::Size(test.width, test.height, reference.width, reference.height));
    }
    let (mut sq, mut sum_ref, mut sum_test, mut max_abs, mut pixels) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
    for i in 0..test.pixels.len() {
        if let Some(m) = mask {
            if m.pixels[i][0] < 0.5 {
                continue;
            }
        }
        pixels += 1;
        for c in 0..3 {
            let (t, r) = (test.pixels[i][c] as f64, reference.pixels[i][c] as f64);
            sq += (t - r) * (t - r);
            sum_ref += r;
            sum_test += t;
            max_abs = max_abs.max((t - r).abs());
        }
    }
    if pixels == 0 {
        return Err(CompareError::EmptyMask);
    }
    let n = (3 * pixels) as f64;
    let mean_reference = sum_ref / n;
    if mean_reference <= 0.0 {
        return Err(CompareError::ZeroReference);
    }
    let rmse = (sq / n).sqrt();
    Ok(Comparison {
        pixels,
        rmse,
        mean_reference,
        rel_rmse: rmse / mean_reference,
        max_abs,
        mean_ratio: sum_test / sum_ref,
    })
}

/// `minuend − subtrahend` per pixel (same size), e.g. an indirect-only reference as a full
/// global-illumination render minus a direct-only one of the same scene.
pub fn difference(minuend: &RgbImage, subtrahend: &RgbImage) -> Result<RgbImage, CompareError> {
    if minuend.width != subtrahend.width || minuend.height != subtrahend.height {
        return Err(CompareError::Size(minuend.width, minuend.height, subtrahend.width, subtrahend.height));
    }
    let pixels =
        minuend.pixels.iter().zip(&subtrahend.pixels).map(|(a, b)| [a[0] - b[0], a[1] - b[1], a[2] - b[2]]).collect();
    Ok(RgbImage { width: minuend.width, height: minuend.height, pixels })
}

/// `left | right` side by side (same height), for a figure of a render next to its reference.
pub fn side_by_side(left: &RgbImage, right: &RgbImage) -> Result<RgbImage, CompareError> {
    if left.height != right.height {
        return Err(CompareError::Size(left.width, left.height, right.width, right.height));
    }
    let mut out = RgbImage::new(left.width + right.width, left.height);
    for y in 0..left.height {
        for x in 0..left.width {
            out.set(x, y, left.get(x, y));
        }
        for x in 0..right.width {
            out.set(left.width + x, y, right.get(x, y));
        }
    }
    Ok(out)
}

/// `image` with every pixel outside the mask set to zero (for `idiff` inside a mask).
pub fn apply_mask(image: &RgbImage, mask: &RgbImage) -> RgbImage {
    let mut out = image.clone();
    for (p, m) in out.pixels.iter_mut().zip(&mask.pixels) {
        if m[0] < 0.5 {
            *p = [0.0; 3];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn constant(w: usize, h: usize, v: f32) -> RgbImage {
        RgbImage { width: w, height: h, pixels: vec![[v; 3]; w * h] }
    }

    #[test]
    fn relative_rmse_of_a_scaled_image() {
        let r = constant(4, 4, 2.0);
        let t = constant(4, 4, 2.2);
        let c = compare(&t, &r, None).unwrap();
        assert!((c.rel_rmse - 0.1).abs() < 1e-6);
        assert!((c.mean_ratio - 1.1).abs() < 1e-6);
    }

    #[test]
    fn mask_excludes_pixels() {
        let r = constant(2, 1, 1.0);
        let mut t = r.clone();
        t.pixels[1] = [100.0; 3];
        let mut m = constant(2, 1, 1.0);
        m.pixels[1] = [0.0; 3];
        assert_eq!(compare(&t, &r, Some(&m)).unwrap().rel_rmse, 0.0);
        assert!(compare(&t, &r, None).unwrap().rel_rmse > 1.0);
        assert_eq!(compare(&t, &r, Some(&constant(2, 1, 0.0))), Err(CompareError::EmptyMask));
    }

    #[test]
    fn box_reduction_is_exact_and_masks_conservatively() {
        let mut big = constant(4, 2, 0.0);
        for (i, p) in big.pixels.iter_mut().enumerate() {
            *p = [i as f32; 3];
        }
        let small = downsample_box(&big, 2);
        assert_eq!((small.width, small.height), (2, 1));
        assert_eq!(small.get(0, 0)[0], (0.0 + 1.0 + 4.0 + 5.0) / 4.0);
        let mut mask = constant(4, 2, 1.0);
        mask.pixels[5] = [0.0; 3];
        let m = downsample_mask(&mask, 2);
        assert_eq!(m.get(0, 0)[0], 0.0);
        assert_eq!(m.get(1, 0)[0], 1.0);
        assert!(match_resolution(&constant(3, 3, 0.0), &big, None).is_err());
    }

    #[test]
    fn difference_subtracts_per_pixel_and_checks_sizes() {
        let mut full = constant(2, 1, 3.0);
        full.pixels[1] = [5.0, 6.0, 7.0];
        let d = difference(&full, &constant(2, 1, 1.0)).unwrap();
        assert_eq!(d.pixels, vec![[2.0; 3], [4.0, 5.0, 6.0]]);
        assert!(difference(&full, &constant(1, 2, 1.0)).is_err());
    }

    #[test]
    fn side_by_side_places_left_then_right() {
        let s = side_by_side(&constant(2, 2, 1.0), &constant(3, 2, 2.0)).unwrap();
        assert_eq!((s.width, s.height), (5, 2));
        assert_eq!((s.get(1, 1)[0], s.get(2, 1)[0], s.get(4, 0)[0]), (1.0, 2.0, 2.0));
        assert!(side_by_side(&constant(2, 2, 1.0), &constant(2, 3, 1.0)).is_err());
    }
}
