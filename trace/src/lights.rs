//! Direct lighting of diffuse points by punctual (point and spot) lights: the one
//! implementation every stage uses (DTIT's gather and view samples, relight, mc-render's
//! next-event estimation).
//!
//! Conventions (docs/CONVENTIONS.md, "Scenes and lights"): `intensity × color` is the radiant intensity I
//! (W/sr in the renderer's units, no photometric factor); a diffuse point of albedo ρ at
//! distance r, lit at incidence θ (against the interpolated shading normal, as the reference
//! renderer shades), leaves with radiance ρ/π · I · cos θ / r², times the spot factor. A spot
//! points along its `direction` (its node's −Z); its factor is 1 within `inner_cone_angle` of
//! the axis, 0 beyond `outer_cone_angle`, linear in the angle between (not the smooth curve
//! glTF suggests: the references use this one). A light with a `range` contributes nothing
//! beyond it (a hard cut-off: glTF leaves the window to the implementation, and no reference
//! scene sets a range).
//!
//! Visibility is one shadow ray per light from [`SurfacePoint::ray_origin`] to the light's
//! position (a segment, so nothing behind the light occludes), cast through the BVH
//! ([`shadowed`]) or, when many points are lit by one light position, through that light's
//! [`LightBuffer`] ([`shadowed_in`], the same ray against fewer triangles).

use crate::accel::{SceneAccel, SurfacePoint};
use crate::light_buffer::LightBuffer;
use formats::scene::{LightKind, PunctualLight};
use glam::{DVec3, Vec3};

/// The spot factor of `light` toward unit direction `to_point` (from the light to the lit
/// point): 1 inside the inner cone, 0 outside the outer cone, linear in the angle between.
/// Point lights give 1 everywhere.
pub fn spot_factor(light: &PunctualLight, to_point: DVec3) -> f64 {
    if light.kind == LightKind::Point {
        return 1.0;
    }
    let axis = DVec3::from(light.direction);
    let angle = axis.dot(to_point).clamp(-1.0, 1.0).acos();
    let (inner, outer) = (light.inner_cone_angle, light.outer_cone_angle);
    if angle <= inner {
        1.0
    } else if angle >= outer {
        0.0
    } else {
        (outer - angle) / (outer - inner)
    }
}

/// Radiant intensity (per colour channel) that `light` sends toward `point`:
/// `intensity × color × spot factor`, and zero beyond the light's `range`.
pub fn radiant_intensity(light: &PunctualLight, point: Vec3) -> [f64; 3] {
    radiant_intensity_with(light, point, |to_point| spot_factor(light, to_point))
}

/// [`radiant_intensity`] with the spot factor `spot` gives for the unit direction to the point.
fn radiant_intensity_with(light: &PunctualLight, point: Vec3, spot: impl FnOnce(DVec3) -> f64) -> [f64; 3] {
    let offset = point.as_dvec3() - DVec3::from(light.position);
    let distance = offset.length();
    if distance == 0.0 || light.range.is_some_and(|range| distance > range) {
        return [0.0; 3];
    }
    let factor = light.intensity * spot(offset / distance);
    light.color.map(|c| c * factor)
}

/// Light arriving at a surface point from one punctual light, before visibility.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Incident {
    /// Unit direction from the point to the light.
    pub direction: Vec3,
    /// Irradiance I · cos θ / r² per colour channel (θ against the given normal).
    pub irradiance: [f64; 3],
}

/// Unshadowed irradiance at `position` (unit `normal`) from `light`, or `None` when the light
/// is below the horizon, outside its cone or range, or at the point itself.
pub fn incident(light: &PunctualLight, position: Vec3, normal: Vec3) -> Option<Incident> {
    incident_with(light, position, normal, |to_point| spot_factor(light, to_point))
}

/// [`incident`] with a given spot factor in place of the one at `position`: for estimators
/// that average the factor over the footprint a sample stands for (relight's DTIT edge
/// samples), where the cone's edge varies much faster than cos θ / r².
pub fn incident_with_spot_factor(light: &PunctualLight, position: Vec3, normal: Vec3, factor: f64) -> Option<Incident> {
    incident_with(light, position, normal, |_| factor)
}

fn incident_with(
    light: &PunctualLight,
    position: Vec3,
    normal: Vec3,
    spot: impl FnOnce(DVec3) -> f64,
) -> Option<Incident> {
    let to_light = DVec3::from(light.position) - position.as_dvec3();
    let r2 = to_light.length_squared();
    if r2 == 0.0 || !r2.is_finite() {
        return None;
    }
    let direction = to_light / r2.sqrt();
    let cos_theta = normal.as_dvec3().dot(direction);
    if cos_theta <= 0.0 {
        return None;
    }
    let intensity = radiant_intensity_with(light, position, spot);
    if intensity.iter().all(|&i| i <= 0.0) {
        return None;
    }
    let scale = cos_theta / r2;
    Some(Incident { direction: direction.as_vec3(), irradiance: intensity.map(|i| i * scale) })
}

/// Where shadow rays toward `light` end: its position in f32.
pub fn light_target(light: &PunctualLight) -> Vec3 {
    DVec3::from(light.position).as_vec3()
}

/// `true` when the segment from `point` to the light's position is blocked.
pub fn shadowed(accel: &SceneAccel, point: &SurfacePoint, light: &PunctualLight, direction: Vec3) -> bool {
    let origin = point.ray_origin(direction);
    let target = light_target(light);
    // Unnormalised direction with t_max = 1: exactly the segment to the light.
    accel.occluded(origin, target - origin, 1.0)
}

/// [`shadowed`] answered by a light buffer built at the light's [`light_target`]: the same ray,
/// tested against the triangles of its direction cell only.
pub fn shadowed_in(buffer: &LightBuffer<'_>, point: &SurfacePoint, direction: Vec3) -> bool {
    buffer.occluded(point.ray_origin(direction))
}

/// Shadowed irradiance E = Σ I · cos θ / r² · V at a surface point from all `lights`
/// (θ against the shading normal), per colour channel.
pub fn direct_irradiance(accel: &SceneAccel, point: &SurfacePoint, lights: &[PunctualLight]) -> [f64; 3] {
    direct_irradiance_by(point, lights, |k, direction| shadowed(accel, point, &lights[k], direction))
}

/// [`direct_irradiance`] with visibility from `is_shadowed(k, direction)`, asked once per light
/// `k` that reaches the point (`direction`: unit, toward the light); e.g. [`shadowed_in`] with
/// light `k`'s buffer.
pub fn direct_irradiance_by(
    point: &SurfacePoint,
    lights: &[PunctualLight],
    is_shadowed: impl FnMut(usize, Vec3) -> bool,
) -> [f64; 3] {
    direct_irradiance_with(lights, |_, light| incident(light, point.position, point.shading_normal), is_shadowed)
}

/// [`direct_irradiance_by`] with each light's unshadowed light from `incident_of(k, light)`
/// instead of [`incident`] at the point (relight's DTIT edge samples give some a spot factor
/// averaged over their stratum).
pub fn direct_irradiance_with(
    lights: &[PunctualLight],
    mut incident_of: impl FnMut(usize, &PunctualLight) -> Option<Incident>,
    mut is_shadowed: impl FnMut(usize, Vec3) -> bool,
) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    for (k, light) in lights.iter().enumerate() {
        let Some(inc) = incident_of(k, light) else { continue };
        if !is_shadowed(k, inc.direction) {
            for (s, e) in sum.iter_mut().zip(inc.irradiance) {
                *s += e;
            }
        }
    }
    sum
}

/// Outgoing radiance of a diffuse point lit directly by `lights`: ρ/π · E with the point's
/// albedo ρ and the shadowed irradiance E of [`direct_irradiance`].
pub fn direct_diffuse(accel: &SceneAccel, point: &SurfacePoint, lights: &[PunctualLight]) -> [f32; 3] {
    diffuse_radiance(point.albedo, direct_irradiance(accel, point, lights))
}

/// Radiance ρ/π · E leaving a Lambertian surface of albedo ρ under irradiance E.
pub fn diffuse_radiance(albedo: [f32; 3], irradiance: [f64; 3]) -> [f32; 3] {
    [0, 1, 2].map(|c| (f64::from(albedo[c]) * std::f64::consts::FRAC_1_PI * irradiance[c]) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use formats::scene::Scene;
    use std::f64::consts::PI;
    use std::path::PathBuf;

    fn point_light(position: [f64; 3], intensity: f64) -> PunctualLight {
        PunctualLight::point(position, [1.0, 0.5, 0.25], intensity)
    }

    fn spot_down(inner: f64, outer: f64) -> PunctualLight {
        PunctualLight {
            kind: LightKind::Spot,
            direction: [0.0, -1.0, 0.0],
            inner_cone_angle: inner,
            outer_cone_angle: outer,
            color: [1.0; 3],
            ..point_light([0.0, 1.0, 0.0], 2.0)
        }
    }

    /// A 2×2 square at y = 0 facing +Y (albedo 0.5), and optionally a blocker square at
    /// y = 0.5 facing down.
    fn floor_scene(blocker: bool) -> (Scene, SceneAccel) {
        let mut positions = vec![
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, -1.0),
        ];
        let mut triangles = vec![[0, 1, 2], [0, 2, 3]];
        if blocker {
            let y = 0.5;
            positions.extend([
                Vec3::new(-0.2, y, -0.2),
                Vec3::new(0.2, y, -0.2),
                Vec3::new(0.2, y, 0.2),
                Vec3::new(-0.2, y, 0.2),
            ]);
            triangles.extend([[4, 5, 6], [4, 6, 7]]);
        }
        let albedo = vec![[0.5; 3]; positions.len()];
        let scene = Scene::from_triangles(PathBuf::from("floor"), positions, Vec::new(), albedo, triangles).unwrap();
        let accel = SceneAccel::build(&scene);
        (scene, accel)
    }

    fn floor_point(scene: &Scene, accel: &SceneAccel, x: f32, z: f32) -> SurfacePoint {
        let hit = accel.intersect(Vec3::new(x, 2.0, z), Vec3::NEG_Y, f32::INFINITY).unwrap();
        let p = accel.surface_point(scene, &hit);
        assert!(p.position.y.abs() < 1e-6 && p.shading_normal.y > 0.999);
        p
    }

    #[test]
    fn spot_factor_is_one_inside_zero_outside_linear_between() {
        let spot = spot_down(0.2, 0.6);
        let at = |angle: f64| spot_factor(&spot, DVec3::new(angle.sin(), -angle.cos(), 0.0));
        assert_eq!(at(0.0), 1.0);
        assert_eq!(at(0.19), 1.0);
        assert!((at(0.4) - 0.5).abs() < 1e-9, "middle: {}", at(0.4));
        assert!((at(0.3) - 0.75).abs() < 1e-9, "quarter: {}", at(0.3));
        assert_eq!(at(0.6), 0.0);
        assert_eq!(at(1.2), 0.0);
        // Behind the spot.
        assert_eq!(spot_factor(&spot, DVec3::Y), 0.0);
        // A point light ignores its direction and cone.
        assert_eq!(spot_factor(&point_light([0.0; 3], 1.0), DVec3::Y), 1.0);
    }

    #[test]
    fn radiant_intensity_is_intensity_times_color_and_range_cuts_off() {
        let mut light = point_light([0.0, 1.0, 0.0], 4.0);
        assert_eq!(radiant_intensity(&light, Vec3::ZERO), [4.0, 2.0, 1.0]);
        light.range = Some(0.5);
        assert_eq!(radiant_intensity(&light, Vec3::ZERO), [0.0; 3]);
    }

    #[test]
    fn inverse_square_law_and_cosine() {
        let (scene, accel) = floor_scene(false);
        let p = floor_point(&scene, &accel, 0.0, 0.0);
        // Straight above at heights h: L = ρ/π · I / h².
        for h in [0.25, 0.5, 1.0, 2.0] {
            let light = point_light([0.0, h, 0.0], 3.0);
            let got = direct_diffuse(&accel, &p, &[light]);
            let want = 0.5 / PI * 3.0 / (h * h);
            for (c, colour) in [1.0, 0.5, 0.25].into_iter().enumerate() {
                let w = want * colour;
                assert!((f64::from(got[c]) - w).abs() < 1e-5 * w, "h={h} channel {c}: {} vs {w}", got[c]);
            }
        }
        // Off to the side at distance d and incidence θ: cos θ / d².
        let theta = 1.0f64;
        let d = 1.5;
        let light = point_light([d * theta.sin(), d * theta.cos(), 0.0], 3.0);
        let got = direct_diffuse(&accel, &p, &[light]);
        let want = 0.5 / PI * 3.0 * theta.cos() / (d * d);
        assert!((f64::from(got[0]) - want).abs() < 1e-5 * want, "{} vs {want}", got[0]);
        // Below the horizon: nothing.
        let below = point_light([0.3, -0.5, 0.0], 3.0);
        assert_eq!(direct_diffuse(&accel, &p, &[below]), [0.0; 3]);
        // Two lights add.
        let a = point_light([0.0, 1.0, 0.0], 1.0);
        let b = point_light([0.0, 0.5, 0.0], 1.0);
        let both = direct_diffuse(&accel, &p, &[a.clone(), b.clone()])[0];
        let sum = direct_diffuse(&accel, &p, &[a])[0] + direct_diffuse(&accel, &p, &[b])[0];
        assert!((both - sum).abs() < 1e-6 * sum);
    }

    #[test]
    fn spot_light_on_the_floor_follows_the_factor() {
        let (scene, accel) = floor_scene(false);
        let spot = spot_down(0.2, 0.6);
        // A floor point seen from (0, 1, 0) at angle γ: x = tan γ.
        for (gamma, factor) in [(0.1f64, 1.0), (0.4, 0.5), (0.7, 0.0)] {
            let p = floor_point(&scene, &accel, gamma.tan() as f32, 0.0);
            let r2 = 1.0 + gamma.tan().powi(2);
            let want = 0.5 / PI * 2.0 * factor * gamma.cos() / r2;
            let got = f64::from(direct_diffuse(&accel, &p, std::slice::from_ref(&spot))[0]);
            assert!((got - want).abs() < 1e-5 * want.max(1e-3), "γ={gamma}: {got} vs {want}");
        }
    }

    #[test]
    fn shadowed_points_get_nothing_unshadowed_ones_everything() {
        let (scene, accel) = floor_scene(true);
        let light = point_light([0.0, 1.0, 0.0], 1.0);
        let under = floor_point_below_blocker(&scene, &accel);
        assert_eq!(direct_diffuse(&accel, &under, std::slice::from_ref(&light)), [0.0; 3]);
        let open = floor_point(&scene, &accel, 0.8, 0.8);
        let r2 = 0.64 + 0.64 + 1.0f64;
        let want = 0.5 / PI * (1.0 / r2.sqrt()) / r2;
        let got = f64::from(direct_diffuse(&accel, &open, std::slice::from_ref(&light))[0]);
        assert!((got - want).abs() < 1e-5 * want, "{got} vs {want}");
        // A light between the blocker and the floor is not shadowed by it (segment only).
        let low = point_light([0.0, 0.25, 0.0], 1.0);
        assert!(direct_diffuse(&accel, &under, &[low])[0] > 0.0);
    }

    /// The floor point under the blocker's centre (found by a ray from below the blocker,
    /// which is one-sided only for shading: the BVH hits both sides).
    fn floor_point_below_blocker(scene: &Scene, accel: &SceneAccel) -> SurfacePoint {
        let hit = accel.intersect(Vec3::new(0.0, 0.25, 0.0), Vec3::NEG_Y, f32::INFINITY).unwrap();
        accel.surface_point(scene, &hit)
    }
}
