//! The relume half of `make bench-rays` (`bench/rays/run.sh`): one of the ray sets,
//! written for Embree (`bench/rays/embree_rays.py`) and timed on relume's traversals.
//!
//! Ray sets (deterministic for a seed):
//!
//! - `vertices`: from every vertex, `--per-row` cosine-distributed directions about its normal,
//!   origin [`VertexOrigins::ray_origin`], t = ∞ (incoherent occlusion, the transport's
//!   vertex rows);
//! - `gathers`: `--gathers` area-uniform surface points; for every ordered pair facing each other
//!   the segment between their robust origins, t < 1 − 10⁻⁴ (DTIT's gather-to-gather
//!   visibility, [`SurfacePoint::ray_origin`] at both ends as `dtit-build` casts it);
//! - `texels`: the first hits of the camera's `--width`² pixel centres, and from each every
//!   texel centre of cube:`--cube` above its horizon, t = ∞ (pixel rows × texel directions).
//!
//! Rows are the groups of rays with one origin (a vertex, a receiver, a pixel). Files in
//! OUT_DIR: `triangles.npy` f32 (T, 3, 3), `origins.npy` and `directions.npy` f32 (N, 3),
//! `t_max.npy` f32 (N,), `occluded.npy` u8 (N,) (relume's answers, for the agreement check).
//!
//! Tracers timed, each on 1 thread (the calling thread) and a 2-thread pool, best of
//! `--rounds`, by wall and by summed thread CPU time: `relume-bvh4` (`SceneAccel::occluded`, the
//! default), `relume-shared` (`SceneAccel::shared_origin` per row), `relume-packet` (each row's
//! rays from its first origin through `SceneAccel::occluded_batch_with`, packets forced:
//! direction-sorted packets of 16; `occluded_batch` itself chooses by scene size),
//! and `obvhs-bvh2` (obvhs'
//! BVH2 traversal and triangle test on the same tree, what relume used before). CSV on stdout:
//! `set,tracer,threads,clock,rays,rows,seconds,rays_per_s,rows_per_s,occluded`.
//!
//! cargo build --release --example bench_rays -p relume-trace
//! target/release/examples/bench_rays OUT_DIR --set gathers --scene assets/cornell/cornell_box.gltf

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{Parser, ValueEnum};
use formats::cubemap::{texel_direction, CubeMapTexel};
use formats::npy::{write_array, NpyArray};
use formats::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use trace::accel::{BatchTraversal, RayStart, VertexOrigins};
use trace::camera::{CameraRays, PrimaryHit};
use trace::sampling::{cosine_hemisphere, orthonormal_frame, Rng};
use trace::{Hit, SceneAccel, SurfacePoint};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Set {
    Vertices,
    Gathers,
    Texels,
}

/// Dump one ray set for Embree and time relume's traversals on it.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Directory for the .npy files (created).
    out_dir: PathBuf,
    #[arg(long, value_enum)]
    set: Set,
    /// Scene to load (.gltf, .glb or .obj).
    #[arg(long)]
    scene: PathBuf,
    /// `vertices`: rays per vertex.
    #[arg(long, default_value_t = 256)]
    per_row: usize,
    /// `gathers`: surface points.
    #[arg(long, default_value_t = 2048)]
    gathers: usize,
    /// `texels`: image width and height (pixel centres of camera 0).
    #[arg(long, default_value_t = 32)]
    width: usize,
    /// `texels`: cube-map resolution R (6 R² texel directions per pixel).
    #[arg(long, default_value_t = 32)]
    cube: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Timed passes per tracer and thread count; the fastest is reported.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Thread counts to time.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Tracers to time (all when not given).
    #[arg(long, value_delimiter = ',')]
    tracers: Vec<String>,
    /// Skip writing the dump (timing only).
    #[arg(long)]
    no_dump: bool,
}

/// Counts the occluded rays of one row.
type RowTracer<'a> = dyn Fn(&[(Vec3, Vec3, f32)]) -> usize + Sync + 'a;

/// Rays grouped by origin: `rows[r]` is the range of `rays` leaving one point.
struct RaySet {
    rays: Vec<(Vec3, Vec3, f32)>,
    rows: Vec<std::ops::Range<usize>>,
}

fn main() {
    let args = Args::parse();
    if let Err(message) = run(&args) {
        eprintln!("bench_rays: error: {message}");
        std::process::exit(2);
    }
}

fn run(args: &Args) -> Result<(), String> {
    let start = Instant::now();
    let scene = Scene::load(&args.scene).map_err(|e| e.to_string())?;
    let loaded = start.elapsed();
    let accel = SceneAccel::build(&scene);
    let built = start.elapsed() - loaded;
    let set = match args.set {
        Set::Vertices => vertex_rays(&scene, args.per_row, args.seed),
        Set::Gathers => gather_rays(&scene, &accel, args.gathers, args.seed),
        Set::Texels => texel_rays(&scene, &accel, args.width, args.cube)?,
    };
    eprintln!(
        "{}: {} triangles (load {:.2} s, BVH {:.2} s), {:?}: {} rays in {} rows",
        args.scene.display(),
        scene.triangles.len(),
        loaded.as_secs_f64(),
        built.as_secs_f64(),
        args.set,
        set.rays.len(),
        set.rows.len()
    );
    let occluded: Vec<u8> = set.rays.par_iter().map(|&(o, d, t)| u8::from(accel.occluded(o, d, t))).collect();
    if !args.no_dump {
        write_dump(&args.out_dir, &scene, &set.rays, &occluded)?;
    }
    let expected = occluded.iter().filter(|&&b| b == 1).count();

    let bvh2 = Bvh2Baseline::build(&scene);
    let name = format!("{:?}", args.set).to_lowercase();
    println!("set,tracer,threads,clock,rays,rows,seconds,rays_per_s,rows_per_s,occluded");
    for &threads in &args.threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
        let rows_of = |count: &RowTracer<'_>| -> usize {
            if threads == 1 {
                set.rows.iter().map(|r| count(&set.rays[r.clone()])).sum()
            } else {
                pool.install(|| set.rows.par_iter().map(|r| count(&set.rays[r.clone()])).sum())
            }
        };
        let tracers: [(&str, &RowTracer<'_>); 4] = [
            ("relume-bvh4", &|row| row.iter().filter(|&&(o, d, t)| accel.occluded(o, d, t)).count()),
            ("relume-shared", &|row| {
                // Rows whose rays all leave one point.
                let shared = accel.shared_origin(row[0].0, row.len());
                row.iter()
                    .filter(
                        |&&(o, d, t)| {
                            if o == shared.origin() {
                                shared.occluded(d, t)
                            } else {
                                accel.occluded(o, d, t)
                            }
                        },
                    )
                    .count()
            }),
            ("relume-packet", &|row| {
                // The rays leaving the row's first origin in one batch, the rest (gather
                // segments from the other side of a receiver's offset) one by one.
                let origin = row[0].0;
                let batch: Vec<(Vec3, f32)> = row.iter().filter(|r| r.0 == origin).map(|r| (r.1, r.2)).collect();
                let mut out = vec![false; batch.len()];
                accel.occluded_batch_with(BatchTraversal::Packets, RayStart::Point(origin), &batch, &mut out);
                out.iter().filter(|&&b| b).count()
                    + row.iter().filter(|&&(o, d, t)| o != origin && accel.occluded(o, d, t)).count()
            }),
            ("obvhs-bvh2", &|row| row.iter().filter(|&&(o, d, t)| bvh2.occluded(o, d, t)).count()),
        ];
        for (tracer, count) in tracers {
            if !args.tracers.is_empty() && !args.tracers.iter().any(|t| t == tracer) {
                continue;
            }
            let best = best_of(args.rounds, &pool, threads, || rows_of(count))?;
            if best.occluded != expected {
                eprintln!("bench_rays: warning: {tracer} on {threads} thread(s) counted {} occluded rays, relume-bvh4 {expected}", best.occluded);
            }
            for (clock, seconds) in [("wall", best.wall), ("cpu", best.cpu)] {
                println!(
                    "{name},{tracer},{threads},{clock},{},{},{seconds:.6},{:.0},{:.0},{}",
                    set.rays.len(),
                    set.rows.len(),
                    set.rays.len() as f64 / seconds,
                    set.rows.len() as f64 / seconds,
                    best.occluded
                );
            }
        }
    }
    Ok(())
}

/// The transport's vertex rows: cosine-distributed directions about each vertex normal.
fn vertex_rays(scene: &Scene, per_vertex: usize, seed: u64) -> RaySet {
    let origins = VertexOrigins::new(scene);
    let mut set = RaySet { rays: Vec::with_capacity(scene.positions.len() * per_vertex), rows: Vec::new() };
    for (v, &n) in scene.normals.iter().enumerate() {
        let mut rng = Rng::for_stream(seed, v as u64);
        let (t, b) = orthonormal_frame(n);
        let first = set.rays.len();
        for _ in 0..per_vertex {
            let l = cosine_hemisphere(rng.next_f32(), rng.next_f32());
            let dir = (l.x * t + l.y * b + l.z * n).normalize();
            set.rays.push((origins.ray_origin(v, dir), dir, f32::INFINITY));
        }
        set.rows.push(first..set.rays.len());
    }
    set
}

/// DTIT's gather-to-gather segments: area-uniform points, every ordered facing pair.
fn gather_rays(scene: &Scene, accel: &SceneAccel, count: usize, seed: u64) -> RaySet {
    let areas: Vec<f64> = scene
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| scene.positions[v as usize].as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        })
        .collect();
    let total: f64 = areas.iter().sum();
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut sum = 0.0;
    for a in &areas {
        sum += a / total;
        cumulative.push(sum);
    }
    let mut rng = Rng::for_stream(seed, 1);
    let points: Vec<SurfacePoint> = (0..count)
        .map(|_| {
            let u = rng.next_f64();
            let t = cumulative.partition_point(|&c| c < u).min(areas.len() - 1);
            let (mut b1, mut b2) = (rng.next_f32(), rng.next_f32());
            if b1 + b2 > 1.0 {
                (b1, b2) = (1.0 - b1, 1.0 - b2);
            }
            accel.surface_point(scene, &Hit { t: 1.0, triangle: t as u32, b1, b2 })
        })
        .collect();
    let mut set = RaySet { rays: Vec::new(), rows: Vec::new() };
    for r in &points {
        let first = set.rays.len();
        for g in &points {
            let d = g.position - r.position;
            if d.length_squared() == 0.0 {
                continue;
            }
            let dir = d.normalize();
            if r.shading_normal.dot(dir) > 0.0 && g.shading_normal.dot(dir) < 0.0 {
                let origin = r.ray_origin(dir);
                let target = g.ray_origin(-dir);
                set.rays.push((origin, target - origin, 1.0 - 1e-4));
            }
        }
        if set.rays.len() > first {
            set.rows.push(first..set.rays.len());
        }
    }
    set
}

/// Pixel rows × texel directions: each pixel centre's first hit, every texel above its horizon.
fn texel_rays(scene: &Scene, accel: &SceneAccel, width: usize, cube: usize) -> Result<RaySet, String> {
    let camera = scene.cameras.first().ok_or("the scene has no camera")?;
    let view = CameraRays::new(camera, width, width);
    let texels: Vec<Vec3> = (0..6 * cube * cube)
        .map(|k| texel_direction(CubeMapTexel::from_index(k, cube), cube, 0.5, 0.5).normalize().as_vec3())
        .collect();
    let mut set = RaySet { rays: Vec::new(), rows: Vec::new() };
    for j in 0..width {
        for i in 0..width {
            let dir = view.direction(i, j, 0.5, 0.5).as_vec3();
            let PrimaryHit::Front(seen) = view.first_hit(scene, accel, dir) else { continue };
            let p = seen.surface;
            let first = set.rays.len();
            for &d in &texels {
                if p.geometric_normal.dot(d) > 0.0 {
                    set.rays.push((p.ray_origin(d), d, f32::INFINITY));
                }
            }
            if set.rays.len() > first {
                set.rows.push(first..set.rays.len());
            }
        }
    }
    Ok(set)
}

/// obvhs' BVH2 and its own triangle test over the scene: relume's traversal before the wide
/// tree, kept as the baseline of the comparison.
struct Bvh2Baseline {
    bvh: obvhs::bvh2::Bvh2,
    triangles: Vec<obvhs::rt_triangle::RtTriangle>,
}

impl Bvh2Baseline {
    fn build(scene: &Scene) -> Bvh2Baseline {
        let tris = trace::accel::scene_triangles(scene);
        let bvh = obvhs::bvh2::builder::build_bvh2_from_tris(
            &tris,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let triangles = bvh.primitive_indices.iter().map(|&i| (&tris[i as usize]).into()).collect();
        Bvh2Baseline { bvh, triangles }
    }

    fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        let ray = obvhs::ray::Ray::new(origin.into(), dir.into(), 0.0, t_max);
        !self.bvh.ray_traverse_miss(ray, |ray, id| {
            let t = self.triangles[id].intersect(ray);
            if t > 0.0 {
                t
            } else {
                f32::INFINITY
            }
        })
    }
}

fn write_dump(dir: &Path, scene: &Scene, rays: &[(Vec3, Vec3, f32)], occluded: &[u8]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let corners: Vec<f32> =
        scene.triangles.iter().flat_map(|t| t.iter().flat_map(|&v| scene.positions[v as usize].to_array())).collect();
    let vec3s = |pick: fn(&(Vec3, Vec3, f32)) -> Vec3| -> NpyArray<f32> {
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
        "t_max",
        write_array(
            &dir.join("t_max.npy"),
            &NpyArray { shape: vec![rays.len()], data: rays.iter().map(|r| r.2).collect() },
        ),
    )?;
    write(
        "occluded",
        write_array(&dir.join("occluded.npy"), &NpyArray { shape: vec![occluded.len()], data: occluded.to_vec() }),
    )
}

struct Best {
    wall: f64,
    cpu: f64,
    occluded: usize,
}

/// The fastest of `rounds` passes by wall and by CPU time (summed over the tracing threads).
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

fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
