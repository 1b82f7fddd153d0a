//! Primary rays: the one camera every stage looks through (pbrt-v4's `Camera::GenerateRay`,
//! shared by all its integrators; the estimators differ, the camera does not).
//!
//! - **Projection**: the glTF 2.0 perspective camera ([`formats::scene::Camera::ray_direction`]:
//!   looks down local −Z, `yfov` vertical); pixel (i, j) covers [i, i+1) × [j, j+1) of the film,
//!   centre ((i + ½)/W, (j + ½)/H), row 0 at the top; rays leave the camera position.
//! - **Pixel samples**: sample k of a pixel's S at offset (fx, fy) ∈ [0, 1)² inside it, from the
//!   pixel's own random stream ([`CameraRays::pixel_stream`]: `Rng::for_stream(seed, j·W + i)`),
//!   so an image depends on the seed and not on the thread schedule. [`PixelStrata`] spreads the
//!   S samples over the pixel (a box filter); a renderer with a sampler of its own (mc-render's
//!   padded strata) asks for [`CameraRays::direction`] at its offsets instead.
//! - **Back faces** ([`PrimaryHit`]): glTF surfaces are one-sided; a camera ray whose first hit
//!   is the back of a triangle (geometric normal · direction ≥ 0) sees a black surface that hides
//!   whatever lies behind it — Mitsuba 3's one-sided `diffuse` seen from behind, and what a
//!   shadow or bounce ray meeting that surface already finds.

use crate::accel::{Hit, SceneAccel, SurfacePoint};
use crate::sampling::{jittered, Rng, Strata};
use formats::scene::{Camera, Scene};
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// How the samples of one pixel are spread over its area: one jittered sample per cell of a
/// grid (Cook 1986, §4).
///
/// Two grids exist because their arithmetic differs: [`Strata`] scales a cell by 1/nx, while
/// [`jittered`] divides by n. For sides that are powers of two (1, 4, 16, 64 samples) the two
/// give the same bits; otherwise they differ in the last bit of about a third of the offsets
/// (n = 3), so merging them would change the images of `--pixel-samples 9` and the like.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelStrata {
    /// Any count S on the most nearly square nx × ny grid (raytrace-transport's pixel rows).
    Grid(Strata),
    /// n × n samples (relight's G-buffer, DTIT's view samples).
    Square(usize),
}

impl PixelStrata {
    /// Samples per pixel.
    pub fn count(&self) -> usize {
        match self {
            PixelStrata::Grid(strata) => strata.count(),
            PixelStrata::Square(n) => n * n,
        }
    }

    /// The offset of sample k inside its pixel, in [0, 1)²: two numbers from `rng`.
    #[inline]
    pub fn sample(&self, k: usize, rng: &mut Rng) -> (f32, f32) {
        match self {
            PixelStrata::Grid(strata) => strata.sample(k, rng),
            PixelStrata::Square(n) => jittered(k, *n, rng),
        }
    }
}

/// Why a view of n × n jittered samples per pixel cannot be traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SquareViewError {
    /// The image has no pixels (a width or height of 0).
    EmptyImage,
    /// The samples per pixel are not a square number n² ≥ 1.
    NotSquare,
}

impl PixelStrata {
    /// The n × n strata of a `width × height` view with `samples_per_pixel` = n² samples per
    /// pixel (relight's G-buffer and DTIT's view samples check their arguments alike).
    pub fn square_view(width: usize, height: usize, samples_per_pixel: usize) -> Result<PixelStrata, SquareViewError> {
        if width == 0 || height == 0 {
            return Err(SquareViewError::EmptyImage);
        }
        let strata = samples_per_pixel.isqrt();
        if samples_per_pixel == 0 || strata * strata != samples_per_pixel {
            return Err(SquareViewError::NotSquare);
        }
        Ok(PixelStrata::Square(strata))
    }
}

/// What a camera ray meets first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimaryHit {
    /// Nothing: the ray leaves the scene (the environment along its direction).
    Escaped,
    /// The front (counter-clockwise) side of a triangle.
    Front(SurfaceHit),
    /// The back of a one-sided triangle: black, and it hides what lies behind it.
    Back(SurfaceHit),
}

/// A camera ray's hit and what it sees there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    pub hit: Hit,
    pub surface: SurfacePoint,
}

/// The rays of a `width × height` image of one scene camera.
#[derive(Clone, Copy, Debug)]
pub struct CameraRays<'c> {
    camera: &'c Camera,
    width: usize,
    height: usize,
    eye: Vec3,
}

impl<'c> CameraRays<'c> {
    pub fn new(camera: &'c Camera, width: usize, height: usize) -> CameraRays<'c> {
        CameraRays { camera, width, height, eye: camera.position().as_vec3() }
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }

    /// Where every camera ray starts.
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// Pixel (i, j) of the row-major pixel index j·W + i.
    pub fn pixel(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// The random stream of pixel `index` (row-major, j·W + i).
    pub fn pixel_stream(seed: u64, index: usize) -> Rng {
        Rng::for_stream(seed, index as u64)
    }

    /// Unit world direction through offset (fx, fy) ∈ [0, 1)² of pixel (i, j).
    #[inline]
    pub fn direction(&self, i: usize, j: usize, fx: f64, fy: f64) -> DVec3 {
        self.camera.ray_direction(i as f64 + fx, j as f64 + fy, self.width, self.height)
    }

    /// The direction of sample k of pixel (i, j) under `strata`, jittered from `rng` (the
    /// pixel's stream: two numbers per sample).
    #[inline]
    pub fn sample_direction(&self, i: usize, j: usize, k: usize, strata: &PixelStrata, rng: &mut Rng) -> DVec3 {
        let (fx, fy) = strata.sample(k, rng);
        self.direction(i, j, f64::from(fx), f64::from(fy))
    }

    /// The first surface along the camera ray in direction `dir` (unit), classified by the side
    /// it is seen from (the module docs' back-face rule).
    pub fn first_hit(&self, scene: &Scene, accel: &SceneAccel, dir: Vec3) -> PrimaryHit {
        match accel.intersect(self.eye, dir, f32::INFINITY) {
            None => PrimaryHit::Escaped,
            Some(hit) => {
                let surface = accel.surface_point(scene, &hit);
                let seen = SurfaceHit { hit, surface };
                if surface.geometric_normal.dot(dir) >= 0.0 {
                    PrimaryHit::Back(seen)
                } else {
                    PrimaryHit::Front(seen)
                }
            }
        }
    }

    /// Casts every sample of every pixel, `strata.count()` per pixel, and keeps
    /// `sample(direction, first hit)` of each: pixel by pixel (row-major), sample k of a pixel
    /// at `pixel · count + k`. Parallel over image rows on the current rayon pool; the result
    /// depends on `seed` only.
    pub fn trace_pixels<T: Send>(
        &self,
        scene: &Scene,
        accel: &SceneAccel,
        strata: PixelStrata,
        seed: u64,
        sample: impl Fn(Vec3, PrimaryHit) -> T + Sync,
    ) -> Vec<T> {
        let count = strata.count();
        let rows: Vec<Vec<T>> = (0..self.height)
            .into_par_iter()
            .map(|j| {
                let mut row = Vec::with_capacity(self.width * count);
                for i in 0..self.width {
                    let mut rng = Self::pixel_stream(seed, j * self.width + i);
                    for k in 0..count {
                        let dir = self.sample_direction(i, j, k, &strata, &mut rng).as_vec3();
                        row.push(sample(dir, self.first_hit(scene, accel, dir)));
                    }
                }
                row
            })
            .collect();
        rows.into_iter().flatten().collect()
    }
}
