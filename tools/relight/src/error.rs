//! Typed errors of the relight library. Variants say what was expected and what was found; the
//! CLI adds which files were involved (the library takes typed values, not paths).

use formats::basis::Basis;
use formats::FormatError;

pub type Result<T, E = RelightError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum RelightError {
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The sidecar's `kind` names a model this relight cannot synthesise.
    #[error("model kind '{0}' is not supported (supported: {supported})", supported = crate::model::ModelKind::SUPPORTED)]
    UnsupportedKind(String),
    /// A sidecar field that relight needs is absent.
    #[error("the sidecar has no '{0}' field")]
    MissingField(&'static str),
    #[error("channels = {0}: a model row is one output's grey value (1) or one colour channel (3)")]
    Channels(usize),
    /// A model kind stored in a basis it cannot be in.
    #[error("a {kind} model must be in the {expected} basis, but the sidecar says {basis}")]
    KindBasis { kind: &'static str, basis: Basis, expected: &'static str },
    /// K lighting terms for a wavelet model must be at least one.
    #[error("{0} lighting terms: relight with at least one")]
    Terms(usize),
    /// A model file whose channel count disagrees with its sidecar.
    #[error("the model stores {model}-channel rows, its sidecar says {sidecar}")]
    ChannelsMismatch { model: usize, sidecar: usize },
    #[error(transparent)]
    Wavelet(#[from] wavelet_encode::EncodeError),
    #[error(transparent)]
    Pca(#[from] pca_fit::PcaError),
    /// Rows that are neither vertices nor pixels.
    #[error("rows are {0}; relight renders vertex rows or pixel rows")]
    UnsupportedRows(&'static str),
    /// The matrix does not have the shape that its sidecar describes.
    #[error(
        "the matrix is {found_rows} × {found_cols}, the sidecar describes {expected_rows} × \
         {expected_cols} ({outputs} outputs × {channels} channel(s) = {expected_rows} rows; \
         basis {basis} has {expected_cols} coefficients)"
    )]
    ShapeMismatch {
        found_rows: usize,
        found_cols: usize,
        expected_rows: usize,
        expected_cols: usize,
        outputs: usize,
        channels: usize,
        basis: Basis,
    },
    /// The sidecar's own `shape` field disagrees with its basis and rows.
    #[error("the sidecar's shape {found:?} disagrees with its rows and basis, which give {expected:?}")]
    SidecarShape { found: [usize; 2], expected: [usize; 2] },
    /// Vertex rows need the scene they were computed from.
    #[error("vertex rows need a scene, but the sidecar names none")]
    NoSceneRef,
    /// The loaded scene is not the one the model was computed from.
    #[error(
        "scene content hash {found} differs from {expected}, the hash of the scene the model was \
         computed from ({recorded}): it was edited or is another scene"
    )]
    SceneMismatch { found: String, expected: String, recorded: String },
    #[error("the model has {model} vertex rows but the scene has {scene} vertices")]
    VertexCount { model: usize, scene: usize },
    #[error("the scene has no camera {index} (it has {count})")]
    NoCamera { index: usize, count: usize },
    /// 1-channel pixel rows without albedo cannot be completed: a pixel has no single albedo.
    #[error("pixel rows must have albedo applied (a pixel has no single albedo to multiply by)")]
    PixelAlbedo,
    #[error("{0} pixel samples: must be a square number (1, 4, 9, 16, ...) for the n×n jittered grid")]
    PixelSamples(usize),
    #[error("image size {width} × {height}: {why}")]
    ImageSize { width: usize, height: usize, why: String },
    #[error(transparent)]
    Dtit(#[from] dtit_build::DtitError),
    /// A DTIT model's sidecar and archive were made from different scenes.
    #[error("the sidecar records scene content hash {sidecar}, the model archive {model}: they are not one model")]
    DtitSidecarHash { sidecar: String, model: String },
    /// Neither a LIGHTS.json nor the scene gives a light.
    #[error("no lights: the scene has no KHR_lights_punctual light and no other lights were given")]
    NoLights,
    #[error("0 frames: relight at least one frame")]
    Frames,
    /// DTIT writes several images named after OUT.exr.
    #[error("{0}: a DTIT model writes OUT.exr, OUT.direct.exr and OUT.indirect.exr (and PNGs): the name must end in .exr")]
    DtitOutputName(std::path::PathBuf),
}
