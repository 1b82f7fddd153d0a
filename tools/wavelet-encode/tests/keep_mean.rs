//! `--keep-mean N` ([`wavelet_encode::budget`]): one threshold for the whole matrix. Checked
//! against brute force over every score of the matrix (the kept set is the global top, at most
//! N × rows of it, and short of the budget by no more than one histogram bin), on a case whose
//! answer is known (a bright row takes the slots of a dark one, and the dropped energy is less
//! than a fixed count per row leaves), and at several thread counts.

mod common;
use formats::haar::{forward_cube, inverse_cube, HaarScratch};
use formats::npy::DenseMatrix;
use formats::sparse::KeepRule;
use wavelet_encode::{encode_stream, mean_budget, DenseRows, EncodeConfig};

fn config(r: usize, rule: KeepRule, weights: Option<Vec<f32>>, chunk_rows: usize) -> EncodeConfig {
    EncodeConfig { resolution: r, rule, weights, quantizer: None, noise_floor: None, quantize_groups: None, chunk_rows }
}

/// Encodes `m` with `--keep-mean n`: the threshold pass, then the encoding at that threshold.
fn keep_mean(m: &DenseMatrix, r: usize, n: usize, weights: Option<Vec<f32>>) -> (formats::npz::CsrMatrix, f32) {
    let mut cfg = config(r, KeepRule::Top(n), weights, 3);
    let budget = mean_budget(&mut DenseRows { matrix: m, next_row: 0 }, &cfg, n).unwrap();
    cfg.rule = KeepRule::Threshold(f64::from(budget.threshold));
    let (csr, stats) = encode_stream(&mut DenseRows { matrix: m, next_row: 0 }, &cfg, &|_| {}).unwrap();
    assert_eq!(stats.nnz as u64, budget.kept, "the pass and the encoding agree on the count");
    (csr, budget.threshold)
}

fn haar_rows(m: &DenseMatrix) -> Vec<Vec<f32>> {
    m.data
        .chunks(m.cols)
        .map(|row| {
            let mut c = vec![0.0f32; m.cols];
            forward_cube(row, &mut c, &mut HaarScratch::new());
            c
        })
        .collect()
}

#[test]
fn keep_mean_keeps_the_highest_scores_of_the_whole_matrix_within_the_budget() {
    let r = 8;
    let m = common::transport_rows(12, r, 5);
    let coeffs = haar_rows(&m);
    let w = common::uniform(6 * r * r, 9).into_iter().map(|u| 0.1 + u).collect::<Vec<f32>>();
    for weights in [None, Some(w)] {
        for n in [1, 7, 40, 300] {
            let (csr, threshold) = keep_mean(&m, r, n, weights.clone());
            let budget = n * m.rows;
            let nnz = csr.indices.len();
            assert!(nnz <= budget, "n={n}: {nnz} kept of a budget of {budget}");
            let score = |j: usize, c: f32| weights.as_ref().map_or(c.abs(), |w| c.abs() * w[j]);
            let (mut lowest_kept, mut highest_dropped, mut near) = (f32::INFINITY, 0.0f32, 0usize);
            for (row, c) in coeffs.iter().enumerate() {
                let kept = &csr.indices[csr.indptr[row]..csr.indptr[row + 1]];
                for (j, &v) in c.iter().enumerate().filter(|(_, v)| **v != 0.0) {
                    let s = score(j, v);
                    if kept.contains(&(j as u32)) {
                        lowest_kept = lowest_kept.min(s);
                    } else {
                        highest_dropped = highest_dropped.max(s);
                        // Dropped within one histogram bin (2⁻¹⁰ relative) below the threshold.
                        near += usize::from(s >= threshold * (1.0 - 2.0f32.powi(-9)));
                    }
                }
            }
            assert!(
                lowest_kept >= highest_dropped,
                "n={n}: a dropped score {highest_dropped} beats a kept {lowest_kept}"
            );
            let nonzero: usize = coeffs.iter().map(|c| c.iter().filter(|v| **v != 0.0).count()).sum();
            assert!(
                nnz == nonzero || nnz + near > budget,
                "n={n}: {nnz} kept, {near} near the threshold, budget {budget}"
            );
        }
    }
}

/// Row 0 holds ten large coefficients, row 1 ten small ones. Two per row on average gives
/// row 0 all four slots, and the dropped energy is below what two per row leaves.
#[test]
fn a_bright_row_takes_the_slots_of_a_dark_one() {
    let r = 4;
    let n = 6 * r * r;
    let mut m = DenseMatrix::zeros(2, n);
    for (row, scale) in [(0usize, 10.0f32), (1, 0.1)] {
        let mut c = vec![0.0f32; n];
        for (k, v) in c.iter_mut().enumerate().skip(1).take(10) {
            *v = scale * (1.0 + k as f32 * 0.1);
        }
        inverse_cube(&c, &mut m.data[row * n..(row + 1) * n], &mut HaarScratch::new());
    }
    let (csr, _) = keep_mean(&m, r, 2, None);
    assert_eq!(csr.indptr, vec![0, 4, 4]);
    assert_eq!(csr.indices, vec![7, 8, 9, 10]);
    let dropped = |csr: &formats::npz::CsrMatrix| -> f64 {
        let coeffs = haar_rows(&m);
        let total: f64 = coeffs.iter().flatten().map(|&c| f64::from(c).powi(2)).sum();
        total - csr.data.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>()
    };
    let (per_row, _) =
        encode_stream(&mut DenseRows { matrix: &m, next_row: 0 }, &config(r, KeepRule::Top(2), None, 1), &|_| {})
            .unwrap();
    assert!(dropped(&csr) < dropped(&per_row), "{} vs {}", dropped(&csr), dropped(&per_row));
}

#[test]
fn the_threshold_is_the_same_at_any_thread_count_and_chunk_size() {
    let r = 8;
    let m = common::transport_rows(20, r, 11);
    let thresholds: Vec<f32> = [(1, 1), (3, 4), (2, 20)]
        .into_iter()
        .map(|(threads, chunk)| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let cfg = config(r, KeepRule::Top(50), None, chunk);
            pool.install(|| mean_budget(&mut DenseRows { matrix: &m, next_row: 0 }, &cfg, 50).unwrap().threshold)
        })
        .collect();
    assert!(thresholds.iter().all(|&t| t == thresholds[0]), "{thresholds:?}");
}
