//! The compressed model kinds against the dense transport they stand for: a Haar-wavelet
//! model with every coefficient kept relights like the dense cube matrix it was encoded from
//! (Parseval), with K terms like the dense matrix under the K-term lighting (terms ranked here
//! by brute force), and a PCA model like its reconstructed dense matrix.

mod common;

use common::*;
use formats::basis::Basis;
use formats::envmap::LatLongMap;
use formats::npy::DenseMatrix;
use models::{DenseTransport, LightingTerms, PcaTransport, TermRule, WaveletTransport};
use relight::gbuffer::{GBuffer, PrimarySample};
use relight::{ImageTarget, Lighting, Model, ModelError, ModelLayout, Relighter, TransportModel};
use rng::SplitMix64;

/// Non-negative transport-like rows: a smooth cosine-like lobe, a sharp "shadow" cutting part
/// of it off, and noise, so that the Haar coefficients span every scale.
fn transport(rows: usize, resolution: usize) -> DenseMatrix {
    let cols = 6 * resolution * resolution;
    let mut rng = SplitMix64::new(11);
    let mut m = DenseMatrix::zeros(rows, cols);
    for r in 0..rows {
        let edge = (r * 5) % resolution;
        for (j, v) in m.row_mut(r).iter_mut().enumerate() {
            let (face, t, s) = (j / (resolution * resolution), (j / resolution) % resolution, j % resolution);
            let lobe = 1.0 + ((face + r) % 6) as f32 * 0.3 + (s + 2 * t) as f32 / resolution as f32;
            let shadow = if face == r % 6 && s < edge { 0.05 } else { 1.0 };
            *v = 1e-3 * (lobe * shadow + 0.2 * rng.next_f32());
        }
    }
    m
}

/// A smooth map with a small, very bright "sun" (all frequencies in the lighting).
fn sun_env(width: usize) -> LatLongMap {
    let mut env = smooth_env(width);
    let (x, y) = (width / 5, width / 8);
    env.image.set(x, y, [3e3, 2.5e3, 2e3]);
    env.image.set(x + 1, y, [1e3, 1e3, 8e2]);
    env
}

fn with_basis(layout: &ModelLayout, basis: Basis) -> ModelLayout {
    ModelLayout { basis, ..layout.clone() }
}

/// Each output's radiance of `model` under `env` rotated by `degrees`.
fn relight(model: &Model, env: &LatLongMap, target: ImageTarget, degrees: f64) -> Vec<[f32; 3]> {
    let relighter = Relighter::new(model, env, target).unwrap();
    relighter.output_radiance(&relighter.lighting(degrees))
}

fn assert_outputs_close(found: &[[f32; 3]], expected: &[[f32; 3]], rel: f64, what: &str) {
    assert_eq!(found.len(), expected.len());
    for (o, (f, e)) in found.iter().zip(expected).enumerate() {
        assert_close(*f, e.map(f64::from), rel, &format!("{what}, output {o}"));
    }
}

#[test]
fn wavelet_model_with_every_term_equals_the_dense_cube_relight() {
    let resolution = 8;
    let env = sun_env(64);
    for channels in [1, 3] {
        let outputs = 37;
        let dense_matrix = transport(outputs * channels, resolution);
        let layout = pixel_layout(Basis::Cube { resolution }, outputs, 1, channels);
        let csr = encode_all(&dense_matrix, resolution);
        let wavelet = Model::Wavelet(
            WaveletTransport::new(with_basis(&layout, Basis::Haar { resolution }), &csr, LightingTerms::ALL).unwrap(),
        );
        let dense = Model::Dense(DenseTransport::new(layout, dense_matrix).unwrap());
        let target = || ImageTarget::Pixels { width: outputs, height: 1 };
        for degrees in [0.0, 47.0] {
            let expected = relight(&dense, &env, target(), degrees);
            let found = relight(&wavelet, &env, target(), degrees);
            assert_outputs_close(&found, &expected, 1e-5, &format!("{channels} channel(s), {degrees}°"));
        }
    }
}

/// The K lighting terms with the largest ‖L_j‖·w_j, by a full sort (ties to the lower index).
fn brute_force_terms(lighting: &Lighting, k: usize, weight: impl Fn(usize) -> f64) -> Vec<usize> {
    let mut scored: Vec<(f64, usize)> = (0..lighting.len())
        .map(|j| {
            let norm = lighting.rgb(j).iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt();
            (norm * weight(j), j)
        })
        .filter(|&(s, _)| s > 0.0)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scored.into_iter().take(k).map(|(_, j)| j).collect()
}

#[test]
fn wavelet_model_with_k_terms_equals_dense_relight_of_the_k_term_lighting() {
    let resolution = 8;
    let outputs = 29;
    let env = sun_env(64);
    let dense_matrix = transport(outputs, resolution);
    let csr = encode_all(&dense_matrix, resolution);
    // ‖T·ⱼ‖ of the Haar-space matrix, in f64, from the CSR entries.
    let mut column_energy = vec![0.0f64; csr.cols];
    for (&j, &v) in csr.indices.iter().zip(&csr.data) {
        column_energy[j as usize] += (v as f64).powi(2);
    }
    let areas = formats::haar::support_solid_angles(resolution);
    let cube_layout = pixel_layout(Basis::Cube { resolution }, outputs, 1, 1);
    let haar_layout = with_basis(&cube_layout, Basis::Haar { resolution });
    let dense = DenseTransport::new(cube_layout, dense_matrix).unwrap();
    let target = || ImageTarget::Pixels { width: outputs, height: 1 };

    for (rule, weight) in [
        (TermRule::Magnitude, Box::new(|_| 1.0) as Box<dyn Fn(usize) -> f64>),
        (TermRule::Area, Box::new(|j| areas[j])),
        (TermRule::Transport, Box::new(|j| column_energy[j].sqrt())),
    ] {
        for k in [1, 10, 57] {
            let model = Model::Wavelet(
                WaveletTransport::new(haar_layout.clone(), &csr, LightingTerms { count: Some(k), rule }).unwrap(),
            );
            let degrees = 20.0;
            let found = relight(&model, &env, target(), degrees);

            let haar = Relighter::new(&model, &env, target()).unwrap().lighting(degrees);
            let mut truncated = vec![[0.0f32; 3]; haar.len()];
            for j in brute_force_terms(&haar, k, &weight) {
                truncated[j] = haar.rgb(j);
            }
            let texels = Lighting::from_rgb(Basis::Haar { resolution }, &truncated).haar_to_cube().texels;
            let mut expected = vec![[0.0f32; 3]; outputs];
            dense.synthesize(&Lighting::from_rgb(Basis::Cube { resolution }, &texels), &mut expected);
            // The K-term lighting rings below zero, so outputs can be small against the terms
            // that cancel in them: compare against the largest output.
            let scale = expected.iter().flatten().fold(0.0f32, |m, v| m.max(v.abs())) as f64;
            for (o, (f, e)) in found.iter().zip(&expected).enumerate() {
                for c in 0..3 {
                    let err = (f[c] as f64 - e[c] as f64).abs() / scale;
                    assert!(err < 1e-5, "{rule:?}, K = {k}, output {o}, channel {c}: {} vs {} ({err:.1e})", f[c], e[c]);
                }
            }
        }
    }
}

#[test]
fn wavelet_model_refuses_another_basis_and_zero_terms() {
    let resolution = 4;
    let csr = encode_all(&transport(3, resolution), resolution);
    let cube = pixel_layout(Basis::Cube { resolution }, 3, 1, 1);
    let err = WaveletTransport::new(cube.clone(), &csr, LightingTerms::ALL).err().unwrap();
    assert!(matches!(err, ModelError::KindBasis { .. }), "{err}");
    assert!(err.to_string().contains("haar:R") && err.to_string().contains("cube:4"), "{err}");
    let haar = with_basis(&cube, Basis::Haar { resolution });
    let zero = LightingTerms { count: Some(0), rule: TermRule::Magnitude };
    assert!(matches!(WaveletTransport::new(haar.clone(), &csr, zero), Err(ModelError::Terms(0))));
    // 3 rows cannot be 2 pixels.
    let two = with_basis(&pixel_layout(Basis::Cube { resolution }, 2, 1, 1), Basis::Haar { resolution });
    assert!(matches!(WaveletTransport::new(two, &csr, LightingTerms::ALL), Err(ModelError::ShapeMismatch { .. })));
}

/// A clustered model with uneven ranks (one cluster of rank 0: its rows are the mean) and
/// arbitrary, non-orthonormal bases: relighting from it is linear algebra, whatever the fit.
fn pca_model(outputs: usize, channels: usize, cols: usize) -> models::PcaModel {
    let rows = outputs * channels;
    let (clusters, max_rank) = (3, 4);
    let mut rng = SplitMix64::new(5);
    let mut random = |n: usize, offset: f32| (0..n).map(|_| rng.next_f32() - offset).collect::<Vec<f32>>();
    let ranks = vec![4, 2, 0];
    let labels: Vec<u32> = (0..rows).map(|i| ((i * 7) % clusters) as u32).collect();
    let means = random(clusters * cols, 0.0);
    let mut bases = random(clusters * max_rank * cols, 0.5);
    let mut coefficients = random(rows * max_rank, 0.5);
    // The layout's zero padding beyond each cluster's rank.
    for k in 0..clusters {
        bases[(k * max_rank + ranks[k]) * cols..(k + 1) * max_rank * cols].fill(0.0);
    }
    for (i, &l) in labels.iter().enumerate() {
        coefficients[i * max_rank + ranks[l as usize]..(i + 1) * max_rank].fill(0.0);
    }
    models::PcaModel::from(models::pca::PcaArchive {
        mode: models::pca::Mode::Cpca,
        channels,
        rows,
        cols,
        clusters,
        max_rank,
        labels: labels.into(),
        ranks: ranks.into(),
        means: means.into(),
        bases: bases.into(),
        coefficients: coefficients.into(),
    })
}

#[test]
fn pca_model_equals_relighting_its_reconstructed_dense_matrix() {
    let env = sun_env(64);
    for (basis, channels) in
        [(Basis::Sh { order: 6 }, 1), (Basis::Cube { resolution: 4 }, 3), (Basis::Sh { order: 3 }, 3)]
    {
        let outputs = 41;
        let model = pca_model(outputs, channels, basis.len());
        let reconstructed = model.reconstruct_dense();
        let layout = vertex_layout(basis, outputs, channels, false);
        let pca = Model::Pca(PcaTransport::new(layout.clone(), model).unwrap());
        let dense = Model::Dense(DenseTransport::new(layout, reconstructed).unwrap());
        for degrees in [0.0, -75.0] {
            // Through the relighter (lighting projection included), before the G-buffer.
            let target = |_: ()| ImageTarget::Vertices {
                gbuffer: GBuffer::from_samples(1, 1, 1, vec![PrimarySample::Escaped { direction: glam::Vec3::Y }]),
                albedo: vec![[0.5, 0.6, 0.7]; outputs],
            };
            let expected = relight(&dense, &env, target(()), degrees);
            let found = relight(&pca, &env, target(()), degrees);
            // The rows are signed: compare against each output's scale, Σ over its terms
            // being what rounding is relative to; the largest output bounds it from below.
            let scale = expected.iter().flatten().fold(0.0f32, |m, v| m.max(v.abs())) as f64;
            for (o, (f, e)) in found.iter().zip(&expected).enumerate() {
                for c in 0..3 {
                    let err = (f[c] as f64 - e[c] as f64).abs() / scale;
                    assert!(
                        err < 1e-5,
                        "{basis}, {channels} ch, {degrees}°, output {o}, channel {c}: {} vs {}",
                        f[c],
                        e[c]
                    );
                }
            }
        }
    }
}

#[test]
fn pca_model_refuses_a_layout_it_does_not_fit() {
    let model = pca_model(10, 3, 16);
    let sh4 = Basis::Sh { order: 4 };
    let one_channel = vertex_layout(sh4, 30, 1, false);
    assert!(matches!(
        PcaTransport::new(one_channel, model.clone()),
        Err(ModelError::ChannelsMismatch { model: 3, sidecar: 1 })
    ));
    let wrong_basis = vertex_layout(Basis::Sh { order: 3 }, 10, 3, false);
    assert!(matches!(PcaTransport::new(wrong_basis, model), Err(ModelError::ShapeMismatch { .. })));
}
