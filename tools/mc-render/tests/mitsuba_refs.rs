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
//! plus (0.5%)² for what legitimately differs (float rounding, Mitsuba's own texel lookups).
//! The same test on 16×16-pixel block means, whose noise is ~15× smaller, catches a bias that
//! per-pixel noise would hide (a mis-oriented map, a wrong cosine, a camera offset).

mod common;

use common::{asset, average, block_means, mask_pixels, mean, rmse};
use formats::envmap::LatLongMap;
use formats::image::{read_rgb, RgbImage};
use formats::scene::Scene;
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use trace::SceneAccel;

const SPP: usize = 16;
/// Allowed ratio of the measured error to the predicted noise.
const NOISE_FACTOR: f64 = 1.3;
/// Relative error floor for differences that are not noise.
const FLOOR: f64 = 0.005;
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

fn agreement(a: &RgbImage, b: &RgbImage, reference: &RgbImage, mask: &[usize], noise_ref: f64) -> Agreement {
    let ours = average(a, b);
    let scale = mean(reference, mask);
    let noise_ours = rmse(a, b, mask) / std::f64::consts::SQRT_2 / scale;
    let rel_rmse = rmse(&ours, reference, mask) / scale;
    let tolerance = (NOISE_FACTOR.powi(2) * (noise_ours.powi(2) / 2.0 + noise_ref.powi(2)) + FLOOR.powi(2)).sqrt();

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
        (NOISE_FACTOR.powi(2) * (block_noise_ours.powi(2) / 2.0 + block_noise_ref.powi(2)) + FLOOR.powi(2)).sqrt();
    Agreement { rel_rmse, tolerance, block_rel_rmse, block_tolerance }
}

/// Renders `scene` twice (seeds 1, 2) and checks both agreements against `refs/{name}.exr`.
fn check(name: &str, scene: &str, lighting: &Lighting, mask: &str, max_depth: MaxDepth, spp: usize) {
    let scene = Scene::load(&asset(scene)).unwrap();
    let accel = SceneAccel::build(&scene);
    let reference = read_rgb(&asset(&format!("refs/{name}.exr"))).unwrap();
    let mask = mask_pixels(&read_rgb(&asset(mask)).unwrap());
    assert!(mask.len() > 10_000, "mask has {} pixels", mask.len());

    let settings = |seed| RenderSettings { width: 256, height: 256, camera: 0, spp, max_depth, seed };
    let a = render(&scene, &accel, lighting, &settings(1), &|| {}).unwrap();
    let b = render(&scene, &accel, lighting, &settings(2), &|| {}).unwrap();
    let r = agreement(&a, &b, &reference, &mask, noise_ref(name));
    eprintln!(
        "{name}: rel RMSE {:.4} (tolerance {:.4}); 16×16-block rel RMSE {:.4} (tolerance {:.4})",
        r.rel_rmse, r.tolerance, r.block_rel_rmse, r.block_tolerance
    );
    assert!(r.rel_rmse <= r.tolerance, "{name}: rel RMSE {} > {}", r.rel_rmse, r.tolerance);
    assert!(r.block_rel_rmse <= r.block_tolerance, "{name}: block rel RMSE {} > {}", r.block_rel_rmse, r.block_tolerance);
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
    check("bunny_courtyard_direct", bunny, &courtyard(), "refs/bunny_mask.exr", MaxDepth::Limited(2), SPP);
}

#[test]
fn one_bounce_agrees_with_mitsuba() {
    let bunny = "bunny/bunny_on_plane.gltf";
    check("bunny_courtyard_onebounce", bunny, &courtyard(), "refs/bunny_mask.exr", MaxDepth::Limited(3), SPP);
}

#[test]
fn cornell_point_light_direct_agrees_with_mitsuba() {
    let cornell = "cornell/cornell_box.gltf";
    // Direct light from a point light is noise-free but for the pixel footprint: 4 spp suffice.
    check("cornell_point_direct", cornell, &cornell_light(), "refs/cornell_mask.exr", MaxDepth::Limited(2), 4);
}

#[test]
fn cornell_point_light_global_illumination_agrees_with_mitsuba() {
    let cornell = "cornell/cornell_box.gltf";
    check("cornell_point_full", cornell, &cornell_light(), "refs/cornell_mask.exr", MaxDepth::Unlimited, 4);
}
