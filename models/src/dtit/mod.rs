//! Direct-to-indirect transfer (Hašan, Pellacini and Bala, "Direct-to-Indirect Transfer for
//! Cinematic Relighting", SIGGRAPH 2006), the read side: in an interior whose geometry,
//! materials and camera are fixed while the lights move, indirect light is a linear function of
//! direct light at gather samples on the surfaces. A model ([`DtitModel`], `kind: "dtit"`, made
//! by `dtit-build`) is file data: the view samples, the gathers and the Haar-compressed
//! transfer matrices. Binding it to its scene ([`DtitModel::bind`]) rebuilds the sample points
//! and builds the per-frame transfer; each frame then costs one shadow ray per sample and light,
//! a Haar transform of the gather vector and a sparse matrix–vector product.
//!
//! - [`model`]: [`DtitModel`] and its file ([`formats::schema::dtit`]);
//! - [`samples`]: where samples lie ([`SurfaceLocation`]: a triangle and barycentrics);
//! - [`view`]: the camera's view samples ([`ViewSamples`]);
//! - [`transfer`]: the per-frame transfer from the model's matrices (compact matrices, the
//!   coarse bounce solver);
//! - [`shard`]: a shard of the precompute's rows and its file, and [`shard::merge`], which
//!   joins the shards of one job into the whole run's model;
//! - [`relight`]: [`DtitModel::bind`] → [`DtitRelighter::relight`] → [`DtitFrame`] (direct,
//!   indirect, total, [`FrameTimings`]).
//!
//! Direct lighting itself is [`trace::lights`], shared with relight and mc-render.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use models::dtit::DtitModel;
//! let scene = formats::scene::Scene::load("assets/cornell/cornell_box.gltf".as_ref())?;
//! let accel = trace::SceneAccel::build(&scene);
//! let model = DtitModel::load("dtit.npz".as_ref())?;
//! let relighter = model.bind(&scene, &accel)?;
//! for lights in formats::lights::read_lights("LIGHTS.json".as_ref())? {
//!     let frame = relighter.relight(&lights);
//!     println!("{:.1} ms", frame.timings.total_ms());
//! }
//! # Ok(()) }
//! ```

pub mod model;
pub mod relight;
pub mod samples;
pub mod shard;
pub mod timings;
pub mod transfer;
pub mod view;

pub use model::{DtitModel, StoredGathers};
pub use relight::{DtitFrame, DtitRelighter, ShadowAccel, ViewVisibility};
pub use samples::SurfaceLocation;
pub use timings::FrameTimings;
pub use transfer::BounceSolver;
pub use view::{trace_view, ViewSamples};
