//! The `mc-render` binary: exit codes, error messages, outputs and sidecar.

mod common;

use common::asset;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn mc_render(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mc-render")).args(args).output().expect("runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mc-render-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn help_renders_every_flag() {
    let out = mc_render(&["--help"]);
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    for flag in [
        "--env",
        "--lights",
        "--light-frame",
        "--scene-lights",
        "--rotate-y",
        "--width",
        "--height",
        "--camera",
        "--spp",
        "--max-depth",
        "--seed",
        "--threads",
        "--quiet",
        "--output",
        "--png",
        "--exposure",
        "--sidecar-stats",
        "--version",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
}

#[test]
fn scene_without_camera_is_a_usage_error_and_writes_nothing() {
    let dir = temp_dir("nocam");
    let out_exr = dir.join("out.exr");
    let out = mc_render(&[
        s(&asset("bunny/bunny.obj")),
        "--env",
        s(&asset("envmaps/courtyard.exr")),
        "--quiet",
        "-o",
        s(&out_exr),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.starts_with("mc-render: error:") && err.contains("bunny.obj") && err.contains("camera"), "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no output, no temporary file");
}

#[test]
fn nan_in_the_environment_is_an_error_naming_the_file() {
    let dir = temp_dir("nan");
    let env = dir.join("nan_env.exr");
    // formats refuses to write NaN, so write the bad file with the exr crate directly.
    exr::prelude::write_rgb_file(&env, 16, 8, |x, y| {
        if (x, y) == (3, 2) {
            (f32::NAN, 0.0, 0.0)
        } else {
            (1.0f32, 1.0f32, 1.0f32)
        }
    })
    .unwrap();
    let out_exr = dir.join("out.exr");
    let out = mc_render(&[s(&asset("bunny/bunny_on_plane.gltf")), "--env", s(&env), "--quiet", "-o", s(&out_exr)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("nan_env.exr"), "{err}");
    assert!(!out_exr.exists());
}

#[test]
fn bad_max_depth_is_a_usage_error() {
    let dir = temp_dir("depth");
    let out_exr = dir.join("out.exr");
    let out = mc_render(&[
        s(&asset("bunny/bunny_on_plane.gltf")),
        "--env",
        s(&asset("envmaps/courtyard.exr")),
        "--max-depth",
        "0",
        "-o",
        s(&out_exr),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-depth"));
    assert!(!out_exr.exists());
}

#[test]
fn renders_an_exr_png_and_sidecar_independent_of_threads() {
    let dir = temp_dir("ok");
    let run = |threads: &str, name: &str| {
        let out_exr = dir.join(format!("{name}.exr"));
        let out_png = dir.join(format!("{name}.png"));
        let out = mc_render(&[
            s(&asset("bunny/bunny_on_plane.gltf")),
            "--env",
            s(&asset("envmaps/courtyard.exr")),
            "--rotate-y",
            "-90",
            "--width",
            "24",
            "--height",
            "16",
            "--spp",
            "4",
            "--max-depth",
            "3",
            "--seed",
            "5",
            "--threads",
            threads,
            "--quiet",
            "--sidecar-stats",
            "-o",
            s(&out_exr),
            "--png",
            s(&out_png),
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stats: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stats JSON on stdout");
        assert!(stats["rays"].as_u64().unwrap() >= 24 * 16 * 4);
        assert!(out_png.exists());
        out_exr
    };
    let one = run("1", "one");
    let two = run("2", "two");
    let a = formats::image::read_rgb(&one).unwrap();
    let b = formats::image::read_rgb(&two).unwrap();
    assert_eq!((a.width, a.height), (24, 16));
    assert_eq!(a, b, "the image must not depend on the thread count");

    let sidecar = formats::sidecar::read(&formats::sidecar::sidecar_path(&one)).unwrap();
    assert_eq!(sidecar.kind, "image");
    assert_eq!(sidecar.channels, 3);
    let scene = formats::scene::Scene::load(&asset("bunny/bunny_on_plane.gltf")).unwrap();
    assert_eq!(sidecar.scene.unwrap().content_hash, scene.content_hash);
    assert_eq!(sidecar.parameters["spp"], 4);
    assert_eq!(sidecar.parameters["max_depth"], 3);
    assert_eq!(sidecar.parameters["seed"], 5);
    assert!(sidecar.statistics["seconds"].as_f64().unwrap() > 0.0);
}

#[test]
fn scene_lights_light_the_cornell_box_without_an_environment() {
    let dir = temp_dir("cornell");
    let out_exr = dir.join("cornell.exr");
    let out = mc_render(&[
        s(&asset("cornell/cornell_box.gltf")),
        "--width",
        "8",
        "--height",
        "8",
        "--spp",
        "1",
        "--quiet",
        "-o",
        s(&out_exr),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let image = formats::image::read_rgb(&out_exr).unwrap();
    assert!(image.pixels.iter().any(|p| p[0] > 0.0), "the point light must light the box");
    let sidecar = formats::sidecar::read(&formats::sidecar::sidecar_path(&out_exr)).unwrap();
    assert_eq!(sidecar.parameters["punctual_lights"].as_array().map(Vec::len), Some(1));
    assert!(sidecar.parameters["environment"].is_null());
}

#[test]
fn no_light_at_all_is_a_usage_error() {
    let dir = temp_dir("nolight");
    let out_exr = dir.join("out.exr");
    let out = mc_render(&[s(&asset("bunny/bunny_on_plane.gltf")), "--quiet", "-o", s(&out_exr)]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bunny_on_plane.gltf") && err.contains("--env") && err.contains("--lights"), "{err}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
}

#[test]
fn lights_file_frames_replace_the_scene_lights_and_a_missing_frame_is_an_error() {
    let dir = temp_dir("lightsfile");
    let lights = dir.join("LIGHTS.json");
    // Frame 0: dark (no lights); frame 1: a point light under the ceiling.
    std::fs::write(&lights, r#"[[], [{"type": "point", "position": [0.278, 0.5, 0.279], "intensity": 0.3}]]"#).unwrap();
    let render_frame = |frame: &str, name: &str| {
        let out_exr = dir.join(format!("{name}.exr"));
        let out = mc_render(&[
            s(&asset("cornell/cornell_box.gltf")),
            "--lights",
            s(&lights),
            "--light-frame",
            frame,
            "--width",
            "8",
            "--height",
            "8",
            "--spp",
            "1",
            "--quiet",
            "-o",
            s(&out_exr),
        ]);
        (out, out_exr)
    };
    let (out, exr) = render_frame("1", "lit");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(formats::image::read_rgb(&exr).unwrap().pixels.iter().any(|p| p[1] > 0.0));
    // A dark frame and no environment: nothing emits light.
    let (out, exr) = render_frame("0", "dark");
    assert_eq!(out.status.code(), Some(2));
    assert!(!exr.exists());
    let (out, exr) = render_frame("2", "missing");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("LIGHTS.json") && err.contains("2 frame"), "{err}");
    assert!(!exr.exists());
}

/// `--width` alone follows the camera's aspect ratio, as in every tool (it used to give
/// W × 256 whatever the camera).
#[test]
fn width_alone_takes_the_height_from_the_camera_aspect_ratio() {
    let dir = temp_dir("aspect");
    let text = std::fs::read_to_string(asset("bunny/bunny_on_plane.gltf")).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["cameras"][0]["perspective"]["aspectRatio"] = serde_json::json!(2.0);
    let scene = dir.join("wide.gltf");
    std::fs::write(&scene, serde_json::to_string(&json).unwrap()).unwrap();
    std::fs::copy(asset("bunny/bunny_on_plane.bin"), dir.join("bunny_on_plane.bin")).unwrap();
    let env = asset("envmaps/courtyard.exr");
    let size_of = |extra: &[&str], name: &str| {
        let out_exr = dir.join(name);
        let mut args = vec![s(&scene), "--env", s(&env), "--spp", "1", "--quiet", "-o", s(&out_exr)];
        args.extend_from_slice(extra);
        let out = mc_render(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let image = formats::image::read_rgb(&out_exr).unwrap();
        (image.width, image.height)
    };
    assert_eq!(size_of(&["--width", "16"], "w.exr"), (16, 8));
    assert_eq!(size_of(&["--height", "6"], "h.exr"), (12, 6));
    assert_eq!(size_of(&["--width", "5", "--height", "7"], "wh.exr"), (5, 7));
}
