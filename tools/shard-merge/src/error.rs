//! Why a set of shards cannot be merged: each variant names the file(s) and the range(s).

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error(transparent)]
    Format(#[from] formats::FormatError),
    #[error("give at least one shard")]
    NoShards,
    #[error("{}: not a shard (its sidecar {} has no `shard` field): a whole output needs no merge", data.display(), sidecar.display())]
    NotAShard { data: PathBuf, sidecar: PathBuf },
    #[error("{}: a shard of kind {kind}, but {} is of kind {first_kind}: the shards of one job have one kind", file.display(), first.display())]
    WrongKind { file: PathBuf, kind: String, first: PathBuf, first_kind: String },
    #[error("{}: from another job (job digest {job}, {what}) than {} (job digest {first_job}): every shard must come from the same scene, basis, parameters and seed", file.display(), first.display())]
    OtherJob { file: PathBuf, job: String, first: PathBuf, first_job: String, what: String },
    #[error("missing {unit} {ranges} of {total}: no shard holds them (the shards given cover {covered})")]
    Missing { unit: String, ranges: String, total: usize, covered: String },
    #[error("{} ({range}) and {} ({other_range}) {how}", file.display(), other.display())]
    Overlap {
        file: PathBuf,
        /// `vertices 0..3032`.
        range: String,
        other: PathBuf,
        other_range: String,
        /// "hold the same range (a duplicate shard): every vertex must be in exactly one shard".
        how: String,
    },
    #[error("{}: {why}; the shard was truncated or altered after it was written (compute it again)", file.display())]
    Damaged { file: PathBuf, why: String },
    #[error("{}: mismatch: {what}", file.display())]
    Shape { file: PathBuf, what: String },
    #[error("{}: {kind} files have no shards (shard-merge joins transport, wavelet-transport, image and dtit shards)", file.display())]
    Unsupported { file: PathBuf, kind: String },
    /// Wired at integration to `dtit_build::shard::merge` (another crate's work).
    #[error("dtit shards: not supported by this build")]
    DtitUnsupported,
    #[error("-o -: {kind} shards merge into {what}, which cannot be streamed; give -o FILE")]
    NotStreamable { kind: String, what: &'static str },
}
