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
use formats::npz::CsrMatrix;

/// Which wavelet coefficients of a row are kept.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Keep {
    /// The K largest in magnitude (ties: lower index first).
    Top(usize),
    /// The fewest largest coefficients whose squares sum to at least this fraction (0, 1] of
    /// the row's energy Σ c² (the L² error of the row is then ≤ √(1 − F) of its norm).
    Energy(f64),
}

impl Keep {
    pub fn validate(&self) -> Result<()> {
        match *self {
            Keep::Top(0) => Err(DtitError::option("keep", "keeping the top 0 coefficients keeps nothing: keep at least 1")),
            Keep::Energy(f) if !(f > 0.0 && f <= 1.0) => {
                Err(DtitError::option("keep", format!("energy fraction {f}: must be in (0, 1]")))
            }
            _ => Ok(()),
        }
    }
}

/// Per-thread state for compressing rows (no allocation per row).
#[derive(Default)]
pub struct RowCompressor {
    scratch: HaarScratch<f64>,
    coeffs: Vec<f64>,
    order: Vec<u32>,
}

/// A compressed row: sorted column indices and their values.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseRow {
    pub indices: Vec<u32>,
    pub values: Vec<f32>,
}

impl RowCompressor {
    /// Haar-transforms `row` (length side², any power-of-four length) and keeps coefficients by
    /// `keep`. Zero coefficients are never stored.
    pub fn compress(&mut self, row: &[f64], keep: Keep) -> SparseRow {
        self.coeffs.resize(row.len(), 0.0);
        forward_face(row, &mut self.coeffs, &mut self.scratch);
        self.order.clear();
        self.order.extend((0..row.len() as u32).filter(|&i| self.coeffs[i as usize] != 0.0));
        let kept = select_largest(&self.coeffs, &mut self.order, keep);
        SparseRow { indices: kept.to_vec(), values: kept.iter().map(|&i| self.coeffs[i as usize] as f32).collect() }
    }
}

/// Reorders `candidates` (indices into `values`) so that its first n entries, returned sorted
/// by index, are the ones `keep` selects.
fn select_largest<'a>(values: &[f64], candidates: &'a mut [u32], keep: Keep) -> &'a mut [u32] {
    let by_magnitude =
        |a: &u32, b: &u32| values[*b as usize].abs().total_cmp(&values[*a as usize].abs()).then(a.cmp(b));
    let kept = match keep {
        Keep::Top(k) => {
            if candidates.len() > k {
                candidates.select_nth_unstable_by(k, by_magnitude);
            }
            candidates.len().min(k)
        }
        Keep::Energy(fraction) => {
            candidates.sort_unstable_by(by_magnitude);
            let total: f64 = candidates.iter().map(|&i| values[i as usize].powi(2)).sum();
            let goal = fraction * total;
            let mut sum = 0.0;
            let mut n = 0;
            for &i in candidates.iter() {
                if sum >= goal && n > 0 {
                    break;
                }
                sum += values[i as usize].powi(2);
                n += 1;
            }
            n
        }
    };
    let kept = &mut candidates[..kept];
    kept.sort_unstable();
    kept
}

/// Re-selects every row of an already compressed matrix by `keep` (for a sweep over kept
/// coefficients from one precompute: the top K of a row's top K' ≥ K are its top K).
pub fn truncate_rows(m: &CsrMatrix, keep: Keep) -> CsrMatrix {
    let mut builder = CsrBuilder::new(m.cols);
    let mut values = Vec::new();
    let mut order = Vec::new();
    for r in 0..m.rows {
        let (lo, hi) = (m.indptr[r], m.indptr[r + 1]);
        values.clear();
        values.extend(m.data[lo..hi].iter().map(|&v| f64::from(v)));
        order.clear();
        order.extend(0..(hi - lo) as u32);
        let kept = select_largest(&values, &mut order, keep);
        builder.push(SparseRow {
            indices: kept.iter().map(|&i| m.indices[lo + i as usize]).collect(),
            values: kept.iter().map(|&i| m.data[lo + i as usize]).collect(),
        });
    }
    builder.finish()
}

/// Appends sparse rows in order into a CSR matrix.
#[derive(Debug)]
pub struct CsrBuilder {
    matrix: CsrMatrix,
}

impl CsrBuilder {
    pub fn new(cols: usize) -> Self {
        CsrBuilder { matrix: CsrMatrix { rows: 0, cols, indptr: vec![0], indices: Vec::new(), data: Vec::new() } }
    }
    pub fn push(&mut self, row: SparseRow) {
        self.matrix.indices.extend(row.indices);
        self.matrix.data.extend(row.values);
        self.matrix.indptr.push(self.matrix.data.len());
        self.matrix.rows += 1;
    }
    pub fn finish(self) -> CsrMatrix {
        self.matrix
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::haar::inverse_face;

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
        let all = c.compress(&row, Keep::Energy(1.0));
        let back = decompress(&all, 64);
        for (a, b) in row.iter().zip(&back) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        let top = c.compress(&row, Keep::Top(4));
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
        let rows: Vec<Vec<f64>> = (0..5).map(|r| (0..64).map(|i| ((i * (r + 3)) % 17) as f64 - 8.0).collect()).collect();
        let build = |keep: Keep, c: &mut RowCompressor| {
            let mut b = CsrBuilder::new(64);
            for row in &rows {
                b.push(c.compress(row, keep));
            }
            b.finish()
        };
        let wide = build(Keep::Top(32), &mut c);
        assert_eq!(truncate_rows(&wide, Keep::Top(8)), build(Keep::Top(8), &mut c));
    }

    #[test]
    fn energy_rule_keeps_enough_energy_and_no_more_than_needed() {
        let row: Vec<f64> = (0..256).map(|i| (i as f64 * 0.37).sin() + 0.01 * i as f64).collect();
        let mut c = RowCompressor::default();
        let total: f64 = row.iter().map(|v| v * v).sum();
        for f in [0.5, 0.9, 0.99] {
            let kept = c.compress(&row, Keep::Energy(f));
            let energy: f64 = kept.values.iter().map(|&v| f64::from(v).powi(2)).sum();
            assert!(energy >= f * total * (1.0 - 1e-6), "F={f}: {energy} of {total}");
            let smallest = kept.values.iter().map(|v| f64::from(*v).powi(2)).fold(f64::INFINITY, f64::min);
            assert!(energy - smallest < f * total, "F={f}: one coefficient fewer would have sufficed");
        }
        assert!(Keep::Energy(0.0).validate().is_err() && Keep::Energy(1.5).validate().is_err());
        assert!(Keep::Top(0).validate().is_err() && Keep::Top(1).validate().is_ok());
    }
}
