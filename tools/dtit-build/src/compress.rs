//! Row compression: each transfer row (one value per gather, gather order = the square's
//! row-major texel order) goes through the orthonormal non-standard 2-D Haar transform of
//! [`formats::haar::forward_face`] and only its largest coefficients are kept (a non-linear
//! approximation, Hašan et al. 2006 §4; Ng et al. 2003 §4). Because the transform is
//! orthonormal, relighting takes the dot product in wavelet space: row · B = (W row) · (W B).
//!
//! Rows are appended to a CSR matrix as they come, so the precompute holds one dense row per
//! thread and the compressed result, never the dense matrix.

use crate::error::{DtitError, Result};
use formats::haar::{forward_face, HaarScratch};
use formats::sparse::{EnergySearch, KeepRule, Selection, SparseRow};

/// Checks a keep rule for the precompute (the sparse toolkit's own check, in domain terms; the
/// CLI names the flag).
pub fn validate_keep(keep: KeepRule) -> Result<()> {
    keep.validate().map_err(|e| DtitError::option("keep", e.to_string()))
}

/// Per-thread state for compressing rows (no allocation per row).
#[derive(Default)]
pub struct RowCompressor {
    scratch: HaarScratch<f64>,
    coeffs: Vec<f64>,
    selection: Selection<f64>,
}

impl RowCompressor {
    /// Haar-transforms `row` (length side², any power-of-four length) and keeps coefficients by
    /// `keep` (ranked by magnitude; the energy rule's full-sort search). Zero coefficients are
    /// never stored.
    pub fn compress(&mut self, row: &[f64], keep: KeepRule) -> SparseRow {
        self.coeffs.resize(row.len(), 0.0);
        forward_face(row, &mut self.coeffs, &mut self.scratch);
        let kept = self.selection.select(&self.coeffs, keep, None, EnergySearch::FullSort);
        SparseRow { indices: kept.to_vec(), values: kept.iter().map(|&i| self.coeffs[i as usize] as f32).collect() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::haar::inverse_face;
    use formats::sparse::{truncate_rows, CsrBuilder};

    fn decompress(row: &SparseRow, len: usize) -> Vec<f64> {
        let mut coeffs = vec![0.0; len];
        for (&i, &v) in row.indices.iter().zip(&row.values) {
            coeffs[i as usize] = f64::from(v);
        }
        let mut out = vec![0.0; len];
        inverse_face(&coeffs, &mut out, &mut HaarScratch::new());
        out
    }

    #[test]
    fn keeping_everything_round_trips_and_top_k_keeps_the_largest() {
        let row: Vec<f64> = (0..64).map(|i| ((i * 37) % 11) as f64 * 0.1 + if i == 5 { 9.0 } else { 0.0 }).collect();
        let mut c = RowCompressor::default();
        let all = c.compress(&row, KeepRule::Energy(1.0));
        let back = decompress(&all, 64);
        for (a, b) in row.iter().zip(&back) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let top = c.compress(&row, KeepRule::Top(4));
        assert_eq!(top.indices.len(), 4);
        assert!(top.indices.windows(2).all(|w| w[0] < w[1]));
        let smallest_kept = top.values.iter().map(|v| v.abs()).fold(f32::INFINITY, f32::min);
        let largest_dropped = all
            .indices
            .iter()
            .zip(&all.values)
            .filter(|(i, _)| !top.indices.contains(i))
            .map(|(_, v)| v.abs())
            .fold(0.0f32, f32::max);
        assert!(smallest_kept >= largest_dropped);
    }

    #[test]
    fn truncating_a_compressed_matrix_equals_compressing_with_fewer() {
        let mut c = RowCompressor::default();
        let rows: Vec<Vec<f64>> =
            (0..5).map(|r| (0..64).map(|i| ((i * (r + 3)) % 17) as f64 - 8.0).collect()).collect();
        let build = |keep: KeepRule, c: &mut RowCompressor| {
            let mut b = CsrBuilder::new(64);
            for row in &rows {
                b.push(c.compress(row, keep));
            }
            b.finish()
        };
        let wide = build(KeepRule::Top(32), &mut c);
        assert_eq!(truncate_rows(&wide, KeepRule::Top(8), EnergySearch::FullSort), build(KeepRule::Top(8), &mut c));
    }

    #[test]
    fn energy_rule_keeps_enough_energy_and_no_more_than_needed() {
        let row: Vec<f64> = (0..256).map(|i| (i as f64 * 0.37).sin() + 0.01 * i as f64).collect();
        let mut c = RowCompressor::default();
        let total: f64 = row.iter().map(|v| v * v).sum();
        for f in [0.5, 0.9, 0.99] {
            let kept = c.compress(&row, KeepRule::Energy(f));
            let energy: f64 = kept.values.iter().map(|&v| f64::from(v).powi(2)).sum();
            assert!(energy >= f * total * (1.0 - 1e-6), "F={f}: {energy} of {total}");
            let smallest = kept.values.iter().map(|v| f64::from(*v).powi(2)).fold(f64::INFINITY, f64::min);
            assert!(energy - smallest < f * total, "F={f}: one coefficient fewer would have sufficed");
        }
        assert!(validate_keep(KeepRule::Energy(0.0)).is_err() && validate_keep(KeepRule::Energy(1.5)).is_err());
        assert!(validate_keep(KeepRule::Top(0)).is_err() && validate_keep(KeepRule::Top(1)).is_ok());
    }
}
