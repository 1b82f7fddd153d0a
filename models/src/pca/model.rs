//! The compressed transport of a PCA model: K clusters, each a mean and up to R orthonormal
//! basis rows, and per-row coefficients. Global SVD and PCA are the case K = 1 (SVD with a zero
//! mean). The file is [`formats::schema::pca`]'s `.npz`.

pub use formats::schema::pca::{Mode, PcaArchive};

use crate::error::Result;
use formats::npy::DenseMatrix;
use rayon::prelude::*;
use std::path::Path;

/// Rows per parallel block in reconstructions and error sums (fixed, so sums are reproducible).
const BLOCK_ROWS: usize = 1024;

/// A PCA model in memory: the members of its archive ([`PcaArchive`], the on-disk schema that
/// formats owns, with their layout and meaning), owned, and what can be computed from them.
#[derive(Clone, Debug, PartialEq)]
pub struct PcaModel(PcaArchive<'static>);

impl From<PcaArchive<'static>> for PcaModel {
    fn from(archive: PcaArchive<'static>) -> PcaModel {
        PcaModel(archive)
    }
}

/// The members are the archive's: `model.means`, `model.max_rank` and so on.
impl std::ops::Deref for PcaModel {
    type Target = PcaArchive<'static>;

    fn deref(&self) -> &PcaArchive<'static> {
        &self.0
    }
}

/// Squared reconstruction error and squared norm of one cluster's rows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClusterError {
    pub rows: usize,
    pub squared_error: f64,
    pub squared_norm: f64,
}

impl ClusterError {
    /// ‖X − X̂‖² / ‖X‖² (0 for an all-zero cluster reconstructed exactly).
    pub fn relative(&self) -> f64 {
        if self.squared_norm > 0.0 {
            self.squared_error / self.squared_norm
        } else if self.squared_error > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}

impl PcaModel {
    pub fn mean(&self, k: usize) -> &[f32] {
        &self.means[k * self.cols..(k + 1) * self.cols]
    }
    /// Basis vector j of cluster k.
    pub fn basis(&self, k: usize, j: usize) -> &[f32] {
        let o = (k * self.max_rank + j) * self.cols;
        &self.bases[o..o + self.cols]
    }
    /// The coefficients of row i that its cluster uses.
    pub fn row_coefficients(&self, i: usize) -> &[f32] {
        let o = i * self.max_rank;
        &self.coefficients[o..o + self.ranks[self.labels[i] as usize]]
    }

    /// Row i of the approximation, accumulated in f64.
    pub fn reconstruct_row(&self, i: usize, out: &mut [f32]) {
        let k = self.labels[i] as usize;
        let mut acc: Vec<f64> = self.mean(k).iter().map(|&v| v as f64).collect();
        for (j, &c) in self.row_coefficients(i).iter().enumerate() {
            for (a, &b) in acc.iter_mut().zip(self.basis(k, j)) {
                *a += c as f64 * b as f64;
            }
        }
        for (o, a) in out.iter_mut().zip(&acc) {
            *o = *a as f32;
        }
    }

    /// The dense `rows × cols` matrix the model stands for.
    pub fn reconstruct_dense(&self) -> DenseMatrix {
        let mut m = DenseMatrix::zeros(self.rows, self.cols);
        m.data.par_chunks_mut(self.cols).enumerate().for_each(|(i, row)| self.reconstruct_row(i, row));
        m
    }

    /// Per-cluster squared error of the model against `data` (the matrix it was fitted to).
    pub fn cluster_errors(&self, data: &DenseMatrix) -> Vec<ClusterError> {
        assert_eq!((data.rows, data.cols), (self.rows, self.cols));
        let partial: Vec<Vec<ClusterError>> = (0..self.rows.div_ceil(BLOCK_ROWS))
            .into_par_iter()
            .map(|b| {
                let mut e = vec![ClusterError::default(); self.clusters];
                let mut row = vec![0.0f32; self.cols];
                for i in b * BLOCK_ROWS..((b + 1) * BLOCK_ROWS).min(self.rows) {
                    self.reconstruct_row(i, &mut row);
                    let c = &mut e[self.labels[i] as usize];
                    c.rows += 1;
                    for (&x, &y) in data.row(i).iter().zip(&row) {
                        c.squared_error += (x as f64 - y as f64).powi(2);
                        c.squared_norm += x as f64 * x as f64;
                    }
                }
                e
            })
            .collect();
        let mut total = vec![ClusterError::default(); self.clusters];
        for p in &partial {
            for (t, e) in total.iter_mut().zip(p) {
                t.rows += e.rows;
                t.squared_error += e.squared_error;
                t.squared_norm += e.squared_norm;
            }
        }
        total
    }

    /// Bytes a renderer needs: float32 means (not for svd, whose mean is zero), ranks[k]
    /// basis rows per cluster, ranks[label] coefficients per row, and an int32 label per row
    /// when there is more than one cluster. Padding is not counted.
    pub fn storage_bytes(&self) -> usize {
        let used: Vec<bool> = {
            let mut u = vec![false; self.clusters];
            self.labels.iter().for_each(|&l| u[l as usize] = true);
            u
        };
        let means = if self.mode == Mode::Svd { 0 } else { used.iter().filter(|&&u| u).count() * self.cols };
        let bases: usize = self.ranks.iter().map(|r| r * self.cols).sum();
        let coefficients: usize = self.labels.iter().map(|&l| self.ranks[l as usize]).sum();
        let labels = if self.clusters > 1 { self.rows } else { 0 };
        4 * (means + bases + coefficients + labels)
    }

    /// Writes the model's `.npz` ([`formats::schema::pca`]) atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        Ok(self.0.write(path)?)
    }

    /// Reads and validates a model written by [`PcaModel::write`] (or by numpy in that layout).
    pub fn read(path: &Path) -> Result<PcaModel> {
        Ok(PcaModel(PcaArchive::read(path)?))
    }
}
