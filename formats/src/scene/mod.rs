//! Scenes: glTF 2.0 (.gltf/.glb) and OBJ+MTL, flattened into one world-space triangle set
//! with per-vertex attributes, the geometry every stage traces (conventions in
//! `docs/CONVENTIONS.md`; glTF 2.0 specification §3.5–3.9, KHR_lights_punctual).
//!
//! Each loader (`gltf_loader`, `obj_loader`) flattens its file into a raw triangle set; `clean`
//! turns that into a [`Scene`] (`types`) and `hash` digests it. Vertices are never merged across
//! primitives: the vertex rows are the flattened vertex lists in file order (node order, then
//! primitive order).
//!
//! [`gltf_export`] writes the other way: a vertex-row SH model's per-vertex transfer as a glTF
//! for engines.
//!
//! Degenerate input is either refused or repaired and counted, never passed on silently:
//!
//! | input | what happens |
//! |---|---|
//! | NaN/Inf position (in the file or made by a node transform) | refused: the file, how many vertices, the first index and value |
//! | NaN/Inf normal, texture coordinate or vertex colour; NaN/Inf/negative albedo; NaN/Inf material factor | refused, naming the first vertex (or primitive, or material) |
//! | index past the vertex list, material index out of range | refused |
//! | triangle of zero area or with a repeated index | dropped, counted ([`SceneRepairs::degenerate_triangles`]) |
//! | zero-length file normal (or one a node transform collapses) | replaced by the area-weighted face normal, counted ([`SceneRepairs::normals_recomputed`]) |
//! | vertex no kept triangle uses | row kept, with a zero normal: every vertex row of it is zero (black), counted ([`SceneRepairs::vertices_without_triangles`]) |
//! | no triangle left | refused |
//!
//! Repairs are reported by the tools that load the scene as warnings on stderr, and their counts
//! travel in every sidecar that names the scene (`SceneRef::repairs`). A NaN position has no
//! such repair: moved anywhere, its vertex would be lit as a point floating there.

mod camera;
mod clean;
mod files;
mod gltf_accessors;
pub mod gltf_export;
mod gltf_import;
mod gltf_loader;
mod hash;
mod light;
mod obj_loader;
mod texture;
mod types;

pub use camera::Camera;
pub use clean::LoadTimes;
pub use files::referenced_files;
pub use light::{InvalidLight, LightKind, PunctualLight, MAX_RADIANT_INTENSITY};
pub use types::{Material, Scene, SceneRepairs, SceneWarnings, DEFAULT_ALBEDO};

use glam::{DMat3, Vec3};
use std::path::{Path, PathBuf};

use crate::FormatError;
use clean::{GivenNormal, RawScene};

impl Scene {
    /// Loads `.gltf`, `.glb` or `.obj` by extension.
    pub fn load(path: &Path) -> crate::Result<Scene> {
        Scene::load_timed(path).map(|(scene, _)| scene)
    }

    /// [`Scene::load`], and the time each stage took (for the large-scene benchmark).
    pub fn load_timed(path: &Path) -> crate::Result<(Scene, LoadTimes)> {
        let mut times = LoadTimes::default();
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
        let raw = match ext.as_str() {
            "gltf" | "glb" => gltf_loader::load(path, &mut times)?,
            "obj" => {
                let start = std::time::Instant::now();
                let raw = obj_loader::load(path)?;
                times.read = start.elapsed();
                raw
            }
            _ => {
                return Err(FormatError::invalid(
                    path,
                    format!("unknown scene extension {ext:?} (expected .gltf, .glb or .obj)"),
                ))
            }
        };
        let scene = raw.finish_timed(path.to_path_buf(), &mut times)?;
        Ok((scene, times))
    }

    /// Builds a scene from raw arrays (tests, generated scenes), cleaned as a file is (the
    /// table above): computes missing normals (`normals` empty) and the content hash. `albedo` empty means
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
            normals: if normals.is_empty() {
                vec![GivenNormal::Absent; n]
            } else {
                // Taken as given (not renormalised), but checked as a file's normals are.
                normals
                    .into_iter()
                    .map(|v| match GivenNormal::from_file(v.to_array(), &DMat3::IDENTITY) {
                        GivenNormal::Unit(_) => GivenNormal::Unit(v),
                        other => other,
                    })
                    .collect()
            },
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
