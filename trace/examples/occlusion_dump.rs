//! The relume half of the side-by-side occlusion benchmark against Embree 4
//! (`bench/embree/run.sh`, `bench/embree/embree_occlusion.py`).
//!
//! Builds the ray set deterministically — from every vertex of the scene, `--rays-per-vertex`
//! cosine-distributed directions about the vertex normal (stream `Rng::for_stream(seed, vertex)`),
//! origin `VertexOrigins::ray_origin`, t_max = ∞ — and writes it with the triangles to
//! `OUT_DIR`, so that Embree traces exactly the same rays:
//!
//! - `triangles.npy`  f32 (T, 3, 3): the corners of every triangle, in `Scene::triangles` order
//! - `origins.npy`    f32 (N, 3)
//! - `directions.npy` f32 (N, 3), unit
//! - `occluded.npy`   u8 (N,): relume's answer per ray (1 = occluded), for the agreement check
//!
//! Then it times `SceneAccel::occluded` over all rays, best of `--rounds`, on 1 thread (the
//! calling thread) and on a 2-thread rayon pool, and prints one CSV row per (threads, clock) on
//! stdout: `tracer,threads,clock,rays,seconds,rays_per_s,occluded`. `clock` is `wall`, or `cpu`:
//! the CPU time of the tracing threads summed (Linux `/proc/thread-self/schedstat`), so that
//! its rays_per_s is the throughput per busy core, which time stolen by other processes on a
//! shared machine does not lower.
//!
//! cargo build --release --example occlusion_dump -p relume-trace
//! target/release/examples/occlusion_dump OUT_DIR [--scene S] [--rays-per-vertex K] [--seed N]

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use formats::npy::{write_array, NpyArray};
use formats::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use trace::accel::VertexOrigins;
use trace::sampling::{cosine_hemisphere, orthonormal_frame, Rng};
use trace::SceneAccel;

/// Dump an incoherent occlusion ray set for Embree and time relume on it.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Directory for triangles.npy, origins.npy, directions.npy and occluded.npy (created).
    out_dir: PathBuf,
    /// Scene to load (.gltf, .glb or .obj).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/bunny/bunny_on_plane.gltf"))]
    scene: PathBuf,
    /// Directions per vertex.
    #[arg(long, default_value_t = 256)]
    rays_per_vertex: usize,
    /// Seed of the direction streams.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Timed passes over all rays per thread count; the fastest is reported.
    #[arg(long, default_value_t = 5)]
    rounds: usize,
    /// Thread counts to time (rayon pools of that size; 1 traces on the calling thread).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
}

fn main() {
    let args = Args::parse();
    if let Err(message) = run(&args) {
        eprintln!("occlusion_dump: error: {message}");
        std::process::exit(2);
    }
}

fn run(args: &Args) -> Result<(), String> {
    let scene = Scene::load(&args.scene).map_err(|e| e.to_string())?;
    let accel = SceneAccel::build(&scene);
    let rays = vertex_rays(&scene, args.rays_per_vertex, args.seed);
    eprintln!(
        "{}: {} vertices, {} triangles, {} rays ({} per vertex)",
        args.scene.display(),
        scene.positions.len(),
        scene.triangles.len(),
        rays.len(),
        args.rays_per_vertex
    );

    // The answer Embree is compared against, traced once outside the timing.
    let occluded: Vec<u8> = rays.iter().map(|&(o, d)| u8::from(accel.occluded(o, d, f32::INFINITY))).collect();
    write_dump(&args.out_dir, &scene, &rays, &occluded)?;
    let expected = occluded.iter().filter(|&&b| b == 1).count();

    per_call_floor(&scene, &accel, &rays, args.rounds)?;
    println!("tracer,threads,clock,rays,seconds,rays_per_s,occluded");
    for &threads in &args.threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
        let count = |rays: &[(Vec3, Vec3)]| -> usize {
            if threads == 1 {
                rays.iter().filter(|&&(o, d)| accel.occluded(o, d, f32::INFINITY)).count()
            } else {
                pool.install(|| {
                    rays.par_iter().with_min_len(4096).filter(|&&(o, d)| accel.occluded(o, d, f32::INFINITY)).count()
                })
            }
        };
        let best = best_of(args.rounds, &pool, threads, || count(&rays))?;
        if best.occluded != expected {
            return Err(format!(
                "{threads} threads counted {} occluded rays, 1 pass counted {expected}",
                best.occluded
            ));
        }
        for (clock, seconds) in [("wall", best.wall), ("cpu", best.cpu)] {
            println!(
                "relume,{threads},{clock},{},{seconds:.6},{:.0},{}",
                rays.len(),
                rays.len() as f64 / seconds,
                best.occluded
            );
        }
    }
    Ok(())
}

/// From every vertex, `per_vertex` cosine-distributed directions about its normal (pdf cos θ/π,
/// the distribution of the transport's rays), each from the vertex's robust ray origin.
fn vertex_rays(scene: &Scene, per_vertex: usize, seed: u64) -> Vec<(Vec3, Vec3)> {
    let origins = VertexOrigins::new(scene);
    let mut rays = Vec::with_capacity(scene.positions.len() * per_vertex);
    for (v, &n) in scene.normals.iter().enumerate() {
        let mut rng = Rng::for_stream(seed, v as u64);
        let (t, b) = orthonormal_frame(n);
        for _ in 0..per_vertex {
            let l = cosine_hemisphere(rng.next_f32(), rng.next_f32());
            let dir = (l.x * t + l.y * b + l.z * n).normalize();
            rays.push((origins.ray_origin(v, dir), dir));
        }
    }
    rays
}

fn write_dump(dir: &Path, scene: &Scene, rays: &[(Vec3, Vec3)], occluded: &[u8]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let corners: Vec<f32> =
        scene.triangles.iter().flat_map(|t| t.iter().flat_map(|&v| scene.positions[v as usize].to_array())).collect();
    let vec3s = |pick: fn(&(Vec3, Vec3)) -> Vec3| -> NpyArray<f32> {
        NpyArray { shape: vec![rays.len(), 3], data: rays.iter().flat_map(|r| pick(r).to_array()).collect() }
    };
    let write = |name: &str, result: formats::Result<()>| result.map_err(|e| format!("{name}: {e}"));
    write(
        "triangles",
        write_array(&dir.join("triangles.npy"), &NpyArray { shape: vec![scene.triangles.len(), 3, 3], data: corners }),
    )?;
    write("origins", write_array(&dir.join("origins.npy"), &vec3s(|r| r.0)))?;
    write("directions", write_array(&dir.join("directions.npy"), &vec3s(|r| r.1)))?;
    write(
        "occluded",
        write_array(&dir.join("occluded.npy"), &NpyArray { shape: vec![occluded.len()], data: occluded.to_vec() }),
    )
}

/// The cost of a query that ends at the root box test (the same number of rays, placed far
/// outside the scene's bounds and pointing away), printed beside the cost of the real rays: the
/// per-call overhead, the same measurement `embree_occlusion.py` makes for Embree.
fn per_call_floor(scene: &Scene, accel: &SceneAccel, rays: &[(Vec3, Vec3)], rounds: usize) -> Result<(), String> {
    let (lo, hi) =
        scene.positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let far = hi + 10.0 * (hi - lo);
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().map_err(|e| e.to_string())?;
    let trace = |rays: &mut dyn Iterator<Item = (Vec3, Vec3)>| {
        rays.filter(|&(o, d)| accel.occluded(o, d, f32::INFINITY)).count()
    };
    let floor = best_of(rounds, &one_thread, 1, || trace(&mut (0..rays.len()).map(|_| (far, Vec3::Y))))?;
    let real = best_of(rounds, &one_thread, 1, || trace(&mut rays.iter().copied()))?;
    let ns = |seconds: f64| 1e9 * seconds / rays.len() as f64;
    eprintln!(
        "relume: per-call floor (rays missing the root box): {:.1} ns/ray of {:.1} ns/ray thread CPU ({:.1} of {:.1} wall)",
        ns(floor.cpu),
        ns(real.cpu),
        ns(floor.wall),
        ns(real.wall)
    );
    Ok(())
}

/// The fastest of `rounds` passes, by wall time and by CPU time separately.
struct Best {
    wall: f64,
    cpu: f64,
    occluded: usize,
}

/// Times `pass` `rounds` times. CPU time is summed over the threads that trace: the calling
/// thread for 1 thread, every worker of `pool` otherwise (read on each worker by a broadcast).
fn best_of(
    rounds: usize,
    pool: &rayon::ThreadPool,
    threads: usize,
    mut pass: impl FnMut() -> usize,
) -> Result<Best, String> {
    let cpu_now = || -> Result<f64, String> {
        let seconds = if threads == 1 {
            thread_cpu_seconds()
        } else {
            pool.broadcast(|_| thread_cpu_seconds()).into_iter().sum::<Option<f64>>()
        };
        seconds.ok_or_else(|| "cannot read /proc/thread-self/schedstat for CPU time".to_string())
    };
    let mut best = Best { wall: f64::INFINITY, cpu: f64::INFINITY, occluded: 0 };
    for _ in 0..rounds.max(1) {
        let (start, start_cpu) = (Instant::now(), cpu_now()?);
        best.occluded = pass();
        best.wall = best.wall.min(start.elapsed().as_secs_f64());
        best.cpu = best.cpu.min(cpu_now()? - start_cpu);
    }
    Ok(best)
}

/// CPU time of the calling thread in seconds (first field of schedstat: ns on the CPU).
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
