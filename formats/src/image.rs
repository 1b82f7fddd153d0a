//! Linear-light RGB images: EXR read/write (RGB or RGBA float32, via the `exr` crate), Radiance
//! `.hdr` read, and PNG output (sRGB transfer curve, exposure in stops) via `image`.
//! Readers reject NaN/Inf with the file and pixel named.

use std::path::Path;

/// Row-major linear RGB, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[f32; 3]>,
}

impl RgbImage {
    pub fn new(width: usize, height: usize) -> Self {
        RgbImage { width, height, pixels: vec![[0.0; 3]; width * height] }
    }
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.pixels[y * self.width + x]
    }
    pub fn set(&mut self, x: usize, y: usize, v: [f32; 3]) {
        self.pixels[y * self.width + x] = v;
    }
}

/// Reads an EXR (first layer; R, G, B channels, alpha ignored) or a Radiance `.hdr`, chosen by
/// extension. Non-finite values are an error naming the pixel.
pub fn read_rgb(path: &Path) -> crate::Result<RgbImage> {
    todo!("{}", path.display())
}

/// Reads the alpha channel of an EXR if it has one (e.g. a mask's coverage), else `None`.
pub fn read_alpha(path: &Path) -> crate::Result<Option<Vec<f32>>> {
    todo!("{}", path.display())
}

/// Writes an RGB float32 EXR atomically (refuses non-finite pixels).
pub fn write_exr(path: &Path, image: &RgbImage) -> crate::Result<()> {
    todo!("{} {}", path.display(), image.width)
}

/// Writes an 8-bit sRGB PNG atomically: each channel × 2^exposure_ev, clamped, sRGB-encoded.
pub fn write_png(path: &Path, image: &RgbImage, exposure_ev: f32) -> crate::Result<()> {
    todo!("{} {} {exposure_ev}", path.display(), image.width)
}

/// The sRGB transfer function (IEC 61966-2-1) of a linear value in [0, 1].
pub fn srgb_encode(linear: f32) -> f32 {
    todo!("{linear}")
}
