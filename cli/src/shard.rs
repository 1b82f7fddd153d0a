//! `--shard I/K` and `--row-range A..B`: the flags of a tool whose rows can be computed in
//! separate processes and joined by `shard-merge` (`formats::shard`). `--row-range`, not
//! `--rows`, because `raytrace-transport --rows` already names what a row is (vertices or
//! pixels), and every existing pipeline passes it.

use crate::error::CliError;
use formats::shard::{RowRange, Selection, Shard};
use std::ops::Range;

#[derive(clap::Args, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ShardArgs {
    /// Compute only shard I of K (0 ≤ I < K): the I-th of K nearly equal contiguous ranges of
    /// the rows. `shard-merge` joins the K outputs, in any order, into the bytes of the whole
    /// run (every row has its own random stream); each output's sidecar records the job, its
    /// range and a digest of its data.
    #[arg(long, value_name = "I/K", conflicts_with = "row_range")]
    pub shard: Option<Shard>,

    /// Compute only rows A..B (A included, B excluded, numbered from 0 as in the whole
    /// output), like --shard but with explicit bounds.
    #[arg(long, value_name = "A..B")]
    pub row_range: Option<RowRange>,
}

impl ShardArgs {
    /// The selection given, if any.
    pub fn selection(&self) -> Option<Selection> {
        match (self.shard, self.row_range) {
            (Some(s), _) => Some(Selection::Shard(s)),
            (None, Some(r)) => Some(Selection::Rows(r)),
            (None, None) => None,
        }
    }

    /// The rows of `total` (`unit`: what a row is, for the error) that this run computes:
    /// all of them without a selection. A range past the end is an error naming the flag.
    pub fn rows(&self, total: usize, unit: &str) -> Result<Range<usize>, CliError> {
        match self.selection() {
            None => Ok(0..total),
            Some(sel) => {
                let flag = if self.shard.is_some() { "--shard" } else { "--row-range" };
                sel.resolve(total, unit).map_err(|why| CliError::Selection { flag, why })
            }
        }
    }
}
