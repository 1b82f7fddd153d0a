//! `.npz` archives and CSR sparse matrices in the exact layout of `scipy.sparse.save_npz`:
//! members `indices.npy` (int32), `indptr.npy` (int32, or int64 when nnz ≥ 2³¹), `format.npy`
//! (0-d `|S3` b'csr'), `shape.npy` (int64, 2) and `data.npy` (float32). `scipy.sparse.load_npz`
//! reads what relume writes, and relume reads what scipy writes (compressed or not).

use crate::npy::{NpyArray, NpyElement};
use std::path::Path;

/// A compressed-sparse-row matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct CsrMatrix {
    pub rows: usize,
    pub cols: usize,
    /// `rows + 1` offsets into `indices`/`data`, non-decreasing, first 0, last nnz.
    pub indptr: Vec<usize>,
    /// Column of each stored value, sorted within a row, each `< cols`.
    pub indices: Vec<u32>,
    pub data: Vec<f32>,
}

impl CsrMatrix {
    /// Checks the invariants above; `path` names the file in the error.
    pub fn validate(&self, path: &Path) -> crate::Result<()> {
        todo!("{}", path.display())
    }
    pub fn nnz(&self) -> usize {
        self.data.len()
    }
}

/// Builds an `.npz` archive member by member, then writes it atomically.
pub struct NpzWriter {
    _private: (),
}

impl NpzWriter {
    pub fn new() -> Self {
        todo!()
    }
    pub fn add<T: NpyElement>(&mut self, name: &str, array: &NpyArray<T>) {
        todo!("{name} {:?}", array.shape)
    }
    /// A 0-d fixed-width bytes array (`|S<n>`), as scipy stores `format`.
    pub fn add_bytes_scalar(&mut self, name: &str, value: &[u8]) {
        todo!("{name} {}", value.len())
    }
    pub fn write(self, path: &Path) -> crate::Result<()> {
        todo!("{}", path.display())
    }
}

impl Default for NpzWriter {
    fn default() -> Self {
        Self::new()
    }
}

/// Reads members of an `.npz` archive.
pub struct NpzReader {
    _private: (),
}

impl NpzReader {
    pub fn open(path: &Path) -> crate::Result<Self> {
        todo!("{}", path.display())
    }
    /// Member names without the `.npy` suffix.
    pub fn names(&self) -> Vec<String> {
        todo!()
    }
    pub fn get<T: NpyElement>(&mut self, name: &str) -> crate::Result<NpyArray<T>> {
        todo!("{name}")
    }
    /// A 0-d `|S<n>` member's bytes.
    pub fn get_bytes_scalar(&mut self, name: &str) -> crate::Result<Vec<u8>> {
        todo!("{name}")
    }
}

/// Writes a CSR matrix in scipy's `save_npz` layout (compressed), atomically.
pub fn write_csr(path: &Path, m: &CsrMatrix) -> crate::Result<()> {
    todo!("{} {}", path.display(), m.rows)
}

/// Reads a CSR matrix written by relume or by `scipy.sparse.save_npz`.
pub fn read_csr(path: &Path) -> crate::Result<CsrMatrix> {
    todo!("{}", path.display())
}
