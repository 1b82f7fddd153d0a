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
#[derive(Clone, Copy, Debug, PartialEq)]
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
            Keep::Top(0) => Err(DtitError::Parameter("--keep-top 0 keeps nothing: give at least 1".into())),
            Keep::Energy(f) if !(f > 0.0 && f <= 1.0) => {
                Err(DtitError::Parameter(format!("--keep-energy {f}: must be in (0, 1]")))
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
        let coeffs = &self.coeffs;
        let by_magnitude =
            |a: &u32, b: &u32| coeffs[*b as usize].abs().total_cmp(&coeffs[*a as usize].abs()).then(a.cmp(b));
        let kept = match keep {
            Keep::Top(k) => {
                if self.order.len() > k {
                    self.order.select_nth_unstable_by(k, by_magnitude);
                    self.order.truncate(k);
                }
                self.order.len()
            }
            Keep::Energy(fraction) => {
                self.order.sort_unstable_by(by_magnitude);
                let total: f64 = self.order.iter().map(|&i| coeffs[i as usize].powi(2)).sum();
                let goal = fraction * total;
                let mut sum = 0.0;
                let mut n = 0;
                for &i in &self.order {
                    if sum >= goal && n > 0 {
                        break;
                    }
                    sum += coeffs[i as usize].powi(2);
                    n += 1;
                }
                n
            }
        };
        let kept_indices = &mut self.order[..kept];
        kept_indices.sort_unstable();
        SparseRow {
            indices: kept_indices.to_vec(),
            values: kept_indices.iter().map(|&i| coeffs[i as usize] as f32).collect(),
        }
    }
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
