//! The path tracer: unidirectional paths from the camera with next-event estimation at every
//! surface vertex. Its structure follows Mitsuba 3's `path` integrator
//! (`src/integrators/path.cpp`) so that `max_depth` means the same thing:
//!
//! - a path has at most `max_depth` segments; 1 sees only the environment directly (surfaces
//!   are black), 2 adds direct lighting with shadows, 3 one interreflection, and so on; −1 is
//!   unlimited;
//! - after [`RR_DEPTH`] surface interactions, Russian roulette continues a path with
//!   probability min(max throughput, 0.95) (Mitsuba's `rr_depth` default 5).
//!
//! At a surface vertex (reflectance from [`crate::bsdf`]):
//! 1. *environment sample*: a direction from the environment's distribution; if the BSDF is
//!    non-zero there, one shadow ray ([`SceneAccel::occluded`] from
//!    [`trace::SurfacePoint::ray_origin`], offset by the point's floating-point error bound);
//!    weight p_light² / (p_light² + p_bsdf²) ([`power_heuristic`], β = 2; Veach 1997 §9.2);
//! 2. *punctual lights*: one segment shadow ray to each point/spot light
//!    ([`trace::lights::incident`], [`trace::lights::shadowed`]), weight 1 — delta lights
//!    cannot be hit by BSDF sampling, so there is nothing to combine;
//! 3. *BSDF sample*: a direction from the BSDF (cosine for Lambertian surfaces, lobe choice +
//!    visible GGX normals for glossy ones) continues the path; if that ray escapes, the
//!    environment's radiance is added with weight p_bsdf² / (p_light² + p_bsdf²).
//!
//! Rays from the camera that escape see the environment with weight 1.

use crate::bsdf::{sample_bsdf, Bsdf};
use crate::lighting::Lighting;
use crate::pixel_sampler::PixelSampler;
use formats::scene::Scene;
use glam::Vec3;
use trace::sampling::power_heuristic;
use trace::SceneAccel;

/// Surface interactions after which Russian roulette starts (Mitsuba 3's default `rr_depth`).
pub const RR_DEPTH: u32 = 5;

/// Highest probability of continuing a path under Russian roulette.
const RR_MAX_CONTINUE: f32 = 0.95;

/// Longest path, in segments (Mitsuba's `max_depth`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaxDepth {
    Limited(u32),
    Unlimited,
}

impl MaxDepth {
    /// Mitsuba's integer form: −1 unlimited, otherwise ≥ 1.
    pub fn from_mitsuba(depth: i64) -> Option<MaxDepth> {
        match depth {
            -1 => Some(MaxDepth::Unlimited),
            d if d >= 1 && d <= u32::MAX as i64 => Some(MaxDepth::Limited(d as u32)),
            _ => None,
        }
    }

    pub fn to_mitsuba(self) -> i64 {
        match self {
            MaxDepth::Limited(d) => d as i64,
            MaxDepth::Unlimited => -1,
        }
    }

    /// Whether a path may leave surface vertex number `vertex` (0 = the camera ray's hit).
    fn allows_segment_after(self, vertex: u32) -> bool {
        match self {
            MaxDepth::Limited(d) => vertex + 1 < d,
            MaxDepth::Unlimited => true,
        }
    }
}

/// Traces paths through one scene under one set of lights.
pub struct PathTracer<'a> {
    pub scene: &'a Scene,
    pub accel: &'a SceneAccel,
    pub lighting: &'a Lighting,
    pub max_depth: MaxDepth,
}

impl PathTracer<'_> {
    /// Radiance arriving at `origin` from direction `-dir` (the estimate of one path).
    pub fn radiance(&self, origin: Vec3, dir: Vec3, sampler: &mut PixelSampler) -> [f64; 3] {
        let mut radiance = [0.0f64; 3];
        let mut throughput = [1.0f32; 3];
        let (mut origin, mut dir) = (origin, dir);
        // Density of the BSDF sample that produced `dir`; `None` for the camera ray.
        let mut bsdf_pdf: Option<f32> = None;
        let environment = self.lighting.environment.as_ref();

        for vertex in 0u32.. {
            let Some(hit) = self.accel.intersect(origin, dir, f32::INFINITY) else {
                if let Some(env) = environment {
                    let (value, weight) = match bsdf_pdf {
                        None => (env.radiance(dir), 1.0),
                        Some(p) => {
                            let (value, light_pdf) = env.radiance_and_pdf(dir);
                            (value, power_heuristic(p, light_pdf))
                        }
                    };
                    add(&mut radiance, throughput, value, weight);
                }
                break;
            };
            if !self.max_depth.allows_segment_after(vertex) {
                break;
            }
            let sp = self.accel.surface_point(self.scene, &hit);
            let n = sp.shading_normal;
            let wo = -dir;
            let bsdf = Bsdf::at(self.scene, &sp);

            // 1. Next-event estimation of the environment (the 2-D value is drawn even without
            // one, so the BSDF's numbers do not depend on the lighting).
            let (u1, u2) = sampler.next_2d();
            if let Some(env) = environment {
                let light = env.sample(u1, u2);
                let f = bsdf.eval(n, wo, light.wi);
                if light.pdf > 0.0 && f.iter().any(|&c| c > 0.0) {
                    let shadow_origin = sp.ray_origin(light.wi);
                    if !self.accel.occluded(shadow_origin, light.wi, f32::INFINITY) {
                        let weight = power_heuristic(light.pdf, bsdf.pdf(n, wo, light.wi)) / light.pdf;
                        add(&mut radiance, mul(f, throughput), light.radiance, weight);
                    }
                }
            }

            // 2. Punctual lights: f · I cos θ / r² · V, no MIS.
            for light in &self.lighting.punctual {
                let Some(incident) = trace::lights::incident(light, sp.position, n) else { continue };
                let wi = incident.direction;
                // f = (f · cos θ) / cos θ, against the same normal `incident` used.
                let cos = n.dot(wi);
                let f = bsdf.eval(n, wo, wi);
                if cos <= 0.0 || f.iter().all(|&c| c <= 0.0) {
                    continue;
                }
                if !trace::lights::shadowed(self.accel, &sp, light, wi) {
                    let e = incident.irradiance.map(|e| e as f32);
                    add(&mut radiance, mul(f, throughput), e, 1.0 / cos);
                }
            }

            // 3. BSDF sampling continues the path (one-sided: ends it when seen from behind).
            let Some(sample) = sample_bsdf(&bsdf, n, wo, sampler) else { break };
            for (t, w) in throughput.iter_mut().zip(sample.weight) {
                *t *= w;
            }
            let max_throughput = throughput.iter().copied().fold(0.0f32, f32::max);
            if max_throughput <= 0.0 {
                break;
            }
            if vertex + 1 >= RR_DEPTH {
                let q = max_throughput.min(RR_MAX_CONTINUE);
                if sampler.next_1d() >= q as f64 {
                    break;
                }
                throughput = throughput.map(|t| t / q);
            }
            bsdf_pdf = Some(sample.pdf);
            origin = sp.ray_origin(sample.wi);
            dir = sample.wi;
        }
        radiance
    }
}

fn mul(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

/// radiance += throughput · value · weight, in f64.
fn add(radiance: &mut [f64; 3], throughput: [f32; 3], value: [f32; 3], weight: f32) {
    for c in 0..3 {
        radiance[c] += throughput[c] as f64 * value[c] as f64 * weight as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_depth_follows_mitsuba() {
        assert_eq!(MaxDepth::from_mitsuba(-1), Some(MaxDepth::Unlimited));
        assert_eq!(MaxDepth::from_mitsuba(0), None);
        assert_eq!(MaxDepth::from_mitsuba(-2), None);
        // depth 1: the camera ray's hit spawns nothing (surfaces black).
        assert!(!MaxDepth::Limited(1).allows_segment_after(0));
        // depth 2: the first hit gets direct light, the second hit nothing.
        assert!(MaxDepth::Limited(2).allows_segment_after(0));
        assert!(!MaxDepth::Limited(2).allows_segment_after(1));
        assert!(MaxDepth::Unlimited.allows_segment_after(1000));
    }
}
