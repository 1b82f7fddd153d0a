//! Errors of a transport computation: all are found while validating the request against the
//! scene, before a single ray is cast or a byte is written.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// `--rows pixels` needs a camera the scene does not have.
    #[error("{scene}: no camera {index} for pixel rows (the scene has {count} camera(s); OBJ scenes have none)")]
    NoCamera { scene: PathBuf, index: usize, count: usize },
    /// A basis raytrace-transport does not produce (e.g. `haar:R`, made by wavelet-encode).
    #[error("basis {0}: raytrace-transport writes cube:R or sh:L (Haar coefficients come from wavelet-encode)")]
    UnsupportedBasis(formats::basis::Basis),
    /// A basis whose parameter is out of range.
    #[error(transparent)]
    Basis(#[from] formats::FormatError),
    /// A sample count of zero.
    #[error("{0} must be at least 1")]
    ZeroSamples(&'static str),
    /// An image size of zero.
    #[error("image size {width}x{height}: width and height must be at least 1")]
    ZeroResolution { width: usize, height: usize },
    /// `--bounce-tolerance` outside (0, 1).
    #[error("--bounce-tolerance {0}: must be in (0, 1), a fraction of the energy")]
    BadTolerance(f64),
    /// Interreflections need the rays that find the other surfaces.
    #[error("--unshadowed ignores geometry, so it cannot interreflect: use --bounces 0 with it")]
    UnshadowedBounces,
}
