//! The streaming encoder, the lighting projection/selection and the relighting product,
//! against dense brute force in texel space.

mod common;
use formats::basis::Basis;
use formats::cubemap::CubeMap;
use formats::haar::{forward_cube, inverse_cube, HaarScratch};
use formats::npy::DenseMatrix;
use formats::npz::CsrMatrix;
use models::wavelet::{select_terms, ColumnBlocks, TermRanking};
use models::Lighting;
use std::path::Path;
use wavelet_encode::*;

fn encode(
    m: &DenseMatrix,
    r: usize,
    rule: KeepRule,
    quantizer: Option<Quantizer>,
    chunk_rows: usize,
    threads: usize,
) -> (CsrMatrix, EncodeStatistics) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let config = EncodeConfig {
        resolution: r,
        rule,
        weights: None,
        quantizer,
        noise_floor: None,
        quantize_groups: None,
        chunk_rows,
    };
    pool.install(|| encode_stream(&mut DenseRows { matrix: m, next_row: 0 }, &config, &|_| {})).unwrap()
}

/// Row i of the CSR back in texel space (inverse transform).
fn decode_row(csr: &CsrMatrix, i: usize) -> Vec<f64> {
    let mut coeffs = vec![0.0f64; csr.cols];
    for e in csr.indptr[i]..csr.indptr[i + 1] {
        coeffs[csr.indices[e] as usize] = csr.data[e] as f64;
    }
    let mut texels = vec![0.0; csr.cols];
    inverse_cube(&coeffs, &mut texels, &mut HaarScratch::new());
    texels
}

#[test]
fn csr_follows_scipy_layout_rules_and_statistics_match_the_decoded_error() {
    let r = 8;
    let m = common::transport_rows(23, r, 1);
    for (rule, q) in [
        (KeepRule::Top(40), None),
        (KeepRule::Energy(0.99), None),
        (KeepRule::Threshold(0.05), None),
        (KeepRule::Top(40), Some(Quantizer::new(8).unwrap())),
    ] {
        let (csr, stats) = encode(&m, r, rule, q, 5, 2);
        csr.validate(Path::new("test")).unwrap();
        assert_eq!((csr.rows, csr.cols, csr.indptr.len()), (23, 6 * r * r, 24));
        assert!(csr.indptr.windows(2).all(|w| w[0] <= w[1]));
        assert!((0..csr.rows).all(|i| csr.indices[csr.indptr[i]..csr.indptr[i + 1]].windows(2).all(|p| p[0] < p[1])));
        assert_eq!(stats.nnz, csr.nnz());
        if let KeepRule::Top(n) = rule {
            assert!((0..csr.rows).all(|i| csr.indptr[i + 1] - csr.indptr[i] <= n));
        }
        // The reported error is the texel-space error of what was stored (Parseval).
        let (mut err, mut total, mut row_rel) = (0.0, 0.0, 0.0);
        for i in 0..m.rows {
            let decoded = decode_row(&csr, i);
            let (mut e, mut t) = (0.0, 0.0);
            for (a, b) in m.row(i).iter().zip(&decoded) {
                e += (*a as f64 - b).powi(2);
                t += (*a as f64).powi(2);
            }
            err += e;
            total += t;
            row_rel += e / t;
        }
        let row_rms = (row_rel / m.rows as f64).sqrt();
        assert!((row_rms - stats.row_relative_error_rms()).abs() <= 1e-4 * row_rms.max(1e-3));
        let rel = (err / total).sqrt();
        assert!(
            (rel - stats.relative_error()).abs() <= 1e-5 * rel.max(1e-3),
            "{rule:?} {q:?}: {rel} vs {}",
            stats.relative_error()
        );
        assert!(rel > 0.0 && rel < 0.2, "{rule:?}: relative error {rel}");
    }
}

#[test]
fn keeping_everything_is_lossless() {
    let r = 4;
    let m = common::transport_rows(7, r, 2);
    let (csr, stats) = encode(&m, r, KeepRule::Threshold(0.0), None, 3, 1);
    assert!(stats.relative_error() < 1e-6 && (stats.kept_energy_fraction() - 1.0).abs() < 1e-12);
    for i in 0..m.rows {
        for (a, b) in m.row(i).iter().zip(decode_row(&csr, i)) {
            assert!((*a as f64 - b).abs() < 1e-5);
        }
    }
}

#[test]
fn output_is_independent_of_chunking_and_threads() {
    let r = 8;
    let m = common::transport_rows(31, r, 3);
    let reference = encode(&m, r, KeepRule::Energy(0.95), None, 31, 1);
    for (chunk, threads) in [(1, 1), (4, 2), (7, 3)] {
        assert_eq!(encode(&m, r, KeepRule::Energy(0.95), None, chunk, threads), reference);
    }
}

#[test]
fn non_finite_input_and_wrong_columns_are_errors() {
    let r = 4;
    let mut m = common::transport_rows(3, r, 4);
    m.data[6 * r * r + 5] = f32::NAN;
    let config = EncodeConfig {
        resolution: r,
        rule: KeepRule::Top(3),
        weights: None,
        quantizer: None,
        noise_floor: None,
        quantize_groups: None,
        chunk_rows: 2,
    };
    let err = encode_stream(&mut DenseRows { matrix: &m, next_row: 0 }, &config, &|_| {}).unwrap_err();
    assert!(matches!(err, EncodeError::NonFinite { row: 1, col: 5, .. }), "{err}");
    let config = EncodeConfig { resolution: 8, ..config };
    assert!(matches!(
        encode_stream(&mut DenseRows { matrix: &m, next_row: 0 }, &config, &|_| {}),
        Err(EncodeError::Columns { .. })
    ));
}

fn test_cube(r: usize) -> CubeMap {
    let u = common::uniform(6 * r * r * 3, 9);
    let mut texels: Vec<[f32; 3]> = u.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    texels[5] = [500.0, 400.0, 300.0]; // a small sun
    CubeMap { resolution: r, texels }
}

#[test]
fn lighting_projection_round_trips_and_magnitude_selection_is_the_best_k_term() {
    let r = 8;
    let cube = test_cube(r);
    let lighting = Lighting::haar(&cube);
    let back = lighting.haar_to_cube();
    for (a, b) in cube.texels.iter().zip(&back.texels) {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-4 * a[c].abs().max(1.0));
        }
    }
    // Each ranking keeps exactly the K best scores of a brute-force ranking.
    let k = 20;
    let area = formats::haar::support_solid_angles(r);
    for (ranking, weight) in
        [(TermRanking::Magnitude, vec![1.0; area.len()]), (TermRanking::Area(area.clone()), area.clone())]
    {
        let sparse = select_terms(&lighting, k, &ranking).unwrap();
        assert_eq!(sparse.len(), k);
        let score = |j: usize| lighting.rgb(j).iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt() * weight[j];
        let smallest_kept = sparse.indices.iter().map(|&j| score(j as usize)).fold(f64::INFINITY, f64::min);
        let largest_dropped =
            (0..lighting.len()).filter(|j| !sparse.indices.contains(&(*j as u32))).map(score).fold(0.0, f64::max);
        assert!(smallest_kept >= largest_dropped, "{}", ranking.name());
        for (&j, v) in sparse.indices.iter().zip(&sparse.values) {
            assert_eq!(*v, lighting.rgb(j as usize));
        }
    }
    // Area weighting prefers a coarse term to a finer one of somewhat larger magnitude.
    let (coarse, fine) = (1, 6 * r * r - 1); // face +X's coarsest detail, face −Z's last finest one
    let mut two = vec![[0.0f32; 3]; 6 * r * r];
    two[coarse] = [1.0; 3];
    two[fine] = [2.0; 3];
    let two = Lighting::from_rgb(Basis::Haar { resolution: r }, &two);
    assert_eq!(select_terms(&two, 1, &TermRanking::Magnitude).unwrap().indices, [fine as u32]);
    assert_eq!(select_terms(&two, 1, &TermRanking::Area(area)).unwrap().indices, [coarse as u32]);
}

/// Dense texel-space transport (channels × outputs rows) and its Haar CSR, all kept.
fn transport_pair(outputs: usize, channels: usize, r: usize) -> (DenseMatrix, CsrMatrix) {
    let m = common::transport_rows(outputs * channels, r, 5);
    let (csr, _) = encode(&m, r, KeepRule::Threshold(0.0), None, 64, 2);
    (m, csr)
}

#[test]
fn sparse_product_equals_the_texel_space_product_with_the_truncated_lighting() {
    let r = 8;
    let cube = test_cube(r);
    let lighting = Lighting::haar(&cube);
    for channels in [1, 3] {
        // 1100 outputs: more than one row block, the last one partial.
        let outputs = 1100;
        let (dense, csr) = transport_pair(outputs, channels, r);
        let blocks = ColumnBlocks::from_csr(&csr, channels).unwrap();
        assert_eq!((blocks.outputs(), blocks.nnz()), (outputs, csr.nnz()));
        for k in [1, 50, 6 * r * r] {
            let sparse = select_terms(&lighting, k, &TermRanking::Magnitude).unwrap();
            let mut out = vec![[0.0f32; 3]; outputs];
            blocks.relight(&sparse, &mut out).unwrap();
            // Independent: synthesise the truncated lighting in texel space, then Σ T·L there.
            let truncated = sparse.to_dense(r).haar_to_cube();
            for o in (0..outputs).step_by(37) {
                for c in 0..3 {
                    let row = if channels == 3 { dense.row(o * 3 + c) } else { dense.row(o) };
                    let expected: f64 = row.iter().zip(&truncated.texels).map(|(t, l)| *t as f64 * l[c] as f64).sum();
                    let got = out[o][c] as f64;
                    assert!(
                        (got - expected).abs() <= 1e-4 * expected.abs().max(1.0),
                        "channels={channels} K={k} output {o} c{c}: {got} vs {expected}"
                    );
                }
            }
        }
    }
}

#[test]
fn column_norms_and_transport_ranking() {
    let r = 4;
    let (_, csr) = transport_pair(50, 3, r);
    let blocks = ColumnBlocks::from_csr(&csr, 3).unwrap();
    let norms = blocks.column_norms();
    for j in 0..csr.cols {
        let brute: f64 = (0..csr.nnz())
            .filter(|&e| csr.indices[e] as usize == j)
            .map(|e| (csr.data[e] as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((norms[j] - brute).abs() <= 1e-9 * brute.max(1.0));
    }
    // A lighting term whose column is empty is never chosen by transport weighting.
    let mut lighting: Vec<[f32; 3]> = Lighting::haar(&test_cube(r)).iter_rgb().collect();
    let empty = (0..csr.cols).find(|&j| norms[j] == 0.0);
    if let Some(j) = empty {
        lighting[j] = [1e6; 3];
        let lighting = Lighting::from_rgb(Basis::Haar { resolution: r }, &lighting);
        let chosen = select_terms(&lighting, 10, &TermRanking::Transport(norms.clone())).unwrap();
        assert!(!chosen.indices.contains(&(j as u32)));
    }
    assert!(ColumnBlocks::from_csr(&csr, 2).is_err());
}

#[test]
fn lighting_prior_is_the_rms_coefficient() {
    let r = 4;
    let a = Lighting::haar(&test_cube(r));
    let b = Lighting::from_rgb(a.basis(), &vec![[0.0f32; 3]; a.len()]);
    let prior = lighting_prior(&[a.clone(), b]).unwrap();
    for (j, p) in prior.iter().enumerate() {
        let expected = (a.rgb(j).iter().map(|c| (*c as f64).powi(2)).sum::<f64>() / 6.0).sqrt();
        assert!((*p as f64 - expected).abs() <= 1e-6 * expected.max(1e-3));
    }
    let mut scratch = HaarScratch::<f32>::new();
    let mut tmp = vec![0.0f32; 6 * r * r];
    forward_cube(&vec![1.0f32; 6 * r * r], &mut tmp, &mut scratch);
    assert!((tmp[0] - r as f32).abs() < 1e-5, "a constant face has scaling coefficient R");
}
