//! Cube-map texel geometry for one resolution, precomputed once per run, and the mapping of
//! sample points to directions.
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

impl FaceFrame {
    /// The unnormalised direction of face coordinates (a, b) ∈ \[−1, 1\]².
    #[inline(always)]
    pub fn point(&self, a: f32, b: f32) -> Vec3 {
        self.major + a * self.s_axis + b * self.t_axis
    }

    /// Unit direction and Jacobian |d|⁻³ of face coordinates (a, b) (the Jacobian up to a
    /// constant, which cancels when the weights of a texel are normalised).
    #[inline(always)]
    pub fn direction(&self, a: f32, b: f32) -> (Vec3, f32) {
        let d = self.point(a, b);
        let inv_len = 1.0 / d.length_squared().sqrt();
        (d * inv_len, inv_len * inv_len * inv_len)
    }

    /// [`FaceFrame::direction`] of every point of `batch`, as a loop over plain slices that
    /// the compiler vectorises (the square root and division are the cost of a sample).
    pub fn directions(&self, batch: &mut DirectionBatch) {
        self.directions_from(batch, 0);
    }

    /// [`FaceFrame::directions`] of the points `first..` of `batch` only (the points before
    /// belong to other faces).
    pub fn directions_from(&self, batch: &mut DirectionBatch, first: usize) {
        let n = batch.a.len();
        for v in [&mut batch.x, &mut batch.y, &mut batch.z, &mut batch.jacobian] {
            v.resize(n, 0.0);
        }
        let outputs = batch.x[first..].iter_mut().zip(&mut batch.y[first..]).zip(&mut batch.z[first..]);
        let outputs = outputs.zip(&mut batch.jacobian[first..]);
        for ((((x, y), z), jacobian), (&a, &b)) in outputs.zip(batch.a[first..].iter().zip(&batch.b[first..])) {
            let (d, j) = self.direction(a, b);
            (*x, *y, *z, *jacobian) = (d.x, d.y, d.z, j);
        }
    }
}

/// Sample points of one face in structure-of-arrays form: face coordinates in, unit
/// directions and Jacobians out ([`FaceFrame::directions`]).
#[derive(Clone, Debug, Default)]
pub struct DirectionBatch {
    pub a: Vec<f32>,
    pub b: Vec<f32>,
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub jacobian: Vec<f32>,
}

impl DirectionBatch {
    pub fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        DirectionBatch { a: v(), b: v(), x: v(), y: v(), z: v(), jacobian: v() }
    }
    pub fn clear(&mut self) {
        self.a.clear();
        self.b.clear();
    }
    pub fn len(&self) -> usize {
        self.a.len()
    }
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }
    pub fn push(&mut self, a: f32, b: f32) {
        self.a.push(a);
        self.b.push(b);
    }
    /// Direction i (after [`FaceFrame::directions`]).
    #[inline]
    pub fn direction(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }
}

/// Per-resolution tables: face frames, texel edge coordinates, exact texel solid angles.
#[derive(Clone, Debug)]
pub struct TexelTable {
    resolution: usize,
    faces: [FaceFrame; 6],
    /// Face coordinate of texel edge i, 2i/R − 1, for i in 0..=R (rows and columns alike).
    edges: Vec<f32>,
    /// Exact solid angle of each texel, in texel index order.
    solid_angles: Vec<f64>,
    /// Per texel: a cone holding all its directions (unit centre axis, cos and sin of the
    /// largest angle to a corner: the farthest point of a gnomonic rectangle from its centre
    /// direction is a corner).
    cones: Vec<(glam::DVec3, f64, f64)>,
    /// [`TexelTable::neighbours`] of every texel, up to [`NEIGHBOUR_TABLE_MAX_RESOLUTION`]
    /// (32 bytes a texel; computed on the fly above).
    neighbour_table: Vec<[u32; 8]>,
}

/// The largest resolution whose neighbour table is kept (12 MiB at 256).
const NEIGHBOUR_TABLE_MAX_RESOLUTION: usize = 256;

impl TexelTable {
    pub fn new(resolution: usize) -> TexelTable {
        let faces = CubeFace::ALL.map(|face| {
            let at = |s, t| cubemap::face_direction(face, s, t).as_vec3();
            let major = at(0.5, 0.5);
            FaceFrame { major, s_axis: at(1.0, 0.5) - major, t_axis: at(0.5, 1.0) - major }
        });
        let cones = (0..6 * resolution * resolution)
            .map(|i| {
                let t = cubemap::CubeMapTexel::from_index(i, resolution);
                let axis = cubemap::texel_direction(t, resolution, 0.5, 0.5);
                let cos = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                    .map(|(s, t_)| axis.dot(cubemap::texel_direction(t, resolution, s, t_)))
                    .into_iter()
                    .fold(1.0f64, f64::min);
                (axis, cos, (1.0 - cos * cos).max(0.0).sqrt())
            })
            .collect();
        let mut table = TexelTable {
            resolution,
            faces,
            edges: Vec::new(),
            solid_angles: cubemap::solid_angles(resolution),
            cones,
            neighbour_table: Vec::new(),
        };
        table.edges = (0..=resolution).map(|i| table.coordinate(i, 0.0)).collect();
        if resolution <= NEIGHBOUR_TABLE_MAX_RESOLUTION {
            table.neighbour_table =
                (0..table.texel_count()).map(|t| table.compute_neighbours(t).map(|n| n as u32)).collect();
        }
        table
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
    /// The cone (axis, cos, sin of the half-angle) containing every direction of a texel.
    #[inline]
    pub fn cone(&self, texel: usize) -> (glam::DVec3, f64, f64) {
        self.cones[texel]
    }
    /// Face coordinates of the R + 1 texel edges (the same along s and t).
    pub fn edges(&self) -> &[f32] {
        &self.edges
    }
    /// Face coordinate a = 2(i + f)/R − 1 of fraction f ∈ \[0, 1\] across texel column (or row) i.
    #[inline]
    pub fn coordinate(&self, i: usize, f: f32) -> f32 {
        (i as f32 + f) * (2.0 / self.resolution as f32) - 1.0
    }

    /// The eight texels around `texel` (index order), across face edges too: inside a face
    /// they are the row and column neighbours; on a face's border the neighbour is the texel
    /// that the gnomonic extension of the face plane half a texel beyond the edge points into
    /// (at a cube corner, where only seven texels touch, one of them appears twice).
    #[inline]
    pub fn neighbours(&self, texel: usize) -> [usize; 8] {
        match self.neighbour_table.get(texel) {
            Some(n) => n.map(|n| n as usize),
            None => self.compute_neighbours(texel),
        }
    }

    fn compute_neighbours(&self, texel: usize) -> [usize; 8] {
        const OFFSETS: [(isize, isize); 8] = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)];
        let r = self.resolution;
        let t = cubemap::CubeMapTexel::from_index(texel, r);
        let inside = t.row > 0 && t.col > 0 && t.row + 1 < r && t.col + 1 < r;
        OFFSETS.map(|(dr, dc)| {
            if inside {
                return texel.wrapping_add_signed(dr * r as isize + dc);
            }
            let (fs, ft) = (0.5 + dc as f64, 0.5 + dr as f64);
            cubemap::direction_to_texel(cubemap::texel_direction(t, r, fs, ft), r).index(r)
        })
    }

    /// Unit direction and Jacobian of the point (fs, ft) ∈ \[0, 1\]² inside texel (row, col) of
    /// `face` (see [`FaceFrame::direction`]).
    pub fn sample(&self, face: usize, row: usize, col: usize, fs: f32, ft: f32) -> (Vec3, f32) {
        self.faces[face].direction(self.coordinate(col, fs), self.coordinate(row, ft))
    }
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

    /// Neighbours are symmetric (a is b's iff b is a's), never the texel itself, and each is
    /// adjacent on the sphere: its centre is within 1.5 texel spacings of the texel's centre.
    #[test]
    fn neighbours_are_adjacent_and_symmetric_across_face_edges() {
        for r in [1, 2, 5, 8] {
            let table = TexelTable::new(r);
            for index in 0..table.texel_count() {
                let centre = cubemap::texel_direction(texel(index, r), r, 0.5, 0.5);
                let spacing = 2.0 * (table.cone(index).2).asin();
                for n in table.neighbours(index) {
                    assert_ne!(n, index, "R {r} texel {index}");
                    assert!(table.neighbours(n).contains(&index), "R {r}: {n} is next to {index} but not back");
                    let angle = centre.angle_between(cubemap::texel_direction(texel(n, r), r, 0.5, 0.5));
                    assert!(angle <= 1.5 * spacing.max(std::f64::consts::FRAC_PI_2 / r as f64), "R {r} {index}->{n}");
                }
            }
        }
        // Inside a face: the 3×3 block.
        let table = TexelTable::new(8);
        let mut inside = table.neighbours(8 * 3 + 4);
        inside.sort();
        assert_eq!(inside, [19, 20, 21, 27, 29, 35, 36, 37]);
    }

    #[test]
    fn batched_directions_equal_single_samples() {
        let table = TexelTable::new(8);
        let mut batch = DirectionBatch::with_capacity(4);
        for (a, b) in [(-1.0, -1.0), (0.3, -0.7), (1.0, 0.25), (0.0, 0.0), (-0.5, 0.9)] {
            batch.push(a, b);
        }
        for face in 0..6 {
            let frame = table.face(face);
            frame.directions(&mut batch);
            for i in 0..batch.len() {
                let (d, j) = frame.direction(batch.a[i], batch.b[i]);
                assert_eq!((batch.direction(i), batch.jacobian[i]), (d, j));
            }
        }
        assert_eq!(table.edges()[0], -1.0);
        assert_eq!(table.edges()[8], 1.0);
        let sum: f64 = (0..table.texel_count()).map(|i| table.solid_angle(i)).sum();
        assert!((sum / (4.0 * std::f64::consts::PI) - 1.0).abs() < 1e-9);
    }
}
