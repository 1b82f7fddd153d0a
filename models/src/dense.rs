//! Dense transport: outputs = T · L, one dot product per row.
//!
//! A frame streams the whole matrix once (6064 × 6144 f32 = 149 MB for the default scene at
//! cube:32), so the mat-vec is bound by memory bandwidth; the loop only has to keep up with it.
//! It is written to auto-vectorise for the baseline target (SSE2 on x86-64): the lighting is
//! three contiguous f32 arrays ([`Lighting`]), each dot product keeps [`LANES`] independent f32
//! accumulators per colour channel (four vector registers: enough independent add chains to
//! hide the add latency), and the lanes are summed pairwise at the end. A variant compiled
//! with AVX2 and chosen at run time was measured no faster (6064 × 6144: 40.2 vs 40.5 ms,
//! 6064 × 100: 0.37 vs 0.40 ms, 2 threads; the matrix stream is the limit), so there is one
//! loop.
//!
//! Accumulation precision: f32. Measured by `cargo run --release -p relume-models --example
//! accumulation_error` against an f64 sum on 2000 rows of 6144 (cube:32), relative to Σ|T·L|:
//! non-negative transport under a map with a 3·10⁴ sun texel: mean 1.3e-7, max 1.0e-6; under a
//! random map: mean 5e-8, max 2.2e-7; random signed rows and lighting: mean 5e-9, max 2.5e-8.
//! (A naive sequential f32 sum: max 4e-6.) Each lane adds only 6144/16 = 384 terms and the
//! pairwise lane sum adds 4 roundings. That is three orders of magnitude below the 1e-3 that
//! the image comparisons resolve, so f64 accumulation (half the lanes per register) would buy
//! nothing; `f32_accumulation_matches_f64` below pins the bound at 1e-5.

use crate::error::{ModelError, Result};
use crate::layout::{ModelLayout, TransportModel};
use crate::lighting::Lighting;
use formats::npy::DenseMatrix;
use rayon::prelude::*;

/// Independent f32 accumulators per colour channel in a dot product: two AVX2 registers or
/// four SSE registers.
pub const LANES: usize = 16;

/// A dense float32 transport matrix with its layout.
pub struct DenseTransport {
    layout: ModelLayout,
    matrix: DenseMatrix,
}

impl DenseTransport {
    /// Checks the matrix's shape against the layout (rows = outputs × channels, columns =
    /// basis coefficients) and that every value is finite (a NaN would otherwise surface only
    /// as a bad output pixel, far from its cause; the first one is named).
    pub fn new(layout: ModelLayout, matrix: DenseMatrix) -> Result<DenseTransport> {
        layout.check_shape(matrix.rows, matrix.cols)?;
        if let Some(i) = matrix.data.iter().position(|v| !v.is_finite()) {
            let (row, col) = (i / matrix.cols, i % matrix.cols);
            return Err(ModelError::NonFinite { row, col, value: matrix.data[i] });
        }
        Ok(DenseTransport { layout, matrix })
    }

    pub fn matrix(&self) -> &DenseMatrix {
        &self.matrix
    }
}

impl TransportModel for DenseTransport {
    fn layout(&self) -> &ModelLayout {
        &self.layout
    }

    fn synthesize(&self, lighting: &Lighting, out: &mut [[f32; 3]]) {
        assert_eq!(lighting.basis(), self.layout.basis, "lighting and model bases differ");
        assert_eq!(out.len(), self.layout.outputs(), "one output slot per model output");
        let cols = self.matrix.cols;
        let floats_per_output = cols * self.layout.channels;
        // About 256 KiB of matrix per task: large enough to amortise scheduling, small enough
        // to balance two to sixteen threads.
        let outputs_per_task = (65536 / floats_per_output.max(1)).max(1);
        let channels = self.layout.channels;
        out.par_chunks_mut(outputs_per_task).enumerate().for_each(|(task, out_block)| {
            let first = task * outputs_per_task * floats_per_output;
            let rows = &self.matrix.data[first..first + out_block.len() * floats_per_output];
            synthesize_block(rows, cols, channels, lighting, out_block);
        });
    }

    fn describe(&self) -> String {
        format!(
            "dense {} × {} ({}, {} channel(s)), {LANES}-lane f32 dot products",
            self.matrix.rows, self.matrix.cols, self.layout.basis, self.layout.channels
        )
    }
}

/// Outputs `out` from their consecutive rows (`channels` rows of `cols` each per output).
fn synthesize_block(rows: &[f32], cols: usize, channels: usize, lighting: &Lighting, out: &mut [[f32; 3]]) {
    let (red, green, blue) = (lighting.channel(0), lighting.channel(1), lighting.channel(2));
    if channels == 1 {
        for (row, o) in rows.chunks_exact(cols).zip(out.iter_mut()) {
            *o = dot_rgb(row, red, green, blue);
        }
    } else {
        for (rgb_rows, o) in rows.chunks_exact(3 * cols).zip(out.iter_mut()) {
            let (r_row, rest) = rgb_rows.split_at(cols);
            let (g_row, b_row) = rest.split_at(cols);
            *o = [dot(r_row, red), dot(g_row, green), dot(b_row, blue)];
        }
    }
}

/// One row against the three lighting channels at once (the row is read once).
#[inline(always)]
fn dot_rgb(row: &[f32], red: &[f32], green: &[f32], blue: &[f32]) -> [f32; 3] {
    let n = row.len();
    let (red, green, blue) = (&red[..n], &green[..n], &blue[..n]);
    let split = n - n % LANES;
    let mut acc = [[0.0f32; LANES]; 3];
    let chunks = row[..split]
        .chunks_exact(LANES)
        .zip(red[..split].chunks_exact(LANES))
        .zip(green[..split].chunks_exact(LANES))
        .zip(blue[..split].chunks_exact(LANES));
    for (((t, r), g), b) in chunks {
        let t: &[f32; LANES] = t.try_into().unwrap();
        let r: &[f32; LANES] = r.try_into().unwrap();
        let g: &[f32; LANES] = g.try_into().unwrap();
        let b: &[f32; LANES] = b.try_into().unwrap();
        for i in 0..LANES {
            acc[0][i] += t[i] * r[i];
            acc[1][i] += t[i] * g[i];
            acc[2][i] += t[i] * b[i];
        }
    }
    for j in split..n {
        acc[0][j - split] += row[j] * red[j];
        acc[1][j - split] += row[j] * green[j];
        acc[2][j - split] += row[j] * blue[j];
    }
    [sum_lanes(acc[0]), sum_lanes(acc[1]), sum_lanes(acc[2])]
}

/// One row against one lighting channel.
#[inline(always)]
fn dot(row: &[f32], light: &[f32]) -> f32 {
    let n = row.len();
    let light = &light[..n];
    let split = n - n % LANES;
    let mut acc = [0.0f32; LANES];
    for (t, l) in row[..split].chunks_exact(LANES).zip(light[..split].chunks_exact(LANES)) {
        let t: &[f32; LANES] = t.try_into().unwrap();
        let l: &[f32; LANES] = l.try_into().unwrap();
        for i in 0..LANES {
            acc[i] += t[i] * l[i];
        }
    }
    for j in split..n {
        acc[j - split] += row[j] * light[j];
    }
    sum_lanes(acc)
}

/// Pairwise sum of the lanes (log₂ LANES roundings instead of LANES − 1 in sequence).
#[inline(always)]
fn sum_lanes(mut acc: [f32; LANES]) -> f32 {
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for i in 0..width {
            acc[i] += acc[i + width];
        }
    }
    acc[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::basis::Basis;
    use formats::sidecar::RowMeaning;
    use rng::SplitMix64;

    fn layout(outputs: usize, channels: usize, basis: Basis) -> ModelLayout {
        ModelLayout {
            basis,
            rows: RowMeaning::Vertices { count: outputs },
            channels,
            albedo_applied: true,
            scene: None,
        }
    }

    /// f64 reference: Σ T·L and Σ |T·L| per output and channel.
    fn reference(m: &DenseMatrix, channels: usize, l: &Lighting, o: usize, c: usize) -> (f64, f64) {
        let row = m.row(o * channels + if channels == 1 { 0 } else { c });
        let mut sum = 0.0;
        let mut abs = 0.0;
        for (j, &t) in row.iter().enumerate() {
            let p = t as f64 * l.channel(c)[j] as f64;
            sum += p;
            abs += p.abs();
        }
        (sum, abs)
    }

    fn check(outputs: usize, channels: usize, basis: Basis, signed: bool, tol: f64) {
        // SplitMix64, enough for test data (the library's streams are `trace::sampling::Rng`'s).
        let mut rng = SplitMix64::new(7 + outputs as u64);
        let cols = basis.len();
        let mut m = DenseMatrix::zeros(outputs * channels, cols);
        for v in &mut m.data {
            let u = rng.next_f64();
            *v = if signed { (2.0 * u - 1.0) as f32 } else { u as f32 };
        }
        let rgb: Vec<[f64; 3]> = (0..cols)
            .map(|_| {
                let base = rng.next_f64();
                [base, 2.0 * base, 0.5 * rng.next_f64() + if signed { -0.25 } else { 0.0 }]
            })
            .collect();
        let lighting = Lighting::from_rgb(basis, &rgb);
        let model = DenseTransport::new(layout(outputs, channels, basis), m).unwrap();
        let mut out = vec![[0.0f32; 3]; outputs];
        model.synthesize(&lighting, &mut out);
        for (o, value) in out.iter().enumerate() {
            for c in 0..3 {
                let (sum, abs) = reference(model.matrix(), channels, &lighting, o, c);
                let err = (value[c] as f64 - sum).abs() / abs;
                assert!(err < tol, "output {o} channel {c}: {} vs {sum} (rel. err {err:e})", value[c]);
            }
        }
    }

    #[test]
    fn f32_accumulation_matches_f64() {
        // 6144 = cube:32 rows; the bound is a few × the measured worst case.
        check(24, 1, Basis::Cube { resolution: 32 }, false, 1e-5);
        check(24, 1, Basis::Cube { resolution: 32 }, true, 1e-5);
    }

    #[test]
    fn three_channel_rows_and_ragged_lengths() {
        // sh:3 = 9 columns (shorter than LANES), sh:5 = 25 (a tail), 3-channel rows.
        for order in [1, 3, 5, 10] {
            check(37, 3, Basis::Sh { order }, true, 1e-6);
            check(37, 1, Basis::Sh { order }, true, 1e-6);
        }
    }

    #[test]
    fn rejects_a_non_finite_value_naming_its_row_and_column() {
        let basis = Basis::Sh { order: 3 }; // 9 columns
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut m = DenseMatrix::zeros(10, 9);
            m.data[3 * 9 + 7] = bad;
            let err = DenseTransport::new(layout(10, 1, basis), m).err().unwrap();
            assert!(matches!(err, ModelError::NonFinite { row: 3, col: 7, .. }), "{err}");
            assert!(err.to_string().starts_with("row 3, column 7 is "), "{err}");
        }
    }

    #[test]
    fn rejects_a_matrix_of_the_wrong_shape() {
        let basis = Basis::Cube { resolution: 4 };
        let err = DenseTransport::new(layout(10, 3, basis), DenseMatrix::zeros(10, 96)).err().unwrap();
        let msg = err.to_string();
        assert!(msg.contains("10 × 96") && msg.contains("30 × 96"), "{msg}");
        assert!(DenseTransport::new(layout(10, 1, basis), DenseMatrix::zeros(10, 95)).is_err());
    }
}
