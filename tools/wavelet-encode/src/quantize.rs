//! Uniform scalar quantisation of a row's kept values with a per-row step:
//! step = max|v| / (2^(b−1) − 1), v̂ = round(v / step)·step, so |v − v̂| ≤ step/2 and the
//! largest value is exact. b ∈ 6..=16 bits per value (sign included).
//!
//! The CSR `data` member stays float32 (every reader, scipy included, reads it unchanged);
//! the saving is what a packed layout would store, b bits per value plus one step per row,
//! which the sidecar reports beside the actual file size.

/// A per-row uniform quantiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Quantizer {
    bits: u32,
}

impl Quantizer {
    pub fn new(bits: u32) -> Result<Self, crate::EncodeError> {
        if !(6..=16).contains(&bits) {
            return Err(crate::EncodeError::Parameter(format!("{bits}-bit quantisation: bits must be in 6..=16")));
        }
        Ok(Quantizer { bits })
    }
    pub fn bits(&self) -> u32 {
        self.bits
    }
    /// The largest quantised magnitude, 2^(b−1) − 1.
    pub fn levels(&self) -> u32 {
        (1 << (self.bits - 1)) - 1
    }
    /// The step of a row whose largest magnitude is `max_abs`.
    pub fn step(&self, max_abs: f32) -> f32 {
        max_abs / self.levels() as f32
    }
    /// Quantises each group of `values` with its own step: value k is column `columns[k]`,
    /// of group `groups[column]`; returns one step per group (0 where a group is empty), the
    /// same arithmetic as [`Quantizer::quantize_row`] within each group.
    pub fn quantize_grouped(&self, values: &mut [f32], columns: &[u32], groups: &[u8]) -> Vec<f32> {
        let count = groups.iter().map(|&g| g as usize + 1).max().unwrap_or(0);
        let mut max_abs = vec![0.0f32; count];
        for (v, &c) in values.iter().zip(columns) {
            let g = groups[c as usize] as usize;
            max_abs[g] = max_abs[g].max(v.abs());
        }
        let steps: Vec<f32> = max_abs.iter().map(|&m| if m == 0.0 { 0.0 } else { self.step(m) }).collect();
        let levels = self.levels() as f32;
        for (v, &c) in values.iter_mut().zip(columns) {
            let step = steps[groups[c as usize] as usize];
            if step > 0.0 {
                *v = (*v / step).round().clamp(-levels, levels) * step;
            }
        }
        steps
    }

    /// Quantises `values` in place and returns the step (0 for an empty or all-zero row).
    /// Every value moves by at most step/2 (plus one f32 rounding of the product).
    pub fn quantize_row(&self, values: &mut [f32]) -> f32 {
        let max_abs = values.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        if max_abs == 0.0 {
            return 0.0;
        }
        let step = self.step(max_abs);
        let levels = self.levels() as f32;
        for v in values.iter_mut() {
            *v = (*v / step).round().clamp(-levels, levels) * step;
        }
        step
    }
}
