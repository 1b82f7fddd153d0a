//! Interreflections and skipping against closed forms: the white furnace in a spherical
//! cavity, the auto bounce count, skip rules that never change a row, determinism.

mod common;

use common::*;
use formats::scene::Scene;
use glam::Vec3;
use raytrace_transport::{compute_matrix, Bounces, RowSpec, TransportSpec};
use std::path::PathBuf;
use trace::SceneAccel;

/// A UV sphere of radius 1 at `centre` (rings × segments quads), normals outward or inward
/// (winding to match), leaving out the rings above polar angle `hole` from +Y.
/// Positions, normals, per-vertex albedo and triangles of one generated mesh.
type MeshPart = (Vec<Vec3>, Vec<Vec3>, Vec<[f32; 3]>, Vec<[u32; 3]>);

fn sphere(centre: Vec3, rings: usize, segments: usize, inward: bool, hole: f32, albedo: [f32; 3]) -> MeshPart {
    let (mut p, mut n, mut t) = (Vec::new(), Vec::new(), Vec::new());
    let first_ring = (hole / std::f32::consts::PI * rings as f32).round() as usize;
    for i in first_ring..=rings {
        let theta = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segments {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            p.push(centre + d);
            n.push(if inward { -d } else { d });
        }
    }
    let side = (segments + 1) as u32;
    let last = (rings - first_ring) as u32;
    for i in 0..last {
        for j in 0..segments as u32 {
            let a = i * side + j;
            let (b, c, d) = (a + 1, a + side, a + side + 1);
            // Outward winding for (θ down, φ around): a, b, d and a, d, c (checked by the
            // geometric-normal assertion below). At a pole a ring is one point: leave out the
            // triangle with two vertices there.
            let north_pole = first_ring == 0 && i == 0;
            let south_pole = i + 1 == last;
            let mut push = |tri: [u32; 3]| t.push(if inward { [tri[0], tri[2], tri[1]] } else { tri });
            if !north_pole {
                push([a, b, d]);
            }
            if !south_pole {
                push([a, d, c]);
            }
        }
    }
    let albedo = vec![albedo; p.len()];
    (p, n, albedo, t)
}

fn scene_of(parts: Vec<MeshPart>) -> Scene {
    let (mut p, mut n, mut a, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (pp, nn, aa, tt) in parts {
        let base = p.len() as u32;
        t.extend(tt.into_iter().map(|tri| tri.map(|v| v + base)));
        p.extend(pp);
        n.extend(nn);
        a.extend(aa);
    }
    let scene = Scene::from_triangles(PathBuf::from("test-scene"), p, n, a, t).unwrap();
    // Winding and normals agree (front faces on the side of the vertex normals).
    for tri in &scene.triangles {
        let [p0, p1, p2] = tri.map(|v| scene.positions[v as usize]);
        let ng = (p1 - p0).cross(p2 - p0);
        assert!(ng.dot(scene.normals[tri[0] as usize]) > 0.0, "test mesh winding {tri:?}");
    }
    scene
}

fn with_bounces(mut spec: TransportSpec, bounces: Bounces, samples: usize) -> TransportSpec {
    spec.bounces = bounces;
    spec.bounce_samples = samples;
    spec
}

/// White furnace in a spherical cavity of albedo 1 with a polar opening of half-angle 60°.
/// From any point inside a sphere, cosine-weighted directions land uniformly over the sphere's
/// area (the form factor from a point of the sphere to dA is dA / 4πR²), so every path vertex
/// escapes with the same probability p = (1 − cos 60°)/2 = 1/4 (the area fraction of the
/// opening). Under a uniform unit environment a point's radiance after N bounces is then
/// Σ_{k=0..N} p(1 − p)^k = 1 − (1 − p)^{N+1}: it tends to 1 (the furnace), and the residual
/// after N bounces is (3/4)^{N+1}. Vertex rows exclude the point's own albedo (1 here), so the
/// cube row sum is that radiance.
#[test]
fn white_furnace_in_a_cavity_converges_with_the_derived_residual() {
    let hole = 60f32.to_radians();
    let scene = scene_of(vec![sphere(Vec3::ZERO, 24, 48, true, hole, [1.0; 3])]);
    let p = (1.0 - (hole as f64).cos()) / 2.0;
    let base = spec(RowSpec::Vertices, "cube:8", 2);
    let mut previous = 0.0;
    for n in [0usize, 1, 3] {
        let m = matrix(&scene, with_bounces(base, Bounces::Fixed(n), 128));
        // Interior vertices: away from the rim, where the polygonal cavity's opening differs
        // most from the spherical cap.
        let rows: Vec<f64> = (0..m.rows).filter(|&v| scene.positions[v].y < 0.3).map(|v| row_sum(m.row(v))).collect();
        let mean = rows.iter().sum::<f64>() / rows.len() as f64;
        let residual = 1.0 - mean;
        let want = (1.0 - p).powi(n as i32 + 1);
        assert!((residual - want).abs() < 0.02, "N = {n}: residual {residual}, derived {want}");
        assert!(mean > previous, "radiance must grow with bounces");
        previous = mean;
    }
}

/// `--bounces auto` stops at the first N where bounce N + 1 adds at most the tolerance of the
/// energy so far: in the cavity p(1 − p)^{N+1} ≤ t (1 − (1 − p)^{N+1}), i.e. for p = 1/4,
/// t = 0.01: (3/4)^{N+1} ≤ 0.01/0.26, N + 1 ≥ 11.3, N = 11.
#[test]
fn auto_bounces_stop_where_the_derived_series_does() {
    let hole = 60f32.to_radians();
    let scene = scene_of(vec![sphere(Vec3::ZERO, 12, 24, true, hole, [1.0; 3])]);
    let spec = with_bounces(spec(RowSpec::Vertices, "cube:4", 1), Bounces::Auto { tolerance: 0.01 }, 64);
    let accel = SceneAccel::build(&scene);
    let (_, stats) = compute_matrix(&scene, &accel, spec, &pool(2)).unwrap();
    assert!((10..=12).contains(&stats.bounces), "auto chose {} bounces", stats.bounces);
    assert!(stats.pilot_outputs > 0 && stats.pilot_rays > 0);
    assert_eq!(stats.bounce_energy_fractions.len(), stats.bounces + 1);
}

/// A convex object alone needs no visibility or bounce ray; with a ground plane added it does
/// (≥ 100× more), rows of vertices that cannot see the plane are unchanged, and skipping never
/// changes a row (bit-identical to tracing every ray), with and without bounces.
#[test]
fn skipping_saves_every_ray_of_a_convex_object_and_changes_no_row() {
    let ball = || sphere(Vec3::new(0.0, 1.2, 0.0), 12, 24, false, 0.0, [0.8, 0.3, 0.2]);
    let plane = {
        let s = 4.0;
        let p = vec![Vec3::new(-s, 0.0, -s), Vec3::new(s, 0.0, -s), Vec3::new(s, 0.0, s), Vec3::new(-s, 0.0, s)];
        (p, vec![Vec3::Y; 4], vec![[0.5; 3]; 4], vec![[0, 2, 1], [0, 3, 2]])
    };
    let convex = scene_of(vec![ball()]);
    let cluttered = scene_of(vec![ball(), plane]);
    let direct = spec(RowSpec::Vertices, "cube:8", 2);
    let bounced = with_bounces(direct, Bounces::Fixed(2), 16);
    let run = |scene: &Scene, spec: TransportSpec| {
        let accel = SceneAccel::build(scene);
        compute_matrix(scene, &accel, spec, &pool(2)).unwrap()
    };
    let (alone, alone_stats) = run(&convex, bounced);
    let (with_plane, plane_stats) = run(&cluttered, bounced);
    assert_eq!(alone_stats.transport_rays, 0);
    assert_eq!(alone_stats.bounce_rays, 0);
    // Every vertex a triangle uses (the poles' extra seam copies are in degenerate triangles
    // only: they get a zero normal and a zero row, counted as degenerate normals).
    let used = convex.referenced_vertices().iter().filter(|u| **u).count();
    assert_eq!(alone_stats.points_without_occluders as usize, used);
    assert_eq!(alone_stats.degenerate_normals as usize, convex.positions.len() - used);
    // Skip rule (c)/(d): a coloured convex object cannot colour its own light: one channel.
    assert_eq!(alone_stats.channels, 1);
    assert_eq!(plane_stats.channels, 3);
    assert!(alone_stats.transport_rays * 100 <= plane_stats.transport_rays, "{alone_stats:?}");
    assert!(plane_stats.transport_rays > 1000);

    // Vertices of the ball whose tangent plane has the whole ground below it.
    let corners =
        [Vec3::new(-4.0, 0.0, -4.0), Vec3::new(4.0, 0.0, -4.0), Vec3::new(4.0, 0.0, 4.0), Vec3::new(-4.0, 0.0, 4.0)];
    let mut compared = 0;
    for v in 0..convex.positions.len() {
        let (x, n) = (convex.positions[v], convex.normals[v]);
        if corners.iter().all(|c| n.dot(*c - x) < 0.0) {
            for c in 0..3 {
                let (a, b) = (alone.row(v), with_plane.row(3 * v + c));
                let worst = a.iter().zip(b).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
                assert!(worst <= 1e-6, "vertex {v} channel {c}: rows differ by {worst}");
            }
            compared += 1;
        }
    }
    assert!(compared > 50, "only {compared} vertices compared");

    for spec in [direct, bounced] {
        let mut traced = spec;
        traced.skip_unoccludable = false;
        let (skipped, s) = run(&cluttered, spec);
        let (all, t) = run(&cluttered, traced);
        assert_eq!(skipped.data, all.data, "skipping changed a row (bounces {:?})", spec.bounces);
        assert!(s.rays_skipped_unoccludable > 0 && t.rays_skipped_unoccludable == 0);
        assert_eq!(s.transport_rays + s.rays_skipped_unoccludable, t.transport_rays);
    }
}

/// Bounces add light (never remove it), leave the direct part as it was (their own random
/// streams), and are deterministic at any thread count.
#[test]
fn bounces_add_to_the_direct_rows_deterministically() {
    let scene = scene_of(vec![sphere(Vec3::ZERO, 10, 20, true, 70f32.to_radians(), [0.9, 0.6, 0.3])]);
    let accel = SceneAccel::build(&scene);
    let direct = spec(RowSpec::Vertices, "sh:3", 2);
    let bounced = with_bounces(direct, Bounces::Fixed(2), 8);
    let (d, _) = compute_matrix(&scene, &accel, direct, &pool(1)).unwrap();
    let (one, stats) = compute_matrix(&scene, &accel, bounced, &pool(1)).unwrap();
    let (three, stats_three) = compute_matrix(&scene, &accel, bounced, &pool(3)).unwrap();
    assert_eq!(one.data, three.data);
    // The statistics too: the f64 energies are summed in output order, not rayon's.
    let bits = |f: &[f64]| f.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&stats.bounce_energy_fractions), bits(&stats_three.bounce_energy_fractions));
    assert!(stats.bounce_energy_fractions.iter().all(|&f| f > 0.0));
    assert_eq!(stats.channels, 3);
    assert_eq!(one.rows, 3 * d.rows);
    for v in 0..d.rows {
        for c in 0..3 {
            // The SH band-0 term is the row's energy: direct plus bounce light ≥ direct.
            assert!(one.row(3 * v + c)[0] >= d.row(v)[0] - 1e-6, "vertex {v} channel {c}");
        }
        // Red bounces more than blue off an orange cavity.
        assert!(one.row(3 * v)[0] >= one.row(3 * v + 2)[0]);
    }
}
