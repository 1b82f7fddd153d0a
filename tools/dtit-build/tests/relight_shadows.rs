//! Per-frame shadow rays of DTIT relighting: the light buffer ([`ShadowAccel::LightBuffer`])
//! gives the frames of the BVH ([`ShadowAccel::Bvh`]) with the same rays, for point and spot
//! lights that move, inside and outside the room, both view-visibility modes; and the exact
//! direct image and the gathers' direct light are those of `trace::lights::direct_diffuse`
//! (through the BVH) at every sample, computed here independently of the relighter.

mod common;

use common::{asset, small_model};
use formats::lights::read_lights;
use formats::scene::{PunctualLight, Scene};
use models::dtit::{DtitFrame, DtitRelighter, ShadowAccel, ViewVisibility};
use trace::lights::direct_diffuse;
use trace::SceneAccel;

fn point_light(position: [f64; 3], intensity: f64) -> PunctualLight {
    PunctualLight::point(position, [1.0, 0.8, 0.6], intensity)
}

/// Light sets to relight under: the scene's, every frame of the moving-lights sequence (a
/// point and a spot), two low between the blocks, and one outside the box's bounds.
fn light_sets(scene: &Scene) -> Vec<Vec<PunctualLight>> {
    let mut sets = vec![scene.lights.clone()];
    sets.extend(read_lights(&asset("cornell/moving_lights.json")).unwrap());
    sets.push(vec![point_light([0.3, 0.08, 0.25], 0.2), point_light([0.45, 0.3, 0.1], 0.1)]);
    sets.push(vec![point_light([1.5, 0.9, -0.8], 2.0)]);
    sets
}

fn relight(relighter: &mut DtitRelighter<'_>, shadows: ShadowAccel, lights: &[PunctualLight]) -> DtitFrame {
    relighter.set_shadow_accel(shadows);
    relighter.relight(lights)
}

#[test]
fn light_buffer_frames_are_the_bvh_frames() {
    let scene = Scene::load(&asset("cornell/cornell_box.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let mut relighter = model.bind(&scene, &accel).unwrap();
    for visibility in [ViewVisibility::Exact, ViewVisibility::Adaptive] {
        relighter.set_view_visibility(visibility);
        for lights in light_sets(&scene) {
            let bvh = relight(&mut relighter, ShadowAccel::Bvh, &lights);
            for resolution in [3, 64] {
                let buffered = relight(&mut relighter, ShadowAccel::LightBuffer { resolution }, &lights);
                let what = format!("{visibility:?}, R = {resolution}, lights {lights:?}");
                // Same verdicts, same arithmetic: equal to the bit.
                assert_eq!(buffered.direct, bvh.direct, "{what}: direct");
                assert_eq!(buffered.indirect, bvh.indirect, "{what}: indirect");
                assert_eq!(buffered.timings.shadow_rays, bvh.timings.shadow_rays, "{what}: rays");
            }
            let lit = bvh.direct.pixels.iter().filter(|p| p.iter().any(|&c| c > 0.0)).count();
            assert!(lit > 0, "{visibility:?}: nothing lit under {lights:?}");
        }
    }
}

/// The exact direct image is the mean over each pixel's view samples of `direct_diffuse`, and
/// the gathers' direct light is `direct_diffuse` at each gather (both through the BVH here),
/// whatever answers the relighter's shadow rays; rays cast: one per sample and light that
/// reaches it.
#[test]
fn exact_direct_light_is_direct_diffuse_at_every_sample() {
    let scene = Scene::load(&asset("cornell/cornell_box_spot.gltf")).unwrap();
    let accel = SceneAccel::build(&scene);
    let model = small_model(&scene, &accel);
    let mut relighter = model.bind(&scene, &accel).unwrap();
    relighter.set_view_visibility(ViewVisibility::Exact);
    let view = &model.view;
    for lights in [scene.lights.clone(), light_sets(&scene)[1].clone()] {
        let frame = relight(&mut relighter, ShadowAccel::default(), &lights);
        let mut shadowed_samples = 0;
        for p in 0..view.pixels() {
            let mut mean = [0.0f64; 3];
            for location in view.pixel(p).iter().flatten() {
                let l = direct_diffuse(&accel, &location.point(&scene, &accel), &lights);
                for c in 0..3 {
                    mean[c] += f64::from(l[c]);
                }
                shadowed_samples += usize::from(l == [0.0; 3]);
            }
            let want = mean.map(|m| (m / view.samples_per_pixel as f64) as f32);
            assert_eq!(frame.direct.pixels[p], want, "pixel {p}");
        }
        assert!(shadowed_samples > 0, "some samples must be in shadow or the test is vacuous");
        let gathers = relighter.gather_direct(&lights);
        for (g, location) in model.gathers.iter().enumerate() {
            assert_eq!(gathers[g], direct_diffuse(&accel, &location.point(&scene, &accel), &lights), "gather {g}");
        }
        let points = model.gathers.iter().map(Some).chain(view.locations.iter().map(Option::as_ref));
        let rays: usize = points
            .flatten()
            .map(|l| {
                let p = l.point(&scene, &accel);
                lights
                    .iter()
                    .filter(|light| trace::lights::incident(light, p.position, p.shading_normal).is_some())
                    .count()
            })
            .sum();
        assert_eq!(frame.timings.shadow_rays, rays as u64);
    }
}
