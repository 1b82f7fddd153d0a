//! Errors of the encoder library. File names are added by the caller (the CLI knows them).

/// What can go wrong while encoding.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    /// Reading the input failed (truncated stream, wrong dtype, ...): the message names the file.
    #[error(transparent)]
    Format(#[from] formats::FormatError),
    /// A NaN or infinity in a transport row.
    #[error("non-finite value {value} at row {row}, column {col}")]
    NonFinite { row: usize, col: usize, value: f32 },
    /// The matrix does not have 6R² columns for the resolution the sidecar declares.
    #[error("{cols} columns do not form a cube map of resolution {resolution} (6·R² = {expected})")]
    Columns { cols: usize, resolution: usize, expected: usize },
    /// A keep rule that keeps nothing or is out of range.
    #[error(transparent)]
    Keep(#[from] formats::sparse::InvalidKeepRule),
    /// A parameter out of range (bits, K, weights of the wrong length, ...).
    #[error("{0}")]
    Parameter(String),
}
