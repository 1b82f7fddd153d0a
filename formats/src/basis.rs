//! The lighting bases a transport matrix can be expressed in, and what a column index means.
//!
//! - `cube:R` — one column per cube-map texel, index `face·R² + row·R + col` (faces in the
//!   order of [`crate::cubemap::CubeFace`]), R a power of two in 4..=[`MAX_CUBE_RESOLUTION`] for transport.
//! - `sh:L`   — real orthonormal SH of order L (bands 0..L−1), L² columns, index l² + l + m
//!   (see [`crate::sh`]).
//! - `haar:R` — the orthonormal non-standard Haar transform of each face of `cube:R`
//!   (issue: wavelets; column order documented where the transform lives).

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The largest cube resolution relume accepts: cube:1024 is 6·2^20 columns, 24 MiB per float32
/// row, already far beyond any precomputed-transfer use (which stays at 8–64); larger would make
/// one row larger than a typical memory and overflow `6·R²` products on the way.
pub const MAX_CUBE_RESOLUTION: usize = 1024;

/// The largest SH order (L² = 4096 coefficients).
pub const MAX_SH_ORDER: usize = 64;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Basis {
    Cube { resolution: usize },
    Sh { order: usize },
    Haar { resolution: usize },
}

impl Basis {
    /// Number of lighting coefficients (matrix columns).
    pub fn len(&self) -> usize {
        match *self {
            Basis::Cube { resolution } | Basis::Haar { resolution } => 6 * resolution * resolution,
            Basis::Sh { order } => order * order,
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Checks the parameter ranges relume supports.
    pub fn validate(&self) -> crate::Result<()> {
        match *self {
            Basis::Cube { resolution } | Basis::Haar { resolution } => {
                if resolution < 4 || !resolution.is_power_of_two() || resolution > MAX_CUBE_RESOLUTION {
                    return Err(crate::FormatError::Parameter(format!(
                        "cube resolution R={resolution} must be a power of two in 4..={MAX_CUBE_RESOLUTION}"
                    )));
                }
            }
            Basis::Sh { order } => {
                if order == 0 || order > MAX_SH_ORDER {
                    return Err(crate::FormatError::Parameter(format!(
                        "SH order L={order} must be in 1..={MAX_SH_ORDER} (L² coefficients)"
                    )));
                }
            }
        }
        Ok(())
    }
}

impl fmt::Display for Basis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Basis::Cube { resolution } => write!(f, "cube:{resolution}"),
            Basis::Sh { order } => write!(f, "sh:{order}"),
            Basis::Haar { resolution } => write!(f, "haar:{resolution}"),
        }
    }
}

impl FromStr for Basis {
    type Err = crate::FormatError;
    /// Parses `cube:R`, `sh:L` or `haar:R` and validates the parameter.
    fn from_str(s: &str) -> crate::Result<Self> {
        let (kind, param) = s
            .split_once(':')
            .ok_or_else(|| crate::FormatError::Parameter(format!("basis '{s}': expected cube:R, sh:L or haar:R")))?;
        let n: usize = param
            .parse()
            .map_err(|_| crate::FormatError::Parameter(format!("basis '{s}': '{param}' is not a whole number")))?;
        let b = match kind {
            "cube" => Basis::Cube { resolution: n },
            "sh" => Basis::Sh { order: n },
            "haar" => Basis::Haar { resolution: n },
            _ => {
                return Err(crate::FormatError::Parameter(format!(
                    "basis '{s}': unknown kind '{kind}' (cube, sh, haar)"
                )))
            }
        };
        b.validate()?;
        Ok(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_prints_round_trip() {
        for s in ["cube:4", "cube:32", "sh:10", "sh:20", "haar:64"] {
            let b: Basis = s.parse().unwrap();
            assert_eq!(b.to_string(), s);
        }
        assert_eq!("cube:32".parse::<Basis>().unwrap().len(), 6 * 32 * 32);
        assert_eq!("sh:20".parse::<Basis>().unwrap().len(), 400);
    }

    #[test]
    fn rejects_bad_parameters() {
        for s in ["cube:12", "cube:2", "sh:0", "cube", "cube:x", "wavelet:8", "sh:65", "cube:2048", "haar:1048576"] {
            assert!(s.parse::<Basis>().is_err(), "{s} should be rejected");
        }
        // The bounds themselves are accepted, and 6·R² of the largest cube cannot overflow.
        assert_eq!("cube:1024".parse::<Basis>().unwrap().len(), 6 << 20);
        assert_eq!("sh:64".parse::<Basis>().unwrap().len(), 4096);
        let err = "cube:1048576".parse::<Basis>().unwrap_err().to_string();
        assert!(err.contains("R=1048576") && err.contains("4..=1024"), "{err}");
    }
}
