//! mc-render against the Mitsuba 3 references (`assets/refs/`, see `refs.json`), 256×256
//! through each scene's camera: the bunny on its plane under `courtyard.exr`, direct light
//! (depth 2) and one interreflection (depth 3), compared inside `bunny_mask.exr`; the Cornell
//! box lit by its KHR_lights_punctual point light, direct (depth 2) and converged global
//! illumination (depth −1), compared inside `cornell_mask.exr`.
//!
//! Agreement is judged against the noise, measured rather than assumed: two renders with
//! different seeds give our noise (rmse(a, b)/√2 per render), `refs.json` gives the
//! reference's. For unbiased estimators of the same image the expected squared error of our
//! mean (a+b)/2 against the reference is noise_ours²/2 + noise_ref²; we allow 1.3² times that
//! plus the square of an allowance for what legitimately differs (below). The same test on
//! 16×16-pixel block means, whose noise is ~15× smaller, catches a bias that per-pixel noise
//! would hide (a mis-oriented map, a wrong cosine, a camera offset).
//!
//! ## Allowances
//!
//! - Bunny, direct light: 0.25 %. Measured at 256 spp: 16×16-block rel RMSE 0.0012 with
//!   0.0011 of it our noise, so what is not noise is below ~0.05 %; the allowance covers
//!   Mitsuba's own texel lookups (its map was resampled to rows at v = y/(H−1)).
//! - Bunny, one bounce: 0.75 %, because the reference's one-bounce light is biased. It was
//!   rendered with Mitsuba's `ldsampler`, which draws every 2-D dimension of a pixel from the
//!   same scrambled (0,2)-sequence and only permutes it per dimension, so a path's bounce
//!   direction and the next vertex's light sample are not independent. Measured at 64×64
//!   (references box-reduced), Mitsuba 3.9.1 `scalar_rgb` on this scene and map: with
//!   `ldsampler` (64 spp × 64 seeds, or 4096 spp) the one-bounce light (depth 3 − depth 2)
//!   comes out 2.3 % above Mitsuba's own `independent` sampler (8192 spp) and has the
//!   reference's shape (4×4-block rel RMSE 0.003 against it, 0.0077 against `independent`),
//!   while mc-render agrees with the `independent` render to noise (one-bounce light 0.995 of
//!   it; block rel RMSE 0.0034, the `independent` render's own noise ~0.003). Against the
//!   `ldsampler` reference mc-render's 16×16 blocks differ by 0.0061 at 256 spp (0.0012
//!   noise), so ~0.60 % is the reference's; 0.75 % adds 25 %. The experiment:
//!   `tools/mc-render/crosscheck/mitsuba_sampler_bias.py`.
//! - Cornell box: 0.5 % (float rounding, Mitsuba's own light and texel arithmetic).

mod common;

use common::{asset, average, block_means, mask_pixels, mean, rmse};
use formats::envmap::LatLongMap;
use formats::image::{read_rgb, RgbImage};
use formats::scene::Scene;
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use trace::SceneAccel;

/// Paths per pixel for the bunny: at 64 the 16×16-block noise (~0.4 %) is below the one-bounce
/// reference's bias, so the block check sees it (at 16 spp it hid in 0.75 % of noise).
const SPP: usize = 64;
/// Allowed ratio of the measured error to the predicted noise.
const NOISE_FACTOR: f64 = 1.3;
/// Relative differences that are not noise, per reference (module docs).
const ALLOWANCE_BUNNY_DIRECT: f64 = 0.0025;
const ALLOWANCE_BUNNY_ONE_BOUNCE_LDSAMPLER: f64 = 0.0075;
const ALLOWANCE_CORNELL: f64 = 0.005;
const BLOCK: usize = 16;

fn noise_ref(name: &str) -> f64 {
    let text = std::fs::read_to_string(asset("refs/refs.json")).unwrap();
    let refs: serde_json::Value = serde_json::from_str(&text).unwrap();
    refs[name]["noise_rel_rmse_est"].as_f64().expect("noise_rel_rmse_est in refs.json")
}

/// Our error against the reference and the tolerance, per pixel and per block.
struct Agreement {
    rel_rmse: f64,
    tolerance: f64,
    block_rel_rmse: f64,
    block_tolerance: f64,
}

fn agreement(
    a: &RgbImage,
    b: &RgbImage,
    reference: &RgbImage,
    mask: &[usize],
    noise_ref: f64,
    allowance: f64,
) -> Agreement {
    let ours = average(a, b);
    let scale = mean(reference, mask);
    let noise_ours = rmse(a, b, mask) / std::f64::consts::SQRT_2 / scale;
    let rel_rmse = rmse(&ours, reference, mask) / scale;
    let tolerance = (NOISE_FACTOR.powi(2) * (noise_ours.powi(2) / 2.0 + noise_ref.powi(2)) + allowance.powi(2)).sqrt();

    let min_pixels = BLOCK * BLOCK / 2;
    let (ba, blocks) = block_means(a, mask, BLOCK, min_pixels);
    let (bb, _) = block_means(b, mask, BLOCK, min_pixels);
    let (bref, _) = block_means(reference, mask, BLOCK, min_pixels);
    let bours = average(&ba, &bb);
    let bscale = mean(&bref, &blocks);
    let block_noise_ours = rmse(&ba, &bb, &blocks) / std::f64::consts::SQRT_2 / bscale;
    let block_rel_rmse = rmse(&bours, &bref, &blocks) / bscale;
    // The reference's pixel noise averages down over a block's (≥ min_pixels) pixels.
    let block_noise_ref = noise_ref / (min_pixels as f64).sqrt();
    let block_tolerance =
        (NOISE_FACTOR.powi(2) * (block_noise_ours.powi(2) / 2.0 + block_noise_ref.powi(2)) + allowance.powi(2)).sqrt();
    Agreement { rel_rmse, tolerance, block_rel_rmse, block_tolerance }
}

/// Renders `scene` twice (seeds 1, 2) and checks both agreements against `refs/{name}.exr`,
/// allowing `allowance` (relative) for differences that are not noise.
fn check(name: &str, scene: &str, lighting: &Lighting, mask: &str, max_depth: MaxDepth, spp: usize, allowance: f64) {
    let scene = Scene::load(&asset(scene)).unwrap();
    let accel = SceneAccel::build(&scene);
    let reference = read_rgb(&asset(&format!("refs/{name}.exr"))).unwrap();
    let mask = mask_pixels(&read_rgb(&asset(mask)).unwrap());
    assert!(mask.len() > 10_000, "mask has {} pixels", mask.len());

    let settings = |seed| RenderSettings { width: 256, height: 256, camera: 0, spp, max_depth, seed };
    let a = render(&scene, &accel, lighting, &settings(1), &|| {}).unwrap();
    let b = render(&scene, &accel, lighting, &settings(2), &|| {}).unwrap();
    let r = agreement(&a, &b, &reference, &mask, noise_ref(name), allowance);
    eprintln!(
        "{name}: rel RMSE {:.4} (tolerance {:.4}); 16×16-block rel RMSE {:.4} (tolerance {:.4})",
        r.rel_rmse, r.tolerance, r.block_rel_rmse, r.block_tolerance
    );
    assert!(r.rel_rmse <= r.tolerance, "{name}: rel RMSE {} > {}", r.rel_rmse, r.tolerance);
    assert!(
        r.block_rel_rmse <= r.block_tolerance,
        "{name}: block rel RMSE {} > {}",
        r.block_rel_rmse,
        r.block_tolerance
    );
}

fn courtyard() -> Lighting {
    Lighting::from(Environment::new(LatLongMap::read(&asset("envmaps/courtyard.exr")).unwrap()))
}

/// The Cornell box's own point light (refs.json lists the same one).
fn cornell_light() -> Lighting {
    let scene = Scene::load(&asset("cornell/cornell_box.gltf")).unwrap();
    assert_eq!(scene.lights.len(), 1);
    let light = &scene.lights[0];
    let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    assert!(near(&light.position, &[0.278, 0.45, 0.279]) && near(&[light.intensity], &[0.5]), "{light:?}");
    assert!(near(&light.color, &[1.0; 3]) && light.kind == formats::scene::LightKind::Point, "{light:?}");
    Lighting { environment: None, punctual: scene.lights }
}

#[test]
fn direct_light_agrees_with_mitsuba() {
    let bunny = "bunny/bunny_on_plane.gltf";
    let allowance = ALLOWANCE_BUNNY_DIRECT;
    check("bunny_courtyard_direct", bunny, &courtyard(), "refs/bunny_mask.exr", MaxDepth::Limited(2), SPP, allowance);
}

#[test]
fn one_bounce_agrees_with_mitsuba() {
    let bunny = "bunny/bunny_on_plane.gltf";
    let allowance = ALLOWANCE_BUNNY_ONE_BOUNCE_LDSAMPLER;
    check(
        "bunny_courtyard_onebounce",
        bunny,
        &courtyard(),
        "refs/bunny_mask.exr",
        MaxDepth::Limited(3),
        SPP,
        allowance,
    );
}

#[test]
fn cornell_point_light_direct_agrees_with_mitsuba() {
    let cornell = "cornell/cornell_box.gltf";
    // Direct light from a point light is noise-free but for the pixel footprint: 4 spp suffice.
    check(
        "cornell_point_direct",
        cornell,
        &cornell_light(),
        "refs/cornell_mask.exr",
        MaxDepth::Limited(2),
        4,
        ALLOWANCE_CORNELL,
    );
}

#[test]
fn cornell_point_light_global_illumination_agrees_with_mitsuba() {
    let cornell = "cornell/cornell_box.gltf";
    check(
        "cornell_point_full",
        cornell,
        &cornell_light(),
        "refs/cornell_mask.exr",
        MaxDepth::Unlimited,
        4,
        ALLOWANCE_CORNELL,
    );
}
