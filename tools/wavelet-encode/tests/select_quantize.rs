//! Row coefficient selection (the encoder's keep rules, [`formats::sparse`] with the doubling
//! energy search) and quantisation against brute force and their stated bounds.

mod common;
use formats::sparse::{EnergySearch, KeepRule, Selection};
use wavelet_encode::quantize::Quantizer;

/// The encoder's selection of the coefficients `c` to keep.
fn select(c: &[f32], rule: KeepRule, weights: Option<&[f32]>, sel: &mut Selection<f32>) {
    sel.select(c, rule, weights, EnergySearch::Doubling);
}

fn sorted_by_score(c: &[f32], w: Option<&[f32]>) -> Vec<u32> {
    let mut idx: Vec<u32> = (0..c.len() as u32).filter(|&i| c[i as usize] != 0.0).collect();
    let score = |i: u32| c[i as usize].abs() * w.map_or(1.0, |w| w[i as usize]);
    idx.sort_by(|&a, &b| score(b).total_cmp(&score(a)).then(a.cmp(&b)));
    idx
}

fn signed(len: usize, seed: u64) -> Vec<f32> {
    common::uniform(len, seed).into_iter().map(|u| (u - 0.5).powi(3)).collect()
}

#[test]
fn keep_top_is_the_n_largest() {
    let c = signed(1000, 1);
    let w = common::uniform(1000, 2);
    let mut sel = Selection::default();
    for weights in [None, Some(&w[..])] {
        for n in [1, 10, 999, 1000, 5000] {
            select(&c, KeepRule::Top(n), weights, &mut sel);
            let mut expected: Vec<u32> = sorted_by_score(&c, weights).into_iter().take(n).collect();
            expected.sort();
            assert_eq!(sel.kept, expected, "n={n}");
        }
    }
}

#[test]
fn keep_energy_is_the_shortest_sufficient_prefix() {
    let c = signed(3000, 3);
    let total: f64 = c.iter().map(|&v| (v as f64).powi(2)).sum();
    let mut sel = Selection::default();
    for f in [0.1, 0.5, 0.9, 0.999, 1.0] {
        select(&c, KeepRule::Energy(f), None, &mut sel);
        let kept: f64 = sel.kept.iter().map(|&i| (c[i as usize] as f64).powi(2)).sum();
        assert!(kept >= f * total * (1.0 - 1e-12), "f={f}: kept {kept} of {total}");
        // Minimal: the ranked prefix one shorter does not reach F.
        let order = sorted_by_score(&c, None);
        let shorter: f64 = order[..sel.kept.len() - 1].iter().map(|&i| (c[i as usize] as f64).powi(2)).sum();
        assert!(shorter < f * total, "f={f}: {} kept, one fewer would do", sel.kept.len());
        let mut expected = order[..sel.kept.len()].to_vec();
        expected.sort();
        assert_eq!(sel.kept, expected);
    }
}

#[test]
fn threshold_keeps_scores_at_or_above_t_and_zeros_never() {
    let mut c = signed(500, 4);
    c[7] = 0.0;
    let mut sel = Selection::default();
    select(&c, KeepRule::Threshold(0.01), None, &mut sel);
    let expected: Vec<u32> = (0..500u32).filter(|&i| c[i as usize].abs() >= 0.01).collect();
    assert_eq!(sel.kept, expected);
    select(&c, KeepRule::Threshold(0.0), None, &mut sel);
    assert_eq!(sel.kept.len(), 499);
    assert!(!sel.kept.contains(&7));
}

#[test]
fn rules_reject_out_of_range_parameters() {
    for rule in [
        KeepRule::Top(0),
        KeepRule::Energy(0.0),
        KeepRule::Energy(1.5),
        KeepRule::Energy(f64::NAN),
        KeepRule::Threshold(-1.0),
    ] {
        assert!(rule.validate().is_err(), "{rule:?}");
    }
    assert!(Quantizer::new(5).is_err() && Quantizer::new(17).is_err());
}

#[test]
fn quantisation_error_is_within_half_a_step() {
    for bits in [6, 8, 12, 16] {
        let q = Quantizer::new(bits).unwrap();
        let original = signed(2000, bits as u64);
        let mut values = original.clone();
        let step = q.quantize_row(&mut values);
        let max_abs = original.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        assert_eq!(step, max_abs / ((1 << (bits - 1)) - 1) as f32);
        for (o, v) in original.iter().zip(&values) {
            let bound = step / 2.0 + f32::EPSILON * o.abs();
            assert!((o - v).abs() <= bound, "bits={bits}: {o} → {v}, step {step}");
            // On the grid.
            let k = v / step;
            assert!((k - k.round()).abs() < 1e-3);
        }
        // The extreme value is representable exactly.
        let at = original.iter().position(|v| v.abs() == max_abs).unwrap();
        assert!((values[at] - original[at]).abs() <= f32::EPSILON * max_abs);
    }
    let mut zeros = vec![0.0f32; 4];
    assert_eq!(Quantizer::new(8).unwrap().quantize_row(&mut zeros), 0.0);
}
