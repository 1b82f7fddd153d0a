//! The compressed transport: K clusters, each a mean and up to R orthonormal basis rows, and
//! per-row coefficients. Global SVD and PCA are the case K = 1 (SVD with a zero mean).
//!
//! ## `.npz` layout (read with `numpy.load`)
//!
//! | member         | dtype   | shape      | meaning                                             |
//! |----------------|---------|------------|-----------------------------------------------------|
//! | `mode`         | `\|S4`  | ()         | `b'svd'`, `b'pca'` or `b'cpca'`                      |
//! | `channels`     | int64   | ()         | 1 or 3: matrix row `o·channels + c` is channel c of output o |
//! | `labels`       | int32   | (n,)       | cluster of each row (all 0 for svd/pca)             |
//! | `ranks`        | int32   | (K,)       | components kept by each cluster (0 for an empty one)|
//! | `means`        | float32 | (K, d)     | cluster means (zero for svd and empty clusters)     |
//! | `bases`        | float32 | (K, R, d)  | orthonormal rows; `bases[k, j]` is zero for j ≥ ranks[k] |
//! | `coefficients` | float32 | (n, R)     | row i's coordinates; zero for j ≥ ranks[labels[i]]  |
//!
//! R is the largest rank. The zero padding makes the reconstruction one expression:
//!
//! ```python
//! m = np.load("model.npz")
//! X = m["means"][m["labels"]] + np.einsum("ir,ird->id", m["coefficients"], m["bases"][m["labels"]])
//! # or, with less memory:
//! for k in range(len(m["ranks"])):
//!     rows = m["labels"] == k
//!     X[rows] = m["means"][k] + m["coefficients"][rows] @ m["bases"][k]
//! ```

use crate::{Mode, PcaError};
use formats::npy::{DenseMatrix, NpyArray, NpyElement};
use formats::npz::{NpzReader, NpzWriter};
use rayon::prelude::*;
use std::path::Path;

/// Rows per parallel block in reconstructions and error sums (fixed, so sums are reproducible).
const BLOCK_ROWS: usize = 1024;

#[derive(Clone, Debug, PartialEq)]
pub struct PcaModel {
    pub mode: Mode,
    pub channels: usize,
    pub rows: usize,
    pub cols: usize,
    pub clusters: usize,
    /// R, the width of `coefficients` and the depth of `bases`.
    pub max_rank: usize,
    pub labels: Vec<u32>,
    pub ranks: Vec<usize>,
    /// `clusters × cols`.
    pub means: Vec<f32>,
    /// `clusters × max_rank × cols`.
    pub bases: Vec<f32>,
    /// `rows × max_rank`.
    pub coefficients: Vec<f32>,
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

    /// Writes the `.npz` described in the module docs, atomically.
    pub fn write(&self, path: &Path) -> Result<(), PcaError> {
        let mut npz = NpzWriter::new();
        npz.add_bytes_scalar("mode", self.mode.name().as_bytes());
        npz.add("channels", &NpyArray { shape: vec![], data: vec![self.channels as i64] });
        npz.add("labels", &NpyArray { shape: vec![self.rows], data: self.labels.iter().map(|&l| l as i32).collect() });
        npz.add("ranks", &NpyArray { shape: vec![self.clusters], data: self.ranks.iter().map(|&r| r as i32).collect() });
        npz.add("means", &NpyArray { shape: vec![self.clusters, self.cols], data: self.means.clone() });
        npz.add(
            "bases",
            &NpyArray { shape: vec![self.clusters, self.max_rank, self.cols], data: self.bases.clone() },
        );
        npz.add("coefficients", &NpyArray { shape: vec![self.rows, self.max_rank], data: self.coefficients.clone() });
        npz.write(path)?;
        Ok(())
    }

    /// Reads and validates a model written by [`PcaModel::write`] (or by numpy in that layout).
    pub fn read(path: &Path) -> Result<PcaModel, PcaError> {
        let bad = |what: String| PcaError::BadModel { path: path.to_owned(), what };
        let mut npz = NpzReader::open(path)?;
        fn member<T: NpyElement>(npz: &mut NpzReader, name: &str, rank: usize, path: &Path) -> Result<NpyArray<T>, PcaError> {
            let a = npz.get::<T>(name)?;
            if a.shape.len() != rank {
                return Err(PcaError::BadModel {
                    path: path.to_owned(),
                    what: format!("`{name}` has shape {:?}, expected {rank} dimensions", a.shape),
                });
            }
            Ok(a)
        }
        let mode_bytes = npz.get_bytes_scalar("mode")?;
        let mode = Mode::from_name(std::str::from_utf8(&mode_bytes).unwrap_or("").trim_end_matches('\0'))
            .ok_or_else(|| bad(format!("`mode` is {:?}, expected svd, pca or cpca", String::from_utf8_lossy(&mode_bytes))))?;
        let channels = member::<i64>(&mut npz, "channels", 0, path)?.data[0];
        let labels = member::<i32>(&mut npz, "labels", 1, path)?;
        let ranks = member::<i32>(&mut npz, "ranks", 1, path)?;
        let means = member::<f32>(&mut npz, "means", 2, path)?;
        let bases = member::<f32>(&mut npz, "bases", 3, path)?;
        let coefficients = member::<f32>(&mut npz, "coefficients", 2, path)?;
        let (rows, clusters, cols, max_rank) = (labels.shape[0], ranks.shape[0], means.shape[1], bases.shape[1]);
        if channels != 1 && channels != 3 {
            return Err(bad(format!("`channels` is {channels}, expected 1 or 3")));
        }
        if means.shape[0] != clusters || bases.shape != [clusters, max_rank, cols] || coefficients.shape != [rows, max_rank] {
            return Err(bad(format!(
                "inconsistent shapes: labels {:?}, ranks {:?}, means {:?}, bases {:?}, coefficients {:?}",
                labels.shape, ranks.shape, means.shape, bases.shape, coefficients.shape
            )));
        }
        if rows % channels as usize != 0 {
            return Err(bad(format!("{rows} rows are not a multiple of {channels} channels")));
        }
        if let Some((i, &l)) = labels.data.iter().enumerate().find(|(_, &l)| l < 0 || l as usize >= clusters) {
            return Err(bad(format!("labels[{i}] = {l} is not a cluster in 0..{clusters}")));
        }
        if let Some((k, &r)) = ranks.data.iter().enumerate().find(|(_, &r)| r < 0 || r as usize > max_rank) {
            return Err(bad(format!("ranks[{k}] = {r} is not in 0..={max_rank}")));
        }
        for (name, data) in [("means", &means.data), ("bases", &bases.data), ("coefficients", &coefficients.data)] {
            if let Some(i) = data.iter().position(|v| !v.is_finite()) {
                return Err(bad(format!("`{name}` holds a non-finite value at flat index {i}")));
            }
        }
        Ok(PcaModel {
            mode,
            channels: channels as usize,
            rows,
            cols,
            clusters,
            max_rank,
            labels: labels.data.iter().map(|&l| l as u32).collect(),
            ranks: ranks.data.iter().map(|&r| r as usize).collect(),
            means: means.data,
            bases: bases.data,
            coefficients: coefficients.data,
        })
    }
}
