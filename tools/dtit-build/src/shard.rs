//! The rows of a sharded build (`--shard I/K`, `--row-range A..B`): F's pixel rows, then K's
//! gather rows when `--bounces` > 1. The shard's file and the merge are the model's
//! ([`models::dtit::shard`]: `shard-merge` calls [`merge`] too, and no tool crate depends on
//! another); this module says how a build's options number its rows.

use crate::build::BuildOptions;
pub use models::dtit::shard::{merge, DtitShard, JobRows, Merged, UNIT};

/// The rows of the job `options` describe.
pub fn job_rows(options: &BuildOptions) -> JobRows {
    JobRows::new(options.width * options.height, options.gathers, options.bounces)
}
