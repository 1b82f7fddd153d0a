//! # relume-formats: what the bytes mean
//!
//! Every file that a relume stage reads or writes goes through this crate, and so does the
//! meaning of every basis index. A stage's library works on the typed values defined here
//! (`TransportMatrix`, `CubeMap`, `Scene`, ...); only this crate knows how they are laid out
//! on disk.
//!
//! Conventions (fixed, pinned by the tests of each module; see `docs/CONVENTIONS.md`):
//! - world space right-handed, +Y up;
//! - lat-long maps: pixel (x, y) of W×H has u=(x+½)/W, v=(y+½)/H and direction
//!   ω = (sin θ sin φ, cos θ, −sin θ cos φ) with θ = vπ, φ = 2πu ([`envmap`]);
//! - cube maps: faces +X, −X, +Y, −Y, +Z, −Z with the OpenGL face orientation, stored as an
//!   R×6R EXR ([`cubemap`]);
//! - real orthonormal spherical harmonics, index l² + l + m ([`sh`]);
//! - dense matrices are C-order float32 `.npy`, sparse ones scipy CSR `.npz` ([`npy`], [`npz`]);
//! - every output has a JSON sidecar and is written atomically ([`sidecar`], [`atomic`]).
//! - a `.npy` streamed through a pipe and its sidecar file carry one random id ([`stream`]).

pub mod atomic;
pub mod basis;
pub mod cubemap;
pub mod envmap;
pub mod error;
pub mod haar;
pub mod hash;
pub mod image;
pub mod lights;
pub mod npy;
pub mod npz;
pub mod quadrature;
pub mod scene;
pub mod schema;
pub mod sh;
pub mod shard;
pub mod sidecar;
pub mod sparse;
pub mod stream;

pub use error::{FormatError, Result};
