//! Interreflections and glossy pixel rows, end to end: raytrace-transport (`--bounces N`,
//! glossy GGX rows) → relight under `courtyard.exr`, against `mc-render` at the matching path
//! depth (Mitsuba's `max_depth`: 2 = direct light, N + 2 = N bounces) and against the Mitsuba 3
//! one-bounce reference, inside `assets/refs/bunny_mask.exr`, at 64×64 (references and mask
//! box-reduced, which is exact).
//!
//! ## What discriminates
//!
//! Bounce light is a tenth of this scene's image (the mean rises 9.8 % from depth 2 to 3 and
//! 12.6 % to depth 5), about twice the per-pixel noise, so a full-image RMSE bound set from the
//! noise can barely tell 3 bounces from 1 (relit(1) against mc-render(5): 0.060, bound 0.055).
//! The checks that can are on the bounce light alone: relit(N) − relit(0), which is exactly the
//! bounce rows' contribution (the direct rows draw from their own random streams and are the
//! same bytes at any `--bounces`), against mc-render(N + 2) − mc-render(2) and Mitsuba's
//! one-bounce − direct:
//!
//! - its mean over the mask, known to ~1 %, where dropping the bounces gives 0 and stopping
//!   after 1 of 3 bounces gives 0.77 of the reference;
//! - its layout on 8×8-pixel blocks ([`compare_blocks`]): per pixel its noise (25–40 % of its
//!   mean) exceeds the signal, per block it is ~4 %, while the 1-bounce light against the
//!   3-bounce reference is off by 0.34.
//!
//! The full-image mean (within 1 %) also fails without bounces (ratio 0.914) or with 1 of 3
//! (0.977).
//!
//! ## Thresholds
//!
//! Noise figures are per image, from three seeds (seed-to-seed relative RMSE / √2, the mean of
//! the three pairs); a bound is `margin · √(Σ noise² + bias²)` with the bias allowance and the
//! margin stated where they are used. Measured errors of the runs behind them are in each
//! test's comment (seeds 1, 2, 3).

use relume_e2e::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const RES: &str = "64";
const MC_SPP: &str = "256";

/// Per-image relative RMSE noise inside the mask (64×64; 2 pixel samples and 256 bounce paths
/// per point for the Lambertian rows, 4 pixel samples for the glossy ones; mc-render 256 spp).
mod noise {
    pub const RELIT_1: f64 = 0.032;
    pub const RELIT_3: f64 = 0.032;
    pub const MC_DEPTH_3: f64 = 0.029;
    pub const MC_DEPTH_5: f64 = 0.029;
    /// Mitsuba's one-bounce reference (0.46 % at 256×256) box-reduced ×4.
    pub const MITSUBA_ONE_BOUNCE: f64 = 0.0012;
    /// The bounce light on 8×8 blocks, relative to its mean.
    pub const RELIT_LIGHT_BLOCKS: f64 = 0.034;
    pub const MC_LIGHT_BLOCKS_3: f64 = 0.046;
    pub const MC_LIGHT_BLOCKS_5: f64 = 0.043;
    /// The mean of the bounce light over the mask, relative (RMS of the seed-to-seed ratios'
    /// distance from 1, / √2).
    pub const RELIT_LIGHT_MEAN: f64 = 0.006;
    pub const MC_LIGHT_MEAN: f64 = 0.007;
    pub const GLOSSY: f64 = 0.044;
    pub const MC_GLOSSY: f64 = 0.040;
    pub const GLOSSY_1: f64 = 0.054;
    pub const MC_GLOSSY_3: f64 = 0.047;
    pub const GLOSSY_LIGHT_MEAN: f64 = 0.008;
    pub const MC_GLOSSY_LIGHT_MEAN: f64 = 0.006;
}

/// The bounce light's mean from raytrace-transport is 0.971–0.986 of Mitsuba's over seeds and
/// bases (sh:8, sh:12, cube:16, with or without `--no-skip`): ~1.3 % of that is the Mitsuba
/// reference's own sampler bias (mc-render at 3 × 4096 spp is 0.9867 of it; see the block bound
/// of `one_bounce_matches_mitsuba`), ~0.3 % the coarse lighting basis blurring the sky's edge seen
/// by the bunny's steep sides (cube:32 gives 0.9882, a uniform sky 1.0002 against mc-render), the
/// rest the seed's noise. 2.5 % is allowed for these on top of 4 σ of the ratio's noise.
const LIGHT_MEAN_BIAS: f64 = 0.025;

fn light_mean_bound(noises: &[f64]) -> f64 {
    LIGHT_MEAN_BIAS + 4.0 * bound(noises, 0.0, 1.0)
}

/// `margin · √(Σ noise² + bias²)`: the error allowed for independent errors added in quadrature.
fn bound(noises: &[f64], bias: f64, margin: f64) -> f64 {
    margin * (noises.iter().map(|n| n * n).sum::<f64>() + bias * bias).sqrt()
}

fn bunny() -> PathBuf {
    asset("bunny/bunny_on_plane.gltf")
}
fn env() -> PathBuf {
    asset("envmaps/courtyard.exr")
}
fn mask() -> PathBuf {
    asset("refs/bunny_mask.exr")
}
fn mitsuba_one_bounce() -> PathBuf {
    asset("refs/bunny_courtyard_onebounce.exr")
}

/// mc-render of `scene` at `max_depth` (64×64, 256 spp).
fn mc_render(scene: &Path, max_depth: u32, out: &Path) {
    let depth = max_depth.to_string();
    run_ok(
        cmd("mc-render")
            .arg(scene)
            .arg("--env")
            .arg(env())
            .args(["--width", RES, "--height", RES, "--spp", MC_SPP, "--max-depth", &depth, "--seed", "1"])
            .arg("-o")
            .arg(out),
    );
}

/// raytrace-transport (pixel rows, 64×64) → relight into `dir/name.exr`; returns the image and
/// the transport's sidecar statistics. The transport itself is deleted.
fn transport_and_relight(dir: &Path, name: &str, scene: &Path, args: &[&str]) -> (PathBuf, serde_json::Value) {
    let t = dir.join(format!("{name}.npy"));
    run_ok(
        cmd("raytrace-transport")
            .arg(scene)
            .args(["--rows", "pixels", "--width", RES, "--height", RES])
            .args(["--seed", "1"])
            .args(args)
            .arg("-o")
            .arg(&t),
    );
    let sidecar = std::fs::read_to_string(dir.join(format!("{name}.npy.json"))).unwrap();
    let stats = serde_json::from_str::<serde_json::Value>(&sidecar).unwrap()["statistics"].clone();
    let img = dir.join(format!("{name}.exr"));
    run_ok(cmd("relight").arg(&t).arg("--env").arg(env()).arg("-o").arg(&img));
    let _ = std::fs::remove_file(&t);
    (img, stats)
}

/// Renders with 0, 1 and 3 bounces (`relit_bN.exr`, mc-render `mc_bN.exr` at depth N + 2) and
/// their bounce light (`relit_light_bN.exr` = relit N − relit 0, `mc_light_bN.exr` likewise).
struct Renders {
    dir: PathBuf,
}

impl Renders {
    fn relit(&self, bounces: u32) -> PathBuf {
        self.dir.join(format!("relit_b{bounces}.exr"))
    }
    fn mc(&self, bounces: u32) -> PathBuf {
        self.dir.join(format!("mc_b{bounces}.exr"))
    }
    fn relit_light(&self, bounces: u32) -> PathBuf {
        self.dir.join(format!("relit_light_b{bounces}.exr"))
    }
    fn mc_light(&self, bounces: u32) -> PathBuf {
        self.dir.join(format!("mc_light_b{bounces}.exr"))
    }

    /// Renders `scene` at each bounce count with the transport flags `args` (plus
    /// `--bounces N`) and mc-render at depth N + 2.
    fn make(name: &str, scene: &Path, bounce_counts: &[u32], args: &[&str]) -> Renders {
        let r = Renders { dir: scratch(name) };
        for &n in bounce_counts {
            mc_render(scene, n + 2, &r.mc(n));
            let n_str = n.to_string();
            let mut with_bounces = args.to_vec();
            with_bounces.extend(["--bounces", &n_str]);
            let (img, _) = transport_and_relight(&r.dir, &format!("relit_b{n}"), scene, &with_bounces);
            assert_eq!(img, r.relit(n));
        }
        for &n in bounce_counts.iter().filter(|&&n| n > 0) {
            write_difference(&r.relit(n), &r.relit(0), &r.relit_light(n));
            write_difference(&r.mc(n), &r.mc(0), &r.mc_light(n));
        }
        r
    }
}

/// The default scene: sh:8, 2 pixel samples, 256 bounce paths per point; 0, 1 and 3 bounces.
fn lambertian() -> &'static Renders {
    static RENDERS: OnceLock<Renders> = OnceLock::new();
    RENDERS.get_or_init(|| {
        Renders::make(
            "bounces",
            &bunny(),
            &[0, 1, 3],
            &["--basis", "sh:8", "--pixel-samples", "2", "--texel-samples", "1", "--bounce-samples", "256"],
        )
    })
}

/// idiff inside the mask: `Ok` when it passes (exit 0) or only warns (1), else `Err` with its
/// report.
fn idiff(
    test: &Path,
    reference: &Path,
    fail_abs: f64,
    fail_rel: f64,
    fail_percent: f64,
    hard: f64,
) -> Result<(), String> {
    let out = idiff_masked(test, reference, &mask(), fail_abs, fail_rel, fail_percent, hard);
    match out.status.code() {
        Some(0) | Some(1) => Ok(()),
        code => Err(format!("idiff exit {code:?}:\n{}", String::from_utf8_lossy(&out.stdout))),
    }
}

/// idiff of the Lambertian bounce images: at most 1.5 % of the image's pixels (2.9 % of the
/// mask's) off by more than 0.05 and 15 % together, none by more than 0.75. Measured against
/// mc-render: 0.17–0.44 % of the pixels, the largest error 0.19–0.25 (the ~4 % per-pixel noise
/// of both renders; the map's radiance is ~0.7).
fn bounce_idiff(test: &Path, reference: &Path) -> Result<(), String> {
    idiff(test, reference, 0.05, 0.15, 1.5, 0.75)
}

/// The full images with 1 and 3 bounces against mc-render at depths 3 and 5.
///
/// Bound: 1.2 · √(noise_relit² + noise_mc² + 1.5 %²), the 1.5 % for the sh:8 lighting (the
/// 0-bounce image is 1.2 % from Mitsuba's beyond its noise) = 0.055. Measured: 1 bounce 0.0444,
/// 0.0449, 0.0435; 3 bounces 0.0449, 0.0463, 0.0435. Mean ratio within 1 % (measured
/// 1.0010–1.0029): without the bounces it would be 0.914 (depth 3) or 0.892 (depth 5).
#[test]
fn one_and_three_bounces_match_mc_render() {
    let r = lambertian();
    for (n, noises) in [(1u32, [noise::RELIT_1, noise::MC_DEPTH_3]), (3, [noise::RELIT_3, noise::MC_DEPTH_5])] {
        let c = compare(&r.relit(n), &r.mc(n), Some(&mask()));
        let max = bound(&noises, 0.015, 1.2);
        eprintln!(
            "{n} bounces vs mc-render depth {}: rel RMSE {:.4} (allowed {max:.4}), mean ratio {:.4}",
            n + 2,
            c.rel_rmse,
            c.mean_ratio
        );
        assert!(c.rel_rmse <= max, "{n} bounces: rel RMSE vs mc-render {} > {max}", c.rel_rmse);
        assert!((c.mean_ratio - 1.0).abs() <= 0.01, "{n} bounces: mean ratio vs mc-render {}", c.mean_ratio);
        bounce_idiff(&r.relit(n), &r.mc(n)).unwrap_or_else(|e| panic!("{n} bounces: idiff vs mc-render failed: {e}"));
    }
}

/// The bounce light alone (relit N − relit 0 against mc-render N + 2 − 2).
///
/// - Mean ratio within 2.5 % + 4 σ = 6.2 % ([`LIGHT_MEAN_BIAS`]; σ = √(0.6 %² + 0.7 %²)).
///   Measured: 1 bounce 0.973, 0.997, 0.988; 3 bounces 0.985, 0.991, 0.991. The 1-bounce light
///   against the 3-bounce reference: 0.760, 0.770, 0.767.
/// - 8×8 blocks: 1.5 · √(noise_relit² + noise_mc² + 2.5 %²) = 0.093 (1.5 because ~33 blocks
///   make the RMSE itself uncertain by ~12 %). Measured: 1 bounce 0.067, 0.066, 0.059; 3
///   bounces 0.057, 0.064, 0.051; the 1-bounce light against the 3-bounce reference 0.33–0.35.
#[test]
fn bounce_light_matches_mc_render() {
    let r = lambertian();
    let light_mean_tolerance = light_mean_bound(&[noise::RELIT_LIGHT_MEAN, noise::MC_LIGHT_MEAN]);
    for (n, mc_blocks) in [(1u32, noise::MC_LIGHT_BLOCKS_3), (3, noise::MC_LIGHT_BLOCKS_5)] {
        let c = compare(&r.relit_light(n), &r.mc_light(n), Some(&mask()));
        let blocks = compare_blocks(&r.relit_light(n), &r.mc_light(n), &mask(), 8);
        let max_blocks = bound(&[noise::RELIT_LIGHT_BLOCKS, mc_blocks], 0.025, 1.5);
        eprintln!(
            "{n}-bounce light vs mc-render depth {} − 2: mean ratio {:.4} (allowed ±{light_mean_tolerance:.3}), \
             8×8-block rel RMSE {:.4} (allowed {max_blocks:.4}), per-pixel rel RMSE {:.4}",
            n + 2,
            c.mean_ratio,
            blocks.rel_rmse,
            c.rel_rmse
        );
        assert!(
            (c.mean_ratio - 1.0).abs() <= light_mean_tolerance,
            "{n}-bounce light: mean ratio vs mc-render {} (1 ± {light_mean_tolerance})",
            c.mean_ratio
        );
        assert!(blocks.rel_rmse <= max_blocks, "{n}-bounce light: block rel RMSE {} > {max_blocks}", blocks.rel_rmse);
    }
    // The checks above can tell the bounce counts apart: 1 bounce is not 3.
    let wrong = compare(&r.relit_light(1), &r.mc_light(3), Some(&mask()));
    assert!(
        (wrong.mean_ratio - 1.0).abs() > light_mean_tolerance,
        "the 1-bounce light is within the tolerance of the 3-bounce reference ({}): the check cannot discriminate",
        wrong.mean_ratio
    );
}

/// The one-bounce image against Mitsuba 3's (max_depth 3, 10880 spp at 256×256, box-reduced
/// ×4), and its bounce light against Mitsuba's one-bounce − direct: an independent renderer.
///
/// - Full image: 1.2 · √(noise_relit² + noise_Mitsuba² + 1.5 %²) = 0.042; measured 0.0340,
///   0.0344, 0.0340; mean ratio within 1 % (1.0009–1.0019).
/// - Bounce light mean ratio within 2.5 % + 4 σ = 4.9 % ([`LIGHT_MEAN_BIAS`]; σ = 0.6 %, the
///   transport's alone: Mitsuba's is 1.5 % per pixel, nothing in the mean). Measured 0.973,
///   0.984, 0.984.
/// - 8×8 blocks: 1.5 · √(noise_relit² + 5.5 %²) = 0.097. Both our renderers differ from
///   Mitsuba's bounce light by ~5.5 % per block beyond their noise (mc-render: 0.072, 0.078,
///   0.068 with 4.6 % noise), though not in the mean (mc-render 0.987–1.000). The difference is
///   the reference's: it was rendered with Mitsuba 3's `ldsampler`, which correlates a path's
///   bounce direction with the next vertex's light sample (its one-bounce light is +2.3 % against
///   Mitsuba's `independent` sampler, with a spatial pattern of ±4 % on the plane; mc-render
///   agrees with `independent` to noise: tools/mc-render/crosscheck/mitsuba_sampler_bias.py).
///   Measured 0.070, 0.061, 0.065.
#[test]
fn one_bounce_matches_mitsuba() {
    let r = lambertian();
    let dir = scratch("bounces_mitsuba");
    // idiff_masked writes its masked pair beside the test image: use a copy, so as not to race
    // with the mc-render comparison of the same image.
    let relit = dir.join("relit_b1.exr");
    std::fs::copy(r.relit(1), &relit).unwrap();
    let mitsuba_light = dir.join("mitsuba_light.exr");
    write_difference(&mitsuba_one_bounce(), &asset("refs/bunny_courtyard_direct.exr"), &mitsuba_light);

    let full = compare(&relit, &mitsuba_one_bounce(), Some(&mask()));
    let max_full = bound(&[noise::RELIT_1, noise::MITSUBA_ONE_BOUNCE], 0.015, 1.2);
    let light = compare(&r.relit_light(1), &mitsuba_light, Some(&mask()));
    let light_mean_tolerance = light_mean_bound(&[noise::RELIT_LIGHT_MEAN]);
    let blocks = compare_blocks(&r.relit_light(1), &mitsuba_light, &mask(), 8);
    let max_blocks = bound(&[noise::RELIT_LIGHT_BLOCKS], 0.055, 1.5);
    eprintln!(
        "1 bounce vs Mitsuba: rel RMSE {:.4} (allowed {max_full:.4}), mean ratio {:.4}; bounce light: mean ratio \
         {:.4} (allowed ±{light_mean_tolerance:.3}), 8×8-block rel RMSE {:.4} (allowed {max_blocks:.4})",
        full.rel_rmse, full.mean_ratio, light.mean_ratio, blocks.rel_rmse
    );
    assert!(full.rel_rmse <= max_full, "1 bounce: rel RMSE vs Mitsuba {} > {max_full}", full.rel_rmse);
    assert!((full.mean_ratio - 1.0).abs() <= 0.01, "1 bounce: mean ratio vs Mitsuba {}", full.mean_ratio);
    assert!(
        (light.mean_ratio - 1.0).abs() <= light_mean_tolerance,
        "1-bounce light: mean ratio vs Mitsuba {} (1 ± {light_mean_tolerance})",
        light.mean_ratio
    );
    assert!(
        blocks.rel_rmse <= max_blocks,
        "1-bounce light: block rel RMSE vs Mitsuba {} > {max_blocks}",
        blocks.rel_rmse
    );
    bounce_idiff(&relit, &mitsuba_one_bounce()).unwrap_or_else(|e| panic!("1 bounce: idiff vs Mitsuba failed: {e}"));
}

/// Writes the default scene with glossy materials into `dir`, beside a copy of its buffer: the
/// bunny a rough metal (roughness 0.5, metallic 1: GGX α = 0.25), the plane a glossy dielectric
/// (roughness 0.4, α = 0.16, a diffuse base under a 4 % specular layer). Both lobes are wider
/// than a cube:16 texel (π/32 ≈ 0.1), so the cube basis resolves them.
fn glossy_scene(dir: &Path) -> PathBuf {
    let src = bunny();
    let mut gltf: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&src).unwrap()).unwrap();
    for m in gltf["materials"].as_array_mut().unwrap() {
        let (roughness, metallic) = match m["name"].as_str().unwrap() {
            "bunny_mat" => (0.5, 1.0),
            "plane_mat" => (0.4, 0.0),
            other => panic!("unexpected material {other} in {}", src.display()),
        };
        m["pbrMetallicRoughness"]["roughnessFactor"] = roughness.into();
        m["pbrMetallicRoughness"]["metallicFactor"] = metallic.into();
    }
    let buffer = gltf["buffers"][0]["uri"].as_str().unwrap().to_string();
    std::fs::copy(src.parent().unwrap().join(&buffer), dir.join(&buffer)).unwrap();
    let out = dir.join("bunny_glossy.gltf");
    std::fs::write(&out, serde_json::to_string_pretty(&gltf).unwrap()).unwrap();
    out
}

/// Glossy pixel rows: cube:16, texel strata and 64 GGX samples per hit (the default
/// `--brdf-samples`) combined by MIS (`--brdf-sampling mis`, so both estimators run), 128 bounce
/// paths per camera sample; the glossy scene with 4 pixel samples, 0 and 1 bounces.
const GLOSSY_ARGS: [&str; 8] =
    ["--basis", "cube:16", "--texel-samples", "1", "--brdf-sampling", "mis", "--bounce-samples", "128"];

fn glossy() -> &'static Renders {
    static RENDERS: OnceLock<Renders> = OnceLock::new();
    RENDERS.get_or_init(|| {
        let dir = scratch("bounces_glossy_scene");
        let args = [&GLOSSY_ARGS[..], &["--pixel-samples", "4"]].concat();
        Renders::make("bounces_glossy", &glossy_scene(&dir), &[0, 1], &args)
    })
}

/// idiff of the glossy images: at most 1.5 % of the pixels off by more than 0.1 and 25 %
/// together, none by more than 2 (the metal reflects the sky at up to ~3). Measured against
/// mc-render: direct 0.17–0.20 %, 1 bounce 0.27–0.54 %; the largest error 0.52–0.77
/// (highlights sampled by 4 pixel samples).
fn glossy_idiff(test: &Path, reference: &Path) -> Result<(), String> {
    idiff(test, reference, 0.1, 0.25, 1.5, 2.0)
}

/// The glossy image (direct light) against mc-render with the same BRDF, and the Lambertian
/// scene's rows with the same flags (but 1 pixel sample: it is far from the reference, not
/// noisy), which must not pass for it.
///
/// Bound: 1.2 · √(noise_glossy² + noise_mc² + 1.5 %²) = 0.073; measured 0.0603, 0.0592, 0.0619
/// (the noise alone is 0.060); mean ratio within 1 % (1.0030, 1.0044, 1.0053). The Lambertian
/// image is 0.48 from the glossy reference: it must be more than 4 bounds away and fail idiff.
#[test]
fn glossy_pixel_rows_match_mc_render() {
    let r = glossy();
    let c = compare(&r.relit(0), &r.mc(0), Some(&mask()));
    let max = bound(&[noise::GLOSSY, noise::MC_GLOSSY], 0.015, 1.2);
    let sidecar = std::fs::read_to_string(r.dir.join("relit_b0.npy.json")).unwrap();
    let stats = serde_json::from_str::<serde_json::Value>(&sidecar).unwrap()["statistics"].clone();

    let dir = scratch("bounces_lambertian_rows");
    let lambert_args = [&GLOSSY_ARGS[..], &["--pixel-samples", "1"]].concat();
    let (lambert, lambert_stats) = transport_and_relight(&dir, "lambert", &bunny(), &lambert_args);
    let l = compare(&lambert, &r.mc(0), Some(&mask()));
    eprintln!(
        "glossy vs mc-render: rel RMSE {:.4} (allowed {max:.4}), mean ratio {:.4}; the Lambertian rows vs it: {:.4}; \
         glossy hits {}, BRDF samples {}",
        c.rel_rmse, c.mean_ratio, l.rel_rmse, stats["glossy_hits"], stats["brdf_samples"]
    );
    assert!(c.rel_rmse <= max, "glossy: rel RMSE vs mc-render {} > {max}", c.rel_rmse);
    assert!((c.mean_ratio - 1.0).abs() <= 0.01, "glossy: mean ratio vs mc-render {}", c.mean_ratio);
    glossy_idiff(&r.relit(0), &r.mc(0)).unwrap_or_else(|e| panic!("glossy: idiff vs mc-render failed: {e}"));

    // The glossy path ran (both estimators), and only for the glossy scene (skip rule 5).
    assert!(stats["glossy_hits"].as_u64().unwrap() > 0 && stats["brdf_samples"].as_u64().unwrap() > 0, "{stats}");
    assert_eq!(lambert_stats["glossy_hits"].as_u64(), Some(0), "{lambert_stats}");
    assert_eq!(lambert_stats["brdf_samples"].as_u64(), Some(0), "{lambert_stats}");
    assert!(l.rel_rmse > 4.0 * max, "the Lambertian rows are only {} from the glossy reference", l.rel_rmse);
    assert!(glossy_idiff(&lambert, &r.mc(0)).is_err(), "the Lambertian rows pass idiff against the glossy reference");
}

/// Glossy interreflection: 1 bounce (paths leave glossy hits by BRDF sampling) against
/// mc-render at depth 3, the full image and the bounce light's mean.
///
/// Bound: 1.2 · √(noise_glossy₁² + noise_mc₃² + 1.5 %²) = 0.088; measured 0.0718, 0.0698,
/// 0.0709 (the noise alone is 0.072); mean ratio within 1 % (1.0014, 1.0041, 1.0040). The
/// bounce light (9 % of the image) within 2.5 % + 4 σ = 6.5 % (σ = √(0.8 %² + 0.6 %²)), as for
/// the Lambertian scene; measured 0.989, 1.002, 0.994.
#[test]
fn glossy_interreflection_matches_mc_render() {
    let r = glossy();
    let c = compare(&r.relit(1), &r.mc(1), Some(&mask()));
    let max = bound(&[noise::GLOSSY_1, noise::MC_GLOSSY_3], 0.015, 1.2);
    let light = compare(&r.relit_light(1), &r.mc_light(1), Some(&mask()));
    let light_mean_tolerance = light_mean_bound(&[noise::GLOSSY_LIGHT_MEAN, noise::MC_GLOSSY_LIGHT_MEAN]);
    eprintln!(
        "glossy 1 bounce vs mc-render depth 3: rel RMSE {:.4} (allowed {max:.4}), mean ratio {:.4}; bounce light mean \
         ratio {:.4} (allowed ±{light_mean_tolerance:.3})",
        c.rel_rmse, c.mean_ratio, light.mean_ratio
    );
    assert!(c.rel_rmse <= max, "glossy 1 bounce: rel RMSE vs mc-render {} > {max}", c.rel_rmse);
    assert!((c.mean_ratio - 1.0).abs() <= 0.01, "glossy 1 bounce: mean ratio vs mc-render {}", c.mean_ratio);
    assert!(
        (light.mean_ratio - 1.0).abs() <= light_mean_tolerance,
        "glossy bounce light: mean ratio vs mc-render {} (1 ± {light_mean_tolerance})",
        light.mean_ratio
    );
    glossy_idiff(&r.relit(1), &r.mc(1)).unwrap_or_else(|e| panic!("glossy 1 bounce: idiff vs mc-render failed: {e}"));
}
