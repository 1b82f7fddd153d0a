//! One frame of relighting: rotate the environment, project it into the model's basis,
//! synthesise every output, apply albedo, and build the image.

use crate::error::{RelightError, Result};
use crate::gbuffer::GBuffer;
use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::sh::Window;
use formats::sidecar::RowMeaning;
use models::{Lighting, LightingProjector, Model, ModelError, TransportModel};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// How outputs become an image.
pub enum ImageTarget {
    /// Pixel rows: output `y·width + x` is pixel (x, y), row 0 at the top.
    Pixels { width: usize, height: usize },
    /// Vertex rows: rasterised through a G-buffer; `albedo` is each vertex's albedo (used when
    /// the rows exclude it).
    Vertices { gbuffer: GBuffer, albedo: Vec<[f32; 3]> },
}

/// Wall-clock time of each stage of one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTiming {
    /// Rotating the map and projecting it into the basis.
    pub projection: Duration,
    /// The model's synthesis (the mat-vec for dense models) and albedo.
    pub synthesis: Duration,
    /// Building the image from the outputs (G-buffer resolve, or the reshape of pixel rows).
    pub image: Duration,
}

impl FrameTiming {
    pub fn total(&self) -> Duration {
        self.projection + self.synthesis + self.image
    }
}

pub struct Frame {
    pub image: RgbImage,
    pub timing: FrameTiming,
}

/// A model, an environment map and an image target, ready to render frames.
pub struct Relighter<'a> {
    model: &'a Model,
    projector: LightingProjector<'a>,
    target: ImageTarget,
}

impl<'a> Relighter<'a> {
    /// Checks that the target fits the model's rows (pixel rows need a pixel target of their
    /// size and albedo applied, vertex rows a vertex target with one albedo per vertex) and
    /// builds the lighting projector for the map's size.
    pub fn new(model: &'a Model, env: &'a LatLongMap, target: ImageTarget) -> Result<Relighter<'a>> {
        let layout = model.layout();
        match (&layout.rows, &target) {
            (RowMeaning::Pixels { width, height, .. }, ImageTarget::Pixels { width: w, height: h }) => {
                if (width, height) != (w, h) {
                    return Err(RelightError::ImageSize {
                        width: *w,
                        height: *h,
                        why: format!("the model's pixel rows are a {width} × {height} image"),
                    });
                }
                if !layout.albedo_applied {
                    return Err(RelightError::PixelAlbedo);
                }
            }
            (RowMeaning::Vertices { count }, ImageTarget::Vertices { albedo, .. }) => {
                if albedo.len() != *count {
                    return Err(ModelError::VertexCount { model: *count, scene: albedo.len() }.into());
                }
            }
            (RowMeaning::Pixels { .. }, _) => {
                return Err(ModelError::UnsupportedRows("pixels without a pixel target").into())
            }
            (RowMeaning::Vertices { .. }, _) => {
                return Err(ModelError::UnsupportedRows("vertices without a G-buffer").into())
            }
            (RowMeaning::GatherSamples { .. }, _) => return Err(ModelError::UnsupportedRows("gather samples").into()),
        }
        let projector = LightingProjector::new(env, layout.basis);
        Ok(Relighter { model, projector, target })
    }

    /// The relighter with the SH lighting windowed per band before the product (Sloan 2008,
    /// [`formats::sh::Window`]); refused unless the model's basis is SH (dense `sh:L` rows or
    /// a PCA model on an SH basis). `Window::None` changes nothing.
    pub fn with_sh_window(self, window: Window) -> Result<Relighter<'a>> {
        let Relighter { model, projector, target } = self;
        Ok(Relighter { model, projector: projector.sh_windowed(window)?, target })
    }

    /// The lighting of a frame: the map rotated by `rotation_deg` about +Y, in the model's
    /// basis.
    pub fn lighting(&self, rotation_deg: f64) -> Lighting {
        self.projector.lighting(rotation_deg)
    }

    /// Each output's radiance under `lighting`: the model's synthesis, times the output's
    /// albedo when the rows exclude it.
    pub fn output_radiance(&self, lighting: &Lighting) -> Vec<[f32; 3]> {
        let mut out = vec![[0.0f32; 3]; self.model.layout().outputs()];
        self.model.synthesize(lighting, &mut out);
        if let ImageTarget::Vertices { albedo, .. } = &self.target {
            if !self.model.layout().albedo_applied {
                out.par_iter_mut().zip(albedo.par_iter()).for_each(|(o, a)| {
                    for c in 0..3 {
                        o[c] *= a[c];
                    }
                });
            }
        }
        out
    }

    /// Renders one frame with the lighting rotated by `rotation_deg` about +Y.
    pub fn frame(&self, rotation_deg: f64) -> Frame {
        let start = Instant::now();
        let lighting = self.projector.lighting(rotation_deg);
        let projected = Instant::now();
        let radiance = self.output_radiance(&lighting);
        let synthesised = Instant::now();
        let image = match &self.target {
            ImageTarget::Pixels { width, height } => RgbImage { width: *width, height: *height, pixels: radiance },
            ImageTarget::Vertices { gbuffer, .. } => gbuffer.resolve(&radiance, self.projector.env(), rotation_deg),
        };
        let done = Instant::now();
        Frame {
            image,
            timing: FrameTiming {
                projection: projected - start,
                synthesis: synthesised - projected,
                image: done - synthesised,
            },
        }
    }
}

/// Rotation of frame `k` of `frames`: `base_deg + k·360°/frames`.
pub fn frame_rotation(base_deg: f64, k: usize, frames: usize) -> f64 {
    base_deg + 360.0 * k as f64 / frames as f64
}
