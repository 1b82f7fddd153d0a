//! Scenes: glTF 2.0 (.gltf/.glb) and OBJ+MTL, flattened into one world-space triangle set
//! with per-vertex attributes, the geometry every stage traces (conventions in
//! `docs/CONVENTIONS.md`; glTF 2.0 specification §3.5–3.9, KHR_lights_punctual).
//!
//! Each loader (`gltf_loader`, `obj_loader`) flattens its file into a raw triangle set; `clean`
//! turns that into a [`Scene`] and `hash` digests it. Vertices are never merged across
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

pub use camera::Camera;
pub use light::{InvalidLight, LightKind, PunctualLight};

use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::FormatError;
use clean::RawScene;

/// Surface material of a triangle (pbrMetallicRoughness; Lambertian when roughness 1,
/// metallic 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub name: String,
    pub base_color: [f32; 3],
    pub roughness: f32,
    pub metallic: f32,
    pub double_sided: bool,
}

impl Material {
    /// The material of generated scenes and of OBJ faces without `usemtl`: Lambertian, white
    /// factor (the per-vertex albedo carries the colour).
    fn lambertian(name: &str, base_color: [f32; 3]) -> Material {
        Material {
            name: name.to_string(),
            base_color,
            roughness: 1.0,
            metallic: 0.0,
            double_sided: false,
        }
    }
}

/// What loading had to drop.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneWarnings {
    pub degenerate_triangles: usize,
    pub non_finite_vertices: usize,
    /// One line per element that was not loaded (a non-triangle primitive, an orthographic
    /// camera, a directional light, an OBJ's missing MTL file), saying what and why.
    #[serde(default)]
    pub skipped: Vec<String>,
}

/// The flattened scene: one world-space triangle set with per-vertex attributes.
#[derive(Clone, Debug)]
pub struct Scene {
    pub source: PathBuf,
    pub positions: Vec<Vec3>,
    /// Unit smooth shading normals.
    pub normals: Vec<Vec3>,
    /// Linear RGB albedo (base colour) per vertex.
    pub albedo: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Material index of each triangle.
    pub triangle_material: Vec<u32>,
    pub materials: Vec<Material>,
    pub cameras: Vec<Camera>,
    pub lights: Vec<PunctualLight>,
    pub warnings: SceneWarnings,
    /// Hex digest of the flattened geometry, attributes, materials and cameras: stages record
    /// it in sidecars and refuse inputs made from another scene.
    pub content_hash: String,
}

/// Albedo of OBJ faces without a material and of generated scenes given no albedo.
pub const DEFAULT_ALBEDO: [f32; 3] = [0.8, 0.8, 0.8];

impl Scene {
    /// Loads `.gltf`, `.glb` or `.obj` by extension.
    pub fn load(path: &Path) -> crate::Result<Scene> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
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
            return Err(FormatError::mismatch(
                &source,
                format!("{} normals for {n} positions", normals.len()),
            ));
        }
        if !albedo.is_empty() && albedo.len() != n {
            return Err(FormatError::mismatch(
                &source,
                format!("{} albedos for {n} positions", albedo.len()),
            ));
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

    /// `true` when every vertex albedo is grey (r = g = b), so transport needs one channel.
    pub fn albedo_is_grey(&self) -> bool {
        self.albedo.iter().all(|a| a[0] == a[1] && a[1] == a[2])
    }

    /// Bounding-box diagonal (for scale-relative epsilons) of the vertices used by triangles.
    pub fn extent(&self) -> f32 {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for &v in self.triangles.iter().flatten() {
            let p = self.positions[v as usize].as_dvec3();
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (hi - lo).length() as f32
    }

    /// Per vertex: `true` when at least one triangle uses it (a vertex whose triangles were all
    /// dropped keeps its row but has no surface around it).
    pub fn referenced_vertices(&self) -> Vec<bool> {
        let mut used = vec![false; self.positions.len()];
        for &v in self.triangles.iter().flatten() {
            used[v as usize] = true;
        }
        used
    }
}
