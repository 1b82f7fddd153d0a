//! Bench helper: error and speed versus kept coefficients from one precompute. Loads a model
//! built with a large `--keep-top`, re-selects every row to each K (`DtitModel::truncated`),
//! relights the scene's own lights (or frame 0 of a LIGHTS.json) and writes
//! `OUTDIR/k<K>_{direct,indirect,total}.{exr,png}` (the PNGs side by side are the artefact
//! sheet: blocky indirect light at small K), then prints one CSV line per K:
//! `keep,nnz,bytes,shadow_rays,shadow_ms,transform_ms,matvec_ms,wall_ms,cpu_ms,total_rel_rmse,
//! indirect_rel_rmse,direct_rel_rmse` (timings per frame, mean over FRAMES frames; cpu_ms is
//! process CPU time per frame from /proc/self/stat, which a busy machine does not inflate the
//! way it does wall time; errors by `compare::compare` inside MASK against REF_FULL,
//! REF_FULL − REF_DIRECT and REF_DIRECT, or empty without references).
//!
//! `dtit_sweep SCENE DTIT.npz OUTDIR K1,K2,... [THREADS] [FRAMES] [REF_DIRECT REF_FULL MASK]`

use formats::image::{read_rgb, write_exr, write_png};
use formats::scene::Scene;
use formats::sparse::KeepRule;
use models::dtit::DtitModel;
use std::path::Path;
use std::time::Instant;

type Error = Box<dyn std::error::Error + Send + Sync>;

mod common;
use common::cpu_ms;

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(Path::new(&args[1]))?;
    let model = DtitModel::load(Path::new(&args[2]))?;
    let outdir = Path::new(&args[3]);
    let keeps: Vec<usize> = args[4].split(',').map(str::parse).collect::<Result<_, _>>()?;
    let threads: usize = args.get(5).map_or(Ok(2), |s| s.parse())?;
    let frames: usize = args.get(6).map_or(Ok(10), |s| s.parse())?;
    let lights = scene.lights.clone();
    let references = match args.get(7..10) {
        Some([d, f, m]) => {
            let (direct, full) = (read_rgb(Path::new(d))?, read_rgb(Path::new(f))?);
            let mut indirect = full.clone();
            for (i, d) in indirect.pixels.iter_mut().zip(&direct.pixels) {
                *i = [i[0] - d[0], i[1] - d[1], i[2] - d[2]];
            }
            Some((direct, full, indirect, read_rgb(Path::new(m))?))
        }
        _ => None,
    };
    std::fs::create_dir_all(outdir)?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| -> Result<(), Error> {
        let accel = trace::SceneAccel::build(&scene);
        println!("keep,nnz,bytes,shadow_rays,shadow_ms,transform_ms,matvec_ms,wall_ms,cpu_ms,total_rel_rmse,indirect_rel_rmse,direct_rel_rmse");
        for &k in &keeps {
            let m = model.truncated(KeepRule::Top(k));
            let relighter = m.bind(&scene, &accel)?;
            let frame = relighter.relight(&lights);
            for (what, image) in [("direct", &frame.direct), ("indirect", &frame.indirect), ("total", &frame.total)] {
                write_exr(&outdir.join(format!("k{k}_{what}.exr")), image)?;
                write_png(&outdir.join(format!("k{k}_{what}.png")), image, 0.0)?;
            }
            let (mut s, mut t, mut v) = (0.0, 0.0, 0.0);
            let (start, cpu_start) = (Instant::now(), cpu_ms());
            for _ in 0..frames {
                let timings = relighter.relight(&lights).timings;
                s += timings.shadow_ms;
                t += timings.transform_ms;
                v += timings.matvec_ms;
            }
            let n = frames as f64;
            let wall = start.elapsed().as_secs_f64() * 1e3 / n;
            let cpu = (cpu_ms() - cpu_start) / n;
            // CSR bytes: f32 data + i32 indices + i32 indptr, for F and K.
            let bytes = 8 * m.nnz() + 4 * (m.final_gather.rows + 1) + m.bounce.as_ref().map_or(0, |b| 4 * (b.rows + 1));
            let errors = match &references {
                Some((direct, full, indirect, mask)) => {
                    let rel = |test, reference| -> Result<String, Error> {
                        Ok(format!("{:.5}", compare::compare(test, reference, Some(mask))?.rel_rmse))
                    };
                    format!("{},{},{}", rel(&frame.total, full)?, rel(&frame.indirect, indirect)?, rel(&frame.direct, direct)?)
                }
                None => ",,".into(),
            };
            println!("{k},{},{bytes},{},{:.3},{:.3},{:.3},{wall:.3},{cpu:.3},{errors}", m.nnz(), frame.timings.shadow_rays, s / n, t / n, v / n);
        }
        Ok(())
    })
}
