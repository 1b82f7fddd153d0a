//! Samplers against closed forms: strata, frames, and the mean cosine of the cosine-weighted
//! hemisphere (2/3). The random streams themselves are tested in `rng/tests/streams.rs`.

use glam::Vec3;
use trace::sampling::{cosine_hemisphere, jittered, orthonormal_frame, Rng};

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
