//! Haar-wavelet transport (`kind: "wavelet-transport"`) and Haar lighting (`kind: "lighting"`).
//!
//! A wavelet transport is a `haar:R` matrix — every `cube:R` transport row in the orthonormal
//! per-face Haar basis of [`crate::haar`], only its significant coefficients kept — stored as
//! a CSR `.npz` in the exact layout of `scipy.sparse.save_npz` ([`crate::npz`]): rows are
//! outputs × channels as the sidecar says, columns the 6R² `haar:R` coefficients.
//!
//! A lighting table is a float32 `.npy` of shape (6R², 3): one RGB row per `haar:R`
//! coefficient.

use crate::npy::NpyArray;
use crate::npz::CsrMatrix;
use std::path::Path;

/// Writes a wavelet transport atomically.
pub fn write_transport(path: &Path, transport: &CsrMatrix) -> crate::Result<()> {
    crate::npz::write_csr(path, transport)
}

/// Reads a wavelet transport (relume's or scipy's), checked as [`crate::npz::read_csr`] does.
pub fn read_transport(path: &Path) -> crate::Result<CsrMatrix> {
    crate::npz::read_csr(path)
}

/// The (n, 3) float32 table of n RGB coefficients given as three channel planes.
pub fn lighting_table(channels: [&[f32]; 3]) -> NpyArray<f32> {
    let n = channels[0].len();
    assert!(channels.iter().all(|c| c.len() == n), "three channels of {n} coefficients");
    NpyArray { shape: vec![n, 3], data: (0..n).flat_map(|j| channels.map(|c| c[j])).collect() }
}
