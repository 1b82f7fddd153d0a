//! Numerical quadrature shared by the bases: the cube-map resampling filter ([`crate::cubemap`])
//! and the spherical-harmonic projections ([`crate::sh`]) integrate with the same
//! Gauss–Legendre rule, so it lives here rather than in either of them (Numerical Recipes,
//! 3rd ed., §4.6).

use std::f64::consts::PI;

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton iteration on P_n, Numerical Recipes
/// §4.6 `gauleg`): exact for polynomials of degree ≤ 2n − 1.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut nodes = vec![(0.0, 0.0); n];
    for i in 0..n.div_ceil(2) {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut derivative = 0.0;
        for _ in 0..100 {
            // P_n(x) and P_n'(x) by Bonnet's recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                x
            } else {
                p1
            };
            let pn_1 = if n == 1 { 1.0 } else { p0 };
            derivative = n as f64 * (x * pn - pn_1) / (x * x - 1.0);
            let dx = pn / derivative;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * derivative * derivative);
        nodes[i] = (-x, w);
        nodes[n - 1 - i] = (x, w);
    }
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in [1, 2, 5, 12, 33] {
            let rule = gauss_legendre(n);
            for k in 0..2 * n {
                let sum: f64 = rule.iter().map(|&(x, w)| w * x.powi(k as i32)).sum();
                let expect = if k % 2 == 1 { 0.0 } else { 2.0 / (k + 1) as f64 };
                assert!((sum - expect).abs() < 1e-13, "n={n} k={k}: {sum}");
            }
        }
    }
}
