//! Rendering an image through a scene camera ([`trace::camera`], the camera every stage shares):
//! for each pixel, `spp` paths through positions spread over the pixel's area (a box filter,
//! stratified when `spp` is a square; see [`crate::pixel_sampler`]), averaged in f64. Rows are rendered in parallel on the current
//! rayon pool; each pixel draws from its own random stream, so the image depends on the seed
//! only, not on the number of threads.
//!
//! A shard of the image ([`render_scanlines`]) is a contiguous run of scanlines: pixel (i, j)
//! keeps its stream of the whole image, `PixelSampler::new(seed, j·width + i)`, so the
//! scanlines of a shard hold exactly the values of the same scanlines of the whole render, at
//! any shard count and thread count.

use crate::integrator::{MaxDepth, PathTracer};
use crate::lighting::Lighting;
use crate::pixel_sampler::PixelSampler;
use formats::image::RgbImage;
use formats::scene::Scene;
use rayon::prelude::*;
use std::ops::Range;
use std::path::PathBuf;
use trace::camera::CameraRays;
use trace::SceneAccel;

/// What to render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: usize,
    pub height: usize,
    /// Index into `Scene::cameras`.
    pub camera: usize,
    /// Paths per pixel.
    pub spp: usize,
    pub max_depth: MaxDepth,
    pub seed: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("{scene}: the scene has no camera (give a glTF with a camera)")]
    NoCamera { scene: PathBuf },
    #[error("{scene}: camera {index} requested but the scene has {count} camera(s)")]
    CameraOutOfRange { scene: PathBuf, index: usize, count: usize },
    #[error("{scene}: nothing emits light (give an environment map or punctual lights)")]
    NoLight { scene: PathBuf },
    #[error("invalid render settings: {0}")]
    Settings(String),
    /// Scanlines outside the image, or none.
    #[error(
        "scanlines {start}..{end} of an image {height} high: the range must be non-empty and end at most at {height}"
    )]
    Scanlines { start: usize, end: usize, height: usize },
    /// An image the system cannot allocate (checked before the first ray).
    #[error("a {width} × {height} image does not fit in memory")]
    ImageTooLarge { width: usize, height: usize },
}

/// Renders `scene` under `lighting`; `on_row_done` is called once per finished row (from
/// worker threads), e.g. to advance a progress bar.
pub fn render(
    scene: &Scene,
    accel: &SceneAccel,
    lighting: &Lighting,
    settings: &RenderSettings,
    on_row_done: &(dyn Fn() + Sync),
) -> Result<RgbImage, RenderError> {
    render_scanlines(scene, accel, lighting, settings, 0..settings.height, on_row_done)
}

/// Renders only scanlines `rows` (row 0 at the top) of the image `settings` describe: an
/// image `settings.width` × `rows.len()` whose row r is scanline `rows.start + r` of
/// [`render`]'s image, bit for bit.
pub fn render_scanlines(
    scene: &Scene,
    accel: &SceneAccel,
    lighting: &Lighting,
    settings: &RenderSettings,
    rows: Range<usize>,
    on_row_done: &(dyn Fn() + Sync),
) -> Result<RgbImage, RenderError> {
    if settings.width == 0 || settings.height == 0 {
        return Err(RenderError::Settings(format!(
            "image size {}x{} must be positive",
            settings.width, settings.height
        )));
    }
    if settings.spp == 0 {
        return Err(RenderError::Settings("spp must be at least 1".into()));
    }
    if rows.is_empty() || rows.end > settings.height {
        return Err(RenderError::Scanlines { start: rows.start, end: rows.end, height: settings.height });
    }
    let camera = match scene.cameras.get(settings.camera) {
        Some(c) => c,
        None if scene.cameras.is_empty() => return Err(RenderError::NoCamera { scene: scene.source.clone() }),
        None => {
            return Err(RenderError::CameraOutOfRange {
                scene: scene.source.clone(),
                index: settings.camera,
                count: scene.cameras.len(),
            })
        }
    };
    if lighting.is_empty() {
        return Err(RenderError::NoLight { scene: scene.source.clone() });
    }
    let tracer = PathTracer { scene, accel, lighting, max_depth: settings.max_depth };
    let (w, h) = (settings.width, settings.height);
    let rays = CameraRays::new(camera, w, h);
    let lines = rows.len();
    // The image's memory is claimed before the first ray, fallibly: a size the system refuses
    // is an error, not an abort after the render.
    let too_large = || RenderError::ImageTooLarge { width: w, height: lines };
    let mut pixels = Vec::new();
    pixels.try_reserve_exact(w.checked_mul(lines).ok_or_else(too_large)?).map_err(|_| too_large())?;

    let rows: Vec<Vec<[f32; 3]>> = rows
        .into_par_iter()
        .map(|j| {
            let mut sampler = PixelSampler::new(settings.seed, (j * w) as u64, settings.spp);
            let row = (0..w)
                .map(|i| {
                    sampler.start_pixel(settings.seed, (j * w + i) as u64);
                    let mut sum = [0.0f64; 3];
                    for k in 0..settings.spp {
                        sampler.start_sample(k);
                        let (dx, dy) = sampler.next_2d();
                        let dir = rays.direction(i, j, dx, dy).as_vec3();
                        let l = tracer.radiance(rays.eye(), dir, &mut sampler);
                        for c in 0..3 {
                            sum[c] += l[c];
                        }
                    }
                    sum.map(|s| (s / settings.spp as f64) as f32)
                })
                .collect();
            on_row_done();
            row
        })
        .collect();

    pixels.extend(rows.into_iter().flatten());
    Ok(RgbImage { width: w, height: lines, pixels })
}
