//! Cube-map texel geometry for one resolution, precomputed once per run.
//!
//! Every face is the gnomonic projection of a plane at unit distance: a point with face
//! coordinates (a, b) = (2s − 1, 2t − 1) ∈ [−1, 1]² has the unnormalised direction
//! d = m + a·u + b·v, with (m, u, v) the face's major axis and its sc and tc axes taken from
//! `formats::cubemap::face_direction` (so the OpenGL face table has one definition). The
//! solid-angle element is dω = |d|⁻³ da db (e.g. Ng, Ramamoorthi & Hanrahan 2003, §4, or any
//! cube-map texel-area derivation), which is the Jacobian used to weight samples in a texel.

use formats::cubemap::{self, CubeFace};
use glam::Vec3;

/// The three axes of one face: d(a, b) = major + a·s_axis + b·t_axis.
#[derive(Clone, Copy, Debug)]
pub struct FaceFrame {
    pub major: Vec3,
    pub s_axis: Vec3,
    pub t_axis: Vec3,
}

/// Per-resolution tables: face frames, texel corner directions, exact texel solid angles.
#[derive(Clone, Debug)]
pub struct TexelTable {
    resolution: usize,
    faces: [FaceFrame; 6],
    /// Unnormalised corner directions, face-major, then (R+1)×(R+1) corners row by row.
    corners: Vec<Vec3>,
    /// Exact solid angle of each texel, in texel index order.
    solid_angles: Vec<f64>,
}

impl TexelTable {
    pub fn new(resolution: usize) -> TexelTable {
        let faces = CubeFace::ALL.map(|face| {
            let at = |s, t| cubemap::face_direction(face, s, t).as_vec3();
            let major = at(0.5, 0.5);
            FaceFrame { major, s_axis: at(1.0, 0.5) - major, t_axis: at(0.5, 1.0) - major }
        });
        let r = resolution;
        let mut corners = Vec::with_capacity(6 * (r + 1) * (r + 1));
        for frame in &faces {
            for row in 0..=r {
                for col in 0..=r {
                    corners.push(frame.point(corner_coordinate(col, r), corner_coordinate(row, r)));
                }
            }
        }
        TexelTable { resolution, faces, corners, solid_angles: cubemap::solid_angles(resolution) }
    }

    pub fn resolution(&self) -> usize {
        self.resolution
    }
    pub fn texel_count(&self) -> usize {
        6 * self.resolution * self.resolution
    }
    pub fn face(&self, face: usize) -> &FaceFrame {
        &self.faces[face]
    }
    pub fn solid_angle(&self, texel: usize) -> f64 {
        self.solid_angles[texel]
    }
    /// Corner directions of one face, (R+1)² of them, row-major.
    pub fn face_corners(&self, face: usize) -> &[Vec3] {
        let n = (self.resolution + 1) * (self.resolution + 1);
        &self.corners[face * n..(face + 1) * n]
    }

    /// Unit direction and Jacobian |d|⁻³ (up to a constant per face, which cancels when the
    /// weights of a texel are normalised) of the point (fs, ft) ∈ [0,1]² inside texel
    /// (row, col) of `face`.
    #[inline]
    pub fn sample(&self, face: usize, row: usize, col: usize, fs: f32, ft: f32) -> (Vec3, f32) {
        let scale = 2.0 / self.resolution as f32;
        let a = (col as f32 + fs) * scale - 1.0;
        let b = (row as f32 + ft) * scale - 1.0;
        let d = self.faces[face].point(a, b);
        let inv_len = d.length_recip();
        (d * inv_len, inv_len * inv_len * inv_len)
    }
}

impl FaceFrame {
    #[inline]
    pub fn point(&self, a: f32, b: f32) -> Vec3 {
        self.major + a * self.s_axis + b * self.t_axis
    }
}

/// Face coordinate a ∈ [−1, 1] of corner line `i` of `r`.
fn corner_coordinate(i: usize, r: usize) -> f32 {
    (2 * i) as f32 / r as f32 - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::cubemap::CubeMapTexel;

    fn texel(index: usize, r: usize) -> CubeMapTexel {
        CubeMapTexel::from_index(index, r)
    }

    /// The sample mapping agrees with the formats definition of texel directions, and the
    /// normalised Jacobian integrates to the exact solid angles.
    #[test]
    fn samples_match_formats_texel_directions_and_solid_angles() {
        let r = 4;
        let table = TexelTable::new(r);
        for index in 0..table.texel_count() {
            let t = texel(index, r);
            for (fs, ft) in [(0.5, 0.5), (0.1, 0.9), (0.75, 0.25)] {
                let (dir, _) = table.sample(t.face as usize, t.row, t.col, fs, ft);
                let want = cubemap::texel_direction(t, r, fs as f64, ft as f64);
                assert!((dir.as_dvec3() - want).length() < 1e-6, "texel {index} ({fs},{ft})");
                assert_eq!(cubemap::direction_to_texel(dir.as_dvec3(), r), t);
            }
            // Midpoint rule on a fine grid of the Jacobian: area per sample (2/(R n))².
            let n = 64;
            let cell = (2.0 / (r * n) as f64).powi(2);
            let mut sum = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let (fs, ft) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                    sum += table.sample(t.face as usize, t.row, t.col, fs, ft).1 as f64 * cell;
                }
            }
            let exact = table.solid_angle(index);
            assert!((sum / exact - 1.0).abs() < 1e-4, "texel {index}: {sum} vs {exact}");
        }
    }

    #[test]
    fn corners_bound_their_texels() {
        let r = 8;
        let table = TexelTable::new(r);
        let t = texel(2 * r * r + 3 * r + 5, r); // +Y face, row 3, col 5
        let corners = table.face_corners(t.face as usize);
        let c = corners[t.row * (r + 1) + t.col];
        let (d, _) = table.sample(t.face as usize, t.row, t.col, 0.0, 0.0);
        assert!((c.normalize() - d).length() < 1e-6);
        let sum: f64 = (0..table.texel_count()).map(|i| table.solid_angle(i)).sum();
        assert!((sum / (4.0 * std::f64::consts::PI) - 1.0).abs() < 1e-9);
    }
}
