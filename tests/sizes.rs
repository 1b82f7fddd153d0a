//! Impossible sizes are refused up front (issue 11, class 2): a huge `--width` used to start a
//! multi-terabyte write and leave a 2 GB temp file, `--width 1000000000000000000` wrapped the
//! row count of the `.npy` header, a huge cube resolution, image or gather count aborted on
//! allocation (exit 134) or panicked with "capacity overflow" (exit 101), and huge sample counts
//! ran forever. Every case here must exit 2 within seconds, name the flag and the number, and
//! leave no output and no temp file; `--max-bytes` refuses a normal run; a normal small run
//! still passes and says what it will write and hold.

use relume_e2e::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Nothing here may take longer: every refusal comes before the work.
const DEADLINE: Duration = Duration::from_secs(20);

/// A scratch directory with the inputs (a pixel-row cube:4 transport, a vertex-row sh:3
/// transport, the bunny scene, the courtyard map) and an empty `out/` for the outputs.
fn fixtures(name: &str) -> PathBuf {
    let dir = scratch(name);
    for f in ["bunny_on_plane.gltf", "bunny_on_plane.bin"] {
        std::fs::copy(asset(&format!("bunny/{f}")), dir.join(f)).unwrap();
    }
    std::fs::copy(asset("envmaps/courtyard.exr"), dir.join("env.exr")).unwrap();
    let golden = repo().join("tests/golden");
    for f in ["transport_cube4_pixels.npy", "transport_sh3_vertices.npy"] {
        std::fs::copy(golden.join(f), dir.join(f)).unwrap();
        std::fs::copy(golden.join(format!("{f}.json")), dir.join(format!("{f}.json"))).unwrap();
    }
    std::fs::create_dir_all(dir.join("out")).unwrap();
    dir
}

/// Runs `tool args…` in `dir` (stdout and stderr to files outside `out/`), killing it at the
/// deadline; returns the exit code (None: killed by a signal) and stderr.
fn run_in(dir: &Path, tool_name: &str, args: &[&str]) -> (Option<i32>, String, Duration) {
    let log = dir.join(format!("{tool_name}.stderr"));
    let mut command = Command::new(tool(tool_name));
    command
        .args(args)
        .current_dir(dir)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap());
    let start = Instant::now();
    let mut child = command.spawn().unwrap();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{tool_name} {args:?} still ran after {DEADLINE:?}: sizes must be refused up front");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status.code(), std::fs::read_to_string(&log).unwrap(), start.elapsed())
}

/// The case must exit 2 naming `flag` and `number`, with no panic or abort and nothing in
/// `out/` (no output, no sidecar, no temp file).
fn refused(dir: &Path, tool_name: &str, args: &[&str], flag: &str, number: &str) {
    let (code, stderr, took) = run_in(dir, tool_name, args);
    let case = format!("{tool_name} {}", args.join(" "));
    assert_eq!(code, Some(2), "{case}: exit {code:?} after {took:?}, stderr:\n{stderr}");
    assert!(!stderr.contains("panicked") && !stderr.contains("memory allocation"), "{case}: {stderr}");
    assert!(stderr.contains(flag), "{case}: the message does not name {flag}:\n{stderr}");
    assert!(stderr.contains(number), "{case}: the message does not give {number}:\n{stderr}");
    let left: Vec<_> = std::fs::read_dir(dir.join("out")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.is_empty(), "{case}: left {left:?} behind");
}

const SCENE: &str = "bunny_on_plane.gltf";
const PIXELS: &str = "transport_cube4_pixels.npy";
const VERTICES: &str = "transport_sh3_vertices.npy";

#[test]
fn raytrace_transport_refuses_impossible_sizes() {
    let dir = fixtures("sizes_raytrace");
    let rt = "raytrace-transport";
    let pixels = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = vec![SCENE, "--rows", "pixels", "--basis", "sh:3", "-o", "out/T.npy"];
        args.extend_from_slice(extra);
        args
    };
    let vertices = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = vec![SCENE, "--rows", "vertices", "-o", "out/T.npy"];
        args.extend_from_slice(extra);
        args
    };
    // The multi-terabyte write of the issue: refused by the free disk or --max-bytes.
    refused(&dir, rt, &pixels(&["--width", "100000000", "--height", "100000"]), "--width/--height", "100000000");
    // The row count of the .npy header used to wrap.
    refused(&dir, rt, &pixels(&["--width", "1000000000000000000", "--height", "1"]), "--width", "1000000000000000000");
    refused(&dir, rt, &pixels(&["--width", "1000000000000000000"]), "--width", "1000000000000000000");
    refused(&dir, rt, &pixels(&["--width", "1e18"]), "--width", "1e18");
    refused(&dir, rt, &pixels(&["--width", "18446744073709551616"]), "--width", "18446744073709551616");
    // Bases beyond their documented bounds (the allocation abort of cube:1048576).
    refused(&dir, rt, &vertices(&["--basis", "cube:1048576"]), "--basis", "1048576");
    refused(&dir, rt, &vertices(&["--basis", "cube:2048"]), "--basis", "1024");
    refused(&dir, rt, &vertices(&["--basis", "sh:65"]), "--basis", "64");
    // Sample counts beyond their bounds: these ran forever.
    for (flag, value) in [
        ("--pixel-samples", "100000000"),
        ("--texel-samples", "100000000"),
        ("--bounce-samples", "1000000000"),
        ("--brdf-samples", "1000000000"),
    ] {
        refused(&dir, rt, &pixels(&["--width", "8", flag, value]), flag, value);
    }
    // --max-bytes small enough to refuse a normal run, and a bad --max-bytes.
    refused(&dir, rt, &vertices(&["--basis", "sh:3", "--max-bytes", "1K"]), "--max-bytes", "1024");
    refused(&dir, rt, &vertices(&["--basis", "sh:3", "--max-bytes", "12X"]), "--max-bytes", "12X");
    refused(&dir, rt, &vertices(&["--basis", "sh:3", "--max-bytes", "0"]), "--max-bytes", "0");
}

#[test]
fn a_normal_run_states_its_sizes_and_passes() {
    let dir = fixtures("sizes_normal");
    let args = [SCENE, "--rows", "pixels", "--basis", "sh:3", "--width", "8", "-o", "out/T.npy"];
    let (code, stderr, _) = run_in(&dir, "raytrace-transport", &args);
    assert_eq!(code, Some(0), "{stderr}");
    // 8 × 8 pixels × 9 columns × 4 bytes of data (the bunny scene is grey: one channel), plus
    // the header; the statement adds a reserve for the sidecar.
    let data = 8 * 8 * 9 * 4;
    let line = stderr.lines().find(|l| l.contains("will write about")).unwrap_or_else(|| panic!("{stderr}"));
    let stated: u64 = line.split('(').nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let written = std::fs::metadata(dir.join("out/T.npy")).unwrap().len();
    assert!(written > data && written <= stated, "stated {stated}, wrote {written}: {line}");
    // Within an explicit budget it passes too, and --quiet silences the statement.
    let mut with_budget = args.to_vec();
    with_budget.extend(["--max-bytes", "1M", "--quiet"]);
    let (code, stderr, _) = run_in(&dir, "raytrace-transport", &with_budget);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(!stderr.contains("will write"), "{stderr}");
}

#[test]
fn mc_render_refuses_impossible_sizes() {
    let dir = fixtures("sizes_mc_render");
    let mc = "mc-render";
    let render = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = vec![SCENE, "--env", "env.exr", "-o", "out/x.exr", "--png", "out/x.png"];
        args.extend_from_slice(extra);
        args
    };
    // The allocation abort of a huge image.
    refused(&dir, mc, &render(&["--width", "10000000", "--height", "10000000"]), "--width/--height", "10000000");
    refused(&dir, mc, &render(&["--width", "1000000000000000000"]), "--width", "1000000000000000000");
    refused(&dir, mc, &render(&["--width", "8", "--spp", "100000000000"]), "--spp", "100000000000");
    refused(&dir, mc, &render(&["--width", "8", "--max-depth", "1000000000"]), "--max-depth", "1000000000");
    refused(&dir, mc, &render(&["--width", "8", "--max-bytes", "100"]), "--max-bytes", "100 bytes");
}

#[test]
fn relight_refuses_impossible_sizes() {
    let dir = fixtures("sizes_relight");
    let relight = |model: &'static str, extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = vec![model, "--env", "env.exr", "--scene", SCENE, "-o", "out/x.exr", "--png", "out/x.png"];
        args.extend_from_slice(extra);
        args
    };
    // Vertex rows: the image of a huge --width (the G-buffer allocation used to abort).
    let huge = ["--width", "1000000", "--height", "1000000"];
    refused(&dir, "relight", &relight(VERTICES, &huge), "--width/--height", "1000000");
    let wraps = ["--width", "4294967296", "--height", "4294967296"];
    refused(&dir, "relight", &relight(VERTICES, &wraps), "--width", "4294967296");
    refused(
        &dir,
        "relight",
        &relight(VERTICES, &["--width", "8", "--pixel-samples", "100000000"]),
        "--pixel-samples",
        "100000000",
    );
    // --frames used to reach Vec::with_capacity: "capacity overflow".
    let frames = ["--width", "8", "--frames", "18446744073709551615"];
    refused(&dir, "relight", &relight(VERTICES, &frames), "--frames", "18446744073709551615");
    refused(&dir, "relight", &relight(PIXELS, &["--max-bytes", "1K"]), "--max-bytes", "1024");
    // Pixel rows fix the image: a huge --width is a mismatch, refused as well.
    refused(&dir, "relight", &relight(PIXELS, &["--width", "100000000"]), "--width", "100000000");
}

#[test]
fn dtit_build_refuses_impossible_sizes() {
    let dir = scratch("sizes_dtit");
    for f in ["cornell_box.gltf", "cornell_box.bin"] {
        std::fs::copy(asset(&format!("cornell/{f}")), dir.join(f)).unwrap();
    }
    std::fs::create_dir_all(dir.join("out")).unwrap();
    let build = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = vec!["cornell_box.gltf", "--keep-top", "4", "-o", "out/d.npz"];
        args.extend_from_slice(extra);
        args
    };
    // The gather allocation abort of the issue.
    refused(&dir, "dtit-build", &build(&["--gathers", "1099511627776", "--width", "8"]), "--gathers", "1099511627776");
    refused(
        &dir,
        "dtit-build",
        &build(&["--gathers", "64", "--width", "100000000", "--height", "100000000"]),
        "--width/--height",
        "100000000",
    );
    // The largest gather count with the gather-to-gather matrix: terabytes, refused.
    let energy = [
        "cornell_box.gltf",
        "--keep-energy",
        "0.9",
        "--gathers",
        "1048576",
        "--bounces",
        "2",
        "--width",
        "8",
        "-o",
        "out/d.npz",
    ];
    refused(&dir, "dtit-build", &energy, "--gathers (1048576)", "bytes");
    refused(
        &dir,
        "dtit-build",
        &build(&["--gathers", "64", "--width", "8", "--pixel-samples", "1000000"]),
        "--pixel-samples",
        "1000000",
    );
    refused(
        &dir,
        "dtit-build",
        &build(&["--gathers", "64", "--width", "8", "--max-bytes", "1K"]),
        "--max-bytes",
        "1024",
    );
    let bounces = build(&["--gathers", "64", "--width", "8", "--bounces", "1000000000000"]);
    refused(&dir, "dtit-build", &bounces, "--bounces", "1000000000000");
}

#[test]
fn matrix_tools_refuse_impossible_sizes() {
    let dir = fixtures("sizes_matrix");
    refused(&dir, "cluster", &[PIXELS, "--k", "100000000", "-o", "out/l.npy"], "--k", "100000000");
    refused(
        &dir,
        "cluster",
        &[PIXELS, "--k", "4", "--max-iter", "1000000000", "-o", "out/l.npy"],
        "--max-iter",
        "1000000000",
    );
    refused(&dir, "cluster", &[PIXELS, "--k", "4", "--max-bytes", "1K", "-o", "out/l.npy"], "--max-bytes", "1024");
    refused(
        &dir,
        "pca-fit",
        &[PIXELS, "--mode", "pca", "--rank", "4", "--max-bytes", "1K", "-o", "out/m.npz"],
        "--max-bytes",
        "1024",
    );
    let we = "wavelet-encode";
    refused(
        &dir,
        we,
        &[PIXELS, "--keep-top", "8", "--chunk-mib", "100000000000000", "-o", "out/w.npz"],
        "--chunk-mib",
        "100000000000000",
    );
    refused(&dir, we, &[PIXELS, "--keep-top", "8", "--max-bytes", "1K", "-o", "out/w.npz"], "--max-bytes", "1024");
    refused(&dir, we, &["--env", "env.exr", "--basis", "cube:1048576", "-o", "out/e.npy"], "--basis", "1048576");
    refused(
        &dir,
        we,
        &["--env", "env.exr", "--basis", "cube:64", "--max-bytes", "1K", "-o", "out/e.npy"],
        "--max-bytes",
        "1024",
    );
}
