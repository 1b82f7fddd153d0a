//! The transfer kernel: how much a gather sample's diffuse emission lights a receiver point.
//!
//! A gather g stands for its stratum, a patch of area A = (total area)/N ([`crate::gathers`]),
//! that emits radiance B_g uniformly (Lambertian). A diffuse receiver x (albedo ρ) then leaves
//! with radiance ρ · F(x → patch) · B_g, F the point-to-patch form factor
//! 1/π ∫ cos θₓ cos θ_y / r² V dA(y). The matrices store F with visibility and **without** the
//! receiver's albedo (relight multiplies by it), so a row of a closed room sums to 1.
//!
//! ## An unbiased, bounded kernel
//! The gather is a random point of its stratum, distributed as Σ_t w_t · uniform(t) over the
//! stratum's triangles ([`PatchPiece`]), so the point form A cos θₓ cos θ_g / (π r²) · V is an
//! *unbiased* estimate of the stratum's form factor (Monte Carlo with one stratified sample).
//! But it is unbounded as r → 0: at creases and contacts one gather's weight can exceed 1.
//! Bounding it by a regularised form such as the point-to-disk A cos cos / (π r² + A) (exact
//! only on a parallel disk's axis) biases every entry low by the factor πr²/(πr² + A): on the
//! Cornell box the rows summed to 0.932, 0.967 and 0.984 of the true visible form factor at
//! 1024, 4096 and 16384 gathers, a loss that compounds with every bounce. Instead:
//!
//! - **near** (any piece of the stratum within [`NEAR_FIELD_REACH`] · √A of x): the entry is the
//!   point form's expectation over the gather's position, Σ_t w_t F(x → t), each triangle's
//!   exact form factor ([`point_to_triangle`]: Lambert's formula on its part above x's
//!   tangent plane) times the gather point's visibility;
//! - **far**: the point form, then at most 1/(π c²) (c = [`NEAR_FIELD_REACH`]).
//!
//! Which applies depends only on the stratum, not on where in it the gather landed, so the
//! estimate stays unbiased; the near field is exact up to the radiosity assumption (B constant
//! over a stratum) and visibility sampled at one point. The far-field bound holds because the
//! gather lies on one of its pieces, so it is more than c · √A away. The Cornell rows now sum
//! to 0.994, 0.999 and 0.9995 of the truth at 1024, 4096 and 16384 gathers, and the relit
//! indirect mean at 4096 gathers (no compression, exact bounce series) went from 0.95 to 1.00
//! of Mitsuba's. The unit tests check the near field against brute force and
//! `tests/energy.rs` the row sums of a closed box against 1. The cost is a few Lambert
//! evaluations for the handful of strata within c · √A, next to one visibility ray per gather.
//!
//! Visibility: one segment between the two points, each end offset off its surface
//! ([`trace::SurfacePoint::ray_origin`]) and the far end pulled back by [`SHADOW_EPSILON`], so
//! neither point's own triangle occludes.

use crate::gathers::{Gathers, PatchPiece};
use glam::{DVec3, Vec3};
use trace::{SceneAccel, SurfacePoint};

/// Strata with a piece within this many √A (A the area per gather) of the receiver are
/// integrated exactly; beyond it a far-field entry is at most 1/(π · 2²) ≈ 0.08.
pub const NEAR_FIELD_REACH: f64 = 2.0;

/// The point form A cos θₓ cos θ_g / (π r²) (cosines clamped at 0).
pub fn point_form_factor(area: f64, cos_receiver: f64, cos_gather: f64, distance_squared: f64) -> f64 {
    if cos_receiver <= 0.0 || cos_gather <= 0.0 {
        return 0.0;
    }
    area * cos_receiver * cos_gather / (std::f64::consts::PI * distance_squared)
}

/// `true` when a piece of the stratum lies within `reach` of `x`.
pub fn is_near(x: DVec3, pieces: &[PatchPiece], reach: f64) -> bool {
    pieces.iter().any(|p| x.distance_squared(p.centre) < (p.radius + reach).powi(2))
}

/// The expectation over the gather's position of the point form: Σ_t w_t F(x → t), the exact
/// form factor from x (unit normal `n`) to the stratum's pieces, unshadowed.
pub fn patch_form_factor(x: DVec3, n: DVec3, pieces: &[PatchPiece]) -> f64 {
    pieces.iter().map(|p| p.weight * point_to_triangle(x, n, p)).sum()
}

/// Exact form factor from a differential area at `x` (unit normal `n`) to a one-sided triangle:
/// zero when x is not in front of it, else Lambert's formula ([`point_to_polygon`]) on the
/// part above x's tangent plane (Sutherland–Hodgman against that one plane).
pub fn point_to_triangle(x: DVec3, n: DVec3, piece: &PatchPiece) -> f64 {
    if piece.normal.dot(x - piece.vertices[0]) <= 0.0 {
        return 0.0;
    }
    let height = piece.vertices.map(|v| n.dot(v - x));
    if height.iter().all(|&h| h <= 0.0) {
        return 0.0;
    }
    let mut clipped = [DVec3::ZERO; 4];
    let mut len = 0;
    for i in 0..3 {
        let (j, a, b) = ((i + 1) % 3, piece.vertices[i], piece.vertices[(i + 1) % 3]);
        if height[i] > 0.0 {
            clipped[len] = a;
            len += 1;
        }
        if (height[i] > 0.0) != (height[j] > 0.0) {
            clipped[len] = a + (b - a) * (height[i] / (height[i] - height[j]));
            len += 1;
        }
    }
    point_to_polygon(x, n, &clipped[..len])
}

/// Unshadowed point-form kernel from `gather` (a patch of `area`) to `receiver`, and the unit
/// direction from the receiver to the gather; `None` when either faces away (or the points
/// coincide).
pub fn unshadowed(receiver: &SurfacePoint, gather: &SurfacePoint, area: f64) -> Option<(f64, Vec3)> {
    let (r2, dir) = direction(receiver, gather)?;
    let cos_r = f64::from(receiver.shading_normal.dot(dir));
    let cos_g = -f64::from(gather.shading_normal.dot(dir));
    let f = point_form_factor(area, cos_r, cos_g, r2);
    (f > 0.0).then_some((f, dir))
}

/// Squared distance and unit direction from the receiver to the gather (`None` if they coincide).
fn direction(receiver: &SurfacePoint, gather: &SurfacePoint) -> Option<(f64, Vec3)> {
    let d = gather.position - receiver.position;
    let r2 = f64::from(d.length_squared());
    (r2 > 0.0).then(|| (r2, d / (r2.sqrt() as f32)))
}

/// The segment's end stops this fraction short of the gather (pbrt-v4's `ShadowEpsilon` in
/// `SpawnRayTo`): an offset origin can have no height over a surface whose coordinate along
/// its normal is exactly 0 (a zero error bound), so the far end may sit on the gather's own
/// triangle and would hit it at t ≈ 1.
const SHADOW_EPSILON: f32 = 1e-4;

/// The segment from the receiver to the gather: its origin (the receiver's, offset to the side
/// of `dir`) and the vector to the gather's offset point, traced for t < 1 − [`SHADOW_EPSILON`].
fn segment(receiver: &SurfacePoint, gather: &SurfacePoint, dir: Vec3) -> (Vec3, Vec3) {
    let origin = receiver.ray_origin(dir);
    (origin, gather.ray_origin(-dir) - origin)
}

/// What gather g gives a receiver before visibility: the unshadowed kernel `f` (> 0) and the
/// unit direction to the gather, or `None` where no segment is needed (a receiver on the gather
/// itself, K's diagonal, has nothing in between).
fn unoccluded(receiver: &SurfacePoint, gathers: &Gathers, g: usize) -> Option<(f64, Option<Vec3>)> {
    let gather = &gathers.points[g];
    let pieces = gathers.patch(g);
    let x = receiver.position.as_dvec3();
    let reach = NEAR_FIELD_REACH * gathers.area.sqrt();
    let (centre, radius) = gathers.patch_bound(g);
    if x.distance(centre) <= (radius + reach) * (1.0 + 1e-9) && is_near(x, pieces, reach) {
        let f = patch_form_factor(x, receiver.shading_normal.as_dvec3(), pieces);
        return (f > 0.0).then(|| (f, direction(receiver, gather).map(|(_, dir)| dir)));
    }
    unshadowed(receiver, gather, gathers.area).map(|(f, dir)| (f, Some(dir)))
}

/// Adds `weight ×` the shadowed kernel from every gather to `receiver` into `row` (one entry
/// per gather, in gather order; see the module docs).
///
/// The row's segments that leave the receiver's front side all start at one origin: they are
/// collected and answered in one [`trace::accel::SharedOrigin::occluded_batch`] (the same
/// answers as the BVH's per-ray queries, traced in direction-coherent packets); the few others
/// (a receiver whose shading and geometric normals disagree) are traced one by one.
pub fn accumulate_row(accel: &SceneAccel, receiver: &SurfacePoint, gathers: &Gathers, weight: f64, row: &mut [f64]) {
    let front = receiver.ray_origin(receiver.geometric_normal);
    let shared = accel.shared_origin(front, row.len());
    // (gather, kernel) of the entries waiting for the batch, and their segments.
    let mut waiting: Vec<(usize, f64)> = Vec::new();
    let mut segments: Vec<(Vec3, f32)> = Vec::new();
    for (g, value) in row.iter_mut().enumerate() {
        let Some((f, dir)) = unoccluded(receiver, gathers, g) else { continue };
        let Some(dir) = dir else {
            *value += weight * f;
            continue;
        };
        let (origin, to_gather) = segment(receiver, &gathers.points[g], dir);
        if origin == shared.origin() {
            waiting.push((g, f));
            segments.push((to_gather, 1.0 - SHADOW_EPSILON));
        } else if !accel.occluded(origin, to_gather, 1.0 - SHADOW_EPSILON) {
            *value += weight * f;
        }
    }
    let mut blocked = vec![false; segments.len()];
    shared.occluded_batch(&segments, &mut blocked);
    for (&(g, f), blocked) in waiting.iter().zip(blocked) {
        if !blocked {
            row[g] += weight * f;
        }
    }
}

/// Exact form factor from a differential area at `x` (unit normal `n`) to a planar polygon
/// (Lambert 1760; e.g. Baum, Rushmeier & Winget 1989, eq. 3):
///
/// ```text
///   F = 1/(2π) Σᵢ γᵢ · n · (Rᵢ × Rᵢ₊₁)/|Rᵢ × Rᵢ₊₁|,   Rᵢ = vᵢ − x, γᵢ = ∠(Rᵢ, Rᵢ₊₁)
/// ```
///
/// for a polygon wholly above x's tangent plane (no clipping), either winding. The reference
/// the kernel's bias is measured against.
pub fn point_to_polygon(x: DVec3, n: DVec3, vertices: &[DVec3]) -> f64 {
    let mut sum = 0.0;
    for (i, &a) in vertices.iter().enumerate() {
        let b = vertices[(i + 1) % vertices.len()];
        let (ra, rb) = (a - x, b - x);
        let cross = ra.cross(rb);
        let len = cross.length();
        if len == 0.0 {
            continue;
        }
        let gamma = ra.normalize().dot(rb.normalize()).clamp(-1.0, 1.0).acos();
        sum += gamma * n.dot(cross / len);
    }
    (sum / (2.0 * std::f64::consts::PI)).abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn lambert_polygon_formula_matches_known_values() {
        // Receiver under the centre of a parallel square of side 2 at height 1: the classic
        // closed form for a parallel rectangle corner, times four.
        let square = |h: f64, half: f64| {
            vec![
                DVec3::new(-half, -half, h),
                DVec3::new(half, -half, h),
                DVec3::new(half, half, h),
                DVec3::new(-half, half, h),
            ]
        };
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &square(1.0, 1.0));
        // Corner of an a×b rectangle at height c (X = a/c, Y = b/c):
        // F = 1/(2π) [X/√(1+X²) atan(Y/√(1+X²)) + Y/√(1+Y²) atan(X/√(1+Y²))].
        let corner = |x: f64, y: f64| {
            (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
                + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan())
                / (2.0 * PI)
        };
        assert!((f - 4.0 * corner(1.0, 1.0)).abs() < 1e-12, "{f}");
        // An infinite plane above is the whole hemisphere.
        let huge = point_to_polygon(DVec3::ZERO, DVec3::Z, &square(1.0, 1e7));
        assert!((huge - 1.0).abs() < 1e-6, "{huge}");
    }

    fn piece(vertices: [DVec3; 3], weight: f64) -> PatchPiece {
        let [a, b, c] = vertices;
        let centre = (a + b + c) / 3.0;
        let radius = vertices.iter().map(|v| v.distance(centre)).fold(0.0, f64::max);
        PatchPiece { vertices, normal: (b - a).cross(c - a).normalize(), weight, centre, radius }
    }

    /// ∫ cos θₓ cos θ_y / (π r²) dA over the triangle by the midpoint rule on a fine
    /// barycentric grid (n² sub-triangles of each orientation): the brute-force truth.
    fn quadrature(x: DVec3, n: DVec3, p: &PatchPiece, cells: usize) -> f64 {
        let [a, b, c] = p.vertices;
        let sub_area = 0.5 * (b - a).cross(c - a).length() / (cells * cells) as f64;
        let mut sum = 0.0;
        for i in 0..cells {
            for j in 0..cells - i {
                // Upward sub-triangle centroid, and the downward one beside it.
                let mut centroids = vec![(i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0)];
                if i + j + 1 < cells {
                    centroids.push((i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0));
                }
                for (u, v) in centroids {
                    let y = a + (b - a) * (u / cells as f64) + (c - a) * (v / cells as f64);
                    let d = y - x;
                    let r2 = d.length_squared();
                    let cos_x = n.dot(d) / r2.sqrt();
                    let cos_y = -p.normal.dot(d) / r2.sqrt();
                    if cos_x > 0.0 && cos_y > 0.0 {
                        sum += sub_area * cos_x * cos_y / (PI * r2);
                    }
                }
            }
        }
        sum
    }

    /// Differential area at the origin facing +Z, rectangle in the plane x = d facing −X over
    /// y ∈ [0, b], z ∈ [0, c] (one edge on the receiver's plane): the catalogued closed form
    /// F = 1/(2π) [atan(b/d) − d/√(d² + c²) · atan(b/√(d² + c²))] (Howell's catalogue, C-14).
    fn perpendicular_rectangle(b: f64, c: f64, d: f64) -> f64 {
        let h = (d * d + c * c).sqrt();
        ((b / d).atan() - d / h * (b / h).atan()) / (2.0 * PI)
    }

    #[test]
    fn triangle_form_factor_matches_closed_forms_and_quadrature() {
        // A perpendicular wall (two triangles) standing on the receiver's plane: the exact
        // form factor needs no clipping here, and must match the catalogued closed form.
        for (b, c, d) in [(1.0, 1.0, 1.0), (0.3, 2.0, 0.1), (2.0, 0.5, 0.05)] {
            let q = [DVec3::new(d, 0.0, 0.0), DVec3::new(d, b, 0.0), DVec3::new(d, b, c), DVec3::new(d, 0.0, c)];
            // Wound so the front faces −X (towards the receiver).
            let pieces = [piece([q[0], q[2], q[1]], 1.0), piece([q[0], q[3], q[2]], 1.0)];
            let exact = perpendicular_rectangle(b, c, d);
            let got = patch_form_factor(DVec3::ZERO, DVec3::Z, &pieces);
            assert!((got - exact).abs() < 1e-9 * exact.max(1e-3), "b={b} c={c} d={d}: {got} vs {exact}");
            let brute: f64 = pieces.iter().map(|p| quadrature(DVec3::ZERO, DVec3::Z, p, 400)).sum();
            assert!((got - brute).abs() < 2e-3 * exact + 1e-6, "quadrature {brute} vs {got}");
        }
        // Triangles crossing the receiver's tangent plane (clipped) and tilted, near and far,
        // against quadrature, which clips by the cosine.
        let tilted = [
            [DVec3::new(0.05, -0.1, -0.05), DVec3::new(0.1, 0.1, 0.2), DVec3::new(0.02, 0.05, 0.1)],
            [DVec3::new(0.3, 0.2, -0.4), DVec3::new(-0.2, 0.4, 0.5), DVec3::new(0.4, 0.5, 0.3)],
            [DVec3::new(0.01, 0.0, 0.0), DVec3::new(0.0, 0.01, 0.02), DVec3::new(0.02, 0.02, -0.01)],
        ];
        for vertices in tilted {
            for p in [piece(vertices, 1.0), piece([vertices[0], vertices[2], vertices[1]], 1.0)] {
                let got = point_to_triangle(DVec3::ZERO, DVec3::Z, &p);
                let brute = quadrature(DVec3::ZERO, DVec3::Z, &p, 600);
                assert!((got - brute).abs() < 5e-3 * brute.max(1e-3), "{vertices:?}: {got} vs quadrature {brute}");
            }
        }
        // Wholly below the horizon, or seen from behind: nothing.
        let below = piece([DVec3::new(0.0, 0.0, -1.0), DVec3::new(1.0, 0.0, -1.0), DVec3::new(0.0, 1.0, -1.0)], 1.0);
        let above_facing_up =
            piece([DVec3::new(0.0, 0.0, 1.0), DVec3::new(1.0, 0.0, 1.0), DVec3::new(0.0, 1.0, 1.0)], 1.0);
        assert_eq!(point_to_triangle(DVec3::ZERO, DVec3::Z, &below), 0.0);
        assert_eq!(point_to_triangle(DVec3::ZERO, DVec3::Z, &above_facing_up), 0.0);
    }

    /// The near-field entry is the mean of the far-field point form over where the gather can
    /// land in its stratum (Σ_t w_t · uniform(t)), here checked against that mean taken by
    /// brute force for a receiver at a crease, where the point form alone is unbounded and the
    /// point-to-disk bound A/(πr² + A) is far too low on average.
    #[test]
    fn near_field_is_the_expectation_of_the_point_form() {
        use trace::sampling::Rng;
        // A stratum of a whole wall triangle and a third of a second one, 1 cm from a
        // receiver on the floor at the foot of the wall.
        let s = 0.02;
        let q = [DVec3::new(s, 0.0, 0.0), DVec3::new(s, s, 0.0), DVec3::new(s, s, s), DVec3::new(s, 0.0, s)];
        let pieces = [piece([q[0], q[2], q[1]], 1.0), piece([q[0], q[3], q[2]], 1.0 / 3.0)];
        let x = DVec3::new(0.5 * s, 0.5 * s, 0.0);
        let near = patch_form_factor(x, DVec3::Z, &pieces);
        let area: f64 = pieces.iter().map(|p| p.weight * 0.5 * s * s).sum();
        let mut rng = Rng::for_stream(5, 0);
        let (mut mean, mut disk, samples) = (0.0, 0.0, 2_000_000);
        for _ in 0..samples {
            // Pick a piece by its share of the stratum's area, then a uniform point on it.
            let p = if rng.next_f64() * area < 0.5 * s * s { &pieces[0] } else { &pieces[1] };
            let (su, u2) = (rng.next_f64().sqrt(), rng.next_f64());
            let [a, b, c] = p.vertices;
            let y = a * (1.0 - su) + b * (su * (1.0 - u2)) + c * (su * u2);
            let d = y - x;
            let r = d.length();
            let (cos_x, cos_y) = (d.z / r, -p.normal.dot(d) / r);
            mean += point_form_factor(area, cos_x, cos_y, r * r);
            disk += area * cos_x * cos_y / (PI * r * r + area);
        }
        mean /= samples as f64;
        disk /= samples as f64;
        // The point form here has a finite variance (the wall keeps its distance); 2M samples
        // leave a relative standard error under 0.1 %.
        assert!((near - mean).abs() < 5e-3 * near, "near-field {near} vs brute-force mean {mean}");
        // The point-to-disk bound, averaged the same way, is biased low (−31 % here).
        assert!(disk < 0.8 * near, "the point-to-disk kernel's mean {disk} vs {near}");
    }
}
