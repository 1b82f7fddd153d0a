//! Per-vertex SH transfer for engines: a glTF 2.0 file whose mesh carries each vertex's
//! transfer vector as application-specific vertex attributes `_PRT_SH_0`, `_PRT_SH_1`, … (glTF
//! 2.0 §3.7.2.1: attribute names starting with `_` are the application's; each is a float VEC4
//! accessor), beside `POSITION`, `NORMAL` and `COLOR_0` (the albedo), with the scene camera as
//! a camera node. One self-contained `.gltf` (the buffer embedded as a base64 data URI), so
//! that three.js's GLTFLoader, Bevy and relume-view load it as it is; `docs/engines.md` says
//! how a shader uses the attributes.
//!
//! Packing: a vertex's transfer is `channels × n²` floats (n² SH coefficients, `channels` 1 or
//! 3); float `f = c·n² + j` (channel c, SH index j = l² + l + m of [`crate::sh`]) is component
//! `f mod 4` of `_PRT_SH_{f div 4}`, the last attribute padded with zeros. The outgoing
//! radiance of channel c is Σ_j T[c·n² + j] · L_c[j] (with one channel, T[j] for every c),
//! times `COLOR_0` unless `albedo_applied`. The mesh's `extras.relume_prt` records n, the
//! channels, the attribute count and `albedo_applied`.

use crate::scene::Camera;
use crate::{FormatError, Result};
use glam::Vec3;
use serde_json::{json, Value};
use std::path::Path;

/// What the export needs of a vertex-row SH model and its scene.
pub struct PrtMesh<'a> {
    pub positions: &'a [Vec3],
    pub normals: &'a [Vec3],
    pub albedo: &'a [[f32; 3]],
    pub triangles: &'a [[u32; 3]],
    pub camera: Option<&'a Camera>,
    /// SH order n (n² coefficients).
    pub order: usize,
    /// 1 (grey transfer) or 3 (RGB).
    pub channels: usize,
    /// `vertices × channels × n²` floats, vertex by vertex, channel-major within a vertex.
    pub transfer: &'a [f32],
    /// Whether the transfer already includes the albedo.
    pub albedo_applied: bool,
}

/// The attribute names of a transfer of `floats` floats per vertex.
pub fn prt_attribute_names(floats: usize) -> Vec<String> {
    (0..floats.div_ceil(4)).map(|k| format!("_PRT_SH_{k}")).collect()
}

/// The glTF JSON text of `mesh`, its buffer embedded.
pub fn prt_gltf(mesh: &PrtMesh<'_>) -> Result<String> {
    let vertices = mesh.positions.len();
    let floats = mesh.channels * mesh.order * mesh.order;
    let bad = |why: String| Err(FormatError::Parameter(format!("glTF export: {why}")));
    if mesh.channels != 1 && mesh.channels != 3 {
        return bad(format!("{} channels (1 or 3)", mesh.channels));
    }
    if mesh.normals.len() != vertices || mesh.albedo.len() != vertices || mesh.transfer.len() != vertices * floats {
        return bad(format!(
            "{vertices} positions but {} normals, {} albedos and {} transfer floats ({floats} per vertex)",
            mesh.normals.len(),
            mesh.albedo.len(),
            mesh.transfer.len()
        ));
    }
    if let Some(t) = mesh.triangles.iter().flatten().find(|&&i| i as usize >= vertices) {
        return bad(format!("triangle index {t} of {vertices} vertices"));
    }
    let mut buffer = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    // Each accessor its own tightly packed view (4-byte aligned: every element is 4 bytes).
    let mut push = |bytes: Vec<u8>, target: u32, accessor: Value| -> usize {
        views.push(json!({"buffer": 0, "byteOffset": buffer.len(), "byteLength": bytes.len(), "target": target}));
        buffer.extend_from_slice(&bytes);
        let mut accessor = accessor;
        accessor["bufferView"] = json!(views.len() - 1);
        accessors.push(accessor);
        accessors.len() - 1
    };
    const FLOAT: u32 = 5126;
    const UNSIGNED_INT: u32 = 5125;
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    let f32_bytes = |values: &mut dyn Iterator<Item = f32>| values.flat_map(f32::to_le_bytes).collect::<Vec<u8>>();
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in mesh.positions {
        (min, max) = (min.min(*p), max.max(*p));
    }
    if vertices == 0 {
        (min, max) = (Vec3::ZERO, Vec3::ZERO);
    }
    let position = push(
        f32_bytes(&mut mesh.positions.iter().flat_map(|p| p.to_array())),
        ARRAY_BUFFER,
        json!({"componentType": FLOAT, "count": vertices, "type": "VEC3", "min": min.to_array(), "max": max.to_array()}),
    );
    let normal = push(
        f32_bytes(&mut mesh.normals.iter().flat_map(|n| n.normalize_or_zero().to_array())),
        ARRAY_BUFFER,
        json!({"componentType": FLOAT, "count": vertices, "type": "VEC3"}),
    );
    let color = push(
        f32_bytes(&mut mesh.albedo.iter().flatten().copied()),
        ARRAY_BUFFER,
        json!({"componentType": FLOAT, "count": vertices, "type": "VEC3"}),
    );
    let mut attributes = json!({"POSITION": position, "NORMAL": normal, "COLOR_0": color});
    let names = prt_attribute_names(floats);
    for (k, name) in names.iter().enumerate() {
        let values = (0..vertices).flat_map(|v| {
            let row = &mesh.transfer[v * floats..(v + 1) * floats];
            (4 * k..4 * k + 4).map(move |f| row.get(f).copied().unwrap_or(0.0))
        });
        attributes[name] = json!(push(
            f32_bytes(&mut values.into_iter()),
            ARRAY_BUFFER,
            json!({"componentType": FLOAT, "count": vertices, "type": "VEC4"}),
        ));
    }
    let indices = push(
        mesh.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()).collect(),
        ELEMENT_ARRAY_BUFFER,
        json!({"componentType": UNSIGNED_INT, "count": mesh.triangles.len() * 3, "type": "SCALAR"}),
    );
    let extras = json!({"relume_prt": {
        "basis": format!("sh:{}", mesh.order),
        "order": mesh.order,
        "coefficients": mesh.order * mesh.order,
        "channels": mesh.channels,
        "attributes": names.len(),
        "packing": "float f = c*n^2 + j is component f%4 of _PRT_SH_{f/4}",
        "albedo_applied": mesh.albedo_applied,
    }});
    let mut nodes = vec![json!({"mesh": 0, "name": "prt"})];
    let mut cameras = Vec::new();
    if let Some(camera) = mesh.camera {
        let mut perspective = json!({"yfov": camera.yfov, "znear": 0.01});
        if let Some(aspect) = camera.aspect_ratio {
            perspective["aspectRatio"] = json!(aspect);
        }
        cameras.push(json!({"type": "perspective", "perspective": perspective, "name": camera.name}));
        nodes.push(json!({"camera": 0, "matrix": camera.to_world.to_cols_array(), "name": camera.name}));
    }
    let mut gltf = json!({
        "asset": {"version": "2.0", "generator": "relume"},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": [{"name": "prt", "primitives": [{"attributes": attributes, "indices": indices, "mode": 4}], "extras": extras}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": buffer.len(), "uri": format!("data:application/octet-stream;base64,{}", base64(&buffer))}],
    });
    if !cameras.is_empty() {
        gltf["cameras"] = json!(cameras);
    }
    serde_json::to_string(&gltf).map_err(|e| FormatError::Parameter(format!("glTF export: {e}")))
}

/// Writes [`prt_gltf`] to `path` atomically.
pub fn write_prt_gltf(path: &Path, mesh: &PrtMesh<'_>) -> Result<()> {
    crate::atomic::write_atomic(path, prt_gltf(mesh)?.as_bytes())
}

/// Standard base64 with padding (RFC 4648 §4), for the data URI.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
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

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DMat4;

    /// Two triangles over four vertices (one off the plane), facing +z.
    const QUAD_POSITIONS: [Vec3; 4] = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.5)];
    const QUAD_NORMALS: [Vec3; 4] = [Vec3::Z; 4];
    const QUAD_TRIANGLES: [[u32; 3]; 2] = [[0, 1, 2], [1, 3, 2]];

    fn camera_at(position: glam::DVec3, yfov: f64, aspect_ratio: f64) -> Camera {
        Camera {
            name: "cam".into(),
            to_world: DMat4::from_translation(position),
            yfov,
            aspect_ratio: Some(aspect_ratio),
        }
    }

    #[test]
    fn base64_matches_rfc_4648_vectors() {
        for (text, encoded) in
            [("", ""), ("f", "Zg=="), ("fo", "Zm8="), ("foo", "Zm9v"), ("foob", "Zm9vYg=="), ("foobar", "Zm9vYmFy")]
        {
            assert_eq!(base64(text.as_bytes()), encoded);
        }
    }

    /// The `gltf` crate (an independent reader) loads the file, validates it, and reads back
    /// every attribute, the packing and the camera.
    #[test]
    fn the_gltf_crate_reads_back_the_transfer_attributes() {
        let albedo = [[0.5, 0.25, 1.0]; 4];
        let (order, channels) = (3, 3);
        let floats = channels * order * order;
        let transfer: Vec<f32> = (0..4 * floats).map(|i| i as f32 * 0.5 - 3.0).collect();
        let camera = camera_at(glam::DVec3::new(0.0, 1.0, 5.0), 0.7, 1.0);
        let mesh = PrtMesh {
            positions: &QUAD_POSITIONS,
            normals: &QUAD_NORMALS,
            albedo: &albedo,
            triangles: &QUAD_TRIANGLES,
            camera: Some(&camera),
            order,
            channels,
            transfer: &transfer,
            albedo_applied: false,
        };
        let text = prt_gltf(&mesh).unwrap();
        let (document, buffers, _) = gltf::import_slice(text.as_bytes()).unwrap();
        let primitive = document.meshes().next().unwrap().primitives().next().unwrap();
        let reader = primitive.reader(|b| Some(&buffers[b.index()]));
        let read: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(read[3], [1.0, 1.0, 0.5]);
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(indices, [0, 1, 2, 1, 3, 2]);
        let names = prt_attribute_names(floats);
        assert_eq!(names.len(), 7);
        for v in 0..4 {
            for f in 0..28 {
                let semantic = gltf::Semantic::Extras(format!("PRT_SH_{}", f / 4));
                let attribute = primitive.get(&semantic).unwrap_or_else(|| panic!("{semantic:?}"));
                assert_eq!(attribute.dimensions(), gltf::accessor::Dimensions::Vec4);
                let view = attribute.view().unwrap();
                let data = &buffers[0][view.offset() + 16 * v + 4 * (f % 4)..][..4];
                let value = f32::from_le_bytes(data.try_into().unwrap());
                let expected = if f < floats { transfer[v * floats + f] } else { 0.0 };
                assert_eq!(value, expected, "vertex {v} float {f}");
            }
        }
        let extras: Value =
            serde_json::from_str(document.meshes().next().unwrap().extras().as_ref().unwrap().get()).unwrap();
        assert_eq!(extras["relume_prt"]["attributes"], 7);
        assert_eq!(extras["relume_prt"]["albedo_applied"], false);
        let camera_node = document.nodes().find(|n| n.camera().is_some()).unwrap();
        assert_eq!(camera_node.transform().matrix()[3], [0.0, 1.0, 5.0, 1.0]);
    }

    /// relume's own scene loader reads the export back as a scene: the same vertices, in the
    /// same order (so that the rows of a model computed on it are the exported ones), and the
    /// camera.
    #[test]
    fn relume_loads_the_export_as_a_scene() {
        let albedo = [[0.5, 0.25, 1.0], [0.1, 0.2, 0.3], [0.9, 0.8, 0.7], [0.4, 0.4, 0.4]];
        let transfer = vec![0.25f32; 4 * 3 * 4];
        let camera = camera_at(glam::DVec3::new(0.5, 0.5, 4.0), 0.6, 1.5);
        let mesh = PrtMesh {
            positions: &QUAD_POSITIONS,
            normals: &QUAD_NORMALS,
            albedo: &albedo,
            triangles: &QUAD_TRIANGLES,
            camera: Some(&camera),
            order: 2,
            channels: 3,
            transfer: &transfer,
            albedo_applied: true,
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("prt.gltf");
        write_prt_gltf(&path, &mesh).unwrap();
        let scene = crate::scene::Scene::load(&path).unwrap();
        assert_eq!(scene.positions, QUAD_POSITIONS);
        assert_eq!(scene.triangles, QUAD_TRIANGLES);
        assert_eq!(scene.cameras.len(), 1);
        // glTF numbers are read as f32.
        assert!((scene.cameras[0].yfov - 0.6).abs() < 1e-6);
        assert!((scene.cameras[0].position() - glam::DVec3::new(0.5, 0.5, 4.0)).length() < 1e-6);
    }

    #[test]
    fn inconsistent_meshes_are_refused() {
        let mesh = PrtMesh {
            positions: &[Vec3::ZERO; 3],
            normals: &[Vec3::Z; 3],
            albedo: &[[1.0; 3]; 3],
            triangles: &[[0, 1, 3]],
            camera: None,
            order: 2,
            channels: 1,
            transfer: &[0.0; 12],
            albedo_applied: true,
        };
        assert!(prt_gltf(&mesh).unwrap_err().to_string().contains("triangle index 3"));
        let short = PrtMesh { triangles: &[[0, 1, 2]], transfer: &[0.0; 11], ..mesh };
        assert!(prt_gltf(&short).unwrap_err().to_string().contains("transfer floats"));
    }
}
