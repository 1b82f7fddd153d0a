//! The scene as every stage sees it: the flattened world-space triangle set with per-vertex
//! attributes, its materials, cameras and lights, and what loading had to drop.

use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

use super::camera::Camera;
use super::light::PunctualLight;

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
    pub(super) fn lambertian(name: &str, base_color: [f32; 3]) -> Material {
        Material { name: name.to_string(), base_color, roughness: 1.0, metallic: 0.0, double_sided: false }
    }
}

/// What loading repaired, counted. Tools print [`SceneRepairs::messages`] as warnings and record
/// the counts in every sidecar that names the scene (`formats::sidecar::SceneRef`), omitted
/// there when nothing was repaired.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SceneRepairs {
    /// Triangles of zero area (or with a repeated vertex index) dropped: they cover no surface,
    /// so they change no image, but a vertex may be left without a triangle.
    pub degenerate_triangles: usize,
    /// File normals of no direction (zero, or collapsed by a node transform) replaced by the
    /// area-weighted face normal, on vertices that triangles use.
    pub normals_recomputed: usize,
    /// Vertices that no (kept) triangle uses: each keeps its row, but with a zero normal, so
    /// that its transport row is zero (black) rather than lit as a point floating in space.
    pub vertices_without_triangles: usize,
}

impl SceneRepairs {
    /// `true` when loading repaired nothing.
    pub fn is_empty(&self) -> bool {
        *self == SceneRepairs::default()
    }

    /// One plain-words line per kind of repair made.
    pub fn messages(&self) -> Vec<String> {
        let mut lines = Vec::new();
        if self.degenerate_triangles > 0 {
            lines.push(format!(
                "{} degenerate triangle(s) (zero area, or a repeated vertex) dropped",
                self.degenerate_triangles
            ));
        }
        if self.normals_recomputed > 0 {
            lines.push(format!(
                "{} zero-length normal(s) replaced by the area-weighted face normal",
                self.normals_recomputed
            ));
        }
        if self.vertices_without_triangles > 0 {
            lines.push(format!(
                "{} vertex/vertices belong to no triangle: their vertex rows are zero (black)",
                self.vertices_without_triangles
            ));
        }
        lines
    }
}

/// What loading repaired or left out.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneWarnings {
    pub repairs: SceneRepairs,
    /// One line per element that was not loaded (a non-triangle primitive, an orthographic
    /// camera, a directional light, an OBJ's missing MTL file), saying what and why.
    #[serde(default)]
    pub skipped: Vec<String>,
}

impl SceneWarnings {
    /// Every repair and every skipped element, one plain-words line each, for a tool to print
    /// as warnings (the caller adds the file name).
    pub fn messages(&self) -> Vec<String> {
        let mut lines = self.repairs.messages();
        lines.extend(self.skipped.iter().map(|s| format!("not loaded: {s}")));
        lines
    }
}

/// The flattened scene: one world-space triangle set with per-vertex attributes.
#[derive(Clone, Debug)]
pub struct Scene {
    pub source: PathBuf,
    pub positions: Vec<Vec3>,
    /// Unit smooth shading normals; zero for a vertex that no triangle uses (see
    /// [`SceneRepairs::vertices_without_triangles`]).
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
    /// `true` when every vertex albedo is grey (r = g = b), so transport needs one channel.
    pub fn albedo_is_grey(&self) -> bool {
        self.albedo.iter().all(|a| a[0] == a[1] && a[1] == a[2])
    }

    /// Bounding box (min, max) of the vertices used by triangles; (+∞, −∞) when there are none.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for &v in self.triangles.iter().flatten() {
            let p = self.positions[v as usize].as_dvec3();
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo, hi)
    }

    /// Bounding-box diagonal (for scale-relative epsilons) of the vertices used by triangles.
    pub fn extent(&self) -> f32 {
        let (lo, hi) = self.bounds();
        (hi - lo).length() as f32
    }

    /// Per vertex: `true` when at least one triangle uses it (a vertex whose triangles were all
    /// dropped keeps its row but has no surface around it, and a zero normal).
    pub fn referenced_vertices(&self) -> Vec<bool> {
        let mut used = vec![false; self.positions.len()];
        for &v in self.triangles.iter().flatten() {
            used[v as usize] = true;
        }
        used
    }
}
