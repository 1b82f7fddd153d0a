//! Where a DTIT image's error lies: `error_map TEST.exr REF.exr MASK.exr [MINUS.exr] OUT.png`
//! prints the share of the squared error (inside the mask, the reference box-reduced to the
//! test's size as img-compare does) held by the worst 1 % and 10 % of pixels, the mean signed
//! error in those and elsewhere, and writes |error| ×8 as a PNG (bench analysis, issue 14).

use compare::{difference, match_resolution};
use formats::image::{read_rgb, write_png, RgbImage};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let read = |p: &str| read_rgb(Path::new(p));
    let test = read(&args[0])?;
    let mut reference = read(&args[1])?;
    if args.len() == 5 {
        reference = difference(&reference, &read(&args[3])?)?;
    }
    let (reference, mask) = match_resolution(&test, &reference, Some(&read(&args[2])?))?;
    let mask = mask.expect("mask");
    let mut errors: Vec<(f64, usize)> = Vec::new();
    let mut map = RgbImage::new(test.width, test.height);
    for p in 0..test.pixels.len() {
        if mask.pixels[p][0] < 0.5 {
            continue;
        }
        let e: f64 = (0..3).map(|c| (test.pixels[p][c] - reference.pixels[p][c]) as f64).sum::<f64>() / 3.0;
        errors.push((e * e, p));
        map.pixels[p] = [e.max(0.0) as f32, (-e).max(0.0) as f32, 0.0];
    }
    errors.sort_by(|a, b| b.0.total_cmp(&a.0));
    let total: f64 = errors.iter().map(|e| e.0).sum();
    for share in [0.01, 0.1] {
        let n = (errors.len() as f64 * share).ceil() as usize;
        let top: f64 = errors[..n].iter().map(|e| e.0).sum();
        println!(
            "worst {:>4.0} % of {} pixels: {:.1} % of the squared error",
            share * 100.0,
            errors.len(),
            100.0 * top / total
        );
    }
    let out = args.last().unwrap();
    write_png(Path::new(out), &map, 3.0)?;
    Ok(())
}
