//! Which of a pixel's S view samples its transfer row averages (`transfer_samples` = T ≤ S).
//!
//! The view samples are jittered on an n × n grid in order ([`trace::sampling::jittered`]:
//! sample k in cell (k mod n, k div n)), so the first T of them always lie in the same cells:
//! with S = 4 and T = 1 every pixel's row is taken in its top-left quarter, and the indirect
//! image is the box-filtered one shifted by a quarter pixel in x and y — a bias at every edge
//! (a block's silhouette, a shadow's), the same at every seed. [`TransferPick::Random`]
//! takes T distinct samples per pixel from a stream of its own (a partial Fisher–Yates
//! shuffle), so each cell is as likely as any other and the row is an unbiased estimate of
//! the pixel's box-filtered mean, as the direct image is.

use trace::sampling::Rng;

/// Offset mixed into the seed for the per-pixel choice, apart from the view's and gathers'.
const PICK_STREAM: u64 = 0x7069_636b; // "pick"

/// How a pixel's transfer samples are chosen among its view samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TransferPick {
    /// Samples 0..T (every build before the choice existed).
    First,
    /// T distinct samples drawn per pixel (see the module docs).
    #[default]
    Random,
}

impl TransferPick {
    /// The name the CLI and the sidecar use.
    pub fn name(self) -> &'static str {
        match self {
            TransferPick::First => "first",
            TransferPick::Random => "random",
        }
    }
}

/// The indices of pixel `pixel`'s `t` transfer samples among its `s` view samples.
pub fn transfer_indices(pick: TransferPick, seed: u64, pixel: usize, s: usize, t: usize) -> Vec<usize> {
    debug_assert!(t <= s);
    match pick {
        TransferPick::First => (0..t).collect(),
        TransferPick::Random => {
            let mut rng = Rng::for_stream(seed ^ PICK_STREAM, pixel as u64);
            let mut order: Vec<usize> = (0..s).collect();
            for i in 0..t {
                let j = i + ((rng.next_f64() * (s - i) as f64) as usize).min(s - i - 1);
                order.swap(i, j);
            }
            order.truncate(t);
            order
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_is_the_prefix_and_random_draws_every_cell_alike() {
        assert_eq!(transfer_indices(TransferPick::First, 3, 17, 4, 2), vec![0, 1]);
        let pixels = 16384;
        for t in [1, 2, 3] {
            let mut count = [0usize; 4];
            for p in 0..pixels {
                let picked = transfer_indices(TransferPick::Random, 3, p, 4, t);
                assert_eq!(picked.len(), t);
                let mut sorted = picked.clone();
                sorted.sort_unstable();
                sorted.dedup();
                assert_eq!(sorted.len(), t, "pixel {p}: {picked:?} repeats a sample");
                picked.iter().for_each(|&k| count[k] += 1);
                assert_eq!(picked, transfer_indices(TransferPick::Random, 3, p, 4, t), "not deterministic");
            }
            // Each cell is chosen with probability t/4: binomial, 4σ ≈ 4 · √(n · ¼ · ¾).
            let expected = (pixels * t) as f64 / 4.0;
            let sigma = (pixels as f64 * t as f64 / 4.0 * (1.0 - t as f64 / 4.0)).sqrt();
            for (k, &c) in count.iter().enumerate() {
                assert!((c as f64 - expected).abs() < 4.0 * sigma, "t = {t}: cell {k} chosen {c} times of {expected}");
            }
        }
        assert_ne!(
            (0..64).map(|p| transfer_indices(TransferPick::Random, 3, p, 4, 1)[0]).collect::<Vec<_>>(),
            (0..64).map(|p| transfer_indices(TransferPick::Random, 4, p, 4, 1)[0]).collect::<Vec<_>>(),
            "another seed picks the same samples"
        );
    }
}
