//! Where one DTIT frame's time went: shadow rays, Haar transforms, mat-vecs.

/// Where one frame's time went, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// Direct light at gathers and view samples (shadow rays and shading).
    pub shadow_ms: f64,
    /// Haar transforms of the gather vectors.
    pub transform_ms: f64,
    /// Sparse matrix–vector products (F, and K per extra bounce).
    pub matvec_ms: f64,
    /// Shadow rays cast.
    pub shadow_rays: u64,
    /// Pixels of the direct image that got extra edge samples
    /// ([`crate::dtit::DtitRelighter::set_edge_samples`]; 0 when off).
    pub edge_pixels: u64,
    /// Edge pixels whose samples disagreed and got 4E more
    /// ([`crate::dtit::DtitRelighter::set_edge_refinement`]).
    pub refined_pixels: u64,
}

impl FrameTimings {
    pub fn total_ms(&self) -> f64 {
        self.shadow_ms + self.transform_ms + self.matvec_ms
    }
}

/// Milliseconds since `start`.
pub(crate) fn ms_since(start: std::time::Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}
