//! Lighting in the `haar:R` basis and the choice of its K relit terms (Ng, Ramamoorthi,
//! Hanrahan 2003, §5: "non-linear wavelet lighting approximation").
//!
//! Relighting is B = Σⱼ Tⱼ Lⱼ over the K kept lighting coefficients j. Which K to keep:
//! - [`TermRanking::Magnitude`]: the K largest ‖Lⱼ‖ (RGB Euclidean norm) — the best K-term
//!   approximation of the lighting itself in L2;
//! - [`TermRanking::Area`]: ‖Lⱼ‖·Aⱼ, Aⱼ the solid angle of the coefficient's support
//!   ([`formats::haar::support_solid_angles`]); favours coarse terms, which matter to every
//!   pixel, over small bright details;
//! - [`TermRanking::Transport`]: ‖Lⱼ‖·‖T·ⱼ‖, ‖T·ⱼ‖ the L2 norm of transport column j (its
//!   energy, square-rooted): the Cauchy–Schwarz bound on term j's contribution to the image,
//!   Ng 2003's "transport-weighted" selection.
//!
//! One index set serves all three colour channels, so the product walks each column once.

use formats::cubemap::CubeMap;
use formats::haar::{forward_cube, inverse_cube, support_solid_angles, HaarScratch};
use formats::npy::NpyArray;

/// RGB lighting coefficients in the `haar:R` order (6R² of them).
#[derive(Clone, Debug, PartialEq)]
pub struct HaarLighting {
    pub resolution: usize,
    pub coeffs: Vec<[f32; 3]>,
}

/// Applies a cube transform to each colour channel in f64.
fn per_channel(texels: &[[f32; 3]], mut transform: impl FnMut(&[f64], &mut [f64])) -> Vec<[f32; 3]> {
    let mut out = vec![[0.0f32; 3]; texels.len()];
    let mut src = vec![0.0f64; texels.len()];
    let mut dst = vec![0.0f64; texels.len()];
    for c in 0..3 {
        for (s, t) in src.iter_mut().zip(texels) {
            *s = t[c] as f64;
        }
        transform(&src, &mut dst);
        for (o, d) in out.iter_mut().zip(&dst) {
            o[c] = *d as f32;
        }
    }
    out
}

impl HaarLighting {
    /// Projects a cube map (texel radiance) onto `haar:R`: the lighting vector of a `cube:R`
    /// transport, transformed exactly like its rows.
    pub fn from_cube(cube: &CubeMap) -> HaarLighting {
        let mut scratch = HaarScratch::new();
        let coeffs = per_channel(&cube.texels, |s, d| forward_cube(s, d, &mut scratch));
        HaarLighting { resolution: cube.resolution, coeffs }
    }
    /// The cube map these coefficients synthesise (the inverse transform).
    pub fn to_cube(&self) -> CubeMap {
        let mut scratch = HaarScratch::new();
        let texels = per_channel(&self.coeffs, |s, d| inverse_cube(s, d, &mut scratch));
        CubeMap { resolution: self.resolution, texels }
    }
    /// The coefficient table as a float32 array of shape (6R², 3).
    pub fn to_array(&self) -> NpyArray<f32> {
        NpyArray { shape: vec![self.coeffs.len(), 3], data: self.coeffs.iter().flatten().copied().collect() }
    }
}

/// How lighting terms are ranked (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum TermRanking {
    Magnitude,
    /// Support solid angle per coefficient.
    Area(Vec<f64>),
    /// Transport column norm per coefficient.
    Transport(Vec<f64>),
}

impl TermRanking {
    pub fn area(resolution: usize) -> TermRanking {
        TermRanking::Area(support_solid_angles(resolution))
    }
    fn weight(&self, j: usize) -> f64 {
        match self {
            TermRanking::Magnitude => 1.0,
            TermRanking::Area(w) | TermRanking::Transport(w) => w[j],
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            TermRanking::Magnitude => "magnitude",
            TermRanking::Area(_) => "area",
            TermRanking::Transport(_) => "transport",
        }
    }
}

/// The K relit lighting terms, indices ascending.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseLighting {
    pub indices: Vec<u32>,
    pub values: Vec<[f32; 3]>,
}

impl SparseLighting {
    pub fn len(&self) -> usize {
        self.indices.len()
    }
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }
    /// The dense coefficient vector (zeros where no term was kept).
    pub fn to_dense(&self, resolution: usize) -> HaarLighting {
        let mut coeffs = vec![[0.0; 3]; 6 * resolution * resolution];
        for (&j, v) in self.indices.iter().zip(&self.values) {
            coeffs[j as usize] = *v;
        }
        HaarLighting { resolution, coeffs }
    }
}

/// Keeps the K highest-ranked non-zero terms of `lighting` (all of them when K exceeds their
/// number). Ties go to the lower index, so the choice is deterministic.
pub fn select_terms(lighting: &HaarLighting, k: usize, ranking: &TermRanking) -> Result<SparseLighting, crate::EncodeError> {
    if let TermRanking::Area(w) | TermRanking::Transport(w) = ranking {
        if w.len() != lighting.coeffs.len() {
            return Err(crate::EncodeError::Parameter(format!(
                "{} ranking weights for {} lighting coefficients",
                w.len(),
                lighting.coeffs.len()
            )));
        }
    }
    let mut ranked: Vec<(f64, u32)> = lighting
        .coeffs
        .iter()
        .enumerate()
        .filter(|(_, v)| v.iter().any(|&c| c != 0.0))
        .map(|(j, v)| {
            let norm = v.iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt();
            (norm * ranking.weight(j), j as u32)
        })
        .collect();
    let by_rank = |a: &(f64, u32), b: &(f64, u32)| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1));
    if k < ranked.len() {
        ranked.select_nth_unstable_by(k, by_rank);
        ranked.truncate(k);
    }
    let mut indices: Vec<u32> = ranked.into_iter().map(|(_, j)| j).collect();
    indices.sort_unstable();
    let values = indices.iter().map(|&j| lighting.coeffs[j as usize]).collect();
    Ok(SparseLighting { indices, values })
}
