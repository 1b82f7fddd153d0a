//! Shared fixtures: synthetic environment maps and model layouts.
#![allow(dead_code)] // each test binary uses its own subset

use formats::basis::Basis;
use formats::envmap::LatLongMap;
use formats::haar::{forward_cube, HaarScratch};
use formats::image::RgbImage;
use formats::npy::DenseMatrix;
use formats::npz::CsrMatrix;
use formats::sidecar::{RowMeaning, SceneRef};
use formats::sparse::CsrBuilder;
use glam::DVec3;
use relight::ModelLayout;

/// A map of constant radiance.
pub fn uniform_env(width: usize, rgb: [f32; 3]) -> LatLongMap {
    let mut image = RgbImage::new(width, width / 2);
    image.pixels.iter_mut().for_each(|p| *p = rgb);
    LatLongMap { image }
}

/// A smooth, asymmetric, coloured map: a constant plus three von Mises–Fisher-like lobes
/// exp(s(ω·d − 1)) of different sharpness, direction and colour.
pub fn smooth_env(width: usize) -> LatLongMap {
    let lobes = [
        (DVec3::new(0.6, 0.7, -0.2).normalize(), 6.0, [3.0, 2.0, 1.0]),
        (DVec3::new(-0.5, 0.1, 0.8).normalize(), 3.0, [0.2, 1.0, 0.6]),
        (DVec3::new(0.1, -0.9, 0.3).normalize(), 2.0, [0.5, 0.4, 1.5]),
    ];
    let height = width / 2;
    let mut image = RgbImage::new(width, height);
    for y in 0..height {
        for x in 0..width {
            let dir = LatLongMap::direction((x as f64 + 0.5) / width as f64, (y as f64 + 0.5) / height as f64);
            let mut rgb = [0.1f64, 0.15, 0.2];
            for (d, s, colour) in &lobes {
                let w = (s * (dir.dot(*d) - 1.0)).exp();
                for c in 0..3 {
                    rgb[c] += w * colour[c];
                }
            }
            image.set(x, y, rgb.map(|v| v as f32));
        }
    }
    LatLongMap { image }
}

pub fn pixel_layout(basis: Basis, width: usize, height: usize, channels: usize) -> ModelLayout {
    ModelLayout {
        basis,
        rows: RowMeaning::Pixels { width, height, camera: 0, pixel_samples: 1 },
        channels,
        albedo_applied: true,
        scene: None,
    }
}

pub fn vertex_layout(basis: Basis, count: usize, channels: usize, albedo_applied: bool) -> ModelLayout {
    ModelLayout {
        basis,
        rows: RowMeaning::Vertices { count },
        channels,
        albedo_applied,
        scene: Some(SceneRef {
            path: "synthetic".into(),
            content_hash: "synthetic".into(),
            repairs: Default::default(),
        }),
    }
}

pub fn assert_close(found: [f32; 3], expected: [f64; 3], rel: f64, what: &str) {
    for c in 0..3 {
        let err = (found[c] as f64 - expected[c]).abs() / expected[c].abs().max(1e-12);
        assert!(err <= rel, "{what}: channel {c}: {} vs {} (rel. err {err:.2e} > {rel:.0e})", found[c], expected[c]);
    }
}

/// Every non-zero coefficient of every `cube:R` row, in `haar:R`: the exact, unquantised
/// encoding that `wavelet-encode --threshold 0` writes.
pub fn encode_all(m: &DenseMatrix, resolution: usize) -> CsrMatrix {
    assert_eq!(m.cols, 6 * resolution * resolution);
    let (mut builder, mut coeffs, mut scratch) = (CsrBuilder::new(m.cols), vec![0.0f32; m.cols], HaarScratch::new());
    for r in 0..m.rows {
        forward_cube(m.row(r), &mut coeffs, &mut scratch);
        let kept: Vec<u32> = (0..m.cols as u32).filter(|&j| coeffs[j as usize] != 0.0).collect();
        let values: Vec<f32> = kept.iter().map(|&j| coeffs[j as usize]).collect();
        builder.push_row(&kept, &values);
    }
    builder.finish()
}
