//! Point–centre squared distances through a blocked matrix product.
//!
//! ‖x − c‖² = ‖x‖² − 2 x·c + ‖c‖²: the x·c terms of a block of rows against all centres are
//! one float32 GEMM (faer, sequential inside a block; blocks run in parallel with rayon). This
//! is how scikit-learn and every fast k-means compute Lloyd's assignment step, rather than a
//! triple loop. The expansion cancels badly when ‖x − c‖² ≪ ‖x‖² + ‖c‖², so (i) the points are
//! centred on their mean before clustering (distances are translation invariant), (ii) only
//! the *argmin* is taken from the expansion, and (iii) every distance that enters a sum
//! (inertia, k-means++ weights) is either far from the cancellation regime or recomputed
//! directly in f64 by [`squared_distance`].

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// Rows per block: a 256 × d float32 block and its 256 × K products stay cache-sized, and the
/// fixed blocking (independent of the thread count) keeps every reduction deterministic.
pub const BLOCK_ROWS: usize = 256;

/// Below this fraction of ‖x‖² + ‖c‖², a distance from the expansion has lost too many digits
/// (float32 dot products of length d err by ~√d·2⁻²⁴ of ‖x‖‖c‖) and is recomputed directly.
pub const REFINE_BELOW: f64 = 1e-2;

/// `out[i·m + j] = x_i · c_j` for the `n` rows of `block` and the `m` rows of `centres`
/// (both row-major with `cols` columns).
pub fn block_dots(block: &[f32], n: usize, centres: &[f32], m: usize, cols: usize, out: &mut [f32]) {
    debug_assert_eq!(block.len(), n * cols);
    debug_assert_eq!(centres.len(), m * cols);
    debug_assert_eq!(out.len(), n * m);
    let lhs = MatRef::from_row_major_slice(block, n, cols);
    let rhs = MatRef::from_row_major_slice(centres, m, cols).transpose();
    let dst = MatMut::from_row_major_slice_mut(out, n, m);
    matmul(dst, Accum::Replace, lhs, rhs, 1.0f32, Par::Seq);
}

/// x·c in float32 with 8 independent lanes (vectorises; the same rounding class as one GEMM
/// entry), for the few distances k-means++ cannot prune (see `seeding`).
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// ‖a − b‖², accumulated in f64 (exact up to the final rounding for float32 inputs).
pub fn squared_distance(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            let d = x[l] as f64 - y[l] as f64;
            acc[l] += d * d;
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        let d = *x as f64 - *y as f64;
        tail += d * d;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// ‖x‖², accumulated in f64.
pub fn squared_norm(x: &[f32]) -> f64 {
    x.iter().map(|&v| v as f64 * v as f64).sum()
}

/// Squared distance from the expansion, recomputed directly where it cancelled.
pub fn refined_distance(x: &[f32], x_norm: f64, c: &[f32], c_norm: f64, dot: f32) -> f64 {
    let expanded = x_norm + c_norm - 2.0 * dot as f64;
    if expanded <= REFINE_BELOW * (x_norm + c_norm) {
        squared_distance(x, c)
    } else {
        expanded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_dots_match_brute_force() {
        let (n, m, d) = (7, 5, 13);
        let x: Vec<f32> = (0..n * d).map(|i| ((i * 37 % 11) as f32) - 5.0).collect();
        let c: Vec<f32> = (0..m * d).map(|i| ((i * 17 % 7) as f32) * 0.5).collect();
        let mut out = vec![0.0; n * m];
        block_dots(&x, n, &c, m, d, &mut out);
        for i in 0..n {
            for j in 0..m {
                let want: f32 = (0..d).map(|t| x[i * d + t] * c[j * d + t]).sum();
                assert!((out[i * m + j] - want).abs() <= 1e-4 * want.abs().max(1.0));
            }
        }
    }

    #[test]
    fn dot_matches_f64_sum() {
        for d in [1, 7, 8, 13, 100] {
            let a: Vec<f32> = (0..d).map(|i| ((i * 37 % 11) as f32) - 5.0).collect();
            let b: Vec<f32> = (0..d).map(|i| ((i * 17 % 7) as f32) * 0.5).collect();
            let want: f64 = a.iter().zip(&b).map(|(x, y)| *x as f64 * *y as f64).sum();
            assert!((dot(&a, &b) as f64 - want).abs() <= 1e-5 * want.abs().max(1.0), "d = {d}");
        }
    }

    #[test]
    fn refined_distance_is_exact_for_duplicates() {
        let x = [1e4f32, 1.0, 3.0];
        let n = squared_norm(&x);
        // A dot product that rounds as float32 arithmetic would.
        let dot = x.iter().map(|v| v * v).sum::<f32>();
        assert_eq!(refined_distance(&x, n, &x, n, dot), 0.0);
    }
}
