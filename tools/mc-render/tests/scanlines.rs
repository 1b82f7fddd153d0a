//! Shards of an image (`render_scanlines`): each pixel keeps the random stream of the whole
//! image, so any run of scanlines is bit for bit those scanlines of the whole render, at any
//! thread count; ranges outside the image are refused.

use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::scene::Scene;
use mc_render::{render, render_scanlines, Environment, Lighting, MaxDepth, RenderError, RenderSettings};
use std::path::PathBuf;
use trace::SceneAccel;

fn cornell() -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell_box.gltf");
    Scene::load(&path).unwrap()
}

/// A sky brighter towards the top, so that every pixel's value depends on its own samples.
fn sky() -> Lighting {
    let mut image = RgbImage::new(16, 8);
    for (k, p) in image.pixels.iter_mut().enumerate() {
        *p = [1.0 + (k % 16) as f32 * 0.1, 2.0 - (k / 16) as f32 * 0.2, 0.5];
    }
    let mut lighting = Lighting::from(Environment::new(LatLongMap { image }));
    lighting.punctual = cornell().lights;
    lighting
}

fn settings() -> RenderSettings {
    RenderSettings { width: 6, height: 9, camera: 0, spp: 4, max_depth: MaxDepth::Limited(3), seed: 7 }
}

#[test]
fn any_run_of_scanlines_is_those_rows_of_the_whole_image_at_any_thread_count() {
    let scene = cornell();
    let accel = SceneAccel::build(&scene);
    let (lighting, s) = (sky(), settings());
    let whole = render(&scene, &accel, &lighting, &s, &|| {}).unwrap();
    assert!(whole.pixels.iter().any(|p| p[0] > 0.0), "a black image would prove nothing");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for rows in [0..9, 0..1, 3..4, 2..7, 8..9] {
            let part = pool.install(|| render_scanlines(&scene, &accel, &lighting, &s, rows.clone(), &|| {})).unwrap();
            assert_eq!((part.width, part.height), (s.width, rows.len()));
            let expected = &whole.pixels[rows.start * s.width..rows.end * s.width];
            let same = part.pixels.iter().zip(expected).all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits));
            assert!(same, "scanlines {rows:?} at {threads} thread(s) differ from the whole image's");
        }
    }
}

#[test]
fn scanlines_outside_the_image_or_none_are_refused() {
    let scene = cornell();
    let accel = SceneAccel::build(&scene);
    for rows in [5..10, 9..9, 0..0] {
        let err = render_scanlines(&scene, &accel, &sky(), &settings(), rows.clone(), &|| {}).unwrap_err();
        assert!(matches!(err, RenderError::Scanlines { .. }), "{rows:?}: {err}");
        assert!(err.to_string().contains("9 high"), "{err}");
    }
}
