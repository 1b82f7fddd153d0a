//! Direct-to-indirect transfer models (`kind: "dtit"`, from `dtit-build`; Hašan, Pellacini and
//! Bala 2006): relit by punctual lights, not by an environment map.
//!
//! A DTIT model carries its own view samples, gathers and transfer matrices; the per-frame
//! work — direct light with shadow rays at gathers and view samples, the Haar transform of the
//! gather vector, the sparse mat-vec(s) — is [`models::dtit::DtitRelighter`]. This module adds
//! what `relight DTIT.npz` needs around it:
//!
//! - [`check_scene`]: the scene relight loaded is the one the model's sidecar records (content
//!   hash), before any ray is cast;
//! - [`FramePlan`]: `--frames N` over a LIGHTS.json of L frames — frame k is lit by list
//!   k mod L (the list repeats, as `--frames` repeats the rotation sweep of the other kinds),
//!   and the first min(N, L) frames, the distinct ones, are written;
//! - [`relight_frames`]: runs the plan, keeps the written frames and every frame's timings;
//! - [`OutputNames`]: the file names of a frame's direct, indirect and total images;
//! - [`DtitTimingReport`]: the `--timings` JSON, medians over the frames as
//!   [`crate::TimingReport`] has them, with DTIT's stages (shadow rays, transform, mat-vec).

use crate::error::{RelightError, Result};
use crate::timing::median_ms;
use formats::scene::{PunctualLight, Scene};
use formats::sidecar::Sidecar;
use models::dtit::{DtitFrame, DtitModel, DtitRelighter, FrameTimings};
use models::ModelError;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Checks that `scene` is the scene the model's sidecar records (content hash) and that the
/// sidecar and the model archive agree on it. [`DtitModel::bind`] checks the archive's hash
/// against the scene again; this gives the error in the sidecar's terms first.
pub fn check_scene(sidecar: &Sidecar, model: &DtitModel, scene: &Scene) -> Result<()> {
    let recorded = sidecar.scene.as_ref().ok_or(ModelError::NoSceneRef)?;
    if recorded.content_hash != model.scene_hash {
        return Err(RelightError::DtitSidecarHash {
            sidecar: recorded.content_hash.clone(),
            model: model.scene_hash.clone(),
        });
    }
    if scene.content_hash != recorded.content_hash {
        return Err(ModelError::SceneMismatch {
            found: scene.content_hash.clone(),
            expected: recorded.content_hash.clone(),
            recorded: recorded.path.display().to_string(),
        }
        .into());
    }
    Ok(())
}

/// Which lights each of N frames uses and which frames are written.
#[derive(Clone, Debug, PartialEq)]
pub struct FramePlan {
    /// One list of lights per distinct frame (a LIGHTS.json, or the scene's lights).
    pub sequence: Vec<Vec<PunctualLight>>,
    /// Frames relit (and timed).
    pub frames: usize,
}

impl FramePlan {
    /// `frames` = None relights every frame of the sequence once.
    pub fn new(sequence: Vec<Vec<PunctualLight>>, frames: Option<usize>) -> Result<FramePlan> {
        if sequence.is_empty() {
            return Err(RelightError::NoLights);
        }
        let frames = frames.unwrap_or(sequence.len());
        if frames == 0 {
            return Err(RelightError::Frames);
        }
        Ok(FramePlan { sequence, frames })
    }

    /// The lights of frame k: the sequence cycled.
    pub fn lights(&self, k: usize) -> &[PunctualLight] {
        &self.sequence[k % self.sequence.len()]
    }

    /// Frames written: the first min(N, L); later frames repeat them exactly.
    pub fn written(&self) -> usize {
        self.frames.min(self.sequence.len())
    }
}

/// The written frames (in order) and the timings of every frame relit.
pub struct RelitFrames {
    pub frames: Vec<DtitFrame>,
    pub timings: Vec<FrameTimings>,
}

/// Relights the plan's frames on the current rayon pool; `progress` is called after each.
pub fn relight_frames(relighter: &DtitRelighter<'_>, plan: &FramePlan, mut progress: impl FnMut()) -> RelitFrames {
    let mut frames = Vec::with_capacity(plan.written());
    let mut timings = Vec::with_capacity(plan.frames);
    for k in 0..plan.frames {
        let frame = relighter.relight(plan.lights(k));
        timings.push(frame.timings);
        if k < plan.written() {
            frames.push(frame);
        }
        progress();
    }
    RelitFrames { frames, timings }
}

/// The three images of one frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    Total,
    Direct,
    Indirect,
}

impl Component {
    pub const ALL: [Component; 3] = [Component::Total, Component::Direct, Component::Indirect];

    pub fn name(self) -> &'static str {
        match self {
            Component::Total => "total",
            Component::Direct => "direct",
            Component::Indirect => "indirect",
        }
    }

    pub fn image(self, frame: &DtitFrame) -> &formats::image::RgbImage {
        match self {
            Component::Total => &frame.total,
            Component::Direct => &frame.direct,
            Component::Indirect => &frame.indirect,
        }
    }
}

/// File names of the images of `-o OUT.exr`. With one frame written: `OUT.exr` (total),
/// `OUT.direct.exr`, `OUT.indirect.exr`. With several, the frame index (zero-padded to at
/// least 3 digits) follows the stem: `OUT.000.exr`, `OUT.000.direct.exr`, `OUT.000.indirect.exr`,
/// `OUT.001.exr`, ... Each EXR has a PNG of the same name beside it.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputNames {
    stem: PathBuf,
    written: usize,
}

impl OutputNames {
    /// `output` must end in `.exr` (so that the derived names are unambiguous).
    pub fn new(output: &Path, written: usize) -> Result<OutputNames> {
        let is_exr = output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        if !is_exr || output.file_stem().is_none() {
            return Err(RelightError::DtitOutputName(output.to_path_buf()));
        }
        Ok(OutputNames { stem: output.with_extension(""), written })
    }

    /// The image of `component` in frame `frame`, with extension `ext` (`exr` or `png`).
    pub fn path(&self, frame: usize, component: Component, ext: &str) -> PathBuf {
        let mut name = self.stem.clone().into_os_string();
        if self.written > 1 {
            let digits = (self.written - 1).to_string().len().max(3);
            name.push(format!(".{frame:0digits$}"));
        }
        if component != Component::Total {
            name.push(format!(".{}", component.name()));
        }
        name.push(format!(".{ext}"));
        PathBuf::from(name)
    }
}

/// Median milliseconds per frame of each DTIT stage.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DtitStageMilliseconds {
    /// Direct light at gathers and view samples: shadow rays and shading.
    pub shadow_rays: f64,
    /// Haar transforms of the gather vectors.
    pub transform: f64,
    /// Sparse matrix–vector products (F, and K once per extra bounce) and albedo.
    pub matvec: f64,
    /// The whole frame (median of the per-frame totals).
    pub total: f64,
}

/// What `--timings` writes for a DTIT model: the fields of [`crate::TimingReport`] (rows and
/// cols are F's: pixels × gathers), DTIT's stages, and the frame rate of the median frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DtitTimingReport {
    pub frames: usize,
    pub threads: usize,
    pub rows: usize,
    pub cols: usize,
    pub outputs: usize,
    pub basis: String,
    pub model: String,
    pub median_ms: DtitStageMilliseconds,
    /// 1000 / median total ms.
    pub frames_per_second: f64,
    /// Shadow rays cast per frame (mean).
    pub shadow_rays_per_frame: f64,
    /// Pixels given extra edge samples per frame (mean; 0 without --edge-samples).
    pub edge_pixels_per_frame: f64,
    /// Of those, pixels whose edge samples disagreed and got 4E more (mean).
    pub refined_pixels_per_frame: f64,
    /// Coefficients stored in F and K.
    pub nnz: usize,
    pub bounces: usize,
}

impl DtitTimingReport {
    /// Summarises the frames' timings (at least one).
    pub fn new(timings: &[FrameTimings], threads: usize, model: &DtitModel) -> DtitTimingReport {
        assert!(!timings.is_empty(), "no frames timed");
        let median = |stage: fn(&FrameTimings) -> f64| median_ms(timings.iter().map(stage).collect());
        let total = median(FrameTimings::total_ms);
        let side = model.gather_side;
        DtitTimingReport {
            frames: timings.len(),
            threads,
            rows: model.final_gather.rows,
            cols: model.final_gather.cols,
            outputs: model.view.pixels(),
            basis: format!("haar over the {side}x{side} gather square"),
            model: describe(model),
            median_ms: DtitStageMilliseconds {
                shadow_rays: median(|t| t.shadow_ms),
                transform: median(|t| t.transform_ms),
                matvec: median(|t| t.matvec_ms),
                total,
            },
            frames_per_second: if total > 0.0 { 1e3 / total } else { f64::INFINITY },
            shadow_rays_per_frame: timings.iter().map(|t| t.shadow_rays as f64).sum::<f64>() / timings.len() as f64,
            edge_pixels_per_frame: timings.iter().map(|t| t.edge_pixels as f64).sum::<f64>() / timings.len() as f64,
            refined_pixels_per_frame: timings.iter().map(|t| t.refined_pixels as f64).sum::<f64>()
                / timings.len() as f64,
            nnz: model.nnz(),
            bounces: model.bounces,
        }
    }

    /// One line for stderr.
    pub fn summary(&self) -> String {
        let m = &self.median_ms;
        format!(
            "{} frame(s), {} thread(s): median ms/frame: shadow rays {:.3}, transform {:.3}, mat-vec {:.3}, \
             total {:.3} ({:.1} frames/s)",
            self.frames, self.threads, m.shadow_rays, m.transform, m.matvec, m.total, self.frames_per_second
        ) + &if self.edge_pixels_per_frame > 0.0 {
            format!(
                "; {:.0} edge pixel(s)/frame sampled further, {:.0} of them 4x more",
                self.edge_pixels_per_frame, self.refined_pixels_per_frame
            )
        } else {
            String::new()
        }
    }
}

/// One line saying what runs.
pub fn describe(model: &DtitModel) -> String {
    let view = &model.view;
    format!(
        "dtit: {}x{} pixels x {} samples, {} gathers, {} bounce(s), {} coefficients ({:.1}/row of F)",
        view.width,
        view.height,
        view.samples_per_pixel,
        model.gather_count(),
        model.bounces,
        model.nnz(),
        model.final_gather.nnz() as f64 / model.final_gather.rows.max(1) as f64
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(x: f64) -> PunctualLight {
        PunctualLight::point([x, 0.0, 0.0], [1.0; 3], 1.0)
    }

    #[test]
    fn frames_cycle_the_sequence_and_write_the_distinct_ones() {
        let seq = vec![vec![light(0.0)], vec![light(1.0)], vec![]];
        let plan = FramePlan::new(seq.clone(), Some(7)).unwrap();
        let xs: Vec<Option<f64>> = (0..7).map(|k| plan.lights(k).first().map(|l| l.position[0])).collect();
        assert_eq!(xs, [Some(0.0), Some(1.0), None, Some(0.0), Some(1.0), None, Some(0.0)]);
        assert_eq!(plan.written(), 3);
        assert_eq!(FramePlan::new(seq.clone(), Some(2)).unwrap().written(), 2);
        let all = FramePlan::new(seq, None).unwrap();
        assert_eq!((all.frames, all.written()), (3, 3));
        assert!(matches!(FramePlan::new(vec![], None), Err(RelightError::NoLights)));
        assert!(matches!(FramePlan::new(vec![vec![light(0.0)]], Some(0)), Err(RelightError::Frames)));
    }

    #[test]
    fn output_names_carry_the_component_and_a_frame_index_for_sequences() {
        let one = OutputNames::new(Path::new("out/a.exr"), 1).unwrap();
        assert_eq!(one.path(0, Component::Total, "exr"), Path::new("out/a.exr"));
        assert_eq!(one.path(0, Component::Direct, "png"), Path::new("out/a.direct.png"));
        let seq = OutputNames::new(Path::new("out/a.exr"), 8).unwrap();
        assert_eq!(seq.path(7, Component::Total, "exr"), Path::new("out/a.007.exr"));
        assert_eq!(seq.path(0, Component::Indirect, "exr"), Path::new("out/a.000.indirect.exr"));
        let long = OutputNames::new(Path::new("a.EXR"), 1001).unwrap();
        assert_eq!(long.path(12, Component::Total, "png"), Path::new("a.0012.png"));
        for bad in ["out/a.png", "out/a", "-"] {
            assert!(matches!(OutputNames::new(Path::new(bad), 1), Err(RelightError::DtitOutputName(_))), "{bad}");
        }
    }

    #[test]
    fn the_total_median_is_of_frame_totals_not_a_sum_of_stage_medians() {
        let t = |s, tr, m| FrameTimings {
            shadow_ms: s,
            transform_ms: tr,
            matvec_ms: m,
            shadow_rays: 10,
            ..Default::default()
        };
        let timings = [t(4.0, 1.0, 5.0), t(2.0, 1.0, 2.0), t(40.0, 2.0, 1.0)];
        assert_eq!(median_ms(timings.iter().map(|t| t.shadow_ms).collect()), 4.0);
        assert_eq!(median_ms(timings.iter().map(|t| t.matvec_ms).collect()), 2.0);
        // Totals 10, 5, 43 → 10 (the stage medians would sum to 7).
        assert_eq!(median_ms(timings.iter().map(FrameTimings::total_ms).collect()), 10.0);
    }
}
