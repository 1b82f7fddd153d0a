//! The small DTIT model that the relighting tests (edges, shadow rays) build on a scene.
#![allow(dead_code)]

use dtit_build::{build, BuildOptions, KeepRule};
use formats::scene::{LightKind, PunctualLight, Scene};
use models::dtit::DtitModel;
use std::path::{Path, PathBuf};
use trace::SceneAccel;

/// An asset of the repository, e.g. `asset("cornell/cornell_box.gltf")`.
pub fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(rel)
}

/// A spot light at `position` aimed straight down, its cone's edge from `inner` to `outer`
/// (half-angles in radians).
pub fn spot_down(position: [f64; 3], colour: [f64; 3], intensity: f64, inner: f64, outer: f64) -> PunctualLight {
    let mut spot = PunctualLight::point(position, colour, intensity);
    spot.kind = LightKind::Spot;
    spot.direction = [0.0, -1.0, 0.0];
    spot.inner_cone_angle = inner;
    spot.outer_cone_angle = outer;
    spot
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
