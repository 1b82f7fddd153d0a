//! The packed layout (`--packed`: u16 indices, i8 levels, per-row or per-level f32 steps):
//! the quantisation bound holds on the round trip through the file, the file round-trips and
//! is refused when truncated or inconsistent, and the bytes do not depend on the threads.

mod common;
use formats::haar::{forward_cube, HaarScratch};
use formats::npy::DenseMatrix;
use formats::sparse::{read_csr_or_packed, PackedCsr};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_wavelet-encode");

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wavelet-encode-packed-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn encode(input: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(BIN).arg(input).args(["--keep-top", "40", "--quiet"]).args(extra).arg("-o").arg(out).output().unwrap()
}

/// The Haar coefficients of every row (the encoder's own transform, in f32).
fn coefficients(m: &DenseMatrix) -> Vec<Vec<f32>> {
    m.data
        .chunks_exact(m.cols)
        .map(|row| {
            let mut c = vec![0.0f32; m.cols];
            forward_cube(row, &mut c, &mut HaarScratch::new());
            c
        })
        .collect()
}

#[test]
fn quantisation_error_is_at_most_half_a_step_through_the_packed_file() {
    let dir = scratch_dir("bound");
    let r = 8;
    let m = common::transport_rows(9, r, 3);
    let input = dir.join("T.npy");
    formats::npy::write_matrix(&input, &m).unwrap();
    let exact = coefficients(&m);
    for bits in ["6", "8"] {
        for scale in ["row", "level", "face-level"] {
            let out = dir.join(format!("T{bits}{scale}.npz"));
            let o = encode(&input, &out, &["--quantize", bits, "--quantize-scale", scale, "--packed"]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let packed = PackedCsr::read(&out).unwrap();
            let groups = match scale {
                "row" => 1,
                "level" => 4,
                _ => 24,
            };
            assert_eq!(packed.groups(), groups, "cube:8 has 4 levels on each of 6 faces");
            let csr = read_csr_or_packed(&out).unwrap();
            assert_eq!(csr, packed.unpack());
            let g = packed.groups();
            for (row, coeffs) in exact.iter().enumerate() {
                for k in csr.indptr[row]..csr.indptr[row + 1] {
                    let col = csr.indices[k] as usize;
                    let group = packed.col_group.as_ref().map_or(0, |c| c[col] as usize);
                    let step = packed.row_step[row * g + group];
                    let err = (csr.data[k] - coeffs[col]).abs();
                    // Half a step, plus one f32 rounding of the product level × step.
                    assert!(
                        err <= step / 2.0 + 1e-6 * coeffs[col].abs(),
                        "{bits} bits {scale}: row {row} col {col}: {err} > {step}/2"
                    );
                }
            }
            // The unpacked values are the same f32s as the dequantised float32 CSR.
            let plain = dir.join(format!("P{bits}{scale}.npz"));
            assert!(encode(&input, &plain, &["--quantize", bits, "--quantize-scale", scale]).status.success());
            assert_eq!(formats::npz::read_csr(&plain).unwrap(), csr);
            if scale == "row" {
                assert!(std::fs::metadata(&out).unwrap().len() < std::fs::metadata(&plain).unwrap().len());
            }
        }
    }
}

#[test]
fn packed_files_round_trip_and_are_refused_when_truncated_or_inconsistent() {
    let dir = scratch_dir("refuse");
    let m = common::transport_rows(6, 4, 5);
    let input = dir.join("T.npy");
    formats::npy::write_matrix(&input, &m).unwrap();
    let out = dir.join("T.npz");
    assert!(encode(&input, &out, &["--quantize", "7", "--quantize-scale", "level", "--packed"]).status.success());
    let packed = PackedCsr::read(&out).unwrap();
    let again = dir.join("again.npz");
    packed.write(&again).unwrap();
    assert_eq!(PackedCsr::read(&again).unwrap(), packed);

    let bytes = std::fs::read(&out).unwrap();
    let cut = dir.join("cut.npz");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let err = read_csr_or_packed(&cut).unwrap_err().to_string();
    assert!(err.contains("cut.npz"), "{err}");

    let mut short = packed.clone();
    short.row_step.pop();
    let bad = dir.join("steps.npz");
    assert!(short.write(&bad).is_err() && !bad.exists(), "the writer refuses it too");
    // A file whose row_step has a row too few, written member by member.
    let mut npz = formats::npz::NpzWriter::new();
    npz.add_slice("indices", &[packed.indices.len()], &packed.indices);
    let indptr: Vec<i32> = packed.indptr.iter().map(|&p| p as i32).collect();
    npz.add_slice("indptr", &[indptr.len()], &indptr);
    npz.add_bytes_scalar("format", b"csr");
    npz.add_slice("shape", &[2], &[packed.rows as i64, packed.cols as i64]);
    npz.add_slice("data", &[packed.levels.len()], &packed.levels);
    let g = packed.groups();
    npz.add_slice("row_step", &[packed.rows - 1, g], &packed.row_step[g..]);
    npz.add_slice("col_group", &[packed.cols], packed.col_group.as_ref().unwrap());
    npz.write(&bad).unwrap();
    let err = read_csr_or_packed(&bad).unwrap_err().to_string();
    assert!(err.contains("steps.npz") && err.contains("row_step"), "{err}");

    let mut wide = packed.clone();
    wide.indices[0] = 200; // beyond cube:4's 96 columns
    let bad = dir.join("column.npz");
    wide.write(&bad).unwrap();
    assert!(read_csr_or_packed(&bad).unwrap_err().to_string().contains("column.npz"));

    // --packed with more than 8 bits is refused before anything is written.
    let o = encode(&input, &dir.join("wide.npz"), &["--quantize", "12", "--packed"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--packed"));
    assert!(!dir.join("wide.npz").exists() && !dir.join("wide.npz.json").exists());
}

#[test]
fn packed_bytes_do_not_depend_on_the_thread_count() {
    let dir = scratch_dir("threads");
    let m = common::transport_rows(20, 4, 9);
    let input = dir.join("T.npy");
    formats::npy::write_matrix(&input, &m).unwrap();
    let args = ["--quantize", "8", "--quantize-scale", "level", "--packed", "--noise-floor", "1", "--chunk-mib", "1"];
    let (one, two) = (dir.join("one.npz"), dir.join("two.npz"));
    assert!(encode(&input, &one, &[&args[..], &["--threads", "1"]].concat()).status.success());
    assert!(encode(&input, &two, &[&args[..], &["--threads", "2"]].concat()).status.success());
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
}
