//! Scenes: glTF 2.0 (.gltf/.glb) and OBJ+MTL, flattened into one world-space triangle set.
//!
//! glTF: every node of the default scene (or scene 0) is visited depth first with its world
//! transform (computed in f64); positions are transformed by it, normals by its inverse
//! transpose; triangles of a node whose transform has a negative determinant are re-wound so
//! that the winding stays counter-clockwise from the front. Missing normals are computed as the
//! area-weighted average of adjacent face normals (the unnormalised cross products summed).
//! `baseColorFactor × baseColorTexture × COLOR_0` (the texture sampled bilinearly at the
//! vertex's `texCoord` set, sRGB-decoded before filtering) gives the per-vertex albedo.
//! Cameras keep their world transform with the scale removed; KHR_lights_punctual point and
//! spot lights are parsed (world position, −Z direction of their node).
//! Primitives that are not triangle lists, orthographic cameras and directional lights are
//! skipped and listed in [`SceneWarnings::skipped`].
//!
//! OBJ (via tobj, triangulated): positions, normals (computed when the file has none), `Kd` as
//! albedo (default 0.8 grey). tobj numbers each object's vertices in the order the faces first
//! use them (one vertex per distinct position/normal pair), so OBJ vertex rows follow that order.
//! No camera.
//!
//! Vertices are never merged across primitives: the vertex rows are the flattened vertex lists
//! in file order (node order, then primitive order). Degenerate triangles (zero or NaN area,
//! repeated index) are dropped and counted; a NaN/Inf vertex drops the triangles that use it
//! (counted in `warnings`; its row stays, moved to the origin with normal +Y so that no NaN
//! reaches a stage). An index past the vertex list is an error naming the file; so is a scene
//! left with no triangles.

use glam::{DMat3, DMat4, DQuat, DVec3, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::FormatError;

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

impl PunctualLight {
    /// An unnamed point light of radiant intensity `intensity × color` at `position`, with
    /// glTF's defaults for the rest (direction −Z, cone angles 0 and π/4, no range).
    pub fn point(position: [f64; 3], color: [f64; 3], intensity: f64) -> Self {
        PunctualLight {
            kind: LightKind::Point,
            name: None,
            position,
            direction: [0.0, 0.0, -1.0],
            color,
            intensity,
            inner_cone_angle: 0.0,
            outer_cone_angle: std::f64::consts::FRAC_PI_4,
            range: None,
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
            "obj" => load_obj(path)?,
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

// ---------------------------------------------------------------------------------------------
// The flattened scene before cleaning: what every loader produces.
// ---------------------------------------------------------------------------------------------

#[derive(Default)]
struct RawScene {
    positions: Vec<Vec3>,
    /// `None` where the file gives no (usable) normal: computed from the faces.
    normals: Vec<Option<Vec3>>,
    albedo: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    triangle_material: Vec<u32>,
    materials: Vec<Material>,
    cameras: Vec<Camera>,
    lights: Vec<PunctualLight>,
    skipped: Vec<String>,
}

impl RawScene {
    /// Drops bad vertices and triangles, completes the normals, hashes.
    fn finish(self, source: PathBuf) -> crate::Result<Scene> {
        let RawScene {
            mut positions,
            normals,
            albedo,
            triangles,
            triangle_material,
            materials,
            cameras,
            lights,
            skipped,
        } = self;
        let n = positions.len();
        debug_assert_eq!(normals.len(), n);
        debug_assert_eq!(albedo.len(), n);
        debug_assert_eq!(triangle_material.len(), triangles.len());

        if let Some((t, tri)) = triangles.iter().enumerate().find(|(_, tri)| tri.iter().any(|&v| v as usize >= n)) {
            return Err(FormatError::invalid(
                &source,
                format!("triangle {t} has vertex index {tri:?} but there are only {n} vertices"),
            ));
        }
        if let Some(m) = triangle_material.iter().find(|&&m| m as usize >= materials.len()) {
            return Err(FormatError::invalid(&source, format!("material index {m} out of range")));
        }

        let finite: Vec<bool> = positions.iter().map(|p| p.is_finite()).collect();
        let non_finite_vertices = finite.iter().filter(|f| !**f).count();

        let mut kept = Vec::with_capacity(triangles.len());
        let mut kept_material = Vec::with_capacity(triangles.len());
        let mut degenerate_triangles = 0;
        for (tri, &m) in triangles.iter().zip(&triangle_material) {
            if tri.iter().any(|&v| !finite[v as usize]) {
                continue; // counted through its vertex
            }
            let [a, b, c] = tri.map(|v| positions[v as usize]);
            let repeated = tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2];
            // Area in f64 so that only truly flat (or overflowing) triangles are dropped.
            let area2 = face_cross(a, b, c).length();
            if repeated || !(area2 > 0.0 && area2.is_finite()) {
                degenerate_triangles += 1;
                continue;
            }
            kept.push(*tri);
            kept_material.push(m);
        }
        if kept.is_empty() {
            return Err(FormatError::invalid(
                &source,
                format!(
                    "no triangles left ({} in the file, {degenerate_triangles} degenerate, \
                     {non_finite_vertices} non-finite vertices)",
                    triangles.len()
                ),
            ));
        }

        let normals = complete_normals(&positions, &normals, &kept);
        for (p, ok) in positions.iter_mut().zip(&finite) {
            if !ok {
                *p = Vec3::ZERO;
            }
        }

        let mut scene = Scene {
            source,
            positions,
            normals,
            albedo,
            triangles: kept,
            triangle_material: kept_material,
            materials,
            cameras,
            lights,
            warnings: SceneWarnings { degenerate_triangles, non_finite_vertices, skipped },
            content_hash: String::new(),
        };
        scene.content_hash = content_hash(&scene);
        Ok(scene)
    }
}

/// (b − a) × (c − a) in f64: twice the area, along the counter-clockwise front normal.
fn face_cross(a: Vec3, b: Vec3, c: Vec3) -> DVec3 {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (b - a).cross(c - a)
}

/// Unit normals: the given ones where present, else the area-weighted average of the adjacent
/// faces' normals (the sum of their unnormalised cross products, whose length is twice the
/// area). A vertex with neither (unused, or NaN) gets +Y.
fn complete_normals(positions: &[Vec3], given: &[Option<Vec3>], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut sum = vec![DVec3::ZERO; positions.len()];
    if given.iter().any(Option::is_none) {
        for tri in triangles {
            let cross = face_cross(positions[tri[0] as usize], positions[tri[1] as usize], positions[tri[2] as usize]);
            for &v in tri {
                sum[v as usize] += cross;
            }
        }
    }
    given
        .iter()
        .zip(&sum)
        .map(|(g, s)| match g {
            Some(n) => *n,
            None => s.try_normalize().map_or(Vec3::Y, |n| n.as_vec3()),
        })
        .collect()
}

/// A file normal, unit length, or `None` if it is unusable (zero, NaN).
fn usable_normal(n: DVec3) -> Option<Vec3> {
    n.try_normalize().map(|n| n.as_vec3())
}

// ---------------------------------------------------------------------------------------------
// Content hash: FNV-1a 64 (Fowler–Noll–Vo) over the little-endian bits of everything a
// transport matrix depends on. Not cryptographic; it tells scenes apart, it does not resist
// forgery.
// ---------------------------------------------------------------------------------------------

struct Fnv1a64(u64);

impl Fnv1a64 {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(Self::PRIME);
        }
    }
    fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }
    fn f32s(&mut self, xs: &[f32]) {
        for x in xs {
            self.bytes(&x.to_bits().to_le_bytes());
        }
    }
    fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }
    /// A length-prefixed section, so that moving data between sections changes the digest.
    fn section(&mut self, tag: &str, len: usize) {
        self.bytes(tag.as_bytes());
        self.u64(len as u64);
    }
}

fn content_hash(scene: &Scene) -> String {
    let mut h = Fnv1a64(Fnv1a64::OFFSET_BASIS);
    h.section("positions", scene.positions.len());
    scene.positions.iter().for_each(|p| h.f32s(&p.to_array()));
    h.section("normals", scene.normals.len());
    scene.normals.iter().for_each(|n| h.f32s(&n.to_array()));
    h.section("albedo", scene.albedo.len());
    scene.albedo.iter().for_each(|a| h.f32s(a));
    h.section("triangles", scene.triangles.len());
    for (tri, m) in scene.triangles.iter().zip(&scene.triangle_material) {
        tri.iter().for_each(|&v| h.bytes(&v.to_le_bytes()));
        h.bytes(&m.to_le_bytes());
    }
    h.section("materials", scene.materials.len());
    for m in &scene.materials {
        h.section(&m.name, m.name.len());
        h.f32s(&m.base_color);
        h.f32s(&[m.roughness, m.metallic]);
        h.bytes(&[u8::from(m.double_sided)]);
    }
    h.section("cameras", scene.cameras.len());
    for c in &scene.cameras {
        h.section(&c.name, c.name.len());
        c.to_world.to_cols_array().iter().for_each(|&x| h.f64(x));
        h.f64(c.yfov);
        h.f64(c.aspect_ratio.unwrap_or(f64::NAN));
    }
    format!("{:016x}", h.0)
}

// ---------------------------------------------------------------------------------------------
// glTF 2.0
// ---------------------------------------------------------------------------------------------

mod gltf_loader {
    use super::*;
    use gltf::json::extensions::scene::khr_lights_punctual as json_lights;
    use gltf::json::validation::Checked;

    pub(super) fn load(path: &Path) -> crate::Result<RawScene> {
        let (document, buffers, images) =
            gltf::import(path).map_err(|e| FormatError::invalid(path, format!("glTF: {e}")))?;
        let mut loader = Loader {
            path,
            document: &document,
            buffers: &buffers,
            images: &images,
            linear_images: HashMap::new(),
            raw: RawScene::default(),
            default_material: None,
        };
        loader.raw.materials = document.materials().map(|m| material(&m)).collect();
        let scene = document
            .default_scene()
            .or_else(|| document.scenes().next())
            .ok_or_else(|| FormatError::invalid(path, "glTF has no scene"))?;
        let mut on_path = vec![false; document.nodes().len()];
        for node in scene.nodes() {
            loader.visit(&node, DMat4::IDENTITY, &mut on_path)?;
        }
        Ok(loader.raw)
    }

    fn material(m: &gltf::Material) -> Material {
        let pbr = m.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        Material {
            name: m.name().unwrap_or("").to_string(),
            base_color: [r, g, b],
            roughness: pbr.roughness_factor(),
            metallic: pbr.metallic_factor(),
            double_sided: m.double_sided(),
        }
    }

    /// The node's local transform in f64 (TRS composed as T·R·S, as glTF specifies).
    fn local_matrix(node: &gltf::Node) -> DMat4 {
        match node.transform() {
            gltf::scene::Transform::Matrix { matrix } => {
                DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
            }
            gltf::scene::Transform::Decomposed { translation, rotation, scale } => {
                let [x, y, z, w] = rotation.map(f64::from);
                DMat4::from_scale_rotation_translation(
                    DVec3::from(scale.map(f64::from)),
                    DQuat::from_xyzw(x, y, z, w).normalize(),
                    DVec3::from(translation.map(f64::from)),
                )
            }
        }
    }

    /// A texture decoded to linear RGB, row 0 at v = 0 (the top of the image).
    struct LinearImage {
        width: usize,
        height: usize,
        texels: Vec<[f32; 3]>,
    }

    struct Loader<'a> {
        path: &'a Path,
        document: &'a gltf::Document,
        buffers: &'a [gltf::buffer::Data],
        images: &'a [gltf::image::Data],
        linear_images: HashMap<usize, LinearImage>,
        raw: RawScene,
        default_material: Option<u32>,
    }

    impl Loader<'_> {
        fn visit(&mut self, node: &gltf::Node, parent: DMat4, on_path: &mut [bool]) -> crate::Result<()> {
            if on_path[node.index()] {
                return Err(FormatError::invalid(self.path, format!("node {} is its own ancestor", node.index())));
            }
            on_path[node.index()] = true;
            let world = parent * local_matrix(node);
            if let Some(mesh) = node.mesh() {
                for primitive in mesh.primitives() {
                    self.primitive(node, &primitive, &world)?;
                }
            }
            if let Some(camera) = node.camera() {
                self.camera(node, &camera, &world);
            }
            if let Some(light) = node.light() {
                self.light(node, light.index(), &world)?;
            }
            for child in node.children() {
                self.visit(&child, world, on_path)?;
            }
            on_path[node.index()] = false;
            Ok(())
        }

        fn describe(node: &gltf::Node) -> String {
            match node.name() {
                Some(name) => format!("node {} {name:?}", node.index()),
                None => format!("node {}", node.index()),
            }
        }

        fn primitive(&mut self, node: &gltf::Node, primitive: &gltf::Primitive, world: &DMat4) -> crate::Result<()> {
            let what = format!("{} primitive {}", Self::describe(node), primitive.index());
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                self.raw.skipped.push(format!("{what}: mode {:?} (only triangle lists are loaded)", primitive.mode()));
                return Ok(());
            }
            let reader = primitive.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| FormatError::invalid(self.path, format!("{what}: no POSITION")))?
                .collect();
            let count = positions.len();
            let path = self.path;
            let check_len = |name: &str, len: usize| {
                if len == count {
                    Ok(())
                } else {
                    Err(FormatError::mismatch(path, format!("{what}: {len} {name} for {count} positions")))
                }
            };
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|r| r.collect());
            if let Some(n) = &normals {
                check_len("NORMAL", n.len())?;
            }
            let colors: Option<Vec<[f32; 3]>> = reader.read_colors(0).map(|r| r.into_rgb_f32().collect());
            if let Some(c) = &colors {
                check_len("COLOR_0", c.len())?;
            }

            let gl_material = primitive.material();
            let material_index = match gl_material.index() {
                Some(i) => i as u32,
                None => self.default_material(),
            };
            let factor = self.raw.materials[material_index as usize].base_color;
            let texture = gl_material.pbr_metallic_roughness().base_color_texture();
            let texcoords: Option<Vec<[f32; 2]>> = match &texture {
                Some(info) => Some(
                    reader
                        .read_tex_coords(info.tex_coord())
                        .ok_or_else(|| {
                            FormatError::invalid(
                                self.path,
                                format!("{what}: baseColorTexture uses TEXCOORD_{} which is missing", info.tex_coord()),
                            )
                        })?
                        .into_f32()
                        .collect(),
                ),
                None => None,
            };
            if let Some(t) = &texcoords {
                check_len("TEXCOORD", t.len())?;
            }

            let normal_matrix = DMat3::from_mat4(*world).inverse().transpose();
            let base = self.raw.positions.len() as u32;
            for (i, p) in positions.iter().enumerate() {
                let p = world.transform_point3(DVec3::from(p.map(f64::from)));
                self.raw.positions.push(p.as_vec3());
                let n = normals.as_ref().and_then(|n| usable_normal(normal_matrix * DVec3::from(n[i].map(f64::from))));
                self.raw.normals.push(n);
                let mut albedo = factor;
                if let Some(c) = &colors {
                    albedo = [0, 1, 2].map(|k| albedo[k] * c[i][k]);
                }
                if let (Some(info), Some(uv)) = (&texture, &texcoords) {
                    let t = self.sample_texture(&info.texture(), uv[i])?;
                    albedo = [0, 1, 2].map(|k| albedo[k] * t[k]);
                }
                self.raw.albedo.push(albedo);
            }

            let indices: Vec<u32> = match reader.read_indices() {
                Some(r) => r.into_u32().collect(),
                None => (0..count as u32).collect(),
            };
            if indices.len() % 3 != 0 {
                return Err(FormatError::invalid(
                    self.path,
                    format!("{what}: {} indices is not a whole number of triangles", indices.len()),
                ));
            }
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= count) {
                return Err(FormatError::invalid(
                    self.path,
                    format!("{what}: index {bad} out of range (the primitive has {count} vertices)"),
                ));
            }
            // A mirroring transform flips the handedness: swap two corners to keep the front
            // face counter-clockwise.
            let mirrored = DMat3::from_mat4(*world).determinant() < 0.0;
            for t in indices.chunks_exact(3) {
                let tri = if mirrored { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] };
                self.raw.triangles.push(tri.map(|v| v + base));
                self.raw.triangle_material.push(material_index);
            }
            Ok(())
        }

        /// glTF's default material (base colour 1, metallic 1, roughness 1), added once when a
        /// primitive has none.
        fn default_material(&mut self) -> u32 {
            *self.default_material.get_or_insert_with(|| {
                self.raw.materials.push(Material {
                    name: "glTF default".to_string(),
                    base_color: [1.0; 3],
                    roughness: 1.0,
                    metallic: 1.0,
                    double_sided: false,
                });
                (self.raw.materials.len() - 1) as u32
            })
        }

        /// Bilinear lookup of the linear (sRGB-decoded) texture at `uv`, honouring the
        /// sampler's wrap modes. Texel (i, j) has its centre at ((i+½)/W, (j+½)/H).
        fn sample_texture(&mut self, texture: &gltf::Texture, uv: [f32; 2]) -> crate::Result<[f32; 3]> {
            let index = texture.source().index();
            if !self.linear_images.contains_key(&index) {
                let data = self
                    .images
                    .get(index)
                    .ok_or_else(|| FormatError::invalid(self.path, format!("image {index} not loaded")))?;
                let image = decode_srgb(data).ok_or_else(|| {
                    FormatError::invalid(self.path, format!("image {index}: unsupported pixel format {:?}", data.format))
                })?;
                self.linear_images.insert(index, image);
            }
            let image = &self.linear_images[&index];
            let sampler = texture.sampler();
            let (x0, x1, fx) = filter_taps(f64::from(uv[0]), image.width, sampler.wrap_s());
            let (y0, y1, fy) = filter_taps(f64::from(uv[1]), image.height, sampler.wrap_t());
            let at = |x: usize, y: usize| image.texels[y * image.width + x];
            let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
            let (fx, fy) = (fx as f32, fy as f32);
            Ok([0, 1, 2].map(|k| {
                (a[k] * (1.0 - fx) + b[k] * fx) * (1.0 - fy) + (c[k] * (1.0 - fx) + d[k] * fx) * fy
            }))
        }

        fn camera(&mut self, node: &gltf::Node, camera: &gltf::Camera, world: &DMat4) {
            let name = camera.name().or(node.name()).unwrap_or("").to_string();
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let (_, rotation, translation) = world.to_scale_rotation_translation();
                    self.raw.cameras.push(Camera {
                        name,
                        to_world: DMat4::from_rotation_translation(rotation, translation),
                        yfov: f64::from(p.yfov()),
                        aspect_ratio: p.aspect_ratio().map(f64::from),
                    });
                }
                gltf::camera::Projection::Orthographic(_) => self
                    .raw
                    .skipped
                    .push(format!("{}: orthographic camera {name:?} (only perspective is loaded)", Self::describe(node))),
            }
        }

        /// Reads the light from the JSON directly: `gltf::khr_lights_punctual::Light::kind`
        /// panics on a spot without its `spot` object.
        fn light(&mut self, node: &gltf::Node, index: usize, world: &DMat4) -> crate::Result<()> {
            let json = self
                .document
                .as_json()
                .extensions
                .as_ref()
                .and_then(|e| e.khr_lights_punctual.as_ref())
                .and_then(|k| k.lights.get(index))
                .ok_or_else(|| FormatError::invalid(self.path, format!("light {index} does not exist")))?;
            let what = format!("{} light {index}", Self::describe(node));
            let (kind, inner, outer) = match (&json.type_, &json.spot) {
                (Checked::Valid(json_lights::Type::Point), _) => (LightKind::Point, 0.0, std::f64::consts::FRAC_PI_4),
                (Checked::Valid(json_lights::Type::Spot), Some(spot)) => {
                    (LightKind::Spot, f64::from(spot.inner_cone_angle), f64::from(spot.outer_cone_angle))
                }
                (Checked::Valid(json_lights::Type::Spot), None) => {
                    return Err(FormatError::invalid(self.path, format!("{what}: spot light without \"spot\"")))
                }
                (Checked::Valid(json_lights::Type::Directional), _) => {
                    self.raw.skipped.push(format!("{what}: directional light (only point and spot are loaded)"));
                    return Ok(());
                }
                (Checked::Invalid, _) => return Err(FormatError::invalid(self.path, format!("{what}: invalid type"))),
            };
            if !(0.0 <= inner && inner < outer && outer <= std::f64::consts::FRAC_PI_2) {
                return Err(FormatError::invalid(
                    self.path,
                    format!("{what}: cone angles inner {inner} outer {outer} (need 0 ≤ inner < outer ≤ π/2)"),
                ));
            }
            let position = world.transform_point3(DVec3::ZERO);
            let direction = world.transform_vector3(DVec3::NEG_Z).try_normalize().ok_or_else(|| {
                FormatError::invalid(self.path, format!("{what}: node transform collapses the −Z axis"))
            })?;
            self.raw.lights.push(PunctualLight {
                kind,
                name: json.name.clone(),
                position: position.to_array(),
                direction: direction.to_array(),
                color: json.color.map(f64::from),
                intensity: f64::from(json.intensity),
                inner_cone_angle: inner,
                outer_cone_angle: outer,
                range: json.range.map(f64::from),
            });
            Ok(())
        }
    }

    /// The two texel indices and the weight of the second for a bilinear lookup at coordinate
    /// `u` along an axis of `size` texels.
    fn filter_taps(u: f64, size: usize, wrap: gltf::texture::WrappingMode) -> (usize, usize, f64) {
        use gltf::texture::WrappingMode::*;
        let x = u * size as f64 - 0.5;
        let x0 = x.floor();
        let frac = x - x0;
        let n = size as i64;
        let fold = |i: i64| -> usize {
            let i = match wrap {
                Repeat => i.rem_euclid(n),
                ClampToEdge => i.clamp(0, n - 1),
                MirroredRepeat => {
                    let m = i.rem_euclid(2 * n);
                    if m < n { m } else { 2 * n - 1 - m }
                }
            };
            i as usize
        };
        let i0 = if x0.is_finite() { x0 as i64 } else { 0 };
        (fold(i0), fold(i0 + 1), if frac.is_finite() { frac } else { 0.0 })
    }

    /// sRGB electro-optical transfer function (IEC 61966-2-1).
    fn srgb_to_linear(c: f32) -> f32 {
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    }

    /// Decodes 8/16-bit sRGB texels to linear RGB (grey formats replicated); float images are
    /// taken as already linear.
    fn decode_srgb(data: &gltf::image::Data) -> Option<LinearImage> {
        use gltf::image::Format::*;
        let (channels, bytes_per_channel) = match data.format {
            R8 => (1, 1),
            R8G8 => (2, 1),
            R8G8B8 => (3, 1),
            R8G8B8A8 => (4, 1),
            R16 => (1, 2),
            R16G16 => (2, 2),
            R16G16B16 => (3, 2),
            R16G16B16A16 => (4, 2),
            R32G32B32FLOAT => (3, 4),
            R32G32B32A32FLOAT => (4, 4),
        };
        let (width, height) = (data.width as usize, data.height as usize);
        let stride = channels * bytes_per_channel;
        if width == 0 || height == 0 || data.pixels.len() != width * height * stride {
            return None;
        }
        let channel = |texel: &[u8], k: usize| -> f32 {
            let b = &texel[k * bytes_per_channel..(k + 1) * bytes_per_channel];
            match bytes_per_channel {
                1 => srgb_to_linear(f32::from(b[0]) / 255.0),
                2 => srgb_to_linear(f32::from(u16::from_ne_bytes([b[0], b[1]])) / 65535.0),
                _ => f32::from_ne_bytes([b[0], b[1], b[2], b[3]]),
            }
        };
        let texels = data
            .pixels
            .chunks_exact(stride)
            .map(|t| {
                if channels < 3 {
                    [channel(t, 0); 3]
                } else {
                    [channel(t, 0), channel(t, 1), channel(t, 2)]
                }
            })
            .collect();
        Some(LinearImage { width, height, texels })
    }
}

// ---------------------------------------------------------------------------------------------
// OBJ + MTL
// ---------------------------------------------------------------------------------------------

fn load_obj(path: &Path) -> crate::Result<RawScene> {
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, mtl) =
        tobj::load_obj(path, &options).map_err(|e| FormatError::invalid(path, format!("OBJ: {e}")))?;
    let mut raw = RawScene::default();
    let obj_materials = match mtl {
        Ok(m) => m,
        Err(e) => {
            raw.skipped.push(format!("MTL: {e} (all faces use the default albedo {:?})", DEFAULT_ALBEDO));
            Vec::new()
        }
    };
    raw.materials = obj_materials
        .iter()
        .map(|m| Material::lambertian(&m.name, m.diffuse.unwrap_or(DEFAULT_ALBEDO)))
        .collect();
    let mut default_material = None;
    for model in &models {
        let mesh = &model.mesh;
        let what = format!("object {:?}", model.name);
        let count = mesh.positions.len() / 3;
        let material = match mesh.material_id.filter(|&m| m < raw.materials.len()) {
            Some(m) => m as u32,
            None => *default_material.get_or_insert_with(|| {
                raw.materials.push(Material::lambertian("default", DEFAULT_ALBEDO));
                (raw.materials.len() - 1) as u32
            }),
        };
        let albedo = raw.materials[material as usize].base_color;
        if !mesh.normals.is_empty() && mesh.normals.len() != mesh.positions.len() {
            return Err(FormatError::mismatch(path, format!("{what}: normals do not match the positions")));
        }
        let base = raw.positions.len() as u32;
        for (i, p) in mesh.positions.chunks_exact(3).enumerate() {
            raw.positions.push(Vec3::new(p[0], p[1], p[2]));
            let n = mesh.normals.get(3 * i..3 * i + 3).and_then(|n| usable_normal(DVec3::new(n[0].into(), n[1].into(), n[2].into())));
            raw.normals.push(n);
            raw.albedo.push(albedo);
        }
        if let Some(&bad) = mesh.indices.iter().find(|&&i| i as usize >= count) {
            return Err(FormatError::invalid(path, format!("{what}: vertex index {bad} out of range ({count} vertices)")));
        }
        for t in mesh.indices.chunks_exact(3) {
            raw.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            raw.triangle_material.push(material);
        }
    }
    Ok(raw)
}
