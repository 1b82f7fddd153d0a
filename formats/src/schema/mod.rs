//! The `.npz` layouts of the compressed models: the member names, dtypes and shapes each
//! archive holds, and the checks a reader makes before a model is built from it. The encoders
//! write through these modules and `models` reads through them, so a layout is defined once.
//!
//! - [`wavelet`]: Haar-wavelet transport (a scipy CSR `.npz`) and Haar lighting tables;
//! - [`pca`]: SVD, PCA and clustered-PCA models;
//! - [`dtit`]: direct-to-indirect transfer models (two CSR matrices and the samples).

pub mod dtit;
pub mod pca;
pub mod wavelet;
