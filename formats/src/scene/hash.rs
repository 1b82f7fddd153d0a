//! The scene content hash: FNV-1a 64 (Fowler–Noll–Vo; Fowler, Noll and Vo, IETF draft
//! "The FNV Non-Cryptographic Hash Algorithm") over the little-endian bits of everything a
//! transport matrix depends on: geometry, attributes, materials and cameras, not lights.
//! Stages record it in sidecars and refuse inputs made from another scene. Not cryptographic:
//! it tells scenes apart, it does not resist forgery.

use super::types::Scene;

use crate::hash::Fnv1a64;

pub(super) fn content_hash(scene: &Scene) -> String {
    let mut h = Fnv1a64::new();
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
    h.hex()
}
