//! # relume end-to-end tests: helpers
//!
//! The tests in this package run the built binaries (`RELUME_BIN_DIR`, set by `make test`;
//! default `target/ci`) on the scenes in `assets/`, like a user's pipeline does, and check the
//! images against independent references: `mc-render` (a path tracer that reads the lat-long
//! map directly) and the Mitsuba 3 renders in `assets/refs/`. Image differences are measured
//! both with the relative RMSE inside the reference mask (`img-compare`) and with OpenImageIO's
//! `idiff` on the masked images.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// An asset path, e.g. `asset("bunny/bunny_on_plane.gltf")`.
pub fn asset(rel: &str) -> PathBuf {
    repo().join("assets").join(rel)
}

/// A built tool. Panics with the fix when it is missing.
pub fn tool(name: &str) -> PathBuf {
    let dir = std::env::var_os("RELUME_BIN_DIR").map(PathBuf::from).unwrap_or_else(|| repo().join("target/ci"));
    let p = dir.join(name);
    assert!(p.exists(), "{} not built: run `make test` (or `cargo build --profile ci --bins` first)", p.display());
    p
}

/// A fresh scratch directory under `target/e2e/<name>`.
pub fn scratch(name: &str) -> PathBuf {
    let d = repo().join("target/e2e").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs a command; returns its output (status not checked).
pub fn run_raw(cmd: &mut Command) -> Output {
    cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

/// Runs a command and panics with its stderr unless it exits 0.
pub fn run_ok(cmd: &mut Command) -> Output {
    let out = run_raw(cmd);
    assert!(out.status.success(), "{cmd:?} failed ({}):\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    out
}

/// A tool invocation.
pub fn cmd(tool_name: &str) -> Command {
    let mut c = Command::new(tool(tool_name));
    c.arg("--quiet");
    c
}

/// Figures parsed from `img-compare`'s line.
#[derive(Debug, Clone, Copy)]
pub struct Compared {
    pub rel_rmse: f64,
    pub mean_ratio: f64,
}

/// Relative RMSE of `test` against `reference` inside `mask` (reference and mask box-reduced to
/// the test's resolution).
pub fn compare(test: &Path, reference: &Path, mask: Option<&Path>) -> Compared {
    let mut c = Command::new(tool("img-compare"));
    c.arg(test).arg(reference);
    if let Some(m) = mask {
        c.arg("--mask").arg(m);
    }
    let out = run_ok(&mut c);
    let line = String::from_utf8_lossy(&out.stdout).to_string();
    let field = |name: &str| -> f64 {
        let mut it = line.split_whitespace();
        while let Some(w) = it.next() {
            if w == name {
                return it.next().unwrap().parse().unwrap();
            }
        }
        panic!("no {name} in img-compare output: {line}")
    };
    Compared { rel_rmse: field("rel_rmse"), mean_ratio: field("mean_ratio") }
}

/// `idiff` on the two images restricted to the mask (written by `img-compare --write-masked`):
/// passes when at most `fail_percent` % of the pixels differ by more than `fail_abs`
/// (absolute) and `fail_rel` (relative) together, and none by more than `hard_fail`.
pub fn idiff_masked(
    test: &Path,
    reference: &Path,
    mask: &Path,
    fail_abs: f64,
    fail_rel: f64,
    fail_percent: f64,
    hard_fail: f64,
) -> Output {
    let prefix = test.with_extension("masked");
    let mut c = Command::new(tool("img-compare"));
    c.arg(test).arg(reference).arg("--mask").arg(mask).arg("--write-masked").arg(&prefix);
    run_ok(&mut c);
    let with = |s: &str| {
        let mut p = prefix.as_os_str().to_owned();
        p.push(s);
        PathBuf::from(p)
    };
    let out = run_raw(
        Command::new("idiff")
            .args(["-fail", &fail_abs.to_string()])
            .args(["-failrelative", &fail_rel.to_string()])
            .args(["-failpercent", &fail_percent.to_string()])
            .args(["-hardfail", &hard_fail.to_string()])
            .args(["-warn", &fail_abs.to_string(), "-warnpercent", "100"])
            .arg(with(".test.exr"))
            .arg(with(".ref.exr")),
    );
    out
}

/// `true` if the file exists.
pub fn exists(p: &Path) -> bool {
    p.exists()
}

/// Writes `a − b` pixel by pixel to `out` (EXR): what one render adds over another, e.g. the
/// bounce light between two path depths. `b` may have an integer multiple of `a`'s resolution;
/// it is box-reduced first (exact for box-filtered renders, as in `img-compare`).
pub fn write_difference(a: &Path, b: &Path, out: &Path) {
    let read = |p: &Path| formats::image::read_rgb(p).unwrap_or_else(|e| panic!("{e}"));
    let (a_img, b_img) = (read(a), read(b));
    let (b_img, _) = compare::match_resolution(&a_img, &b_img, None)
        .unwrap_or_else(|e| panic!("{} − {}: {e}", a.display(), b.display()));
    let mut diff = a_img.clone();
    for (d, q) in diff.pixels.iter_mut().zip(&b_img.pixels) {
        for c in 0..3 {
            d[c] -= q[c];
        }
    }
    formats::image::write_exr(out, &diff).unwrap_or_else(|e| panic!("{e}"));
}

/// [`compare`] on `block`×`block` pixel averages: the test and the (box-reduced) reference are
/// zeroed outside the mask, both are averaged over blocks, and the blocks at least half inside
/// the mask are compared. Averaging n = block² pixels cuts independent per-pixel noise by
/// √n, so the spatial layout of a faint, noisy component (bounce light) can be checked where
/// its per-pixel noise exceeds the signal.
pub fn compare_blocks(test: &Path, reference: &Path, mask: &Path, block: usize) -> Compared {
    let read = |p: &Path| formats::image::read_rgb(p).unwrap_or_else(|e| panic!("{e}"));
    let (test_img, mask_img) = (read(test), read(mask));
    let (ref_img, mask_img) = compare::match_resolution(&test_img, &read(reference), Some(&mask_img))
        .unwrap_or_else(|e| panic!("{} vs {}: {e}", test.display(), reference.display()));
    let mask_img = mask_img.unwrap();
    let reduce = |img: &formats::image::RgbImage| compare::downsample_box(&compare::apply_mask(img, &mask_img), block);
    // The reduced mask is each block's covered fraction; compare keeps blocks where it is ≥ ½.
    let coverage = compare::downsample_box(&mask_img, block);
    let c = compare::compare(&reduce(&test_img), &reduce(&ref_img), Some(&coverage))
        .unwrap_or_else(|e| panic!("{} vs {}: {e}", test.display(), reference.display()));
    Compared { rel_rmse: c.rel_rmse, mean_ratio: c.mean_ratio }
}
