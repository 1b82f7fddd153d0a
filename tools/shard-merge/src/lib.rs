//! # shard-merge: the shards of one precompute, joined into the whole run's bytes
//!
//! `raytrace-transport`, `wavelet-encode`, `mc-render` and `dtit-build` can compute a
//! contiguous range of their outputs (`--shard I/K`, `--row-range A..B`; `formats::shard`), in
//! separate processes on separate machines (a `make -j` graph, a Slurm job array). Every output
//! draws from its own random streams, so a shard holds exactly the bytes the whole run writes
//! for its rows. This crate checks that a set of shards is one job, whole ([`set`]: one kind,
//! one job digest, ranges covering every row exactly once, every file the digest its sidecar
//! recorded), and writes the merged output with the whole run's sidecar ([`write`],
//! [`record`]). Shards may be given in any order.

pub mod error;
pub mod record;
pub mod set;
pub mod write;

pub use error::MergeError;
pub use set::{ShardFile, ShardSet};
pub use write::{merge, Provenance, Summary};

#[cfg(test)]
mod tests;
