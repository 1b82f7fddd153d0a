//! Connected strata (`dtit-build --gather-strata connected`, issue 14's spot-light indirect):
//! the area line is a permutation of the triangles along which consecutive triangles touch
//! except between separate objects, and near the walls' feet, where a spot's pool of light
//! meets them, the stratum-constant radiosity the transfer assumes (each stratum's exact form
//! factor times its mean radiance) matches a brute-force integral of the reflected direct
//! radiance over every triangle cut into 16 parts — where the scene order's strata, split at
//! every row end into a cell at the wall's foot and one at its top, leave it dark.

mod common;

use common::spot_down;
use dtit_build::gathers::{self, Gathers, PatchPiece};
use dtit_build::kernel::point_to_triangle;
use dtit_build::StrataOrder;
use formats::scene::{PunctualLight, Scene};
use glam::DVec3;
use std::path::Path;
use trace::lights::direct_diffuse;
use trace::{Hit, SceneAccel};

fn cornell() -> Scene {
    Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell_box.gltf")).unwrap()
}

/// The Cornell spot asset's cone (0.45–0.6 rad) straight down from under the ceiling: it lights
/// the floor and only the feet of the walls, on the cone's ramp.
fn spot() -> Vec<PunctualLight> {
    vec![spot_down([0.278, 0.54, 0.279], [1.0, 1.0, 1.0], 1.0, 0.45, 0.6)]
}

fn piece(vertices: [DVec3; 3]) -> PatchPiece {
    let [a, b, c] = vertices;
    let centre = (a + b + c) / 3.0;
    let radius = vertices.iter().map(|v| v.distance(centre)).fold(0.0, f64::max);
    PatchPiece { vertices, normal: (b - a).cross(c - a).normalize(), weight: 1.0, centre, radius }
}

/// The n² congruent parts of a triangle (a barycentric grid) and each part's centroid as
/// barycentric weights of the 2nd and 3rd vertex.
fn parts(v: [DVec3; 3], n: usize) -> Vec<([DVec3; 3], (f64, f64))> {
    let at = |i: usize, j: usize| v[0] + (v[1] - v[0]) * (i as f64 / n as f64) + (v[2] - v[0]) * (j as f64 / n as f64);
    let mut out = Vec::new();
    for i in 0..n {
        for j in 0..n - i {
            let c = ((i as f64 + 1.0 / 3.0) / n as f64, (j as f64 + 1.0 / 3.0) / n as f64);
            out.push(([at(i, j), at(i + 1, j), at(i, j + 1)], c));
            if i + j + 1 < n {
                let c = ((i as f64 + 2.0 / 3.0) / n as f64, (j as f64 + 2.0 / 3.0) / n as f64);
                out.push(([at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], c));
            }
        }
    }
    out
}

/// Per triangle, its parts and the reflected direct radiance (summed over channels) at each
/// part's centroid.
fn radiance_parts(scene: &Scene, accel: &SceneAccel, lights: &[PunctualLight]) -> Vec<Vec<(PatchPiece, f64)>> {
    scene
        .triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            parts(tri.map(|v| scene.positions[v as usize].as_dvec3()), 4)
                .into_iter()
                .map(|(vertices, (b1, b2))| {
                    let hit = Hit { t: 0.0, triangle: t as u32, b1: b1 as f32, b2: b2 as f32 };
                    let l = direct_diffuse(accel, &accel.surface_point(scene, &hit), lights);
                    (piece(vertices), f64::from(l[0] + l[1] + l[2]))
                })
                .collect()
        })
        .collect()
}

/// ∫ F(x → y) B(y) dA(y) over every surface, unshadowed: each part's exact form factor times
/// its radiance (the brute-force truth), and the same with B replaced by its mean over each
/// gather's stratum (the radiosity the transfer assumes), the strata read off the area line
/// of `g` as the stretches [k/N · A, (k+1)/N · A) of its cumulative areas.
fn truth_and_strata(g: &Gathers, radiance: &[Vec<(PatchPiece, f64)>], x: DVec3, n: DVec3) -> (f64, f64) {
    let count = g.len();
    let total = g.cumulative[g.cumulative.len() - 1];
    // Per line position: the triangle's form factor, and its parts' form factors times radiance.
    let per_triangle: Vec<(f64, f64)> = g
        .line
        .iter()
        .map(|&t| {
            let parts = &radiance[t as usize];
            let f = parts.iter().map(|(p, _)| point_to_triangle(x, n, p)).sum::<f64>();
            let truth = parts.iter().map(|(p, b)| point_to_triangle(x, n, p) * b).sum::<f64>();
            (f, truth)
        })
        .collect();
    let mean_radiance: Vec<f64> =
        g.line.iter().map(|&t| radiance[t as usize].iter().map(|(_, b)| b).sum::<f64>() / 16.0).collect();
    let truth: f64 = per_triangle.iter().map(|&(_, t)| t).sum();
    let mut strata = 0.0;
    for k in 0..count {
        let (lo, hi) = (k as f64 / count as f64 * total, (k + 1) as f64 / count as f64 * total);
        let first = g.cumulative.partition_point(|&c| c <= lo);
        let (mut form, mut flux, mut area) = (0.0, 0.0, 0.0);
        for p in first..g.cumulative.len() {
            let start = if p == 0 { 0.0 } else { g.cumulative[p - 1] };
            if start >= hi {
                break;
            }
            let overlap = g.cumulative[p].min(hi) - start.max(lo);
            let w = overlap / (g.cumulative[p] - start);
            form += w * per_triangle[p].0;
            flux += overlap * mean_radiance[p];
            area += overlap;
        }
        strata += form * flux / area;
    }
    (truth, strata)
}

/// Four lines of 8 receivers 1.2 cm from the feet of the red wall (x ≈ 0.553) and the back
/// wall (z ≈ 0.559), on the floor and on the walls: (point, normal) per line.
fn contact_lines() -> Vec<Vec<(DVec3, DVec3)>> {
    let along = |f: &dyn Fn(f64) -> (DVec3, DVec3)| (0..8).map(|i| f(0.06 + 0.06 * i as f64)).collect::<Vec<_>>();
    vec![
        along(&|s| (DVec3::new(0.54, 0.0, s), DVec3::Y)),
        along(&|s| (DVec3::new(s, 0.0, 0.547), DVec3::Y)),
        along(&|s| (DVec3::new(0.541, 0.012, s), DVec3::NEG_X)),
        along(&|s| (DVec3::new(s, 0.012, 0.547), DVec3::NEG_Z)),
    ]
}

#[test]
fn connected_line_is_a_permutation_whose_neighbours_touch_within_objects() {
    let scene = cornell();
    let key = |v: u32| scene.positions[v as usize].to_array();
    let touch = |a: u32, b: u32| {
        let (ta, tb) = (scene.triangles[a as usize].map(key), scene.triangles[b as usize].map(key));
        ta.iter().any(|p| tb.contains(p))
    };
    let jumps = |order: StrataOrder| {
        let line = dtit_build::strata::area_line(&scene, order);
        let mut sorted = line.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..scene.triangles.len() as u32).collect::<Vec<_>>(), "{order:?}: not a permutation");
        line.windows(2).filter(|w| !touch(w[0], w[1])).count()
    };
    // The scene order jumps at every row end of every tessellated quad; chained, the line
    // jumps only between the box's separate parts (walls, blocks).
    let (scene_jumps, connected_jumps) = (jumps(StrataOrder::SceneOrder), jumps(StrataOrder::Connected));
    assert!(scene_jumps > 200, "scene order: {scene_jumps} jumps");
    assert!(connected_jumps <= 12, "connected: {connected_jumps} jumps");
}

#[test]
fn connected_strata_hold_the_radiosity_of_a_spot_lit_contact() {
    let scene = cornell();
    let accel = SceneAccel::build(&scene);
    let radiance = radiance_parts(&scene, &accel, &spot());
    // Per line, Σ stratum-radiosity estimate / Σ truth: a single receiver beside a block's
    // shadow edge can be off by 20 % with any strata (B is constant over a 2 cm stratum), but
    // along a line those errors cancel, while a split stratum's bias does not.
    let worst = |order: StrataOrder| {
        let g = gathers::place_on(&scene, &accel, 4096, 3, order).unwrap();
        let ratios: Vec<f64> = contact_lines()
            .iter()
            .map(|line| {
                let (truth, strata) = line.iter().fold((0.0, 0.0), |(t, s), &(x, n)| {
                    let (a, b) = truth_and_strata(&g, &radiance, x, n);
                    (t + a, s + b)
                });
                assert!(truth > 0.0, "{order:?}: no light reaches {line:?}");
                strata / truth
            })
            .collect();
        eprintln!("{order:?}: stratum radiosity / brute force along the four lines {ratios:.4?}");
        ratios.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max)
    };
    let (scene_order, connected) = (worst(StrataOrder::SceneOrder), worst(StrataOrder::Connected));
    assert!(connected < 0.03, "connected strata: {:.2} % off the brute force", 100.0 * connected);
    assert!(
        scene_order > 2.0 * connected,
        "scene order {:.2} %, connected {:.2} %",
        100.0 * scene_order,
        100.0 * connected
    );
}
