//! # relight: real-time synthesis from precomputed transport
//!
//! A transport model maps lighting, expressed in a basis over the sphere of directions, to the
//! outgoing radiance of every output (a scene vertex, or a pixel of a fixed camera). Relighting
//! is therefore linear: project the environment map into the model's basis once per frame
//! ([`models::lighting`]), then evaluate every output as a short linear combination of the
//! lighting coefficients ([`models::model`]) — precomputed radiance transfer (Sloan, Kautz and Snyder 2002, §4–5;
//! Ng, Ramamoorthi and Hanrahan 2003, §3 for the cube-texel basis).
//!
//! ```text
//! env.exr ─ rotate (+Y) ─ project (cube texel averages | SH | Haar) ─ L ─┐
//! model (dense T | wavelet T̂, K terms of L | CPCA μ, b, c) ─────────────┴─ T·L ─ ×albedo ─ image
//! ```
//!
//! - [`models`] (the `relume-models` crate): the lighting projections ([`Lighting`], cube
//!   texel averages, SH or the cube's Haar wavelets) and the model kinds behind one trait
//!   ([`TransportModel`]), one [`Model`] variant each, chosen by the sidecar's kind;
//! - [`gbuffer`]: for vertex rows, the camera's jittered primary rays cast once; each frame
//!   interpolates the relit vertex radiance at the hits and looks escaped rays up in the
//!   rotated map.
//! - [`relighter`]: one frame, timed by stage; [`timing`] the medians over `--frames N`.
//! - [`dtit`]: direct-to-indirect transfer models (`kind: "dtit"`, Hašan, Pellacini and Bala
//!   2006), relit by moving point and spot lights instead of an environment map: the frame
//!   sequence, output names and timings around [`models::dtit`]'s per-frame relighting.
//!
//! Rotation convention (`docs/CONVENTIONS.md`): rotating the lighting by α about +Y
//! (right-handed, +X → −Z at 90°) makes the texel at u light from u − α/2π, i.e. at 90° the map
//! rolled a quarter of its width to the left.
//!
//! The library takes typed values (matrices, sidecars, scenes, maps); reading files is left to
//! the CLI through `formats`.

pub mod dtit;
pub mod error;
pub mod gbuffer;
pub mod negative;
pub mod parameters;
pub mod relighter;
pub mod timing;

pub use models::{Lighting, Model, ModelError, ModelKind, ModelLayout, TransportModel};

pub use error::{RelightError, Result};
pub use parameters::{DtitImageParameters, ImageParameters};
pub use relighter::{frame_rotation, Frame, FrameTiming, ImageTarget, Relighter};
pub use timing::TimingReport;
