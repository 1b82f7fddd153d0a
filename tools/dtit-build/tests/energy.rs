//! Energy of the transfer kernel in a closed box (a white-furnace test): every direction from
//! a point inside a closed cube meets a wall, so every row of F and K sums to exactly 1 (all
//! gathers emitting B = 1). The kernel ([`dtit_build::kernel`]) is unbiased, so the mean row sum
//! is 1 up to gather-placement noise — also at receivers right at a crease, where a bounded
//! point-to-disk kernel A cos cos / (π r² + A) loses a large share.

use dtit_build::gathers::{self, Gathers};
use dtit_build::kernel::accumulate_row;
use formats::scene::Scene;
use glam::Vec3;
use rayon::prelude::*;
use std::path::PathBuf;
use trace::sampling::Rng;
use trace::{SceneAccel, SurfacePoint};

/// The unit cube, faces inward, `cells`² quads (two triangles each) per face.
fn closed_box(cells: usize) -> Scene {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    // (corner, u, v) with u × v pointing into the box.
    for (o, u, v) in [(Vec3::ZERO, z, x), (y, x, z), (Vec3::ZERO, x, y), (z, y, x), (Vec3::ZERO, y, z), (x, z, y)] {
        let base = positions.len() as u32;
        for j in 0..=cells {
            for i in 0..=cells {
                positions.push(o + u * (i as f32 / cells as f32) + v * (j as f32 / cells as f32));
            }
        }
        let at = |i: usize, j: usize| base + (j * (cells + 1) + i) as u32;
        for j in 0..cells {
            for i in 0..cells {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
    }
    Scene::from_triangles(PathBuf::from("closed-box"), positions, Vec::new(), Vec::new(), triangles).unwrap()
}

/// The surface point on the box wall at `position` (on a face, with inward normal `normal`).
fn wall_point(scene: &Scene, accel: &SceneAccel, position: Vec3, normal: Vec3) -> SurfacePoint {
    let hit = accel.intersect(position + 0.01 * normal, -normal, 1.0).expect("the wall is there");
    accel.surface_point(scene, &hit)
}

/// `count` receivers on random faces: uniform over the face, or (`band` > 0) within `band`
/// of one of the face's four edges, i.e. of a crease.
fn receivers(scene: &Scene, accel: &SceneAccel, count: usize, band: f32, seed: u64) -> Vec<SurfacePoint> {
    let mut rng = Rng::for_stream(seed, 0);
    (0..count)
        .map(|_| {
            let axis = (rng.next_u32() % 3) as usize;
            let high = rng.next_u32() % 2 == 1;
            let (mut s, mut t) = (rng.next_f32(), rng.next_f32());
            if band > 0.0 {
                // Distance `d` from edge s = 0, s = 1, t = 0 or t = 1.
                let d = band * rng.next_f32();
                match rng.next_u32() % 4 {
                    0 => s = d,
                    1 => s = 1.0 - d,
                    2 => t = d,
                    _ => t = 1.0 - d,
                }
            }
            let mut p = [0.0f32; 3];
            p[axis] = if high { 1.0 } else { 0.0 };
            p[(axis + 1) % 3] = s.clamp(1e-4, 1.0 - 1e-4);
            p[(axis + 2) % 3] = t.clamp(1e-4, 1.0 - 1e-4);
            let mut n = [0.0f32; 3];
            n[axis] = if high { -1.0 } else { 1.0 };
            wall_point(scene, accel, Vec3::from(p), Vec3::from(n))
        })
        .collect()
}

fn row_sums(accel: &SceneAccel, gathers: &Gathers, receivers: &[SurfacePoint]) -> Vec<f64> {
    receivers
        .par_iter()
        .map(|x| {
            let mut row = vec![0.0; gathers.len()];
            accumulate_row(accel, x, gathers, 1.0, &mut row);
            row.iter().sum()
        })
        .collect()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The regularised point-to-disk kernel's row sum (no shadows: the box is convex), the
/// contrast that shows the test can see a biased kernel.
fn disk_kernel_row_sum(x: &SurfacePoint, gathers: &Gathers) -> f64 {
    gathers
        .points
        .iter()
        .map(|g| {
            let d = (g.position - x.position).as_dvec3();
            let r2 = d.length_squared();
            if r2 == 0.0 {
                return 0.0;
            }
            let dir = d / r2.sqrt();
            let (cr, cg) = (x.shading_normal.as_dvec3().dot(dir), -g.shading_normal.as_dvec3().dot(dir));
            if cr <= 0.0 || cg <= 0.0 {
                0.0
            } else {
                gathers.area * cr * cg / (std::f64::consts::PI * r2 + gathers.area)
            }
        })
        .sum()
}

#[test]
fn closed_box_rows_sum_to_one_everywhere_including_creases() {
    let scene = closed_box(8);
    let accel = SceneAccel::build(&scene);
    let gathers = gathers::place(&scene, &accel, 1024, 7).unwrap();
    let area: f64 = gathers.area * gathers.len() as f64;
    assert!((area - 6.0).abs() < 1e-6, "the gathers stand for the box's area: {area}");
    // Every triangle is shared out whole among the strata.
    let mut share = vec![0.0f64; scene.triangles.len()];
    for g in 0..gathers.len() {
        let stratum: f64 = gathers.patch(g).iter().map(|p| p.weight).sum::<f64>() * 6.0 / scene.triangles.len() as f64;
        assert!((stratum - gathers.area).abs() < 1e-9, "gather {g}'s stratum holds {stratum}, not {}", gathers.area);
        for p in gathers.patch(g) {
            let t = scene
                .triangles
                .iter()
                .position(|t| t.map(|v| scene.positions[v as usize].as_dvec3()) == p.vertices)
                .unwrap();
            share[t] += p.weight;
        }
    }
    assert!(
        share.iter().all(|s| (s - 1.0).abs() < 1e-9),
        "triangle shares {:?}",
        share.iter().find(|s| (*s - 1.0).abs() >= 1e-9)
    );

    let spacing = gathers.area.sqrt() as f32;
    let uniform = receivers(&scene, &accel, 400, 0.0, 1);
    let crease = receivers(&scene, &accel, 400, 0.5 * spacing, 2);
    let (f_uniform, f_crease) = (row_sums(&accel, &gathers, &uniform), row_sums(&accel, &gathers, &crease));
    let k = row_sums(&accel, &gathers, &gathers.points);
    let disk_crease = mean(&crease.iter().map(|x| disk_kernel_row_sum(x, &gathers)).collect::<Vec<_>>());
    let (mu, mc, mk) = (mean(&f_uniform), mean(&f_crease), mean(&k));
    println!("mean row sums: uniform receivers {mu:.4}, within ½ spacing of a crease {mc:.4}, gathers (K) {mk:.4}; point-to-disk kernel at the creases {disk_crease:.4}");
    // Measured over gather seeds 1..=6: the three means lie within 0.25 % of 1 (a 4× margin
    // below); the point-to-disk kernel gives 0.72–0.74 at the creases.
    for (what, m) in [("uniform", mu), ("crease", mc), ("K", mk)] {
        assert!((m - 1.0).abs() < 0.01, "{what}: mean row sum {m}, want 1");
    }
    assert!(disk_crease < 0.9, "the biased kernel's crease rows sum to {disk_crease}");
    // No row strays far: the far field's point form is bounded, the near field exact
    // (largest deviation 0.032–0.048 over those seeds).
    let worst = f_uniform.iter().chain(&f_crease).chain(&k).map(|s| (s - 1.0).abs()).fold(0.0, f64::max);
    assert!(worst < 0.1, "a row sum is {worst} away from 1");
}
