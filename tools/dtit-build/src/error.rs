//! Errors of the DTIT precompute. Request errors are found before a ray is cast or a byte is
//! written; model errors name the file and what is wrong with it.

use std::path::PathBuf;

pub type Result<T, E = DtitError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum DtitError {
    /// The view samples need a camera the scene does not have.
    #[error("{scene}: no camera {index} (the scene has {count} camera(s); OBJ scenes have none)")]
    NoCamera { scene: PathBuf, index: usize, count: usize },
    /// DTIT relights an interior by its punctual lights; the scene has none.
    #[error("{0}: no KHR_lights_punctual point or spot light (DTIT relights punctual lights: add one; relighting can then move it)")]
    NoLights(PathBuf),
    /// The gather count is not a power of four (the gathers fill a √N × √N Haar square).
    #[error("{0} gathers: must be a power of 4 (1, 4, 16, …, 4096, 16384, 65536) so that the gathers fill a square of power-of-two side")]
    GatherCount(usize),
    /// A parameter out of range (zero samples, zero image size, a keep rule that keeps nothing).
    #[error("{0}")]
    Parameter(String),
    /// A [`crate::BuildOptions`] field out of range; `option` is the field's name.
    #[error("{what}")]
    BadOption { option: &'static str, what: String },
    /// A file that cannot be read or written, or that is not what it should be.
    #[error(transparent)]
    Format(#[from] formats::FormatError),
    /// What the model refuses (the view samples' parameters, a model that does not fit).
    #[error(transparent)]
    Model(#[from] models::ModelError),
}

impl DtitError {
    pub(crate) fn option(option: &'static str, what: impl Into<String>) -> Self {
        DtitError::BadOption { option, what: what.into() }
    }
}
