//! Scenes: glTF 2.0 (.gltf/.glb) and OBJ+MTL, flattened into one world-space triangle set
//! with per-vertex attributes, the geometry every stage traces (conventions in
//! `docs/CONVENTIONS.md`; glTF 2.0 specification §3.5–3.9, KHR_lights_punctual).
//!
//! Each loader (`gltf_loader`, `obj_loader`) flattens its file into a raw triangle set; `clean`
//! turns that into a [`Scene`] (`types`) and `hash` digests it. Vertices are never merged across
//! primitives: the vertex rows are the flattened vertex lists in file order (node order, then
//! primitive order). Degenerate triangles (zero or NaN area, repeated index) are dropped and
//! counted; a NaN/Inf vertex drops the triangles that use it (counted in `warnings`; its row
//! stays, moved to the origin with normal +Y so that no NaN reaches a stage). An index past the
//! vertex list is an error naming the file; so is a scene left with no triangles.

mod camera;
mod clean;
mod gltf_loader;
mod hash;
mod light;
mod obj_loader;
mod texture;
mod types;

pub use camera::Camera;
pub use light::{InvalidLight, LightKind, PunctualLight, MAX_RADIANT_INTENSITY};
pub use types::{Material, Scene, SceneWarnings, DEFAULT_ALBEDO};

use glam::Vec3;
use std::path::{Path, PathBuf};

use crate::FormatError;
use clean::RawScene;

impl Scene {
    /// Loads `.gltf`, `.glb` or `.obj` by extension.
    pub fn load(path: &Path) -> crate::Result<Scene> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
        let raw = match ext.as_str() {
            "gltf" | "glb" => gltf_loader::load(path)?,
            "obj" => obj_loader::load(path)?,
            _ => {
                return Err(FormatError::invalid(
                    path,
                    format!("unknown scene extension {ext:?} (expected .gltf, .glb or .obj)"),
                ))
            }
        };
        raw.finish(path.to_path_buf())
    }

    /// Builds a scene from raw arrays (tests, generated scenes): drops degenerate triangles,
    /// computes missing normals (`normals` empty) and the content hash. `albedo` empty means
    /// [`DEFAULT_ALBEDO`] everywhere. All triangles get one Lambertian material.
    pub fn from_triangles(
        source: PathBuf,
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        albedo: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
    ) -> crate::Result<Scene> {
        let n = positions.len();
        if !normals.is_empty() && normals.len() != n {
            return Err(FormatError::mismatch(&source, format!("{} normals for {n} positions", normals.len())));
        }
        if !albedo.is_empty() && albedo.len() != n {
            return Err(FormatError::mismatch(&source, format!("{} albedos for {n} positions", albedo.len())));
        }
        let raw = RawScene {
            normals: if normals.is_empty() { vec![None; n] } else { normals.into_iter().map(Some).collect() },
            albedo: if albedo.is_empty() { vec![DEFAULT_ALBEDO; n] } else { albedo },
            positions,
            triangle_material: vec![0; triangles.len()],
            triangles,
            materials: vec![Material::lambertian("default", [1.0; 3])],
            ..RawScene::default()
        };
        raw.finish(source)
    }
}
