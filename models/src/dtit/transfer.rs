//! The transfer half of a DTIT frame (Hašan, Pellacini & Bala 2006 §5): from the direct
//! radiance b₀ at the gathers to the indirect image, indirect = ρ_p ⊙ F·W (I + M) b₀, with
//! (I + M) b₀ = Σ_{k<B} b_k, b_{k+1} = ρ_g ⊙ T b_k and T b = K·W b (F and K hold Haar rows).
//!
//! ## Compact matrices
//! A frame is a pass over F (pixels × N) and K (N × N); with ~20 M stored coefficients that
//! pass is bound by memory traffic, so the file's CSR (u32 column + f32 value, 8 B per
//! coefficient; the file itself is unchanged) is repacked in memory as a [`CompactMatrix`]:
//! u16 columns while N ≤ 65536 (u32 beyond) and i16 values with one f32 quantum per row,
//! 4 B per coefficient. Row r stores q_j = round(v_j / s_r), s_r = max_j |v_j| / 32767, so
//! every value is off by at most s_r/2, and the f32 product ŷ_r = s_r Σ_j q_j x_{c_j} obeys
//!
//! ```text
//!   |ŷ_r − y_r| ≤ (s_r/2) Σ_j |x_{c_j}|  +  γ_{n+2} s_r Σ_j |q_j| |x_{c_j}|,   γ_m = m u/(1 − m u), u = 2⁻²⁴
//! ```
//!
//! per channel, y_r the exact product with the stored f32 values and n the row's length: the
//! first term is the quantisation, the second the f32 rounding of n products, an n-term sum in
//! any order and the final scaling (Higham, *Accuracy and Stability of Numerical Algorithms*,
//! 2nd ed., §3.1 and §4.2). Rows hold at most a few hundred terms, so the second term is
//! ~10⁻⁵ relative and f32 accumulation is enough.
//!
//! ## Bounces on a coarse level ([`BounceSolver::Coarse`])
//! After the first bounce the incident light e_k = T b_{k−1} is smooth over the surfaces and
//! carries a shrinking share of the energy, yet the exact series pays a full pass over K for
//! each of the B − 1 bounces. A c×c block of the gather square is c² consecutive leaves of
//! the gathers' k-d tree (`dtit-build`'s gather order: each 2×2 block at every scale is one subtree),
//! i.e. a cluster of neighbouring gathers with similar normals. Represent the incident light of
//! the later bounces by its cluster means, e_k ≈ P ē_k (P repeats a cluster's value on its
//! gathers, R takes the mean over a cluster), keeping every gather's own albedo,
//! b_k ≈ ρ_g ⊙ P ē_k. Then
//!
//! ```text
//!   ē_{k+1} = C ē_k,   C = R T diag(ρ_g) P   (per channel, (N/c²)² dense)
//! ```
//!
//! receiver-averaged and source-summed: the cluster-to-cluster links of hierarchical
//! radiosity (Hanrahan, Salzman & Aupperle 1991, §3) at one fixed level, standing in for the
//! multi-bounce matrix M of Hašan et al. §5. The first E = `exact_bounces` bounces go through
//! K; the later ones start from ē_E = R e_E of the last exact one, and since only their sum
//! enters the image, a frame applies the precomputed series once:
//!
//! ```text
//!   Σ_{k=E+1}^{B−1} ē_k = S ē_E,   S = C + C² + … + C^{B−1−E}   (Horner: S ← C + C S)
//! ```
//!
//! The approximation is exact when T is constant over receiver clusters, and its error is
//! otherwise T applied to the zero-mean-per-cluster part of ρ ⊙ e, a second-order term for
//! smooth e. C is built once per model from the mean of each receiver cluster's K rows,
//! inverse-Haar transformed (O(N²/c² + nnz(K)) work), S by B−2−E dense products (faer).

use super::timings::{ms_since, FrameTimings};
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use formats::haar::{forward_face, inverse_face, transform_rgb, HaarScratch};
use formats::npz::CsrMatrix;
use rayon::prelude::*;
use std::ops::Index;
use std::time::Instant;

/// An RGB value padded to four lanes (the fourth is zero), so one gather's value is one
/// 16-byte load and one 4-wide multiply–add in the mat-vec loop.
pub type Rgb4 = [f32; 4];

/// How the bounces after the first ones are computed (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BounceSolver {
    /// Every bounce through K: the Neumann series of Hašan et al. §5.
    Exact,
    /// The first `exact_bounces` (at least 1) through K, the later ones on a coarse square of
    /// `coarse_side` × `coarse_side` clusters (a power of two; at least the gather square's
    /// side means one gather per cluster, i.e. the later bounces through the dense T).
    Coarse { exact_bounces: usize, coarse_side: usize },
}

impl Default for BounceSolver {
    /// One exact bounce, the rest on 32 × 32 clusters (4 × 4 gathers each at 16384 gathers;
    /// S is then 12 MB): on the Cornell box at 16k gathers and 256² pixels, total error 3.71 %
    /// against Mitsuba versus 3.57 % for the exact series (`examples/transfer_bench.rs`).
    fn default() -> Self {
        BounceSolver::Coarse { exact_bounces: 1, coarse_side: 32 }
    }
}

/// Column index storage of a [`CompactMatrix`].
#[derive(Clone, Debug, PartialEq)]
enum Columns {
    /// N ≤ 65536 columns.
    Narrow(Vec<u16>),
    Wide(Vec<u32>),
}

trait Column: Copy + Sync {
    fn index(self) -> usize;
}

impl Column for u16 {
    fn index(self) -> usize {
        usize::from(self)
    }
}

impl Column for u32 {
    fn index(self) -> usize {
        self as usize
    }
}

/// A CSR matrix repacked for relighting: u16 (or u32) columns, i16 values with one f32
/// quantum per row (see the module docs for the error bound).
#[derive(Clone, Debug, PartialEq)]
pub struct CompactMatrix {
    rows: usize,
    cols: usize,
    indptr: Vec<usize>,
    columns: Columns,
    values: Vec<i16>,
    quanta: Vec<f32>,
}

impl CompactMatrix {
    /// Repacks `m`, quantising each row to i16 against its largest magnitude.
    pub fn from_csr(m: &CsrMatrix) -> CompactMatrix {
        let quanta: Vec<f32> = (0..m.rows)
            .map(|r| m.data[m.indptr[r]..m.indptr[r + 1]].iter().fold(0.0f32, |a, v| a.max(v.abs())) / 32767.0)
            .collect();
        let mut values = vec![0i16; m.nnz()];
        values.par_chunks_mut(1 << 16).enumerate().for_each(|(chunk, out)| {
            let start = chunk << 16;
            // The row of the chunk's first value, then advance with the offsets.
            let mut r = m.indptr.partition_point(|&p| p <= start) - 1;
            for (k, q) in out.iter_mut().enumerate() {
                let at = start + k;
                while m.indptr[r + 1] <= at {
                    r += 1;
                }
                let s = quanta[r];
                *q = if s > 0.0 { (m.data[at] / s).round().clamp(-32767.0, 32767.0) as i16 } else { 0 };
            }
        });
        let columns = if m.cols <= 1 << 16 {
            Columns::Narrow(m.indices.iter().map(|&c| c as u16).collect())
        } else {
            Columns::Wide(m.indices.clone())
        };
        CompactMatrix { rows: m.rows, cols: m.cols, indptr: m.indptr.clone(), columns, values, quanta }
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Bytes of the columns, values and per-row quanta and offsets.
    pub fn bytes(&self) -> usize {
        let column = match self.columns {
            Columns::Narrow(_) => 2,
            Columns::Wide(_) => 4,
        };
        (column + 2) * self.nnz() + 4 * self.rows + size_of::<usize>() * (self.rows + 1)
    }

    /// The quantum s_r of row r: each stored value is within s_r/2 of the original.
    pub fn quantum(&self, row: usize) -> f32 {
        self.quanta[row]
    }

    /// y = A x, rows in parallel, f32 sums (see the module docs for the error).
    pub fn times(&self, x: &[Rgb4]) -> Vec<Rgb4> {
        assert_eq!(x.len(), self.cols, "vector of {} for {} columns", x.len(), self.cols);
        match &self.columns {
            Columns::Narrow(c) => {
                // Padded to 2¹⁶ entries, so that no u16 column needs a bounds check (a third
                // of the loop's time). Only the first `cols` pages are ever touched.
                let mut padded: Box<[Rgb4; 1 << 16]> =
                    vec![[0.0f32; 4]; 1 << 16].into_boxed_slice().try_into().expect("2¹⁶ entries");
                padded[..x.len()].copy_from_slice(x);
                self.times_with(c, &*padded)
            }
            Columns::Wide(c) => self.times_with(c, x),
        }
    }

    fn times_with<C: Column, X: Index<usize, Output = Rgb4> + Sync + ?Sized>(&self, columns: &[C], x: &X) -> Vec<Rgb4> {
        (0..self.rows)
            .into_par_iter()
            .with_min_len(256)
            .map(|r| {
                let (lo, hi) = (self.indptr[r], self.indptr[r + 1]);
                let sum = row_dot(&columns[lo..hi], &self.values[lo..hi], x);
                let s = self.quanta[r];
                sum.map(|v| v * s)
            })
            .collect()
    }
}

/// Σ_j q_j x_{c_j} in four independent 4-lane f32 accumulators, two terms per 8-lane step
/// (so the adds pipeline and pairs of lanes can share a wide register).
#[inline]
fn row_dot<C: Column, X: Index<usize, Output = Rgb4> + ?Sized>(columns: &[C], values: &[i16], x: &X) -> Rgb4 {
    let mut acc = [[0.0f32; 8]; 2];
    let (mut cs, mut vs) = (columns.chunks_exact(4), values.chunks_exact(4));
    for (c, v) in (&mut cs).zip(&mut vs) {
        for k in 0..2 {
            let (x0, x1) = (x[c[2 * k].index()], x[c[2 * k + 1].index()]);
            let (q0, q1) = (f32::from(v[2 * k]), f32::from(v[2 * k + 1]));
            for l in 0..4 {
                acc[k][l] += q0 * x0[l];
                acc[k][4 + l] += q1 * x1[l];
            }
        }
    }
    for (&c, &v) in cs.remainder().iter().zip(vs.remainder()) {
        let (xv, q) = (x[c.index()], f32::from(v));
        for l in 0..4 {
            acc[0][l] += q * xv[l];
        }
    }
    std::array::from_fn(|l| (acc[0][l] + acc[0][4 + l]) + (acc[1][l] + acc[1][4 + l]))
}

/// The later bounces on clusters: S = C + C² + … + C^m, C = R T diag(ρ) P (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseBounce {
    /// Gathers per cluster along each side of the square.
    cluster_side: usize,
    /// Clusters along each side (side / cluster_side).
    coarse_side: usize,
    /// Per channel, S: clusters × clusters, row-major (receiver, source).
    series: [Vec<f32>; 3],
}

impl CoarseBounce {
    /// S for `bounces` ≥ 1 coarse bounces, from K (Haar rows over the `side` × `side` gather
    /// square) and the gathers' albedo.
    pub fn new(k: &CsrMatrix, albedo: &[[f32; 3]], side: usize, cluster_side: usize, bounces: usize) -> CoarseBounce {
        assert!(cluster_side.is_power_of_two(), "cluster side {cluster_side} is not a power of two");
        let n = side * side;
        assert_eq!((k.rows, k.cols, albedo.len()), (n, n, n), "K and albedo must match the {side}² gathers");
        let cluster_side = cluster_side.min(side);
        let coarse_side = side / cluster_side;
        let clusters = coarse_side * coarse_side;
        let per_cluster = (cluster_side * cluster_side) as f64;
        let rows: Vec<[Vec<f32>; 3]> = (0..clusters)
            .into_par_iter()
            .map_init(
                || (vec![0.0f64; n], vec![0.0f64; n], HaarScratch::new()),
                |(mean_row, primal, scratch), receiver| {
                    // The mean over the receiver cluster of its K rows, back to gather space.
                    mean_row.fill(0.0);
                    for g in cluster_gathers(receiver, side, cluster_side) {
                        let (lo, hi) = (k.indptr[g], k.indptr[g + 1]);
                        for (&c, &v) in k.indices[lo..hi].iter().zip(&k.data[lo..hi]) {
                            mean_row[c as usize] += f64::from(v) / per_cluster;
                        }
                    }
                    inverse_face(mean_row, primal, scratch);
                    // Σ over each source cluster of T[I, j] ρ_j.
                    let mut sums = vec![[0.0f64; 3]; clusters];
                    for (g, (&t, rho)) in primal.iter().zip(albedo).enumerate() {
                        let s = &mut sums[cluster_of(g, side, cluster_side)];
                        for c in 0..3 {
                            s[c] += t * f64::from(rho[c]);
                        }
                    }
                    std::array::from_fn(|c| sums.iter().map(|s| s[c] as f32).collect())
                },
            )
            .collect();
        let series = std::array::from_fn(|c| {
            let matrix: Vec<f32> = rows.iter().flat_map(|r| r[c].iter().copied()).collect();
            power_series(&matrix, clusters, bounces)
        });
        CoarseBounce { cluster_side, coarse_side, series }
    }

    pub fn clusters(&self) -> usize {
        self.coarse_side * self.coarse_side
    }

    /// ē = R e: the mean of each cluster.
    pub fn restrict(&self, e: &[Rgb4]) -> Vec<Rgb4> {
        let side = self.coarse_side * self.cluster_side;
        let per_cluster = (self.cluster_side * self.cluster_side) as f32;
        (0..self.clusters())
            .map(|i| {
                let mut sum = [0.0f32; 4];
                for g in cluster_gathers(i, side, self.cluster_side) {
                    for l in 0..4 {
                        sum[l] += e[g][l];
                    }
                }
                sum.map(|s| s / per_cluster)
            })
            .collect()
    }

    /// Σ_{k=1}^{m} C^k ē = S ē, per channel: the sum of the coarse bounces that follow ē.
    pub fn later_bounces(&self, e: &[Rgb4]) -> Vec<Rgb4> {
        let clusters = self.clusters();
        let planes: [Vec<f32>; 3] = std::array::from_fn(|c| e.iter().map(|v| v[c]).collect());
        let out: Vec<[f32; 3]> = (0..clusters)
            .into_par_iter()
            .with_min_len(16)
            .map(|i| std::array::from_fn(|c| dot(&self.series[c][i * clusters..(i + 1) * clusters], &planes[c])))
            .collect();
        out.into_iter().map(|[r, g, b]| [r, g, b, 0.0]).collect()
    }

    /// The cluster of gather `g` (row-major on the coarse square).
    pub fn cluster_of_gather(&self, g: usize) -> usize {
        cluster_of(g, self.coarse_side * self.cluster_side, self.cluster_side)
    }
}

/// C + C² + … + C^m for the n × n row-major C, by Horner's rule S ← C + C S.
fn power_series(c: &[f32], n: usize, m: usize) -> Vec<f32> {
    let mut series = c.to_vec();
    let mut next = vec![0.0f32; n * n];
    for _ in 1..m {
        next.copy_from_slice(c);
        let lhs = MatRef::from_row_major_slice(c, n, n);
        let rhs = MatRef::from_row_major_slice(&series, n, n);
        matmul(MatMut::from_row_major_slice_mut(&mut next, n, n), Accum::Add, lhs, rhs, 1.0f32, Par::rayon(0));
        std::mem::swap(&mut series, &mut next);
    }
    series
}

fn cluster_of(g: usize, side: usize, cluster_side: usize) -> usize {
    let (row, col) = (g / side, g % side);
    (row / cluster_side) * (side / cluster_side) + col / cluster_side
}

/// The gathers of cluster `i`, row-major within it.
fn cluster_gathers(i: usize, side: usize, cluster_side: usize) -> impl Iterator<Item = usize> {
    let coarse_side = side / cluster_side;
    let (row0, col0) = ((i / coarse_side) * cluster_side, (i % coarse_side) * cluster_side);
    (0..cluster_side).flat_map(move |r| (0..cluster_side).map(move |c| (row0 + r) * side + col0 + c))
}

/// Σ a_i b_i in eight independent f32 accumulators (vectorises).
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (mut ac, mut bc) = (a.chunks_exact(8), b.chunks_exact(8));
    for (x, y) in (&mut ac).zip(&mut bc) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f32 = ac.remainder().iter().zip(bc.remainder()).map(|(x, y)| x * y).sum();
    acc.iter().sum::<f32>() + tail
}

/// Everything a frame's transfer needs, derived once from a model's matrices
/// ([`crate::dtit::DtitModel::transfer`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Transfer {
    gather_side: usize,
    bounces: usize,
    final_gather: CompactMatrix,
    bounce: Option<CompactMatrix>,
    /// Bounces through K (the rest, if any, through `coarse`).
    exact_bounces: usize,
    coarse: Option<CoarseBounce>,
    gather_albedo: Vec<Rgb4>,
    pixel_albedo: Vec<[f32; 3]>,
}

impl Transfer {
    /// From the pieces of a model: F and K as Haar rows over the `side` × `side` gather
    /// square, `bounces` (K only when > 1), the albedo of every gather and pixel.
    pub fn from_parts(
        side: usize,
        bounces: usize,
        final_gather: &CsrMatrix,
        bounce: Option<&CsrMatrix>,
        gather_albedo: &[[f32; 3]],
        pixel_albedo: &[[f32; 3]],
        solver: BounceSolver,
    ) -> Transfer {
        let bounce = bounce.filter(|_| bounces > 1);
        let later = bounces.saturating_sub(1);
        let (exact_bounces, coarse) = match (bounce, solver) {
            (Some(k), BounceSolver::Coarse { exact_bounces, coarse_side }) if exact_bounces.max(1) < later => {
                assert!(coarse_side.is_power_of_two(), "coarse side {coarse_side} is not a power of two");
                let (exact, cluster_side) = (exact_bounces.max(1), (side / coarse_side).max(1));
                (exact, Some(CoarseBounce::new(k, gather_albedo, side, cluster_side, later - exact)))
            }
            _ => (later, None),
        };
        Transfer {
            gather_side: side,
            bounces,
            final_gather: CompactMatrix::from_csr(final_gather),
            bounce: bounce.map(CompactMatrix::from_csr),
            exact_bounces,
            coarse,
            gather_albedo: gather_albedo.iter().map(|&[r, g, b]| [r, g, b, 0.0]).collect(),
            pixel_albedo: pixel_albedo.to_vec(),
        }
    }

    pub fn final_gather(&self) -> &CompactMatrix {
        &self.final_gather
    }

    pub fn bounce(&self) -> Option<&CompactMatrix> {
        self.bounce.as_ref()
    }

    pub fn coarse(&self) -> Option<&CoarseBounce> {
        self.coarse.as_ref()
    }

    /// Bytes of the compact F and K and of C.
    pub fn bytes(&self) -> usize {
        let coarse = self.coarse.as_ref().map_or(0, |c| 12 * c.clusters() * c.clusters());
        self.final_gather.bytes() + self.bounce.as_ref().map_or(0, CompactMatrix::bytes) + coarse
    }

    /// The gather radiance Σ_{k<B} b_k ≈ (I + M) b₀ for the direct radiance `direct` (gather
    /// order), adding the time spent to `timings`.
    pub fn gather_radiance(&self, direct: &[[f32; 3]], timings: &mut FrameTimings) -> Vec<Rgb4> {
        let mut total: Vec<Rgb4> = direct.iter().map(|&[r, g, b]| [r, g, b, 0.0]).collect();
        let Some(k) = &self.bounce else { return total };
        let mut current = total.clone();
        let mut incident = Vec::new();
        for _ in 0..self.exact_bounces {
            let start = Instant::now();
            let wavelet = haar_rgb(&current, self.gather_side);
            timings.transform_ms += ms_since(start);
            let start = Instant::now();
            incident = k.times(&wavelet);
            current = albedo_times(&self.gather_albedo, &incident);
            add_to(&mut total, &current);
            timings.matvec_ms += ms_since(start);
        }
        if let Some(coarse) = &self.coarse {
            let start = Instant::now();
            let sum = coarse.later_bounces(&coarse.restrict(&incident));
            for (g, (t, rho)) in total.iter_mut().zip(&self.gather_albedo).enumerate() {
                let s = sum[coarse.cluster_of_gather(g)];
                for l in 0..4 {
                    t[l] += rho[l] * s[l];
                }
            }
            timings.matvec_ms += ms_since(start);
        }
        total
    }

    /// The indirect image ρ_p ⊙ F·W (I + M) b₀ (pixel order), adding the time spent to
    /// `timings`.
    pub fn indirect(&self, direct: &[[f32; 3]], timings: &mut FrameTimings) -> Vec<[f32; 3]> {
        let total = self.gather_radiance(direct, timings);
        let start = Instant::now();
        let wavelet = haar_rgb(&total, self.gather_side);
        timings.transform_ms += ms_since(start);
        let start = Instant::now();
        let pixels = self.final_gather.times(&wavelet);
        let indirect = pixels
            .iter()
            .zip(&self.pixel_albedo)
            .map(|(v, rho)| [v[0] * rho[0], v[1] * rho[1], v[2] * rho[2]])
            .collect();
        timings.matvec_ms += ms_since(start);
        indirect
    }
}

fn albedo_times(albedo: &[Rgb4], x: &[Rgb4]) -> Vec<Rgb4> {
    albedo.iter().zip(x).map(|(a, v)| std::array::from_fn(|l| a[l] * v[l])).collect()
}

fn add_to(total: &mut [Rgb4], x: &[Rgb4]) {
    for (t, v) in total.iter_mut().zip(x) {
        for l in 0..4 {
            t[l] += v[l];
        }
    }
}

/// The Haar transform ([`formats::haar::forward_face`], in f32) of each colour channel of a
/// gather vector on the side × side square; lanes after the third (the padding of [`Rgb4`])
/// are left zero.
pub fn haar_rgb<const L: usize>(values: &[[f32; L]], side: usize) -> Vec<[f32; L]> {
    assert_eq!(values.len(), side * side, "a gather vector of {} for {side}² gathers", values.len());
    transform_rgb::<f32, L>(values, forward_face)
}

/// y = A x for an RGB x (three right-hand sides in one pass over A), rows in parallel, sums in
/// f64: the reference product on the file's matrices.
pub fn sparse_times(a: &CsrMatrix, x: &[[f32; 3]]) -> Vec<[f32; 3]> {
    (0..a.rows)
        .into_par_iter()
        .with_min_len(256)
        .map(|r| {
            let (lo, hi) = (a.indptr[r], a.indptr[r + 1]);
            let mut sum = [0.0f64; 3];
            for (&col, &v) in a.indices[lo..hi].iter().zip(&a.data[lo..hi]) {
                let xv = x[col as usize];
                let v = f64::from(v);
                sum[0] += v * f64::from(xv[0]);
                sum[1] += v * f64::from(xv[1]);
                sum[2] += v * f64::from(xv[2]);
            }
            sum.map(|s| s as f32)
        })
        .collect()
}
