//! `--keep-mean N`: one score threshold for the whole matrix instead of a count per row, so
//! that the matrix keeps at most N coefficients per row on average and the rows that carry
//! more of the expected rendered error keep more. A row's score |c|·w estimates how much
//! dropping c adds to the squared error of its pixel, and the image's squared error is the
//! sum over its pixels, so spending N·rows slots on the highest scores of the whole matrix
//! minimises that sum over every allocation with the same total (the greedy choice is
//! optimal for a separable sum; Ng, Ramamoorthi and Hanrahan 2003 truncate the lighting the
//! same way, by one global order). A sun near the horizon puts its fine detail in the rows
//! of the pixels whose shadows it casts; a fixed count per row cannot give those rows more.
//!
//! The threshold comes from a first pass over the rows: every non-zero score is counted in a
//! histogram keyed by the top bits of its f32 bit pattern (non-negative floats order as their
//! bits), and the threshold is the lowest bin edge whose bins and those above hold at most
//! N·rows scores. The counts are integers, so the threshold is the same at any thread count;
//! the encoding pass then keeps every coefficient scoring at least the threshold
//! ([`KeepRule::Threshold`], which compares the same f32 scores).

use crate::encode::{check_columns, transform_row, EncodeConfig, RowSource, Workspace};
use crate::EncodeError;
use formats::sparse::rank_score;
use rayon::prelude::*;

/// Low bits of an f32 score dropped from its histogram key: bins 2⁻¹⁰ wide in relative terms.
const DROPPED_BITS: u32 = 13;
const BINS: usize = 1 << (32 - DROPPED_BITS);

/// What the threshold pass found: the threshold and how many coefficients score at least it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeanBudget {
    /// Keep every coefficient whose score is at least this (an f32 value; 0 keeps every
    /// non-zero coefficient).
    pub threshold: f32,
    /// How many non-zero coefficients score at least `threshold` (at most N·rows).
    pub kept: u64,
    /// How many non-zero coefficients the matrix has.
    pub nonzero: u64,
}

/// Reads every row of `source` once and returns the threshold that keeps at most
/// `mean` × rows coefficients in all, ranked as `config` ranks them (weights, noise floor).
pub fn mean_budget(source: &mut dyn RowSource, config: &EncodeConfig, mean: usize) -> Result<MeanBudget, EncodeError> {
    let cols = source.cols();
    check_columns(cols, config)?;
    if mean == 0 {
        return Err(EncodeError::Parameter("keeping 0 coefficients per row on average keeps nothing".into()));
    }
    let rows = source.rows();
    let mut histogram = vec![0u64; BINS];
    let mut chunk = vec![0.0f32; config.chunk_rows.max(1) * cols];
    let mut done = 0;
    loop {
        let n = source.read_rows(&mut chunk)?;
        if n == 0 {
            break;
        }
        let counted = chunk[..n * cols]
            .par_chunks(cols)
            .enumerate()
            .map_init(Workspace::default, |ws, (i, texels)| -> Result<Vec<u32>, EncodeError> {
                transform_row(texels, done + i, config, ws)?;
                let ranked = if config.noise_floor.is_some() { &ws.ranked } else { &ws.coeffs };
                // The score Selection::select ranks by, zeros never kept.
                Ok(ranked
                    .iter()
                    .enumerate()
                    .filter(|(_, &c)| c != 0.0)
                    .map(|(j, &c)| rank_score(c, config.weights.as_ref().map(|w| w[j])).to_bits() >> DROPPED_BITS)
                    .collect())
            })
            .collect::<Vec<_>>();
        for keys in counted {
            for key in keys? {
                histogram[key as usize] += 1;
            }
        }
        done += n;
    }
    if done != rows {
        return Err(EncodeError::Parameter(format!("the source ended after {done} of {rows} rows")));
    }
    Ok(threshold_from_histogram(&histogram, mean as u64 * rows as u64))
}

/// The lowest bin edge whose bins and those above hold at most `budget` scores.
fn threshold_from_histogram(histogram: &[u64], budget: u64) -> MeanBudget {
    let nonzero: u64 = histogram.iter().sum();
    let mut kept = 0u64;
    for (bin, &count) in histogram.iter().enumerate().rev() {
        if kept + count > budget {
            // Bin `bin` does not fit: keep from the next bin's lower edge up.
            let edge = ((bin as u64 + 1) << DROPPED_BITS).min(u64::from(u32::MAX)) as u32;
            return MeanBudget { threshold: f32::from_bits(edge), kept, nonzero };
        }
        kept += count;
    }
    MeanBudget { threshold: 0.0, kept, nonzero }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_is_the_lowest_edge_within_the_budget() {
        let mut h = vec![0u64; BINS];
        let key = |v: f32| (v.to_bits() >> DROPPED_BITS) as usize;
        h[key(1.0)] = 3;
        h[key(2.0)] = 2;
        h[key(4.0)] = 1;
        // Budget 3: the 2.0 and 4.0 bins (3 scores) fit, the 1.0 bin does not.
        let b = threshold_from_histogram(&h, 3);
        assert_eq!((b.kept, b.nonzero), (3, 6));
        assert!(b.threshold > 1.0 && b.threshold <= 2.0, "{}", b.threshold);
        assert_eq!(threshold_from_histogram(&h, 6).threshold, 0.0);
        assert_eq!(threshold_from_histogram(&h, 0).kept, 0);
        assert!(threshold_from_histogram(&h, 0).threshold > 4.0);
    }
}
