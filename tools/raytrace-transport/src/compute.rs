//! Rows of the transport matrix, produced in order in parallel chunks.

use crate::error::TransportError;
use crate::integrate::{Counts, Integrator, Projection, RayOrigins, Scratch};
use crate::spec::{PixelSpec, RowSpec, TransportSpec};
use crate::strata::Strata;
use crate::texels::TexelTable;
use formats::basis::Basis;
use formats::npy::DenseMatrix;
use formats::scene::Scene;
use formats::sidecar::RowMeaning;
use glam::Vec3;
use rayon::prelude::*;
use rayon::ThreadPool;
use serde::Serialize;
use std::time::Instant;
use trace::sampling::Rng;
use trace::SceneAccel;

/// A chunk holds about this many matrix entries (16 MiB of f32), within [`MIN_CHUNK_OUTPUTS`,
/// `MAX_CHUNK_OUTPUTS`] outputs: enough rows per chunk to keep every thread busy, few enough
/// that memory stays bounded whatever the matrix size.
const CHUNK_ENTRIES: usize = 4 << 20;
const MIN_CHUNK_OUTPUTS: usize = 64;
const MAX_CHUNK_OUTPUTS: usize = 1024;

/// A camera ray passing through more back faces than this is dropped (counted): only a
/// pathological stack of one-sided sheets gets there.
const MAX_BACK_FACES: u32 = 64;

/// What a run did, for the sidecar and the summary line.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Statistics {
    /// Outputs (vertices or pixels) and matrix rows (outputs × channels).
    pub outputs: usize,
    pub rows: usize,
    /// All rays cast: transport (visibility) rays plus camera rays.
    pub rays_traced: u64,
    pub transport_rays: u64,
    pub camera_rays: u64,
    pub texels_below_horizon: u64,
    /// Texel samples not cast because they were below the point's horizon.
    pub rays_skipped_below_horizon: u64,
    pub escaped_camera_samples: u64,
    pub back_faces_passed: u64,
    pub lost_camera_samples: u64,
    pub degenerate_normals: u64,
    pub seconds: f64,
    pub threads: usize,
    pub rays_per_second: f64,
    pub rays_per_second_per_thread: f64,
}

impl Statistics {
    fn new(counts: Counts, outputs: usize, rows: usize, seconds: f64, threads: usize) -> Statistics {
        let rays = counts.transport_rays + counts.camera_rays;
        let per_second = if seconds > 0.0 { rays as f64 / seconds } else { 0.0 };
        Statistics {
            outputs,
            rows,
            rays_traced: rays,
            transport_rays: counts.transport_rays,
            camera_rays: counts.camera_rays,
            texels_below_horizon: counts.texels_below_horizon,
            rays_skipped_below_horizon: counts.samples_below_horizon,
            escaped_camera_samples: counts.escaped_camera_samples,
            back_faces_passed: counts.back_faces_passed,
            lost_camera_samples: counts.lost_camera_samples,
            degenerate_normals: counts.degenerate_normals,
            seconds,
            threads,
            rays_per_second: per_second,
            rays_per_second_per_thread: per_second / threads.max(1) as f64,
        }
    }
}

/// A validated request bound to its scene: the matrix shape and everything precomputed once
/// (texel tables, sample patterns).
pub struct Plan<'s> {
    scene: &'s Scene,
    spec: TransportSpec,
    table: TexelTable,
    texel_strata: Strata,
    pixel_strata: Option<Strata>,
    channels: usize,
    outputs: usize,
}

impl<'s> Plan<'s> {
    pub fn new(scene: &'s Scene, spec: TransportSpec) -> Result<Plan<'s>, TransportError> {
        spec.validate(scene)?;
        let (outputs, channels, pixel_strata) = match spec.rows {
            RowSpec::Vertices => (scene.positions.len(), 1, None),
            RowSpec::Pixels(p) => {
                let channels = if scene.albedo_is_grey() { 1 } else { 3 };
                (p.width * p.height, channels, Some(Strata::for_count(p.pixel_samples)))
            }
        };
        Ok(Plan {
            scene,
            spec,
            table: TexelTable::new(spec.integration_resolution()),
            texel_strata: Strata::for_count(spec.texel_samples),
            pixel_strata,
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
    /// Whether the rows include the albedo (pixel rows) or leave it to relight (vertex rows).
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
    /// `progress`. Stops at the first sink error.
    pub fn compute<E>(
        &self,
        accel: &SceneAccel,
        pool: &ThreadPool,
        mut sink: impl FnMut(&[f32]) -> Result<(), E>,
        mut progress: impl FnMut(usize),
    ) -> Result<Statistics, E> {
        let start = Instant::now();
        let projection = self.projection();
        let integrator = Integrator {
            accel,
            table: &self.table,
            strata: self.texel_strata,
            shadowed: self.spec.shadowed,
            projection,
        };
        let row_entries = self.channels * self.spec.basis.len();
        let chunk_outputs = self.chunk_outputs().min(self.outputs.max(1));
        let mut buffer = vec![0.0f32; chunk_outputs * row_entries];
        let mut totals = Counts::default();
        for first in (0..self.outputs).step_by(chunk_outputs) {
            let count = chunk_outputs.min(self.outputs - first);
            let chunk = &mut buffer[..count * row_entries];
            let counts = pool.install(|| {
                chunk
                    .par_chunks_mut(row_entries)
                    .enumerate()
                    .map_init(
                        || OutputScratch::new(&self.table, projection, self.spec.texel_samples, row_entries),
                        |scratch, (i, out)| self.output(&integrator, first + i, out, scratch),
                    )
                    .reduce(Counts::default, |a, b| a + b)
            });
            totals = totals + counts;
            sink(chunk)?;
            progress(first + count);
        }
        let seconds = start.elapsed().as_secs_f64();
        Ok(Statistics::new(totals, self.outputs, self.outputs * self.channels, seconds, pool.current_num_threads()))
    }

    /// Fills the `channels` rows of output `index`.
    fn output(&self, integrator: &Integrator, index: usize, out: &mut [f32], scratch: &mut OutputScratch) -> Counts {
        let mut counts = Counts::default();
        let mut rng = Rng::for_stream(self.spec.seed, index as u64);
        match self.spec.rows {
            RowSpec::Vertices => {
                out.fill(0.0);
                match unit_normal(self.scene.normals[index]) {
                    Some(normal) => integrator.point(
                        normal,
                        &RayOrigins::new(normal, |dir| integrator.accel.vertex_ray_origin(index, dir)),
                        &mut rng,
                        &mut scratch.integral,
                        &mut counts,
                        |column, value| out[column] = value as f32,
                    ),
                    None => counts.degenerate_normals += 1,
                }
            }
            RowSpec::Pixels(pixel) => {
                scratch.accumulator.fill(0.0);
                self.pixel(integrator, &pixel, index, &mut rng, scratch, &mut counts);
                for (o, a) in out.iter_mut().zip(&scratch.accumulator) {
                    *o = *a as f32;
                }
            }
        }
        counts
    }

    /// Accumulates the average over the pixel's jittered camera samples into
    /// `scratch.accumulator` (channel-major: entry c·columns + j).
    fn pixel(
        &self,
        integrator: &Integrator,
        spec: &PixelSpec,
        index: usize,
        rng: &mut Rng,
        scratch: &mut OutputScratch,
        counts: &mut Counts,
    ) {
        let camera = &self.scene.cameras[spec.camera];
        let strata = self.pixel_strata.expect("pixel rows have a pixel stratification");
        let columns = self.spec.basis.len();
        let inv_samples = 1.0 / strata.count() as f64;
        let (x, y) = (index % spec.width, index / spec.width);
        let eye = camera.position().as_vec3();
        let OutputScratch { integral, accumulator } = scratch;
        for k in 0..strata.count() {
            let (fx, fy) = strata.sample(k, rng);
            let px = x as f64 + fx as f64;
            let py = y as f64 + fy as f64;
            let dir_world = camera.ray_direction(px, py, spec.width, spec.height);
            let dir = dir_world.as_vec3();
            let mut origin = eye;
            let mut back_faces = 0;
            loop {
                counts.camera_rays += 1;
                let Some(hit) = integrator.accel.intersect(origin, dir, f32::INFINITY) else {
                    counts.escaped_camera_samples += 1;
                    self.add_escape(dir_world, inv_samples, columns, integral, accumulator);
                    break;
                };
                let surface = integrator.accel.surface_point(self.scene, &hit);
                let ng = surface.geometric_normal;
                if ng.dot(dir) >= 0.0 {
                    // One-sided surface seen from behind: the ray passes through.
                    counts.back_faces_passed += 1;
                    back_faces += 1;
                    if back_faces > MAX_BACK_FACES {
                        counts.lost_camera_samples += 1;
                        break;
                    }
                    origin = surface.ray_origin(dir);
                    continue;
                }
                let Some(normal) = unit_normal(surface.shading_normal) else {
                    counts.degenerate_normals += 1;
                    break;
                };
                let albedo = surface.albedo;
                let channels = self.channels;
                integrator.point(
                    normal,
                    &RayOrigins::new(ng, |d| surface.ray_origin(d)),
                    rng,
                    integral,
                    counts,
                    |column, value| {
                        for c in 0..channels {
                            accumulator[c * columns + column] += value * albedo[c] as f64 * inv_samples;
                        }
                    },
                );
                break;
            }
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

/// Per-thread buffers of one output.
struct OutputScratch {
    integral: Scratch,
    /// f64 sums of a pixel's samples, channel-major.
    accumulator: Vec<f64>,
}

impl OutputScratch {
    fn new(table: &TexelTable, projection: Projection, texel_samples: usize, row_entries: usize) -> Self {
        OutputScratch { integral: Scratch::new(table, projection, texel_samples), accumulator: vec![0.0; row_entries] }
    }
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
    let plan = Plan::new(scene, spec)?;
    plan.compute(accel, pool, sink, progress)
}

/// The whole matrix in memory (small scenes, tests, other stages' libraries).
pub fn compute_matrix(
    scene: &Scene,
    accel: &SceneAccel,
    spec: TransportSpec,
    pool: &ThreadPool,
) -> Result<(DenseMatrix, Statistics), TransportError> {
    let plan = Plan::new(scene, spec)?;
    let [rows, cols] = plan.shape();
    let mut data = Vec::with_capacity(rows * cols);
    let stats = plan.compute(
        accel,
        pool,
        |chunk| {
            data.extend_from_slice(chunk);
            Ok::<(), TransportError>(())
        },
        |_| {},
    )?;
    Ok((DenseMatrix { rows, cols, data }, stats))
}
