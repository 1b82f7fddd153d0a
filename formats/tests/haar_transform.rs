//! The Haar transform against independent truth: the basis functions as documented (support,
//! ±1/w, signs per quadrant), perfect reconstruction, Parseval, orthonormality, truncation
//! error, inner products; every test over f32 and f64 and several resolutions.

use formats::haar::{
    forward_cube, forward_cube_standard, forward_face, forward_face_standard, inverse_cube, inverse_cube_standard,
    inverse_face, inverse_face_standard, DetailKind, FaceCoefficient, HaarCoefficient, HaarScratch,
};
use rng::SplitMix64;

/// Deterministic uniform values in [-1, 1) (splitmix64), plus a few spikes so that the data
/// is not all of one scale.
fn test_vector(len: usize, seed: u64) -> Vec<f64> {
    let mut rng = SplitMix64::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1));
    (0..len)
        .map(|i| {
            let u = rng.next_f64() * 2.0 - 1.0;
            if i % 37 == 5 {
                100.0 * u
            } else {
                u
            }
        })
        .collect()
}

fn norm2(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

const RESOLUTIONS: [usize; 6] = [1, 2, 4, 8, 16, 64];

/// The basis function of a within-face coefficient, built from the documentation alone.
fn documented_basis_function(c: FaceCoefficient, r: usize) -> Vec<f64> {
    let mut f = vec![0.0; r * r];
    let rect = c.support(r);
    let w = rect.size;
    for row in rect.row0..rect.row0 + w {
        for col in rect.col0..rect.col0 + w {
            let top = row - rect.row0 < w / 2;
            let left = col - rect.col0 < w / 2;
            let sign = match c {
                FaceCoefficient::Scaling => 1.0,
                FaceCoefficient::Detail { kind: DetailKind::AlongColumns, .. } => {
                    if left {
                        1.0
                    } else {
                        -1.0
                    }
                }
                FaceCoefficient::Detail { kind: DetailKind::AlongRows, .. } => {
                    if top {
                        1.0
                    } else {
                        -1.0
                    }
                }
                FaceCoefficient::Detail { kind: DetailKind::Diagonal, .. } => {
                    if top == left {
                        1.0
                    } else {
                        -1.0
                    }
                }
            };
            f[row * r + col] = sign / w as f64;
        }
    }
    f
}

#[test]
fn forward_is_the_projection_onto_the_documented_basis() {
    for r in [1, 2, 4, 8, 16] {
        let texels = test_vector(r * r, r as u64);
        let mut coeffs = vec![0.0; r * r];
        forward_face(&texels, &mut coeffs, &mut HaarScratch::new());
        for (index, &c) in coeffs.iter().enumerate() {
            let basis = documented_basis_function(FaceCoefficient::from_index(index), r);
            let expected = dot(&basis, &texels);
            assert!((c - expected).abs() <= 1e-12 * (1.0 + expected.abs()), "R={r} index {index}: {c} vs {expected}");
        }
    }
}

#[test]
fn synthesis_of_a_unit_coefficient_is_the_documented_basis_function() {
    let r = 8;
    let mut scratch = HaarScratch::new();
    for index in 0..r * r {
        let mut unit = vec![0.0f64; r * r];
        unit[index] = 1.0;
        let mut f = vec![0.0; r * r];
        inverse_face(&unit, &mut f, &mut scratch);
        assert_eq!(f, documented_basis_function(FaceCoefficient::from_index(index), r), "index {index}");
    }
}

#[test]
fn basis_is_orthonormal_for_both_decompositions() {
    let r = 8;
    let n = r * r;
    let mut scratch = HaarScratch::new();
    let synth = |index: usize, standard: bool, scratch: &mut HaarScratch<f64>| {
        let mut unit = vec![0.0f64; n];
        unit[index] = 1.0;
        let mut f = vec![0.0; n];
        if standard {
            inverse_face_standard(&unit, &mut f)
        } else {
            inverse_face(&unit, &mut f, scratch)
        }
        f
    };
    for standard in [false, true] {
        let basis: Vec<Vec<f64>> = (0..n).map(|k| synth(k, standard, &mut scratch)).collect();
        for i in 0..n {
            for j in 0..n {
                let expected = if i == j { 1.0 } else { 0.0 };
                let g = dot(&basis[i], &basis[j]);
                assert!((g - expected).abs() < 1e-12, "standard={standard} <{i},{j}> = {g}");
            }
        }
    }
}

fn check_reconstruction<T>(to: fn(f64) -> T, from: fn(T) -> f64, tolerance: f64)
where
    T: formats::haar::HaarReal,
{
    for r in RESOLUTIONS {
        let x64 = test_vector(6 * r * r, 7 + r as u64);
        let x: Vec<T> = x64.iter().map(|&v| to(v)).collect();
        let mut c = vec![T::default(); x.len()];
        let mut y = vec![T::default(); x.len()];
        let mut scratch = HaarScratch::new();
        for standard in [false, true] {
            if standard {
                forward_cube_standard(&x, &mut c);
                inverse_cube_standard(&c, &mut y);
            } else {
                forward_cube(&x, &mut c, &mut scratch);
                inverse_cube(&c, &mut y, &mut scratch);
            }
            let err: f64 = x.iter().zip(&y).map(|(a, b)| (from(*a) - from(*b)).powi(2)).sum();
            let rel = (err / norm2(&x64)).sqrt();
            assert!(rel <= tolerance, "R={r} standard={standard}: relative reconstruction error {rel:e}");
            // Parseval: the energy is preserved.
            let energy: f64 = c.iter().map(|v| from(*v).powi(2)).sum();
            let rel_energy = (energy - norm2(&x64)).abs() / norm2(&x64);
            assert!(rel_energy <= 10.0 * tolerance, "R={r} standard={standard}: Parseval off by {rel_energy:e}");
        }
    }
}

#[test]
fn perfect_reconstruction_and_parseval_in_f32() {
    check_reconstruction::<f32>(|v| v as f32, |v| v as f64, 1e-6);
}

#[test]
fn perfect_reconstruction_and_parseval_in_f64() {
    check_reconstruction::<f64>(|v| v, |v| v, 1e-14);
}

#[test]
fn f32_and_f64_transforms_agree() {
    let r = 32;
    let x = test_vector(6 * r * r, 3);
    let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
    let (mut c64, mut c32) = (vec![0.0f64; x.len()], vec![0.0f32; x.len()]);
    forward_cube(&x, &mut c64, &mut HaarScratch::new());
    forward_cube(&x32, &mut c32, &mut HaarScratch::new());
    let err: f64 = c64.iter().zip(&c32).map(|(a, b)| (a - *b as f64).powi(2)).sum();
    assert!((err / norm2(&c64)).sqrt() < 1e-6);
}

#[test]
fn truncation_error_equals_energy_of_dropped_coefficients() {
    let r = 16;
    let x = test_vector(6 * r * r, 11);
    let mut scratch = HaarScratch::new();
    let mut c = vec![0.0; x.len()];
    forward_cube(&x, &mut c, &mut scratch);
    // Keep the 10% largest by magnitude (a non-linear approximation, Ng 2003 §4).
    let mut order: Vec<usize> = (0..c.len()).collect();
    order.sort_by(|&a, &b| c[b].abs().total_cmp(&c[a].abs()));
    let mut kept = vec![0.0; c.len()];
    for &k in &order[..c.len() / 10] {
        kept[k] = c[k];
    }
    let dropped: f64 = order[c.len() / 10..].iter().map(|&k| c[k] * c[k]).sum();
    let mut y = vec![0.0; x.len()];
    inverse_cube(&kept, &mut y, &mut scratch);
    let err: f64 = x.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum();
    assert!(dropped > 0.01 * norm2(&x), "the test must drop something");
    assert!((err - dropped).abs() <= 1e-10 * dropped, "error {err} vs dropped energy {dropped}");
}

#[test]
fn inner_product_is_preserved() {
    for r in [4, 32] {
        let t = test_vector(6 * r * r, 21);
        let l: Vec<f64> = test_vector(6 * r * r, 22).iter().map(|v| v.abs()).collect();
        let mut scratch = HaarScratch::new();
        let (mut wt, mut wl) = (vec![0.0; t.len()], vec![0.0; t.len()]);
        for standard in [false, true] {
            if standard {
                forward_cube_standard(&t, &mut wt);
                forward_cube_standard(&l, &mut wl);
            } else {
                forward_cube(&t, &mut wt, &mut scratch);
                forward_cube(&l, &mut wl, &mut scratch);
            }
            let (texel_space, wavelet_space) = (dot(&t, &l), dot(&wt, &wl));
            assert!((texel_space - wavelet_space).abs() <= 1e-12 * norm2(&t).sqrt() * norm2(&l).sqrt());
        }
    }
}

#[test]
fn standard_and_non_standard_agree_at_two_by_two_and_differ_above() {
    let x = test_vector(4, 5);
    let (mut a, mut b) = (vec![0.0; 4], vec![0.0; 4]);
    forward_face(&x, &mut a, &mut HaarScratch::new());
    forward_face_standard(&x, &mut b);
    for (p, q) in a.iter().zip(&b) {
        assert!((p - q).abs() < 1e-15);
    }
    let x = test_vector(16, 5);
    let (mut a, mut b) = (vec![0.0; 16], vec![0.0; 16]);
    forward_face(&x, &mut a, &mut HaarScratch::new());
    forward_face_standard(&x, &mut b);
    assert!(a.iter().zip(&b).any(|(p, q)| (p - q).abs() > 1e-6));
}

#[test]
fn cube_coefficients_are_face_major() {
    let r = 4;
    let x = test_vector(6 * r * r, 9);
    let mut c = vec![0.0; x.len()];
    forward_cube(&x, &mut c, &mut HaarScratch::new());
    for face in 0..6 {
        let mut cf = vec![0.0; r * r];
        forward_face(&x[face * r * r..(face + 1) * r * r], &mut cf, &mut HaarScratch::new());
        assert_eq!(&c[face * r * r..(face + 1) * r * r], &cf[..]);
    }
    for index in 0..6 * r * r {
        assert_eq!(HaarCoefficient::from_index(index, r).index(r), index);
    }
}
