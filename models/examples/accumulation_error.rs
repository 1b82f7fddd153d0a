//! Measures the f32 accumulation error of the dense mat-vec kernel against an f64 sum, on
//! 6144-long rows (cube:32), to justify accumulating in f32 (see `models/src/dense.rs`).
//!
//! `cargo run --release -p relume-models --example accumulation_error`
//!
//! Three row/lighting families: non-negative cube-like transport (cos·ΔΩ/π with random
//! visibility) under a map with a sun (one texel 10⁴ × the rest), the same under uniform
//! random light, and random signed rows against signed lighting (Haar/SH-like cancellation).
//! Errors are relative to Σ|T·L| (the scale of the terms) and, for the non-negative cases, to
//! the result itself (the same thing there). A naive sequential f32 sum is shown for scale.

use formats::basis::Basis;
use formats::npy::DenseMatrix;
use formats::sidecar::RowMeaning;
use models::{DenseTransport, Lighting, ModelLayout, TransportModel};
use rng::SplitMix64;

const ROWS: usize = 2000;

fn measure(name: &str, matrix: DenseMatrix, lighting: Lighting) {
    let basis = lighting.basis();
    let layout = ModelLayout {
        basis,
        rows: RowMeaning::Vertices { count: matrix.rows },
        channels: 1,
        albedo_applied: true,
        scene: None,
    };
    let model = DenseTransport::new(layout, matrix).expect("shape");
    let mut out = vec![[0.0f32; 3]; model.matrix().rows];
    model.synthesize(&lighting, &mut out);
    let (mut max_kernel, mut sum_kernel, mut max_naive, mut sum_naive) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (r, value) in out.iter().enumerate() {
        let row = model.matrix().row(r);
        let light = lighting.channel(0);
        let (mut exact, mut scale, mut naive) = (0.0f64, 0.0f64, 0.0f32);
        for (t, l) in row.iter().zip(light) {
            exact += *t as f64 * *l as f64;
            scale += (*t as f64 * *l as f64).abs();
            naive += t * l;
        }
        let e_kernel = (value[0] as f64 - exact).abs() / scale;
        let e_naive = (naive as f64 - exact).abs() / scale;
        max_kernel = max_kernel.max(e_kernel);
        sum_kernel += e_kernel;
        max_naive = max_naive.max(e_naive);
        sum_naive += e_naive;
    }
    let n = out.len() as f64;
    println!(
        "{name:<34} {}: kernel mean {:.2e} max {:.2e} | naive sequential f32 mean {:.2e} max {:.2e}",
        basis,
        sum_kernel / n,
        max_kernel,
        sum_naive / n,
        max_naive
    );
}

fn main() {
    let basis = Basis::Cube { resolution: 32 };
    let cols = basis.len();
    let mut rng = SplitMix64::new(1);
    println!("relative error against an f64 sum, relative to Σ|T·L|, {ROWS} rows of {cols}");

    let cube_rows = |rng: &mut SplitMix64| {
        let mut m = DenseMatrix::zeros(ROWS, cols);
        for v in &mut m.data {
            // cos·ΔΩ/π of a cube:32 texel is ≲ 1e-3; half the texels are below the horizon or occluded.
            *v = if rng.next_f64() < 0.5 { 0.0 } else { (rng.next_f64() * 1e-3) as f32 };
        }
        m
    };
    let sun: Vec<[f64; 3]> = (0..cols)
        .map(|j| {
            let l = if j == 2 * 1024 + 500 { 3.0e4 } else { 0.5 * rng.next_f64() };
            [l; 3]
        })
        .collect();
    let m = cube_rows(&mut rng);
    measure("non-negative rows, sun map", m, Lighting::from_rgb(basis, &sun));
    let uniform: Vec<[f64; 3]> = (0..cols).map(|_| [rng.next_f64(); 3]).collect();
    let m = cube_rows(&mut rng);
    measure("non-negative rows, random map", m, Lighting::from_rgb(basis, &uniform));
    let mut m = DenseMatrix::zeros(ROWS, cols);
    for v in &mut m.data {
        *v = (2.0 * rng.next_f64() - 1.0) as f32;
    }
    let signed: Vec<[f64; 3]> = (0..cols).map(|_| [2.0 * rng.next_f64() - 1.0; 3]).collect();
    measure("signed rows, signed lighting", m, Lighting::from_rgb(basis, &signed));
}
