//! The small DTIT model that the relighting tests (edges, shadow rays) build on a scene.
#![allow(dead_code)]

use dtit_build::{build, BuildOptions, KeepRule};
use formats::scene::Scene;
use models::dtit::DtitModel;
use std::path::{Path, PathBuf};
use trace::SceneAccel;

/// An asset of the repository, e.g. `asset("cornell/cornell_box.gltf")`.
pub fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(rel)
}

/// Side of [`small_model`]'s image.
pub const SMALL_SIZE: usize = 48;

/// A 48² model with 4 view samples, 64 gathers and one bounce, 8 terms kept per row.
pub fn small_model(scene: &Scene, accel: &SceneAccel) -> DtitModel {
    let options = BuildOptions {
        camera: 0,
        width: SMALL_SIZE,
        height: SMALL_SIZE,
        pixel_samples: 4,
        transfer_samples: 1,
        transfer_pick: dtit_build::transfer_pick::TransferPick::First,
        gathers: 64,
        bounces: 1,
        keep: KeepRule::Top(8),
        footprint: 1,
        footprint_region: dtit_build::gathers::FootprintRegion::Stratum,
        strata: dtit_build::StrataOrder::SceneOrder,
        seed: 3,
    };
    build(scene, accel, &options, |_| {}).unwrap().0
}
