//! The one ray–triangle test: Möller–Trumbore (Möller & Trumbore 1997) in obvhs' `RtTriangle`
//! layout. The wide tree's 4-lane test (`bvh4::intersect4`) performs exactly these operations
//! lane by lane; the light buffers call this scalar form.

use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;

/// Möller–Trumbore in the layout of obvhs' `RtTriangle` (the scalar form of the wide tree's
/// 4-lane test, `bvh4::intersect4`, for the light buffers and as its reference) (e1 = v0 − v1, e2 = v2 − v0,
/// ng = e1 × e2, after madmann91's "An introduction to BVHs"), returning t and the
/// barycentric weights (u, v) of v1 and v2. A miss is t = ∞; hits need t in (tmin, tmax) and
/// u, v, 1 − u − v not negative.
#[inline(always)]
pub(crate) fn intersect_triangle(tri: &RtTriangle, ray: &Ray) -> (f32, f32, f32) {
    let c = tri.v0 - ray.origin;
    let r = ray.direction.cross(c);
    let inv_det = 1.0 / tri.ng.dot(ray.direction);
    let u = r.dot(tri.e2) * inv_det;
    let v = r.dot(tri.e1) * inv_det;
    let w = 1.0 - u - v;
    // Sign bits: all three weights ≥ +0 (a −0 edge hit is a miss, as in obvhs).
    let inside = (u.to_bits() | v.to_bits() | w.to_bits()) & 0x8000_0000 == 0;
    if inside && inv_det.is_finite() {
        let t = tri.ng.dot(c) * inv_det;
        if t > ray.tmin && t < ray.tmax {
            return (t, u, v);
        }
    }
    (f32::INFINITY, 0.0, 0.0)
}
