//! Ranking kept coefficients by their effect on relit images (issue 14): the lighting-weighted
//! score |T_j|·√E[L_j²] against plain magnitude on cases whose answer is known, the noise
//! level a row's finest scale reveals, and the pooled priors' shape.

mod common;
use formats::basis::Basis;
use formats::sparse::{EnergySearch, KeepRule, Selection};
use models::Lighting;
use wavelet_encode::encode::row_noise_sigma;
use wavelet_encode::{lighting_prior, pooled_lighting_prior, PriorPooling};

/// The relit value of a row against one lighting channel: Σ_j T_j L_j over `kept` (or all).
fn relit(row: &[f32], light: &[f32], kept: Option<&[u32]>) -> f64 {
    match kept {
        Some(k) => k.iter().map(|&j| f64::from(row[j as usize]) * f64::from(light[j as usize])).sum(),
        None => row.iter().zip(light).map(|(&t, &l)| f64::from(t) * f64::from(l)).sum(),
    }
}

fn grey(basis: Basis, values: &[f32]) -> Lighting {
    Lighting::from_channels(basis, [values.to_vec(), values.to_vec(), values.to_vec()])
}

/// Coefficients 0..8 are large but every map is dark there; 8..16 are small where the maps
/// are bright. Magnitude keeps the large ones and loses the image; the lighting-weighted
/// ranking keeps the lit ones, and on every map its rendered error is no worse (here 0).
#[test]
fn lighting_ranking_beats_magnitude_where_every_map_is_dark_over_the_large_coefficients() {
    let basis = Basis::Haar { resolution: 4 };
    let n = basis.len();
    let mut row = vec![0.0f32; n];
    for j in 0..8 {
        row[j] = 10.0 + j as f32;
    }
    for j in 8..16 {
        row[j] = 0.5 + 0.01 * j as f32;
    }
    let maps: Vec<Lighting> = (0..4)
        .map(|m| {
            let mut l = vec![0.0f32; n];
            for (j, v) in l.iter_mut().enumerate().skip(8).take(8) {
                *v = 1.0 + ((j + m) % 3) as f32;
            }
            grey(basis, &l)
        })
        .collect();
    let prior = lighting_prior(&maps).unwrap();
    let (mut by_magnitude, mut by_lighting) = (Selection::<f32>::new(), Selection::<f32>::new());
    let magnitude = by_magnitude.select(&row, KeepRule::Top(8), None, EnergySearch::Doubling).to_vec();
    let lighting = by_lighting.select(&row, KeepRule::Top(8), Some(&prior), EnergySearch::Doubling).to_vec();
    assert_eq!(lighting, (8..16).collect::<Vec<u32>>());
    for map in &maps {
        let light = map.channel(0);
        let full = relit(&row, light, None);
        let err_l = (relit(&row, light, Some(&lighting)) - full).abs();
        let err_m = (relit(&row, light, Some(&magnitude)) - full).abs();
        assert!(err_l <= err_m, "lighting {err_l} vs magnitude {err_m}");
        assert_eq!(err_l, 0.0);
        assert!(err_m > 0.9 * full, "magnitude keeps nothing that is lit ({err_m} of {full})");
    }
}

/// On random rows and random map sets, the K kept by |T_j|·√E[L_j²] minimise the expected
/// squared rendered error Σ_dropped T_j² E[L_j²] over every K-subset (checked exhaustively on
/// 10 coefficients), which magnitude's choice never beats.
#[test]
fn lighting_ranking_minimises_the_expected_squared_rendered_error_over_all_subsets() {
    let basis = Basis::Haar { resolution: 4 };
    let n = basis.len();
    let small = 10;
    for seed in 0..20u64 {
        let u = common::uniform(small * 5, seed);
        let mut row = vec![0.0f32; n];
        row[..small].copy_from_slice(&u[..small]);
        let maps: Vec<Lighting> = (0..4)
            .map(|m| {
                let mut l = vec![0.0f32; n];
                for j in 0..small {
                    // Sparse, very uneven lighting: some coefficients dark in every map.
                    let v = u[small + (j * 7 + m * 3) % (4 * small)];
                    l[j] = if v > 0.5 { 10.0 * v } else { 0.0 };
                }
                grey(basis, &l)
            })
            .collect();
        let prior = lighting_prior(&maps).unwrap();
        let expected = |kept: &[u32]| -> f64 {
            (0..small)
                .filter(|j| !kept.contains(&(*j as u32)))
                .map(|j| f64::from(row[j]).powi(2) * f64::from(prior[j]).powi(2))
                .sum()
        };
        let k = 4;
        let lighting =
            Selection::<f32>::new().select(&row, KeepRule::Top(k), Some(&prior), EnergySearch::Doubling).to_vec();
        let magnitude = Selection::<f32>::new().select(&row, KeepRule::Top(k), None, EnergySearch::Doubling).to_vec();
        let mut best = f64::INFINITY;
        for mask in 0u32..1 << small {
            if mask.count_ones() as usize == k {
                let subset: Vec<u32> = (0..small as u32).filter(|j| mask >> j & 1 == 1).collect();
                best = best.min(expected(&subset));
            }
        }
        let e_l = expected(&lighting);
        assert!(e_l <= best * (1.0 + 1e-9) + 1e-12, "seed {seed}: {e_l} vs the best subset {best}");
        assert!(e_l <= expected(&magnitude) * (1.0 + 1e-9) + 1e-12, "seed {seed}");
    }
}

/// Pooling shares one second moment per level: every coefficient of a level gets the mean
/// E[L²] of its level, so a source moved within a level keeps its weight.
#[test]
fn level_pooling_is_the_mean_square_of_each_level() {
    let r = 4;
    let basis = Basis::Haar { resolution: r };
    let mut l = vec![0.0f32; basis.len()];
    l[1] = 3.0; // face 0, level s = 1 (indices 1..4)
    l[16 + 5] = 4.0; // face 1, level s = 2 (indices 4..16)
    let prior = pooled_lighting_prior(&[grey(basis, &l)], r, PriorPooling::Level).unwrap();
    let (n1, n2) = (6.0 * 3.0, 6.0 * 12.0);
    assert!((prior[2 * 16 + 2] - (9.0f32 / n1).sqrt()).abs() < 1e-6);
    assert!((prior[3 * 16 + 15] - (16.0f32 / n2).sqrt()).abs() < 1e-6);
    assert_eq!(prior[0], 0.0, "the scaling coefficients are a level of their own");
    let own = pooled_lighting_prior(&[grey(basis, &l)], r, PriorPooling::Coefficient).unwrap();
    assert_eq!(own, lighting_prior(&[grey(basis, &l)]).unwrap());
}

/// The finest-scale MAD estimate recovers the standard deviation of white noise added to a
/// smooth row (a noiseless smooth row has σ ≈ 0, so the floor removes nothing there).
#[test]
fn the_finest_scale_reveals_the_rows_noise_level() {
    let r = 16;
    let n = 6 * r * r;
    let u = common::uniform(2 * n, 7);
    // Box–Muller normal deviates of standard deviation 0.05.
    let sigma = 0.05;
    let noise: Vec<f32> = (0..n)
        .map(|i| {
            let (a, b) = (f64::from(u[2 * i]).max(1e-12), f64::from(u[2 * i + 1]));
            (sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()) as f32
        })
        .collect();
    // Piecewise constant (one level per face): no finest-scale detail of its own.
    let smooth: Vec<f32> = (0..n).map(|i| 1.0 + (i / (r * r)) as f32 * 0.3).collect();
    let coeffs = |texels: &[f32]| {
        let mut c = vec![0.0f32; n];
        formats::haar::forward_cube(texels, &mut c, &mut formats::haar::HaarScratch::new());
        c
    };
    let noisy: Vec<f32> = smooth.iter().zip(&noise).map(|(s, e)| s + e).collect();
    let estimate = row_noise_sigma(&coeffs(&noisy), r);
    assert!((estimate / sigma - 1.0).abs() < 0.1, "σ estimate {estimate} for {sigma}");
    assert!(row_noise_sigma(&coeffs(&smooth), r) < 1e-3 * sigma);
}
