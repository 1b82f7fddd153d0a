//! # wavelet-encode: all-frequency transport in Haar wavelets
//!
//! Ng, Ramamoorthi and Hanrahan, "All-Frequency Shadows Using Non-linear Wavelet Lighting
//! Approximation" (SIGGRAPH 2003). A `cube:R` transport row (one value per cube-map texel)
//! is smooth almost everywhere and sharp at shadow boundaries, so in the orthonormal Haar
//! basis on each cube face ([`formats::haar`]) most of its coefficients are near zero:
//! keeping a few per row compresses the matrix with a small L2 error (Parseval: the error is
//! the energy of what was dropped). Lighting is transformed the same way and truncated to its
//! K most important terms, and relighting is then a sparse × sparse product.
//!
//! Pieces:
//! - [`encode`]: streaming row encoder (chunks, parallel per chunk) → CSR `haar:R` matrix
//!   ([`formats::schema::wavelet`]) and kept-energy statistics; which coefficients a row keeps
//!   is [`formats::sparse`]'s keep rule ([`KeepRule`]); [`quantize`] the optional per-row
//!   uniform quantiser; [`budget`] the one threshold of `--keep-mean` (N per row on average);
//! - [`lighting_prior`]: the expected magnitude of each lighting term over a set of
//!   environments, for ranking transport coefficients by the lighting they will meet.
//!
//! The read side — the `haar:R` lighting, the choice of K relit terms and the sparse × sparse
//! product — is [`models::wavelet`] and [`models::Lighting`].

pub mod budget;
pub mod encode;
pub mod error;
pub mod parameters;
pub mod quantize;

pub use budget::{mean_budget, MeanBudget};
pub use encode::{encode_stream, DenseRows, EncodeConfig, EncodeStatistics, RowSource};
pub use error::EncodeError;
pub use formats::sparse::KeepRule;
pub use parameters::{Parameters, Statistics};
pub use quantize::Quantizer;

use formats::cubemap::CubeFace;
use formats::haar::{FaceCoefficient, HaarCoefficient};
use models::Lighting;

/// How [`pooled_lighting_prior`] shares the lighting second moments E[L_j²] between
/// coefficients: per coefficient (the maps' own positions: exact for those maps, blind to a
/// source anywhere else), per level, or per level and face class.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PriorPooling {
    /// E[L_j²] of coefficient j itself ([`lighting_prior`]).
    Coefficient,
    /// The mean of E[L²] over every coefficient of j's level (the scaling coefficients form a
    /// level of their own): which scales carry light, wherever it sits on the sphere.
    Level,
    /// The same, separately for the top face (+Y, the sky), the bottom face (−Y) and the four
    /// side faces pooled (a rotation about +Y moves light between side faces only).
    FaceLevel,
}

impl PriorPooling {
    pub fn name(self) -> &'static str {
        match self {
            PriorPooling::Coefficient => "coefficient",
            PriorPooling::Level => "level",
            PriorPooling::FaceLevel => "face-level",
        }
    }
}

/// RMS lighting coefficient over a set of environments (all channels): the expected
/// magnitude of each `haar:R` lighting term, for ranking transport coefficients by the
/// lighting they will meet (`--weight lighting`).
pub fn lighting_prior(lightings: &[Lighting]) -> Result<Vec<f32>, EncodeError> {
    let Some(first) = lightings.first() else {
        return Err(EncodeError::Parameter("a lighting prior needs at least one environment".into()));
    };
    if let Some(l) = lightings.iter().find(|l| l.len() != first.len()) {
        return Err(EncodeError::Parameter(format!(
            "lighting priors of different sizes ({} and {} coefficients)",
            first.len(),
            l.len()
        )));
    }
    let n = (3 * lightings.len()) as f64;
    Ok((0..first.len())
        .map(|j| (lightings.iter().flat_map(|l| l.rgb(j)).map(|c| (c as f64).powi(2)).sum::<f64>() / n).sqrt() as f32)
        .collect())
}

/// The RMS lighting coefficient of [`lighting_prior`], its mean square pooled over groups of
/// coefficients ([`PriorPooling`]): w_j = √(mean over j's group of E[L²]).
///
/// Why pool: the expected squared rendered error of dropping T_ij is T_ij²·E[L_j²] (the
/// diagonal of the lighting's second-moment matrix; Ng, Ramamoorthi and Hanrahan 2003, §5
/// rank by a fixed lighting-weighted or area-weighted score). Estimated per coefficient from a
/// handful of maps, E[L_j²] is near zero wherever those maps happen to be dark, and a held-out
/// map with a lamp there loses every coefficient that would have lit it. How much energy each
/// scale carries is a property of the kind of lighting (small sources put theirs in the fine
/// levels, skies in the coarse ones), so it carries over to maps that put their sources
/// elsewhere.
pub fn pooled_lighting_prior(
    lightings: &[Lighting],
    resolution: usize,
    pooling: PriorPooling,
) -> Result<Vec<f32>, EncodeError> {
    let rms = lighting_prior(lightings)?;
    if rms.len() != 6 * resolution * resolution {
        return Err(EncodeError::Parameter(format!(
            "a lighting prior of {} coefficients for basis haar:{resolution}",
            rms.len()
        )));
    }
    if pooling == PriorPooling::Coefficient {
        return Ok(rms);
    }
    let group = |j: usize| {
        let c = HaarCoefficient::from_index(j, resolution);
        // Level 0 = the scaling coefficient, level 1 + log2(size) a detail grid of size².
        let level = match c.within {
            FaceCoefficient::Scaling => 0,
            FaceCoefficient::Detail { size, .. } => 1 + size.ilog2() as usize,
        };
        let class = match (pooling, c.face) {
            (PriorPooling::FaceLevel, CubeFace::PosY) => 1,
            (PriorPooling::FaceLevel, CubeFace::NegY) => 2,
            _ => 0,
        };
        class * 32 + level
    };
    let mut sums = vec![(0.0f64, 0usize); 96];
    for (j, &w) in rms.iter().enumerate() {
        let g = &mut sums[group(j)];
        g.0 += f64::from(w).powi(2);
        g.1 += 1;
    }
    Ok((0..rms.len())
        .map(|j| {
            let (sum, n) = sums[group(j)];
            (sum / n as f64).sqrt() as f32
        })
        .collect())
}
