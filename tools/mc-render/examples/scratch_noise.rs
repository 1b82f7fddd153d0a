#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use formats::envmap::LatLongMap;
use formats::image::{read_rgb, write_exr};
use formats::scene::Scene;
use mc_render::{render, Environment, MaxDepth, RenderSettings};
use trace::SceneAccel;
fn main() {
    let spp: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let scene = Scene::load(&asset("bunny/bunny_on_plane.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let env = Environment::new(LatLongMap::read(&asset("envmaps/courtyard.exr")).unwrap());
    let mask = mask_pixels(&read_rgb(&asset("refs/bunny_mask.exr")).unwrap());
    for (name, depth) in [("bunny_courtyard_direct", 2), ("bunny_courtyard_onebounce", 3)] {
        let reference = read_rgb(&asset(&format!("refs/{name}.exr"))).unwrap();
        let s = RenderSettings { width: 256, height: 256, camera: 0, spp, max_depth: MaxDepth::Limited(depth), seed: 7 };
        let a = render(&scene, &accel, &env, &s, &|| {}).unwrap();
        write_exr(format!("/tmp/mcr/{name}_{spp}.exr").as_ref(), &a).unwrap();
        println!("{name}: mean ours {} ref {}", mean(&a, &mask), mean(&reference, &mask));
        let (ba, blocks) = block_means(&a, &mask, 32, 256);
        let (br, _) = block_means(&reference, &mask, 32, 256);
        for by in 0..8 {
            let line: Vec<String> = (0..8).map(|bx| { let b = by*8+bx; if blocks.contains(&b) { format!("{:+.3}", ba.pixels[b][1]/br.pixels[b][1]-1.0) } else { "  .   ".into() } }).collect();
            println!("{}", line.join(" "));
        }
    }
}
