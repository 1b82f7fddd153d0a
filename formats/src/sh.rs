//! Real spherical harmonics, orthonormal on the sphere (∫ Y_i Y_j dω = δ_ij).
//!
//! Index order: coefficient `i = l² + l + m` for band l ≥ 0 and −l ≤ m ≤ l; order L means bands
//! 0..L−1, L² coefficients. Convention (no Condon–Shortley phase in the real basis, as in
//! Sloan, "Stupid Spherical Harmonics Tricks", 2008), with z = cos θ measured from +Y since +Y is
//! up in relume. [The module doc must state the exact formulas implemented.]
//! Evaluated with the stable three-term recurrences for the associated Legendre functions and
//! for cos(mφ), sin(mφ) — no factorials, good to order 64 at least.

use crate::envmap::LatLongMap;
use glam::DVec3;

/// Index of (l, m).
pub fn index(l: usize, m: i64) -> usize {
    ((l * l + l) as i64 + m) as usize
}

/// Evaluates all L² basis functions at a unit direction into `out` (length ≥ L²).
pub fn eval(order: usize, dir: DVec3, out: &mut [f64]) {
    todo!("{order} {dir} {}", out.len())
}

/// Projects a lat-long map (piecewise constant, exact texel solid angles) onto order L:
/// L² RGB coefficients.
pub fn project_latlong(map: &LatLongMap, order: usize) -> Vec<[f64; 3]> {
    todo!("{} {order}", map.width())
}

/// Evaluates an SH expansion (RGB) at a direction.
pub fn reconstruct(coeffs: &[[f64; 3]], dir: DVec3) -> [f64; 3] {
    todo!("{} {dir}", coeffs.len())
}

/// Zonal coefficients of the clamped cosine max(0, cos θ)/π about the pole, for bands 0..L−1
/// (Ramamoorthi & Hanrahan 2001: A_l / π with A_0 = π, A_1 = 2π/3, ...): the value multiplies
/// √(4π/(2l+1)) times the band's zonal coefficient of the lighting.
pub fn clamped_cosine_band(l: usize) -> f64 {
    todo!("{l}")
}
