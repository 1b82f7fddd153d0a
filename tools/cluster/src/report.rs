//! What a clustering's sidecars and report record: the request (`parameters`), how the run
//! went (`statistics`), and the full report written beside the labels.

use crate::lloyd::{KMeansConfig, KMeansResult, StopRule};
use crate::seeding::Init;
use serde::Serialize;
use std::path::PathBuf;

/// The sidecars' `parameters` of a clustering (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameters {
    pub k: usize,
    pub init: Init,
    /// k-means++ candidates per step as run (1 for random seeding).
    pub candidates: usize,
    pub max_iter: usize,
    pub tol: f64,
    pub stop: StopRule,
    pub seed: u64,
    /// The input matrix as given, its sidecar's kind and its shape.
    pub input: PathBuf,
    pub input_kind: formats::sidecar::SidecarKind,
    pub input_shape: [usize; 2],
}

impl Parameters {
    pub fn new(
        config: &KMeansConfig,
        result: &KMeansResult,
        input: PathBuf,
        input_kind: formats::sidecar::SidecarKind,
    ) -> Parameters {
        Parameters {
            k: result.k,
            init: config.init,
            candidates: result.candidates,
            max_iter: config.max_iter,
            tol: config.tol,
            stop: config.stop,
            seed: config.seed,
            input,
            input_kind,
            input_shape: [result.labels.len(), result.cols],
        }
    }
}

/// The sidecars' `statistics` of a clustering.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statistics {
    pub iterations: usize,
    pub converged: bool,
    pub inertia: f64,
    /// Inertia over the total sum of squares (the inertia of K = 1).
    pub relative_inertia: f64,
    pub reseeded_clusters: usize,
    pub threads: usize,
    /// Seconds spent clustering.
    pub seconds: f64,
}

impl Statistics {
    pub fn new(result: &KMeansResult, threads: usize, seconds: f64) -> Statistics {
        Statistics {
            iterations: result.iterations,
            converged: result.converged,
            inertia: result.inertia,
            relative_inertia: result.relative_inertia(),
            reseeded_clusters: result.reseeded,
            threads,
            seconds,
        }
    }
}

/// `LABELS.report.json`: everything about the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report<'r> {
    /// `cluster <version>`.
    pub tool: String,
    pub input: PathBuf,
    pub rows: usize,
    pub cols: usize,
    pub parameters: Parameters,
    pub iterations: usize,
    pub converged: bool,
    pub inertia: f64,
    pub inertia_history: &'r [f64],
    pub total_sum_of_squares: f64,
    pub relative_inertia: f64,
    pub reseeded_clusters: usize,
    pub cluster_sizes: &'r [usize],
    pub seed_rows: &'r [usize],
    pub threads: usize,
    pub seconds: Seconds,
}

/// Wall-clock seconds of a run's stages.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Seconds {
    pub read: f64,
    pub cluster: f64,
    pub total: f64,
}

impl<'r> Report<'r> {
    pub fn new(
        tool: String,
        result: &'r KMeansResult,
        parameters: Parameters,
        threads: usize,
        seconds: Seconds,
    ) -> Self {
        Report {
            tool,
            input: parameters.input.clone(),
            rows: result.labels.len(),
            cols: result.cols,
            parameters,
            iterations: result.iterations,
            converged: result.converged,
            inertia: result.inertia,
            inertia_history: &result.inertia_history,
            total_sum_of_squares: result.total_sum_of_squares,
            relative_inertia: result.relative_inertia(),
            reseeded_clusters: result.reseeded,
            cluster_sizes: &result.sizes,
            seed_rows: &result.seed_rows,
            threads,
            seconds,
        }
    }
}

impl KMeansResult {
    /// Inertia over the total sum of squares.
    pub fn relative_inertia(&self) -> f64 {
        self.inertia / self.total_sum_of_squares.max(f64::MIN_POSITIVE)
    }
}
