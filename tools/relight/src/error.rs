//! Typed errors of the relight library. Variants say what was expected and what was found; the
//! CLI adds which files were involved (the library takes typed values, not paths). What a model
//! itself refuses is a [`ModelError`].

use formats::FormatError;
use models::ModelError;

pub type Result<T, E = RelightError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum RelightError {
    #[error(transparent)]
    Format(#[from] FormatError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("the scene has no camera {index} (it has {count})")]
    NoCamera { index: usize, count: usize },
    /// 1-channel pixel rows without albedo cannot be completed: a pixel has no single albedo.
    #[error("pixel rows must have albedo applied (a pixel has no single albedo to multiply by)")]
    PixelAlbedo,
    #[error("{0} pixel samples: must be a square number (1, 4, 9, 16, ...) for the n×n jittered grid")]
    PixelSamples(usize),
    #[error("image size {width} × {height}: {why}")]
    ImageSize { width: usize, height: usize, why: String },
    /// A DTIT model's sidecar and archive were made from different scenes.
    #[error("the sidecar records scene content hash {sidecar}, the model archive {model}: they are not one model")]
    DtitSidecarHash { sidecar: String, model: String },
    /// Neither a LIGHTS.json nor the scene gives a light.
    #[error("no lights: the scene has no KHR_lights_punctual light and no other lights were given")]
    NoLights,
    #[error("0 frames: relight at least one frame")]
    Frames,
    /// DTIT writes several images named after OUT.exr.
    #[error(
        "{0}: a DTIT model writes OUT.exr, OUT.direct.exr and OUT.indirect.exr (and PNGs): the name must end in .exr"
    )]
    DtitOutputName(std::path::PathBuf),
}
