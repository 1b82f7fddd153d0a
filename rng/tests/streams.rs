//! The random streams against closed forms: determinism, distinct streams, uniformity of the
//! floats in [0, 1), and no correlation between neighbouring streams.

use rng::{Rng, SplitMix64};

#[test]
fn streams_are_deterministic_and_distinct() {
    let take = |seed, index| {
        let mut rng = Rng::for_stream(seed, index);
        (0..8).map(|_| rng.next_u32()).collect::<Vec<_>>()
    };
    assert_eq!(take(0, 5), take(0, 5));
    assert_ne!(take(0, 5), take(0, 6));
    assert_ne!(take(0, 5), take(1, 5));
    assert_ne!(take(1, 0), take(0, 1));
}

/// 64 000 draws of (f32, f64) from `draw`: every value in [0, 1), the f32 histogram passes χ²
/// and the f64 mean is ½ within 4σ.
fn assert_uniform(mut draw: impl FnMut() -> (f32, f64)) {
    let bins = 64;
    let n = 64_000;
    let mut counts = vec![0usize; bins];
    let mut sum64 = 0.0;
    for _ in 0..n {
        let (x, y) = draw();
        assert!((0.0..1.0).contains(&x));
        counts[(x * bins as f32) as usize] += 1;
        assert!((0.0..1.0).contains(&y));
        sum64 += y;
    }
    // χ² with 63 degrees of freedom: mean 63, sd ≈ 11.2; 120 is beyond the 99.99th percentile.
    let expected = n as f64 / bins as f64;
    let chi2: f64 = counts.iter().map(|&c| (c as f64 - expected).powi(2) / expected).sum();
    assert!(chi2 < 120.0, "χ² = {chi2}");
    let mean = sum64 / n as f64;
    assert!((mean - 0.5).abs() < 4.0 * (1.0 / 12.0 / n as f64).sqrt(), "{mean}");
}

#[test]
fn floats_are_uniform_in_the_half_open_unit_interval() {
    let mut rng = Rng::for_stream(3, 9);
    assert_uniform(|| (rng.next_f32(), rng.next_f64()));
}

/// The splitmix64 generator draws the floats of its top 24 and 53 bits, uniformly in [0, 1).
#[test]
fn splitmix_floats_are_uniform_in_the_half_open_unit_interval() {
    let mut rng = SplitMix64::new(7);
    assert_uniform(|| (rng.next_f32(), rng.next_f64()));
}

#[test]
fn neighbouring_streams_are_uncorrelated() {
    // Correlation of the first value of stream i with that of stream i + 1, over many i.
    let n = 20_000;
    let first: Vec<f64> = (0..=n).map(|i| Rng::for_stream(0, i).next_f64()).collect();
    let (mut sxy, mut sx, mut sy, mut sxx, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for w in first.windows(2) {
        let (x, y) = (w[0], w[1]);
        sxy += x * y;
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
    }
    let nf = n as f64;
    let cov = sxy / nf - sx / nf * sy / nf;
    let corr = cov / ((sxx / nf - (sx / nf).powi(2)) * (syy / nf - (sy / nf).powi(2))).sqrt();
    assert!(corr.abs() < 4.0 / nf.sqrt(), "{corr}");
}
