//! Wall time of loading a scene and building its `SceneAccel`, stage by stage (issue 12: load
//! and build of 1.5 M triangles in ≤ 3 s). The scene is loaded and built `--repeat` times (the
//! first run also warms the page cache); the fastest time of each stage is printed. The BVH
//! (PLOC, reorder) and the per-vertex tables (vertex origins, corner tolerances) are built side
//! by side: their own times overlap, "the two side by side" is the wall time of both.
//!
//! cargo run --release -p relume-trace --example load_build_times -- SCENE [--threads 2] [--repeat 3]

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use formats::scene::Scene;
use trace::SceneAccel;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut scene_path = None;
    let (mut threads, mut repeat) = (2usize, 3usize);
    while let Some(arg) = args.next() {
        let mut number = |flag: &str| -> Option<usize> {
            let value = args.next()?;
            value.parse().ok().filter(|&n| n > 0).or_else(|| {
                eprintln!("load_build_times: {flag} {value:?} is not a positive whole number");
                None
            })
        };
        match arg.as_str() {
            "--threads" => match number("--threads") {
                Some(n) => threads = n,
                None => return ExitCode::from(2),
            },
            "--repeat" => match number("--repeat") {
                Some(n) => repeat = n,
                None => return ExitCode::from(2),
            },
            _ => scene_path = Some(PathBuf::from(arg)),
        }
    }
    let Some(path) = scene_path else {
        eprintln!("usage: load_build_times SCENE [--threads N] [--repeat N]");
        return ExitCode::from(2);
    };
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool,
        Err(e) => {
            eprintln!("load_build_times: {e}");
            return ExitCode::from(2);
        }
    };
    let mut best: Vec<(&str, Duration)> = Vec::new();
    let mut record = |stages: Vec<(&'static str, Duration)>| {
        if best.is_empty() {
            best = stages;
        } else {
            for (b, (_, d)) in best.iter_mut().zip(stages) {
                b.1 = b.1.min(d);
            }
        }
    };
    let mut summary = String::new();
    for _ in 0..repeat {
        let result = pool.install(|| {
            let start = Instant::now();
            let (scene, load) = Scene::load_timed(&path)?;
            let loaded = start.elapsed();
            let start = Instant::now();
            let (accel, build) = SceneAccel::build_timed(&scene);
            let built = start.elapsed();
            summary = format!(
                "{}: {} triangles, {} vertices, content hash {}",
                path.display(),
                scene.triangles.len(),
                scene.positions.len(),
                scene.content_hash
            );
            drop(accel);
            Ok::<_, formats::FormatError>(vec![
                ("load: read + parse", load.read),
                ("load: flatten", load.flatten),
                ("load: clean", load.clean),
                ("load: content hash", load.hash),
                ("load total", loaded),
                ("build: scene_triangles", build.scene_triangles),
                ("build: obvhs PLOC", build.bvh),
                ("build: reorder", build.reorder),
                ("build: corner_tolerances", build.corner_tolerances),
                ("build: the two side by side", build.overlapped),
                ("build: copies", build.copies),
                ("build total", built),
                ("load + build", loaded + built),
            ])
        });
        match result {
            Ok(stages) => record(stages),
            Err(e) => {
                eprintln!("load_build_times: {e}");
                return ExitCode::from(2);
            }
        }
    }
    println!("{summary}");
    println!("{threads} threads, best of {repeat}:");
    for (name, d) in &best {
        println!("  {name:<28} {:>9.3} s", d.as_secs_f64());
    }
    ExitCode::SUCCESS
}
