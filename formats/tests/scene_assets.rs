//! The shipped test scenes load with the counts, materials, cameras and lights that
//! `assets/README.md` and the glTF JSON state.

use formats::scene::{LightKind, Scene};
use glam::{DVec3, Vec3};
use std::path::{Path, PathBuf};

fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets").join(rel)
}

fn load(rel: &str) -> Scene {
    Scene::load(&asset(rel)).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn bunny_on_plane_counts_albedo_and_no_warnings() {
    let s = load("bunny/bunny_on_plane.gltf");
    assert_eq!(s.positions.len(), 1839 + 4225);
    assert_eq!(s.triangles.len(), 3674 + 8192);
    assert_eq!(s.normals.len(), s.positions.len());
    assert!(s.albedo.iter().all(|a| *a == [0.8, 0.8, 0.8]));
    assert!(s.albedo_is_grey());
    assert_eq!(s.warnings, Default::default());
    assert_eq!(s.materials.len(), 2);
    assert!(s.materials.iter().all(|m| m.roughness == 1.0 && m.metallic == 0.0 && !m.double_sided));
    // Node order then primitive order: the bunny's triangles come first, on material 0.
    assert!(s.triangle_material[..3674].iter().all(|&m| m == 0));
    assert!(s.triangle_material[3674..].iter().all(|&m| m == 1));
    assert!(s.triangles[3674..].iter().flatten().all(|&v| v >= 1839));
    // The plane is y = 0 with normal +Y; winding agrees with it (counter-clockwise from above).
    for t in &s.triangles[3674..] {
        let [a, b, c] = t.map(|v| s.positions[v as usize]);
        assert!((b - a).cross(c - a).y > 0.0);
    }
    assert!(s.normals[1839..].iter().all(|n| (*n - Vec3::Y).length() < 1e-6));
    assert!(s.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-5));
    // Extent: the bounding box is x, z ∈ [−2, 2] and y from 0 to the bunny's top.
    let top = s.positions.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let expected = (32.0 + top * top).sqrt();
    assert!((s.extent() - expected).abs() < 1e-5, "{} vs {expected}", s.extent());
}

#[test]
fn bunny_camera_pose_and_convention() {
    let s = load("bunny/bunny_on_plane.gltf");
    assert_eq!(s.cameras.len(), 1);
    let cam = &s.cameras[0];
    assert!((cam.position() - DVec3::new(0.0, 1.1, 3.3)).length() < 1e-6);
    assert!((cam.yfov - 0.6).abs() < 1e-6);
    assert_eq!(cam.aspect_ratio, Some(1.0));
    // Rotation about +X by 2·asin(−0.10432) ≈ −12°: the forward axis −Z tilts down.
    let angle = 2.0 * (-0.1043213182852835f64).asin();
    let forward = DVec3::new(0.0, angle.sin(), -angle.cos());
    let centre = cam.ray_direction(64.0, 64.0, 128, 128);
    assert!((centre - forward).length() < 1e-6, "{centre}");
    assert!(centre.y < 0.0 && centre.z < 0.0);
    // Pixel (0, 0) is the top-left: in camera space x < 0 and y > 0.
    let to_camera = cam.to_world.inverse();
    let d = to_camera.transform_vector3(cam.ray_direction(0.5, 0.5, 128, 128));
    assert!(d.x < 0.0 && d.y > 0.0 && d.z < 0.0, "{d}");
    // Top and bottom edges of the film are ±yfov/2 from the axis.
    let top_edge = to_camera.transform_vector3(cam.ray_direction(64.0, 0.0, 128, 128));
    assert!((top_edge.y.atan2(-top_edge.z) - 0.3).abs() < 1e-6); // yfov is an f32 in glTF
}

#[test]
fn bunny_obj_matches_the_gltf_bunny() {
    let obj = load("bunny/bunny.obj");
    assert_eq!(obj.positions.len(), 1839);
    assert_eq!(obj.triangles.len(), 3674);
    assert!(obj.albedo.iter().all(|a| *a == [0.8, 0.8, 0.8]));
    assert!(obj.cameras.is_empty());
    // Same vertices and triangles as the glTF bunny (tobj may number the vertices in another
    // order): map each OBJ vertex to the nearest glTF vertex, which must be a bijection, and
    // compare the triangles through it.
    let gltf = load("bunny/bunny_on_plane.gltf");
    let mut to_gltf = Vec::new();
    for p in &obj.positions {
        let (best, dist) = (0..1839)
            .map(|i| (i as u32, (gltf.positions[i] - *p).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(dist < 1e-6, "OBJ vertex {p} has no glTF twin (nearest {dist})");
        to_gltf.push(best);
    }
    let mut seen = to_gltf.clone();
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 1839, "the OBJ→glTF vertex map is not one-to-one");
    // A triangle as its smallest-index-first rotation (keeps the winding).
    let canonical = |t: [u32; 3]| {
        let k = (0..3).min_by_key(|&k| t[k]).unwrap();
        [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
    };
    let mut a: Vec<_> = obj.triangles.iter().map(|t| canonical(t.map(|v| to_gltf[v as usize]))).collect();
    let mut b: Vec<_> = gltf.triangles[..3674].iter().map(|&t| canonical(t)).collect();
    a.sort();
    b.sort();
    assert!(a == b, "OBJ and glTF bunny triangles differ");
    // Winding and file normals agree (the bunny is closed and wound counter-clockwise).
    for t in &obj.triangles {
        let [p0, p1, p2] = t.map(|v| obj.positions[v as usize]);
        let n = t.map(|v| obj.normals[v as usize]).into_iter().sum::<Vec3>();
        assert!((p1 - p0).cross(p2 - p0).dot(n) > 0.0);
    }
}

#[test]
fn cornell_box_albedos_camera_and_point_light() {
    let s = load("cornell/cornell_box.gltf");
    let white = [0.725, 0.71, 0.68];
    let red = [0.63, 0.065, 0.05];
    let green = [0.14, 0.45, 0.091];
    let colours: Vec<_> = s.materials.iter().map(|m| m.base_color).collect();
    assert_eq!(colours, vec![white, red, green]);
    assert!(!s.albedo_is_grey());
    // Every vertex albedo is its triangles' material colour.
    for (t, &m) in s.triangles.iter().zip(&s.triangle_material) {
        for &v in t {
            assert_eq!(s.albedo[v as usize], colours[m as usize]);
        }
    }
    let cam = &s.cameras[0];
    assert!((cam.position() - DVec3::new(0.278, 0.273, -0.8)).length() < 1e-6);
    assert!((cam.ray_direction(0.5, 0.5, 1, 1) - DVec3::Z).length() < 1e-6);
    assert!((cam.yfov - 2.0 * (12.5f64 / 35.0).atan()).abs() < 1e-6);
    // Looking along +Z, the camera's +X is world −X: the red wall (small x... seen on the left).
    assert!((cam.to_world.transform_vector3(DVec3::X) + DVec3::X).length() < 1e-6);

    assert_eq!(s.lights.len(), 1);
    let light = &s.lights[0];
    assert_eq!(light.kind, LightKind::Point);
    for (got, want) in light.position.iter().zip([0.278, 0.45, 0.279]) {
        assert!((got - want).abs() < 1e-6);
    }
    assert_eq!(light.color, [1.0, 1.0, 1.0]);
    assert_eq!(light.intensity, 0.5);
    assert_eq!(light.range, None);
}

#[test]
fn cornell_spot_light_points_down_with_its_cone() {
    let s = load("cornell/cornell_box_spot.gltf");
    let light = &s.lights[0];
    assert_eq!(light.kind, LightKind::Spot);
    // rotation (x, y, z, w) = (½, ½, ½, −½) is −120° about (1, 1, 1): it maps z → y, so the
    // node's −Z becomes −Y.
    let d = DVec3::from(light.direction);
    assert!((d - DVec3::NEG_Y).length() < 1e-6, "{d}");
    assert!((DVec3::from(light.position) - DVec3::new(0.278, 0.54, 0.279)).length() < 1e-6);
    assert!((light.inner_cone_angle - 0.45).abs() < 1e-6);
    assert!((light.outer_cone_angle - 0.6).abs() < 1e-6);
    assert_eq!(light.intensity, 1.0);
    // Same triangles as the point-light file: same hash (lights are not part of it).
    assert_eq!(s.content_hash, load("cornell/cornell_box.gltf").content_hash);
}

#[test]
fn content_hash_is_stable_across_loads_and_differs_between_scenes() {
    let a = load("bunny/bunny_on_plane.gltf");
    let b = load("bunny/bunny_on_plane.gltf");
    assert_eq!(a.content_hash, b.content_hash);
    assert_eq!(a.content_hash.len(), 16);
    assert!(a.content_hash.chars().all(|c| c.is_ascii_hexdigit()));
    assert_ne!(a.content_hash, load("bunny/bunny.obj").content_hash);
}

#[test]
fn unknown_extension_and_missing_file_are_errors_naming_the_file() {
    let err = Scene::load(Path::new("/nonexistent/scene.ply")).unwrap_err().to_string();
    assert!(err.contains("scene.ply") && err.contains("extension"), "{err}");
    let err = Scene::load(Path::new("/nonexistent/scene.gltf")).unwrap_err().to_string();
    assert!(err.contains("/nonexistent/scene.gltf"), "{err}");
    let err = Scene::load(Path::new("/nonexistent/scene.obj")).unwrap_err().to_string();
    assert!(err.contains("/nonexistent/scene.obj"), "{err}");
}
