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
use std::path::PathBuf;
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

/// mc-render of the default scene (direct light, 128×128, 256 spp), once for all tests.
fn mc_reference() -> &'static PathBuf {
    static REF: OnceLock<PathBuf> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = scratch("first_light_mc");
        let out = dir.join("mc.exr");
        run_ok(cmd("mc-render").arg(scene()).arg("--env").arg(env()).args([
            "--width", RES, "--height", RES, "--spp", "256", "--max-depth", "2", "--seed", "7",
        ]).arg("-o").arg(&out));
        out
    })
}

/// raytrace-transport → relight; returns the relit image.
fn transport_and_relight(name: &str, rows: &str, basis: &str, extra: &[&str]) -> PathBuf {
    let dir = scratch(name);
    let t = dir.join("T.npy");
    run_ok(cmd("raytrace-transport").arg(scene()).args(["--rows", rows, "--basis", basis]).args(extra).arg("-o").arg(&t));
    assert!(t.exists() && dir.join("T.npy.json").exists(), "transport or its sidecar missing");
    let img = dir.join("relit.exr");
    let mut relight = cmd("relight");
    relight.arg(&t).arg("--env").arg(env()).arg("-o").arg(&img);
    if rows == "vertices" {
        relight.args(["--width", RES, "--height", RES, "--pixel-samples", "4"]);
    }
    run_ok(&mut relight);
    // The transport is 100s of MB; keep the image only.
    let _ = std::fs::remove_file(&t);
    img
}

fn check(img: &PathBuf, label: &str, max_vs_mitsuba: f64, max_vs_mc: f64) {
    let mi = compare(img, &mitsuba_direct(), Some(&mask()));
    let mc = compare(img, mc_reference(), Some(&mask()));
    eprintln!(
        "{label}: rel RMSE vs Mitsuba {:.4} (mean ratio {:.4}), vs mc-render {:.4} (mean ratio {:.4})",
        mi.rel_rmse, mi.mean_ratio, mc.rel_rmse, mc.mean_ratio
    );
    assert!(mi.rel_rmse <= max_vs_mitsuba, "{label}: rel RMSE vs Mitsuba {} > {max_vs_mitsuba}", mi.rel_rmse);
    assert!(mc.rel_rmse <= max_vs_mc, "{label}: rel RMSE vs mc-render {} > {max_vs_mc}", mc.rel_rmse);
}

/// The uncompressed cube basis, pixel rows: the floor is 2 % against the reference.
#[test]
fn cube32_pixel_rows_match_the_references() {
    let img = transport_and_relight("fl_cube32_pixels", "pixels", "cube:32", &[
        "--width", RES, "--height", RES, "--pixel-samples", "4", "--texel-samples", "1",
    ]);
    check(&img, "cube:32 pixels", 0.02, 0.02);
    // idiff inside the mask: no pixel off by more than 10 %, at most 1 % of them by more than 3 %.
    let out = idiff_masked(&img, &mitsuba_direct(), &mask(), 0.01, 0.03, 1.0, 0.5);
    assert!(out.status.code() == Some(0) || out.status.code() == Some(1),
        "idiff failed:\n{}", String::from_utf8_lossy(&out.stdout));
}
