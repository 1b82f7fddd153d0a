//! Samplers against closed forms: uniformity, stream independence, strata, frames, and the
//! mean cosine of the cosine-weighted hemisphere (2/3).

use glam::Vec3;
use trace::sampling::{cosine_hemisphere, jittered, orthonormal_frame, Rng};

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

#[test]
fn floats_are_uniform_in_the_half_open_unit_interval() {
    let mut rng = Rng::for_stream(3, 9);
    let bins = 64;
    let n = 64_000;
    let mut counts = vec![0usize; bins];
    let mut sum64 = 0.0;
    for _ in 0..n {
        let x = rng.next_f32();
        assert!((0.0..1.0).contains(&x));
        counts[(x * bins as f32) as usize] += 1;
        let y = rng.next_f64();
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

#[test]
fn jittered_samples_stay_in_their_stratum() {
    let mut rng = Rng::for_stream(0, 0);
    let n = 7;
    for k in 0..n * n {
        let (x, y) = jittered(k, n, &mut rng);
        assert_eq!(((x * n as f32) as usize, (y * n as f32) as usize), (k % n, k / n));
    }
}

#[test]
fn frames_are_right_handed_orthonormal() {
    let mut rng = Rng::for_stream(0, 1);
    let mut normals = vec![Vec3::Z, Vec3::NEG_Z, Vec3::X, Vec3::new(0.0, -1e-7, -1.0).normalize()];
    for _ in 0..1000 {
        let v = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, rng.next_f32() - 0.5);
        normals.push(v.normalize());
    }
    for n in normals {
        let (t, b) = orthonormal_frame(n);
        for (x, y) in [(t, b), (t, n), (b, n)] {
            assert!(x.dot(y).abs() < 1e-6, "{n}");
        }
        assert!((t.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
        assert!((t.cross(b) - n).length() < 1e-5, "{n}");
    }
}

#[test]
fn cosine_hemisphere_has_mean_cosine_two_thirds() {
    // E[cos θ] = ∫ cos θ · cos θ/π dω = 2/3; Var = E[cos²] − 4/9 = 1/2 − 4/9 = 1/18.
    let mut rng = Rng::for_stream(11, 0);
    let n = 100_000;
    let (mut sum_z, mut sum_x, mut sum_y) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..n {
        let d = cosine_hemisphere(rng.next_f32(), rng.next_f32());
        assert!(d.z >= 0.0 && (d.length() - 1.0).abs() < 1e-5);
        sum_z += f64::from(d.z);
        sum_x += f64::from(d.x);
        sum_y += f64::from(d.y);
    }
    let nf = n as f64;
    let sigma = (1.0 / 18.0 / nf).sqrt();
    assert!((sum_z / nf - 2.0 / 3.0).abs() < 4.0 * sigma, "{}", sum_z / nf);
    // E[x] = E[y] = 0 with Var = E[sin²θ cos²φ] = (1 − 1/2)/2 = 1/4.
    let sigma_xy = (0.25 / nf).sqrt();
    assert!((sum_x / nf).abs() < 4.0 * sigma_xy && (sum_y / nf).abs() < 4.0 * sigma_xy);
}
