//! Initial centroids: K distinct random rows, or k-means++.
//!
//! k-means++ (Arthur & Vassilvitskii 2007, "k-means++: The Advantages of Careful Seeding",
//! §2.2): the first seed is a uniform row; each next seed is drawn with probability
//! proportional to D(x)², the squared distance to the nearest seed so far. The *greedy* variant
//! (§6 of the same paper; scikit-learn's default, `n_local_trials = 2 + ⌊ln K⌋`) draws several
//! candidates per step and keeps the one that lowers the potential Σ D(x)² the most. With one
//! candidate per step it is the classic algorithm.
//!
//! Randomness: step s draws from `Rng::for_stream(seed, s)`, so the seeds depend on the seed
//! alone; all sums run over fixed row blocks reduced in order, so they do not depend on the
//! thread count either.

use crate::distance::{block_dots, refined_distance, squared_norm, BLOCK_ROWS};
use crate::points::{Points, RowKey};
use rayon::prelude::*;
use std::collections::HashSet;
use trace::sampling::Rng;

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
pub fn random_distinct_rows(points: &Points, k: usize, seed: u64) -> Vec<usize> {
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
pub fn kmeans_plus_plus(points: &Points, norms: &[f64], k: usize, candidates: usize, seed: u64) -> (Vec<usize>, f64) {
    let n = points.rows();
    let first = uniform_index(&mut Rng::for_stream(seed, 0), n);
    let mut chosen = vec![first];
    let mut nearest = distances_to(points, norms, &[first]);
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
        let dist = distances_to(points, norms, &picks);
        // Potential after adding each candidate, summed over fixed blocks in order.
        let block_potentials: Vec<Vec<f64>> = dist
            .par_chunks(BLOCK_ROWS * picks.len())
            .zip(nearest.par_chunks(BLOCK_ROWS))
            .map(|(drows, near)| {
                let mut s = vec![0.0f64; picks.len()];
                for (row, &d0) in drows.chunks_exact(picks.len()).zip(near) {
                    for (acc, &d) in s.iter_mut().zip(row) {
                        *acc += d.min(d0);
                    }
                }
                s
            })
            .collect();
        let mut totals = vec![0.0f64; picks.len()];
        for b in &block_potentials {
            for (t, v) in totals.iter_mut().zip(b) {
                *t += v;
            }
        }
        let best = (0..picks.len()).fold(0, |b, c| if totals[c] < totals[b] { c } else { b });
        for (d0, row) in nearest.iter_mut().zip(dist.chunks_exact(picks.len())) {
            *d0 = d0.min(row[best]);
        }
        chosen.push(picks[best]);
    }
    let potential = nearest.iter().sum();
    (chosen, potential)
}

/// Squared distances of every row to the rows `centres` of `points`, row-major
/// (`rows × centres.len()`).
fn distances_to(points: &Points, norms: &[f64], centres: &[usize]) -> Vec<f64> {
    let cols = points.cols();
    let m = centres.len();
    let centre_data: Vec<f32> = centres.iter().flat_map(|&c| points.row(c).iter().copied()).collect();
    let mut out = vec![0.0f64; points.rows() * m];
    out.par_chunks_mut(BLOCK_ROWS * m)
        .zip(points.data().par_chunks(BLOCK_ROWS * cols))
        .enumerate()
        .for_each(|(b, (out, block))| {
            let nb = block.len() / cols;
            let mut dots = vec![0.0f32; nb * m];
            block_dots(block, nb, &centre_data, m, cols, &mut dots);
            for i in 0..nb {
                let r = b * BLOCK_ROWS + i;
                let x = &block[i * cols..(i + 1) * cols];
                for (j, &c) in centres.iter().enumerate() {
                    out[i * m + j] = if c == r {
                        0.0
                    } else {
                        refined_distance(x, norms[r], points.row(c), norms[c], dots[i * m + j])
                    };
                }
            }
        });
    out
}

/// ‖x‖² for every row.
pub fn row_norms(points: &Points) -> Vec<f64> {
    (0..points.rows()).into_par_iter().map(|i| squared_norm(points.row(i))).collect()
}
