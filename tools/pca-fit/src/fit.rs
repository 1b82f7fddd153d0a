//! Fitting: global SVD or PCA, static CPCA (given a clustering), iterative CPCA.
//!
//! Iterative CPCA (Sloan et al. 2003, §3.2): starting from the static fit, each pass
//! (1) reassigns every row to the cluster whose affine subspace reconstructs it best,
//! err_k(x) = ‖x − μ_k‖² − ‖B_k(x − μ_k)‖², keeping its cluster on ties, and (2) refits every
//! cluster's mean and basis by PCA. Step 1 cannot raise the total error (each row picks its
//! smallest error under the current models) and neither can step 2 (PCA is the best affine
//! subspace of its rank for the new members, by Eckart–Young), so the total squared error is
//! non-increasing from pass to pass. For that to hold the ranks stay fixed through the passes:
//! `--rank R` keeps R, and `--energy E` keeps the ranks the static fit chose.

use crate::subspace::{fit_subspace, RankRule, Subspace};
use crate::PcaError;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use formats::npy::DenseMatrix;
use models::pca::{Mode, PcaArchive, PcaModel};
use rayon::prelude::*;

#[derive(Clone, Debug, PartialEq)]
pub struct FitConfig {
    pub mode: Mode,
    pub rank: RankRule,
    /// Iterative CPCA passes at most (0: static).
    pub iterate: usize,
    /// Stop iterating when a pass improves the total squared error by at most this fraction.
    pub tol: f64,
    /// Copied into the model: rows are `output·channels + c`.
    pub channels: usize,
}

/// The model and how it was reached.
#[derive(Clone, Debug)]
pub struct FitResult {
    pub model: PcaModel,
    /// Total squared error (f64 fit, Σ of dropped σ²) of the static fit and after each pass.
    pub error_history: Vec<f64>,
    /// Rows that changed cluster in each pass.
    pub moved: Vec<usize>,
    /// Iteration stopped because a pass moved no row or improved less than `tol`.
    pub converged: bool,
}

/// Checks a clustering of `rows` matrix rows: one label per row, each in 0 … rows − 1 (labels
/// number the clusters 0, 1, …, K − 1, and there are at most as many clusters as rows: a larger
/// label would only make empty clusters, and memory for each). The CLI calls it right after
/// reading the labels, so that the error names the labels file.
pub fn check_labels(labels: &[i32], rows: usize) -> Result<(), PcaError> {
    if labels.len() != rows {
        return Err(PcaError::LabelsLength { labels: labels.len(), rows });
    }
    match labels.iter().enumerate().find(|(_, &v)| v < 0 || v as usize >= rows) {
        Some((row, &v)) if v < 0 => Err(PcaError::NegativeLabel { row, value: i64::from(v) }),
        Some((row, &v)) => Err(PcaError::LabelTooLarge { row, value: i64::from(v), rows }),
        None => Ok(()),
    }
}

/// Fits `data`; `labels` (one per row, cluster count = max + 1) only for [`Mode::Cpca`].
pub fn fit(data: &DenseMatrix, labels: Option<&[i32]>, cfg: &FitConfig) -> Result<FitResult, PcaError> {
    let (rows, cols) = (data.rows, data.cols);
    if rows == 0 || cols == 0 {
        return Err(PcaError::EmptyInput { rows, cols });
    }
    if let Some(i) = data.data.iter().position(|v| !v.is_finite()) {
        return Err(PcaError::NonFinite { row: i / cols, col: i % cols, value: data.data[i] });
    }
    if cfg.channels == 0 || rows % cfg.channels != 0 {
        return Err(PcaError::Channels { rows, channels: cfg.channels });
    }
    if let RankRule::Energy(e) = cfg.rank {
        if !(0.0..=1.0).contains(&e) {
            return Err(PcaError::BadEnergy(e));
        }
    }
    if !cfg.tol.is_finite() || cfg.tol < 0.0 {
        return Err(PcaError::BadTolerance(cfg.tol));
    }
    if cfg.iterate > 0 && cfg.mode != Mode::Cpca {
        return Err(PcaError::IterateNeedsClusters);
    }
    let mut labels: Vec<u32> = match (cfg.mode, labels) {
        (Mode::Cpca, None) => return Err(PcaError::MissingLabels),
        (Mode::Cpca, Some(l)) => {
            check_labels(l, rows)?;
            l.iter().map(|&v| v as u32).collect()
        }
        (mode, Some(_)) => return Err(PcaError::LabelsNotUsed { mode: mode.name() }),
        (_, None) => vec![0; rows],
    };
    let clusters = labels.iter().max().map_or(1, |&m| m as usize + 1);
    let centred = cfg.mode != Mode::Svd;

    let mut fits = fit_all(data, &labels, clusters, centred, &|_| cfg.rank, None)?;
    // Ranks held through the passes (see the module docs).
    let targets: Vec<usize> = match cfg.rank {
        RankRule::Fixed(r) => vec![r; clusters],
        RankRule::Energy(_) => fits.iter().map(|f| f.rank).collect(),
    };
    let mut history = vec![fits.iter().map(|f| f.residual).sum::<f64>()];
    let mut moved = Vec::new();
    let mut converged = false;
    for _ in 0..cfg.iterate {
        let (next, changed) = reassign(data, &labels, &fits);
        moved.push(changed);
        if changed == 0 {
            converged = true;
            break;
        }
        labels = next;
        fits = fit_all(data, &labels, clusters, centred, &|k| RankRule::Fixed(targets[k]), Some(&fits))?;
        let error: f64 = fits.iter().map(|f| f.residual).sum();
        let previous = *history.last().unwrap();
        history.push(error);
        if previous - error <= cfg.tol * previous {
            converged = true;
            break;
        }
    }
    Ok(FitResult {
        model: assemble(cfg, rows, cols, clusters, labels, &fits),
        error_history: history,
        moved,
        converged,
    })
}

/// Members of each cluster, in row order.
fn members_by_cluster(labels: &[u32], clusters: usize) -> Vec<Vec<usize>> {
    let mut m = vec![Vec::new(); clusters];
    for (r, &l) in labels.iter().enumerate() {
        m[l as usize].push(r);
    }
    m
}

/// Fits every cluster. Many clusters run in parallel with sequential SVDs; a few clusters run
/// one after the other with parallel SVDs. An empty cluster keeps its `previous` model (rows
/// may return to it in a later pass) or, without one, is empty.
fn fit_all(
    data: &DenseMatrix,
    labels: &[u32],
    clusters: usize,
    centred: bool,
    rule: &(dyn Fn(usize) -> RankRule + Sync),
    previous: Option<&[Subspace]>,
) -> Result<Vec<Subspace>, PcaError> {
    let members = members_by_cluster(labels, clusters);
    let one = |k: usize, par: Par| -> Result<Subspace, PcaError> {
        match previous {
            Some(prev) if members[k].is_empty() => {
                Ok(Subspace { coefficients: vec![], residual: 0.0, ..prev[k].clone() })
            }
            _ => fit_subspace(&data.data, data.cols, &members[k], centred, rule(k), k, par),
        }
    };
    let threads = rayon::current_num_threads();
    if clusters >= threads {
        (0..clusters).into_par_iter().map(|k| one(k, Par::Seq)).collect()
    } else {
        (0..clusters).map(|k| one(k, Par::rayon(threads))).collect()
    }
}

/// Rows per block in the reassignment GEMM.
const BLOCK_ROWS: usize = 512;

/// Each row's best cluster under the current models (step 1 of a pass), and how many moved.
fn reassign(data: &DenseMatrix, labels: &[u32], fits: &[Subspace]) -> (Vec<u32>, usize) {
    let cols = data.cols;
    // W stacks every cluster's mean and basis rows: one GEMM gives all x·μ_k and x·b_kj.
    let offsets: Vec<usize> = fits
        .iter()
        .scan(0, |o, f| {
            let start = *o;
            *o += 1 + f.rank;
            Some(start)
        })
        .collect();
    let width = fits.iter().map(|f| 1 + f.rank).sum::<usize>();
    let mut w = Vec::with_capacity(width * cols);
    for f in fits {
        w.extend_from_slice(&f.mean);
        w.extend_from_slice(&f.basis);
    }
    let mean_norms: Vec<f64> = fits.iter().map(|f| f.mean.iter().map(|m| m * m).sum()).collect();
    let mean_dot_basis: Vec<Vec<f64>> = fits
        .iter()
        .map(|f| f.basis.chunks_exact(cols).map(|b| b.iter().zip(&f.mean).map(|(x, y)| x * y).sum()).collect())
        .collect();
    let wref = MatRef::from_row_major_slice(&w, width, cols);

    let mut next = labels.to_vec();
    let moved: usize = next
        .par_chunks_mut(BLOCK_ROWS)
        .enumerate()
        .map(|(b, next)| {
            let start = b * BLOCK_ROWS;
            let nb = next.len();
            let x: Vec<f64> = data.data[start * cols..(start + nb) * cols].iter().map(|&v| v as f64).collect();
            let mut g = vec![0.0f64; nb * width];
            matmul(
                MatMut::from_row_major_slice_mut(&mut g, nb, width),
                Accum::Replace,
                MatRef::from_row_major_slice(&x, nb, cols),
                wref.transpose(),
                1.0,
                Par::Seq,
            );
            let mut moved = 0;
            for (i, label) in next.iter_mut().enumerate() {
                let xx: f64 = x[i * cols..(i + 1) * cols].iter().map(|v| v * v).sum();
                let gi = &g[i * width..(i + 1) * width];
                let error = |k: usize| {
                    let o = offsets[k];
                    let centred = xx - 2.0 * gi[o] + mean_norms[k];
                    let projected: f64 =
                        mean_dot_basis[k].iter().enumerate().map(|(j, mb)| (gi[o + 1 + j] - mb).powi(2)).sum();
                    centred - projected
                };
                let current = *label as usize;
                let (mut best, mut best_error) = (current, error(current));
                for k in 0..fits.len() {
                    let e = error(k);
                    if e < best_error {
                        (best, best_error) = (k, e);
                    }
                }
                if best != current {
                    *label = best as u32;
                    moved += 1;
                }
            }
            moved
        })
        .sum();
    (next, moved)
}

/// The float32 model from the f64 fits. Empty clusters are stored with rank 0 and a zero mean.
fn assemble(
    cfg: &FitConfig,
    rows: usize,
    cols: usize,
    clusters: usize,
    labels: Vec<u32>,
    fits: &[Subspace],
) -> PcaModel {
    let members = members_by_cluster(&labels, clusters);
    let ranks: Vec<usize> = (0..clusters).map(|k| if members[k].is_empty() { 0 } else { fits[k].rank }).collect();
    let max_rank = ranks.iter().copied().max().unwrap_or(0);
    let mut means = vec![0.0f32; clusters * cols];
    let mut bases = vec![0.0f32; clusters * max_rank * cols];
    let mut coefficients = vec![0.0f32; rows * max_rank];
    for k in 0..clusters {
        if ranks[k] == 0 && members[k].is_empty() {
            continue;
        }
        let f = &fits[k];
        for (m, &v) in means[k * cols..(k + 1) * cols].iter_mut().zip(&f.mean) {
            *m = v as f32;
        }
        let o = k * max_rank * cols;
        for (b, &v) in bases[o..o + ranks[k] * cols].iter_mut().zip(&f.basis) {
            *b = v as f32;
        }
        for (i, &r) in members[k].iter().enumerate() {
            for j in 0..ranks[k] {
                coefficients[r * max_rank + j] = f.coefficients[i * f.rank + j] as f32;
            }
        }
    }
    PcaModel::from(PcaArchive {
        mode: cfg.mode,
        channels: cfg.channels,
        rows,
        cols,
        clusters,
        max_rank,
        labels: labels.into(),
        ranks: ranks.into(),
        means: means.into(),
        bases: bases.into(),
        coefficients: coefficients.into(),
    })
}
