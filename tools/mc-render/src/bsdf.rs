//! Surface scattering. Today one model: the one-sided Lambertian of the reference scenes.
//!
//! Every BSDF answers the three questions a path tracer with multiple importance sampling asks
//! (pbrt-v4 §9.1): `eval` (f · |cos θᵢ| for a pair of directions), `sample` (a direction with
//! its weight f · cos θᵢ / pdf) and `pdf` (the density `sample` would have produced a
//! direction with). A microfacet model (GGX) joins as a sibling with the same three methods.
//!
//! Directions point away from the surface: `wo` towards the viewer (the previous vertex),
//! `wi` towards the light. Cosines are taken against the shading (interpolated vertex)
//! normal.
//!
//! **One-sidedness**, as Mitsuba 3's `diffuse` plugin (`src/bsdfs/diffuse.cpp`): the BSDF is
//! zero unless both `wo` and `wi` lie above the shading normal. A surface seen from behind is
//! therefore black (it neither reflects nor lets the path through), and light arriving from
//! below the shading normal is ignored.

use glam::Vec3;
use trace::sampling::{cosine_hemisphere, orthonormal_frame};

/// A direction drawn by a BSDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    pub wi: Vec3,
    /// f · cos θᵢ / pdf, per channel.
    pub weight: [f32; 3],
    /// Density per solid angle.
    pub pdf: f32,
}

/// Lambertian reflection f = albedo / π, one-sided about the shading normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lambertian {
    pub albedo: [f32; 3],
}

impl Lambertian {
    /// f · cos θᵢ.
    pub fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> [f32; 3] {
        let cos_i = n.dot(wi);
        if n.dot(wo) <= 0.0 || cos_i <= 0.0 {
            return [0.0; 3];
        }
        let s = cos_i * std::f32::consts::FRAC_1_PI;
        self.albedo.map(|a| a * s)
    }

    /// Cosine-weighted sampling of the hemisphere above `n` (pdf cos θᵢ / π); `None` when `wo`
    /// is below the surface.
    pub fn sample(&self, n: Vec3, wo: Vec3, u1: f32, u2: f32) -> Option<BsdfSample> {
        if n.dot(wo) <= 0.0 {
            return None;
        }
        let local = cosine_hemisphere(u1, u2);
        let (t, b) = orthonormal_frame(n);
        let wi = (t * local.x + b * local.y + n * local.z).normalize();
        let pdf = self.pdf(n, wo, wi);
        // A sample at grazing angle can round to the horizon: no contribution then.
        (pdf > 0.0).then_some(BsdfSample { wi, weight: self.albedo, pdf })
    }

    /// Density of [`Lambertian::sample`] producing `wi`.
    pub fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        let cos_i = n.dot(wi);
        if n.dot(wo) <= 0.0 || cos_i <= 0.0 {
            return 0.0;
        }
        cos_i * std::f32::consts::FRAC_1_PI
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trace::sampling::Rng;

    #[test]
    fn sampling_weight_is_eval_over_pdf_and_directions_are_above_the_surface() {
        let bsdf = Lambertian { albedo: [0.2, 0.5, 0.9] };
        let n = Vec3::new(0.3, 0.9, -0.3).normalize();
        let wo = Vec3::new(0.0, 1.0, 0.2).normalize();
        let mut rng = Rng::for_stream(0, 0);
        let mut mean_cos = 0.0f64;
        let count = 20_000;
        for _ in 0..count {
            let s = bsdf.sample(n, wo, rng.next_f32(), rng.next_f32()).expect("wo is above");
            let cos = n.dot(s.wi);
            assert!(cos > 0.0);
            assert!((s.pdf - bsdf.pdf(n, wo, s.wi)).abs() < 1e-6);
            let f = bsdf.eval(n, wo, s.wi);
            for (fc, wc) in f.iter().zip(s.weight) {
                assert!((fc / s.pdf - wc).abs() < 1e-4);
            }
            mean_cos += cos as f64;
        }
        // E[cos θ] under the cosine density is 2/3.
        assert!((mean_cos / count as f64 - 2.0 / 3.0).abs() < 0.01);
    }

    #[test]
    fn one_sided_seen_from_behind_or_lit_from_behind_is_black() {
        let bsdf = Lambertian { albedo: [1.0; 3] };
        let n = Vec3::Y;
        assert_eq!(bsdf.eval(n, -Vec3::Y, Vec3::Y), [0.0; 3]);
        assert_eq!(bsdf.eval(n, Vec3::Y, -Vec3::Y), [0.0; 3]);
        assert!(bsdf.sample(n, -Vec3::Y, 0.5, 0.5).is_none());
        assert_eq!(bsdf.pdf(n, Vec3::Y, -Vec3::X), 0.0);
        let f = bsdf.eval(n, Vec3::Y, Vec3::Y)[0];
        assert!((f - std::f32::consts::FRAC_1_PI).abs() < 1e-7);
    }
}
