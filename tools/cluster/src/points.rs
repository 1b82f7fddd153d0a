//! The rows to cluster: a validated, borrowed row-major float32 matrix.

use crate::ClusterError;
use std::collections::HashSet;
use std::hash::{Hash, Hasher};

/// `rows` points of dimension `cols`, row-major. Construction checks the shape and that every
/// value is finite, so the algorithms never meet NaN.
#[derive(Clone, Copy, Debug)]
pub struct Points<'a> {
    rows: usize,
    cols: usize,
    data: &'a [f32],
}

impl<'a> Points<'a> {
    pub fn new(rows: usize, cols: usize, data: &'a [f32]) -> Result<Self, ClusterError> {
        if rows == 0 || cols == 0 {
            return Err(ClusterError::EmptyInput { rows, cols });
        }
        if data.len() != rows * cols {
            return Err(ClusterError::ShapeMismatch { rows, cols, len: data.len() });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(ClusterError::NonFinite { row: i / cols, col: i % cols, value: data[i] });
        }
        Ok(Points { rows, cols, data })
    }

    pub fn from_matrix(m: &'a formats::npy::DenseMatrix) -> Result<Self, ClusterError> {
        Points::new(m.rows, m.cols, &m.data)
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
    pub fn cols(&self) -> usize {
        self.cols
    }
    pub fn data(&self) -> &'a [f32] {
        self.data
    }
    pub fn row(&self, i: usize) -> &'a [f32] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Number of distinct rows, counting no further than `limit` (so the cost stops early when
    /// there are plenty). `0.0` and `-0.0` are the same value here, as they are for distances.
    pub fn distinct_rows_up_to(&self, limit: usize) -> usize {
        let mut seen = HashSet::new();
        for i in 0..self.rows {
            seen.insert(RowKey(self.row(i)));
            if seen.len() >= limit {
                break;
            }
        }
        seen.len()
    }

    /// Column means, accumulated in f64.
    pub fn column_means(&self) -> Vec<f64> {
        let mut sum = vec![0.0f64; self.cols];
        for i in 0..self.rows {
            for (s, &v) in sum.iter_mut().zip(self.row(i)) {
                *s += v as f64;
            }
        }
        sum.iter().map(|s| s / self.rows as f64).collect()
    }
}

/// A row compared by value, with `-0.0 == 0.0` (NaN cannot occur: [`Points::new`] rejects it).
pub(crate) struct RowKey<'a>(pub &'a [f32]);

fn canonical_bits(v: f32) -> u32 {
    if v == 0.0 {
        0
    } else {
        v.to_bits()
    }
}

impl PartialEq for RowKey<'_> {
    fn eq(&self, other: &Self) -> bool {
        self.0.iter().zip(other.0).all(|(a, b)| canonical_bits(*a) == canonical_bits(*b))
    }
}
impl Eq for RowKey<'_> {}
impl Hash for RowKey<'_> {
    fn hash<H: Hasher>(&self, state: &mut H) {
        for &v in self.0 {
            state.write_u32(canonical_bits(v));
        }
    }
}
