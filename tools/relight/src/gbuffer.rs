//! The primary-ray G-buffer that turns vertex outputs into an image of the scene camera.
//!
//! Built once: every pixel gets `n × n` jittered sub-pixel samples (the camera rays of
//! [`trace::camera`], one random stream per pixel), each cast as a camera ray; a sample keeps
//! the hit triangle's vertices and barycentric weights, or, when the ray escapes, its
//! direction (a sample on the back of a one-sided surface is black). Each frame then resolves
//! the image from the relit vertex radiance alone: a sample's value is the barycentric
//! interpolation of its triangle's vertex radiance (Gouraud shading, which is what per-vertex
//! PRT displays, Sloan et al. 2002 §5), or the environment's radiance along the escape
//! direction (bilinear, as the reference renderer looks it up, in the map rotated like the
//! lighting), and a pixel is the mean of its samples (a box filter, as the references use).

use crate::error::{RelightError, Result};
use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::scene::{Camera, Scene};
use glam::Vec3;
use rayon::prelude::*;
use trace::camera::{CameraRays, PixelStrata, PrimaryHit, SquareViewError};
use trace::SceneAccel;

/// What one camera sample sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimarySample {
    /// A surface: the hit triangle's vertex indices and their barycentric weights.
    Surface { vertices: [u32; 3], weights: [f32; 3] },
    /// Nothing: the environment along this unit direction.
    Escaped { direction: Vec3 },
    /// The back of a one-sided surface: black ([`trace::camera`]'s back-face rule).
    BackFace,
}

/// A sample as a frame reads it.
#[derive(Clone, Copy, Debug)]
enum Lookup {
    Surface {
        vertices: [u32; 3],
        weights: [f32; 3],
    },
    /// Lat-long coordinates of the escape direction in the unrotated map: a rotation about +Y
    /// only shifts u, so a frame needs no trigonometry per sample.
    Background {
        u: f64,
        v: f64,
    },
    /// A back face.
    Black,
}

impl From<PrimarySample> for Lookup {
    fn from(sample: PrimarySample) -> Lookup {
        match sample {
            PrimarySample::Surface { vertices, weights } => Lookup::Surface { vertices, weights },
            PrimarySample::Escaped { direction } => {
                let (u, v) = LatLongMap::uv(direction.as_dvec3());
                Lookup::Background { u, v }
            }
            PrimarySample::BackFace => Lookup::Black,
        }
    }
}

/// Camera samples of every pixel, row-major (row 0 at the top), `samples_per_pixel` each.
#[derive(Clone, Debug)]
pub struct GBuffer {
    width: usize,
    height: usize,
    samples_per_pixel: usize,
    samples: Vec<PrimarySample>,
    lookups: Vec<Lookup>,
}

impl GBuffer {
    /// Casts `samples_per_pixel` (a square number) jittered primary rays per pixel of a
    /// `width × height` image of `camera`. Parallel over image rows; deterministic for a given
    /// seed whatever the thread count.
    pub fn build(
        scene: &Scene,
        accel: &SceneAccel,
        camera: &Camera,
        width: usize,
        height: usize,
        samples_per_pixel: usize,
        seed: u64,
    ) -> Result<GBuffer> {
        let strata = PixelStrata::square_view(width, height, samples_per_pixel).map_err(|e| match e {
            SquareViewError::EmptyImage => RelightError::ImageSize { width, height, why: "must not be empty".into() },
            SquareViewError::NotSquare => RelightError::PixelSamples(samples_per_pixel),
        })?;
        let rays = CameraRays::new(camera, width, height);
        let samples = rays.trace_pixels(scene, accel, strata, seed, |direction, hit| match hit {
            PrimaryHit::Front(seen) => PrimarySample::Surface {
                vertices: scene.triangles[seen.hit.triangle as usize],
                weights: [1.0 - seen.hit.b1 - seen.hit.b2, seen.hit.b1, seen.hit.b2],
            },
            PrimaryHit::Back(_) => PrimarySample::BackFace,
            PrimaryHit::Escaped => PrimarySample::Escaped { direction },
        });
        Ok(GBuffer::from_samples(width, height, samples_per_pixel, samples))
    }

    /// A G-buffer from given samples (`width · height · samples_per_pixel` of them, pixel by
    /// pixel): for tests and for callers with their own camera rays.
    pub fn from_samples(width: usize, height: usize, samples_per_pixel: usize, samples: Vec<PrimarySample>) -> GBuffer {
        assert_eq!(samples.len(), width * height * samples_per_pixel, "one sample list per pixel");
        let lookups = samples.par_iter().map(|&s| Lookup::from(s)).collect();
        GBuffer { width, height, samples_per_pixel, samples, lookups }
    }

    pub fn width(&self) -> usize {
        self.width
    }
    pub fn height(&self) -> usize {
        self.height
    }
    pub fn samples_per_pixel(&self) -> usize {
        self.samples_per_pixel
    }
    pub fn samples(&self) -> &[PrimarySample] {
        &self.samples
    }

    /// Fraction of samples that hit a surface.
    pub fn coverage(&self) -> f64 {
        let hits = self.samples.iter().filter(|s| matches!(s, PrimarySample::Surface { .. })).count();
        hits as f64 / self.samples.len() as f64
    }

    /// The image: per pixel, the mean over its samples of the interpolated vertex radiance or
    /// the radiance of `env` rotated by `rotation_deg` about +Y (docs/CONVENTIONS.md: the texel at u then
    /// lights from u − α/2π, so the rotated map at u is the unrotated one at u + α/2π; looked
    /// up exactly, without resampling the map).
    pub fn resolve(&self, vertex_radiance: &[[f32; 3]], env: &LatLongMap, rotation_deg: f64) -> RgbImage {
        let mut image = RgbImage::new(self.width, self.height);
        let scale = 1.0 / self.samples_per_pixel as f32;
        let u_shift = (rotation_deg / 360.0).rem_euclid(1.0);
        image.pixels.par_iter_mut().zip(self.lookups.par_chunks_exact(self.samples_per_pixel)).for_each(
            |(pixel, samples)| {
                let mut sum = [0.0f32; 3];
                for sample in samples {
                    let value = match *sample {
                        Lookup::Surface { vertices, weights } => {
                            let mut v = [0.0f32; 3];
                            for (&vertex, &w) in vertices.iter().zip(&weights) {
                                let radiance = vertex_radiance[vertex as usize];
                                for c in 0..3 {
                                    v[c] += w * radiance[c];
                                }
                            }
                            v
                        }
                        Lookup::Background { u, v } => env.radiance_bilinear_uv(u + u_shift, v),
                        Lookup::Black => [0.0; 3],
                    };
                    for c in 0..3 {
                        sum[c] += value[c];
                    }
                }
                *pixel = sum.map(|s| s * scale);
            },
        );
        image
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat4, DVec3};
    use std::path::PathBuf;

    /// A one-sided quad seen from behind is black and hides the sky behind it (the camera's
    /// back-face rule, as mc-render renders it).
    #[test]
    fn back_faces_are_black() {
        let s = 10.0;
        let positions =
            vec![Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s)];
        // Clockwise seen from above: the front faces −Y.
        let triangles = vec![[0, 2, 1], [0, 3, 2]];
        let mut scene =
            Scene::from_triangles(PathBuf::from("quad"), positions, vec![-Vec3::Y; 4], vec![[0.5; 3]; 4], triangles)
                .unwrap();
        // Above the quad, looking straight down (+Z up in the image).
        let to_world = DMat4::from_cols(
            DVec3::NEG_X.extend(0.0),
            DVec3::Z.extend(0.0),
            DVec3::Y.extend(0.0),
            DVec3::new(0.013, 2.0, 0.029).extend(1.0),
        );
        scene.cameras.push(Camera { name: "down".into(), to_world, yfov: 0.8, aspect_ratio: None });
        let accel = SceneAccel::build(&scene);
        let gbuffer = GBuffer::build(&scene, &accel, &scene.cameras[0], 4, 4, 4, 0).unwrap();
        assert!(gbuffer.samples().iter().all(|&s| s == PrimarySample::BackFace));
        assert_eq!(gbuffer.coverage(), 0.0);
        let image = gbuffer.resolve(&[[1.0; 3]; 4], &test_map(), 0.0);
        assert!(image.pixels.iter().all(|&p| p == [0.0; 3]));
    }

    fn test_map() -> LatLongMap {
        let (w, h) = (64, 32);
        let mut image = RgbImage::new(w, h);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            *p = [(i % 17) as f32, (i % 5) as f32 * 3.0, (i / w) as f32];
        }
        LatLongMap { image }
    }

    /// Directions all over the sphere, poles and the u = 0 seam included.
    fn directions() -> impl Iterator<Item = DVec3> {
        (0..2000)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 2000.0;
                let phi = i as f64 * 2.399_963_229_728_653; // golden angle
                let r = (1.0 - z * z).sqrt();
                DVec3::new(r * phi.cos(), z, r * phi.sin())
            })
            .chain([DVec3::Y, DVec3::NEG_Y, DVec3::NEG_Z, DVec3::new(-1e-9, 0.0, -1.0)])
    }

    #[test]
    fn uv_lookup_equals_the_direction_lookup() {
        let map = test_map();
        for dir in directions() {
            let (u, v) = LatLongMap::uv(dir);
            assert_eq!(map.radiance_bilinear_uv(u, v), map.radiance_bilinear(dir), "{dir}");
        }
    }

    #[test]
    fn shifted_uv_lookup_equals_the_rotated_map() {
        let map = test_map();
        // Multiples of 360°/64: rotated_y rolls whole columns.
        for degrees in [90.0, -45.0, 275.625] {
            let rotated = map.rotated_y(degrees);
            for dir in directions() {
                let (u, v) = LatLongMap::uv(dir);
                let found = map.radiance_bilinear_uv(u + degrees / 360.0, v);
                let expected = rotated.radiance_bilinear(dir);
                for c in 0..3 {
                    assert!((found[c] - expected[c]).abs() < 1e-4, "{degrees}° {dir}: {found:?} vs {expected:?}");
                }
            }
        }
    }
}
