//! SVD, PCA and clustered-PCA models (`kind: "pca-model"`, written by `pca-fit`): K clusters,
//! each a mean and up to R orthonormal basis rows, and per-row coefficients. Global SVD and PCA
//! are the case K = 1 (SVD with a zero mean).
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

use crate::npy::{NpyArray, NpyElement};
use crate::npz::{NpzReader, NpzWriter};
use crate::FormatError;
use std::borrow::Cow;
use std::path::Path;

/// What was fitted (the `mode` member).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// One global truncated SVD, no centring.
    Svd,
    /// One global PCA (mean-centred).
    Pca,
    /// Clustered PCA: per cluster a mean and R components.
    Cpca,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Svd => "svd",
            Mode::Pca => "pca",
            Mode::Cpca => "cpca",
        }
    }
    pub fn from_name(s: &str) -> Option<Mode> {
        [Mode::Svd, Mode::Pca, Mode::Cpca].into_iter().find(|m| m.name() == s)
    }
}

/// The members of a model archive: borrowed to write, owned when read.
#[derive(Clone, Debug, PartialEq)]
pub struct PcaArchive<'a> {
    pub mode: Mode,
    pub channels: usize,
    pub rows: usize,
    pub cols: usize,
    pub clusters: usize,
    /// R, the width of `coefficients` and the depth of `bases`.
    pub max_rank: usize,
    pub labels: Cow<'a, [u32]>,
    pub ranks: Cow<'a, [usize]>,
    /// `clusters × cols`.
    pub means: Cow<'a, [f32]>,
    /// `clusters × max_rank × cols`.
    pub bases: Cow<'a, [f32]>,
    /// `rows × max_rank`.
    pub coefficients: Cow<'a, [f32]>,
}

impl PcaArchive<'_> {
    /// Writes the `.npz` described in the module docs, atomically.
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        let mut npz = NpzWriter::new();
        npz.add_bytes_scalar("mode", self.mode.name().as_bytes());
        npz.add_slice("channels", &[], &[self.channels as i64]);
        let labels: Vec<i32> = self.labels.iter().map(|&l| l as i32).collect();
        npz.add_slice("labels", &[self.rows], &labels);
        let ranks: Vec<i32> = self.ranks.iter().map(|&r| r as i32).collect();
        npz.add_slice("ranks", &[self.clusters], &ranks);
        npz.add_slice("means", &[self.clusters, self.cols], &self.means);
        npz.add_slice("bases", &[self.clusters, self.max_rank, self.cols], &self.bases);
        npz.add_slice("coefficients", &[self.rows, self.max_rank], &self.coefficients);
        npz.write(path)
    }

    /// Reads and validates a model written by [`PcaArchive::write`] (or by numpy in that
    /// layout): every member present with its dtype and rank, the shapes consistent, labels and
    /// ranks in range, every value finite.
    pub fn read(path: &Path) -> crate::Result<PcaArchive<'static>> {
        let bad = |what: String| FormatError::invalid(path, format!("not a pca-fit model: {what}"));
        let mut npz = NpzReader::open(path)?;
        fn member<T: NpyElement>(
            npz: &mut NpzReader,
            name: &str,
            rank: usize,
            path: &Path,
        ) -> crate::Result<NpyArray<T>> {
            let a = npz.get::<T>(name)?;
            if a.shape.len() != rank {
                return Err(FormatError::invalid(
                    path,
                    format!("not a pca-fit model: `{name}` has shape {:?}, expected {rank} dimensions", a.shape),
                ));
            }
            Ok(a)
        }
        let mode_bytes = npz.get_bytes_scalar("mode")?;
        let mode = Mode::from_name(std::str::from_utf8(&mode_bytes).unwrap_or("").trim_end_matches('\0')).ok_or_else(
            || bad(format!("`mode` is {:?}, expected svd, pca or cpca", String::from_utf8_lossy(&mode_bytes))),
        )?;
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
        if means.shape[0] != clusters
            || bases.shape != [clusters, max_rank, cols]
            || coefficients.shape != [rows, max_rank]
        {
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
        Ok(PcaArchive {
            mode,
            channels: channels as usize,
            rows,
            cols,
            clusters,
            max_rank,
            labels: labels.data.iter().map(|&l| l as u32).collect(),
            ranks: ranks.data.iter().map(|&r| r as usize).collect(),
            means: means.data.into(),
            bases: bases.data.into(),
            coefficients: coefficients.data.into(),
        })
    }
}
