//! Times relighting straight from a pca-fit model (`PcaModel::project_lighting` +
//! `relight_into`, the per-frame work of `relight MODEL.npz`, without rasterisation):
//!
//!     cargo run --release -p pca-fit --example relight_timing -- MODEL.npz [FRAMES] [THREADS]
//!
//! The lighting's basis is the one MODEL.npz.json records.
//!
//! Each frame gets a different lighting vector (the values do not change the cost); prints the
//! median and min–max ms/frame of the projection, the per-row synthesis and their sum.

use anyhow::{bail, Context, Result};
use models::Lighting;
use pca_fit::PcaModel;
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    if let Err(e) = run() {
        eprintln!("relight_timing: error: {e:#}");
        std::process::exit(2);
    }
}

fn run() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first().map(PathBuf::from) else {
        bail!("usage: relight_timing MODEL.npz [FRAMES] [THREADS]")
    };
    let frames: usize = args.get(1).map_or(Ok(32), |s| s.parse())?;
    let threads: usize = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let model = PcaModel::read(&path)?;
    let basis = formats::sidecar::read_for(&path, None)?.basis.context("the model's sidecar records no basis")?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let mut out = vec![[0.0f32; 3]; model.outputs()];
    let (mut project, mut synth) = (Vec::new(), Vec::new());
    for f in 0..frames {
        let lighting: Vec<[f32; 3]> =
            (0..model.cols).map(|j| [((j + f) % 7) as f32 * 0.1, ((j * 3 + f) % 5) as f32 * 0.1, 0.3]).collect();
        let lighting = Lighting::from_rgb(basis, &lighting);
        pool.install(|| -> Result<()> {
            let t = Instant::now();
            let p = model.project_lighting(&lighting)?;
            project.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            model.relight_into(&p, &mut out)?;
            synth.push(t.elapsed().as_secs_f64() * 1e3);
            Ok(())
        })?;
    }
    let total: Vec<f64> = project.iter().zip(&synth).map(|(a, b)| a + b).collect();
    let stats = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        format!("{:.4} [{:.4}–{:.4}]", s[s.len() / 2], s[0], s[s.len() - 1])
    };
    println!(
        "{}: {} rows, K={} R≤{}, {} threads, {frames} frames, ms/frame median [min–max]: project {} synthesis {} total {}",
        path.display(), model.rows, model.clusters, model.max_rank, pool.current_num_threads(),
        stats(&project), stats(&synth), stats(&total)
    );
    Ok(())
}
