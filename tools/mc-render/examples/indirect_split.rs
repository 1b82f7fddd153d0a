//! Where mc-render's one-bounce light differs from Mitsuba's reference (whose one-bounce light
//! is biased by Mitsuba's `ldsampler`: see `tests/mitsuba_refs.rs` and
//! `crosscheck/mitsuba_sampler_bias.py`):
//!
//! `cargo run --profile ci -p mc-render --example indirect_split -- [SPP]`
//!
//! Renders the bunny under `courtyard.exr` at depth 2 and 3 and splits the mask's pixels by
//! what the camera ray through the pixel centre hits first (the bunny or the ground plane, y = 0).
//! For each part it prints the ratio ours/Mitsuba of the mean total at each depth and of the
//! mean indirect light (depth 3 − depth 2), where a bias shows undiluted by direct light.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{asset, mask_pixels, mean};
use formats::envmap::LatLongMap;
use formats::image::read_rgb;
use formats::scene::Scene;
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use trace::SceneAccel;

fn main() {
    let spp: usize = std::env::args().nth(1).map(|s| s.parse().expect("SPP")).unwrap_or(64);
    let scene = Scene::load(&asset("bunny/bunny_on_plane.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let env = Lighting::from(Environment::new(LatLongMap::read(&asset("envmaps/courtyard.exr")).unwrap()));
    let mask = mask_pixels(&read_rgb(&asset("refs/bunny_mask.exr")).unwrap());
    let ref2 = read_rgb(&asset("refs/bunny_courtyard_direct.exr")).unwrap();
    let ref3 = read_rgb(&asset("refs/bunny_courtyard_onebounce.exr")).unwrap();
    let (w, h) = (ref2.width, ref2.height);
    let settings =
        |depth| RenderSettings { width: w, height: h, camera: 0, spp, max_depth: MaxDepth::Limited(depth), seed: 11 };
    let ours2 = render(&scene, &accel, &env, &settings(2), &|| {}).unwrap();
    let ours3 = render(&scene, &accel, &env, &settings(3), &|| {}).unwrap();

    let camera = &scene.cameras[0];
    let eye = camera.position().as_vec3();
    let sees_bunny = |pixel: usize| {
        let d = camera.ray_direction((pixel % w) as f64 + 0.5, (pixel / w) as f64 + 0.5, w, h).as_vec3();
        accel.intersect(eye, d, f32::INFINITY).is_some_and(|hit| eye.y + hit.t * d.y > 1e-4)
    };
    let bunny: Vec<usize> = mask.iter().copied().filter(|&p| sees_bunny(p)).collect();
    let plane: Vec<usize> = mask.iter().copied().filter(|&p| !sees_bunny(p)).collect();
    println!("part,pixels,total_ratio_depth2,total_ratio_depth3,indirect_ours,indirect_mitsuba,indirect_ratio");
    for (part, pixels) in [("all", &mask), ("bunny", &bunny), ("plane", &plane)] {
        let indirect_ours = mean(&ours3, pixels) - mean(&ours2, pixels);
        let indirect_ref = mean(&ref3, pixels) - mean(&ref2, pixels);
        println!(
            "{part},{},{:.4},{:.4},{indirect_ours:.5},{indirect_ref:.5},{:.4}",
            pixels.len(),
            mean(&ours2, pixels) / mean(&ref2, pixels),
            mean(&ours3, pixels) / mean(&ref3, pixels),
            indirect_ours / indirect_ref
        );
    }
}
