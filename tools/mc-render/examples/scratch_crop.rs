#[path = "../tests/common/mod.rs"]
mod common;
use common::*;
use formats::image::{read_rgb, write_png, RgbImage};
fn main() {
    let r2 = read_rgb(&asset("refs/bunny_courtyard_direct.exr")).unwrap();
    let r3 = read_rgb(&asset("refs/bunny_courtyard_onebounce.exr")).unwrap();
    let (x0, y0, n, z) = (0, 190, 64, 4);
    for (name, img) in [("r2", &r2), ("r3", &r3)] {
        let mut out = RgbImage::new(n * z, n * z);
        for y in 0..n*z { for x in 0..n*z { out.set(x, y, img.get(x0 + x / z, y0 + y / z)); } }
        write_png(format!("/tmp/mcr/crop_{name}.png").as_ref(), &out, 0.0).unwrap();
    }
    let mut out = RgbImage::new(n * z, n * z);
    for y in 0..n*z { for x in 0..n*z { let a = r3.get(x0+x/z, y0+y/z); let b = r2.get(x0+x/z, y0+y/z); out.set(x, y, std::array::from_fn(|c| a[c]-b[c])); } }
    write_png("/tmp/mcr/crop_ind.png".as_ref(), &out, 4.0).unwrap();
    for y in 200..204 { let row: Vec<String> = (0..16).map(|x| format!("{:.3}", r3.get(x,y)[1]-r2.get(x,y)[1])).collect(); println!("{}", row.join(" ")); }
}
#[allow(dead_code)]
fn unused() {}
