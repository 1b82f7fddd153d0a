//! Lat-long (equirectangular) environment maps, in the relume convention (Mitsuba's `envmap`
//! mapping with texel centres at v=(y+½)/H):
//!
//! pixel (x, y) of W×H, row 0 at the top, has u=(x+½)/W, v=(y+½)/H and direction
//! ω = (sin θ sin φ, cos θ, −sin θ cos φ), θ = vπ, φ = 2πu.
//! So +Y is the top row, −Z is u=0, +X is u=¼, +Z is u=½, −X is u=¾.
//!
//! Rotating the lighting by α about +Y (right-handed, +X → −Z at 90°) means the texel that was
//! at u lights from u − α/2π.

use crate::image::RgbImage;
use glam::DVec3;
use std::path::Path;

/// A lat-long radiance map (linear RGB).
#[derive(Clone, Debug)]
pub struct LatLongMap {
    pub image: RgbImage,
}

impl LatLongMap {
    /// Reads a lat-long EXR or HDR; rejects non-finite and negative values, and images whose
    /// width is not twice their height.
    pub fn read(path: &Path) -> crate::Result<Self> {
        todo!("{}", path.display())
    }
    pub fn width(&self) -> usize {
        self.image.width
    }
    pub fn height(&self) -> usize {
        self.image.height
    }
    /// Direction of continuous lat-long coordinates (u, v) ∈ [0,1]².
    pub fn direction(u: f64, v: f64) -> DVec3 {
        todo!("{u} {v}")
    }
    /// Continuous (u, v) of a unit direction, u ∈ [0,1), v ∈ [0,1].
    pub fn uv(dir: DVec3) -> (f64, f64) {
        todo!("{dir}")
    }
    /// The texel (x, y) containing a direction.
    pub fn texel_of(&self, dir: DVec3) -> (usize, usize) {
        todo!("{dir}")
    }
    /// Exact solid angle of row y's texels: (2π/W)·(cos θ₀ − cos θ₁).
    pub fn texel_solid_angle(&self, y: usize) -> f64 {
        todo!("{y}")
    }
    /// Radiance seen along `dir`, bilinear between texel centres (wrap in u, constant from the
    /// first/last row's centre to the pole) — the reference renderer's lookup.
    pub fn radiance_bilinear(&self, dir: DVec3) -> [f32; 3] {
        todo!("{dir}")
    }
    /// Radiance of the texel containing `dir` (piecewise constant).
    pub fn radiance_nearest(&self, dir: DVec3) -> [f32; 3] {
        todo!("{dir}")
    }
    /// The map with its lighting rotated by `degrees` about +Y (see the module docs).
    /// Exact (a roll of whole columns) when `degrees·W/360` is an integer, else resampled
    /// linearly in u.
    pub fn rotated_y(&self, degrees: f64) -> LatLongMap {
        todo!("{degrees}")
    }
}

/// Rotation of a direction by `degrees` about +Y (right-handed: +X → −Z at 90°).
pub fn rotate_y(dir: DVec3, degrees: f64) -> DVec3 {
    todo!("{dir} {degrees}")
}
