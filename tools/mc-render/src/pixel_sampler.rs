//! The random numbers of one pixel: a PCG stream of its own ([`CameraRays::pixel_stream`], the
//! pixel's stream of every stage), so an image depends on the seed alone, not on threads or tile
//! order.
//!
//! When the sample count is a perfect square n², each 2-D dimension of the first few path
//! vertices is stratified over the pixel's samples: the film position on an n×n jittered grid
//! (a box filter over the pixel's area), and the light and BSDF samples of each vertex on
//! jittered grids whose strata are shuffled independently per dimension, so that samples are
//! not correlated across dimensions (pbrt-v3 §7.3, `StratifiedSampler` with padding). Other
//! sample counts, and deeper vertices, use independent uniform numbers.
//!
//! Values are f64: the environment's CDF has half a million cells, finer than f32 resolves.

use trace::camera::CameraRays;
use trace::sampling::Rng;

/// 2-D dimensions stratified per sample: the film, then (light, BSDF) for 4 vertices.
const STRATIFIED_PAIRS: usize = 1 + 2 * 4;

pub struct PixelSampler {
    rng: Rng,
    /// Strata per axis (n for n² samples), 0 when not stratifying.
    strata: usize,
    /// `perms[pair · spp + sample]`: the stratum of `sample` in 2-D dimension `pair` (≥ 1).
    perms: Vec<u32>,
    spp: usize,
    sample: usize,
    pair: usize,
}

impl PixelSampler {
    pub fn new(seed: u64, pixel_index: u64, spp: usize) -> PixelSampler {
        let side = (spp as f64).sqrt().round() as usize;
        let strata = if side * side == spp && spp > 1 { side } else { 0 };
        let perms = Vec::with_capacity(if strata > 0 { STRATIFIED_PAIRS * spp } else { 0 });
        let rng = CameraRays::pixel_stream(seed, pixel_index as usize);
        let mut sampler = PixelSampler { rng, strata, perms, spp, sample: 0, pair: 0 };
        sampler.shuffle_strata();
        sampler
    }

    /// Moves on to another pixel: the same numbers as `PixelSampler::new(seed, pixel_index,
    /// spp)`, reusing this sampler's buffer (no allocation per pixel).
    pub fn start_pixel(&mut self, seed: u64, pixel_index: u64) {
        self.rng = CameraRays::pixel_stream(seed, pixel_index as usize);
        self.shuffle_strata();
    }

    fn shuffle_strata(&mut self) {
        self.perms.clear();
        if self.strata > 0 {
            for _ in 0..STRATIFIED_PAIRS {
                let start = self.perms.len();
                self.perms.extend(0..self.spp as u32);
                shuffle(&mut self.perms[start..], &mut self.rng);
            }
        }
    }

    /// Starts sample `k` (0 ≤ k < spp) of the pixel; the next 2-D value is the film position.
    pub fn start_sample(&mut self, k: usize) {
        debug_assert!(k < self.spp);
        self.sample = k;
        self.pair = 0;
    }

    /// The next 2-D value in [0,1)².
    pub fn next_2d(&mut self) -> (f64, f64) {
        let pair = self.pair;
        self.pair += 1;
        if self.strata == 0 || pair >= STRATIFIED_PAIRS {
            return (self.rng.next_f64(), self.rng.next_f64());
        }
        // The film dimension keeps sample k in stratum k; the others are shuffled.
        let stratum = if pair == 0 { self.sample } else { self.perms[pair * self.spp + self.sample] as usize };
        let n = self.strata as f64;
        let (i, j) = (stratum % self.strata, stratum / self.strata);
        // Clamped so that rounding never returns 1.
        let x = ((i as f64 + self.rng.next_f64()) / n).min(1.0 - f64::EPSILON / 2.0);
        let y = ((j as f64 + self.rng.next_f64()) / n).min(1.0 - f64::EPSILON / 2.0);
        (x, y)
    }

    /// An unstratified value in [0,1) (Russian roulette).
    pub fn next_1d(&mut self) -> f64 {
        self.rng.next_f64()
    }
}

/// Fisher–Yates shuffle.
fn shuffle(values: &mut [u32], rng: &mut Rng) {
    for i in (1..values.len()).rev() {
        let j = (rng.next_f64() * (i + 1) as f64) as usize;
        values.swap(i, j.min(i));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_stratum_of_every_dimension_gets_one_sample() {
        let spp = 16;
        let mut s = PixelSampler::new(5, 42, spp);
        let mut seen = [[false; 16]; STRATIFIED_PAIRS];
        for k in 0..spp {
            s.start_sample(k);
            for seen_pair in seen.iter_mut() {
                let (x, y) = s.next_2d();
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                let stratum = (y * 4.0) as usize * 4 + (x * 4.0) as usize;
                assert!(!seen_pair[stratum], "stratum {stratum} hit twice");
                seen_pair[stratum] = true;
            }
        }
    }

    #[test]
    fn the_same_pixel_and_seed_give_the_same_numbers() {
        let draw = |seed, pixel| {
            let mut s = PixelSampler::new(seed, pixel, 9);
            s.start_sample(3);
            (s.next_2d(), s.next_2d(), s.next_1d())
        };
        assert_eq!(draw(1, 7), draw(1, 7));
        assert_ne!(draw(1, 7), draw(2, 7));
        assert_ne!(draw(1, 7), draw(1, 8));
        // A reused sampler gives the numbers of a fresh one.
        let mut reused = PixelSampler::new(1, 3, 9);
        reused.start_pixel(1, 7);
        reused.start_sample(3);
        assert_eq!((reused.next_2d(), reused.next_2d(), reused.next_1d()), draw(1, 7));
    }
}
