//! Relighting straight from the compressed model (Sloan et al. 2003, §4).
//!
//! A row's value under lighting L is x·L ≈ (μ_k + Σ_j c_j b_kj)·L = μ_k·L + Σ_j c_j (b_kj·L).
//! Per frame the lighting is projected once onto every cluster mean and basis vector
//! (K·(R+1)·d multiply-adds per colour channel, [`PcaModel::project_lighting`]); after that
//! each row costs R multiply-adds per channel ([`PcaModel::relight_into`]), independent of
//! the number of lighting coefficients d.

use crate::error::{ModelError, Result};
use crate::lighting::Lighting;
use crate::pca::PcaModel;
use rayon::prelude::*;

/// The lighting of one frame, projected onto the model (f64 dot products).
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedLighting {
    /// μ_k·L per cluster, RGB.
    pub means: Vec<[f64; 3]>,
    /// b_kj·L per cluster and basis vector, `clusters × max_rank`, RGB.
    pub bases: Vec<[f64; 3]>,
}

/// v·L per colour channel, each an f64 sum in coefficient order.
fn dot_rgb(v: &[f32], lighting: &Lighting) -> [f64; 3] {
    std::array::from_fn(|c| {
        let mut acc = 0.0f64;
        for (&x, &l) in v.iter().zip(lighting.channel(c)) {
            acc += x as f64 * l as f64;
        }
        acc
    })
}

/// Outputs per parallel task.
const OUTPUT_CHUNK: usize = 4096;

impl PcaModel {
    /// Number of outputs (vertices or pixels): rows / channels.
    pub fn outputs(&self) -> usize {
        self.rows / self.channels
    }

    /// Projects `lighting` (one RGB value per matrix column, in the transport's basis) onto
    /// every cluster mean and basis vector.
    pub fn project_lighting(&self, lighting: &Lighting) -> Result<ProjectedLighting> {
        if lighting.len() != self.cols {
            return Err(ModelError::LightingLength { found: lighting.len(), expected: self.cols });
        }
        let means = (0..self.clusters).into_par_iter().map(|k| dot_rgb(self.mean(k), lighting)).collect();
        let bases = (0..self.clusters * self.max_rank)
            .into_par_iter()
            .map(|t| {
                let (k, j) = (t / self.max_rank, t % self.max_rank);
                if j < self.ranks[k] {
                    dot_rgb(self.basis(k, j), lighting)
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        Ok(ProjectedLighting { means, bases })
    }

    /// RGB of every output under the projected lighting. With 3 channels, row `3o + c` gives
    /// channel c of output o (lit by the lighting's channel c); with 1 channel, row o gives all
    /// three channels of output o. `out.len()` must be [`PcaModel::outputs`].
    pub fn relight_into(&self, p: &ProjectedLighting, out: &mut [[f32; 3]]) -> Result<()> {
        if out.len() != self.outputs() {
            return Err(ModelError::OutputLength { found: out.len(), expected: self.outputs() });
        }
        let r = self.max_rank;
        // Row `row` under the lighting's channels `lit` (all three for grey rows, one for RGB).
        let row_value = |row: usize, lit: std::ops::Range<usize>| -> [f64; 3] {
            let k = self.labels[row] as usize;
            let coefficients = &self.coefficients[row * r..row * r + self.ranks[k]];
            let projected = &p.bases[k * r..k * r + self.ranks[k]];
            let mut acc = p.means[k];
            for (&a, b) in coefficients.iter().zip(projected) {
                for c in lit.clone() {
                    acc[c] += a as f64 * b[c];
                }
            }
            acc
        };
        out.par_chunks_mut(OUTPUT_CHUNK).enumerate().for_each(|(chunk, out)| {
            for (i, rgb) in out.iter_mut().enumerate() {
                let o = chunk * OUTPUT_CHUNK + i;
                *rgb = if self.channels == 3 {
                    [0, 1, 2].map(|c| row_value(3 * o + c, c..c + 1)[c] as f32)
                } else {
                    row_value(o, 0..3).map(|v| v as f32)
                };
            }
        });
        Ok(())
    }

    /// [`PcaModel::project_lighting`] then [`PcaModel::relight_into`].
    pub fn relight(&self, lighting: &Lighting) -> Result<Vec<[f32; 3]>> {
        let p = self.project_lighting(lighting)?;
        let mut out = vec![[0.0; 3]; self.outputs()];
        self.relight_into(&p, &mut out)?;
        Ok(out)
    }
}
