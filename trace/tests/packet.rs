//! Rows of rays answered together ([`SceneAccel::occluded_batch`], [`SharedOrigin::occluded_batch`],
//! walked in direction-sorted packets through the wide tree) get exactly the answers of the
//! per-ray queries ([`SceneAccel::occluded`], [`SceneAccel::occluded_from_vertex`]), ray by ray:
//! on random triangle soups, the Cornell box and the bunny; from points and from mesh vertices;
//! with finite and infinite t_max, empty rows, axis-parallel directions (±0 components), every octant mixed
//! in one row, rows of 1 ray and rows that are no multiple of the packet size; and they count
//! the same rays.

use std::path::Path;

mod common;

use common::surface_point;
use formats::scene::Scene;
use glam::Vec3;
use trace::accel::{BatchTraversal, RayStart, SharedOrigin};
use trace::sampling::Rng;
use trace::SceneAccel;

fn load(relative: &str) -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(relative)).unwrap()
}

/// `n` random triangles of size about 1 in a 10³ box.
fn soup(n: usize, seed: u64) -> Scene {
    let mut rng = Rng::for_stream(seed, 0);
    let mut positions = Vec::new();
    for _ in 0..n {
        let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
        for _ in 0..3 {
            positions.push(c + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5);
        }
    }
    let triangles = (0..n as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    Scene::from_triangles("soup".into(), positions, Vec::new(), Vec::new(), triangles).unwrap()
}

/// A uniform random direction; every 5th has one or two components exactly ±0 (axis-parallel
/// and axis-plane rays, whose reciprocals are obvhs' ±1/ε), every 7th a length other than 1.
fn direction(rng: &mut Rng, k: usize) -> Vec3 {
    let z = 2.0 * rng.next_f32() - 1.0;
    let phi = std::f32::consts::TAU * rng.next_f32();
    let r = (1.0 - z * z).max(0.0).sqrt();
    let mut d = [r * phi.cos(), r * phi.sin(), z];
    if k.is_multiple_of(5) {
        let zero = if k.is_multiple_of(10) { -0.0 } else { 0.0 };
        d[k % 3] = zero;
        if k.is_multiple_of(15) {
            d[(k + 1) % 3] = zero;
        }
    }
    let d = Vec3::from(d);
    if k.is_multiple_of(7) {
        d * (0.1 + 3.0 * rng.next_f32())
    } else {
        d
    }
}

/// `len` rays in every direction, t_max finite for every other ray (some shorter than any
/// triangle's distance, some longer), the rest ∞.
fn random_row(rng: &mut Rng, len: usize) -> Vec<(Vec3, f32)> {
    (0..len)
        .map(|k| {
            let t_max = if k.is_multiple_of(2) { f32::INFINITY } else { 8.0 * rng.next_f32() };
            (direction(rng, k), t_max)
        })
        .collect()
}

const TRAVERSALS: [BatchTraversal; 3] = [BatchTraversal::Packets, BatchTraversal::Auto, BatchTraversal::PerRay];

/// The batch answers of `rays` from `start` (packets forced, and as chosen), checked ray by ray
/// against the per-ray query; also checks that the batch counts one ray per ray. Returns the
/// number occluded.
fn check_row(accel: &SceneAccel, start: RayStart, rays: &[(Vec3, f32)], what: &str) -> usize {
    let mut out = vec![false; rays.len()];
    for traversal in TRAVERSALS.into_iter().rev() {
        let before = accel.rays_cast();
        if traversal == BatchTraversal::Auto {
            accel.occluded_batch(start, rays, &mut out);
        } else {
            accel.occluded_batch_with(traversal, start, rays, &mut out);
        }
        assert_eq!(accel.rays_cast() - before, rays.len() as u64, "{what}: rays counted, {traversal:?}");
        check_answers(accel, start, rays, &out, &format!("{what}, {traversal:?}"));
    }
    out.iter().filter(|&&b| b).count()
}

fn check_answers(accel: &SceneAccel, start: RayStart, rays: &[(Vec3, f32)], out: &[bool], what: &str) {
    for (k, (&(dir, t_max), &answer)) in rays.iter().zip(out).enumerate() {
        let expected = match start {
            RayStart::Point(origin) => accel.occluded(origin, dir, t_max),
            RayStart::Vertex(v) => accel.occluded_from_vertex(v, dir, t_max),
        };
        assert_eq!(answer, expected, "{what}: ray {k} of {}, {start:?}, dir {dir}, t_max {t_max}", rays.len());
    }
}

/// Both answers must occur often for a comparison to mean something.
fn assert_mixed(blocked: usize, rays: usize, what: &str) {
    assert!(blocked > rays / 20 && blocked < rays - rays / 20, "{what}: {blocked} of {rays} blocked");
}

#[test]
fn batches_answer_as_single_rays_on_random_soups() {
    let lengths = [1usize, 2, 15, 16, 17, 33, 100, 1000];
    for (n, seed) in [(1usize, 1u64), (7, 2), (300, 3), (5000, 4)] {
        let scene = soup(n, seed);
        let accel = SceneAccel::build(&scene);
        let mut rng = Rng::for_stream(seed, 1);
        let (mut blocked, mut rays) = (0, 0);
        for row in 0..24 {
            // Origins inside the soup's box, and a few outside it.
            let origin = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 14.0 - 2.0;
            let len = lengths[row % lengths.len()];
            let row_rays = random_row(&mut rng, len);
            blocked += check_row(&accel, RayStart::Point(origin), &row_rays, &format!("{n} triangles"));
            rays += len;
        }
        if n >= 5000 {
            assert_mixed(blocked, rays, &format!("{n} triangles"));
        }
    }
}

/// A scene cannot be empty (its loader refuses one), so the empty tree is tested in
/// `bvh4::packet::tests`; an empty row answers nothing and counts nothing.
#[test]
fn empty_rows_answer_nothing() {
    let soup = SceneAccel::build(&soup(50, 6));
    assert_eq!(check_row(&soup, RayStart::Point(Vec3::splat(5.0)), &[], "empty row"), 0);
    assert_eq!(check_row(&soup, RayStart::Vertex(3), &[], "empty vertex row"), 0);
}

/// The transport's rows (a surface point, the cube:16 texel directions above its horizon, t = ∞)
/// and DTIT's (segments from a receiver to other surface points, t < 1 − 10⁻⁴), through both
/// batch entry points, on real scenes.
fn check_surface_rows(relative: &str, points: usize) {
    let scene = load(relative);
    let accel = SceneAccel::build(&scene);
    let cube = 16;
    let texels: Vec<Vec3> = (0..6 * cube * cube)
        .map(|k| {
            let texel = formats::cubemap::CubeMapTexel::from_index(k, cube);
            formats::cubemap::texel_direction(texel, cube, 0.5, 0.5).normalize().as_vec3()
        })
        .collect();
    let mut rng = Rng::for_stream(7, 0);
    let (mut blocked, mut rays) = (0, 0);
    for _ in 0..points {
        let p = surface_point(&scene, &accel, &mut rng);
        let origin = p.ray_origin(p.geometric_normal);
        let row: Vec<(Vec3, f32)> =
            texels.iter().filter(|d| p.geometric_normal.dot(**d) > 0.0).map(|&d| (d, f32::INFINITY)).collect();
        blocked += check_row(&accel, RayStart::Point(origin), &row, relative);
        rays += row.len();
        let segments: Vec<(Vec3, f32)> = (0..257)
            .map(|_| {
                let g = surface_point(&scene, &accel, &mut rng);
                (g.ray_origin(origin - g.position) - origin, 1.0 - 1e-4)
            })
            .collect();
        blocked += check_row(&accel, RayStart::Point(origin), &segments, relative);
        rays += segments.len();
        // The same rows through a shared origin (which walks the tree here: too few rays per
        // triangle for a light buffer).
        let shared = accel.shared_origin(origin, segments.len());
        assert!(!shared.uses_buffer());
        check_shared(&accel, &shared, &segments, relative);
    }
    assert_mixed(blocked, rays, relative);
}

/// [`SharedOrigin::occluded_batch`] against [`SharedOrigin::occluded`] and the BVH, ray by ray.
fn check_shared(accel: &SceneAccel, shared: &SharedOrigin<'_>, rays: &[(Vec3, f32)], what: &str) {
    let mut out = vec![false; rays.len()];
    for traversal in TRAVERSALS {
        let before = accel.rays_cast();
        shared.occluded_batch_with(traversal, rays, &mut out);
        assert_eq!(accel.rays_cast() - before, rays.len() as u64, "{what}: shared rays counted");
        for (&(dir, t_max), &answer) in rays.iter().zip(&out) {
            assert_eq!(answer, shared.occluded(dir, t_max), "{what}: shared, dir {dir}, t_max {t_max}");
            assert_eq!(answer, accel.occluded(shared.origin(), dir, t_max), "{what}: shared vs BVH, dir {dir}");
        }
    }
    let before = accel.rays_cast();
    let mut auto = vec![false; rays.len()];
    shared.occluded_batch(rays, &mut auto);
    assert_eq!(accel.rays_cast() - before, rays.len() as u64, "{what}: shared rays counted");
    assert_eq!(auto, out, "{what}: shared, as chosen");
}

#[test]
fn batches_answer_as_single_rays_in_the_cornell_box() {
    check_surface_rows("assets/cornell/cornell_box.gltf", 24);
}

#[test]
fn batches_answer_as_single_rays_on_the_bunny() {
    check_surface_rows("assets/bunny/bunny_on_plane.gltf", 12);
}

/// Vertex starts keep the own-triangle rule: rays from a mesh vertex into both hemispheres
/// (many graze or enter its own triangles), in rows of assorted lengths.
#[test]
fn vertex_batches_answer_as_single_vertex_rays() {
    for relative in ["assets/bunny/bunny_on_plane.gltf", "assets/cornell/cornell_box.gltf"] {
        let scene = load(relative);
        let accel = SceneAccel::build(&scene);
        let mut rng = Rng::for_stream(9, 0);
        let (mut blocked, mut rays) = (0, 0);
        let step = (scene.positions.len() / 150).max(1);
        for (k, v) in (0..scene.positions.len()).step_by(step).enumerate() {
            let len = [1usize, 16, 31, 64, 200][k % 5];
            let n = scene.normals[v];
            let row: Vec<(Vec3, f32)> = (0..len)
                .map(|j| {
                    let d = direction(&mut rng, j + k);
                    // Mostly above the vertex's surface (its rows), some below, some in it.
                    let d = if j.is_multiple_of(4) { d } else { d + n * (d.dot(n).abs() * 2.0 + 0.05) };
                    (d, if j.is_multiple_of(3) { 0.5 * rng.next_f32() } else { f32::INFINITY })
                })
                .collect();
            blocked += check_row(&accel, RayStart::Vertex(v), &row, relative);
            rays += len;
        }
        assert_mixed(blocked, rays, relative);
    }
}

/// With a light buffer (a small scene, many rays), the batch is the buffer's per-ray answer.
#[test]
fn shared_batches_with_a_light_buffer_answer_as_single_rays() {
    let scene = soup(8, 11);
    let accel = SceneAccel::build(&scene);
    let mut rng = Rng::for_stream(11, 1);
    for _ in 0..8 {
        let origin = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
        let rays = random_row(&mut rng, 2048);
        let shared = accel.shared_origin(origin, rays.len());
        assert!(shared.uses_buffer(), "8 triangles, 2048 rays: a light buffer");
        check_shared(&accel, &shared, &rays, "light buffer");
    }
}
