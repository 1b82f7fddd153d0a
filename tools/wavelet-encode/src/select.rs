//! Which coefficients of one transport row to keep: a non-linear approximation (Ng,
//! Ramamoorthi, Hanrahan 2003, §4) that keeps the highest-ranked coefficients, ranked by
//! |c|·w with w = 1 (magnitude), the support solid angle (area-weighted), or the expected
//! magnitude of the lighting coefficient it will meet (lighting-weighted).
//!
//! Ranking is a total order (score descending, then index ascending), so the kept set is
//! unique and independent of thread scheduling. Exact zeros are never stored.

use std::cmp::Ordering;

/// How many of a row's coefficients to keep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeepRule {
    /// The N highest-ranked non-zero coefficients.
    Top(usize),
    /// The fewest highest-ranked coefficients whose energy Σc² (unweighted) reaches the
    /// fraction F ∈ (0, 1] of the row's energy.
    Energy(f64),
    /// Every non-zero coefficient whose score |c|·w is at least T.
    Threshold(f64),
}

impl KeepRule {
    pub fn validate(&self) -> Result<(), crate::EncodeError> {
        let bad = |m: String| Err(crate::EncodeError::Parameter(m));
        match *self {
            KeepRule::Top(0) => bad("keeping the top 0 coefficients keeps nothing: keep at least 1".into()),
            KeepRule::Energy(f) if !(f > 0.0 && f <= 1.0) => bad(format!("energy fraction {f}: must be in (0, 1]")),
            KeepRule::Threshold(t) if !(t >= 0.0 && t.is_finite()) => bad(format!("threshold {t}: must be finite and ≥ 0")),
            _ => Ok(()),
        }
    }
}

/// Scratch space for [`select`], reused across rows.
#[derive(Clone, Debug, Default)]
pub struct Selection {
    candidates: Vec<(f32, u32)>,
    /// The kept coefficient indices, ascending (valid after [`select`]).
    pub kept: Vec<u32>,
}

/// score descending, then index ascending: a total order.
fn by_rank(a: &(f32, u32), b: &(f32, u32)) -> Ordering {
    b.0.total_cmp(&a.0).then(a.1.cmp(&b.1))
}

/// Selects the coefficients of `coeffs` to keep under `rule`, ranking by |c|·`weights[i]`
/// (or |c| when `weights` is `None`); the result is in `sel.kept`, ascending.
pub fn select(coeffs: &[f32], rule: KeepRule, weights: Option<&[f32]>, sel: &mut Selection) {
    sel.candidates.clear();
    sel.kept.clear();
    let score = |i: usize, c: f32| match weights {
        Some(w) => c.abs() * w[i],
        None => c.abs(),
    };
    sel.candidates.extend(
        coeffs.iter().enumerate().filter(|(_, &c)| c != 0.0).map(|(i, &c)| (score(i, c), i as u32)),
    );
    let cand = &mut sel.candidates;
    let keep = match rule {
        KeepRule::Top(n) => {
            if n < cand.len() {
                cand.select_nth_unstable_by(n, by_rank);
            }
            n.min(cand.len())
        }
        KeepRule::Threshold(t) => {
            let t = t as f32;
            cand.retain(|&(s, _)| s >= t);
            cand.len()
        }
        KeepRule::Energy(fraction) => energy_prefix(coeffs, cand, fraction),
    };
    sel.kept.extend(cand[..keep].iter().map(|&(_, i)| i));
    sel.kept.sort_unstable();
}

/// Orders the highest-ranked prefix of `cand` and returns the shortest prefix length whose
/// energy reaches `fraction` of the total. Rows usually need a small fraction of their
/// coefficients, so instead of sorting all of them the prefix is found by selecting the top
/// 64, 128, 256, ... (each O(n)) until it holds enough energy, then sorting only that.
fn energy_prefix(coeffs: &[f32], cand: &mut [(f32, u32)], fraction: f64) -> usize {
    let energy = |c: &[(f32, u32)]| c.iter().map(|&(_, i)| (coeffs[i as usize] as f64).powi(2)).sum::<f64>();
    let total = energy(cand);
    if total == 0.0 {
        return 0;
    }
    let target = fraction * total;
    let mut k = 64.min(cand.len());
    loop {
        if k < cand.len() {
            cand.select_nth_unstable_by(k, by_rank);
        }
        if k == cand.len() || energy(&cand[..k]) >= target {
            break;
        }
        k = (2 * k).min(cand.len());
    }
    let prefix = &mut cand[..k];
    prefix.sort_unstable_by(by_rank);
    let mut acc = 0.0;
    for (n, &(_, i)) in prefix.iter().enumerate() {
        acc += (coeffs[i as usize] as f64).powi(2);
        // Rounding may leave the full sum a hair below `target`: then keep everything.
        if acc >= target {
            return n + 1;
        }
    }
    k
}
