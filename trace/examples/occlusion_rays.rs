//! Single-thread throughput of incoherent occlusion rays: from every vertex of the bunny scene,
//! cosine-distributed directions about the vertex normal, unbounded t. Prints rays/s for
//! `SceneAccel::occluded` and, as the measurement behind the choice of tree, for bare obvhs
//! BVH2 and CWBVH traversals of the same triangles with obvhs' own intersector.
//!
//! cargo run --profile release -p relume-trace --example occlusion_rays [-- SCENE [RAYS_PER_VERTEX]]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use formats::scene::Scene;
use glam::Vec3;
use obvhs::ray::Ray;
use obvhs::rt_triangle::RtTriangle;
use obvhs::BvhBuildParams;
use trace::accel::VertexOrigins;
use trace::sampling::{cosine_hemisphere, orthonormal_frame, Rng};
use trace::SceneAccel;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/bunny/bunny_on_plane.gltf")));
    let per_vertex: usize = args.next().map(|s| s.parse().expect("RAYS_PER_VERTEX")).unwrap_or(256);
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    // One thread: build outside the timed part, trace on the calling thread only.
    let accel = SceneAccel::build(&scene);
    let origins = VertexOrigins::new(&scene);

    // The rays, generated once so that only traversal is timed.
    let mut rays = Vec::with_capacity(scene.positions.len() * per_vertex);
    for v in 0..scene.positions.len() {
        let mut rng = Rng::for_stream(0, v as u64);
        let (t, b) = orthonormal_frame(scene.normals[v]);
        for _ in 0..per_vertex {
            let l = cosine_hemisphere(rng.next_f32(), rng.next_f32());
            let dir = (l.x * t + l.y * b + l.z * scene.normals[v]).normalize();
            rays.push((origins.ray_origin(v, dir), dir));
        }
    }
    println!("{}: {} triangles, {} rays", path.display(), scene.triangles.len(), rays.len());

    // The machine may be shared: time each variant by this thread's CPU time (Linux
    // /proc/thread-self/schedstat) as well as wall time, and keep the best of several rounds.
    let time = |name: &str, occluded: &dyn Fn(Vec3, Vec3) -> bool| {
        let (mut best_wall, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
        let mut blocked = 0;
        for _ in 0..ROUNDS {
            let (start, start_cpu) = (Instant::now(), thread_cpu_seconds());
            blocked = rays.iter().filter(|(o, d)| occluded(*o, *d)).count();
            best_wall = best_wall.min(start.elapsed().as_secs_f64());
            best_cpu = best_cpu.min(thread_cpu_seconds().map_or(f64::NAN, |end| end - start_cpu.unwrap_or(0.0)));
        }
        let mrays = |secs: f64| rays.len() as f64 / secs / 1e6;
        println!(
            "{name:<28} {:6.2} M rays/s wall, {:6.2} M rays per CPU-second  ({:.1}% occluded)",
            mrays(best_wall),
            mrays(best_cpu),
            100.0 * blocked as f64 / rays.len() as f64
        );
    };

    time("SceneAccel::occluded", &|o, d| accel.occluded(o, d, f32::INFINITY));

    let tris = trace::accel::scene_triangles(&scene);
    let params = BvhBuildParams::medium_build();
    let bvh2 = obvhs::bvh2::builder::build_bvh2_from_tris(&tris, params, &mut Duration::default());
    let bvh2_tris: Vec<RtTriangle> = bvh2.primitive_indices.iter().map(|&i| (&tris[i as usize]).into()).collect();
    time("obvhs BVH2 (medium_build)", &|o, d| {
        !bvh2.ray_traverse_miss(Ray::new_inf(o.into(), d.into()), |ray, id| bvh2_tris[id].intersect(ray))
    });
    let cwbvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(&tris, params, &mut Duration::default());
    let cw_tris: Vec<RtTriangle> = cwbvh.primitive_indices.iter().map(|&i| (&tris[i as usize]).into()).collect();
    time("obvhs CWBVH (medium_build)", &|o, d| {
        !cwbvh.ray_traverse_miss(Ray::new_inf(o.into(), d.into()), |ray, id| cw_tris[id].intersect(ray))
    });
    println!("rays counted by SceneAccel: {}", accel.rays_cast());
}

const ROUNDS: usize = 5;

/// CPU time of the calling thread in seconds (first field of schedstat: ns on the CPU).
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}
