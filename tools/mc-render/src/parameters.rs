//! What a render's sidecar records: how it was lit and sampled (`parameters`) and what it cost
//! (`statistics`).

use crate::render::RenderSettings;
use formats::scene::PunctualLight;
use serde::Serialize;
use std::path::PathBuf;

/// The sidecar's `parameters` of a render (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Parameters {
    /// The lat-long environment map, if any.
    pub environment: Option<PathBuf>,
    /// The LIGHTS.json the punctual lights came from, if any, and which of its frames.
    pub lights_file: Option<PathBuf>,
    pub light_frame: Option<usize>,
    pub punctual_lights: Vec<PunctualLight>,
    pub rotate_y_degrees: f64,
    pub spp: usize,
    /// Mitsuba's `max_depth` (-1: unlimited).
    pub max_depth: i64,
    pub seed: u64,
    pub pixel_filter: &'static str,
    pub integrator: &'static str,
}

impl Parameters {
    /// The parameters of `settings` under `punctual_lights` (and an environment rotated by
    /// `rotate_y_degrees`, when there is one); no files named yet.
    pub fn new(settings: &RenderSettings, punctual_lights: Vec<PunctualLight>, rotate_y_degrees: f64) -> Parameters {
        Parameters {
            environment: None,
            lights_file: None,
            light_frame: None,
            punctual_lights,
            rotate_y_degrees,
            spp: settings.spp,
            max_depth: settings.max_depth.to_mitsuba(),
            seed: settings.seed,
            pixel_filter: "box",
            integrator: "path: environment NEE + BSDF sampling (power-heuristic MIS), punctual-light NEE (no MIS)",
        }
    }
}

/// The sidecar's `statistics` of a render.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Statistics {
    pub seconds: f64,
    pub rays: u64,
    pub rays_per_second: f64,
    pub threads: usize,
}

impl Statistics {
    pub fn new(seconds: f64, rays: u64, threads: usize) -> Statistics {
        Statistics { seconds, rays, rays_per_second: rays as f64 / seconds.max(1e-9), threads }
    }
}
