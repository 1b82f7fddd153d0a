//! # dtit-build: direct-to-indirect transfer
//!
//! Hašan, Pellacini & Bala, "Direct-to-Indirect Transfer for Cinematic Relighting"
//! (SIGGRAPH 2006). In an interior whose geometry, materials and camera are fixed while the
//! lights move, indirect light is a *linear* function of direct light at a set of gather
//! samples on the surfaces. So precompute that linear map once — the transfer matrix from
//! gather radiance to pixel radiance, rows Haar-compressed over a spatially coherent gather
//! order — and per frame compute only direct light (one shadow ray per sample and light),
//! transform the gather vector and take a sparse matrix–vector product.
//!
//! ## Pieces
//! - [`gathers`]: N = 4ᴸ area-uniform stratified gathers, ordered by a k-d tree over position
//!   and normal and laid out in Morton order on a √N × √N square, so the 2-D Haar transform
//!   of [`formats::haar`] compresses rows;
//! - [`view`]: the camera's view samples (sub-pixel jittered first hits);
//! - [`kernel`]: the gather → receiver form factor with visibility: exact (Lambert's
//!   polygon formula over the gather's stratum) where the stratum is near the receiver, the
//!   unbiased point form A·cos·cos′/(πr²) elsewhere;
//! - [`compress`]: per-row Haar transform and top-K / energy selection into CSR;
//! - [`build`]: the precompute (F, and K for multiple bounces), parallel and streamed;
//! - [`model`]: [`DtitModel`] and its `.npz` file (F in scipy's CSR layout);
//! - [`transfer`]: the per-frame transfer, compact matrices and the coarse bounce solver;
//! - [`relight`]: per-frame relighting, [`DtitModel::bind`] → [`DtitRelighter::relight`] →
//!   [`DtitFrame`] (direct, indirect, total, timings);
//! - [`lights_file`]: LIGHTS.json (one frame or per-frame lists of point/spot lights).
//!
//! Direct lighting itself is [`trace::lights`], shared with relight and mc-render.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use dtit_build::{read_lights, DtitModel};
//! let scene = formats::scene::Scene::load("assets/cornell/cornell_box.gltf".as_ref())?;
//! let accel = trace::SceneAccel::build(&scene);
//! let model = DtitModel::load("dtit.npz".as_ref())?;
//! let relighter = model.bind(&scene, &accel)?;
//! for lights in read_lights("LIGHTS.json".as_ref())? {
//!     let frame = relighter.relight(&lights);
//!     println!("{:.1} ms", frame.timings.total_ms());
//! }
//! # Ok(()) }
//! ```

pub mod build;
pub mod compress;
pub mod error;
pub mod gathers;
pub mod kernel;
pub mod model;
pub mod parameters;
pub mod relight;
pub mod samples;
pub mod transfer;
pub mod view;

pub use build::{build, BuildOptions, BuildStatistics};
pub use compress::Keep;
pub use error::{DtitError, Result};
pub use formats::lights::{parse_lights, read_lights};
pub use model::DtitModel;
pub use parameters::{Parameters, Statistics};
pub use relight::{DtitFrame, DtitRelighter, FrameTimings, ShadowAccel, ViewVisibility};
pub use samples::SurfaceLocation;
pub use transfer::BounceSolver;
