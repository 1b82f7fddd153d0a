//! Error and time of mc-render against the Mitsuba 3 references, for the numbers quoted in
//! reports and `make bench`:
//!
//! `cargo run --release -p mc-render --example vs_mitsuba -- [SPP...] [--threads N]`
//!
//! For each spp and each reference (direct: depth 2, one bounce: depth 3) it prints the render
//! time, the relative RMSE inside `bunny_mask.exr` (RMSE over the mask's RGB / mean reference
//! value), our own noise from a second render with another seed, and the same relative RMSE
//! of 16×16-pixel block means over the mask (mean of both renders against the reference),
//! where noise is ~15× smaller and a bias shows.

#[path = "../tests/common/mod.rs"]
mod common;

use common::{asset, average, block_means, mask_pixels, mean, rmse};
use formats::envmap::LatLongMap;
use formats::image::read_rgb;
use formats::scene::Scene;
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use std::time::Instant;
use trace::SceneAccel;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut threads = 0;
    let mut spps = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--threads" {
            threads = it.next().and_then(|t| t.parse().ok()).expect("--threads N");
        } else {
            spps.push(a.parse::<usize>().expect("spp"));
        }
    }
    if spps.is_empty() {
        spps = vec![64, 256];
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let scene = Scene::load(&asset("bunny/bunny_on_plane.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let env = Lighting::from(Environment::new(LatLongMap::read(&asset("envmaps/courtyard.exr")).unwrap()));
    let mask = mask_pixels(&read_rgb(&asset("refs/bunny_mask.exr")).unwrap());
    println!("threads,reference,depth,spp,seconds,rays_per_second,rel_rmse_vs_ref,noise_rel_rmse_ours,block16_rel_rmse_vs_ref");
    for (name, depth) in [("bunny_courtyard_direct", 2), ("bunny_courtyard_onebounce", 3)] {
        let reference = read_rgb(&asset(&format!("refs/{name}.exr"))).unwrap();
        let scale = mean(&reference, &mask);
        for &spp in &spps {
            let settings = |seed| RenderSettings {
                width: 256,
                height: 256,
                camera: 0,
                spp,
                max_depth: MaxDepth::Limited(depth),
                seed,
            };
            let rays0 = accel.rays_cast();
            let t = Instant::now();
            let a = pool.install(|| render(&scene, &accel, &env, &settings(0), &|| {}).unwrap());
            let seconds = t.elapsed().as_secs_f64();
            let rays = accel.rays_cast() - rays0;
            let b = pool.install(|| render(&scene, &accel, &env, &settings(1), &|| {}).unwrap());
            let noise = rmse(&a, &b, &mask) / std::f64::consts::SQRT_2 / scale;
            let (ba, blocks) = block_means(&average(&a, &b), &mask, 16, 128);
            let (bref, _) = block_means(&reference, &mask, 16, 128);
            let block_rel = rmse(&ba, &bref, &blocks) / mean(&bref, &blocks);
            println!(
                "{},{name},{depth},{spp},{seconds:.3},{:.0},{:.5},{:.5},{block_rel:.5}",
                pool.current_num_threads(),
                rays as f64 / seconds,
                rmse(&a, &reference, &mask) / scale,
                noise
            );
        }
    }
}
