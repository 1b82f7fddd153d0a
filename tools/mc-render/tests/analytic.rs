//! Closed-form cases: a white furnace (uniform environment over an unoccluded plane), path
//! depth semantics, and one-sidedness.

use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::scene::{Camera, Scene};
use glam::{DMat4, DVec3, Vec3};
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use std::path::PathBuf;
use trace::SceneAccel;

const ALBEDO: [f32; 3] = [0.25, 0.5, 0.9];
const SKY: [f32; 3] = [0.8, 1.0, 1.3];

/// The 4×4 plane y = 0 facing +Y, seen through a camera at `eye` looking at `target`.
fn plane_scene(eye: DVec3, target: DVec3) -> Scene {
    let positions = vec![
        Vec3::new(-2.0, 0.0, -2.0),
        Vec3::new(-2.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, -2.0),
    ];
    let mut scene = Scene::from_triangles(
        PathBuf::from("plane"),
        positions,
        vec![Vec3::Y; 4],
        vec![ALBEDO; 4],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .expect("a valid plane");
    let up = if (target - eye).normalize().y.abs() > 0.99 { DVec3::Z } else { DVec3::Y };
    scene.cameras.push(Camera {
        name: "test".into(),
        to_world: camera_to_world(eye, target, up),
        yfov: 1.0,
        aspect_ratio: None,
    });
    scene
}

/// A glTF camera frame (looks down local −Z, +Y up) at `eye` looking at `target`.
fn camera_to_world(eye: DVec3, target: DVec3, up: DVec3) -> DMat4 {
    let forward = (target - eye).normalize();
    let right = forward.cross(up).normalize();
    let true_up = right.cross(forward);
    DMat4::from_cols(right.extend(0.0), true_up.extend(0.0), (-forward).extend(0.0), eye.extend(1.0))
}

fn uniform_sky() -> Lighting {
    let mut image = RgbImage::new(32, 16);
    for p in &mut image.pixels {
        *p = SKY;
    }
    Lighting::from(Environment::new(LatLongMap { image }))
}

/// Pixels whose whole area sees the plane (`true`) or misses it (`false`): the four corners
/// and the centre agree. Mixed pixels are left out.
fn classify(scene: &Scene, accel: &SceneAccel, w: usize, h: usize) -> Vec<Option<bool>> {
    let cam = &scene.cameras[0];
    let eye = cam.position().as_vec3();
    (0..w * h)
        .map(|p| {
            let (i, j) = ((p % w) as f64, (p / w) as f64);
            let hits: Vec<bool> = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)]
                .iter()
                .map(|&(dx, dy)| {
                    let d = cam.ray_direction(i + dx, j + dy, w, h).as_vec3();
                    accel.intersect(eye, d, f32::INFINITY).is_some()
                })
                .collect();
            hits.iter().all(|&x| x == hits[0]).then_some(hits[0])
        })
        .collect()
}

fn settings(max_depth: u32, spp: usize) -> RenderSettings {
    RenderSettings { width: 32, height: 32, camera: 0, spp, max_depth: MaxDepth::Limited(max_depth), seed: 1 }
}

#[test]
fn white_furnace_plane_is_albedo_times_sky_and_background_is_sky() {
    let scene = plane_scene(DVec3::new(0.0, 1.5, 3.5), DVec3::ZERO);
    let accel = SceneAccel::build(&scene);
    let env = uniform_sky();
    let class = classify(&scene, &accel, 32, 32);
    let plane: Vec<usize> = (0..class.len()).filter(|&p| class[p] == Some(true)).collect();
    let sky: Vec<usize> = (0..class.len()).filter(|&p| class[p] == Some(false)).collect();
    assert!(plane.len() > 300 && sky.len() > 100, "{} plane, {} sky pixels", plane.len(), sky.len());

    // Depth 2 (direct light) and 3 (one more bounce, which escapes: nothing to reflect) agree.
    for depth in [2, 3] {
        let image = render(&scene, &accel, &env, &settings(depth, 256), &|| {}).unwrap();
        for &p in &sky {
            for c in 0..3 {
                assert!((image.pixels[p][c] - SKY[c]).abs() <= 1e-6 * SKY[c], "sky pixel {p}: {:?}", image.pixels[p]);
            }
        }
        // Each pixel to MC noise: the per-pixel relative RMS error measures ~0.6% at 256
        // stratified spp, so 4% is ~6σ; the mean over ~440 pixels has σ ≈ 0.03%.
        let mut mean = [0.0f64; 3];
        for &p in &plane {
            for c in 0..3 {
                let expected = ALBEDO[c] * SKY[c];
                let got = image.pixels[p][c];
                assert!((got - expected).abs() <= 0.04 * expected, "depth {depth}, pixel {p}: {got} vs {expected}");
                mean[c] += got as f64 / plane.len() as f64;
            }
        }
        for c in 0..3 {
            let expected = (ALBEDO[c] * SKY[c]) as f64;
            assert!((mean[c] - expected).abs() <= 1.5e-3 * expected, "depth {depth}: mean {mean:?}");
        }
    }
}

#[test]
fn depth_one_sees_only_the_environment() {
    let scene = plane_scene(DVec3::new(0.0, 1.5, 3.5), DVec3::ZERO);
    let accel = SceneAccel::build(&scene);
    let class = classify(&scene, &accel, 32, 32);
    let image = render(&scene, &accel, &uniform_sky(), &settings(1, 4), &|| {}).unwrap();
    for (p, c) in class.iter().enumerate() {
        match c {
            Some(true) => assert_eq!(image.pixels[p], [0.0; 3]),
            Some(false) => assert_eq!(image.pixels[p], SKY),
            None => {}
        }
    }
}

#[test]
fn one_sided_plane_seen_from_below_is_black() {
    // Mitsuba 3's `diffuse` is zero for back-face hits: the plane occludes the sky and is black.
    // Looking straight up, off the plane's diagonal edge x = z: a ray exactly along the edge
    // would miss both triangles (trace's ray–triangle test is not watertight there).
    let eye = DVec3::new(0.0137, -1.5, 0.0291);
    let scene = plane_scene(eye, DVec3::new(eye.x, 0.0, eye.z));
    let accel = SceneAccel::build(&scene);
    let class = classify(&scene, &accel, 32, 32);
    assert!(class.iter().all(|&c| c == Some(true)), "the plane fills the view");
    let image = render(&scene, &accel, &uniform_sky(), &settings(3, 4), &|| {}).unwrap();
    assert!(image.pixels.iter().all(|&p| p == [0.0; 3]));
}

#[test]
fn sunlit_plane_faces_get_light_only_from_their_side() {
    // A thin sky band around +X only (u = ¼, v = ½): it lights the plane tilted towards +X
    // and not the one tilted towards −X — the lat-long orientation seen through the renderer.
    let (w, h) = (64, 32);
    let mut image = RgbImage::new(w, h);
    for y in 14..18 {
        for x in 14..18 {
            image.set(x, y, [10.0; 3]);
        }
    }
    let env = Lighting::from(Environment::new(LatLongMap { image }));
    for (normal, lit) in [(Vec3::X, true), (-Vec3::X, false)] {
        // Plane x = 0 facing `normal`, camera in front of it.
        let q = if normal.x > 0.0 { [[0, 1, 2], [0, 2, 3]] } else { [[0, 2, 1], [0, 3, 2]] };
        let positions = vec![
            Vec3::new(0.0, -2.0, -2.0),
            Vec3::new(0.0, 2.0, -2.0),
            Vec3::new(0.0, 2.0, 2.0),
            Vec3::new(0.0, -2.0, 2.0),
        ];
        let mut scene =
            Scene::from_triangles(PathBuf::from("wall"), positions, vec![normal; 4], vec![[1.0; 3]; 4], q.to_vec())
                .unwrap();
        let eye = normal.as_dvec3() * 1.0;
        scene.cameras.push(Camera {
            name: "front".into(),
            to_world: camera_to_world(eye, DVec3::ZERO, DVec3::Y),
            yfov: 0.5,
            aspect_ratio: None,
        });
        let accel = SceneAccel::build(&scene);
        let img =
            render(&scene, &accel, &env, &RenderSettings { width: 4, height: 4, ..settings(2, 16) }, &|| {}).unwrap();
        let mean: f32 = img.pixels.iter().map(|p| p[1]).sum::<f32>() / 16.0;
        assert_eq!(mean > 0.1, lit, "wall facing {normal}: mean {mean}");
        if !lit {
            assert_eq!(mean, 0.0);
        }
    }
}
