//! The DTIT precompute and relighting against closed forms: one gather between two small
//! patches (Lambert's polygon form factor), energy in a closed box (row sums, the furnace
//! series), the gather order's Haar compression, determinism, the model file round trip.

use dtit_build::compress::RowCompressor;
use dtit_build::kernel::point_to_polygon;
use dtit_build::{build, BuildOptions, DtitModel, KeepRule};
use formats::haar::{inverse_face, HaarScratch};
use formats::scene::{Camera, LightKind, PunctualLight, Scene};
use glam::{DMat4, DVec3, Vec3};
use models::dtit::transfer::{haar_rgb, sparse_times};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use trace::SceneAccel;

fn camera_at(eye: DVec3, target: DVec3, up: DVec3, yfov: f64) -> Camera {
    Camera {
        name: "test".into(),
        to_world: {
            // Looks down its local −Z, +Y up, +X right.
            let back = (eye - target).normalize();
            let right = up.cross(back).normalize();
            let true_up = back.cross(right);
            DMat4::from_cols(right.extend(0.0), true_up.extend(0.0), back.extend(0.0), eye.extend(1.0))
        },
        yfov,
        aspect_ratio: Some(1.0),
    }
}

fn point_light(position: [f64; 3], intensity: f64) -> PunctualLight {
    PunctualLight::point(position, [1.0; 3], intensity)
}

/// A square grid of `cells`² quads: corner `origin`, edges `u`, `v` (front face along u × v).
fn add_grid(positions: &mut Vec<Vec3>, triangles: &mut Vec<[u32; 3]>, origin: Vec3, u: Vec3, v: Vec3, cells: usize) {
    let base = positions.len() as u32;
    for j in 0..=cells {
        for i in 0..=cells {
            positions.push(origin + u * (i as f32 / cells as f32) + v * (j as f32 / cells as f32));
        }
    }
    let at = |i: usize, j: usize| base + (j * (cells + 1) + i) as u32;
    for j in 0..cells {
        for i in 0..cells {
            triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
}

fn options(width: usize, gathers: usize, bounces: usize, keep: KeepRule) -> BuildOptions {
    BuildOptions {
        camera: 0,
        width,
        height: width,
        pixel_samples: 1,
        transfer_samples: 1,
        transfer_pick: dtit_build::transfer_pick::TransferPick::First,
        gathers,
        bounces,
        keep,
        footprint: 1,
        footprint_region: dtit_build::gathers::FootprintRegion::Stratum,
        strata: dtit_build::StrataOrder::SceneOrder,
        seed: 0,
    }
}

/// Two patches: a tiny receiver (side 1 mm, at y = 0, facing +Y) and the emitter (side s, at
/// height d, facing −Y). The receiver's area is 10⁻⁴ of the emitter's, so the one gather
/// lands on the emitter; the camera looks at the receiver's centre past the emitter.
#[test]
fn one_gather_between_two_small_patches_matches_lamberts_form_factor() {
    let (s, d) = (0.1f32, 1.0f32);
    let r = 0.001f32;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    add_grid(&mut positions, &mut triangles, Vec3::new(-r / 2.0, 0.0, -r / 2.0), Vec3::Z * r, Vec3::X * r, 1);
    add_grid(&mut positions, &mut triangles, Vec3::new(-s / 2.0, d, -s / 2.0), Vec3::X * s, Vec3::Z * s, 1);
    let (rho_r, rho_e) = (0.5f32, 0.8f32);
    let albedo = (0..positions.len()).map(|v| if v < 4 { [rho_r; 3] } else { [rho_e; 3] }).collect();
    let mut scene = Scene::from_triangles(PathBuf::from("patches"), positions, Vec::new(), albedo, triangles).unwrap();
    scene.cameras.push(camera_at(DVec3::new(0.0, 0.5, 0.5), DVec3::ZERO, DVec3::Y, 1e-4));
    // A light just under the emitter's centre lights it (and the receiver, directly).
    scene.lights.push(point_light([0.0, 0.9, 0.0], 1.0));
    let accel = SceneAccel::build(&scene);

    let (model, stats) = build(&scene, &accel, &options(1, 1, 1, KeepRule::Top(1)), |_| {}).unwrap();
    assert_eq!(stats.view_samples_hit, 1, "the camera must see the receiver");
    assert_eq!(model.gather_count(), 1);
    let g = model.gather_positions[0];
    assert!((g[1] - d).abs() < 1e-6, "the gather lies on the emitter: {g:?}");

    // F (one coefficient: the Haar transform of one value is itself) against the exact form
    // factor from the receiver's centre to the emitter square.
    let half = f64::from(s) / 2.0;
    let h = f64::from(d);
    let square = [
        DVec3::new(-half, h, -half),
        DVec3::new(half, h, -half),
        DVec3::new(half, h, half),
        DVec3::new(-half, h, half),
    ];
    let exact = point_to_polygon(DVec3::ZERO, DVec3::Y, &square);
    let f = f64::from(model.final_gather.data[0]);
    assert!((f - exact).abs() < 0.01 * exact, "F = {f}, exact form factor {exact}");

    // The relit indirect pixel: ρ_r · F · B_g, with B_g the emitter's direct radiance at the
    // gather, ρ_e/π · I cos θ / r² (closed form).
    let frame = model.relight(&accel, &scene, &scene.lights).unwrap();
    let to_light = DVec3::new(0.0, 0.9, 0.0) - DVec3::from(g.map(f64::from));
    let cos = to_light.normalize().dot(DVec3::NEG_Y);
    let b_g = f64::from(rho_e) / PI * cos / to_light.length_squared();
    let want = f64::from(rho_r) * exact * b_g;
    let got = f64::from(frame.indirect.pixels[0][0]);
    assert!((got - want).abs() < 0.01 * want, "indirect {got} vs {want}");
    let direct_want = f64::from(rho_r) / PI / 0.81;
    let direct = f64::from(frame.direct.pixels[0][0]);
    assert!((direct - direct_want).abs() < 1e-3 * direct_want, "direct {direct} vs {direct_want}");
    assert_eq!(frame.total.pixels[0][0], frame.direct.pixels[0][0] + frame.indirect.pixels[0][0]);

    // A blocker between the patches (a square at mid-height, facing down) hides the gather:
    // the same receiver and gather points (the blocker's triangles come last), kernel zero.
    let mut blocked = scene.clone();
    let base = blocked.positions.len() as u32;
    for p in [[-0.2f32, -0.2], [0.2, -0.2], [0.2, 0.2], [-0.2, 0.2]] {
        blocked.positions.push(Vec3::new(p[0], 0.5, p[1]));
        blocked.normals.push(Vec3::NEG_Y);
        blocked.albedo.push([0.5; 3]);
    }
    blocked.triangles.extend([[base, base + 2, base + 1], [base, base + 3, base + 2]]);
    blocked.triangle_material.extend([0, 0]);
    let accel = SceneAccel::build(&blocked);
    let receiver = model.view.locations[0].unwrap().point(&blocked, &accel);
    let open = SceneAccel::build(&scene);
    // The model's gather (same placement on the scene without the blocker).
    let gathers = dtit_build::gathers::place(&scene, &open, 1, 0).unwrap();
    assert_eq!(gathers.locations[0], model.gathers[0]);
    let mut row = [0.0f64];
    dtit_build::kernel::accumulate_row(&accel, &receiver, &gathers, 1.0, &mut row);
    assert_eq!(row[0], 0.0, "the blocker hides the emitter");
    dtit_build::kernel::accumulate_row(&open, &receiver, &gathers, 1.0, &mut row);
    assert!((row[0] - f).abs() < 1e-6 * f, "without it the kernel is F again: {} vs {f}", row[0]);
}

/// A closed cube [0, 1]³, faces inward, `cells`² quads per face, one albedo; camera inside.
fn closed_box(cells: usize, albedo: f32) -> Scene {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    // (corner, u, v) with u × v pointing into the box.
    for (o, u, v) in [
        (Vec3::ZERO, z, x), // floor, +Y
        (y, x, z),          // ceiling, −Y
        (Vec3::ZERO, x, y), // z = 0, +Z
        (z, y, x),          // z = 1, −Z
        (Vec3::ZERO, y, z), // x = 0, +X
        (x, z, y),          // x = 1, −X
    ] {
        add_grid(&mut positions, &mut triangles, o, u, v, cells);
    }
    let albedo = vec![[albedo; 3]; positions.len()];
    let mut scene =
        Scene::from_triangles(PathBuf::from("closed-box"), positions, Vec::new(), albedo, triangles).unwrap();
    scene.cameras.push(camera_at(DVec3::new(0.5, 0.5, 0.95), DVec3::new(0.5, 0.45, 0.0), DVec3::Y, 1.2));
    scene.lights.push(point_light([0.3, 0.7, 0.4], 1.0));
    scene
}

#[test]
fn closed_box_rows_sum_to_one_and_the_furnace_series_follows_the_albedo() {
    let rho = 0.6f32;
    let scene = closed_box(8, rho);
    let accel = SceneAccel::build(&scene);
    let bounces = 4;
    let (model, _) = build(&scene, &accel, &options(8, 1024, bounces, KeepRule::Energy(1.0)), |_| {}).unwrap();
    let ones = vec![[1.0f32; 3]; model.gather_count()];
    let w = haar_rgb(&ones, model.gather_side);
    // Every direction from a point inside a closed box meets a wall: Σ_g F = 1 for a receiver
    // farther than a gather spacing from every crease (the point form is unbiased there; the
    // near field is integrated exactly, see `kernel`); no row may sum to much more than 1.
    let spacing = model.gather_area.sqrt() as f32;
    let crease_distance = |p: Vec3| {
        [p.x, 1.0 - p.x, p.y, 1.0 - p.y, p.z, 1.0 - p.z].into_iter().filter(|&d| d > 1e-4).fold(1.0f32, f32::min)
    };
    let view_positions: Vec<Vec3> =
        model.view.locations.iter().map(|l| l.unwrap().point(&scene, &accel).position).collect();
    let gather_positions: Vec<Vec3> = model.gather_positions.iter().map(|&p| Vec3::from(p)).collect();
    let sums_f = sparse_times(&model.final_gather, &w);
    let k = model.bounce.as_ref().unwrap();
    let sums_k = sparse_times(k, &w);
    for (what, sums, positions) in [("F", &sums_f, &view_positions), ("K", &sums_k, &gather_positions)] {
        let interior: Vec<f64> = sums
            .iter()
            .zip(positions.iter())
            .filter(|(_, p)| crease_distance(**p) > spacing)
            .map(|(s, _)| f64::from(s[0]))
            .collect();
        let mean = interior.iter().sum::<f64>() / interior.len() as f64;
        assert!(interior.len() > sums.len() / 3, "{what}: {} interior rows", interior.len());
        assert!((mean - 1.0).abs() < 0.01, "{what}: mean row sum {mean} away from creases");
        let max = sums.iter().map(|s| s[0]).fold(0.0f32, f32::max);
        assert!(max < 1.0 + 1e-5, "{what}: a row sums to {max} > 1: more energy out than in");
    }

    // Relighting: the indirect light can never exceed what the albedo allows,
    // ρ (1 + ρ + … + ρ^{B−1}) × the brightest direct gather radiance.
    let relighter = model.bind(&scene, &accel).unwrap();
    let frame = relighter.relight(&scene.lights);
    let max_direct = relighter.gather_direct(&scene.lights).iter().map(|b| b[0]).fold(0.0f32, f32::max);
    let series: f32 = (1..=bounces as i32).map(|k| rho.powi(k)).sum();
    let max_indirect = frame.indirect.pixels.iter().map(|p| p[0]).fold(0.0f32, f32::max);
    assert!(max_indirect > 0.0);
    assert!(max_indirect <= 1.02 * series * max_direct, "indirect {max_indirect} > {series} × {max_direct}");
    // And the bounces add energy in the ratio of the albedo: a model with one bounce has less.
    let (one, _) = build(&scene, &accel, &options(8, 1024, 1, KeepRule::Energy(1.0)), |_| {}).unwrap();
    let single = one.relight(&accel, &scene, &scene.lights).unwrap();
    let sum = |img: &formats::image::RgbImage| img.pixels.iter().map(|p| f64::from(p[0])).sum::<f64>();
    let ratio = sum(&frame.indirect) / sum(&single.indirect);
    // In a closed box of uniform albedo, each bounce keeps a fraction ρ of the previous one
    // (on average over the walls): the ratio is near 1 + ρ + ρ² + ρ³.
    let want = 1.0 + f64::from(rho) + f64::from(rho).powi(2) + f64::from(rho).powi(3);
    assert!((ratio - want).abs() < 0.1 * want, "bounce ratio {ratio} vs {want}");
}

/// Gather order: a Haar round trip is exact, and a smooth function of position over the
/// gathers compresses far better in the k-d/Morton order than in a shuffled order.
#[test]
fn gather_order_round_trips_and_makes_smooth_rows_sparse() {
    let scene = Scene::load(&asset("cornell/cornell_box.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let gathers = dtit_build::gathers::place(&scene, &accel, 4096, 3).unwrap();
    let light = Vec3::new(0.3, 0.45, 0.25);
    let row: Vec<f64> = gathers
        .points
        .iter()
        .map(|p| {
            let d = light - p.position;
            f64::from(p.shading_normal.dot(d.normalize()).max(0.0) / d.length_squared())
        })
        .collect();
    let mut compressor = RowCompressor::default();
    let mut relative_error = |row: &[f64], keep: usize| {
        let kept = compressor.compress(row, KeepRule::Top(keep));
        let mut coeffs = vec![0.0; row.len()];
        for (&i, &v) in kept.indices.iter().zip(&kept.values) {
            coeffs[i as usize] = f64::from(v);
        }
        let mut back = vec![0.0; row.len()];
        inverse_face(&coeffs, &mut back, &mut HaarScratch::new());
        let err: f64 = row.iter().zip(&back).map(|(a, b)| (a - b).powi(2)).sum();
        let norm: f64 = row.iter().map(|a| a * a).sum();
        (err / norm).sqrt()
    };
    assert!(relative_error(&row, 4096) < 1e-6, "round trip");
    let ordered = relative_error(&row, 256);
    // A fixed shuffle (multiplicative permutation of 0..4096).
    let shuffled: Vec<f64> = (0..4096).map(|i| row[(i * 2897) % 4096]).collect();
    let unordered = relative_error(&shuffled, 256);
    println!("relative L2 error at 256 of 4096 coefficients: k-d order {ordered}, shuffled {unordered}");
    assert!(ordered < 0.3 * unordered, "ordered {ordered} vs shuffled {unordered}");
    // Every gather is on a surface and they cover the walls evenly (area-uniform).
    let floor = gathers.points.iter().filter(|p| p.position.y < 1e-4 && p.shading_normal.y > 0.99).count();
    let floor_area = 0.556 * 0.5592; // the published floor quad, minus the blocks' feet below
    let total = gathers.area * 4096.0;
    let expected = 4096.0 * floor_area / total;
    assert!(
        (floor as f64) < expected && floor as f64 > 0.7 * expected,
        "floor gathers {floor}, ≈ {expected} minus the blocks' feet"
    );
}

#[test]
fn same_seed_same_model_at_any_thread_count_and_the_file_round_trips() {
    let scene = Scene::load(&asset("cornell/cornell_box.gltf")).unwrap();
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let accel = SceneAccel::build(&scene);
            let mut o = options(12, 64, 2, KeepRule::Top(16));
            o.pixel_samples = 4;
            o.transfer_samples = 2;
            o.seed = seed;
            build(&scene, &accel, &o, |_| {}).unwrap().0
        })
    };
    let one = run(1, 5);
    assert_eq!(one, run(3, 5));
    assert_ne!(one.gathers, run(1, 6).gathers);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.npz");
    one.save(&path).unwrap();
    assert_eq!(DtitModel::load(&path).unwrap(), one);
    // F is a scipy CSR archive: the members save_npz writes are there.
    let names = formats::npz::NpzReader::open(&path).unwrap().names();
    for member in ["data", "indices", "indptr", "format", "shape"] {
        assert!(names.iter().any(|n| n == member), "{member} in {names:?}");
    }
    let f = formats::npz::read_csr(&path).unwrap();
    assert_eq!(f, one.final_gather);

    // A truncated file is an error naming it; another scene is refused at bind time.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.npz");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let err = DtitModel::load(&cut).unwrap_err().to_string();
    assert!(err.contains("cut.npz"), "{err}");
    let other = closed_box(2, 0.5);
    let accel = SceneAccel::build(&other);
    let err = one.bind(&other, &accel).err().expect("another scene").to_string();
    assert!(err.contains("hash"), "{err}");
}

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(rel)
}

/// Adaptive view visibility (one shadow ray per 2×2 block where neighbours agree) gives the
/// exact image on the Cornell box, whose occluders are far larger than two pixels, with
/// fewer rays; both move with the light.
#[test]
fn adaptive_view_visibility_matches_exact_with_fewer_rays() {
    let scene = Scene::load(&asset("cornell/cornell_box.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let mut o = options(48, 16, 1, KeepRule::Top(4));
    o.pixel_samples = 4;
    let (model, _) = build(&scene, &accel, &o, |_| {}).unwrap();
    let mut relighter = model.bind(&scene, &accel).unwrap();
    let spot = PunctualLight {
        kind: LightKind::Spot,
        direction: [0.3, -1.0, 0.2],
        inner_cone_angle: 0.3,
        outer_cone_angle: 0.6,
        ..point_light([0.2, 0.5, 0.2], 0.4)
    };
    for lights in [scene.lights.clone(), vec![point_light([0.4, 0.3, 0.1], 0.3), spot]] {
        let adaptive = relighter.relight(&lights);
        relighter.set_view_visibility(models::dtit::ViewVisibility::Exact);
        let exact = relighter.relight(&lights);
        relighter.set_view_visibility(models::dtit::ViewVisibility::Adaptive);
        let (mut err, mut norm) = (0.0f64, 0.0f64);
        for (a, e) in adaptive.direct.pixels.iter().zip(&exact.direct.pixels) {
            for c in 0..3 {
                err += f64::from(a[c] - e[c]).powi(2);
                norm += f64::from(e[c]).powi(2);
            }
        }
        assert!((err / norm).sqrt() < 0.01, "relative L2 difference {}", (err / norm).sqrt());
        assert!(
            adaptive.timings.shadow_rays < exact.timings.shadow_rays / 2,
            "{} vs {} rays",
            adaptive.timings.shadow_rays,
            exact.timings.shadow_rays
        );
    }
}
