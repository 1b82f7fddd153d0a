//! Counts what the camera rays of relight's G-buffer and DTIT's view samples meet first (front
//! faces, back faces, nothing): the camera samples the back-face rule of `trace::camera` decides.
//! A scene with no back-face hits renders the same under any back-face rule.
//!
//! cargo run --profile release -p relume-trace --example back_faces -- SCENE WIDTH HEIGHT SPP [SEED] [CAMERA]
//!
//! SPP must be a square (n × n jittered samples per pixel, as relight and dtit-build take it).

use formats::scene::Scene;
use std::path::PathBuf;
use trace::camera::{CameraRays, PixelStrata, PrimaryHit};
use trace::SceneAccel;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: back_faces SCENE WIDTH HEIGHT SPP [SEED] [CAMERA]");
        std::process::exit(2);
    }
    let number = |i: usize, default: u64| args.get(i).map_or(default, |s| s.parse().expect("a number"));
    let scene = Scene::load(&PathBuf::from(&args[0])).unwrap_or_else(|e| panic!("{e}"));
    let (width, height, spp) = (number(1, 0) as usize, number(2, 0) as usize, number(3, 0) as usize);
    let (seed, camera) = (number(4, 0), number(5, 0) as usize);
    let side = spp.isqrt();
    assert_eq!(side * side, spp, "SPP must be a square");
    let accel = SceneAccel::build(&scene);
    let rays = CameraRays::new(&scene.cameras[camera], width, height);
    let hits = rays.trace_pixels(&scene, &accel, PixelStrata::Square(side), seed, |_, hit| match hit {
        PrimaryHit::Front(_) => 0u8,
        PrimaryHit::Back(_) => 1,
        PrimaryHit::Escaped => 2,
    });
    let count = |kind: u8| hits.iter().filter(|&&h| h == kind).count();
    println!(
        "{}: {width}x{height}, {spp} samples per pixel, seed {seed}, camera {camera}: {} front, {} back, {} escaped",
        args[0],
        count(0),
        count(1),
        count(2)
    );
}
