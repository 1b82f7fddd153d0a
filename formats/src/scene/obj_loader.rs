//! OBJ + MTL (via tobj, triangulated): positions, normals (computed when the file has none),
//! `Kd` as albedo (default [`DEFAULT_ALBEDO`]). tobj numbers each object's vertices in the
//! order the faces first use them (one vertex per distinct position/normal pair), so OBJ vertex
//! rows follow that order. No camera, no lights.

use glam::{DMat3, Vec3};
use std::path::Path;

use super::clean::{GivenNormal, RawScene};
use super::types::{Material, DEFAULT_ALBEDO};
use crate::FormatError;

pub(super) fn load(path: &Path) -> crate::Result<RawScene> {
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, mtl) = tobj::load_obj(path, &options).map_err(|e| FormatError::invalid(path, format!("OBJ: {e}")))?;
    let mut raw = RawScene::default();
    let obj_materials = match mtl {
        Ok(m) => m,
        Err(e) => {
            raw.skipped.push(format!("MTL: {e} (all faces use the default albedo {:?})", DEFAULT_ALBEDO));
            Vec::new()
        }
    };
    raw.materials =
        obj_materials.iter().map(|m| Material::lambertian(&m.name, m.diffuse.unwrap_or(DEFAULT_ALBEDO))).collect();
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
            let n = mesh
                .normals
                .get(3 * i..3 * i + 3)
                .map_or(GivenNormal::Absent, |n| GivenNormal::from_file([n[0], n[1], n[2]], &DMat3::IDENTITY));
            raw.normals.push(n);
            raw.albedo.push(albedo);
        }
        if let Some(&bad) = mesh.indices.iter().find(|&&i| i as usize >= count) {
            return Err(FormatError::invalid(
                path,
                format!("{what}: vertex index {bad} out of range ({count} vertices)"),
            ));
        }
        for t in mesh.indices.chunks_exact(3) {
            raw.triangles.push([t[0] + base, t[1] + base, t[2] + base]);
            raw.triangle_material.push(material);
        }
    }
    Ok(raw)
}
