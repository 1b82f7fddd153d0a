//! Rows of the transport matrix, produced in order in parallel chunks.

use crate::adaptive::TexelSampling;
use crate::bounce::{self, PathTracer};
use crate::bounce_cache::{self, BounceCache, CacheSettings, CacheStatistics, Candidate};
use crate::error::TransportError;
use crate::glossy::{self, GlossyPoint, Mis};
use crate::integrate::{Counts, Integrator, Projection, RayOrigins, Scratch};
use crate::occluders::{BoundsTree, Cone, Occluders, TexelConeTree};
use crate::spec::{BounceEstimator, Bounces, PixelSpec, RowSpec, TexelSamplingMode, TransportSpec};
use crate::texels::TexelTable;
use formats::basis::Basis;
use formats::npy::DenseMatrix;
use formats::scene::Scene;
use formats::sidecar::RowMeaning;
use glam::Vec3;
use rayon::prelude::*;
use rayon::ThreadPool;
use serde::Serialize;
use std::sync::atomic::Ordering::Relaxed;
use std::time::Instant;
use trace::accel::BoxHierarchy;
use trace::brdf::MaterialBrdf;
use trace::camera::{CameraRays, PixelStrata, PrimaryHit};
use trace::sampling::{Rng, Strata};
use trace::{SceneAccel, SurfacePoint};

/// A chunk holds about this many matrix entries (16 MiB of f32), within [`MIN_CHUNK_OUTPUTS`,
/// `MAX_CHUNK_OUTPUTS`] outputs: enough rows per chunk to keep every thread busy, few enough
/// that memory stays bounded whatever the matrix size.
const CHUNK_ENTRIES: usize = 4 << 20;
const MIN_CHUNK_OUTPUTS: usize = 64;
const MAX_CHUNK_OUTPUTS: usize = 1024;

/// What a run did, for the sidecar and the summary line.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Statistics {
    /// Outputs (vertices or pixels) and matrix rows (outputs × channels).
    pub outputs: usize,
    pub rows: usize,
    /// All rays cast: transport (visibility) rays, camera rays, bounce rays and the visibility
    /// rays of BRDF samples.
    pub rays_traced: u64,
    pub transport_rays: u64,
    pub camera_rays: u64,
    pub texels_below_horizon: u64,
    /// Adaptive texel sampling: texels whose visibility was mixed and got more rays.
    pub texels_refined: u64,
    /// Texel samples not cast because they were below the point's horizon.
    pub rays_skipped_below_horizon: u64,
    pub escaped_camera_samples: u64,
    /// Camera samples whose first hit is the back of a one-sided surface (black; the name is
    /// older than the rule, kept so that sidecars keep their keys).
    pub back_faces_passed: u64,
    /// Always 0 since camera rays stop at back faces (kept so that sidecars keep their keys).
    pub lost_camera_samples: u64,
    pub degenerate_normals: u64,
    /// Skip rule (b): visibility samples no geometry can occlude (no ray), and points with no
    /// potential occluder at all / with occluders in every direction.
    pub rays_skipped_unoccludable: u64,
    pub points_without_occluders: u64,
    pub points_occludable_everywhere: u64,
    /// Interreflection: bounces per path (chosen by the pilot for `--bounces auto`), paths,
    /// rays, first directions that provably escape (skip rule (d): no ray), points with nothing
    /// to bounce off, and the fraction of the energy each bounce carries (index 0: direct).
    pub bounces: usize,
    pub bounce_paths: u64,
    pub bounce_rays: u64,
    pub bounce_rays_skipped: u64,
    pub bounce_points_skipped: u64,
    pub bounce_energy_fractions: Vec<f64>,
    /// `--bounces auto`: outputs and rays of the pilot pass that chose the bounce count.
    pub pilot_outputs: usize,
    pub pilot_rays: u64,
    /// `--bounce-estimator cache` ([`crate::bounce_cache`]): records placed (by the whole job's
    /// placement pass), records whose rows this run computed, the probe rays of the placement,
    /// and Lambertian receivers interpolated from records / left to per-point paths.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounce_cache: Option<CacheStatistics>,
    /// Skip rule (c): rows per output (1 when grey or albedo-separable, 3 when colours mix).
    pub channels: usize,
    /// Skip rule 5, glossy work only for glossy materials: camera samples that hit a
    /// Lambertian / a glossy surface, texel samples integrated with the Lambertian integrand /
    /// with the BRDF, glossy hits that got BRDF (VNDF) samples, those samples and their
    /// visibility rays (and the ones that provably escape), and path vertices continued
    /// diffusely / by BRDF sampling.
    pub diffuse_hits: u64,
    pub glossy_hits: u64,
    pub diffuse_samples: u64,
    pub glossy_samples: u64,
    pub mis_hits: u64,
    pub brdf_samples: u64,
    pub brdf_rays: u64,
    pub brdf_rays_skipped: u64,
    pub diffuse_bounce_vertices: u64,
    pub glossy_bounce_vertices: u64,
    pub seconds: f64,
    pub threads: usize,
    pub rays_per_second: f64,
    pub rays_per_second_per_thread: f64,
}

impl Statistics {
    /// The statistics of `outputs` outputs of `plan`.
    fn new(
        counts: &Counts,
        plan: &Plan<'_>,
        outputs: usize,
        bounces: usize,
        seconds: f64,
        threads: usize,
    ) -> Statistics {
        let rows = outputs * plan.channels;
        let rays = counts.transport_rays + counts.camera_rays + counts.bounce_rays + counts.brdf_rays;
        let per_second = if seconds > 0.0 { rays as f64 / seconds } else { 0.0 };
        Statistics {
            outputs,
            rows,
            rays_traced: rays,
            transport_rays: counts.transport_rays,
            camera_rays: counts.camera_rays,
            texels_below_horizon: counts.texels_below_horizon,
            texels_refined: counts.texels_refined,
            rays_skipped_below_horizon: counts.samples_below_horizon,
            escaped_camera_samples: counts.escaped_camera_samples,
            back_faces_passed: counts.back_faces_passed,
            lost_camera_samples: counts.lost_camera_samples,
            degenerate_normals: counts.degenerate_normals,
            rays_skipped_unoccludable: counts.samples_unoccludable,
            points_without_occluders: counts.points_without_occluders,
            points_occludable_everywhere: counts.points_occludable_everywhere,
            bounces,
            bounce_paths: counts.bounce_paths,
            bounce_rays: counts.bounce_rays,
            bounce_rays_skipped: counts.bounce_rays_skipped,
            bounce_points_skipped: counts.bounce_points_skipped,
            bounce_energy_fractions: if bounces > 0 {
                bounce::energy_fractions(&counts.bounce_energy[..=bounces])
            } else {
                Vec::new()
            },
            pilot_outputs: 0,
            pilot_rays: 0,
            bounce_cache: None,
            channels: plan.channels,
            diffuse_hits: counts.diffuse_hits,
            glossy_hits: counts.glossy_hits,
            diffuse_samples: counts.diffuse_samples,
            glossy_samples: counts.glossy_samples,
            mis_hits: counts.mis_hits,
            brdf_samples: counts.brdf_samples,
            brdf_rays: counts.brdf_rays,
            brdf_rays_skipped: counts.brdf_rays_skipped,
            diffuse_bounce_vertices: counts.diffuse_bounce_vertices,
            glossy_bounce_vertices: counts.glossy_bounce_vertices,
            seconds,
            threads,
            rays_per_second: per_second,
            rays_per_second_per_thread: per_second / threads.max(1) as f64,
        }
    }
}

/// The bounds of the potential occluders behind the skip test (`occluders`), when the spec
/// skips unoccludable rays: the BVH's hierarchy over the scene, so a caller that builds the
/// BVH passes it on ([`Plan::with_skip_bounds`]).
pub struct SkipBounds(Option<BoundsTree>);

impl SkipBounds {
    /// Whether `spec` uses the skip test's bounds.
    pub fn needed(spec: &TransportSpec) -> bool {
        spec.skip_unoccludable && spec.shadowed
    }

    /// The bounds tree of `scene` if `spec` uses one, from a BVH hierarchy of its own (in
    /// parallel on the current rayon pool).
    pub fn new(scene: &Scene, spec: &TransportSpec) -> SkipBounds {
        SkipBounds(SkipBounds::needed(spec).then(|| BoundsTree::new(scene)))
    }

    /// The bounds tree of `scene` if `spec` uses one, over `hierarchy`
    /// ([`SceneAccel::build_with_hierarchy`] over the same scene).
    pub fn from_hierarchy(scene: &Scene, spec: &TransportSpec, hierarchy: BoxHierarchy) -> SkipBounds {
        SkipBounds(SkipBounds::needed(spec).then(|| BoundsTree::from_hierarchy(scene, hierarchy)))
    }
}

/// A validated request bound to its scene: the matrix shape and everything precomputed once
/// (texel tables, sample patterns).
pub struct Plan<'s> {
    scene: &'s Scene,
    accel: &'s SceneAccel,
    spec: TransportSpec,
    /// Bounds of the potential occluders, when skipping is on.
    bounds: Option<BoundsTree>,
    table: TexelTable,
    /// `table`'s texel cones as a quadtree (the per-face skip test).
    cone_tree: TexelConeTree,
    texel_strata: Strata,
    pixel_strata: Option<Strata>,
    /// The BRDF-sample technique of glossy camera hits, for those that use it.
    mis: Mis,
    channels: usize,
    outputs: usize,
}

impl<'s> Plan<'s> {
    /// Validates `spec` against `scene` and prepares the run on `accel` (built from `scene`).
    ///
    /// Channels (skip rule (c)): one row per output while the transport is albedo-separable
    /// and grey — vertex rows without bounces (relight applies the albedo), or every albedo
    /// grey — and three only when colours mix: pixel rows of a coloured scene, or vertex rows
    /// whose bounce light comes off a coloured surface somewhere.
    pub fn new(scene: &'s Scene, accel: &'s SceneAccel, spec: TransportSpec) -> Result<Plan<'s>, TransportError> {
        spec.validate(scene)?;
        let bounds = SkipBounds::new(scene, &spec);
        Plan::with_skip_bounds(scene, accel, spec, bounds)
    }

    /// [`Plan::new`] with the skip test's bounds already built (by [`SkipBounds::new`] for the
    /// same scene and spec).
    pub fn with_skip_bounds(
        scene: &'s Scene,
        accel: &'s SceneAccel,
        spec: TransportSpec,
        SkipBounds(bounds): SkipBounds,
    ) -> Result<Plan<'s>, TransportError> {
        spec.validate(scene)?;
        assert_eq!(bounds.is_some(), SkipBounds::needed(&spec), "the skip bounds were built for another spec");
        let coloured = if scene.albedo_is_grey() { 1 } else { 3 };
        let (outputs, channels, pixel_strata) = match spec.rows {
            RowSpec::Vertices => {
                let bounces = spec.bounces != Bounces::Fixed(0);
                let channels =
                    if bounces && coloured == 3 && vertices_can_interreflect(scene, bounds.as_ref()) { 3 } else { 1 };
                (scene.positions.len(), channels, None)
            }
            RowSpec::Pixels(p) => (p.width * p.height, coloured, Some(Strata::for_count(p.pixel_samples))),
        };
        let table = TexelTable::new(spec.integration_resolution());
        Ok(Plan {
            scene,
            accel,
            bounds,
            spec,
            cone_tree: TexelConeTree::new(&table),
            table,
            texel_strata: Strata::for_count(spec.texel_samples),
            pixel_strata,
            mis: Mis::new(&spec.glossy, spec.integration_resolution(), spec.first_pass_texel_samples()),
            channels,
            outputs,
        })
    }

    pub fn spec(&self) -> &TransportSpec {
        &self.spec
    }
    /// Vertices or pixels.
    pub fn outputs(&self) -> usize {
        self.outputs
    }
    /// 1 (vertex rows, or a scene whose albedos are all grey) or 3 (RGB pixel rows).
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// Whether the rows include the albedo (pixel rows) or leave it to relight (vertex rows:
    /// the albedo of the vertex itself is factored out, the albedos of the surfaces its bounce
    /// light came from are in the rows).
    pub fn albedo_applied(&self) -> bool {
        matches!(self.spec.rows, RowSpec::Pixels(_))
    }
    /// Matrix shape: (outputs × channels, basis columns).
    pub fn shape(&self) -> [usize; 2] {
        [self.outputs * self.channels, self.spec.basis.len()]
    }
    pub fn row_meaning(&self) -> RowMeaning {
        match self.spec.rows {
            RowSpec::Vertices => RowMeaning::Vertices { count: self.outputs },
            RowSpec::Pixels(p) => RowMeaning::Pixels {
                width: p.width,
                height: p.height,
                camera: p.camera,
                pixel_samples: p.pixel_samples,
            },
        }
    }
    /// The nx × ny stratification of a texel's samples.
    pub fn texel_strata(&self) -> Strata {
        self.texel_strata
    }
    /// The nx × ny stratification of a pixel's camera samples.
    pub fn pixel_strata(&self) -> Option<Strata> {
        self.pixel_strata
    }
    /// Outputs computed in parallel before they are handed to the sink.
    pub fn chunk_outputs(&self) -> usize {
        let row_entries = self.channels * self.spec.basis.len();
        (CHUNK_ENTRIES / row_entries).clamp(MIN_CHUNK_OUTPUTS, MAX_CHUNK_OUTPUTS)
    }

    fn projection(&self) -> Projection {
        match self.spec.basis {
            Basis::Sh { order } => Projection::Sh { order },
            _ => Projection::Texels,
        }
    }

    /// Computes every row in order on `pool`, handing chunks of whole rows (row-major, a
    /// multiple of the column count) to `sink` and the number of outputs done so far to
    /// `progress`. Stops at the first sink error. For `--bounces auto` a pilot pass over every
    /// [`PILOT_STRIDE`]-th output first measures the energy per bounce.
    pub fn compute<E>(
        &self,
        pool: &ThreadPool,
        sink: impl FnMut(&[f32]) -> Result<(), E>,
        progress: impl FnMut(usize),
    ) -> Result<Statistics, E> {
        self.compute_outputs(pool, 0..self.outputs, sink, progress)
    }

    /// [`Plan::compute`] for outputs `range` only (a shard, `formats::shard`): their rows, in
    /// order, are the bytes the whole run writes for them. Output o's values depend on o alone
    /// (its own random streams, `Rng::for_stream(seed, o)`); what depends on the set of outputs
    /// is kept global: the `--bounces auto` pilot still runs over every [`PILOT_STRIDE`]-th
    /// output of the whole job (so every shard chooses the same bounce count), the bounce cache's
    /// records are placed over the whole job (each record's row from its own stream, computed
    /// only where the range uses it: [`crate::bounce_cache`]), and the channel
    /// count and skip structures come from the whole scene ([`Plan::new`]). Chunks start at
    /// `range.start`; chunking does not change a row. `progress` counts outputs of the range.
    ///
    /// Panics if `range` reaches past [`Plan::outputs`] (callers resolve it against it).
    pub fn compute_outputs<E>(
        &self,
        pool: &ThreadPool,
        range: std::ops::Range<usize>,
        mut sink: impl FnMut(&[f32]) -> Result<(), E>,
        mut progress: impl FnMut(usize),
    ) -> Result<Statistics, E> {
        assert!(range.start <= range.end && range.end <= self.outputs, "outputs {range:?} of {}", self.outputs);
        let start = Instant::now();
        let (bounces, pilot) = match self.spec.bounces {
            Bounces::Fixed(n) => (n, None),
            Bounces::Auto { tolerance } => {
                let outputs: Vec<usize> = (0..self.outputs).step_by(PILOT_STRIDE).collect();
                let counts = self.pass(pool, Bounces::MAX, None, &outputs, &mut []);
                (bounce::choose_bounces(&counts.bounce_energy, tolerance), Some((outputs.len(), counts)))
            }
        };
        let cache = match self.spec.bounce_estimator {
            BounceEstimator::Cache(_) if bounces > 0 => Some(self.place_records(pool)),
            _ => None,
        };
        let row_entries = self.channels * self.spec.basis.len();
        let chunk_outputs = self.chunk_outputs().min(range.len().max(1));
        let mut buffer = vec![0.0f32; chunk_outputs * row_entries];
        let mut totals = Counts::default();
        for first in range.clone().step_by(chunk_outputs) {
            let count = chunk_outputs.min(range.end - first);
            let chunk = &mut buffer[..count * row_entries];
            let outputs: Vec<usize> = (first..first + count).collect();
            totals = totals + self.pass(pool, bounces, cache.as_ref(), &outputs, chunk);
            sink(chunk)?;
            progress(first + count - range.start);
        }
        let seconds = start.elapsed().as_secs_f64();
        let mut stats = Statistics::new(&totals, self, range.len(), bounces, seconds, pool.current_num_threads());
        if let Some((outputs, counts)) = pilot {
            stats.pilot_outputs = outputs;
            stats.pilot_rays = counts.camera_rays + counts.transport_rays + counts.bounce_rays + counts.brdf_rays;
        }
        if let Some(cache) = &cache {
            stats.bounce_cache = Some(cache.statistics());
        }
        Ok(stats)
    }

    /// Computes `outputs` in parallel into `rows` (their rows in order; empty for a pilot
    /// pass, which runs only the camera rays and the bounce paths, for their energy).
    fn pass(
        &self,
        pool: &ThreadPool,
        bounces: usize,
        cache: Option<&BounceCache>,
        outputs: &[usize],
        rows: &mut [f32],
    ) -> Counts {
        let projection = self.projection();
        let integrator = Integrator {
            accel: self.accel,
            table: &self.table,
            cone_tree: &self.cone_tree,
            sampling: match self.spec.texel_sampling {
                TexelSamplingMode::Fixed => TexelSampling::Fixed(self.texel_strata),
                TexelSamplingMode::Adaptive => TexelSampling::Adaptive { refine: self.texel_strata },
            },
            shadowed: self.spec.shadowed,
            projection,
        };
        let paths = PathTracer {
            scene: self.scene,
            accel: self.accel,
            basis: self.spec.basis,
            max_bounces: bounces,
            strata: Strata::for_count(self.spec.bounce_samples),
            channels: self.channels,
        };
        let record_paths = cache.map_or(1, BounceCache::record_paths);
        let record_tracer = PathTracer { strata: Strata::for_count(record_paths), ..paths };
        let run = Run {
            integrator: &integrator,
            paths: (bounces > 0).then_some(&paths),
            direct: !rows.is_empty(),
            cache: cache.filter(|_| !rows.is_empty()).map(|c| (c, &record_tracer)),
        };
        let row_entries = self.channels * self.spec.basis.len();
        let scratch = || OutputScratch::new(&self.table, projection, self.spec.texel_samples, row_entries);
        // The counts are summed per fixed chunk of outputs and then chunk by chunk in output
        // order, never in the shape of rayon's work splitting: the f64 energies (and the
        // bounce count `--bounces auto` derives from them) are the same bits at any thread count.
        let per_chunk: Vec<Counts> = pool.install(|| {
            if rows.is_empty() {
                outputs
                    .par_chunks(COUNT_CHUNK)
                    .map_init(scratch, |scratch, chunk| {
                        let mut discard = vec![0.0f32; row_entries];
                        chunk
                            .iter()
                            .fold(Counts::default(), |sum, &o| sum + self.output(&run, o, &mut discard, scratch))
                    })
                    .collect()
            } else {
                rows.par_chunks_mut(row_entries * COUNT_CHUNK)
                    .zip(outputs.par_chunks(COUNT_CHUNK))
                    .map_init(scratch, |scratch, (out, chunk)| {
                        out.chunks_mut(row_entries)
                            .zip(chunk)
                            .fold(Counts::default(), |sum, (row, &o)| sum + self.output(&run, o, row, scratch))
                    })
                    .collect()
            }
        });
        per_chunk.into_iter().fold(Counts::default(), |sum, c| sum + c)
    }

    /// The potential occluders of a point's front-side rays (everything when skipping is off).
    fn occluders(&self, x: Vec3, m: Vec3, front: Vec3, counts: &mut Counts, cones: Vec<Cone>) -> Occluders {
        let Some(tree) = &self.bounds else {
            return Occluders::Everywhere;
        };
        let found = tree.occluders(x, m, front, cones);
        match found {
            Occluders::Nothing => counts.points_without_occluders += 1,
            Occluders::Everywhere => counts.points_occludable_everywhere += 1,
            Occluders::Cones(_) => {}
        }
        found
    }

    /// Fills the `channels` rows of output `index`.
    fn output(&self, run: &Run<'_>, index: usize, out: &mut [f32], scratch: &mut OutputScratch) -> Counts {
        let mut counts = Counts::default();
        let mut rng = Rng::for_stream(self.spec.seed, index as u64);
        let mut bounce_rng = Rng::for_stream(self.spec.seed ^ BOUNCE_STREAM, index as u64);
        let mut brdf_rng = Rng::for_stream(self.spec.seed ^ BRDF_STREAM, index as u64);
        scratch.accumulator.fill(0.0);
        scratch.integral.start_output(self.spec.seed, index);
        match self.spec.rows {
            RowSpec::Vertices => match unit_normal(self.scene.normals[index]) {
                Some(normal) => {
                    let origins = RayOrigins::at_vertex(index, self.scene.positions[index], normal);
                    let cones = std::mem::take(&mut scratch.cones);
                    let occluders =
                        self.occluders(self.scene.positions[index], normal, origins.front, &mut counts, cones);
                    self.point(
                        run,
                        self.scene.positions[index],
                        normal,
                        &origins,
                        &occluders,
                        [1.0; 3],
                        &mut rng,
                        &mut bounce_rng,
                        scratch,
                        &mut counts,
                    );
                    if let Occluders::Cones(cones) = occluders {
                        scratch.cones = cones;
                    }
                }
                None => counts.degenerate_normals += 1,
            },
            RowSpec::Pixels(pixel) => {
                let mut streams = Streams { texels: &mut rng, bounces: &mut bounce_rng, brdf: &mut brdf_rng };
                self.pixel(run, &pixel, index, &mut streams, scratch, &mut counts);
            }
        }
        if let Some((cache, tracer)) = run.cache {
            self.add_records(cache, tracer, scratch, &mut counts);
        }
        for (o, a) in out.iter_mut().zip(&scratch.accumulator) {
            *o = *a as f32;
        }
        counts
    }

    /// Adds one point's direct and bounce rows, times `weight[c]` per channel, to
    /// `scratch.accumulator` (channel-major: entry c·columns + j).
    #[allow(clippy::too_many_arguments)]
    fn point(
        &self,
        run: &Run<'_>,
        position: Vec3,
        normal: Vec3,
        origins: &RayOrigins,
        occluders: &Occluders,
        weight: [f64; 3],
        rng: &mut Rng,
        bounce_rng: &mut Rng,
        scratch: &mut OutputScratch,
        counts: &mut Counts,
    ) {
        let columns = self.spec.basis.len();
        let channels = self.channels;
        let OutputScratch { integral, accumulator, found, records, .. } = scratch;
        if run.direct {
            run.integrator.point(normal, origins, occluders, rng, integral, counts, |column, value| {
                for c in 0..channels {
                    accumulator[c * columns + column] += value * weight[c];
                }
            });
        }
        if let Some(paths) = run.paths {
            if *occluders == Occluders::Nothing {
                counts.bounce_points_skipped += 1;
            }
            if let Some((cache, _)) = run.cache {
                let total = cache.lookup(position, normal, found);
                if total > 0.0 {
                    // Ward's interpolation: Σ w_i T_i / Σ w_i, the records' rows added once per
                    // output by [`Plan::add_records`].
                    cache.receivers_interpolated.fetch_add(1, Relaxed);
                    for &(i, w) in found.iter() {
                        let share = f64::from(w) / f64::from(total);
                        records.push((i, weight.map(|x| x * share)));
                    }
                    return;
                }
                cache.receivers_uncovered.fetch_add(1, Relaxed);
            }
            let scale = weight.map(|w| w / paths.strata.count() as f64);
            paths.point(normal, origins, occluders, bounce_rng, scale, accumulator, &mut integral.sh_values, counts);
        }
    }

    /// Places the bounce cache's records over the whole job ([`crate::bounce_cache`]): the
    /// candidates (pixel centres' Lambertian front hits, or vertices) are found in parallel,
    /// then placed in their fixed order on one thread.
    fn place_records(&self, pool: &ThreadPool) -> BounceCache {
        let BounceEstimator::Cache(spec) = self.spec.bounce_estimator else {
            unreachable!("records are placed for the cache estimator only");
        };
        let order = match self.spec.rows {
            RowSpec::Vertices => bounce_cache::vertex_order(self.outputs),
            RowSpec::Pixels(p) => bounce_cache::pixel_order(p.width, p.height),
        };
        let candidates: Vec<(usize, Candidate)> =
            pool.install(|| order.par_iter().filter_map(|&o| self.candidate(o).map(|c| (o, c))).collect());
        let diagonal = self.scene.extent().max(f32::MIN_POSITIVE);
        let columns = self.spec.basis.len().min(spec.record_paths.unwrap_or(usize::MAX));
        let record_bytes = columns * (4 + 4 * self.channels) + 128;
        let settings = CacheSettings {
            error: spec.error as f32,
            r_min: diagonal * CACHE_R_MIN,
            r_max: diagonal * CACHE_R_MAX,
            max_records: (CACHE_BYTES / record_bytes).max(1),
            seed: self.spec.seed,
        };
        let receivers_per_candidate = match self.spec.rows {
            RowSpec::Vertices => 1,
            RowSpec::Pixels(p) => p.pixel_samples,
        };
        let mut cache = BounceCache::place(self.accel, settings, &candidates);
        cache.set_record_paths(spec.record_paths.unwrap_or_else(|| {
            bounce_cache::auto_record_paths(
                self.spec.bounce_samples,
                candidates.len() * receivers_per_candidate,
                cache.len(),
            )
        }));
        cache
    }

    /// Output `o`'s candidate for a cache record: the Lambertian front hit of its pixel's
    /// centre ray, or the vertex.
    fn candidate(&self, o: usize) -> Option<Candidate> {
        match self.spec.rows {
            RowSpec::Vertices => {
                let normal = unit_normal(self.scene.normals[o])?;
                let position = self.scene.positions[o];
                Some(Candidate { position, normal, origins: RayOrigins::at_vertex(o, position, normal) })
            }
            RowSpec::Pixels(p) => {
                let rays = CameraRays::new(&self.scene.cameras[p.camera], p.width, p.height);
                let (x, y) = rays.pixel(o);
                let PrimaryHit::Front(seen) =
                    rays.first_hit(self.scene, self.accel, rays.direction(x, y, 0.5, 0.5).as_vec3())
                else {
                    return None;
                };
                let surface = seen.surface;
                let normal = unit_normal(surface.shading_normal)?;
                if !matches!(MaterialBrdf::at(self.scene, &surface), MaterialBrdf::Lambert(_)) {
                    return None;
                }
                let origins = RayOrigins::new(surface.geometric_normal, |d| surface.ray_origin(d));
                Some(Candidate { position: surface.position, normal, origins })
            }
        }
    }

    /// Adds the bounce-cache records an output's receivers interpolated (each record once, in
    /// record order, its factors summed over the output's receivers) to its accumulator.
    fn add_records(
        &self,
        cache: &BounceCache,
        tracer: &PathTracer<'_>,
        scratch: &mut OutputScratch,
        counts: &mut Counts,
    ) {
        let OutputScratch { records, accumulator, .. } = scratch;
        if records.is_empty() {
            return;
        }
        records.sort_by_key(|&(i, _)| i);
        let columns = self.spec.basis.len();
        let channels = self.channels;
        let mut k = 0;
        while k < records.len() {
            let i = records[k].0;
            let mut factor = [0.0f64; 3];
            while k < records.len() && records[k].0 == i {
                for c in 0..3 {
                    factor[c] += records[k].1[c];
                }
                k += 1;
            }
            let row = cache.row(
                i as usize,
                tracer,
                |r| self.occluders(r.position, r.origins.normal, r.origins.front, &mut Counts::default(), Vec::new()),
                counts,
            );
            for (&j, values) in row.columns.iter().zip(row.values.chunks_exact(channels)) {
                for c in 0..channels {
                    accumulator[c * columns + j as usize] += factor[c] * f64::from(values[c]);
                }
            }
        }
        records.clear();
    }

    /// Accumulates the average over the pixel's jittered camera samples into
    /// `scratch.accumulator` (channel-major: entry c·columns + j).
    #[allow(clippy::too_many_arguments)]
    fn pixel(
        &self,
        run: &Run<'_>,
        spec: &PixelSpec,
        index: usize,
        streams: &mut Streams<'_>,
        scratch: &mut OutputScratch,
        counts: &mut Counts,
    ) {
        let rays = CameraRays::new(&self.scene.cameras[spec.camera], spec.width, spec.height);
        let strata = PixelStrata::Grid(self.pixel_strata.expect("pixel rows have a pixel stratification"));
        let columns = self.spec.basis.len();
        let inv_samples = 1.0 / strata.count() as f64;
        let (x, y) = rays.pixel(index);
        for k in 0..strata.count() {
            let dir_world = rays.sample_direction(x, y, k, &strata, streams.texels);
            let dir = dir_world.as_vec3();
            counts.camera_rays += 1;
            match rays.first_hit(self.scene, self.accel, dir) {
                PrimaryHit::Escaped => {
                    counts.escaped_camera_samples += 1;
                    if run.direct {
                        self.add_escape(
                            dir_world,
                            inv_samples,
                            columns,
                            &mut scratch.integral,
                            &mut scratch.accumulator,
                        );
                    }
                }
                // One-sided surface seen from behind: black, and it hides what lies behind it.
                PrimaryHit::Back(_) => counts.back_faces_passed += 1,
                PrimaryHit::Front(seen) => {
                    self.camera_hit(run, &seen.surface, dir, inv_samples, streams, scratch, counts)
                }
            }
        }
    }

    /// Adds what a camera sample sees at the front of a surface: the diffuse rows (times the
    /// albedo) or the glossy view-dependent ones, each times `weight` (1 / camera samples).
    #[allow(clippy::too_many_arguments)]
    fn camera_hit(
        &self,
        run: &Run<'_>,
        surface: &SurfacePoint,
        dir: Vec3,
        weight: f64,
        streams: &mut Streams<'_>,
        scratch: &mut OutputScratch,
        counts: &mut Counts,
    ) {
        let ng = surface.geometric_normal;
        let Some(normal) = unit_normal(surface.shading_normal) else {
            counts.degenerate_normals += 1;
            return;
        };
        let origins = RayOrigins::new(ng, |d| surface.ray_origin(d));
        let cones = std::mem::take(&mut scratch.cones);
        let occluders = self.occluders(surface.position, ng, origins.front, counts, cones);
        match MaterialBrdf::at(self.scene, surface) {
            MaterialBrdf::Lambert(lambert) => {
                // Skip rule 5: the diffuse path, no BRDF evaluation or sample.
                counts.diffuse_hits += 1;
                let weight = lambert.albedo.map(|a| a as f64 * weight);
                let (rng, bounce_rng) = (&mut *streams.texels, &mut *streams.bounces);
                self.point(
                    run,
                    surface.position,
                    normal,
                    &origins,
                    &occluders,
                    weight,
                    rng,
                    bounce_rng,
                    scratch,
                    counts,
                );
            }
            MaterialBrdf::Pbr(brdf) => {
                counts.glossy_hits += 1;
                let hit = GlossyHit { brdf, normal, wo: -dir, origins: &origins, occluders: &occluders };
                self.glossy_point(run, &hit, weight, streams, scratch, counts);
            }
        }
        if let Occluders::Cones(cones) = occluders {
            scratch.cones = cones;
        }
    }

    /// Adds a glossy camera hit's view-dependent direct row (texel strata, plus BRDF samples
    /// by MIS where the lobe is sharp: [`crate::glossy`]) and its bounce row, times
    /// `weight` (1 / camera samples: the albedo is inside the BRDF), to `scratch.accumulator`.
    fn glossy_point(
        &self,
        run: &Run<'_>,
        hit: &GlossyHit<'_>,
        weight: f64,
        streams: &mut Streams<'_>,
        scratch: &mut OutputScratch,
        counts: &mut Counts,
    ) {
        let columns = self.spec.basis.len();
        let channels = self.channels;
        let brdf_samples = glossy::use_brdf_samples(
            &self.spec.glossy,
            hit.brdf.lobe(),
            self.spec.integration_resolution(),
            self.spec.first_pass_texel_samples(),
            self.projection(),
        );
        let point = GlossyPoint::new(hit.brdf, hit.normal, hit.wo, brdf_samples.then_some(self.mis));
        let OutputScratch { integral, accumulator, .. } = scratch;
        if run.direct {
            let mut add = |column: usize, value: [f64; 3]| {
                for c in 0..channels {
                    accumulator[c * columns + column] += value[c] * weight;
                }
            };
            run.integrator.point_with(
                &point,
                hit.normal,
                hit.origins,
                hit.occluders,
                streams.texels,
                integral,
                counts,
                &mut add,
            );
            if point.uses_brdf_samples() {
                counts.mis_hits += 1;
                run.integrator.brdf_samples(
                    &point,
                    hit.origins,
                    hit.occluders,
                    streams.brdf,
                    integral,
                    counts,
                    &mut add,
                );
            }
        }
        if let Some(paths) = run.paths {
            if *hit.occluders == Occluders::Nothing {
                counts.bounce_points_skipped += 1;
            }
            let scale = [weight / paths.strata.count() as f64; 3];
            paths.glossy_point(
                &hit.brdf,
                hit.normal,
                hit.wo,
                hit.origins,
                hit.occluders,
                streams.bounces,
                scale,
                accumulator,
                &mut integral.sh_values,
                counts,
            );
        }
    }

    /// A camera sample that escapes sees the environment directly: radiance L(dir), i.e. a one
    /// in the texel of `dir` or Y_i(dir), in every channel (the environment is not scaled by
    /// any albedo).
    fn add_escape(
        &self,
        dir: glam::DVec3,
        weight: f64,
        columns: usize,
        integral: &mut Scratch,
        accumulator: &mut [f64],
    ) {
        match self.spec.basis {
            Basis::Sh { order } => {
                formats::sh::eval(order, dir, &mut integral.sh_values);
                for row in accumulator.chunks_exact_mut(columns) {
                    for (a, y) in row.iter_mut().zip(&integral.sh_values) {
                        *a += weight * y;
                    }
                }
            }
            Basis::Cube { resolution } | Basis::Haar { resolution } => {
                let texel = formats::cubemap::direction_to_texel(dir, resolution).index(resolution);
                for row in accumulator.chunks_exact_mut(columns) {
                    row[texel] += weight;
                }
            }
        }
    }
}

/// Bounce paths draw from their own stream per output, `Rng::for_stream(seed ^ this, output)`,
/// so that the direct part of a row is the same with and without bounces.
const BOUNCE_STREAM: u64 = 0xb0c3_5eed_0f1e_c7ed;

/// BRDF samples at glossy hits draw from `Rng::for_stream(seed ^ this, output)`: the texel
/// samples of a glossy row are the same with and without them.
const BRDF_STREAM: u64 = 0x6c05_5b7d_f0a1_3e29;

/// The random streams of one output.
struct Streams<'r> {
    /// Camera jitter and texel samples.
    texels: &'r mut Rng,
    bounces: &'r mut Rng,
    brdf: &'r mut Rng,
}

/// A camera sample's hit on a glossy surface.
struct GlossyHit<'h> {
    brdf: trace::brdf::PbrBrdf,
    /// Unit shading normal.
    normal: Vec3,
    /// Unit direction towards the camera.
    wo: Vec3,
    origins: &'h RayOrigins,
    occluders: &'h Occluders,
}

/// The bounce cache's record radii are clamped to these fractions of the scene's diagonal.
const CACHE_R_MIN: f32 = 1.0 / 256.0;
const CACHE_R_MAX: f32 = 1.0 / 8.0;
/// The bounce cache holds at most this many bytes of record rows.
pub const CACHE_BYTES: usize = 1 << 30;

/// `--bounces auto` estimates the energy per bounce on every this-many-th output.
pub const PILOT_STRIDE: usize = 16;

/// Outputs whose counts are summed together before the chunks are summed in order
/// (`Plan::pass`): small enough to balance two threads on a 16² image, large enough
/// that the per-chunk sums cost nothing.
const COUNT_CHUNK: usize = 16;

/// What one pass computes.
struct Run<'a> {
    integrator: &'a Integrator<'a>,
    paths: Option<&'a PathTracer<'a>>,
    /// The bounce cache and the tracer of its records' paths (`--bounce-estimator cache`).
    cache: Option<(&'a BounceCache, &'a PathTracer<'a>)>,
    /// `false` for the pilot: no direct integral, no escape columns.
    direct: bool,
}

/// Per-thread buffers of one output.
struct OutputScratch {
    integral: Scratch,
    /// f64 sums of an output's rows, channel-major.
    accumulator: Vec<f64>,
    /// Potential-occluder cones of the current point (kept to reuse the allocation).
    cones: Vec<Cone>,
    /// Bounce-cache records valid at the current receiver, with their weights.
    found: Vec<(u32, f32)>,
    /// The records an output's receivers interpolate, with their per-channel factors.
    records: Vec<(u32, [f64; 3])>,
}

impl OutputScratch {
    fn new(table: &TexelTable, projection: Projection, texel_samples: usize, row_entries: usize) -> Self {
        OutputScratch {
            integral: Scratch::new(table, projection, texel_samples),
            accumulator: vec![0.0; row_entries],
            cones: Vec::new(),
            found: Vec::new(),
            records: Vec::new(),
        }
    }
}

/// Whether any vertex has geometry above its tangent plane, i.e. whether any bounce light can
/// reach a vertex at all (without a bounds tree, assume it can).
fn vertices_can_interreflect(scene: &Scene, bounds: Option<&BoundsTree>) -> bool {
    let Some(tree) = bounds else {
        return true;
    };
    // Sequential (this runs before the worker pool exists, and stops at the first vertex that
    // sees another surface, which cluttered scenes find at once).
    (0..scene.positions.len()).any(|v| match unit_normal(scene.normals[v]) {
        Some(n) => tree.occluders(scene.positions[v], n, scene.positions[v], Vec::new()) != Occluders::Nothing,
        None => false,
    })
}

/// The normal made unit length, or `None` for a zero or non-finite one.
fn unit_normal(n: Vec3) -> Option<Vec3> {
    let n = n.normalize_or_zero();
    (n != Vec3::ZERO).then_some(n)
}

/// Validates `spec` against `scene` and computes its rows: see [`Plan::compute`].
pub fn compute<E: From<TransportError>>(
    scene: &Scene,
    accel: &SceneAccel,
    spec: TransportSpec,
    pool: &ThreadPool,
    sink: impl FnMut(&[f32]) -> Result<(), E>,
    progress: impl FnMut(usize),
) -> Result<Statistics, E> {
    let plan = Plan::new(scene, accel, spec)?;
    plan.compute(pool, sink, progress)
}

/// The whole matrix in memory (small scenes, tests, other stages' libraries).
pub fn compute_matrix(
    scene: &Scene,
    accel: &SceneAccel,
    spec: TransportSpec,
    pool: &ThreadPool,
) -> Result<(DenseMatrix, Statistics), TransportError> {
    let plan = Plan::new(scene, accel, spec)?;
    let [rows, cols] = plan.shape();
    let mut data = Vec::with_capacity(rows * cols);
    let stats = plan.compute(
        pool,
        |chunk| {
            data.extend_from_slice(chunk);
            Ok::<(), TransportError>(())
        },
        |_| {},
    )?;
    Ok((DenseMatrix { rows, cols, data }, stats))
}
