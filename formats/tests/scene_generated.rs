//! Generated glTF files (base64 data URIs, written to a temporary directory) and raw triangle
//! sets: transforms, mirroring, normals, textures, cleaning and the content hash.

use formats::scene::{Scene, SceneRepairs};
use glam::{DQuat, DVec3, Vec3};
use std::path::PathBuf;

fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Writes `json` as `name` in a fresh directory under the target dir and loads it.
fn load_gltf(name: &str, json: &str) -> formats::Result<Scene> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scene_generated");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, json).unwrap();
    Scene::load(&path)
}

/// A unit quad in the XY plane (z = 0), counter-clockwise seen from +Z, NORMAL +Z, not
/// indexed (two triangles of 3 vertices), as buffer 0; `extra` goes into the glTF root.
fn quad_gltf(nodes: &str, scene_nodes: &str, extra: &str) -> String {
    let p = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0f32];
    let n = [0.0, 0.0, 1.0f32].repeat(6);
    let bytes = [f32_bytes(&p), f32_bytes(&n)].concat();
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": {scene_nodes}}}],
  "nodes": {nodes},
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "material": 0}}]}}],
  "materials": [{{"name": "m", "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 1.0, 1.0], "roughnessFactor": 0.5, "metallicFactor": 0.0}}, "doubleSided": true}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                {{"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC3"}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 72}}, {{"buffer": 0, "byteOffset": 72, "byteLength": 72}}],
  "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{data}"}}]
  {extra}
}}"#,
        len = bytes.len(),
        data = base64(&bytes)
    )
}

/// A parent T·S over a child R, applied to p by hand (rotate, then scale, then translate).
fn parent_ts_child_r(p: DVec3, t: DVec3, s: DVec3, r: DQuat) -> DVec3 {
    (r * p) * s + t
}

#[test]
fn node_transforms_normals_and_mirroring() {
    let t = DVec3::new(1.0, -2.0, 0.5);
    let r = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    let s = DVec3::new(2.0, 0.5, 3.0);
    let nodes = format!(
        r#"[{{"translation": [{}, {}, {}], "scale": [{}, {}, {}], "children": [3]}},
            {{"mesh": 0, "scale": [-1, 1, 1], "children": [2]}},
            {{"mesh": 0, "translation": [0, 0, 5]}},
            {{"mesh": 0, "rotation": [{}, {}, {}, {}]}}]"#,
        t.x, t.y, t.z, s.x, s.y, s.z, r.x, r.y, r.z, r.w
    );
    let scene = load_gltf("transforms.gltf", &quad_gltf(&nodes, "[0, 1]", "")).unwrap();
    // Depth-first node order: node 0's child 3, node 1, node 1's child 2; 3 copies of 6
    // vertices, not merged. The non-uniform scale over a rotated quad makes the normal
    // transform (inverse transpose) differ from the position transform.
    assert_eq!(scene.positions.len(), 18);
    assert_eq!(scene.triangles.len(), 6);
    let local =
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0], [1.0, 1.0], [0.0, 1.0]].map(|[x, y]| DVec3::new(x, y, 0.0));
    for (i, p) in local.iter().enumerate() {
        let want = parent_ts_child_r(*p, t, s, r);
        assert!((scene.positions[i].as_dvec3() - want).length() < 1e-5, "{i}");
        let mirrored = DVec3::new(-p.x, p.y, p.z);
        assert!((scene.positions[6 + i].as_dvec3() - mirrored).length() < 1e-6);
        // The child inherits the mirror: (−x, y, z + 5)... scale applies after the child's
        // translation, which is along z, so z + 5.
        assert!((scene.positions[12 + i].as_dvec3() - (mirrored + DVec3::new(0.0, 0.0, 5.0))).length() < 1e-6);
    }
    for (k, tri) in scene.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|v| scene.positions[v as usize]);
        let face = (b - a).cross(c - a);
        for &v in tri {
            let n = scene.normals[v as usize];
            assert!((n.length() - 1.0).abs() < 1e-5);
            // Normals stay perpendicular to the (non-uniformly scaled) surface and on the side
            // of the counter-clockwise winding, also where the mirror re-wound the triangles.
            assert!(n.dot(face.normalize()) > 0.9999, "triangle {k}: {n} vs {face}");
        }
    }
    // The x-mirror of a z-facing quad keeps its file normal +Z, and the re-wound triangles
    // face +Z too (checked above); the first copy's normal is the inverse transpose of +Z.
    assert!((scene.normals[6] - Vec3::Z).length() < 1e-6);
    let want = ((r * DVec3::Z) / s).normalize();
    assert!((scene.normals[0].as_dvec3() - want).length() < 1e-6);
    assert!((r * DVec3::Z * s).normalize().dot(want) < 0.99, "the test must tell M from M^-T");
    let m = &scene.materials[0];
    assert_eq!((m.base_color, m.roughness, m.metallic, m.double_sided), ([0.5, 0.25, 1.0], 0.5, 0.0, true));
    assert!(scene.albedo.iter().all(|a| *a == [0.5, 0.25, 1.0]));
}

#[test]
fn scaled_camera_loses_its_scale_and_lights_follow_their_nodes() {
    let nodes = r#"[{"mesh": 0},
        {"camera": 0, "translation": [1, 2, 3], "rotation": [0, 0.7071067811865476, 0, 0.7071067811865476], "scale": [2, 2, 2]},
        {"translation": [0, 4, 0], "rotation": [-0.7071067811865476, 0, 0, 0.7071067811865476],
         "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"extensions": {"KHR_lights_punctual": {"light": 1}}}]"#;
    let extra = r#", "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "spot", "color": [1, 0.5, 0.25], "intensity": 3, "range": 10, "spot": {}},
            {"type": "directional"}]}}"#;
    let scene = load_gltf("camera_lights.gltf", &quad_gltf(nodes, "[0, 1, 2, 3]", extra)).unwrap();
    let cam = &scene.cameras[0];
    assert_eq!(cam.aspect_ratio, None);
    assert!((cam.position() - DVec3::new(1.0, 2.0, 3.0)).length() < 1e-9);
    // 90° about +Y: the view direction −Z turns to −X; the axes stay unit length.
    assert!((cam.ray_direction(0.5, 0.5, 1, 1) - DVec3::NEG_X).length() < 1e-9);
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        assert!((cam.to_world.transform_vector3(axis).length() - 1.0).abs() < 1e-9);
    }
    // −90° about +X: −Z points down.
    assert_eq!(scene.lights.len(), 1);
    let l = &scene.lights[0];
    assert!((DVec3::from(l.direction) - DVec3::NEG_Y).length() < 1e-9);
    assert_eq!(l.position, [0.0, 4.0, 0.0]);
    assert_eq!((l.color, l.intensity, l.range), ([1.0, 0.5, 0.25], 3.0, Some(10.0)));
    // glTF defaults for an empty "spot".
    assert_eq!(l.inner_cone_angle, 0.0);
    assert!((l.outer_cone_angle - std::f64::consts::FRAC_PI_4).abs() < 1e-7);
    assert!(scene.warnings.skipped.iter().any(|s| s.contains("directional")), "{:?}", scene.warnings.skipped);
}

#[test]
fn base_colour_texture_is_decoded_to_linear_before_bilinear_filtering() {
    // A 2×1 sRGB texture: texel 0 = (255, 128, 0), texel 1 = (0, 128, 255).
    let img = image::RgbImage::from_raw(2, 1, vec![255, 128, 0, 0, 128, 255]).unwrap();
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    // Triangle vertices sample u = 0.25 (texel 0 centre), 0.75 (texel 1 centre), 0.5 (midway).
    let positions = f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let make = |uvs: &[f32]| {
        let bin = [positions.clone(), f32_bytes(uvs)].concat();
        format!(
            r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "material": 0}}]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.5, 1, 1, 1], "baseColorTexture": {{"index": 0}}}}}}],
  "textures": [{{"source": 0, "sampler": 0}}],
  "samplers": [{{"wrapS": 33071, "wrapT": 33071}}],
  "images": [{{"uri": "data:image/png;base64,{png}"}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
  "buffers": [{{"byteLength": 60, "uri": "data:application/octet-stream;base64,{bin}"}}]}}"#,
            png = base64(&png),
            bin = base64(&bin)
        )
    };
    let json = make(&[0.25, 0.5, 0.75, 0.5, 0.5, 0.5]);
    let scene = load_gltf("texture.gltf", &json).unwrap();
    let srgb = |c: f32| if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) };
    let half = srgb(128.0 / 255.0);
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-5);
    assert!(close(scene.albedo[0], [0.5, half, 0.0]), "{:?}", scene.albedo[0]);
    assert!(close(scene.albedo[1], [0.0, half, 1.0]), "{:?}", scene.albedo[1]);
    // Midway: the mean of the linear values (not of the sRGB codes, which would give ≈0.21).
    assert!(close(scene.albedo[2], [0.25, half, 0.5]), "{:?}", scene.albedo[2]);
    // The default material is glTF's (roughness and metallic factors 1).
    assert_eq!((scene.materials[0].roughness, scene.materials[0].metallic), (1.0, 1.0));
    // A NaN texture coordinate is refused naming the primitive's vertex, not sampled.
    let err = load_gltf("nan_uv.gltf", &make(&[0.25, 0.5, 0.75, 0.5, f32::NAN, 0.5])).unwrap_err().to_string();
    assert!(err.contains("nan_uv.gltf") && err.contains("TEXCOORD of vertex 2 is [NaN, 0.5]"), "{err}");
}

#[test]
fn lines_are_skipped_out_of_range_indices_are_errors() {
    let idx: Vec<u8> = [0u16, 1, 7].iter().flat_map(|i| i.to_le_bytes()).collect();
    let positions = f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let bin = [positions, idx, vec![0, 0]].concat();
    let make = |mode: u32| {
        format!(
            r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "mode": 1}}, {{"attributes": {{"POSITION": 0}}, "indices": 1, "mode": {mode}}}]}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                {{"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 6}}],
  "buffers": [{{"byteLength": 44, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
            base64(&bin)
        )
    };
    let err = load_gltf("bad_index.gltf", &make(4)).unwrap_err().to_string();
    assert!(err.contains("bad_index.gltf") && err.contains("index 7"), "{err}");
    // Only lines (and points) left: skipped with a note each, then no triangles is an error.
    let err = load_gltf("only_lines.gltf", &make(0)).unwrap_err().to_string();
    assert!(err.contains("only_lines.gltf") && err.contains("no triangles"), "{err}");
}

#[test]
fn degenerate_triangles_are_dropped_and_counted_and_their_lone_vertices_get_zero_normals() {
    let p = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(2.0, 0.0, 0.0), // collinear with 0 and 1
        Vec3::new(5.0, 5.0, 5.0), // in no triangle at all
    ];
    let tris = vec![[0, 1, 2], [0, 1, 3], [0, 0, 2]];
    let scene = Scene::from_triangles(PathBuf::from("gen"), p, vec![], vec![], tris).unwrap();
    assert_eq!(scene.triangles, vec![[0, 1, 2]]);
    let repairs = scene.warnings.repairs;
    assert_eq!(repairs, SceneRepairs { degenerate_triangles: 2, normals_recomputed: 0, vertices_without_triangles: 2 });
    // Rows are kept; a vertex without a triangle has a zero normal (so a zero row), not +Y.
    assert_eq!(scene.positions.len(), 5);
    assert_eq!(scene.referenced_vertices(), vec![true, true, true, false, false]);
    assert_eq!(&scene.normals[3..], &[Vec3::ZERO, Vec3::ZERO]);
    assert!(scene.normals[..3].iter().all(|n| (n.length() - 1.0).abs() < 1e-6));
    assert!(scene.extent() > 0.0 && (scene.extent() - 2f32.sqrt()).abs() < 1e-6);
    let lines = scene.warnings.messages();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert!(lines[0].starts_with("2 degenerate triangle(s)") && lines[1].contains("rows are zero"), "{lines:?}");

    let err = Scene::from_triangles(PathBuf::from("gen.bin"), vec![Vec3::ZERO; 3], vec![], vec![], vec![[0, 1, 3]]);
    assert!(err.unwrap_err().to_string().contains("gen.bin"));
    let err = Scene::from_triangles(PathBuf::from("flat"), vec![Vec3::ZERO; 3], vec![], vec![], vec![[0, 1, 2]]);
    assert!(err.unwrap_err().to_string().contains("no triangles"));
}

#[test]
fn non_finite_positions_normals_and_albedo_are_refused_naming_the_first_vertex() {
    let quad = || vec![Vec3::ZERO, Vec3::X, Vec3::NEG_Z, Vec3::new(1.0, 0.0, -1.0)];
    let tris = || vec![[0, 1, 2], [1, 3, 2]];
    let load = |p: Vec<Vec3>, n: Vec<Vec3>, a: Vec<[f32; 3]>| {
        Scene::from_triangles(PathBuf::from("bad.gltf"), p, n, a, tris()).unwrap_err().to_string()
    };
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut p = quad();
        p[2].y = bad;
        p[3].x = bad;
        let err = load(p, vec![], vec![]);
        assert!(
            err.starts_with("bad.gltf: non-finite value: 2 of 4 vertices have a NaN or infinite position"),
            "{err}"
        );
        assert!(err.contains("the first is vertex 2"), "{err}");
        let mut n = vec![Vec3::Y; 4];
        n[1].z = bad;
        let err = load(quad(), n, vec![]);
        assert!(err.contains("1 of 4 vertices have a NaN or infinite normal (the first is vertex 1"), "{err}");
        let mut a = vec![[0.5; 3]; 4];
        a[3][1] = bad;
        let err = load(quad(), vec![], a);
        assert!(err.contains("albedo (the first is vertex 3"), "{err}");
    }
    let mut a = vec![[0.5; 3]; 4];
    a[0][0] = -0.1;
    assert!(load(quad(), vec![], a).contains("negative albedo (the first is vertex 0"));
    // A zero normal is repaired (recomputed from the faces) and counted.
    let mut n = vec![Vec3::Y; 4];
    n[0] = Vec3::ZERO;
    let scene = Scene::from_triangles(PathBuf::from("zero.gltf"), quad(), n, vec![], tris()).unwrap();
    assert_eq!(scene.warnings.repairs.normals_recomputed, 1);
    assert!((scene.normals[0] - Vec3::Y).length() < 1e-6, "{:?}", scene.normals[0]);
}

#[test]
fn missing_normals_are_area_weighted_face_normals() {
    // A flat quad in the XZ plane, counter-clockwise from above: every normal is +Y.
    let quad =
        vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 0.0)];
    let scene = Scene::from_triangles(PathBuf::from("quad"), quad, vec![], vec![], vec![[0, 1, 2], [0, 2, 3]]).unwrap();
    assert!(scene.normals.iter().all(|n| (*n - Vec3::Y).length() < 1e-7));
    assert!(scene.albedo.iter().all(|a| *a == [0.8, 0.8, 0.8]));

    // A hinge: vertex 0–1 shared by a big face in z = 0 (normal +Z, area 2) and a small face in
    // x = 0 (normal +X... area ½): the shared normal is ∝ 2·Z + ½·X.
    let p =
        vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(4.0, 0.0, 0.0), Vec3::new(0.0, 0.0, -1.0)];
    // (1−0)×(2−0) for [0, 2, 1]: (4,0,0)×(0,1,0) = +Z·4; [0, 1, 3]: (0,1,0)×(0,0,−1) = −X... so
    // use [0, 3, 1]: (0,0,−1)×(0,1,0) = +X·1.
    let scene = Scene::from_triangles(PathBuf::from("hinge"), p, vec![], vec![], vec![[0, 2, 1], [0, 3, 1]]).unwrap();
    let want = Vec3::new(1.0, 0.0, 4.0).normalize();
    assert!((scene.normals[0] - want).length() < 1e-6, "{}", scene.normals[0]);
    assert!((scene.normals[2] - Vec3::Z).length() < 1e-6);
}

#[test]
fn content_hash_changes_when_a_vertex_moves() {
    let quad = || vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0)];
    let make =
        |p: Vec<Vec3>| Scene::from_triangles(PathBuf::from("h"), p, vec![Vec3::Y; 3], vec![], vec![[0, 1, 2]]).unwrap();
    let a = make(quad());
    assert_eq!(a.content_hash, make(quad()).content_hash);
    let mut moved = quad();
    moved[2].x = moved[2].x.next_up();
    assert_ne!(a.content_hash, make(moved).content_hash);
    let mut albedo = make(quad());
    albedo.albedo[0][0] = 0.5;
    // The hash is of what was built: recomputing from a changed albedo differs.
    let rebuilt =
        Scene::from_triangles(PathBuf::from("h"), quad(), vec![Vec3::Y; 3], albedo.albedo.clone(), vec![[0, 1, 2]])
            .unwrap();
    assert_ne!(a.content_hash, rebuilt.content_hash);
}
