//! # relume-rng: deterministic random numbers
//!
//! PCG32 (O'Neill 2014) with one stream per (seed, index), so that results depend on the seed
//! and not on the thread schedule, and splitmix64 (Steele, Lea & Flood 2014), the mixer that
//! keys those streams and, run as a sequence ([`SplitMix64`]), the generator of test data.
//! A leaf crate without dependencies: a stage that needs random numbers but no rays (k-means
//! seeding, test fixtures) links this, not the BVH. `trace::sampling` re-exports it.

/// splitmix64 (Steele, Lea & Flood 2014): a bijective 64-bit mixer whose outputs of
/// consecutive inputs are statistically unrelated. `splitmix64(s)` is the output of the
/// splitmix64 generator in state `s` ([`SplitMix64`]).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(SPLITMIX_INCREMENT);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The Weyl-sequence increment of splitmix64 (2⁶⁴ / φ, odd).
const SPLITMIX_INCREMENT: u64 = 0x9e37_79b9_7f4a_7c15;

/// The splitmix64 generator: a Weyl sequence of states, each output mixed by [`splitmix64`].
/// Fast and good enough for test data; the library's streams are [`Rng`]'s.
#[derive(Clone, Debug)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(state: u64) -> SplitMix64 {
        SplitMix64 { state }
    }

    /// The next output (the reference `next()` of Vigna's `splitmix64.c`).
    pub fn next_u64(&mut self) -> u64 {
        let z = splitmix64(self.state);
        self.state = self.state.wrapping_add(SPLITMIX_INCREMENT);
        z
    }

    /// Uniform in [0, 1): the top 53 bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [0, 1): the top 24 bits.
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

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

#[cfg(test)]
mod tests {
    use super::{Rng, SplitMix64};

    /// The first outputs of O'Neill's reference `pcg32-demo` (pcg-c, `pcg32_srandom_r(&rng, 42,
    /// 54)`).
    #[test]
    fn matches_the_pcg32_reference_sequence() {
        let mut rng = Rng::seeded(42, 54);
        let got: Vec<u32> = (0..6).map(|_| rng.next_u32()).collect();
        assert_eq!(got, vec![0xa15c02b7, 0x7b47f409, 0xba1d3330, 0x83d2f293, 0xbfa4784b, 0xcbed606e]);
    }

    /// The first outputs of Vigna's reference `splitmix64.c` seeded with 1234567.
    #[test]
    fn matches_the_splitmix64_reference_sequence() {
        let mut rng = SplitMix64::new(1_234_567);
        let got: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
        assert_eq!(got, vec![6_457_827_717_110_365_317, 3_203_168_211_198_807_973, 9_817_491_932_198_370_423]);
    }
}
