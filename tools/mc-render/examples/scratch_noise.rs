#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use formats::envmap::LatLongMap;
use formats::image::{read_rgb, write_png, RgbImage};
use formats::scene::Scene;
use mc_render::{render, Environment, MaxDepth, RenderSettings};
use trace::SceneAccel;
fn main() {
    let scene = Scene::load(&asset("bunny/bunny_on_plane.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let env = Environment::new(LatLongMap::read(&asset("envmaps/courtyard.exr")).unwrap());
    let reference = read_rgb(&asset("refs/bunny_courtyard_direct.exr")).unwrap();
    let maskimg = read_rgb(&asset("refs/bunny_mask.exr")).unwrap();
    let mask = mask_pixels(&maskimg);
    let s = |seed| RenderSettings { width: 256, height: 256, camera: 0, spp: 16, max_depth: MaxDepth::Limited(2), seed };
    let a = render(&scene, &accel, &env, &s(0), &|| {}).unwrap();
    let b = render(&scene, &accel, &env, &s(1), &|| {}).unwrap();
    let mut diff = RgbImage::new(256, 256);
    for i in 0..a.pixels.len() { let d = (a.pixels[i][1]-b.pixels[i][1]).abs(); diff.pixels[i] = [d,d,d]; }
    write_png("/tmp/mcr/diff.png".as_ref(), &diff, 0.0).unwrap();
    write_png("/tmp/mcr/ours.png".as_ref(), &a, 0.0).unwrap();
    write_png("/tmp/mcr/ref.png".as_ref(), &reference, 0.0).unwrap();
    write_png("/tmp/mcr/mask.png".as_ref(), &maskimg, 0.0).unwrap();
    // contribution of each pixel to squared noise
    let scale = mean(&reference, &mask);
    let mut v: Vec<(f64, usize)> = mask.iter().map(|&i| ((0..3).map(|c| (a.pixels[i][c]-b.pixels[i][c]) as f64).map(|d| d*d).sum::<f64>(), i)).collect();
    v.sort_by(|x, y| y.0.partial_cmp(&x.0).unwrap());
    let total: f64 = v.iter().map(|x| x.0).sum();
    let top1: f64 = v[..v.len()/100].iter().map(|x| x.0).sum();
    let top10: f64 = v[..v.len()/10].iter().map(|x| x.0).sum();
    println!("scale {scale} total noise {} top1% share {} top10% share {}", (total/(6.0*mask.len() as f64)).sqrt()/scale, top1/total, top10/total);
    for k in 0..10 { let i = v[k].1; println!("px ({},{}) a {:?} b {:?} ref {:?}", i%256, i/256, a.pixels[i], b.pixels[i], reference.pixels[i]); }
}
