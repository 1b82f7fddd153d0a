//! `LIGHTS.json`: punctual lights given by hand, for one frame or a sequence (read by
//! `relight`/`dtit-build` and by `mc-render`, so it lives with the other file formats).
//!
//! The file is either a list of lights (one frame) or a list of such lists (one per frame; a
//! frame's list may be empty: a dark frame). A light is an object with the fields of a glTF
//! KHR_lights_punctual light placed in world space, in the conventions of
//! `docs/CONVENTIONS.md`, and is checked as a glTF light is ([`PunctualLight::validate`]):
//!
//! | field | | meaning |
//! |---|---|---|
//! | `type` | required | `"point"` or `"spot"` |
//! | `position` | required | world position `[x, y, z]` |
//! | `direction` | spots: required | world direction the spot points to (normalised here) |
//! | `color` | default `[1, 1, 1]` | linear RGB, ≥ 0 |
//! | `intensity` | default 1 | ≥ 0; `intensity × color` is the radiant intensity, at most [`MAX_RADIANT_INTENSITY`](crate::scene::MAX_RADIANT_INTENSITY) per channel |
//! | `innerConeAngle`, `outerConeAngle` | defaults 0, π/4 | spot cone, radians, 0 ≤ inner < outer ≤ π/2; also accepted nested as glTF does: `"spot": {"innerConeAngle": …, "outerConeAngle": …}` |
//! | `name` | optional | |
//! | `range` | optional | > 0; no light beyond it (see `trace::lights`) |
//!
//! Unknown fields are errors (a misspelt `"intesity"` must not silently become 1).

use crate::scene::{LightKind, PunctualLight};
use crate::{FormatError, Result};
use serde::Deserialize;
use std::f64::consts::FRAC_PI_4;
use std::path::Path;

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct LightEntry {
    #[serde(rename = "type")]
    kind: LightKind,
    name: Option<String>,
    position: [f64; 3],
    direction: Option<[f64; 3]>,
    color: Option<[f64; 3]>,
    intensity: Option<f64>,
    inner_cone_angle: Option<f64>,
    outer_cone_angle: Option<f64>,
    spot: Option<SpotCone>,
    range: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename_all = "camelCase")]
struct SpotCone {
    inner_cone_angle: Option<f64>,
    outer_cone_angle: Option<f64>,
}

/// Parses a LIGHTS.json text into one list of lights per frame (`source` names the file in
/// errors). A single list gives one frame.
pub fn parse_lights(text: &str, source: &Path) -> Result<Vec<Vec<PunctualLight>>> {
    let fail = |what: String| FormatError::invalid(source, what);
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| fail(format!("not valid JSON: {e}")))?;
    let serde_json::Value::Array(items) = &value else {
        return Err(fail("expected a list of lights or a list of per-frame lists".into()));
    };
    if items.is_empty() {
        return Err(fail("empty list: give at least one light (or one frame)".into()));
    }
    // Per frame, per light, so that errors can say which light is wrong.
    let frames: Vec<Vec<serde_json::Value>> = if items.iter().all(serde_json::Value::is_array) {
        items.iter().map(|f| f.as_array().cloned().unwrap_or_default()).collect()
    } else if items.iter().all(serde_json::Value::is_object) {
        vec![items.clone()]
    } else {
        return Err(fail("mixes lights and lists: give a list of lights or a list of per-frame lists".into()));
    };
    let single = frames.len() == 1 && items.iter().all(serde_json::Value::is_object);
    frames
        .iter()
        .enumerate()
        .map(|(f, lights)| {
            lights
                .iter()
                .enumerate()
                .map(|(l, light)| {
                    let at = if single { format!("light {l}") } else { format!("frame {f} light {l}") };
                    let entry: LightEntry =
                        serde_json::from_value(light.clone()).map_err(|e| fail(format!("{at}: {e}")))?;
                    to_light(entry).map_err(|what| fail(format!("{at}: {what}")))
                })
                .collect()
        })
        .collect()
}

/// Reads and parses a LIGHTS.json file.
pub fn read_lights(path: &Path) -> Result<Vec<Vec<PunctualLight>>> {
    let text = std::fs::read_to_string(path).map_err(|e| FormatError::io(path, e))?;
    parse_lights(&text, path)
}

/// Fills in the defaults, normalises the direction, then applies the validation every light
/// gets ([`PunctualLight::validate`], shared with the glTF reader).
fn to_light(e: LightEntry) -> std::result::Result<PunctualLight, String> {
    let flat = e.inner_cone_angle.is_some() || e.outer_cone_angle.is_some();
    let (inner, outer) = match (&e.spot, flat) {
        (Some(_), true) => return Err("cone angles given both flat and in \"spot\": give one".into()),
        (Some(s), false) => (s.inner_cone_angle, s.outer_cone_angle),
        (None, _) => (e.inner_cone_angle, e.outer_cone_angle),
    };
    let (inner, outer) = (inner.unwrap_or(0.0), outer.unwrap_or(FRAC_PI_4));
    let direction = match (e.kind, e.direction) {
        (LightKind::Spot, None) => return Err("a spot light needs a \"direction\"".into()),
        (_, Some(d)) => {
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if !(len > 0.0 && len.is_finite()) {
                return Err(format!("direction {d:?} has no length"));
            }
            d.map(|x| x / len)
        }
        (LightKind::Point, None) => [0.0, 0.0, -1.0],
    };
    let light = PunctualLight {
        kind: e.kind,
        name: e.name,
        position: e.position,
        direction,
        color: e.color.unwrap_or([1.0; 3]),
        intensity: e.intensity.unwrap_or(1.0),
        inner_cone_angle: inner,
        outer_cone_angle: outer,
        range: e.range,
    };
    light.validate().map_err(|e| e.to_string())?;
    Ok(light)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<Vec<PunctualLight>>> {
        parse_lights(text, Path::new("LIGHTS.json"))
    }

    #[test]
    fn one_frame_and_sequences_with_defaults_and_nested_spot() {
        let one = parse(r#"[{"type": "point", "position": [1, 2, 3]}]"#).unwrap();
        assert_eq!(one.len(), 1);
        let p = &one[0][0];
        assert_eq!((p.kind, p.position, p.color, p.intensity), (LightKind::Point, [1.0, 2.0, 3.0], [1.0; 3], 1.0));
        let frames = parse(
            r#"[[{"type": "spot", "position": [0, 1, 0], "direction": [0, -2, 0], "color": [1, 0.5, 0],
                  "intensity": 3, "innerConeAngle": 0.1, "outerConeAngle": 0.5, "name": "a", "range": 4}],
                [{"type": "spot", "position": [0, 1, 0], "direction": [1, 0, 0],
                  "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.3}}],
                []]"#,
        )
        .unwrap();
        assert_eq!(frames.len(), 3);
        let s = &frames[0][0];
        assert_eq!(s.direction, [0.0, -1.0, 0.0]);
        assert_eq!((s.inner_cone_angle, s.outer_cone_angle, s.range), (0.1, 0.5, Some(4.0)));
        assert_eq!(s.name.as_deref(), Some("a"));
        assert_eq!((frames[1][0].inner_cone_angle, frames[1][0].outer_cone_angle), (0.2, 0.3));
        assert!(frames[2].is_empty());
    }

    #[test]
    fn bad_lights_are_errors_naming_the_file_and_light() {
        for (text, needle) in [
            ("{}", "list"),
            ("[]", "empty"),
            (r#"[{"type": "point"}]"#, "position"),
            (r#"[{"type": "area", "position": [0,0,0]}]"#, "area"),
            (r#"[{"type": "point", "position": [0,0,0], "intesity": 2}]"#, "intesity"),
            (r#"[{"type": "spot", "position": [0,0,0]}]"#, "direction"),
            (r#"[{"type": "spot", "position": [0,0,0], "direction": [0,0,0]}]"#, "length"),
            (r#"[{"type": "spot", "position": [0,0,0], "direction": [0,-1,0], "outerConeAngle": 2}]"#, "cone"),
            (r#"[{"type": "point", "position": [0,0,0], "intensity": -1}]"#, "intensity"),
            (r#"[{"type": "point", "position": [0,0,0], "color": [1, -1, 0]}]"#, "color"),
            // Finite, but its radiance would overflow an f32 image.
            (
                r#"[{"type": "point", "position": [0,0,0], "intensity": 1e38}]"#,
                "light 0: intensity 1.000e38 × color [1.0, 1.0, 1.0] = 1.000e38 exceeds",
            ),
            (
                r#"[{"type": "point", "position": [0,0,0], "intensity": 1e29, "color": [1, 20, 1]}]"#,
                "exceeds the largest radiant intensity",
            ),
            (
                r#"[[{"type": "point", "position": [0,0,0]}], [{"type": "point", "position": [0,0]}]]"#,
                "frame 1 light 0",
            ),
            (r#"[{"type": "point", "position": [0,0,0]}, []]"#, "mixes"),
        ] {
            let err = parse(text).unwrap_err().to_string();
            assert!(err.starts_with("LIGHTS.json: ") && err.contains(needle), "{text}: {err}");
        }
    }
}
