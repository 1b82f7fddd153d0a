//! The `img-compare` binary: exit 0 within tolerance, 1 above it, 2 on error; the figures on
//! stdout; the common flags every tool has.

use formats::image::{write_exr, RgbImage};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_img-compare");

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("img-compare-cli").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A 4 × 2 image of constant value `v`.
fn constant(dir: &Path, name: &str, v: f32) -> PathBuf {
    let mut image = RgbImage::new(4, 2);
    image.pixels.iter_mut().for_each(|p| *p = [v; 3]);
    let path = dir.join(name);
    write_exr(&path, &image).unwrap();
    path
}

fn run(args: &[&Path]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn p(s: &str) -> &Path {
    Path::new(s)
}

#[test]
fn exit_codes_follow_the_tolerance() {
    let dir = scratch("tolerance");
    let (test, reference) = (constant(&dir, "test.exr", 1.1), constant(&dir, "ref.exr", 1.0));
    // Relative RMSE 0.1.
    let out = run(&[&test, &reference]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let line = String::from_utf8(out.stdout).unwrap();
    assert!(line.starts_with("rel_rmse 0.1000") && line.contains("pixels 8"), "{line}");

    let out = run(&[&test, &reference, p("--max-rel-rmse"), p("0.2")]);
    assert_eq!(out.status.code(), Some(0));
    let out = run(&[&test, &reference, p("--max-rel-rmse"), p("0.05")]);
    assert_eq!(out.status.code(), Some(1), "above the tolerance");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err, "img-compare: relative RMSE above --max-rel-rmse 0.05\n");
    assert!(!out.stdout.is_empty(), "the figures are printed either way");
}

#[test]
fn errors_exit_2_naming_the_file() {
    let dir = scratch("errors");
    let reference = constant(&dir, "ref.exr", 1.0);
    let missing = dir.join("missing.exr");
    let out = run(&[&missing, &reference]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("img-compare: error: ") && err.contains("missing.exr"), "{err}");
    // A usage error is clap's, also 2.
    assert_eq!(run(&[&reference]).status.code(), Some(2));
}

#[test]
fn takes_the_common_flags_of_every_tool() {
    let dir = scratch("common");
    let (test, reference) = (constant(&dir, "test.exr", 2.0), constant(&dir, "ref.exr", 2.0));
    for threads in ["0", "1", "3"] {
        let out = run(&[&test, &reference, p("--seed"), p("7"), p("--threads"), p(threads), p("--quiet")]);
        assert_eq!(out.status.code(), Some(0), "--threads {threads}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8(out.stdout).unwrap().starts_with("rel_rmse 0.000000"));
    }
    let help = String::from_utf8(run(&[p("--help")]).stdout).unwrap();
    for flag in [
        "--minus",
        "--test-minus",
        "--mask",
        "--max-rel-rmse",
        "--json",
        "--side-by-side",
        "--exposure",
        "--write-masked",
        "--seed",
        "--threads",
        "--quiet",
        "--version",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
}
