//! Lloyd's algorithm (Lloyd 1982, "Least squares quantization in PCM"): alternate the
//! assignment step (each row to its nearest centroid) and the update step (each centroid to
//! the mean of its rows) until the centroids stop moving. Both steps can only lower the
//! inertia Σ‖x − c(x)‖², so its history is non-increasing.
//!
//! Stopping: at a fixed point (the labels did not change), at `max_iter`, or when the update
//! step moved the centroids less than the tolerance. Two readings of "less than the tolerance"
//! are offered ([`StopRule`]); the default is scikit-learn's (`sklearn.cluster.KMeans`, `tol`),
//! so that `cluster` and scikit-learn stop at the same point for the same `tol`.

use crate::distance::{block_dots, squared_distance, BLOCK_ROWS};
use crate::points::Points;
use crate::seeding::{default_candidates, kmeans_plus_plus, random_distinct_rows, row_norms, Init};
use crate::ClusterError;
use rayon::prelude::*;

/// Parameters of one k-means run.
#[derive(Clone, Debug, PartialEq)]
pub struct KMeansConfig {
    pub k: usize,
    pub init: Init,
    /// k-means++ candidates per step; `None` = 2 + ⌊ln K⌋ (scikit-learn's greedy default),
    /// `Some(1)` = classic k-means++.
    pub candidates: Option<usize>,
    /// Upper bound on update steps.
    pub max_iter: usize,
    /// Tolerance of the stop rule, relative to the data scale (see [`StopRule`]).
    pub tol: f64,
    /// How the centroid shift is compared with `tol`.
    pub stop: StopRule,
    pub seed: u64,
}

impl KMeansConfig {
    /// k-means++ seeding, at most 300 iterations, `tol = 1e-4`, seed 0.
    pub fn new(k: usize) -> Self {
        KMeansConfig {
            k,
            init: Init::KMeansPlusPlus,
            candidates: None,
            max_iter: 300,
            tol: 1e-4,
            stop: StopRule::TotalShift,
            seed: 0,
        }
    }
}

/// When the centroids have "stopped moving". Δc_k is cluster k's centroid shift in one update
/// step, n the rows, d the columns, x̄ the mean row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopRule {
    /// scikit-learn's rule: Σ_k ‖Δc_k‖² ≤ tol · (1/d) Σ_j Var(x_j), the *summed squared* shift
    /// against the mean per-column variance (population variance; (1/d) Σ_j Var(x_j) =
    /// Σ_i ‖x_i − x̄‖² / (n·d)). `KMeans(tol=T)` and `cluster --tol T` use the same threshold.
    TotalShift,
    /// A stricter rule: max_k ‖Δc_k‖ ≤ tol · σ, the *largest* shift (not squared) against the
    /// RMS distance to the mean, σ² = Σ_i ‖x_i − x̄‖² / n. When tol·K·d ≤ 1 it never stops
    /// before `TotalShift` does (max ≤ tol·σ gives Σ_k ‖Δc_k‖² ≤ K·tol²·σ² ≤ tol·σ²/d).
    /// At the default tol = 1e-4 neither rule fires on the default scene's vertex transport
    /// (SH order 10, cube:16): Lloyd reaches a label fixed point first, as scikit-learn's
    /// does ("strict convergence"), so the two rules give the same run there.
    MaxShift,
}

/// What the run is doing, for progress bars.
#[derive(Clone, Copy, Debug)]
pub enum Progress {
    Seeded {
        potential: f64,
    },
    /// `total_squared_shift` = Σ_k ‖Δc_k‖², `max_shift` = max_k ‖Δc_k‖ of the update step.
    Iteration {
        iteration: usize,
        inertia: f64,
        total_squared_shift: f64,
        max_shift: f64,
    },
}

/// The clustering and how it was reached.
#[derive(Clone, Debug, PartialEq)]
pub struct KMeansResult {
    pub k: usize,
    pub cols: usize,
    /// Cluster of each row, the nearest final centroid (ties to the lower index).
    pub labels: Vec<u32>,
    /// `k × cols`, row-major, in the input's coordinates.
    pub centroids: Vec<f32>,
    /// Rows per cluster.
    pub sizes: Vec<usize>,
    /// Inertia Σ‖x − c(x)‖² after each assignment step; the last entry is `inertia`.
    pub inertia_history: Vec<f64>,
    pub inertia: f64,
    /// Update steps taken.
    pub iterations: usize,
    /// The centroids moved less than the tolerance (or the labels stopped changing) before
    /// `max_iter`.
    pub converged: bool,
    /// Empty clusters re-seeded from the farthest point, over all iterations.
    pub reseeded: usize,
    /// Rows chosen as initial centroids.
    pub seed_rows: Vec<usize>,
    /// k-means++ candidates per step (1 for random init).
    pub candidates: usize,
    /// Σ‖x − x̄‖², the inertia of K = 1, for relative figures.
    pub total_sum_of_squares: f64,
}

/// Runs k-means on `points` in the current rayon pool. Deterministic for a given config:
/// all reductions use a fixed blocking, so the result does not depend on the thread count.
pub fn kmeans(
    points: &Points<'_>,
    cfg: &KMeansConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<KMeansResult, ClusterError> {
    let (n, cols, k) = (points.rows(), points.cols(), cfg.k);
    if k == 0 {
        return Err(ClusterError::ZeroClusters);
    }
    if !cfg.tol.is_finite() || cfg.tol < 0.0 {
        return Err(ClusterError::BadTolerance(cfg.tol));
    }
    let candidates = match cfg.init {
        Init::Random => 1,
        Init::KMeansPlusPlus => cfg.candidates.unwrap_or_else(|| default_candidates(k)),
    };
    if candidates == 0 {
        return Err(ClusterError::ZeroCandidates);
    }
    let distinct = points.distinct_rows_up_to(k);
    if distinct < k {
        return Err(ClusterError::TooFewDistinctRows { k, distinct, rows: n });
    }

    // Centre the data (see `distance`): distances, and so the whole run, are unchanged.
    let mean = points.column_means();
    let centred_data: Vec<f32> = points
        .data()
        .par_chunks(cols)
        .flat_map_iter(|row| row.iter().zip(&mean).map(|(&v, &m)| (v as f64 - m) as f32))
        .collect();
    let centred = Points::new(n, cols, &centred_data)?;
    let norms = row_norms(&centred);
    let total_sum_of_squares: f64 = norms.iter().sum();
    let threshold = match cfg.stop {
        StopRule::TotalShift => cfg.tol * total_sum_of_squares / (n * cols) as f64,
        StopRule::MaxShift => cfg.tol * (total_sum_of_squares / n as f64).sqrt(),
    };

    let seed_rows = match cfg.init {
        Init::Random => random_distinct_rows(&centred, k, cfg.seed),
        Init::KMeansPlusPlus => {
            let (rows, potential) = kmeans_plus_plus(&centred, &norms, k, candidates, cfg.seed);
            progress(Progress::Seeded { potential });
            rows
        }
    };
    let mut centroids: Vec<f32> = seed_rows.iter().flat_map(|&r| centred.row(r).iter().copied()).collect();

    let mut history = Vec::new();
    let mut previous: Option<Vec<u32>> = None;
    let mut converged = false;
    let mut reseeded = 0;
    let mut iterations = 0;
    let mut last = None;
    while iterations < cfg.max_iter {
        let mut a = assign(&centred, &centroids, k);
        history.push(a.inertia);
        if previous.as_ref() == Some(&a.labels) {
            // A fixed point: the update would reproduce the same centroids.
            converged = true;
            last = Some(a);
            break;
        }
        previous = Some(a.labels.clone());
        reseeded += relocate_empty_clusters(&mut a.labels, &a.distances, k);
        let updated = cluster_means(&centred, &a.labels, k);
        let shifts: Vec<f64> = centroids
            .chunks_exact(cols)
            .zip(updated.chunks_exact(cols))
            .map(|(c0, c1)| squared_distance(c0, c1))
            .collect();
        let total_squared_shift: f64 = shifts.iter().sum();
        let max_shift = shifts.iter().copied().fold(0.0f64, f64::max).sqrt();
        centroids = updated;
        iterations += 1;
        progress(Progress::Iteration { iteration: iterations, inertia: a.inertia, total_squared_shift, max_shift });
        let shift = match cfg.stop {
            StopRule::TotalShift => total_squared_shift,
            StopRule::MaxShift => max_shift,
        };
        if shift <= threshold {
            converged = true;
            break;
        }
    }
    let last = match last {
        Some(a) => a,
        None => {
            let a = assign(&centred, &centroids, k);
            history.push(a.inertia);
            a
        }
    };
    let mut sizes = vec![0usize; k];
    for &l in &last.labels {
        sizes[l as usize] += 1;
    }
    let centroids =
        centroids.chunks_exact(cols).flat_map(|c| c.iter().zip(&mean).map(|(&v, &m)| (v as f64 + m) as f32)).collect();
    Ok(KMeansResult {
        k,
        cols,
        labels: last.labels,
        centroids,
        sizes,
        inertia: last.inertia,
        inertia_history: history,
        iterations,
        converged,
        reseeded,
        seed_rows,
        candidates,
        total_sum_of_squares,
    })
}

/// One assignment step.
struct Assignment {
    labels: Vec<u32>,
    /// Exact squared distance of each row to its centroid.
    distances: Vec<f64>,
    inertia: f64,
}

/// Nearest centroid of every row: argmin_j ‖c_j‖² − 2 x·c_j from a blocked GEMM, then the
/// exact f64 distance to the chosen centroid for the inertia.
fn assign(points: &Points<'_>, centroids: &[f32], k: usize) -> Assignment {
    let cols = points.cols();
    let centroid_norms: Vec<f64> =
        centroids.chunks_exact(cols).map(|c| c.iter().map(|&v| v as f64 * v as f64).sum()).collect();
    let n = points.rows();
    let mut labels = vec![0u32; n];
    let mut distances = vec![0.0f64; n];
    let block_inertia: Vec<f64> = labels
        .par_chunks_mut(BLOCK_ROWS)
        .zip(distances.par_chunks_mut(BLOCK_ROWS))
        .zip(points.data().par_chunks(BLOCK_ROWS * cols))
        .map(|((labels, distances), block)| {
            let nb = labels.len();
            let mut dots = vec![0.0f32; nb * k];
            block_dots(block, nb, centroids, k, cols, &mut dots);
            let mut inertia = 0.0;
            for i in 0..nb {
                let d = &dots[i * k..(i + 1) * k];
                let mut best = 0;
                let mut best_score = f64::INFINITY;
                for (j, &dot) in d.iter().enumerate() {
                    let score = centroid_norms[j] - 2.0 * dot as f64;
                    if score < best_score {
                        best_score = score;
                        best = j;
                    }
                }
                labels[i] = best as u32;
                let x = &block[i * cols..(i + 1) * cols];
                distances[i] = squared_distance(x, &centroids[best * cols..(best + 1) * cols]);
                inertia += distances[i];
            }
            inertia
        })
        .collect();
    Assignment { labels, distances, inertia: block_inertia.iter().sum() }
}

/// Gives each empty cluster one row: the rows farthest from their centroids, taken in order of
/// decreasing distance (ties to the lower row), only from clusters that keep at least one row
/// (scikit-learn's `_relocate_empty_clusters`, with that guard added). Returns how many
/// clusters were re-seeded.
fn relocate_empty_clusters(labels: &mut [u32], distances: &[f64], k: usize) -> usize {
    let mut sizes = vec![0usize; k];
    for &l in labels.iter() {
        sizes[l as usize] += 1;
    }
    let empty: Vec<usize> = (0..k).filter(|&j| sizes[j] == 0).collect();
    if empty.is_empty() {
        return 0;
    }
    let mut far: Vec<usize> = (0..labels.len()).collect();
    far.sort_by(|&a, &b| distances[b].total_cmp(&distances[a]).then(a.cmp(&b)));
    let mut far = far.into_iter();
    for &j in &empty {
        // K ≤ rows, so a cluster with two or more rows remains while any cluster is empty.
        let r = far.by_ref().find(|&r| sizes[labels[r] as usize] >= 2).expect("a cluster with two rows");
        sizes[labels[r] as usize] -= 1;
        labels[r] = j as u32;
        sizes[j] = 1;
    }
    empty.len()
}

/// Mean of each cluster's rows, summed in f64 in row order (clusters in parallel).
fn cluster_means(points: &Points<'_>, labels: &[u32], k: usize) -> Vec<f32> {
    let cols = points.cols();
    let mut starts = vec![0usize; k + 1];
    for &l in labels {
        starts[l as usize + 1] += 1;
    }
    for j in 0..k {
        starts[j + 1] += starts[j];
    }
    let mut fill = starts.clone();
    let mut order = vec![0usize; labels.len()];
    for (r, &l) in labels.iter().enumerate() {
        order[fill[l as usize]] = r;
        fill[l as usize] += 1;
    }
    let mut means = vec![0.0f32; k * cols];
    means.par_chunks_mut(cols).enumerate().for_each(|(j, mean)| {
        let members = &order[starts[j]..starts[j + 1]];
        let mut sum = vec![0.0f64; cols];
        for &r in members {
            for (s, &v) in sum.iter_mut().zip(points.row(r)) {
                *s += v as f64;
            }
        }
        let count = members.len().max(1) as f64;
        for (m, s) in mean.iter_mut().zip(&sum) {
            *m = (s / count) as f32;
        }
    });
    means
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_cluster_takes_the_farthest_row_of_a_shared_cluster() {
        // Cluster 2 is empty; row 3 is farthest but alone in cluster 1, so row 1 moves.
        let mut labels = vec![0, 0, 0, 1];
        let distances = [1.0, 5.0, 2.0, 9.0];
        assert_eq!(relocate_empty_clusters(&mut labels, &distances, 3), 1);
        assert_eq!(labels, vec![0, 2, 0, 1]);
    }

    #[test]
    fn cluster_means_are_f64_means() {
        let data = [1.0f32, 2.0, 3.0, 4.0, 10.0, 20.0];
        let points = Points::new(3, 2, &data).unwrap();
        let means = cluster_means(&points, &[1, 1, 0], 2);
        assert_eq!(means, vec![10.0, 20.0, 2.0, 3.0]);
    }
}
