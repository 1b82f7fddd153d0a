//! Per-stage regression tests: each stage is rerun on the *golden* output of the stage before
//! it and compared with its own golden file (`tests/golden/`, made by `tests/golden/regen.sh`).
//! A change in one stage fails here, at that stage, even when its effect downstream would be
//! small. These pin behaviour, not correctness — correctness is pinned against analytic cases and
//! independent references elsewhere — so the tolerance only absorbs floating-point
//! reassociation: 1e-5 of the largest golden value.

use formats::image::{read_rgb, RgbImage};
use formats::npy::read_matrix;
use relume_e2e::*;
use std::path::{Path, PathBuf};

fn golden(name: &str) -> PathBuf {
    repo().join("tests/golden").join(name)
}

fn assert_close(label: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{label}: {} values, golden has {}", got.len(), want.len());
    let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-30);
    let (mut worst, mut at) = (0.0f32, 0);
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let d = (g - w).abs();
        if d > worst {
            worst = d;
            at = i;
        }
    }
    assert!(
        worst <= 1e-5 * scale,
        "{label}: value {at} is {} but golden {} (|Δ| {worst:e} > 1e-5 × {scale})",
        got[at],
        want[at]
    );
}

fn flat(img: &RgbImage) -> Vec<f32> {
    img.pixels.iter().flatten().copied().collect()
}

fn same_image(label: &str, got: &Path, want: &Path) {
    let (g, w) = (read_rgb(got).unwrap(), read_rgb(want).unwrap());
    assert_eq!((g.width, g.height), (w.width, w.height), "{label}: size");
    assert_close(label, &flat(&g), &flat(&w));
}

fn transport_stage(name: &str, args: &[&str]) {
    let dir = scratch(&format!("stage_{name}"));
    let out = dir.join("T.npy");
    run_ok(cmd("raytrace-transport").arg(asset("bunny/bunny_on_plane.gltf")).args(args).arg("-o").arg(&out));
    let (got, want) = (read_matrix(&out).unwrap(), read_matrix(&golden(&format!("{name}.npy"))).unwrap());
    assert_eq!((got.rows, got.cols), (want.rows, want.cols), "{name}: shape");
    assert_close(name, &got.data, &want.data);
}

#[test]
fn raytrace_transport_sh3_vertices() {
    transport_stage(
        "transport_sh3_vertices",
        &["--rows", "vertices", "--basis", "sh:3", "--texel-samples", "1", "--seed", "0"],
    );
}

#[test]
fn raytrace_transport_cube4_pixels() {
    transport_stage(
        "transport_cube4_pixels",
        &[
            "--rows",
            "pixels",
            "--basis",
            "cube:4",
            "--width",
            "16",
            "--height",
            "16",
            "--pixel-samples",
            "4",
            "--texel-samples",
            "1",
            "--seed",
            "0",
        ],
    );
}

/// relight reads the golden transport: its sidecar names the scene by absolute path, which
/// differs between checkouts, so the test points relight at the scene with `--scene` (the
/// content hash is still checked).
fn relight_stage(name: &str, transport: &str, extra: &[&str]) {
    let dir = scratch(&format!("stage_{name}"));
    let out = dir.join("out.exr");
    run_ok(
        cmd("relight")
            .arg(golden(transport))
            .arg("--env")
            .arg(asset("envmaps/courtyard.exr"))
            .arg("--scene")
            .arg(asset("bunny/bunny_on_plane.gltf"))
            .args(extra)
            .arg("-o")
            .arg(&out),
    );
    same_image(name, &out, &golden(&format!("{name}.exr")));
}

#[test]
fn relight_cube4_pixels() {
    relight_stage("relight_cube4_pixels", "transport_cube4_pixels.npy", &[]);
}

#[test]
fn relight_sh3_vertices() {
    relight_stage(
        "relight_sh3_vertices",
        "transport_sh3_vertices.npy",
        &["--width", "32", "--height", "32", "--pixel-samples", "4"],
    );
}

#[test]
fn mc_render_32() {
    let dir = scratch("stage_mc_render_32");
    let out = dir.join("mc.exr");
    run_ok(
        cmd("mc-render")
            .arg(asset("bunny/bunny_on_plane.gltf"))
            .arg("--env")
            .arg(asset("envmaps/courtyard.exr"))
            .args(["--width", "32", "--height", "32", "--spp", "16", "--max-depth", "2", "--seed", "3"])
            .arg("-o")
            .arg(&out),
    );
    same_image("mc_render_32", &out, &golden("mc_render_32.exr"));
}
