//! The files a scene is made of besides its own: a `.gltf`'s buffers and images (glTF 2.0
//! §3.6.1, §3.8.4: relative URIs, percent-encoded, resolved against the `.gltf`'s directory;
//! `data:` URIs are inline), a `.glb`'s external ones, an `.obj`'s `mtllib` files. A run reads
//! them all, so none may be one of its outputs: `-o scene.bin` must not replace the geometry
//! that the run is tracing.
//!
//! This is a listing, not a loader: a file it cannot parse yields what it found so far, and the
//! loader reports the problem when the scene is read.

use std::path::{Path, PathBuf};

/// The files `scene` refers to (not `scene` itself), as paths relative to where `scene` is.
pub fn referenced_files(scene: &Path) -> Vec<PathBuf> {
    let ext = scene.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    let dir = scene.parent().unwrap_or(Path::new(""));
    let names = match ext.as_str() {
        "gltf" => std::fs::read(scene).map(|bytes| gltf_uris(&bytes)).unwrap_or_default(),
        "glb" => std::fs::read(scene).ok().and_then(|bytes| glb_json(&bytes).map(gltf_uris)).unwrap_or_default(),
        "obj" => std::fs::read_to_string(scene).map(|text| obj_material_libraries(&text)).unwrap_or_default(),
        _ => Vec::new(),
    };
    names.into_iter().map(|name| dir.join(name)).collect()
}

/// The external URIs of a glTF JSON document's buffers and images, percent-decoded.
fn gltf_uris(json: &[u8]) -> Vec<String> {
    let Ok(doc) = serde_json::from_slice::<serde_json::Value>(json) else { return Vec::new() };
    let mut uris = Vec::new();
    for list in ["buffers", "images"] {
        for item in doc.get(list).and_then(|v| v.as_array()).into_iter().flatten() {
            if let Some(uri) = item.get("uri").and_then(|u| u.as_str()) {
                if !uri.starts_with("data:") && !uri.contains("://") {
                    uris.push(percent_decode(uri));
                }
            }
        }
    }
    uris
}

/// The JSON chunk of a binary glTF (glTF 2.0 §4.4: 12-byte header, then chunks of
/// length, type and data; the first chunk is the JSON).
fn glb_json(bytes: &[u8]) -> Option<&[u8]> {
    let word = |at: usize| bytes.get(at..at + 4).map(|w| u32::from_le_bytes(w.try_into().unwrap()));
    if bytes.get(0..4) != Some(b"glTF") || word(16)? != 0x4E4F_534A {
        return None;
    }
    let length = usize::try_from(word(12)?).ok()?;
    bytes.get(20..20usize.checked_add(length)?)
}

/// `%20` → ` ` (RFC 3986 §2.1); malformed escapes are kept as they are.
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes.get(i + 1..i + 3).and_then(|h| std::str::from_utf8(h).ok());
        match (bytes[i], hex.and_then(|h| u8::from_str_radix(h, 16).ok())) {
            (b'%', Some(b)) => {
                out.push(b);
                i += 3;
            }
            (b, _) => {
                out.push(b);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// The files named by an OBJ's `mtllib` statements (several per line are allowed).
fn obj_material_libraries(text: &str) -> Vec<String> {
    text.lines()
        .filter_map(|line| line.trim_start().strip_prefix("mtllib"))
        .filter(|rest| rest.starts_with(char::is_whitespace))
        .flat_map(|rest| rest.split_whitespace().map(str::to_string).collect::<Vec<_>>())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gltf_buffers_and_images_but_not_inline_data() {
        let json = br#"{"buffers": [{"uri": "mesh%20one.bin"}, {"uri": "data:application/octet-stream;base64,AAAA"}],
                        "images": [{"uri": "tex/albedo.png"}, {"bufferView": 0}]}"#;
        assert_eq!(gltf_uris(json), vec!["mesh one.bin".to_string(), "tex/albedo.png".to_string()]);
        assert!(gltf_uris(b"not json").is_empty());
    }

    #[test]
    fn glb_json_chunk() {
        let json = br#"{"buffers":[{"uri":"x.bin"}]}"#;
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend((20 + json.len() as u32).to_le_bytes());
        glb.extend((json.len() as u32).to_le_bytes());
        glb.extend(0x4E4F_534Au32.to_le_bytes());
        glb.extend(json);
        assert_eq!(glb_json(&glb).map(gltf_uris), Some(vec!["x.bin".to_string()]));
        assert_eq!(glb_json(&glb[..30]), None, "a truncated chunk is not read past the end");
        assert_eq!(glb_json(b"glTF"), None);
    }

    #[test]
    fn obj_material_libraries_and_paths_beside_the_scene() {
        let obj = "# mtllib commented.mtl\nmtllib a.mtl b.mtl\nmtllibx no.mtl\nv 0 0 0\n  mtllib c.mtl\n";
        assert_eq!(obj_material_libraries(obj), vec!["a.mtl", "b.mtl", "c.mtl"]);
        let dir = std::env::temp_dir().join(format!("relume-scene-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("s.gltf"), br#"{"buffers": [{"uri": "s.bin"}]}"#).unwrap();
        assert_eq!(referenced_files(&dir.join("s.gltf")), vec![dir.join("s.bin")]);
        assert!(referenced_files(&dir.join("missing.gltf")).is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn percent_escapes() {
        assert_eq!(percent_decode("a%2Fb%zz%4"), "a/b%zz%4");
    }
}
