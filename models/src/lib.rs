//! # relume-models: the read side of every transport representation
//!
//! A precomputed transport model maps lighting to the outgoing radiance of every output (a
//! scene vertex, or a pixel of a fixed camera), linearly: precomputed radiance transfer (Sloan,
//! Kautz and Snyder 2002, §4–5; Ng, Ramamoorthi and Hanrahan 2003, §3). This crate holds each
//! representation as relighting reads it — its file data, checked against its sidecar, and the
//! per-frame kernel — so that encoders write exactly what it reads and `relight` drives every
//! kind through one trait. File layouts are [`formats::schema`]'s.
//!
//! ```text
//! env.exr ─ rotate (+Y) ─ project (cube texel averages | SH | Haar) ─ Lighting ─┐
//! model (dense T | wavelet T̂, K terms of L | CPCA μ, b, c) ────────────────────┴─ T·L ─ outputs
//! lights ─ shadow rays at gathers and view samples ─ DTIT F·W (I + M) b₀ ─ direct + indirect image
//! ```
//!
//! - [`lighting`]: an environment map (rotated per frame) in a model's basis: cube texel
//!   averages, SH or the cube's Haar wavelets, one [`Lighting`] (three f32 arrays, structure
//!   of arrays) for every kind;
//! - [`model`]: the kinds behind one trait ([`TransportModel`]), one [`Model`] variant each,
//!   chosen by the sidecar's kind ([`ModelKind`]); what the rows mean ([`ModelLayout`]);
//! - [`dense`]: T·L, one dot product per row;
//! - [`wavelet`]: Haar-wavelet transport, K lighting terms, sparse × sparse (Ng et al. 2003);
//! - [`pca`]: (clustered) PCA, the lighting projected onto the cluster bases, R multiply-adds
//!   per row (Sloan, Hall, Hart and Snyder 2003);
//! - [`dtit`]: direct-to-indirect transfer (Hašan, Pellacini and Bala 2006), relit by point
//!   and spot lights: file data; binding it to its scene builds the per-frame transfer.
//!
//! Rotation convention (`docs/CONVENTIONS.md`): rotating the lighting by α about +Y
//! (right-handed, +X → −Z at 90°) makes the texel at u light from u − α/2π.

pub mod dense;
pub mod dtit;
pub mod error;
pub mod layout;
pub mod lighting;
pub mod model;
pub mod pca;
pub mod wavelet;

pub use dense::DenseTransport;
pub use error::{ModelError, Result};
pub use layout::{ModelKind, ModelLayout, TransportModel};
pub use lighting::{Lighting, LightingProjector};
pub use model::Model;
pub use pca::{PcaModel, PcaTransport};
pub use wavelet::{LightingTerms, TermRule, WaveletTransport};
