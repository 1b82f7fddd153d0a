//! The transport integral of one diffuse point, texel by texel (the hot loop).
//!
//! T_j = 1/π ∫ b_j(ω) V(ω) max(0, n·ω) dω, estimated per cube texel τ with S stratified,
//! jittered samples ω_k at face coordinates (s_k, t_k) and weights
//! w_k = ΔΩ_τ · J_k / Σ_k' J_k' (J = |d|⁻³, the gnomonic Jacobian; the weights sum to the exact
//! texel solid angle ΔΩ_τ, so a constant integrand is integrated exactly per texel):
//!
//! ```text
//!     cube:R   T_τ = Σ_k w_k V_k max(0, n·ω_k) / π
//!     sh:L     T_i = Σ_τ Σ_k w_k V_k max(0, n·ω_k) / π · Y_i(ω_k)
//! ```
//!
//! A texel is a rectangle on its face plane and the horizon n·ω = 0 a line on it, so the texel
//! lies wholly below the horizon iff all four corners do (n·d ≤ 0): such texels cost no ray
//! and no random number. Samples below the horizon inside a straddling texel keep their weight
//! (they are part of the texel's area) but cast no ray either.
//!
//! A point's rays are cast together: its samples are drawn face row by face row (the random
//! numbers never depend on what a ray saw), the rays that remain after the horizon and free-texel
//! tests go to [`SceneAccel::occluded_batch`] in one call per ray start (front or back offset
//! origin, or the vertex), and the texels are then integrated in the order of one-by-one
//! tracing, so the rows and counts are the same bytes.
//!
//! A texel whose direction cone misses every potential occluder of the point
//! ([`crate::occluders`]) is unoccluded: its front-side samples count as visible without a ray
//! (the random numbers are still drawn, so the row is bit-identical to tracing them).

use crate::adaptive::{is_mixed, Seen, TexelSampling};
use crate::occluders::{Occluders, TexelConeTree};
use crate::spec::Bounces;
use crate::texels::{DirectionBatch, TexelTable};
use glam::Vec3;
use std::f64::consts::FRAC_1_PI;
use trace::accel::RayStart;
use trace::sampling::{Rng, Strata};
use trace::{Hit, SceneAccel};

/// How a point's samples become matrix columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// One column per texel of the integration cube.
    Texels,
    /// Projected onto real SH of this order (L² columns), `formats::sh` index order.
    Sh { order: usize },
}

/// Ray and skip counts, summed over rows for the statistics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Counts {
    /// Visibility rays cast by the integral.
    pub transport_rays: u64,
    /// Camera rays cast (pixel rows), one per camera sample.
    pub camera_rays: u64,
    /// Texels wholly below a point's horizon (no ray, no random number).
    pub texels_below_horizon: u64,
    /// Adaptive sampling: texels whose visibility was mixed and got the refine grid.
    pub texels_refined: u64,
    /// Samples not cast because they were below the horizon: S per skipped texel plus the
    /// individual samples below it inside straddling texels.
    pub samples_below_horizon: u64,
    /// Camera samples that escaped to the environment.
    pub escaped_camera_samples: u64,
    /// Camera samples whose first hit is a back face (one-sided surfaces: black).
    pub back_faces_passed: u64,
    /// Camera samples dropped (none since camera rays stop at back faces).
    pub lost_camera_samples: u64,
    /// Points whose normal was not a finite non-zero vector (row left zero).
    pub degenerate_normals: u64,
    /// Visibility samples above the horizon that no geometry can occlude (no ray).
    pub samples_unoccludable: u64,
    /// Points (vertices, hit points) with no potential occluder at all.
    pub points_without_occluders: u64,
    /// Points that had to assume occluders in every direction.
    pub points_occludable_everywhere: u64,
    /// Interreflection paths started, rays they cast, and first path directions that
    /// provably escape (no ray: the direct part already holds their light).
    pub bounce_paths: u64,
    pub bounce_rays: u64,
    pub bounce_rays_skipped: u64,
    /// Points whose interreflection was skipped whole (nothing above them to bounce off).
    pub bounce_points_skipped: u64,
    /// Energy escaping after k bounces (k = 0: the path's first direction escapes), summed over
    /// paths as the mean of the channels' throughputs divided by the paths per point: under a
    /// uniform white environment, the radiance each bounce adds, summed over points.
    pub bounce_energy: [f64; Bounces::MAX + 1],
    /// Texel samples above the horizon integrated with the Lambertian integrand (vertex rows,
    /// diffuse camera hits) and with a glossy BRDF (skip rule 5: glossy work only where a
    /// material is glossy).
    pub diffuse_samples: u64,
    pub glossy_samples: u64,
    /// Camera samples that hit a Lambertian surface / a glossy one, and glossy hits whose lobe
    /// got BRDF (VNDF) samples combined by MIS.
    pub diffuse_hits: u64,
    pub glossy_hits: u64,
    pub mis_hits: u64,
    /// VNDF samples drawn at glossy hits, the visibility rays they cast, and those that provably
    /// escape (no ray).
    pub brdf_samples: u64,
    pub brdf_rays: u64,
    pub brdf_rays_skipped: u64,
    /// Path vertices continued by cosine sampling (Lambertian) and by BRDF sampling (glossy).
    pub diffuse_bounce_vertices: u64,
    pub glossy_bounce_vertices: u64,
}

impl Default for Counts {
    fn default() -> Self {
        Counts {
            transport_rays: 0,
            camera_rays: 0,
            texels_below_horizon: 0,
            texels_refined: 0,
            samples_below_horizon: 0,
            escaped_camera_samples: 0,
            back_faces_passed: 0,
            lost_camera_samples: 0,
            degenerate_normals: 0,
            samples_unoccludable: 0,
            points_without_occluders: 0,
            points_occludable_everywhere: 0,
            bounce_paths: 0,
            bounce_rays: 0,
            bounce_rays_skipped: 0,
            bounce_points_skipped: 0,
            bounce_energy: [0.0; Bounces::MAX + 1],
            diffuse_samples: 0,
            glossy_samples: 0,
            diffuse_hits: 0,
            glossy_hits: 0,
            mis_hits: 0,
            brdf_samples: 0,
            brdf_rays: 0,
            brdf_rays_skipped: 0,
            diffuse_bounce_vertices: 0,
            glossy_bounce_vertices: 0,
        }
    }
}

impl std::ops::Add for Counts {
    type Output = Counts;
    fn add(self, o: Counts) -> Counts {
        Counts {
            transport_rays: self.transport_rays + o.transport_rays,
            camera_rays: self.camera_rays + o.camera_rays,
            texels_below_horizon: self.texels_below_horizon + o.texels_below_horizon,
            texels_refined: self.texels_refined + o.texels_refined,
            samples_below_horizon: self.samples_below_horizon + o.samples_below_horizon,
            escaped_camera_samples: self.escaped_camera_samples + o.escaped_camera_samples,
            back_faces_passed: self.back_faces_passed + o.back_faces_passed,
            lost_camera_samples: self.lost_camera_samples + o.lost_camera_samples,
            degenerate_normals: self.degenerate_normals + o.degenerate_normals,
            samples_unoccludable: self.samples_unoccludable + o.samples_unoccludable,
            points_without_occluders: self.points_without_occluders + o.points_without_occluders,
            points_occludable_everywhere: self.points_occludable_everywhere + o.points_occludable_everywhere,
            bounce_paths: self.bounce_paths + o.bounce_paths,
            bounce_rays: self.bounce_rays + o.bounce_rays,
            bounce_rays_skipped: self.bounce_rays_skipped + o.bounce_rays_skipped,
            bounce_points_skipped: self.bounce_points_skipped + o.bounce_points_skipped,
            bounce_energy: std::array::from_fn(|k| self.bounce_energy[k] + o.bounce_energy[k]),
            diffuse_samples: self.diffuse_samples + o.diffuse_samples,
            glossy_samples: self.glossy_samples + o.glossy_samples,
            diffuse_hits: self.diffuse_hits + o.diffuse_hits,
            glossy_hits: self.glossy_hits + o.glossy_hits,
            mis_hits: self.mis_hits + o.mis_hits,
            brdf_samples: self.brdf_samples + o.brdf_samples,
            brdf_rays: self.brdf_rays + o.brdf_rays,
            brdf_rays_skipped: self.brdf_rays_skipped + o.brdf_rays_skipped,
            diffuse_bounce_vertices: self.diffuse_bounce_vertices + o.diffuse_bounce_vertices,
            glossy_bounce_vertices: self.glossy_bounce_vertices + o.glossy_bounce_vertices,
        }
    }
}

/// Where the rays of a point leave from: a hit point pushed off to either side of its
/// (geometric) normal by a robust offset (pbrt-v4 §6.8.6), both origins computed once per point
/// (the offset depends on the direction only through its side); or a mesh vertex itself, whose
/// rays skip the triangles around it instead of moving off it.
#[derive(Clone, Copy, Debug)]
pub struct RayOrigins {
    pub normal: Vec3,
    /// Origin for directions with normal·ω ≥ 0.
    pub front: Vec3,
    /// Origin for directions with normal·ω < 0.
    pub back: Vec3,
    /// Rays from a mesh vertex start exactly at it (`front` = `back` = the vertex) and skip the
    /// triangles around it (`SceneAccel::occluded_from_vertex`): exact at any translation.
    pub vertex: Option<usize>,
}

impl RayOrigins {
    /// The origins `origin(normal)` and `origin(−normal)` of a point-and-direction offset
    /// function such as `SurfacePoint::ray_origin`.
    pub fn new(normal: Vec3, origin: impl Fn(Vec3) -> Vec3) -> RayOrigins {
        RayOrigins { normal, front: origin(normal), back: origin(-normal), vertex: None }
    }

    /// Rays leaving mesh vertex `v` at `position`, its unit normal `normal`.
    pub fn at_vertex(v: usize, position: Vec3, normal: Vec3) -> RayOrigins {
        RayOrigins { normal, front: position, back: position, vertex: Some(v) }
    }

    #[inline]
    pub fn for_direction(&self, dir: Vec3) -> Vec3 {
        if self.normal.dot(dir) >= 0.0 {
            self.front
        } else {
            self.back
        }
    }

    /// Whether the ray leaving along `dir` hits anything closer than `t_max`.
    #[inline]
    pub fn occluded(&self, accel: &SceneAccel, dir: Vec3, t_max: f32) -> bool {
        match self.vertex {
            Some(v) => accel.occluded_from_vertex(v, dir, t_max),
            None => accel.occluded(self.for_direction(dir), dir, t_max),
        }
    }

    /// The closest hit of the ray leaving along `dir`.
    #[inline]
    pub fn intersect(&self, accel: &SceneAccel, dir: Vec3, t_max: f32) -> Option<Hit> {
        match self.vertex {
            Some(v) => accel.intersect_from_vertex(v, dir, t_max),
            None => accel.intersect(self.for_direction(dir), dir, t_max),
        }
    }
}

/// A texel waiting for its rays: its index, its samples `first..end` in the batch, and
/// whether no geometry can occlude its front-side directions.
#[derive(Clone, Copy, Debug)]
struct PendingTexel {
    texel: usize,
    first: usize,
    end: usize,
    free: bool,
}

/// What became of one sample of the batch ([`Integrator::cast`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fate {
    /// Below the horizon of the shading normal: no ray, no value.
    Below,
    /// Front side of a free texel: visible without a ray.
    Free,
    /// Shadows off: visible, no ray.
    Unshadowed,
    /// Traced: what the ray saw.
    Visible,
    Occluded,
}

/// A point's rays that need tracing, one list per ray start ([`RayOrigins`]: the front and
/// back offset origins of a hit point, or the vertex itself, which uses `front` alone), each
/// with the batch index of the sample it answers, and the answers.
#[derive(Clone, Debug, Default)]
pub struct RayLists {
    front: Vec<(Vec3, f32)>,
    front_samples: Vec<u32>,
    back: Vec<(Vec3, f32)>,
    back_samples: Vec<u32>,
    answers: Vec<bool>,
}

impl RayLists {
    pub fn clear(&mut self) {
        self.front.clear();
        self.front_samples.clear();
        self.back.clear();
        self.back_samples.clear();
    }

    /// Adds the ray leaving `origins` along `dir` (t = ∞) that answers sample `sample`, to the
    /// list of its start ([`RayOrigins::occluded`]'s choice).
    #[inline]
    pub fn push(&mut self, origins: &RayOrigins, dir: Vec3, sample: usize) {
        // A vertex's rays all start at the vertex: one list.
        if origins.vertex.is_some() || origins.normal.dot(dir) >= 0.0 {
            self.front.push((dir, f32::INFINITY));
            self.front_samples.push(sample as u32);
        } else {
            self.back.push((dir, f32::INFINITY));
            self.back_samples.push(sample as u32);
        }
    }

    /// Casts the rays added since [`RayLists::clear`], one [`SceneAccel::occluded_batch`] call
    /// per start, and hands the sample of every occluded one to `occluded` (front list first,
    /// each in the order added). The verdicts are those of [`RayOrigins::occluded`].
    pub fn cast(&mut self, accel: &SceneAccel, origins: &RayOrigins, mut occluded: impl FnMut(usize)) {
        let front_start = match origins.vertex {
            Some(v) => RayStart::Vertex(v),
            None => RayStart::Point(origins.front),
        };
        let lists = [
            (front_start, &self.front, &self.front_samples),
            (RayStart::Point(origins.back), &self.back, &self.back_samples),
        ];
        for (start, list, samples) in lists {
            if list.is_empty() {
                continue;
            }
            self.answers.clear();
            self.answers.resize(list.len(), false);
            accel.occluded_batch(start, list, &mut self.answers);
            for (&i, &answer) in samples.iter().zip(&self.answers) {
                if answer {
                    occluded(i as usize);
                }
            }
        }
    }
}

/// A BRDF sample of a glossy point ([`crate::glossy`]) waiting for its ray: the local and
/// world directions, its density, and what the ray saw (false without one). Defined here, with
/// the scratch that holds it, so that the integrator does not depend on the glossy module.
#[derive(Clone, Copy, Debug)]
pub struct BrdfSample {
    pub(crate) wi: Vec3,
    pub(crate) pdf: f32,
    pub(crate) dir: Vec3,
    pub(crate) occluded: bool,
}

/// Samples (over whole face rows, or whole refined texels) gathered before their rays are
/// cast together: a point's rays go out in one [`SceneAccel::occluded_batch`] call per ray
/// start up to this many (all of them at cube:32 with up to 5 samples a texel), in a few
/// beyond, so that the scratch of a fine cube stays a few MiB.
const MAX_BATCH_SAMPLES: usize = 1 << 15;

/// A traced texel: Σ J over all its samples, Σ J·g over the visible ones, the samples above
/// the horizon, and (for a one-sample texel) what its ray saw.
#[derive(Clone, Copy, Debug)]
struct TexelSums<const N: usize> {
    jacobian: f64,
    visible: [f64; N],
    evaluated: u64,
    seen: Seen,
}

impl<const N: usize> TexelSums<N> {
    fn is_zero(&self) -> bool {
        self.visible.iter().all(|&s| s == 0.0)
    }
}

/// A first-pass texel of the adaptive scheme, held until the point's mixed texels are known:
/// its sample's direction and its scaled value per channel (the column value for cube rows,
/// the weight of Y(dir) for SH).
#[derive(Clone, Copy, Debug)]
struct Deferred {
    texel: usize,
    dir: Vec3,
    value: [f64; 3],
}

/// Per-thread buffers, allocated once per worker and reused for every row.
#[derive(Clone, Debug)]
pub struct Scratch {
    /// Per texel column of the current face: max over its two edges of a·(n·s_axis).
    column_max: Vec<f32>,
    /// Samples of the point's texels, face row by face row: coordinates drawn first, then
    /// each row's directions in one vectorised pass, then all the rays cast together
    /// ([`Integrator::cast`]) and the texels accumulated one by one.
    batch: DirectionBatch,
    pending: Vec<PendingTexel>,
    /// Per sample of the batch: below the horizon, free, or what its ray saw.
    fates: Vec<Fate>,
    /// The rays of the batch (or of a glossy point's BRDF samples) waiting to be cast.
    pub rays: RayLists,
    /// A glossy point's BRDF samples waiting for their rays ([`crate::glossy`]).
    pub brdf: Vec<BrdfSample>,
    /// Per texel of the current face: no potential occluder in its cone
    /// ([`Occluders::free_texels`]).
    free: Vec<bool>,
    /// Visible samples of the current texel: direction and J·g per channel (SH only).
    visible: Vec<(Vec3, [f64; 3])>,
    /// SH projections per channel, channel-major (up to 3 × L²).
    sh_sum: Vec<f64>,
    /// Values of the L² basis functions at one direction.
    pub sh_values: Vec<f64>,
    /// Adaptive sampling: what the first pass saw per texel of the cube, the texels it left
    /// for later, and the mixed texels ([`crate::adaptive`]).
    seen: Vec<Seen>,
    /// Adaptive sampling: per texel of the cube, whether it is free ([`Scratch::free`]), for
    /// its refined rays.
    free_texels: Vec<bool>,
    deferred: Vec<Deferred>,
    mixed: Vec<usize>,
    /// Samples gathered before their rays are cast ([`MAX_BATCH_SAMPLES`]; smaller in tests).
    batch_limit: usize,
    /// The random stream of refined samples, one per output ([`Scratch::start_output`]):
    /// apart from the texel stream, so that the first pass and the camera jitter of a pixel
    /// are the same whatever is refined.
    refine_rng: Rng,
}

impl Scratch {
    pub fn new(table: &TexelTable, projection: Projection, texel_samples: usize) -> Scratch {
        let r = table.resolution();
        // The most samples gathered at once: a point's, or a batch and the row beyond it.
        let batch = (6 * r * r * texel_samples).min(MAX_BATCH_SAMPLES + r * texel_samples);
        let sh_len = match projection {
            Projection::Texels => 0,
            Projection::Sh { order } => order * order,
        };
        Scratch {
            column_max: vec![0.0; r],
            batch: DirectionBatch::with_capacity(batch),
            pending: Vec::with_capacity(batch.min(6 * r * r)),
            fates: Vec::with_capacity(batch),
            rays: RayLists::default(),
            brdf: Vec::new(),
            free: vec![false; r * r],
            visible: Vec::with_capacity(texel_samples),
            sh_sum: vec![0.0; 3 * sh_len],
            sh_values: vec![0.0; sh_len],
            seen: Vec::new(),
            free_texels: Vec::new(),
            deferred: Vec::new(),
            mixed: Vec::new(),
            refine_rng: Rng::for_stream(REFINE_STREAM, 0),
            batch_limit: MAX_BATCH_SAMPLES,
        }
    }

    /// Starts output `output` of a run with seed `seed`: its refined samples draw from
    /// `Rng::for_stream(seed ^ REFINE_STREAM, output)`.
    pub fn start_output(&mut self, seed: u64, output: usize) {
        self.refine_rng = Rng::for_stream(seed ^ REFINE_STREAM, output as u64);
    }
}

/// Refined texel samples draw from `Rng::for_stream(seed ^ this, output)`.
const REFINE_STREAM: u64 = 0x7e1e_5a3b_d1f4_90c5;

/// The transport integrator of a run: the texel tables, the sample pattern and the scene.
pub struct Integrator<'a> {
    pub accel: &'a SceneAccel,
    pub table: &'a TexelTable,
    /// The texel cones of `table` as a quadtree, for the skip test of a whole face.
    pub cone_tree: &'a TexelConeTree,
    /// Fixed or adaptive texel samples ([`crate::adaptive`]).
    pub sampling: TexelSampling,
    pub shadowed: bool,
    pub projection: Projection,
}

/// The integrand of one point: f(ω_o, ω)·cos θ per channel, times the texel technique's
/// multiple-importance weight where other samples share the integral. Monomorphised into the
/// texel loop, so the Lambertian case compiles to the first-light loop.
pub trait Integrand<const N: usize> {
    /// Factor of every texel sum (Lambert takes its 1/π out of the loop).
    const NORMALISATION: f64;
    /// Which sample counter the point's texel samples go to.
    const GLOSSY: bool;
    /// Value at the unit direction `dir`, with cos θ = n·dir > 0 and the face Jacobian
    /// |d|⁻³ of the sample ([`crate::texels::FaceFrame::direction`]).
    fn eval(&self, dir: Vec3, cos: f32, jacobian: f32) -> [f64; N];
    /// Whether adaptive texel sampling may give some texels more samples than others: not
    /// where the texel samples' density enters a multiple-importance weight.
    fn refinable(&self) -> bool {
        true
    }
}

/// The diffuse point: f·cos = cos θ / π (the albedo stays outside the row).
pub struct Lambertian;

impl Integrand<1> for Lambertian {
    const NORMALISATION: f64 = FRAC_1_PI;
    const GLOSSY: bool = false;
    #[inline(always)]
    fn eval(&self, _dir: Vec3, cos: f32, _jacobian: f32) -> [f64; 1] {
        [cos as f64]
    }
}

impl Integrator<'_> {
    /// Integrates the transport of a diffuse point with unit shading normal `normal`, whose
    /// rays leave from `origins`, and hands each non-zero column to `emit(column, value)` (each
    /// column at most once; columns not emitted are zero). `occluders` bounds what the
    /// front-side rays (`origins.normal`·ω ≥ 0) can hit; [`Occluders::Everywhere`] traces every
    /// ray.
    #[allow(clippy::too_many_arguments)]
    pub fn point(
        &self,
        normal: Vec3,
        origins: &RayOrigins,
        occluders: &Occluders,
        rng: &mut Rng,
        scratch: &mut Scratch,
        counts: &mut Counts,
        mut emit: impl FnMut(usize, f64),
    ) {
        self.point_with(&Lambertian, normal, origins, occluders, rng, scratch, counts, |column, [value]| {
            emit(column, value)
        });
    }

    /// [`Integrator::point`] for any integrand: column j gets ∫_texel_j g(ω) V(ω) dω per
    /// channel, g = `integrand` (which is zero below the horizon of `normal`).
    ///
    /// The horizon test is separable: on a face, n·d(a, b) = n·m + a (n·u) + b (n·v) is linear
    /// in (a, b), so its maximum over a texel's four corners is n·m plus the larger edge term
    /// of the texel's column plus that of its row; the texel is wholly below iff that is ≤ 0.
    ///
    /// With [`TexelSampling::Adaptive`] (and shadows on, and an integrand that allows it,
    /// [`Integrand::refinable`]) the first pass casts one ray per texel and records what it saw;
    /// texels whose visibility is mixed ([`crate::adaptive`]) are sampled again on the refine
    /// grid, and every texel is emitted after that.
    #[allow(clippy::too_many_arguments)]
    pub fn point_with<const N: usize, I: Integrand<N>>(
        &self,
        integrand: &I,
        normal: Vec3,
        origins: &RayOrigins,
        occluders: &Occluders,
        rng: &mut Rng,
        scratch: &mut Scratch,
        counts: &mut Counts,
        mut emit: impl FnMut(usize, [f64; N]),
    ) {
        let r = self.table.resolution();
        let strata = self.sampling.first_pass();
        let samples = strata.count();
        let refine = match self.sampling {
            // One ray at most per texel: nothing to refine (the rows of one fixed ray, exactly).
            TexelSampling::Adaptive { refine } if self.shadowed && integrand.refinable() && refine.count() > 1 => {
                Some(refine)
            }
            _ => None,
        };
        let texels_per_face = (r * r) as u64;
        let edges = self.table.edges();
        if let Projection::Sh { .. } = self.projection {
            scratch.sh_sum.fill(0.0);
        }
        if refine.is_some() {
            scratch.seen.clear();
            scratch.seen.resize(self.table.texel_count(), Seen::Below);
            scratch.free_texels.clear();
            scratch.free_texels.resize(self.table.texel_count(), false);
            scratch.deferred.clear();
        }
        let mut evaluated = 0u64;
        scratch.batch.clear();
        scratch.pending.clear();
        for face in 0..6 {
            let frame = self.table.face(face);
            let centre = normal.dot(frame.major);
            let along_s = normal.dot(frame.s_axis);
            let along_t = normal.dot(frame.t_axis);
            if centre + along_s.abs() + along_t.abs() <= 0.0 {
                counts.texels_below_horizon += texels_per_face;
                counts.samples_below_horizon += texels_per_face * samples as u64;
                continue;
            }
            if self.shadowed {
                occluders.free_texels(self.cone_tree, face, normal, &mut scratch.free);
            }
            for (max, e) in scratch.column_max.iter_mut().zip(edges.windows(2)) {
                *max = (e[0] * along_s).max(e[1] * along_s);
            }
            for row in 0..r {
                let row_max = centre + (edges[row] * along_t).max(edges[row + 1] * along_t);
                // 1. Draw the samples of every texel of the row above the horizon.
                let row_first = scratch.batch.len();
                for col in 0..r {
                    if row_max + scratch.column_max[col] <= 0.0 {
                        counts.texels_below_horizon += 1;
                        counts.samples_below_horizon += samples as u64;
                        continue;
                    }
                    let first = scratch.batch.len();
                    for k in 0..samples {
                        let (fs, ft) = strata.sample(k, rng);
                        scratch.batch.push(self.table.coordinate(col, fs), self.table.coordinate(row, ft));
                    }
                    let texel = (face * r + row) * r + col;
                    let free = self.shadowed && scratch.free[row * r + col];
                    if refine.is_some() {
                        scratch.free_texels[texel] = free;
                    }
                    scratch.pending.push(PendingTexel { texel, first, end: scratch.batch.len(), free });
                }
                // 2. Directions and Jacobians, vectorised.
                frame.directions_from(&mut scratch.batch, row_first);
                // 3. The rows gathered so far traced together, then integrated in order (the
                // random numbers of later rows do not depend on what earlier rays saw).
                if scratch.batch.len() >= scratch.batch_limit {
                    evaluated += self.integrate_first_pass(
                        integrand,
                        normal,
                        origins,
                        refine.is_some(),
                        scratch,
                        counts,
                        &mut emit,
                    );
                }
            }
        }
        evaluated +=
            self.integrate_first_pass(integrand, normal, origins, refine.is_some(), scratch, counts, &mut emit);
        if let Some(refine) = refine {
            evaluated += self.refine(integrand, normal, origins, refine, scratch, counts, &mut emit);
        }
        if I::GLOSSY {
            counts.glossy_samples += evaluated;
        } else {
            counts.diffuse_samples += evaluated;
        }
        if let Projection::Sh { .. } = self.projection {
            let sh_len = scratch.sh_values.len();
            for i in 0..sh_len {
                emit(i, std::array::from_fn(|c| scratch.sh_sum[c * sh_len + i]));
            }
        }
    }

    /// Casts the rays of the gathered first-pass texels ([`Integrator::cast`]) and integrates
    /// them in order (visibility and weights w_k = ΔΩ J_k / ΣJ, with the integrand's
    /// constant): each texel emitted, or with `deferred` (adaptive sampling) recorded with what
    /// it saw for the refine pass. Empties the batch; returns the samples evaluated.
    #[allow(clippy::too_many_arguments)]
    fn integrate_first_pass<const N: usize, I: Integrand<N>>(
        &self,
        integrand: &I,
        normal: Vec3,
        origins: &RayOrigins,
        deferred: bool,
        scratch: &mut Scratch,
        counts: &mut Counts,
        emit: &mut impl FnMut(usize, [f64; N]),
    ) -> u64 {
        self.cast(normal, origins, scratch);
        let mut evaluated = 0;
        for i in 0..scratch.pending.len() {
            let p = scratch.pending[i];
            let sums = self.integrate_texel(integrand, normal, &p, scratch, counts);
            evaluated += sums.evaluated;
            if deferred {
                // One sample: what it saw, and its value for later (the row of
                // `--texel-samples 1` where nothing is refined, bit for bit).
                scratch.seen[p.texel] = sums.seen;
                if sums.is_zero() {
                    continue;
                }
                let scale = self.table.solid_angle(p.texel) * I::NORMALISATION / sums.jacobian;
                let mut value = [0.0; 3];
                value[..N].copy_from_slice(&sums.visible.map(|s| s * scale));
                let dir = scratch.batch.direction(p.first);
                scratch.deferred.push(Deferred { texel: p.texel, dir, value });
            } else {
                self.finish_texel::<N, I>(p.texel, &sums, scratch, emit);
            }
        }
        scratch.batch.clear();
        scratch.pending.clear();
        evaluated
    }

    /// The adaptive second pass of a point ([`crate::adaptive`]): the mixed texels get the
    /// `refine` grid of fresh rays (their first-pass sample dropped), then every first-pass
    /// texel that was not refined is emitted as it was. Returns the samples evaluated.
    #[allow(clippy::too_many_arguments)]
    fn refine<const N: usize, I: Integrand<N>>(
        &self,
        integrand: &I,
        normal: Vec3,
        origins: &RayOrigins,
        refine: Strata,
        scratch: &mut Scratch,
        counts: &mut Counts,
        emit: &mut impl FnMut(usize, [f64; N]),
    ) -> u64 {
        let r = self.table.resolution();
        scratch.mixed.clear();
        // Mixed texels need an occluded and a visible texel side by side: none without both.
        let (mut occluded, mut visible) = (false, false);
        for s in &scratch.seen {
            occluded |= *s == Seen::Occluded;
            visible |= *s == Seen::Visible;
        }
        if occluded && visible {
            for texel in 0..self.table.texel_count() {
                if is_mixed(self.table, &scratch.seen, texel) {
                    scratch.mixed.push(texel);
                }
            }
        }
        let mut evaluated = 0;
        scratch.batch.clear();
        scratch.pending.clear();
        for i in 0..scratch.mixed.len() {
            let texel = scratch.mixed[i];
            let (face, row, col) = (texel / (r * r), (texel / r) % r, texel % r);
            let first = scratch.batch.len();
            for k in 0..refine.count() {
                let (fs, ft) = refine.sample(k, &mut scratch.refine_rng);
                scratch.batch.push(self.table.coordinate(col, fs), self.table.coordinate(row, ft));
            }
            self.table.face(face).directions_from(&mut scratch.batch, first);
            // A free texel's fresh rays are free too: they lie in the same texel cone.
            let free = scratch.free_texels[texel];
            scratch.pending.push(PendingTexel { texel, first, end: scratch.batch.len(), free });
            if scratch.batch.len() >= scratch.batch_limit || i + 1 == scratch.mixed.len() {
                self.cast(normal, origins, scratch);
                for j in 0..scratch.pending.len() {
                    let p = scratch.pending[j];
                    let sums = self.integrate_texel(integrand, normal, &p, scratch, counts);
                    evaluated += sums.evaluated;
                    counts.texels_refined += 1;
                    // Marks the texel as replaced for the pass over the deferred first samples
                    // below.
                    scratch.seen[p.texel] = Seen::Below;
                    self.finish_texel::<N, I>(p.texel, &sums, scratch, emit);
                }
                scratch.batch.clear();
                scratch.pending.clear();
            }
        }
        let sh_len = scratch.sh_values.len();
        for d in &scratch.deferred {
            if scratch.seen[d.texel] == Seen::Below {
                continue;
            }
            match self.projection {
                Projection::Texels => emit(d.texel, std::array::from_fn(|c| d.value[c])),
                Projection::Sh { order } => {
                    formats::sh::eval(order, d.dir.as_dvec3(), &mut scratch.sh_values);
                    for (sums, w) in scratch.sh_sum.chunks_exact_mut(sh_len).zip(&d.value[..N]) {
                        for (sum, y) in sums.iter_mut().zip(&scratch.sh_values) {
                            *sum += w * y;
                        }
                    }
                }
            }
        }
        evaluated
    }

    /// Decides the fate of every sample of `scratch.pending`'s texels (directions computed):
    /// below the horizon of `normal`, free (front side of a free texel), unshadowed, or a ray;
    /// and casts the rays, one [`SceneAccel::occluded_batch`] call per ray start, in sample
    /// order. The verdicts are those of tracing them one by one.
    fn cast(&self, normal: Vec3, origins: &RayOrigins, scratch: &mut Scratch) {
        let Scratch { batch, pending, fates, rays, .. } = scratch;
        fates.clear();
        fates.resize(batch.len(), Fate::Below);
        rays.clear();
        for p in pending.iter() {
            for i in p.first..p.end {
                let dir = batch.direction(i);
                if normal.dot(dir) <= 0.0 {
                    continue;
                }
                fates[i] = if p.free && origins.normal.dot(dir) >= 0.0 {
                    Fate::Free
                } else if self.shadowed {
                    rays.push(origins, dir, i);
                    Fate::Visible
                } else {
                    Fate::Unshadowed
                };
            }
        }
        rays.cast(self.accel, origins, |i| fates[i] = Fate::Occluded);
    }

    /// Sums J·g over the visible samples `texel.first..texel.end` of `scratch.batch` (their
    /// fates decided by [`Integrator::cast`]); for SH the visible samples are kept in
    /// `scratch.visible`.
    #[inline]
    fn integrate_texel<const N: usize, I: Integrand<N>>(
        &self,
        integrand: &I,
        normal: Vec3,
        texel: &PendingTexel,
        scratch: &mut Scratch,
        counts: &mut Counts,
    ) -> TexelSums<N> {
        let mut sums = TexelSums { jacobian: 0.0, visible: [0.0; N], evaluated: 0, seen: Seen::Unknown };
        scratch.visible.clear();
        for i in texel.first..texel.end {
            let dir = scratch.batch.direction(i);
            let jacobian_f32 = scratch.batch.jacobian[i];
            let jacobian = jacobian_f32 as f64;
            sums.jacobian += jacobian;
            let cos = normal.dot(dir);
            match scratch.fates[i] {
                Fate::Below => {
                    counts.samples_below_horizon += 1;
                    continue;
                }
                Fate::Free => {
                    // What its ray would have seen: adaptive sampling refines the same
                    // texels with and without the skip test.
                    counts.samples_unoccludable += 1;
                    sums.seen = Seen::Visible;
                }
                Fate::Unshadowed => {}
                Fate::Visible => {
                    counts.transport_rays += 1;
                    sums.seen = Seen::Visible;
                }
                Fate::Occluded => {
                    counts.transport_rays += 1;
                    sums.evaluated += 1;
                    sums.seen = Seen::Occluded;
                    continue;
                }
            }
            sums.evaluated += 1;
            let value = integrand.eval(dir, cos, jacobian_f32);
            let weighted = value.map(|v| jacobian * v);
            for (sum, w) in sums.visible.iter_mut().zip(weighted) {
                *sum += w;
            }
            if let Projection::Sh { .. } = self.projection {
                let mut padded = [0.0; 3];
                padded[..N].copy_from_slice(&weighted);
                scratch.visible.push((dir, padded));
            }
        }
        sums
    }

    /// Emits a traced texel ([`Integrator::integrate_texel`]): its column for cube rows, its
    /// visible samples projected onto SH otherwise.
    #[inline]
    fn finish_texel<const N: usize, I: Integrand<N>>(
        &self,
        texel: usize,
        sums: &TexelSums<N>,
        scratch: &mut Scratch,
        emit: &mut impl FnMut(usize, [f64; N]),
    ) {
        if sums.is_zero() {
            return;
        }
        let scale = self.table.solid_angle(texel) * I::NORMALISATION / sums.jacobian;
        match self.projection {
            Projection::Texels => emit(texel, sums.visible.map(|s| s * scale)),
            Projection::Sh { order } => {
                let sh_len = scratch.sh_values.len();
                for &(dir, weighted) in &scratch.visible {
                    formats::sh::eval(order, dir.as_dvec3(), &mut scratch.sh_values);
                    let channels = scratch.sh_sum.chunks_exact_mut(sh_len).zip(&weighted[..N]);
                    for (sums, weighted) in channels {
                        let w = weighted * scale;
                        for (sum, y) in sums.iter_mut().zip(&scratch.sh_values) {
                            *sum += w * y;
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::occluders::BoundsTree;
    use formats::scene::Scene;
    use std::path::PathBuf;

    /// One point's columns (sorted) and counts, its rays cast in batches of at most `limit`
    /// samples (1: one face row, or one refined texel, at a time).
    fn point_row(
        integrator: &Integrator<'_>,
        scene: &Scene,
        bounds: &BoundsTree,
        v: usize,
        limit: usize,
    ) -> (Vec<(usize, f64)>, Counts) {
        let table = integrator.table;
        let mut scratch = Scratch::new(table, integrator.projection, 4);
        scratch.batch_limit = limit;
        scratch.start_output(7, v);
        let normal = scene.normals[v].normalize();
        let origins = RayOrigins::at_vertex(v, scene.positions[v], normal);
        let occluders = bounds.occluders(scene.positions[v], normal, origins.front, Vec::new());
        let (mut rng, mut counts, mut row) = (Rng::for_stream(7, v as u64), Counts::default(), Vec::new());
        integrator.point(normal, &origins, &occluders, &mut rng, &mut scratch, &mut counts, |c, x| row.push((c, x)));
        row.sort_by_key(|&(c, _)| c);
        (row, counts)
    }

    /// The batched casting integrates every texel in the order of one-by-one tracing: a row
    /// whose rays go out one face row (or refined texel) at a time, as before the batches, is
    /// the same bits as one whose rays go out in one call per ray start, with the same counts,
    /// for cube and SH rows, fixed and adaptive sampling, on the bunny's vertices (occluded,
    /// free and below-horizon samples all occur).
    #[test]
    fn batched_rays_give_the_rows_of_row_by_row_rays() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/bunny/bunny_on_plane.gltf");
        let scene = Scene::load(&path).unwrap();
        let accel = SceneAccel::build(&scene);
        let bounds = BoundsTree::new(&scene);
        let table = TexelTable::new(8);
        let cone_tree = TexelConeTree::new(&table);
        let strata = Strata::for_count(4);
        let modes = [
            (TexelSampling::Adaptive { refine: strata }, Projection::Texels),
            (TexelSampling::Fixed(strata), Projection::Texels),
            (TexelSampling::Adaptive { refine: strata }, Projection::Sh { order: 3 }),
        ];
        let mut totals = Counts::default();
        for (sampling, projection) in modes {
            let integrator = Integrator {
                accel: &accel,
                table: &table,
                cone_tree: &cone_tree,
                sampling,
                shadowed: true,
                projection,
            };
            for v in (0..scene.positions.len()).step_by(97) {
                let (one_call, counts) = point_row(&integrator, &scene, &bounds, v, MAX_BATCH_SAMPLES);
                let (row_by_row, row_counts) = point_row(&integrator, &scene, &bounds, v, 1);
                assert_eq!(one_call.len(), row_by_row.len(), "vertex {v} {sampling:?} {projection:?}");
                for (a, b) in one_call.iter().zip(&row_by_row) {
                    assert!(a.0 == b.0 && a.1.to_bits() == b.1.to_bits(), "vertex {v}: {a:?} vs {b:?}");
                }
                assert_eq!(counts, row_counts, "vertex {v} {sampling:?} {projection:?}");
                totals = totals + counts;
            }
        }
        // The comparison covered occluded rays, refined texels and free samples.
        assert!(totals.transport_rays > 10_000 && totals.texels_refined > 100, "{totals:?}");
        assert!(totals.samples_unoccludable > 0 && totals.samples_below_horizon > 0, "{totals:?}");
    }
}
