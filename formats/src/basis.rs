//! The lighting bases a transport matrix can be expressed in, and what a column index means.
//!
//! - `cube:R` — one column per cube-map texel, index `face·R² + row·R + col` (faces in the
//!   order of [`crate::cubemap::CubeFace`]), R a power of two ≥ 4 for transport.
//! - `sh:L`   — real orthonormal SH of order L (bands 0..L−1), L² columns, index l² + l + m
//!   (see [`crate::sh`]).
//! - `haar:R` — the orthonormal non-standard Haar transform of each face of `cube:R`
//!   (issue: wavelets; column order documented where the transform lives).

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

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
                if resolution < 4 || !resolution.is_power_of_two() {
                    return Err(crate::FormatError::Parameter(format!(
                        "cube resolution R={resolution} must be a power of two >= 4"
                    )));
                }
            }
            Basis::Sh { order } => {
                if order == 0 || order > 64 {
                    return Err(crate::FormatError::Parameter(format!(
                        "SH order L={order} must be in 1..=64 (L² coefficients)"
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
        for s in ["cube:12", "cube:2", "sh:0", "cube", "cube:x", "wavelet:8"] {
            assert!(s.parse::<Basis>().is_err(), "{s} should be rejected");
        }
    }
}
