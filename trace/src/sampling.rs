//! Deterministic sampling: PCG32 (O'Neill 2014) with one stream per (seed, index), so results
//! depend on the seed and not on the thread schedule; stratified 2-D patterns; orthonormal
//! frames (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").

use glam::Vec3;

/// PCG32 random number generator.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    /// The stream for `(seed, index)` (e.g. index = row); distinct indices give independent
    /// streams.
    pub fn for_stream(seed: u64, index: u64) -> Rng {
        todo!("{seed} {index}")
    }
    pub fn next_u32(&mut self) -> u32 {
        todo!("{} {}", self.state, self.inc)
    }
    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        todo!()
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        todo!()
    }
}

/// Sample k of an n×n jittered grid: ((i + ξ₁)/n, (j + ξ₂)/n), k = j·n + i.
pub fn jittered(k: usize, n: usize, rng: &mut Rng) -> (f32, f32) {
    todo!("{k} {n} {}", rng.state)
}

/// Two unit vectors (t, b) with (t, b, n) right-handed orthonormal.
pub fn orthonormal_frame(n: Vec3) -> (Vec3, Vec3) {
    todo!("{n}")
}

/// Cosine-weighted direction about +Z from (u1, u2) ∈ [0,1)² (pdf cos θ / π); map it with
/// [`orthonormal_frame`].
pub fn cosine_hemisphere(u1: f32, u2: f32) -> Vec3 {
    todo!("{u1} {u2}")
}
