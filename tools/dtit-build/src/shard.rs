//! The rows of a sharded build (`--shard I/K`, `--row-range A..B`): F's pixel rows, then K's
//! gather rows when `--bounces` > 1. The shard's file and the merge are the model's
//! ([`models::dtit::shard`]: `shard-merge` calls [`merge`] too, and no tool crate depends on
//! another); [`crate::BuildOptions::job_rows`] says how a build's options number its rows.

pub use models::dtit::shard::{merge, DtitShard, JobRows, Merged, UNIT};
