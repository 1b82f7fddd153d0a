//! # relume-trace: ray casting over a flattened scene
//!
//! One BVH (obvhs) over every triangle of a [`formats::scene::Scene`], closest-hit and
//! any-hit (occlusion) queries, ray origins offset robustly at any scene scale, and the
//! deterministic samplers every stage uses (a random stream per (seed, row), stratified
//! patterns, hemisphere frames).

pub mod accel;
pub mod brdf;
pub mod light_buffer;
pub mod lights;
pub mod sampling;

pub use accel::{Hit, SceneAccel, SurfacePoint};
