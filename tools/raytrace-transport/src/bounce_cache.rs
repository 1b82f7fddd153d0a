//! A transfer cache for the bounce rows (Ward, Rubinstein & Clear 1988, "A ray tracing
//! solution for diffuse interreflection"): the bounce row T_b of [`crate::bounce`] is smooth
//! over a Lambertian surface, so it is estimated with many paths at sparse *records* and
//! interpolated to every Lambertian receiver (camera hit or vertex) instead of paying
//! independent paths per row.
//!
//! A record i at x_i with unit normal n_i has a radius R_i, the harmonic mean distance of the
//! surfaces it sees (Ward's estimate of how fast its incident light can change, from
//! [`PROBE_RAYS`] stratified probe rays, clamped to `[r_min, r_max]` as Tabellion & Lamorlette
//! 2004 clamp theirs). Its error at a point (x, n) is Ward's
//!
//! ```text
//!     ε_i(x, n) = |x − x_i| / R_i + √(1 − n·n_i),
//! ```
//!
//! the record is valid there when ε_i < a (`--bounce-cache-error`) and it is not in front of x
//! (Ward's test (x − x_i)·(n + n_i)/2 ≥ −[`FRONT_TOLERANCE`]·R_i), and the interpolated row is
//! Σ w_i T_i / Σ w_i with w_i = 1 − ε_i/a (weights that fall to zero at the edge of validity,
//! so the interpolant is continuous where a record drops out; Ward's 1/ε peaks at each record
//! and would keep its noise there). A receiver that no record covers (a silhouette, a crease)
//! takes the per-point paths of [`crate::bounce`] as before; glossy receivers always do (their
//! bounce light is view-dependent).
//!
//! Determinism: records are placed by one sequential greedy pass over a fixed, coarse-to-fine
//! list of candidate points (pixel centres on 16-, 8-, 4-, 2-, 1-pixel grids, or every 64th,
//! 16th, 4th, then every vertex): a candidate whose summed weight is below [`COVERAGE`] becomes a
//! record. The pass traces only camera and probe rays (each candidate's probe stream is its
//! own), and depends on the whole job, never on a shard, the thread count or the schedule: every
//! shard repeats it, as the `--bounces auto` pilot. A record's row is computed on first use from
//! its own random stream `Rng::for_stream(seed ^ RECORD_STREAM, i)`, so its value does not depend
//! on which thread computes it or on which shard needs it, and a shard computes only the records
//! its outputs touch. Memory is bounded: at most `max_records` records (their sparse rows: an
//! escaping path adds to one column) are placed; past it, uncovered receivers take per-point
//! paths.

use crate::bounce::PathTracer;
use crate::integrate::{Counts, RayOrigins};
use crate::occluders::Occluders;
use glam::Vec3;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::OnceLock;
use trace::brdf::ShadingFrame;
use trace::sampling::{cosine_hemisphere, Rng, Strata};
use trace::SceneAccel;

/// What the bounce cache did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CacheStatistics {
    pub records: usize,
    pub records_computed: u64,
    pub placement_rays: u64,
    pub receivers_interpolated: u64,
    pub receivers_uncovered: u64,
    /// Paths per record (`--bounce-record-paths`, or the count `auto` chose).
    pub record_paths: usize,
}

/// Probe rays per record for its radius R_i (harmonic mean distance).
pub const PROBE_RAYS: usize = 64;

/// A candidate becomes a record when the weights of the records valid there sum to less than
/// this (a point exactly at a record has weight 1): records overlap, so that every receiver
/// averages several of them.
pub const COVERAGE: f32 = 1.5;

/// Ward's "in front" test: a record whose point lies more than this fraction of its radius in
/// front of the receiver's tangent plane sees light the receiver does not.
pub const FRONT_TOLERANCE: f32 = 0.05;

/// Record rows draw from `Rng::for_stream(seed ^ this, record)`.
const RECORD_STREAM: u64 = 0x7ec0_2d5a_11ce_b0b5;
/// Probe rays draw from `Rng::for_stream(seed ^ this, candidate)`.
const PROBE_STREAM: u64 = 0x9b0b_e5ca_c4e0_51d3;

/// The bounce-cache settings of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CacheSettings {
    /// Ward's accuracy a: records are valid where ε < a.
    pub error: f32,
    /// Radius clamp of the records.
    pub r_min: f32,
    pub r_max: f32,
    /// At most this many records.
    pub max_records: usize,
    pub seed: u64,
}

/// A point where a record may be placed: a Lambertian receiver in the placement order.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub position: Vec3,
    /// Unit shading normal.
    pub normal: Vec3,
    pub origins: RayOrigins,
}

/// A placed record: where it is and how far it reaches.
#[derive(Clone, Copy, Debug)]
pub struct Record {
    pub position: Vec3,
    pub normal: Vec3,
    pub radius: f32,
    pub origins: RayOrigins,
}

/// A record's bounce row, sparse: the columns with a non-zero entry and their `channels`
/// values each (1/P-scaled path throughputs, the receiver's albedo not applied).
#[derive(Clone, Debug, Default)]
pub struct RecordRow {
    pub columns: Vec<u32>,
    pub values: Vec<f32>,
}

/// The placed records and their lazily computed rows.
pub struct BounceCache {
    settings: CacheSettings,
    records: Vec<Record>,
    rows: Vec<OnceLock<RecordRow>>,
    grid: LevelGrid,
    /// Rays the placement traced (probes).
    pub placement_rays: u64,
    /// Paths per record.
    record_paths: usize,
    /// Records whose rows were computed, and receivers interpolated from records / left to
    /// per-point paths (sums over outputs: the same at any thread count).
    pub records_computed: AtomicU64,
    pub receivers_interpolated: AtomicU64,
    pub receivers_uncovered: AtomicU64,
}

impl BounceCache {
    /// Places records over `candidates` in their order (see the module docs).
    pub fn place(accel: &SceneAccel, settings: CacheSettings, candidates: &[(usize, Candidate)]) -> BounceCache {
        let mut cache = BounceCache {
            settings,
            records: Vec::new(),
            rows: Vec::new(),
            grid: LevelGrid::new(settings.error * settings.r_min),
            placement_rays: 0,
            record_paths: 1,
            records_computed: AtomicU64::new(0),
            receivers_interpolated: AtomicU64::new(0),
            receivers_uncovered: AtomicU64::new(0),
        };
        let mut found = Vec::new();
        for &(id, candidate) in candidates {
            if cache.records.len() >= settings.max_records {
                break;
            }
            if cache.lookup(candidate.position, candidate.normal, &mut found) >= COVERAGE {
                continue;
            }
            let radius = cache.probe_radius(accel, id, &candidate);
            let record =
                Record { position: candidate.position, normal: candidate.normal, radius, origins: candidate.origins };
            cache.grid.insert(cache.records.len() as u32, record.position, settings.error * radius);
            cache.records.push(record);
        }
        cache.rows = (0..cache.records.len()).map(|_| OnceLock::new()).collect();
        cache
    }

    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Paths per record (the strata of the tracer given to [`BounceCache::row`]).
    pub fn record_paths(&self) -> usize {
        self.record_paths
    }

    pub fn set_record_paths(&mut self, paths: usize) {
        self.record_paths = paths.max(1);
    }

    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The sidecar's account of the cache.
    pub fn statistics(&self) -> CacheStatistics {
        CacheStatistics {
            records: self.records.len(),
            records_computed: self.records_computed.load(Relaxed),
            placement_rays: self.placement_rays,
            receivers_interpolated: self.receivers_interpolated.load(Relaxed),
            receivers_uncovered: self.receivers_uncovered.load(Relaxed),
            record_paths: self.record_paths,
        }
    }

    /// Ward's harmonic mean distance of the surfaces a candidate sees, clamped.
    fn probe_radius(&mut self, accel: &SceneAccel, id: usize, candidate: &Candidate) -> f32 {
        let mut rng = Rng::for_stream(self.settings.seed ^ PROBE_STREAM, id as u64);
        let strata = Strata::for_count(PROBE_RAYS);
        let frame = ShadingFrame::new(candidate.normal);
        let mut inverse_sum = 0.0f64;
        for k in 0..PROBE_RAYS {
            let (u1, u2) = strata.sample(k, &mut rng);
            let dir = frame.to_world(cosine_hemisphere(u1, u2)).normalize();
            self.placement_rays += 1;
            if let Some(hit) = candidate.origins.intersect(accel, dir, f32::INFINITY) {
                inverse_sum += 1.0 / f64::from(hit.t.max(1e-12));
            }
        }
        let radius = if inverse_sum > 0.0 { (PROBE_RAYS as f64 / inverse_sum) as f32 } else { f32::INFINITY };
        radius.clamp(self.settings.r_min, self.settings.r_max)
    }

    /// The records valid at (x, n) with their weights w_i (unnormalised), in record order, into
    /// `found`; returns Σ w_i (0 when none is valid).
    pub fn lookup(&self, position: Vec3, normal: Vec3, found: &mut Vec<(u32, f32)>) -> f32 {
        found.clear();
        let a = self.settings.error;
        self.grid.visit(position, |i| {
            let r = &self.records[i as usize];
            let offset = position - r.position;
            if offset.dot(normal + r.normal) * 0.5 < -FRONT_TOLERANCE * r.radius {
                return;
            }
            let error = offset.length() / r.radius + (1.0 - normal.dot(r.normal)).max(0.0).sqrt();
            if error < a {
                found.push((i, 1.0 - error / a));
            }
        });
        // The grid visits its levels in turn: sort, so that sums run in record order.
        found.sort_unstable_by_key(|&(i, _)| i);
        found.iter().map(|&(_, w)| w).sum()
    }

    /// The row of record `i`, computed on first use with `tracer` (its strata: the record's
    /// paths) from the record's own stream; `occluders` bounds what its first rays can hit.
    pub fn row(
        &self,
        i: usize,
        tracer: &PathTracer<'_>,
        occluders: impl FnOnce(&Record) -> Occluders,
        counts: &mut Counts,
    ) -> &RecordRow {
        self.rows[i].get_or_init(|| {
            self.records_computed.fetch_add(1, Relaxed);
            let record = &self.records[i];
            let columns = tracer.basis.len();
            let channels = tracer.channels;
            let mut acc = vec![0.0f64; channels * columns];
            let mut sh_values =
                vec![0.0f64; if let formats::basis::Basis::Sh { order } = tracer.basis { order * order } else { 0 }];
            let mut rng = Rng::for_stream(self.settings.seed ^ RECORD_STREAM, i as u64);
            let occluders = occluders(record);
            let scale = [1.0 / tracer.strata.count() as f64; 3];
            tracer.point(record.normal, &record.origins, &occluders, &mut rng, scale, &mut acc, &mut sh_values, counts);
            let mut row = RecordRow::default();
            for j in 0..columns {
                if (0..channels).any(|c| acc[c * columns + j] != 0.0) {
                    row.columns.push(j as u32);
                    row.values.extend((0..channels).map(|c| acc[c * columns + j] as f32));
                }
            }
            row
        })
    }
}

/// Records by position on a hierarchy of uniform grids: a record whose validity radius is at
/// most half a level's cell lies in at most 8 cells of it, so a lookup visits one cell per
/// level. Level l has cells of `base · 2^l`.
struct LevelGrid {
    base: f32,
    cells: HashMap<(u8, [i32; 3]), Vec<u32>>,
    levels: u8,
}

impl LevelGrid {
    fn new(smallest_reach: f32) -> LevelGrid {
        LevelGrid { base: (2.0 * smallest_reach).max(f32::MIN_POSITIVE), cells: HashMap::new(), levels: 0 }
    }

    fn cell(position: Vec3, size: f32) -> [i32; 3] {
        (position / size).floor().as_ivec3().to_array()
    }

    fn insert(&mut self, id: u32, position: Vec3, reach: f32) {
        let mut level = 0u8;
        let mut size = self.base;
        while reach > 0.5 * size && level < 40 {
            level += 1;
            size *= 2.0;
        }
        self.levels = self.levels.max(level + 1);
        let lo = Self::cell(position - Vec3::splat(reach), size);
        let hi = Self::cell(position + Vec3::splat(reach), size);
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    self.cells.entry((level, [x, y, z])).or_default().push(id);
                }
            }
        }
    }

    fn visit(&self, position: Vec3, mut each: impl FnMut(u32)) {
        let mut size = self.base;
        for level in 0..self.levels {
            if let Some(ids) = self.cells.get(&(level, Self::cell(position, size))) {
                ids.iter().for_each(|&i| each(i));
            }
            size *= 2.0;
        }
    }
}

/// Paths per record for `--bounce-record-paths auto`: the path estimator's budget, `samples`
/// paths for each of `receivers` (camera samples on Lambertian surfaces, or vertices), shared
/// by the `records`, rounded down to a power of two (so that a record's first directions stay
/// on a square stratification) and within [[`MIN_AUTO_RECORD_PATHS`],
/// [`MAX_AUTO_RECORD_PATHS`]]. Interpolation and placement come on top, and receivers no record
/// covers keep their own paths; the records cost about what the paths did (the receivers are
/// counted at pixel centres, and a minimum applies where records are denser than receivers).
pub fn auto_record_paths(samples: usize, receivers: usize, records: usize) -> usize {
    let share = samples.saturating_mul(receivers) / records.max(1);
    let power = if share == 0 { 1 } else { 1usize << share.ilog2() };
    power.clamp(MIN_AUTO_RECORD_PATHS, MAX_AUTO_RECORD_PATHS)
}

/// `auto` gives a record at least this many paths (a 4 × 4 stratification).
pub const MIN_AUTO_RECORD_PATHS: usize = 16;

/// `auto` gives a record at most this many paths: past it, interpolation (not the records'
/// noise) sets the error.
pub const MAX_AUTO_RECORD_PATHS: usize = 16384;

/// The placement order of a `width` × `height` pixel grid: pixels on a 16-pixel lattice, then
/// those new on the 8-pixel one, …, then every pixel (row-major within each lattice).
pub fn pixel_order(width: usize, height: usize) -> Vec<usize> {
    let mut order = Vec::with_capacity(width * height);
    let mut step = 16usize;
    let mut previous: Option<usize> = None;
    loop {
        for y in (0..height).step_by(step) {
            for x in (0..width).step_by(step) {
                let seen = previous.is_some_and(|p| x % p == 0 && y % p == 0);
                if !seen {
                    order.push(y * width + x);
                }
            }
        }
        if step == 1 {
            break;
        }
        previous = Some(step);
        step /= 2;
    }
    order
}

/// The placement order of `count` vertices: every 64th, then the new of every 16th, 4th, all.
pub fn vertex_order(count: usize) -> Vec<usize> {
    let mut order = Vec::with_capacity(count);
    let steps = [64usize, 16, 4, 1];
    for (k, &step) in steps.iter().enumerate() {
        for v in (0..count).step_by(step) {
            if k == 0 || v % steps[k - 1] != 0 {
                order.push(v);
            }
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_record_paths_share_the_path_budget() {
        // 128 paths × 40 000 receivers over 2 000 records: 2 560 each, 2 048 as a power of two.
        assert_eq!(auto_record_paths(128, 40_000, 2_000), 2048);
        // A record per receiver: the receiver's own budget; records denser than receivers:
        // less, down to the minimum; never more than the cap.
        assert_eq!(auto_record_paths(128, 100, 100), 128);
        assert_eq!(auto_record_paths(128, 100, 400), 32);
        assert_eq!(auto_record_paths(128, 100, 10_000), MIN_AUTO_RECORD_PATHS);
        assert_eq!(auto_record_paths(128, 10_000_000, 10), MAX_AUTO_RECORD_PATHS);
        assert_eq!(auto_record_paths(1, 0, 0), MIN_AUTO_RECORD_PATHS);
    }

    #[test]
    fn placement_orders_visit_every_output_once() {
        for (w, h) in [(1, 1), (17, 5), (64, 48), (33, 33)] {
            let mut order = pixel_order(w, h);
            assert_eq!(order[0], 0);
            order.sort_unstable();
            assert_eq!(order, (0..w * h).collect::<Vec<_>>(), "{w}×{h}");
        }
        for n in [0, 1, 5, 64, 65, 1000] {
            let mut order = vertex_order(n);
            order.sort_unstable();
            assert_eq!(order, (0..n).collect::<Vec<_>>(), "{n} vertices");
        }
    }
}
