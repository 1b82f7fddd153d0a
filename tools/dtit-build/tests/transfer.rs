//! The per-frame transfer (`models::dtit::transfer`) on a real model that this precompute
//! built: the coarse bounce solver against the exact series on the Cornell box. The transfer's
//! closed-form tests are `models/tests/transfer.rs`.

use dtit_build::{build, BuildOptions, KeepRule};
use models::dtit::{BounceSolver, FrameTimings};
use std::path::PathBuf;

/// A real model (the Cornell box, 1024 gathers, 8 bounces): the coarse solver against the
/// exact series through the same K, on the indirect image, with 4×4 gathers per cluster (as
/// the default at 16384 gathers; here 64 clusters, each 1/64 of the surface). Measured 2.3 %
/// relative RMSE with one exact bounce, less with two; the threshold leaves a 1.7× margin.
#[test]
fn coarse_bounces_track_the_exact_series_on_the_cornell_box() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = formats::scene::Scene::load(&root.join("assets/cornell/cornell_box.gltf")).unwrap();
    let accel = trace::SceneAccel::build(&scene);
    let options = BuildOptions {
        camera: 0,
        width: 24,
        height: 24,
        pixel_samples: 1,
        transfer_samples: 1,
        transfer_pick: dtit_build::transfer_pick::TransferPick::First,
        gathers: 1024,
        bounces: 8,
        keep: KeepRule::Top(128),
        footprint: 1,
        footprint_region: dtit_build::gathers::FootprintRegion::Stratum,
        strata: dtit_build::StrataOrder::SceneOrder,
        seed: 3,
    };
    let (mut model, _) = build(&scene, &accel, &options, |_| {}).unwrap();
    let direct = model.bind(&scene, &accel).unwrap().gather_direct(&scene.lights);
    let mut indirect = |solver| {
        model.set_bounce_solver(solver);
        model.transfer().indirect(&direct, &mut FrameTimings::default())
    };
    let exact = indirect(BounceSolver::Exact);
    let relative_rmse = |test: &[[f32; 3]]| {
        let (mut err, mut norm) = (0.0f64, 0.0f64);
        for (t, e) in test.iter().zip(&exact) {
            for l in 0..3 {
                err += (f64::from(t[l]) - f64::from(e[l])).powi(2);
                norm += f64::from(e[l]).powi(2);
            }
        }
        assert!(norm > 0.0);
        (err / norm).sqrt()
    };
    let one = relative_rmse(&indirect(BounceSolver::Coarse { exact_bounces: 1, coarse_side: 8 }));
    let two = relative_rmse(&indirect(BounceSolver::Coarse { exact_bounces: 2, coarse_side: 8 }));
    let fine = relative_rmse(&indirect(BounceSolver::Coarse { exact_bounces: 1, coarse_side: 32 }));
    assert!(one < 0.04, "one exact bounce: relative RMSE {one}");
    assert!(two < one, "two exact bounces ({two}) should beat one ({one})");
    // One gather per cluster: C is T diag(ρ) itself, so only rounding separates it from exact.
    assert!(fine < 1e-4, "32² clusters on 32² gathers: relative RMSE {fine}");
}
