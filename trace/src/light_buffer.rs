//! # Light buffer: shadow rays toward one point light, answered by direction cells
//!
//! Haines & Greenberg, "The light buffer: a shadow-testing accelerator" (IEEE CG&A 6(9), 1986).
//! Around the light sits a direction cube (six faces of R × R cells); every cell lists the
//! triangles whose central projection from the light overlaps it, sorted by their nearest
//! distance to the light. A shadow ray from a point toward the light runs along one direction
//! seen from the light, so only the triangles of that direction's cell can block it, and only
//! those nearer the light than the point: the walk down the sorted list stops at the first
//! triangle farther away (their §3, "the light buffer"; the list order is their depth sort).
//! Per frame and light the buffer is rebuilt (the lights move): clip each triangle to the six
//! face frusta, project, and rasterise conservatively, in parallel over triangles.
//!
//! ## Same answers as the BVH
//!
//! A query casts exactly the ray of [`crate::lights::shadowed`]: origin `o` (the caller's
//! robust [`crate::SurfacePoint::ray_origin`]), direction `light − o` in f32, t in (0, 1), and
//! tests candidates with the Möller–Trumbore test that [`crate::SceneAccel::occluded`] uses
//! (obvhs' `RtTriangle::intersect`, with the interval made open at both ends as the accel's).
//! So it agrees with the BVH whenever the cell's list holds every triangle the f32 test can
//! accept on that ray. The rasterisation makes sure of that with a margin:
//!
//! - The f32 ray leaves the exact line from the light through `o`: its direction is rounded
//!   (relative error ~ε), so at distance r from the light it has strayed ~ε·|o − light|/r in
//!   angle; and the f32 triangle test accepts rays passing within a few ulps of the scene's
//!   coordinates of the triangle. Both are bounded by `slack / r` with
//!   `slack = 64 ε · max |coordinate|` (scene and light), and r is at least the triangle's
//!   nearest distance d to the light. Each triangle is rasterised dilated by 4 · slack / d in
//!   the face's tangent coordinates (the gnomonic map stretches angles by at most 3 inside a
//!   face), plus a thousandth of a cell, and its frustum clip is dilated by as much, so a
//!   triangle near a seam between faces lands on both.
//! - Its sort key is d − slack, and a query's reach is |o − light| (1 + 10⁻⁶), so a triangle
//!   the f32 test accepts short of the light is never cut off by the early exit.
//! - A triangle that (nearly) touches the light, d ≤ 4 · slack, is listed in every cell.
//!
//! What can still differ is a floating-point tie: a ray grazing a triangle within ~1° of its
//! plane, where the test's error grows as 1/sin(angle) beyond the margin (the BVH's box test
//! can likewise reject what the triangle test would accept). Such a ray passes within a few
//! ulps of the triangle's edge, so either answer is right.
//!
//! ```
//! # use formats::scene::Scene;
//! # use glam::Vec3;
//! # use trace::light_buffer::{LightBuffer, Occluders};
//! # let scene = Scene::from_triangles("quad".into(),
//! #     vec![Vec3::new(-1.0, 1.0, -1.0), Vec3::new(1.0, 1.0, -1.0), Vec3::new(0.0, 1.0, 1.0)],
//! #     Vec::new(), vec![[0.5; 3]; 3], vec![[0, 1, 2]]).unwrap();
//! let occluders = Occluders::new(&scene); // once per scene
//! let buffer = LightBuffer::build(&occluders, Vec3::new(0.0, 2.0, 0.0), 64); // per light and frame
//! assert!(buffer.occluded(Vec3::ZERO)); // the triangle at y = 1 lies between
//! assert!(!buffer.occluded(Vec3::new(5.0, 0.0, 0.0)));
//! ```

use formats::scene::Scene;
use glam::{DVec3, Vec3, Vec3A};
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use rayon::prelude::*;

/// Cells per face side used by callers without a reason to pick another (6 × 64² cells).
pub const DEFAULT_RESOLUTION: usize = 64;

/// The scene's triangles, prepared once for light buffers at any light position: the f32
/// triangles of the shadow-ray test (built as [`crate::SceneAccel`] builds its own) and their
/// corners in f64 for the rasterisation.
pub struct Occluders {
    triangles: Vec<RtTriangle>,
    corners: Vec<[DVec3; 3]>,
    /// Largest |coordinate| of any vertex.
    extent: f64,
}

impl Occluders {
    pub fn new(scene: &Scene) -> Occluders {
        let corners: Vec<[Vec3; 3]> = scene.triangles.iter().map(|t| t.map(|v| scene.positions[v as usize])).collect();
        Occluders::from_corners(&corners, &scene.positions)
    }

    /// The occluders of triangles given by their corners (in `Scene::triangles` order), the
    /// scene's vertices `positions` bounding the coordinates.
    pub(crate) fn from_corners(corners: &[[Vec3; 3]], positions: &[Vec3]) -> Occluders {
        let triangles = corners
            .iter()
            .map(|&[v0, v1, v2]| RtTriangle::from(&Triangle { v0: v0.into(), v1: v1.into(), v2: v2.into() }))
            .collect();
        let extent = positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
        Occluders {
            triangles,
            corners: corners.iter().map(|c| c.map(Vec3::as_dvec3)).collect(),
            extent: f64::from(extent),
        }
    }

    /// Number of triangles (indices into `Scene::triangles`).
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }
}

/// One candidate in a cell: a triangle and a lower bound on its distance to the light.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    near: f32,
    triangle: u32,
}

/// The light buffer of one point light (see the module docs).
pub struct LightBuffer<'a> {
    occluders: &'a Occluders,
    light: Vec3,
    resolution: usize,
    /// Cell c lists `candidates[cell_start[c]..cell_start[c + 1]]`, nearest first.
    cell_start: Vec<u32>,
    candidates: Vec<Candidate>,
}

/// t ∈ (0, 1) as the accel's test has it (obvhs' test keeps both ends).
const T_MIN: f32 = f32::from_bits(1);
const T_MAX: f32 = 1.0f32.next_down();
/// Relative slack on a query's reach |o − light|, far above its f32 rounding.
const REACH_SLACK: f32 = 1e-6;
/// Extra dilation, in cells, for rays grazing a triangle (see the module docs).
const GRAZING_CELLS: f64 = 1e-3;

impl<'a> LightBuffer<'a> {
    /// Builds the buffer of a light at `light` (the shadow rays' f32 target, as
    /// [`crate::lights::light_target`] gives it) with `resolution`² cells per cube face, in
    /// parallel on the current rayon pool.
    pub fn build(occluders: &'a Occluders, light: Vec3, resolution: usize) -> LightBuffer<'a> {
        assert!(resolution > 0 && 6 * resolution * resolution < u32::MAX as usize, "resolution {resolution}");
        let centre = light.as_dvec3();
        let slack = 64.0 * f64::from(f32::EPSILON) * occluders.extent.max(f64::from(light.abs().max_element()));
        // Triangles nearest first (ties by index: deterministic), each with its sort key.
        let mut order: Vec<Candidate> = occluders
            .corners
            .par_iter()
            .enumerate()
            .with_min_len(512)
            .map(|(i, c)| {
                let d = distance_to_triangle(centre, c) - slack;
                Candidate { near: round_down(d), triangle: i as u32 }
            })
            .collect();
        order.par_sort_unstable_by(|a, b| a.near.total_cmp(&b.near).then(a.triangle.cmp(&b.triangle)));
        // The cells of every triangle, in that order (chunks in parallel, order kept).
        let raster = Rasteriser { centre, resolution, slack };
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = order
            .par_chunks(256)
            .map(|chunk| {
                let (mut cells, mut ends) = (Vec::new(), Vec::with_capacity(chunk.len()));
                for c in chunk {
                    raster.cells(&occluders.corners[c.triangle as usize], f64::from(c.near) + slack, &mut cells);
                    ends.push(cells.len() as u32);
                }
                (cells, ends)
            })
            .collect();
        // Counting sort by cell; filling in triangle order keeps every list sorted.
        let n_cells = 6 * resolution * resolution;
        let mut cell_start = vec![0u32; n_cells + 1];
        for (cells, _) in &chunks {
            for &c in cells {
                cell_start[c as usize + 1] += 1;
            }
        }
        for c in 0..n_cells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut candidates = vec![Candidate { near: 0.0, triangle: 0 }; cell_start[n_cells] as usize];
        let mut rank = 0;
        for (cells, ends) in &chunks {
            let mut begin = 0;
            for &end in ends {
                for &c in &cells[begin..end as usize] {
                    candidates[fill[c as usize] as usize] = order[rank];
                    fill[c as usize] += 1;
                }
                begin = end as usize;
                rank += 1;
            }
        }
        LightBuffer { occluders, light, resolution, cell_start, candidates }
    }

    /// `true` when the segment from `origin` to the light is blocked: the answer of
    /// [`crate::SceneAccel::occluded`]`(origin, light − origin, 1)`.
    #[inline]
    pub fn occluded(&self, origin: Vec3) -> bool {
        let to_origin = origin - self.light;
        let reach = to_origin.length() * (1.0 + REACH_SLACK);
        let cell = self.cell_of(to_origin);
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(-to_origin), T_MIN, T_MAX);
        let list = &self.candidates[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize];
        for c in list {
            if c.near > reach {
                break;
            }
            if self.occluders.triangles[c.triangle as usize].intersect(&ray) < f32::INFINITY {
                return true;
            }
        }
        false
    }

    /// `true` when the ray from the buffer's centre along `dir` is blocked for t in
    /// (0, t_max): the answer of [`crate::SceneAccel::occluded`]`(centre, dir, t_max)`, for rays
    /// that share their origin (every gather from one receiver; `SceneAccel::shared_origin`).
    /// The ray starts at the centre exactly, so its direction has no rounding to cover: the
    /// rasterisation's slack for the f32 triangle test is the whole margin.
    #[inline]
    pub fn occluded_from_centre(&self, dir: Vec3, t_max: f32) -> bool {
        let reach = dir.length() * t_max * (1.0 + REACH_SLACK);
        let cell = self.cell_of(dir);
        let ray = Ray::new(Vec3A::from(self.light), Vec3A::from(dir), 0.0, t_max);
        let list = &self.candidates[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize];
        for c in list {
            if c.near > reach {
                break;
            }
            if crate::triangle::intersect_triangle(&self.occluders.triangles[c.triangle as usize], &ray).0 < t_max {
                return true;
            }
        }
        false
    }

    /// The light position this buffer answers for.
    pub fn light(&self) -> Vec3 {
        self.light
    }

    /// Cells per face side.
    pub fn resolution(&self) -> usize {
        self.resolution
    }

    /// Total (cell, triangle) entries: the buffer's size, for statistics.
    pub fn entries(&self) -> usize {
        self.candidates.len()
    }

    /// Index of the cell holding direction `d` (from the light): the face of its largest
    /// component (ties to x, then y), then tangent coordinates d_b / |d_a|, d_c / |d_a| in
    /// [−1, 1] on R cells each, (a, b, c) cyclic.
    #[inline]
    fn cell_of(&self, d: Vec3) -> usize {
        let a = d.abs();
        let (face, major, u, v) = if a.x >= a.y && a.x >= a.z {
            (usize::from(d.x < 0.0), a.x, d.y, d.z)
        } else if a.y >= a.z {
            (2 + usize::from(d.y < 0.0), a.y, d.z, d.x)
        } else {
            (4 + usize::from(d.z < 0.0), a.z, d.x, d.y)
        };
        let r = self.resolution;
        let half = 0.5 * r as f32;
        // Casts saturate (NaN for d = 0 goes to cell 0; any cell answers a zero-length ray).
        let i = (((u / major + 1.0) * half) as usize).min(r - 1);
        let j = (((v / major + 1.0) * half) as usize).min(r - 1);
        (face * r + j) * r + i
    }
}

/// ⌊v⌋ of v clamped to [lo, hi] (integers within ±2⁵²), by truncation: `f64::floor` is a
/// libm call on the baseline x86-64 target (no SSE4.1 `roundsd`).
fn floor_in(v: f64, lo: f64, hi: f64) -> f64 {
    let v = v.clamp(lo, hi);
    let t = v as i64 as f64;
    if t > v {
        t - 1.0
    } else {
        t
    }
}

/// ⌈v⌉ of v clamped to [lo, hi], as [`floor_in`].
fn ceil_in(v: f64, lo: f64, hi: f64) -> f64 {
    -floor_in(-v, -hi, -lo)
}

/// `x` as f32, rounded toward −∞.
fn round_down(x: f64) -> f32 {
    let y = x as f32;
    if f64::from(y) > x {
        y.next_down()
    } else {
        y
    }
}

/// Conservative rasterisation of triangles onto the direction cube around `centre`.
struct Rasteriser {
    centre: DVec3,
    resolution: usize,
    slack: f64,
}

/// A convex polygon of a triangle clipped by up to four planes (≤ 7 corners).
#[derive(Clone, Copy)]
struct Polygon {
    corners: [DVec3; 8],
    len: usize,
}

impl Polygon {
    /// Sutherland–Hodgman: the part where `plane · p ≥ 0` (a plane through the light).
    fn clip(&self, plane: DVec3) -> Polygon {
        let mut out = Polygon { corners: [DVec3::ZERO; 8], len: 0 };
        for k in 0..self.len {
            let (p, q) = (self.corners[k], self.corners[(k + 1) % self.len]);
            let (dp, dq) = (plane.dot(p), plane.dot(q));
            if dp >= 0.0 {
                out.corners[out.len] = p;
                out.len += 1;
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                out.corners[out.len] = p + (q - p) * (dp / (dp - dq));
                out.len += 1;
            }
        }
        out
    }
}

impl Rasteriser {
    /// Appends the cells whose directions the triangle `corners` (nearest distance `near` to
    /// the light) may block, dilated as the module docs explain.
    fn cells(&self, corners: &[DVec3; 3], near: f64, out: &mut Vec<u32>) {
        let r = self.resolution;
        if near <= 4.0 * self.slack {
            out.extend(0..(6 * r * r) as u32);
            return;
        }
        let dilation = 4.0 * self.slack / near + GRAZING_CELLS * 2.0 / r as f64;
        let rel = corners.map(|p| p - self.centre);
        // Common case first: all corners on one face, clear of its seams by the dilation; then
        // the whole triangle is (its corners' margin to the seam planes is concave), and it
        // lies on no other face's dilated frustum.
        let face_of = |p: DVec3| {
            let a = p.abs();
            let axis = if a.x >= a.y && a.x >= a.z {
                0
            } else if a.y >= a.z {
                1
            } else {
                2
            };
            let clear =
                (1.0 + dilation) * a[(axis + 1) % 3] < a[axis] && (1.0 + dilation) * a[(axis + 2) % 3] < a[axis];
            clear.then_some(2 * axis + usize::from(p[axis] < 0.0))
        };
        if let [Some(f0), Some(f1), Some(f2)] = rel.map(face_of) {
            if f0 == f1 && f1 == f2 {
                let mut poly = Polygon { corners: [DVec3::ZERO; 8], len: 3 };
                poly.corners[..3].copy_from_slice(&rel);
                let sign = if f0 % 2 == 0 { 1.0 } else { -1.0 };
                self.face_cells(f0, &poly, f0 / 2, sign, dilation, out);
                return;
            }
        }
        let triangle = Polygon {
            corners: [rel[0], rel[1], rel[2], DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO],
            len: 3,
        };
        for face in 0..6 {
            let (a, sign) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
            let (b, c) = ((a + 1) % 3, (a + 2) % 3);
            // The face's frustum |p_b|, |p_c| ≤ (1 + dilation) · sign · p_a, as four planes
            // through the light. Clip only by the planes that cut the triangle: most
            // triangles lie wholly inside or outside a face's frustum.
            let mut poly = triangle;
            let mut outside = false;
            for (k, side) in [(b, 1.0), (b, -1.0), (c, 1.0), (c, -1.0)] {
                let mut plane = DVec3::ZERO;
                plane[a] = sign * (1.0 + dilation);
                plane[k] = -side;
                let inside = triangle.corners[..3].iter().filter(|p| plane.dot(**p) >= 0.0).count();
                if inside == 0 {
                    outside = true;
                    break;
                }
                if inside < 3 {
                    poly = poly.clip(plane);
                }
            }
            if outside || poly.len == 0 {
                continue;
            }
            self.face_cells(face, &poly, a, sign, dilation, out);
        }
    }

    /// Cells of one face overlapping the projection of `poly` (inside the face's frustum)
    /// dilated by `dilation` tangent units: its bounding box, then a separating-axis test of
    /// the cells against the polygon's edge normals (exact for convex shapes), solved per row.
    fn face_cells(&self, face: usize, poly: &Polygon, a: usize, sign: f64, dilation: f64, out: &mut Vec<u32>) {
        let r = self.resolution;
        let half = 0.5 * r as f64;
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        // Corners in cell units: x = (u + 1) R/2, u = p_b / (sign p_a).
        let mut pts = [(0.0f64, 0.0f64); 8];
        for (k, p) in poly.corners[..poly.len].iter().enumerate() {
            let major = sign * p[a];
            pts[k] = ((p[b] / major + 1.0) * half, (p[c] / major + 1.0) * half);
        }
        let pts = &pts[..poly.len];
        let margin = dilation * half;
        let cell_range = |lo: f64, hi: f64| {
            let first = floor_in(lo - margin, 0.0, (r - 1) as f64) as usize;
            let last = floor_in(hi + margin, 0.0, (r - 1) as f64) as usize;
            (first, last)
        };
        let (x0, x1) = cell_range(
            pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
            pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
        );
        let (y0, y1) = cell_range(
            pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min),
            pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max),
        );
        // Per edge normal n: the polygon's extent [lo, hi] along n, dilated by margin · |n|₁.
        let mut axes = [((0.0, 0.0), 0.0, 0.0); 8];
        for k in 0..pts.len() {
            let (p, q) = (pts[k], pts[(k + 1) % pts.len()]);
            let n = (q.1 - p.1, p.0 - q.0);
            let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                let d = n.0 * s.0 + n.1 * s.1;
                (lo.min(d), hi.max(d))
            });
            let grow = margin * (n.0.abs() + n.1.abs());
            axes[k] = (n, lo - grow, hi + grow);
        }
        let axes = &axes[..pts.len()];
        // Row by row, the cells (x, y) passing every axis test, an interval in x: with the
        // cell's centre (x + ½, y + ½) and half-extent e = (|n₀| + |n₁|)/2 along n, the test
        // lo − e ≤ n₀ (x + ½) + n₁ (y + ½) ≤ hi + e bounds x on one side or the other.
        for y in y0..=y1 {
            let (mut first, mut last) = (x0 as f64, x1 as f64);
            for &(n, lo, hi) in axes {
                let e = 0.5 * (n.0.abs() + n.1.abs());
                let row = n.1 * (y as f64 + 0.5);
                let (min, max) = (lo - e - row, hi + e - row);
                if n.0 == 0.0 {
                    if min > 0.0 || max < 0.0 {
                        first = f64::INFINITY;
                    }
                    continue;
                }
                let (a, b) = (min / n.0 - 0.5, max / n.0 - 0.5);
                let (a, b) = if n.0 > 0.0 { (a, b) } else { (b, a) };
                // One part in 10⁹ of a cell outward: the division's rounding cannot drop a cell.
                first = first.max(ceil_in(a - 1e-9 * (1.0 + a.abs()), x0 as f64, x1 as f64 + 1.0));
                last = last.min(floor_in(b + 1e-9 * (1.0 + b.abs()), x0 as f64 - 1.0, x1 as f64));
            }
            if first <= last {
                let row = ((face * r + y) * r) as u32;
                out.extend(row + first as u32..=row + last as u32);
            }
        }
    }
}

/// Distance from `p` to the triangle `t` (closest point by Voronoi regions: Ericson,
/// "Real-Time Collision Detection", §5.1.5).
fn distance_to_triangle(p: DVec3, t: &[DVec3; 3]) -> f64 {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + v * ab)).length();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + w * ac)).length();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + w * (c - b))).length();
    }
    let denom = va + vb + vc;
    if denom.abs() <= f64::MIN_POSITIVE {
        // Degenerate (zero-area) triangle: its nearest corner or edge point was found above
        // unless it is a point; the corners bound it.
        return ap.length().min(bp.length()).min(cp.length());
    }
    let (v, w) = (vb / denom, vc / denom);
    (p - (a + ab * v + ac * w)).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_to_triangle_matches_regions() {
        let t = [DVec3::ZERO, DVec3::X, DVec3::Y];
        // Above the interior, beyond a corner, beyond an edge, beyond the hypotenuse.
        assert!((distance_to_triangle(DVec3::new(0.2, 0.2, 3.0), &t) - 3.0).abs() < 1e-12);
        assert!((distance_to_triangle(DVec3::new(-1.0, -1.0, 0.0), &t) - 2f64.sqrt()).abs() < 1e-12);
        assert!((distance_to_triangle(DVec3::new(0.5, -2.0, 0.0), &t) - 2.0).abs() < 1e-12);
        assert!((distance_to_triangle(DVec3::new(1.0, 1.0, 0.0), &t) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((distance_to_triangle(DVec3::new(2.0, 0.0, 0.0), &t) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn floor_and_ceil_by_truncation() {
        for v in [-3.5, -1.0, -0.25, 0.0, 0.25, 1.0, 2.999, 7.5, 1e3] {
            assert_eq!(floor_in(v, -10.0, 10.0), v.clamp(-10.0, 10.0).floor(), "{v}");
            assert_eq!(ceil_in(v, -10.0, 10.0), v.clamp(-10.0, 10.0).ceil(), "{v}");
        }
    }

    #[test]
    fn round_down_never_rounds_up() {
        for x in [0.1f64, 1.0 / 3.0, -0.7, 1e-30, 123456.789] {
            assert!(f64::from(round_down(x)) <= x);
        }
    }
}
