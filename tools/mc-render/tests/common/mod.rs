//! Helpers shared by the integration tests: asset paths and masked image metrics.
#![allow(dead_code)] // each test binary uses a subset

use formats::image::RgbImage;
use std::path::PathBuf;

/// `assets/<rel>` of the workspace.
pub fn asset(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(rel)
}

/// Pixels where a comparison is meaningful (mask R > ½).
pub fn mask_pixels(mask: &RgbImage) -> Vec<usize> {
    (0..mask.pixels.len()).filter(|&i| mask.pixels[i][0] > 0.5).collect()
}

/// Mean over the listed pixels' RGB values.
pub fn mean(image: &RgbImage, pixels: &[usize]) -> f64 {
    let sum: f64 = pixels.iter().flat_map(|&i| image.pixels[i]).map(|v| v as f64).sum();
    sum / (3 * pixels.len()) as f64
}

/// RMSE over the listed pixels' RGB values.
pub fn rmse(a: &RgbImage, b: &RgbImage, pixels: &[usize]) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let sum: f64 =
        pixels.iter().flat_map(|&i| (0..3).map(move |c| (a.pixels[i][c] as f64 - b.pixels[i][c] as f64).powi(2))).sum();
    (sum / (3 * pixels.len()) as f64).sqrt()
}

/// Pixel-wise mean of two images.
pub fn average(a: &RgbImage, b: &RgbImage) -> RgbImage {
    let pixels = a.pixels.iter().zip(&b.pixels).map(|(p, q)| std::array::from_fn(|c| 0.5 * (p[c] + q[c]))).collect();
    RgbImage { width: a.width, height: a.height, pixels }
}

/// The image averaged over `block`×`block` tiles, counting only the listed pixels; returns the
/// block image and the indices of blocks holding at least `min_pixels` of them.
pub fn block_means(image: &RgbImage, pixels: &[usize], block: usize, min_pixels: usize) -> (RgbImage, Vec<usize>) {
    let (bw, bh) = (image.width.div_ceil(block), image.height.div_ceil(block));
    let mut sums = vec![[0.0f64; 3]; bw * bh];
    let mut counts = vec![0usize; bw * bh];
    for &i in pixels {
        let (x, y) = (i % image.width, i / image.width);
        let b = (y / block) * bw + x / block;
        for (sum, v) in sums[b].iter_mut().zip(image.pixels[i]) {
            *sum += v as f64;
        }
        counts[b] += 1;
    }
    let out = RgbImage {
        width: bw,
        height: bh,
        pixels: sums
            .iter()
            .zip(&counts)
            .map(|(s, &n)| s.map(|v| if n > 0 { (v / n as f64) as f32 } else { 0.0 }))
            .collect(),
    };
    let kept = (0..bw * bh).filter(|&b| counts[b] >= min_pixels).collect();
    (out, kept)
}
