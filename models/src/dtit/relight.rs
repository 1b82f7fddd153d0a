//! Per-frame relighting (Hašan et al. 2006 §5): direct light at the gathers and the view
//! samples, then indirect = ρ ⊙ F (I + M) B_direct as sparse products in wavelet space.
//!
//! One frame:
//! 1. *Shadow rays*: B_g = ρ_g/π Σ_lights I cos θ / r² V at every gather
//!    ([`trace::lights::direct_diffuse`]); the direct image is the mean of the same over each
//!    pixel's view samples, with visibility per [`ViewVisibility`]: every sample's own shadow
//!    ray (`Exact`), or (`Adaptive`, the default) one ray per 2×2 pixel block whose verdict
//!    is shared with a sample when the four blocks around its pixel agree and lie on the
//!    sample's surface (same normal, same tangent plane), and the sample's own ray otherwise
//!    (shadow boundaries, silhouettes, creases, horizons). Shading (cos θ / r²,
//!    the spot factor) is always evaluated per sample; only the binary visibility is shared,
//!    so the two agree except where an occluder or a gap is smaller than two pixels.
//!    The rays go through a per-frame light buffer per light ([`ShadowAccel::LightBuffer`],
//!    [`trace::light_buffer`], the default) or the scene's BVH ([`ShadowAccel::Bvh`]): the same
//!    rays with the same answers, the buffer testing only the triangles in the ray's direction
//!    cell that lie nearer the light than the point.
//! 2. *Bounces* (B > 1): b₀ = B; b_{k+1} = ρ_g ⊙ (K · W b_k), W the Haar transform of the
//!    gather square; the gather radiance used is Σ_{k<B} b_k = (I + M) B. The first bounce
//!    goes through K, the later ones by default through a precomputed series on clusters of
//!    gathers ([`crate::dtit::transfer::BounceSolver`]).
//! 3. *Final gather*: indirect_p = ρ_p ⊙ (F · W Σ b_k). F and K hold W-transformed rows, and W
//!    is orthonormal, so row · x = (W row) · (W x). Steps 2–3 are [`crate::dtit::transfer`], on
//!    compact in-memory copies of F and K (4 B per coefficient).
//!
//! Everything runs on the current rayon pool. Bind once ([`DtitModel::bind`]) and relight
//! many frames: binding rebuilds the surface points of all samples from the scene.

use super::model::DtitModel;
use super::timings::{ms_since, FrameTimings};
use super::view::ViewSamples;
use crate::error::{ModelError, Result};
use formats::image::RgbImage;
use formats::scene::{Camera, LightKind, PunctualLight, Scene};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;
use trace::camera::{CameraRays, PixelStrata, PrimaryHit};
use trace::light_buffer::{LightBuffer, Occluders, DEFAULT_RESOLUTION};
use trace::lights::spot_factor;
use trace::lights::{
    diffuse_radiance, direct_irradiance_by, direct_irradiance_with, incident, incident_with_spot_factor, light_target,
    shadowed, shadowed_in,
};
use trace::{SceneAccel, SurfacePoint};

/// One relit frame: direct, indirect and their sum, linear radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct DtitFrame {
    pub direct: RgbImage,
    pub indirect: RgbImage,
    pub total: RgbImage,
    pub timings: FrameTimings,
}

/// A model bound to its scene: the surface points of every sample, ready to relight frames.
pub struct DtitRelighter<'a> {
    model: &'a DtitModel,
    accel: &'a SceneAccel,
    gather_points: Vec<SurfacePoint>,
    /// The gathers' footprint points, gather-major, M per gather (empty: none).
    footprint_points: Vec<SurfacePoint>,
    view_points: Vec<Option<SurfacePoint>>,
    visibility: ViewVisibility,
    /// Per view sample: every 2×2 block around its pixel was cast from the sample's own
    /// surface ([`same_surface`]), so it may share their verdict (geometry only: fixed at bind).
    view_shares: Vec<bool>,
    /// The scene's triangles for the per-frame light buffers.
    occluders: Occluders,
    shadow_accel: ShadowAccel,
    /// Extra sub-pixel samples of the direct term at edge pixels (off by default).
    edges: Option<EdgeSampling<'a>>,
    /// [`DtitRelighter::set_edge_refinement`].
    refine_edges: bool,
}

/// Adaptive view samples for the direct term (issue 14; Hašan et al. 2006 take the direct
/// image from the view samples alone, so a hard shadow or a steep spot cone crossing a pixel
/// is resolved by only its S samples). A pixel is an *edge pixel* under a frame's lights when
/// its own samples disagree: they lie on different surfaces (a silhouette or crease inside the
/// pixel: [`same_surface`] fails, or some hit and some do not) and some sample is lit, or on
/// a light one is lit and another dark (shadowed, below the horizon or outside the cone), or
/// the spot factor varies across them by more than [`CONE_TOLERANCE`]. Such a pixel gets `strata.count()` extra jittered sub-pixel camera rays
/// (n × n strata, re-derived from the scene camera, their own shadow rays), and its direct
/// value is the mean over all S + E samples — the same box filter, so the estimate stays
/// unbiased, with E + S samples where the edge is and S elsewhere (under a spot, the mean of
/// the E samples alone, see below). Where the samples agree no ray is added. The extra samples
/// are drawn from the pixel's stream `pixels + p` of `seed` (streams 0..pixels are the view
/// samples'), so a frame is deterministic at any thread count.
///
/// A hard spot cone's edge is far narrower than a stratum of the n × n grid, and a shadow ray
/// per sample costs as much as the camera ray: so under a spot the factor of an extra sample
/// whose stratum the cone's edge crosses (a kink of the factor passes between the pixel's
/// corners, or the factor varies by more than n × [`CONE_TOLERANCE`] over them; then a kink
/// between the stratum's, or more than [`CONE_TOLERANCE`] over them) is the mean over
/// [`FOOTPRINT_SIDE`]² points of the stratum — the camera rays through the centres of a
/// sub-grid, met with the tangent plane of the sample's surface (no ray cast) — while
/// cos θ / r², the albedo and the shadow verdict stay the sample's own (smooth, or resolved by
/// the n × n shadow rays). The E samples then cover the pixel's strata with the cone resolved
/// in each, and the pixel takes their mean alone: the S view samples' point factors would put
/// the aliasing back. Frames lit by point lights alone are unchanged.
struct EdgeSampling<'a> {
    scene: &'a Scene,
    rays: CameraRays<'a>,
    /// The E = n² samples of every edge pixel.
    grid: EdgeGrid,
    /// The (2n)² = 4E more samples of an edge pixel whose E samples disagree on what they see
    /// ([`DtitRelighter::set_edge_refinement`]).
    fine: EdgeGrid,
    seed: u64,
}

/// An n × n jittered grid of samples over a pixel.
struct EdgeGrid {
    strata: PixelStrata,
    /// n: the strata are the cells of an n × n grid.
    side: usize,
}

/// Extra camera rays per edge pixel that `relight` and the viewer cast unless told otherwise
/// (a 3 × 3 jittered grid). Measured on the demo's model (1024 gathers, K = 256, 128², 4 view
/// samples, 8 bounces; two gather seeds, two relight seeds) against Mitsuba's
/// `cornell_point_full` inside its mask: total 3.17 % with none, 2.87–2.93 % with 4,
/// 2.66–2.76 % with 9, 2.59–2.69 % with 16, at 12, 16, 25 and 32 ms per frame on 2 threads.
/// Nine is the fewest that keeps the total under 3 % with a margin; beyond it the indirect
/// term, not the edges, holds the error.
pub const DEFAULT_EDGE_SAMPLES: usize = 9;

/// The most edge samples a pixel may ask for (64²).
pub const MAX_EDGE_SAMPLES: usize = 4096;

/// The camera a DTIT model's view samples were traced from: the one its sidecar's pixel rows
/// name (camera 0 when the sidecar names none), which edge samples must cast from.
pub fn model_camera<'s>(scene: &'s Scene, rows: Option<&formats::sidecar::RowMeaning>) -> Result<&'s Camera> {
    let index = match rows {
        Some(formats::sidecar::RowMeaning::Pixels { camera, .. }) => *camera,
        _ => 0,
    };
    scene.cameras.get(index).ok_or_else(|| {
        ModelError::Parameter(format!("the scene has no camera {index} (the model's), to cast edge samples from"))
    })
}

/// The sub-grid per edge stratum over which a spot's factor is averaged (16 points: with 16
/// edge samples, 256 per pixel, where the steep held-out spot of `bench/dtit/spots.sh` needed
/// about that many full samples).
pub const FOOTPRINT_SIDE: usize = 4;

/// A spot factor that changes by more than this across one pixel's samples makes it an edge
/// pixel (a hard cone, inner = outer, jumps by 1; a soft one varies by a few thousandths per
/// pixel and is left to the S samples).
pub const CONE_TOLERANCE: f64 = 0.05;

/// A light's irradiance at a pixel's lit samples that spans more than this fraction of its
/// largest value makes it an edge pixel: the 1/r² and cosine falloff beside a point light,
/// where S jittered samples estimate a steep ramp (on the Cornell box's ceiling next to its
/// light, 200 of 16384 pixels held 87 % of the direct term's squared error against Mitsuba's
/// `cornell_point_direct`; elsewhere the irradiance varies by a few per cent per pixel).
pub const FALLOFF_TOLERANCE: f64 = 0.1;

/// A 4-neighbour on another surface whose S-sample direct radiance differs by more than this
/// fraction of the larger makes a pixel an edge pixel even when all its own samples agree:
/// a crease or silhouette between a lit and an unlit surface that none of the pixel's S
/// samples straddles (a block's dark face over the lit floor).
pub const NEIGHBOUR_CONTRAST: f64 = 0.5;

/// What answers the frame's shadow rays: the same rays, with the same verdicts, either way.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShadowAccel {
    /// The scene's BVH ([`SceneAccel::occluded`]).
    Bvh,
    /// A light buffer per light and frame with this many cells per cube-face side
    /// ([`trace::light_buffer`]; Haines & Greenberg 1986).
    LightBuffer { resolution: usize },
}

impl Default for ShadowAccel {
    fn default() -> Self {
        ShadowAccel::LightBuffer { resolution: DEFAULT_RESOLUTION }
    }
}

/// How the view samples' shadow rays are chosen (the gathers always trace their own).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ViewVisibility {
    /// One shadow ray per view sample and light.
    Exact,
    /// One ray per 2×2 pixel block and light, shared where the neighbouring blocks agree;
    /// every sample's own ray elsewhere (see the module docs).
    #[default]
    Adaptive,
}

impl DtitModel {
    /// Checks that `scene` is the one the model was built from (content hash, triangle
    /// indices) and rebuilds the sample points. `accel` must be built from `scene`.
    pub fn bind<'a>(&'a self, scene: &Scene, accel: &'a SceneAccel) -> Result<DtitRelighter<'a>> {
        if scene.content_hash != self.scene_hash {
            return Err(ModelError::dtit_scene(
                &scene.source,
                format!(
                    "scene content hash {} differs from the model's {} (the model was built from another scene)",
                    scene.content_hash, self.scene_hash
                ),
            ));
        }
        let triangles = scene.triangles.len();
        let locations = self.gathers.iter().chain(&self.gather_footprint).chain(self.view.locations.iter().flatten());
        if let Some(l) = locations.clone().find(|l| l.triangle as usize >= triangles) {
            return Err(ModelError::dtit_scene(
                &scene.source,
                format!("model sample on triangle {} of {triangles}", l.triangle),
            ));
        }
        let gather_points = self.gathers.par_iter().map(|l| l.point(scene, accel)).collect();
        let footprint_points = self.gather_footprint.par_iter().map(|l| l.point(scene, accel)).collect();
        let view_points: Vec<Option<SurfacePoint>> =
            self.view.locations.par_iter().map(|l| l.map(|l| l.point(scene, accel))).collect();
        let view_shares = BlockGrid::new(&self.view).view_shares(&view_points);
        Ok(DtitRelighter {
            model: self,
            accel,
            gather_points,
            footprint_points,
            view_points,
            view_shares,
            visibility: ViewVisibility::default(),
            occluders: Occluders::new(scene),
            shadow_accel: ShadowAccel::default(),
            edges: None,
            refine_edges: true,
        })
    }

    /// Binds and relights one frame (for a sequence, [`DtitModel::bind`] once and call
    /// [`DtitRelighter::relight`] per frame).
    pub fn relight(&self, accel: &SceneAccel, scene: &Scene, lights: &[PunctualLight]) -> Result<DtitFrame> {
        Ok(self.bind(scene, accel)?.relight(lights))
    }
}

impl<'a> DtitRelighter<'a> {
    /// Adds `extra` = n² jittered camera rays of `camera` (the model's, in `scene`, the bound
    /// scene) at each frame's edge pixels ([`EdgeSampling`]); `extra` = 0 turns them off (the
    /// default: the direct image from the S stored view samples only).
    pub fn set_edge_samples(&mut self, scene: &'a Scene, camera: &'a Camera, extra: usize, seed: u64) -> Result<()> {
        if extra == 0 {
            self.edges = None;
            return Ok(());
        }
        let (width, height) = (self.model.view.width, self.model.view.height);
        let strata = PixelStrata::square_view(width, height, extra).map_err(|_| {
            ModelError::Parameter(format!(
                "{extra} edge samples: must be a square number (1, 4, 9, 16, …) for the n×n jittered grid"
            ))
        })?;
        // `square_view` has checked that `extra` is n².
        let side = extra.isqrt();
        self.edges = Some(EdgeSampling {
            scene,
            rays: CameraRays::new(camera, width, height),
            grid: EdgeGrid { strata, side },
            fine: EdgeGrid { strata: PixelStrata::Square(2 * side), side: 2 * side },
            seed,
        });
        Ok(())
    }

    /// Whether an edge pixel whose E samples disagree on a light (lit for some, shadowed for
    /// others) or on meeting the scene gets 4E more on the next finer grid (on by default; no
    /// effect without edge samples). Such a pixel straddles a hard shadow or silhouette edge,
    /// whose covered fraction E samples estimate to about 1/E; elsewhere the E samples agree
    /// and nothing is added. Measured on the demo's DTIT model at 128² (`bench/dtit/spots.sh`'s
    /// references): direct error under the Cornell spot 7.48 → 4.68 % at E = 9 and 4.64 →
    /// 2.91 % at E = 16, about the cost of E alone; 36 everywhere gives 2.94 %.
    pub fn set_edge_refinement(&mut self, refine: bool) {
        self.refine_edges = refine;
    }
}

impl DtitRelighter<'_> {
    /// Relights one frame under `lights` (world space; see [`trace::lights`]).
    pub fn relight(&self, lights: &[PunctualLight]) -> DtitFrame {
        let model = self.model;
        let view = &model.view;
        let (width, height) = (view.width, view.height);
        let mut timings = FrameTimings::default();

        let start = Instant::now();
        let shadows = self.light_shadows(lights);
        let (gather_direct, gather_rays) = self.gather_radiance(lights, &shadows);
        let (direct_pixels, view_rays, [edge_pixels, refined_pixels]) = self.direct_view(lights, &shadows);
        timings.shadow_ms = ms_since(start);
        timings.edge_pixels = edge_pixels;
        timings.refined_pixels = refined_pixels;
        timings.shadow_rays = gather_rays + view_rays;

        // Indirect = ρ_p ⊙ F·W (I + M) B ([`crate::dtit::transfer`]).
        let indirect_pixels = model.transfer().indirect(&gather_direct, &mut timings);

        let total_pixels =
            direct_pixels.iter().zip(&indirect_pixels).map(|(d, i)| [d[0] + i[0], d[1] + i[1], d[2] + i[2]]).collect();
        let image = |pixels| RgbImage { width, height, pixels };
        DtitFrame {
            direct: image(direct_pixels),
            indirect: image(indirect_pixels),
            total: image(total_pixels),
            timings,
        }
    }

    /// Chooses how view samples trace their shadow rays (default [`ViewVisibility::Adaptive`]).
    pub fn set_view_visibility(&mut self, visibility: ViewVisibility) {
        self.visibility = visibility;
    }

    /// Chooses what answers the shadow rays (default [`ShadowAccel::LightBuffer`] at
    /// [`DEFAULT_RESOLUTION`]).
    pub fn set_shadow_accel(&mut self, shadow_accel: ShadowAccel) {
        self.shadow_accel = shadow_accel;
    }

    /// This frame's shadow-ray oracle of every light (building the light buffers).
    fn light_shadows<'s>(&'s self, lights: &'s [PunctualLight]) -> Vec<LightShadows<'s>> {
        lights
            .iter()
            .map(|light| match self.shadow_accel {
                ShadowAccel::Bvh => LightShadows::Bvh(self.accel, light),
                ShadowAccel::LightBuffer { resolution } => {
                    LightShadows::Buffer(LightBuffer::build(&self.occluders, light_target(light), resolution))
                }
            })
            .collect()
    }

    /// Direct radiance ρ/π E leaving every gather (as [`trace::lights::direct_diffuse`]) and
    /// the number of shadow rays cast. With footprints ([`DtitModel::gather_footprint`]) a
    /// gather's value is the mean of ρ/π E · V over its M footprint points, each with its own
    /// albedo, normal and shadow rays: the stratified estimate of its stratum's mean radiance
    /// (the gather point alone is the one-sample estimate, so the mean stays the same, but a
    /// spot cone's or a shadow's edge crossing the stratum no longer decides it by one point).
    fn gather_radiance(&self, lights: &[PunctualLight], shadows: &[LightShadows<'_>]) -> (Vec<[f32; 3]>, u64) {
        let radiance = |p: &SurfacePoint, rays: &mut u32| {
            let e = direct_irradiance_by(p, lights, |k, direction| {
                *rays += 1;
                shadows[k].shadowed(p, direction)
            });
            diffuse_radiance(p.albedo, e)
        };
        let m = self.model.footprint_points();
        let lit: Vec<([f32; 3], u32)> = if self.footprint_points.is_empty() {
            self.gather_points
                .par_iter()
                .with_min_len(256)
                .map(|p| {
                    let mut rays = 0;
                    (radiance(p, &mut rays), rays)
                })
                .collect()
        } else {
            self.footprint_points
                .par_chunks(m)
                .with_min_len(64)
                .map(|points| {
                    let mut rays = 0;
                    let mut sum = [0.0f64; 3];
                    for p in points {
                        let l = radiance(p, &mut rays);
                        for c in 0..3 {
                            sum[c] += f64::from(l[c]);
                        }
                    }
                    (sum.map(|s| (s / m as f64) as f32), rays)
                })
                .collect()
        };
        let rays = lit.iter().map(|&(_, r)| u64::from(r)).sum();
        (lit.into_iter().map(|(l, _)| l).collect(), rays)
    }

    /// The direct image: per pixel, the mean over its view samples (and its edge samples) of
    /// ρ/π Σ_lights E · V;
    /// and the number of shadow rays cast and of edge pixels sampled further.
    fn direct_view(&self, lights: &[PunctualLight], shadows: &[LightShadows<'_>]) -> (Vec<[f32; 3]>, u64, [u64; 2]) {
        let view = &self.model.view;
        let (width, height, spp) = (view.width, view.height, view.samples_per_pixel);
        let blocks = BlockGrid::new(view);
        // Per light, the verdict of every 2×2 block's sample (None where no light arrives).
        let verdicts: Vec<Vec<Option<bool>>> = match self.visibility {
            ViewVisibility::Exact => Vec::new(),
            ViewVisibility::Adaptive => lights
                .iter()
                .zip(shadows)
                .map(|(light, shadows)| {
                    (0..blocks.len())
                        .into_par_iter()
                        .with_min_len(64)
                        .map(|b| {
                            let p = self.view_points[blocks.sample(b)].as_ref()?;
                            let inc = incident(light, p.position, p.shading_normal)?;
                            Some(!shadows.shadowed(p, inc.direction))
                        })
                        .collect()
                })
                .collect(),
        };
        let block_rays: usize = verdicts.iter().map(|v| v.iter().flatten().count()).sum();
        // Pass 1: the S view samples of every pixel (their sum), and what they saw.
        let pixels: Vec<ViewPixel> = (0..width * height)
            .into_par_iter()
            .with_min_len(64)
            .map(|pixel| {
                let (x, y) = (pixel % width, pixel / width);
                let mut rays = 0;
                let mut mean = [0.0f64; 3];
                // Per light, what the samples saw (for the edge test): dark and/or lit, and the
                // range of the spot factor.
                let mut seen = EdgeTest::new(self.edges.is_some(), lights.len());
                for s in pixel * spp..(pixel + 1) * spp {
                    let Some(point) = self.view_points[s].as_ref() else {
                        seen.surface(None);
                        continue;
                    };
                    seen.surface(Some(point));
                    // Σ_lights E · V at this sample, lights in order.
                    let mut e = [0.0f64; 3];
                    for (k, light) in lights.iter().enumerate() {
                        let Some(inc) = incident(light, point.position, point.shading_normal) else {
                            seen.record(k, light, point, None);
                            continue;
                        };
                        let block_verdict = verdicts.get(k).and_then(|v| {
                            let shared = if self.view_shares[s] { blocks.agreed(v, x, y) } else { None };
                            shared.or_else(|| blocks.own(v, s))
                        });
                        let lit = block_verdict.unwrap_or_else(|| {
                            rays += 1;
                            !shadows[k].shadowed(point, inc.direction)
                        });
                        seen.record(k, light, point, Some(lit));
                        if lit {
                            seen.lit(k, inc.irradiance);
                            for (e, i) in e.iter_mut().zip(inc.irradiance) {
                                *e += i;
                            }
                        }
                    }
                    let l = diffuse_radiance(point.albedo, e);
                    for c in 0..3 {
                        mean[c] += f64::from(l[c]);
                    }
                }
                ViewPixel {
                    sum: mean,
                    rays,
                    edge: seen.is_edge(),
                    signature: seen.signature(),
                    first: seen.first_surface(),
                }
            })
            .collect();
        // Pass 2: edge samples where the pixel's own samples disagree, or where a 4-neighbour
        // saw the lights otherwise or lies on another surface at a contrast (an edge that none
        // of the pixel's S samples straddles); the mean of all samples.
        let differs = |p: usize, q: usize| {
            let (a, b) = (&pixels[p], &pixels[q]);
            if a.signature != b.signature {
                return true;
            }
            let (Some(pa), Some(pb)) = (&a.first, &b.first) else { return false };
            let (ya, yb) = (a.sum.iter().sum::<f64>(), b.sum.iter().sum::<f64>());
            !same_surface(pa, pb) && (ya - yb).abs() > NEIGHBOUR_CONTRAST * ya.max(yb)
        };
        let cones: Vec<Option<SpotCone<'_>>> =
            lights.iter().map(|l| (l.kind != LightKind::Point).then(|| SpotCone::new(l))).collect();
        let spot_frame = cones.iter().any(Option::is_some);
        let resolved: Vec<([f32; 3], u32, bool, bool)> = (0..width * height)
            .into_par_iter()
            .with_min_len(64)
            .map(|pixel| {
                let ViewPixel { sum: mut mean, mut rays, edge: own_edge, .. } = pixels[pixel];
                let (x, y) = (pixel % width, pixel / width);
                let (mut samples, mut refined) = (spp, false);
                let edge = self.edges.as_ref().filter(|_| {
                    own_edge
                        || (x > 0 && differs(pixel, pixel - 1))
                        || (x + 1 < width && differs(pixel, pixel + 1))
                        || (y > 0 && differs(pixel, pixel - width))
                        || (y + 1 < height && differs(pixel, pixel + width))
                });
                if let Some(edges) = edge {
                    let (mut extra, mut extra_rays, mixed) =
                        self.edge_samples(edges, &edges.grid, pixel, pixel, lights, &cones, shadows);
                    let mut extra_count = edges.grid.strata.count();
                    // Where the E samples disagree on a light or on meeting the scene, the
                    // pixel straddles a shadow or silhouette edge whose coverage E samples
                    // estimate to about 1/E: 4E more, on the next finer grid, join them.
                    refined = mixed && self.refine_edges;
                    if refined {
                        let (fine, stream) = (&edges.fine, self.model.view.pixels() + pixel);
                        let (more, more_rays, _) =
                            self.edge_samples(edges, fine, pixel, stream, lights, &cones, shadows);
                        for c in 0..3 {
                            extra[c] += more[c];
                        }
                        extra_rays += more_rays;
                        extra_count += fine.strata.count();
                    }
                    if spot_frame {
                        // The E samples cover the pixel's strata on their own, their cone
                        // resolved per stratum; the S point samples would put back the
                        // aliasing (steep spot of bench/dtit/spots.sh at E = 16: direct
                        // 25.6 % with them, 2.5 % without).
                        (mean, samples) = ([0.0; 3], 0);
                    }
                    for c in 0..3 {
                        mean[c] += extra[c];
                    }
                    rays += extra_rays;
                    samples += extra_count;
                }
                (mean.map(|m| (m / samples as f64) as f32), rays, edge.is_some(), refined)
            })
            .collect();
        let rays = block_rays as u64 + resolved.iter().map(|&(_, r, _, _)| u64::from(r)).sum::<u64>();
        let edge_pixels = resolved.iter().filter(|&&(_, _, edge, _)| edge).count() as u64;
        let refined_pixels = resolved.iter().filter(|&&(_, _, _, refined)| refined).count() as u64;
        (resolved.into_iter().map(|(p, _, _, _)| p).collect(), rays, [edge_pixels, refined_pixels])
    }

    /// The sum of ρ/π Σ_lights E · V over the jittered samples of `grid` in edge pixel `pixel`
    /// (their own primary and shadow rays, drawn from the pixel's stream `stream`; a sample
    /// that escapes or meets a back face adds 0), the shadow rays cast, and whether the
    /// samples disagree: some meet a front surface and some do not, or a light is seen by some
    /// and shadowed for others.
    #[allow(clippy::too_many_arguments)]
    fn edge_samples(
        &self,
        edges: &EdgeSampling<'_>,
        grid: &EdgeGrid,
        pixel: usize,
        stream: usize,
        lights: &[PunctualLight],
        cones: &[Option<SpotCone<'_>>],
        shadows: &[LightShadows<'_>],
    ) -> ([f64; 3], u32, bool) {
        let (i, j) = edges.rays.pixel(pixel);
        let mut rng = CameraRays::pixel_stream(edges.seed, self.model.view.pixels() + stream);
        // What the samples saw: a front surface or not, and per light lit or shadowed.
        let (mut fronts, mut misses) = (0usize, 0usize);
        let mut verdicts: Vec<[bool; 2]> = vec![[false; 2]; lights.len()];
        let footprint = cones.iter().any(Option::is_some).then(|| PixelFootprint::new(&edges.rays, (i, j)));
        // Per light: whether the cone's edge crosses this pixel at all (decided on the first
        // sample's plane, over the pixel's corners), so that only such pixels pay for strata.
        let mut crossed: Vec<Option<bool>> = vec![None; lights.len()];
        let (mut sum, mut rays) = ([0.0f64; 3], 0);
        for k in 0..grid.strata.count() {
            let dir = edges.rays.sample_direction(i, j, k, &grid.strata, &mut rng).as_vec3();
            let PrimaryHit::Front(seen) = edges.rays.first_hit(edges.scene, self.accel, dir) else {
                misses += 1;
                continue;
            };
            fronts += 1;
            let point = &seen.surface;
            let incident_of = |light: usize, l: &PunctualLight| match (&cones[light], &footprint) {
                (Some(cone), Some(footprint)) => {
                    let plane = PlaneFactor::new(cone, footprint, point);
                    // On the ramp alone (no kink inside), a pixel whose factor varies by at most
                    // n × the tolerance varies by about the tolerance at most over each of its
                    // n × n strata: a soft cone's pixels pay nothing.
                    let crossed = *crossed[light].get_or_insert_with(|| {
                        plane.varies_over([0.0, 0.0, 1.0, 1.0], CONE_TOLERANCE * grid.side as f64)
                    });
                    let stratum = grid.stratum(k);
                    if crossed && plane.varies_over(stratum, CONE_TOLERANCE) {
                        incident_with_spot_factor(l, point.position, point.shading_normal, plane.mean_over(stratum))
                    } else {
                        incident(l, point.position, point.shading_normal)
                    }
                }
                _ => incident(l, point.position, point.shading_normal),
            };
            let e = direct_irradiance_with(lights, incident_of, |light, direction| {
                rays += 1;
                let shadowed = shadows[light].shadowed(point, direction);
                verdicts[light][usize::from(shadowed)] = true;
                shadowed
            });
            let l = diffuse_radiance(point.albedo, e);
            for c in 0..3 {
                sum[c] += f64::from(l[c]);
            }
        }
        let mixed = (fronts > 0 && misses > 0) || verdicts.iter().any(|&[lit, shadowed]| lit && shadowed);
        (sum, rays, mixed)
    }

    /// Direct radiance leaving every gather under `lights` (gather order), for inspection.
    pub fn gather_direct(&self, lights: &[PunctualLight]) -> Vec<[f32; 3]> {
        self.gather_radiance(lights, &self.light_shadows(lights)).0
    }
}

/// One pixel's footprint as the camera sees it: the points where the rays through its four
/// corners meet the plane one unit from the eye along its centre ray, so that the ray
/// through any offset (fx, fy) is the eye towards their bilinear blend (a pixel is far too
/// small for the projective distortion of that blend to matter to a quadrature).
struct PixelFootprint {
    eye: glam::DVec3,
    corners: [glam::DVec3; 4],
}

impl PixelFootprint {
    fn new(rays: &CameraRays<'_>, (i, j): (usize, usize)) -> PixelFootprint {
        let eye = rays.eye().as_dvec3();
        let centre = rays.direction(i, j, 0.5, 0.5);
        let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].map(|(fx, fy)| {
            let d = rays.direction(i, j, fx, fy);
            d / d.dot(centre)
        });
        PixelFootprint { eye, corners }
    }

    /// A direction (not unit) of the ray through offset (fx, fy) ∈ [0, 1]² of the pixel.
    fn direction(&self, fx: f64, fy: f64) -> glam::DVec3 {
        let [c00, c10, c01, c11] = self.corners;
        (c00 * (1.0 - fx) + c10 * fx) * (1.0 - fy) + (c01 * (1.0 - fx) + c11 * fx) * fy
    }
}

/// [`spot_factor`] with the cone's cosines precomputed: 1 and 0 without an arc cosine, the
/// ramp between by `spot_factor` itself.
struct SpotCone<'l> {
    light: &'l PunctualLight,
    axis: glam::DVec3,
    cos_inner: f64,
    cos_outer: f64,
}

impl SpotCone<'_> {
    fn new(light: &PunctualLight) -> SpotCone<'_> {
        let axis = glam::DVec3::from(light.direction);
        SpotCone { light, axis, cos_inner: light.inner_cone_angle.cos(), cos_outer: light.outer_cone_angle.cos() }
    }

    /// The factor toward unit `to_point`.
    fn factor(&self, to_point: glam::DVec3) -> f64 {
        let c = self.axis.dot(to_point);
        if c > self.cos_inner {
            1.0
        } else if c < self.cos_outer {
            0.0
        } else {
            spot_factor(self.light, to_point)
        }
    }
}

/// The spot factor of one light on the tangent plane of one edge sample's surface point, at
/// the points where the camera rays through a pixel's footprint meet that plane.
struct PlaneFactor<'c> {
    cone: &'c SpotCone<'c>,
    footprint: &'c PixelFootprint,
    point: glam::DVec3,
    normal: glam::DVec3,
}

impl<'c> PlaneFactor<'c> {
    fn new(cone: &'c SpotCone<'c>, footprint: &'c PixelFootprint, point: &SurfacePoint) -> PlaneFactor<'c> {
        PlaneFactor { cone, footprint, point: point.position.as_dvec3(), normal: point.geometric_normal.as_dvec3() }
    }

    /// The unit direction from the light to where the camera ray through offset (fx, fy) of
    /// the pixel meets the plane (`None`: the ray is parallel to it, or meets it behind the eye).
    fn to_point(&self, fx: f64, fy: f64) -> Option<glam::DVec3> {
        let (eye, d) = (self.footprint.eye, self.footprint.direction(fx, fy));
        let t = self.normal.dot(self.point - eye) / self.normal.dot(d);
        (t > 0.0 && t.is_finite())
            .then(|| (eye + t * d - glam::DVec3::from(self.cone.light.position)).normalize_or_zero())
    }

    /// The factor at the sample's point itself.
    fn own(&self) -> f64 {
        spot_factor(self.cone.light, (self.point - glam::DVec3::from(self.cone.light.position)).normalize_or_zero())
    }

    /// Whether the factor's mean over the offsets [x0, x1] × [y0, y1] may differ from its value
    /// at a point inside: a kink (the inner or the outer cone) passes between the rectangle's
    /// corners, or a corner is off the plane, or the corners lie on the ramp between the kinks
    /// with factors more than `tolerance` apart. Inside or outside both cones the factor is
    /// constant, and no arc cosine is taken.
    fn varies_over(&self, [x0, y0, x1, y1]: [f64; 4], tolerance: f64) -> bool {
        let mut corners = [glam::DVec3::ZERO; 4];
        for (c, (fx, fy)) in corners.iter_mut().zip([(x0, y0), (x1, y0), (x0, y1), (x1, y1)]) {
            let Some(to_point) = self.to_point(fx, fy) else { return true };
            *c = to_point;
        }
        let cosines = corners.map(|c| self.cone.axis.dot(c));
        let straddles = |cut: f64| cosines.iter().any(|&c| c > cut) && cosines.iter().any(|&c| c <= cut);
        if straddles(self.cone.cos_inner) || straddles(self.cone.cos_outer) {
            return true;
        }
        if cosines[0] > self.cone.cos_inner || cosines[0] < self.cone.cos_outer {
            return false;
        }
        let factors = corners.map(|c| self.cone.factor(c));
        let (lo, hi) = factors.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &f| (lo.min(f), hi.max(f)));
        hi - lo > tolerance
    }

    /// The mean factor over [`FOOTPRINT_SIDE`]² sub-cell centres of [x0, x1] × [y0, y1].
    fn mean_over(&self, [x0, y0, x1, y1]: [f64; 4]) -> f64 {
        let m = FOOTPRINT_SIDE as f64;
        let mut sum = 0.0;
        for b in 0..FOOTPRINT_SIDE {
            for a in 0..FOOTPRINT_SIDE {
                let to_point =
                    self.to_point(x0 + (x1 - x0) * (a as f64 + 0.5) / m, y0 + (y1 - y0) * (b as f64 + 0.5) / m);
                // A ray that misses the plane counts the sample's own factor.
                sum += to_point.map_or_else(|| self.own(), |to_point| self.cone.factor(to_point));
            }
        }
        sum / (m * m)
    }
}

impl EdgeGrid {
    /// The offsets [x0, y0, x1, y1] of stratum k of the n × n grid.
    fn stratum(&self, k: usize) -> [f64; 4] {
        let n = self.side as f64;
        let (cx, cy) = ((k % self.side) as f64, (k / self.side) as f64);
        [cx / n, cy / n, (cx + 1.0) / n, (cy + 1.0) / n]
    }
}

/// One pixel's S view samples under a frame's lights (pass 1 of the direct image).
#[derive(Clone, Copy)]
struct ViewPixel {
    /// Σ ρ/π E · V over the samples.
    sum: [f64; 3],
    /// Shadow rays cast.
    rays: u32,
    /// The samples disagree ([`EdgeTest::is_edge`]).
    edge: bool,
    /// [`EdgeTest::signature`].
    signature: u64,
    /// The surface the first sample saw.
    first: Option<SurfacePoint>,
}

/// What one pixel's view samples saw of each light, for the edge test of [`EdgeSampling`].
struct EdgeTest {
    active: bool,
    /// The first sample's surface (`Some(None)`: it saw nothing), and whether a later one lay
    /// on another surface (a silhouette or crease inside the pixel).
    first: Option<Option<SurfacePoint>>,
    geometry: bool,
    /// Per light: bit 0 a sample is dark (no light arrives, or its shadow ray is blocked), bit
    /// 1 a sample is lit.
    verdicts: Vec<u8>,
    /// Per light: the least and greatest spot factor of the samples it reaches.
    factors: Vec<[f64; 2]>,
    /// Per light: the least and greatest irradiance (summed over channels) of the lit samples.
    irradiance: Vec<[f64; 2]>,
}

impl EdgeTest {
    /// Records nothing (and allocates nothing) unless `active`.
    fn new(active: bool, lights: usize) -> EdgeTest {
        let n = if active { lights } else { 0 };
        EdgeTest {
            active,
            first: None,
            geometry: false,
            verdicts: vec![0; n],
            factors: vec![[f64::INFINITY, f64::NEG_INFINITY]; n],
            irradiance: vec![[f64::INFINITY, f64::NEG_INFINITY]; n],
        }
    }

    /// Records the surface a sample saw (`None`: it escaped or met a back face, so it is dark
    /// under every light).
    fn surface(&mut self, point: Option<&SurfacePoint>) {
        if !self.active {
            return;
        }
        if point.is_none() {
            self.verdicts.iter_mut().for_each(|v| *v |= 1);
        }
        match (&self.first, point) {
            (None, _) => self.first = Some(point.copied()),
            (Some(None), None) => {}
            (Some(Some(first)), Some(point)) if same_surface(first, point) => {}
            _ => self.geometry = true,
        }
    }

    fn record(&mut self, k: usize, light: &PunctualLight, point: &SurfacePoint, lit: Option<bool>) {
        let Some(verdicts) = self.verdicts.get_mut(k) else { return };
        // No light arriving (horizon, cone, range) and a blocked ray both leave the sample
        // dark: only dark against lit is an edge.
        *verdicts |= if lit == Some(true) { 2 } else { 1 };
        if light.kind != LightKind::Point {
            let to_point = (point.position.as_dvec3() - glam::DVec3::from(light.position)).normalize_or_zero();
            let f = spot_factor(light, to_point);
            let range = &mut self.factors[k];
            *range = [range[0].min(f), range[1].max(f)];
        }
    }

    /// Records the irradiance `e` that light `k` brings to a lit sample.
    fn lit(&mut self, k: usize, e: [f64; 3]) {
        let Some(range) = self.irradiance.get_mut(k) else { return };
        let e: f64 = e.iter().sum();
        *range = [range[0].min(e), range[1].max(e)];
    }

    /// The surface the first sample saw (`None`: it saw nothing, or the test is off).
    fn first_surface(&self) -> Option<SurfacePoint> {
        self.first.flatten()
    }

    /// The verdicts of the first 32 lights, two bits each (0 when the test is off).
    fn signature(&self) -> u64 {
        self.verdicts.iter().take(32).enumerate().fold(0, |sig, (k, &v)| sig | u64::from(v) << (2 * k))
    }

    /// The samples lie on different surfaces and some is lit, disagree on some light (dark or
    /// lit), its spot factor varies by more than [`CONE_TOLERANCE`] across them, or its
    /// irradiance at the lit ones by more than [`FALLOFF_TOLERANCE`] of the largest.
    fn is_edge(&self) -> bool {
        let lit = self.verdicts.iter().any(|v| v & 2 != 0);
        (self.geometry && lit)
            || self.verdicts.iter().any(|v| v.count_ones() > 1)
            || self.factors.iter().any(|[lo, hi]| hi - lo > CONE_TOLERANCE)
            || self.irradiance.iter().any(|[lo, hi]| hi - lo > FALLOFF_TOLERANCE * hi)
    }
}

/// One light's shadow rays for a frame: through the BVH, or through its light buffer.
enum LightShadows<'s> {
    Bvh(&'s SceneAccel, &'s PunctualLight),
    Buffer(LightBuffer<'s>),
}

impl LightShadows<'_> {
    /// `true` when the segment from `point` toward the light (unit `direction`) is blocked.
    fn shadowed(&self, point: &SurfacePoint, direction: Vec3) -> bool {
        match self {
            LightShadows::Bvh(accel, light) => shadowed(accel, point, light, direction),
            LightShadows::Buffer(buffer) => shadowed_in(buffer, point, direction),
        }
    }
}

/// The 2×2 pixel blocks of [`ViewVisibility::Adaptive`]: block b's verdict is that of sample 0
/// of its top-left pixel. A sample shares the verdict of the (up to) four blocks around its
/// pixel when they agree and all lie on the sample's surface (so a silhouette never shares).
struct BlockGrid {
    blocks_x: usize,
    blocks_y: usize,
    width: usize,
    spp: usize,
}

impl BlockGrid {
    fn new(view: &ViewSamples) -> BlockGrid {
        BlockGrid {
            blocks_x: view.width.div_ceil(2),
            blocks_y: view.height.div_ceil(2),
            width: view.width,
            spp: view.samples_per_pixel,
        }
    }

    fn len(&self) -> usize {
        self.blocks_x * self.blocks_y
    }

    /// The view sample that speaks for block `b`.
    fn sample(&self, b: usize) -> usize {
        ((b / self.blocks_x) * 2 * self.width + (b % self.blocks_x) * 2) * self.spp
    }

    /// The blocks around pixel (x, y) (those inside the grid).
    fn around(&self, x: usize, y: usize) -> impl Iterator<Item = usize> + '_ {
        let (bx, by) = (x / 2, y / 2);
        [(bx, by), (bx + 1, by), (bx, by + 1), (bx + 1, by + 1)]
            .into_iter()
            .filter(|&(cx, cy)| cx < self.blocks_x && cy < self.blocks_y)
            .map(|(cx, cy)| cy * self.blocks_x + cx)
    }

    /// Per view sample: whether every block around its pixel speaks from a point on the
    /// sample's surface.
    fn view_shares(&self, points: &[Option<SurfacePoint>]) -> Vec<bool> {
        (0..points.len())
            .into_par_iter()
            .with_min_len(256)
            .map(|s| {
                let Some(point) = &points[s] else { return false };
                let pixel = s / self.spp;
                self.around(pixel % self.width, pixel / self.width)
                    .all(|b| points[self.sample(b)].as_ref().is_some_and(|block| same_surface(block, point)))
            })
            .collect()
    }

    /// The verdict all blocks around pixel (x, y) agree on, if they all have one and agree.
    fn agreed(&self, verdicts: &[Option<bool>], x: usize, y: usize) -> Option<bool> {
        let mut agreed = None;
        for b in self.around(x, y) {
            let v = verdicts[b]?;
            if agreed.is_some_and(|w| w != v) {
                return None;
            }
            agreed = Some(v);
        }
        agreed
    }

    /// Sample `s`'s own verdict when it is the one that speaks for its block (its ray was
    /// already cast for the block).
    fn own(&self, verdicts: &[Option<bool>], s: usize) -> Option<bool> {
        let pixel = s / self.spp;
        let (x, y) = (pixel % self.width, pixel / self.width);
        if !s.is_multiple_of(self.spp) || x % 2 != 0 || y % 2 != 0 {
            return None;
        }
        verdicts[(y / 2) * self.blocks_x + x / 2]
    }
}

/// `true` when `point` lies (within ~3°) in the tangent plane of `block` and faces the same way:
/// the two are on one smooth surface, not across a silhouette or a crease.
fn same_surface(block: &SurfacePoint, point: &SurfacePoint) -> bool {
    let offset = point.position - block.position;
    block.shading_normal.dot(point.shading_normal) > 0.99
        && block.shading_normal.dot(offset).abs() <= 0.05 * offset.length()
}
