//! Typed errors of the shared CLI layer (request errors found before any work starts).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The image size comes from a camera the scene does not have.
    #[error("{scene}: no camera {index} (the scene has {count} camera(s); OBJ scenes have none)")]
    NoCamera { scene: PathBuf, index: usize, count: usize },
    /// `-o -` streams the data to stdout, so the sidecar needs a file of its own.
    #[error("-o - streams the data to stdout: give --sidecar FILE for its sidecar")]
    StreamNeedsSidecar,
    /// An output that cannot go to stdout (an archive, or several files).
    #[error("-o -: {why}; give a file name")]
    NotStreamable { why: &'static str },
    /// An output whose directory does not exist: refused before the work, not after it.
    #[error("{path}: output directory {dir} does not exist")]
    NoOutputDir { path: PathBuf, dir: PathBuf },
    /// An output that is one of the run's inputs (same path, or the same file by device and
    /// inode): writing it would destroy the input.
    #[error(
        "{output}: this output is the input {input} (writing it would destroy the input): choose another output name"
    )]
    OutputIsInput { output: PathBuf, input: PathBuf },
    /// Two outputs of one run that name the same file: the second would replace the first.
    #[error("{second}: this output is also {first}, another output of the same run: give them different names")]
    OutputTwice { first: PathBuf, second: PathBuf },
    #[error("starting worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    /// A parameter struct that does not serialise to a JSON object (a programming error).
    #[error("{what} serialised to {found}, not a JSON object")]
    NotAnObject { what: &'static str, found: String },
    /// The serde error is the source, printed once by the error chain (as `FormatError::Io`).
    #[error("encoding {what} as JSON")]
    Json {
        what: &'static str,
        #[source]
        source: serde_json::Error,
    },
    /// `--shard` or `--row-range` that names rows the output does not have.
    #[error("{flag}: {why}")]
    Selection { flag: &'static str, why: String },
    #[error(transparent)]
    Format(#[from] formats::FormatError),
}
