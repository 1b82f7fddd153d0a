//! The light buffer answers every shadow ray as the BVH does (`SceneAccel::occluded` through
//! `lights::shadowed`): random surface points and free-space points in the Cornell box and the
//! bunny scene, points exactly on triangles (corners, edges, centroids), points on the light's
//! cube-face seams, and lights inside, outside and almost on the scene's surfaces, at several
//! cube resolutions.

use formats::scene::{PunctualLight, Scene};
use glam::Vec3;
use std::path::Path;
use trace::light_buffer::{LightBuffer, Occluders};
use trace::lights::{light_target, shadowed, shadowed_in};
use trace::sampling::Rng;
use trace::{SceneAccel, SurfacePoint};

fn load(relative: &str) -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(relative)).unwrap()
}

fn bounds(scene: &Scene) -> (Vec3, Vec3) {
    let lo = scene.positions.iter().fold(Vec3::INFINITY, |m, &p| m.min(p));
    let hi = scene.positions.iter().fold(Vec3::NEG_INFINITY, |m, &p| m.max(p));
    (lo, hi)
}

fn uniform_in(lo: Vec3, hi: Vec3, rng: &mut Rng) -> Vec3 {
    lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32())
}

fn unit_direction(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.next_f32() - 1.0;
    let phi = std::f32::consts::TAU * rng.next_f32();
    let s = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(s * phi.cos(), s * phi.sin(), z)
}

/// Surface points where rays from random points inside the bounds land.
fn surface_points(scene: &Scene, accel: &SceneAccel, n: usize, seed: u64) -> Vec<SurfacePoint> {
    let (lo, hi) = bounds(scene);
    let mut rng = Rng::for_stream(seed, 0);
    let mut points = Vec::with_capacity(n);
    while points.len() < n {
        let o = uniform_in(lo, hi, &mut rng);
        if let Some(hit) = accel.intersect(o, unit_direction(&mut rng), f32::INFINITY) {
            points.push(accel.surface_point(scene, &hit));
        }
    }
    points
}

/// Ray origins exactly on triangles: every `step`-th triangle's corners, edge midpoints and
/// centroid (in f32, as the scene stores them).
fn points_on_triangles(scene: &Scene, step: usize) -> Vec<Vec3> {
    let mut points = Vec::new();
    for t in scene.triangles.iter().step_by(step) {
        let [a, b, c] = t.map(|v| scene.positions[v as usize]);
        points.extend([a, b, c, 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a), (a + b + c) / 3.0]);
    }
    points
}

/// Points on the seams between the light's cube faces and on the faces' diagonals: offsets
/// (±s, ±s, z) and permutations, |z| ≤ s, so two or three components tie in magnitude; s up
/// to the distance from the light to the scene's farthest bounding-box corner.
fn seam_points(light: Vec3, scene: &Scene, rng: &mut Rng, n: usize) -> Vec<Vec3> {
    let (lo, hi) = bounds(scene);
    let size = (light - lo).abs().max((light - hi).abs()).max_element();
    (0..n)
        .map(|k| {
            let s = size * (0.05 + 0.95 * rng.next_f32());
            let sign = |b: bool| if b { s } else { -s };
            let third = if k % 3 == 0 { sign(rng.next_f32() < 0.5) } else { s * (2.0 * rng.next_f32() - 1.0) };
            let (x, y) = (sign(rng.next_f32() < 0.5), sign(rng.next_f32() < 0.5));
            let offset = match k % 3 {
                0 => Vec3::new(x, y, third),
                1 => Vec3::new(third, x, y),
                _ => Vec3::new(y, third, x),
            };
            light + offset
        })
        .collect()
}

#[derive(Default, Debug)]
struct Tally {
    shadowed: usize,
    lit: usize,
}

/// Asserts the buffer and the BVH agree on every segment from `origins` to the light;
/// returns how many were shadowed and lit.
fn agree_on_segments(accel: &SceneAccel, buffer: &LightBuffer<'_>, origins: &[Vec3], what: &str) -> Tally {
    let light = buffer.light();
    let mut tally = Tally::default();
    for &o in origins {
        let want = accel.occluded(o, light - o, 1.0);
        assert_eq!(buffer.occluded(o), want, "{what}: segment {o} → {light} (R = {})", buffer.resolution());
        if want {
            tally.shadowed += 1;
        } else {
            tally.lit += 1;
        }
    }
    tally
}

/// Asserts `shadowed_in` agrees with `shadowed` at every surface point facing either way.
fn agree_on_points(
    accel: &SceneAccel,
    buffer: &LightBuffer<'_>,
    light: &PunctualLight,
    points: &[SurfacePoint],
    what: &str,
) -> Tally {
    let mut tally = Tally::default();
    for p in points {
        let Some(direction) = (buffer.light() - p.position).try_normalize() else { continue };
        let want = shadowed(accel, p, light, direction);
        assert_eq!(
            shadowed_in(buffer, p, direction),
            want,
            "{what}: point {} (R = {})",
            p.position,
            buffer.resolution()
        );
        if want {
            tally.shadowed += 1;
        } else {
            tally.lit += 1;
        }
    }
    tally
}

fn light_at(position: Vec3) -> PunctualLight {
    PunctualLight::point(position.as_dvec3().into(), [1.0; 3], 1.0)
}

/// Runs every kind of query for one light; `expect_mixed`: the scene must both shadow and
/// light a good share of the random surface points (so the check cannot pass vacuously).
fn check_light(
    scene: &Scene,
    accel: &SceneAccel,
    occluders: &Occluders,
    position: Vec3,
    seed: u64,
    expect_mixed: bool,
) {
    let light = light_at(position);
    let target = light_target(&light);
    let points = surface_points(scene, accel, 3000, seed);
    let on_triangles = points_on_triangles(scene, (scene.triangles.len() / 300).max(1));
    let mut rng = Rng::for_stream(seed, 1);
    let (lo, hi) = bounds(scene);
    let margin = 0.2 * (hi - lo);
    let free: Vec<Vec3> = (0..1000).map(|_| uniform_in(lo - margin, hi + margin, &mut rng)).collect();
    let seams = seam_points(target, scene, &mut rng, 600);
    for resolution in [1, 7, 64] {
        let buffer = LightBuffer::build(occluders, target, resolution);
        let what = format!("{} light at {position}", scene.source.display());
        let t = agree_on_points(accel, &buffer, &light, &points, &what);
        if expect_mixed {
            let n = (t.shadowed + t.lit) as f64;
            assert!(t.shadowed as f64 > 0.05 * n && t.lit as f64 > 0.05 * n, "{what}: {t:?}: not a real test");
        }
        agree_on_segments(accel, &buffer, &on_triangles, &format!("{what}, origins on triangles"));
        agree_on_segments(accel, &buffer, &free, &format!("{what}, free points"));
        let t = agree_on_segments(accel, &buffer, &seams, &format!("{what}, seams"));
        assert!(!expect_mixed || (t.shadowed > 0 && t.lit > 0), "{what}, seams: {t:?}");
    }
}

#[test]
fn cornell_box_light_buffer_agrees_with_the_bvh() {
    let scene = load("assets/cornell/cornell_box.gltf");
    let accel = SceneAccel::build(&scene);
    let occluders = Occluders::new(&scene);
    let (lo, hi) = bounds(&scene);
    let size = hi - lo;
    let scene_light = light_target(&scene.lights[0]);
    // The scene's light (just under the ceiling), one low between the blocks, one 10⁻⁴ of the
    // box under the ceiling, and one outside the box (lighting only its outer faces).
    check_light(&scene, &accel, &occluders, scene_light, 1, true);
    check_light(&scene, &accel, &occluders, lo + size * Vec3::new(0.5, 0.15, 0.5), 2, true);
    check_light(&scene, &accel, &occluders, Vec3::new(scene_light.x, hi.y - 1e-4 * size.y, scene_light.z), 3, true);
    check_light(&scene, &accel, &occluders, hi + size * Vec3::new(0.7, 0.4, 1.3), 4, true);
}

#[test]
fn bunny_light_buffer_agrees_with_the_bvh() {
    let scene = load("assets/bunny/bunny_on_plane.gltf");
    let accel = SceneAccel::build(&scene);
    let occluders = Occluders::new(&scene);
    let (lo, hi) = bounds(&scene);
    let size = hi - lo;
    let centre = 0.5 * (lo + hi);
    // Above the bunny, low beside it (long shadows on the plane), and far out of the bounds.
    check_light(&scene, &accel, &occluders, centre + Vec3::new(0.1, 1.5, 0.2) * size.max_element(), 5, false);
    check_light(&scene, &accel, &occluders, centre + Vec3::new(0.6, 0.05, 0.1) * size.max_element(), 6, true);
    check_light(&scene, &accel, &occluders, centre + Vec3::new(-20.0, 30.0, 15.0) * size.max_element(), 7, false);
}

/// A light exactly on a triangle (at its centroid, in f32) touches that triangle: it must be
/// listed in every cell, and the answers still match.
#[test]
fn light_on_a_triangle_agrees_with_the_bvh() {
    let scene = load("assets/cornell/cornell_box.gltf");
    let accel = SceneAccel::build(&scene);
    let occluders = Occluders::new(&scene);
    let t = scene.triangles[scene.triangles.len() / 2];
    let [a, b, c] = t.map(|v| scene.positions[v as usize]);
    let on = (a + b + c) / 3.0;
    let light = light_at(on);
    let points = surface_points(&scene, &accel, 2000, 8);
    for resolution in [1, 16] {
        let buffer = LightBuffer::build(&occluders, light_target(&light), resolution);
        agree_on_points(&accel, &buffer, &light, &points, "light on a triangle");
    }
}

/// A hand-made case with a known answer: a square blocker between a floor and the light
/// shadows exactly the floor points under it (by similar triangles), at a cube seam too.
#[test]
fn blocker_shadow_has_the_analytic_outline() {
    let h = 0.5f32;
    let positions =
        vec![Vec3::new(-0.2, h, -0.2), Vec3::new(0.2, h, -0.2), Vec3::new(0.2, h, 0.2), Vec3::new(-0.2, h, 0.2)];
    let scene =
        Scene::from_triangles("blocker".into(), positions, Vec::new(), vec![[0.5; 3]; 4], vec![[0, 1, 2], [0, 2, 3]])
            .unwrap();
    let occluders = Occluders::new(&scene);
    let light = Vec3::new(0.0, 1.0, 0.0);
    let buffer = LightBuffer::build(&occluders, light, 8);
    // Light at height 1, blocker at 0.5: the shadow on y = 0 is the square |x|, |z| < 0.4.
    let mut rng = Rng::for_stream(9, 0);
    for _ in 0..4000 {
        let (x, z) = (2.0 * rng.next_f32() - 1.0, 2.0 * rng.next_f32() - 1.0);
        if (x.abs() - 0.4).abs() < 1e-4 || (z.abs() - 0.4).abs() < 1e-4 {
            continue;
        }
        let inside = x.abs() < 0.4 && z.abs() < 0.4;
        assert_eq!(buffer.occluded(Vec3::new(x, 0.0, z)), inside, "({x}, 0, {z})");
    }
    // Beyond the light (nothing between) and between the blocker and the light.
    assert!(!buffer.occluded(Vec3::new(0.0, 2.0, 0.0)));
    assert!(!buffer.occluded(Vec3::new(0.1, 0.75, 0.0)));
    // Just inside the shadow's corner, and on a cube seam (|dx| = |dy| from the light) beside it.
    assert!(buffer.occluded(Vec3::new(-0.39, 0.0, 0.39)));
    assert!(!buffer.occluded(light + Vec3::new(-1.0, -1.0, 0.0)));
}
