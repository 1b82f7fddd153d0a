//! Adaptive edge samples of DTIT's direct term (`DtitRelighter::set_edge_samples`, issue 14):
//! on a small Cornell box under a steep spot and a point light, the direct image with edge
//! samples approaches a brute-force direct image of 16 × 16 jittered samples per pixel (cast
//! here with `trace::camera` and shaded with `trace::lights::direct_diffuse`, independently of
//! the relighter); pixels whose samples agree get no extra ray and keep their bits; frames are
//! deterministic at any thread count.

mod common;

use common::{asset, small_model, spot_down, SMALL_SIZE};
use formats::image::RgbImage;
use formats::scene::{PunctualLight, Scene};
use models::dtit::{trace_view, DtitFrame, DtitModel};
use trace::lights::direct_diffuse;
use trace::SceneAccel;

const SIZE: usize = SMALL_SIZE;

fn scene() -> Scene {
    Scene::load(&asset("cornell/cornell_box.gltf")).unwrap()
}

/// A steep spot (cone edge 0.35–0.36 rad) straight down from under the ceiling, whose disk and
/// the blocks' shadows cross the floor, and a point light low beside the tall block.
fn lights() -> Vec<PunctualLight> {
    let spot = spot_down([0.25, 0.5, 0.3], [1.0, 0.9, 0.8], 0.6, 0.35, 0.36);
    vec![spot, PunctualLight::point([0.1, 0.25, 0.2], [0.6, 0.7, 1.0], 0.1)]
}

/// Direct radiance per pixel: the mean over 16 × 16 jittered camera rays of ρ/π E · V.
fn brute_force_direct(scene: &Scene, accel: &SceneAccel, lights: &[PunctualLight]) -> Vec<[f64; 3]> {
    let spp = 256;
    let view = trace_view(scene, accel, &scene.cameras[0], SIZE, SIZE, spp, 99).unwrap();
    (0..SIZE * SIZE)
        .map(|p| {
            let mut sum = [0.0f64; 3];
            for location in view.pixel(p).iter().flatten() {
                let l = direct_diffuse(accel, &location.point(scene, accel), lights);
                (0..3).for_each(|c| sum[c] += f64::from(l[c]));
            }
            sum.map(|s| s / spp as f64)
        })
        .collect()
}

fn relative_rmse(test: &RgbImage, reference: &[[f64; 3]]) -> f64 {
    let (mut err, mut norm) = (0.0, 0.0);
    for (t, r) in test.pixels.iter().zip(reference) {
        for c in 0..3 {
            err += (f64::from(t[c]) - r[c]).powi(2);
            norm += r[c].powi(2);
        }
    }
    (err / norm).sqrt()
}

fn relight(model: &DtitModel, scene: &Scene, accel: &SceneAccel, extra: usize, lights: &[PunctualLight]) -> DtitFrame {
    let mut relighter = model.bind(scene, accel).unwrap();
    relighter.set_edge_samples(scene, &scene.cameras[0], extra, 5).unwrap();
    relighter.relight(lights)
}

#[test]
fn edge_samples_approach_the_brute_force_direct_image() {
    let scene = scene();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let reference = brute_force_direct(&scene, &accel, &lights());
    let plain = relight(&model, &scene, &accel, 0, &lights());
    let adaptive = relight(&model, &scene, &accel, 64, &lights());
    let (before, after) = (relative_rmse(&plain.direct, &reference), relative_rmse(&adaptive.direct, &reference));
    // On the pixels that got edge samples (those whose value changed) alone.
    let changed: Vec<usize> =
        (0..SIZE * SIZE).filter(|&p| plain.direct.pixels[p] != adaptive.direct.pixels[p]).collect();
    let on_edges = |image: &RgbImage| {
        let pick = |p: &usize| image.pixels[*p];
        let test = RgbImage { width: changed.len(), height: 1, pixels: changed.iter().map(pick).collect() };
        relative_rmse(&test, &changed.iter().map(|&p| reference[p]).collect::<Vec<_>>())
    };
    let (edge_before, edge_after) = (on_edges(&plain.direct), on_edges(&adaptive.direct));
    println!(
        "direct vs brute force: {before:.4} with the 4 view samples, {after:.4} with 64 edge samples; \
         on the {} edge pixels {edge_before:.4} and {edge_after:.4}",
        changed.len()
    );
    assert!(after < 0.5 * before, "edge samples: {after:.4} vs {before:.4} without");
    assert!(edge_after < 0.5 * edge_before, "edge pixels: {edge_after:.4} vs {edge_before:.4} without");
    // The indirect term does not depend on the direct image's edge samples.
    assert_eq!(plain.indirect, adaptive.indirect);
}

#[test]
fn pixels_whose_samples_agree_get_no_extra_ray() {
    let scene = scene();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let plain = relight(&model, &scene, &accel, 0, &lights());
    let adaptive = relight(&model, &scene, &accel, 16, &lights());
    assert_eq!(plain.timings.edge_pixels, 0);
    let edges = adaptive.timings.edge_pixels as usize;
    let changed = plain.direct.pixels.iter().zip(&adaptive.direct.pixels).filter(|(a, b)| a != b).count();
    // Every changed pixel is an edge pixel; the others keep their bits.
    assert!(changed > 0 && changed <= edges && edges < SIZE * SIZE, "{changed} pixels changed, {edges} edge pixels");
    // Each edge pixel adds 16 camera rays, a refined one 64 more, each with at most one
    // shadow ray per light.
    let refined = adaptive.timings.refined_pixels as usize;
    let extra_rays = adaptive.timings.shadow_rays - plain.timings.shadow_rays;
    let most = (edges * 16 + refined * 64) * lights().len();
    assert!(refined <= edges, "{refined} refined of {edges} edge pixels");
    assert!(extra_rays > 0 && extra_rays <= most as u64, "{extra_rays} extra rays, at most {most}");
    // A light below the floor leaves every view sample dark: they all agree, no ray is added.
    let outside = [PunctualLight::point([0.28, -0.5, 0.28], [1.0; 3], 1.0)];
    let (plain, adaptive) =
        (relight(&model, &scene, &accel, 0, &outside), relight(&model, &scene, &accel, 16, &outside));
    assert_eq!(
        (adaptive.timings.edge_pixels, adaptive.timings.refined_pixels, adaptive.timings.shadow_rays),
        (0, 0, plain.timings.shadow_rays)
    );
    assert_eq!(adaptive.direct, plain.direct);
}

#[test]
fn edge_samples_are_deterministic_at_any_thread_count() {
    let scene = scene();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let on = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| relight(&model, &scene, &accel, 9, &lights()).direct)
    };
    let one = on(1);
    assert_eq!(one, on(3));
    assert_eq!(one, on(1));
    // A non-square count is refused.
    let mut relighter = model.bind(&scene, &accel).unwrap();
    let refused = relighter.set_edge_samples(&scene, &scene.cameras[0], 8, 0).unwrap_err().to_string();
    assert!(refused.contains("8 edge samples") && refused.contains("square"), "{refused}");
}

/// Under a hard spot alone, the cone's edge is resolved per edge stratum (the factor averaged
/// over a sub-grid of the stratum on the sample's tangent plane), and a lit surface's pixels
/// beside an unlit one count as edge pixels, so few edge samples come close to the
/// brute-force image.
#[test]
fn a_hard_spot_edge_is_resolved_by_few_edge_samples() {
    let scene = scene();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let spot = vec![lights()[0].clone()];
    let reference = brute_force_direct(&scene, &accel, &spot);
    let plain = relight(&model, &scene, &accel, 0, &spot);
    let errors: Vec<f64> = [16, 64]
        .iter()
        .map(|&e| relative_rmse(&relight(&model, &scene, &accel, e, &spot).direct, &reference))
        .collect();
    let before = relative_rmse(&plain.direct, &reference);
    println!(
        "hard spot, direct vs brute force: {before:.4} without edge samples, {:.4} with 16, {:.4} with 64",
        errors[0], errors[1]
    );
    // Measured: 0.381 → 0.087 (16) and 0.047 (64); S + E point samples with the neighbours'
    // verdicts alone as the edge test gave 0.142 and 0.115.
    assert!(errors[0] < 0.3 * before, "16 edge samples: {:.4} vs {before:.4} without", errors[0]);
    assert!(errors[1] < 0.2 * before, "64 edge samples: {:.4} vs {before:.4} without", errors[1]);
}

/// Just under the ceiling, a point light's 1/r² and cosine falloff changes steeply inside a
/// pixel, with no shadow or cone edge to flag it: pixels whose lit samples' irradiance spans
/// more than `FALLOFF_TOLERANCE` of its largest value get edge samples, so the direct image
/// approaches the brute-force one there too.
#[test]
fn a_point_lights_falloff_is_resolved_by_edge_samples() {
    let scene = scene();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let light = vec![PunctualLight::point([0.278, 0.52, 0.279], [1.0; 3], 0.5)];
    let reference = brute_force_direct(&scene, &accel, &light);
    let plain = relight(&model, &scene, &accel, 0, &light);
    let adaptive = relight(&model, &scene, &accel, 16, &light);
    let (before, after) = (relative_rmse(&plain.direct, &reference), relative_rmse(&adaptive.direct, &reference));
    println!(
        "point light under the ceiling, direct vs brute force: {before:.4} without edge samples, {after:.4} with 16 \
         ({} edge pixels)",
        adaptive.timings.edge_pixels
    );
    assert!(after < 0.6 * before, "16 edge samples: {after:.4} vs {before:.4} without");
}

/// An edge pixel whose E samples disagree on a light (a hard shadow's edge crosses it) or on
/// meeting the scene gets 4E more (`DtitRelighter::set_edge_refinement`): those pixels, and
/// only those, change, and the direct image comes closer to the brute-force one.
#[test]
fn edge_pixels_whose_samples_disagree_are_refined() {
    let scene = scene();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    // The Cornell spot asset's soft cone from the ceiling's centre: the blocks' shadows on the
    // floor are hard (bench/dtit/spots/scene_spot.json).
    let spot = vec![spot_down([0.278, 0.54, 0.279], [1.0; 3], 1.0, 0.45, 0.6)];
    let reference = brute_force_direct(&scene, &accel, &spot);
    let frame = |refine: bool| {
        let mut relighter = model.bind(&scene, &accel).unwrap();
        relighter.set_edge_samples(&scene, &scene.cameras[0], 9, 5).unwrap();
        relighter.set_edge_refinement(refine);
        relighter.relight(&spot)
    };
    let (once, refined) = (frame(false), frame(true));
    assert_eq!(once.timings.refined_pixels, 0);
    let count = refined.timings.refined_pixels as usize;
    let changed = once.direct.pixels.iter().zip(&refined.direct.pixels).filter(|(a, b)| a != b).count();
    assert!(count > 0 && count < refined.timings.edge_pixels as usize, "{count} refined pixels");
    // A refined pixel's value changes unless its 16 samples add up exactly as the 4 did.
    assert!(changed <= count && changed * 10 >= count * 9, "{changed} pixels changed, {count} refined");
    let (before, after) = (relative_rmse(&once.direct, &reference), relative_rmse(&refined.direct, &reference));
    println!(
        "direct vs brute force, 9 edge samples: {before:.4}; refined where they disagree: {after:.4} \
         ({count} of {} edge pixels)",
        refined.timings.edge_pixels
    );
    // Measured: 0.0934 → 0.0866 (48 of 614 edge pixels refined). The error left is mostly in
    // pixels that no sample flags (at 128², a hundred pixels hold 96 % of it under this spot).
    assert!(after < 0.97 * before, "refined: {after:.4} vs {before:.4}");
    assert_eq!(once.indirect, refined.indirect);
}
