//! One light validation for both readers: a KHR_lights_punctual light in a glTF file and the
//! same light in a LIGHTS.json file are accepted with the same values, and refused with the
//! same message (after each reader's location prefix) when a colour, intensity, range or cone
//! angle is NaN/Inf, negative or inverted.

use formats::lights::parse_lights;
use formats::scene::{LightKind, PunctualLight, Scene};
use std::path::{Path, PathBuf};

/// A one-triangle glTF whose node 1 (at (0, 2, 0), unrotated) carries light 0, given by the
/// JSON object `light` (inside KHR_lights_punctual's `lights`).
fn gltf_with_light(light: &str) -> String {
    // Three positions, (0,0,0), (1,0,0), (0,1,0), as little-endian f32 (base64 of 36 bytes).
    let data = "AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA";
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 1]}}],
  "nodes": [{{"mesh": 0}}, {{"translation": [0, 2, 0], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}]}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
  "buffers": [{{"byteLength": 36, "uri": "data:application/octet-stream;base64,{data}"}}],
  "extensionsUsed": ["KHR_lights_punctual"],
  "extensions": {{"KHR_lights_punctual": {{"lights": [{light}]}}}}
}}"#
    )
}

fn load_gltf(name: &str, light: &str) -> formats::Result<Scene> {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scene_lights");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, gltf_with_light(light)).unwrap();
    Scene::load(&path)
}

/// The same light in LIGHTS.json: glTF's fields plus the world position (and, for spots, the
/// direction) that the glTF node gives.
fn parse_json_light(light: &str) -> formats::Result<Vec<Vec<PunctualLight>>> {
    let fields = light.trim().strip_prefix('{').unwrap().strip_suffix('}').unwrap();
    let text = format!(r#"[{{"position": [0, 2, 0], "direction": [0, 0, -1], {fields}}}]"#);
    parse_lights(&text, Path::new("LIGHTS.json"))
}

#[test]
fn valid_lights_read_the_same_from_gltf_and_lights_json() {
    for light in [
        r#"{"type": "point", "color": [1, 0.5, 0.25], "intensity": 3, "range": 10}"#,
        r#"{"type": "point", "color": [0, 0, 0], "intensity": 0}"#,
        r#"{"type": "spot", "intensity": 2, "spot": {"innerConeAngle": 0.25, "outerConeAngle": 0.5}}"#,
        r#"{"type": "spot", "spot": {"innerConeAngle": 0, "outerConeAngle": 1.5}}"#,
    ] {
        let scene = load_gltf("valid.gltf", light).unwrap();
        let json = parse_json_light(light).unwrap();
        assert_eq!(scene.lights.len(), 1, "{light}");
        let (from_gltf, from_json) = (&scene.lights[0], &json[0][0]);
        assert_eq!(from_gltf.position, [0.0, 2.0, 0.0]);
        assert_eq!(from_gltf.direction, [0.0, 0.0, -1.0]);
        assert_eq!(from_gltf.kind, from_json.kind);
        assert_eq!(
            (from_gltf.color, from_gltf.intensity, from_gltf.range),
            (from_json.color, from_json.intensity, from_json.range),
            "{light}"
        );
        if from_gltf.kind == LightKind::Spot {
            assert_eq!(
                (from_gltf.inner_cone_angle, from_gltf.outer_cone_angle),
                (from_json.inner_cone_angle, from_json.outer_cone_angle),
                "{light}"
            );
        }
    }
}

#[test]
fn bad_colour_intensity_range_or_cone_is_refused_by_both_readers_with_one_message() {
    for (light, message) in [
        (r#"{"type": "point", "intensity": -1}"#, "intensity -1 must be finite and ≥ 0"),
        (r#"{"type": "point", "color": [1, -0.5, 0]}"#, "color [1.0, -0.5, 0.0] must be finite and ≥ 0"),
        (r#"{"type": "point", "range": 0}"#, "range 0 must be > 0"),
        (r#"{"type": "point", "range": -2}"#, "range -2 must be > 0"),
        (
            r#"{"type": "spot", "spot": {"innerConeAngle": 0.5, "outerConeAngle": 0.5}}"#,
            "cone angles inner 0.5 outer 0.5 (need 0 ≤ inner < outer ≤ π/2, radians)",
        ),
        (
            r#"{"type": "spot", "spot": {"innerConeAngle": 0.75, "outerConeAngle": 0.5}}"#,
            "cone angles inner 0.75 outer 0.5",
        ),
        (r#"{"type": "spot", "spot": {"innerConeAngle": -0.25}}"#, "cone angles inner -0.25"),
        (r#"{"type": "spot", "spot": {"outerConeAngle": 2}}"#, "cone angles inner 0 outer 2"),
    ] {
        let gltf = load_gltf("invalid.gltf", light).unwrap_err().to_string();
        assert!(gltf.contains("invalid.gltf: node 1 light 0: ") && gltf.contains(message), "{light}: {gltf}");
        let json = parse_json_light(light).unwrap_err().to_string();
        assert!(json.starts_with("LIGHTS.json: light 0: ") && json.contains(message), "{light}: {json}");
    }
}

#[test]
fn infinite_gltf_colour_or_intensity_is_refused() {
    // glTF stores colour and intensity as f32: 1e39 reads as +Inf. (JSON has no NaN, and
    // LIGHTS.json reads f64, and serde_json refuses the whole file for a number out of range.)
    for (light, needle) in [
        (r#"{"type": "point", "intensity": 1e39}"#, "intensity inf must be finite"),
        (r#"{"type": "spot", "color": [1e39, 1, 1], "spot": {}}"#, "color [inf, 1.0, 1.0] must be finite"),
    ] {
        let err = load_gltf("infinite.gltf", light).unwrap_err().to_string();
        assert!(err.contains("node 1 light 0: ") && err.contains(needle), "{light}: {err}");
    }
    let err = parse_json_light(r#"{"type": "point", "intensity": 1e999}"#).unwrap_err().to_string();
    assert!(err.starts_with("LIGHTS.json: ") && err.contains("out of range"), "{err}");
}

#[test]
fn a_light_on_a_node_with_an_infinite_translation_is_refused() {
    let scene = load_gltf("valid_position.gltf", r#"{"type": "point"}"#).unwrap();
    assert_eq!(scene.lights[0].position, [0.0, 2.0, 0.0]);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("scene_lights");
    let path = dir.join("far.gltf");
    let text = gltf_with_light(r#"{"type": "point"}"#)
        .replace(r#""translation": [0, 2, 0]"#, r#""translation": [0, 1e39, 0]"#);
    std::fs::write(&path, text).unwrap();
    let err = Scene::load(&path).unwrap_err().to_string();
    // (The parent transform times the node's makes 0·∞ = NaN of the other components.)
    assert!(err.contains("node 1 light 0: position [") && err.ends_with("] is not finite"), "{err}");
}
