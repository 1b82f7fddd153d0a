//! Scenes: glTF 2.0 (.gltf/.glb) and OBJ+MTL, flattened into one world-space triangle set.
//!
//! glTF: every node of the default scene (or scene 0) is visited with its world transform;
//! positions are transformed by it, normals by its inverse transpose; triangles of a node whose
//! transform has a negative determinant are re-wound so that the winding stays
//! counter-clockwise from the front. Missing normals are computed as the area-weighted average
//! of adjacent face normals. `baseColorFactor × baseColorTexture` (sampled bilinearly at the
//! vertex TEXCOORD_0, sRGB-decoded) gives the per-vertex albedo. Cameras keep their world
//! transform; KHR_lights_punctual lights are parsed (world position, −Z direction of their node).
//! OBJ: positions, normals, `Kd` as albedo (default 0.8 grey); no camera.
//!
//! Degenerate triangles (zero area, repeated index) are dropped and counted; a NaN/Inf vertex
//! drops the triangles that use it (counted in `warnings`). A scene left with no triangles is
//! an error.

use glam::{DMat4, DVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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

/// A glTF perspective camera in world space (looks down its local −Z, +Y up, +X right).
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    /// Camera-to-world transform (rotation and translation; scale removed).
    pub to_world: DMat4,
    /// Vertical field of view, radians.
    pub yfov: f64,
    /// width / height, if the file gives it.
    pub aspect_ratio: Option<f64>,
}

impl Camera {
    pub fn position(&self) -> DVec3 {
        self.to_world.w_axis.truncate()
    }
    /// Unit world direction through continuous film position (px, py) of a W×H image
    /// (pixel (i, j) covers [i, i+1)×[j, j+1); row 0 at the top).
    pub fn ray_direction(&self, px: f64, py: f64, width: usize, height: usize) -> DVec3 {
        let aspect = width as f64 / height as f64;
        let tan_half = (0.5 * self.yfov).tan();
        let x = (2.0 * px / width as f64 - 1.0) * tan_half * aspect;
        let y = (1.0 - 2.0 * py / height as f64) * tan_half;
        self.to_world.transform_vector3(DVec3::new(x, y, -1.0)).normalize()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    Point,
    Spot,
}

/// A KHR_lights_punctual light in world space. `intensity × color` is the radiant intensity I
/// (no photometric factor): a diffuse point at distance r, incidence θ gets radiance
/// ρ/π · I · cos θ / r² (× spot factor).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PunctualLight {
    #[serde(rename = "type")]
    pub kind: LightKind,
    pub name: Option<String>,
    pub position: [f64; 3],
    /// Unit direction the light points to (its node's −Z); meaningful for spots.
    pub direction: [f64; 3],
    pub color: [f64; 3],
    pub intensity: f64,
    /// Spot cone angles in radians (glTF defaults 0 and π/4).
    pub inner_cone_angle: f64,
    pub outer_cone_angle: f64,
    pub range: Option<f64>,
}

/// What loading had to drop.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneWarnings {
    pub degenerate_triangles: usize,
    pub non_finite_vertices: usize,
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

impl Scene {
    /// Loads `.gltf`, `.glb` or `.obj` by extension.
    pub fn load(path: &Path) -> crate::Result<Scene> {
        todo!("{}", path.display())
    }
    /// Builds a scene from raw arrays (tests, generated scenes): drops degenerate triangles,
    /// computes missing normals (`normals` empty) and the content hash.
    pub fn from_triangles(
        source: PathBuf,
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        albedo: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
    ) -> crate::Result<Scene> {
        todo!("{} {} {} {} {}", source.display(), positions.len(), normals.len(), albedo.len(), triangles.len())
    }
    /// `true` when every vertex albedo is grey (r = g = b), so transport needs one channel.
    pub fn albedo_is_grey(&self) -> bool {
        self.albedo.iter().all(|a| a[0] == a[1] && a[1] == a[2])
    }
    /// Bounding-box diagonal (for scale-relative epsilons).
    pub fn extent(&self) -> f32 {
        todo!()
    }
}
