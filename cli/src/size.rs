//! The image size of a camera view, one rule for every tool: a side not given follows the
//! camera's aspect ratio (glTF `aspectRatio` = width / height), so that the image keeps the
//! field of view the scene was authored with (glTF 2.0 §5.12: `yfov` is vertical).

use formats::scene::Camera;

/// The width when neither side is given.
pub const DEFAULT_WIDTH: usize = 256;

/// Both given → as given; one given → the other from the camera's aspect ratio (rounded, at
/// least 1; square when the camera has no usable one); none → [`DEFAULT_WIDTH`] wide.
pub fn image_size(camera: &Camera, width: Option<usize>, height: Option<usize>) -> (usize, usize) {
    size_for_aspect(camera.aspect_ratio, width, height)
}

/// [`image_size`] for an aspect ratio (width / height) that may be absent, zero or not finite.
pub fn size_for_aspect(aspect: Option<f64>, width: Option<usize>, height: Option<usize>) -> (usize, usize) {
    let aspect = aspect.filter(|a| a.is_finite() && *a > 0.0).unwrap_or(1.0);
    let height_for = |w: usize| ((w as f64 / aspect).round() as usize).max(1);
    match (width, height) {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, height_for(w)),
        (None, Some(h)) => (((h as f64 * aspect).round() as usize).max(1), h),
        (None, None) => (DEFAULT_WIDTH, height_for(DEFAULT_WIDTH)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_sides_given_are_kept() {
        assert_eq!(size_for_aspect(Some(2.0), Some(7), Some(5)), (7, 5));
        assert_eq!(size_for_aspect(None, Some(0), Some(0)), (0, 0), "zero is the tool's to refuse");
    }

    #[test]
    fn one_side_gives_the_other_by_the_aspect_ratio() {
        assert_eq!(size_for_aspect(Some(16.0 / 9.0), Some(320), None), (320, 180));
        assert_eq!(size_for_aspect(Some(16.0 / 9.0), None, Some(180)), (320, 180));
        assert_eq!(size_for_aspect(Some(1.5), Some(5), None), (5, 3), "3.33 rounds to 3");
        assert_eq!(size_for_aspect(Some(1000.0), Some(16), None), (16, 1), "at least one row");
    }

    /// `mc-render --width 16` used to give 16 × 256: the height follows the camera, as it does
    /// in the other tools.
    #[test]
    fn width_alone_does_not_keep_the_default_height() {
        assert_eq!(size_for_aspect(Some(1.0), Some(16), None), (16, 16));
        assert_eq!(size_for_aspect(Some(2.0), Some(16), None), (16, 8));
    }

    #[test]
    fn no_side_gives_the_default_width() {
        assert_eq!(size_for_aspect(None, None, None), (256, 256));
        assert_eq!(size_for_aspect(Some(2.0), None, None), (256, 128));
    }

    #[test]
    fn missing_or_unusable_aspect_ratios_are_square() {
        for aspect in [None, Some(0.0), Some(-1.0), Some(f64::NAN), Some(f64::INFINITY)] {
            assert_eq!(size_for_aspect(aspect, Some(24), None), (24, 24), "{aspect:?}");
            assert_eq!(size_for_aspect(aspect, None, Some(24)), (24, 24), "{aspect:?}");
        }
    }

    #[test]
    fn camera_rule_reads_its_aspect_ratio() {
        let camera =
            Camera { name: "c".into(), to_world: glam::DMat4::IDENTITY, yfov: 0.8, aspect_ratio: Some(4.0 / 3.0) };
        assert_eq!(image_size(&camera, Some(64), None), (64, 48));
        assert_eq!(image_size(&camera, None, None), (256, 192));
    }
}
