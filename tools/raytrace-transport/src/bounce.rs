//! Interreflected diffuse transport (Sloan, Kautz & Snyder 2002, §5 "interreflected transfer"),
//! estimated by random walks whose escaping light lands in the column of its direction.
//!
//! For a diffuse point x with albedo ρ(x), the outgoing radiance is ρ(x)·(T_d(x) + T_b(x))·l
//! with the direct row T_d of [`crate::integrate`] and the bounce row
//!
//! ```text
//!     T_b(x) = 1/π ∫ V̄(x, ω) cos θ · ρ(y) (T_d(y) + T_b(y)) dω,     y = the point x sees along ω,
//! ```
//!
//! the light that reaches x after at least one bounce (V̄ = 1 − V: only directions that hit a
//! surface). Drawing ω with the cosine density cos θ/π cancels the 1/π and the cosine, so one
//! path x → y₁ → y₂ → … (each direction cosine-sampled about the shading normal of its vertex)
//! has throughput ρ(y₁)ρ(y₂)…ρ(y_k) when it escapes after its k-th vertex, and adds that
//! throughput to the column of the escape direction (a one in the texel of the direction, or
//! Y_i(ω) for sh:L) — the radiance a constant-per-texel environment sends along it. Paths end
//! when they escape, hit a back face (one-sided surfaces are black from behind, as Mitsuba 3's
//! `diffuse`) or reach N vertices, so the row holds exactly the light of 1..N bounces:
//! Mitsuba's `max_depth` = N + 2. The first direction of a path escaping is direct light, which
//! the stratified direct integral already counts: it adds nothing here (but its energy is
//! recorded for [`choose_bounces`]).
//!
//! The albedo of x itself is not in T_b (vertex rows leave it to relight, pixel rows multiply by
//! it like the direct part); the albedos of the bounce vertices are, per channel, which is why
//! a scene with coloured surfaces needs three rows per output once light bounces.
//!
//! The S first directions of a point are stratified on a jittered grid over the cosine
//! hemisphere (Malley's method on the concentric disk), later ones are independent.
//!
//! Glossy surfaces (any material but the Lambertian roughness 1, metallic 0; see
//! [`crate::glossy`]): a path vertex on one continues along a sample of its BRDF
//! ([`PbrBrdf::sample`], GGX visible normals or the diffuse base) and multiplies the
//! throughput by f cos / pdf instead of the albedo; paths from a glossy camera hit start that
//! way too ([`PathTracer::glossy_point`]). Lambertian vertices draw exactly the random numbers
//! they drew before, so a Lambertian scene's rows do not change.

use crate::integrate::{Counts, RayOrigins};
use crate::occluders::Occluders;
use crate::spec::Bounces;
use formats::basis::Basis;
use formats::scene::Scene;
use glam::Vec3;
use trace::brdf::{MaterialBrdf, PbrBrdf, ShadingFrame};
use trace::sampling::{cosine_hemisphere, Rng, Strata};
use trace::SceneAccel;

/// The random-walk estimator of one run.
pub struct PathTracer<'a> {
    pub scene: &'a Scene,
    pub accel: &'a SceneAccel,
    pub basis: Basis,
    /// Path vertices after the point (N bounces).
    pub max_bounces: usize,
    /// Stratification of a point's first directions.
    pub strata: Strata,
    pub channels: usize,
}

impl PathTracer<'_> {
    /// Adds the bounce row of a point to `acc` (channel-major, `channels × columns`), each
    /// path's contribution multiplied by `scale[c]` (e.g. 1/S, times the point's albedo for
    /// pixel rows). `normal` is the unit shading normal; `occluders` bounds what the
    /// first, front-side rays can hit, so paths that provably escape at once cost no ray.
    #[allow(clippy::too_many_arguments)]
    pub fn point(
        &self,
        normal: Vec3,
        origins: &RayOrigins,
        occluders: &Occluders,
        rng: &mut Rng,
        scale: [f64; 3],
        acc: &mut [f64],
        sh_values: &mut [f64],
        counts: &mut Counts,
    ) {
        let frame = ShadingFrame::new(normal);
        let paths = self.strata.count();
        let energy_scale = 1.0 / paths as f64;
        for k in 0..paths {
            let (u1, u2) = self.strata.sample(k, rng);
            let dir = frame.to_world(cosine_hemisphere(u1, u2)).normalize();
            counts.bounce_paths += 1;
            let start = PathStart { dir, throughput: [1.0; 3], scale, energy_scale };
            self.start(&start, origins, occluders, rng, acc, sh_values, counts);
        }
    }

    /// [`PathTracer::point`] for a glossy camera hit (`brdf`, unit shading normal `normal`,
    /// `wo` towards the camera): first directions from [`PbrBrdf::sample`] — stratified
    /// (u1, u2), the lobe chosen by a third number — starting with throughput f cos / pdf, so
    /// `scale` holds no albedo. A first direction that escapes is direct light (in the glossy
    /// direct part already) and adds nothing.
    #[allow(clippy::too_many_arguments)]
    pub fn glossy_point(
        &self,
        brdf: &PbrBrdf,
        normal: Vec3,
        wo: Vec3,
        origins: &RayOrigins,
        occluders: &Occluders,
        rng: &mut Rng,
        scale: [f64; 3],
        acc: &mut [f64],
        sh_values: &mut [f64],
        counts: &mut Counts,
    ) {
        let paths = self.strata.count();
        let energy_scale = 1.0 / paths as f64;
        for k in 0..paths {
            let (u1, u2) = self.strata.sample(k, rng);
            let u_lobe = rng.next_f32();
            counts.bounce_paths += 1;
            let Some(sample) = brdf.sample(normal, wo, u_lobe, u1, u2) else {
                continue;
            };
            let start = PathStart { dir: sample.wi, throughput: sample.weight.map(f64::from), scale, energy_scale };
            self.start(&start, origins, occluders, rng, acc, sh_values, counts);
        }
    }

    /// Starts one path from a point along its first direction: one that provably escapes
    /// costs no ray (its light is direct, in the direct row already; only its energy is
    /// counted), any other is followed by [`PathTracer::walk`].
    #[allow(clippy::too_many_arguments)]
    fn start(
        &self,
        start: &PathStart,
        origins: &RayOrigins,
        occluders: &Occluders,
        rng: &mut Rng,
        acc: &mut [f64],
        sh_values: &mut [f64],
        counts: &mut Counts,
    ) {
        let dir = start.dir;
        if origins.normal.dot(dir) >= 0.0 && !occluders.may_occlude_direction(dir) {
            counts.bounce_rays_skipped += 1;
            counts.bounce_energy[0] += start.energy_scale * mean(start.throughput);
            return;
        }
        self.walk(origins, dir, start.throughput, rng, start.scale, start.energy_scale, acc, sh_values, counts);
    }

    /// Follows one path from the point of `origins` along `dir` (its first direction), starting
    /// with `throughput` (1 after a cosine-sampled diffuse direction).
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        origins: &RayOrigins,
        mut dir: Vec3,
        mut throughput: [f64; 3],
        rng: &mut Rng,
        scale: [f64; 3],
        energy_scale: f64,
        acc: &mut [f64],
        sh_values: &mut [f64],
        counts: &mut Counts,
    ) {
        let mut origin = None;
        for bounce in 0..=self.max_bounces {
            counts.bounce_rays += 1;
            let hit = match origin {
                None => origins.intersect(self.accel, dir, f32::INFINITY),
                Some(o) => self.accel.intersect(o, dir, f32::INFINITY),
            };
            let Some(hit) = hit else {
                counts.bounce_energy[bounce] += energy_scale * mean(throughput);
                if bounce > 0 {
                    self.add_escape(dir, throughput, scale, acc, sh_values);
                }
                return;
            };
            if bounce == self.max_bounces {
                return;
            }
            let surface = self.accel.surface_point(self.scene, &hit);
            let wo = -dir;
            let normal = surface.shading_normal;
            // One-sided: the back of a surface, or a shading normal facing away from the viewer,
            // reflects nothing.
            if surface.geometric_normal.dot(wo) <= 0.0 || normal.dot(wo) <= 0.0 {
                return;
            }
            match MaterialBrdf::at(self.scene, &surface) {
                MaterialBrdf::Lambert(lambert) => {
                    counts.diffuse_bounce_vertices += 1;
                    for (t, a) in throughput.iter_mut().zip(lambert.albedo) {
                        *t *= a as f64;
                    }
                    if throughput.iter().all(|&t| t == 0.0) {
                        return;
                    }
                    let local = cosine_hemisphere(rng.next_f32(), rng.next_f32());
                    dir = ShadingFrame::new(normal).to_world(local).normalize();
                }
                MaterialBrdf::Pbr(brdf) => {
                    // Glossy vertex: continue along a BRDF sample, weight f cos / pdf.
                    counts.glossy_bounce_vertices += 1;
                    let Some(sample) = brdf.sample(normal, wo, rng.next_f32(), rng.next_f32(), rng.next_f32()) else {
                        return;
                    };
                    for (t, w) in throughput.iter_mut().zip(sample.weight) {
                        *t *= w as f64;
                    }
                    if throughput.iter().all(|&t| t == 0.0) {
                        return;
                    }
                    dir = sample.wi;
                }
            }
            origin = Some(surface.ray_origin(dir));
        }
    }

    /// An escaping path adds its throughput to the column(s) of its direction.
    fn add_escape(&self, dir: Vec3, throughput: [f64; 3], scale: [f64; 3], acc: &mut [f64], sh_values: &mut [f64]) {
        let columns = self.basis.len();
        let weight = |c: usize| {
            // One channel: the scene is grey, every channel carries the same throughput.
            throughput[c] * scale[c]
        };
        match self.basis {
            Basis::Sh { order } => {
                formats::sh::eval(order, dir.as_dvec3(), sh_values);
                for c in 0..self.channels {
                    let w = weight(c);
                    for (a, y) in acc[c * columns..(c + 1) * columns].iter_mut().zip(sh_values.iter()) {
                        *a += w * y;
                    }
                }
            }
            Basis::Cube { resolution } | Basis::Haar { resolution } => {
                let texel = formats::cubemap::direction_to_texel(dir.as_dvec3(), resolution).index(resolution);
                for c in 0..self.channels {
                    acc[c * columns + texel] += weight(c);
                }
            }
        }
    }
}

/// A path's first direction and what its escaping light is worth.
struct PathStart {
    dir: Vec3,
    /// Throughput after the first direction (1 after a cosine-sampled diffuse direction).
    throughput: [f64; 3],
    /// Per-channel factor of the path's contribution to the row.
    scale: [f64; 3],
    /// 1 / paths per point: the weight of the path's energy.
    energy_scale: f64,
}

/// Mean of the channels (the energy of a throughput under a white environment).
fn mean(throughput: [f64; 3]) -> f64 {
    throughput.iter().sum::<f64>() / 3.0
}

/// The energy each bounce adds, as fractions of the total, from summed
/// [`Counts::bounce_energy`] (index 0 is the direct light the first directions see).
pub fn energy_fractions(energy: &[f64]) -> Vec<f64> {
    let total: f64 = energy.iter().sum();
    energy.iter().map(|e| if total > 0.0 { e / total } else { 0.0 }).collect()
}

/// The bounce count for `--bounces auto`: the smallest N ≥ 1 such that bounce N + 1 adds less
/// than `tolerance` of the energy of bounces 0..=N, from the energies a pilot pass measured
/// with [`Bounces::MAX`] bounces. Returns `Bounces::MAX` when even that is not enough.
pub fn choose_bounces(energy: &[f64], tolerance: f64) -> usize {
    let mut so_far = energy.first().copied().unwrap_or(0.0);
    for n in 1..energy.len().min(Bounces::MAX + 1) {
        so_far += energy[n];
        let next = energy.get(n + 1).copied().unwrap_or(0.0);
        if next <= tolerance * so_far {
            return n;
        }
    }
    Bounces::MAX
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_stops_when_the_next_bounce_is_small() {
        // Geometric series: bounce k carries 0.5^k of the direct energy.
        let energy: Vec<f64> = (0..=Bounces::MAX).map(|k| 0.5f64.powi(k as i32)).collect();
        // Σ₀ⁿ 0.5^k = 2 − 0.5ⁿ; next = 0.5ⁿ⁺¹: ratio < 0.1 first at n = 3 (0.0625/1.875 = 0.033;
        // n = 2: 0.125/1.75 = 0.071 < 0.1 too, n = 1: 0.25/1.5 = 0.17).
        assert_eq!(choose_bounces(&energy, 0.1), 2);
        assert_eq!(choose_bounces(&energy, 0.05), 3);
        // No light bounces at all: one bounce suffices.
        let mut direct_only = vec![0.0; Bounces::MAX + 1];
        direct_only[0] = 1.0;
        assert_eq!(choose_bounces(&direct_only, 0.01), 1);
        // A furnace that never loses energy never converges.
        assert_eq!(choose_bounces(&vec![1.0; Bounces::MAX + 1], 0.01), Bounces::MAX);
        let f = energy_fractions(&[1.0, 1.0, 2.0]);
        assert_eq!(f, vec![0.25, 0.25, 0.5]);
    }
}
