//! Where the samples of a DTIT model lie: a triangle and barycentric weights. The model stores
//! locations, not points, so relighting rebuilds exactly the precompute's surface points
//! (position, error bound, normals, albedo) from the scene it checks the hash of.

use formats::scene::Scene;
use trace::{Hit, SceneAccel, SurfacePoint};

/// A point on a triangle of the flattened scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceLocation {
    /// Index into `Scene::triangles`.
    pub triangle: u32,
    /// Barycentric weights of the triangle's 2nd and 3rd vertex.
    pub b1: f32,
    pub b2: f32,
}

impl SurfaceLocation {
    /// The interpolated surface point (as a ray hit there would see it).
    pub fn point(&self, scene: &Scene, accel: &SceneAccel) -> SurfacePoint {
        let hit = Hit { t: 0.0, triangle: self.triangle, b1: self.b1, b2: self.b2 };
        accel.surface_point(scene, &hit)
    }

    pub(crate) fn from_hit(hit: &Hit) -> SurfaceLocation {
        SurfaceLocation { triangle: hit.triangle, b1: hit.b1, b2: hit.b2 }
    }
}
