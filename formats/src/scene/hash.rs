//! The scene content hash: FNV-1a 64 (Fowler–Noll–Vo; Fowler, Noll and Vo, IETF draft
//! "The FNV Non-Cryptographic Hash Algorithm") over the little-endian bits of everything a
//! transport matrix depends on: geometry, attributes, materials and cameras, not lights.
//! Stages record it in sidecars and refuse inputs made from another scene. Not cryptographic:
//! it tells scenes apart, it does not resist forgery.

use super::types::Scene;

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

pub(super) fn content_hash(scene: &Scene) -> String {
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
