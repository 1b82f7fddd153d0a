#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use formats::image::{read_rgb, write_png, RgbImage};
fn sub(a: &RgbImage, b: &RgbImage) -> RgbImage { RgbImage { width: a.width, height: a.height, pixels: a.pixels.iter().zip(&b.pixels).map(|(p,q)| std::array::from_fn(|c| p[c]-q[c])).collect() } }
fn main() {
    let mask = mask_pixels(&read_rgb(&asset("refs/bunny_mask.exr")).unwrap());
    let o2 = read_rgb("/tmp/mcr/bunny_courtyard_direct_256.exr".as_ref()).unwrap();
    let o3 = read_rgb("/tmp/mcr/bunny_courtyard_onebounce_256.exr".as_ref()).unwrap();
    let r2 = read_rgb(&asset("refs/bunny_courtyard_direct.exr")).unwrap();
    let r3 = read_rgb(&asset("refs/bunny_courtyard_onebounce.exr")).unwrap();
    let oi = sub(&o3, &o2); let ri = sub(&r3, &r2);
    println!("indirect mean ours {} ref {}", mean(&oi, &mask), mean(&ri, &mask));
    let (bo, blocks) = block_means(&oi, &mask, 32, 256);
    let (br, _) = block_means(&ri, &mask, 32, 256);
    for by in 0..8 {
        let line: Vec<String> = (0..8).map(|bx| { let b = by*8+bx; if blocks.contains(&b) { format!("{:.4}/{:.4}", bo.pixels[b][1], br.pixels[b][1]) } else { "      .      ".into() } }).collect();
        println!("{}", line.join(" "));
    }
    let all: Vec<usize> = (0..65536).collect();
    let (bo8, _) = block_means(&oi, &all, 8, 1);
    let (br8, _) = block_means(&ri, &all, 8, 1);
    let mut ratio = RgbImage::new(32, 32);
    for i in 0..1024 { let r = (bo8.pixels[i][1] as f64 / br8.pixels[i][1].max(1e-4) as f64).ln() as f32; ratio.pixels[i] = if br8.pixels[i][1] < 0.005 { [0.0, 0.0, 0.0] } else { [ (0.5 + 4.0*r).max(0.0), 0.5, (0.5 - 4.0*r).max(0.0)] }; }
    let mut big = RgbImage::new(256, 256);
    for y in 0..256 { for x in 0..256 { big.set(x, y, ratio.get(x/8, y/8)); } }
    write_png("/tmp/mcr/ratio.png".as_ref(), &big, 0.0).unwrap();
    write_png("/tmp/mcr/ind_ours.png".as_ref(), &oi, 3.0).unwrap();
    write_png("/tmp/mcr/ind_ref.png".as_ref(), &ri, 3.0).unwrap();
}
