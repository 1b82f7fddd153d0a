//! The light sources a render sees: an optional lat-long environment and any number of
//! punctual (point/spot) lights.
//!
//! - The environment is looked up bilinearly (the reference renderer's lookup, the same
//!   function as [`LatLongMap::radiance_bilinear`]) for escaping rays and importance-sampled
//!   ([`EnvSampler`]) for next-event estimation, combined with BSDF sampling by MIS.
//! - Punctual lights are delta lights: next-event estimation adds one shadow ray to each with no
//!   MIS (a BSDF sample never hits a delta light), through [`trace::lights`] (spot factor,
//!   inverse-square law, segment shadow rays: one implementation shared with DTIT and relight).
//!   Escaping rays keep seeing only the environment.

use crate::env_sampler::EnvSampler;
use formats::envmap::LatLongMap;
use formats::scene::PunctualLight;
use glam::Vec3;

/// A direction towards the environment drawn for next-event estimation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    pub wi: Vec3,
    pub radiance: [f32; 3],
    /// Density per solid angle.
    pub pdf: f32,
}

/// An environment map with its sampling distribution.
#[derive(Clone, Debug)]
pub struct Environment {
    map: LatLongMap,
    sampler: EnvSampler,
    /// Per texel (row-major): linear RGB radiance and the sampling density inside the texel.
    /// Random lookups into a 1024 × 512 map miss the cache; with the density beside the
    /// radiance, the MIS lookup of an escaping ray costs the bilinear taps' cache lines only
    /// (the texel holding the direction is one of its taps).
    texels: Vec<[f32; 4]>,
}

impl Environment {
    /// Takes the map as it should light the scene (already rotated).
    pub fn new(map: LatLongMap) -> Environment {
        let sampler = EnvSampler::new(&map);
        let w = map.width();
        let texels = (map.image.pixels.iter().enumerate())
            .map(|(i, &[r, g, b])| [r, g, b, sampler.texel_pdf(i % w, i / w) as f32])
            .collect();
        Environment { map, sampler, texels }
    }

    pub fn map(&self) -> &LatLongMap {
        &self.map
    }

    /// Radiance arriving from direction `dir` (unit, pointing away from the scene).
    pub fn radiance(&self, dir: Vec3) -> [f32; 3] {
        let (u, v) = LatLongMap::uv(dir.as_dvec3());
        self.radiance_uv(u, v)
    }

    /// Radiance from `dir` and the density with which [`Environment::sample`] draws it, from
    /// one direction-to-(u, v) conversion (the MIS lookup of a BSDF-sampled escaping ray).
    pub fn radiance_and_pdf(&self, dir: Vec3) -> ([f32; 3], f32) {
        let (u, v) = LatLongMap::uv(dir.as_dvec3());
        let (w, h) = (self.map.width(), self.map.height());
        // The texel containing (u, v), as LatLongMap::texel_of.
        let x = ((u * w as f64) as usize).min(w - 1);
        let y = ((v * h as f64) as usize).min(h - 1);
        (self.radiance_uv(u, v), self.texels[y * w + x][3])
    }

    /// Importance-sampled direction for (u1, u2) ∈ [0,1)².
    pub fn sample(&self, u1: f64, u2: f64) -> LightSample {
        let s = self.sampler.sample(u1, u2);
        LightSample { wi: s.direction.as_vec3(), radiance: self.radiance_uv(s.u, s.v), pdf: s.pdf as f32 }
    }

    /// Density of [`Environment::sample`] producing `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.radiance_and_pdf(dir).1
    }

    /// [`LatLongMap::radiance_bilinear`] at lat-long coordinates (u, v) instead of a direction:
    /// bilinear between texel centres, wrapping in u, constant from the first/last row's centre
    /// to the pole. The renderer knows (u, v) of its sampled directions and converts each
    /// escaping direction once, so the lookup takes them directly (pinned to the formats
    /// function by a test).
    fn radiance_uv(&self, u: f64, v: f64) -> [f32; 3] {
        let (w, h) = (self.map.width(), self.map.height());
        let px = u * w as f64 - 0.5;
        let py = (v * h as f64 - 0.5).clamp(0.0, (h - 1) as f64);
        let x0f = px.floor();
        let fx = px - x0f;
        let x0 = (x0f as i64).rem_euclid(w as i64) as usize;
        let x1 = if x0 + 1 == w { 0 } else { x0 + 1 };
        let y0 = (py as usize).min(h - 1);
        let y1 = (y0 + 1).min(h - 1);
        let fy = py - y0 as f64;
        let t = &self.texels;
        let (a, b, c, d) = (t[y0 * w + x0], t[y0 * w + x1], t[y1 * w + x0], t[y1 * w + x1]);
        std::array::from_fn(|i| {
            let top = a[i] as f64 * (1.0 - fx) + b[i] as f64 * fx;
            let bottom = c[i] as f64 * (1.0 - fx) + d[i] as f64 * fx;
            (top * (1.0 - fy) + bottom * fy) as f32
        })
    }
}

/// Everything that emits light in a render.
#[derive(Clone, Debug, Default)]
pub struct Lighting {
    /// Light arriving from infinitely far away (rays that escape the scene see it).
    pub environment: Option<Environment>,
    /// Point and spot lights in world space (`intensity × color` = radiant intensity).
    pub punctual: Vec<PunctualLight>,
}

impl Lighting {
    pub fn is_empty(&self) -> bool {
        self.environment.is_none() && self.punctual.is_empty()
    }
}

impl From<Environment> for Lighting {
    fn from(environment: Environment) -> Lighting {
        Lighting { environment: Some(environment), punctual: Vec::new() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::image::RgbImage;
    use trace::sampling::Rng;

    #[test]
    fn uv_lookup_is_the_formats_bilinear_lookup() {
        let (w, h) = (16, 8);
        let mut image = RgbImage::new(w, h);
        let mut rng = Rng::for_stream(4, 0);
        for p in &mut image.pixels {
            *p = [rng.next_f32(), 10.0 * rng.next_f32(), rng.next_f32()];
        }
        let env = Environment::new(LatLongMap { image });
        for k in 0..20_000 {
            // Random directions, and the seam, poles and texel centres exactly.
            let (u, v) = match k {
                0 => (0.0, 0.0),
                1 => (0.0, 1.0),
                2 => (0.5 / w as f64, 0.5 / h as f64),
                3 => (1.0 - 1e-12, 0.5),
                _ => (rng.next_f64(), rng.next_f64()),
            };
            let dir = LatLongMap::direction(u, v);
            let want = env.map().radiance_bilinear(dir);
            let got = env.radiance(dir.as_vec3());
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() <= 2e-5 * want[c].abs().max(1.0), "({u}, {v}): {got:?} vs {want:?}");
            }
            // Exactly the same arithmetic for the same (u, v).
            let (uu, vv) = LatLongMap::uv(dir);
            assert_eq!(env.radiance_uv(uu, vv), want);
        }
    }

    #[test]
    fn sampled_radiance_is_the_lookup_along_the_sampled_direction() {
        let mut image = RgbImage::new(32, 16);
        image.set(7, 5, [50.0, 20.0, 10.0]);
        for (i, p) in image.pixels.iter_mut().enumerate() {
            p[1] += 0.01 * (i % 7) as f32;
        }
        let env = Environment::new(LatLongMap { image });
        let mut rng = Rng::for_stream(5, 0);
        for _ in 0..5_000 {
            let s = env.sample(rng.next_f64(), rng.next_f64());
            let (l, pdf) = env.radiance_and_pdf(s.wi);
            for c in 0..3 {
                assert!((s.radiance[c] - l[c]).abs() <= 1e-4 * l[c].max(1e-3), "{:?} vs {l:?}", s.radiance);
            }
            // Equal unless the f32 direction rounds across a texel border.
            assert!(pdf == s.pdf || (pdf - s.pdf).abs() < 0.5 * s.pdf.max(pdf), "{pdf} vs {}", s.pdf);
            assert_eq!(env.pdf(s.wi), pdf);
            let (x, y) = env.map().texel_of(s.wi.as_dvec3());
            assert_eq!(pdf, env.sampler.texel_pdf(x, y) as f32);
        }
    }
}
