#[path = "../tests/common/mod.rs"]
mod common;
use common::{asset, block_means, mask_pixels, mean};
use formats::envmap::LatLongMap;
use formats::image::read_rgb;
use formats::scene::Scene;
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use trace::SceneAccel;
fn main() {
    let spp: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let scene = Scene::load(&asset("bunny/bunny_on_plane.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let env = Lighting::from(Environment::new(LatLongMap::read(&asset("envmaps/courtyard.exr")).unwrap()));
    let mask = mask_pixels(&read_rgb(&asset("refs/bunny_mask.exr")).unwrap());
    let d2 = read_rgb(&asset("refs/bunny_courtyard_direct.exr")).unwrap();
    let d3 = read_rgb(&asset("refs/bunny_courtyard_onebounce.exr")).unwrap();
    let s = |depth| RenderSettings { width: 256, height: 256, camera: 0, spp, max_depth: MaxDepth::Limited(depth), seed: 11 };
    let o2 = render(&scene, &accel, &env, &s(2), &|| {}).unwrap();
    let o3 = render(&scene, &accel, &env, &s(3), &|| {}).unwrap();
    // Indirect = depth3 - depth2, ours vs ref, on plane (row >= 190?) and bunny parts.
    let split = |pred: &dyn Fn(usize) -> bool| -> Vec<usize> { mask.iter().copied().filter(|&i| pred(i)).collect() };
    // bunny pixels: where ref direct differs from plane... use geometry: primary hit triangle id
    let cam = &scene.cameras[0];
    let eye = cam.position().as_vec3();
    let bunny_tri = |i: usize| {
        let (x, y) = (i % 256, i / 256);
        let d = cam.ray_direction(x as f64 + 0.5, y as f64 + 0.5, 256, 256).as_vec3();
        accel.intersect(eye, d, f32::INFINITY).map(|h| scene.positions[scene.triangles[h.triangle as usize][0] as usize].y > 1e-4 || scene.triangles.len() < 10).unwrap_or(false)
    };
    let on_bunny = split(&|i| bunny_tri(i));
    let on_plane = split(&|i| !bunny_tri(i));
    for (label, px) in [("all", &mask), ("bunny", &on_bunny), ("plane", &on_plane)] {
        let ind = |a: &formats::image::RgbImage, b: &formats::image::RgbImage| mean(a, px) - mean(b, px);
        println!("{label}: n={} total ours/ref d2 {:.4} d3 {:.4}; indirect ours {:.5} ref {:.5} ratio {:.4}",
            px.len(), mean(&o2, px) / mean(&d2, px), mean(&o3, px) / mean(&d3, px), ind(&o3, &o2), ind(&d3, &d2), ind(&o3, &o2) / ind(&d3, &d2));
    }
    let _ = block_means;
}
