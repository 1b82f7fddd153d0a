//! Rays that share an origin ([`SceneAccel::shared_origin`]) get exactly the answers of
//! [`SceneAccel::occluded`], ray by ray: from surface points of a small scene (where the rays go
//! through a light buffer centred on the origin) towards random targets on other surfaces
//! (DTIT's segments), random directions with t = ∞ (transport's texels), and the cube's seams.

mod common;

use common::surface_point;
use formats::scene::Scene;
use glam::Vec3;
use trace::sampling::Rng;
use trace::SceneAccel;

/// A room of 12 wall triangles (a box seen from inside) with a floating slab and a tilted
/// quad: few triangles, so a shared origin with many rays uses a light buffer.
fn small_room() -> Scene {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut quad = |corners: [Vec3; 4]| {
        let base = positions.len() as u32;
        positions.extend(corners);
        triangles.push([base, base + 1, base + 2]);
        triangles.push([base, base + 2, base + 3]);
    };
    let (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
    for axis in 0..3 {
        for (side, sign) in [(lo, 1.0f32), (hi, -1.0)] {
            let (u, v) = (Vec3::AXES[(axis + 1) % 3], Vec3::AXES[(axis + 2) % 3]);
            let c = side[axis] * Vec3::AXES[axis];
            let (u, v) = if sign > 0.0 { (u, v) } else { (v, u) };
            quad([c - u - v, c + u - v, c + u + v, c - u + v]);
        }
    }
    quad([Vec3::new(-0.4, 0.1, -0.4), Vec3::new(0.4, 0.1, -0.4), Vec3::new(0.4, 0.1, 0.4), Vec3::new(-0.4, 0.1, 0.4)]);
    quad([Vec3::new(0.2, -0.8, 0.5), Vec3::new(0.9, -0.3, 0.5), Vec3::new(0.9, -0.3, 0.9), Vec3::new(0.2, -0.8, 0.9)]);
    let n = positions.len();
    Scene::from_triangles("room".into(), positions, Vec::new(), vec![[0.5; 3]; n], triangles).unwrap()
}

#[test]
fn shared_origin_rays_answer_as_the_bvh() {
    let scene = small_room();
    let accel = SceneAccel::build(&scene);
    let mut rng = Rng::for_stream(12, 0);
    let (mut buffered, mut blocked, mut rays) = (0, 0, 0);
    for _ in 0..60 {
        let receiver = surface_point(&scene, &accel, &mut rng);
        let origin = receiver.ray_origin(receiver.geometric_normal);
        let shared = accel.shared_origin(origin, 4096);
        buffered += usize::from(shared.uses_buffer());
        for k in 0..4096 {
            let (dir, t_max) = if k % 2 == 0 {
                let gather = surface_point(&scene, &accel, &mut rng);
                (gather.ray_origin(origin - gather.position) - origin, 1.0 - 1e-4)
            } else {
                let z = 2.0 * rng.next_f32() - 1.0;
                let phi = std::f32::consts::TAU * rng.next_f32();
                let r = (1.0 - z * z).max(0.0).sqrt();
                // Every 16th direction on a cube seam (two equal components).
                let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                (if k % 16 == 1 { Vec3::new(d.x, d.x.abs() * d.y.signum(), d.z) } else { d }, f32::INFINITY)
            };
            let expected = accel.occluded(origin, dir, t_max);
            assert_eq!(shared.occluded(dir, t_max), expected, "origin {origin}, dir {dir}, t_max {t_max}");
            blocked += usize::from(expected);
            rays += 1;
        }
    }
    assert_eq!(buffered, 60, "a 16-triangle room with 4096 rays per origin uses light buffers");
    // Both answers occur often enough for the comparison to mean something.
    assert!(blocked > rays / 20 && blocked < rays - rays / 20, "{blocked} of {rays} blocked");
    // Few rays per triangle: every ray walks the BVH.
    assert!(!accel.shared_origin(Vec3::ZERO, 100).uses_buffer());
}
