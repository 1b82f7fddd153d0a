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
//!   uniform quantiser;
//! - [`lighting_prior`]: the expected magnitude of each lighting term over a set of
//!   environments, for ranking transport coefficients by the lighting they will meet.
//!
//! The read side — the `haar:R` lighting, the choice of K relit terms and the sparse × sparse
//! product — is [`models::wavelet`] and [`models::Lighting`].

pub mod encode;
pub mod error;
pub mod parameters;
pub mod quantize;

pub use encode::{encode_stream, DenseRows, EncodeConfig, EncodeStatistics, RowSource};
pub use error::EncodeError;
pub use formats::sparse::KeepRule;
pub use parameters::{Parameters, Statistics};
pub use quantize::Quantizer;

use models::Lighting;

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
