//! Deterministic sampling: the random streams of the `rng` crate (PCG32, one stream per
//! (seed, index), re-exported here), stratified 2-D patterns, orthonormal frames (Duff et al.
//! 2017, "Building an Orthonormal Basis, Revisited"), the cosine hemisphere, and the weights
//! that combine sampling techniques (Veach 1997, §9.2). pbrt-v4's `util/sampling.h` is the
//! model: one home for each of these, whatever estimator uses them.

use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};

pub use rng::{splitmix64, Rng, SplitMix64};

/// Sample k of an n×n jittered grid: ((i + ξ₁)/n, (j + ξ₂)/n), k = j·n + i.
pub fn jittered(k: usize, n: usize, rng: &mut Rng) -> (f32, f32) {
    debug_assert!(k < n * n, "sample {k} of a {n}×{n} grid");
    let (i, j) = (k % n, k / n);
    let x = (i as f32 + rng.next_f32()) / n as f32;
    let y = (j as f32 + rng.next_f32()) / n as f32;
    // (n−1 + (1 − 2⁻²⁴))/n can round up to 1 in f32; keep the half-open interval.
    (x.min(ONE_MINUS_EPSILON), y.min(ONE_MINUS_EPSILON))
}

/// The largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Jittered stratification of the unit square for any sample count: a count S is split into the
/// most nearly square nx × ny grid with nx·ny = S (nx the largest divisor of S not above √S:
/// 4 → 2×2, 6 → 2×3, 7 → 1×7), one jittered sample per cell (Cook 1986, "Stochastic sampling in
/// computer graphics", §4).
///
/// A cell is scaled by the reciprocal 1/nx where [`jittered`] divides by n: the two agree
/// exactly when the side is a power of two and differ in the last bit otherwise, so each keeps
/// the arithmetic its outputs were made with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strata {
    pub nx: usize,
    pub ny: usize,
    inv_nx: f32,
    inv_ny: f32,
}

impl Strata {
    /// The most nearly square grid with exactly `count` (≥ 1) cells.
    pub fn for_count(count: usize) -> Strata {
        assert!(count > 0, "a stratification needs at least one sample");
        let mut nx = (count as f64).sqrt() as usize;
        while nx > 1 && !count.is_multiple_of(nx) {
            nx -= 1;
        }
        let nx = nx.max(1);
        let ny = count / nx;
        Strata { nx, ny, inv_nx: 1.0 / nx as f32, inv_ny: 1.0 / ny as f32 }
    }

    pub fn count(&self) -> usize {
        self.nx * self.ny
    }

    /// Sample k (k = j·nx + i) jittered inside cell (i, j): ((i + ξ₁)/nx, (j + ξ₂)/ny), in [0,1)².
    #[inline]
    pub fn sample(&self, k: usize, rng: &mut Rng) -> (f32, f32) {
        let (i, j) = (k % self.nx, k / self.nx);
        let x = (i as f32 + rng.next_f32()) * self.inv_nx;
        let y = (j as f32 + rng.next_f32()) * self.inv_ny;
        // Rounding can reach 1.0 for ξ just below 1; keep the sample inside its square.
        (x.min(ONE_MINUS_EPSILON), y.min(ONE_MINUS_EPSILON))
    }
}

/// Two unit vectors (t, b) with (t, b, n) right-handed orthonormal (t × b = n), for unit n.
/// Duff et al. 2017, Listing 3: branchless, continuous except across n.z = 0's sign change.
pub fn orthonormal_frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// Cosine-weighted direction about +Z from (u1, u2) ∈ [0,1)² (pdf cos θ / π); map it with
/// [`orthonormal_frame`]. Malley's method over Shirley & Chiu's concentric disk mapping
/// (pbrt-v4 §A.5.3), which keeps the strata of a jittered (u1, u2) compact on the hemisphere.
pub fn cosine_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let (x, y) = concentric_disk(u1, u2);
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    Vec3::new(x, y, z)
}

/// Shirley & Chiu 1997 concentric square-to-disk mapping (pbrt-v4 `SampleUniformDiskConcentric`).
fn concentric_disk(u1: f32, u2: f32) -> (f32, f32) {
    let (ox, oy) = (2.0 * u1 - 1.0, 2.0 * u2 - 1.0);
    if ox == 0.0 && oy == 0.0 {
        return (0.0, 0.0);
    }
    let (r, theta) =
        if ox.abs() > oy.abs() { (ox, FRAC_PI_4 * (oy / ox)) } else { (oy, FRAC_PI_2 - FRAC_PI_4 * (ox / oy)) };
    (r * theta.cos(), r * theta.sin())
}

// ---------------------------------------------------------------------------------------------
// Combining sampling techniques (multiple importance sampling)
// ---------------------------------------------------------------------------------------------

/// A sample density (f32 or f64): what the MIS heuristics are computed in, so that each caller
/// keeps its own precision.
pub trait Density:
    Copy + PartialOrd + std::ops::Add<Output = Self> + std::ops::Mul<Output = Self> + std::ops::Div<Output = Self>
{
    const ZERO: Self;
}

impl Density for f32 {
    const ZERO: f32 = 0.0;
}

impl Density for f64 {
    const ZERO: f64 = 0.0;
}

/// The balance heuristic of Veach 1997, §9.2.2: w_f = f / (f + g) for the technique with
/// sample density f (n_f p_f, its sample count times its pdf) against one of density g;
/// 0 where neither can sample.
#[inline]
pub fn balance_heuristic<T: Density>(f: T, g: T) -> T {
    let sum = f + g;
    if sum > T::ZERO {
        f / sum
    } else {
        T::ZERO
    }
}

/// The power heuristic with β = 2 (Veach 1997, §9.2.4, eq. 9.13; pbrt-v4 `PowerHeuristic`):
/// w_f = f² / (f² + g²), densities as in [`balance_heuristic`]; 0 where neither can sample.
#[inline]
pub fn power_heuristic<T: Density>(f: T, g: T) -> T {
    let (a, b) = (f * f, g * g);
    if a + b > T::ZERO {
        a / (a + b)
    } else {
        T::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_are_exact_and_nearly_square() {
        for (count, nx, ny) in [(1, 1, 1), (2, 1, 2), (4, 2, 2), (6, 2, 3), (7, 1, 7), (12, 3, 4), (16, 4, 4)] {
            let s = Strata::for_count(count);
            assert_eq!((s.nx, s.ny), (nx, ny), "count {count}");
            assert_eq!(s.count(), count);
        }
    }

    #[test]
    fn each_sample_stays_in_its_cell() {
        let s = Strata::for_count(6);
        let mut rng = Rng::for_stream(3, 9);
        for round in 0..200 {
            for k in 0..6 {
                let (x, y) = s.sample(k, &mut rng);
                let (i, j) = (k % s.nx, k / s.nx);
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y), "round {round}");
                // Inside the cell up to rounding of (i + ξ)/n at the cell's upper edge.
                let tol = 1e-6;
                assert!(x >= i as f32 / s.nx as f32 - tol && x <= (i + 1) as f32 / s.nx as f32 + tol);
                assert!(y >= j as f32 / s.ny as f32 - tol && y <= (j + 1) as f32 / s.ny as f32 + tol);
            }
        }
    }

    #[test]
    fn heuristics_weights_sum_to_one() {
        for (a, b) in [(0.3f32, 2.0f32), (1.0, 1.0), (5.0, 0.0)] {
            assert!((power_heuristic(a, b) + power_heuristic(b, a) - 1.0).abs() < 1e-6);
            assert!((balance_heuristic(a, b) + balance_heuristic(b, a) - 1.0).abs() < 1e-6);
        }
        for (a, b) in [(1.0f64, 1.0), (1e-3, 5e4), (7.0, 0.0), (2.5, 3.5)] {
            assert!((power_heuristic(a, b) + power_heuristic(b, a) - 1.0).abs() < 1e-12, "{a} {b}");
            assert!((balance_heuristic(a, b) + balance_heuristic(b, a) - 1.0).abs() < 1e-12, "{a} {b}");
        }
        assert_eq!(power_heuristic(0.0f32, 0.0), 0.0);
        assert_eq!(balance_heuristic(0.0f64, 0.0), 0.0);
        // β = 2 favours the denser technique more than the balance heuristic does.
        assert!(power_heuristic(3.0f64, 1.0) > balance_heuristic(3.0, 1.0));
    }
}
