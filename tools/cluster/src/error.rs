//! Typed errors of the clustering library. The CLI adds the file name.

/// Why a clustering could not run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ClusterError {
    #[error("K = 0: at least one cluster is needed")]
    ZeroClusters,
    #[error("the matrix has no rows or no columns ({rows}×{cols})")]
    EmptyInput { rows: usize, cols: usize },
    #[error("data holds {len} values, expected {rows}×{cols} = {}", rows * cols)]
    ShapeMismatch { rows: usize, cols: usize, len: usize },
    #[error("row {row}, column {col} is {value}: every value must be finite")]
    NonFinite { row: usize, col: usize, value: f32 },
    #[error(
        "K = {k} exceeds the number of distinct rows ({distinct} distinct among {rows} rows): \
         choose K <= {distinct}"
    )]
    TooFewDistinctRows { k: usize, distinct: usize, rows: usize },
    #[error("0 k-means++ candidates per step: give at least 1")]
    ZeroCandidates,
    #[error("tolerance {0} must be finite and >= 0")]
    BadTolerance(f64),
}
