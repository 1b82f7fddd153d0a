//! Surface scattering: which reflectance model a surface point gets, and the three questions a
//! path tracer with multiple importance sampling asks of it (pbrt-v4 §9.1): `eval` (f · cos θᵢ
//! for a pair of directions), `sample` (a direction with its weight f · cos θᵢ / pdf) and `pdf`
//! (the density `sample` would have produced a direction with).
//!
//! The models, and the rule that picks one per material, are [`trace::brdf`]'s
//! ([`trace::brdf::MaterialBrdf`]), the one implementation relume has:
//!
//! - [`Lambert`](trace::brdf::Lambert) for materials of roughness 1 and metallic 0
//!   ([`PbrBrdf::is_lambertian`](trace::brdf::PbrBrdf::is_lambertian)): the
//!   reference scenes' (and Mitsuba 3's `diffuse`) pure Lambertian, cosine-sampled;
//! - [`PbrBrdf`](trace::brdf::PbrBrdf) otherwise: the glTF 2.0 metallic–roughness BRDF (GGX with height-correlated
//!   Smith masking, Schlick Fresnel, Lambertian base), sampled by picking a lobe and drawing a
//!   visible GGX normal (Heitz 2018) or a cosine direction; `pdf` is the mixture density, so
//!   the integrator's MIS against the environment sees the density it really sampled with.
//!
//! Directions point away from the surface: `wo` towards the viewer, `wi` towards the light.
//! Cosines and the one-sided test are taken against the shading (interpolated vertex) normal,
//! as Mitsuba 3 does (its BSDFs work in the shading frame): the BSDF is zero unless both `wo`
//! and `wi` lie above it, so a surface seen from behind is black and light from below it is
//! ignored.

use crate::pixel_sampler::PixelSampler;
use glam::Vec3;
pub use trace::brdf::BrdfSample;
/// The reflectance model of one surface point: [`trace::brdf::MaterialBrdf`], the one rule
/// (Lambert or glTF metallic–roughness per material) the transport precompute uses too.
pub use trace::brdf::MaterialBrdf as Bsdf;

/// A direction drawn from `bsdf`: one stratified 2-D value for the direction and, for the
/// two-lobe model only, one more value picking the lobe (so Lambertian paths use the same
/// random numbers as before glossy materials existed). `None` when `wo` is below the surface
/// or the sample falls under it.
pub fn sample_bsdf(bsdf: &Bsdf, n: Vec3, wo: Vec3, sampler: &mut PixelSampler) -> Option<BrdfSample> {
    let (u1, u2) = sampler.next_2d();
    bsdf.sample(n, wo, u1 as f32, u2 as f32, || sampler.next_1d() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::scene::Material;
    use trace::brdf::{Lambert, PbrBrdf};

    fn material(roughness: f32, metallic: f32) -> Material {
        Material { name: "m".into(), base_color: [1.0; 3], roughness, metallic, double_sided: false }
    }

    #[test]
    fn lambertian_materials_get_the_pure_lambertian_and_others_the_gltf_brdf() {
        let albedo = [0.2, 0.5, 0.9];
        assert_eq!(Bsdf::for_material(&material(1.0, 0.0), albedo), Bsdf::Lambert(Lambert { albedo }));
        let glossy = Bsdf::for_material(&material(0.3, 1.0), albedo);
        assert_eq!(glossy, Bsdf::Pbr(PbrBrdf { base_color: albedo, roughness: 0.3, metallic: 1.0 }));
        // Mitsuba's `diffuse`: albedo/π · cos, one-sided about the shading normal.
        let n = Vec3::Y;
        let wi = Vec3::new(0.6, 0.8, 0.0);
        let f = Bsdf::for_material(&material(1.0, 0.0), albedo).eval(n, Vec3::Y, wi);
        for c in 0..3 {
            assert!((f[c] - albedo[c] * 0.8 * std::f32::consts::FRAC_1_PI).abs() < 1e-7);
        }
        assert_eq!(glossy.eval(n, -Vec3::Y, wi), [0.0; 3]);
    }

    #[test]
    fn sampled_weight_is_eval_over_pdf_for_both_models() {
        let n = Vec3::new(0.3, 0.9, -0.3).normalize();
        let wo = Vec3::new(0.0, 1.0, 0.2).normalize();
        let mut sampler = PixelSampler::new(0, 0, 7);
        for bsdf in
            [Bsdf::for_material(&material(1.0, 0.0), [0.5; 3]), Bsdf::for_material(&material(0.4, 0.5), [0.5; 3])]
        {
            for _ in 0..2000 {
                let Some(s) = sample_bsdf(&bsdf, n, wo, &mut sampler) else { continue };
                assert!(n.dot(s.wi) > 0.0);
                assert!((s.pdf - bsdf.pdf(n, wo, s.wi)).abs() <= 1e-3 * s.pdf);
                let f = bsdf.eval(n, wo, s.wi);
                assert!((f[0] / s.pdf - s.weight[0]).abs() <= 1e-3 * s.weight[0].max(1.0));
            }
        }
    }
}
