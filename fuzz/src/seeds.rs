//! Seed corpora: small valid files of every format, made by relume's own writers where it has
//! one (so the seeds follow the formats as they change) and written out by hand where it has
//! none (glTF, OBJ, LIGHTS.json, Radiance `.hdr`).

use formats::image::RgbImage;
use formats::npy::{encode_array, NpyArray};
use formats::npz::CsrMatrix;
use std::borrow::Cow;
use std::io::Write;
use std::path::Path;

/// Runs a writer that takes a path, returning the bytes it wrote.
fn written(scratch: &Path, name: &str, write: impl FnOnce(&Path) -> formats::Result<()>) -> Vec<u8> {
    let path = scratch.join(name);
    write(&path).unwrap_or_else(|e| panic!("seed {name}: {e}"));
    let bytes = std::fs::read(&path).expect("seed file");
    std::fs::remove_file(&path).expect("seed file");
    bytes
}

fn ramp(n: usize) -> Vec<f32> {
    (0..n).map(|i| (i as f32 * 0.37).sin().abs() + 0.1).collect()
}

pub fn npy() -> Vec<Vec<u8>> {
    vec![
        encode_array(&NpyArray { shape: vec![3, 4], data: ramp(12) }),
        encode_array(&NpyArray { shape: vec![0, 5], data: Vec::<f32>::new() }),
        encode_array(&NpyArray { shape: vec![1, 1], data: vec![2.5f32] }),
        encode_array(&NpyArray { shape: vec![5], data: vec![1i64, -2, 3, 4, 5] }),
        encode_array(&NpyArray { shape: vec![], data: vec![7u8] }),
        encode_array(&NpyArray { shape: vec![2, 2], data: vec![1.0f64, 2.0, 3.0, 4.0] }),
    ]
}

/// [[1, 0, 2], [0, 0, 0], [0, 3, 0], [4, 5, 6]]
fn csr_example() -> CsrMatrix {
    CsrMatrix {
        rows: 4,
        cols: 3,
        indptr: vec![0, 2, 2, 3, 6],
        indices: vec![0, 2, 1, 0, 1, 2],
        data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
    }
}

/// Re-packs archive members uncompressed (what `numpy.savez` writes), so that byte-level
/// mutations of the archive reach the `.npy` members instead of breaking the deflate stream.
pub fn stored_zip(members: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in members {
        zip.start_file(name.as_str(), options).expect("zip member");
        zip.write_all(bytes).expect("zip member");
    }
    zip.finish().expect("zip").into_inner()
}

/// The members of an archive, or `None` if it is not a readable zip.
pub fn zip_members(bytes: &[u8]) -> Option<Vec<(String, Vec<u8>)>> {
    use std::io::Read;
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).ok()?;
    let mut members = Vec::new();
    for i in 0..archive.len() {
        let mut file = archive.by_index(i).ok()?;
        let mut data = Vec::new();
        (&mut file).take(crate::mutate::MAX_INPUT_BYTES as u64).read_to_end(&mut data).ok()?;
        members.push((file.name().to_string(), data));
    }
    Some(members)
}

/// Each archive as written (deflated) and re-packed stored.
fn with_stored(archives: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
    let stored: Vec<Vec<u8>> = archives.iter().filter_map(|a| zip_members(a)).map(|m| stored_zip(&m)).collect();
    archives.into_iter().chain(stored).collect()
}

pub fn csr(scratch: &Path) -> Vec<Vec<u8>> {
    let empty = CsrMatrix { rows: 0, cols: 2, indptr: vec![0], indices: vec![], data: vec![] };
    with_stored(vec![
        written(scratch, "m.npz", |p| formats::npz::write_csr(p, &csr_example())),
        written(scratch, "e.npz", |p| formats::npz::write_csr(p, &empty)),
    ])
}

pub fn pca(scratch: &Path) -> Vec<Vec<u8>> {
    use formats::schema::pca::{Mode, PcaArchive};
    let archive = |mode, clusters: usize, labels: Vec<u32>, ranks: Vec<usize>| {
        let (rows, cols, max_rank) = (labels.len(), 3, 2);
        PcaArchive {
            mode,
            channels: 1,
            rows,
            cols,
            clusters,
            max_rank,
            labels: labels.into(),
            ranks: ranks.into(),
            means: ramp(clusters * cols).into(),
            bases: ramp(clusters * max_rank * cols).into(),
            coefficients: ramp(rows * max_rank).into(),
        }
    };
    with_stored(vec![
        written(scratch, "cpca.npz", |p| archive(Mode::Cpca, 2, vec![0, 1, 1, 0], vec![2, 1]).write(p)),
        written(scratch, "svd.npz", |p| archive(Mode::Svd, 1, vec![0, 0, 0], vec![2]).write(p)),
    ])
}

pub fn dtit(scratch: &Path) -> Vec<Vec<u8>> {
    use formats::schema::dtit::{DtitArchive, ViewShape};
    let n = 4;
    let f = CsrMatrix { rows: 2, cols: n, indptr: vec![0, 2, 3], indices: vec![0, 3, 1], data: vec![0.5, 0.25, 1.0] };
    let k = CsrMatrix { rows: n, cols: n, indptr: vec![0, 1, 1, 2, 2], indices: vec![2, 0], data: vec![0.1, 0.2] };
    let archive = |bounce: Option<&CsrMatrix>| DtitArchive {
        final_gather: Cow::Owned(f.clone()),
        bounce: bounce.map(|k| Cow::Owned(k.clone())),
        bounces: if bounce.is_some() { 2 } else { 1 },
        scene_hash: "0123abcd".into(),
        view: ViewShape { width: 2, height: 1, samples_per_pixel: 1 },
        view_triangle: vec![0, -1].into(),
        view_barycentric: vec![[0.25, 0.25], [0.0, 0.0]].into(),
        pixel_albedo: vec![[0.5; 3], [0.0; 3]].into(),
        gather_triangle: vec![0, 1, 0, 1].into(),
        gather_barycentric: vec![[0.1, 0.2]; 4].into(),
        gather_position: vec![[0.0, 1.0, 2.0]; 4].into(),
        gather_normal: vec![[0.0, 1.0, 0.0]; 4].into(),
        gather_albedo: vec![[0.7; 3]; 4].into(),
        gather_area: 0.25,
        gather_footprint: None,
    };
    with_stored(vec![
        written(scratch, "d1.npz", |p| archive(None).write(p)),
        written(scratch, "d2.npz", |p| archive(Some(&k)).write(p)),
    ])
}

pub fn sidecar() -> Vec<Vec<u8>> {
    let one = r#"{
  "kind": "transport",
  "basis": {"kind": "cube", "resolution": 8},
  "rows": {"kind": "pixels", "width": 4, "height": 3, "camera": 0, "pixel_samples": 1},
  "channels": 3,
  "albedo_applied": true,
  "scene": {"path": "/scenes/a.gltf", "content_hash": "abc123"},
  "shape": [36, 384],
  "parameters": {"samples": 256, "seed": 0},
  "statistics": {"rays": 1000, "seconds": 0.5},
  "command": ["raytrace-transport", "a.gltf"],
  "created_by": "raytrace-transport 0.1.0"
}
"#;
    let two = r#"{"kind": "wavelet-transport", "basis": {"kind": "haar", "resolution": 16},
 "rows": {"kind": "vertices", "count": 24}, "channels": 1, "albedo_applied": false, "scene": null,
 "shape": [24, 1536], "command": [], "created_by": "wavelet-encode 0.1.0"}"#;
    let three = r#"{"kind": "lighting", "basis": {"kind": "sh", "order": 5}, "rows": {"kind": "gather_samples", "count": 16},
 "channels": 3, "albedo_applied": false, "scene": null, "shape": null, "command": ["x"], "created_by": ""}"#;
    [one, two, three].map(|s| s.as_bytes().to_vec()).to_vec()
}

pub fn lights() -> Vec<Vec<u8>> {
    [
        r#"[{"type": "point", "position": [1, 2, 3], "intensity": 5, "color": [1, 0.5, 0.25]}]"#,
        r#"[[{"type": "spot", "position": [0, 1, 0], "direction": [0, -2, 0], "color": [1, 0.5, 0],
  "intensity": 3, "innerConeAngle": 0.1, "outerConeAngle": 0.5, "name": "a", "range": 4}],
 [{"type": "spot", "position": [0, 1, 0], "direction": [1, 0, 0],
  "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.3}}],
 []]"#,
    ]
    .map(|s| s.as_bytes().to_vec())
    .to_vec()
}

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The binary buffer of the glTF seeds: a unit quad (4 positions, 4 normals, 4 UVs, 6 u16
/// indices), 200 bytes.
pub fn gltf_bin() -> Vec<u8> {
    let positions = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0f32];
    let normals = [0.0, 0.0, 1.0f32].repeat(4);
    let uvs = [0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0f32];
    let indices: Vec<u8> = [0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes()).collect();
    [f32_bytes(&positions), f32_bytes(&normals), f32_bytes(&uvs), indices, vec![0; 4]].concat()
}

/// A glTF document over [`gltf_bin`] (`buffer` is the buffer object's JSON): two nodes (one
/// mirrored child), a textured material, a camera and two lights.
fn gltf_json(buffer: &str, image: &str) -> String {
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "extensionsUsed": ["KHR_lights_punctual"],
  "extensions": {{"KHR_lights_punctual": {{"lights": [
    {{"type": "point", "color": [1, 0.9, 0.8], "intensity": 20}},
    {{"type": "spot", "intensity": 5, "spot": {{"innerConeAngle": 0.1, "outerConeAngle": 0.6}}}}]}}}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 2]}}],
  "nodes": [
    {{"name": "quad", "mesh": 0, "translation": [0, 0, -1], "children": [1]}},
    {{"mesh": 0, "scale": [-1, 1, 1], "rotation": [0, 0.7071068, 0, 0.7071068]}},
    {{"camera": 0, "translation": [0, 0.5, 3], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}, "children": [3]}},
    {{"translation": [0, 2, 0], "extensions": {{"KHR_lights_punctual": {{"light": 1}}}}}}
  ],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "znear": 0.01, "aspectRatio": 1.5}}}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}, "indices": 3, "material": 0}}]}}],
  "materials": [{{"name": "m", "pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 1.0, 1.0],
    "baseColorTexture": {{"index": 0}}, "roughnessFactor": 0.5, "metallicFactor": 0.0}}}}],
  "textures": [{{"source": 0, "sampler": 0}}],
  "samplers": [{{"wrapS": 33648, "wrapT": 33071}}],
  "images": [{image}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"}},
    {{"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 96, "byteLength": 32}}, {{"buffer": 0, "byteOffset": 128, "byteLength": 12}}
  ],
  "buffers": [{buffer}]
}}
"#
    )
}

/// A glTF that refers to `scene.bin` and `tex.png` beside it.
pub fn gltf_text() -> Vec<u8> {
    gltf_json(r#"{"byteLength": 144, "uri": "scene.bin"}"#, r#"{"uri": "tex.png"}"#).into_bytes()
}

/// The same scene without a texture (the material's factor only), and untransformed.
pub fn gltf_plain() -> Vec<u8> {
    let text = String::from_utf8(gltf_text()).unwrap();
    text.replace(r#""baseColorTexture": {"index": 0}, "#, "").into_bytes()
}

/// A 2×2 RGB PNG texture.
pub fn png(scratch: &Path) -> Vec<Vec<u8>> {
    let mut image = RgbImage::new(2, 2);
    image.pixels = vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.5, 0.5, 0.5]];
    let mut wide = RgbImage::new(5, 3);
    wide.pixels = ramp(15).iter().map(|&v| [v.min(1.0), 0.5, 1.0 - v.min(1.0)]).collect();
    vec![
        written(scratch, "t.png", |p| formats::image::write_png(p, &image, 0.0)),
        written(scratch, "w.png", |p| formats::image::write_png(p, &wide, 0.0)),
    ]
}

/// A binary glTF: the document with its buffer in the BIN chunk and the texture in a buffer
/// view (glTF 2.0 §4.4 "GLB File Format Specification").
pub fn glb(scratch: &Path) -> Vec<Vec<u8>> {
    let texture = png(scratch).remove(0);
    let mut bin = gltf_bin();
    bin.truncate(144);
    let image_offset = bin.len();
    bin.extend_from_slice(&texture);
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let json = gltf_json(&format!(r#"{{"byteLength": {}}}"#, bin.len()), r#"{"bufferView": 4, "mimeType": "image/png"}"#)
        .replace(
            r#"{"buffer": 0, "byteOffset": 128, "byteLength": 12}"#,
            &format!(
                r#"{{"buffer": 0, "byteOffset": 128, "byteLength": 12}}, {{"buffer": 0, "byteOffset": {image_offset}, "byteLength": {}}}"#,
                texture.len()
            ),
        );
    let mut json = json.into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    vec![out]
}

pub fn obj() -> Vec<Vec<u8>> {
    [
        "mtllib scene.mtl\no quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nusemtl red\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n",
        "o fan\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3 4 5\no other\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf -3 -2 -1\n",
    ]
    .map(|s| s.as_bytes().to_vec())
    .to_vec()
}

pub fn mtl() -> Vec<Vec<u8>> {
    vec![b"newmtl red\nKd 0.8 0.1 0.1\nNs 10\nnewmtl blue\nKd 0.1 0.1 0.8\n".to_vec()]
}

// ---------------------------------------------------------------------------------------------
// Images
// ---------------------------------------------------------------------------------------------

/// Lat-long (8×4) and cube-map (4×24) EXRs in several compressions, one with alpha, one with a
/// luminance channel only.
pub fn exr() -> Vec<Vec<u8>> {
    use exr::prelude::*;
    let encode = |width: usize, height: usize, encoding: Encoding, alpha: bool| {
        let value = move |x: usize, y: usize, c: usize| ((x * 7 + y * 3 + c) % 11) as f32 * 0.1;
        let mut bytes = Vec::new();
        let cursor = std::io::Cursor::new(&mut bytes);
        if alpha {
            let channels = SpecificChannels::rgba(|p: Vec2<usize>| {
                (value(p.x(), p.y(), 0), value(p.x(), p.y(), 1), f16::from_f32(value(p.x(), p.y(), 2)), 1.0f32)
            });
            Image::from_encoded_channels((width, height), encoding, channels).write().to_buffered(cursor)
        } else {
            let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
                (value(p.x(), p.y(), 0), value(p.x(), p.y(), 1), value(p.x(), p.y(), 2))
            });
            Image::from_encoded_channels((width, height), encoding, channels).write().to_buffered(cursor)
        }
        .expect("seed EXR");
        bytes
    };
    let scan = |compression| Encoding { compression, blocks: Blocks::ScanLines, line_order: LineOrder::Increasing };
    let luminance = {
        let mut bytes = Vec::new();
        let channel = AnyChannel::new("Y", FlatSamples::F32(ramp(32)));
        Image::from_channels((8, 4), AnyChannels::sort(SmallVec::from_vec(vec![channel])))
            .write()
            .to_buffered(std::io::Cursor::new(&mut bytes))
            .expect("seed EXR");
        bytes
    };
    vec![
        encode(8, 4, scan(Compression::Uncompressed), false),
        encode(8, 4, scan(Compression::RLE), false),
        encode(8, 4, scan(Compression::ZIP1), true),
        encode(4, 24, Encoding::SMALL_LOSSLESS, false),
        encode(8, 4, scan(Compression::PIZ), false),
        encode(8, 4, scan(Compression::PXR24), false),
        encode(8, 4, scan(Compression::B44), true),
        encode(
            4,
            24,
            Encoding {
                compression: Compression::RLE,
                blocks: Blocks::Tiles(Vec2(4, 4)),
                line_order: LineOrder::Increasing,
            },
            false,
        ),
        luminance,
    ]
}

/// A Radiance RGBE lat-long map (8×4).
pub fn hdr() -> Vec<Vec<u8>> {
    let pixels: Vec<image::Rgb<f32>> = ramp(32).iter().map(|&v| image::Rgb([v, v * 0.5, 2.0 * v])).collect();
    let mut bytes = Vec::new();
    image::codecs::hdr::HdrEncoder::new(&mut bytes).encode(&pixels, 8, 4).expect("seed HDR");
    vec![bytes]
}
