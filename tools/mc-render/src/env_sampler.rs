//! Importance sampling of a lat-long environment map.
//!
//! A piecewise-constant distribution over the map's texels with density (per solid angle)
//! proportional to `f(x, y) + floor`, where `f` is the luminance of the renderer's *bilinear*
//! reconstruction averaged over texel (x, y):
//!
//! - each texel's probability is `(f + floor) · ΔΩ_y` (ΔΩ_y the exact solid angle of row y's
//!   texels, which carries the sin θ of the lat-long parametrisation), and inside the chosen
//!   texel the direction is uniform in solid angle (uniform in φ and in cos θ), so the density
//!   is exactly `(f + floor) / Σ (f + floor) ΔΩ` everywhere — no Jacobian singularity at the
//!   poles;
//! - the bilinear lookup between texel centres mixes, inside texel (x, y), the texels up to one
//!   away; its average over the texel is the 3×3 tent filter [1 6 1]/8 ⊗ [1 6 1]/8 of the
//!   luminance (rows clamped at the poles, columns wrapped). Every tap is positive, so the
//!   density is positive wherever the looked-up radiance is — the condition for MIS (Veach
//!   1997 §9.2) to stay unbiased. (A 3×3 maximum satisfies it too but spreads a bright
//!   texel's probability over its neighbours: on `courtyard.exr` it gave 28% more variance
//!   at 16 spp than this filter.) The small uniform floor keeps the density positive
//!   everywhere, a safety net for BSDF-sampled directions.
//!
//! The map is sampled as it is given: rotate it first ([`formats::envmap::LatLongMap::rotated_y`]).

use formats::envmap::LatLongMap;
use glam::DVec3;
use trace::distribution::Distribution2D;

/// Fraction of the map's mean luminance added to every texel's sampling weight.
const UNIFORM_FLOOR_FRACTION: f64 = 1e-3;

/// Rec. 709 / sRGB-primaries luminance of linear RGB.
pub fn luminance(rgb: [f32; 3]) -> f64 {
    0.2126 * rgb[0] as f64 + 0.7152 * rgb[1] as f64 + 0.0722 * rgb[2] as f64
}

/// A direction drawn from an [`EnvSampler`], with its density per unit solid angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSample {
    pub direction: DVec3,
    /// The direction's lat-long coordinates (so a lookup needs no inverse trigonometry).
    pub u: f64,
    pub v: f64,
    pub pdf: f64,
}

/// The sampling distribution of one lat-long map (see the module docs).
#[derive(Clone, Debug)]
pub struct EnvSampler {
    width: usize,
    height: usize,
    texels: Distribution2D,
    /// Solid angle of one texel of each row.
    row_solid_angle: Vec<f64>,
}

impl EnvSampler {
    pub fn new(map: &LatLongMap) -> EnvSampler {
        let (width, height) = (map.width(), map.height());
        let row_solid_angle: Vec<f64> = (0..height).map(|y| map.texel_solid_angle(y)).collect();
        let lum: Vec<f64> = map.image.pixels.iter().map(|&p| luminance(p)).collect();

        // Average of the bilinear reconstruction over each texel (see the module docs).
        const TENT: [f64; 3] = [0.125, 0.75, 0.125];
        let mut filtered = vec![0.0f64; width * height];
        for y in 0..height {
            for x in 0..width {
                let mut sum = 0.0f64;
                for (dy, wy) in TENT.iter().enumerate() {
                    let ny = (y + dy).saturating_sub(1).min(height - 1);
                    for (dx, wx) in TENT.iter().enumerate() {
                        sum += wy * wx * lum[ny * width + (x + width - 1 + dx) % width];
                    }
                }
                filtered[y * width + x] = sum;
            }
        }

        let mean_luminance =
            lum.chunks_exact(width).zip(&row_solid_angle).map(|(row, &dw)| row.iter().sum::<f64>() * dw).sum::<f64>()
                / (4.0 * std::f64::consts::PI);
        // A black map still gets a valid (uniform) distribution.
        let floor = if mean_luminance > 0.0 { UNIFORM_FLOOR_FRACTION * mean_luminance } else { 1.0 };

        let weights: Vec<f64> =
            filtered.iter().enumerate().map(|(i, &f)| (f + floor) * row_solid_angle[i / width]).collect();
        EnvSampler { width, height, texels: Distribution2D::new(&weights, width, height), row_solid_angle }
    }

    /// A direction for (u1, u2) ∈ [0,1)², and its density per solid angle.
    pub fn sample(&self, u1: f64, u2: f64) -> EnvSample {
        let ((x, y), (fx, fy)) = self.texels.sample(u1, u2);
        // Uniform in cos θ between the row's edges θ0 = yπ/H and θ1 = (y+1)π/H.
        let cos0 = (y as f64 * std::f64::consts::PI / self.height as f64).cos();
        let cos1 = ((y + 1) as f64 * std::f64::consts::PI / self.height as f64).cos();
        let cos_theta = (cos0 + fy * (cos1 - cos0)).clamp(-1.0, 1.0);
        let u = (x as f64 + fx) / self.width as f64;
        let v = cos_theta.acos() / std::f64::consts::PI;
        // The texel's probability reads the CDF entries the inversion just loaded (cached).
        EnvSample { direction: LatLongMap::direction(u, v), u, v, pdf: self.texel_pdf(x, y) }
    }

    /// Density per solid angle of drawing `dir` (unit).
    pub fn pdf(&self, dir: DVec3) -> f64 {
        // The texel containing `dir`, as LatLongMap::texel_of.
        let (u, v) = LatLongMap::uv(dir);
        let x = ((u * self.width as f64) as usize).min(self.width - 1);
        let y = ((v * self.height as f64) as usize).min(self.height - 1);
        self.texel_pdf(x, y)
    }

    /// Density per solid angle inside texel (x, y).
    pub fn texel_pdf(&self, x: usize, y: usize) -> f64 {
        self.texels.probability(x, y) / self.row_solid_angle[y]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::image::RgbImage;
    use std::f64::consts::PI;
    use trace::sampling::Rng;

    /// A map whose luminance varies smoothly plus a bright patch, so every test sees a
    /// non-trivial distribution.
    fn test_map(width: usize, height: usize) -> LatLongMap {
        let mut image = RgbImage::new(width, height);
        for y in 0..height {
            for x in 0..width {
                let v = 0.2 + (x as f32 / width as f32) + 0.5 * (y as f32 / height as f32);
                let sun = if (x, y) == (width / 3, height / 4) { 50.0 } else { 0.0 };
                image.set(x, y, [v + sun, 0.5 * v + sun, 0.1 + sun]);
            }
        }
        LatLongMap { image }
    }

    #[test]
    fn pdf_integrates_to_one_over_the_sphere() {
        let map = test_map(64, 32);
        let s = EnvSampler::new(&map);
        // Quadrature over a grid much finer than the texels, in (cos θ, φ) so cells have equal
        // solid angle.
        let (nu, nv) = (512, 512);
        let mut sum = 0.0;
        for j in 0..nv {
            let cos_theta = 1.0 - 2.0 * (j as f64 + 0.5) / nv as f64;
            let v = cos_theta.acos() / PI;
            for i in 0..nu {
                let u = (i as f64 + 0.5) / nu as f64;
                sum += s.pdf(LatLongMap::direction(u, v));
            }
        }
        let integral = sum * 4.0 * PI / (nu * nv) as f64;
        assert!((integral - 1.0).abs() < 2e-3, "∫ pdf dω = {integral}");
    }

    #[test]
    fn pdf_of_a_sampled_direction_is_the_returned_pdf() {
        let map = test_map(64, 32);
        let s = EnvSampler::new(&map);
        let mut rng = Rng::for_stream(7, 0);
        for _ in 0..10_000 {
            let sample = s.sample(rng.next_f64(), rng.next_f64());
            assert!((sample.direction.length() - 1.0).abs() < 1e-12);
            let pdf = s.pdf(sample.direction);
            // The returned (u, v) are the direction's own coordinates.
            let (u, v) = LatLongMap::uv(sample.direction);
            let du = (u - sample.u).abs();
            assert!(du.min(1.0 - du) < 1e-9 && (v - sample.v).abs() < 1e-9, "{u} {v} vs {} {}", sample.u, sample.v);
            // Only a direction on a texel border may be assigned to the neighbour.
            assert!((pdf - sample.pdf).abs() <= 1e-9 * sample.pdf || on_texel_border(&map, sample.direction));
        }
    }

    fn on_texel_border(map: &LatLongMap, dir: DVec3) -> bool {
        let (u, v) = LatLongMap::uv(dir);
        let fx = (u * map.width() as f64).fract();
        let fy = (v * map.height() as f64).fract();
        fx.min(1.0 - fx) < 1e-9 || fy.min(1.0 - fy) < 1e-9
    }

    #[test]
    fn histogram_of_sampled_texels_matches_the_pdf() {
        let map = test_map(16, 8);
        let s = EnvSampler::new(&map);
        let n = 400_000;
        let mut counts = vec![0u32; 16 * 8];
        let mut rng = Rng::for_stream(3, 1);
        for _ in 0..n {
            let d = s.sample(rng.next_f64(), rng.next_f64()).direction;
            let (x, y) = map.texel_of(d);
            counts[y * 16 + x] += 1;
        }
        // Expected counts from the pdf integrated over each texel; a binomial count's standard
        // deviation is √(n p (1−p)): allow 5σ per texel.
        for y in 0..8 {
            for x in 0..16 {
                let p = s.texel_pdf(x, y) * map.texel_solid_angle(y);
                let expected = n as f64 * p;
                let sigma = (n as f64 * p * (1.0 - p)).sqrt();
                let got = counts[y * 16 + x] as f64;
                assert!((got - expected).abs() <= 5.0 * sigma + 1.0, "texel ({x},{y}): {got} vs {expected}");
            }
        }
    }

    #[test]
    fn a_one_texel_sun_gets_almost_all_samples() {
        let (w, h) = (128, 64);
        let mut image = RgbImage::new(w, h);
        for p in &mut image.pixels {
            *p = [0.01; 3];
        }
        let (sx, sy) = (90, 20);
        image.set(sx, sy, [1.0e5; 3]);
        let map = LatLongMap { image };
        let s = EnvSampler::new(&map);
        let mut rng = Rng::for_stream(11, 0);
        let n = 20_000;
        let near_sun = (0..n)
            .filter(|_| {
                let (x, y) = map.texel_of(s.sample(rng.next_f64(), rng.next_f64()).direction);
                x.abs_diff(sx) <= 1 && y.abs_diff(sy) <= 1
            })
            .count();
        // The filtered sun covers its 3×3 neighbourhood; the background and the floor (1e-3 of
        // the mean luminance, here ~16× the background) hold ~0.2% of the weight.
        assert!(near_sun as f64 > 0.99 * n as f64, "{near_sun} of {n} samples near the sun");
    }

    #[test]
    fn black_map_is_sampled_uniformly() {
        let map = LatLongMap { image: RgbImage::new(8, 4) };
        let s = EnvSampler::new(&map);
        let sample = s.sample(0.3, 0.6);
        assert!((sample.pdf - 1.0 / (4.0 * PI)).abs() < 1e-12);
    }

    #[test]
    fn density_follows_the_bilinear_reconstruction_and_is_never_zero() {
        // One bright texel in an otherwise black map: bilinear lookups spread it into the
        // neighbouring texels, with texel averages in the ratios of the [1 6 1]/8 tent.
        let (w, h) = (32, 16);
        let mut image = RgbImage::new(w, h);
        image.set(5, 7, [1.0, 1.0, 1.0]);
        let map = LatLongMap { image };
        let s = EnvSampler::new(&map);
        let floor = s.texel_pdf(20, 2);
        assert!(floor > 0.0);
        let peak = s.texel_pdf(5, 7) - floor;
        for (x, y, ratio) in [(4, 7, 1.0 / 6.0), (6, 7, 1.0 / 6.0), (5, 6, 1.0 / 6.0), (4, 8, 1.0 / 36.0)] {
            let got = (s.texel_pdf(x, y) - floor) / peak;
            assert!((got - ratio).abs() < 1e-9, "texel ({x},{y}): {got} vs {ratio}");
        }
        assert!((s.texel_pdf(3, 7) - floor).abs() < 1e-12 * floor);
    }
}
