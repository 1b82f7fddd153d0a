//! Initial centroids: K distinct random rows, or k-means++.
//!
//! k-means++ (Arthur & Vassilvitskii 2007, "k-means++: The Advantages of Careful Seeding",
//! §2.2): the first seed is a uniform row; each next seed is drawn with probability
//! proportional to D(x)², the squared distance to the nearest seed so far. The *greedy* variant
//! (§6 of the same paper; scikit-learn's default, `n_local_trials = 2 + ⌊ln K⌋`) draws several
//! candidates per step and keeps the one that lowers the potential Σ D(x)² the most. With one
//! candidate per step it is the classic algorithm.
//!
//! The potential sums are pruned with the triangle inequality (see [`kmeans_plus_plus`]).
//!
//! Randomness: step s draws from `Rng::for_stream(seed, s)`, so the seeds depend on the seed
//! alone; all sums run over fixed row blocks reduced in order, so they do not depend on the
//! thread count either.

use crate::distance::{dot, refined_distance, squared_distance, squared_norm, BLOCK_ROWS};
use crate::points::{Points, RowKey};
use rayon::prelude::*;
use rng::Rng;
use std::collections::HashSet;

/// How the initial centroids are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Init {
    /// k-means++ D²-weighted seeding (greedy with `candidates` draws per step).
    #[serde(rename = "kmeans++")]
    KMeansPlusPlus,
    /// K distinct rows drawn uniformly without replacement.
    Random,
}

/// scikit-learn's number of local trials per k-means++ step: 2 + ⌊ln K⌋.
pub fn default_candidates(k: usize) -> usize {
    2 + (k as f64).ln().floor() as usize
}

/// Uniform index in `0..n`.
fn uniform_index(rng: &mut Rng, n: usize) -> usize {
    ((rng.next_f64() * n as f64) as usize).min(n - 1)
}

/// K rows with pairwise distinct values, uniformly at random (a partial Fisher–Yates shuffle
/// that skips duplicates of rows already taken). The caller has checked that K distinct rows
/// exist.
pub fn random_distinct_rows(points: &Points<'_>, k: usize, seed: u64) -> Vec<usize> {
    let n = points.rows();
    let mut rng = Rng::for_stream(seed, 0);
    let mut order: Vec<usize> = (0..n).collect();
    let mut taken = HashSet::new();
    let mut chosen = Vec::with_capacity(k);
    for i in 0..n {
        let j = i + uniform_index(&mut rng, n - i);
        order.swap(i, j);
        if taken.insert(RowKey(points.row(order[i]))) {
            chosen.push(order[i]);
            if chosen.len() == k {
                break;
            }
        }
    }
    chosen
}

/// k-means++ seeds (row indices) and the final potential Σ D(x)². `norms` are ‖x‖² per row.
/// The caller has checked that K distinct rows exist, so the potential stays positive until
/// K seeds are chosen.
///
/// Each step needs, for every candidate c, Σ_x min(D(x)², ‖x − c‖²). Most rows cannot be
/// helped by c, which the triangle inequality shows without touching them: with s(x) the
/// seed nearest x, ‖x − c‖ ≥ ‖c − s(x)‖ − D(x), so ‖c − s(x)‖ ≥ 2·D(x) gives ‖x − c‖ ≥ D(x)
/// (Elkan 2003, "Using the triangle inequality to accelerate k-means", Lemma 1; applied to
/// k-means++ as in Raff 2021, "Exact acceleration of k-means++ and k-means‖"). Only the K
/// distances ‖c − s‖ per candidate are computed for every seed; x·c only for rows that pass
/// the test, which as the seeds multiply are fewer and fewer. The result is the unpruned one:
/// a pruned row's term is D(x)² either way.
pub fn kmeans_plus_plus(
    points: &Points<'_>,
    norms: &[f64],
    k: usize,
    candidates: usize,
    seed: u64,
) -> (Vec<usize>, f64) {
    let n = points.rows();
    let first = uniform_index(&mut Rng::for_stream(seed, 0), n);
    let mut chosen = vec![first];
    let mut nearest: Vec<f64> = (0..n).into_par_iter().map(|r| distance(points, norms, r, first)).collect();
    // Index (into `chosen`) of the seed nearest each row.
    let mut owner = vec![0u32; n];
    let mut prefix = vec![0.0f64; n];
    for step in 1..k {
        let mut rng = Rng::for_stream(seed, step as u64);
        let mut acc = 0.0;
        for (p, d) in prefix.iter_mut().zip(&nearest) {
            acc += d;
            *p = acc;
        }
        let potential = acc;
        let picks: Vec<usize> = (0..candidates)
            .map(|_| {
                let target = rng.next_f64() * potential;
                // The first row whose cumulative weight exceeds the target has D² > 0.
                let i = prefix.partition_point(|&c| c <= target);
                if i < n {
                    i
                } else {
                    // Rounding put the target at the very end: take the last weighted row.
                    nearest.iter().rposition(|&d| d > 0.0).expect("positive potential")
                }
            })
            .collect();
        let m = picks.len();
        // ‖c_j − s‖² / 4 for every candidate j and seed s: rows of s with D(x)² at most that
        // are pruned (a margin covers the rounding of the distances).
        let prune: Vec<f64> = (0..m * chosen.len())
            .into_par_iter()
            .map(|t| {
                0.25 * (1.0 - PRUNE_MARGIN)
                    * squared_distance(points.row(picks[t / chosen.len()]), points.row(chosen[t % chosen.len()]))
            })
            .collect();
        // min(D(x)², ‖x − c_j‖²) for every row and candidate, row-major `n × m`.
        let mut dist = vec![0.0f64; n * m];
        let block_potentials: Vec<Vec<f64>> = dist
            .par_chunks_mut(BLOCK_ROWS * m)
            .enumerate()
            .map(|(b, drows)| {
                let mut s = vec![0.0f64; m];
                for (i, row) in drows.chunks_exact_mut(m).enumerate() {
                    let r = b * BLOCK_ROWS + i;
                    let d0 = nearest[r];
                    let o = owner[r] as usize;
                    for (j, d) in row.iter_mut().enumerate() {
                        *d = if prune[j * chosen.len() + o] >= d0 {
                            d0
                        } else {
                            distance(points, norms, r, picks[j]).min(d0)
                        };
                        s[j] += *d;
                    }
                }
                s
            })
            .collect();
        // Potential after adding each candidate, summed over fixed blocks in order.
        let mut totals = vec![0.0f64; m];
        for b in &block_potentials {
            for (t, v) in totals.iter_mut().zip(b) {
                *t += v;
            }
        }
        let best = (0..m).fold(0, |b, c| if totals[c] < totals[b] { c } else { b });
        let index = chosen.len() as u32;
        for ((d0, o), row) in nearest.iter_mut().zip(owner.iter_mut()).zip(dist.chunks_exact(m)) {
            if row[best] < *d0 {
                (*d0, *o) = (row[best], index);
            }
        }
        chosen.push(picks[best]);
    }
    let potential = nearest.iter().sum();
    (chosen, potential)
}

/// Relative slack of the pruning test: distances carry float32 rounding (~10⁻⁶ relative), and
/// a row pruned by mistake would only keep a D(x)² larger than the truth by as much.
const PRUNE_MARGIN: f64 = 1e-4;

/// ‖x_r − x_c‖² through the expansion with a float32 dot product, recomputed directly where it
/// cancels ([`refined_distance`]); exactly 0 for r = c.
fn distance(points: &Points<'_>, norms: &[f64], r: usize, c: usize) -> f64 {
    if r == c {
        return 0.0;
    }
    let (x, y) = (points.row(r), points.row(c));
    refined_distance(x, norms[r], y, norms[c], dot(x, y))
}

/// ‖x‖² for every row.
pub fn row_norms(points: &Points<'_>) -> Vec<f64> {
    (0..points.rows()).into_par_iter().map(|i| squared_norm(points.row(i))).collect()
}
