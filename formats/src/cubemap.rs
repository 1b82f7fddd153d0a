//! Cube maps: faces in the order +X, −X, +Y, −Y, +Z, −Z, each R×R, with the OpenGL cube-map
//! face orientation (OpenGL 4.6 core spec, §8.13 "Cube Map Texture Selection", table 8.19
//! "Selection of cube map images", major axis → (sc, tc, ma); ma is the major-axis component
//! and only |ma| is used):
//!
//! | face | ma  | sc  | tc  | direction of face coordinates (a, b) = (2s−1, 2t−1) |
//! |------|-----|-----|-----|------------------------------------------------------|
//! | +X   | +x  | −z  | −y  | (+1, −b, −a)                                         |
//! | −X   | −x  | +z  | −y  | (−1, −b, +a)                                         |
//! | +Y   | +y  | +x  | +z  | (+a, +1, +b)                                         |
//! | −Y   | −y  | +x  | −z  | (+a, −1, −b)                                         |
//! | +Z   | +z  | +x  | −y  | (+a, −b, +1)                                         |
//! | −Z   | −z  | −x  | −y  | (−a, −b, −1)                                         |
//!
//! s = (sc/|ma| + 1)/2 runs along a face's columns, t = (tc/|ma| + 1)/2 along its rows, row 0
//! at t ≈ 0. A texel's index is `face·R² + row·R + col`. A cube-map EXR stores the six faces
//! stacked vertically (width R, height 6R) in that order, so the texel index is also the
//! pixel index of that image. Examples (pinned by the tests): texel (row 0, col 0) of +X
//! points towards (+1, +1, +1), of +Y towards (−1, +1, −1), of −Z towards (+1, +1, −1); the
//! rows of the four side faces run from +Y (row 0) down to −Y.
//!
//! Where two or three components tie for the largest magnitude (the cube's edges and
//! corners; the spec leaves the choice to the implementation) the face is picked in the
//! order x, then y, then z.
//!
//! Texel solid angles are exact: the area of a gnomonic rectangle \[a₀,a₁\]×\[b₀,b₁\] on the
//! plane at distance 1 is F(a₁,b₁) − F(a₀,b₁) − F(a₁,b₀) + F(a₀,b₀) with
//! F(a, b) = atan2(ab, √(a² + b² + 1)) (the solid angle of the rectangle \[0,a\]×\[0,b\]).
//!
//! Lat-long → cube resampling ([`LatLongToCube`]) averages each texel's solid angle (a box
//! filter) over the lat-long map read as piecewise constant, so a small sun keeps its energy.

use crate::envmap::LatLongMap;
use crate::image::RgbImage;
use crate::quadrature::gauss_legendre;
use crate::FormatError;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;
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

    /// The unit axis the face is centred on.
    pub fn axis(self) -> DVec3 {
        face_direction(self, 0.5, 0.5)
    }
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

/// Unnormalised direction of face coordinates (s, t) ∈ \[0,1\]² on `face` (the table in the
/// module docs, solved for the direction with |ma| = 1).
pub fn face_direction(face: CubeFace, s: f64, t: f64) -> DVec3 {
    let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
    match face {
        CubeFace::PosX => DVec3::new(1.0, -b, -a),
        CubeFace::NegX => DVec3::new(-1.0, -b, a),
        CubeFace::PosY => DVec3::new(a, 1.0, b),
        CubeFace::NegY => DVec3::new(a, -1.0, -b),
        CubeFace::PosZ => DVec3::new(a, -b, 1.0),
        CubeFace::NegZ => DVec3::new(-a, -b, -1.0),
    }
}

/// The face and (s, t) ∈ \[0,1\]² that a (non-zero) direction points at.
pub fn direction_to_face(dir: DVec3) -> (CubeFace, f64, f64) {
    let (ax, ay, az) = (dir.x.abs(), dir.y.abs(), dir.z.abs());
    // (face, sc, tc, |ma|) straight from the table.
    let (face, sc, tc, ma) = if ax >= ay && ax >= az {
        if dir.x >= 0.0 {
            (CubeFace::PosX, -dir.z, -dir.y, ax)
        } else {
            (CubeFace::NegX, dir.z, -dir.y, ax)
        }
    } else if ay >= az {
        if dir.y >= 0.0 {
            (CubeFace::PosY, dir.x, dir.z, ay)
        } else {
            (CubeFace::NegY, dir.x, -dir.z, ay)
        }
    } else if dir.z >= 0.0 {
        (CubeFace::PosZ, dir.x, -dir.y, az)
    } else {
        (CubeFace::NegZ, -dir.x, -dir.y, az)
    };
    let s = ((sc / ma + 1.0) * 0.5).clamp(0.0, 1.0);
    let t = ((tc / ma + 1.0) * 0.5).clamp(0.0, 1.0);
    (face, s, t)
}

/// The texel that a direction points at.
pub fn direction_to_texel(dir: DVec3, resolution: usize) -> CubeMapTexel {
    let (face, s, t) = direction_to_face(dir);
    let r = resolution as f64;
    CubeMapTexel { face, row: ((t * r) as usize).min(resolution - 1), col: ((s * r) as usize).min(resolution - 1) }
}

/// Unit direction through a point of a texel, `(fs, ft)` ∈ \[0,1\]² within the texel
/// (½, ½ = the centre).
pub fn texel_direction(texel: CubeMapTexel, resolution: usize, fs: f64, ft: f64) -> DVec3 {
    let r = resolution as f64;
    face_direction(texel.face, (texel.col as f64 + fs) / r, (texel.row as f64 + ft) / r).normalize()
}

/// Solid angle of the gnomonic rectangle [0,a]×[0,b] (signed by the quadrant).
fn gnomonic_corner(a: f64, b: f64) -> f64 {
    (a * b).atan2((a * a + b * b + 1.0).sqrt())
}

/// Exact solid angle of a texel (sums to 4π over the cube).
pub fn texel_solid_angle(texel: CubeMapTexel, resolution: usize) -> f64 {
    let r = resolution as f64;
    let (a0, a1) = (2.0 * texel.col as f64 / r - 1.0, 2.0 * (texel.col + 1) as f64 / r - 1.0);
    let (b0, b1) = (2.0 * texel.row as f64 / r - 1.0, 2.0 * (texel.row + 1) as f64 / r - 1.0);
    gnomonic_corner(a1, b1) - gnomonic_corner(a0, b1) - gnomonic_corner(a1, b0) + gnomonic_corner(a0, b0)
}

/// Solid angles of every texel in index order.
pub fn solid_angles(resolution: usize) -> Vec<f64> {
    // Every face has the same texel areas; compute one face and repeat it.
    let face: Vec<f64> = (0..resolution * resolution)
        .map(|i| texel_solid_angle(CubeMapTexel::from_index(i, resolution), resolution))
        .collect();
    face.iter().copied().cycle().take(6 * face.len()).collect()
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
    /// (Builds a [`LatLongToCube`]; keep one of those to resample many maps of one size.)
    pub fn from_latlong(map: &LatLongMap, resolution: usize) -> CubeMap {
        LatLongToCube::new(map.width(), map.height(), resolution).apply(map)
    }
    /// Reads an R×6R cube-map EXR (R a power of two; non-finite values are an error).
    /// Negative values are accepted: a reconstructed (SH, wavelet) lighting may ring below 0.
    pub fn read(path: &Path) -> crate::Result<CubeMap> {
        let image = crate::image::read_rgb(path)?;
        let r = image.width;
        if r == 0 || image.height != 6 * r || !r.is_power_of_two() {
            return Err(FormatError::invalid(
                path,
                format!(
                    "a cube map is R wide and 6R high with R a power of two (faces +X, −X, +Y, \
                     −Y, +Z, −Z stacked), found {}×{}",
                    image.width, image.height
                ),
            ));
        }
        if let Some(i) = image.pixels.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
            let t = CubeMapTexel::from_index(i, r);
            return Err(FormatError::non_finite(
                path,
                format!("texel {:?} row {} col {} is {:?}", t.face, t.row, t.col, image.pixels[i]),
            ));
        }
        Ok(CubeMap { resolution: r, texels: image.pixels })
    }
    /// Writes the R×6R layout atomically.
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        crate::image::write_exr(path, &self.to_image())
    }
    /// The R×6R image of the stacked faces.
    pub fn to_image(&self) -> RgbImage {
        assert_eq!(self.texels.len(), 6 * self.resolution * self.resolution, "cube map texel count");
        // Texel index (face·R + row)·R + col is the row-major pixel index of the stacked image.
        RgbImage { width: self.resolution, height: 6 * self.resolution, pixels: self.texels.clone() }
    }
    pub fn texel(&self, t: CubeMapTexel) -> [f32; 3] {
        self.texels[t.index(self.resolution)]
    }
    /// Radiance of the texel a direction points at (piecewise constant).
    pub fn radiance_nearest(&self, dir: DVec3) -> [f32; 3] {
        self.texel(direction_to_texel(dir, self.resolution))
    }
}

// ---------------------------------------------------------------------------------------------
// Lat-long → cube box filter
// ---------------------------------------------------------------------------------------------

/// Gauss–Legendre nodes in φ per width of the smallest cube texel (and at least
/// [`MIN_NODES`] per lat-long column).
const NODES_PER_CUBE_TEXEL_WIDTH: f64 = 128.0;
const MIN_NODES: usize = 32;
const MAX_NODES: usize = 1024;

/// Area of overlap of one lat-long texel with one cube texel.
#[derive(Clone, Copy, Debug)]
struct Overlap {
    cube: u32,
    weight: f64,
}

/// The box filter from a W×H lat-long grid to a cube of resolution R, as a sparse matrix of
/// overlap solid angles w_cj: cube texel c = Σ_j w_cj L_j / Σ_j w_cj over lat-long texels j
/// (the lat-long map read as piecewise constant).
///
/// The overlap of lat-long texel j (φ ∈ \[φ₀,φ₁\], θ ∈ \[θ₀,θ₁\]) with cube texel c is
/// ∫_{φ₀}^{φ₁} g_cj(φ) dφ with g_cj(φ) = ∫ sin θ dθ over the part of the meridian at φ that
/// lies in both. g is computed exactly: every cube grid line lies on a plane through the
/// origin (x = t·y, y = t·x, ... for the grid values t = 2k/R − 1), which crosses a meridian
/// once, at θ = atan2(−n_y, n_x sin φ − n_z cos φ) (mod π); between consecutive crossings and
/// lat-long row edges the cube texel is constant (found from the segment's midpoint) and the
/// segment [θa, θb] contributes cos θa − cos θb. The planes that contain +Y are meridians
/// themselves and split the φ range instead. The φ integral is Gauss–Legendre (≥ 8 nodes
/// per column, ≥ 32 per smallest cube texel width); its only error comes from the kinks of g
/// where a grid line crosses a row edge, so Σ_j w_cj matches the exact cube texel solid
/// angle to ≲ 1e-5 ([`LatLongToCube::max_solid_angle_error`]), while Σ_c w_cj is the
/// lat-long texel's exact solid angle to rounding (the segments of a meridian tile it).
/// Hence energy is preserved — for a single bright texel too — and a uniform map gives a
/// uniform cube.
#[derive(Clone, Debug)]
pub struct LatLongToCube {
    width: usize,
    height: usize,
    resolution: usize,
    /// Overlaps of lat-long texel j are `overlaps[starts[j]..starts[j + 1]]`.
    overlaps: Vec<Overlap>,
    starts: Vec<usize>,
    /// Σ_j w_cj per cube texel (0 for texels that received nothing).
    cube_weight: Vec<f64>,
}

/// The planes through the origin that carry every grid line of a cube of resolution R
/// (and some lines that are not grid lines, which only split segments): the normals of those
/// that cross each meridian at one point, and the azimuths φ of those that contain +Y.
fn grid_planes(resolution: usize) -> (Vec<DVec3>, Vec<f64>) {
    let mut crossing = Vec::with_capacity(4 * (resolution + 1));
    let mut meridians = Vec::with_capacity(4 * (resolution + 1));
    for k in 0..=resolution {
        let t = 2.0 * k as f64 / resolution as f64 - 1.0;
        crossing.extend([
            DVec3::new(0.0, 1.0, -t), // y = t·z
            DVec3::new(0.0, -t, 1.0), // z = t·y
            DVec3::new(1.0, -t, 0.0), // x = t·y
            DVec3::new(-t, 1.0, 0.0), // y = t·x
        ]);
        // x = t·z and z = t·x contain +Y; on them sin φ = −t cos φ resp. t sin φ = −cos φ
        // (ω = (sin φ, ·, −cos φ) sin θ).
        for n in [DVec3::new(1.0, 0.0, -t), DVec3::new(-t, 0.0, 1.0)] {
            // n_x sin φ − n_z cos φ = 0.
            let phi = n.z.atan2(n.x);
            meridians.extend([phi.rem_euclid(2.0 * PI), (phi + PI).rem_euclid(2.0 * PI)]);
        }
    }
    (crossing, meridians)
}

impl LatLongToCube {
    /// Builds the filter for W×H lat-long maps and cube resolution R (parallel over columns,
    /// deterministic: independent of the thread count).
    pub fn new(width: usize, height: usize, resolution: usize) -> Self {
        assert!(width > 0 && height > 0 && resolution > 0, "empty lat-long map or cube");
        let (planes, meridians) = grid_planes(resolution);
        let corner = CubeMapTexel { face: CubeFace::PosX, row: 0, col: 0 };
        let smallest_width = texel_solid_angle(corner, resolution).sqrt();
        let dphi = 2.0 * PI / width as f64;
        let nodes_per_column =
            ((NODES_PER_CUBE_TEXEL_WIDTH * dphi / smallest_width).ceil() as usize).clamp(MIN_NODES, MAX_NODES);
        let row_cos: Vec<f64> = (0..=height).map(|y| (y as f64 * PI / height as f64).cos()).collect();
        let per_column: Vec<Vec<Vec<Overlap>>> = (0..width)
            .into_par_iter()
            .map(|x| {
                let (phi0, phi1) = (x as f64 * dphi, (x + 1) as f64 * dphi);
                // The column split at the meridian planes inside it, each piece with its
                // share of the nodes.
                let mut edges: Vec<f64> = meridians.iter().copied().filter(|&p| p > phi0 && p < phi1).collect();
                edges.extend([phi0, phi1]);
                edges.sort_unstable_by(f64::total_cmp);
                let mut texels: Vec<Vec<Overlap>> = vec![Vec::new(); height];
                let mut crossings = Vec::with_capacity(planes.len() + 2);
                for piece in edges.windows(2) {
                    let n = ((nodes_per_column as f64 * (piece[1] - piece[0]) / dphi).ceil() as usize).max(4);
                    for (node, weight) in gauss_legendre(n) {
                        let phi = piece[0] + 0.5 * (node + 1.0) * (piece[1] - piece[0]);
                        let w = 0.5 * weight * (piece[1] - piece[0]);
                        Self::add_meridian(phi, w, &row_cos, resolution, &planes, &mut crossings, &mut texels);
                    }
                }
                texels.iter_mut().for_each(|t| t.sort_by_key(|o| o.cube));
                texels
            })
            .collect();
        let mut overlaps = Vec::new();
        let mut starts = Vec::with_capacity(width * height + 1);
        for y in 0..height {
            for column in &per_column {
                starts.push(overlaps.len());
                overlaps.extend_from_slice(&column[y]);
            }
        }
        starts.push(overlaps.len());
        let mut cube_weight = vec![0.0f64; 6 * resolution * resolution];
        for o in &overlaps {
            cube_weight[o.cube as usize] += o.weight;
        }
        LatLongToCube { width, height, resolution, overlaps, starts, cube_weight }
    }

    /// Adds `phi_weight` × the exact ∫ sin θ dθ of each (row, cube texel) segment of the
    /// meridian at φ to `texels[row]`. `row_cos[y]` = cos(yπ/H).
    #[allow(clippy::too_many_arguments)]
    fn add_meridian(
        phi: f64,
        phi_weight: f64,
        row_cos: &[f64],
        resolution: usize,
        planes: &[DVec3],
        crossings: &mut Vec<f64>,
        texels: &mut [Vec<Overlap>],
    ) {
        let height = row_cos.len() - 1;
        let dtheta = PI / height as f64;
        let (sin_p, cos_p) = phi.sin_cos();
        crossings.clear();
        crossings.push(0.0);
        for n in planes {
            // n·ω = sin θ (n_x sin φ − n_z cos φ) + cos θ n_y = 0 on θ ∈ [0, π].
            let theta = (-n.y).atan2(n.x * sin_p - n.z * cos_p);
            crossings.push(if theta < 0.0 { theta + PI } else { theta });
        }
        crossings.push(PI);
        crossings.sort_unstable_by(f64::total_cmp);
        // Between consecutive crossings the cube texel is constant; split at row edges.
        for pair in crossings.windows(2) {
            let (theta0, theta1) = (pair[0], pair[1]);
            if theta1 <= theta0 {
                continue;
            }
            let (sin_t, cos_t) = (0.5 * (theta0 + theta1)).sin_cos();
            let cube = direction_to_texel(DVec3::new(sin_t * sin_p, cos_t, -sin_t * cos_p), resolution)
                .index(resolution) as u32;
            let (cos0, cos1) = (theta0.cos(), theta1.cos());
            let first_row = ((theta0 / dtheta) as usize).min(height - 1);
            for y in first_row..height {
                let start = if y == first_row { cos0 } else { row_cos[y] };
                let end_here = row_cos[y + 1] <= cos1;
                let end = if end_here { cos1 } else { row_cos[y + 1] };
                let area = phi_weight * (start - end);
                if area > 0.0 {
                    match texels[y].iter_mut().find(|o| o.cube == cube) {
                        Some(o) => o.weight += area,
                        None => texels[y].push(Overlap { cube, weight: area }),
                    }
                }
                if end_here {
                    break;
                }
            }
        }
    }

    /// max_c |Σ_j w_cj / ΔΩ_c − 1|: how far the overlap weights of each cube texel are from
    /// its exact solid angle (the filter's only approximation).
    pub fn max_solid_angle_error(&self) -> f64 {
        self.cube_weight
            .iter()
            .zip(solid_angles(self.resolution))
            .map(|(&w, a)| (w / a - 1.0).abs())
            .fold(0.0, f64::max)
    }

    /// Resamples a map of the size this filter was built for.
    pub fn apply(&self, map: &LatLongMap) -> CubeMap {
        assert!(
            map.width() == self.width && map.height() == self.height,
            "LatLongToCube built for {}×{}, given a {}×{} map",
            self.width,
            self.height,
            map.width(),
            map.height()
        );
        let r = self.resolution;
        let mut sum = vec![[0.0f64; 3]; 6 * r * r];
        for (j, l) in map.image.pixels.iter().enumerate() {
            for o in &self.overlaps[self.starts[j]..self.starts[j + 1]] {
                let s = &mut sum[o.cube as usize];
                for c in 0..3 {
                    s[c] += o.weight * l[c] as f64;
                }
            }
        }
        let texels = sum
            .iter()
            .zip(&self.cube_weight)
            .enumerate()
            .map(|(i, (s, &w))| {
                if w > 0.0 {
                    s.map(|v| (v / w) as f32)
                } else {
                    map.radiance_bilinear(texel_direction(CubeMapTexel::from_index(i, r), r, 0.5, 0.5))
                }
            })
            .collect();
        CubeMap { resolution: r, texels }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
        (a - b).length() < tol
    }

    #[test]
    fn face_centres_are_their_axes() {
        let axes = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
        for (face, axis) in CubeFace::ALL.into_iter().zip(axes) {
            assert_eq!(face.axis(), axis);
            assert_eq!(direction_to_face(axis), (face, 0.5, 0.5));
            // R = 2: the four centre-adjacent texels' common corner is the axis.
            let t = direction_to_texel(axis * 2.0 + DVec3::splat(1e-3), 1);
            assert_eq!(t.face, face);
        }
    }

    #[test]
    fn opengl_table_hand_pinned_cases() {
        // Table 8.19 solved by hand: s=0,t=0 is (sc, tc) = (−|ma|, −|ma|).
        // +X: sc = −z = −1 → z = +1; tc = −y = −1 → y = +1.
        assert_eq!(face_direction(CubeFace::PosX, 0.0, 0.0), DVec3::new(1.0, 1.0, 1.0));
        // −X: sc = +z → z = −1; tc = −y → y = +1.
        assert_eq!(face_direction(CubeFace::NegX, 0.0, 0.0), DVec3::new(-1.0, 1.0, -1.0));
        // +Y: sc = x → x = −1; tc = z → z = −1.
        assert_eq!(face_direction(CubeFace::PosY, 0.0, 0.0), DVec3::new(-1.0, 1.0, -1.0));
        // −Y: sc = x → x = −1; tc = −z → z = +1.
        assert_eq!(face_direction(CubeFace::NegY, 0.0, 0.0), DVec3::new(-1.0, -1.0, 1.0));
        // +Z: sc = x → x = −1; tc = −y → y = +1.
        assert_eq!(face_direction(CubeFace::PosZ, 0.0, 0.0), DVec3::new(-1.0, 1.0, 1.0));
        // −Z: sc = −x → x = +1; tc = −y → y = +1.
        assert_eq!(face_direction(CubeFace::NegZ, 0.0, 0.0), DVec3::new(1.0, 1.0, -1.0));
        // s grows along a column index: +X's (s=1, t=½) is towards −Z, +Z's towards +X.
        assert_eq!(face_direction(CubeFace::PosX, 1.0, 0.5), DVec3::new(1.0, 0.0, -1.0));
        assert_eq!(face_direction(CubeFace::PosZ, 1.0, 0.5), DVec3::new(1.0, 0.0, 1.0));
        // Texel (row 0, col 0) of +X at R = 4 points at (1, 0.75, 0.75) (normalised).
        let t = CubeMapTexel { face: CubeFace::PosX, row: 0, col: 0 };
        assert!(close(texel_direction(t, 4, 0.5, 0.5), DVec3::new(1.0, 0.75, 0.75).normalize(), 1e-15));
        // The last row of +Y borders +Z, the first row of −Y borders +Z too.
        let last = CubeMapTexel { face: CubeFace::PosY, row: 3, col: 2 };
        assert_eq!(direction_to_texel(texel_direction(last, 4, 0.5, 1.0) + DVec3::Z * 1e-9, 4).face, CubeFace::PosZ);
        let first = CubeMapTexel { face: CubeFace::NegY, row: 0, col: 2 };
        assert_eq!(direction_to_texel(texel_direction(first, 4, 0.5, 0.0) + DVec3::Z * 1e-9, 4).face, CubeFace::PosZ);
        // Side faces: row 0 is up (+Y), the last row down.
        for face in [CubeFace::PosX, CubeFace::NegX, CubeFace::PosZ, CubeFace::NegZ] {
            assert_eq!(face_direction(face, 0.5, 0.0).y, 1.0);
            assert_eq!(face_direction(face, 0.5, 1.0).y, -1.0);
        }
    }

    #[test]
    fn faces_are_right_handed_images_seen_from_inside() {
        // Seen from the centre, each face's (s, t) frame is mirrored w.r.t. the outward normal
        // the same way on every face (OpenGL's convention): ds × dt = −n for all six.
        for face in CubeFace::ALL {
            let ds = face_direction(face, 1.0, 0.5) - face_direction(face, 0.0, 0.5);
            let dt = face_direction(face, 0.5, 1.0) - face_direction(face, 0.5, 0.0);
            assert!(close(ds.cross(dt).normalize(), -face.axis(), 1e-15), "{face:?}");
        }
    }

    #[test]
    fn solid_angles_sum_to_4pi() {
        for r in [1, 2, 4, 32, 256] {
            let total: f64 = solid_angles(r).iter().sum();
            assert!((total / (4.0 * PI) - 1.0).abs() < 1e-6, "R={r}: {total}");
            assert!((total / (4.0 * PI) - 1.0).abs() < 1e-12, "R={r}: {total}");
        }
        // R = 1: each face is a sixth of the sphere.
        let t = CubeMapTexel { face: CubeFace::NegY, row: 0, col: 0 };
        assert!((texel_solid_angle(t, 1) - 4.0 * PI / 6.0).abs() < 1e-14);
    }

    #[test]
    fn texel_solid_angle_matches_quadrature() {
        // Independent check: ∫∫ da db / (1 + a² + b²)^{3/2} over the texel by a fine midpoint rule.
        let r = 8;
        for t in [(CubeFace::PosX, 0, 0), (CubeFace::NegZ, 3, 5), (CubeFace::PosY, 7, 2)] {
            let texel = CubeMapTexel { face: t.0, row: t.1, col: t.2 };
            let n = 200;
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let a = 2.0 * (texel.col as f64 + (i as f64 + 0.5) / n as f64) / r as f64 - 1.0;
                    let b = 2.0 * (texel.row as f64 + (j as f64 + 0.5) / n as f64) / r as f64 - 1.0;
                    sum += (1.0 + a * a + b * b).powf(-1.5);
                }
            }
            sum *= (2.0 / (r * n) as f64).powi(2);
            assert!((sum / texel_solid_angle(texel, r) - 1.0).abs() < 1e-5, "{texel:?}");
        }
    }

    #[test]
    fn edges_and_corners_pick_x_then_y_then_z() {
        assert_eq!(direction_to_face(DVec3::new(1.0, 1.0, 1.0)).0, CubeFace::PosX);
        assert_eq!(direction_to_face(DVec3::new(-1.0, -1.0, 1.0)).0, CubeFace::NegX);
        assert_eq!(direction_to_face(DVec3::new(0.0, -1.0, 1.0)).0, CubeFace::NegY);
        assert_eq!(direction_to_face(DVec3::new(0.5, 1.0, -1.0)).0, CubeFace::PosY);
        // Corner texels are reached at the corners, clamped into the grid.
        let t = direction_to_texel(DVec3::new(1.0, 1.0, 1.0), 4);
        assert_eq!(t, CubeMapTexel { face: CubeFace::PosX, row: 0, col: 0 });
        let t = direction_to_texel(DVec3::new(1.0, -1.0, -1.0), 4);
        assert_eq!(t, CubeMapTexel { face: CubeFace::PosX, row: 3, col: 3 });
    }

    fn direction_strategy() -> impl Strategy<Value = DVec3> {
        // Mix generic directions with ones on cube edges and corners.
        let generic = (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
            .prop_filter("non-zero", |(x, y, z)| x * x + y * y + z * z > 1e-6)
            .prop_map(|(x, y, z)| DVec3::new(x, y, z));
        let special =
            (0usize..3, prop::sample::select(vec![-1.0, 1.0]), prop::sample::select(vec![-1.0, 1.0]), -1.0f64..1.0)
                .prop_map(|(axis, s0, s1, f)| {
                    let mut v = [f, f, f];
                    v[axis] = s0;
                    v[(axis + 1) % 3] = s1;
                    DVec3::from_array(v)
                });
        prop_oneof![generic, special]
    }

    proptest! {
        #[test]
        fn direction_face_texel_round_trips(dir in direction_strategy(), r_log in 0u32..9) {
            let r = 1usize << r_log;
            let (face, s, t) = direction_to_face(dir);
            prop_assert!(close(face_direction(face, s, t).normalize(), dir.normalize(), 1e-12));
            let texel = direction_to_texel(dir, r);
            prop_assert_eq!(CubeMapTexel::from_index(texel.index(r), r), texel);
            // The direction lies inside the texel it maps to...
            let (ts, tt) = (s * r as f64 - texel.col as f64, t * r as f64 - texel.row as f64);
            prop_assert!((0.0..=1.0).contains(&ts) && (0.0..=1.0).contains(&tt));
            // ...and the texel's centre maps back to it.
            prop_assert_eq!(direction_to_texel(texel_direction(texel, r, 0.5, 0.5), r), texel);
        }
    }

    fn energy_latlong(map: &LatLongMap) -> [f64; 3] {
        let mut e = [0.0; 3];
        for y in 0..map.height() {
            let da = map.texel_solid_angle(y);
            for x in 0..map.width() {
                let p = map.image.get(x, y);
                (0..3).for_each(|c| e[c] += p[c] as f64 * da);
            }
        }
        e
    }

    fn energy_cube(cube: &CubeMap) -> [f64; 3] {
        let mut e = [0.0; 3];
        for (p, da) in cube.texels.iter().zip(solid_angles(cube.resolution)) {
            (0..3).for_each(|c| e[c] += p[c] as f64 * da);
        }
        e
    }

    fn assert_energy_kept(map: &LatLongMap, cube: &CubeMap, what: &str) {
        let (a, b) = (energy_latlong(map), energy_cube(cube));
        for c in 0..3 {
            assert!((b[c] / a[c] - 1.0).abs() < 1e-4, "{what}: channel {c}: {} vs {}", b[c], a[c]);
        }
    }

    #[test]
    fn overlap_weights_add_up_to_exact_texel_solid_angles() {
        for (h, r) in [(8, 4), (16, 16), (64, 8), (32, 32), (128, 16)] {
            let filter = LatLongToCube::new(2 * h, h, r);
            let err = filter.max_solid_angle_error();
            assert!(err < 2e-5, "h={h} R={r}: {err:e}");
            // Column sums: every lat-long texel's overlaps add up to its exact solid angle.
            for j in 0..2 * h * h {
                let total: f64 = filter.overlaps[filter.starts[j]..filter.starts[j + 1]].iter().map(|o| o.weight).sum();
                let exact = crate::envmap::row_solid_angle(2 * h, h, j / (2 * h));
                assert!((total / exact - 1.0).abs() < 1e-12, "h={h} R={r} texel {j}: {total} vs {exact}");
            }
        }
    }

    #[test]
    fn uniform_map_gives_uniform_cube() {
        for (h, r) in [(8, 4), (32, 4), (16, 16), (64, 8)] {
            let mut image = RgbImage::new(2 * h, h);
            image.pixels.iter_mut().for_each(|p| *p = [0.5, 1.0, 2.0]);
            let map = LatLongMap { image };
            let cube = CubeMap::from_latlong(&map, r);
            for p in &cube.texels {
                for c in 0..3 {
                    assert!((p[c] / map.image.pixels[0][c] - 1.0).abs() < 1e-6, "h={h} R={r}: {p:?}");
                }
            }
        }
    }

    #[test]
    fn a_small_sun_keeps_its_energy() {
        let (w, h, r) = (64, 32, 8);
        let filter = LatLongToCube::new(w, h, r);
        // Texels at the pole, at the seam, near a cube corner, on a face centre, the equator.
        for (x, y) in [(0, 0), (63, 31), (0, 16), (8, 9), (16, 16), (40, 5), (23, 27)] {
            let mut image = RgbImage::new(w, h);
            image.set(x, y, [1.0e4, 1.0, 3.0]);
            let map = LatLongMap { image };
            assert_energy_kept(&map, &filter.apply(&map), &format!("sun at ({x}, {y})"));
        }
    }

    #[test]
    fn random_maps_keep_their_energy() {
        let mut state = 0x9e3779b97f4a7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f32 / (1u64 << 53) as f32
        };
        for (h, r) in [(16, 4), (32, 16), (8, 32)] {
            let mut image = RgbImage::new(2 * h, h);
            image.pixels.iter_mut().for_each(|p| *p = [next(), next() * 10.0, next().powi(8)]);
            let map = LatLongMap { image };
            assert_energy_kept(&map, &CubeMap::from_latlong(&map, r), &format!("h={h} R={r}"));
        }
    }

    #[test]
    fn box_filter_matches_brute_force_texel_averages() {
        // Independent truth: the solid-angle average of the piecewise-constant map over each
        // cube texel by a fine midpoint rule in face coordinates.
        let (w, h, r) = (32, 16, 4);
        let mut image = RgbImage::new(w, h);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            *p = [((i * 7919) % 13) as f32, 1.0, 0.0];
        }
        let map = LatLongMap { image };
        let cube = CubeMap::from_latlong(&map, r);
        let n = 400;
        for i in 0..6 * r * r {
            let texel = CubeMapTexel::from_index(i, r);
            let (mut sum, mut area) = (0.0, 0.0);
            for a in 0..n {
                for b in 0..n {
                    let (fs, ft) = ((a as f64 + 0.5) / n as f64, (b as f64 + 0.5) / n as f64);
                    let d = face_direction(
                        texel.face,
                        (texel.col as f64 + fs) / r as f64,
                        (texel.row as f64 + ft) / r as f64,
                    );
                    let jacobian = d.length().powi(-3);
                    sum += map.radiance_nearest(d)[0] as f64 * jacobian;
                    area += jacobian;
                }
            }
            let truth = sum / area;
            // The midpoint rule's own error at the map's edges is ~1/n of the contrast (12).
            assert!((cube.texels[i][0] as f64 - truth).abs() < 0.03, "{texel:?}: {} vs {truth}", cube.texels[i][0]);
        }
    }

    #[test]
    fn upper_hemisphere_fills_the_upper_half_of_the_side_faces() {
        let (w, h, r) = (64, 32, 8);
        let mut image = RgbImage::new(w, h);
        for y in 0..h / 2 {
            for x in 0..w {
                image.set(x, y, [1.0; 3]);
            }
        }
        let cube = CubeMap::from_latlong(&LatLongMap { image }, r);
        for i in 0..6 * r * r {
            let t = CubeMapTexel::from_index(i, r);
            let up = match t.face {
                CubeFace::PosY => true,
                CubeFace::NegY => false,
                _ => t.row < r / 2,
            };
            assert_eq!(cube.texels[i][0], if up { 1.0 } else { 0.0 }, "{t:?}");
        }
    }

    #[test]
    fn write_read_round_trip_and_shape_check() {
        let dir = std::env::temp_dir().join(format!("relume-cubemap-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let r = 4;
        let cube = CubeMap { resolution: r, texels: (0..6 * r * r).map(|i| [i as f32, -0.5, 1.0]).collect() };
        let path = dir.join("cube.exr");
        cube.write(&path).unwrap();
        assert_eq!(CubeMap::read(&path).unwrap(), cube);
        for (w, h) in [(4, 4), (3, 18), (4, 25)] {
            let path = dir.join(format!("bad_{w}x{h}.exr"));
            crate::image::write_exr(&path, &RgbImage::new(w, h)).unwrap();
            let err = CubeMap::read(&path).unwrap_err().to_string();
            assert!(err.contains(&format!("bad_{w}x{h}.exr")) && err.contains(&format!("{w}×{h}")), "{err}");
        }
    }

    #[test]
    fn cube_image_stacks_faces_in_order() {
        let r = 2;
        let texels: Vec<[f32; 3]> = (0..24).map(|i| [i as f32, 0.0, 0.0]).collect();
        let cube = CubeMap { resolution: r, texels };
        let img = cube.to_image();
        assert_eq!((img.width, img.height), (2, 12));
        // Face −Y (3), row 1, col 0 is pixel (0, 3·2 + 1).
        let t = CubeMapTexel { face: CubeFace::NegY, row: 1, col: 0 };
        assert_eq!(img.get(0, 7), cube.texel(t));
    }
}
