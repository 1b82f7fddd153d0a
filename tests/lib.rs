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

/// The workspace's tools: every crate under `tools/`, named as its binary (`tools/<name>`
/// builds `<name>`), sorted. Tests that must cover every tool ask here, so a new tool cannot
/// be left out of them.
pub fn tools() -> Vec<String> {
    workspace_tools(&repo())
}

/// [`tools`] of the workspace at `root`; panics if a crate's directory and binary disagree.
pub fn workspace_tools(root: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(root.join("tools"))
        .expect("the workspace has a tools/ directory")
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let manifest = std::fs::read_to_string(p.join("Cargo.toml")).unwrap();
            let bin = format!("[[bin]]\nname = \"{name}\"");
            assert!(manifest.contains(&bin), "tools/{name}/Cargo.toml builds no binary named {name}");
            name
        })
        .collect();
    names.sort();
    names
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

// ---- Refused runs: bounded runs and directory snapshots ------------------------------------

/// One entry of a [`snapshot_tree`]: a directory, a file with its bytes, or anything else.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Entry {
    Dir,
    File(Vec<u8>),
    Other,
}

/// Every path under `dir` (relative to it, recursively) with what it is, to check that a
/// refused run created, changed and removed nothing.
pub fn snapshot_tree(dir: &Path) -> std::collections::BTreeMap<PathBuf, Entry> {
    fn walk(root: &Path, dir: &Path, into: &mut std::collections::BTreeMap<PathBuf, Entry>) {
        for e in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = e.unwrap().path();
            let rel = path.strip_prefix(root).unwrap().to_path_buf();
            let kind = std::fs::symlink_metadata(&path).unwrap().file_type();
            if kind.is_dir() {
                into.insert(rel, Entry::Dir);
                walk(root, &path, into);
            } else if kind.is_file() {
                into.insert(rel, Entry::File(std::fs::read(&path).unwrap()));
            } else {
                into.insert(rel, Entry::Other);
            }
        }
    }
    let mut entries = std::collections::BTreeMap::new();
    walk(dir, dir, &mut entries);
    entries
}

/// What differs between two [`snapshot_tree`]s, one line each: `created X` (or `temp file left
/// X` for an atomic writer's `.NAME.tmp.*`), `changed X`, `removed X`.
pub fn tree_changes(
    before: &std::collections::BTreeMap<PathBuf, Entry>,
    after: &std::collections::BTreeMap<PathBuf, Entry>,
) -> Vec<String> {
    let mut changes = Vec::new();
    for (path, entry) in after {
        match before.get(path) {
            None if is_temp_file(path) => changes.push(format!("temp file left: {}", path.display())),
            None => changes.push(format!("created {}", path.display())),
            Some(old) if old != entry => changes.push(format!("changed {}", path.display())),
            Some(_) => {}
        }
    }
    changes.extend(before.keys().filter(|p| !after.contains_key(*p)).map(|p| format!("removed {}", p.display())));
    changes
}

/// Whether `path` is a temporary of `formats::atomic` (`.NAME.tmp.<pid>.<n>`).
pub fn is_temp_file(path: &Path) -> bool {
    path.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with('.') && n.contains(".tmp."))
}

/// How a bounded run ended.
#[derive(Debug)]
pub struct Bounded {
    /// The exit code; `None` when a signal ended it.
    pub code: Option<i32>,
    /// The signal that ended it (a kill after the time limit is `Some(9)` with `timed_out`).
    pub signal: Option<i32>,
    pub timed_out: bool,
    pub stdout: Vec<u8>,
    pub stderr: String,
}

/// Limits that keep a run that should have been refused from harming the machine: address
/// space (an impossible allocation fails at once instead of swapping), file size (a
/// multi-terabyte write stops at the limit, with SIGXFSZ) and wall time (a run that would go on
/// for hours is killed).
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub address_space_bytes: u64,
    pub file_bytes: u64,
    pub seconds: f64,
}

/// Runs `program args…` in `dir` under `limits` (through `sh`'s `ulimit`, as the workspace
/// forbids the `unsafe` a `pre_exec` would need), stdin the file `stdin` or empty, stdout and
/// stderr captured in `log_prefix.stdout` / `.stderr` (outside `dir`, so they are not outputs
/// of the run).
pub fn run_bounded(
    program: &Path,
    args: &[String],
    dir: &Path,
    stdin: Option<&Path>,
    limits: Limits,
    log_prefix: &Path,
) -> Bounded {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let log = |ext: &str| {
        let mut p = log_prefix.as_os_str().to_owned();
        p.push(ext);
        PathBuf::from(p)
    };
    let (out_path, err_path) = (log(".stdout"), log(".stderr"));
    // dash counts `ulimit -f` in 512-byte blocks and `-v` in KiB.
    let script = format!(
        "ulimit -v {}; ulimit -f {}; exec \"$0\" \"$@\"",
        limits.address_space_bytes / 1024,
        limits.file_bytes.div_ceil(512)
    );
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(script)
        .arg(program)
        .args(args)
        .current_dir(dir)
        // Few malloc arenas: the address-space limit is for the data, not for per-thread heaps.
        .env("MALLOC_ARENA_MAX", "2")
        .stdin(stdin.map_or_else(Stdio::null, |p| Stdio::from(std::fs::File::open(p).unwrap())))
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", program.display()));
    let start = std::time::Instant::now();
    let mut timed_out = false;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed().as_secs_f64() > limits.seconds {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    Bounded {
        code: status.code(),
        signal: status.signal(),
        timed_out,
        stdout: std::fs::read(&out_path).unwrap_or_default(),
        stderr: String::from_utf8_lossy(&std::fs::read(&err_path).unwrap_or_default()).into_owned(),
    }
}
