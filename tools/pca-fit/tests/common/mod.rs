//! Test data with known structure: Gaussian samples, random orthogonal factors, matrices with
//! a prescribed spectrum, and unions of affine subspaces.
#![allow(dead_code)]

use faer::Mat;
use formats::npy::DenseMatrix;
use trace::sampling::Rng;

pub struct Gauss(Rng);

impl Gauss {
    pub fn new(seed: u64) -> Self {
        Gauss(Rng::for_stream(seed, 0))
    }
    /// Box–Muller.
    pub fn next(&mut self) -> f64 {
        let (u1, u2) = (1.0 - self.0.next_f64(), self.0.next_f64());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    pub fn uniform(&mut self) -> f64 {
        self.0.next_f64()
    }
}

/// An m×k matrix with orthonormal columns (QR of a Gaussian matrix).
pub fn orthonormal(m: usize, k: usize, g: &mut Gauss) -> Mat<f64> {
    Mat::<f64>::from_fn(m, k, |_, _| g.next()).qr().compute_thin_Q()
}

/// U diag(σ) Vᵀ with random orthonormal U (m×k), V (n×k): singular values exactly σ (up to
/// f64 rounding, ~1e-16·σ₁).
pub fn with_spectrum(m: usize, n: usize, sigma: &[f64], g: &mut Gauss) -> Mat<f64> {
    let k = sigma.len();
    let u = orthonormal(m, k, g);
    let v = orthonormal(n, k, g);
    let us = Mat::<f64>::from_fn(m, k, |i, j| u[(i, j)] * sigma[j]);
    &us * v.transpose()
}

pub fn row_major(a: &Mat<f64>) -> Vec<f64> {
    (0..a.nrows()).flat_map(|i| (0..a.ncols()).map(move |j| (i, j))).map(|(i, j)| a[(i, j)]).collect()
}

pub fn to_dense(a: &Mat<f64>) -> DenseMatrix {
    let mut m = DenseMatrix::zeros(a.nrows(), a.ncols());
    for (o, v) in m.data.iter_mut().zip(row_major(a)) {
        *o = v as f32;
    }
    m
}

/// Σ‖a − b‖² in f64.
pub fn squared_difference(a: &DenseMatrix, b: &DenseMatrix) -> f64 {
    a.data.iter().zip(&b.data).map(|(&x, &y)| (x as f64 - y as f64).powi(2)).sum()
}

/// `clusters` affine subspaces of dimension `dim` in `cols` dimensions, `per` rows each
/// (interleaved), plus Gaussian noise of standard deviation `noise`. Returns the matrix and
/// the true labels.
pub fn subspace_union(
    clusters: usize,
    per: usize,
    dim: usize,
    cols: usize,
    noise: f64,
    g: &mut Gauss,
) -> (DenseMatrix, Vec<i32>) {
    subspace_union_spread(clusters, per, dim, cols, noise, 5.0, g)
}

/// [`subspace_union`] with the cluster means spread by `spread` (standard deviation per
/// coordinate; the in-plane coordinates have standard deviation 2).
pub fn subspace_union_spread(
    clusters: usize,
    per: usize,
    dim: usize,
    cols: usize,
    noise: f64,
    spread: f64,
    g: &mut Gauss,
) -> (DenseMatrix, Vec<i32>) {
    let frames: Vec<(Vec<f64>, Mat<f64>)> =
        (0..clusters).map(|_| ((0..cols).map(|_| spread * g.next()).collect(), orthonormal(cols, dim, g))).collect();
    let mut m = DenseMatrix::zeros(clusters * per, cols);
    let mut labels = vec![0; clusters * per];
    for r in 0..clusters * per {
        let k = r % clusters;
        labels[r] = k as i32;
        let coords: Vec<f64> = (0..dim).map(|_| 2.0 * g.next()).collect();
        let (mean, basis) = &frames[k];
        for c in 0..cols {
            let v = mean[c] + (0..dim).map(|j| coords[j] * basis[(c, j)]).sum::<f64>() + noise * g.next();
            m.row_mut(r)[c] = v as f32;
        }
    }
    (m, labels)
}
