//! Typed errors of the models. Variants say what was expected and what was found; the caller
//! adds which files were involved where the model was given as values.

use formats::basis::Basis;
use formats::sidecar::SidecarKind;
use formats::FormatError;
use std::path::PathBuf;

pub type Result<T, E = ModelError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The sidecar's `kind` names a file that is not a model relight can synthesise.
    #[error("model kind '{kind}' is not supported (supported: {supported})")]
    UnsupportedKind { kind: SidecarKind, supported: &'static str },
    /// A sidecar field that the model needs is absent.
    #[error("the sidecar has no '{0}' field")]
    MissingField(&'static str),
    #[error("channels = {0}: a model row is one output's grey value (1) or one colour channel (3)")]
    Channels(usize),
    /// A model kind stored in a basis it cannot be in.
    #[error("a {kind} model must be in the {expected} basis, but the sidecar says {basis}")]
    KindBasis { kind: &'static str, basis: Basis, expected: &'static str },
    /// An SH window asked of a model whose lighting is not in an SH basis.
    #[error("an SH window ({window}) applies to SH lighting, but the model's basis is {basis}")]
    ShWindow { window: &'static str, basis: Basis },
    /// K lighting terms for a wavelet model must be at least one.
    #[error("{0} lighting terms: relight with at least one")]
    Terms(usize),
    /// A model file whose channel count disagrees with its sidecar.
    #[error("the model stores {model}-channel rows, its sidecar says {sidecar}")]
    ChannelsMismatch { model: usize, sidecar: usize },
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
    /// Vertex rows (and DTIT models) need the scene they were computed from.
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
    /// A lighting vector of another length than the model's columns.
    #[error("lighting has {found} coefficients, the model has {expected} columns")]
    LightingLength { found: usize, expected: usize },
    /// An output buffer of another length than the model's outputs.
    #[error("output buffer holds {found} outputs, the model has {expected}")]
    OutputLength { found: usize, expected: usize },
    /// Rows that cannot be grouped into outputs of `channels` rows.
    #[error("{rows} rows cannot be {channels}-channel outputs (channels must be 1 or 3 and divide the rows)")]
    RowChannels { rows: usize, channels: usize },
    /// A kept lighting term beyond the transport's columns.
    #[error("lighting term {term} beyond the {cols} columns")]
    LightingTerm { term: u32, cols: usize },
    /// Term-ranking weights of another length than the lighting.
    #[error("{weights} ranking weights for {coefficients} lighting coefficients")]
    RankingWeights { weights: usize, coefficients: usize },
    /// A DTIT model that does not fit the scene it is bound to.
    #[error("{path}: {what}")]
    DtitScene { path: PathBuf, what: String },
    /// A NaN or infinite model value (the caller names the file).
    #[error("row {row}, column {col} is {value}: a model must hold finite values")]
    NonFinite { row: usize, col: usize, value: f32 },
    /// A parameter out of range (an image size, a sample count).
    #[error("{0}")]
    Parameter(String),
}

impl ModelError {
    pub(crate) fn dtit_scene(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        ModelError::DtitScene { path: path.into(), what: what.into() }
    }
}
