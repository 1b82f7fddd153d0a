//! Typed errors. Each variant names the file (or `-` for a stream) and says what was expected
//! and what was found, so a CLI can print it as it is.
//!
//! A wrapped OS error is the `source` of [`FormatError::Io`], not part of its message: every tool
//! prints the whole chain (`anyhow`'s `{:#}`: each cause's message, joined by `: `), so a message
//! that also repeated its source said "No such file or directory (os error 2)" twice. This is
//! the advice of Rust's error-handling project group (an error either returns its source or
//! includes it in its message, never both); the source stays reachable, so that a closed pipe
//! is still recognised by type.

use std::path::PathBuf;

pub type Result<T, E = FormatError> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The OS error is the source (printed after the path by an error chain), not the message.
    #[error("{path}")]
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error;

    /// The message of `e` and of every cause below it, as an error chain prints them.
    fn chain(e: &(dyn Error + 'static)) -> Vec<String> {
        let mut parts = vec![e.to_string()];
        let mut cause = e.source();
        while let Some(c) = cause {
            parts.push(c.to_string());
            cause = c.source();
        }
        parts
    }

    #[test]
    fn an_os_error_is_said_once_in_the_chain() {
        let missing = std::fs::File::open("/no/such/dir/x.npy").unwrap_err();
        let os_text = missing.to_string();
        let e = FormatError::io("/no/such/dir/x.npy", missing);
        let parts = chain(&e);
        assert_eq!(parts, vec!["/no/such/dir/x.npy".to_string(), os_text.clone()]);
        let printed = parts.join(": ");
        assert_eq!(printed.matches(&os_text).count(), 1, "{printed}");
        // The OS error stays reachable by type (broken-pipe detection downcasts it).
        assert!(e.source().unwrap().downcast_ref::<std::io::Error>().is_some());
    }
}
