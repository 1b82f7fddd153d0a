//! # mc-render: the brute-force Monte Carlo reference
//!
//! relume's ground truth. Every precomputed-transfer image is checked against what this
//! crate renders from the same scene and the same lighting — and this crate is itself checked
//! against Mitsuba 3 renders (`assets/refs/`). It therefore shares nothing with the transport
//! code: no cube maps, no basis projections, no gather samples. It reads the lat-long map
//! directly (bilinear lookups, as [`formats::envmap::LatLongMap::radiance_bilinear`]) and
//! path-traces with the primitives of [`trace`]: the camera rays, BVH, ray offsets, the BRDF of
//! each material, the MIS weights, piecewise-constant distributions and punctual-light math.
//! The estimator is its own; the primitives are the ones every stage shares.
//!
//! - [`render::render`]: the image through a scene camera, box-filtered pixels, rows in
//!   parallel, deterministic per (seed, pixel);
//! - [`integrator`]: the path tracer (Mitsuba's `path` semantics for `max_depth`),
//!   next-event estimation of the environment + BSDF sampling combined by MIS, and of
//!   point/spot lights (delta lights, no MIS);
//! - [`env_sampler`] (over [`trace::distribution`]): the environment's importance-sampling
//!   distribution;
//! - [`bsdf`]: the one-sided Lambertian (Mitsuba's `diffuse`) and the glTF metallic–roughness
//!   BRDF of [`trace::brdf`];
//! - [`lighting`]: the environment and the punctual lights.
//!
//! ```no_run
//! use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
//! use formats::{envmap::LatLongMap, scene::Scene};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = Scene::load("assets/bunny/bunny_on_plane.gltf".as_ref())?;
//! let accel = trace::SceneAccel::build(&scene);
//! let env = Environment::new(LatLongMap::read("assets/envmaps/courtyard.exr".as_ref())?);
//! let settings = RenderSettings {
//!     width: 256, height: 256, camera: 0, spp: 64, max_depth: MaxDepth::Limited(2), seed: 0,
//! };
//! let image = render(&scene, &accel, &Lighting::from(env), &settings, &|| {})?;
//! // Or the scene's own KHR_lights_punctual, no environment:
//! let lights = Lighting { environment: None, punctual: scene.lights.clone() };
//! let image = render(&scene, &accel, &lights, &settings, &|| {})?;
//! # Ok(()) }
//! ```

pub mod bsdf;
pub mod env_sampler;
pub mod integrator;
pub mod lighting;
pub mod parameters;
pub mod pixel_sampler;
pub mod render;

pub use env_sampler::EnvSampler;
pub use integrator::MaxDepth;
pub use lighting::{Environment, Lighting};
pub use parameters::{Parameters, Statistics};
pub use render::{render, render_scanlines, RenderError, RenderSettings};
