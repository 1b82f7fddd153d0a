//! # cluster: k-means with k-means++ seeding, for transport-matrix rows
//!
//! Clustered PCA (Sloan et al. 2003, "Clustered Principal Components for Precomputed Radiance
//! Transfer", §3) starts from a clustering of the transport rows. This crate computes it with
//! Lloyd's k-means, seeded either by K distinct random rows or by k-means++ (Arthur &
//! Vassilvitskii 2007), greedy by default as in scikit-learn.
//!
//! ```
//! use cluster::{kmeans, KMeansConfig, Points};
//! let data = [0.0f32, 0.0, 0.1, 0.0, 10.0, 10.0, 10.1, 10.0];
//! let points = Points::new(4, 2, &data).unwrap();
//! let result = kmeans(&points, &KMeansConfig::new(2), &mut |_| {}).unwrap();
//! assert_eq!(result.labels[0], result.labels[1]);
//! assert_ne!(result.labels[0], result.labels[2]);
//! ```
//!
//! Numerics, briefly (details in each module):
//! - Lloyd's distances come from a blocked float32 GEMM, ‖x‖² − 2x·c + ‖c‖², on data centred
//!   on its mean; sums that matter (inertia, k-means++ weights, centroid means) are accumulated
//!   in f64, and distances that cancel are recomputed directly;
//! - k-means++ skips, by the triangle inequality, every row a candidate seed cannot bring
//!   closer (exact: the same seeds as without the test), which makes seeding 3–6× faster at
//!   K = 256 on the default scene's transport;
//! - the stop rule is scikit-learn's by default (`StopRule::TotalShift`), so `--tol` means
//!   what `KMeans(tol=…)` means;
//! - an empty cluster is re-seeded with the row farthest from its centroid;
//! - duplicate and all-zero rows are ordinary points; K larger than the number of distinct
//!   rows is an error ([`ClusterError::TooFewDistinctRows`]), since no K distinct centroids exist;
//! - deterministic for a given seed: the random streams depend on (seed, step) only and every
//!   reduction runs over fixed row blocks in order, so the thread count does not matter either.

pub mod distance;
pub mod error;
pub mod lloyd;
pub mod points;
pub mod report;
pub mod seeding;

pub use error::ClusterError;
pub use lloyd::{kmeans, KMeansConfig, KMeansResult, Progress, StopRule};
pub use points::Points;
pub use report::{Parameters, Report, Seconds, Statistics};
pub use seeding::{default_candidates, Init};
