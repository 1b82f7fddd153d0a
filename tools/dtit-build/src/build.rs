//! The precompute: view samples, gather samples, and the two transfer matrices, each row
//! Haar-compressed as it is computed.
//!
//! - F (final gather, pixels × gathers): F[p, g] = 1/T Σ_{k<T} F(xₚₖ → patch g) · V, the mean
//!   over the pixel's first T view samples (`transfer_samples`, T ≤ S) of the visible form
//!   factor of gather g's patch ([`crate::kernel`]), receiver albedo excluded. A pixel's
//!   indirect radiance is ρₚ · Σ_g F[p, g] B_g, ρₚ the mean albedo of those T samples that
//!   hit. Indirect light is smooth where direct light has hard shadow edges, so the direct
//!   image gets all S samples per frame while each transfer row costs T · N rays once: T = 1
//!   is the default, T = S the exact box filter.
//! - K (one bounce, gathers × gathers, only for `bounces > 1`): K[g, h] the same kernel from
//!   gather h to gather g. One diffuse bounce maps gather radiance B to ρ_g ⊙ (K B), so with
//!   M = Σ_{k=1}^{B−1} (D_ρ K)ᵏ the indirect image is ρ ⊙ F (I + M) B_direct (Hašan et al.
//!   2006 §3, "multiple bounces"). M itself is RGB (the albedos are) and dense; relight applies
//!   it as that Neumann series of sparse products with the one-channel compressed K instead.
//!
//! Rows summing to more than 1 are scaled to sum 1 (see `cap_row_sum`). Both are computed
//! row by row (every ray cast: one segment per receiver–gather pair that
//! face each other), in parallel over rows on the current rayon pool, and compressed per row,
//! so memory is one dense row per thread plus the compressed matrices. Rows depend only on the
//! seed, never on the schedule: the result is the same at any thread count.

use crate::compress::{validate_keep, RowCompressor};
use crate::error::{DtitError, Result};
use crate::gathers::{self, FootprintRegion, Gathers};
use crate::kernel::accumulate_row;
use crate::shard::{DtitShard, JobRows};
use crate::strata::StrataOrder;
use crate::transfer_pick::{transfer_indices, TransferPick};
use formats::npz::CsrMatrix;
use formats::scene::{Camera, Scene};
use formats::schema::dtit::ViewShape;
use formats::sparse::{CsrBuilder, KeepRule, SparseRow};
use models::dtit::{trace_view, DtitModel, ViewSamples};
use rayon::prelude::*;
use std::ops::Range;
use std::time::Instant;
use trace::SceneAccel;

/// What to precompute.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// Index into `Scene::cameras`.
    pub camera: usize,
    pub width: usize,
    pub height: usize,
    /// View samples per pixel (a square number), all used for direct light.
    pub pixel_samples: usize,
    /// How many of each pixel's view samples (the first T) its transfer row averages.
    pub transfer_samples: usize,
    /// Which of a pixel's view samples are its T transfer samples ([`crate::transfer_pick`]).
    pub transfer_pick: TransferPick,
    /// Gather count N (a power of four).
    pub gathers: usize,
    /// Light bounces carried by the model: 1 = the final gather only, B > 1 adds B − 1 bounces
    /// between gathers.
    pub bounces: usize,
    pub keep: KeepRule,
    /// Footprint points per gather ([`crate::gathers::Gathers::footprint`]): M > 1 stores M
    /// points of each gather's stratum, over which relighting averages its direct light; 1
    /// stores none (the gather point alone, the model of Hašan et al.).
    pub footprint: usize,
    /// Where the footprint points lie: the whole stratum or the part of the gather's run it
    /// sees ([`crate::gathers::FootprintRegion`]).
    pub footprint_region: FootprintRegion,
    /// How the triangles are laid along the gathers' area line, whose stretches are the strata
    /// ([`crate::strata`]).
    pub strata: StrataOrder,
    pub seed: u64,
}

/// Most footprint points per gather: each is one shadow ray per gather, light and frame.
pub const MAX_FOOTPRINT: usize = 64;

impl BuildOptions {
    /// The rows of this job ([`crate::shard`]): F's pixel rows, then K's gather rows when
    /// `bounces` > 1.
    pub fn job_rows(&self) -> JobRows {
        JobRows::new(self.width * self.height, self.gathers, self.bounces)
    }

    /// Checks every parameter and that the scene has the camera and a punctual light.
    pub fn validate<'s>(&self, scene: &'s Scene) -> Result<&'s Camera> {
        gathers::square_side(self.gathers)?;
        validate_keep(self.keep)?;
        if self.footprint == 0 || self.footprint > MAX_FOOTPRINT {
            return Err(DtitError::option(
                "footprint",
                format!(
                    "{} footprint points: give 1 (the gather point alone) to {MAX_FOOTPRINT} per gather",
                    self.footprint
                ),
            ));
        }
        if self.bounces == 0 {
            return Err(DtitError::option(
                "bounces",
                "0 bounces: give at least 1 (1 = one indirect bounce, the final gather)",
            ));
        }
        if self.width == 0 || self.height == 0 {
            return Err(DtitError::option(
                "width",
                format!("image size {}x{}: width and height must be at least 1", self.width, self.height),
            ));
        }
        let strata = self.pixel_samples.isqrt();
        if self.pixel_samples == 0 || strata * strata != self.pixel_samples {
            return Err(DtitError::option(
                "pixel_samples",
                format!("{} pixel samples: must be a square number (1, 4, 9, 16, …)", self.pixel_samples),
            ));
        }
        if self.transfer_samples == 0 || self.transfer_samples > self.pixel_samples {
            return Err(DtitError::option(
                "transfer_samples",
                format!(
                    "{} transfer samples: must be in 1..={} (the pixel samples)",
                    self.transfer_samples, self.pixel_samples
                ),
            ));
        }
        if scene.lights.is_empty() {
            return Err(DtitError::NoLights(scene.source.clone()));
        }
        scene.cameras.get(self.camera).ok_or_else(|| DtitError::NoCamera {
            scene: scene.source.clone(),
            index: self.camera,
            count: scene.cameras.len(),
        })
    }

    /// Rows the precompute computes (pixels, plus gathers when bounces > 1): the progress total.
    pub fn total_rows(&self) -> usize {
        self.job_rows().total()
    }
}

/// What the precompute did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildStatistics {
    pub view_samples: usize,
    pub view_samples_hit: usize,
    /// Rays cast by the whole precompute (camera rays and visibility segments).
    pub rays: u64,
    pub gather_seconds: f64,
    pub final_gather_seconds: f64,
    pub bounce_seconds: f64,
    pub final_gather_nnz: usize,
    pub bounce_nnz: usize,
}

/// Rows per parallel batch: enough to keep every thread busy, few enough that the batch's
/// compressed rows are small.
const BATCH_ROWS: usize = 256;

/// Runs the precompute. `progress` is called (on the calling thread) with the number of rows
/// done so far, out of [`BuildOptions::total_rows`].
pub fn build(
    scene: &Scene,
    accel: &SceneAccel,
    options: &BuildOptions,
    progress: impl FnMut(usize),
) -> Result<(DtitModel, BuildStatistics)> {
    let (whole, stats) = build_rows(scene, accel, options, 0..options.total_rows(), progress)?;
    Ok((whole.into_model().expect("all the rows"), stats))
}

/// Computes rows `rows` of the job ([`crate::shard`]: F's pixel rows, then K's gather rows):
/// one shard. `progress` is called with the number of this shard's rows done so far. The
/// gathers and the view samples are placed and traced whole (deterministic per seed, and a
/// small part of the work); only the shard's pixels' samples and albedo are kept.
pub fn build_rows(
    scene: &Scene,
    accel: &SceneAccel,
    options: &BuildOptions,
    rows: Range<usize>,
    mut progress: impl FnMut(usize),
) -> Result<(DtitShard, BuildStatistics)> {
    let camera = options.validate(scene)?;
    let job = options.job_rows();
    if rows.start > rows.end || rows.end > job.total() {
        return Err(DtitError::option(
            "rows",
            format!("rows {}..{} of a job of {} rows (pixels, then gathers)", rows.start, rows.end, job.total()),
        ));
    }
    let rays_before = accel.rays_cast();
    let mut stats = BuildStatistics::default();

    let start = Instant::now();
    let gathers = gathers::place_on(scene, accel, options.gathers, options.seed, options.strata)?;
    let gather_footprint = gathers.footprint(scene, accel, options.footprint, options.seed, options.footprint_region);
    let view = trace_view(scene, accel, camera, options.width, options.height, options.pixel_samples, options.seed)?;
    stats.gather_seconds = start.elapsed().as_secs_f64();
    stats.view_samples = view.locations.len();
    stats.view_samples_hit = view.locations.iter().flatten().count();

    let (pixel_rows, gather_rows) = job.split(&rows);
    let start = Instant::now();
    let final_gather = final_gather_matrix(
        scene,
        accel,
        &view,
        pixel_rows.clone(),
        (options.transfer_samples, options.transfer_pick, options.seed),
        &gathers,
        options.keep,
        &mut progress,
    );
    stats.final_gather_seconds = start.elapsed().as_secs_f64();
    stats.final_gather_nnz = final_gather.nnz();

    let bounce = (options.bounces > 1).then(|| {
        let start = Instant::now();
        let done = pixel_rows.len();
        let k = bounce_matrix(accel, &gathers, gather_rows, options.keep, &mut |rows| progress(done + rows));
        stats.bounce_seconds = start.elapsed().as_secs_f64();
        stats.bounce_nnz = k.nnz();
        k
    });
    stats.rays = accel.rays_cast() - rays_before;

    let transfer = (options.transfer_samples, options.transfer_pick, options.seed);
    let pixel_albedo = pixel_albedo(scene, accel, &view, pixel_rows.clone(), transfer);
    let spp = view.samples_per_pixel;
    let shard = DtitShard {
        rows,
        total_rows: job.total(),
        scene_hash: scene.content_hash.clone(),
        view: ViewShape { width: view.width, height: view.height, samples_per_pixel: spp },
        view_locations: view.locations[pixel_rows.start * spp..pixel_rows.end * spp].to_vec(),
        pixel_albedo,
        gathers: gathers.stored(),
        gather_footprint,
        final_gather,
        bounce,
        bounces: options.bounces,
    };
    Ok((shard, stats))
}

/// A pixel's transfer samples: (T, how they are picked, the seed).
type TransferSamples = (usize, TransferPick, u64);

/// The locations of pixel p's transfer samples (those that hit something).
fn transfer_locations(
    view: &ViewSamples,
    p: usize,
    (t, pick, seed): TransferSamples,
) -> impl Iterator<Item = &models::dtit::SurfaceLocation> {
    let samples = view.pixel(p);
    transfer_indices(pick, seed, p, samples.len(), t).into_iter().filter_map(move |k| samples[k].as_ref())
}

/// Mean albedo of each pixel's transfer samples that hit something (zero where none does):
/// the albedo its transfer row is multiplied by.
fn pixel_albedo(
    scene: &Scene,
    accel: &SceneAccel,
    view: &ViewSamples,
    pixels: Range<usize>,
    transfer: TransferSamples,
) -> Vec<[f32; 3]> {
    pixels
        .into_par_iter()
        .map(|p| {
            let mut sum = [0.0f64; 3];
            let mut hits = 0usize;
            for location in transfer_locations(view, p, transfer) {
                let albedo = location.point(scene, accel).albedo;
                for c in 0..3 {
                    sum[c] += f64::from(albedo[c]);
                }
                hits += 1;
            }
            if hits == 0 {
                [0.0; 3]
            } else {
                sum.map(|s| (s / hits as f64) as f32)
            }
        })
        .collect()
}

/// F: one row per pixel of `pixels`, the mean over its first T samples of the kernel from
/// every gather.
#[allow(clippy::too_many_arguments)]
fn final_gather_matrix(
    scene: &Scene,
    accel: &SceneAccel,
    view: &ViewSamples,
    pixels: Range<usize>,
    transfer: TransferSamples,
    gathers: &Gathers,
    keep: KeepRule,
    progress: &mut dyn FnMut(usize),
) -> CsrMatrix {
    let weight = 1.0 / transfer.0 as f64;
    compressed_rows(pixels, gathers.len(), keep, progress, |p, row| {
        for location in transfer_locations(view, p, transfer) {
            let receiver = location.point(scene, accel);
            accumulate_row(accel, &receiver, gathers, weight, row);
        }
    })
}

/// K: one row per gather of `rows`, the kernel from every gather (its own stratum too, which
/// lights it only where the stratum spans a crease).
fn bounce_matrix(
    accel: &SceneAccel,
    gathers: &Gathers,
    rows: Range<usize>,
    keep: KeepRule,
    progress: &mut dyn FnMut(usize),
) -> CsrMatrix {
    compressed_rows(rows, gathers.len(), keep, progress, |g, row| {
        accumulate_row(accel, &gathers.points[g], gathers, 1.0, row);
    })
}

/// Scales a row of form factors down to sum 1 if it sums to more: a receiver sees at most its
/// hemisphere, and the kernel is exact in expectation, so a sum above 1 is sampling noise of
/// the far-field point form (gathers that land by chance on their strata's near sides). This
/// keeps every bounce energy-conserving (‖D_ρ K‖∞ ≤ max ρ < 1, so the bounce series
/// converges).
fn cap_row_sum(row: &mut [f64]) {
    let sum: f64 = row.iter().sum();
    if sum > 1.0 {
        row.iter_mut().for_each(|v| *v /= sum);
    }
}

/// Computes dense rows `rows` with `fill` (which adds into a zeroed row, given the row's
/// index), compresses each and appends them in order, batch by batch; `progress` gets the
/// count done.
fn compressed_rows(
    rows: Range<usize>,
    cols: usize,
    keep: KeepRule,
    progress: &mut dyn FnMut(usize),
    fill: impl Fn(usize, &mut [f64]) + Sync,
) -> CsrMatrix {
    let mut builder = CsrBuilder::new(cols);
    for first in rows.clone().step_by(BATCH_ROWS) {
        let last = (first + BATCH_ROWS).min(rows.end);
        let batch: Vec<SparseRow> = (first..last)
            .into_par_iter()
            .with_max_len(1)
            .map_init(
                || (RowCompressor::default(), vec![0.0f64; cols]),
                |(compressor, dense), r| {
                    dense.fill(0.0);
                    fill(r, dense);
                    cap_row_sum(dense);
                    compressor.compress(dense, keep)
                },
            )
            .collect();
        for row in batch {
            builder.push(row);
        }
        progress(last - rows.start);
    }
    builder.finish()
}
