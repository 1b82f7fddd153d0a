//! Shards: one run's rows split into contiguous ranges that separate processes (a `make -j`
//! graph, a Slurm job array) compute independently and `shard-merge` joins into the bytes the
//! whole run writes. Every row draws from its own random stream (`rng::Rng::for_stream(seed,
//! row)`), so a row's values do not depend on which shard computed it.
//!
//! A shard's sidecar is the whole run's sidecar (its `rows` say the full job) plus a
//! [`ShardInfo`]: the job digest that every shard of one run shares ([`job_digest`]), the range
//! it holds, and the digest of its data file, so that the merge can refuse shards of another
//! job, gaps, overlaps and truncated or altered files, naming the range.

use crate::hash::Fnv1a64;
use crate::sidecar::Sidecar;
use serde::Serialize;
use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// `I/K`: the I-th (from 0) of K nearly equal contiguous parts of the rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Rows ⌊I·n/K⌋ .. ⌊(I+1)·n/K⌋ of n: the K ranges tile 0..n, sizes differ by at most one.
    pub fn rows(&self, total: usize) -> Range<usize> {
        let at = |i: usize| (i as u128 * total as u128 / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("'{s}': expected I/K with 0 ≤ I < K (e.g. 0/8, the first of 8 shards)");
        let (i, k) = s.split_once('/').ok_or_else(bad)?;
        let (index, count) =
            (i.trim().parse::<usize>().map_err(|_| bad())?, k.trim().parse::<usize>().map_err(|_| bad())?);
        if count == 0 {
            return Err(format!("'{s}': 0 shards (K must be at least 1)"));
        }
        if index >= count {
            return Err(format!("'{s}': shard {index} of {count} does not exist (shards are numbered 0..{count})"));
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// `A..B`: rows A (included) to B (excluded).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RowRange {
    pub start: usize,
    pub end: usize,
}

impl FromStr for RowRange {
    type Err = String;
    fn from_str(s: &str) -> Result<RowRange, String> {
        let bad = || format!("'{s}': expected A..B, rows A (included) to B (excluded), e.g. 0..4096");
        let (a, b) = s.split_once("..").ok_or_else(bad)?;
        let (start, end) =
            (a.trim().parse::<usize>().map_err(|_| bad())?, b.trim().parse::<usize>().map_err(|_| bad())?);
        if start >= end {
            return Err(format!("'{s}': an empty range (A must be less than B)"));
        }
        Ok(RowRange { start, end })
    }
}

impl fmt::Display for RowRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}..{}", self.start, self.end)
    }
}

/// Which rows a run computes: a shard of K, or an explicit range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    Shard(Shard),
    Rows(RowRange),
}

impl Selection {
    /// The rows of `total` that the selection names; an explicit range must lie inside
    /// `0..total` (`unit` names the rows in the error, e.g. "pixels").
    pub fn resolve(&self, total: usize, unit: &str) -> Result<Range<usize>, String> {
        match *self {
            Selection::Shard(shard) => Ok(shard.rows(total)),
            Selection::Rows(r) if r.end > total => Err(format!(
                "rows {r} reach past the last of the {total} {unit} (the range must end at most at {total})"
            )),
            Selection::Rows(r) => Ok(r.start..r.end),
        }
    }
}

impl fmt::Display for Selection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Selection::Shard(s) => s.fmt(f),
            Selection::Rows(r) => r.fmt(f),
        }
    }
}

// `ShardInfo` is defined beside `Sidecar` (its field `shard`), so that the module graph stays
// acyclic (sidecar → nothing here; shard → sidecar); it belongs to this contract.
pub use crate::sidecar::ShardInfo;

/// The digest of everything that must agree between the shards of one job: the kind, basis,
/// row meaning (the whole job's), channels, albedo, scene contents, the column count and the
/// tool's parameters. Not the statistics, command line, timing or the shard's own range: a
/// tool keeps the selection out of `parameters`. Nor the parameters in
/// [`PER_PROCESS_PARAMETERS`], which say how or from which file one process ran, not what it
/// computed (shards of one job may run at different thread counts on different nodes).
pub fn job_digest(sidecar: &Sidecar) -> String {
    #[derive(Serialize)]
    struct Job<'a> {
        kind: &'a crate::sidecar::SidecarKind,
        basis: &'a Option<crate::basis::Basis>,
        rows: &'a Option<crate::sidecar::RowMeaning>,
        channels: usize,
        albedo_applied: bool,
        scene: Option<&'a str>,
        columns: Option<usize>,
        parameters: &'a serde_json::Map<String, serde_json::Value>,
    }
    let parameters: serde_json::Map<String, serde_json::Value> = sidecar
        .parameters
        .iter()
        .filter(|(key, _)| !PER_PROCESS_PARAMETERS.contains(&key.as_str()))
        .map(|(key, value)| (key.clone(), value.clone()))
        .collect();
    let job = Job {
        kind: &sidecar.kind,
        basis: &sidecar.basis,
        rows: &sidecar.rows,
        channels: sidecar.channels,
        albedo_applied: sidecar.albedo_applied,
        scene: sidecar.scene.as_ref().map(|s| s.content_hash.as_str()),
        columns: sidecar.shape.map(|s| s[1]),
        parameters: &parameters,
    };
    let mut h = Fnv1a64::new();
    h.bytes(&serde_json::to_vec(&job).expect("a sidecar always encodes"));
    h.hex()
}

/// Parameters that [`job_digest`] leaves out: `threads` (results do not depend on it) and
/// `input`, the input file as given (a stage that encodes shard by shard reads a differently
/// named file in every shard; it records the input's own job digest instead, which is in).
pub const PER_PROCESS_PARAMETERS: [&str; 2] = ["threads", "input"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_tile_the_rows_in_order_with_sizes_within_one() {
        for total in [0usize, 1, 2, 7, 100, 4097] {
            for count in [1usize, 2, 3, 7, 16, 200] {
                let ranges: Vec<_> = (0..count).map(|index| Shard { index, count }.rows(total)).collect();
                assert_eq!(ranges[0].start, 0);
                assert_eq!(ranges[count - 1].end, total);
                for w in ranges.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                }
                let (lo, hi) =
                    (ranges.iter().map(|r| r.len()).min().unwrap(), ranges.iter().map(|r| r.len()).max().unwrap());
                assert!(hi - lo <= 1, "{total} rows in {count}: sizes {lo}..{hi}");
            }
        }
    }

    #[test]
    fn parses_and_refuses_selections() {
        assert_eq!("3/8".parse::<Shard>(), Ok(Shard { index: 3, count: 8 }));
        assert_eq!("10..20".parse::<RowRange>(), Ok(RowRange { start: 10, end: 20 }));
        for bad in ["8/8", "1/0", "-1/4", "3", "a/b", "3/8/2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        for bad in ["5..5", "6..5", "..5", "3..", "1-5"] {
            assert!(bad.parse::<RowRange>().is_err(), "{bad}");
        }
        let past = Selection::Rows(RowRange { start: 0, end: 11 }).resolve(10, "pixels").unwrap_err();
        assert!(past.contains("10 pixels"), "{past}");
    }

    #[test]
    fn the_job_digest_ignores_statistics_and_the_command_but_not_parameters() {
        let mut a = Sidecar::bare_matrix(4, 3);
        a.parameters.insert("seed".into(), 1.into());
        let mut b = a.clone();
        b.statistics.insert("seconds".into(), 2.5.into());
        b.command = vec!["x".into(), "--shard".into(), "1/2".into()];
        b.shape = Some([2, 3]);
        assert_eq!(job_digest(&a), job_digest(&b));
        b.parameters.insert("threads".into(), 7.into());
        b.parameters.insert("input".into(), "T.shard3.npy".into());
        assert_eq!(job_digest(&a), job_digest(&b), "threads and the input's file name are per process");
        b.parameters.insert("seed".into(), 2.into());
        assert_ne!(job_digest(&a), job_digest(&b));
    }
}
