//! The Rust half of `bench/crosscheck/formats_scipy.py`: numpy and scipy read the `.npy` and
//! `.npz` files relume writes, and relume reads the ones they write.
//!
//! ```text
//! cargo run --profile ci -p relume-formats --example formats_crosscheck -- write DIR
//! cargo run --profile ci -p relume-formats --example formats_crosscheck -- read DIR
//! ```
//!
//! `write` fills DIR with relume's files; `read` checks the files the script wrote into DIR.
//! Both sides compute the expected values from the same formulas (`value` and `csr_entry`,
//! mirrored in the script), so neither trusts the other's output.

use formats::npy::{self, DenseMatrix, MatrixReader, MatrixWriter, NpyArray, NpyElement};
use formats::npz::{self, CsrMatrix, NpzReader, NpzWriter};
use formats::FormatError;
use std::path::Path;

type Result<T = ()> = std::result::Result<T, Box<dyn std::error::Error>>;

/// Element i of every test array: integers in [-125, 125], exact in every dtype.
fn value(i: usize) -> i64 {
    (i as i64 * 37) % 251 - 125
}

/// The 20 × 15 test CSR matrix: entry (r, c) is stored iff (7r + 3c) mod 5 = 0.
fn csr_entry(r: usize, c: usize) -> Option<f32> {
    (7 * r + 3 * c).is_multiple_of(5).then_some(r as f32 * 100.0 + c as f32 + 0.5)
}

fn csr_example() -> CsrMatrix {
    let (rows, cols) = (20, 15);
    let mut m = CsrMatrix { rows, cols, indptr: vec![0], indices: vec![], data: vec![] };
    for r in 0..rows {
        for c in 0..cols {
            if let Some(v) = csr_entry(r, c) {
                m.indices.push(c as u32);
                m.data.push(v);
            }
        }
        m.indptr.push(m.indices.len());
    }
    m
}

fn array<T: NpyElement>(shape: &[usize], convert: impl Fn(i64) -> T) -> NpyArray<T> {
    let n = shape.iter().product();
    NpyArray { shape: shape.to_vec(), data: (0..n).map(|i| convert(value(i))).collect() }
}

fn write(dir: &Path) -> Result {
    npy::write_array(&dir.join("f32_2d.npy"), &array(&[5, 7], |v| v as f32 * 0.25))?;
    npy::write_array(&dir.join("f64_1d.npy"), &array(&[11], |v| v as f64 * 0.25))?;
    npy::write_array(&dir.join("f64_0d.npy"), &array(&[], |v| v as f64 * 0.25))?;
    npy::write_array(&dir.join("i32_3d.npy"), &array(&[2, 3, 4], |v| v as i32))?;
    npy::write_array(&dir.join("i64_1d.npy"), &array(&[9], |v| v * 1_000_000_007))?;
    npy::write_array(&dir.join("u32_2d.npy"), &array(&[3, 3], |v| (v + 125) as u32 * 16_777_259))?;
    npy::write_array(&dir.join("u8_1d.npy"), &array(&[13], |v| (v + 125) as u8))?;
    npy::write_array(&dir.join("f32_empty.npy"), &array(&[0, 4], |v| v as f32))?;

    let (rows, cols) = (64, 33);
    let m = array(&[rows, cols], |v| v as f32 * 0.25);
    let mut w = MatrixWriter::create(&dir.join("streamed.npy"), rows, cols)?;
    for chunk in m.data.chunks(5 * cols) {
        w.write_rows(chunk)?;
    }
    w.finish()?;

    npz::write_csr(&dir.join("csr.npz"), &csr_example())?;
    let mut bundle = NpzWriter::new();
    bundle.add("weights", &array(&[4, 2], |v| v as f32 * 0.25));
    bundle.add("labels", &array(&[6], |v| (v + 125) as u32));
    bundle.add_bytes_scalar("name", b"relume");
    bundle.write(&dir.join("bundle.npz"))?;
    println!("wrote {}", dir.display());
    Ok(())
}

fn expect_eq<T: PartialEq + std::fmt::Debug>(name: &str, found: T, expected: T) -> Result {
    if found != expected {
        return Err(format!("{name}: expected {expected:?}, found {found:?}").into());
    }
    println!("ok   {name}");
    Ok(())
}

/// Reading `file` must fail with an error that `accept` recognises.
fn expect_refused<T>(name: &str, got: formats::Result<T>, accept: impl Fn(&FormatError) -> bool) -> Result {
    match got {
        Err(e) if accept(&e) => {
            println!("ok   {name} refused: {e}");
            Ok(())
        }
        Err(e) => Err(format!("{name}: refused with the wrong error: {e:?}").into()),
        Ok(_) => Err(format!("{name}: accepted, should have been refused").into()),
    }
}

fn read(dir: &Path) -> Result {
    let f = |name: &str| dir.join(name);
    expect_eq("py_f32_2d.npy", npy::read_array::<f32>(&f("py_f32_2d.npy"))?, array(&[5, 7], |v| v as f32 * 0.25))?;
    expect_eq("py_f64_0d.npy", npy::read_array::<f64>(&f("py_f64_0d.npy"))?, array(&[], |v| v as f64 * 0.25))?;
    expect_eq("py_f64_1d.npy", npy::read_array::<f64>(&f("py_f64_1d.npy"))?, array(&[11], |v| v as f64 * 0.25))?;
    expect_eq("py_i32_3d.npy", npy::read_array::<i32>(&f("py_i32_3d.npy"))?, array(&[2, 3, 4], |v| v as i32))?;
    expect_eq("py_i64_1d.npy", npy::read_array::<i64>(&f("py_i64_1d.npy"))?, array(&[9], |v| v * 1_000_000_007))?;
    expect_eq(
        "py_u32_2d.npy",
        npy::read_array::<u32>(&f("py_u32_2d.npy"))?,
        array(&[3, 3], |v| (v + 125) as u32 * 16_777_259),
    )?;
    expect_eq("py_u8_1d.npy", npy::read_array::<u8>(&f("py_u8_1d.npy"))?, array(&[13], |v| (v + 125) as u8))?;

    let m = array(&[64, 33], |v| v as f32 * 0.25);
    let expected = DenseMatrix { rows: 64, cols: 33, data: m.data };
    expect_eq("py_matrix.npy (read_matrix)", npy::read_matrix(&f("py_matrix.npy"))?, expected.clone())?;
    let mut r = MatrixReader::open(&f("py_matrix.npy"))?;
    let mut streamed = Vec::new();
    let mut buf = vec![0.0; 7 * r.cols()];
    loop {
        let n = r.read_rows(&mut buf)?;
        if n == 0 {
            break;
        }
        streamed.extend_from_slice(&buf[..n * r.cols()]);
    }
    expect_eq("py_matrix.npy (MatrixReader, 7 rows at a time)", streamed, expected.data)?;

    for name in ["py_csr_compressed.npz", "py_csr_stored.npz", "py_csr_int64.npz", "py_csr_f64.npz"] {
        expect_eq(name, npz::read_csr(&f(name))?, csr_example())?;
    }
    let mut bundle = NpzReader::open(&f("py_bundle.npz"))?;
    expect_eq("py_bundle.npz:weights", bundle.get::<f32>("weights")?, array(&[4, 2], |v| v as f32 * 0.25))?;
    expect_eq("py_bundle.npz:name", bundle.get_bytes_scalar("name")?, b"numpy".to_vec())?;
    expect_eq("py_bundle.npz:title (unicode)", bundle.get_bytes_scalar("title")?, "ščť".as_bytes().to_vec())?;

    expect_refused("py_csc.npz", npz::read_csr(&f("py_csc.npz")), |e| matches!(e, FormatError::Mismatch { .. }))?;
    expect_refused("py_fortran.npy", npy::read_matrix(&f("py_fortran.npy")), |e| {
        matches!(e, FormatError::Invalid { .. })
    })?;
    expect_refused("py_f64_matrix.npy", npy::read_matrix(&f("py_f64_matrix.npy")), |e| {
        matches!(e, FormatError::Mismatch { .. })
    })?;
    expect_refused("py_truncated.npy", npy::read_matrix(&f("py_truncated.npy")), |e| {
        matches!(e, FormatError::Truncated { .. })
    })?;
    println!("all relume reads passed");
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.as_slice() {
        [cmd, dir] if cmd == "write" => write(Path::new(dir)),
        [cmd, dir] if cmd == "read" => read(Path::new(dir)),
        _ => Err("usage: formats_crosscheck write|read DIR".into()),
    };
    if let Err(e) = result {
        eprintln!("formats_crosscheck: error: {e}");
        std::process::exit(1);
    }
}
