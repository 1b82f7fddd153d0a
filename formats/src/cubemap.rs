//! Cube maps: faces in the order +X, −X, +Y, −Y, +Z, −Z, each R×R, with the OpenGL cube-map
//! face orientation (OpenGL 4.6 spec, table 8.19, major axis → (sc, tc, ma)):
//!
//! | face | ma  | sc  | tc  |
//! |------|-----|-----|-----|
//! | +X   | +x  | −z  | −y  |
//! | −X   | −x  | +z  | −y  |
//! | +Y   | +y  | +x  | +z  |
//! | −Y   | −y  | +x  | −z  |
//! | +Z   | +z  | +x  | −y  |
//! | −Z   | −z  | −x  | −y  |
//!
//! s = (sc/|ma| + 1)/2 runs along a face's columns, t = (tc/|ma| + 1)/2 along its rows, row 0
//! at t ≈ 0. A texel's index is `face·R² + row·R + col`. A cube-map EXR stores the six faces
//! stacked vertically (width R, height 6R) in that order.
//!
//! Lat-long → cube resampling averages each texel's solid angle (a box filter), so a small sun
//! keeps its energy; texel solid angles are exact (the area of a gnomonic rectangle).

use crate::envmap::LatLongMap;
use crate::image::RgbImage;
use glam::DVec3;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CubeFace {
    PosX = 0,
    NegX = 1,
    PosY = 2,
    NegY = 3,
    PosZ = 4,
    NegZ = 5,
}

impl CubeFace {
    pub const ALL: [CubeFace; 6] =
        [CubeFace::PosX, CubeFace::NegX, CubeFace::PosY, CubeFace::NegY, CubeFace::PosZ, CubeFace::NegZ];
}

/// One texel of a cube map of resolution R.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CubeMapTexel {
    pub face: CubeFace,
    /// Row (along t), 0..R.
    pub row: usize,
    /// Column (along s), 0..R.
    pub col: usize,
}

impl CubeMapTexel {
    pub fn index(&self, resolution: usize) -> usize {
        (self.face as usize * resolution + self.row) * resolution + self.col
    }
    pub fn from_index(index: usize, resolution: usize) -> Self {
        let face = CubeFace::ALL[index / (resolution * resolution)];
        let within = index % (resolution * resolution);
        CubeMapTexel { face, row: within / resolution, col: within % resolution }
    }
}

/// Unnormalised direction of face coordinates (s, t) ∈ [0,1]² on `face`.
pub fn face_direction(face: CubeFace, s: f64, t: f64) -> DVec3 {
    todo!("{face:?} {s} {t}")
}

/// The face and (s, t) ∈ [0,1]² that a (non-zero) direction points at.
pub fn direction_to_face(dir: DVec3) -> (CubeFace, f64, f64) {
    todo!("{dir}")
}

/// The texel that a direction points at.
pub fn direction_to_texel(dir: DVec3, resolution: usize) -> CubeMapTexel {
    todo!("{dir} {resolution}")
}

/// Unit direction through a point of a texel, `(fs, ft)` ∈ [0,1]² within the texel
/// (½, ½ = the centre).
pub fn texel_direction(texel: CubeMapTexel, resolution: usize, fs: f64, ft: f64) -> DVec3 {
    todo!("{texel:?} {resolution} {fs} {ft}")
}

/// Exact solid angle of a texel (sums to 4π over the cube).
pub fn texel_solid_angle(texel: CubeMapTexel, resolution: usize) -> f64 {
    todo!("{texel:?} {resolution}")
}

/// Solid angles of every texel in index order.
pub fn solid_angles(resolution: usize) -> Vec<f64> {
    todo!("{resolution}")
}

/// A cube map of linear RGB radiance, texels in index order.
#[derive(Clone, Debug, PartialEq)]
pub struct CubeMap {
    pub resolution: usize,
    pub texels: Vec<[f32; 3]>,
}

impl CubeMap {
    /// Box-filtered (solid-angle-averaged) resampling of a lat-long map; energy-preserving:
    /// Σ texel·ΔΩ over the cube equals ∫ L dω of the lat-long map (read as piecewise constant).
    pub fn from_latlong(map: &LatLongMap, resolution: usize) -> CubeMap {
        todo!("{} {resolution}", map.width())
    }
    /// Reads an R×6R cube-map EXR.
    pub fn read(path: &Path) -> crate::Result<CubeMap> {
        todo!("{}", path.display())
    }
    /// Writes the R×6R layout atomically.
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        todo!("{}", path.display())
    }
    /// The R×6R image of the stacked faces.
    pub fn to_image(&self) -> RgbImage {
        todo!()
    }
    pub fn texel(&self, t: CubeMapTexel) -> [f32; 3] {
        self.texels[t.index(self.resolution)]
    }
}
