//! # mc-render: the brute-force Monte Carlo reference
//!
//! relume's ground truth. Every precomputed-transfer image is checked against what this
//! crate renders from the same scene and the same lat-long environment map — and this crate
//! is itself checked against Mitsuba 3 renders (`assets/refs/`). It therefore shares nothing
//! with the transport code: no cube maps, no basis projections. It reads the lat-long map
//! directly (bilinear lookups, [`formats::envmap::LatLongMap::radiance_bilinear`]) and
//! path-traces with the BVH and ray offsets of [`trace`].
//!
//! - [`render::render`]: the image through a scene camera, box-filtered pixels, rows in
//!   parallel, deterministic per (seed, pixel);
//! - [`integrator`]: the path tracer (Mitsuba's `path` semantics for `max_depth`),
//!   next-event estimation of the environment + BSDF sampling, combined by MIS;
//! - [`env_sampler`]: the environment's importance-sampling distribution;
//! - [`bsdf`]: the one-sided Lambertian (black from behind, as Mitsuba's `diffuse`);
//! - [`lighting`]: the environment light (where punctual lights will join).
//!
//! ```no_run
//! use mc_render::{render, Environment, MaxDepth, RenderSettings};
//! use formats::{envmap::LatLongMap, scene::Scene};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = Scene::load("assets/bunny/bunny_on_plane.gltf".as_ref())?;
//! let accel = trace::SceneAccel::build(&scene);
//! let env = Environment::new(LatLongMap::read("assets/envmaps/courtyard.exr".as_ref())?);
//! let settings = RenderSettings {
//!     width: 256, height: 256, camera: 0, spp: 64, max_depth: MaxDepth::Limited(2), seed: 0,
//! };
//! let image = render(&scene, &accel, &env, &settings, &|| {})?;
//! # Ok(()) }
//! ```

pub mod bsdf;
pub mod distribution;
pub mod env_sampler;
pub mod integrator;
pub mod lighting;
pub mod pixel_sampler;
pub mod render;

pub use env_sampler::EnvSampler;
pub use integrator::MaxDepth;
pub use lighting::Environment;
pub use render::{render, RenderError, RenderSettings};
