//! Gather footprints (`dtit-build --gather-footprint M`, issue 14's spot-light deficit): each
//! footprint point lies in its own sub-stretch of its gather's stratum; under a hard-edged
//! spot the gathers' total direct light averaged over the footprints matches a brute-force
//! integral of the reflected direct radiance over every triangle (a fine barycentric grid,
//! shaded by `trace::lights::direct_diffuse`, independently of the relighter) far closer than
//! the gather points alone do; the footprints survive the file and a sharded build byte for
//! byte; without the flag the model stores none and relights as before.

mod common;

use common::spot_down;
use dtit_build::gathers::{self, FootprintRegion};
use dtit_build::shard::merge;
use dtit_build::{build, BuildOptions, KeepRule};
use formats::scene::{PunctualLight, Scene};
use models::dtit::{DtitModel, SurfaceLocation};
use std::path::{Path, PathBuf};
use std::process::Command;
use trace::lights::direct_diffuse;
use trace::{Hit, SceneAccel};

fn cornell() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell_box.gltf")
}

fn options(gathers: usize, footprint: usize, seed: u64) -> BuildOptions {
    BuildOptions {
        camera: 0,
        width: 4,
        height: 4,
        pixel_samples: 1,
        transfer_samples: 1,
        transfer_pick: dtit_build::transfer_pick::TransferPick::First,
        gathers,
        bounces: 1,
        keep: KeepRule::Top(16),
        footprint,
        footprint_region: FootprintRegion::Stratum,
        strata: dtit_build::StrataOrder::SceneOrder,
        seed,
    }
}

/// A hard-edged spot (cone 0.35–0.36 rad) straight down onto the floor and the blocks.
fn steep_spot() -> Vec<PunctualLight> {
    vec![spot_down([0.25, 0.5, 0.3], [1.0, 0.9, 0.8], 0.6, 0.35, 0.36)]
}

#[test]
fn footprint_points_lie_in_their_own_part_of_their_gathers_stratum() {
    let scene = Scene::load(&cornell()).unwrap();
    let accel = SceneAccel::build(&scene);
    let (n, m) = (64, 5);
    let g = gathers::place(&scene, &accel, n, 11).unwrap();
    let footprint = g.footprint(&scene, &accel, m, 11, FootprintRegion::Stratum);
    assert_eq!(footprint.len(), n * m);
    assert!(
        g.footprint(&scene, &accel, 1, 11, FootprintRegion::Stratum).is_empty(),
        "one point per gather is the gather itself: none stored"
    );
    let total = g.cumulative[g.cumulative.len() - 1];
    let mut strata: Vec<usize> = g.strata.clone();
    strata.sort_unstable();
    assert_eq!(strata, (0..n).collect::<Vec<_>>(), "every stratum has one gather");
    for (gather, &k) in g.strata.iter().enumerate() {
        for j in 0..m {
            let l = footprint[gather * m + j];
            let t = g.line_position[l.triangle as usize] as usize;
            // The triangle's stretch of the area line meets part j of stratum k.
            let (start, end) = (if t == 0 { 0.0 } else { g.cumulative[t - 1] }, g.cumulative[t]);
            let lo = (k as f64 + j as f64 / m as f64) / n as f64 * total;
            let hi = (k as f64 + (j + 1) as f64 / m as f64) / n as f64 * total;
            assert!(
                start < hi && end > lo,
                "gather {gather} point {j}: triangle {t} [{start}, {end}) misses [{lo}, {hi})"
            );
            assert!(l.b1 >= 0.0 && l.b2 >= 0.0 && l.b1 + l.b2 <= 1.0 + 1e-6, "{l:?}");
        }
    }
    // Deterministic per seed, and another seed moves the points.
    assert_eq!(footprint, g.footprint(&scene, &accel, m, 11, FootprintRegion::Stratum));
    assert_ne!(footprint, g.footprint(&scene, &accel, m, 12, FootprintRegion::Stratum));
}

#[test]
fn footprint_points_lie_in_their_gathers_run_of_its_stratum() {
    let scene = Scene::load(&cornell()).unwrap();
    let accel = SceneAccel::build(&scene);
    let (n, m) = (64, 5);
    let g = gathers::place(&scene, &accel, n, 11).unwrap();
    let footprint = g.footprint(&scene, &accel, m, 11, FootprintRegion::Seen);
    assert_eq!(footprint.len(), n * m);
    assert!(
        g.footprint(&scene, &accel, 1, 11, FootprintRegion::Seen).is_empty(),
        "one point per gather is the gather itself: none stored"
    );
    let total = g.cumulative[g.cumulative.len() - 1];
    let mut strata: Vec<usize> = g.strata.clone();
    strata.sort_unstable();
    assert_eq!(strata, (0..n).collect::<Vec<_>>(), "every stratum has one gather");
    let mut split = 0;
    for (gather, &k) in g.strata.iter().enumerate() {
        let (lo, hi) = g.run_stretch(&scene, gather, k);
        let (stratum_lo, stratum_hi) = (k as f64 / n as f64 * total, (k + 1) as f64 / n as f64 * total);
        assert!(
            stratum_lo <= lo && lo < hi && hi <= stratum_hi,
            "gather {gather}: run [{lo}, {hi}) outside its stratum"
        );
        split += usize::from(hi - lo < 0.999 * (stratum_hi - stratum_lo));
        for j in 0..m {
            let l = footprint[gather * m + j];
            if l == g.locations[gather] {
                continue;
            }
            // The point's triangle's stretch of the area line meets the gather's run.
            let t = g.line_position[l.triangle as usize] as usize;
            let (start, end) = (if t == 0 { 0.0 } else { g.cumulative[t - 1] }, g.cumulative[t]);
            assert!(start < hi && end > lo, "gather {gather} point {j}: triangle [{start}, {end}) misses [{lo}, {hi})");
            assert!(l.b1 >= 0.0 && l.b2 >= 0.0 && l.b1 + l.b2 <= 1.0 + 1e-6, "{l:?}");
        }
    }
    // At 64 gathers the scene order's row ends split strata (crate docs of dtit_build::strata).
    assert!(split > 0, "no stratum holds more than one run");
    // Deterministic per seed, and another seed moves the points.
    assert_eq!(footprint, g.footprint(&scene, &accel, m, 11, FootprintRegion::Seen));
    assert_ne!(footprint, g.footprint(&scene, &accel, m, 12, FootprintRegion::Seen));
}

/// The two blocks' feet on the Cornell floor (convex quads in x, z, counter-clockwise).
const BLOCK_FEET: [[[f64; 2]; 4]; 2] = [
    [[0.13, 0.065], [0.29, 0.114], [0.24, 0.272], [0.082, 0.225]],
    [[0.423, 0.247], [0.472, 0.406], [0.314, 0.456], [0.265, 0.296]],
];

/// Signed distance of (x, z) inside a block's foot (> 0 inside), the least over its edges.
fn depth_under_block(x: f64, z: f64, foot: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let ([ax, az], [bx, bz]) = (foot[i], foot[(i + 1) % 4]);
            let (ex, ez) = (bx - ax, bz - az);
            (ex * (z - az) - ez * (x - ax)) / (ex * ex + ez * ez).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_floor_gather_beside_a_block_keeps_no_footprint_point_under_it() {
    // Floor strata that straddle a block's foot: the part under the block is dark and seen
    // by no receiver, so a gather outside must not average it in, and one under the block
    // must not average in the lit floor outside (checked against the blocks' geometry).
    let scene = Scene::load(&cornell()).unwrap();
    let accel = SceneAccel::build(&scene);
    let m = 16;
    let mut straddling = 0;
    for seed in [1, 2] {
        let g = gathers::place(&scene, &accel, 4096, seed).unwrap();
        let footprint = g.footprint(&scene, &accel, m, seed, FootprintRegion::Seen);
        let under = |l: &SurfaceLocation| {
            let p = l.point(&scene, &accel).position.as_dvec3();
            BLOCK_FEET.iter().map(|f| depth_under_block(p.x, p.z, f)).fold(f64::NEG_INFINITY, f64::max)
        };
        for gather in 0..g.len() {
            let own = g.locations[gather];
            if g.points[gather].position.y != 0.0 || g.points[gather].shading_normal.y < 0.99 {
                continue;
            }
            let depth = under(&own);
            if depth.abs() < 1e-3 {
                continue; // on a block's wall itself
            }
            // Would the stratum's floor have put points on the other side?
            let (lo, hi) = g.run_stretch(&scene, gather, g.strata[gather]);
            let stratum = (0..64).map(|i| {
                let t = g.cumulative.partition_point(|&c| c <= lo + (i as f64 + 0.5) / 64.0 * (hi - lo));
                let t = g.line[t.min(g.line.len() - 1)];
                let [a, b, c] = scene.triangles[t as usize].map(|v| scene.positions[v as usize].as_dvec3());
                let p = (a + b + c) / 3.0;
                BLOCK_FEET.iter().map(|f| depth_under_block(p.x, p.z, f)).fold(f64::NEG_INFINITY, f64::max)
            });
            if stratum.clone().any(|d| d > 0.0) && stratum.clone().any(|d| d < 0.0) {
                straddling += 1;
            }
            for (j, l) in footprint[gather * m..(gather + 1) * m].iter().enumerate() {
                let d = under(l);
                assert!(
                    d.abs() < 1e-3 || (d > 0.0) == (depth > 0.0),
                    "seed {seed} gather {gather} at depth {depth:.4}: point {j} at depth {d:.4} across a block's wall"
                );
            }
        }
    }
    assert!(straddling >= 20, "only {straddling} floor strata straddle a block's foot");
}

/// ∫ ρ/π E V dA over every triangle by the centroid rule on a `cells`² barycentric grid per
/// triangle (the brute-force truth of the gathers' total direct radiance × area), per channel.
fn brute_force_flux(scene: &Scene, accel: &SceneAccel, lights: &[PunctualLight], cells: usize) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    for (t, tri) in scene.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|v| scene.positions[v as usize].as_dvec3());
        let sub_area = 0.5 * (b - a).cross(c - a).length() / (cells * cells) as f64;
        for i in 0..cells {
            for j in 0..cells - i {
                let mut centroids = vec![(i as f64 + 1.0 / 3.0, j as f64 + 1.0 / 3.0)];
                if i + j + 1 < cells {
                    centroids.push((i as f64 + 2.0 / 3.0, j as f64 + 2.0 / 3.0));
                }
                for (u, v) in centroids {
                    let hit = Hit {
                        t: 0.0,
                        triangle: t as u32,
                        b1: (u / cells as f64) as f32,
                        b2: (v / cells as f64) as f32,
                    };
                    let point = accel.surface_point(scene, &hit);
                    let l = direct_diffuse(accel, &point, lights);
                    for ch in 0..3 {
                        sum[ch] += sub_area * f64::from(l[ch]);
                    }
                }
            }
        }
    }
    sum
}

/// Σ_g B_g · A (summed over channels) of `model`'s gathers under `lights`, as relighting
/// computes B (footprint-averaged when the model has footprints).
fn gather_flux(model: &DtitModel, scene: &Scene, accel: &SceneAccel, lights: &[PunctualLight]) -> f64 {
    let b = model.bind(scene, accel).unwrap().gather_direct(lights);
    b.iter().map(|v| v.iter().map(|&c| f64::from(c)).sum::<f64>()).sum::<f64>() * model.gather_area
}

#[test]
fn footprint_flux_matches_brute_force_under_a_hard_spot_where_gather_points_alias() {
    let scene = Scene::load(&cornell()).unwrap();
    let accel = SceneAccel::build(&scene);
    let lights = steep_spot();
    let truth: f64 = brute_force_flux(&scene, &accel, &lights, 6).iter().sum();
    assert!(truth > 0.0);
    let (mut point_error, mut footprint_error) = (0.0f64, 0.0f64);
    for seed in 0..4 {
        let model = build(&scene, &accel, &options(4096, 16, seed), |_| {}).unwrap().0;
        assert_eq!(model.footprint_points(), 16);
        let averaged = gather_flux(&model, &scene, &accel, &lights);
        let point = gather_flux(&model.clone().with_footprint(Vec::new()), &scene, &accel, &lights);
        let (ep, ef) = ((point / truth - 1.0).abs(), (averaged / truth - 1.0).abs());
        eprintln!(
            "seed {seed}: point {:+.2} %, footprint {:+.2} %",
            100.0 * (point / truth - 1.0),
            100.0 * (averaged / truth - 1.0)
        );
        // Stratified and unbiased: 16 points per stratum hold the flux to about a percent.
        assert!(ef < 0.015, "seed {seed}: footprint flux {averaged} vs brute force {truth} ({:.2} %)", 100.0 * ef);
        point_error = point_error.max(ep);
        footprint_error = footprint_error.max(ef);
    }
    // The cone edge decides each gather by one point: its flux scatters several times as much.
    assert!(
        point_error > 2.0 * footprint_error,
        "gather points {:.2} %, footprints {:.2} % (worst of 4 seeds)",
        100.0 * point_error,
        100.0 * footprint_error
    );
}

#[test]
fn footprints_round_trip_through_the_file_and_shards_and_default_stores_none() {
    let scene = Scene::load(&cornell()).unwrap();
    let accel = SceneAccel::build(&scene);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dtit-build-footprint");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();

    let plain = build(&scene, &accel, &options(64, 1, 5), |_| {}).unwrap().0;
    assert!(plain.gather_footprint.is_empty() && plain.footprint_points() == 1);
    let with = build(&scene, &accel, &options(64, 4, 5), |_| {}).unwrap().0;
    assert_eq!(with.gather_footprint.len(), 64 * 4);
    // The footprint leaves the rest of the model as it was.
    assert_eq!(with.clone().with_footprint(Vec::new()), plain);
    let path = dir.join("with.npz");
    with.save(&path).unwrap();
    assert_eq!(DtitModel::load(&path).unwrap(), with);

    // A sharded build through the binary merges to the whole run's bytes.
    let run = |out: &Path, extra: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_dtit-build"))
            .arg(cornell())
            .args(["--gathers", "16", "--width", "8", "--height", "8", "--bounces", "2", "--keep-top", "8"])
            .args(["--gather-footprint", "3", "--threads", "1", "--quiet", "-o"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    // The same with the seen footprints, connected strata and per-pixel transfer picks.
    let options = ["--footprint-region", "seen", "--gather-strata", "connected", "--transfer-pick", "random"];
    for (name, flags) in [("default", &[][..]), ("seen", &options[..])] {
        let whole = dir.join(format!("whole-{name}.npz"));
        run(&whole, flags);
        let parts: Vec<PathBuf> = (0..3)
            .map(|i| {
                let p = dir.join(format!("part{i}-{name}.npz"));
                let shard = format!("{i}/3");
                run(&p, &[flags, &["--shard", &shard]].concat());
                p
            })
            .collect();
        let merged = dir.join(format!("merged-{name}.npz"));
        merge(&parts.iter().map(PathBuf::as_path).collect::<Vec<_>>(), &merged).unwrap();
        assert_eq!(std::fs::read(&merged).unwrap(), std::fs::read(&whole).unwrap(), "{name}");
        assert_eq!(DtitModel::load(&whole).unwrap().footprint_points(), 3);
    }
}
