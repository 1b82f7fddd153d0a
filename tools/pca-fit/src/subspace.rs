//! One cluster's affine subspace: mean + the leading right singular vectors.
//!
//! PCA of a cluster is the SVD of its mean-centred rows A = U Σ Vᵀ; the rank-r basis is the
//! first r columns of V and a row's coefficients are its projections (x − μ)·v_j. By
//! Eckart–Young the squared reconstruction error is Σ_{i ≥ r} σ_i², the smallest of any
//! rank-r (affine, when centred) approximation.
//!
//! Why a thin SVD of A (faer, in f64; QR first when A is tall) and not the eigen-decomposition
//! of the covariance AᵀA: forming AᵀA squares the condition number. Its eigenvalues carry an
//! absolute error of about ε·σ₁², so a dropped σ_i below √ε·σ₁ ≈ 1.5·10⁻⁸·σ₁ (in f64) is lost
//! entirely, and the error Σ_{i ≥ r} σ_i² of a good approximation is exactly the quantity that
//! is made of such small σ_i. The test `covariance_eigen_loses_the_error_that_svd_keeps`
//! shows it at condition number 10⁸: the SVD reproduces the dropped energy to ~10⁻⁷, the Gram
//! matrix route is off by orders of magnitude. The SVD computes only V (not U), which makes it
//! about as cheap as the eigen route on tall clusters (bench/cpca/ measures it against LAPACK).

use crate::PcaError;
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors};
use faer::{Accum, Mat, Par};

/// How many components a cluster keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RankRule {
    /// Exactly R (fewer when the cluster has fewer rows than that: at most rows − 1 when
    /// centred, rows otherwise, and at most the column count).
    Fixed(usize),
    /// The smallest rank whose components keep at least this fraction of the cluster's
    /// energy (variance when centred), so simple clusters cost less.
    Energy(f64),
}

/// A fitted cluster, in f64.
#[derive(Clone, Debug)]
pub struct Subspace {
    /// `cols` (all zero when not centred).
    pub mean: Vec<f64>,
    /// `rank × cols`, row-major, orthonormal rows.
    pub basis: Vec<f64>,
    pub rank: usize,
    /// All min(rows, cols) singular values of the centred rows, non-increasing.
    pub singular_values: Vec<f64>,
    /// `rows × rank`, row-major: the coefficients of the member rows, in member order.
    pub coefficients: Vec<f64>,
    /// Σ_{i ≥ rank} σ_i²: the squared reconstruction error of the member rows.
    pub residual: f64,
}

/// The largest rank a cluster of `rows` rows supports.
pub fn rank_cap(rows: usize, cols: usize, centred: bool) -> usize {
    rows.saturating_sub(centred as usize).min(cols)
}

/// Rank chosen by `rule` from the singular values (`cap` already applied).
pub fn choose_rank(rule: RankRule, singular_values: &[f64], cap: usize) -> usize {
    match rule {
        RankRule::Fixed(r) => r.min(cap),
        RankRule::Energy(e) => {
            // tail[r] = Σ_{i ≥ r} σ_i², summed from the small end so that it is accurate.
            let mut tail = vec![0.0f64; singular_values.len() + 1];
            for i in (0..singular_values.len()).rev() {
                tail[i] = tail[i + 1] + singular_values[i] * singular_values[i];
            }
            let allowed = (1.0 - e) * tail[0];
            (0..=singular_values.len()).find(|&r| tail[r] <= allowed).unwrap_or(singular_values.len()).min(cap)
        }
    }
}

/// Fits the rows `members` of the row-major `data` (`cols` columns; float32 transport, or
/// f64 for tests that need more digits than float32 holds).
pub fn fit_subspace<T: Copy + Into<f64>>(
    data: &[T],
    cols: usize,
    members: &[usize],
    centred: bool,
    rule: RankRule,
    cluster: usize,
    par: Par,
) -> Result<Subspace, PcaError> {
    let n = members.len();
    let mut mean = vec![0.0f64; cols];
    if centred && n > 0 {
        for &r in members {
            for (m, &v) in mean.iter_mut().zip(&data[r * cols..(r + 1) * cols]) {
                *m += v.into();
            }
        }
        mean.iter_mut().for_each(|m| *m /= n as f64);
    }
    if n == 0 {
        return Ok(Subspace {
            mean,
            basis: vec![],
            rank: 0,
            singular_values: vec![],
            coefficients: vec![],
            residual: 0.0,
        });
    }
    let a = Mat::<f64>::from_fn(n, cols, |i, j| data[members[i] * cols + j].into() - mean[j]);
    let size = n.min(cols);
    let mut s = Diag::<f64>::zeros(size);
    let mut v = Mat::<f64>::zeros(cols, size);
    let mut buffer = MemBuffer::new(svd_scratch::<f64>(
        n,
        cols,
        ComputeSvdVectors::No,
        ComputeSvdVectors::Thin,
        par,
        Default::default(),
    ));
    svd(a.as_ref(), s.as_mut(), None, Some(v.as_mut()), par, MemStack::new(&mut buffer), Default::default())
        .map_err(|_| PcaError::SvdFailed { cluster })?;
    let singular_values: Vec<f64> = s.column_vector().iter().copied().collect();
    // Components below the numerical rank (σ ≤ max(n, d)·ε·σ₁, numpy's `matrix_rank`
    // threshold) are rounding noise: duplicate or all-zero rows give none.
    let threshold = singular_values.first().copied().unwrap_or(0.0) * n.max(cols) as f64 * f64::EPSILON;
    let numerical_rank = singular_values.iter().filter(|&&s| s > threshold).count();
    let rank = choose_rank(rule, &singular_values, rank_cap(n, cols, centred).min(numerical_rank));

    // Sign convention: each basis vector's largest-magnitude entry is positive, so the model
    // does not depend on the SVD's arbitrary signs.
    let mut vr = v.subcols(0, rank).to_owned();
    for j in 0..rank {
        let col = vr.col(j);
        let pivot = (0..cols).fold(0, |b, i| if col[i].abs() > col[b].abs() { i } else { b });
        if col[pivot] < 0.0 {
            vr.col_mut(j).iter_mut().for_each(|x| *x = -*x);
        }
    }
    let mut coefficients = Mat::<f64>::zeros(n, rank);
    matmul(coefficients.as_mut(), Accum::Replace, a.as_ref(), vr.as_ref(), 1.0, par);

    let residual = singular_values[rank..].iter().rev().map(|s| s * s).sum();
    Ok(Subspace {
        mean,
        basis: (0..rank).flat_map(|j| (0..cols).map(move |i| (j, i))).map(|(j, i)| vr[(i, j)]).collect(),
        rank,
        singular_values,
        coefficients: (0..n).flat_map(|i| (0..rank).map(move |j| (i, j))).map(|(i, j)| coefficients[(i, j)]).collect(),
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn energy_rule_keeps_the_smallest_sufficient_rank() {
        let s = [3.0, 2.0, 1.0, 0.0]; // energies 9, 4, 1: total 14
        assert_eq!(choose_rank(RankRule::Energy(0.64), &s, 4), 1); // 9/14 = 0.643
        assert_eq!(choose_rank(RankRule::Energy(0.65), &s, 4), 2);
        assert_eq!(choose_rank(RankRule::Energy(0.92), &s, 4), 2); // 13/14 = 0.929
        assert_eq!(choose_rank(RankRule::Energy(1.0), &s, 4), 3);
        assert_eq!(choose_rank(RankRule::Energy(0.0), &s, 4), 0);
        assert_eq!(choose_rank(RankRule::Energy(1.0), &s, 2), 2);
        assert_eq!(choose_rank(RankRule::Fixed(8), &s, 3), 3);
        assert_eq!(choose_rank(RankRule::Energy(1.0), &[0.0, 0.0], 2), 0);
    }
}
