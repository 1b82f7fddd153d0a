//! NumPy `.npy` (format versions 1.0–3.0): little-endian, C order.
//!
//! Transport matrices are float32 rows × columns and are streamed by row chunks: the header
//! carries the full shape, then the rows follow in order, so neither side holds the whole
//! matrix. `-` reads stdin / writes stdout. Readers reject, with the file named: a truncated
//! file, a dtype other than the one asked for, Fortran order, a shape of the wrong rank.

use std::path::Path;

/// Element types relume reads and writes in `.npy`.
pub trait NpyElement: Copy + Default + Send + Sync + 'static {
    /// The numpy `descr`, e.g. `<f4`.
    const DESCR: &'static str;
    const SIZE: usize;
    fn from_le(bytes: &[u8]) -> Self;
    fn write_le(self, out: &mut Vec<u8>);
}

/// An n-dimensional C-order array (shape `[]` is a 0-d scalar).
#[derive(Clone, Debug, PartialEq)]
pub struct NpyArray<T> {
    pub shape: Vec<usize>,
    pub data: Vec<T>,
}

/// A dense float32 matrix, rows × columns, C order: a transport matrix, a coefficient table.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseMatrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f32>,
}

impl DenseMatrix {
    pub fn zeros(rows: usize, cols: usize) -> Self {
        DenseMatrix { rows, cols, data: vec![0.0; rows * cols] }
    }
    pub fn row(&self, r: usize) -> &[f32] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }
    pub fn row_mut(&mut self, r: usize) -> &mut [f32] {
        &mut self.data[r * self.cols..(r + 1) * self.cols]
    }
}

/// Reads a whole array of element type `T` (any rank).
pub fn read_array<T: NpyElement>(path: &Path) -> crate::Result<NpyArray<T>> {
    todo!("{}", path.display())
}

/// Writes a whole array atomically.
pub fn write_array<T: NpyElement>(path: &Path, array: &NpyArray<T>) -> crate::Result<()> {
    todo!("{} {:?}", path.display(), array.shape)
}

/// Encodes an array as `.npy` bytes (used inside `.npz`).
pub fn encode_array<T: NpyElement>(array: &NpyArray<T>) -> Vec<u8> {
    todo!("{:?}", array.shape)
}

/// Decodes `.npy` bytes; `name` is used in error messages (e.g. `model.npz:indptr`).
pub fn decode_array<T: NpyElement>(name: &Path, bytes: &[u8]) -> crate::Result<NpyArray<T>> {
    todo!("{} {}", name.display(), bytes.len())
}

/// Reads a whole 2-D float32 matrix.
pub fn read_matrix(path: &Path) -> crate::Result<DenseMatrix> {
    todo!("{}", path.display())
}

/// Writes a whole 2-D float32 matrix atomically.
pub fn write_matrix(path: &Path, m: &DenseMatrix) -> crate::Result<()> {
    todo!("{} {}", path.display(), m.rows)
}

/// Streams a 2-D float32 `.npy` by whole rows.
pub struct MatrixReader {
    _private: (),
}

impl MatrixReader {
    /// Opens a file or `-` (stdin) and reads the header.
    pub fn open(path: &Path) -> crate::Result<Self> {
        todo!("{}", path.display())
    }
    pub fn rows(&self) -> usize {
        todo!()
    }
    pub fn cols(&self) -> usize {
        todo!()
    }
    /// Fills `buf` (a multiple of `cols` long) with the next rows; returns the number of rows
    /// read (0 at the end). Truncation is an error, not a short read.
    pub fn read_rows(&mut self, buf: &mut [f32]) -> crate::Result<usize> {
        todo!("{}", buf.len())
    }
}

/// Streams a 2-D float32 `.npy` by whole rows: header first (full shape), rows in order.
/// Written atomically for a file (nothing appears until [`MatrixWriter::finish`], which
/// checks that exactly `rows` rows were written); `-` writes stdout.
pub struct MatrixWriter {
    _private: (),
}

impl MatrixWriter {
    pub fn create(path: &Path, rows: usize, cols: usize) -> crate::Result<Self> {
        todo!("{} {rows} {cols}", path.display())
    }
    /// Appends whole rows (`rows.len()` a multiple of `cols`).
    pub fn write_rows(&mut self, rows: &[f32]) -> crate::Result<()> {
        todo!("{}", rows.len())
    }
    pub fn finish(self) -> crate::Result<()> {
        todo!()
    }
}
