//! `.npz` archives and CSR sparse matrices in the exact layout of `scipy.sparse.save_npz`:
//! members `indices.npy` (int32), `indptr.npy` (int32, or int64 when nnz ≥ 2³¹), `format.npy`
//! (0-d `|S3` b'csr'), `shape.npy` (int64, 2) and `data.npy` (float32). `scipy.sparse.load_npz`
//! reads what relume writes, and relume reads what scipy writes (compressed or not).
//!
//! An `.npz` is a zip archive of `.npy` members named `<key>.npy` (`numpy.savez`;
//! `numpy.savez_compressed` deflates them). `save_npz` picks the index dtype as scipy's
//! `get_index_dtype` does: int32 while every index, offset and dimension fits, else int64.
//! Readers accept both, float64 data (converted to float32), stored or deflated members.

use crate::atomic::write_atomic;
use crate::npy::{read_array_from, NpyArray, NpyElement, NpyHeader};
use crate::FormatError;
use std::fs::File;
use std::io::{BufReader, Cursor, Read, Write};
use std::path::{Path, PathBuf};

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
    /// Checks the invariants above; `path` names the file in the error. Columns within a row
    /// must be strictly increasing (scipy's canonical format: sorted, no duplicates).
    pub fn validate(&self, path: &Path) -> crate::Result<()> {
        let bad = |what: String| Err(FormatError::invalid(path, format!("CSR: {what}")));
        if self.indices.len() != self.data.len() {
            return bad(format!("{} indices but {} values", self.indices.len(), self.data.len()));
        }
        if self.indptr.len() != self.rows + 1 {
            return bad(format!("indptr has {} entries, {} rows need {}", self.indptr.len(), self.rows, self.rows + 1));
        }
        if self.indptr[0] != 0 {
            return bad(format!("indptr starts at {}, not 0", self.indptr[0]));
        }
        if self.indptr[self.rows] != self.nnz() {
            return bad(format!("indptr ends at {}, but there are {} values", self.indptr[self.rows], self.nnz()));
        }
        // Monotone from 0 to nnz first: then every row's range below is in bounds.
        if let Some(row) = self.indptr.windows(2).position(|w| w[1] < w[0]) {
            return bad(format!("indptr decreases at row {row}: {} then {}", self.indptr[row], self.indptr[row + 1]));
        }
        for (row, w) in self.indptr.windows(2).enumerate() {
            let cols = &self.indices[w[0]..w[1]];
            if let Some(&c) = cols.iter().find(|&&c| c as usize >= self.cols) {
                return bad(format!("row {row} has column {c}, but the matrix has {} columns", self.cols));
            }
            if let Some(p) = cols.windows(2).find(|p| p[1] <= p[0]) {
                return bad(format!("row {row}: columns not strictly increasing ({} then {})", p[0], p[1]));
            }
        }
        Ok(())
    }
    pub fn nnz(&self) -> usize {
        self.data.len()
    }
}

/// `path:member`, the name errors use for an archive member.
fn member_name(path: &Path, member: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(":");
    s.push(member);
    PathBuf::from(s)
}

// ---------------------------------------------------------------------------------------------
// Archives
// ---------------------------------------------------------------------------------------------

/// Builds an `.npz` archive member by member, then writes it atomically.
///
/// Members are deflated into memory as they are added (the archive, not the raw arrays, is
/// held until [`NpzWriter::write`]).
pub struct NpzWriter {
    zip: zip::ZipWriter<Cursor<Vec<u8>>>,
    /// The first failure while adding, reported by `write` (adding cannot return errors).
    error: Option<String>,
}

impl NpzWriter {
    pub fn new() -> Self {
        NpzWriter { zip: zip::ZipWriter::new(Cursor::new(Vec::new())), error: None }
    }

    pub fn add<T: NpyElement>(&mut self, name: &str, array: &NpyArray<T>) {
        self.add_slice(name, &array.shape, &array.data);
    }

    /// Member `name` holding `data` in the given shape (C order).
    pub fn add_slice<T: NpyElement>(&mut self, name: &str, shape: &[usize], data: &[T]) {
        let bytes = crate::npy::encode_slice(shape, data);
        self.add_member(name, &bytes);
    }

    /// A CSR matrix as the members `<prefix>indices`, `<prefix>indptr`, `<prefix>shape` and
    /// `<prefix>data` (and `format` = b'csr' for the unprefixed one), in the order and with the
    /// index dtypes of `scipy.sparse.save_npz` (int32 while nnz and both dimensions fit, else
    /// int64). With an empty prefix the archive is a scipy sparse file; other members may
    /// follow (`scipy.sparse.load_npz` ignores them). The matrix is not validated here
    /// ([`CsrMatrix::validate`] is the caller's).
    pub fn add_csr(&mut self, prefix: &str, m: &CsrMatrix) {
        let name = |member: &str| format!("{prefix}{member}");
        let fits_i32 = [m.rows, m.cols, m.nnz()].iter().all(|&n| n <= i32::MAX as usize);
        if fits_i32 {
            let indices: Vec<i32> = m.indices.iter().map(|&c| c as i32).collect();
            self.add_slice(&name("indices"), &[m.nnz()], &indices);
            let indptr: Vec<i32> = m.indptr.iter().map(|&p| p as i32).collect();
            self.add_slice(&name("indptr"), &[m.rows + 1], &indptr);
        } else {
            let indices: Vec<i64> = m.indices.iter().map(|&c| i64::from(c)).collect();
            self.add_slice(&name("indices"), &[m.nnz()], &indices);
            let indptr: Vec<i64> = m.indptr.iter().map(|&p| p as i64).collect();
            self.add_slice(&name("indptr"), &[m.rows + 1], &indptr);
        }
        if prefix.is_empty() {
            self.add_bytes_scalar("format", b"csr");
        }
        self.add_slice(&name("shape"), &[2], &[m.rows as i64, m.cols as i64]);
        self.add_slice(&name("data"), &[m.nnz()], &m.data);
    }

    /// A 0-d fixed-width bytes array (`|S<n>`), as scipy stores `format`.
    pub fn add_bytes_scalar(&mut self, name: &str, value: &[u8]) {
        let header =
            NpyHeader { descr: format!("|S{}", value.len()), fortran_order: false, shape: vec![], stream_id: None };
        let mut bytes = header.encode();
        bytes.extend_from_slice(value);
        self.add_member(name, &bytes);
    }

    fn add_member(&mut self, name: &str, npy: &[u8]) {
        if self.error.is_some() {
            return;
        }
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            // Zip64 only where a member needs it, as Python's zipfile does.
            .large_file(npy.len() as u64 >= u32::MAX as u64);
        let result = self
            .zip
            .start_file(format!("{name}.npy"), options)
            .map_err(|e| e.to_string())
            .and_then(|()| self.zip.write_all(npy).map_err(|e| e.to_string()));
        if let Err(e) = result {
            self.error = Some(format!("member '{name}': {e}"));
        }
    }

    pub fn write(self, path: &Path) -> crate::Result<()> {
        if let Some(e) = self.error {
            return Err(FormatError::invalid(path, e));
        }
        let bytes = self.zip.finish().map_err(|e| FormatError::invalid(path, e.to_string()))?.into_inner();
        write_atomic(path, &bytes)
    }
}

impl Default for NpzWriter {
    fn default() -> Self {
        Self::new()
    }
}

/// Reads members of an `.npz` archive.
pub struct NpzReader {
    path: PathBuf,
    archive: zip::ZipArchive<BufReader<File>>,
}

impl NpzReader {
    pub fn open(path: &Path) -> crate::Result<Self> {
        let file = File::open(path).map_err(|e| FormatError::io(path, e))?;
        let archive = zip::ZipArchive::new(BufReader::new(file))
            .map_err(|e| FormatError::invalid(path, format!("not a valid .npz (zip) archive: {e}")))?;
        Ok(NpzReader { path: path.to_owned(), archive })
    }

    /// Member names without the `.npy` suffix.
    pub fn names(&self) -> Vec<String> {
        self.archive.file_names().map(|n| n.strip_suffix(".npy").unwrap_or(n).to_string()).collect()
    }

    /// Opens member `name`, giving its error name, its reader and its uncompressed size.
    fn member(&mut self, name: &str) -> crate::Result<(PathBuf, zip::read::ZipFile<'_, BufReader<File>>, u64)> {
        let err_name = member_name(&self.path, name);
        let names = self.names();
        match self.archive.by_name(&format!("{name}.npy")) {
            Ok(file) => {
                let size = file.size();
                // The uncompressed size is only what the archive claims, and readers allocate
                // by it: bound it by what the stored bytes can expand to (deflate's largest
                // ratio is 1032:1, RFC 1951 §3.2.5's longest match per shortest code).
                let compressed = file.compressed_size();
                let limit = match file.compression() {
                    zip::CompressionMethod::Stored => compressed,
                    _ => compressed.saturating_mul(1032).saturating_add(1024),
                };
                if size > limit {
                    return Err(FormatError::invalid(
                        err_name,
                        format!(
                            "the archive says this member is {size} bytes, but its {compressed} stored \
                             bytes cannot hold more than {limit}"
                        ),
                    ));
                }
                Ok((err_name, file, size))
            }
            Err(zip::result::ZipError::FileNotFound) => {
                Err(FormatError::invalid(&self.path, format!("no member '{name}' (members: {})", names.join(", "))))
            }
            Err(e) => Err(FormatError::invalid(err_name, e.to_string())),
        }
    }

    /// The header of member `name` (its dtype and shape), without reading its data.
    pub fn header(&mut self, name: &str) -> crate::Result<NpyHeader> {
        let (err_name, mut file, _) = self.member(name)?;
        Ok(NpyHeader::read_from(&err_name, &mut file)?.0)
    }

    pub fn get<T: NpyElement>(&mut self, name: &str) -> crate::Result<NpyArray<T>> {
        let (err_name, mut file, size) = self.member(name)?;
        read_array_from(&err_name, &mut file, Some(size))
    }

    /// A 0-d `|S<n>` member's bytes, trailing NULs removed as numpy does. A 0-d `<U<n>`
    /// (unicode) member is accepted too and returned as UTF-8.
    pub fn get_bytes_scalar(&mut self, name: &str) -> crate::Result<Vec<u8>> {
        let (err_name, mut file, _) = self.member(name)?;
        let (header, _) = NpyHeader::read_from(&err_name, &mut file)?;
        if !header.shape.is_empty() {
            return Err(FormatError::invalid(
                &err_name,
                format!("expected a 0-d string, found shape {:?}", header.shape),
            ));
        }
        let width = |prefix: &[&str]| {
            prefix.iter().find_map(|p| header.descr.strip_prefix(p)).and_then(|n| n.parse::<usize>().ok())
        };
        let (bytes, unicode) = if let Some(n) = width(&["|S", "S"]) {
            (n, false)
        } else if let Some(n) = width(&["<U", "|U", "U"]).and_then(|n| n.checked_mul(4)) {
            (n, true)
        } else {
            return Err(FormatError::mismatch(
                &err_name,
                format!("dtype: expected |S<n> bytes, found {}", header.descr),
            ));
        };
        let mut value = Vec::new();
        let got = (&mut file).take(bytes as u64).read_to_end(&mut value).map_err(|e| FormatError::io(&err_name, e))?;
        if got < bytes {
            return Err(FormatError::truncated(
                &err_name,
                format!("{} needs {bytes} bytes of data, found {got}", header.descr),
            ));
        }
        let mut value = if unicode {
            // UTF-32LE code points.
            let text: Option<String> =
                value.chunks_exact(4).map(|c| char::from_u32(u32::from_le_bytes(c.try_into().unwrap()))).collect();
            text.ok_or_else(|| FormatError::invalid(&err_name, "not valid UTF-32"))?.into_bytes()
        } else {
            value
        };
        while value.last() == Some(&0) {
            value.pop();
        }
        Ok(value)
    }

    /// The CSR matrix stored by [`NpzWriter::add_csr`] under `prefix` (or by
    /// `scipy.sparse.save_npz`, prefix empty).
    ///
    /// Accepts int32 or int64 `indices`/`indptr` and float32 or float64 `data`; refuses another
    /// sparse format (`csc`, `coo`, ...), a broken structure (see [`CsrMatrix::validate`]) and
    /// non-finite values. Errors name the archive and the member.
    pub fn csr(&mut self, prefix: &str) -> crate::Result<CsrMatrix> {
        let path = self.path.clone();
        let name = |member: &str| format!("{prefix}{member}");
        let member = |m: &str| member_name(&path, &name(m));
        if prefix.is_empty() {
            let format = self.get_bytes_scalar("format")?;
            if format != b"csr" {
                return Err(FormatError::mismatch(
                    &path,
                    format!("sparse format '{}': relume reads csr only", String::from_utf8_lossy(&format)),
                ));
            }
        }
        let shape = self.get_integers(&name("shape"))?;
        let &[rows, cols] = shape.data.as_slice() else {
            return Err(FormatError::invalid(
                member("shape"),
                format!("expected 2 dimensions, found {:?}", shape.data),
            ));
        };
        let (Ok(rows), Ok(cols)) = (usize::try_from(rows), usize::try_from(cols)) else {
            return Err(FormatError::invalid(member("shape"), format!("negative dimension in ({rows}, {cols})")));
        };
        let one_d = |m: &str, shape: &[usize]| {
            if shape.len() == 1 {
                Ok(())
            } else {
                Err(FormatError::invalid(member(m), format!("expected a 1-D array, found shape {shape:?}")))
            }
        };
        let indptr = self.get_integers(&name("indptr"))?;
        one_d("indptr", &indptr.shape)?;
        let indptr = indptr
            .data
            .into_iter()
            .map(|p| {
                usize::try_from(p).map_err(|_| FormatError::invalid(member("indptr"), format!("negative offset {p}")))
            })
            .collect::<crate::Result<Vec<_>>>()?;
        let indices = self.get_integers(&name("indices"))?;
        one_d("indices", &indices.shape)?;
        let indices = indices
            .data
            .into_iter()
            .map(|c| {
                u32::try_from(c)
                    .map_err(|_| FormatError::invalid(member("indices"), format!("column index {c} out of range")))
            })
            .collect::<crate::Result<Vec<_>>>()?;
        let data = self.get_floats(&name("data"))?;
        one_d("data", &data.shape)?;
        if let Some(i) = data.data.iter().position(|v| !v.is_finite()) {
            return Err(FormatError::non_finite(member("data"), format!("stored value {i} is {}", data.data[i])));
        }
        let m = CsrMatrix { rows, cols, indptr, indices, data: data.data };
        m.validate(&path)?;
        Ok(m)
    }

    /// An integer member as `i64`, whether stored as int32 or int64.
    pub(crate) fn get_integers(&mut self, name: &str) -> crate::Result<NpyArray<i64>> {
        match self.header(name)?.descr.as_str() {
            "<i4" => {
                let a = self.get::<i32>(name)?;
                Ok(NpyArray { shape: a.shape, data: a.data.into_iter().map(i64::from).collect() })
            }
            _ => self.get::<i64>(name),
        }
    }

    /// A float member as `f32`, whether stored as float32 or float64.
    pub(crate) fn get_floats(&mut self, name: &str) -> crate::Result<NpyArray<f32>> {
        match self.header(name)?.descr.as_str() {
            "<f8" => {
                let a = self.get::<f64>(name)?;
                Ok(NpyArray { shape: a.shape, data: a.data.into_iter().map(|v| v as f32).collect() })
            }
            _ => self.get::<f32>(name),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// CSR
// ---------------------------------------------------------------------------------------------

/// Writes a CSR matrix in scipy's `save_npz` layout (compressed), atomically.
pub fn write_csr(path: &Path, m: &CsrMatrix) -> crate::Result<()> {
    m.validate(path)?;
    let mut npz = NpzWriter::new();
    npz.add_csr("", m);
    npz.write(path)
}

/// Reads a CSR matrix written by relume or by `scipy.sparse.save_npz` ([`NpzReader::csr`]).
pub fn read_csr(path: &Path) -> crate::Result<CsrMatrix> {
    NpzReader::open(path)?.csr("")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [[1, 0, 2], [0, 0, 0], [0, 3, 0], [4, 5, 6]]
    fn example() -> CsrMatrix {
        CsrMatrix {
            rows: 4,
            cols: 3,
            indptr: vec![0, 2, 2, 3, 6],
            indices: vec![0, 2, 1, 0, 1, 2],
            data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        }
    }

    fn invalid(m: &CsrMatrix) -> String {
        match m.validate(Path::new("m.npz")) {
            Err(e @ FormatError::Invalid { .. }) => e.to_string(),
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn validate_accepts_a_good_matrix_and_an_empty_one() {
        example().validate(Path::new("m.npz")).unwrap();
        let empty = CsrMatrix { rows: 0, cols: 5, indptr: vec![0], indices: vec![], data: vec![] };
        empty.validate(Path::new("m.npz")).unwrap();
    }

    #[test]
    fn validate_rejects_broken_structure() {
        let mut m = example();
        m.indptr = vec![0, 2, 1, 3, 6];
        assert!(invalid(&m).contains("decreases at row 1"));

        let mut m = example();
        m.indices[0] = 2;
        m.indices[1] = 0;
        assert!(invalid(&m).contains("not strictly increasing"));

        let mut m = example();
        m.indices[1] = 0; // a duplicate column
        assert!(invalid(&m).contains("not strictly increasing"));

        let mut m = example();
        m.indices[5] = 3;
        assert!(invalid(&m).contains("column 3"));

        let mut m = example();
        m.indptr[0] = 1;
        assert!(invalid(&m).contains("starts at 1"));

        let mut m = example();
        m.indptr[4] = 5;
        assert!(invalid(&m).contains("ends at 5"));

        let mut m = example();
        m.indptr.pop();
        assert!(invalid(&m).contains("indptr has 4 entries"));

        let mut m = example();
        m.data.pop();
        assert!(invalid(&m).contains("6 indices but 5 values"));
    }

    #[test]
    fn csr_round_trip_in_scipy_layout() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npz");
        write_csr(&path, &example()).unwrap();
        assert_eq!(read_csr(&path).unwrap(), example());

        // The members and dtypes that scipy.sparse.save_npz writes.
        let mut npz = NpzReader::open(&path).unwrap();
        assert_eq!(npz.names(), ["indices", "indptr", "format", "shape", "data"]);
        assert_eq!(npz.header("indices").unwrap().descr, "<i4");
        assert_eq!(npz.header("indptr").unwrap().descr, "<i4");
        let format = npz.header("format").unwrap();
        assert_eq!((format.descr.as_str(), format.shape.as_slice()), ("|S3", &[][..]));
        assert_eq!(npz.get_bytes_scalar("format").unwrap(), b"csr");
        assert_eq!(npz.get::<i64>("shape").unwrap(), NpyArray { shape: vec![2], data: vec![4, 3] });
        assert_eq!(npz.header("data").unwrap().descr, "<f4");
        let file = File::open(&path).unwrap();
        let mut zip = zip::ZipArchive::new(file).unwrap();
        assert_eq!(zip.by_name("data.npy").unwrap().compression(), zip::CompressionMethod::Deflated);
    }

    #[test]
    fn prefixed_csr_members_sit_beside_a_scipy_matrix() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("two.npz");
        let mut second = example();
        second.data.iter_mut().for_each(|v| *v *= -2.0);
        let mut npz = NpzWriter::new();
        npz.add_csr("", &example());
        npz.add_csr("k_", &second);
        npz.add_slice("extra", &[2], &[1.5f64, 2.5]);
        npz.write(&path).unwrap();
        let mut r = NpzReader::open(&path).unwrap();
        assert_eq!(
            r.names(),
            ["indices", "indptr", "format", "shape", "data", "k_indices", "k_indptr", "k_shape", "k_data", "extra"]
        );
        assert_eq!(r.csr("").unwrap(), example());
        assert_eq!(r.csr("k_").unwrap(), second);
        // The unprefixed matrix is what scipy (and read_csr) reads.
        assert_eq!(read_csr(&path).unwrap(), example());
        let err = r.csr("missing_").unwrap_err();
        assert!(err.to_string().contains("missing_shape"), "{err}");
    }

    /// Writes an archive the way numpy could: any member dtypes, stored (uncompressed).
    fn write_stored(path: &Path, members: &[(&str, Vec<u8>)]) {
        let mut zip = zip::ZipWriter::new(File::create(path).unwrap());
        let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        for (name, bytes) in members {
            zip.start_file(format!("{name}.npy"), options).unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.finish().unwrap();
    }

    fn bytes_scalar(descr: &str, value: &[u8]) -> Vec<u8> {
        let mut b = NpyHeader { descr: descr.into(), fortran_order: false, shape: vec![], stream_id: None }.encode();
        b.extend_from_slice(value);
        b
    }

    fn arr<T: NpyElement>(data: Vec<T>) -> Vec<u8> {
        crate::npy::encode_array(&NpyArray { shape: vec![data.len()], data })
    }

    #[test]
    fn reads_int64_indices_float64_data_stored_members() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npz");
        let m = example();
        write_stored(
            &path,
            &[
                ("data", arr(m.data.iter().map(|&v| v as f64).collect::<Vec<f64>>())),
                ("format", bytes_scalar("|S3", b"csr")),
                ("indices", arr(m.indices.iter().map(|&v| v as i64).collect::<Vec<i64>>())),
                ("indptr", arr(m.indptr.iter().map(|&v| v as i64).collect::<Vec<i64>>())),
                ("shape", arr(vec![4i64, 3])),
            ],
        );
        assert_eq!(read_csr(&path).unwrap(), m);
    }

    #[test]
    fn rejects_another_sparse_format_and_broken_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npz");
        let m = example();
        let members = |format: &[u8], indptr: Vec<i32>| {
            vec![
                ("indices", arr(m.indices.iter().map(|&v| v as i32).collect::<Vec<i32>>())),
                ("indptr", arr(indptr)),
                ("format", bytes_scalar("|S3", format)),
                ("shape", arr(vec![4i64, 3])),
                ("data", arr(m.data.clone())),
            ]
        };
        write_stored(&path, &members(b"csc", vec![0, 2, 2, 3, 6]));
        let err = read_csr(&path).unwrap_err();
        assert!(matches!(err, FormatError::Mismatch { .. }) && err.to_string().contains("csc"), "{err}");

        write_stored(&path, &members(b"csr", vec![0, 2, 2, 7, 6]));
        assert!(matches!(read_csr(&path), Err(FormatError::Invalid { .. })));

        std::fs::write(&path, b"PK\x03\x04 not really a zip").unwrap();
        let err = read_csr(&path).unwrap_err();
        assert!(matches!(err, FormatError::Invalid { .. }) && err.to_string().contains("m.npz"), "{err}");
    }

    #[test]
    fn missing_member_and_wrong_dtype_name_the_member() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.npz");
        let mut w = NpzWriter::new();
        w.add("x", &NpyArray { shape: vec![2, 2], data: vec![1.0f64, 2.0, 3.0, 4.0] });
        w.add("scalar", &NpyArray { shape: vec![], data: vec![7u8] });
        w.write(&path).unwrap();
        let mut r = NpzReader::open(&path).unwrap();
        assert_eq!(r.get::<f64>("x").unwrap().data, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(r.get::<u8>("scalar").unwrap(), NpyArray { shape: vec![], data: vec![7] });
        let err = r.get::<f32>("x").unwrap_err();
        assert!(err.to_string().contains("a.npz:x") && err.to_string().contains("<f8"), "{err}");
        let err = r.get::<f32>("y").unwrap_err();
        assert!(err.to_string().contains("no member 'y'"), "{err}");
    }

    /// An archive whose central directory claims a 4 GiB member (with an `.npy` header to
    /// match) is refused before anything is allocated by that claim.
    #[test]
    fn a_member_larger_than_its_stored_bytes_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.npz");
        let claimed: u32 = 0xFFFF_FFF0;
        let header = NpyHeader {
            descr: "<f4".into(),
            fortran_order: false,
            shape: vec![(claimed as usize - 128) / 4],
            stream_id: None,
        };
        let mut member = header.encode();
        assert_eq!(member.len(), 128);
        member.extend_from_slice(&[0; 16]);
        write_stored(&path, &[("data", member)]);
        let mut bytes = std::fs::read(&path).unwrap();
        let cd = bytes.windows(4).position(|w| w == b"PK\x01\x02").unwrap();
        bytes[cd + 24..cd + 28].copy_from_slice(&claimed.to_le_bytes());
        let local = bytes.windows(4).position(|w| w == b"PK\x03\x04").unwrap();
        bytes[local + 22..local + 26].copy_from_slice(&claimed.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        let err = NpzReader::open(&path).unwrap().get::<f32>("data").unwrap_err().to_string();
        assert!(err.contains("big.npz:data") && err.contains("cannot hold more than 144"), "{err}");
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

        /// Any matrix, built from a dense one, survives write_csr → read_csr.
        #[test]
        fn random_csr_round_trip(rows in 0usize..6, cols in 1usize..6, seed in proptest::prelude::any::<u64>()) {
            let mut m = CsrMatrix { rows, cols, indptr: vec![0], indices: vec![], data: vec![] };
            let mut state = seed | 1;
            for _ in 0..rows {
                for c in 0..cols {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    if state % 3 == 0 {
                        m.indices.push(c as u32);
                        m.data.push((state % 1000) as f32 / 7.0);
                    }
                }
                m.indptr.push(m.indices.len());
            }
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("r.npz");
            write_csr(&path, &m).unwrap();
            proptest::prop_assert_eq!(read_csr(&path).unwrap(), m);
        }
    }

    #[test]
    fn non_finite_data_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npz");
        let mut m = example();
        m.data[2] = f32::NAN;
        write_csr(&path, &m).unwrap();
        assert!(matches!(read_csr(&path), Err(FormatError::NonFinite { .. })));
    }
}
