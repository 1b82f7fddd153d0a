//! Helpers shared by the trace integration tests.

use formats::scene::Scene;
use trace::sampling::Rng;
use trace::{SceneAccel, SurfacePoint};

/// A uniformly chosen triangle of `scene` and a uniform point of it, as the accel interpolates
/// it (its ray origins offset for either side).
pub fn surface_point(scene: &Scene, accel: &SceneAccel, rng: &mut Rng) -> SurfacePoint {
    let t = (rng.next_f32() * scene.triangles.len() as f32) as usize % scene.triangles.len();
    let (mut b1, mut b2) = (rng.next_f32(), rng.next_f32());
    if b1 + b2 > 1.0 {
        (b1, b2) = (1.0 - b1, 1.0 - b2);
    }
    accel.surface_point(scene, &trace::Hit { t: 1.0, triangle: t as u32, b1, b2 })
}
