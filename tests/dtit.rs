//! Direct-to-indirect transfer end to end on the Cornell box: `dtit-build` (64×64 view samples,
//! 1024 gathers, 8 bounces, 256 Haar coefficients per row) → `relight DTIT.npz --lights` for two
//! lights used nowhere else in relume (a point light low and to the left, a warm spot aimed at
//! the back-left floor), against `mc-render` (independent path tracer; full global illumination
//! and direct light rendered separately, indirect = full − direct) inside
//! `assets/refs/cornell_mask.exr`.
//!
//! The reference's noise is measured in the run: the full image is the mean of two renders of
//! independent seeds, a and b, whose difference gives its noise (rel RMSE of the mean =
//! rel RMSE(a, b) / 2). A DTIT image must satisfy rel_rmse² ≤ noise² + budget², the budget
//! being DTIT's own error at this size (measured against 4× longer mc-render renders, see the
//! constants) times a margin of 1.3.
//!
//! Energy: in a diffuse enclosure of albedo ≤ ρ_max each bounce carries at most ρ_max of the
//! previous bounce's power, so indirect power ≤ ρ_max/(1 − ρ_max) × direct power (Neumann
//! series of the rendering equation). The image means are a projected-area sample of the
//! visible surfaces, so the test checks the image mean of indirect against that bound on the
//! direct image mean, and — tighter, and independent of the view — that DTIT's indirect has no
//! more energy than mc-render's beyond the reference noise.

use formats::image::{read_rgb, write_exr, RgbImage};
use relume_e2e::*;
use std::path::{Path, PathBuf};

const RES: &str = "64";
/// Per frame: the two test lights (world metres, the conventions of docs/CONVENTIONS.md).
const LIGHTS: &str = r#"[
 [{"type": "point", "name": "test-point", "position": [0.17, 0.33, 0.41], "intensity": 0.4}],
 [{"type": "spot", "name": "test-spot", "position": [0.40, 0.50, 0.20], "direction": [-0.15, -0.5, 0.2],
   "color": [1, 0.85, 0.7], "intensity": 0.8, "innerConeAngle": 0.5, "outerConeAngle": 0.8}]
]"#;
/// Paths per pixel of each of the two full-GI mc-render renders (their mean is the reference).
const MC_SPP: &str = "128";

/// DTIT's own error at this configuration, per frame: (total, indirect), the rel RMSE in the
/// mask against mc-render with the reference's noise removed in quadrature, √(rmse² − noise²):
/// measured 0.0696 (noise 0.0452) and 0.1419 (0.1110) for the point light, 0.1502 (0.0990) and
/// 0.2466 (0.1837) for the spot, i.e. 0.053, 0.088 | 0.113, 0.165, rounded up below. (Before the
/// exact near-field kernel the indirect light was 11 % dark here and these were 0.086, 0.188 |
/// 0.135, 0.203.) What remains is the 1024-gather discretisation and Haar truncation (mean ratio
/// 0.963 for the point light's indirect), and for the spot mostly its direct light's sharp cone
/// and shadow edges, box-filtered by 4 view samples per pixel here.
const MEASURED: [(f64, f64); 2] = [(0.06, 0.10), (0.12, 0.17)];
const MARGIN: f64 = 1.3;

fn sub(a: &RgbImage, b: &RgbImage) -> RgbImage {
    let pixels = a.pixels.iter().zip(&b.pixels).map(|(x, y)| [x[0] - y[0], x[1] - y[1], x[2] - y[2]]).collect();
    RgbImage { width: a.width, height: a.height, pixels }
}

fn mean_of(a: &RgbImage, b: &RgbImage) -> RgbImage {
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| [0.5 * (x[0] + y[0]), 0.5 * (x[1] + y[1]), 0.5 * (x[2] + y[2])])
        .collect();
    RgbImage { width: a.width, height: a.height, pixels }
}

fn save(dir: &Path, name: &str, image: &RgbImage) -> PathBuf {
    let p = dir.join(name);
    write_exr(&p, image).unwrap();
    p
}

/// mc-render of frame `frame` of `lights`.
fn mc(dir: &Path, lights: &Path, frame: usize, depth: &str, spp: &str, seed: u64) -> RgbImage {
    let out = dir.join(format!("mc_f{frame}_d{depth}_s{seed}.exr"));
    run_ok(
        cmd("mc-render")
            .arg(asset("cornell/cornell_box.gltf"))
            .arg("--lights")
            .arg(lights)
            .args([
                "--light-frame",
                &frame.to_string(),
                "--width",
                RES,
                "--height",
                RES,
                "--spp",
                spp,
                "--max-depth",
                depth,
                "--seed",
                &seed.to_string(),
            ])
            .arg("-o")
            .arg(&out),
    );
    read_rgb(&out).unwrap()
}

/// The largest albedo component of the scene's materials (glTF baseColorFactor).
fn max_albedo(gltf: &Path) -> f64 {
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(gltf).unwrap()).unwrap();
    json["materials"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|m| m["pbrMetallicRoughness"]["baseColorFactor"].as_array().unwrap()[..3].to_vec())
        .map(|v| v.as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn dtit_relights_two_new_lights_like_mc_render() {
    let dir = scratch("dtit");
    let scene = asset("cornell/cornell_box.gltf");
    let mask = asset("refs/cornell_mask.exr");
    let model = dir.join("dtit.npz");
    run_ok(
        cmd("dtit-build")
            .arg(&scene)
            .args([
                "--gathers",
                "1024",
                "--width",
                RES,
                "--height",
                RES,
                "--pixel-samples",
                "4",
                "--bounces",
                "8",
                "--keep-top",
                "256",
                "--seed",
                "0",
            ])
            .arg("-o")
            .arg(&model),
    );
    let lights = dir.join("lights.json");
    std::fs::write(&lights, LIGHTS).unwrap();
    let relit = dir.join("relit.exr");
    run_ok(cmd("relight").arg(&model).arg("--lights").arg(&lights).arg("-o").arg(&relit));

    let rho = max_albedo(&scene);
    assert!(rho > 0.0 && rho < 1.0, "max albedo {rho}");
    let mut failures = Vec::new();
    for (frame, (total_err, indirect_err)) in MEASURED.iter().enumerate() {
        let image = |component: &str| dir.join(format!("relit.{frame:03}{component}.exr"));
        let (total, direct, indirect) = (image(""), image(".direct"), image(".indirect"));

        let (a, b) = (mc(&dir, &lights, frame, "-1", MC_SPP, 1), mc(&dir, &lights, frame, "-1", MC_SPP, 2));
        let mc_direct = mc(&dir, &lights, frame, "2", "16", 3);
        let ref_full = save(&dir, &format!("ref_f{frame}_full.exr"), &mean_of(&a, &b));
        let ref_indirect =
            save(&dir, &format!("ref_f{frame}_indirect.exr"), &sub(&read_rgb(&ref_full).unwrap(), &mc_direct));
        let (a_path, b_path) = (save(&dir, "a.exr", &a), save(&dir, "b.exr", &b));
        let noise_full = compare(&a_path, &b_path, Some(&mask)).rel_rmse / 2.0;
        let (ai, bi) = (save(&dir, "ai.exr", &sub(&a, &mc_direct)), save(&dir, "bi.exr", &sub(&b, &mc_direct)));
        let noise_indirect = compare(&ai, &bi, Some(&mask)).rel_rmse / 2.0;

        for (what, test, reference, noise, measured) in [
            ("total", &total, &ref_full, noise_full, *total_err),
            ("indirect", &indirect, &ref_indirect, noise_indirect, *indirect_err),
        ] {
            let c = compare(test, reference, Some(&mask));
            let allowed = (noise * noise + (MARGIN * measured).powi(2)).sqrt();
            eprintln!(
                "frame {frame} {what}: rel RMSE {:.4} (mean ratio {:.4}) vs mc-render; its noise {noise:.4}, allowed {allowed:.4}",
                c.rel_rmse, c.mean_ratio
            );
            if c.rel_rmse > allowed {
                failures.push(format!("frame {frame} {what}: rel RMSE {:.4} > {allowed:.4}", c.rel_rmse));
            }
            // No energy beyond the reference's: the mean ratio may exceed 1 by the noise of the
            // reference's mean (≪ its per-pixel noise) plus the method's error.
            if c.mean_ratio > 1.0 + allowed {
                failures.push(format!("frame {frame} {what}: mean ratio {:.4} > 1 + {allowed:.4}", c.mean_ratio));
            }
            // idiff on the masked images: at most 5 % of the pixels off by more than 3× the
            // allowed RMSE (absolute, at the reference's mean) and 50 % relative, none by more
            // than the reference's brightest pixel.
            let r = read_rgb(reference).unwrap();
            let mean = r.pixels.iter().flatten().map(|&v| f64::from(v)).sum::<f64>() / (3 * r.pixels.len()) as f64;
            let peak = r.pixels.iter().flatten().fold(0.0f32, |m, &v| m.max(v)) as f64;
            let out = idiff_masked(test, reference, &mask, 3.0 * allowed * mean, 0.5, 5.0, peak);
            if out.status.code() != Some(0) && out.status.code() != Some(1) {
                failures.push(format!(
                    "frame {frame} {what}: idiff failed ({}):\n{}",
                    out.status,
                    String::from_utf8_lossy(&out.stdout)
                ));
            }
        }

        // Energy: finite, non-negative indirect light, within the albedo's bound of the direct.
        let ind = read_rgb(&indirect).unwrap();
        assert!(ind.pixels.iter().flatten().all(|v| v.is_finite() && *v >= 0.0), "frame {frame}: indirect ≥ 0, finite");
        let ratio = compare(&indirect, &direct, None).mean_ratio;
        let bound = rho / (1.0 - rho);
        eprintln!("frame {frame}: mean indirect / mean direct {ratio:.4} (albedo bound {bound:.4})");
        if !(ratio > 0.0 && ratio <= bound) {
            failures.push(format!("frame {frame}: indirect/direct {ratio:.4} outside (0, {bound:.4}]"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
