//! Ray queries against independent truth: hand-computed hits, an f64 brute-force intersector
//! over every triangle, and self-intersection / shadow checks at three scene scales.

use formats::scene::Scene;
use glam::{DVec3, Quat, Vec3};
use std::path::{Path, PathBuf};
use trace::accel::{offset_ray_origin, vertex_ray_origin, VertexOrigins};
use trace::sampling::{cosine_hemisphere, orthonormal_frame, Rng};
use trace::SceneAccel;

fn bunny() -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/bunny/bunny_on_plane.gltf");
    Scene::load(&path).unwrap()
}

/// The bunny scene rotated off the axes (so that the plane's coordinates are not exact and
/// a ray from a vertex really can hit its own plane), then mapped by `f` (a translation or a
/// uniform scale).
fn transformed(scene: &Scene, f: impl Fn(Vec3) -> Vec3) -> Scene {
    let r = Quat::from_axis_angle(Vec3::new(0.3, 1.0, -0.6).normalize(), 0.9);
    Scene::from_triangles(
        PathBuf::from("transformed"),
        scene.positions.iter().map(|&p| f(r * p)).collect(),
        scene.normals.iter().map(|&n| r * n).collect(),
        scene.albedo.clone(),
        scene.triangles.clone(),
    )
    .unwrap()
}

fn direction_about(n: Vec3, rng: &mut Rng) -> Vec3 {
    let (t, b) = orthonormal_frame(n);
    let l = cosine_hemisphere(rng.next_f32(), rng.next_f32());
    (l.x * t + l.y * b + l.z * n).normalize()
}

#[test]
fn known_triangle_hit_distance_barycentrics_and_attributes() {
    let scene = Scene::from_triangles(
        PathBuf::from("one"),
        vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        vec![Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize(), Vec3::Z],
        vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let accel = SceneAccel::build(&scene);
    let hit = accel.intersect(Vec3::new(0.2, 0.3, 5.0), Vec3::NEG_Z, f32::INFINITY).unwrap();
    assert!((hit.t - 5.0).abs() < 1e-6);
    assert_eq!(hit.triangle, 0);
    assert!((hit.b1 - 0.2).abs() < 1e-6 && (hit.b2 - 0.3).abs() < 1e-6, "{hit:?}");
    let sp = accel.surface_point(&scene, &hit);
    assert!((sp.position - Vec3::new(0.2, 0.3, 0.0)).length() < 1e-6);
    assert_eq!(sp.geometric_normal, Vec3::Z);
    let w = [0.5, 0.2, 0.3];
    assert!(sp.weights.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-6));
    assert!(sp.albedo.iter().zip(&w).all(|(a, b)| (a - b).abs() < 1e-6));
    let n = (0.5 * Vec3::Z + 0.2 * Vec3::new(1.0, 0.0, 1.0).normalize() + 0.3 * Vec3::Z).normalize();
    assert!((sp.shading_normal - n).length() < 1e-6);
    // From below, the geometric normal still points to the counter-clockwise side.
    let below = accel.intersect(Vec3::new(0.2, 0.3, -1.0), Vec3::Z, f32::INFINITY).unwrap();
    assert_eq!(accel.surface_point(&scene, &below).geometric_normal, Vec3::Z);

    // Misses: beside the triangle, pointing away, or beyond t_max.
    assert!(accel.intersect(Vec3::new(0.8, 0.8, 5.0), Vec3::NEG_Z, f32::INFINITY).is_none());
    assert!(accel.intersect(Vec3::new(0.2, 0.3, 5.0), Vec3::Z, f32::INFINITY).is_none());
    assert!(accel.intersect(Vec3::new(0.2, 0.3, 5.0), Vec3::NEG_Z, 4.9).is_none());
    assert!(!accel.occluded(Vec3::new(0.2, 0.3, 5.0), Vec3::NEG_Z, 4.9));
    assert!(accel.occluded(Vec3::new(0.2, 0.3, 5.0), Vec3::NEG_Z, 5.1));
    assert!(!accel.occluded(Vec3::new(0.8, 0.8, 5.0), Vec3::NEG_Z, f32::INFINITY));
    assert_eq!(accel.rays_cast(), 8);
}

/// f64 Möller–Trumbore over every triangle: the closest (t, triangle) with t > 0.
fn brute_force(scene: &Scene, o: DVec3, d: DVec3) -> Option<(f64, u32)> {
    let mut best: Option<(f64, u32)> = None;
    for (i, tri) in scene.triangles.iter().enumerate() {
        let [p0, p1, p2] = tri.map(|v| scene.positions[v as usize].as_dvec3());
        let (e1, e2) = (p1 - p0, p2 - p0);
        let pv = d.cross(e2);
        let det = e1.dot(pv);
        if det == 0.0 {
            continue;
        }
        let s = o - p0;
        let u = s.dot(pv) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let t = e2.dot(q) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, i as u32));
        }
    }
    best
}

#[test]
fn bvh_closest_hit_and_occlusion_match_brute_force_on_the_bunny() {
    let scene = bunny();
    let accel = SceneAccel::build(&scene);
    let mut rng = Rng::for_stream(7, 0);
    let mut hits = 0;
    for _ in 0..600 {
        // Origins in a box around the bunny, directions uniform on the sphere.
        let o = Vec3::new(rng.next_f32() * 2.0 - 1.0, rng.next_f32() * 1.2 + 0.01, rng.next_f32() * 2.0 - 1.0);
        let z = 2.0 * rng.next_f32() - 1.0;
        let phi = std::f32::consts::TAU * rng.next_f32();
        let r = (1.0 - z * z).sqrt();
        let d = Vec3::new(r * phi.cos(), z, r * phi.sin());
        let truth = brute_force(&scene, o.as_dvec3(), d.as_dvec3());
        let got = accel.intersect(o, d, f32::INFINITY);
        match (truth, got) {
            (None, None) => assert!(!accel.occluded(o, d, f32::INFINITY)),
            (Some((t, tri)), Some(hit)) => {
                hits += 1;
                // The same triangle, or (on a shared edge) one at the same distance.
                assert!(hit.triangle == tri || (f64::from(hit.t) - t).abs() < 1e-5, "{o} {d}: {hit:?} vs {t} {tri}");
                assert!((f64::from(hit.t) - t).abs() < 1e-4 * t.max(1.0), "{o} {d}: {hit:?} vs {t}");
                assert!(accel.occluded(o, d, f32::INFINITY));
                assert!(accel.occluded(o, d, hit.t * 1.001));
                assert!(!accel.occluded(o, d, hit.t * 0.999));
            }
            (truth, got) => panic!("{o} {d}: brute force {truth:?}, BVH {got:?}"),
        }
    }
    assert!(hits > 200, "too few hits ({hits}) to test anything");
}

/// From every plane vertex, rays in the upper hemisphere of its normal never hit a triangle
/// around that vertex, and rays leaving a plane hit point never hit its own triangle. With
/// `flat` (the plane's vertices are still coplanar to f32 precision) they hit no plane triangle
/// at all; translated by 1e5 the f32 vertices of the rotated plane are off its plane by up to
/// half an ulp (≈0.004 over cells of 0.0625), a bumpy surface that grazing rays may really hit.
/// Vertices 1839.. are the plane's.
fn plane_rays_never_self_intersect(scene: &Scene, flat: bool) {
    let accel = SceneAccel::build(scene);
    let origins = VertexOrigins::new(scene);
    let is_plane = |t: u32| scene.triangles[t as usize][0] >= 1839;
    let mut hits_elsewhere = 0;
    for v in 1839..scene.positions.len() {
        let mut rng = Rng::for_stream(1, v as u64);
        for _ in 0..8 {
            let dir = direction_about(scene.normals[v], &mut rng);
            let origin = origins.ray_origin(v, dir);
            if let Some(hit) = accel.intersect(origin, dir, f32::INFINITY) {
                let tri = scene.triangles[hit.triangle as usize];
                assert!(!tri.contains(&(v as u32)), "vertex {v} dir {dir}: hit its own triangle {hit:?}");
                assert!(!(flat && is_plane(hit.triangle)), "vertex {v} dir {dir}: hit plane triangle {hit:?}");
                hits_elsewhere += 1;
            }
        }
    }
    assert!(hits_elsewhere > 0, "no ray hit the bunny: the test would not see a leak");
    // Rays leaving plane hit points (aimed at random points of random plane triangles from
    // above) do not hit the plane either.
    let mut rng = Rng::for_stream(2, 0);
    let plane_triangles: Vec<usize> = (0..scene.triangles.len()).filter(|&t| is_plane(t as u32)).collect();
    let mut plane_points = 0;
    for _ in 0..2000 {
        let t = plane_triangles[(rng.next_f32() * plane_triangles.len() as f32) as usize];
        let [p0, p1, p2] = scene.triangles[t].map(|v| scene.positions[v as usize]);
        let (mut b1, mut b2) = (rng.next_f32(), rng.next_f32());
        if b1 + b2 > 1.0 {
            (b1, b2) = (1.0 - b1, 1.0 - b2);
        }
        let target = p0 + b1 * (p1 - p0) + b2 * (p2 - p0);
        let n = (p1 - p0).cross(p2 - p0).normalize();
        let above = target + n * 0.01 * scene.extent();
        let Some(hit) = accel.intersect(above, -n, f32::INFINITY) else { continue };
        if !is_plane(hit.triangle) {
            continue;
        }
        plane_points += 1;
        let sp = accel.surface_point(scene, &hit);
        for _ in 0..4 {
            let dir = direction_about(sp.geometric_normal, &mut rng);
            if let Some(h) = accel.intersect(sp.ray_origin(dir), dir, f32::INFINITY) {
                assert_ne!(h.triangle, hit.triangle, "plane point {}: hit its own triangle", sp.position);
                assert!(!(flat && is_plane(h.triangle)), "plane point {}: hit plane again {h:?}", sp.position);
            }
        }
    }
    assert!(plane_points > 1000, "{plane_points} plane points");
    // The one-off free function agrees with the precomputed bound.
    for v in [1839, 3000, scene.positions.len() - 1] {
        assert_eq!(vertex_ray_origin(scene, v, Vec3::Y), origins.ray_origin(v, Vec3::Y));
    }
}

#[test]
fn no_self_intersection_from_plane_vertices_at_unit_scale() {
    plane_rays_never_self_intersect(&transformed(&bunny(), |p| p), true);
}

#[test]
fn no_self_intersection_from_plane_vertices_translated_by_1e5() {
    plane_rays_never_self_intersect(&transformed(&bunny(), |p| p + Vec3::splat(1e5)), false);
}

#[test]
fn no_self_intersection_from_plane_vertices_scaled_by_1e_3() {
    plane_rays_never_self_intersect(&transformed(&bunny(), |p| p * 1e-3), true);
}

/// A 4×4 plane (y = 0, 16×16 quads) under a 0.5×0.5 occluder at y = 1, point light at y = 3:
/// the shadow is the occluder scaled by 3/2 about the light's foot. Returns, for a grid of
/// plane points at least 0.05 from the shadow's edge, (analytic, traced) shadowing.
fn shadow_answers(map: impl Fn(Vec3) -> Vec3, scale: f32) -> Vec<(bool, bool)> {
    let n = 16;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(-2.0 + 4.0 * i as f32 / n as f32, 0.0, -2.0 + 4.0 * j as f32 / n as f32));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            // Counter-clockwise seen from +Y.
            triangles.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    let base = positions.len() as u32;
    for (x, z) in [(-0.25, -0.25), (-0.25, 0.25), (0.25, 0.25), (0.25, -0.25)] {
        positions.push(Vec3::new(x, 1.0, z));
    }
    triangles.push([base, base + 1, base + 2]);
    triangles.push([base, base + 2, base + 3]);
    let positions: Vec<Vec3> = positions.into_iter().map(&map).collect();
    let scene = Scene::from_triangles(PathBuf::from("shadow"), positions, vec![], vec![], triangles).unwrap();
    let accel = SceneAccel::build(&scene);
    let light = map(Vec3::new(0.0, 3.0, 0.0));
    let mut answers = Vec::new();
    for j in 0..40 {
        for i in 0..40 {
            // z is offset from x's grid so that no shadow ray runs exactly through the
            // occluder's diagonal edge (Möller–Trumbore is not watertight on shared edges).
            let (x, z) = (-1.95 + 3.9 * i as f32 / 39.0, -1.937 + 3.9 * j as f32 / 39.0);
            let edge_distance = 0.375 - x.abs().max(z.abs());
            if edge_distance.abs() < 0.05 {
                continue;
            }
            let above = map(Vec3::new(x, 0.5, z));
            let hit = accel.intersect(above, Vec3::NEG_Y, f32::INFINITY).unwrap();
            let sp = accel.surface_point(&scene, &hit);
            assert!(sp.position.y < map(Vec3::new(0.0, 0.1, 0.0)).y, "first hit must be the plane");
            let to_light = light - sp.position;
            let dist = to_light.length();
            let dir = to_light / dist;
            let traced = accel.occluded(sp.ray_origin(dir), dir, dist * (1.0 - 1e-4));
            answers.push((edge_distance > 0.0, traced));
            // Same with the plain scale-relative offset of a point.
            let plain =
                accel.occluded(offset_ray_origin(sp.position, sp.geometric_normal, dir), dir, dist * (1.0 - 1e-4));
            assert_eq!(plain, traced, "scale {scale}: point {x} {z}");
        }
    }
    answers
}

#[test]
fn shadows_are_the_same_at_every_scale_and_match_the_analytic_shadow() {
    let unit = shadow_answers(|p| p, 1.0);
    assert!(unit.iter().filter(|a| a.0).count() > 20, "the grid must sample the shadow");
    for (analytic, traced) in &unit {
        assert_eq!(analytic, traced);
    }
    assert_eq!(shadow_answers(|p| p + Vec3::splat(1e5), 1e5), unit);
    assert_eq!(shadow_answers(|p| p * 1e-3, 1e-3), unit);
}

#[test]
fn offset_origins_move_to_the_side_of_the_direction() {
    let p = Vec3::new(1e5, 1e5, 1e5);
    let up = offset_ray_origin(p, Vec3::Y, Vec3::new(0.1, 1.0, 0.0));
    let down = offset_ray_origin(p, Vec3::Y, Vec3::new(0.1, -1.0, 0.0));
    assert!(up.y > p.y && down.y < p.y);
    assert_eq!((up.x, up.z), (p.x, p.z));
    // Scale-relative: a few ulps of the coordinate, not an absolute epsilon.
    let ulp = 1e5f32.next_up() - 1e5;
    assert!(up.y - p.y <= 8.0 * ulp, "{}", up.y - p.y);
    let small = offset_ray_origin(Vec3::splat(1e-3), Vec3::Y, Vec3::Y);
    assert!(small.y - 1e-3 < 1e-8);
}

/// Regression: obvhs' CWBVH node test ignores anything closer than t = 10⁻⁴ (absolute), which
/// lost every hit in a scene scaled by 10⁻³ and contact shadows at unit scale.
#[test]
fn hits_closer_than_1e_4_are_found() {
    for scale in [1.0f32, 1e-3, 1e-6] {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y].map(|v| v * scale).to_vec();
        let scene = Scene::from_triangles(PathBuf::from("near"), p, vec![], vec![], vec![[0, 1, 2]]).unwrap();
        let accel = SceneAccel::build(&scene);
        let origin = Vec3::new(0.25, 0.25, 0.5e-4) * scale;
        let hit = accel.intersect(origin, Vec3::NEG_Z, f32::INFINITY).expect("near hit lost");
        assert!((hit.t - 0.5e-4 * scale).abs() < 1e-3 * 0.5e-4 * scale, "scale {scale}: {hit:?}");
        assert!(accel.occluded(origin, Vec3::NEG_Z, f32::INFINITY));
    }
}
