//! Opening a glTF and the files it refers to (glTF 2.0 §3.6 "Buffers and Buffer Views", §3.8.3
//! "Images"; §4 for `.glb`), in place of `gltf::import`, so that each failure names the file
//! it concerns — a missing `.bin` is reported as that file, with the `.gltf` that refers to
//! it — and so that nothing the document says can make the import panic: `gltf` unwraps a
//! percent-decoded URI, an image's `uri` or `mimeType`, and slices a buffer by an unchecked
//! buffer view, which are checked here first. Buffers and images are read as `gltf::import`
//! reads them (each buffer padded to a multiple of 4 bytes, every image decoded up front).

use crate::FormatError;
use std::path::{Path, PathBuf};

/// The PNG signature (PNG specification §5.2).
const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";
/// The JPEG start-of-image marker and the first byte of the next marker.
const JPEG_SIGNATURE: &[u8] = b"\xff\xd8\xff";

pub(super) struct Imported {
    pub document: gltf::Document,
    pub buffers: Vec<gltf::buffer::Data>,
    pub images: Vec<gltf::image::Data>,
}

/// Reads the document at `path`, every buffer and every image.
pub(super) fn import(path: &Path) -> crate::Result<Imported> {
    let bytes = std::fs::read(path).map_err(|e| FormatError::io(path, e))?;
    if bytes.is_empty() {
        return Err(FormatError::invalid(path, "empty file (expected a glTF 2.0 JSON document or a .glb)"));
    }
    // A .glb whose header length is shorter than the header itself makes `gltf` subtract
    // past zero (glTF 2.0 §4.4.2: the length is that of the whole file).
    if let Some(length) = bytes.strip_prefix(b"glTF").and_then(|rest| rest.get(4..8)) {
        let length = u32::from_le_bytes(length.try_into().expect("4 bytes"));
        if length < 12 {
            return Err(FormatError::invalid(
                path,
                format!("glTF: the .glb header says the file is {length} bytes, less than the 12-byte header"),
            ));
        }
        if length as usize > bytes.len() {
            return Err(FormatError::truncated(
                path,
                format!("the .glb header says the file is {length} bytes, but it is {} bytes", bytes.len()),
            ));
        }
    }
    let gltf_error = |e: gltf::Error| match e {
        gltf::Error::Deserialize(json) => FormatError::invalid(path, format!("glTF: not valid glTF JSON ({json})")),
        gltf::Error::Io(io) => FormatError::io(path, io),
        e => FormatError::invalid(path, format!("glTF: {e}")),
    };
    // `gltf`'s validation indexes the accessors by a POSITION attribute unchecked: check that
    // on the unvalidated document first, then parse again with validation.
    let unvalidated = gltf::Gltf::from_slice_without_validation(&bytes).map_err(gltf_error)?;
    let json = unvalidated.document.as_json();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive.attributes.get(&gltf::json::validation::Checked::Valid(gltf::Semantic::Positions));
            if let Some(index) = position.filter(|i| i.value() >= json.accessors.len()) {
                return Err(FormatError::invalid(
                    path,
                    format!(
                        "glTF: mesh {m} primitive {p}: POSITION is accessor {}, but there are {} accessors",
                        index.value(),
                        json.accessors.len()
                    ),
                ));
            }
        }
    }
    drop(unvalidated);
    let gltf::Gltf { document, mut blob } = gltf::Gltf::from_slice(&bytes).map_err(gltf_error)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut buffers = Vec::with_capacity(document.buffers().len());
    for buffer in document.buffers() {
        let what = format!("buffer {}", buffer.index());
        let (mut data, file) = match buffer.source() {
            gltf::buffer::Source::Bin => {
                let data = blob.take().ok_or_else(|| {
                    FormatError::invalid(
                        path,
                        format!("{what} is the binary chunk of a .glb, which this file does not have"),
                    )
                })?;
                (data, None)
            }
            gltf::buffer::Source::Uri(uri) => match read_uri(path, base, uri, &what)? {
                Resource::Bytes(data, file) => (data, file),
                Resource::DataUri => {
                    let data = gltf::buffer::Data::from_source(buffer.source(), None)
                        .map_err(|e| FormatError::invalid(path, format!("{what}: data URI: {e}")))?;
                    (data.0, None)
                }
            },
        };
        if data.len() < buffer.length() {
            let (name, says) = match &file {
                Some(file) => (file.clone(), format!("is {what} of {}, whose byteLength is", path.display())),
                None => (path.to_path_buf(), format!("{what} holds {} bytes, its byteLength says", data.len())),
            };
            let size = if file.is_some() { format!(" but is only {} bytes", data.len()) } else { String::new() };
            return Err(FormatError::truncated(name, format!("{says} {}{size}", buffer.length())));
        }
        while !data.len().is_multiple_of(4) {
            data.push(0);
        }
        buffers.push(gltf::buffer::Data(data));
    }
    let images = document
        .images()
        .map(|image| import_image(path, base, &document, &image, &buffers))
        .collect::<crate::Result<Vec<_>>>()?;
    Ok(Imported { document, buffers, images })
}

/// What a URI resolved to.
enum Resource {
    /// A file's bytes, and the file.
    Bytes(Vec<u8>, Option<PathBuf>),
    /// A `data:` URI (decoded by `gltf`).
    DataUri,
}

/// Reads the file a URI names (relative to the glTF, or `file:`); `what` is the object that
/// refers to it (`buffer 0`, `image 2`).
fn read_uri(gltf_path: &Path, base: &Path, uri: &str, what: &str) -> crate::Result<Resource> {
    if uri.starts_with("data:") {
        return Ok(Resource::DataUri);
    }
    // As `gltf` resolves them: a `file:` path as it is, anything else relative to the glTF.
    let file = if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        PathBuf::from(rest)
    } else if uri.contains(':') {
        return Err(FormatError::invalid(
            gltf_path,
            format!("{what}: URI {uri:?} is not supported (only relative paths, file: and data: URIs are)"),
        ));
    } else {
        let decoded = percent_decode(uri).ok_or_else(|| {
            FormatError::invalid(gltf_path, format!("{what}: URI {uri:?} does not percent-decode to UTF-8"))
        })?;
        base.join(decoded)
    };
    let bytes = std::fs::read(&file).map_err(|e| {
        FormatError::invalid(&file, format!("cannot be read ({e}); {} refers to it as {what}", gltf_path.display()))
    })?;
    Ok(Resource::Bytes(bytes, Some(file)))
}

/// RFC 3986 percent-decoding as `gltf` does it (`%` and two hex digits is a byte, anything
/// else stays as it is), `None` unless the result is UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out).ok()
}

/// The image format a glTF image declares (its `mimeType`, else its file extension).
fn declared_format(mime_type: Option<&str>, uri: Option<&str>) -> Option<&'static str> {
    match mime_type {
        Some("image/png") => Some("PNG"),
        Some("image/jpeg") => Some("JPEG"),
        Some(_) => None,
        None => match uri?.rsplit('.').next()?.to_ascii_lowercase().as_str() {
            "png" => Some("PNG"),
            "jpg" | "jpeg" => Some("JPEG"),
            _ => None,
        },
    }
}

/// Checks what `gltf` would unwrap or slice unchecked, then decodes the image with `gltf`
/// (which converts it to its pixel formats).
fn import_image(
    gltf_path: &Path,
    base: &Path,
    document: &gltf::Document,
    image: &gltf::Image<'_>,
    buffers: &[gltf::buffer::Data],
) -> crate::Result<gltf::image::Data> {
    let index = image.index();
    let what = format!("image {index}");
    let json = &document.as_json().images[index];
    let mime_type = json.mime_type.as_ref().map(|m| m.0.as_str());
    // The encoded bytes, where they come from (for errors), and the file when it is one.
    let (encoded, name): (Option<Vec<u8>>, PathBuf) = match (&json.buffer_view, &json.uri) {
        (Some(view), None) => {
            if mime_type.is_none() {
                return Err(FormatError::invalid(gltf_path, format!("{what}: a bufferView image needs a mimeType")));
            }
            let view = document.views().nth(view.value()).ok_or_else(|| {
                FormatError::invalid(gltf_path, format!("{what}: buffer view {} does not exist", view.value()))
            })?;
            let buffer = &buffers[view.buffer().index()];
            let range = view.offset().checked_add(view.length()).filter(|&end| end <= buffer.len());
            let Some(end) = range else {
                return Err(FormatError::invalid(
                    gltf_path,
                    format!(
                        "{what}: buffer view {} spans bytes {}..{} of buffer {}, but the buffer is {} bytes",
                        view.index(),
                        view.offset(),
                        view.offset() as u128 + view.length() as u128,
                        view.buffer().index(),
                        buffer.len()
                    ),
                ));
            };
            (Some(buffer[view.offset()..end].to_vec()), gltf_path.to_path_buf())
        }
        (None, Some(uri)) => match read_uri(gltf_path, base, uri, &what)? {
            Resource::Bytes(bytes, file) => (Some(bytes), file.unwrap_or_else(|| gltf_path.to_path_buf())),
            Resource::DataUri => (None, gltf_path.to_path_buf()),
        },
        (Some(_), Some(_)) => {
            return Err(FormatError::invalid(gltf_path, format!("{what} has both a uri and a bufferView")));
        }
        (None, None) => {
            return Err(FormatError::invalid(gltf_path, format!("{what} has neither a uri nor a bufferView")))
        }
    };
    let is_file = name != gltf_path;
    let of = if is_file { format!("; it is {what} of {}", gltf_path.display()) } else { String::new() };
    let label = if is_file { String::new() } else { format!("{what}: ") };
    let format = declared_format(mime_type, json.uri.as_deref());
    if let Some(bytes) = &encoded {
        if bytes.is_empty() {
            return Err(FormatError::invalid(&name, format!("{label}empty file{of}")));
        }
        let signature = match format {
            Some("PNG") => Some(PNG_SIGNATURE),
            Some("JPEG") => Some(JPEG_SIGNATURE),
            _ => None,
        };
        if let (Some(format), Some(signature)) = (format, signature) {
            if !bytes.starts_with(signature) {
                let start = &bytes[..bytes.len().min(8)];
                return Err(FormatError::invalid(
                    &name,
                    format!("{label}not a {format} file (it starts with {start:02x?}){of}"),
                ));
            }
        }
    }
    gltf::image::Data::from_source(image.source(), Some(base), buffers).map_err(|e| {
        let kind = format.map(|f| format!("damaged {f} image")).unwrap_or_else(|| "unreadable image".into());
        FormatError::invalid(&name, format!("{label}{kind} ({e}){of}"))
    })
}

#[cfg(test)]
mod tests {
    use super::percent_decode;
    use crate::scene::Scene;

    /// A textured triangle: 3 positions, 3 UVs (60 bytes of `scene.bin`) and `tex.png`.
    fn quad(byte_length: usize) -> String {
        format!(
            r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "material": 0}}]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
  "textures": [{{"source": 0}}], "images": [{{"uri": "tex.png"}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
  "buffers": [{{"byteLength": {byte_length}, "uri": "scene.bin"}}]}}"#
        )
    }

    fn bin() -> Vec<u8> {
        let v = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0f32];
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    fn png() -> Vec<u8> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.png");
        let mut image = crate::image::RgbImage::new(2, 2);
        image.pixels = vec![[0.5; 3]; 4];
        crate::image::write_png(&path, &image, 0.0).unwrap();
        std::fs::read(path).unwrap()
    }

    /// Writes the glTF (and the files given) into a fresh directory and loads it.
    fn load(gltf: &str, files: &[(&str, Vec<u8>)]) -> (tempfile::TempDir, crate::Result<Scene>) {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("scene.gltf"), gltf).unwrap();
        for (name, bytes) in files {
            std::fs::write(dir.path().join(name), bytes).unwrap();
        }
        let scene = Scene::load(&dir.path().join("scene.gltf"));
        (dir, scene)
    }

    fn message(gltf: &str, files: &[(&str, Vec<u8>)]) -> (String, String) {
        let (dir, scene) = load(gltf, files);
        let Err(e) = scene else { panic!("must fail") };
        let e = e.to_string();
        (dir.path().display().to_string(), e)
    }

    #[test]
    fn the_quad_loads() {
        let (_dir, scene) = load(&quad(60), &[("scene.bin", bin()), ("tex.png", png())]);
        assert_eq!(scene.unwrap().positions.len(), 3);
    }

    /// Issue 11 class 8: the missing `.bin` is named, with the glTF that refers to it.
    #[test]
    fn a_missing_bin_is_named_with_the_gltf_that_refers_to_it() {
        let (dir, e) = message(&quad(60), &[("tex.png", png())]);
        assert!(e.starts_with(&format!("{dir}/scene.bin: cannot be read (No such file or directory")), "{e}");
        assert!(e.ends_with(&format!("{dir}/scene.gltf refers to it as buffer 0")), "{e}");
    }

    #[test]
    fn a_bin_shorter_than_its_byte_length_says_both_sizes() {
        let (dir, e) = message(&quad(60), &[("scene.bin", bin()[..20].to_vec()), ("tex.png", png())]);
        assert_eq!(e, format!("{dir}/scene.bin: truncated: is buffer 0 of {dir}/scene.gltf, whose byteLength is 60 but is only 20 bytes"));
    }

    /// Issue 11 class 8: a buffer too short for an accessor said "no POSITION".
    #[test]
    fn a_buffer_too_short_for_an_accessor_says_how_many_bytes_it_needs() {
        let gltf = quad(60).replace(r#"{"buffer": 0, "byteLength": 36}"#, r#"{"buffer": 0, "byteLength": 20}"#);
        let (dir, e) = message(&gltf, &[("scene.bin", bin()), ("tex.png", png())]);
        assert_eq!(
            e,
            format!(
                "{dir}/scene.gltf: node 0 primitive 0: POSITION (accessor 0) needs 36 bytes of buffer view 0 \
                 (3 elements of 12 bytes from byte 0), but the view is 20 bytes"
            )
        );
        let (dir, e) = message(&quad(20), &[("scene.bin", bin()[..20].to_vec()), ("tex.png", png())]);
        assert_eq!(
            e,
            format!(
                "{dir}/scene.gltf: node 0 primitive 0: POSITION (accessor 0) needs 36 bytes of buffer 0 \
                 (scene.bin), but the buffer is 20 bytes"
            )
        );
        // A NORMAL accessor too short was silently dropped before; now it is an error too.
        let gltf = quad(60).replace(r#""TEXCOORD_0": 1"#, r#""TEXCOORD_0": 1, "NORMAL": 2"#).replace(
            r#"{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}"#,
            r#"{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}, {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}"#,
        );
        let (_dir, e) = message(&gltf, &[("scene.bin", bin()), ("tex.png", png())]);
        assert!(e.contains("NORMAL (accessor 2) needs 36 bytes of buffer view 1"), "{e}");
    }

    /// Issue 11 class 8, for the PNG textures a glTF refers to.
    #[test]
    fn empty_garbage_and_damaged_textures_name_the_image_file() {
        let (dir, e) = message(&quad(60), &[("scene.bin", bin()), ("tex.png", Vec::new())]);
        assert_eq!(e, format!("{dir}/tex.png: empty file; it is image 0 of {dir}/scene.gltf"));
        let (dir, e) = message(&quad(60), &[("scene.bin", bin()), ("tex.png", b"GIF89a....".to_vec())]);
        assert!(e.starts_with(&format!("{dir}/tex.png: not a PNG file (it starts with [47, 49, 46")), "{e}");
        let mut cut = png();
        cut.truncate(40);
        let (dir, e) = message(&quad(60), &[("scene.bin", bin()), ("tex.png", cut)]);
        assert!(e.starts_with(&format!("{dir}/tex.png: damaged PNG image (")), "{e}");
        assert!(e.ends_with(&format!("; it is image 0 of {dir}/scene.gltf")), "{e}");
        let (dir, e) = message(&quad(60), &[("scene.bin", bin())]);
        assert!(e.starts_with(&format!("{dir}/tex.png: cannot be read (")) && e.contains("as image 0"), "{e}");
    }

    #[test]
    fn percent_decoding_matches_gltf_and_refuses_what_gltf_would_unwrap() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("100%.bin").as_deref(), Some("100%.bin"));
        assert_eq!(percent_decode("%4").as_deref(), Some("%4"));
        assert_eq!(percent_decode("%zz%41").as_deref(), Some("%zzA"));
        assert_eq!(percent_decode("%C3%A9.png").as_deref(), Some("é.png"));
        assert_eq!(percent_decode("%FF.bin"), None);
    }
}
