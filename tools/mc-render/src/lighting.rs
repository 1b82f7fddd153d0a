//! The light sources a render sees. Today: a lat-long environment, looked up bilinearly
//! ([`LatLongMap::radiance_bilinear`]) for escaping rays and importance-sampled
//! ([`EnvSampler`]) for next-event estimation.
//!
//! Punctual (point/spot) lights join here as delta lights: next-event estimation adds one
//! shadow ray to each with no MIS (a BSDF sample can never hit a delta light), and escaping
//! rays keep seeing only the environment.

use crate::env_sampler::EnvSampler;
use formats::envmap::LatLongMap;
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
}

impl Environment {
    /// Takes the map as it should light the scene (already rotated).
    pub fn new(map: LatLongMap) -> Environment {
        let sampler = EnvSampler::new(&map);
        Environment { map, sampler }
    }

    pub fn map(&self) -> &LatLongMap {
        &self.map
    }

    /// Radiance arriving from direction `dir` (unit, pointing away from the scene).
    pub fn radiance(&self, dir: Vec3) -> [f32; 3] {
        self.map.radiance_bilinear(dir.as_dvec3())
    }

    /// Importance-sampled direction for (u1, u2) ∈ [0,1)².
    pub fn sample(&self, u1: f64, u2: f64) -> LightSample {
        let s = self.sampler.sample(u1, u2);
        let wi = s.direction.as_vec3();
        LightSample { wi, radiance: self.map.radiance_bilinear(s.direction), pdf: s.pdf as f32 }
    }

    /// Density of [`Environment::sample`] producing `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.sampler.pdf(&self.map, dir.as_dvec3()) as f32
    }
}
