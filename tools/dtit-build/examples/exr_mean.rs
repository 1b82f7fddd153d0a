//! `exr_mean OUT.exr A.exr B.exr ...`: the per-pixel mean of equally sized EXRs, e.g. of
//! mc-render references rendered with different seeds (their noise falls as 1/√n), for the
//! issue-14 DTIT benchmark.

use formats::image::{read_rgb, write_exr};
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let images = args[1..].iter().map(|p| read_rgb(Path::new(p))).collect::<Result<Vec<_>, _>>()?;
    let mut mean = images[0].clone();
    for (p, pixel) in mean.pixels.iter_mut().enumerate() {
        for c in 0..3 {
            pixel[c] = (images.iter().map(|i| f64::from(i.pixels[p][c])).sum::<f64>() / images.len() as f64) as f32;
        }
    }
    write_exr(Path::new(&args[0]), &mean)?;
    Ok(())
}
