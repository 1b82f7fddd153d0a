//! The per-frame DTIT transfer (`models::dtit::transfer`): the compact mat-vec against the f64
//! CSR product within the derived quantisation bound, and the bounce solvers against the dense
//! f64 Neumann series exactly where the coarse level loses nothing (transport constant over
//! receiver clusters; the uniform kernel in closed form). On a real model of the Cornell box:
//! `tools/dtit-build/tests/transfer.rs`.

use formats::haar::{forward_face, HaarScratch};
use formats::npz::CsrMatrix;
use formats::sparse::CsrBuilder;
use models::dtit::transfer::{sparse_times, CompactMatrix, Rgb4, Transfer};
use models::dtit::{BounceSolver, FrameTimings};
use trace::sampling::Rng;

fn random_csr(rows: usize, cols: usize, max_len: usize, rng: &mut Rng) -> CsrMatrix {
    let mut m = CsrMatrix { rows, cols, indptr: vec![0], indices: Vec::new(), data: Vec::new() };
    for r in 0..rows {
        let len = if r == 0 { 0 } else { 1 + (rng.next_f64() * max_len as f64) as usize };
        let mut columns: Vec<u32> = (0..len).map(|_| (rng.next_f64() * cols as f64) as u32).collect();
        columns.sort_unstable();
        columns.dedup();
        for &c in &columns {
            let magnitude = 10f64.powf(-6.0 * rng.next_f64());
            let sign = if rng.next_f64() < 0.5 { -1.0 } else { 1.0 };
            m.indices.push(c);
            m.data.push(if r == 1 { 0.0 } else { (sign * magnitude) as f32 });
        }
        m.indptr.push(m.indices.len());
    }
    m
}

#[test]
fn compact_product_matches_the_f64_product_within_the_quantisation_bound() {
    let mut rng = Rng::for_stream(7, 0);
    // 4096 columns: u16 indices; 70000: past u16, u32 indices.
    for (rows, cols, max_len) in [(300, 4096, 512), (40, 70_000, 300)] {
        let m = random_csr(rows, cols, max_len, &mut rng);
        let compact = CompactMatrix::from_csr(&m);
        assert_eq!((compact.rows(), compact.cols(), compact.nnz()), (rows, cols, m.nnz()));
        let x3: Vec<[f32; 3]> =
            (0..cols).map(|_| std::array::from_fn(|_| (4.0 * rng.next_f64() - 1.0) as f32)).collect();
        let x4: Vec<Rgb4> = x3.iter().map(|&[r, g, b]| [r, g, b, 0.0]).collect();
        let exact = sparse_times(&m, &x3);
        let fast = compact.times(&x4);
        let u = f64::from(f32::EPSILON) / 2.0;
        let mut worst = 0.0f64;
        for r in 0..rows {
            let (lo, hi) = (m.indptr[r], m.indptr[r + 1]);
            let s = f64::from(compact.quantum(r));
            let n = (hi - lo) as f64;
            let gamma = (n + 2.0) * u / (1.0 - (n + 2.0) * u);
            for c in 0..3 {
                // |q_j| s ≤ |v_j| + s/2; the f64 reference is rounded to f32 once (u |y|).
                let (mut sum_x, mut sum_vx) = (0.0f64, 0.0f64);
                for (&col, &v) in m.indices[lo..hi].iter().zip(&m.data[lo..hi]) {
                    let xv = f64::from(x3[col as usize][c]).abs();
                    sum_x += xv;
                    sum_vx += (f64::from(v).abs() + s / 2.0) * xv;
                }
                let y = f64::from(exact[r][c]);
                let bound = s / 2.0 * sum_x + gamma * sum_vx + u * y.abs();
                let error = (f64::from(fast[r][c]) - y).abs();
                assert!(error <= bound, "row {r} channel {c}: |{} − {y}| = {error} > bound {bound}", fast[r][c]);
                worst = worst.max(error / bound.max(f64::MIN_POSITIVE));
            }
            assert_eq!(fast[r][3], 0.0);
        }
        // The bound is attained to within a small factor (it is not vacuous).
        assert!(worst > 0.01, "worst error / bound = {worst}");
        // The empty and the all-zero row give exactly zero.
        assert_eq!(&fast[..2], &[[0.0; 4], [0.0; 4]]);
    }
}

/// K from dense transport rows T[i, ·] (primal, gather order): every row Haar-transformed,
/// every nonzero coefficient kept.
fn haar_rows(t: &[Vec<f64>]) -> CsrMatrix {
    let mut builder = CsrBuilder::new(t.len());
    let (mut coeffs, mut scratch) = (vec![0.0f64; t.len()], HaarScratch::new());
    for row in t {
        forward_face(row, &mut coeffs, &mut scratch);
        let kept: Vec<u32> = (0..t.len() as u32).filter(|&j| coeffs[j as usize] != 0.0).collect();
        let values: Vec<f32> = kept.iter().map(|&j| coeffs[j as usize] as f32).collect();
        builder.push_row(&kept, &values);
    }
    builder.finish()
}

/// Σ_{k<B} b_k, b_{k+1} = ρ ⊙ T b_k, densely in f64: the truth the solvers approximate.
fn dense_series(t: &[Vec<f64>], albedo: &[[f32; 3]], direct: &[[f32; 3]], bounces: usize) -> Vec<[f64; 3]> {
    let mut current: Vec<[f64; 3]> = direct.iter().map(|b| b.map(f64::from)).collect();
    let mut total = current.clone();
    for _ in 1..bounces {
        current = t
            .iter()
            .zip(albedo)
            .map(|(row, rho)| {
                std::array::from_fn(|c| {
                    f64::from(rho[c]) * row.iter().zip(&current).map(|(t, b)| t * b[c]).sum::<f64>()
                })
            })
            .collect();
        for (s, b) in total.iter_mut().zip(&current) {
            for c in 0..3 {
                s[c] += b[c];
            }
        }
    }
    total
}

fn gather_radiance(
    side: usize,
    bounces: usize,
    k: &CsrMatrix,
    albedo: &[[f32; 3]],
    direct: &[[f32; 3]],
    solver: BounceSolver,
) -> Vec<Rgb4> {
    let n = side * side;
    let transfer = Transfer::from_parts(side, bounces, k, Some(k), albedo, &vec![[1.0; 3]; n], solver);
    transfer.gather_radiance(direct, &mut FrameTimings::default())
}

fn max_relative_difference(test: &[Rgb4], truth: &[[f64; 3]]) -> f64 {
    let scale = truth.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    test.iter().zip(truth).flat_map(|(t, r)| (0..3).map(move |c| (f64::from(t[c]) - r[c]).abs())).fold(0.0, f64::max)
        / scale
}

/// When T[i, ·] is the same for every receiver i of a cluster, the incident light is constant
/// over clusters and the coarse level is exact: any slip in the cluster layout (rows versus
/// columns of the square, which gathers a cluster holds, whose albedo weights a source) breaks
/// it, because the source side and the albedo vary from gather to gather.
#[test]
fn coarse_bounces_are_exact_when_transport_is_constant_over_receiver_clusters() {
    let (side, cluster_side, bounces) = (16, 4, 6);
    let n = side * side;
    let mut rng = Rng::for_stream(11, 0);
    let coarse_side = side / cluster_side;
    let cluster = |g: usize| (g / side / cluster_side) * coarse_side + (g % side) / cluster_side;
    let cluster_rows: Vec<Vec<f64>> =
        (0..coarse_side * coarse_side).map(|_| (0..n).map(|_| 1.6 * rng.next_f64() / n as f64).collect()).collect();
    let t: Vec<Vec<f64>> = (0..n).map(|g| cluster_rows[cluster(g)].clone()).collect();
    let albedo: Vec<[f32; 3]> = (0..n).map(|_| std::array::from_fn(|_| (0.2 + 0.7 * rng.next_f64()) as f32)).collect();
    let direct: Vec<[f32; 3]> = (0..n)
        .map(|_| std::array::from_fn(|_| if rng.next_f64() < 0.3 { 0.0 } else { rng.next_f64() as f32 }))
        .collect();
    let truth = dense_series(&t, &albedo, &direct, bounces);
    let k = haar_rows(&t);
    for solver in [
        BounceSolver::Exact,
        BounceSolver::Coarse { exact_bounces: 1, coarse_side },
        BounceSolver::Coarse { exact_bounces: 3, coarse_side },
        BounceSolver::Coarse { exact_bounces: 1, coarse_side: 2 * coarse_side },
    ] {
        let got = gather_radiance(side, bounces, &k, &albedo, &direct, solver);
        // f32 transforms and i16 values (relative quantum 2⁻¹⁶ of a row's largest
        // coefficient) over five bounces: ~10⁻⁴ of the largest radiance.
        let d = max_relative_difference(&got, &truth);
        assert!(d < 5e-4, "{solver:?}: max difference {d} of the largest radiance");
    }
    // Clusters that straddle the receiver blocks (8×8 for a T constant on 4×4) do lose light
    // detail: the test can tell.
    let solver = BounceSolver::Coarse { exact_bounces: 1, coarse_side: coarse_side / 2 };
    let got = gather_radiance(side, bounces, &k, &albedo, &direct, solver);
    assert!(max_relative_difference(&got, &truth) > 5e-3);
}

/// The uniform kernel T = a/N and one albedo ρ: every bounce is the mean of the previous one
/// times aρ, so Σ_k b_k = b₀ + m₀ Σ_{k=1}^{B−1} (aρ)^k with m₀ the mean direct radiance.
#[test]
fn uniform_kernel_series_has_its_closed_form() {
    let (side, bounces, a, rho) = (8, 5, 0.9f64, 0.7f32);
    let n = side * side;
    let t = vec![vec![a / n as f64; n]; n];
    let k = haar_rows(&t);
    let mut rng = Rng::for_stream(5, 0);
    let direct: Vec<[f32; 3]> =
        (0..n).map(|_| std::array::from_fn(|c| (rng.next_f64() * (c + 1) as f64) as f32)).collect();
    let mean: [f64; 3] = std::array::from_fn(|c| direct.iter().map(|b| f64::from(b[c])).sum::<f64>() / n as f64);
    let series: f64 = (1..bounces as i32).map(|k| (a * f64::from(rho)).powi(k)).sum();
    let truth: Vec<[f64; 3]> =
        direct.iter().map(|b| std::array::from_fn(|c| f64::from(b[c]) + mean[c] * series)).collect();
    for solver in [BounceSolver::Exact, BounceSolver::Coarse { exact_bounces: 1, coarse_side: 2 }] {
        let got = gather_radiance(side, bounces, &k, &vec![[rho; 3]; n], &direct, solver);
        let d = max_relative_difference(&got, &truth);
        assert!(d < 1e-5, "{solver:?}: max difference {d}");
    }
}
