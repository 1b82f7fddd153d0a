//! Streaming transport encoder: rows arrive in chunks (a file or a pipe), each row is
//! transformed to `haar:R` ([`formats::haar`]), its significant coefficients are kept
//! ([`formats::sparse`], the doubling energy search) and optionally quantised ([`crate::quantize`]), and the result is
//! appended to a CSR matrix. Memory: one chunk of dense rows plus the kept entries (∝ nnz),
//! never the dense matrix. Rows of a chunk are encoded in parallel (rayon, in the caller's
//! pool) and appended in order, so the output does not depend on the thread count.

use crate::quantize::Quantizer;
use crate::EncodeError;
use formats::haar::{forward_cube, HaarScratch};
use formats::npy::MatrixReader;
use formats::npz::CsrMatrix;
use formats::sparse::{CsrBuilder, EnergySearch, KeepRule, Selection};
use rayon::prelude::*;

/// A source of dense float32 rows (a [`MatrixReader`], or an in-memory matrix in tests).
pub trait RowSource {
    fn rows(&self) -> usize;
    fn cols(&self) -> usize;
    /// Fills `buf` (a multiple of `cols`) with the next rows; returns how many (0 at the end).
    fn read_rows(&mut self, buf: &mut [f32]) -> formats::Result<usize>;
}

impl RowSource for MatrixReader {
    fn rows(&self) -> usize {
        MatrixReader::rows(self)
    }
    fn cols(&self) -> usize {
        MatrixReader::cols(self)
    }
    fn read_rows(&mut self, buf: &mut [f32]) -> formats::Result<usize> {
        MatrixReader::read_rows(self, buf)
    }
}

/// An in-memory dense matrix read row chunk by row chunk.
pub struct DenseRows<'a> {
    pub matrix: &'a formats::npy::DenseMatrix,
    pub next_row: usize,
}

impl RowSource for DenseRows<'_> {
    fn rows(&self) -> usize {
        self.matrix.rows
    }
    fn cols(&self) -> usize {
        self.matrix.cols
    }
    fn read_rows(&mut self, buf: &mut [f32]) -> formats::Result<usize> {
        let n = (buf.len() / self.matrix.cols.max(1)).min(self.matrix.rows - self.next_row);
        let src = &self.matrix.data[self.next_row * self.matrix.cols..(self.next_row + n) * self.matrix.cols];
        buf[..src.len()].copy_from_slice(src);
        self.next_row += n;
        Ok(n)
    }
}

/// What to keep and how to store it.
#[derive(Clone, Debug)]
pub struct EncodeConfig {
    /// Cube resolution R of the input columns (6R² of them).
    pub resolution: usize,
    pub rule: KeepRule,
    /// Ranking weight per `haar:R` coefficient (score = |c|·w); `None` = magnitude.
    pub weights: Option<Vec<f32>>,
    pub quantizer: Option<Quantizer>,
    /// Quantise with one step per group of columns instead of per row: `groups[col]` is the
    /// column's group ([`level_groups`]: its wavelet level). `None` = one step per row.
    pub quantize_groups: Option<Vec<u8>>,
    /// Noise-aware threshold: coefficients below this many times the row's noise level
    /// ([`row_noise_sigma`]) are never kept. `None` = none.
    pub noise_floor: Option<f64>,
    /// Rows per chunk (bounded memory: chunk_rows × 6R² floats).
    pub chunk_rows: usize,
}

impl EncodeConfig {
    /// Rows per chunk for about `bytes` of dense input per chunk (at least one row).
    pub fn chunk_rows_for(bytes: usize, resolution: usize) -> usize {
        (bytes / (6 * resolution * resolution * 4)).max(1)
    }
}

/// Kept-energy and quantisation statistics of an encoded matrix. The transform is
/// orthonormal, so energies and errors in wavelet space equal those in texel space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EncodeStatistics {
    pub rows: usize,
    pub nnz: usize,
    /// Σ over all rows of Σc² (the squared Frobenius norm of the dense matrix).
    pub total_energy: f64,
    /// Σ of the kept coefficients' c² (before quantisation).
    pub kept_energy: f64,
    /// ‖T − T̂‖²_F: dropped energy plus quantisation error.
    pub error_energy: f64,
    /// Smallest and mean per-row kept-energy fraction (rows with no energy count as 1).
    pub min_row_kept_fraction: f64,
    sum_row_kept_fraction: f64,
    /// Σ over rows of ‖row − roŵ‖²/‖row‖² (rows with no energy count 0).
    sum_row_relative_error: f64,
    /// Largest quantisation step of any row (0 without quantisation).
    pub max_quantization_step: f64,
    /// Every row's quantisation steps, in row order (one per row, or one per group and row
    /// with [`EncodeConfig::quantize_groups`]; empty without quantisation): what a
    /// packed file ([`formats::sparse::PackedCsr`]) stores beside the levels.
    pub row_steps: Vec<f32>,
    /// Coefficients that ranked high enough to keep but sat below the noise floor.
    pub below_noise: usize,
}

impl EncodeStatistics {
    fn add_row(&mut self, row: &RowStatistics) {
        if self.rows == 0 {
            self.min_row_kept_fraction = f64::INFINITY;
        }
        let fraction = if row.total_energy > 0.0 { row.kept_energy / row.total_energy } else { 1.0 };
        self.rows += 1;
        self.nnz += row.nnz;
        self.total_energy += row.total_energy;
        self.kept_energy += row.kept_energy;
        self.error_energy += row.error_energy;
        self.min_row_kept_fraction = self.min_row_kept_fraction.min(fraction);
        self.sum_row_kept_fraction += fraction;
        if row.total_energy > 0.0 {
            self.sum_row_relative_error += row.error_energy / row.total_energy;
        }
        self.max_quantization_step = self.max_quantization_step.max(row.step as f64);
        self.below_noise += row.below_noise;
    }
    pub fn mean_row_kept_fraction(&self) -> f64 {
        if self.rows == 0 {
            1.0
        } else {
            self.sum_row_kept_fraction / self.rows as f64
        }
    }
    /// Fraction of the matrix's energy kept (before quantisation).
    pub fn kept_energy_fraction(&self) -> f64 {
        if self.total_energy == 0.0 {
            1.0
        } else {
            self.kept_energy / self.total_energy
        }
    }
    /// RMS over rows of each row's relative L2 error: unlike [`Self::relative_error`] it is not
    /// dominated by the brightest rows (pixels that see the environment directly).
    pub fn row_relative_error_rms(&self) -> f64 {
        if self.rows == 0 {
            0.0
        } else {
            (self.sum_row_relative_error / self.rows as f64).sqrt()
        }
    }
    /// ‖T − T̂‖_F / ‖T‖_F of the stored matrix.
    pub fn relative_error(&self) -> f64 {
        if self.total_energy == 0.0 {
            0.0
        } else {
            (self.error_energy / self.total_energy).sqrt()
        }
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct RowStatistics {
    nnz: usize,
    total_energy: f64,
    kept_energy: f64,
    error_energy: f64,
    step: f32,
    below_noise: usize,
}

/// Per-thread buffers.
#[derive(Default)]
pub(crate) struct Workspace {
    pub(crate) coeffs: Vec<f32>,
    /// The coefficients the ranking sees: `coeffs` with those below the noise floor zeroed.
    pub(crate) ranked: Vec<f32>,
    haar: HaarScratch<f32>,
    selection: Selection<f32>,
}

/// One encoded row: its kept columns (ascending) and values.
struct EncodedRow {
    indices: Vec<u32>,
    values: Vec<f32>,
    stats: RowStatistics,
    /// The quantisation step of each group (one for a per-row step); empty unquantised.
    steps: Vec<f32>,
}

fn encode_row(
    texels: &[f32],
    row: usize,
    config: &EncodeConfig,
    ws: &mut Workspace,
) -> Result<EncodedRow, EncodeError> {
    let below_noise = transform_row(texels, row, config, ws)?;
    let coeffs = &ws.coeffs;
    let ranked = if config.noise_floor.is_some() { &ws.ranked } else { coeffs };
    let kept = ws.selection.select(ranked, config.rule, config.weights.as_deref(), EnergySearch::Doubling);
    let mut values: Vec<f32> = kept.iter().map(|&i| coeffs[i as usize]).collect();
    let mut steps = Vec::new();
    let step = match (config.quantizer, &config.quantize_groups) {
        (None, _) => 0.0,
        (Some(q), None) => q.quantize_row(&mut values),
        (Some(q), Some(groups)) => {
            steps = q.quantize_grouped(&mut values, kept, groups);
            steps.iter().fold(0.0f32, |m, &s| m.max(s))
        }
    };
    if config.quantizer.is_some() && steps.is_empty() {
        steps.push(step);
    }

    let total_energy: f64 = coeffs.iter().map(|&c| (c as f64).powi(2)).sum();
    let kept_energy: f64 = kept.iter().map(|&i| (coeffs[i as usize] as f64).powi(2)).sum();
    let quant_error: f64 =
        kept.iter().zip(&values).map(|(&i, &v)| (coeffs[i as usize] as f64 - v as f64).powi(2)).sum();
    // Values quantised to zero are not stored.
    let (indices, values): (Vec<u32>, Vec<f32>) = kept.iter().copied().zip(values).filter(|&(_, v)| v != 0.0).unzip();
    let stats = RowStatistics {
        nnz: indices.len(),
        total_energy,
        kept_energy,
        // Dropped energy = total − kept, computed as a sum of squares rather than a difference.
        error_energy: dropped_energy(coeffs, kept) + quant_error,
        step,
        below_noise,
    };
    Ok(EncodedRow { indices, values, stats, steps })
}

/// Checks row `row` is finite and transforms it into `ws.coeffs` and, with a noise floor, the
/// coefficients the ranking sees into `ws.ranked` (those below the floor zeroed); returns how
/// many the floor removed. Shared by the encoder and [`crate::budget`]'s threshold pass, so
/// both refuse the same rows and rank the same values.
pub(crate) fn transform_row(
    texels: &[f32],
    row: usize,
    config: &EncodeConfig,
    ws: &mut Workspace,
) -> Result<usize, EncodeError> {
    if let Some((col, &value)) = texels.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(EncodeError::NonFinite { row, col, value });
    }
    ws.coeffs.resize(texels.len(), 0.0);
    forward_cube(texels, &mut ws.coeffs, &mut ws.haar);
    let Some(k) = config.noise_floor else { return Ok(0) };
    let coeffs = &ws.coeffs;
    let floor = (k * row_noise_sigma(coeffs, config.resolution)) as f32;
    ws.ranked.clear();
    ws.ranked.extend(coeffs.iter().map(|&c| if c.abs() < floor { 0.0 } else { c }));
    Ok(coeffs.iter().filter(|c| **c != 0.0 && c.abs() < floor).count())
}

/// Refuses a source whose rows are not `haar:R` cube rows, or ranking weights of another
/// length (the encoder's and [`crate::budget`]'s one check).
pub(crate) fn check_columns(cols: usize, config: &EncodeConfig) -> Result<(), EncodeError> {
    let r = config.resolution;
    if cols != 6 * r * r {
        return Err(EncodeError::Columns { cols, resolution: r, expected: 6 * r * r });
    }
    if let Some(w) = &config.weights {
        if w.len() != cols {
            return Err(EncodeError::Parameter(format!("{} ranking weights for {cols} coefficients", w.len())));
        }
    }
    Ok(())
}

/// The wavelet level of every `haar:R` coefficient (0 the scaling coefficient, 1 + log₂ s a
/// detail of the s×s grid), the groups of a per-level quantisation step: a row's coarse
/// coefficients are orders of magnitude above its fine ones, and one step per row rounds
/// the fine ones (the ones that place a small bright source) to zero.
pub fn level_groups(resolution: usize) -> Vec<u8> {
    face_level_groups(resolution, false)
}

/// [`level_groups`], with `per_face` each face's levels a group of their own (face·L + level,
/// L = 1 + log₂ R): a source on one face does not set the step of the other five.
pub fn face_level_groups(resolution: usize, per_face: bool) -> Vec<u8> {
    let levels = 1 + resolution.ilog2() as usize;
    let face_len = resolution * resolution;
    (0..6 * face_len)
        .map(|j| {
            let level = match formats::haar::FaceCoefficient::from_index(j % face_len) {
                formats::haar::FaceCoefficient::Scaling => 0,
                formats::haar::FaceCoefficient::Detail { size, .. } => 1 + size.ilog2() as usize,
            };
            let face = if per_face { j / face_len } else { 0 };
            (face * levels + level) as u8
        })
        .collect()
}

/// The Monte Carlo noise level of a row's coefficients, σ = median|d| / 0.6745 over the
/// finest-level details d of every face (Donoho and Johnstone 1994, "Ideal spatial adaptation
/// by wavelet shrinkage", §4: the MAD of the finest scale, where a piecewise-smooth signal
/// leaves almost nothing but the noise). A texel-exact, noise-free row has σ = 0 wherever
/// most of its finest 2×2 blocks are flat.
pub fn row_noise_sigma(coeffs: &[f32], resolution: usize) -> f64 {
    let face = resolution * resolution;
    let mut finest: Vec<f32> = coeffs.chunks_exact(face).flat_map(|f| f[face / 4..].iter().map(|c| c.abs())).collect();
    if finest.is_empty() {
        return 0.0;
    }
    let mid = finest.len() / 2;
    let (_, median, _) = finest.select_nth_unstable_by(mid, f32::total_cmp);
    f64::from(*median) / 0.6745
}

/// Σc² over the coefficients not in `kept` (ascending).
fn dropped_energy(coeffs: &[f32], kept: &[u32]) -> f64 {
    let mut next = kept.iter().peekable();
    let mut sum = 0.0;
    for (i, &c) in coeffs.iter().enumerate() {
        if next.peek().is_some_and(|&&k| k as usize == i) {
            next.next();
        } else {
            sum += (c as f64).powi(2);
        }
    }
    sum
}

/// Encodes every row of `source` into a `haar:R` CSR matrix. Runs in the current rayon pool;
/// `progress` is called with the number of rows done after each chunk.
pub fn encode_stream(
    source: &mut dyn RowSource,
    config: &EncodeConfig,
    progress: &dyn Fn(usize),
) -> Result<(CsrMatrix, EncodeStatistics), EncodeError> {
    let cols = source.cols();
    check_columns(cols, config)?;
    config.rule.validate()?;
    let rows = source.rows();
    let mut csr = CsrBuilder::new(cols);
    let mut stats = EncodeStatistics::default();
    let mut chunk = vec![0.0f32; config.chunk_rows.max(1) * cols];
    let mut done = 0;
    loop {
        let n = source.read_rows(&mut chunk)?;
        if n == 0 {
            break;
        }
        let encoded: Vec<Result<EncodedRow, EncodeError>> = chunk[..n * cols]
            .par_chunks(cols)
            .enumerate()
            .map_init(Workspace::default, |ws, (i, texels)| encode_row(texels, done + i, config, ws))
            .collect();
        for row in encoded {
            let row = row?;
            csr.push_row(&row.indices, &row.values);
            stats.add_row(&row.stats);
            stats.row_steps.extend_from_slice(&row.steps);
        }
        done += n;
        progress(done);
    }
    if done != rows {
        return Err(EncodeError::Parameter(format!("the source ended after {done} of {rows} rows")));
    }
    Ok((csr.finish(), stats))
}
