//! The binary: exit codes, error messages, no output on failure, a small model end to end.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_dtit-build");

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(rel)
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dtit-build-cli").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run dtit-build")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs a failing command into an empty directory: exit code 2, the message, nothing written.
fn assert_fails(name: &str, args: &[&str], message: &[&str]) {
    let dir = scratch(name);
    let out = dir.join("DTIT.npz");
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--quiet", "-o", out.to_str().unwrap()]);
    let o = run(&all);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    for m in message {
        assert!(err.contains(m), "{name}: {err:?} should mention {m:?}");
    }
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
    assert!(left.is_empty(), "{name}: output left behind: {left:?}");
}

/// The Cornell box without its camera (same buffers, next to a copy of the .bin).
fn cornell_without_camera(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(asset("cornell/cornell_box.gltf")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json.as_object_mut().unwrap().remove("cameras");
    for node in json["nodes"].as_array_mut().unwrap() {
        node.as_object_mut().unwrap().remove("camera");
    }
    std::fs::copy(asset("cornell/cornell_box.bin"), dir.join("cornell_box.bin")).unwrap();
    let path = dir.join("no_camera.gltf");
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    path
}

#[test]
fn bad_inputs_exit_2_name_the_problem_and_write_nothing() {
    let cornell = asset("cornell/cornell_box.gltf");
    let cornell = cornell.to_str().unwrap();
    let unlit = asset("bunny/bunny_on_plane.gltf");
    assert_fails(
        "no-lights",
        &[unlit.to_str().unwrap(), "--gathers", "16", "--keep-top", "4"],
        &["bunny_on_plane.gltf", "light"],
    );
    let dir = scratch("no-camera-scene");
    let no_camera = cornell_without_camera(&dir);
    assert_fails(
        "no-camera",
        &[no_camera.to_str().unwrap(), "--gathers", "16", "--keep-top", "4"],
        &["no_camera.gltf", "camera"],
    );
    assert_fails(
        "bad-gathers",
        &[cornell, "--gathers", "1000", "--keep-top", "4"],
        &["--gathers", "1000 gathers", "power of 4"],
    );
    assert_fails("gathers-not-square", &[cornell, "--gathers", "32", "--keep-top", "4"], &["power of 4"]);
    assert_fails("no-keep", &[cornell, "--gathers", "16"], &["--keep-top", "--keep-energy"]);
    assert_fails(
        "both-keeps",
        &[cornell, "--gathers", "16", "--keep-top", "4", "--keep-energy", "0.9"],
        &["--keep-energy"],
    );
    assert_fails(
        "zero-keep",
        &[cornell, "--gathers", "16", "--keep-top", "0"],
        &["--keep-top", "top 0 coefficients keeps nothing"],
    );
    assert_fails(
        "bad-energy",
        &[cornell, "--gathers", "16", "--keep-energy", "1.5"],
        &["--keep-energy", "energy fraction 1.5"],
    );
    assert_fails(
        "pixel-samples",
        &[cornell, "--gathers", "16", "--keep-top", "4", "--pixel-samples", "3"],
        &["--pixel-samples", "3 pixel samples", "square"],
    );
    assert_fails(
        "transfer-samples",
        &[cornell, "--gathers", "16", "--keep-top", "4", "--pixel-samples", "4", "--transfer-samples", "5"],
        &["--transfer-samples", "5 transfer samples"],
    );
    assert_fails(
        "zero-bounces",
        &[cornell, "--gathers", "16", "--keep-top", "4", "--bounces", "0"],
        &["--bounces", "0 bounces"],
    );
    assert_fails(
        "missing-scene",
        &["no/such/scene.gltf", "--gathers", "16", "--keep-top", "4"],
        &["no/such/scene.gltf"],
    );
    assert_fails("bad-threads", &[cornell, "--gathers", "16", "--keep-top", "4", "--threads", "x"], &["--threads"]);
}

#[test]
fn a_small_model_is_written_with_its_sidecar_and_the_same_bytes_at_any_thread_count() {
    let dir = scratch("small");
    let cornell = asset("cornell/cornell_box.gltf");
    let make = |threads: &str, name: &str| {
        let out = dir.join(name);
        let o = run(&[
            cornell.to_str().unwrap(),
            "--gathers",
            "64",
            "--width",
            "8",
            "--bounces",
            "2",
            "--keep-top",
            "8",
            "--threads",
            threads,
            "--quiet",
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        out
    };
    let one = make("1", "a.npz");
    let two = make("2", "b.npz");
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
    // --threads 0 means all cores, as in every tool.
    let all = make("0", "c.npz");
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&all).unwrap());
    let sidecar = formats::sidecar::read_for(&one, None).unwrap();
    assert_eq!(sidecar.kind, "dtit");
    assert_eq!(sidecar.shape, Some([64, 64]));
    assert!(!sidecar.albedo_applied);
    let scene = formats::scene::Scene::load(&cornell).unwrap();
    assert_eq!(sidecar.scene.unwrap().content_hash, scene.content_hash);
    let model = dtit_build::DtitModel::load(&one).unwrap();
    assert_eq!((model.view.width, model.view.height, model.view.samples_per_pixel), (8, 8, 4));
    assert!(model.final_gather.indptr.windows(2).all(|w| w[1] - w[0] <= 8));
    assert_eq!(model.bounce.as_ref().map(|k| k.rows), Some(64));
}

#[test]
fn help_lists_every_flag() {
    let o = run(&["--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--gathers",
        "--width",
        "--height",
        "--pixel-samples",
        "--transfer-samples",
        "--bounces",
        "--keep-top",
        "--keep-energy",
        "--seed",
        "--threads",
        "--quiet",
        "--version",
        "--output",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
}
