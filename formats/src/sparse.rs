//! The sparse toolkit shared by the encoders: which coefficients of a row to keep (a non-linear
//! approximation: the highest-ranked ones, Ng, Ramamoorthi and Hanrahan 2003, §4; Hašan,
//! Pellacini and Bala 2006, §4) and the CSR matrix the kept rows are appended to.
//!
//! Ranking is a total order (score |c|·w descending, then index ascending), so the kept set is
//! unique and independent of thread scheduling. Exact zeros are never kept.
//!
//! The energy rule has two searches ([`EnergySearch`]). Both keep the shortest prefix of the
//! ranked coefficients whose energy reaches the fraction; they differ in how the total is
//! summed (coefficient order or rank order) and so, by a rounding of the last bit, in where
//! that prefix ends when it lies on the boundary. Each encoder keeps the one its files were
//! made with.

use crate::error::FormatError;
use crate::npz::{CsrMatrix, NpzReader, NpzWriter};
use std::cmp::Ordering;
use std::fmt;
use std::path::Path;

/// How many of a row's coefficients to keep.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum KeepRule {
    /// The N highest-ranked non-zero coefficients.
    Top(usize),
    /// The fewest highest-ranked coefficients whose energy Σc² (unweighted) reaches the
    /// fraction F ∈ (0, 1] of the row's energy (the row's L² error is then ≤ √(1 − F) of its
    /// norm).
    Energy(f64),
    /// Every non-zero coefficient whose score |c|·w is at least T.
    Threshold(f64),
}

/// A keep rule that keeps nothing or is out of range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum InvalidKeepRule {
    #[error("keeping the top 0 coefficients keeps nothing: keep at least 1")]
    NoCoefficients,
    #[error("kept energy fraction {0}: must be in (0, 1]")]
    EnergyFraction(f64),
    #[error("coefficient threshold {0}: must be finite and at least 0")]
    Threshold(f64),
}

impl KeepRule {
    pub fn validate(&self) -> Result<(), InvalidKeepRule> {
        match *self {
            KeepRule::Top(0) => Err(InvalidKeepRule::NoCoefficients),
            KeepRule::Energy(f) if !(f > 0.0 && f <= 1.0) => Err(InvalidKeepRule::EnergyFraction(f)),
            KeepRule::Threshold(t) if !(t >= 0.0 && t.is_finite()) => Err(InvalidKeepRule::Threshold(t)),
            _ => Ok(()),
        }
    }
}

impl fmt::Display for KeepRule {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            KeepRule::Top(n) => write!(f, "the top {n} coefficients"),
            KeepRule::Energy(e) => write!(f, "the coefficients holding {e} of the energy"),
            KeepRule::Threshold(t) => write!(f, "the coefficients scoring at least {t}"),
        }
    }
}

/// How [`KeepRule::Energy`] finds its prefix (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnergySearch {
    /// The total summed in coefficient order; the prefix found by selecting the top 64, 128,
    /// 256, ... (each O(n)) until they hold enough energy, then sorting only those. Rows
    /// usually need a small fraction of their coefficients. Keeps nothing of a row without
    /// energy.
    Doubling,
    /// Every candidate sorted, the total summed in rank order; at least one coefficient kept.
    FullSort,
}

/// The coefficient types rows are ranked in.
pub trait Coefficient: Copy + PartialOrd + Send + Sync + 'static {
    const ZERO: Self;
    fn abs(self) -> Self;
    fn mul(self, other: Self) -> Self;
    fn total_cmp(&self, other: &Self) -> Ordering;
    fn to_f64(self) -> f64;
    /// The threshold in this type (rounded for f32).
    fn from_f64(value: f64) -> Self;
}

macro_rules! coefficient {
    ($t:ty) => {
        impl Coefficient for $t {
            const ZERO: $t = 0.0;
            fn abs(self) -> $t {
                <$t>::abs(self)
            }
            fn mul(self, other: $t) -> $t {
                self * other
            }
            fn total_cmp(&self, other: &$t) -> Ordering {
                <$t>::total_cmp(self, other)
            }
            fn to_f64(self) -> f64 {
                self as f64
            }
            fn from_f64(value: f64) -> $t {
                value as $t
            }
        }
    };
}

coefficient!(f32);
coefficient!(f64);

/// Score descending, then index ascending: a total order.
fn by_rank<T: Coefficient>(a: &(T, u32), b: &(T, u32)) -> Ordering {
    b.0.total_cmp(&a.0).then(a.1.cmp(&b.1))
}

/// Scratch space for selecting the kept coefficients of one row after another.
#[derive(Clone, Debug, Default)]
pub struct Selection<T> {
    candidates: Vec<(T, u32)>,
    /// The kept coefficient indices, ascending (valid after [`Selection::select`]).
    pub kept: Vec<u32>,
}

/// The score a coefficient is ranked by: |c|·w, or |c| without a weight (in `T`, so that a
/// threshold found elsewhere, e.g. wavelet-encode's `--keep-mean` pass, meets the same values).
#[inline]
pub fn rank_score<T: Coefficient>(c: T, weight: Option<T>) -> T {
    match weight {
        Some(w) => c.abs().mul(w),
        None => c.abs(),
    }
}

impl<T: Coefficient> Selection<T> {
    pub fn new() -> Self {
        Selection { candidates: Vec::new(), kept: Vec::new() }
    }

    /// Selects the coefficients of `coeffs` to keep under `rule`, ranking by |c|·`weights[i]`
    /// (or |c| when `weights` is `None`); returns them ascending (also in `self.kept`).
    pub fn select(&mut self, coeffs: &[T], rule: KeepRule, weights: Option<&[T]>, search: EnergySearch) -> &[u32] {
        self.candidates.clear();
        self.kept.clear();
        self.candidates.extend(
            coeffs
                .iter()
                .enumerate()
                .filter(|(_, &c)| c != T::ZERO)
                .map(|(i, &c)| (rank_score(c, weights.map(|w| w[i])), i as u32)),
        );
        let cand = &mut self.candidates;
        let keep = match rule {
            KeepRule::Top(n) => {
                if n < cand.len() {
                    cand.select_nth_unstable_by(n, by_rank);
                }
                n.min(cand.len())
            }
            KeepRule::Threshold(t) => {
                let t = T::from_f64(t);
                cand.retain(|&(s, _)| s >= t);
                cand.len()
            }
            KeepRule::Energy(fraction) => match search {
                EnergySearch::Doubling => doubling_energy_prefix(coeffs, cand, fraction),
                EnergySearch::FullSort => sorted_energy_prefix(coeffs, cand, fraction),
            },
        };
        self.kept.extend(cand[..keep].iter().map(|&(_, i)| i));
        self.kept.sort_unstable();
        &self.kept
    }
}

fn energy<T: Coefficient>(coeffs: &[T], i: u32) -> f64 {
    coeffs[i as usize].to_f64().powi(2)
}

/// [`EnergySearch::Doubling`]: orders the highest-ranked prefix of `cand` and returns the
/// shortest prefix length whose energy reaches `fraction` of the total.
fn doubling_energy_prefix<T: Coefficient>(coeffs: &[T], cand: &mut [(T, u32)], fraction: f64) -> usize {
    let sum = |c: &[(T, u32)]| c.iter().map(|&(_, i)| energy(coeffs, i)).sum::<f64>();
    let total = sum(cand);
    if total == 0.0 {
        return 0;
    }
    let target = fraction * total;
    let mut k = 64.min(cand.len());
    loop {
        if k < cand.len() {
            cand.select_nth_unstable_by(k, by_rank);
        }
        if k == cand.len() || sum(&cand[..k]) >= target {
            break;
        }
        k = (2 * k).min(cand.len());
    }
    let prefix = &mut cand[..k];
    prefix.sort_unstable_by(by_rank);
    let mut acc = 0.0;
    for (n, &(_, i)) in prefix.iter().enumerate() {
        acc += energy(coeffs, i);
        // Rounding may leave the full sum a hair below `target`: then keep everything.
        if acc >= target {
            return n + 1;
        }
    }
    k
}

/// [`EnergySearch::FullSort`]: sorts `cand` by rank and returns the shortest prefix (at least
/// one) whose energy reaches `fraction` of the total summed in that order.
fn sorted_energy_prefix<T: Coefficient>(coeffs: &[T], cand: &mut [(T, u32)], fraction: f64) -> usize {
    cand.sort_unstable_by(by_rank);
    let total: f64 = cand.iter().map(|&(_, i)| energy(coeffs, i)).sum();
    let goal = fraction * total;
    let mut sum = 0.0;
    let mut n = 0;
    for &(_, i) in cand.iter() {
        if sum >= goal && n > 0 {
            break;
        }
        sum += energy(coeffs, i);
        n += 1;
    }
    n
}

// ---------------------------------------------------------------------------------------------
// Building CSR matrices row by row
// ---------------------------------------------------------------------------------------------

/// A compressed row: sorted column indices and their values.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseRow {
    pub indices: Vec<u32>,
    pub values: Vec<f32>,
}

/// Appends sparse rows in order into a CSR matrix.
#[derive(Debug)]
pub struct CsrBuilder {
    matrix: CsrMatrix,
}

impl CsrBuilder {
    pub fn new(cols: usize) -> Self {
        CsrBuilder { matrix: CsrMatrix { rows: 0, cols, indptr: vec![0], indices: Vec::new(), data: Vec::new() } }
    }

    /// The next row: `indices` ascending, one value each.
    pub fn push_row(&mut self, indices: &[u32], values: &[f32]) {
        debug_assert_eq!(indices.len(), values.len(), "one value per column index");
        self.matrix.indices.extend_from_slice(indices);
        self.matrix.data.extend_from_slice(values);
        self.matrix.indptr.push(self.matrix.data.len());
        self.matrix.rows += 1;
    }

    pub fn push(&mut self, row: SparseRow) {
        self.push_row(&row.indices, &row.values);
    }

    /// Rows pushed so far.
    pub fn rows(&self) -> usize {
        self.matrix.rows
    }

    pub fn finish(self) -> CsrMatrix {
        self.matrix
    }
}

/// Re-selects every row of an already compressed matrix by `rule` (ranked by |value|), for a
/// sweep over kept coefficients from one precompute: the top K of a row's top K' ≥ K are its
/// top K. Stored zeros are dropped.
pub fn truncate_rows(m: &CsrMatrix, rule: KeepRule, search: EnergySearch) -> CsrMatrix {
    let mut builder = CsrBuilder::new(m.cols);
    let mut values = Vec::new();
    let mut selection = Selection::new();
    for r in 0..m.rows {
        let (lo, hi) = (m.indptr[r], m.indptr[r + 1]);
        values.clear();
        values.extend(m.data[lo..hi].iter().map(|&v| f64::from(v)));
        let kept = selection.select(&values, rule, None, search);
        builder.push(SparseRow {
            indices: kept.iter().map(|&i| m.indices[lo + i as usize]).collect(),
            values: kept.iter().map(|&i| m.data[lo + i as usize]).collect(),
        });
    }
    builder.finish()
}

// ---------------------------------------------------------------------------------------------
// The packed layout: u16 column indices, i8 levels, one f32 step per row
// ---------------------------------------------------------------------------------------------

/// A CSR matrix quantised to at most 8 bits per value with per-row steps, as stored on disk:
/// value (r, k) = `levels[k]` × the step of row r and of the column's group,
/// `row_step[r·G + col_group[indices[k]]]` (G = 1 and no `col_group`: one step per row).
/// Column indices are u16, so it holds matrices of at most 65536 columns (`cube:64`'s 24576
/// `haar:64` coefficients fit).
///
/// The `.npz` is scipy's CSR layout with narrower dtypes plus members: `indices` (`<u2`),
/// `indptr` (int32, int64 when nnz ≥ 2³¹), `format` (b'csr'), `shape` (int64), `data` (`|i1`,
/// the levels), `row_step` (`<f4`, shape (rows,) or (rows, G)) and, with G > 1, `col_group`
/// (`|u1`, one group per column). `scipy.sparse.load_npz` reads the levels (it widens the
/// indices to int32); `bench/wavelet/packed_scipy.py` turns them into the float32 matrix
/// (one step per row: `diags(row_step) @ load_npz(f).astype(np.float32)`). 3 bytes per kept
/// value instead of 8.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PackedCsr {
    pub rows: usize,
    pub cols: usize,
    pub indptr: Vec<usize>,
    pub indices: Vec<u16>,
    pub levels: Vec<i8>,
    /// rows × groups steps, row-major.
    pub row_step: Vec<f32>,
    /// Each column's group (`None`: one group, a step per row).
    pub col_group: Option<Vec<u8>>,
}

/// The member that marks a packed archive.
pub const PACKED_STEP_MEMBER: &str = "row_step";
const PACKED_GROUP_MEMBER: &str = "col_group";

impl PackedCsr {
    /// Steps per row (G).
    pub fn groups(&self) -> usize {
        self.col_group.as_ref().map_or(1, |g| g.iter().map(|&x| x as usize + 1).max().unwrap_or(1))
    }

    /// The step of (row, col), with `groups` = [`PackedCsr::groups`] (computed once by callers).
    fn step(&self, groups: usize, row: usize, col: usize) -> f32 {
        match &self.col_group {
            None => self.row_step[row],
            Some(g) => self.row_step[row * groups + g[col] as usize],
        }
    }

    /// Packs a quantised matrix: every value must be an integer multiple q·step of its step
    /// (`row_step`, laid out as in the type's docs) with |q| ≤ 127 — what a uniform quantiser
    /// of ≤ 8 bits writes; the levels are recovered as round(v / step), so unpacking gives the
    /// same f32 products back. `None` if a value is not such a multiple, the columns do not
    /// fit u16 or the steps do not match the groups.
    pub fn pack(m: &CsrMatrix, row_step: &[f32], col_group: Option<&[u8]>) -> Option<PackedCsr> {
        let mut p = PackedCsr {
            rows: m.rows,
            cols: m.cols,
            indptr: m.indptr.clone(),
            indices: Vec::with_capacity(m.nnz()),
            levels: Vec::with_capacity(m.nnz()),
            row_step: row_step.to_vec(),
            col_group: col_group.map(<[u8]>::to_vec),
        };
        if m.cols > 1 << 16 || col_group.is_some_and(|g| g.len() != m.cols) || row_step.len() != m.rows * p.groups() {
            return None;
        }
        let groups = p.groups();
        for r in 0..m.rows {
            for k in m.indptr[r]..m.indptr[r + 1] {
                let (c, v) = (m.indices[k] as usize, m.data[k]);
                let step = p.step(groups, r, c);
                let q = if step > 0.0 { (v / step).round() } else { f32::NAN };
                if q.is_nan() || q.abs() > 127.0 || q * step != v {
                    return None;
                }
                p.levels.push(q as i8);
                p.indices.push(c as u16);
            }
        }
        Some(p)
    }

    /// The values as float32: level × its step.
    pub fn unpack(&self) -> CsrMatrix {
        let mut data = Vec::with_capacity(self.levels.len());
        let groups = self.groups();
        for r in 0..self.rows {
            let (lo, hi) = (self.indptr[r], self.indptr[r + 1]);
            data.extend((lo..hi).map(|k| f32::from(self.levels[k]) * self.step(groups, r, self.indices[k] as usize)));
        }
        CsrMatrix {
            rows: self.rows,
            cols: self.cols,
            indptr: self.indptr.clone(),
            indices: self.indices.iter().map(|&c| u32::from(c)).collect(),
            data,
        }
    }

    /// Writes the archive atomically (members as in the type's docs, deflated); refuses a
    /// matrix whose steps, levels or row offsets do not match its shape.
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        if self.row_step.len() != self.rows * self.groups()
            || self.indptr.len() != self.rows + 1
            || self.indices.len() != self.levels.len()
        {
            return Err(FormatError::invalid(
                path,
                format!(
                    "packed CSR: {} steps, {} row offsets, {} indices and {} levels for {} rows of {} group(s)",
                    self.row_step.len(),
                    self.indptr.len(),
                    self.indices.len(),
                    self.levels.len(),
                    self.rows,
                    self.groups()
                ),
            ));
        }
        let mut npz = NpzWriter::new();
        let nnz = self.levels.len();
        npz.add_slice("indices", &[nnz], &self.indices);
        if nnz <= i32::MAX as usize {
            let indptr: Vec<i32> = self.indptr.iter().map(|&p| p as i32).collect();
            npz.add_slice("indptr", &[self.rows + 1], &indptr);
        } else {
            let indptr: Vec<i64> = self.indptr.iter().map(|&p| p as i64).collect();
            npz.add_slice("indptr", &[self.rows + 1], &indptr);
        }
        npz.add_bytes_scalar("format", b"csr");
        npz.add_slice("shape", &[2], &[self.rows as i64, self.cols as i64]);
        npz.add_slice("data", &[nnz], &self.levels);
        match &self.col_group {
            None => npz.add_slice(PACKED_STEP_MEMBER, &[self.rows], &self.row_step),
            Some(g) => {
                npz.add_slice(PACKED_STEP_MEMBER, &[self.rows, self.groups()], &self.row_step);
                npz.add_slice(PACKED_GROUP_MEMBER, &[self.cols], g);
            }
        }
        npz.write(path)
    }

    /// Reads a packed archive, checking every member's dtype and length, the steps (finite,
    /// ≥ 0) and the CSR structure ([`CsrMatrix::validate`]). Errors name the file and member.
    pub fn read(path: &Path) -> crate::Result<PackedCsr> {
        let mut npz = NpzReader::open(path)?;
        read_packed(&mut npz, path)
    }
}

fn read_packed(npz: &mut NpzReader, path: &Path) -> crate::Result<PackedCsr> {
    // Named as NpzReader names members: `archive.npz:member`.
    let member = |m: &str| std::path::PathBuf::from(format!("{}:{m}", path.display()));
    let format = npz.get_bytes_scalar("format")?;
    if format != b"csr" {
        return Err(FormatError::mismatch(
            path,
            format!("sparse format '{}': a packed matrix is csr", String::from_utf8_lossy(&format)),
        ));
    }
    let shape = npz.get::<i64>("shape")?;
    let &[rows, cols] = shape.data.as_slice() else {
        return Err(FormatError::invalid(member("shape"), format!("expected 2 dimensions, found {:?}", shape.data)));
    };
    let (Ok(rows), Ok(cols)) = (usize::try_from(rows), usize::try_from(cols)) else {
        return Err(FormatError::invalid(member("shape"), format!("negative dimension in ({rows}, {cols})")));
    };
    let indices = npz.get::<u16>("indices")?.data;
    let indptr: Vec<i64> = match npz.header("indptr")?.descr.as_str() {
        "<i4" => npz.get::<i32>("indptr")?.data.into_iter().map(i64::from).collect(),
        _ => npz.get::<i64>("indptr")?.data,
    };
    let indptr = indptr
        .into_iter()
        .map(|p| usize::try_from(p).map_err(|_| FormatError::invalid(member("indptr"), format!("negative offset {p}"))))
        .collect::<crate::Result<Vec<_>>>()?;
    let levels = npz.get::<i8>("data")?.data;
    let steps = npz.get::<f32>(PACKED_STEP_MEMBER)?;
    let col_group = if npz.names().iter().any(|n| n == PACKED_GROUP_MEMBER) {
        let g = npz.get::<u8>(PACKED_GROUP_MEMBER)?.data;
        if g.len() != cols {
            return Err(FormatError::mismatch(
                member(PACKED_GROUP_MEMBER),
                format!("{} column groups for {cols} columns", g.len()),
            ));
        }
        Some(g)
    } else {
        None
    };
    let packed = PackedCsr { rows, cols, indptr, indices, levels, row_step: steps.data, col_group };
    let groups = packed.groups();
    let expected = if packed.col_group.is_some() { vec![rows, groups] } else { vec![rows] };
    if steps.shape != expected {
        return Err(FormatError::mismatch(
            member(PACKED_STEP_MEMBER),
            format!("shape {:?}, but {rows} rows of {groups} group(s) need {expected:?}", steps.shape),
        ));
    }
    if let Some(i) = packed.row_step.iter().position(|s| !(s.is_finite() && *s >= 0.0)) {
        return Err(FormatError::invalid(
            member(PACKED_STEP_MEMBER),
            format!("step {i} is {}: must be finite and ≥ 0", packed.row_step[i]),
        ));
    }
    // The structure is CsrMatrix's; check it on an index-only view (values are checked above).
    CsrMatrix {
        rows,
        cols,
        indptr: packed.indptr.clone(),
        indices: packed.indices.iter().map(|&c| u32::from(c)).collect(),
        data: vec![0.0; packed.levels.len()],
    }
    .validate(path)?;
    Ok(packed)
}

/// Reads a wavelet transport in either layout: packed (it has a `row_step` member; the values
/// unpacked to float32) or plain scipy CSR ([`crate::npz::read_csr`]).
pub fn read_csr_or_packed(path: &Path) -> crate::Result<CsrMatrix> {
    let mut npz = NpzReader::open(path)?;
    if npz.names().iter().any(|n| n == PACKED_STEP_MEMBER) {
        Ok(read_packed(&mut npz, path)?.unpack())
    } else {
        npz.csr("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_validate_their_ranges() {
        assert_eq!(KeepRule::Top(0).validate(), Err(InvalidKeepRule::NoCoefficients));
        assert!(KeepRule::Top(1).validate().is_ok());
        assert!(KeepRule::Energy(0.0).validate().is_err() && KeepRule::Energy(1.5).validate().is_err());
        assert!(KeepRule::Energy(f64::NAN).validate().is_err() && KeepRule::Energy(1.0).validate().is_ok());
        assert!(
            KeepRule::Threshold(-1.0).validate().is_err() && KeepRule::Threshold(f64::INFINITY).validate().is_err()
        );
        assert!(KeepRule::Threshold(0.0).validate().is_ok());
    }

    #[test]
    fn rules_serialise_as_their_parameter() {
        assert_eq!(serde_json::to_value(KeepRule::Top(4)).unwrap(), serde_json::json!({ "top": 4 }));
        assert_eq!(serde_json::to_value(KeepRule::Energy(0.9)).unwrap(), serde_json::json!({ "energy": 0.9 }));
    }

    #[test]
    fn both_energy_searches_keep_the_same_prefix_off_the_boundary() {
        let row: Vec<f64> = (0..300).map(|i| (i as f64 * 0.37).sin() * (1.0 + (i % 7) as f64)).collect();
        let (mut a, mut b) = (Selection::new(), Selection::new());
        for f in [0.1, 0.5, 0.9] {
            let doubling = a.select(&row, KeepRule::Energy(f), None, EnergySearch::Doubling).to_vec();
            let sorted = b.select(&row, KeepRule::Energy(f), None, EnergySearch::FullSort).to_vec();
            assert_eq!(doubling, sorted, "F = {f}");
        }
    }

    #[test]
    fn truncating_equals_selecting_fewer_and_the_builder_appends_rows() {
        let rows: Vec<Vec<f32>> =
            (0..5).map(|r| (0..64).map(|i| ((i * (r + 3)) % 17) as f32 - 8.0).collect()).collect();
        let build = |rule: KeepRule| {
            let mut builder = CsrBuilder::new(64);
            let mut selection = Selection::new();
            for row in &rows {
                let kept = selection.select(row, rule, None, EnergySearch::FullSort);
                let values: Vec<f32> = kept.iter().map(|&i| row[i as usize]).collect();
                builder.push_row(kept, &values);
            }
            assert_eq!(builder.rows(), rows.len());
            builder.finish()
        };
        let wide = build(KeepRule::Top(32));
        wide.validate(Path::new("wide")).unwrap();
        assert_eq!(truncate_rows(&wide, KeepRule::Top(8), EnergySearch::FullSort), build(KeepRule::Top(8)));
    }
}
