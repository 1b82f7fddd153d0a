//! Reflectance models: Lambert and the glTF 2.0 metallic–roughness microfacet BRDF.
//!
//! The microfacet lobe is GGX / Trowbridge–Reitz (Walter et al. 2007, "Microfacet Models for
//! Refraction through Rough Surfaces", eq. 33) with the height-correlated Smith
//! masking–shadowing term G₂ = 1 / (1 + Λ(ωo) + Λ(ωi)) (Heitz 2014, "Understanding the
//! Masking-Shadowing Function in Microfacet-Based BRDFs", §5.3 and eq. 99), and Schlick's
//! Fresnel approximation. The material combines them as the glTF 2.0 specification's
//! Appendix B ("BRDF Implementation") does:
//!
//! ```text
//!     α      = roughness²
//!     c_diff = lerp(baseColor, 0, metallic)
//!     F₀     = lerp(0.04, baseColor, metallic)
//!     F      = F₀ + (1 − F₀)(1 − |ωo·h|)⁵                 (h = normalize(ωo + ωi))
//!     f      = (1 − F) c_diff / π  +  F D(h) G₂(ωo, ωi) / (4 |n·ωo| |n·ωi|)
//! ```
//!
//! (`mix(dielectric_brdf, metal_brdf, metallic)` with `fresnel_mix` of ior 1.5 for the
//! dielectric; the two Fresnel terms blend linearly in F₀ exactly as written above.)
//! Because ωo·h = ωi·h, f is reciprocal: f(ωo, ωi) = f(ωi, ωo).
//!
//! Sampling picks the specular lobe with a probability from the Fresnel reflectance at ωo and
//! draws the half vector from the distribution of *visible* normals (Heitz 2018, "Sampling
//! the GGX Distribution of Visible Normals", JCGT 7(4)), whose density is
//! D_ωo(m) = G₁(ωo) max(0, ωo·m) D(m) / (n·ωo) (Heitz & d'Eon 2014, eq. 2); the reflected
//! direction then has pdf D_ωo(m) / (4 ωo·m) = G₁(ωo) D(m) / (4 n·ωo), and the sample weight
//! of the pure lobe is G₂/G₁. The diffuse lobe is cosine-sampled. [`PbrBrdf::pdf`] is the
//! mixture density, ready for multiple importance sampling.
//!
//! Conventions (as `mc-render`'s BSDFs): directions point away from the surface, ωo towards the
//! viewer, ωi towards the light; cosines are taken against the shading normal; the surface is
//! one-sided, so f = 0 unless both directions are above it. `eval` returns f · cos θi and a
//! sample's `weight` is f · cos θi / pdf, per linear RGB channel. The core formulas take
//! directions in the local shading frame (normal = +Z, [`ShadingFrame`]); [`PbrBrdf`] and
//! [`Lambert`] take world directions and the shading normal.
//!
//! Lambertian test scenes: glTF's "roughness 1, metallic 0" still has a 4 % specular layer in
//! this model, while the reference scenes (and Mitsuba's `diffuse`) mean a pure Lambertian by
//! it. [`PbrBrdf::is_lambertian`] names that case, and [`MaterialBrdf::for_material`] is the one
//! rule every estimator uses to pick the model of a material: [`Lambert`] for it (callers keep
//! the pure diffuse path and skip glossy work), [`PbrBrdf`] for everything else.

use crate::accel::SurfacePoint;
use crate::sampling::{cosine_hemisphere, orthonormal_frame};
use formats::scene::{Material, Scene};
use glam::Vec3;
use std::f32::consts::{FRAC_1_PI, PI};

/// Smallest GGX α used: smoother surfaces are clamped to it (a mirror is a delta lobe that a
/// density-based estimator cannot represent; at α = 10⁻³ the peak D = 1/(πα²) still fits f32
/// with room to spare).
pub const MIN_ALPHA: f32 = 1e-3;

/// Reflectance at normal incidence of a dielectric of ior 1.5: ((1.5 − 1)/(1.5 + 1))² = 0.04.
pub const DIELECTRIC_F0: f32 = 0.04;

// ---------------------------------------------------------------------------------------------
// GGX, Smith and Schlick, in the local shading frame (normal = +Z)
// ---------------------------------------------------------------------------------------------

/// GGX normal distribution D(m) for a microfacet normal at cos θm from the macro normal:
/// α² / (π (cos²θm (α² − 1) + 1)²) (Walter et al. 2007, eq. 33); 0 below the surface.
/// Normalised so that ∫ D(m) cos θm dm = 1.
pub fn ggx_d(alpha: f32, cos_m: f32) -> f32 {
    if cos_m <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let denom = cos_m * cos_m * (a2 - 1.0) + 1.0;
    a2 / (PI * denom * denom)
}

/// Smith's auxiliary Λ(ω) for GGX: (−1 + √(1 + α² tan²θ)) / 2 (Heitz 2014, eq. 86), written
/// with tan²θ = (1 − cos²θ)/cos²θ; ∞ at or below the horizon.
pub fn smith_lambda(alpha: f32, cos: f32) -> f32 {
    if cos <= 0.0 {
        return f32::INFINITY;
    }
    let cos2 = cos * cos;
    let tan2 = (1.0 - cos2).max(0.0) / cos2;
    0.5 * ((1.0 + alpha * alpha * tan2).sqrt() - 1.0)
}

/// Smith masking G₁(ω) = 1 / (1 + Λ(ω)).
pub fn smith_g1(alpha: f32, cos: f32) -> f32 {
    1.0 / (1.0 + smith_lambda(alpha, cos))
}

/// Height-correlated Smith masking–shadowing G₂(ωo, ωi) = 1 / (1 + Λ(ωo) + Λ(ωi))
/// (Heitz 2014, eq. 99); 0 when either direction is at or below the horizon.
pub fn smith_g2(alpha: f32, cos_o: f32, cos_i: f32) -> f32 {
    1.0 / (1.0 + smith_lambda(alpha, cos_o) + smith_lambda(alpha, cos_i))
}

/// Schlick's Fresnel approximation F₀ + (1 − F₀)(1 − cos)⁵, per channel (Schlick 1994).
pub fn schlick_fresnel(f0: [f32; 3], cos: f32) -> [f32; 3] {
    let m = (1.0 - cos.abs()).clamp(0.0, 1.0);
    let m5 = (m * m) * (m * m) * m;
    f0.map(|f| f + (1.0 - f) * m5)
}

/// A visible microfacet normal for the local direction `wo` (z > 0) from (u1, u2) ∈ \[0,1)²:
/// Heitz 2018, Listing 1 (isotropic α). Its density is [`visible_normal_pdf`].
pub fn sample_visible_normal(alpha: f32, wo: Vec3, u1: f32, u2: f32) -> Vec3 {
    // Stretch the view direction to the hemisphere configuration (α = 1).
    let vh = Vec3::new(alpha * wo.x, alpha * wo.y, wo.z).normalize();
    let len2 = vh.x * vh.x + vh.y * vh.y;
    let t1 = if len2 > 0.0 { Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt() } else { Vec3::X };
    let t2 = vh.cross(t1);
    // Uniform point on the disk, warped onto the projected visible half-disk.
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    // Unstretch back to the ellipsoid configuration.
    Vec3::new(alpha * nh.x, alpha * nh.y, nh.z.max(0.0)).normalize()
}

/// Density (per solid angle of m) of [`sample_visible_normal`]:
/// D_ωo(m) = G₁(ωo) max(0, ωo·m) D(m) / cos θo (Heitz & d'Eon 2014, eq. 2).
pub fn visible_normal_pdf(alpha: f32, wo: Vec3, m: Vec3) -> f32 {
    if wo.z <= 0.0 {
        return 0.0;
    }
    smith_g1(alpha, wo.z) * wo.dot(m).max(0.0) * ggx_d(alpha, m.z) / wo.z
}

/// ωo mirrored about the unit normal m.
pub fn reflect(wo: Vec3, m: Vec3) -> Vec3 {
    2.0 * wo.dot(m) * m - wo
}

/// The GGX specular lobe alone with F = 1: f = D(h) G₂ / (4 cos θo cos θi). Its directional
/// albedo ∫ f cos θi dωi is 1 minus the energy that single scattering loses to multiple
/// bounces between microfacets (Heitz et al. 2016), which grows with α.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GgxLobe {
    pub alpha: f32,
}

impl GgxLobe {
    /// The lobe of a glTF roughness: α = roughness², at least [`MIN_ALPHA`].
    pub fn from_roughness(roughness: f32) -> GgxLobe {
        GgxLobe { alpha: (roughness * roughness).max(MIN_ALPHA) }
    }

    /// f (not × cos) for local directions; 0 unless both are above the surface.
    pub fn f(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let h = (wo + wi).normalize();
        ggx_d(self.alpha, h.z) * smith_g2(self.alpha, wo.z, wi.z) / (4.0 * wo.z * wi.z)
    }

    /// A reflected direction from a visible normal, with its pdf; `None` when ωo is below the
    /// surface or the reflection goes under it (that sample then contributes 0).
    pub fn sample(&self, wo: Vec3, u1: f32, u2: f32) -> Option<(Vec3, f32)> {
        if wo.z <= 0.0 {
            return None;
        }
        let m = sample_visible_normal(self.alpha, wo, u1, u2);
        let wi = reflect(wo, m);
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        (pdf > 0.0 && pdf.is_finite()).then_some((wi, pdf))
    }

    /// Density of [`GgxLobe::sample`] producing `wi`: G₁(ωo) D(h) / (4 cos θo).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let h = (wo + wi).normalize();
        smith_g1(self.alpha, wo.z) * ggx_d(self.alpha, h.z) / (4.0 * wo.z)
    }
}

// ---------------------------------------------------------------------------------------------
// Frames and materials in world space
// ---------------------------------------------------------------------------------------------

/// An orthonormal frame (t, b, n) around a unit shading normal n (Duff et al. 2017).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingFrame {
    pub t: Vec3,
    pub b: Vec3,
    pub n: Vec3,
}

impl ShadingFrame {
    pub fn new(n: Vec3) -> ShadingFrame {
        let (t, b) = orthonormal_frame(n);
        ShadingFrame { t, b, n }
    }
    pub fn to_local(&self, w: Vec3) -> Vec3 {
        Vec3::new(w.dot(self.t), w.dot(self.b), w.dot(self.n))
    }
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.t * v.x + self.b * v.y + self.n * v.z
    }
}

/// A direction drawn by a BRDF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrdfSample {
    pub wi: Vec3,
    /// f · cos θi / pdf, per channel.
    pub weight: [f32; 3],
    /// Density per solid angle (the mixture density of every lobe, [`PbrBrdf::pdf`]).
    pub pdf: f32,
}

/// Lambertian reflection f = albedo / π, one-sided about the shading normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lambert {
    pub albedo: [f32; 3],
}

impl Lambert {
    /// f · cos θi.
    pub fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> [f32; 3] {
        let cos_i = n.dot(wi);
        if n.dot(wo) <= 0.0 || cos_i <= 0.0 {
            return [0.0; 3];
        }
        self.albedo.map(|a| a * cos_i * FRAC_1_PI)
    }

    /// Cosine-weighted direction above `n` (pdf cos θi / π, weight = albedo).
    pub fn sample(&self, n: Vec3, wo: Vec3, u1: f32, u2: f32) -> Option<BrdfSample> {
        if n.dot(wo) <= 0.0 {
            return None;
        }
        let wi = ShadingFrame::new(n).to_world(cosine_hemisphere(u1, u2)).normalize();
        let pdf = self.pdf(n, wo, wi);
        (pdf > 0.0).then_some(BrdfSample { wi, weight: self.albedo, pdf })
    }

    pub fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        let cos_i = n.dot(wi);
        if n.dot(wo) <= 0.0 || cos_i <= 0.0 {
            return 0.0;
        }
        cos_i * FRAC_1_PI
    }
}

/// The glTF 2.0 metallic–roughness BRDF (module docs for the formula).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PbrBrdf {
    /// Linear RGB base colour (glTF baseColorFactor × texture × COLOR_0).
    pub base_color: [f32; 3],
    /// Perceptual roughness in \[0, 1\]; α = roughness².
    pub roughness: f32,
    pub metallic: f32,
}

impl PbrBrdf {
    /// `true` for roughness 1 and metallic 0: the reference scenes' Lambertian (see the module
    /// docs), to be shaded as [`Lambert`] with albedo = base colour.
    pub fn is_lambertian(&self) -> bool {
        self.roughness >= 1.0 && self.metallic <= 0.0
    }

    pub fn lobe(&self) -> GgxLobe {
        GgxLobe::from_roughness(self.roughness.clamp(0.0, 1.0))
    }

    /// c_diff = baseColor · (1 − metallic).
    pub fn diffuse_color(&self) -> [f32; 3] {
        let m = self.metallic.clamp(0.0, 1.0);
        self.base_color.map(|c| c * (1.0 - m))
    }

    /// F₀ = lerp(0.04, baseColor, metallic).
    pub fn f0(&self) -> [f32; 3] {
        let m = self.metallic.clamp(0.0, 1.0);
        self.base_color.map(|c| DIELECTRIC_F0 + (c - DIELECTRIC_F0) * m)
    }

    /// f for local directions (not × cos); 0 unless both are above the surface.
    pub fn f_local(&self, wo: Vec3, wi: Vec3) -> [f32; 3] {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return [0.0; 3];
        }
        let h = (wo + wi).normalize();
        let fresnel = schlick_fresnel(self.f0(), wo.dot(h));
        let specular = self.lobe().f(wo, wi);
        let diffuse = self.diffuse_color();
        [0, 1, 2].map(|c| (1.0 - fresnel[c]) * diffuse[c] * FRAC_1_PI + fresnel[c] * specular)
    }

    /// Probability of sampling the specular lobe for `wo` (local): its share of the reflectance
    /// estimated from F(cos θo), so a metal samples only the lobe and a black diffuse base
    /// never wastes samples on it.
    pub fn specular_probability(&self, wo: Vec3) -> f32 {
        let fresnel = schlick_fresnel(self.f0(), wo.z);
        let diffuse = self.diffuse_color();
        let s: f32 = fresnel.iter().sum();
        let d: f32 = (0..3).map(|c| (1.0 - fresnel[c]) * diffuse[c]).sum();
        if s + d > 0.0 {
            s / (s + d)
        } else {
            1.0
        }
    }

    /// Mixture density of [`PbrBrdf::sample`] for local directions.
    pub fn pdf_local(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let p = self.specular_probability(wo);
        p * self.lobe().pdf(wo, wi) + (1.0 - p) * wi.z * FRAC_1_PI
    }

    /// f · cos θi for world directions about the unit shading normal `n`.
    pub fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> [f32; 3] {
        let frame = ShadingFrame::new(n);
        let (wo, wi) = (frame.to_local(wo), frame.to_local(wi));
        self.f_local(wo, wi).map(|f| f * wi.z.max(0.0))
    }

    pub fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        let frame = ShadingFrame::new(n);
        self.pdf_local(frame.to_local(wo), frame.to_local(wi))
    }

    /// A direction from `u_lobe` (picks the lobe) and (u1, u2); `None` when `wo` is below the
    /// surface or the sample falls under it.
    pub fn sample(&self, n: Vec3, wo: Vec3, u_lobe: f32, u1: f32, u2: f32) -> Option<BrdfSample> {
        let frame = ShadingFrame::new(n);
        let wo_local = frame.to_local(wo);
        if wo_local.z <= 0.0 {
            return None;
        }
        let wi_local = if u_lobe < self.specular_probability(wo_local) {
            self.lobe().sample(wo_local, u1, u2)?.0
        } else {
            cosine_hemisphere(u1, u2)
        };
        let pdf = self.pdf_local(wo_local, wi_local);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        let f = self.f_local(wo_local, wi_local);
        let weight = f.map(|f| f * wi_local.z / pdf);
        Some(BrdfSample { wi: frame.to_world(wi_local).normalize(), weight, pdf })
    }
}

/// The reflectance model of a surface: [`Lambert`] for the reference scenes' Lambertian
/// materials (roughness 1, metallic 0: [`PbrBrdf::is_lambertian`]), the glTF
/// metallic–roughness [`PbrBrdf`] otherwise. One rule for the transport precompute (its
/// diffuse and glossy rows, its bounces) and the Monte Carlo reference alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialBrdf {
    Lambert(Lambert),
    Pbr(PbrBrdf),
}

impl MaterialBrdf {
    /// The model of `material` with the point's base colour (baseColorFactor × texture ×
    /// COLOR_0, interpolated from the vertices).
    pub fn for_material(material: &Material, base_color: [f32; 3]) -> MaterialBrdf {
        let pbr = PbrBrdf { base_color, roughness: material.roughness, metallic: material.metallic };
        if pbr.is_lambertian() {
            MaterialBrdf::Lambert(Lambert { albedo: base_color })
        } else {
            MaterialBrdf::Pbr(pbr)
        }
    }

    /// The model at a surface point: its triangle's material, its interpolated albedo as the
    /// base colour.
    pub fn at(scene: &Scene, surface: &SurfacePoint) -> MaterialBrdf {
        let material = &scene.materials[scene.triangle_material[surface.triangle as usize] as usize];
        MaterialBrdf::for_material(material, surface.albedo)
    }

    /// f · cos θi about the unit shading normal `n`.
    pub fn eval(&self, n: Vec3, wo: Vec3, wi: Vec3) -> [f32; 3] {
        match self {
            MaterialBrdf::Lambert(b) => b.eval(n, wo, wi),
            MaterialBrdf::Pbr(b) => b.eval(n, wo, wi),
        }
    }

    /// Density of [`MaterialBrdf::sample`] producing `wi`.
    pub fn pdf(&self, n: Vec3, wo: Vec3, wi: Vec3) -> f32 {
        match self {
            MaterialBrdf::Lambert(b) => b.pdf(n, wo, wi),
            MaterialBrdf::Pbr(b) => b.pdf(n, wo, wi),
        }
    }

    /// A direction from (u1, u2) and, for the two-lobe model only, a lobe choice `u_lobe()`
    /// (drawn only then, so a Lambertian surface consumes two numbers, as before glossy
    /// materials existed). `None` when `wo` is below the surface or the sample falls under it.
    pub fn sample(&self, n: Vec3, wo: Vec3, u1: f32, u2: f32, u_lobe: impl FnOnce() -> f32) -> Option<BrdfSample> {
        match self {
            MaterialBrdf::Lambert(b) => b.sample(n, wo, u1, u2),
            MaterialBrdf::Pbr(b) => b.sample(n, wo, u_lobe(), u1, u2),
        }
    }
}

/// Directional albedo E(ωo) = ∫ f cos θi dωi of the F = 1 GGX lobe of width `alpha` for the
/// local direction `wo`, by a midpoint quadrature over the microfacet normal in the variable
/// ξ = tan²θm / (α² + tan²θm) of the GGX projected-area CDF, where D(m) cos θm dm = dξ dφ / 2π:
/// independent of the visible-normal sampler, the reference that sampling is tested against.
/// With dωi = 4 |ωo·m| dm, E = ∫ D G₂ (ωo·m) / (cos θo cos θm) dξ dφ/2π over facets facing ωo
/// whose reflection stays above the surface; `n_xi × n_phi` cells.
pub fn ggx_albedo_quadrature(alpha: f32, wo: Vec3, n_xi: usize, n_phi: usize) -> f64 {
    let mut sum = 0.0f64;
    for i in 0..n_xi {
        let xi = (i as f64 + 0.5) / n_xi as f64;
        let tan_m = alpha as f64 * (xi / (1.0 - xi)).sqrt();
        let cos_m = 1.0 / (1.0 + tan_m * tan_m).sqrt();
        let sin_m = tan_m * cos_m;
        for j in 0..n_phi {
            let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / n_phi as f64;
            let m = Vec3::new((sin_m * phi.cos()) as f32, (sin_m * phi.sin()) as f32, cos_m as f32);
            let om = wo.dot(m);
            let wi = reflect(wo, m);
            if om <= 0.0 || wi.z <= 0.0 {
                continue;
            }
            let g2 = smith_g2(alpha, wo.z, wi.z) as f64;
            sum += g2 * om as f64 / (wo.z as f64 * cos_m);
        }
    }
    sum / (n_xi * n_phi) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::Rng;

    /// Local direction at polar angle θ (azimuth 0).
    fn at_angle(theta: f32) -> Vec3 {
        Vec3::new(theta.sin(), 0.0, theta.cos())
    }

    /// ∫ g(ω) dω over the upper hemisphere, midpoint rule in (cos θ, φ) (dω = dcos dφ).
    fn hemisphere_quadrature(n_cos: usize, n_phi: usize, mut g: impl FnMut(Vec3) -> f64) -> f64 {
        let mut sum = 0.0;
        for i in 0..n_cos {
            let z = (i as f64 + 0.5) / n_cos as f64;
            let s = (1.0 - z * z).sqrt();
            for j in 0..n_phi {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / n_phi as f64;
                sum += g(Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32));
            }
        }
        sum * 2.0 * std::f64::consts::PI / (n_cos * n_phi) as f64
    }

    /// [`ggx_albedo_quadrature`] on the grid these tests were calibrated with.
    fn lobe_albedo_quadrature(alpha: f32, wo: Vec3) -> f64 {
        ggx_albedo_quadrature(alpha, wo, 600, 256)
    }

    #[test]
    fn ggx_is_normalised_over_projected_area() {
        for alpha in [0.05f32, 0.2, 0.5, 1.0] {
            // ∫ D cos dm = 2π ∫₀¹ D(μ) μ dμ, integrated on a grid fine enough for the α = 0.05 peak.
            let n = 400_000;
            let sum: f64 = (0..n)
                .map(|i| {
                    let mu = (i as f64 + 0.5) / n as f64;
                    ggx_d(alpha, mu as f32) as f64 * mu
                })
                .sum::<f64>()
                * 2.0
                * std::f64::consts::PI
                / n as f64;
            assert!((sum - 1.0).abs() < 2e-3, "α {alpha}: ∫ D cos = {sum}");
        }
    }

    /// Heitz 2014 §3.3, the "weak white furnace": ∫ G₁(ωo) D(m) max(0, ωo·m) / cos θo dm = 1,
    /// i.e. the visible-normal density integrates to one: pins D and Λ together.
    #[test]
    fn visible_normals_integrate_to_one() {
        for alpha in [0.3f32, 0.6, 1.0] {
            for theta in [0.0f32, 0.7, 1.3, 1.5] {
                let wo = at_angle(theta);
                let sum = hemisphere_quadrature(2000, 400, |m| visible_normal_pdf(alpha, wo, m) as f64);
                assert!((sum - 1.0).abs() < 5e-3, "α {alpha} θo {theta}: {sum}");
            }
        }
    }

    /// The F = 1 lobe loses energy (single scattering): albedo ≤ 1, = 1 − loss with the loss
    /// growing with α and with grazing view; the quadrature over ωi of `f`, the quadrature over
    /// m (another parametrisation) and the VNDF Monte Carlo estimate (mean G₂/G₁) agree.
    #[test]
    fn ggx_white_furnace_matches_quadrature_at_several_roughnesses() {
        let mut rng = Rng::for_stream(1, 2);
        let mut previous_loss = -1.0;
        for alpha in [0.1f32, 0.3, 0.6, 1.0] {
            let lobe = GgxLobe { alpha };
            for theta in [0.0f32, 1.0, 1.4] {
                let wo = at_angle(theta);
                let by_m = lobe_albedo_quadrature(alpha, wo);
                let count = 100_000;
                let mut mc = 0.0f64;
                for _ in 0..count {
                    if let Some((wi, pdf)) = lobe.sample(wo, rng.next_f32(), rng.next_f32()) {
                        mc += (lobe.f(wo, wi) * wi.z / pdf) as f64;
                    }
                }
                mc /= count as f64;
                assert!(by_m <= 1.0 + 1e-3, "α {alpha} θ {theta}: albedo {by_m} > 1");
                assert!((mc - by_m).abs() < 5e-3, "α {alpha} θ {theta}: VNDF MC {mc} vs quadrature {by_m}");
                if alpha >= 0.3 {
                    // Smooth enough for a direct grid over ωi.
                    let by_wi = hemisphere_quadrature(1500, 600, |wi| (lobe.f(wo, wi) * wi.z) as f64);
                    assert!((by_wi - by_m).abs() < 5e-3, "α {alpha} θ {theta}: ωi grid {by_wi} vs m grid {by_m}");
                }
                if theta == 0.0 {
                    let loss = 1.0 - by_m;
                    assert!(loss > previous_loss, "loss must grow with α: {loss} after {previous_loss}");
                    previous_loss = loss;
                }
            }
        }
        // Closed form at α = 1 head-on: D = 1/π, Λ(ωo) = 0, G₂ = 2μi/(1 + μi), so
        // E = ∫ μ/(1 + μ) dμ · 2π/(2π) = 1 − ln 2.
        let head_on = lobe_albedo_quadrature(1.0, at_angle(0.0));
        assert!((head_on - (1.0 - std::f64::consts::LN_2)).abs() < 1e-3, "α 1: {head_on} vs 1 − ln 2");
        // Little loss for a smooth lobe seen head-on.
        assert!(1.0 - lobe_albedo_quadrature(0.1, at_angle(0.0)) < 0.02);
    }

    /// ∫ f cos ≤ 1 for the full material where the glTF model conserves energy: metals at every
    /// angle (F·lobe ≤ lobe), dielectrics up to θo = 0.8 rad. (The spec's `fresnel_mix` weights
    /// the diffuse base by 1 − F(ωo·h), which at grazing view is near 1 for most ωi while the
    /// mirror lobe already reflects F ≈ 0.4: a white dielectric of roughness 0.2 reflects about
    /// 1.09 at θo = 1.2 and 1.3 at 1.4 rad. That is the model every glTF viewer renders, so it is
    /// kept as specified, not renormalised.)
    #[test]
    fn full_material_conserves_energy_and_sampling_weights_are_f_cos_over_pdf() {
        let mut rng = Rng::for_stream(3, 4);
        let n = Vec3::new(0.2, 1.0, -0.4).normalize();
        let frame = ShadingFrame::new(n);
        for metallic in [0.0f32, 1.0] {
            for roughness in [0.2f32, 0.5, 0.8, 1.0] {
                let brdf = PbrBrdf { base_color: [1.0; 3], roughness, metallic };
                let angles: &[f32] = if metallic == 1.0 { &[0.0, 0.8, 1.2, 1.5] } else { &[0.0, 0.5, 0.8] };
                for &theta in angles {
                    let wo = frame.to_world(at_angle(theta));
                    let count = 50_000;
                    let mut albedo = 0.0f64;
                    for _ in 0..count {
                        let Some(s) = brdf.sample(n, wo, rng.next_f32(), rng.next_f32(), rng.next_f32()) else {
                            continue;
                        };
                        let f = brdf.eval(n, wo, s.wi);
                        assert!((s.pdf - brdf.pdf(n, wo, s.wi)).abs() <= 1e-3 * s.pdf, "pdf");
                        assert!((f[0] / s.pdf - s.weight[0]).abs() <= 1e-3 * s.weight[0].max(1.0), "weight");
                        albedo += s.weight[1] as f64;
                    }
                    albedo /= count as f64;
                    assert!(albedo <= 1.0 + 5e-3, "metallic {metallic} r {roughness} θ {theta}: {albedo}");
                    // Above the F = 1 lobe's single-scattering albedo floor (1 − ln 2 at α = 1).
                    assert!(albedo > 0.25, "metallic {metallic} r {roughness} θ {theta}: {albedo}");
                }
            }
        }
    }

    #[test]
    fn reciprocity() {
        let mut rng = Rng::for_stream(5, 6);
        let brdf = PbrBrdf { base_color: [0.9, 0.5, 0.1], roughness: 0.4, metallic: 0.3 };
        for _ in 0..1000 {
            let wo = cosine_hemisphere(rng.next_f32(), rng.next_f32());
            let wi = cosine_hemisphere(rng.next_f32(), rng.next_f32());
            let (a, b) = (brdf.f_local(wo, wi), brdf.f_local(wi, wo));
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-5 * a[c].max(1.0), "{wo} {wi}: {a:?} vs {b:?}");
            }
        }
        let lobe = GgxLobe { alpha: 0.2 };
        let (wo, wi) = (at_angle(0.3), Vec3::new(-0.5, 0.2, 0.8).normalize());
        assert!((lobe.f(wo, wi) - lobe.f(wi, wo)).abs() < 1e-5 * lobe.f(wo, wi));
    }

    /// Sampled directions binned into equal-solid-angle cells (uniform in cos θ and φ) against
    /// the pdf integrated over each cell.
    #[test]
    fn sampling_density_matches_the_histogram() {
        let (n_cos, n_phi) = (12, 24);
        let cell = |w: Vec3| -> usize {
            let i = ((w.z * n_cos as f32) as usize).min(n_cos - 1);
            let phi = w.y.atan2(w.x).rem_euclid(2.0 * PI);
            let j = ((phi / (2.0 * PI) * n_phi as f32) as usize).min(n_phi - 1);
            i * n_phi + j
        };
        let mut rng = Rng::for_stream(7, 8);
        for (roughness, metallic) in [(0.3f32, 0.0f32), (0.6, 1.0), (0.9, 0.5)] {
            let brdf = PbrBrdf { base_color: [0.7, 0.6, 0.5], roughness, metallic };
            let wo = at_angle(0.9);
            let count = 300_000;
            let mut hist = vec![0u32; n_cos * n_phi];
            let mut accepted = 0usize;
            for _ in 0..count {
                if let Some(s) = brdf.sample(Vec3::Z, wo, rng.next_f32(), rng.next_f32(), rng.next_f32()) {
                    hist[cell(s.wi)] += 1;
                    accepted += 1;
                }
            }
            // Expected mass per cell from an 8 × 8 midpoint sub-grid of the pdf.
            let sub = 8;
            let cell_area = 2.0 * std::f64::consts::PI / (n_cos * n_phi) as f64;
            let mut total = 0.0;
            for i in 0..n_cos {
                for j in 0..n_phi {
                    let mut mass = 0.0f64;
                    for a in 0..sub {
                        for b in 0..sub {
                            let z = (i as f64 + (a as f64 + 0.5) / sub as f64) / n_cos as f64;
                            let phi =
                                2.0 * std::f64::consts::PI * (j as f64 + (b as f64 + 0.5) / sub as f64) / n_phi as f64;
                            let s = (1.0 - z * z).sqrt();
                            let wi = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32);
                            mass += brdf.pdf_local(wo, wi) as f64;
                        }
                    }
                    mass *= cell_area / (sub * sub) as f64;
                    total += mass;
                    let observed = hist[i * n_phi + j] as f64 / count as f64;
                    // Binomial standard deviation plus the sub-grid's quadrature error.
                    let sigma = (mass.max(1e-6) / count as f64).sqrt();
                    assert!(
                        (observed - mass).abs() < 5.0 * sigma + 0.03 * mass + 1e-5,
                        "r {roughness} m {metallic} cell ({i},{j}): observed {observed} expected {mass}"
                    );
                }
            }
            // Lobe samples reflected below the horizon are dropped: ∫ pdf over the hemisphere is
            // the accepted fraction.
            let fraction = accepted as f64 / count as f64;
            assert!((total - fraction).abs() < 5e-3, "∫ pdf = {total}, accepted {fraction}");
        }
    }

    #[test]
    fn one_sided_and_lambertian_cases() {
        let brdf = PbrBrdf { base_color: [1.0; 3], roughness: 0.5, metallic: 0.0 };
        assert_eq!(brdf.eval(Vec3::Y, -Vec3::Y, Vec3::Y), [0.0; 3]);
        assert_eq!(brdf.eval(Vec3::Y, Vec3::Y, -Vec3::Y), [0.0; 3]);
        assert!(brdf.sample(Vec3::Y, -Vec3::Y, 0.5, 0.5, 0.5).is_none());
        assert!(!brdf.is_lambertian());
        assert!(PbrBrdf { base_color: [0.5; 3], roughness: 1.0, metallic: 0.0 }.is_lambertian());
        let lambert = Lambert { albedo: [0.5; 3] };
        assert!((lambert.eval(Vec3::Y, Vec3::Y, Vec3::Y)[0] - 0.5 * FRAC_1_PI).abs() < 1e-7);
        // A metal samples only its lobe; F₀ = base colour.
        let metal = PbrBrdf { base_color: [0.9, 0.6, 0.3], roughness: 0.3, metallic: 1.0 };
        assert_eq!(metal.specular_probability(at_angle(0.5)), 1.0);
        assert_eq!(metal.f0(), [0.9, 0.6, 0.3]);
        assert_eq!(metal.diffuse_color(), [0.0; 3]);
    }
}
