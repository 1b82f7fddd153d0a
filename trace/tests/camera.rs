//! The camera every stage shares: the glTF projection and pixel convention, per-pixel streams
//! and strata (independent of the thread count), and the back-face rule.

use formats::scene::{Camera, Scene};
use glam::{DMat4, DVec3, Vec3};
use std::path::PathBuf;
use trace::camera::{CameraRays, PixelStrata, PrimaryHit};
use trace::sampling::{jittered, Rng, Strata};
use trace::SceneAccel;

/// A camera at `eye` looking along `forward` with `up` roughly up (+Y), vertical fov in radians.
fn camera(eye: DVec3, forward: DVec3, up: DVec3, yfov: f64) -> Camera {
    let back = -forward.normalize();
    let right = up.cross(back).normalize();
    let up = back.cross(right);
    Camera {
        name: "test".into(),
        to_world: DMat4::from_cols(right.extend(0.0), up.extend(0.0), back.extend(0.0), eye.extend(1.0)),
        yfov,
        aspect_ratio: None,
    }
}

/// The quad y = 0, |x|, |z| ≤ 10, facing +Y (`up`) or −Y, seen by a camera above it looking
/// straight down.
fn quad_below_camera(up: bool) -> Scene {
    let s = 10.0;
    let positions = vec![Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s)];
    let (normal, triangles) =
        if up { (Vec3::Y, vec![[0, 1, 2], [0, 2, 3]]) } else { (-Vec3::Y, vec![[0, 2, 1], [0, 3, 2]]) };
    let mut scene =
        Scene::from_triangles(PathBuf::from("quad"), positions, vec![normal; 4], vec![[0.5; 3]; 4], triangles)
            .expect("a valid quad");
    scene.cameras.push(camera(DVec3::new(0.013, 2.0, 0.029), DVec3::NEG_Y, DVec3::Z, 0.8));
    scene
}

#[test]
fn the_image_centre_looks_down_the_cameras_minus_z_and_row_zero_is_at_the_top() {
    let cam = camera(DVec3::new(1.0, 2.0, 3.0), DVec3::new(0.0, 0.0, -1.0), DVec3::Y, 0.9);
    let rays = CameraRays::new(&cam, 4, 2);
    assert_eq!(rays.eye(), Vec3::new(1.0, 2.0, 3.0));
    // The film centre is the corner shared by the four middle pixels.
    assert!((rays.direction(2, 1, 0.0, 0.0) - DVec3::NEG_Z).length() < 1e-12);
    // Row 0 looks up (+Y), column 0 left (−X); the vertical field of view is yfov.
    let top = rays.direction(2, 0, 0.0, 0.0);
    assert!(top.y > 0.0 && (top.y.atan2(-top.z) - 0.45).abs() < 1e-12, "{top}");
    assert!(rays.direction(0, 1, 0.0, 0.0).x < 0.0);
    assert_eq!(rays.pixel(6), (2, 1));
}

#[test]
fn pixel_samples_come_from_the_pixels_own_stream() {
    let scene = quad_below_camera(true);
    let accel = SceneAccel::build(&scene);
    let rays = CameraRays::new(&scene.cameras[0], 5, 3);
    let dirs = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| rays.trace_pixels(&scene, &accel, PixelStrata::Square(3), 7, |dir, _| dir))
    };
    let one = dirs(1);
    assert_eq!(one, dirs(3), "independent of the thread count");
    // Sample k of pixel p is jittered cell k of the 3×3 grid, from Rng::for_stream(seed, p).
    for p in 0..15 {
        let (i, j) = rays.pixel(p);
        let mut rng = Rng::for_stream(7, p as u64);
        for k in 0..9 {
            let (fx, fy) = jittered(k, 3, &mut rng);
            let want = rays.direction(i, j, f64::from(fx), f64::from(fy)).as_vec3();
            assert_eq!(one[p * 9 + k], want, "pixel {p} sample {k}");
        }
    }
}

/// The two grids agree bit for bit when the side is a power of two, and differ otherwise
/// (`PixelStrata`'s docs: why both exist).
#[test]
fn grid_and_square_strata_agree_for_power_of_two_sides_only() {
    let draw = |strata: PixelStrata| {
        let mut rng = Rng::for_stream(1, 2);
        (0..4000).map(|k| strata.sample(k % strata.count(), &mut rng)).collect::<Vec<_>>()
    };
    for n in [1usize, 2, 4, 8] {
        assert_eq!(draw(PixelStrata::Square(n)), draw(PixelStrata::Grid(Strata::for_count(n * n))), "n = {n}");
    }
    assert_ne!(draw(PixelStrata::Square(3)), draw(PixelStrata::Grid(Strata::for_count(9))));
    assert_eq!(PixelStrata::Grid(Strata::for_count(6)).count(), 6);
}

#[test]
fn back_faces_are_reported_as_such_and_hide_what_lies_behind() {
    for up in [true, false] {
        let scene = quad_below_camera(up);
        let accel = SceneAccel::build(&scene);
        let rays = CameraRays::new(&scene.cameras[0], 4, 4);
        let hits = rays.trace_pixels(&scene, &accel, PixelStrata::Square(2), 0, |_, hit| hit);
        for hit in hits {
            match (up, hit) {
                (true, PrimaryHit::Front(seen)) | (false, PrimaryHit::Back(seen)) => {
                    assert!((seen.surface.position.y).abs() < 1e-6);
                    assert_eq!(seen.surface.triangle, seen.hit.triangle);
                }
                other => panic!("quad facing {}: {other:?}", if up { "up" } else { "down" }),
            }
        }
    }
    // Looking up, away from the quad: nothing.
    let mut scene = quad_below_camera(true);
    scene.cameras[0] = camera(DVec3::new(0.0, 2.0, 0.0), DVec3::Y, DVec3::Z, 0.8);
    let accel = SceneAccel::build(&scene);
    let rays = CameraRays::new(&scene.cameras[0], 2, 2);
    let dir = rays.direction(0, 0, 0.5, 0.5).as_vec3();
    assert_eq!(rays.first_hit(&scene, &accel, dir), PrimaryHit::Escaped);
}
