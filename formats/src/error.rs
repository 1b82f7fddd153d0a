//! Typed errors. Each variant names the file (or `-` for a stream) and says what was expected
//! and what was found, so a CLI can print it as it is.

use std::path::PathBuf;

pub type Result<T, E = FormatError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is shorter than its header says (e.g. a truncated `.npy`).
    #[error("{path}: truncated: {what}")]
    Truncated { path: PathBuf, what: String },
    /// The file is readable but its content is not what this reader accepts.
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
    /// The file disagrees with its sidecar or with another input.
    #[error("{path}: mismatch: {what}")]
    Mismatch { path: PathBuf, what: String },
    /// A NaN or infinite value where only finite values make sense.
    #[error("{path}: non-finite value: {what}")]
    NonFinite { path: PathBuf, what: String },
    /// A parameter that no file can satisfy (e.g. a cube resolution that is not a power of two).
    #[error("{0}")]
    Parameter(String),
}

impl FormatError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        FormatError::Io { path: path.into(), source }
    }
    pub fn invalid(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        FormatError::Invalid { path: path.into(), what: what.into() }
    }
    pub fn truncated(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        FormatError::Truncated { path: path.into(), what: what.into() }
    }
    pub fn mismatch(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        FormatError::Mismatch { path: path.into(), what: what.into() }
    }
    pub fn non_finite(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        FormatError::NonFinite { path: path.into(), what: what.into() }
    }
}
