//! pca-fit against independent truth: prescribed spectra (Eckart–Young), a known covariance,
//! exact unions of subspaces, brute-force dense relighting, and the monotone iterative CPCA.

mod common;

use common::*;
use faer::{Mat, Par, Side};
use formats::basis::Basis;
use formats::npy::DenseMatrix;
use models::{Lighting, ModelError};
use pca_fit::subspace::fit_subspace;
use pca_fit::{fit, FitConfig, Mode, PcaError, PcaModel, RankRule};

fn config(mode: Mode, rank: usize) -> FitConfig {
    FitConfig { mode, rank: RankRule::Fixed(rank), iterate: 0, tol: 0.0, channels: 1 }
}

/// √(Σ_{i ≥ r} σ_i²), summed from the small end.
fn eckart_young(sigma: &[f64], r: usize) -> f64 {
    sigma[r..].iter().rev().map(|s| s * s).sum::<f64>().sqrt()
}

#[test]
fn truncated_svd_error_is_eckart_young_on_random_matrices() {
    let mut g = Gauss::new(1);
    let sigma: Vec<f64> = (0..24).map(|i| 3.0 * 0.9f64.powi(i)).collect();
    let a = with_spectrum(150, 40, &sigma, &mut g);
    let dense = to_dense(&a);
    for r in [0, 1, 5, 12, 23] {
        let model = fit(&dense, None, &config(Mode::Svd, r)).unwrap().model;
        let error = squared_difference(&dense, &model.reconstruct_dense()).sqrt();
        let want = eckart_young(&sigma, r);
        assert!((error - want).abs() <= 1e-4 * want, "rank {r}: error {error}, Eckart–Young {want}");
        assert_eq!(model.ranks, vec![r]);
    }
}

#[test]
fn truncated_svd_error_is_eckart_young_at_condition_1e8_and_beyond() {
    // Spectra from 1 down to 1e-8 and 1e-10, in f64 (float32 cannot hold such a tail): the
    // residual of the fitted subspace, computed directly, must match the dropped σ.
    let mut g = Gauss::new(2);
    for (smallest, (m, n)) in [(1e-8f64, (120, 40)), (1e-10, (40, 90))] {
        let k = 40;
        let sigma: Vec<f64> = (0..k).map(|i| smallest.powf(i as f64 / (k - 1) as f64)).collect();
        let a = row_major(&with_spectrum(m, n, &sigma, &mut g));
        let members: Vec<usize> = (0..m).collect();
        for r in [1, 10, 30, 38, 39] {
            let s = fit_subspace(&a, n, &members, false, RankRule::Fixed(r), 0, Par::Seq).unwrap();
            let mut residual = 0.0;
            for i in 0..m {
                for c in 0..n {
                    let approx: f64 = (0..r).map(|j| s.coefficients[i * r + j] * s.basis[j * n + c]).sum();
                    residual += (a[i * n + c] - approx).powi(2);
                }
            }
            let (error, want) = (residual.sqrt(), eckart_young(&sigma, r));
            assert!((error - want).abs() <= 1e-4 * want, "σ_min {smallest:e}, rank {r}: {error:e} vs {want:e}");
            assert!((s.residual.sqrt() - want).abs() <= 1e-4 * want);
        }
    }
}

#[test]
fn covariance_eigen_loses_the_error_that_svd_keeps() {
    // The numerical reason `subspace` uses the SVD: at condition 1e8 the Gram matrix AᵀA has
    // eigenvalues down to 1e-16·σ₁², at its rounding level, so the dropped energy it reports is
    // wrong while the SVD's (checked above to 1e-4) is right.
    let mut g = Gauss::new(3);
    let sigma: Vec<f64> = (0..40).map(|i| 1e-8f64.powf(i as f64 / 39.0)).collect();
    let a = with_spectrum(120, 40, &sigma, &mut g);
    let gram: Mat<f64> = a.transpose() * &a;
    let mut eigen = gram.self_adjoint_eigenvalues(Side::Lower).unwrap();
    eigen.reverse();
    let dropped: f64 = eigen[39..].iter().sum();
    let want = sigma[39] * sigma[39];
    assert!((dropped - want).abs() > 1e-2 * want, "Gram route unexpectedly accurate: {dropped:e} vs {want:e}");
}

#[test]
fn pca_recovers_a_known_covariance() {
    // x = μ + Q diag(√λ) z, z ~ N(0, I): PCA's mean is μ, its basis spans Q's leading columns and
    // the coefficient variances are λ (within sampling error, √(2/n) ≈ 2.2% here).
    let mut g = Gauss::new(4);
    let (n, d) = (4000, 6);
    let lambda = [9.0f64, 4.0, 1.0, 0.01, 0.01, 0.01];
    let q = orthonormal(d, d, &mut g);
    let mu: Vec<f64> = (0..d).map(|i| i as f64 - 2.5).collect();
    let mut x = DenseMatrix::zeros(n, d);
    for r in 0..n {
        let z: Vec<f64> = lambda.iter().map(|l| l.sqrt() * g.next()).collect();
        for c in 0..d {
            x.row_mut(r)[c] = (mu[c] + (0..d).map(|j| q[(c, j)] * z[j]).sum::<f64>()) as f32;
        }
    }
    let model = fit(&x, None, &config(Mode::Pca, 3)).unwrap().model;
    for c in 0..d {
        assert!((model.mean(0)[c] as f64 - mu[c]).abs() < 0.2, "mean[{c}]");
    }
    for j in 0..3 {
        let variance = (0..n).map(|i| (model.coefficients[i * 3 + j] as f64).powi(2)).sum::<f64>() / n as f64;
        assert!((variance / lambda[j] - 1.0).abs() < 0.1, "component {j}: variance {variance}, λ = {}", lambda[j]);
        // |cos| of the angle to the true principal axis.
        let b = model.basis(0, j);
        let cos: f64 = (0..d).map(|c| b[c] as f64 * q[(c, j)]).sum::<f64>().abs();
        assert!(cos > 0.99, "component {j} is {cos} aligned with the true axis");
    }
}

#[test]
fn static_cpca_is_exact_on_a_union_of_subspaces() {
    let mut g = Gauss::new(5);
    let (x, labels) = subspace_union(3, 40, 2, 10, 0.0, &mut g);
    let r = fit(&x, Some(&labels), &config(Mode::Cpca, 2)).unwrap();
    let relative =
        squared_difference(&x, &r.model.reconstruct_dense()) / x.data.iter().map(|&v| (v as f64).powi(2)).sum::<f64>();
    assert!(relative < 1e-12, "relative squared error {relative}");
    assert_eq!(r.model.ranks, vec![2, 2, 2]);
    // Global PCA of rank 2 cannot: three planes do not share one.
    let global = fit(&x, None, &config(Mode::Pca, 2)).unwrap().model;
    assert!(
        squared_difference(&x, &global.reconstruct_dense())
            > 1e3 * squared_difference(&x, &r.model.reconstruct_dense())
    );
}

#[test]
fn iterative_cpca_error_never_increases_and_beats_static() {
    let mut g = Gauss::new(6);
    // Planes through nearby means: a distance-based clustering cannot tell them apart, the
    // reconstruction error can.
    let (x, truth) = subspace_union_spread(4, 60, 2, 12, 0.01, 0.3, &mut g);
    // Start from a damaged clustering: 40% of the rows relabelled at random.
    let labels: Vec<i32> =
        truth.iter().map(|&l| if g.uniform() < 0.4 { (g.uniform() * 4.0) as i32 % 4 } else { l }).collect();
    let cfg = FitConfig { iterate: 30, ..config(Mode::Cpca, 2) };
    let r = fit(&x, Some(&labels), &cfg).unwrap();
    assert!(r.error_history.len() >= 2, "{:?}", r.error_history);
    for w in r.error_history.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-12), "error increased: {:?}", r.error_history);
    }
    // The reported error is the real one of the stored model (float32 rounding aside).
    let actual = squared_difference(&x, &r.model.reconstruct_dense());
    let last = *r.error_history.last().unwrap();
    assert!((actual - last).abs() <= 1e-3 * last, "model error {actual} vs fit {last}");
    // It finds the planes: the error is the noise's (0.01² per value, 10 of 12 dimensions per row).
    let from_truth = fit(&x, Some(&truth), &config(Mode::Cpca, 2)).unwrap().error_history[0];
    assert!(
        last <= 1.01 * from_truth,
        "iterative {last} vs true clustering {from_truth}: {:?} {:?}",
        r.error_history,
        r.moved
    );
    assert!(last < 0.01 * r.error_history[0]);
    // From a random clustering of far-apart planes it needs many passes (and may stop in a
    // local minimum), but never goes up.
    let (far, _) = subspace_union(6, 40, 2, 12, 0.01, &mut g);
    let random: Vec<i32> = (0..far.rows).map(|_| (g.uniform() * 6.0) as i32 % 6).collect();
    let r = fit(&far, Some(&random), &cfg).unwrap();
    assert!(r.error_history.len() >= 4, "{:?}", r.error_history);
    for w in r.error_history.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-12), "error increased: {:?}", r.error_history);
    }
    assert!(*r.error_history.last().unwrap() < 0.5 * r.error_history[0]);
    // With --energy the ranks are held, so it is monotone too.
    let cfg = FitConfig { rank: RankRule::Energy(0.99), ..cfg };
    let r = fit(&x, Some(&labels), &cfg).unwrap();
    for w in r.error_history.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-12), "energy: error increased: {:?}", r.error_history);
    }
}

#[test]
fn duplicate_zero_and_small_clusters() {
    let a = [1.0f32, 2.0, 3.0, 4.0, 5.0];
    let b = [0.5f32, -1.0, 0.0, 2.0, 1.0];
    let mut x = DenseMatrix::zeros(31, 5);
    let mut labels = vec![0; 31];
    for r in 0..30 {
        let (row, l) = match r % 3 {
            0 => ([0.0; 5], 0),
            1 => (a, 1),
            _ => (b, 2),
        };
        x.row_mut(r).copy_from_slice(&row);
        labels[r] = l;
    }
    x.row_mut(30).copy_from_slice(&[7.0, 0.0, 0.0, 1.0, 0.0]);
    labels[30] = 3; // a one-row cluster, asked for rank 4
    let r = fit(&x, Some(&labels), &config(Mode::Cpca, 4)).unwrap();
    assert_eq!(r.model.ranks, vec![0, 0, 0, 0], "identical rows need no components");
    assert_eq!(squared_difference(&x, &r.model.reconstruct_dense()), 0.0);
    assert_eq!(r.model.storage_bytes(), 4 * (4 * 5 + 31), "means and labels only");
    // Global SVD: rank 3 (zero rows add nothing), exact.
    let svd = fit(&x, None, &config(Mode::Svd, 8)).unwrap().model;
    assert_eq!(svd.ranks, vec![3]);
    assert!(squared_difference(&x, &svd.reconstruct_dense()) < 1e-10);
    // An all-zero matrix (a fully occluded scene).
    let zero = DenseMatrix::zeros(6, 4);
    for mode in [Mode::Svd, Mode::Pca] {
        let m = fit(&zero, None, &config(mode, 2)).unwrap().model;
        assert_eq!((m.ranks.to_vec(), m.reconstruct_dense()), (vec![0], zero.clone()));
    }
}

#[test]
fn deterministic() {
    let mut g = Gauss::new(7);
    let (x, labels) = subspace_union(4, 30, 3, 9, 0.1, &mut g);
    let cfg = FitConfig { iterate: 5, ..config(Mode::Cpca, 2) };
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fit(&x, Some(&labels), &cfg).unwrap())
    };
    let one = in_pool(1);
    assert_eq!(one.model, in_pool(1).model);
    assert_eq!(one.model, in_pool(3).model);
    assert_eq!(one.error_history, in_pool(3).error_history);
    let svd = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| fit(&x, None, &config(Mode::Svd, 3)).unwrap().model)
    };
    assert_eq!(svd(2), svd(2));
}

#[test]
fn bad_inputs_are_clear_errors() {
    let mut g = Gauss::new(8);
    let (x, labels) = subspace_union(2, 5, 1, 4, 0.1, &mut g);
    let cpca = config(Mode::Cpca, 1);
    let e = fit(&x, Some(&labels[..9]), &cpca).unwrap_err();
    assert!(matches!(e, PcaError::LabelsLength { labels: 9, rows: 10 }), "{e}");
    assert!(e.to_string().contains("9 entries") && e.to_string().contains("10 rows"));
    let mut negative = labels.clone();
    negative[3] = -1;
    assert!(matches!(fit(&x, Some(&negative), &cpca), Err(PcaError::NegativeLabel { row: 3, .. })));
    // A label past the row count would only add empty clusters (and memory for each).
    let mut huge = labels.clone();
    huge[7] = i32::MAX;
    let e = fit(&x, Some(&huge), &cpca).unwrap_err();
    assert!(matches!(e, PcaError::LabelTooLarge { row: 7, rows: 10, .. }), "{e}");
    huge[7] = 9; // rows − 1: the largest label that can be valid
    assert!(pca_fit::check_labels(&huge, 10).is_ok());
    huge[7] = 10;
    assert!(matches!(pca_fit::check_labels(&huge, 10), Err(PcaError::LabelTooLarge { value: 10, .. })));
    assert!(matches!(fit(&x, None, &cpca), Err(PcaError::MissingLabels)));
    assert!(matches!(fit(&x, Some(&labels), &config(Mode::Svd, 1)), Err(PcaError::LabelsNotUsed { .. })));
    assert!(matches!(
        fit(&x, None, &FitConfig { iterate: 2, ..config(Mode::Pca, 1) }),
        Err(PcaError::IterateNeedsClusters)
    ));
    assert!(matches!(
        fit(&x, None, &FitConfig { rank: RankRule::Energy(1.5), ..config(Mode::Pca, 1) }),
        Err(PcaError::BadEnergy(_))
    ));
    let mut nan = x.clone();
    nan.row_mut(6)[2] = f32::INFINITY;
    let e = fit(&nan, None, &config(Mode::Pca, 1)).unwrap_err();
    assert!(matches!(e, PcaError::NonFinite { row: 6, col: 2, .. }), "{e}");
    assert!(matches!(
        fit(&x, None, &FitConfig { channels: 3, ..config(Mode::Pca, 1) }),
        Err(PcaError::Channels { .. })
    ));
}

/// Σ_j T[row, j] L_j[c] on the dense matrix, in f64: the reference for model relighting.
fn relight_dense(t: &DenseMatrix, channels: usize, lighting: &[[f32; 3]]) -> Vec<[f64; 3]> {
    let dot =
        |row: usize, c: usize| -> f64 { t.row(row).iter().zip(lighting).map(|(&a, l)| a as f64 * l[c] as f64).sum() };
    (0..t.rows / channels)
        .map(|o| {
            if channels == 3 {
                [dot(3 * o, 0), dot(3 * o + 1, 1), dot(3 * o + 2, 2)]
            } else {
                [dot(o, 0), dot(o, 1), dot(o, 2)]
            }
        })
        .collect()
}

#[test]
fn relighting_the_model_equals_relighting_its_dense_reconstruction() {
    let mut g = Gauss::new(9);
    let (x, labels) = subspace_union(5, 36, 4, 25, 0.3, &mut g);
    let lighting: Vec<[f32; 3]> = (0..25).map(|_| [g.next() as f32, g.uniform() as f32, 1.0]).collect();
    let sh5 = Lighting::from_rgb(Basis::Sh { order: 5 }, &lighting);
    for channels in [1, 3] {
        let cfg = FitConfig { channels, ..config(Mode::Cpca, 3) };
        let model = fit(&x, Some(&labels), &cfg).unwrap().model;
        let want = relight_dense(&model.reconstruct_dense(), channels, &lighting);
        let got = model.relight(&sh5).unwrap();
        let scale = want.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let worst =
            got.iter().flatten().zip(want.iter().flatten()).fold(0.0f64, |m, (&a, &b)| m.max((a as f64 - b).abs()));
        assert!(worst <= 1e-5 * scale, "channels {channels}: max difference {worst:e} of {scale:e}");
    }
    let model = fit(&x, Some(&labels), &config(Mode::Cpca, 3)).unwrap().model;
    let sh4 = Lighting::from_rgb(Basis::Sh { order: 4 }, &lighting[..16]);
    assert!(matches!(model.relight(&sh4), Err(ModelError::LightingLength { found: 16, expected: 25 })));
}

#[test]
fn model_round_trips_through_npz() {
    let mut g = Gauss::new(10);
    let (x, labels) = subspace_union(3, 20, 2, 7, 0.2, &mut g);
    let model = fit(&x, Some(&labels), &FitConfig { channels: 3, ..config(Mode::Cpca, 2) }).unwrap().model;
    let dir = std::env::temp_dir().join(format!("pca-fit-roundtrip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("model.npz");
    model.write(&path).unwrap();
    assert_eq!(PcaModel::read(&path).unwrap(), model);
    std::fs::write(&path, b"not a zip").unwrap();
    assert!(PcaModel::read(&path).is_err());
}
