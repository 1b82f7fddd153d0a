//! Shared test data: deterministic pseudo-random values (splitmix64) and transport-like rows.
#![allow(dead_code)]

pub fn uniform(len: usize, seed: u64) -> Vec<f32> {
    let mut rng = rng::SplitMix64::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(0x1234_5678));
    (0..len).map(|_| rng.next_f32()).collect()
}

/// A transport-like cube row: smooth, non-negative, zero on the faces "below the horizon",
/// with a sharp shadow edge, so that Haar coefficients are mostly small.
pub fn transport_rows(rows: usize, r: usize, seed: u64) -> formats::npy::DenseMatrix {
    let noise = uniform(rows * 6 * r * r, seed);
    let mut m = formats::npy::DenseMatrix::zeros(rows, 6 * r * r);
    for row in 0..rows {
        let edge = (row * 7) % r;
        for face in 0..6 {
            if face == 3 {
                continue;
            }
            for t in 0..r {
                for s in 0..r {
                    let col = (face * r + t) * r + s;
                    let smooth = 1.0 + (s as f32 / r as f32) + 0.5 * (t as f32 / r as f32) + face as f32 * 0.1;
                    let shadow = if s < edge && face == (row % 6) { 0.1 } else { 1.0 };
                    m.data[row * 6 * r * r + col] = smooth * shadow + 0.01 * noise[row * 6 * r * r + col];
                }
            }
        }
    }
    m
}
