//! View samples: what the fixed camera sees, with sub-pixel samples for anti-aliasing.
//!
//! Every pixel gets S = n² jittered camera rays (one random stream per pixel,
//! `Rng::for_stream(seed, pixel)`, stratified on the n × n grid); a sample keeps its first
//! hit's location, or nothing when the ray escapes (no environment lights a DTIT interior). A
//! pixel's value is the mean of its samples (the box filter of the reference renders).

use super::samples::SurfaceLocation;
use crate::error::{ModelError as DtitError, Result};
use formats::scene::Camera;
use rayon::prelude::*;
use trace::sampling::{jittered, Rng};
use trace::SceneAccel;

/// The camera's view samples: `width × height` pixels (row-major, row 0 at the top), each with
/// `samples_per_pixel` samples (`None` where the ray escapes).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSamples {
    pub width: usize,
    pub height: usize,
    pub samples_per_pixel: usize,
    /// Sample k of pixel p at `p · samples_per_pixel + k`.
    pub locations: Vec<Option<SurfaceLocation>>,
}

impl ViewSamples {
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// The samples of pixel p.
    pub fn pixel(&self, p: usize) -> &[Option<SurfaceLocation>] {
        &self.locations[p * self.samples_per_pixel..(p + 1) * self.samples_per_pixel]
    }
}

/// Casts the jittered camera rays (parallel over image rows; deterministic for a seed at any
/// thread count).
pub fn trace_view(
    accel: &SceneAccel,
    camera: &Camera,
    width: usize,
    height: usize,
    samples_per_pixel: usize,
    seed: u64,
) -> Result<ViewSamples> {
    if width == 0 || height == 0 {
        return Err(DtitError::Parameter(format!("image size {width}x{height}: width and height must be at least 1")));
    }
    let strata = samples_per_pixel.isqrt();
    if samples_per_pixel == 0 || strata * strata != samples_per_pixel {
        return Err(DtitError::Parameter(format!(
            "--pixel-samples {samples_per_pixel}: must be a square number (1, 4, 9, 16, …) for the n×n jittered grid"
        )));
    }
    let origin = camera.position().as_vec3();
    let mut locations = vec![None; width * height * samples_per_pixel];
    locations.par_chunks_mut(width * samples_per_pixel).enumerate().for_each(|(j, row)| {
        for (i, pixel) in row.chunks_exact_mut(samples_per_pixel).enumerate() {
            let mut rng = Rng::for_stream(seed, (j * width + i) as u64);
            for (k, sample) in pixel.iter_mut().enumerate() {
                let (sx, sy) = jittered(k, strata, &mut rng);
                let dir = camera.ray_direction(i as f64 + f64::from(sx), j as f64 + f64::from(sy), width, height);
                *sample = accel.intersect(origin, dir.as_vec3(), f32::INFINITY).map(|h| SurfaceLocation::from_hit(&h));
            }
        }
    });
    Ok(ViewSamples { width, height, samples_per_pixel, locations })
}
