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
//!   of [`formats::haar`] compresses rows; their optional footprints, where relighting
//!   averages a gather's direct light;
//! - [`transfer_pick`]: which of a pixel's view samples its transfer row averages;
//! - [`strata`]: the order of the triangles along the gathers' area line (scene order, or
//!   runs of touching triangles chained so that no stratum spans a quad's row end);
//! - [`kernel`]: the gather → receiver form factor with visibility: exact (Lambert's
//!   polygon formula over the gather's stratum) where the stratum is near the receiver, the
//!   unbiased point form A·cos·cos′/(πr²) elsewhere;
//! - [`compress`]: per-row Haar transform and top-K / energy selection
//!   ([`formats::sparse`]) into CSR;
//! - [`build`]: the precompute (F, and K for multiple bounces), parallel and streamed, into a
//!   [`DtitModel`], or only some of its rows ([`build_rows`]);
//! - [`shard`]: a shard's rows and file, and [`shard::merge`], which joins the shards of one
//!   job into the whole run's model, byte for byte.
//!
//! What the precompute writes is read by [`models::dtit`]: the model and its `.npz`
//! ([`formats::schema::dtit`]), the view samples ([`models::dtit::view`]), the per-frame
//! transfer and relighting ([`DtitModel::bind`] → [`models::dtit::DtitRelighter::relight`]);
//! LIGHTS.json is [`formats::lights`]. Direct lighting itself is [`trace::lights`], shared with
//! relight and mc-render.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use dtit_build::{build, BuildOptions};
//! use formats::sparse::KeepRule;
//! let scene = formats::scene::Scene::load("assets/cornell/cornell_box.gltf".as_ref())?;
//! let accel = trace::SceneAccel::build(&scene);
//! let options = BuildOptions {
//!     camera: 0,
//!     width: 64,
//!     height: 64,
//!     pixel_samples: 4,
//!     transfer_samples: 1,
//!     transfer_pick: dtit_build::transfer_pick::TransferPick::Random,
//!     gathers: 1024,
//!     bounces: 2,
//!     keep: KeepRule::Top(64),
//!     footprint: 1,
//!     footprint_region: dtit_build::gathers::FootprintRegion::Stratum,
//!     strata: dtit_build::StrataOrder::SceneOrder,
//!     seed: 0,
//! };
//! let (model, _statistics) = build(&scene, &accel, &options, |_rows| {})?;
//! model.save("dtit.npz".as_ref())?;
//! # Ok(()) }
//! ```

pub mod build;
pub mod compress;
pub mod error;
pub mod gathers;
pub mod kernel;
pub mod parameters;
pub mod shard;
pub mod strata;
pub mod transfer_pick;

pub use build::{build, build_rows, BuildOptions, BuildStatistics};
pub use error::{DtitError, Result};
pub use formats::sparse::KeepRule;
pub use models::dtit::DtitModel;
pub use parameters::{Parameters, Statistics};
pub use strata::StrataOrder;
