//! Lighting: an environment map projected into a model's basis, one RGB value per basis
//! coefficient, stored as three structure-of-arrays f32 channels so that the synthesis loops
//! read each channel contiguously and vectorise.
//!
//! - `cube:R`: the solid-angle average of the map over each cube texel
//!   ([`formats::cubemap::CubeMap::from_latlong`], a box filter, so a small sun keeps its
//!   energy). A cube transport row holds cos·ΔΩ/π per texel, so row · texel averages is the
//!   outgoing radiance.
//! - `sh:L`: the map's real orthonormal SH coefficients ([`formats::sh::project_latlong`]).
//!
//! Rotation is applied to the map before projecting ([`formats::envmap::LatLongMap::rotated_y`]),
//! the same map the background of a vertex image is looked up in.

use crate::error::{RelightError, Result};
use formats::basis::Basis;
use formats::cubemap::CubeMap;
use formats::envmap::LatLongMap;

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
}

/// Projects a lat-long map (already rotated as wanted) into `basis`.
pub fn project(map: &LatLongMap, basis: Basis) -> Result<Lighting> {
    match basis {
        Basis::Cube { resolution } => {
            let cube = CubeMap::from_latlong(map, resolution);
            Ok(Lighting::from_rgb(basis, &cube.texels))
        }
        Basis::Sh { order } => Ok(Lighting::from_rgb(basis, &formats::sh::project_latlong(map, order))),
        Basis::Haar { .. } => Err(RelightError::UnsupportedBasis(basis)),
    }
}
