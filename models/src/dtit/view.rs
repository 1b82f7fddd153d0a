//! View samples: what the fixed camera sees, with sub-pixel samples for anti-aliasing.
//!
//! Every pixel gets S = n² jittered camera rays ([`trace::camera`]: one random stream per pixel,
//! stratified on the n × n grid); a sample keeps its first hit's location, or nothing when the
//! ray escapes (no environment lights a DTIT interior) or meets the back of a one-sided surface
//! (black, the camera's back-face rule). A pixel's value is the mean of its samples (the box
//! filter of the reference renders).

use super::samples::SurfaceLocation;
use crate::error::{ModelError as DtitError, Result};
use formats::scene::{Camera, Scene};
use trace::camera::{CameraRays, PixelStrata, PrimaryHit, SquareViewError};
use trace::SceneAccel;

/// The camera's view samples: `width × height` pixels (row-major, row 0 at the top), each with
/// `samples_per_pixel` samples (`None` where the ray escapes or meets a back face).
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
    scene: &Scene,
    accel: &SceneAccel,
    camera: &Camera,
    width: usize,
    height: usize,
    samples_per_pixel: usize,
    seed: u64,
) -> Result<ViewSamples> {
    let strata = PixelStrata::square_view(width, height, samples_per_pixel).map_err(|e| {
        DtitError::Parameter(match e {
            SquareViewError::EmptyImage => format!("image size {width}x{height}: width and height must be at least 1"),
            SquareViewError::NotSquare => format!(
                "{samples_per_pixel} pixel samples: must be a square number (1, 4, 9, 16, …) for the n×n jittered grid"
            ),
        })
    })?;
    let rays = CameraRays::new(camera, width, height);
    let locations = rays.trace_pixels(scene, accel, strata, seed, |_, hit| match hit {
        PrimaryHit::Front(seen) => Some(SurfaceLocation::from_hit(&seen.hit)),
        // The back of a one-sided surface is black: nothing to light there.
        PrimaryHit::Back(_) | PrimaryHit::Escaped => None,
    });
    Ok(ViewSamples { width, height, samples_per_pixel, locations })
}
