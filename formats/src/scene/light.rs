//! Punctual lights (KHR_lights_punctual) and the one validation that both of their readers
//! apply: the glTF extension (`gltf_loader`) and hand-written `LIGHTS.json` files
//! ([`crate::lights`]). Each reader derives position and direction its own way; what a light
//! must satisfy once built is checked here, so the two cannot drift apart.

use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    Point,
    Spot,
}

/// A KHR_lights_punctual light in world space. `intensity × color` is the radiant intensity I
/// (no photometric factor): a diffuse point at distance r, incidence θ gets radiance
/// ρ/π · I · cos θ / r² (× spot factor).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PunctualLight {
    #[serde(rename = "type")]
    pub kind: LightKind,
    pub name: Option<String>,
    pub position: [f64; 3],
    /// Unit direction the light points to (its node's −Z); meaningful for spots.
    pub direction: [f64; 3],
    pub color: [f64; 3],
    pub intensity: f64,
    /// Spot cone angles in radians (glTF defaults 0 and π/4).
    pub inner_cone_angle: f64,
    pub outer_cone_angle: f64,
    pub range: Option<f64>,
}

impl PunctualLight {
    /// An unnamed point light of radiant intensity `intensity × color` at `position`, with
    /// glTF's defaults for the rest (direction −Z, cone angles 0 and π/4, no range).
    pub fn point(position: [f64; 3], color: [f64; 3], intensity: f64) -> Self {
        PunctualLight {
            kind: LightKind::Point,
            name: None,
            position,
            direction: [0.0, 0.0, -1.0],
            color,
            intensity,
            inner_cone_angle: 0.0,
            outer_cone_angle: std::f64::consts::FRAC_PI_4,
            range: None,
        }
    }
}

/// The largest radiant intensity (`intensity × color`, per channel) a light may have: f32's
/// largest value (≈ 3.4·10³⁸, the images' and kernels' precision) over 10⁸. The radiance a light
/// gives, ρ/π · I · cos θ / r², then stays an f32 for every point farther than 10⁻⁴ (scene
/// units) from it, summed over up to 10⁴ lights; a sun of 3·10²⁵ W/sr placed 1.5·10¹¹ m away
/// is far inside. A larger I only ever showed up as an infinite output pixel.
pub const MAX_RADIANT_INTENSITY: f64 = 1e30;

/// Why a punctual light is refused, whichever file it came from.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InvalidLight {
    #[error("position {0:?} is not finite")]
    Position([f64; 3]),
    #[error("color {0:?} must be finite and ≥ 0")]
    Color([f64; 3]),
    #[error("intensity {0} must be finite and ≥ 0")]
    Intensity(f64),
    /// `intensity × color` beyond [`MAX_RADIANT_INTENSITY`] in some channel.
    #[error(
        "intensity {intensity:.3e} × color {color:?} = {product:.3e} exceeds the largest radiant intensity \
         {max:e} (its radiance would overflow the 32-bit images): lower the intensity or the color"
    )]
    TooBright { intensity: f64, color: [f64; 3], product: f64, max: f64 },
    #[error("range {0} must be > 0")]
    Range(f64),
    #[error("cone angles inner {inner} outer {outer} (need 0 ≤ inner < outer ≤ π/2, radians)")]
    ConeAngles { inner: f64, outer: f64 },
}

impl PunctualLight {
    /// Checks what every stage relies on, in this order: a finite position, a finite
    /// non-negative colour and intensity (a NaN or negative light would give a NaN or negative
    /// image), their product at most [`MAX_RADIANT_INTENSITY`] (so no image overflows), a
    /// positive range if any, and for spots 0 ≤ inner < outer ≤ π/2 (the
    /// KHR_lights_punctual limits; a point light's cone angles are not used). The direction is
    /// the reader's to derive (normalised, or an error when it has no length).
    pub fn validate(&self) -> Result<(), InvalidLight> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(&self.position) {
            return Err(InvalidLight::Position(self.position));
        }
        if !finite(&self.color) || self.color.iter().any(|&c| c < 0.0) {
            return Err(InvalidLight::Color(self.color));
        }
        if !(self.intensity.is_finite() && self.intensity >= 0.0) {
            return Err(InvalidLight::Intensity(self.intensity));
        }
        // Both factors are finite f64 here, so the product cannot overflow in f64.
        let product = self.color.iter().fold(0.0_f64, |m, &c| m.max(c * self.intensity));
        if product > MAX_RADIANT_INTENSITY {
            let (intensity, color, max) = (self.intensity, self.color, MAX_RADIANT_INTENSITY);
            return Err(InvalidLight::TooBright { intensity, color, product, max });
        }
        if let Some(range) = self.range.filter(|r| r.is_nan() || *r <= 0.0) {
            return Err(InvalidLight::Range(range));
        }
        let (inner, outer) = (self.inner_cone_angle, self.outer_cone_angle);
        if self.kind == LightKind::Spot && !(0.0 <= inner && inner < outer && outer <= FRAC_PI_2) {
            return Err(InvalidLight::ConeAngles { inner, outer });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot() -> PunctualLight {
        PunctualLight {
            kind: LightKind::Spot,
            inner_cone_angle: 0.25,
            outer_cone_angle: 0.5,
            range: Some(2.0),
            ..PunctualLight::point([1.0, 2.0, 3.0], [1.0, 0.5, 0.0], 2.0)
        }
    }

    #[test]
    fn valid_lights_pass_including_zero_and_edge_values() {
        assert_eq!(spot().validate(), Ok(()));
        assert_eq!(PunctualLight::point([0.0; 3], [0.0; 3], 0.0).validate(), Ok(()));
        let edge = PunctualLight { inner_cone_angle: 0.0, outer_cone_angle: FRAC_PI_2, ..spot() };
        assert_eq!(edge.validate(), Ok(()));
        let brightest = PunctualLight { intensity: MAX_RADIANT_INTENSITY / 2.0, color: [2.0, 0.0, 1.0], ..spot() };
        assert_eq!(brightest.validate(), Ok(()), "exactly at the limit");
        // A point light's cone angles are not used, so they are not checked.
        let point = PunctualLight { inner_cone_angle: 3.0, outer_cone_angle: -1.0, ..spot() };
        assert_eq!(PunctualLight { kind: LightKind::Point, ..point }.validate(), Ok(()));
    }

    #[test]
    fn non_finite_negative_and_inverted_values_are_refused() {
        let (nan, inf) = (f64::NAN, f64::INFINITY);
        let with = |f: &dyn Fn(&mut PunctualLight)| {
            let mut light = spot();
            f(&mut light);
            light.validate().unwrap_err()
        };
        assert!(matches!(with(&|l| l.position[1] = nan), InvalidLight::Position(_)));
        assert!(matches!(with(&|l| l.position[0] = -inf), InvalidLight::Position(_)));
        for c in [nan, inf, -0.5] {
            assert!(matches!(with(&|l| l.color[2] = c), InvalidLight::Color(_)), "{c}");
        }
        for i in [nan, inf, -1.0] {
            assert!(matches!(with(&|l| l.intensity = i), InvalidLight::Intensity(_)), "{i}");
        }
        for r in [nan, 0.0, -1.0] {
            assert!(matches!(with(&|l| l.range = Some(r)), InvalidLight::Range(_)), "{r}");
        }
        for (inner, outer) in [(0.5, 0.5), (0.6, 0.5), (-0.1, 0.5), (0.1, 2.0), (nan, 0.5), (0.1, nan)] {
            let err = with(&|l| (l.inner_cone_angle, l.outer_cone_angle) = (inner, outer));
            assert!(matches!(err, InvalidLight::ConeAngles { .. }), "{inner} {outer}");
        }
        // Too bright: by intensity alone, or by a colour above 1 times a large intensity.
        assert!(matches!(with(&|l| l.intensity = 1e38), InvalidLight::TooBright { .. }));
        let bright = with(&|l| (l.intensity, l.color) = (2e29, [1.0, 6.0, 0.0]));
        assert!(matches!(bright, InvalidLight::TooBright { product, .. } if product == 1.2e30), "{bright}");
        assert!(bright.to_string().contains("exceeds the largest radiant intensity 1e30"), "{bright}");
        assert_eq!(
            with(&|l| l.intensity = -1.0).to_string(),
            "intensity -1 must be finite and ≥ 0",
            "the message both readers print"
        );
    }
}
