//! The bounce cache (`--bounce-estimator cache`, `raytrace_transport::bounce_cache`) against
//! the path estimator and a closed form: its rows agree with many-path rows within their noise
//! and with the cavity furnace's derived residual, are the same bytes at any thread count, and a
//! shard's rows are the whole run's.

mod common;

use common::{camera_looking, compute_in_ranges, pool, spec, SceneBuilder};
use formats::npy::DenseMatrix;
use formats::scene::Scene;
use glam::{DVec3, Vec3};
use raytrace_transport::{
    compute_matrix, BounceEstimator, Bounces, CacheSpec, PixelSpec, Plan, RowSpec, TransportSpec,
};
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
    BounceEstimator::Cache(CacheSpec { record_paths: Some(record_paths), ..CacheSpec::default() })
}

fn run(scene: &Scene, spec: TransportSpec, threads: usize) -> (DenseMatrix, raytrace_transport::Statistics) {
    let accel = SceneAccel::build(scene);
    compute_matrix(scene, &accel, spec, &pool(threads)).unwrap()
}

/// The bounce part of every row (rows minus the direct rows; vertex rows have three channels
/// once light bounces off the red floor, the direct rows one), entry by entry: what a map
/// that lights each texel alone would show.
fn bounce_entries(full: &DenseMatrix, direct: &DenseMatrix) -> Vec<f64> {
    let channels = full.rows / direct.rows;
    (0..full.rows)
        .flat_map(|r| full.row(r).iter().zip(direct.row(r / channels)).map(|(&f, &d)| f as f64 - d as f64))
        .collect()
}

/// Against rows of many paths per receiver: the cache's bounce light is neither darker nor
/// brighter on the whole (within 2 %), and entry by entry it is closer to them than `samples`
/// independent paths per receiver are, by at least `gain`, at about as many bounce paths.
fn agrees_with_many_paths(scene: &Scene, rows: RowSpec, many: usize, samples: usize, gain: f64) {
    let (direct, _) = run(scene, spec(rows, "cube:4", 1), 2);
    let (reference, _) = run(scene, bounced(rows, "cube:4", BounceEstimator::Paths, many), 2);
    let auto = BounceEstimator::Cache(CacheSpec::default());
    let (cached, cache_stats) = run(scene, bounced(rows, "cube:4", auto, samples), 2);
    let (paths, path_stats) = run(scene, bounced(rows, "cube:4", BounceEstimator::Paths, samples), 2);
    let want = bounce_entries(&reference, &direct);
    let rms = |got: &[f64]| {
        let sum: f64 = got.iter().zip(&want).map(|(g, w)| (g - w).powi(2)).sum();
        (sum / want.len() as f64).sqrt()
    };
    let cached_entries = bounce_entries(&cached, &direct);
    let ratio = cached_entries.iter().sum::<f64>() / want.iter().sum::<f64>();
    assert!((ratio - 1.0).abs() < 0.02, "{rows:?}: cache / many paths = {ratio}");
    let (cache_error, path_error) = (rms(&cached_entries), rms(&bounce_entries(&paths, &direct)));
    eprintln!("{rows:?}: rms error: cache {cache_error}, {samples} paths {path_error}, ratio {ratio}");
    assert!(cache_error * gain < path_error, "{rows:?}: rms error: cache {cache_error}, {samples} paths {path_error}");
    let records = cache_stats.bounce_cache.clone().expect("the cache ran");
    assert!(records.records > 0 && records.receivers_interpolated > 0);
    // `auto` shares the paths budget as estimated from pixel centres (or vertices), rounded to
    // a power of two, and uncovered receivers add theirs: about the path estimator's paths.
    let (cached_paths, own_paths) = (cache_stats.bounce_paths as f64, path_stats.bounce_paths as f64);
    assert!(cached_paths <= 1.1 * own_paths, "{cached_paths} paths against {own_paths}: {records:?}");
}

/// Pixel rows (4 camera samples a pixel, about 4 receivers per record in this small corner):
/// a quarter closer to rows of 512 paths per receiver than 16 paths per receiver are (measured:
/// rms 0.00070 against 0.00105, the mean within 0.7 %).
#[test]
fn cache_pixel_rows_agree_with_many_path_rows() {
    let pixels = RowSpec::Pixels(PixelSpec { camera: 0, width: 48, height: 48, pixel_samples: 4 });
    agrees_with_many_paths(&corner(8), pixels, 512, 16, 1.25);
}

/// Vertex rows (one receiver per vertex, records at about half of them, so each gets few more
/// paths than a vertex would): unbiased, and no worse than 64 paths per vertex (measured: rms
/// 0.0025 against 0.0028, the mean within 0.5 %).
#[test]
fn cache_vertex_rows_agree_with_many_path_rows() {
    agrees_with_many_paths(&corner(24), RowSpec::Vertices, 4096, 64, 1.0);
}

/// The white furnace in a spherical cavity (tests/bounces.rs derives it: with an opening of
/// half-angle 60°, every path vertex escapes with probability p = 1/4, so after one bounce the
/// residual below 1 is (3/4)²): the cache's rows keep the derived residual.
#[test]
fn cache_keeps_the_cavity_furnace() {
    let scene = cavity(24, 48, 60f32.to_radians());
    let (m, stats) = run(&scene, bounced(RowSpec::Vertices, "cube:8", cache(2048), 128), 2);
    assert!(stats.bounce_cache.unwrap().receivers_interpolated > 0);
    let rows: Vec<f64> =
        (0..m.rows).filter(|&v| scene.positions[v].y < 0.3).map(|v| m.row(v).iter().map(|&x| x as f64).sum()).collect();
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
        let (data, shards) = compute_in_ranges(&plan, 3, &[0, 1, n / 3, n / 3 + 5, n]);
        let mut fewer = false;
        for stats in shards {
            let (part, all) = (stats.bounce_cache.unwrap(), whole_stats.bounce_cache.clone().unwrap());
            assert_eq!(part.records, all.records, "every shard places the whole job's records");
            fewer |= part.records_computed < all.records_computed;
        }
        assert!(fewer, "{rows:?}: some shard computes fewer records than the whole run");
        assert!(data == whole.data, "{rows:?}: shards differ from the whole run");
    }
}
