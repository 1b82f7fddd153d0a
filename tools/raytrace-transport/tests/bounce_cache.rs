//! The bounce cache (`--bounce-estimator cache`, `raytrace_transport::bounce_cache`) against
//! the path estimator and a closed form: its rows agree with many-path rows within their noise
//! and with the cavity furnace's derived residual, are the same bytes at any thread count, and a
//! shard's rows are the whole run's.

mod common;

use common::{camera_looking, pool, spec, SceneBuilder};
use formats::npy::DenseMatrix;
use formats::scene::Scene;
use glam::{DVec3, Vec3};
use raytrace_transport::{compute_matrix, BounceEstimator, Bounces, CacheSpec, PixelSpec, Plan, RowSpec, TransportSpec};
use trace::SceneAccel;

/// A red floor and a white wall meeting at a corner (vertices see each other, colours mix),
/// with a camera looking into the corner.
fn corner(n: usize) -> Scene {
    let mut scene = SceneBuilder::default()
        .grid_quad(Vec3::ZERO, Vec3::X * 2.0, Vec3::new(0.0, 0.0, -2.0), n, [0.8, 0.2, 0.2])
        .grid_quad(Vec3::new(0.0, 0.0, -2.0), Vec3::X * 2.0, Vec3::Y * 2.0, n, [0.7, 0.7, 0.7])
        .build();
    scene.cameras.push(camera_looking(DVec3::new(1.0, 1.2, 1.5), DVec3::new(0.0, -0.4, -1.0), DVec3::Y, 60.0));
    scene
}

fn bounced(rows: RowSpec, basis: &str, estimator: BounceEstimator, samples: usize) -> TransportSpec {
    let mut s = spec(rows, basis, 1);
    s.bounces = Bounces::Fixed(1);
    s.bounce_samples = samples;
    s.bounce_estimator = estimator;
    s
}

fn cache(record_paths: usize) -> BounceEstimator {
    BounceEstimator::Cache(CacheSpec { record_paths, error: 0.5 })
}

fn run(scene: &Scene, spec: TransportSpec, threads: usize) -> (DenseMatrix, raytrace_transport::Statistics) {
    let accel = SceneAccel::build(scene);
    compute_matrix(scene, &accel, spec, &pool(threads)).unwrap()
}

/// Per-row sums of the bounce part (rows minus the direct rows; vertex rows have three
/// channels once light bounces off the red floor, the direct rows one).
fn bounce_sums(full: &DenseMatrix, direct: &DenseMatrix) -> Vec<f64> {
    let channels = full.rows / direct.rows;
    (0..full.rows)
        .map(|r| {
            let d: f64 = direct.row(r / channels).iter().map(|&x| x as f64).sum();
            full.row(r).iter().map(|&x| x as f64).sum::<f64>() - d
        })
        .collect()
}

/// Against rows of 4096 paths per vertex (noise ≈ 1.5 % per vertex): the cache's bounce light is
/// neither darker nor brighter on the whole (within 2 %), and per vertex it is closer to them
/// than 64 independent paths per vertex are, at fewer bounce paths in all.
#[test]
fn cache_rows_agree_with_many_path_rows() {
    let scene = corner(12);
    let rows = RowSpec::Vertices;
    let (direct, _) = run(&scene, spec(rows, "cube:4", 1), 2);
    let (reference, _) = run(&scene, bounced(rows, "cube:4", BounceEstimator::Paths, 4096), 2);
    let (cached, cache_stats) = run(&scene, bounced(rows, "cube:4", cache(2048), 64), 2);
    let (paths, path_stats) = run(&scene, bounced(rows, "cube:4", BounceEstimator::Paths, 64), 2);
    let want = bounce_sums(&reference, &direct);
    let rms = |got: &[f64]| {
        let sum: f64 = got.iter().zip(&want).map(|(g, w)| (g - w).powi(2)).sum();
        (sum / want.len() as f64).sqrt()
    };
    let cached_sums = bounce_sums(&cached, &direct);
    let ratio = cached_sums.iter().sum::<f64>() / want.iter().sum::<f64>();
    assert!((ratio - 1.0).abs() < 0.02, "cache / many paths = {ratio}");
    let (cache_error, path_error) = (rms(&cached_sums), rms(&bounce_sums(&paths, &direct)));
    assert!(cache_error < 0.5 * path_error, "rms error: cache {cache_error}, 64 paths {path_error}");
    let records = cache_stats.bounce_cache.clone().expect("the cache ran");
    assert!(records.records > 0 && records.receivers_interpolated > 0);
    assert!(cache_stats.bounce_paths < path_stats.bounce_paths, "{cache_stats:?}");
}

/// The white furnace in a spherical cavity (tests/bounces.rs derives it: with an opening of
/// half-angle 60°, every path vertex escapes with probability p = 1/4, so after one bounce the
/// residual below 1 is (3/4)²): the cache's rows keep the derived residual.
#[test]
fn cache_keeps_the_cavity_furnace() {
    let scene = cavity(24, 48, 60f32.to_radians());
    let (m, stats) = run(&scene, bounced(RowSpec::Vertices, "cube:8", cache(2048), 128), 2);
    assert!(stats.bounce_cache.unwrap().receivers_interpolated > 0);
    let rows: Vec<f64> = (0..m.rows)
        .filter(|&v| scene.positions[v].y < 0.3)
        .map(|v| m.row(v).iter().map(|&x| x as f64).sum())
        .collect();
    let residual = 1.0 - rows.iter().sum::<f64>() / rows.len() as f64;
    assert!((residual - 0.5625).abs() < 0.02, "residual {residual}, derived 0.5625");
}

/// A UV sphere of radius 1 seen from inside (normals inward), open above polar angle `hole`
/// from +Y, albedo 1 (the cavity of tests/bounces.rs).
fn cavity(rings: usize, segments: usize, hole: f32) -> Scene {
    let (mut positions, mut normals) = (Vec::new(), Vec::new());
    let first = (hole / std::f32::consts::PI * rings as f32).round() as usize;
    for i in first..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            positions.push(d);
            normals.push(-d);
        }
    }
    let side = (segments + 1) as u32;
    let last = (rings - first) as u32;
    let mut triangles = Vec::new();
    for i in 0..last {
        for j in 0..segments as u32 {
            let a = i * side + j;
            let (b, c, d) = (a + 1, a + side, a + side + 1);
            // Inward winding (the outward a, b, d / a, d, c reversed); no triangle with two
            // corners at the south pole.
            triangles.push([a, d, b]);
            if i + 1 != last {
                triangles.push([a, c, d]);
            }
        }
    }
    let albedo = vec![[1.0; 3]; positions.len()];
    Scene::from_triangles(std::path::PathBuf::from("cavity"), positions, normals, albedo, triangles).unwrap()
}

/// The same bytes at 1 and 3 threads (records placed in a fixed order, each record's row from
/// its own stream), for pixel and vertex rows.
#[test]
fn cache_rows_do_not_depend_on_the_thread_count() {
    let scene = corner(8);
    let pixels = RowSpec::Pixels(PixelSpec { camera: 0, width: 24, height: 24, pixel_samples: 4 });
    for rows in [pixels, RowSpec::Vertices] {
        let spec = bounced(rows, "cube:4", cache(256), 16);
        let (one, stats) = run(&scene, spec, 1);
        let (three, _) = run(&scene, spec, 3);
        assert!(one.data == three.data, "{rows:?}: rows differ between 1 and 3 threads");
        assert!(stats.bounce_cache.unwrap().receivers_interpolated > 0);
    }
}

/// Any cut of the outputs gives the whole run's rows (the placement pass is the whole job's in
/// every shard; a shard computes only the records its outputs use).
#[test]
fn cache_shards_concatenate_into_the_whole_matrix() {
    let scene = corner(8);
    let pixels = RowSpec::Pixels(PixelSpec { camera: 0, width: 24, height: 24, pixel_samples: 4 });
    let accel = SceneAccel::build(&scene);
    for rows in [pixels, RowSpec::Vertices] {
        let spec = bounced(rows, "cube:4", cache(256), 16);
        let (whole, whole_stats) = compute_matrix(&scene, &accel, spec, &pool(2)).unwrap();
        let plan = Plan::new(&scene, &accel, spec).unwrap();
        let n = plan.outputs();
        let mut data = Vec::new();
        let mut fewer = false;
        for w in [0, 1, n / 3, n / 3 + 5, n].windows(2) {
            let stats = plan
                .compute_outputs(
                    &pool(3),
                    w[0]..w[1],
                    |chunk| {
                        data.extend_from_slice(chunk);
                        Ok::<(), ()>(())
                    },
                    |_| {},
                )
                .unwrap();
            let (part, all) = (stats.bounce_cache.unwrap(), whole_stats.bounce_cache.clone().unwrap());
            assert_eq!(part.records, all.records, "every shard places the whole job's records");
            fewer |= part.records_computed < all.records_computed;
        }
        assert!(fewer, "{rows:?}: some shard computes fewer records than the whole run");
        assert!(data == whole.data, "{rows:?}: shards differ from the whole run");
    }
}
