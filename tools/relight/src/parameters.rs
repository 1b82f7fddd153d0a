//! What the sidecar of a relit image records (`parameters`; the `statistics` are the
//! [`crate::TimingReport`] or [`crate::dtit::DtitTimingReport`] of the run).

use serde::Serialize;
use std::path::PathBuf;

/// The `parameters` of an image relit under an environment map (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImageParameters {
    pub model: PathBuf,
    pub model_kind: &'static str,
    pub model_basis: String,
    /// `pixels` or `vertices`.
    pub model_rows: &'static str,
    pub env: Option<PathBuf>,
    /// Wavelet models: the lighting terms kept per frame and how they were ranked.
    pub terms: Option<u64>,
    pub select: Option<&'static str>,
    pub rotate_y_deg: f64,
    pub exposure_ev: f32,
    pub frames: Option<u64>,
    pub seed: u64,
    /// The per-band SH window (`hann`, `lanczos`); absent for `none`, so that the default run's
    /// sidecar is what it was before windows existed.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sh_window: Option<&'static str>,
}

/// The `parameters` of one image of a DTIT run (serialised with sorted keys).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DtitImageParameters {
    pub model: PathBuf,
    pub model_kind: &'static str,
    /// Frames relit (the images are the first distinct ones).
    pub frames: usize,
    /// The LIGHTS.json, or `scene KHR_lights_punctual`.
    pub lights: String,
    pub exposure_ev: f32,
    /// Which image this is: its frame, component (`total`, `direct`, `indirect`) and lights.
    pub frame: usize,
    pub component: &'static str,
    pub light_count: usize,
    /// Extra camera rays per edge pixel of the direct term (absent when 0; DTIT frames default
    /// to `models::dtit::relight::DEFAULT_EDGE_SAMPLES`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub edge_samples: Option<usize>,
}
