//! The flattened scene before cleaning, what every loader produces, and the cleaning that turns
//! it into a [`Scene`]: bad vertices and triangles dropped and counted, missing normals
//! computed as the area-weighted average of adjacent face normals (the unnormalised cross
//! products summed), and the content hash.

use glam::{DVec3, Vec3};
use std::path::PathBuf;

use super::camera::Camera;
use super::hash::content_hash;
use super::light::PunctualLight;
use super::types::{Material, Scene, SceneWarnings};
use crate::FormatError;

#[derive(Default)]
pub(super) struct RawScene {
    pub(super) positions: Vec<Vec3>,
    /// `None` where the file gives no (usable) normal: computed from the faces.
    pub(super) normals: Vec<Option<Vec3>>,
    pub(super) albedo: Vec<[f32; 3]>,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) triangle_material: Vec<u32>,
    pub(super) materials: Vec<Material>,
    pub(super) cameras: Vec<Camera>,
    pub(super) lights: Vec<PunctualLight>,
    pub(super) skipped: Vec<String>,
}

impl RawScene {
    /// Drops bad vertices and triangles, completes the normals, hashes.
    pub(super) fn finish(self, source: PathBuf) -> crate::Result<Scene> {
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
pub(super) fn usable_normal(n: DVec3) -> Option<Vec3> {
    n.try_normalize().map(|n| n.as_vec3())
}
