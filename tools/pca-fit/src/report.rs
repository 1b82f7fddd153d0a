//! What a fit's sidecar and report record: the request (`parameters`), the model's size and
//! error (`statistics`), and the full report written beside the model.

use crate::fit::{FitConfig, FitResult};
use crate::subspace::RankRule;
use models::pca::model::ClusterError;
use serde::Serialize;
use std::path::PathBuf;

/// The sidecar's `parameters` of a PCA model (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameters {
    /// `svd`, `pca` or `cpca`.
    pub mode: &'static str,
    /// The fixed rank, or the kept variance fraction (one of the two is null).
    pub rank: Option<usize>,
    pub energy: Option<f64>,
    pub iterate: usize,
    pub tol: f64,
    /// The input matrix and labels as given, and the input sidecar's kind.
    pub input: PathBuf,
    pub labels: Option<PathBuf>,
    pub input_kind: formats::sidecar::SidecarKind,
}

impl Parameters {
    pub fn new(
        config: &FitConfig,
        input: PathBuf,
        labels: Option<PathBuf>,
        input_kind: formats::sidecar::SidecarKind,
    ) -> Parameters {
        let (rank, energy) = match config.rank {
            RankRule::Fixed(r) => (Some(r), None),
            RankRule::Energy(e) => (None, Some(e)),
        };
        Parameters {
            mode: config.mode.name(),
            rank,
            energy,
            iterate: config.iterate,
            tol: config.tol,
            input,
            labels,
            input_kind,
        }
    }
}

/// The model's error over the whole matrix, from its per-cluster errors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitError {
    pub squared_error: f64,
    pub squared_norm: f64,
    /// ‖X − X̂‖² / ‖X‖² (0 for an all-zero matrix).
    pub relative: f64,
}

impl FitError {
    pub fn new(errors: &[ClusterError]) -> FitError {
        let squared_error: f64 = errors.iter().map(|e| e.squared_error).sum();
        let squared_norm: f64 = errors.iter().map(|e| e.squared_norm).sum();
        let relative = if squared_norm > 0.0 { squared_error / squared_norm } else { 0.0 };
        FitError { squared_error, squared_norm, relative }
    }
}

/// The sidecar's `statistics` of a PCA model.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistics {
    pub clusters: usize,
    pub max_rank: usize,
    pub relative_squared_error: f64,
    pub storage_bytes: usize,
    pub dense_bytes: usize,
    /// Iterative passes run.
    pub passes: usize,
    pub threads: usize,
    /// Seconds spent fitting.
    pub seconds: f64,
}

impl Statistics {
    pub fn new(result: &FitResult, error: &FitError, threads: usize, seconds: f64) -> Statistics {
        let m = &result.model;
        Statistics {
            clusters: m.clusters,
            max_rank: m.max_rank,
            relative_squared_error: error.relative,
            storage_bytes: m.storage_bytes(),
            dense_bytes: 4 * m.rows * m.cols,
            passes: result.moved.len(),
            threads,
            seconds,
        }
    }
}

/// One cluster's line of the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClusterReport {
    pub cluster: usize,
    pub rows: usize,
    pub rank: usize,
    pub squared_error: f64,
    pub relative_squared_error: f64,
}

/// `MODEL.report.json`: everything about the fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report<'r> {
    /// `pca-fit <version>`.
    pub tool: String,
    pub input: PathBuf,
    pub rows: usize,
    pub cols: usize,
    pub parameters: Parameters,
    pub clusters: usize,
    pub ranks: &'r [usize],
    pub relative_squared_error: f64,
    pub squared_error: f64,
    pub squared_norm: f64,
    pub per_cluster: Vec<ClusterReport>,
    pub storage_bytes: usize,
    pub dense_bytes: usize,
    pub compression_ratio: f64,
    pub fit_error_history: &'r [f64],
    pub relative_fit_error_history: Vec<f64>,
    pub rows_moved_per_pass: &'r [usize],
    pub converged: bool,
    pub threads: usize,
    pub seconds: Seconds,
}

/// Wall-clock seconds of a fit's stages.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Seconds {
    pub read: f64,
    pub fit: f64,
    pub total: f64,
}

impl<'r> Report<'r> {
    pub fn new(
        tool: String,
        result: &'r FitResult,
        errors: &[ClusterError],
        parameters: Parameters,
        threads: usize,
        seconds: Seconds,
    ) -> Self {
        let m = &result.model;
        let error = FitError::new(errors);
        let (storage, dense) = (m.storage_bytes(), 4 * m.rows * m.cols);
        Report {
            tool,
            input: parameters.input.clone(),
            rows: m.rows,
            cols: m.cols,
            parameters,
            clusters: m.clusters,
            ranks: &m.ranks,
            relative_squared_error: error.relative,
            squared_error: error.squared_error,
            squared_norm: error.squared_norm,
            per_cluster: (errors.iter().enumerate())
                .map(|(k, e)| ClusterReport {
                    cluster: k,
                    rows: e.rows,
                    rank: m.ranks[k],
                    squared_error: e.squared_error,
                    relative_squared_error: e.relative(),
                })
                .collect(),
            storage_bytes: storage,
            dense_bytes: dense,
            compression_ratio: dense as f64 / storage.max(1) as f64,
            fit_error_history: &result.error_history,
            relative_fit_error_history: (result.error_history.iter())
                .map(|e| e / error.squared_norm.max(f64::MIN_POSITIVE))
                .collect(),
            rows_moved_per_pass: &result.moved,
            converged: result.converged,
            threads,
            seconds,
        }
    }
}
