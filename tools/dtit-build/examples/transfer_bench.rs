//! Bench helper: the transfer part of a frame (Haar transforms and mat-vecs, no shadow rays)
//! per bounce solver, against the f64 CSR series on the file's matrices (the pre-compact
//! path, `reference`). Loads a model, re-selects every row to K coefficients, computes the
//! direct light once, then times `Transfer::indirect` over FRAMES repetitions and prints one
//! CSV line per solver:
//! `solver,bytes,prepare_ms,transform_ms,matvec_ms,cpu_ms,indirect_vs_reference,total_rel_rmse,indirect_rel_rmse`
//! (`indirect_vs_reference`: relative RMSE of the indirect image against the reference
//! path's, over all pixels; the last two against the Mitsuba references inside MASK, as
//! `dtit_sweep` does; `cpu_ms`: process CPU time per frame, both threads).
//!
//! `transfer_bench SCENE DTIT.npz K SOLVERS [THREADS] [FRAMES] [REF_DIRECT REF_FULL MASK]`
//! with SOLVERS a comma list of `reference`, `exact`, `coarse:E:C` (E exact bounces, the
//! later ones on C × C clusters).

use formats::image::{read_rgb, RgbImage};
use formats::scene::Scene;
use formats::sparse::KeepRule;
use models::dtit::transfer::{haar_rgb, sparse_times};
use models::dtit::{BounceSolver, DtitModel, FrameTimings};
use std::path::Path;
use std::time::Instant;

type Error = Box<dyn std::error::Error + Send + Sync>;

mod common;
use common::cpu_ms;

/// The f64 Neumann series on the CSR matrices: the relighting path before `transfer`.
fn reference_indirect(model: &DtitModel, direct: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut total = direct.to_vec();
    if let Some(k) = &model.bounce {
        let mut current = direct.to_vec();
        for _ in 1..model.bounces {
            current = sparse_times(k, &haar_rgb(&current, model.gather_side));
            for ((b, rho), t) in current.iter_mut().zip(&model.gather_albedo).zip(total.iter_mut()) {
                for c in 0..3 {
                    b[c] *= rho[c];
                    t[c] += b[c];
                }
            }
        }
    }
    let mut pixels = sparse_times(&model.final_gather, &haar_rgb(&total, model.gather_side));
    for (v, rho) in pixels.iter_mut().zip(&model.pixel_albedo) {
        for c in 0..3 {
            v[c] *= rho[c];
        }
    }
    pixels
}

fn relative_rmse(test: &[[f32; 3]], reference: &[[f32; 3]]) -> f64 {
    let (mut err, mut norm) = (0.0f64, 0.0f64);
    for (t, r) in test.iter().zip(reference) {
        for c in 0..3 {
            err += (f64::from(t[c]) - f64::from(r[c])).powi(2);
            norm += f64::from(r[c]).powi(2);
        }
    }
    (err / norm).sqrt()
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(Path::new(&args[1]))?;
    let keep: usize = args[3].parse()?;
    let model = DtitModel::load(Path::new(&args[2]))?.truncated(KeepRule::Top(keep));
    let solvers: Vec<&str> = args[4].split(',').collect();
    let threads: usize = args.get(5).map_or(Ok(2), |s| s.parse())?;
    let frames: usize = args.get(6).map_or(Ok(10), |s| s.parse())?;
    let references = match args.get(7..10) {
        Some([d, f, m]) => {
            let (direct, full) = (read_rgb(Path::new(d))?, read_rgb(Path::new(f))?);
            let mut indirect = full.clone();
            for (i, d) in indirect.pixels.iter_mut().zip(&direct.pixels) {
                *i = [i[0] - d[0], i[1] - d[1], i[2] - d[2]];
            }
            Some((full, indirect, read_rgb(Path::new(m))?))
        }
        _ => None,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| -> Result<(), Error> {
        let accel = trace::SceneAccel::build(&scene);
        let relighter = model.bind(&scene, &accel)?;
        let lights = &scene.lights;
        let frame = relighter.relight(lights);
        let gather_direct = relighter.gather_direct(lights);
        let reference = reference_indirect(&model, &gather_direct);
        println!("solver,bytes,prepare_ms,transform_ms,matvec_ms,cpu_ms,indirect_vs_reference,total_rel_rmse,indirect_rel_rmse");
        for name in solvers {
            let mut m = model.clone();
            let mut timings = FrameTimings::default();
            let (indirect, bytes, prepare, cpu) = if name == "reference" {
                let cpu_start = cpu_ms();
                for _ in 0..frames {
                    let t = Instant::now();
                    std::hint::black_box(reference_indirect(&m, &gather_direct));
                    timings.matvec_ms += t.elapsed().as_secs_f64() * 1e3;
                }
                (reference.clone(), 8 * m.nnz(), 0.0, cpu_ms() - cpu_start)
            } else {
                let solver = match name.split(':').collect::<Vec<_>>().as_slice() {
                    ["exact"] => BounceSolver::Exact,
                    ["coarse", e, c] => BounceSolver::Coarse { exact_bounces: e.parse()?, coarse_side: c.parse()? },
                    _ => return Err(format!("unknown solver {name}").into()),
                };
                m.set_bounce_solver(solver);
                let t = Instant::now();
                let transfer = m.transfer();
                let prepare = t.elapsed().as_secs_f64() * 1e3;
                let indirect = transfer.indirect(&gather_direct, &mut FrameTimings::default());
                let cpu_start = cpu_ms();
                for _ in 0..frames {
                    std::hint::black_box(transfer.indirect(&gather_direct, &mut timings));
                }
                (indirect, transfer.bytes(), prepare, cpu_ms() - cpu_start)
            };
            let cpu = cpu / frames as f64;
            let n = frames as f64;
            let image = |pixels: Vec<[f32; 3]>| RgbImage { width: frame.direct.width, height: frame.direct.height, pixels };
            let errors = match &references {
                Some((full, indirect_ref, mask)) => {
                    let total: Vec<[f32; 3]> = frame
                        .direct
                        .pixels
                        .iter()
                        .zip(&indirect)
                        .map(|(d, i)| [d[0] + i[0], d[1] + i[1], d[2] + i[2]])
                        .collect();
                    let t = compare::compare(&image(total), full, Some(mask))?.rel_rmse;
                    let i = compare::compare(&image(indirect.clone()), indirect_ref, Some(mask))?.rel_rmse;
                    format!("{t:.5},{i:.5}")
                }
                None => ",".into(),
            };
            println!(
                "{name},{bytes},{prepare:.1},{:.3},{:.3},{cpu:.2},{:.6},{errors}",
                timings.transform_ms / n,
                timings.matvec_ms / n,
                relative_rmse(&indirect, &reference)
            );
        }
        Ok(())
    })
}
