//! Bench helper until `relight DTIT.npz` is wired: relights a DTIT model under the scene's
//! lights (or a LIGHTS.json), writes `<prefix>_{direct,indirect,total}.exr` for the first
//! frame and prints the mean per-frame timings over `frames` repetitions.
//!
//! `cargo run --release -p dtit-build --example relight_frames -- SCENE DTIT.npz PREFIX [FRAMES] [LIGHTS.json] [THREADS] [exact]`
//! (`exact`: every bounce through K, [`models::dtit::BounceSolver::Exact`], not the coarse series)

use formats::image::write_exr;
use formats::lights::read_lights;
use formats::scene::Scene;
use models::dtit::DtitModel;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().collect();
    let scene = Scene::load(Path::new(&args[1]))?;
    let mut model = DtitModel::load(Path::new(&args[2]))?;
    if args.get(7).is_some_and(|a| a == "exact") {
        model.set_bounce_solver(models::dtit::BounceSolver::Exact);
    }
    let prefix = &args[3];
    let repeats: usize = args.get(4).map_or(Ok(20), |s| s.parse())?;
    let frames = match args.get(5).filter(|s| !s.is_empty() && *s != "-") {
        Some(p) => read_lights(Path::new(p))?,
        None => vec![scene.lights.clone()],
    };
    let threads: usize = args.get(6).map_or(Ok(2), |s| s.parse())?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    pool.install(|| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let accel = trace::SceneAccel::build(&scene);
        let relighter = model.bind(&scene, &accel)?;
        for (f, lights) in frames.iter().enumerate() {
            let frame = relighter.relight(lights);
            let name = |what: &str| format!("{prefix}_f{f}_{what}.exr");
            write_exr(Path::new(&name("direct")), &frame.direct)?;
            write_exr(Path::new(&name("indirect")), &frame.indirect)?;
            write_exr(Path::new(&name("total")), &frame.total)?;
        }
        let (mut shadow, mut transform, mut matvec) = (0.0, 0.0, 0.0);
        for k in 0..repeats {
            let t = relighter.relight(&frames[k % frames.len()]).timings;
            shadow += t.shadow_ms;
            transform += t.transform_ms;
            matvec += t.matvec_ms;
        }
        let n = repeats as f64;
        println!(
            "threads {threads} frames {repeats}: shadow {:.2} ms, transform {:.2} ms, matvec {:.2} ms, total {:.2} ms/frame ({:.1} fps); nnz {}",
            shadow / n,
            transform / n,
            matvec / n,
            (shadow + transform + matvec) / n,
            1e3 * n / (shadow + transform + matvec),
            model.nnz()
        );
        Ok(())
    })
}
