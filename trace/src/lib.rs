//! # relume-trace: ray casting over a flattened scene
//!
//! One BVH (obvhs) over every triangle of a [`formats::scene::Scene`], closest-hit and
//! any-hit (occlusion) queries, ray origins offset robustly at any scene scale, and the
//! rendering primitives every stage shares, pbrt-v4 style (the estimators differ, the
//! primitives do not): the one camera ([`camera`]: primary rays, pixel strata and streams, the
//! back-face rule), the BRDF of a material ([`brdf`]), punctual lights ([`lights`]), and the
//! deterministic samplers ([`sampling`]: random streams per (seed, row), strata, hemisphere
//! frames, MIS weights; [`distribution`]: piecewise-constant 1-D and 2-D distributions).

pub mod accel;
pub mod brdf;
mod bvh4;
pub mod camera;
pub mod distribution;
pub mod light_buffer;
pub mod lights;
pub mod sampling;
mod triangle;

pub use accel::{Hit, SceneAccel, SurfacePoint};
