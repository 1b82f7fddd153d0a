//! Lighting: an environment map projected into a model's basis, one RGB value per basis
//! coefficient, stored as three structure-of-arrays f32 channels so that the synthesis loops
//! read each channel contiguously and vectorise. Every model kind takes this one type.
//!
//! - `cube:R`: the solid-angle average of the map over each cube texel
//!   ([`formats::cubemap::LatLongToCube`], a box filter, so a small sun keeps its
//!   energy). A cube transport row holds cos·ΔΩ/π per texel, so row · texel averages is the
//!   outgoing radiance.
//! - `sh:L`: the map's real orthonormal SH coefficients ([`formats::sh::project_latlong`]).
//! - `haar:R`: the `cube:R` texel averages, transformed per face to the orthonormal
//!   non-standard Haar basis ([`Lighting::haar`], the transform the transport rows went
//!   through), so T̂·L̂ = T·L (Parseval; Ng, Ramamoorthi and Hanrahan 2003, §4). Which K of
//!   these terms a frame keeps is the model's choice ([`crate::wavelet`]).
//!
//! SH lighting may be windowed per band ([`LightingProjector::sh_windowed`],
//! [`formats::sh::Window`]: Hann or Lanczos, Sloan 2008) before the product, trading
//! sharpness for less ringing; the window is zonal, so it is applied once to the unrotated
//! coefficients and commutes with the per-frame rotation.
//!
//! Rotation about +Y: the cube lighting is the filter applied to the rotated map
//! ([`formats::envmap::LatLongMap::rotated_y`]); SH coefficients are rotated exactly in SH
//! space, which is the same to rounding and costs O(L²) per frame. Haar wavelets have no
//! closed-form rotation, so a rotated frame re-filters the rotated map to the cube and
//! transforms it again (the `projection` stage of the frame timings measures that cost).

use crate::error::ModelError;
use formats::basis::Basis;
use formats::cubemap::{CubeMap, LatLongToCube};
use formats::envmap::LatLongMap;
use formats::haar::{forward_cube, inverse_cube, transform_channels};
use formats::npy::NpyArray;
use formats::sh::Window;

/// One RGB lighting value per basis coefficient, structure of arrays.
#[derive(Clone, Debug, PartialEq)]
pub struct Lighting {
    basis: Basis,
    /// Red, green, blue coefficient arrays, each `basis.len()` long.
    channels: [Vec<f32>; 3],
}

impl Lighting {
    /// Lighting from per-coefficient RGB values (`basis.len()` of them).
    pub fn from_rgb<T: Copy + Into<f64>>(basis: Basis, coefficients: &[[T; 3]]) -> Lighting {
        assert_eq!(coefficients.len(), basis.len(), "{basis} lighting needs {} coefficients", basis.len());
        let channel = |c: usize| coefficients.iter().map(|v| v[c].into() as f32).collect();
        Lighting { basis, channels: [channel(0), channel(1), channel(2)] }
    }

    /// Lighting from its red, green and blue arrays (`basis.len()` each).
    pub fn from_channels(basis: Basis, channels: [Vec<f32>; 3]) -> Lighting {
        for channel in &channels {
            assert_eq!(channel.len(), basis.len(), "{basis} lighting needs {} coefficients", basis.len());
        }
        Lighting { basis, channels }
    }

    /// The `haar:R` lighting of a cube map of texel radiance: each colour channel's per-face
    /// Haar transform ([`formats::haar::forward_cube`], in f64), the lighting vector of a
    /// `cube:R` transport transformed exactly like its rows.
    pub fn haar(cube: &CubeMap) -> Lighting {
        let n = cube.texels.len();
        let channels = transform_channels::<f64>(n, |c, i| cube.texels[i][c], forward_cube);
        Lighting::from_channels(Basis::Haar { resolution: cube.resolution }, channels)
    }

    /// The cube map that `haar:R` lighting synthesises (the inverse of [`Lighting::haar`]).
    pub fn haar_to_cube(&self) -> CubeMap {
        let Basis::Haar { resolution } = self.basis else { panic!("{} lighting is not in a Haar basis", self.basis) };
        let planes = transform_channels::<f64>(self.len(), |c, j| self.channels[c][j], inverse_cube);
        CubeMap { resolution, texels: (0..self.len()).map(|i| [planes[0][i], planes[1][i], planes[2][i]]).collect() }
    }

    pub fn basis(&self) -> Basis {
        self.basis
    }
    /// Number of coefficients.
    pub fn len(&self) -> usize {
        self.channels[0].len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Colour channel `c` (0 red, 1 green, 2 blue) of every coefficient.
    pub fn channel(&self, c: usize) -> &[f32] {
        &self.channels[c]
    }
    /// The RGB value of coefficient `j`.
    pub fn rgb(&self, j: usize) -> [f32; 3] {
        [self.channels[0][j], self.channels[1][j], self.channels[2][j]]
    }
    /// The RGB value of every coefficient, in order.
    pub fn iter_rgb(&self) -> impl ExactSizeIterator<Item = [f32; 3]> + '_ {
        (0..self.len()).map(|j| self.rgb(j))
    }
    /// The coefficient table as a float32 array of shape (coefficients, 3)
    /// ([`formats::schema::wavelet::lighting_table`]).
    pub fn to_array(&self) -> NpyArray<f32> {
        formats::schema::wavelet::lighting_table([self.channel(0), self.channel(1), self.channel(2)])
    }
}

/// The lighting of one environment map in one basis, at any rotation about +Y. Built once per
/// run (the cube filter's overlap weights and the unrotated SH projection are the expensive
/// parts), evaluated once per frame.
pub struct LightingProjector<'a> {
    env: &'a LatLongMap,
    basis: Basis,
    method: Method,
}

enum Method {
    /// The sparse box filter from the lat-long grid to the cube texels, applied to the rotated
    /// map each frame.
    Cube(LatLongToCube),
    /// The same filter, then the per-face Haar transform of the cube map, each frame.
    Haar(LatLongToCube),
    /// The unrotated map's SH coefficients (exact per-texel integrals, the map read as
    /// piecewise constant), rotated in SH space each frame.
    Sh { order: usize, unrotated: Vec<[f64; 3]> },
}

impl<'a> LightingProjector<'a> {
    pub fn new(env: &'a LatLongMap, basis: Basis) -> LightingProjector<'a> {
        let method = match basis {
            Basis::Cube { resolution } => Method::Cube(LatLongToCube::new(env.width(), env.height(), resolution)),
            Basis::Sh { order } => Method::Sh { order, unrotated: formats::sh::project_latlong(env, order) },
            Basis::Haar { resolution } => Method::Haar(LatLongToCube::new(env.width(), env.height(), resolution)),
        };
        LightingProjector { env, basis, method }
    }

    /// The projector with the SH lighting multiplied band by band by `window` (Sloan 2008,
    /// [`formats::sh::Window`]). `Window::None` changes nothing; any other window is refused
    /// for a cube or Haar basis.
    pub fn sh_windowed(mut self, window: Window) -> Result<LightingProjector<'a>, ModelError> {
        if window == Window::None {
            return Ok(self);
        }
        match &mut self.method {
            Method::Sh { order, unrotated } => window.apply(unrotated, *order),
            _ => return Err(ModelError::ShWindow { window: window.name(), basis: self.basis }),
        }
        Ok(self)
    }

    pub fn basis(&self) -> Basis {
        self.basis
    }

    /// The unrotated environment map.
    pub fn env(&self) -> &'a LatLongMap {
        self.env
    }

    /// The lighting with the map rotated by `rotation_deg` about +Y.
    ///
    /// cube:R: the filter applied to [`LatLongMap::rotated_y`] (a whole-column roll when the
    /// angle is a multiple of 360°/W, else resampled linearly in u). haar:R: that cube map's
    /// Haar coefficients. sh:L: the unrotated coefficients rotated exactly
    /// ([`rotate_sh_about_y`]), which equals projecting the rolled map to rounding (tested)
    /// and costs O(L²) instead of a pass over the map.
    pub fn lighting(&self, rotation_deg: f64) -> Lighting {
        let filtered = |filter: &LatLongToCube| {
            if rotation_deg.rem_euclid(360.0) == 0.0 {
                filter.apply(self.env)
            } else {
                filter.apply(&self.env.rotated_y(rotation_deg))
            }
        };
        match &self.method {
            Method::Cube(filter) => Lighting::from_rgb(self.basis, &filtered(filter).texels),
            Method::Haar(filter) => Lighting::haar(&filtered(filter)),
            Method::Sh { order, unrotated } => {
                Lighting::from_rgb(self.basis, &rotate_sh_about_y(unrotated, *order, rotation_deg))
            }
        }
    }
}

/// SH coefficients of a function rotated by `degrees` about +Y (right-handed), in the
/// [`formats::sh`] basis.
///
/// The SH azimuth φ of `formats::sh` turns by +α under a right-handed rotation about +Y, and
/// band l's pair (m, −m) goes with (cos mφ, sin mφ). The rotated function is f(φ − α), so
/// each pair turns by mα: c′_{l,m} = c_{l,m} cos mα − c_{l,−m} sin mα,
/// c′_{l,−m} = c_{l,m} sin mα + c_{l,−m} cos mα, and the zonal m = 0 terms stay (Green,
/// "Spherical Harmonic Lighting: The Gritty Details", 2003, §"Rotation about the z-axis", with
/// the polar axis here +Y).
pub fn rotate_sh_about_y(coeffs: &[[f64; 3]], order: usize, degrees: f64) -> Vec<[f64; 3]> {
    assert_eq!(coeffs.len(), order * order, "order {order} has {} coefficients", order * order);
    let alpha = degrees.to_radians();
    let mut out = coeffs.to_vec();
    for m in 1..order {
        let (sin, cos) = (m as f64 * alpha).sin_cos();
        for l in m..order {
            let (pos, neg) = (formats::sh::index(l, m as i64), formats::sh::index(l, -(m as i64)));
            for c in 0..3 {
                out[pos][c] = coeffs[pos][c] * cos - coeffs[neg][c] * sin;
                out[neg][c] = coeffs[pos][c] * sin + coeffs[neg][c] * cos;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::image::RgbImage;

    /// An asymmetric map with content in every band.
    fn test_map(width: usize) -> LatLongMap {
        let height = width / 2;
        let mut image = RgbImage::new(width, height);
        for y in 0..height {
            for x in 0..width {
                let v = ((x * 7 + y * 3) % 11) as f32 + if x < width / 3 && y < height / 2 { 5.0 } else { 0.0 };
                image.set(x, y, [v, 0.5 * v + y as f32, (x % 5) as f32]);
            }
        }
        LatLongMap { image }
    }

    #[test]
    fn sh_rotation_equals_projecting_the_rolled_map() {
        let map = test_map(64);
        let order = 8;
        let unrotated = formats::sh::project_latlong(&map, order);
        // Multiples of 360°/64 = 5.625°: rotated_y is an exact column roll.
        for degrees in [90.0, 45.0, -135.0, 5.625] {
            let expected = formats::sh::project_latlong(&map.rotated_y(degrees), order);
            let rotated = rotate_sh_about_y(&unrotated, order, degrees);
            let scale: f64 = expected.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
            for (i, (a, b)) in rotated.iter().zip(&expected).enumerate() {
                for c in 0..3 {
                    assert!((a[c] - b[c]).abs() < 1e-9 * scale, "{degrees}°, coefficient {i}: {} vs {}", a[c], b[c]);
                }
            }
        }
    }

    #[test]
    fn sh_window_scales_each_band_of_the_rotated_lighting() {
        let map = test_map(64);
        let (order, sh) = (6, Basis::Sh { order: 6 });
        for window in [Window::Hann, Window::Lanczos] {
            let plain = LightingProjector::new(&map, sh);
            let windowed = LightingProjector::new(&map, sh).sh_windowed(window).unwrap();
            for degrees in [0.0, 37.0] {
                let (a, b) = (plain.lighting(degrees), windowed.lighting(degrees));
                for l in 0..order {
                    let w = window.band_weight(l, order) as f32;
                    for i in l * l..(l + 1) * (l + 1) {
                        for c in 0..3 {
                            let expected = a.channel(c)[i] * w;
                            let found = b.channel(c)[i];
                            assert!((found - expected).abs() <= 1e-6 * expected.abs().max(1e-3), "{window:?} {i}");
                        }
                    }
                }
            }
        }
        // `none` is the unwindowed projector, bit for bit.
        let none = LightingProjector::new(&map, sh).sh_windowed(Window::None).unwrap();
        assert_eq!(none.lighting(20.0), LightingProjector::new(&map, sh).lighting(20.0));
    }

    #[test]
    fn sh_window_leaves_a_constant_map_unchanged() {
        // A constant map has only band 0 (L_00 = c·2√π), which every window keeps (w_0 = 1).
        let mut image = RgbImage::new(64, 32);
        image.pixels.iter_mut().for_each(|p| *p = [2.0, 0.5, 1.0]);
        let map = LatLongMap { image };
        let sh = Basis::Sh { order: 8 };
        let plain = LightingProjector::new(&map, sh).lighting(0.0);
        for window in [Window::Hann, Window::Lanczos] {
            let windowed = LightingProjector::new(&map, sh).sh_windowed(window).unwrap().lighting(0.0);
            for (c, value) in [2.0f64, 0.5, 1.0].into_iter().enumerate() {
                let l00 = (value * 2.0 * std::f64::consts::PI.sqrt()) as f32;
                assert!((windowed.channel(c)[0] - l00).abs() <= 1e-6 * l00, "{window:?}");
                for (i, (a, b)) in plain.channel(c).iter().zip(windowed.channel(c)).enumerate() {
                    assert!((a - b).abs() <= 1e-6 * l00, "{window:?}, coefficient {i}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn sh_window_is_refused_for_cube_and_haar_lighting() {
        let map = test_map(32);
        for basis in [Basis::Cube { resolution: 4 }, Basis::Haar { resolution: 4 }] {
            let refused = LightingProjector::new(&map, basis).sh_windowed(Window::Hann).err();
            assert!(matches!(refused, Some(ModelError::ShWindow { window: "hann", .. })), "{basis}");
            assert!(LightingProjector::new(&map, basis).sh_windowed(Window::None).is_ok());
        }
    }

    #[test]
    fn haar_lighting_is_the_transformed_cube_lighting() {
        // Parseval through the projector: the Haar lighting's inverse transform is the cube
        // lighting, and its energy equals the cube lighting's, at any rotation.
        let map = test_map(32);
        let (cube, haar) = (Basis::Cube { resolution: 4 }, Basis::Haar { resolution: 4 });
        let (cube_proj, haar_proj) = (LightingProjector::new(&map, cube), LightingProjector::new(&map, haar));
        for degrees in [0.0, 33.75] {
            let (texels, coeffs) = (cube_proj.lighting(degrees), haar_proj.lighting(degrees));
            assert_eq!(coeffs.basis(), haar);
            let back = coeffs.haar_to_cube();
            for c in 0..3 {
                let energy = |v: &[f32]| v.iter().map(|&x| (x as f64).powi(2)).sum::<f64>();
                let (e_cube, e_haar) = (energy(texels.channel(c)), energy(coeffs.channel(c)));
                assert!((e_cube - e_haar).abs() <= 1e-6 * e_cube, "{degrees}°: energy {e_cube} vs {e_haar}");
                for (j, t) in back.texels.iter().enumerate() {
                    let expected = texels.channel(c)[j];
                    assert!(
                        (t[c] - expected).abs() <= 1e-5 * expected.abs().max(1.0),
                        "texel {j}: {} vs {expected}",
                        t[c]
                    );
                }
            }
        }
    }
}
