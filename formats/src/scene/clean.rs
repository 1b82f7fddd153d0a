//! The flattened scene before cleaning, what every loader produces, and the cleaning that turns
//! it into a [`Scene`] (the rules are in the [module docs](super)): bad indices and non-finite
//! values refused naming the first one, degenerate triangles dropped and counted, missing
//! normals computed as the area-weighted average of adjacent face normals (the unnormalised
//! cross products summed), vertices no triangle uses given a zero normal, and the content hash.

use glam::{DMat3, DVec3, Vec3};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use super::camera::Camera;
use super::hash::content_hash;
use super::light::PunctualLight;
use super::types::{Material, Scene, SceneRepairs, SceneWarnings};
use crate::FormatError;

#[derive(Default)]
pub(super) struct RawScene {
    pub(super) positions: Vec<Vec3>,
    /// The file's normal of each vertex (after the node transform), or what is wrong with it.
    pub(super) normals: Vec<GivenNormal>,
    pub(super) albedo: Vec<[f32; 3]>,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) triangle_material: Vec<u32>,
    pub(super) materials: Vec<Material>,
    pub(super) cameras: Vec<Camera>,
    pub(super) lights: Vec<PunctualLight>,
    pub(super) skipped: Vec<String>,
}

/// Wall time of each stage of [`Scene::load_timed`](super::Scene::load_timed).
#[derive(Clone, Copy, Debug, Default)]
pub struct LoadTimes {
    /// Reading the file and what it refers to, and parsing (glTF JSON, buffers, images; all of
    /// an OBJ's loading).
    pub read: Duration,
    /// Walking the glTF nodes: accessors read, transformed into world space, appended.
    pub flatten: Duration,
    /// Checks, degenerate triangles, normals ([`RawScene::finish`]).
    pub clean: Duration,
    /// The content hash.
    pub hash: Duration,
}

impl RawScene {
    /// Refuses bad indices and non-finite values, drops degenerate triangles, completes the
    /// normals, hashes.
    pub(super) fn finish(self, source: PathBuf) -> crate::Result<Scene> {
        self.finish_timed(source, &mut LoadTimes::default())
    }

    /// [`RawScene::finish`], timing cleaning and hashing into `times`.
    pub(super) fn finish_timed(self, source: PathBuf, times: &mut LoadTimes) -> crate::Result<Scene> {
        let start = Instant::now();
        let RawScene { positions, normals, albedo, triangles, triangle_material, materials, cameras, lights, skipped } =
            self;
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
        check_finite(&source, &positions, &normals, &albedo, &materials)?;

        let mut kept = Vec::with_capacity(triangles.len());
        let mut kept_material = Vec::with_capacity(triangles.len());
        let mut degenerate_triangles = 0;
        for (tri, &m) in triangles.iter().zip(&triangle_material) {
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
                format!("no triangles left ({} in the file, {degenerate_triangles} degenerate)", triangles.len()),
            ));
        }

        let mut used = vec![false; n];
        for &v in kept.iter().flatten() {
            used[v as usize] = true;
        }
        let normals_recomputed =
            normals.iter().zip(&used).filter(|(g, &used)| used && matches!(g, GivenNormal::Unusable)).count();
        let normals = complete_normals(&positions, &normals, &kept, &used);
        let repairs = SceneRepairs {
            degenerate_triangles,
            normals_recomputed,
            vertices_without_triangles: used.iter().filter(|u| !**u).count(),
        };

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
            warnings: SceneWarnings { repairs, skipped },
            content_hash: String::new(),
        };
        times.clean = start.elapsed();
        let start = Instant::now();
        scene.content_hash = content_hash(&scene);
        times.hash = start.elapsed();
        Ok(scene)
    }
}

/// The normal a file gives a vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum GivenNormal {
    /// The file gives none: computed from the faces.
    Absent,
    /// A NaN or infinite value in the file: refused.
    NonFinite([f32; 3]),
    /// Finite in the file but of no direction once transformed (zero, or a node transform that
    /// collapses it): recomputed from the faces, and counted.
    Unusable,
    /// Unit length.
    Unit(Vec3),
}

impl GivenNormal {
    /// The file's normal `file`, transformed by the normal matrix `transform` (the inverse
    /// transpose of the node's linear part; identity for OBJ) and normalised in f64.
    pub(super) fn from_file(file: [f32; 3], transform: &DMat3) -> GivenNormal {
        if !file.iter().all(|x| x.is_finite()) {
            return GivenNormal::NonFinite(file);
        }
        match (*transform * DVec3::from(file.map(f64::from))).try_normalize() {
            Some(n) => GivenNormal::Unit(n.as_vec3()),
            None => GivenNormal::Unusable,
        }
    }
}

/// Refuses the first NaN or infinite position, normal, albedo (or negative albedo) or material
/// factor, naming the vertex (or material) and how many vertices share the problem: such a value
/// has no meaningful repair (a vertex moved to the origin would be lit as a point floating
/// there).
fn check_finite(
    source: &Path,
    positions: &[Vec3],
    normals: &[GivenNormal],
    albedo: &[[f32; 3]],
    materials: &[Material],
) -> crate::Result<()> {
    let n = positions.len();
    let refuse = |bad: &[usize], what: &str, value: String, why: &str| {
        FormatError::non_finite(
            source,
            format!("{} of {n} vertices have {what} (the first is vertex {}: {value}); {why}", bad.len(), bad[0]),
        )
    };
    let bad: Vec<usize> = (0..n).filter(|&v| !positions[v].is_finite()).collect();
    if let Some(&first) = bad.first() {
        let why = "a NaN or infinite position (in the file, or made by a node transform) cannot be traced";
        return Err(refuse(&bad, "a NaN or infinite position", format!("{:?}", positions[first].to_array()), why));
    }
    let bad: Vec<usize> = (0..n).filter(|&v| matches!(normals[v], GivenNormal::NonFinite(_))).collect();
    if let Some(&first) = bad.first() {
        let value = match normals[first] {
            GivenNormal::NonFinite(value) => value,
            _ => unreachable!("filtered above"),
        };
        let why = "fix the normals, or leave them out to have them computed from the faces";
        return Err(refuse(&bad, "a NaN or infinite normal", format!("{value:?}"), why));
    }
    let bad: Vec<usize> = (0..n).filter(|&v| !albedo[v].iter().all(|a| a.is_finite() && *a >= 0.0)).collect();
    if let Some(&first) = bad.first() {
        let why = "the albedo (base colour factor × vertex colour × texture) must be finite and ≥ 0";
        return Err(refuse(&bad, "a NaN, infinite or negative albedo", format!("{:?}", albedo[first]), why));
    }
    for (i, m) in materials.iter().enumerate() {
        let factors = [m.base_color[0], m.base_color[1], m.base_color[2], m.roughness, m.metallic];
        if !factors.iter().all(|x| x.is_finite()) {
            return Err(FormatError::non_finite(
                source,
                format!(
                    "material {i} {:?}: base colour {:?}, roughness {}, metallic {}: every factor must be finite",
                    m.name, m.base_color, m.roughness, m.metallic
                ),
            ));
        }
    }
    Ok(())
}

/// (b − a) × (c − a) in f64: twice the area, along the counter-clockwise front normal.
fn face_cross(a: Vec3, b: Vec3, c: Vec3) -> DVec3 {
    let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    (b - a).cross(c - a)
}

/// Per vertex: the file's unit normal where it has one, else the area-weighted average of the
/// adjacent kept faces' normals (the sum of their unnormalised cross products, whose length is
/// twice the area); zero for a vertex no kept triangle uses (`used`), whatever the file says:
/// it has no surface around it, and every stage gives a zero-normal vertex a zero (black) row
/// rather than lighting it as a point floating in space.
fn complete_normals(positions: &[Vec3], given: &[GivenNormal], triangles: &[[u32; 3]], used: &[bool]) -> Vec<Vec3> {
    let mut sum = vec![DVec3::ZERO; positions.len()];
    if given.iter().any(|g| !matches!(g, GivenNormal::Unit(_))) {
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
        .zip(used)
        .map(|((g, s), &used)| match g {
            _ if !used => Vec3::ZERO,
            GivenNormal::Unit(n) => *n,
            // The adjacent faces have area but may cancel (two opposite faces): +Y, as before.
            _ => s.try_normalize().map_or(Vec3::Y, |n| n.as_vec3()),
        })
        .collect()
}
