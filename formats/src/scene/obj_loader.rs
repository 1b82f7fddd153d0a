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
    let text = std::fs::read(path).map_err(|e| FormatError::io(path, e))?;
    check_obj(&text).map_err(|what| FormatError::invalid(path, format!("OBJ: {what}")))?;
    // What went wrong with the MTL, in our words where `check_mtl` found it.
    let mtl_problem = std::cell::RefCell::new(None);
    let load_mtl = |name: &Path| {
        // Resolved as `tobj::load_obj` resolves it: beside the OBJ.
        let mtl_path = path.parent().map_or_else(|| name.to_owned(), |dir| dir.join(name));
        let bytes = std::fs::read(&mtl_path).map_err(|e| {
            *mtl_problem.borrow_mut() = Some(format!("{}: {e}", mtl_path.display()));
            tobj::LoadError::OpenFileFailed
        })?;
        check_mtl(&bytes).map_err(|what| {
            *mtl_problem.borrow_mut() = Some(format!("{}: {what}", mtl_path.display()));
            tobj::LoadError::MaterialParseError
        })?;
        tobj::load_mtl_buf(&mut &bytes[..])
    };
    let (models, mtl) = tobj::load_obj_buf(&mut &text[..], &options, load_mtl)
        .map_err(|e| FormatError::invalid(path, format!("OBJ: {e}")))?;
    let mut raw = RawScene::default();
    let obj_materials = match mtl {
        Ok(m) => m,
        Err(e) => {
            let e = mtl_problem.take().unwrap_or_else(|| e.to_string());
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

/// A line's first word and the rest, `None` for a line `tobj` would mis-slice: it cuts the
/// keyword off by byte count, which splits a character after non-ASCII leading white space.
fn words(line: &str) -> Result<Option<(&str, std::str::SplitWhitespace<'_>)>, String> {
    if line.starts_with(|c: char| c.is_whitespace() && !c.is_ascii()) {
        return Err("starts with non-ASCII white space".into());
    }
    let mut words = line.split_whitespace();
    Ok(words.next().map(|first| (first, words)))
}

/// Checks what `tobj` computes unchecked: every face, line and point index must name one of
/// the file's vertices, texture coordinates and normals (`tobj` multiplies an index by 3
/// without an overflow check before its own bounds check). Lines that are not UTF-8 are left
/// to `tobj`, which refuses them.
fn check_obj(text: &[u8]) -> Result<(), String> {
    let lines = || text.split(|&b| b == b'\n').map(|l| std::str::from_utf8(l).unwrap_or(""));
    let mut counts = [0u64; 3];
    for line in lines() {
        if let Ok(Some((first, _))) = words(line) {
            match first {
                "v" => counts[0] += 1,
                "vt" => counts[1] += 1,
                "vn" => counts[2] += 1,
                _ => {}
            }
        }
    }
    // Negative indices count back from the vertices defined so far.
    let mut so_far = [0u64; 3];
    for (n, line) in lines().enumerate() {
        let Some((first, rest)) = words(line).map_err(|e| format!("line {}: {e}", n + 1))? else { continue };
        match first {
            "v" => {
                so_far[0] += 1;
                continue;
            }
            "vt" => {
                so_far[1] += 1;
                continue;
            }
            "vn" => {
                so_far[2] += 1;
                continue;
            }
            "f" | "l" | "p" => {}
            _ => continue,
        }
        for vertex in rest {
            let kinds = [("vertex", "vertices"), ("texture coordinate", "texture coordinates"), ("normal", "normals")];
            for (k, part) in vertex.split('/').enumerate().take(3) {
                let Ok(index) = part.parse::<i64>() else { continue };
                let limit = if index < 0 { so_far[k] } else { counts[k] };
                if index == 0 || index.unsigned_abs() > limit {
                    let (kind, plural) = kinds[k];
                    let has = if index < 0 {
                        format!("{limit} {plural} precede it")
                    } else {
                        format!("the file has {limit} {plural}")
                    };
                    return Err(format!("line {}: {kind} index {index} is out of range ({has})", n + 1));
                }
            }
        }
    }
    Ok(())
}

/// Checks what `tobj` unwraps: a colour (`Ka`, `Kd`, `Ks`, `Ke`) must have three numbers.
fn check_mtl(text: &[u8]) -> Result<(), String> {
    for (n, line) in text.split(|&b| b == b'\n').enumerate() {
        let Ok(line) = std::str::from_utf8(line) else { continue };
        let Some((first, rest)) = words(line).map_err(|e| format!("line {}: {e}", n + 1))? else { continue };
        if matches!(first, "Ka" | "Kd" | "Ks" | "Ke") && rest.take(3).filter(|w| w.parse::<f32>().is_ok()).count() < 3 {
            return Err(format!("line {}: {first} needs three numbers (r g b), found {:?}", n + 1, line.trim()));
        }
    }
    Ok(())
}
