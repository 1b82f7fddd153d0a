//! NumPy `.npy` (format versions 1.0–3.0): little-endian, C order.
//!
//! Transport matrices are float32 rows × columns and are streamed by row chunks: the header
//! carries the full shape, then the rows follow in order, so neither side holds the whole
//! matrix. `-` reads stdin / writes stdout. Readers reject, with the file named: a truncated
//! file, a dtype other than the one asked for, Fortran order, a shape of the wrong rank.
//!
//! The layout (NumPy Enhancement Proposal 1, "A simple file format for NumPy arrays", and
//! `numpy/lib/format.py`): the magic `\x93NUMPY`, a major and minor version byte, the header
//! length (little-endian u16 for 1.0, u32 for 2.0 and 3.0), then the header — a Python dict
//! literal `{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }` padded with spaces
//! and ended by `\n` so that the data starts at a multiple of 64 bytes — then the raw data.
//! Versions 1.0 and 2.0 encode the header in latin-1, 3.0 in UTF-8. We write 1.0 unless the
//! header does not fit a u16 length, then 2.0, exactly as `numpy.save` does.
//!
//! Data moves in chunks of about a megabyte, converted in bulk (the element loops below
//! compile to vectorised byte moves), so streaming costs no per-element syscall.

use crate::atomic::{is_stdio, AtomicFile};
use crate::stream::{StreamId, HEADER_MARK};
use crate::FormatError;
use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// Data starts at a multiple of this (numpy's `ARRAY_ALIGN`).
const ARRAY_ALIGN: usize = 64;
/// Bytes converted per chunk while streaming.
const CHUNK_BYTES: usize = 1 << 20;

// ---------------------------------------------------------------------------------------------
// Element types
// ---------------------------------------------------------------------------------------------

/// Element types relume reads and writes in `.npy`.
pub trait NpyElement: Copy + Default + Send + Sync + 'static {
    /// The numpy `descr`, e.g. `<f4`.
    const DESCR: &'static str;
    const SIZE: usize;
    fn from_le(bytes: &[u8]) -> Self;
    fn write_le(self, out: &mut Vec<u8>);
    /// Bulk decode: `bytes.len() == out.len() * SIZE`.
    fn decode_le_slice(bytes: &[u8], out: &mut [Self]) {
        for (o, b) in out.iter_mut().zip(bytes.chunks_exact(Self::SIZE)) {
            *o = Self::from_le(b);
        }
    }
    /// Bulk encode: appends `values.len() * SIZE` bytes to `out`.
    fn encode_le_slice(values: &[Self], out: &mut Vec<u8>) {
        out.reserve(values.len() * Self::SIZE);
        for &v in values {
            v.write_le(out);
        }
    }
}

macro_rules! npy_element {
    ($t:ty, $descr:literal) => {
        impl NpyElement for $t {
            const DESCR: &'static str = $descr;
            const SIZE: usize = std::mem::size_of::<$t>();
            fn from_le(bytes: &[u8]) -> Self {
                <$t>::from_le_bytes(bytes.try_into().expect("one element's bytes"))
            }
            fn write_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn decode_le_slice(bytes: &[u8], out: &mut [Self]) {
                assert_eq!(bytes.len(), out.len() * Self::SIZE);
                for (o, b) in out.iter_mut().zip(bytes.chunks_exact(Self::SIZE)) {
                    *o = <$t>::from_le_bytes(b.try_into().unwrap());
                }
            }
            fn encode_le_slice(values: &[Self], out: &mut Vec<u8>) {
                let start = out.len();
                out.resize(start + values.len() * Self::SIZE, 0);
                for (b, v) in out[start..].chunks_exact_mut(Self::SIZE).zip(values) {
                    b.copy_from_slice(&v.to_le_bytes());
                }
            }
        }
    };
}

npy_element!(f32, "<f4");
npy_element!(f64, "<f8");
npy_element!(i32, "<i4");
npy_element!(i64, "<i8");
npy_element!(u32, "<u4");
npy_element!(u8, "|u1");
// The packed wavelet layout (formats::sparse::PackedCsr): u16 column indices, i8 levels.
npy_element!(u16, "<u2");
npy_element!(i8, "|i1");

/// `true` if a file's `descr` stores elements of type `T`. One-byte types have no byte order,
/// so `|u1`, `<u1` and `=u1` are the same.
fn descr_matches<T: NpyElement>(descr: &str) -> bool {
    if descr == T::DESCR {
        return true;
    }
    T::SIZE == 1 && descr.len() == 3 && descr.starts_with(['|', '<', '=']) && descr[1..] == T::DESCR[1..]
}

/// `<f4` → `<f4 (float32)`, for error messages.
fn describe_descr(descr: &str) -> String {
    let mut chars = descr.chars();
    let order = chars.next();
    let kind = match chars.next() {
        Some('f') => "float",
        Some('i') => "int",
        Some('u') => "uint",
        Some('c') => "complex",
        Some('b') => "bool",
        Some('S') => return format!("{descr} (bytes)"),
        Some('U') => return format!("{descr} (unicode string)"),
        _ => return descr.to_string(),
    };
    let Ok(bytes) = chars.as_str().parse::<usize>() else { return descr.to_string() };
    let Some(bits) = bytes.checked_mul(8) else { return descr.to_string() };
    let endian = if order == Some('>') && bytes > 1 { ", big-endian" } else { "" };
    format!("{descr} ({kind}{bits}{endian})")
}

// ---------------------------------------------------------------------------------------------
// Arrays
// ---------------------------------------------------------------------------------------------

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
    /// [`DenseMatrix::zeros`] for a shape read from a file or asked for by a user: a product
    /// that overflows, or an allocation the system refuses, is an error, not an abort.
    pub fn try_zeros(rows: usize, cols: usize) -> crate::Result<Self> {
        let too_large = || FormatError::Parameter(format!("a {rows} × {cols} float32 matrix does not fit in memory"));
        let len = rows.checked_mul(cols).filter(|n| n.checked_mul(f32::SIZE).is_some()).ok_or_else(too_large)?;
        let mut data = Vec::new();
        data.try_reserve_exact(len).map_err(|_| too_large())?;
        data.resize(len, 0.0);
        Ok(DenseMatrix { rows, cols, data })
    }
    pub fn row(&self, r: usize) -> &[f32] {
        &self.data[r * self.cols..(r + 1) * self.cols]
    }
    pub fn row_mut(&mut self, r: usize) -> &mut [f32] {
        &mut self.data[r * self.cols..(r + 1) * self.cols]
    }
}

// ---------------------------------------------------------------------------------------------
// Header
// ---------------------------------------------------------------------------------------------

/// The header of a `.npy` file: what its data holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NpyHeader {
    /// The numpy dtype string, e.g. `<f4`, `|S3`.
    pub descr: String,
    pub fortran_order: bool,
    pub shape: Vec<usize>,
    /// The id of a streamed output ([`crate::stream`]), carried in a comment after the dict:
    /// `{...} # relume-stream <id>`. `None` for files (their headers are numpy's own bytes).
    pub stream_id: Option<StreamId>,
}

impl NpyHeader {
    /// A C-order header for elements of type `T`.
    pub fn for_element<T: NpyElement>(shape: &[usize]) -> Self {
        NpyHeader { descr: T::DESCR.to_string(), fortran_order: false, shape: shape.to_vec(), stream_id: None }
    }

    /// Number of elements (1 for a 0-d array), `None` on overflow.
    pub fn element_count(&self) -> Option<usize> {
        self.shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d))
    }

    /// Reads the magic, version and header from `reader`; returns the header and the number
    /// of bytes it took (the data follows at that offset). `name` is used in errors.
    pub fn read_from(name: &Path, reader: &mut dyn Read) -> crate::Result<(Self, usize)> {
        let io = |e| FormatError::io(name, e);
        let mut preamble = [0u8; 8];
        let got = read_full(reader, &mut preamble).map_err(io)?;
        if got == 0 {
            // A pipe whose writer failed before its first byte (or an empty file).
            let hint = if is_stdio(name) {
                ": nothing arrived on stdin (did the command writing to the pipe fail?)"
            } else {
                ""
            };
            return Err(FormatError::truncated(name, format!("empty, no .npy header (0 bytes){hint}")));
        }
        if got < preamble.len() && !preamble[..got].iter().zip(MAGIC).any(|(a, b)| a != b) {
            return Err(FormatError::truncated(
                name,
                format!("{got} bytes, shorter than the {}-byte .npy preamble", preamble.len()),
            ));
        }
        if &preamble[..6] != MAGIC {
            return Err(FormatError::invalid(
                name,
                format!(
                    "not a .npy file: the first bytes are {:02x?}, expected the magic \\x93NUMPY",
                    &preamble[..got.min(6)]
                ),
            ));
        }
        let (major, minor) = (preamble[6], preamble[7]);
        let length_bytes = match (major, minor) {
            (1, 0) => 2,
            (2, 0) | (3, 0) => 4,
            _ => {
                return Err(FormatError::invalid(
                    name,
                    format!(".npy format version {major}.{minor} is not supported (1.0, 2.0, 3.0 are)"),
                ))
            }
        };
        let mut len = [0u8; 4];
        if read_full(reader, &mut len[..length_bytes]).map_err(io)? < length_bytes {
            return Err(FormatError::truncated(name, "the file ends inside the .npy header length"));
        }
        let header_len = u32::from_le_bytes(len) as usize;
        // Grown as bytes arrive, so a corrupt length cannot allocate gigabytes.
        let mut text = Vec::new();
        let got = (&mut *reader).take(header_len as u64).read_to_end(&mut text).map_err(io)?;
        if got < header_len {
            return Err(FormatError::truncated(
                name,
                format!("the .npy header says it is {header_len} bytes long, the file has {got}"),
            ));
        }
        // Versions 1.0 and 2.0 are latin-1 (each byte is one code point), 3.0 is UTF-8.
        let text: String = if major == 3 {
            String::from_utf8(text).map_err(|_| FormatError::invalid(name, "the .npy 3.0 header is not UTF-8"))?
        } else {
            text.iter().map(|&b| b as char).collect()
        };
        let header = parse_header_dict(&text).map_err(|why| {
            FormatError::invalid(name, format!("unparseable .npy header {:?}: {why}", text.trim_end()))
        })?;
        Ok((header, 8 + length_bytes + header_len))
    }

    /// The preamble and padded header, ready to be followed by the data.
    pub fn encode(&self) -> Vec<u8> {
        let shape = match self.shape.as_slice() {
            [] => "()".to_string(),
            [n] => format!("({n},)"),
            dims => format!("({})", dims.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
        };
        let order = if self.fortran_order { "True" } else { "False" };
        let mut dict = format!("{{'descr': '{}', 'fortran_order': {order}, 'shape': {shape}, }}", self.descr);
        if let Some(id) = self.stream_id {
            // A Python comment: `ast.literal_eval`, numpy's header parser, skips it.
            dict.push_str(&format!(" # {HEADER_MARK} {id}"));
        }
        // Preamble (magic, version, length) + dict + padding + '\n' is a multiple of 64.
        let padded_len = |length_bytes: usize| {
            let unpadded = MAGIC.len() + 2 + length_bytes + dict.len() + 1;
            unpadded.next_multiple_of(ARRAY_ALIGN) - (MAGIC.len() + 2 + length_bytes)
        };
        let (version, length_bytes) = if padded_len(2) <= u16::MAX as usize { (1u8, 2) } else { (2u8, 4) };
        let header_len = padded_len(length_bytes);
        let mut out = Vec::with_capacity(MAGIC.len() + 2 + length_bytes + header_len);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&[version, 0]);
        out.extend_from_slice(&(header_len as u32).to_le_bytes()[..length_bytes]);
        out.extend_from_slice(dict.as_bytes());
        out.resize(out.len() + header_len - dict.len() - 1, b' ');
        out.push(b'\n');
        out
    }

    /// Checks that the data is C-order elements of type `T`.
    fn expect_element<T: NpyElement>(&self, name: &Path) -> crate::Result<()> {
        if !descr_matches::<T>(&self.descr) {
            return Err(FormatError::mismatch(
                name,
                format!("dtype: expected {}, found {}", describe_descr(T::DESCR), describe_descr(&self.descr)),
            ));
        }
        // With at most one axis, Fortran and C order are the same bytes.
        if self.fortran_order && self.shape.len() > 1 {
            return Err(FormatError::invalid(
                name,
                format!("array of shape {:?} is in Fortran order; relume reads C order only", self.shape),
            ));
        }
        Ok(())
    }

    /// Bytes of data the header promises.
    fn data_bytes(&self, name: &Path, element_size: usize) -> crate::Result<u64> {
        self.element_count()
            .and_then(|n| n.checked_mul(element_size))
            .map(|b| b as u64)
            .ok_or_else(|| FormatError::invalid(name, format!("shape {:?} is too large", self.shape)))
    }
}

/// A Python literal, as much of the grammar as `.npy` headers use.
#[derive(Debug)]
enum Literal {
    Str(String),
    Bool(bool),
    Int(i128),
    None,
    Seq(Vec<Literal>),
    Dict(Vec<(Literal, Literal)>),
}

struct LiteralParser<'a> {
    rest: std::iter::Peekable<std::str::Chars<'a>>,
    /// Open brackets around the current value: a header of nested brackets (the length field
    /// allows 4 GB of them) must be refused, not overflow the stack.
    depth: usize,
}

/// Nesting that no `.npy` header needs (the dict holds a tuple of integers).
const MAX_LITERAL_DEPTH: usize = 16;

impl LiteralParser<'_> {
    fn skip_space(&mut self) {
        while self.rest.next_if(|c| c.is_whitespace()).is_some() {}
    }
    fn eat(&mut self, c: char) -> bool {
        self.skip_space();
        self.rest.next_if_eq(&c).is_some()
    }
    fn value(&mut self) -> Result<Literal, String> {
        self.depth += 1;
        let value = if self.depth > MAX_LITERAL_DEPTH {
            Err(format!("nested deeper than {MAX_LITERAL_DEPTH} levels"))
        } else {
            self.value_at_depth()
        };
        self.depth -= 1;
        value
    }
    fn value_at_depth(&mut self) -> Result<Literal, String> {
        self.skip_space();
        match self.rest.peek().copied() {
            Some(q @ ('\'' | '"')) => {
                self.rest.next();
                let mut s = String::new();
                loop {
                    match self.rest.next() {
                        None => return Err("unterminated string".into()),
                        Some('\\') => s.push(self.rest.next().ok_or("unterminated string")?),
                        Some(c) if c == q => return Ok(Literal::Str(s)),
                        Some(c) => s.push(c),
                    }
                }
            }
            Some(open @ ('(' | '[')) => {
                self.rest.next();
                let close = if open == '(' { ')' } else { ']' };
                let mut items = Vec::new();
                loop {
                    if self.eat(close) {
                        return Ok(Literal::Seq(items));
                    }
                    items.push(self.value()?);
                    if !self.eat(',') {
                        return if self.eat(close) {
                            Ok(Literal::Seq(items))
                        } else {
                            Err(format!("expected ',' or '{close}'"))
                        };
                    }
                }
            }
            Some('{') => {
                self.rest.next();
                let mut entries = Vec::new();
                loop {
                    if self.eat('}') {
                        return Ok(Literal::Dict(entries));
                    }
                    let key = self.value()?;
                    if !self.eat(':') {
                        return Err("expected ':' after a key".into());
                    }
                    entries.push((key, self.value()?));
                    if !self.eat(',') {
                        return if self.eat('}') {
                            Ok(Literal::Dict(entries))
                        } else {
                            Err("expected ',' or '}'".into())
                        };
                    }
                }
            }
            Some(c) if c.is_ascii_digit() || c == '-' => {
                let mut digits = String::new();
                while let Some(c) = self.rest.next_if(|c| c.is_ascii_digit() || *c == '-') {
                    digits.push(c);
                }
                // Python 2 wrote long integers as `3L`.
                self.rest.next_if(|c| *c == 'L' || *c == 'l');
                digits.parse().map(Literal::Int).map_err(|_| format!("bad integer '{digits}'"))
            }
            Some(c) if c.is_alphabetic() => {
                let mut word = String::new();
                while let Some(c) = self.rest.next_if(|c| c.is_alphanumeric() || *c == '_') {
                    word.push(c);
                }
                match word.as_str() {
                    "True" => Ok(Literal::Bool(true)),
                    "False" => Ok(Literal::Bool(false)),
                    "None" => Ok(Literal::None),
                    _ => Err(format!("unexpected name '{word}'")),
                }
            }
            Some(c) => Err(format!("unexpected '{c}'")),
            None => Err("unexpected end".into()),
        }
    }
}

/// Parses the header dict; requires exactly the keys `descr`, `fortran_order`, `shape`. A
/// Python comment may follow the dict on its line (numpy's parser skips it); ours carries a
/// stream id.
fn parse_header_dict(text: &str) -> Result<NpyHeader, String> {
    let mut parser = LiteralParser { rest: text.chars().peekable(), depth: 0 };
    let Literal::Dict(entries) = parser.value()? else { return Err("not a dict".into()) };
    while parser.rest.next_if(|c| *c == ' ' || *c == '\t').is_some() {}
    let mut stream_id = None;
    if parser.rest.next_if_eq(&'#').is_some() {
        let comment: String = std::iter::from_fn(|| parser.rest.next_if(|c| *c != '\n')).collect();
        stream_id = stream_id_of_comment(&comment)?;
    }
    parser.skip_space();
    if parser.rest.peek().is_some() {
        return Err("text after the dict".into());
    }
    let (mut descr, mut fortran_order, mut shape) = (None, None, None);
    for (key, value) in entries {
        let Literal::Str(key) = key else { return Err("a key is not a string".into()) };
        match (key.as_str(), value) {
            ("descr", Literal::Str(s)) => descr = Some(s),
            ("descr", Literal::Seq(_)) => return Err("structured dtypes are not supported".into()),
            ("fortran_order", Literal::Bool(b)) => fortran_order = Some(b),
            ("shape", Literal::Seq(dims)) => {
                let dims = dims
                    .into_iter()
                    .map(|d| match d {
                        Literal::Int(n) => usize::try_from(n).map_err(|_| format!("bad dimension {n}")),
                        other => Err(format!("bad dimension {other:?}")),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                shape = Some(dims);
            }
            (k @ ("descr" | "fortran_order" | "shape"), v) => return Err(format!("bad value {v:?} for '{k}'")),
            (k, _) => return Err(format!("unexpected key '{k}'")),
        }
    }
    match (descr, fortran_order, shape) {
        (Some(descr), Some(fortran_order), Some(shape)) => Ok(NpyHeader { descr, fortran_order, shape, stream_id }),
        _ => Err("missing one of the keys 'descr', 'fortran_order', 'shape'".into()),
    }
}

/// The stream id of a header comment ` relume-stream <id>` (the text after `#`); other
/// comments carry none.
fn stream_id_of_comment(comment: &str) -> Result<Option<StreamId>, String> {
    let mut words = comment.split_whitespace();
    if words.next() != Some(HEADER_MARK) {
        return Ok(None);
    }
    match (words.next(), words.next()) {
        (Some(id), None) => id.parse().map(Some),
        _ => Err(format!("the comment '#{}' is not '# {HEADER_MARK} <32 hex digits>'", comment.trim_end())),
    }
}

// ---------------------------------------------------------------------------------------------
// Reading and writing data
// ---------------------------------------------------------------------------------------------

/// Reads until `buf` is full or the input ends; returns the bytes read.
fn read_full(reader: &mut dyn Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match reader.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Fills `out` from `reader` in bulk chunks; returns the bytes read (less than
/// `out.len() * SIZE` only if the input ended).
fn read_elements<T: NpyElement>(reader: &mut dyn Read, out: &mut [T], scratch: &mut Vec<u8>) -> std::io::Result<usize> {
    let per_chunk = (CHUNK_BYTES / T::SIZE).max(1);
    let mut total = 0;
    for chunk in out.chunks_mut(per_chunk) {
        scratch.resize(chunk.len() * T::SIZE, 0);
        let got = read_full(reader, scratch)?;
        let whole = got / T::SIZE;
        T::decode_le_slice(&scratch[..whole * T::SIZE], &mut chunk[..whole]);
        total += got;
        if got < scratch.len() {
            break;
        }
    }
    Ok(total)
}

/// Writes elements in bulk chunks.
fn write_elements<T: NpyElement>(w: &mut dyn Write, data: &[T], scratch: &mut Vec<u8>) -> std::io::Result<()> {
    for chunk in data.chunks((CHUNK_BYTES / T::SIZE).max(1)) {
        scratch.clear();
        T::encode_le_slice(chunk, scratch);
        w.write_all(scratch)?;
    }
    Ok(())
}

/// `true` if the input has no more bytes.
fn at_end(reader: &mut dyn Read) -> std::io::Result<bool> {
    Ok(read_full(reader, &mut [0u8; 1])? == 0)
}

/// An opened input: a buffered file or stdin, with the file's length when known.
fn open_input(path: &Path) -> crate::Result<(Box<dyn Read + Send>, Option<u64>)> {
    if is_stdio(path) {
        return Ok((Box::new(BufReader::with_capacity(CHUNK_BYTES, std::io::stdin())), None));
    }
    let file = File::open(path).map_err(|e| FormatError::io(path, e))?;
    let meta = file.metadata().map_err(|e| FormatError::io(path, e))?;
    let len = meta.is_file().then_some(meta.len());
    Ok((Box::new(BufReader::with_capacity(CHUNK_BYTES, file)), len))
}

/// Checks a known input length against what the header promises, before any data is read,
/// so that a truncated multi-gigabyte file fails at once and allocates nothing.
fn check_known_length(
    name: &Path,
    header: &NpyHeader,
    data_bytes: u64,
    available: u64,
    element_size: usize,
) -> crate::Result<()> {
    if available < data_bytes {
        let count = header.element_count().unwrap_or(0);
        return Err(FormatError::truncated(
            name,
            format!(
                "shape {:?} needs {count} elements of {} = {data_bytes} bytes of data, found {available} bytes ({} elements)",
                header.shape,
                header.descr,
                available / element_size as u64
            ),
        ));
    }
    if available > data_bytes {
        return Err(FormatError::invalid(
            name,
            format!(
                "{} bytes follow the {data_bytes} bytes of data that shape {:?} holds",
                available - data_bytes,
                header.shape
            ),
        ));
    }
    Ok(())
}

/// Reads a whole array from an opened `.npy` stream. `total_len` is the stream's length when
/// known (a file, a zip member, a byte slice).
pub(crate) fn read_array_from<T: NpyElement>(
    name: &Path,
    reader: &mut dyn Read,
    total_len: Option<u64>,
) -> crate::Result<NpyArray<T>> {
    let (header, header_len) = NpyHeader::read_from(name, reader)?;
    header.expect_element::<T>(name)?;
    let data_bytes = header.data_bytes(name, T::SIZE)?;
    let count = (data_bytes / T::SIZE as u64) as usize;
    if let Some(total) = total_len {
        check_known_length(name, &header, data_bytes, total.saturating_sub(header_len as u64), T::SIZE)?;
    }
    // Of unknown length (stdin), grow as data arrives rather than trusting the header with
    // one allocation.
    let mut data: Vec<T> = Vec::with_capacity(if total_len.is_some() { count } else { count.min(CHUNK_BYTES) });
    let mut scratch = Vec::new();
    let io = |e| FormatError::io(name, e);
    let mut read_bytes = 0u64;
    while data.len() < count {
        let start = data.len();
        let n = (count - start).min((CHUNK_BYTES / T::SIZE).max(1) * 16);
        data.resize(start + n, T::default());
        let got = read_elements(reader, &mut data[start..], &mut scratch).map_err(io)?;
        read_bytes += got as u64;
        if got < n * T::SIZE {
            return Err(FormatError::truncated(
                name,
                format!(
                    "shape {:?} needs {count} elements of {} = {data_bytes} bytes of data, found {read_bytes} bytes",
                    header.shape, header.descr
                ),
            ));
        }
    }
    if total_len.is_none() && !at_end(reader).map_err(io)? {
        return Err(FormatError::invalid(
            name,
            format!("data continues after the {data_bytes} bytes that shape {:?} holds", header.shape),
        ));
    }
    Ok(NpyArray { shape: header.shape, data })
}

/// Writes header and data of a C-order array.
fn write_array_to<T: NpyElement>(w: &mut dyn Write, shape: &[usize], data: &[T]) -> std::io::Result<()> {
    w.write_all(&NpyHeader::for_element::<T>(shape).encode())?;
    write_elements(w, data, &mut Vec::new())
}

/// The shape's element count, or an error if `len` elements do not fill it.
fn check_shape(name: &Path, shape: &[usize], len: usize) -> crate::Result<()> {
    let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    if count != Some(len) {
        return Err(FormatError::Parameter(format!(
            "{}: shape {shape:?} does not hold the {len} elements given",
            name.display()
        )));
    }
    Ok(())
}

/// Reads a whole array of element type `T` (any rank).
pub fn read_array<T: NpyElement>(path: &Path) -> crate::Result<NpyArray<T>> {
    let (mut reader, len) = open_input(path)?;
    read_array_from(path, &mut reader, len)
}

/// Writes a whole array atomically.
pub fn write_array<T: NpyElement>(path: &Path, array: &NpyArray<T>) -> crate::Result<()> {
    check_shape(path, &array.shape, array.data.len())?;
    let mut out = AtomicFile::create(path)?;
    write_array_to(&mut out, &array.shape, &array.data).map_err(|e| FormatError::io(path, e))?;
    out.commit()
}

/// Encodes an array as `.npy` bytes (used inside `.npz`).
///
/// Panics if the shape does not hold `array.data.len()` elements.
pub fn encode_array<T: NpyElement>(array: &NpyArray<T>) -> Vec<u8> {
    encode_slice(&array.shape, &array.data)
}

/// Encodes `data` of shape `shape` as `.npy` bytes, without first collecting it into an
/// [`NpyArray`].
///
/// Panics if the shape does not hold `data.len()` elements.
pub fn encode_slice<T: NpyElement>(shape: &[usize], data: &[T]) -> Vec<u8> {
    if let Err(e) = check_shape(Path::new("array"), shape, data.len()) {
        panic!("{e}");
    }
    let mut out = Vec::with_capacity(128 + data.len() * T::SIZE);
    write_array_to(&mut out, shape, data).expect("writing to memory cannot fail");
    out
}

/// Decodes `.npy` bytes; `name` is used in error messages (e.g. `model.npz:indptr`).
pub fn decode_array<T: NpyElement>(name: &Path, mut bytes: &[u8]) -> crate::Result<NpyArray<T>> {
    let len = bytes.len() as u64;
    read_array_from(name, &mut bytes, Some(len))
}

/// Reads a whole 2-D float32 matrix.
pub fn read_matrix(path: &Path) -> crate::Result<DenseMatrix> {
    MatrixReader::open(path)?.into_matrix()
}

/// The rest of a matrix stream. A file's length was checked against its header, so its matrix
/// is allocated at once; a stream's header is all there is to go by, so its matrix grows as
/// rows arrive (a 128-byte header claiming 10¹⁸ rows must fail at the end of its data, not
/// abort on allocation).
fn read_whole_matrix(mut reader: MatrixReader) -> crate::Result<DenseMatrix> {
    let (rows, cols) = (reader.rows(), reader.cols());
    if !reader.check_end {
        let mut m = DenseMatrix::zeros(rows, cols);
        if !m.data.is_empty() {
            reader.read_rows(&mut m.data)?;
        }
        return Ok(m);
    }
    // Rows × columns fits in memory's address range (`data_bytes` checked it), but the data
    // may never come: grow in chunks, whatever the row width.
    let count = rows * cols;
    let step = (CHUNK_BYTES / f32::SIZE) * 16;
    let mut data: Vec<f32> = Vec::new();
    while data.len() < count {
        let start = data.len();
        let n = (count - start).min(step);
        data.resize(start + n, 0.0);
        let got = read_elements(&mut reader.reader, &mut data[start..], &mut reader.scratch)
            .map_err(|e| FormatError::io(&reader.name, e))?;
        if got < n * f32::SIZE {
            let found = (start * f32::SIZE + got) as u64;
            return Err(FormatError::truncated(
                &reader.name,
                format!(
                    "expected {rows} rows × {cols} columns of <f4 ({} bytes of data), found {found} bytes ({} whole rows)",
                    count as u64 * f32::SIZE as u64,
                    found / (cols * f32::SIZE) as u64
                ),
            ));
        }
    }
    reader.rows_read = rows;
    if !at_end(&mut reader.reader).map_err(|e| FormatError::io(&reader.name, e))? {
        return Err(FormatError::invalid(
            &reader.name,
            format!("data continues after the {rows} rows × {cols} columns the header declares"),
        ));
    }
    Ok(DenseMatrix { rows, cols, data })
}

/// Writes a whole 2-D float32 matrix atomically.
pub fn write_matrix(path: &Path, m: &DenseMatrix) -> crate::Result<()> {
    check_shape(path, &[m.rows, m.cols], m.data.len())?;
    let mut w = MatrixWriter::create(path, m.rows, m.cols)?;
    w.write_rows(&m.data)?;
    w.finish()
}

// ---------------------------------------------------------------------------------------------
// Streaming by rows
// ---------------------------------------------------------------------------------------------

/// Streams a 2-D float32 `.npy` by whole rows.
pub struct MatrixReader {
    name: PathBuf,
    reader: Box<dyn Read + Send>,
    rows: usize,
    cols: usize,
    rows_read: usize,
    /// The stream's data length is unknown (stdin), so its end is checked after the last row.
    check_end: bool,
    /// The id in the header of a streamed output ([`crate::stream`]).
    stream_id: Option<StreamId>,
    scratch: Vec<u8>,
}

impl MatrixReader {
    /// Opens a file or `-` (stdin) and reads the header.
    pub fn open(path: &Path) -> crate::Result<Self> {
        let (reader, len) = open_input(path)?;
        Self::start(path.to_owned(), reader, len)
    }

    /// Reads a `.npy` stream from any reader (a pipe, a socket, a test's bytes); `name` is
    /// used in errors.
    pub fn from_reader(name: impl Into<PathBuf>, reader: Box<dyn Read + Send>) -> crate::Result<Self> {
        Self::start(name.into(), Box::new(BufReader::with_capacity(CHUNK_BYTES, reader)), None)
    }

    fn start(name: PathBuf, mut reader: Box<dyn Read + Send>, total_len: Option<u64>) -> crate::Result<Self> {
        let (header, header_len) = NpyHeader::read_from(&name, &mut reader)?;
        header.expect_element::<f32>(&name)?;
        let &[rows, cols] = header.shape.as_slice() else {
            return Err(FormatError::invalid(
                &name,
                format!("expected a 2-D matrix (rows, columns), found shape {:?}", header.shape),
            ));
        };
        let data_bytes = header.data_bytes(&name, f32::SIZE)?;
        if let Some(total) = total_len {
            check_known_length(&name, &header, data_bytes, total.saturating_sub(header_len as u64), f32::SIZE)?;
        }
        Ok(MatrixReader {
            name,
            reader,
            rows,
            cols,
            rows_read: 0,
            check_end: total_len.is_none(),
            stream_id: header.stream_id,
            scratch: Vec::new(),
        })
    }

    /// The stream id of the header, if the matrix was streamed by a relume tool (`-o -`); the
    /// sidecar the reader takes must carry the same ([`crate::stream::check_belongs`]).
    pub fn stream_id(&self) -> Option<StreamId> {
        self.stream_id
    }

    /// Reads the remaining rows into one matrix (the whole matrix on a fresh reader).
    pub fn into_matrix(mut self) -> crate::Result<DenseMatrix> {
        if self.rows_read == 0 {
            return read_whole_matrix(self);
        }
        let mut m = DenseMatrix::zeros(self.rows - self.rows_read, self.cols);
        if !m.data.is_empty() {
            self.read_rows(&mut m.data)?;
        }
        Ok(m)
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
    pub fn cols(&self) -> usize {
        self.cols
    }
    /// The name errors use (the path, or `-`).
    pub fn name(&self) -> &Path {
        &self.name
    }

    /// Fills `buf` (a multiple of `cols` long) with the next rows; returns the number of rows
    /// read (0 at the end). Truncation is an error, not a short read.
    pub fn read_rows(&mut self, buf: &mut [f32]) -> crate::Result<usize> {
        let remaining = self.rows - self.rows_read;
        if self.cols == 0 {
            // No bytes to read: all the (empty) rows arrive at once.
            self.rows_read = self.rows;
            return Ok(remaining);
        }
        if buf.is_empty() || !buf.len().is_multiple_of(self.cols) {
            return Err(FormatError::Parameter(format!(
                "{}: a row buffer of {} values is not a positive multiple of the {} columns",
                self.name.display(),
                buf.len(),
                self.cols
            )));
        }
        let want = (buf.len() / self.cols).min(remaining);
        if want == 0 {
            return Ok(0);
        }
        let values = want * self.cols;
        let got = read_elements(&mut self.reader, &mut buf[..values], &mut self.scratch)
            .map_err(|e| FormatError::io(&self.name, e))?;
        if got < values * f32::SIZE {
            let row_bytes = self.cols * f32::SIZE;
            let found = self.rows_read as u64 * row_bytes as u64 + got as u64;
            return Err(FormatError::truncated(
                &self.name,
                format!(
                    "expected {} rows × {} columns of <f4 ({} bytes of data), found {found} bytes ({} whole rows)",
                    self.rows,
                    self.cols,
                    self.rows as u64 * row_bytes as u64,
                    self.rows_read + got / row_bytes
                ),
            ));
        }
        self.rows_read += want;
        if self.rows_read == self.rows
            && self.check_end
            && !at_end(&mut self.reader).map_err(|e| FormatError::io(&self.name, e))?
        {
            return Err(FormatError::invalid(
                &self.name,
                format!("data continues after the {} rows × {} columns the header declares", self.rows, self.cols),
            ));
        }
        Ok(want)
    }
}

/// Streams a 2-D float32 `.npy` by whole rows: header first (full shape), rows in order.
/// Written atomically for a file (nothing appears until [`MatrixWriter::finish`], which
/// checks that exactly `rows` rows were written); `-` writes stdout.
pub struct MatrixWriter {
    out: AtomicFile,
    rows: usize,
    cols: usize,
    rows_written: usize,
    scratch: Vec<u8>,
}

impl MatrixWriter {
    pub fn create(path: &Path, rows: usize, cols: usize) -> crate::Result<Self> {
        Self::create_with_id(path, rows, cols, None)
    }

    /// Like [`MatrixWriter::create`], the header carrying `stream_id` (for `-`: the id its
    /// producer wrote into the sidecar, see [`crate::stream`]).
    pub fn create_with_id(path: &Path, rows: usize, cols: usize, stream_id: Option<StreamId>) -> crate::Result<Self> {
        // A shape whose byte count wraps would write a header numpy cannot load: refused before
        // the file is created.
        if (rows as u64).checked_mul(cols as u64).and_then(|n| n.checked_mul(f32::SIZE as u64)).is_none() {
            return Err(FormatError::Parameter(format!(
                "{}: a {rows} × {cols} float32 matrix is more than 2^64 bytes",
                path.display()
            )));
        }
        let mut out = AtomicFile::create(path)?;
        let header = NpyHeader { stream_id, ..NpyHeader::for_element::<f32>(&[rows, cols]) };
        out.write_all(&header.encode()).map_err(|e| FormatError::io(path, e))?;
        Ok(MatrixWriter { out, rows, cols, rows_written: 0, scratch: Vec::new() })
    }

    /// Appends whole rows (`rows.len()` a multiple of `cols`).
    pub fn write_rows(&mut self, rows: &[f32]) -> crate::Result<()> {
        let name = self.out.path().display();
        if self.cols == 0 {
            return if rows.is_empty() {
                Ok(())
            } else {
                Err(FormatError::Parameter(format!("{name}: the matrix has no columns")))
            };
        }
        if !rows.len().is_multiple_of(self.cols) {
            return Err(FormatError::Parameter(format!(
                "{name}: {} values are not whole rows of {} columns",
                rows.len(),
                self.cols
            )));
        }
        let n = rows.len() / self.cols;
        if self.rows_written + n > self.rows {
            return Err(FormatError::Parameter(format!(
                "{name}: writing {n} more rows after {} exceeds the {} rows declared in the header",
                self.rows_written, self.rows
            )));
        }
        write_elements(&mut self.out, rows, &mut self.scratch).map_err(|e| FormatError::io(self.out.path(), e))?;
        self.rows_written += n;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows_written(&self) -> usize {
        self.rows_written
    }

    pub fn finish(self) -> crate::Result<()> {
        if self.cols > 0 && self.rows_written != self.rows {
            // Dropping `self.out` removes the temporary: no file appears.
            return Err(FormatError::mismatch(
                self.out.path(),
                format!("{} rows were written, the header declares {}", self.rows_written, self.rows),
            ));
        }
        self.out.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `--width 1000000000000000000` used to write a header whose byte count wrapped.
    #[test]
    fn shapes_beyond_64_bits_are_refused_before_the_file_exists() {
        let dir = std::env::temp_dir().join(format!("relume-npy-huge-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("T.npy");
        let err = MatrixWriter::create(&path, 3_000_000_000_000_000_000, 9).err().unwrap().to_string();
        assert!(err.contains("3000000000000000000 × 9"), "{err}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no file, no temp file");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn impossible_matrices_are_errors_not_aborts() {
        assert_eq!(DenseMatrix::try_zeros(2, 3).unwrap(), DenseMatrix::zeros(2, 3));
        for (rows, cols) in [(usize::MAX, 2), (1 << 40, 1 << 30)] {
            let err = DenseMatrix::try_zeros(rows, cols).unwrap_err().to_string();
            assert!(err.contains(&format!("{rows} × {cols}")), "{err}");
        }
    }

    /// Distinct, exactly representable values for every element type.
    fn ramp<T: NpyElement + TryFrom<u8>>(n: usize) -> Vec<T>
    where
        <T as TryFrom<u8>>::Error: std::fmt::Debug,
    {
        (0..n).map(|i| T::try_from((i * 37 % 251) as u8).unwrap()).collect()
    }

    fn round_trip_all_ranks<T: NpyElement + TryFrom<u8> + PartialEq + std::fmt::Debug>()
    where
        <T as TryFrom<u8>>::Error: std::fmt::Debug,
    {
        let dir = tempfile::tempdir().unwrap();
        for shape in [vec![], vec![0], vec![1], vec![5], vec![3, 4], vec![2, 0], vec![2, 3, 4], vec![1, 2, 1, 3]] {
            let n = shape.iter().product();
            let array = NpyArray { shape: shape.clone(), data: ramp::<T>(n) };
            let bytes = encode_array(&array);
            // Data starts at a multiple of 64 and the file is exactly header + data.
            let (header, header_len) = NpyHeader::read_from(Path::new("x"), &mut &bytes[..]).unwrap();
            assert_eq!(header_len % ARRAY_ALIGN, 0, "{shape:?}");
            assert_eq!(bytes.len(), header_len + n * T::SIZE);
            assert_eq!(header.descr, T::DESCR);
            assert_eq!(decode_array::<T>(Path::new("x"), &bytes).unwrap(), array);
            let path = dir.path().join("a.npy");
            write_array(&path, &array).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), bytes);
            assert_eq!(read_array::<T>(&path).unwrap(), array);
        }
    }

    #[test]
    fn round_trip_every_dtype_and_rank() {
        round_trip_all_ranks::<f32>();
        round_trip_all_ranks::<f64>();
        round_trip_all_ranks::<i32>();
        round_trip_all_ranks::<i64>();
        round_trip_all_ranks::<u32>();
        round_trip_all_ranks::<u8>();
    }

    #[test]
    fn header_is_byte_identical_to_numpy_save() {
        // What numpy 1.x/2.x `np.save` writes for np.zeros((2, 3), '<f4'): version 1.0, header
        // length 118 so that data starts at byte 128 (numpy may put its growth padding before
        // the spaces; the padded total is the same).
        let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";
        let mut expected = b"\x93NUMPY\x01\x00\x76\x00".to_vec();
        expected.extend_from_slice(dict.as_bytes());
        expected.resize(127, b' ');
        expected.push(b'\n');
        assert_eq!(NpyHeader::for_element::<f32>(&[2, 3]).encode(), expected);
        let scalar = NpyHeader::for_element::<u8>(&[]).encode();
        assert!(String::from_utf8_lossy(&scalar).contains("'descr': '|u1', 'fortran_order': False, 'shape': (), }"));
        let vector = NpyHeader::for_element::<i64>(&[7]).encode();
        assert!(String::from_utf8_lossy(&vector).contains("'shape': (7,), }"));
    }

    #[test]
    fn header_too_long_for_version_1_uses_version_2() {
        let shape = vec![1usize; 30_000];
        let array = NpyArray { shape: shape.clone(), data: vec![2.5f64] };
        let bytes = encode_array(&array);
        assert_eq!(&bytes[6..8], &[2, 0]);
        let header_len = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
        assert!(header_len > u16::MAX as usize);
        assert_eq!((12 + header_len) % ARRAY_ALIGN, 0);
        assert_eq!(decode_array::<f64>(Path::new("x"), &bytes).unwrap(), array);
    }

    /// A `.npy` with a hand-written header, as another writer could produce it.
    fn with_header(version: u8, dict: &str, data: &[u8]) -> Vec<u8> {
        let mut b = b"\x93NUMPY".to_vec();
        b.extend_from_slice(&[version, 0]);
        if version == 1 {
            b.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        } else {
            b.extend_from_slice(&(dict.len() as u32).to_le_bytes());
        }
        b.extend_from_slice(dict.as_bytes());
        b.extend_from_slice(data);
        b
    }

    #[test]
    fn parses_headers_of_other_writers() {
        let data: Vec<u8> = [1.0f32, 2.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        // Version 3.0 (UTF-8), double quotes, no trailing comma, keys in another order,
        // Python 2 long integers, no padding.
        for (version, dict) in [
            (3, "{\"shape\": (1L, 2L), \"fortran_order\": False, \"descr\": \"<f4\"}\n"),
            (2, "{'descr':'<f4','fortran_order':False,'shape':(2,)}"),
            (1, "{'descr': '<f4', 'fortran_order': True, 'shape': (2,), }  \n"),
        ] {
            let a = decode_array::<f32>(Path::new("x"), &with_header(version, dict, &data)).unwrap();
            assert_eq!(a.data, vec![1.0, 2.0], "{dict}");
        }
        // One-byte types have no byte order.
        let a = decode_array::<u8>(
            Path::new("x"),
            &with_header(1, "{'descr': '<u1', 'fortran_order': False, 'shape': (3,)}", &[1, 2, 3]),
        );
        assert_eq!(a.unwrap().data, vec![1, 2, 3]);
    }

    fn error_of<T: NpyElement + std::fmt::Debug>(bytes: &[u8]) -> FormatError {
        decode_array::<T>(Path::new("t.npy"), bytes).expect_err("must fail")
    }

    #[test]
    fn bad_files_give_the_right_error() {
        let m = NpyArray { shape: vec![4, 3], data: ramp::<f32>(12) };
        let good = encode_array(&m);

        let e = error_of::<f32>(&good[..good.len() - 5]);
        assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
        assert!(e.to_string().contains("48 bytes of data, found 43 bytes"), "{e}");
        assert!(e.to_string().starts_with("t.npy: "), "{e}");
        assert!(matches!(error_of::<f32>(&good[..3]), FormatError::Truncated { .. }));
        assert!(matches!(error_of::<f32>(&good[..40]), FormatError::Truncated { .. }));
        assert!(matches!(error_of::<f32>(&[]), FormatError::Truncated { .. }));

        let mut longer = good.clone();
        longer.extend_from_slice(&[0; 4]);
        assert!(error_of::<f32>(&longer).to_string().contains("4 bytes follow"));

        let e = error_of::<f32>(&encode_array(&NpyArray { shape: vec![2], data: vec![1.0f64, 2.0] }));
        assert!(matches!(e, FormatError::Mismatch { .. }), "{e}");
        assert!(e.to_string().contains("expected <f4 (float32), found <f8 (float64)"), "{e}");
        assert!(error_of::<f32>(&with_header(1, "{'descr': '>f4', 'fortran_order': False, 'shape': (0,)}", &[]))
            .to_string()
            .contains("big-endian"));

        let fortran = with_header(1, "{'descr': '<f4', 'fortran_order': True, 'shape': (2, 2), }", &[0; 16]);
        let e = error_of::<f32>(&fortran);
        assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("Fortran"), "{e}");

        let mut bad_magic = good.clone();
        bad_magic[1] = b'X';
        let e = error_of::<f32>(&bad_magic);
        assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("magic"), "{e}");
        let e = error_of::<f32>(b"PK\x03\x04 a zip, not an npy");
        assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("magic"), "{e}");

        let mut version = good.clone();
        version[6] = 4;
        assert!(error_of::<f32>(&version).to_string().contains("version 4.0"));

        for dict in [
            "{'descr': '<f4', 'fortran_order': False}",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2, -1)}",
            "{'descr': '<f4', 'fortran_order': 0, 'shape': (2,)}",
            "{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (2,)}",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), 'extra': 1}",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2,",
            "['descr', '<f4']",
        ] {
            let e = error_of::<f32>(&with_header(1, dict, &[0; 8]));
            assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("unparseable"), "{dict}: {e}");
        }
    }

    #[test]
    fn a_stream_id_rides_in_a_header_comment_and_round_trips() {
        let id = StreamId::from_u128(0x0123_4567_89ab_cdef_fedc_ba98_7654_3210);
        let plain = NpyHeader::for_element::<f32>(&[2, 3]);
        let streamed = NpyHeader { stream_id: Some(id), ..plain.clone() };
        let bytes = streamed.encode();
        let text = String::from_utf8_lossy(&bytes[10..]).into_owned();
        assert!(
            text.starts_with(
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), } # relume-stream 0123456789abcdeffedcba9876543210 "
            ),
            "{text:?}"
        );
        assert_eq!(bytes.len() % ARRAY_ALIGN, 0);
        assert!(bytes.ends_with(b" \n"));
        let (read, len) = NpyHeader::read_from(Path::new("-"), &mut &bytes[..]).unwrap();
        assert_eq!((read, len), (streamed, bytes.len()));
        // Without an id the header is numpy's, byte for byte (header_is_byte_identical_to_numpy_save).
        assert_eq!(NpyHeader::read_from(Path::new("x"), &mut &plain.encode()[..]).unwrap().0.stream_id, None);

        // Through the row streams, on a pipe.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.npy");
        let mut w = MatrixWriter::create_with_id(&path, 2, 3, Some(id)).unwrap();
        w.write_rows(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        w.finish().unwrap();
        let r = MatrixReader::from_reader("-", trickle(std::fs::read(&path).unwrap(), 7)).unwrap();
        assert_eq!(r.stream_id(), Some(id));
        assert_eq!(r.into_matrix().unwrap().data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(read_array::<f32>(&path).unwrap().data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(MatrixReader::open(&path).unwrap().stream_id(), Some(id));
    }

    #[test]
    fn header_comments_of_other_writers_are_skipped_and_a_bad_stream_mark_is_refused() {
        let data = 7.5f32.to_le_bytes();
        for (dict, id) in [
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (1,), } # written by hand \n", None),
            ("{'descr': '<f4', 'fortran_order': False, 'shape': (1,), }#\n", None),
            (
                "{'descr': '<f4', 'fortran_order': False, 'shape': (1,), }\t#  relume-stream 000000000000000000000000000000ff\n",
                Some(StreamId::from_u128(0xff)),
            ),
        ] {
            let bytes = with_header(1, dict, &data);
            let (header, _) = NpyHeader::read_from(Path::new("x"), &mut &bytes[..]).unwrap();
            assert_eq!(header.stream_id, id, "{dict}");
            assert_eq!(decode_array::<f32>(Path::new("x"), &bytes).unwrap().data, vec![7.5], "{dict}");
        }
        for dict in [
            "{'descr': '<f4', 'fortran_order': False, 'shape': (1,), } # relume-stream\n",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (1,), } # relume-stream 12ab\n",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (1,), } # relume-stream 000000000000000000000000000000ff x\n",
            "{'descr': '<f4', 'fortran_order': False, 'shape': (1,), } # c\n{}",
        ] {
            let e = error_of::<f32>(&with_header(1, dict, &data));
            assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("unparseable"), "{dict}: {e}");
        }
    }

    #[test]
    fn an_empty_stream_says_so() {
        let e = MatrixReader::from_reader("-", trickle(Vec::new(), 8)).err().unwrap().to_string();
        assert_eq!(
            e,
            "-: truncated: empty, no .npy header (0 bytes): nothing arrived on stdin (did the command writing to the \
             pipe fail?)"
        );
        assert!(error_of::<f32>(&[]).to_string().ends_with("empty, no .npy header (0 bytes)"));
    }

    #[test]
    fn read_matrix_requires_rank_2() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("v.npy");
        write_array(&path, &NpyArray { shape: vec![6], data: ramp::<f32>(6) }).unwrap();
        let e = read_matrix(&path).unwrap_err();
        assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("2-D"), "{e}");
        write_array(&path, &NpyArray { shape: vec![1, 2, 3], data: ramp::<f32>(6) }).unwrap();
        assert!(read_matrix(&path).unwrap_err().to_string().contains("[1, 2, 3]"));
    }

    /// A reader that hands out at most `step` bytes per call, like a pipe.
    struct Trickle {
        bytes: Vec<u8>,
        pos: usize,
        step: usize,
    }

    impl Read for Trickle {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            let n = buf.len().min(self.step).min(self.bytes.len() - self.pos);
            buf[..n].copy_from_slice(&self.bytes[self.pos..self.pos + n]);
            self.pos += n;
            Ok(n)
        }
    }

    fn trickle(bytes: Vec<u8>, step: usize) -> Box<dyn Read + Send> {
        Box::new(Trickle { bytes, pos: 0, step })
    }

    fn read_all_in_chunks(mut r: MatrixReader, chunk_rows: usize) -> Vec<f32> {
        let mut out = Vec::new();
        let mut buf = vec![0.0; chunk_rows * r.cols()];
        loop {
            let n = r.read_rows(&mut buf).unwrap();
            if n == 0 {
                return out;
            }
            out.extend_from_slice(&buf[..n * r.cols()]);
        }
    }

    #[test]
    fn streaming_in_any_chunks_equals_whole_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npy");
        let (rows, cols) = (53, 7);
        let m = DenseMatrix { rows, cols, data: (0..rows * cols).map(|i| i as f32 * 0.25 - 3.0).collect() };
        let mut w = MatrixWriter::create(&path, rows, cols).unwrap();
        let mut written = 0;
        for chunk in [1, 3, 0, 7, 17].into_iter().cycle() {
            let n = chunk.min(rows - written);
            w.write_rows(&m.data[written * cols..(written + n) * cols]).unwrap();
            written += n;
            if written == rows {
                break;
            }
        }
        assert!(!path.exists(), "nothing appears before finish");
        w.finish().unwrap();
        assert_eq!(read_matrix(&path).unwrap(), m);
        assert_eq!(
            std::fs::read(&path).unwrap(),
            encode_array(&NpyArray { shape: vec![rows, cols], data: m.data.clone() })
        );

        for chunk_rows in [1, 2, 5, 53, 64] {
            let r = MatrixReader::open(&path).unwrap();
            assert_eq!((r.rows(), r.cols()), (rows, cols));
            assert_eq!(read_all_in_chunks(r, chunk_rows), m.data, "chunks of {chunk_rows} rows");
            let bytes = std::fs::read(&path).unwrap();
            let r = MatrixReader::from_reader("-", trickle(bytes, 5)).unwrap();
            assert_eq!(read_all_in_chunks(r, chunk_rows), m.data, "trickled, chunks of {chunk_rows} rows");
        }
    }

    #[test]
    fn stream_truncation_and_trailing_data_are_errors() {
        let m = NpyArray { shape: vec![10, 4], data: ramp::<f32>(40) };
        let good = encode_array(&m);
        // A stream cut inside row 6.
        let mut r = MatrixReader::from_reader("-", trickle(good[..good.len() - 3 * 16 - 7].to_vec(), 11)).unwrap();
        let mut buf = vec![0.0; 4 * 4];
        assert_eq!(r.read_rows(&mut buf).unwrap(), 4);
        let e = r.read_rows(&mut buf).unwrap_err();
        assert!(matches!(e, FormatError::Truncated { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("expected 10 rows × 4 columns of <f4 (160 bytes of data), found 105 bytes (6 whole rows)"),
            "{e}"
        );

        // A file is checked at open, before any row.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cut.npy");
        std::fs::write(&path, &good[..good.len() - 1]).unwrap();
        assert!(matches!(MatrixReader::open(&path), Err(FormatError::Truncated { .. })));
        assert!(matches!(read_matrix(&path), Err(FormatError::Truncated { .. })));
        assert!(matches!(read_array::<f32>(&path), Err(FormatError::Truncated { .. })));

        let mut longer = good.clone();
        longer.push(0);
        let mut r = MatrixReader::from_reader("-", trickle(longer, 64)).unwrap();
        let mut all = vec![0.0; 40];
        assert!(r.read_rows(&mut all).unwrap_err().to_string().contains("data continues"));

        let mut r = MatrixReader::from_reader("-", trickle(good, 64)).unwrap();
        assert!(matches!(r.read_rows(&mut [0.0; 6]), Err(FormatError::Parameter(_))));
    }

    #[test]
    fn matrix_writer_refuses_the_wrong_row_count_and_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.npy");
        let mut w = MatrixWriter::create(&path, 3, 2).unwrap();
        w.write_rows(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        let e = w.finish().unwrap_err();
        assert!(
            matches!(e, FormatError::Mismatch { .. })
                && e.to_string().contains("2 rows were written, the header declares 3"),
            "{e}"
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

        let mut w = MatrixWriter::create(&path, 1, 2).unwrap();
        assert!(w.write_rows(&[1.0, 2.0, 3.0]).is_err(), "not whole rows");
        assert!(w.write_rows(&[1.0, 2.0, 3.0, 4.0]).is_err(), "more rows than declared");
        drop(w);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);

        assert!(write_matrix(&path, &DenseMatrix { rows: 2, cols: 2, data: vec![0.0; 3] }).is_err());
        assert!(!path.exists());
    }

    #[test]
    fn empty_matrices_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        for (rows, cols) in [(0, 5), (4, 0), (0, 0)] {
            let path = dir.path().join(format!("e{rows}x{cols}.npy"));
            write_matrix(&path, &DenseMatrix::zeros(rows, cols)).unwrap();
            assert_eq!(read_matrix(&path).unwrap(), DenseMatrix::zeros(rows, cols));
        }
    }

    /// Found by fuzzing the header grammar: nesting is bounded, so a header of brackets is an
    /// error, not a stack overflow.
    #[test]
    fn deeply_nested_header_is_refused() {
        let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {}", "(".repeat(200_000));
        let e = error_of::<f32>(&with_header(2, &dict, &[]));
        assert!(matches!(e, FormatError::Invalid { .. }) && e.to_string().contains("nested deeper"), "{e}");
        let e = error_of::<f32>(&with_header(
            1,
            "{'descr': '<f9999999999999999999', 'fortran_order': False, 'shape': (1,)}",
            &[0; 4],
        ));
        assert!(e.to_string().contains("<f9999999999999999999"), "{e}");
    }

    /// A stream whose header claims 10¹⁸ values of data it does not have: read whole, it fails
    /// as truncated at the end of its bytes instead of aborting on allocation.
    #[test]
    fn a_stream_claiming_an_impossible_shape_is_truncated_not_allocated() {
        for shape in [[1_000_000_000usize, 1_000_000_000], [1, 1 << 60], [1 << 60, 1]] {
            let mut bytes = NpyHeader::for_element::<f32>(&shape).encode();
            bytes.extend_from_slice(&[0; 64]);
            let r = MatrixReader::from_reader("-", trickle(bytes, 7)).unwrap();
            let e = read_whole_matrix(r).unwrap_err();
            assert!(matches!(e, FormatError::Truncated { .. }) && e.to_string().contains("found 64 bytes"), "{e}");
        }
        let m = NpyArray { shape: vec![3, 5], data: ramp::<f32>(15) };
        let r = MatrixReader::from_reader("-", trickle(encode_array(&m), 3)).unwrap();
        assert_eq!(read_whole_matrix(r).unwrap().data, m.data);
        let mut longer = encode_array(&m);
        longer.push(1);
        let r = MatrixReader::from_reader("-", trickle(longer, 3)).unwrap();
        assert!(read_whole_matrix(r).unwrap_err().to_string().contains("data continues"));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Cut or corrupted files give an error or a value, never a panic.
        #[test]
        fn corrupted_files_never_panic(cut in 0usize..200, flip in 0usize..200, byte in any::<u8>()) {
            let mut bytes = encode_array(&NpyArray { shape: vec![5, 6], data: ramp::<f32>(30) });
            let at = flip % bytes.len();
            bytes[at] = byte;
            bytes.truncate(bytes.len().saturating_sub(cut));
            let _ = decode_array::<f32>(Path::new("f.npy"), &bytes);
            if let Ok(mut r) = MatrixReader::from_reader("-", trickle(bytes, 13)) {
                let mut buf = vec![0.0; 2 * r.cols().max(1)];
                while let Ok(n) = r.read_rows(&mut buf) {
                    if n == 0 { break; }
                }
            }
        }
    }
}
