//! The transfer kernel: how much a gather sample's diffuse emission lights a receiver point.
//!
//! A gather g stands for a patch of area A around it that emits radiance B_g uniformly
//! (Lambertian). A diffuse receiver x (albedo ρ) then leaves with radiance ρ · F(x → patch) · B_g,
//! F the point-to-patch form factor (1/π ∫ cos θₓ dω over the patch). The matrices store F
//! with visibility and **without** the receiver's albedo (relight multiplies by it), so a row
//! of a closed room sums to 1.
//!
//! ## The near-singular 1/r² term
//! The point-to-point form factor A cos θₓ cos θ_g / (π r²) diverges where a receiver comes
//! close to a gather (a corner, a block's foot): one gather's weight grows without bound while
//! its true patch's form factor cannot exceed 1. We use the point-to-disk form factor
//!
//! ```text
//!   F ≈ A cos θₓ cos θ_g / (π r² + A)
//! ```
//!
//! which is *exact* for a receiver on the axis of a parallel disk of area A (F = R²/(h² + R²),
//! A = πR²; e.g. Wallace, Elmquist & Haines 1989, "A Ray Tracing Algorithm for Progressive
//! Radiosity", §3), tends to the point form far away, and is bounded by 1 as r → 0. Its bias
//! against the exact form factor of a square patch of side s ([`point_to_polygon`], Lambert's
//! formula), measured by `near_singular_bias_against_exact_square_patches` for a parallel
//! patch offset sideways and a perpendicular one (a corner), at distance d:
//!
//! | d / s | 0.25 | 0.5 | 1 | 2 | 4 | 8 |
//! |---|---|---|---|---|---|---|
//! | parallel | −21 % | −19 % | −10 % | −3.3 % | −0.9 % | −0.2 % |
//! | perpendicular | −36 % | +2 % | +14 % | +6.8 % | +2.0 % | +0.5 % |
//!
//! (the unregularised point form is +130 % at d = s/2 on the axis and unbounded closer in).
//! So gathers are biased only within a few gather spacings (√(A/N), ~1 cm for 16k gathers in
//! the Cornell box) of a receiver: at creases and contacts, a small share of any pixel's
//! indirect light.
//!
//! Visibility: one segment between the two points, each end offset off its surface
//! ([`trace::SurfacePoint::ray_origin`]) and the far end pulled back by [`SHADOW_EPSILON`], so
//! neither point's own triangle occludes.

use glam::{DVec3, Vec3};
use trace::{SceneAccel, SurfacePoint};

/// The point-to-disk form factor A cos θₓ cos θ_g / (π r² + A) (cosines clamped at 0).
pub fn disk_form_factor(area: f64, cos_receiver: f64, cos_gather: f64, distance_squared: f64) -> f64 {
    if cos_receiver <= 0.0 || cos_gather <= 0.0 {
        return 0.0;
    }
    area * cos_receiver * cos_gather / (std::f64::consts::PI * distance_squared + area)
}

/// Unshadowed kernel from `gather` (a patch of `area`) to `receiver`, and the unit direction
/// from the receiver to the gather; `None` when either faces away (or the points coincide).
pub fn unshadowed(receiver: &SurfacePoint, gather: &SurfacePoint, area: f64) -> Option<(f64, Vec3)> {
    let d = gather.position - receiver.position;
    let r2 = f64::from(d.length_squared());
    if r2 == 0.0 {
        return None;
    }
    let dir = d / (r2.sqrt() as f32);
    let cos_r = f64::from(receiver.shading_normal.dot(dir));
    let cos_g = -f64::from(gather.shading_normal.dot(dir));
    let f = disk_form_factor(area, cos_r, cos_g, r2);
    (f > 0.0).then_some((f, dir))
}

/// The segment's end stops this fraction short of the gather (pbrt-v4's `ShadowEpsilon` in
/// `SpawnRayTo`): an offset origin can have no height over a surface whose coordinate along
/// its normal is exactly 0 (a zero error bound), so the far end may sit on the gather's own
/// triangle and would hit it at t ≈ 1.
const SHADOW_EPSILON: f32 = 1e-4;

/// `true` when the segment between the two surface points is blocked.
pub fn blocked(accel: &SceneAccel, receiver: &SurfacePoint, gather: &SurfacePoint, dir: Vec3) -> bool {
    let origin = receiver.ray_origin(dir);
    let target = gather.ray_origin(-dir);
    accel.occluded(origin, target - origin, 1.0 - SHADOW_EPSILON)
}

/// Adds `weight ×` the shadowed kernel from every gather to `receiver` into `row` (one entry
/// per gather, in gather order).
pub fn accumulate_row(
    accel: &SceneAccel,
    receiver: &SurfacePoint,
    gathers: &[SurfacePoint],
    area: f64,
    weight: f64,
    row: &mut [f64],
) {
    for (value, gather) in row.iter_mut().zip(gathers) {
        if let Some((f, dir)) = unshadowed(receiver, gather, area) {
            if !blocked(accel, receiver, gather, dir) {
                *value += weight * f;
            }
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
    fn disk_form_factor_is_exact_on_the_axis_of_a_parallel_disk() {
        for (radius, height) in [(0.1f64, 1.0f64), (1.0, 1.0), (2.0, 0.5), (1.0, 0.0)] {
            let exact = radius * radius / (height * height + radius * radius);
            let got = disk_form_factor(PI * radius * radius, 1.0, 1.0, height * height);
            assert!((got - exact).abs() < 1e-12, "R={radius} h={height}: {got} vs {exact}");
        }
        assert_eq!(disk_form_factor(1.0, -0.1, 1.0, 1.0), 0.0);
        assert_eq!(disk_form_factor(1.0, 1.0, 0.0, 1.0), 0.0);
    }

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

    /// The bias of the disk kernel against the exact square-patch form factor, receiver facing
    /// the patch (parallel, offset sideways) and perpendicular to it (a corner), at distances
    /// in units of the patch side s. This is the measurement the module docs quote.
    #[test]
    fn near_singular_bias_against_exact_square_patches() {
        let s = 0.01f64;
        let area = s * s;
        let patch = |centre: DVec3, u: DVec3, v: DVec3| {
            let (u, v) = (u * (s / 2.0), v * (s / 2.0));
            vec![centre - u - v, centre + u - v, centre + u + v, centre - u + v]
        };
        let mut worst_far = 0.0f64;
        let mut worst_mid = 0.0f64;
        let mut worst_near = 0.0f64;
        for d in [0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 4.0, 8.0] {
            // Parallel patch facing down at height d·s, receiver offset sideways by d·s/2.
            let x = DVec3::ZERO;
            let centre = DVec3::new(0.5 * d * s, 0.0, d * s);
            let exact = point_to_polygon(x, DVec3::Z, &patch(centre, DVec3::X, DVec3::Y));
            let r = centre - x;
            let cos = r.z / r.length();
            let approx = disk_form_factor(area, cos, cos, r.length_squared());
            // Perpendicular patch (a wall standing at distance d·s, facing −X).
            let wall = DVec3::new(d * s, 0.0, 0.5 * s);
            let exact_wall = point_to_polygon(x, DVec3::Z, &patch(wall, DVec3::Y, DVec3::Z));
            let rw = wall - x;
            let approx_wall = disk_form_factor(area, rw.z / rw.length(), rw.x / rw.length(), rw.length_squared());
            for (a, e) in [(approx, exact), (approx_wall, exact_wall)] {
                let bias = (a - e) / e;
                if d >= 4.0 {
                    worst_far = worst_far.max(bias.abs());
                } else if d >= 1.0 {
                    worst_mid = worst_mid.max(bias.abs());
                } else {
                    worst_near = worst_near.max(bias.abs());
                }
            }
        }
        assert!(worst_far < 0.025, "bias at 4 patch sides and beyond: {worst_far}");
        assert!(worst_mid < 0.15, "bias at 1 to 4 patch sides: {worst_mid}");
        assert!(worst_near < 0.4, "bias within one patch side: {worst_near}");
        // The unregularised point form, by contrast, is more than twice the exact value at half a side on the axis.
        let (h, r2) = (0.5 * s, 0.25 * s * s);
        let point_form = area / (PI * r2);
        let exact = point_to_polygon(DVec3::ZERO, DVec3::Z, &patch(DVec3::new(0.0, 0.0, h), DVec3::X, DVec3::Y));
        assert!(point_form / exact > 2.0, "point form {point_form} vs exact {exact}");
    }
}
