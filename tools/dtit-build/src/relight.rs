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
//! 2. *Bounces* (B > 1): b₀ = B; b_{k+1} = ρ_g ⊙ (K · W b_k), W the Haar transform of the
//!    gather square; the gather radiance used is Σ_{k<B} b_k = (I + M) B.
//! 3. *Final gather*: indirect_p = ρ_p ⊙ (F · W Σ b_k). F and K hold W-transformed rows, and W
//!    is orthonormal, so row · x = (W row) · (W x).
//!
//! Everything runs on the current rayon pool. Bind once ([`DtitModel::bind`]) and relight
//! many frames: binding rebuilds the surface points of all samples from the scene.

use crate::error::{DtitError, Result};
use crate::model::DtitModel;
use formats::haar::{forward_face, HaarScratch};
use formats::image::RgbImage;
use formats::npz::CsrMatrix;
use formats::scene::{PunctualLight, Scene};
use rayon::prelude::*;
use std::time::Instant;
use trace::lights::{diffuse_radiance, direct_diffuse, incident, shadowed, Incident};
use trace::{SceneAccel, SurfacePoint};

/// Where one frame's time went, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// Direct light at gathers and view samples (shadow rays and shading).
    pub shadow_ms: f64,
    /// Haar transforms of the gather vectors.
    pub transform_ms: f64,
    /// Sparse matrix–vector products (F, and K per extra bounce).
    pub matvec_ms: f64,
    /// Shadow rays cast.
    pub shadow_rays: u64,
}

impl FrameTimings {
    pub fn total_ms(&self) -> f64 {
        self.shadow_ms + self.transform_ms + self.matvec_ms
    }
}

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
    view_points: Vec<Option<SurfacePoint>>,
    visibility: ViewVisibility,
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
            return Err(DtitError::model(
                &scene.source,
                format!(
                    "scene content hash {} differs from the model's {} (the model was built from another scene)",
                    scene.content_hash, self.scene_hash
                ),
            ));
        }
        let triangles = scene.triangles.len();
        let locations = self.gathers.iter().chain(self.view.locations.iter().flatten());
        if let Some(l) = locations.clone().find(|l| l.triangle as usize >= triangles) {
            return Err(DtitError::model(&scene.source, format!("model sample on triangle {} of {triangles}", l.triangle)));
        }
        let gather_points = self.gathers.par_iter().map(|l| l.point(scene, accel)).collect();
        let view_points = self.view.locations.par_iter().map(|l| l.map(|l| l.point(scene, accel))).collect();
        Ok(DtitRelighter { model: self, accel, gather_points, view_points, visibility: ViewVisibility::default() })
    }

    /// Binds and relights one frame (for a sequence, [`DtitModel::bind`] once and call
    /// [`DtitRelighter::relight`] per frame).
    pub fn relight(&self, accel: &SceneAccel, scene: &Scene, lights: &[PunctualLight]) -> Result<DtitFrame> {
        Ok(self.bind(scene, accel)?.relight(lights))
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
        let rays_before = self.accel.rays_cast();
        let gather_direct: Vec<[f32; 3]> =
            self.gather_points.par_iter().with_min_len(256).map(|p| direct_diffuse(self.accel, p, lights)).collect();
        let direct_pixels = self.direct_view(lights);
        timings.shadow_ms = ms_since(start);
        timings.shadow_rays = self.accel.rays_cast() - rays_before;

        // (I + M) B as the Neumann series Σ_{k<B} b_k.
        let mut gather_total = gather_direct.clone();
        if let Some(k) = &model.bounce {
            let mut current = gather_direct;
            for _ in 1..model.bounces {
                let start = Instant::now();
                let wavelet = haar_rgb(&current, model.gather_side);
                timings.transform_ms += ms_since(start);
                let start = Instant::now();
                current = sparse_times(k, &wavelet);
                for (b, albedo) in current.iter_mut().zip(&model.gather_albedo) {
                    for c in 0..3 {
                        b[c] *= albedo[c];
                    }
                }
                for (t, b) in gather_total.iter_mut().zip(&current) {
                    for c in 0..3 {
                        t[c] += b[c];
                    }
                }
                timings.matvec_ms += ms_since(start);
            }
        }
        let start = Instant::now();
        let wavelet = haar_rgb(&gather_total, model.gather_side);
        timings.transform_ms += ms_since(start);
        let start = Instant::now();
        let mut indirect_pixels = sparse_times(&model.final_gather, &wavelet);
        for (v, albedo) in indirect_pixels.iter_mut().zip(&model.pixel_albedo) {
            for c in 0..3 {
                v[c] *= albedo[c];
            }
        }
        timings.matvec_ms += ms_since(start);

        let total_pixels =
            direct_pixels.iter().zip(&indirect_pixels).map(|(d, i)| [d[0] + i[0], d[1] + i[1], d[2] + i[2]]).collect();
        let image = |pixels| RgbImage { width, height, pixels };
        DtitFrame { direct: image(direct_pixels), indirect: image(indirect_pixels), total: image(total_pixels), timings }
    }

    /// Chooses how view samples trace their shadow rays (default [`ViewVisibility::Adaptive`]).
    pub fn set_view_visibility(&mut self, visibility: ViewVisibility) {
        self.visibility = visibility;
    }

    /// The direct image: per pixel, the mean over its view samples of ρ/π Σ_lights E · V.
    fn direct_view(&self, lights: &[PunctualLight]) -> Vec<[f32; 3]> {
        let view = &self.model.view;
        let (width, height, spp) = (view.width, view.height, view.samples_per_pixel);
        // Per light, the unshadowed irradiance of every sample (None: no light arrives).
        let mut sums = vec![[0.0f64; 3]; view.locations.len()];
        for light in lights {
            let incidents: Vec<Option<Incident>> = self
                .view_points
                .par_iter()
                .with_min_len(256)
                .map(|p| p.as_ref().and_then(|p| incident(light, p.position, p.shading_normal)))
                .collect();
            let trace = |s: usize| {
                let (p, inc) = (self.view_points[s].as_ref(), incidents[s].as_ref());
                p.zip(inc).map(|(p, inc)| !shadowed(self.accel, p, light, inc.direction))
            };
            // Verdict of sample 0 of the top-left pixel of every 2×2 block, with its point.
            let (blocks_x, blocks_y) = (width.div_ceil(2), height.div_ceil(2));
            let blocks: Vec<Option<(bool, &SurfacePoint)>> = match self.visibility {
                ViewVisibility::Exact => Vec::new(),
                ViewVisibility::Adaptive => (0..blocks_x * blocks_y)
                    .into_par_iter()
                    .with_min_len(64)
                    .map(|b| {
                        let s = ((b / blocks_x) * 2 * width + (b % blocks_x) * 2) * spp;
                        trace(s).zip(self.view_points[s].as_ref())
                    })
                    .collect(),
            };
            // The verdict shared by the (up to) four blocks around pixel (x, y), if they agree
            // and lie on the same surface as `point` (so a silhouette never shares).
            let shared = |x: usize, y: usize, point: &SurfacePoint| -> Option<bool> {
                if blocks.is_empty() {
                    return None;
                }
                let (bx, by) = (x / 2, y / 2);
                let mut verdict = None;
                for (cx, cy) in [(bx, by), (bx + 1, by), (bx, by + 1), (bx + 1, by + 1)] {
                    if cx >= blocks_x || cy >= blocks_y {
                        continue;
                    }
                    let (v, block) = blocks[cy * blocks_x + cx]?;
                    if verdict.is_some_and(|w| w != v) || !same_surface(block, point) {
                        return None;
                    }
                    verdict = Some(v);
                }
                verdict
            };
            sums.par_chunks_mut(spp).enumerate().with_min_len(64).for_each(|(pixel, pixel_sums)| {
                let (x, y) = (pixel % width, pixel / width);
                for (k, sum) in pixel_sums.iter_mut().enumerate() {
                    let s = pixel * spp + k;
                    let (Some(inc), Some(point)) = (incidents[s], self.view_points[s].as_ref()) else { continue };
                    let lit = match shared(x, y, point) {
                        Some(v) => v,
                        None => trace(s).unwrap_or(false),
                    };
                    if lit {
                        for c in 0..3 {
                            sum[c] += inc.irradiance[c];
                        }
                    }
                }
            });
        }
        sums.par_chunks(spp)
            .enumerate()
            .with_min_len(64)
            .map(|(pixel, pixel_sums)| {
                let mut mean = [0.0f64; 3];
                for (k, e) in pixel_sums.iter().enumerate() {
                    if let Some(p) = &self.view_points[pixel * spp + k] {
                        let l = diffuse_radiance(p.albedo, *e);
                        for c in 0..3 {
                            mean[c] += f64::from(l[c]);
                        }
                    }
                }
                mean.map(|m| (m / spp as f64) as f32)
            })
            .collect()
    }

    /// Direct radiance leaving every gather under `lights` (gather order), for inspection.
    pub fn gather_direct(&self, lights: &[PunctualLight]) -> Vec<[f32; 3]> {
        self.gather_points.par_iter().map(|p| direct_diffuse(self.accel, p, lights)).collect()
    }
}

/// `true` when `point` lies (within ~3°) in the tangent plane of `block` and faces the same way:
/// the two are on one smooth surface, not across a silhouette or a crease.
fn same_surface(block: &SurfacePoint, point: &SurfacePoint) -> bool {
    let offset = point.position - block.position;
    block.shading_normal.dot(point.shading_normal) > 0.99
        && block.shading_normal.dot(offset).abs() <= 0.05 * offset.length()
}

fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The Haar transform of each colour channel of a gather vector on the side × side square.
pub fn haar_rgb(values: &[[f32; 3]], side: usize) -> Vec<[f32; 3]> {
    let n = side * side;
    debug_assert_eq!(values.len(), n);
    let channels: Vec<Vec<f32>> = (0..3)
        .into_par_iter()
        .map(|c| {
            let plane: Vec<f32> = values.iter().map(|v| v[c]).collect();
            let mut coeffs = vec![0.0f32; n];
            forward_face(&plane, &mut coeffs, &mut HaarScratch::new());
            coeffs
        })
        .collect();
    (0..n).map(|i| [channels[0][i], channels[1][i], channels[2][i]]).collect()
}

/// y = A x for an RGB x (three right-hand sides in one pass over A), rows in parallel, sums in
/// f64.
pub fn sparse_times(a: &CsrMatrix, x: &[[f32; 3]]) -> Vec<[f32; 3]> {
    (0..a.rows)
        .into_par_iter()
        .with_min_len(256)
        .map(|r| {
            let (lo, hi) = (a.indptr[r], a.indptr[r + 1]);
            let mut sum = [0.0f64; 3];
            for (&col, &v) in a.indices[lo..hi].iter().zip(&a.data[lo..hi]) {
                let xv = x[col as usize];
                let v = f64::from(v);
                sum[0] += v * f64::from(xv[0]);
                sum[1] += v * f64::from(xv[1]);
                sum[2] += v * f64::from(xv[2]);
            }
            sum.map(|s| s as f32)
        })
        .collect()
}
