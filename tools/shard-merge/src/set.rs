//! Reading a set of shards and checking that they are one job, whole: every shard's sidecar
//! has a [`ShardInfo`], all share one kind and job digest, their ranges tile `0..total` exactly
//! once (in any order given), and each data file still has the digest its sidecar recorded.

use crate::error::MergeError;
use formats::hash::file_digest;
use formats::shard::ShardInfo;
use formats::sidecar::{self, Sidecar, SidecarKind};
use std::path::{Path, PathBuf};

/// One shard: its data file, its sidecar (`DATA.json`) and the range that sidecar records.
#[derive(Clone, Debug)]
pub struct ShardFile {
    pub data: PathBuf,
    pub sidecar: Sidecar,
    pub info: ShardInfo,
}

impl ShardFile {
    /// Reads the sidecar beside `data`; a sidecar without a `shard` field is refused.
    pub fn read(data: &Path) -> Result<ShardFile, MergeError> {
        let sidecar_path = sidecar::sidecar_path(data);
        let sidecar = sidecar::read(&sidecar_path)?;
        let Some(info) = sidecar.shard.clone() else {
            return Err(MergeError::NotAShard { data: data.to_path_buf(), sidecar: sidecar_path });
        };
        if info.start >= info.end || info.end > info.total {
            return Err(MergeError::Shape {
                file: sidecar_path,
                what: format!("shard range {}..{} is not a non-empty range of 0..{}", info.start, info.end, info.total),
            });
        }
        Ok(ShardFile { data: data.to_path_buf(), sidecar, info })
    }

    /// Rows `start..end` as the errors name them.
    pub fn range(&self) -> String {
        format!("{}..{}", self.info.start, self.info.end)
    }

    /// The outputs (vertices, pixels, scanlines) this shard holds.
    pub fn len(&self) -> usize {
        self.info.end - self.info.start
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A checked set: the shards in range order, tiling `0..total`.
#[derive(Clone, Debug)]
pub struct ShardSet {
    pub kind: SidecarKind,
    pub shards: Vec<ShardFile>,
    pub total: usize,
    pub unit: String,
}

impl ShardSet {
    /// Reads the shards `data` (any order) and checks them ([`ShardSet::check`]).
    pub fn read(data: &[PathBuf]) -> Result<ShardSet, MergeError> {
        let shards = data.iter().map(|d| ShardFile::read(d)).collect::<Result<Vec<_>, _>>()?;
        ShardSet::check(shards)
    }

    /// One kind, one job, ranges covering `0..total` exactly once, every file its recorded
    /// digest; in that order, so that the cheap checks name the problem before any data is
    /// read.
    pub fn check(mut shards: Vec<ShardFile>) -> Result<ShardSet, MergeError> {
        let first = shards.first().ok_or(MergeError::NoShards)?.clone();
        for s in &shards[1..] {
            if s.sidecar.kind != first.sidecar.kind {
                return Err(MergeError::WrongKind {
                    file: s.data.clone(),
                    kind: s.sidecar.kind.to_string(),
                    first: first.data.clone(),
                    first_kind: first.sidecar.kind.to_string(),
                });
            }
            let what = if s.info.job != first.info.job {
                Some("another scene, basis, row set or parameters".to_string())
            } else if (s.info.total, &s.info.unit) != (first.info.total, &first.info.unit) {
                Some(format!("{} {} in all, not {} {}", s.info.total, s.info.unit, first.info.total, first.info.unit))
            } else {
                None
            };
            if let Some(what) = what {
                return Err(MergeError::OtherJob {
                    file: s.data.clone(),
                    job: s.info.job.clone(),
                    first: first.data.clone(),
                    first_job: first.info.job.clone(),
                    what,
                });
            }
        }
        shards.sort_by_key(|s| (s.info.start, s.info.end));
        check_coverage(&shards, first.info.total, &first.info.unit)?;
        for s in &shards {
            check_digest(s)?;
        }
        Ok(ShardSet { kind: first.sidecar.kind, total: first.info.total, unit: first.info.unit.clone(), shards })
    }
}

/// Shards sorted by range must tile `0..total`: an overlap (or the same shard twice) names the
/// two files; gaps are reported together, by range.
fn check_coverage(sorted: &[ShardFile], total: usize, unit: &str) -> Result<(), MergeError> {
    // The shard reaching furthest so far: an overlap is with it.
    let mut furthest: Option<&ShardFile> = None;
    let mut gaps = Vec::new();
    let mut cursor = 0;
    for s in sorted {
        if let Some(prev) = furthest.filter(|p| s.info.start < p.info.end) {
            let how = if (prev.info.start, prev.info.end) == (s.info.start, s.info.end) {
                "hold the same range (a duplicate shard)".to_string()
            } else {
                format!("overlap in {}..{}", s.info.start, prev.info.end.min(s.info.end))
            };
            return Err(MergeError::Overlap {
                file: prev.data.clone(),
                range: format!("{unit} {}", prev.range()),
                other: s.data.clone(),
                other_range: format!("{unit} {}", s.range()),
                how: format!("{how}: every {} must be in exactly one shard", singular(unit)),
            });
        }
        if s.info.start > cursor {
            gaps.push(format!("{cursor}..{}", s.info.start));
        }
        cursor = s.info.end;
        furthest = Some(s);
    }
    if cursor < total {
        gaps.push(format!("{cursor}..{total}"));
    }
    if gaps.is_empty() {
        return Ok(());
    }
    let covered: Vec<String> = sorted.iter().map(|s| s.range()).collect();
    Err(MergeError::Missing { unit: unit.to_string(), ranges: gaps.join(", "), total, covered: covered.join(", ") })
}

/// `vertices` → `vertex`, `pixels` → `pixel`: the unit of one row in a message.
fn singular(unit: &str) -> String {
    match unit {
        "vertices" => "vertex".into(),
        u => u.strip_suffix('s').unwrap_or(u).into(),
    }
}

/// The data file must still be the bytes whose digest the sidecar recorded; a dense `.npy`
/// shorter than its header promises is named truncated.
fn check_digest(s: &ShardFile) -> Result<(), MergeError> {
    let found = file_digest(&s.data)?;
    if found == s.info.content_hash {
        return Ok(());
    }
    let len = std::fs::metadata(&s.data).map_err(|e| formats::FormatError::io(&s.data, e))?.len();
    let why = match promised_npy_len(&s.data) {
        Some(promised) if len < promised => {
            format!("truncated: {len} bytes, its header promises {promised}")
        }
        _ => format!("its bytes ({len}) have digest {found}, not the {} its sidecar recorded", s.info.content_hash),
    };
    Err(MergeError::Damaged { file: s.data.clone(), why })
}

/// The length a `.npy` file's header promises (header + elements × 4 for float32), if the file
/// starts with a readable one.
fn promised_npy_len(path: &Path) -> Option<u64> {
    let mut file = std::fs::File::open(path).ok()?;
    let (header, header_len) = formats::npy::NpyHeader::read_from(path, &mut file).ok()?;
    let elements = header.element_count()? as u64;
    Some(header_len as u64 + elements.checked_mul(4)?)
}
