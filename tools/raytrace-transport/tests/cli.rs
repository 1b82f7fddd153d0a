//! The binary: exit codes, error messages, no output on failure, streaming to stdout.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_raytrace-transport");

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(rel)
}

/// A fresh scratch directory per test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("raytrace-transport-cli").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run raytrace-transport")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs a failing command and checks exit code 2, the message, and that nothing was written.
fn assert_fails(name: &str, args: &[&str], message: &[&str]) {
    let dir = scratch(name);
    let out = dir.join("T.npy");
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--quiet", "-o", out.to_str().unwrap()]);
    let o = run(&all);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    // Ours, or clap's for a value its parser refuses (`error: invalid value '0' for '--width …'`).
    assert!(err.starts_with("raytrace-transport: error: ") || err.starts_with("error: "), "{name}: {err}");
    for m in message {
        assert!(err.contains(m), "{name}: {err:?} should mention {m:?}");
    }
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "{name}: output left behind: {left:?}");
}

#[test]
fn bad_inputs_exit_2_name_the_problem_and_write_nothing() {
    let obj = asset("bunny/bunny.obj");
    let obj = obj.to_str().unwrap();
    assert_fails("bad-basis", &[obj, "--rows", "vertices", "--basis", "cube:12"], &["cube:12", "power of two"]);
    assert_fails("haar-basis", &[obj, "--rows", "vertices", "--basis", "haar:8"], &["haar:8"]);
    assert_fails("no-camera", &[obj, "--rows", "pixels", "--basis", "cube:4"], &["bunny.obj", "camera"]);
    assert_fails(
        "missing-scene",
        &["no/such/scene.gltf", "--rows", "vertices", "--basis", "cube:4"],
        &["no/such/scene.gltf"],
    );
    assert_fails(
        "zero-samples",
        &[obj, "--rows", "vertices", "--basis", "sh:3", "--texel-samples", "0"],
        &["--texel-samples"],
    );
    let gltf = asset("bunny/bunny_on_plane.gltf");
    let gltf = gltf.to_str().unwrap();
    assert_fails("zero-width", &[gltf, "--rows", "pixels", "--basis", "cube:4", "--width", "0"], &["--width"]);
}

#[test]
fn stream_to_stdout_needs_a_sidecar_file() {
    let o = run(&[asset("bunny/bunny.obj").to_str().unwrap(), "--rows", "vertices", "--basis", "cube:4", "-o", "-"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--sidecar"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

#[test]
fn streams_a_valid_npy_to_stdout_with_the_sidecar_first() {
    let dir = scratch("stream");
    let sidecar = dir.join("T.json");
    let mut child = Command::new(BIN)
        .args([asset("bunny/bunny.obj").to_str().unwrap(), "--rows", "vertices", "--basis", "cube:4", "--quiet"])
        .args(["--sidecar", sidecar.to_str().unwrap(), "-o", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut magic = [0u8; 6];
    stdout.read_exact(&mut magic).unwrap();
    // The first byte of data has arrived: the sidecar must already be in place.
    assert!(sidecar.exists(), "sidecar written after the data started");
    assert_eq!(&magic, b"\x93NUMPY");
    let mut rest = Vec::new();
    stdout.read_to_end(&mut rest).unwrap();
    let status = child.wait().unwrap();
    assert!(status.success());

    let mut bytes = magic.to_vec();
    bytes.extend(rest);
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(header.contains("'descr': '<f4'") && header.contains("'fortran_order': False"), "{header}");
    let vertices = 1839;
    assert!(header.contains(&format!("'shape': ({vertices}, 96)")), "{header}");
    let data = &bytes[10 + header_len..];
    assert_eq!(data.len(), vertices * 96 * 4);
    let values: Vec<f32> = data.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    assert!(values.iter().all(|v| v.is_finite() && *v >= 0.0));
    // No vertex sees more than its whole hemisphere (up to the noise of one jittered sample
    // per texel at R = 4, a few per cent).
    assert!(values.chunks_exact(96).all(|row| row.iter().map(|&x| x as f64).sum::<f64>() < 1.1));

    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&sidecar).unwrap()).unwrap();
    assert_eq!(json["kind"], "transport");
    assert_eq!(json["basis"]["kind"], "cube");
    assert_eq!(json["shape"], serde_json::json!([vertices, 96]));
    assert_eq!(json["albedo_applied"], false);
    assert_eq!(json["channels"], 1);
    assert!(Path::new(json["scene"]["path"].as_str().unwrap()).is_absolute());
    assert!(json["statistics"]["rays_traced"].as_u64().unwrap() > 0);
}

#[test]
fn writes_a_file_and_its_sidecar() {
    let dir = scratch("file");
    let out = dir.join("T.npy");
    let o = run(&[
        asset("bunny/bunny_on_plane.gltf").to_str().unwrap(),
        "--rows",
        "pixels",
        "--basis",
        "sh:3",
        "--width",
        "8",
        "--pixel-samples",
        "1",
        "--threads",
        "2",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("rays/s"), "summary line: {}", stderr(&o));
    let m = formats::npy::read_matrix(&out).unwrap();
    let side = formats::sidecar::read(&formats::sidecar::sidecar_path(&out)).unwrap();
    assert_eq!(side.shape, Some([m.rows, m.cols]));
    assert_eq!(m.cols, 9);
    assert!(side.albedo_applied);
    assert_eq!(side.parameters["threads"], 2);
    assert_eq!(side.parameters["integration_cube_resolution"], 8);
    match side.rows {
        Some(formats::sidecar::RowMeaning::Pixels { width, height, .. }) => {
            assert_eq!(width, 8);
            assert_eq!(m.rows, width * height * side.channels);
        }
        other => panic!("rows {other:?}"),
    }
}

#[test]
fn help_lists_every_flag() {
    let o = run(&["--help"]);
    assert!(o.status.success());
    let help = String::from_utf8(o.stdout).unwrap();
    for flag in [
        "--rows",
        "--basis",
        "--width",
        "--height",
        "--camera",
        "--pixel-samples",
        "--texel-samples",
        "--unshadowed",
        "--bounces",
        "--bounce-tolerance",
        "--bounce-samples",
        "--no-skip",
        "--seed",
        "--threads",
        "--quiet",
        "--sidecar",
        "--output",
        "--version",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
}

#[test]
fn auto_bounces_report_their_count_and_skips_in_the_sidecar() {
    let dir = scratch("bounces");
    let out = dir.join("T.npy");
    let o = run(&[
        asset("bunny/bunny_on_plane.gltf").to_str().unwrap(),
        "--rows",
        "vertices",
        "--basis",
        "cube:4",
        "--bounces",
        "auto",
        "--bounce-tolerance",
        "0.05",
        "--bounce-samples",
        "4",
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(formats::sidecar::sidecar_path(&out)).unwrap()).unwrap();
    let stats = &json["statistics"];
    let bounces = stats["bounces"].as_u64().unwrap();
    assert!(bounces >= 1, "{stats}");
    assert_eq!(stats["bounce_energy_fractions"].as_array().unwrap().len() as u64, bounces + 1);
    assert!(stats["pilot_rays"].as_u64().unwrap() > 0);
    assert!(stats["rays_skipped_unoccludable"].as_u64().unwrap() > 0);
    assert_eq!(json["parameters"]["bounces"]["auto"]["tolerance"], 0.05);
    // Grey scene: one channel even with bounces.
    assert_eq!(json["channels"], 1);
    assert_eq!(json["albedo_applied"], false);
}

#[test]
fn bad_bounce_flags_exit_2() {
    let obj = asset("bunny/bunny.obj");
    let obj = obj.to_str().unwrap();
    assert_fails(
        "bad-tolerance",
        &[obj, "--rows", "vertices", "--basis", "cube:4", "--bounces", "auto", "--bounce-tolerance", "2"],
        &["--bounce-tolerance"],
    );
    assert_fails(
        "unshadowed-bounces",
        &[obj, "--rows", "vertices", "--basis", "cube:4", "--bounces", "1", "--unshadowed"],
        &["--unshadowed"],
    );
    assert_fails(
        "zero-bounce-samples",
        &[obj, "--rows", "vertices", "--basis", "cube:4", "--bounces", "1", "--bounce-samples", "0"],
        &["--bounce-samples"],
    );
}

#[test]
fn glossy_flags_are_documented_and_checked() {
    let o = run(&["--help"]);
    let help = String::from_utf8(o.stdout).unwrap();
    for flag in ["--brdf-samples", "--brdf-sampling", "--mis-heuristic", "always Lambertian"] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
    let gltf = asset("bunny/bunny_on_plane.gltf");
    let gltf = gltf.to_str().unwrap();
    assert_fails(
        "zero-brdf-samples",
        &[gltf, "--rows", "pixels", "--basis", "cube:4", "--brdf-samples", "0"],
        &["--brdf-samples"],
    );
    // A value clap rejects: its usage error, exit 2.
    let o = run(&[gltf, "--rows", "pixels", "--basis", "cube:4", "--mis-heuristic", "max", "-o", "unused.npy"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--mis-heuristic"), "{}", stderr(&o));
}

/// The sidecar says which BRDF the rows use, and a Lambertian scene counts no glossy work.
#[test]
fn sidecar_names_the_brdfs_and_counts_glossy_work() {
    let dir = scratch("glossy");
    let out = dir.join("T.npy");
    let o = run(&[
        asset("bunny/bunny_on_plane.gltf").to_str().unwrap(),
        "--rows",
        "pixels",
        "--basis",
        "cube:4",
        "--width",
        "8",
        "--pixel-samples",
        "1",
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(formats::sidecar::sidecar_path(&out)).unwrap()).unwrap();
    let (parameters, stats) = (&json["parameters"], &json["statistics"]);
    assert_eq!(parameters["vertex_rows_brdf"], "lambertian");
    assert_eq!(parameters["glossy_materials"], serde_json::json!([]));
    assert_eq!(parameters["brdf_sampling"], "auto");
    assert_eq!(parameters["mis_heuristic"], "power");
    assert_eq!(stats["glossy_hits"], 0);
    assert_eq!(stats["glossy_samples"], 0);
    assert_eq!(stats["brdf_samples"], 0);
    assert!(stats["diffuse_hits"].as_u64().unwrap() > 0 && stats["diffuse_samples"].as_u64().unwrap() > 0);
}
