//! Glossy fixed-view transport for pixel rows: the microfacet BRDF toward a fixed camera.
//!
//! With the camera fixed, the radiance a camera sample sees off any BRDF is still linear in
//! the distant lighting (Ng, Ramamoorthi & Hanrahan 2003, §3: image relighting, "any BRDF"):
//!
//! ```text
//!     L_o(ω_o) = ∫ f(ω_o, ω) L(ω) V(ω) max(0, n·ω) dω,    entry_j = ∫ b_j(ω) f(ω_o, ω) V(ω) max(0, n·ω) dω,
//! ```
//!
//! ω_o pointing back to the camera, f the glTF 2.0 metallic–roughness BRDF of the hit
//! ([`trace::brdf::PbrBrdf`]: GGX, height-correlated Smith, Schlick) with base colour = the
//! interpolated vertex albedo and roughness/metallic from `Scene::materials` of the hit
//! triangle. The albedo is inside f, so pixel rows keep `albedo_applied = true`, one row per
//! channel when the base colours are coloured. A material with roughness 1 and metallic 0
//! is the reference scenes' Lambertian (`trace::brdf::MaterialBrdf::for_material`, the rule
//! mc-render uses too) and keeps the diffuse path
//! of [`crate::integrate`] bit for bit, with no BRDF evaluation and no BRDF sample (skip
//! rule 5); the statistics count diffuse and glossy samples apart.
//!
//! ## Two estimators, one integral (multiple importance sampling)
//!
//! 1. **Texel strata** ([`crate::integrate::Integrator::point_with`] with a [`GlossyPoint`]):
//!    S jittered samples per cube texel, uniform over the texel's face area (2/R)², so with
//!    dω = J da db their density is ρ_t(ω) = S R² / (4 J(ω)) samples per steradian, where
//!    J = |d|⁻³ = max(|ω_x|, |ω_y|, |ω_z|)³ for a unit ω. This resolves rough lobes well.
//! 2. **BRDF samples**: N_b directions per hit reflected off GGX visible normals (Heitz 2018,
//!    "Sampling the GGX Distribution of Visible Normals"), pdf p_b = G₁(ω_o) D(h) / (4 n·ω_o)
//!    ([`trace::brdf::GgxLobe`]), density ρ_b = N_b p_b. Only the specular lobe is sampled:
//!    the diffuse base is smooth and the texel strata already cover the whole sphere, which is
//!    all MIS needs of the techniques together.
//!
//! Each sample's f·V·cos is weighted by its technique's share m_t or m_b = 1 − m_t (Veach 1997,
//! §9.2, multi-sample model: balance heuristic m_t = ρ_t/(ρ_t + ρ_b), or the power heuristic
//! with β = 2, m_t = ρ_t²/(ρ_t² + ρ_b²)); a texel sample keeps its stratified weight
//! w_k = ΔΩ J_k/ΣJ (≈ 1/ρ_t, exact for a constant per texel as in the diffuse rows) and lands in
//! its own texel, a BRDF sample adds m_b f V cos / ρ_b to the texel of its direction (cube:R)
//! or times Y_i(ω) to every SH column (sh:L). m_t + m_b = 1 everywhere, so the sum is an
//! unbiased estimate of the integral (up to the texel weights' self-normalisation, which the
//! diffuse rows share), whatever the lobe.
//!
//! ## Where BRDF samples pay ([`lobe_is_sharp`])
//!
//! The texel strata are about δ = π / (2R√S) apart (a face spans π/2 over R texels, S samples
//! each). `--brdf-sampling auto` adds BRDF samples where they were measured to lower the error
//! (`examples/mis_sweep.rs`, run by `bench/bounces/glossy.sh`: one pixel of a metal plane
//! against a converged row, mean over 8 seeds, 64 BRDF samples, power heuristic; errors per
//! texel (L1), under a uniform environment, and relit by courtyard.exr):
//!
//! - cube:R (cube:8 × 4 and cube:16 × 1 samples alike): at α = 0.1 δ MIS cuts every error 25 to
//!   80 times; at α = 0.4 δ the uniform error 10 to 20 times, the per-texel error by half; at
//!   α ≈ 0.9 δ the per-texel and courtyard errors tie and the uniform one is still 6–8 times
//!   lower; beyond 1.6 δ the texel strata win (a cube column is one texel, which a stratified
//!   sample resolves better than unstratified BRDF samples splatted into it). So: α < δ.
//! - sh:L columns integrate over the whole sphere, where samples concentrated on the lobe help
//!   for every lobe measured (up to α = 3.7 δ, where they still tie): α < 4 δ.
//!
//! `mis` draws them at every glossy hit, `texels` never.
//!
//! ## Glossy interreflection
//!
//! With `--bounces`, paths leave a glossy hit by BRDF sampling ([`PbrBrdf::sample`], weight
//! f cos / pdf) and continue by BRDF sampling at every glossy path vertex
//! ([`crate::bounce`]); Lambertian vertices keep cosine sampling.
//!
//! Vertex rows stay diffuse: a vertex has no view direction, so its own reflectance is
//! Lambertian with its albedo factored out, whatever its material (the sidecar says
//! `"vertex_rows_brdf": "lambertian"`); light bouncing off glossy surfaces on the way to it
//! does use their BRDF.

use crate::integrate::{BrdfSample, Counts, Integrand, Integrator, Projection, RayOrigins, Scratch};
use crate::occluders::Occluders;
use crate::spec::{BrdfSampling, GlossySpec, MisHeuristic};
use glam::Vec3;
use trace::brdf::{GgxLobe, PbrBrdf, ShadingFrame};
use trace::sampling::{balance_heuristic, power_heuristic, Rng, Strata};

/// Lobes with α below this many texel-sample spacings get BRDF samples under
/// [`BrdfSampling::Auto`], for cube-texel columns and for SH columns (module docs: measured).
pub const SHARP_LOBE_SPACINGS_CUBE: f32 = 1.0;
pub const SHARP_LOBE_SPACINGS_SH: f32 = 4.0;

/// Whether a GGX lobe of width `alpha` is too sharp for texel strata of `resolution` with
/// `texel_samples` samples each, projected as `projection` (module docs: α < c δ,
/// δ = π/(2R√S)).
pub fn lobe_is_sharp(alpha: f32, resolution: usize, texel_samples: usize, projection: Projection) -> bool {
    let spacing = std::f32::consts::PI / (2.0 * resolution as f32 * (texel_samples as f32).sqrt());
    let spacings = match projection {
        Projection::Texels => SHARP_LOBE_SPACINGS_CUBE,
        Projection::Sh { .. } => SHARP_LOBE_SPACINGS_SH,
    };
    alpha < spacings * spacing
}

/// The BRDF-sample technique of one run and its MIS weights.
#[derive(Clone, Copy, Debug)]
pub struct Mis {
    /// ρ_t · J = S R² / 4: the texel technique's density per steradian times the Jacobian.
    texel_density: f64,
    brdf_samples: usize,
    strata: Strata,
    heuristic: MisHeuristic,
}

impl Mis {
    /// The MIS set-up for texel strata of `resolution` × `texel_samples`.
    pub fn new(spec: &GlossySpec, resolution: usize, texel_samples: usize) -> Mis {
        Mis {
            texel_density: (texel_samples * resolution * resolution) as f64 / 4.0,
            brdf_samples: spec.brdf_samples,
            strata: Strata::for_count(spec.brdf_samples),
            heuristic: spec.heuristic,
        }
    }

    /// Weight of the technique with sample density `own` against the other's `other`.
    #[inline]
    fn weight(&self, own: f64, other: f64) -> f64 {
        match self.heuristic {
            MisHeuristic::Balance => balance_heuristic(own, other),
            MisHeuristic::Power => power_heuristic(own, other),
        }
    }

    /// ρ_t(ω) for a sample whose face Jacobian is `jacobian`.
    #[inline]
    fn texel_density(&self, jacobian: f64) -> f64 {
        self.texel_density / jacobian
    }

    /// ρ_b(ω) for a lobe pdf.
    #[inline]
    fn brdf_density(&self, pdf: f32) -> f64 {
        self.brdf_samples as f64 * pdf as f64
    }
}

/// Whether a glossy hit with this lobe gets BRDF samples under `spec`.
pub fn use_brdf_samples(
    spec: &GlossySpec,
    lobe: GgxLobe,
    resolution: usize,
    texel_samples: usize,
    projection: Projection,
) -> bool {
    match spec.sampling {
        BrdfSampling::Auto => lobe_is_sharp(lobe.alpha, resolution, texel_samples, projection),
        BrdfSampling::Mis => true,
        BrdfSampling::Texels => false,
    }
}

/// A glossy camera hit: its BRDF in its shading frame, the direction to the camera, and the
/// MIS set-up when BRDF samples share the integral.
#[derive(Clone, Copy, Debug)]
pub struct GlossyPoint {
    pub brdf: PbrBrdf,
    pub frame: ShadingFrame,
    /// ω_o in the shading frame.
    wo: Vec3,
    lobe: GgxLobe,
    mis: Option<Mis>,
}

impl GlossyPoint {
    /// `normal` is the unit shading normal, `wo` the unit direction towards the camera.
    pub fn new(brdf: PbrBrdf, normal: Vec3, wo: Vec3, mis: Option<Mis>) -> GlossyPoint {
        let frame = ShadingFrame::new(normal);
        GlossyPoint { brdf, frame, wo: frame.to_local(wo), lobe: brdf.lobe(), mis }
    }

    pub fn uses_brdf_samples(&self) -> bool {
        self.mis.is_some()
    }
}

impl Integrand<3> for GlossyPoint {
    const NORMALISATION: f64 = 1.0;
    const GLOSSY: bool = true;

    /// m_t(ω) f(ω_o, ω) cos θ per channel.
    #[inline]
    fn eval(&self, dir: Vec3, cos: f32, jacobian: f32) -> [f64; 3] {
        let wi = self.frame.to_local(dir);
        let f = self.brdf.f_local(self.wo, wi);
        let weight = match &self.mis {
            Some(mis) => {
                let own = mis.texel_density(jacobian as f64);
                cos as f64 * mis.weight(own, mis.brdf_density(self.lobe.pdf(self.wo, wi)))
            }
            None => cos as f64,
        };
        f.map(|f| f as f64 * weight)
    }
    /// MIS weights assume the same texel density everywhere: no refined texels there.
    fn refinable(&self) -> bool {
        !self.uses_brdf_samples()
    }
}

impl Integrator<'_> {
    /// The BRDF-sample half of a glossy hit's MIS estimate (module docs): N_b stratified VNDF
    /// directions, each adding m_b f V cos / ρ_b per channel to the texel of its direction
    /// (`emit(texel, value)`) or to every SH column (`emit(i, value · Y_i(ω))`). Columns may be
    /// emitted more than once. Does nothing for a point without BRDF samples.
    ///
    /// The samples are drawn first, their rays cast together ([`crate::integrate::RayLists::cast`]), and then
    /// integrated in order: the rows of tracing them one by one.
    #[allow(clippy::too_many_arguments)]
    pub fn brdf_samples(
        &self,
        point: &GlossyPoint,
        origins: &RayOrigins,
        occluders: &Occluders,
        rng: &mut Rng,
        scratch: &mut Scratch,
        counts: &mut Counts,
        mut emit: impl FnMut(usize, [f64; 3]),
    ) {
        let Some(mis) = &point.mis else {
            return;
        };
        let resolution = self.table.resolution();
        let Scratch { rays, brdf, sh_values, .. } = scratch;
        brdf.clear();
        rays.clear();
        for k in 0..mis.strata.count() {
            let (u1, u2) = mis.strata.sample(k, rng);
            counts.brdf_samples += 1;
            let Some((wi, pdf)) = point.lobe.sample(point.wo, u1, u2) else {
                continue; // reflected below the surface: f = 0
            };
            let dir = point.frame.to_world(wi).normalize();
            if self.shadowed {
                if origins.normal.dot(dir) >= 0.0 && !occluders.may_occlude_direction(dir) {
                    counts.brdf_rays_skipped += 1;
                } else {
                    counts.brdf_rays += 1;
                    rays.push(origins, dir, brdf.len());
                }
            }
            brdf.push(BrdfSample { wi, pdf, dir, occluded: false });
        }
        rays.cast(self.accel, origins, |i| brdf[i].occluded = true);
        for sample in brdf.iter().filter(|s| !s.occluded) {
            let BrdfSample { wi, pdf, dir, .. } = *sample;
            let own = mis.brdf_density(pdf);
            let jacobian = dir.abs().max_element().powi(3) as f64;
            let weight = mis.weight(own, mis.texel_density(jacobian)) / own * wi.z as f64;
            let value = point.brdf.f_local(point.wo, wi).map(|f| f as f64 * weight);
            match self.projection {
                Projection::Texels => {
                    let texel = formats::cubemap::direction_to_texel(dir.as_dvec3(), resolution).index(resolution);
                    emit(texel, value);
                }
                Projection::Sh { order } => {
                    formats::sh::eval(order, dir.as_dvec3(), sh_values);
                    for (i, y) in sh_values.iter().enumerate() {
                        emit(i, value.map(|v| v * y));
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sharpness_follows_the_strata_spacing() {
        // R = 16, S = 1: δ = π/32 ≈ 0.098; cube threshold α < 0.098 (roughness < 0.31), SH
        // threshold α < 0.39 (roughness < 0.63).
        let (cube, sh) = (Projection::Texels, Projection::Sh { order: 8 });
        assert!(lobe_is_sharp(GgxLobe::from_roughness(0.3).alpha, 16, 1, cube));
        assert!(!lobe_is_sharp(GgxLobe::from_roughness(0.32).alpha, 16, 1, cube));
        assert!(lobe_is_sharp(GgxLobe::from_roughness(0.6).alpha, 16, 1, sh));
        assert!(!lobe_is_sharp(GgxLobe::from_roughness(0.65).alpha, 16, 1, sh));
        // Four times the samples halve the spacing.
        assert!(lobe_is_sharp(0.07, 16, 1, cube) && !lobe_is_sharp(0.07, 16, 4, cube));
    }

    #[test]
    fn heuristics_weights_sum_to_one() {
        for heuristic in [MisHeuristic::Balance, MisHeuristic::Power] {
            let spec = GlossySpec { heuristic, ..GlossySpec::default() };
            let mis = Mis::new(&spec, 8, 4);
            for (a, b) in [(1.0, 1.0), (1e-3, 5e4), (7.0, 0.0), (2.5, 3.5)] {
                let sum = mis.weight(a, b) + mis.weight(b, a);
                assert!((sum - 1.0).abs() < 1e-12, "{heuristic:?} {a} {b}: {sum}");
            }
        }
        // Texel density: S R²/4 over the Jacobian, e.g. the face centre (J = 1) of R = 8, S = 4.
        let mis = Mis::new(&GlossySpec::default(), 8, 4);
        assert_eq!(mis.texel_density(1.0), 64.0);
    }
}
