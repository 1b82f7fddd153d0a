//! BVH over the scene's triangles (obvhs) and the ray queries on it.
//!
//! Ray origins on a surface are offset along the geometric normal by a bound on the
//! floating-point error of the point (pbrt-v4, `OffsetRayOrigin`, §6.8.6), so shadow rays
//! neither self-intersect nor leak at any scene scale (translated by 1e5, scaled by 1e-3).

use formats::scene::Scene;
use glam::Vec3;

/// A ray–triangle hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Index into `Scene::triangles`.
    pub triangle: u32,
    /// Barycentric weights of the triangle's 2nd and 3rd vertex (the 1st is 1 − b1 − b2).
    pub b1: f32,
    pub b2: f32,
}

/// What a hit sees: position, normals and albedo interpolated from the vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub position: Vec3,
    /// Unit geometric (face) normal, on the side of the front face (counter-clockwise winding).
    pub geometric_normal: Vec3,
    /// Unit interpolated vertex normal.
    pub shading_normal: Vec3,
    pub albedo: [f32; 3],
    pub triangle: u32,
    /// Barycentric weights of the three vertices.
    pub weights: [f32; 3],
}

/// The acceleration structure over a scene's triangles.
pub struct SceneAccel {
    _private: (),
}

impl SceneAccel {
    /// Builds the BVH over all triangles of `scene`.
    pub fn build(scene: &Scene) -> SceneAccel {
        todo!("{}", scene.triangles.len())
    }
    /// Closest hit with t in (0, t_max).
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        todo!("{origin} {dir} {t_max}")
    }
    /// `true` if anything is hit with t in (0, t_max) (any-hit, early exit).
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        todo!("{origin} {dir} {t_max}")
    }
    /// Interpolated attributes at a hit.
    pub fn surface_point(&self, scene: &Scene, hit: &Hit) -> SurfacePoint {
        todo!("{} {hit:?}", scene.triangles.len())
    }
    /// Number of rays cast so far by this accel (all threads), for rays/s statistics.
    pub fn rays_cast(&self) -> u64 {
        todo!()
    }
}

/// A ray origin for leaving a surface point `p` (geometric normal `ng`) in direction `dir`:
/// `p` pushed to the side of `ng` that `dir` points to by a conservative bound on the
/// floating-point error of `p` (scale-relative), so no self-intersection at any scale.
pub fn offset_ray_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    todo!("{p} {ng} {dir}")
}

/// Origin for rays leaving mesh vertex `v` of `scene` (shading normal `n`): like
/// [`offset_ray_origin`] but with a bound that also covers the vertex's adjacent triangles.
pub fn vertex_ray_origin(scene: &Scene, v: usize, dir: Vec3) -> Vec3 {
    todo!("{} {v} {dir}", scene.positions.len())
}
