//! Lat-long (equirectangular) environment maps, in the relume convention (Mitsuba's `envmap`
//! mapping with texel centres at v=(y+½)/H):
//!
//! pixel (x, y) of W×H, row 0 at the top, has u=(x+½)/W, v=(y+½)/H and direction
//! ω = (sin θ sin φ, cos θ, −sin θ cos φ), θ = vπ, φ = 2πu.
//! So +Y is the top row, −Z is u=0, +X is u=¼, +Z is u=½, −X is u=¾.
//! Inverting: θ = atan2(√(x²+z²), y), φ = atan2(x, −z) (wrapped into [0, 2π)).
//!
//! Rotating the lighting by α about +Y (right-handed, +X → −Z at 90°) means the texel that was
//! at u lights from u − α/2π: the rotated map is `rotated(u) = original(u + α/2π)`, i.e. for
//! α = 90° the image rolled a quarter of its width to the left.
//!
//! Two readings of the same texels are used, and both are fixed here:
//! - piecewise constant (each texel constant over its cell; [`LatLongMap::radiance_nearest`],
//!   the box filter into cube maps, SH projection), and
//! - bilinear between texel centres, wrapping in u and constant from the first/last row's
//!   centre to the pole ([`LatLongMap::radiance_bilinear`], the reference renderer's lookup).

use crate::image::RgbImage;
use crate::FormatError;
use glam::DVec3;
use std::f64::consts::PI;
use std::path::Path;

/// A lat-long radiance map (linear RGB).
#[derive(Clone, Debug)]
pub struct LatLongMap {
    pub image: RgbImage,
}

impl LatLongMap {
    /// Reads a lat-long EXR or HDR; rejects non-finite and negative values, and images whose
    /// width is not twice their height.
    pub fn read(path: &Path) -> crate::Result<Self> {
        let image = crate::image::read_rgb(path)?;
        if image.height == 0 || image.width != 2 * image.height {
            return Err(FormatError::invalid(
                path,
                format!("a lat-long map must be twice as wide as high, found {}×{}", image.width, image.height),
            ));
        }
        for (i, p) in image.pixels.iter().enumerate() {
            let (x, y) = (i % image.width, i / image.width);
            if p.iter().any(|c| !c.is_finite()) {
                return Err(FormatError::non_finite(path, format!("pixel (x={x}, y={y}) is {p:?}")));
            }
            if p.iter().any(|&c| c < 0.0) {
                return Err(FormatError::invalid(path, format!("negative radiance {p:?} at pixel (x={x}, y={y})")));
            }
        }
        Ok(LatLongMap { image })
    }
    pub fn width(&self) -> usize {
        self.image.width
    }
    pub fn height(&self) -> usize {
        self.image.height
    }
    /// Direction of continuous lat-long coordinates (u, v) ∈ [0,1]².
    pub fn direction(u: f64, v: f64) -> DVec3 {
        let (sin_theta, cos_theta) = (v * PI).sin_cos();
        let (sin_phi, cos_phi) = (u * 2.0 * PI).sin_cos();
        DVec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi)
    }
    /// Continuous (u, v) of a unit direction, u ∈ [0,1), v ∈ [0,1].
    /// (Only the direction matters: the length of `dir` is ignored.)
    pub fn uv(dir: DVec3) -> (f64, f64) {
        // atan2 for θ too: accurate near the poles where acos(y) loses digits.
        let theta = dir.x.hypot(dir.z).atan2(dir.y);
        let mut u = dir.x.atan2(-dir.z) / (2.0 * PI);
        if u < 0.0 {
            u += 1.0;
        }
        if u >= 1.0 {
            // −0 / tiny negatives rounded up to exactly 1.
            u = 0.0;
        }
        (u, (theta / PI).clamp(0.0, 1.0))
    }
    /// The texel (x, y) containing a direction.
    pub fn texel_of(&self, dir: DVec3) -> (usize, usize) {
        let (u, v) = Self::uv(dir);
        let x = ((u * self.width() as f64) as usize).min(self.width() - 1);
        let y = ((v * self.height() as f64) as usize).min(self.height() - 1);
        (x, y)
    }
    /// Exact solid angle of row y's texels: (2π/W)·(cos θ₀ − cos θ₁).
    pub fn texel_solid_angle(&self, y: usize) -> f64 {
        row_solid_angle(self.width(), self.height(), y)
    }
    /// Radiance seen along `dir`, bilinear between texel centres (wrap in u, constant from the
    /// first/last row's centre to the pole) — the reference renderer's lookup.
    pub fn radiance_bilinear(&self, dir: DVec3) -> [f32; 3] {
        let (u, v) = Self::uv(dir);
        self.radiance_bilinear_uv(u, v)
    }
    /// [`LatLongMap::radiance_bilinear`] at lat-long coordinates (u, v) (u taken modulo 1), for
    /// callers that already know them (a rotated lookup is then a shift of u, with no trigonometry).
    pub fn radiance_bilinear_uv(&self, u: f64, v: f64) -> [f32; 3] {
        let (w, h) = (self.width(), self.height());
        // Continuous texel coordinates with texel centres at integers.
        let px = u.rem_euclid(1.0) * w as f64 - 0.5;
        let py = (v * h as f64 - 0.5).clamp(0.0, (h - 1) as f64);
        let x0f = px.floor();
        let fx = px - x0f;
        let x0 = (x0f as i64).rem_euclid(w as i64) as usize;
        let x1 = (x0 + 1) % w;
        let y0 = (py.floor() as usize).min(h - 1);
        let y1 = (y0 + 1).min(h - 1);
        let fy = py - y0 as f64;
        let (a, b, c, d) =
            (self.image.get(x0, y0), self.image.get(x1, y0), self.image.get(x0, y1), self.image.get(x1, y1));
        std::array::from_fn(|i| {
            let top = a[i] as f64 * (1.0 - fx) + b[i] as f64 * fx;
            let bottom = c[i] as f64 * (1.0 - fx) + d[i] as f64 * fx;
            (top * (1.0 - fy) + bottom * fy) as f32
        })
    }
    /// Radiance of the texel containing `dir` (piecewise constant).
    pub fn radiance_nearest(&self, dir: DVec3) -> [f32; 3] {
        let (x, y) = self.texel_of(dir);
        self.image.get(x, y)
    }
    /// The map with its lighting rotated by `degrees` about +Y (see the module docs).
    /// Exact (a roll of whole columns) when `degrees·W/360` is an integer, else resampled
    /// linearly in u.
    pub fn rotated_y(&self, degrees: f64) -> LatLongMap {
        let (w, h) = (self.width(), self.height());
        // rotated(x) = original(x + shift), in columns.
        let shift = degrees * w as f64 / 360.0;
        let whole = shift.round();
        let mut out = RgbImage::new(w, h);
        if (shift - whole).abs() < 1e-9 {
            let roll = (whole as i64).rem_euclid(w as i64) as usize;
            for y in 0..h {
                for x in 0..w {
                    out.set(x, y, self.image.get((x + roll) % w, y));
                }
            }
        } else {
            let base = shift.floor();
            let frac = shift - base;
            let roll = (base as i64).rem_euclid(w as i64) as usize;
            for y in 0..h {
                for x in 0..w {
                    let a = self.image.get((x + roll) % w, y);
                    let b = self.image.get((x + roll + 1) % w, y);
                    out.set(x, y, std::array::from_fn(|i| (a[i] as f64 * (1.0 - frac) + b[i] as f64 * frac) as f32));
                }
            }
        }
        LatLongMap { image: out }
    }
}

/// Exact solid angle of a texel in row y of a W×H lat-long grid:
/// (2π/W)·(cos θ₀ − cos θ₁), evaluated as (2π/W)·2 sin(θ_mid) sin(Δθ/2) so that the thin rows
/// at the poles keep their digits.
pub fn row_solid_angle(width: usize, height: usize, y: usize) -> f64 {
    let dtheta = PI / height as f64;
    let theta_mid = (y as f64 + 0.5) * dtheta;
    2.0 * PI / width as f64 * 2.0 * theta_mid.sin() * (0.5 * dtheta).sin()
}

/// Rotation of a direction by `degrees` about +Y (right-handed: +X → −Z at 90°).
pub fn rotate_y(dir: DVec3, degrees: f64) -> DVec3 {
    let (s, c) = degrees.to_radians().sin_cos();
    DVec3::new(c * dir.x + s * dir.z, dir.y, -s * dir.x + c * dir.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
        (a - b).length() < tol
    }

    /// A map whose texel (x, y) holds (x, y, x + W·y): every lookup says where it landed.
    fn index_map(w: usize, h: usize) -> LatLongMap {
        let mut image = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                image.set(x, y, [x as f32, y as f32, (x + w * y) as f32]);
            }
        }
        LatLongMap { image }
    }

    #[test]
    fn design_worked_examples_both_ways() {
        // docs/CONVENTIONS.md (lat-long maps): +Y ↔ v=0; −Y ↔ v=1; −Z ↔ u=0, v=½; +X ↔ u=¼; +Z ↔ u=½; −X ↔ u=¾.
        let cases = [(0.0, 0.5, DVec3::NEG_Z), (0.25, 0.5, DVec3::X), (0.5, 0.5, DVec3::Z), (0.75, 0.5, DVec3::NEG_X)];
        for (u, v, d) in cases {
            assert!(close(LatLongMap::direction(u, v), d, 1e-12), "({u},{v})");
            let (bu, bv) = LatLongMap::uv(d);
            assert!((bu - u).abs() < 1e-12 && (bv - v).abs() < 1e-12, "{d}: {bu} {bv}");
        }
        assert!(close(LatLongMap::direction(1.0, 0.5), DVec3::NEG_Z, 1e-12));
        assert!(close(LatLongMap::direction(0.3, 0.0), DVec3::Y, 1e-12));
        assert!(close(LatLongMap::direction(0.3, 1.0), DVec3::NEG_Y, 1e-12));
        assert_eq!(LatLongMap::uv(DVec3::Y).1, 0.0);
        assert_eq!(LatLongMap::uv(DVec3::NEG_Y).1, 1.0);
        // Texels: +Y in the top row, −Y in the bottom row, +X in column W/4 at the equator.
        let m = index_map(16, 8);
        assert_eq!(m.texel_of(DVec3::Y).1, 0);
        assert_eq!(m.texel_of(DVec3::NEG_Y).1, 7);
        assert_eq!(m.texel_of(DVec3::new(1.0, 0.01, 0.0)), (4, 3));
        assert_eq!(m.texel_of(DVec3::new(0.0, -0.01, 1.0)), (8, 4));
        assert_eq!(m.texel_of(DVec3::new(-1.0, 0.01, 0.0)), (12, 3));
        assert_eq!(m.texel_of(DVec3::new(0.01, 0.01, -1.0)), (0, 3));
        assert_eq!(m.texel_of(DVec3::new(-0.01, 0.01, -1.0)), (15, 3));
    }

    #[test]
    fn rotation_by_90_degrees_rolls_a_quarter_width_left_and_maps_x_to_neg_z() {
        assert!(close(rotate_y(DVec3::X, 90.0), DVec3::NEG_Z, 1e-12));
        assert!(close(rotate_y(DVec3::NEG_Z, 90.0), DVec3::NEG_X, 1e-12));
        assert!(close(rotate_y(DVec3::Y, 37.0), DVec3::Y, 1e-12));
        let m = index_map(16, 8);
        let r = m.rotated_y(90.0);
        for y in 0..8 {
            for x in 0..16 {
                // assets/README.md: rotated[:, x] = original[:, (x + W/4) mod W].
                assert_eq!(r.image.get(x, y), m.image.get((x + 4) % 16, y));
            }
        }
        // The light that came from +X now comes from −Z, and so for every texel centre.
        assert_eq!(r.radiance_nearest(DVec3::new(0.01, 0.01, -1.0)), m.image.get(4, 3));
        for (x, y) in [(0, 0), (3, 2), (9, 5), (15, 7)] {
            let d = LatLongMap::direction((x as f64 + 0.5) / 16.0, (y as f64 + 0.5) / 8.0);
            assert_eq!(r.radiance_nearest(rotate_y(d, 90.0)), m.image.get(x, y));
        }
        assert_eq!(m.rotated_y(-90.0).image.get(4, 2), m.image.get(0, 2));
        assert_eq!(m.rotated_y(360.0).image, m.image);
    }

    #[test]
    fn rotated_map_is_the_map_seen_through_the_rotation() {
        // L'(R ω) = L(ω) for any angle, checked with the bilinear lookup on a smooth map:
        // exact for whole-column rolls, to the resampling error (O(Δu²)) otherwise.
        let (w, h) = (64, 32);
        let mut image = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let d = LatLongMap::direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                image.set(x, y, [(1.0 + d.x) as f32, (1.0 + d.z * d.y) as f32, 1.0]);
            }
        }
        let m = LatLongMap { image };
        for (deg, tol) in [(90.0, 1e-6), (-45.0, 1e-6), (33.75, 1e-3), (-101.3, 1e-3)] {
            let r = m.rotated_y(deg);
            for k in 0..50 {
                let d = LatLongMap::direction((k as f64 * 0.137) % 1.0, 0.1 + 0.8 * (k as f64 * 0.071 % 1.0));
                let a = m.radiance_bilinear(d);
                let b = r.radiance_bilinear(rotate_y(d, deg));
                for c in 0..3 {
                    assert!((a[c] - b[c]).abs() < tol, "{deg}° {d}: {a:?} vs {b:?}");
                }
            }
        }
    }

    #[test]
    fn solid_angles_sum_to_4pi_and_match_cos_difference() {
        for (w, h) in [(2, 1), (8, 4), (64, 32), (2048, 1024)] {
            let m = LatLongMap { image: RgbImage::new(w, h) };
            let total: f64 = (0..h).map(|y| m.texel_solid_angle(y) * w as f64).sum();
            assert!((total / (4.0 * PI) - 1.0).abs() < 1e-12, "{w}×{h}: {total}");
            for y in 0..h {
                let (t0, t1) = (y as f64 * PI / h as f64, (y + 1) as f64 * PI / h as f64);
                let direct = 2.0 * PI / w as f64 * (t0.cos() - t1.cos());
                assert!((m.texel_solid_angle(y) - direct).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bilinear_hits_texel_centres_wraps_in_u_and_is_constant_near_the_poles() {
        let m = index_map(16, 8);
        for (x, y) in [(0, 0), (5, 3), (15, 7)] {
            let d = LatLongMap::direction((x as f64 + 0.5) / 16.0, (y as f64 + 0.5) / 8.0);
            assert_eq!(m.radiance_bilinear(d), m.image.get(x, y));
            assert_eq!(m.radiance_nearest(d), m.image.get(x, y));
        }
        // Half-way between columns 15 and 0 (u = 0): the mean of the two, across the seam.
        let d = LatLongMap::direction(0.0, 3.5 / 8.0);
        let v = m.radiance_bilinear(d);
        assert!((v[0] - 7.5).abs() < 1e-5 && (v[1] - 3.0).abs() < 1e-5, "{v:?}");
        // Above the first row's centre: the first row's value (bilinear in u only).
        let d = LatLongMap::direction(5.25 / 16.0, 0.2 / 8.0);
        let v = m.radiance_bilinear(d);
        assert!((v[0] - 4.75).abs() < 1e-5 && v[1] == 0.0, "{v:?}");
        let v = m.radiance_bilinear(LatLongMap::direction(5.5 / 16.0, 7.9 / 8.0));
        assert!((v[0] - 5.0).abs() < 1e-5 && v[1] == 7.0, "{v:?}");
        // Half-way between two rows and two columns.
        let v = m.radiance_bilinear(LatLongMap::direction(6.0 / 16.0, 3.0 / 8.0));
        assert!((v[0] - 5.5).abs() < 1e-5 && (v[1] - 2.5).abs() < 1e-5, "{v:?}");
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("relume-envmap-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn read_accepts_valid_maps_and_rejects_bad_ones_naming_the_file() {
        let good = index_map(8, 4);
        let path = scratch("good.exr");
        crate::image::write_exr(&path, &good.image).unwrap();
        assert_eq!(LatLongMap::read(&path).unwrap().image, good.image);

        let path = scratch("square.exr");
        crate::image::write_exr(&path, &RgbImage::new(4, 4)).unwrap();
        let err = LatLongMap::read(&path).unwrap_err().to_string();
        assert!(err.contains("square.exr") && err.contains("4×4"), "{err}");

        let mut negative = RgbImage::new(8, 4);
        negative.set(3, 2, [0.0, -1.0, 0.0]);
        let path = scratch("negative.exr");
        crate::image::write_exr(&path, &negative).unwrap();
        let err = LatLongMap::read(&path).unwrap_err().to_string();
        assert!(err.contains("negative.exr") && err.contains("x=3, y=2"), "{err}");

        assert!(LatLongMap::read(&scratch("missing.exr")).is_err());
    }

    proptest! {
        #[test]
        fn direction_uv_texel_round_trip(u in 0.0f64..1.0, v in 0.0f64..1.0, w_log in 1u32..10) {
            let d = LatLongMap::direction(u, v);
            prop_assert!((d.length() - 1.0).abs() < 1e-12);
            let back = LatLongMap::direction(LatLongMap::uv(d).0, LatLongMap::uv(d).1);
            prop_assert!(close(back, d, 1e-12));
            if v > 1e-9 && v < 1.0 - 1e-9 {
                let (bu, bv) = LatLongMap::uv(d * 3.7);
                let du = (bu - u).abs();
                prop_assert!(du.min(1.0 - du) < 1e-9 && (bv - v).abs() < 1e-9, "{u} {v}: {bu} {bv}");
            }
            // A texel's centre maps back to that texel.
            let h = 1usize << w_log;
            let m = LatLongMap { image: RgbImage::new(2 * h, h) };
            let (x, y) = m.texel_of(d);
            let centre = LatLongMap::direction((x as f64 + 0.5) / (2 * h) as f64, (y as f64 + 0.5) / h as f64);
            prop_assert_eq!(m.texel_of(centre), (x, y));
        }
    }
}
