//! glTF 2.0 (.gltf/.glb): every node of the default scene (or scene 0) is visited depth first
//! with its world transform (computed in f64; glTF 2.0 §3.5.3: T·R·S); positions are
//! transformed by it, normals by its inverse transpose; triangles of a node whose transform has
//! a negative determinant are re-wound so that the winding stays counter-clockwise from the
//! front. `baseColorFactor × baseColorTexture × COLOR_0` (the texture sampled bilinearly at the
//! vertex's `texCoord` set, sRGB-decoded before filtering: `texture`) gives the per-vertex
//! albedo. Cameras keep their world transform with the scale removed; KHR_lights_punctual point
//! and spot lights are parsed (world position, −Z direction of their node) and validated like
//! every light. Primitives that are not triangle lists, orthographic cameras and directional
//! lights are skipped and listed in [`SceneWarnings::skipped`](super::types::SceneWarnings::skipped).

use glam::{DMat3, DMat4, DQuat, DVec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::json::extensions::scene::khr_lights_punctual as json_lights;
use gltf::json::validation::Checked;
use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use super::camera::Camera;
use super::clean::{GivenNormal, LoadTimes, RawScene};
use super::gltf_accessors;
use super::gltf_import::{import, Imported};
use super::light::{LightKind, PunctualLight};
use super::texture::{decode_srgb, LinearImage};
use super::types::Material;
use crate::FormatError;

pub(super) fn load(path: &Path, times: &mut LoadTimes) -> crate::Result<RawScene> {
    let start = Instant::now();
    let Imported { document, buffers, images } = import(path)?;
    times.read = start.elapsed();
    let start = Instant::now();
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
    times.flatten = start.elapsed();
    Ok(loader.raw)
}

fn material(m: &gltf::Material<'_>) -> Material {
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
fn local_matrix(node: &gltf::Node<'_>) -> DMat4 {
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from))),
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

/// An accessor's component type and shape.
type ElementType = (DataType, Dimensions);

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
    fn visit(&mut self, node: &gltf::Node<'_>, parent: DMat4, on_path: &mut [bool]) -> crate::Result<()> {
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

    fn describe(node: &gltf::Node<'_>) -> String {
        match node.name() {
            Some(name) => format!("node {} {name:?}", node.index()),
            None => format!("node {}", node.index()),
        }
    }

    fn primitive(
        &mut self,
        node: &gltf::Node<'_>,
        primitive: &gltf::Primitive<'_>,
        world: &DMat4,
    ) -> crate::Result<()> {
        let what = format!("{} primitive {}", Self::describe(node), primitive.index());
        if primitive.mode() != gltf::mesh::Mode::Triangles {
            self.raw.skipped.push(format!("{what}: mode {:?} (only triangle lists are loaded)", primitive.mode()));
            return Ok(());
        }
        self.check_accessors(primitive, &what)?;
        let reader = primitive.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| FormatError::invalid(self.path, format!("{what}: no POSITION attribute")))?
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
            if let Some(i) = t.iter().position(|uv| !uv.iter().all(|x| x.is_finite())) {
                return Err(FormatError::non_finite(
                    self.path,
                    format!("{what}: TEXCOORD of vertex {i} is {:?}: texture coordinates must be finite", t[i]),
                ));
            }
        }

        let normal_matrix = DMat3::from_mat4(*world).inverse().transpose();
        let base = self.raw.positions.len() as u32;
        for (i, p) in positions.iter().enumerate() {
            let p = world.transform_point3(DVec3::from(p.map(f64::from)));
            self.raw.positions.push(p.as_vec3());
            let n = normals.as_ref().map_or(GivenNormal::Absent, |n| GivenNormal::from_file(n[i], &normal_matrix));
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
        if !indices.len().is_multiple_of(3) {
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

    /// Checks every accessor the primitive's reader will read (types, and bounds within
    /// the loaded buffers) so that a short buffer is reported as such, not as a missing
    /// attribute.
    fn check_accessors(&self, primitive: &gltf::Primitive<'_>, what: &str) -> crate::Result<()> {
        use gltf::mesh::Semantic;
        use DataType::{F32, U16, U32, U8};
        use Dimensions::{Scalar, Vec2, Vec3, Vec4};
        let texcoord_set = primitive.material().pbr_metallic_roughness().base_color_texture().map(|t| t.tex_coord());
        let buffer_name = |b: usize| match self.document.buffers().nth(b).map(|b| b.source()) {
            Some(gltf::buffer::Source::Uri(uri)) if !uri.starts_with("data:") => uri.to_string(),
            Some(gltf::buffer::Source::Uri(_)) => "a data URI".to_string(),
            _ => "the .glb binary chunk".to_string(),
        };
        let mut accessors: Vec<(String, gltf::Accessor<'_>, &[ElementType])> = Vec::new();
        for (semantic, accessor) in primitive.attributes() {
            let allowed: &[ElementType] = match semantic {
                Semantic::Positions | Semantic::Normals => &[(F32, Vec3)],
                Semantic::Colors(0) => &[(U8, Vec3), (U16, Vec3), (F32, Vec3), (U8, Vec4), (U16, Vec4), (F32, Vec4)],
                Semantic::TexCoords(set) if Some(set) == texcoord_set => &[(U8, Vec2), (U16, Vec2), (F32, Vec2)],
                // Not read.
                _ => continue,
            };
            accessors.push((semantic.to_string(), accessor, allowed));
        }
        if let Some(indices) = primitive.indices() {
            accessors.push(("indices".to_string(), indices, &[(U8, Scalar), (U16, Scalar), (U32, Scalar)]));
        }
        for (role, accessor, allowed) in accessors {
            gltf_accessors::check(&accessor, &role, allowed, self.buffers, &buffer_name)
                .map_err(|e| FormatError::invalid(self.path, format!("{what}: {e}")))?;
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

    /// The base-colour texture at `uv`, linear RGB, bilinear with the sampler's wrap modes;
    /// each image is decoded once.
    fn sample_texture(&mut self, texture: &gltf::Texture<'_>, uv: [f32; 2]) -> crate::Result<[f32; 3]> {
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
        let sampler = texture.sampler();
        Ok(self.linear_images[&index].bilinear(uv, sampler.wrap_s(), sampler.wrap_t()))
    }

    fn camera(&mut self, node: &gltf::Node<'_>, camera: &gltf::Camera<'_>, world: &DMat4) {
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
    fn light(&mut self, node: &gltf::Node<'_>, index: usize, world: &DMat4) -> crate::Result<()> {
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
        let position = world.transform_point3(DVec3::ZERO);
        let direction = world
            .transform_vector3(DVec3::NEG_Z)
            .try_normalize()
            .ok_or_else(|| FormatError::invalid(self.path, format!("{what}: node transform collapses the −Z axis")))?;
        let light = PunctualLight {
            kind,
            name: json.name.clone(),
            position: position.to_array(),
            direction: direction.to_array(),
            color: json.color.map(f64::from),
            intensity: f64::from(json.intensity),
            inner_cone_angle: inner,
            outer_cone_angle: outer,
            range: json.range.map(f64::from),
        };
        light.validate().map_err(|e| FormatError::invalid(self.path, format!("{what}: {e}")))?;
        self.raw.lights.push(light);
        Ok(())
    }
}
