//! # pca-fit: SVD, PCA and clustered PCA of transport matrices
//!
//! A transport matrix T (rows = outputs × channels, columns = lighting coefficients) is far
//! too large to relight from directly, and globally it is high-rank; locally it is coherent.
//! This crate compresses it the three ways of the lecture:
//!
//! - `svd`: the truncated SVD T ≈ U_r Σ_r V_rᵀ, the best rank-r approximation (Eckart–Young),
//!   stored as basis V_rᵀ and coefficients U_r Σ_r;
//! - `pca`: the same on mean-centred rows (one global mean + r components);
//! - `cpca`: clustered PCA (Sloan, Hall, Hart & Snyder 2003, "Clustered Principal Components
//!   for Precomputed Radiance Transfer"): the rows are clustered (the `cluster` tool), each
//!   cluster gets its own mean and r components — *static* CPCA — and optionally the
//!   clustering is refined by reconstruction error — *iterative* CPCA ([`fit`]).
//!
//! The result is a [`PcaModel`] ([`models::pca`]): its `.npz` layout is
//! [`formats::schema::pca`], relighting straight from it [`models::pca::relight`] (each row
//! costs R multiply-adds per frame once the lighting is projected).
//!
//! ```
//! use formats::npy::DenseMatrix;
//! use pca_fit::{fit, FitConfig, Mode, RankRule};
//! let mut t = DenseMatrix::zeros(4, 3);
//! t.data.copy_from_slice(&[1., 2., 3., 2., 4., 6., 3., 6., 9., 1., 1., 1.]);
//! let cfg = FitConfig { mode: Mode::Svd, rank: RankRule::Fixed(2), iterate: 0, tol: 0.0, channels: 1 };
//! let model = fit(&t, None, &cfg).unwrap().model;
//! let back = model.reconstruct_dense(); // rank 2 holds this rank-2 matrix exactly
//! assert!(back.data.iter().zip(&t.data).all(|(a, b)| (a - b).abs() < 1e-5));
//! ```

pub mod error;
pub mod fit;
pub mod report;
pub mod subspace;

pub use error::PcaError;
pub use fit::{check_labels, fit, FitConfig, FitResult};
pub use models::pca::{Mode, PcaModel};
pub use report::{FitError, Parameters, Report, Seconds, Statistics};
pub use subspace::RankRule;
