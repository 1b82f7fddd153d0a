//! First light, end to end: the default scene (bunny on a plane under `courtyard.exr`) through
//! raytrace-transport → relight in the cube and SH bases, pixel and vertex rows, against
//!
//! - the Mitsuba 3 reference `assets/refs/bunny_courtyard_direct.exr` (independent renderer,
//!   13312 spp, noise ≈ 0.36 % relative RMSE; box-reduced ×2 to our 128×128), and
//! - `mc-render` at the same resolution (our own independent path tracer),
//!
//! inside `assets/refs/bunny_mask.exr` (pixels fully covered, away from silhouettes and grazing
//! normals). 128×128 keeps the dense cube:32 pixel matrix at 400 MB and the suite quick; the
//! box reduction of the references is exact, so the comparison is as strict as at 256×256.

use relume_e2e::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const RES: &str = "128";

fn scene() -> PathBuf {
    asset("bunny/bunny_on_plane.gltf")
}
fn env() -> PathBuf {
    asset("envmaps/courtyard.exr")
}
fn mitsuba_direct() -> PathBuf {
    asset("refs/bunny_courtyard_direct.exr")
}
fn mask() -> PathBuf {
    asset("refs/bunny_mask.exr")
}

/// mc-render of the default scene (direct light, 128×128, 1024 spp), once for all tests, and
/// its own distance to the Mitsuba reference (its noise, plus Mitsuba's 0.36 %).
fn mc_reference() -> &'static (PathBuf, f64) {
    static REF: OnceLock<(PathBuf, f64)> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = scratch("first_light_mc");
        let out = dir.join("mc.exr");
        run_ok(
            cmd("mc-render")
                .arg(scene())
                .arg("--env")
                .arg(env())
                .args(["--width", RES, "--height", RES, "--spp", "1024", "--max-depth", "2", "--seed", "7"])
                .arg("-o")
                .arg(&out),
        );
        let noise = compare(&out, &mitsuba_direct(), Some(&mask())).rel_rmse;
        (out, noise)
    })
}

/// raytrace-transport → relight at `res`; returns the relit image.
fn transport_and_relight(name: &str, rows: &str, basis: &str, res: &str, extra: &[&str]) -> PathBuf {
    let dir = scratch(name);
    let t = dir.join("T.npy");
    let mut rt = cmd("raytrace-transport");
    rt.arg(scene()).args(["--rows", rows, "--basis", basis]).args(extra);
    if rows == "pixels" {
        rt.args(["--width", res, "--height", res, "--pixel-samples", "4"]);
    }
    run_ok(rt.arg("-o").arg(&t));
    assert!(t.exists() && dir.join("T.npy.json").exists(), "transport or its sidecar missing");
    let img = dir.join("relit.exr");
    let mut relight = cmd("relight");
    relight.arg(&t).arg("--env").arg(env()).arg("-o").arg(&img);
    if rows == "vertices" {
        relight.args(["--width", res, "--height", res, "--pixel-samples", "4"]);
    }
    run_ok(&mut relight);
    // The transport is 100s of MB; keep the image only.
    let _ = std::fs::remove_file(&t);
    img
}

/// Relative RMSE inside the mask against Mitsuba must be ≤ `max_rel`; against mc-render the
/// same allowance applies on top of mc-render's own noise, added in quadrature (independent
/// errors): rel_rmse(prt, mc)² ≤ noise_mc² + max_rel².
fn check(img: &Path, label: &str, max_rel: f64) {
    let mi = compare(img, &mitsuba_direct(), Some(&mask()));
    let (mc_img, noise_mc) = mc_reference();
    let mc = compare(img, mc_img, Some(&mask()));
    let max_vs_mc = (noise_mc * noise_mc + max_rel * max_rel).sqrt();
    eprintln!(
        "{label}: rel RMSE vs Mitsuba {:.4} (mean ratio {:.4}); vs mc-render {:.4} (mc-render's own \
         noise {:.4}, allowed {:.4})",
        mi.rel_rmse, mi.mean_ratio, mc.rel_rmse, noise_mc, max_vs_mc
    );
    assert!(mi.rel_rmse <= max_rel, "{label}: rel RMSE vs Mitsuba {} > {max_rel}", mi.rel_rmse);
    assert!(mc.rel_rmse <= max_vs_mc, "{label}: rel RMSE vs mc-render {} > {max_vs_mc}", mc.rel_rmse);
    // No bias: the mean over the mask within 1 % of the reference's.
    assert!((mi.mean_ratio - 1.0).abs() <= 0.01, "{label}: mean ratio vs Mitsuba {}", mi.mean_ratio);
}

/// idiff inside the mask: at most 2 % of the pixels off by more than 0.02 absolute and 5 %
/// relative, none by more than 0.5 (the map's radiance is ~0.7 on average; the references'
/// noise is ~0.4 %, so only a real error trips this).
fn check_idiff(img: &Path, label: &str) {
    let out = idiff_masked(img, &mitsuba_direct(), &mask(), 0.02, 0.05, 2.0, 0.5);
    assert!(
        matches!(out.status.code(), Some(0) | Some(1)),
        "{label}: idiff failed ({:?}):\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout)
    );
}

/// The uncompressed cube basis, pixel rows: the floor is 2 % against the reference
/// (measured: 0.65 %).
#[test]
fn cube32_pixel_rows_match_the_references() {
    let img = transport_and_relight("fl_cube32_pixels", "pixels", "cube:32", RES, &["--texel-samples", "1"]);
    check(&img, "cube:32 pixels", 0.02);
    check_idiff(&img, "cube:32 pixels");
}

/// SH order 10 (100 coefficients), pixel rows at 64×64 (the SH precompute evaluates 100
/// basis functions per ray; the reference is box-reduced ×4, as exact). Order 10 blurs the
/// lighting and the shadows, which for this soft map costs ~1 % (measured 1.1 % at 128×128):
/// the same 2 % bound holds.
#[test]
fn sh10_pixel_rows_match_the_references() {
    let img = transport_and_relight("fl_sh10_pixels", "pixels", "sh:10", "64", &["--texel-samples", "1"]);
    let mi = compare(&img, &mitsuba_direct(), Some(&mask()));
    eprintln!("sh:10 pixels 64×64: rel RMSE vs Mitsuba {:.4}, mean ratio {:.4}", mi.rel_rmse, mi.mean_ratio);
    assert!(mi.rel_rmse <= 0.02, "sh:10 pixels: rel RMSE vs Mitsuba {} > 0.02", mi.rel_rmse);
    assert!((mi.mean_ratio - 1.0).abs() <= 0.01, "sh:10 pixels: mean ratio {}", mi.mean_ratio);
    check_idiff(&img, "sh:10 pixels");
}

/// Vertex rows, rasterised by relight through the camera (Gouraud interpolation of the relit
/// vertices; the plane's 6 cm quads soften the contact shadow; measured 1.3 %).
#[test]
fn cube32_vertex_rows_match_the_references() {
    let img = transport_and_relight("fl_cube32_vertices", "vertices", "cube:32", RES, &["--texel-samples", "4"]);
    check(&img, "cube:32 vertices", 0.02);
    check_idiff(&img, "cube:32 vertices");
}
