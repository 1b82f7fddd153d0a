//! Non-standard (`haar:R`) against standard Haar decomposition, at equal coefficient counts:
//!
//!   cargo run --release -p wavelet-encode --example decompositions -- T.npy ENV.exr...
//!
//! T.npy is a dense cube:R transport. For each environment and K, the K largest lighting
//! coefficients (RGB norm) of each decomposition are kept and the image error
//! ‖T·L̃ − T·L‖/‖T·L‖ is reported; for each kept fraction of a row, the relative Frobenius
//! error of the transport. CSV on stdout.

use formats::cubemap::CubeMap;
use formats::envmap::LatLongMap;
use formats::haar::{forward_cube, forward_cube_standard, inverse_cube, inverse_cube_standard, HaarScratch};
use std::path::PathBuf;

/// A forward or inverse Haar transform of one face.
type Transform = Box<dyn Fn(&[f64], &mut [f64], &mut HaarScratch<f64>)>;

fn top_k(coeffs: &[f64], k: usize) -> Vec<f64> {
    let mut order: Vec<usize> = (0..coeffs.len()).collect();
    order.sort_by(|&a, &b| coeffs[b].abs().total_cmp(&coeffs[a].abs()).then(a.cmp(&b)));
    let mut kept = vec![0.0; coeffs.len()];
    for &j in order.iter().take(k) {
        kept[j] = coeffs[j];
    }
    kept
}

fn main() -> anyhow::Result<()> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    anyhow::ensure!(args.len() >= 2, "usage: decompositions T.npy ENV.exr...");
    let t = formats::npy::read_matrix(&args[0])?;
    let r = (t.cols / 6).isqrt();
    let mut scratch = HaarScratch::<f64>::new();
    let transforms: [(&str, Transform, Transform); 2] = [
        ("non-standard", Box::new(forward_cube), Box::new(inverse_cube)),
        ("standard", Box::new(|x, y, _| forward_cube_standard(x, y)), Box::new(|x, y, _| inverse_cube_standard(x, y))),
    ];
    println!("what,input,decomposition,k_or_percent,relative_error");
    let image = |l: &[Vec<f64>]| -> Vec<f64> {
        (0..t.rows)
            .flat_map(|i| (0..3).map(move |c| (i, c)))
            .map(|(i, c)| t.row(i).iter().zip(&l[c]).map(|(a, b)| *a as f64 * b).sum())
            .collect()
    };
    for env in &args[1..] {
        let cube = CubeMap::from_latlong(&LatLongMap::read(env)?, r);
        let channels: Vec<Vec<f64>> = (0..3).map(|c| cube.texels.iter().map(|v| v[c] as f64).collect()).collect();
        let exact = image(&channels);
        let norm: f64 = exact.iter().map(|v| v * v).sum::<f64>().sqrt();
        for (name, fwd, inv) in &transforms {
            let coeffs: Vec<Vec<f64>> = channels
                .iter()
                .map(|x| {
                    let mut y = vec![0.0; x.len()];
                    fwd(x, &mut y, &mut scratch);
                    y
                })
                .collect();
            for k in [10, 20, 50, 100, 200, 500, 1000] {
                // One index set for the three channels, ranked by the RGB norm.
                let rgb: Vec<f64> =
                    (0..coeffs[0].len()).map(|j| (0..3).map(|c| coeffs[c][j].powi(2)).sum::<f64>().sqrt()).collect();
                let keep = top_k(&rgb, k);
                let truncated: Vec<Vec<f64>> = coeffs
                    .iter()
                    .map(|cc| {
                        let kept: Vec<f64> =
                            cc.iter().zip(&keep).map(|(v, w)| if *w != 0.0 { *v } else { 0.0 }).collect();
                        let mut x = vec![0.0; kept.len()];
                        inv(&kept, &mut x, &mut scratch);
                        x
                    })
                    .collect();
                let approx = image(&truncated);
                let err: f64 = approx.iter().zip(&exact).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
                println!("lighting_image,{},{name},{k},{:.5e}", env.display(), err / norm);
            }
        }
    }
    for (name, fwd, _) in &transforms {
        for pct in [1, 2, 5, 10, 25] {
            let k = t.cols * pct / 100;
            let (mut err, mut total) = (0.0, 0.0);
            for i in 0..t.rows {
                let x: Vec<f64> = t.row(i).iter().map(|&v| v as f64).collect();
                let mut y = vec![0.0; x.len()];
                fwd(&x, &mut y, &mut scratch);
                let kept = top_k(&y, k);
                err += y.iter().zip(&kept).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
                total += y.iter().map(|a| a * a).sum::<f64>();
            }
            println!("transport_rows,{},{name},{pct},{:.5e}", args[0].display(), (err / total).sqrt());
        }
    }
    Ok(())
}
