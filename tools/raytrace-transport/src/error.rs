//! Errors of a transport computation: all are found while validating the request against the
//! scene, before a single ray is cast or a byte is written.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// Pixel rows need a camera the scene does not have.
    #[error("{scene}: no camera {index} for pixel rows (the scene has {count} camera(s); OBJ scenes have none)")]
    NoCamera { scene: PathBuf, index: usize, count: usize },
    /// A basis raytrace-transport does not produce (e.g. `haar:R`, made by wavelet-encode).
    #[error("basis {0}: raytrace-transport writes cube:R or sh:L (Haar coefficients come from wavelet-encode)")]
    UnsupportedBasis(formats::basis::Basis),
    /// A basis whose parameter is out of range.
    #[error(transparent)]
    Basis(#[from] formats::FormatError),
    /// A sample count of zero.
    #[error("0 {0}: must be at least 1")]
    ZeroSamples(SampleCount),
    /// An image size of zero.
    #[error("image size {width}x{height}: width and height must be at least 1")]
    ZeroResolution { width: usize, height: usize },
    /// An automatic bounce count's tolerance outside (0, 1).
    #[error("bounce tolerance {0}: must be in (0, 1), a fraction of the energy")]
    BadTolerance(f64),
    /// A bounce-cache accuracy outside (0, 2].
    #[error("bounce-cache error {0}: must be in (0, 2] (Ward's a; records are valid where their error is below it)")]
    BadCacheError(f64),
    /// Interreflections need the rays that find the other surfaces.
    #[error("unshadowed transport (V = 1) ignores geometry, so it cannot interreflect: compute it without bounces")]
    UnshadowedBounces,
}

/// Which sample count of a request is zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleCount {
    /// Rays per texel above the horizon.
    Texel,
    /// Interreflection paths per point.
    Bounce,
    /// GGX samples per glossy camera hit.
    Brdf,
    /// Interreflection paths per bounce-cache record.
    Record,
    /// Camera rays per pixel.
    Pixel,
}

impl std::fmt::Display for SampleCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SampleCount::Texel => "texel samples",
            SampleCount::Bounce => "bounce samples",
            SampleCount::Brdf => "BRDF samples",
            SampleCount::Record => "bounce record paths",
            SampleCount::Pixel => "pixel samples",
        })
    }
}
