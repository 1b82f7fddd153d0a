//! Deterministic sampling: PCG32 (O'Neill 2014) with one stream per (seed, index), so results
//! depend on the seed and not on the thread schedule; stratified 2-D patterns; orthonormal
//! frames (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").

use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};

/// PCG32 random number generator (O'Neill 2014, "PCG: A Family of Simple Fast
/// Space-Efficient Statistically Good Algorithms for Random Number Generation"):
/// 64-bit LCG state, XSH-RR output, odd increment selecting one of 2⁶³ streams.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// The LCG multiplier of `pcg32` (Knuth's MMIX constant, as in O'Neill's reference code).
const PCG_MULTIPLIER: u64 = 6_364_136_223_846_793_005;

/// splitmix64 (Steele, Lea & Flood 2014): a bijective 64-bit mixer whose outputs of
/// consecutive inputs are statistically unrelated, used to turn (seed, index) into PCG state.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl Rng {
    /// O'Neill's `pcg32_srandom_r(initstate, initseq)`.
    fn seeded(initstate: u64, initseq: u64) -> Rng {
        let mut rng = Rng { state: 0, inc: (initseq << 1) | 1 };
        rng.next_u32();
        rng.state = rng.state.wrapping_add(initstate);
        rng.next_u32();
        rng
    }

    /// The stream for `(seed, index)` (e.g. index = row); distinct indices give independent
    /// streams. The pair is hashed with splitmix64 (a bijection, so for a fixed seed distinct
    /// indices give distinct keys) into both the starting state and the stream selector, so
    /// neighbouring rows get unrelated sequences rather than shifted copies of one.
    pub fn for_stream(seed: u64, index: u64) -> Rng {
        let key = splitmix64(splitmix64(seed) ^ index);
        Rng::seeded(splitmix64(key), splitmix64(key ^ 0x5851_f42d_4c95_7f2d))
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULTIPLIER).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1): the top 24 bits, so every value is exact and < 1.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform in [0, 1): 53 bits from two outputs.
    pub fn next_f64(&mut self) -> f64 {
        let hi = u64::from(self.next_u32());
        let lo = u64::from(self.next_u32());
        (((hi << 32) | lo) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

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
    let (r, theta) = if ox.abs() > oy.abs() {
        (ox, FRAC_PI_4 * (oy / ox))
    } else {
        (oy, FRAC_PI_2 - FRAC_PI_4 * (ox / oy))
    };
    (r * theta.cos(), r * theta.sin())
}

#[cfg(test)]
mod tests {
    use super::Rng;

    /// The first outputs of O'Neill's reference `pcg32-demo` (pcg-c, `pcg32_srandom_r(&rng, 42,
    /// 54)`).
    #[test]
    fn matches_the_pcg32_reference_sequence() {
        let mut rng = Rng::seeded(42, 54);
        let got: Vec<u32> = (0..6).map(|_| rng.next_u32()).collect();
        assert_eq!(got, vec![0xa15c02b7, 0x7b47f409, 0xba1d3330, 0x83d2f293, 0xbfa4784b, 0xcbed606e]);
    }
}
