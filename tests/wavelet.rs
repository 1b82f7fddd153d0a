//! The wavelet pipeline end to end on the default scene: raytrace-transport (cube:32 pixel
//! rows, 64×64) → wavelet-encode (per-face Haar, significant coefficients per row) → relight with
//! K lighting terms, against the uncompressed cube relight of the same transport and against the
//! Mitsuba 3 reference.
//!
//! - With every coefficient kept and every lighting term used, the Haar product must equal the
//!   dense cube relight (the transform is orthonormal): 1e-5 relative, no pixel off in idiff.
//! - Compressed (`--keep-energy 0.9999`) with K = 1000 terms: within 1 % of the uncompressed
//!   relight and still within the first-light bound (2 %) of Mitsuba.
//! - K = 100: the lighting approximation costs more (measured ~4–5 % at 128×128 for this map):
//!   it must stay below 10 %, and above the K = 1000 error (fewer terms cannot be better here).

use relume_e2e::*;
use std::path::PathBuf;

fn relight(model: &PathBuf, out: &PathBuf, extra: &[&str]) {
    run_ok(cmd("relight").arg(model).arg("--env").arg(asset("envmaps/courtyard.exr")).args(extra).arg("-o").arg(out));
}

#[test]
fn haar_pipeline_matches_dense_and_reference() {
    let dir = scratch("wavelet_pipeline");
    let t = dir.join("T.npy");
    run_ok(
        cmd("raytrace-transport")
            .arg(asset("bunny/bunny_on_plane.gltf"))
            .args([
                "--rows",
                "pixels",
                "--basis",
                "cube:32",
                "--width",
                "64",
                "--height",
                "64",
                "--pixel-samples",
                "4",
                "--texel-samples",
                "1",
            ])
            .arg("-o")
            .arg(&t),
    );
    let dense = dir.join("dense.exr");
    relight(&t, &dense, &[]);

    // Lossless: every coefficient kept.
    let full = dir.join("full.npz");
    run_ok(cmd("wavelet-encode").arg(&t).args(["--keep-energy", "1"]).arg("-o").arg(&full));
    let full_img = dir.join("full.exr");
    relight(&full, &full_img, &[]);
    let c = compare(&full_img, &dense, None);
    assert!(c.rel_rmse <= 1e-5, "lossless Haar vs dense: rel RMSE {}", c.rel_rmse);
    let idiff = run_raw(
        std::process::Command::new("idiff").args(["-fail", "1e-4", "-failrelative", "1e-4"]).arg(&full_img).arg(&dense),
    );
    assert_eq!(idiff.status.code(), Some(0), "idiff lossless:\n{}", String::from_utf8_lossy(&idiff.stdout));

    // Compressed.
    let model = dir.join("T.npz");
    run_ok(cmd("wavelet-encode").arg(&t).args(["--keep-energy", "0.9999"]).arg("-o").arg(&model));
    let dense_bytes = std::fs::metadata(&t).unwrap().len() as f64;
    let model_bytes = std::fs::metadata(&model).unwrap().len() as f64;
    let mask = asset("refs/bunny_mask.exr");
    let mitsuba = asset("refs/bunny_courtyard_direct.exr");
    let mut errors = Vec::new();
    for k in ["1000", "100"] {
        let img = dir.join(format!("K{k}.exr"));
        relight(&model, &img, &["--terms", k, "--select", "transport"]);
        let vs_dense = compare(&img, &dense, Some(&mask));
        let vs_mitsuba = compare(&img, &mitsuba, Some(&mask));
        eprintln!(
            "haar:32 K={k}: rel RMSE vs uncompressed {:.4}, vs Mitsuba {:.4}; model {:.1}× smaller than dense",
            vs_dense.rel_rmse,
            vs_mitsuba.rel_rmse,
            dense_bytes / model_bytes
        );
        errors.push((vs_dense.rel_rmse, vs_mitsuba.rel_rmse));
        if k == "1000" {
            let out = idiff_masked(&img, &dense, &mask, 0.02, 0.02, 1.0, 0.3);
            assert!(
                matches!(out.status.code(), Some(0) | Some(1)),
                "idiff K=1000:\n{}",
                String::from_utf8_lossy(&out.stdout)
            );
        }
    }
    let (k1000, k100) = (errors[0], errors[1]);
    assert!(k1000.0 <= 0.01, "K=1000 vs uncompressed {}", k1000.0);
    assert!(k1000.1 <= 0.02, "K=1000 vs Mitsuba {}", k1000.1);
    assert!(k100.0 <= 0.10, "K=100 vs uncompressed {}", k100.0);
    assert!(k100.0 > k1000.0, "K=100 ({}) should be worse than K=1000 ({})", k100.0, k1000.0);
    assert!(dense_bytes / model_bytes >= 5.0, "model only {:.1}× smaller", dense_bytes / model_bytes);
}
