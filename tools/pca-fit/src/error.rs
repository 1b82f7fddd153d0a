//! Typed errors of the PCA library. The CLI adds the input file names.

#[derive(Debug, thiserror::Error)]
pub enum PcaError {
    #[error("the matrix has no rows or no columns ({rows}×{cols})")]
    EmptyInput { rows: usize, cols: usize },
    #[error("row {row}, column {col} is {value}: every value must be finite")]
    NonFinite { row: usize, col: usize, value: f32 },
    #[error("labels have {labels} entries but the matrix has {rows} rows")]
    LabelsLength { labels: usize, rows: usize },
    #[error("label {value} at row {row} is negative (cluster labels are 0, 1, …, K − 1)")]
    NegativeLabel { row: usize, value: i64 },
    #[error(
        "label {value} at row {row} is not below the row count {rows} (cluster labels are 0, 1, …, K − 1, \
         with at most one cluster per row)"
    )]
    LabelTooLarge { row: usize, value: i64, rows: usize },
    #[error("clustered PCA needs labels (a clustering of the rows, e.g. from `cluster`)")]
    MissingLabels,
    #[error("labels apply to clustered PCA only; {mode} is one global subspace")]
    LabelsNotUsed { mode: &'static str },
    #[error("iterative refitting applies to clustered PCA only")]
    IterateNeedsClusters,
    #[error("energy fraction {0} must be in [0, 1]")]
    BadEnergy(f64),
    #[error("tolerance {0} must be finite and >= 0")]
    BadTolerance(f64),
    #[error("{rows} rows are not a whole number of outputs with {channels} channels")]
    Channels { rows: usize, channels: usize },
    #[error("the SVD of cluster {cluster} did not converge")]
    SvdFailed { cluster: usize },
    #[error(transparent)]
    Format(#[from] formats::FormatError),
}
