//! Library-level tests of relighting against closed forms and independent quadrature, with
//! synthetic models built here (not by raytrace-transport).

mod common;

use common::*;
use formats::basis::Basis;
use formats::cubemap::{solid_angles, texel_direction, CubeMapTexel};
use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::npy::DenseMatrix;
use formats::scene::{Camera, Scene};
use glam::{DMat4, DVec3, Vec3};
use models::DenseTransport;
use relight::gbuffer::{GBuffer, PrimarySample};
use relight::{ImageTarget, Model, ModelLayout, Relighter, TransportModel};
use std::f64::consts::PI;

fn dense(layout: ModelLayout, rows: Vec<Vec<f32>>) -> Model {
    let cols = layout.basis.len();
    let mut m = DenseMatrix::zeros(rows.len(), cols);
    for (r, row) in rows.iter().enumerate() {
        m.row_mut(r).copy_from_slice(row);
    }
    Model::Dense(DenseTransport::new(layout, m).expect("shape fits the layout"))
}

/// Unshadowed diffuse cube transport of a point with normal n: ΔΩ_j·max(0, n·ω_j)/π per texel
/// (ω_j the texel centre, ΔΩ_j the exact texel solid angle).
fn furnace_row(normal: DVec3, resolution: usize) -> Vec<f32> {
    let omega = solid_angles(resolution);
    (0..6 * resolution * resolution)
        .map(|j| {
            let dir = texel_direction(CubeMapTexel::from_index(j, resolution), resolution, 0.5, 0.5);
            (omega[j] * normal.dot(dir).max(0.0) / PI) as f32
        })
        .collect()
}

/// The one pixel of a single-output model rendered at rotation 0.
fn single_pixel(model: &Model, env: &LatLongMap, target: ImageTarget) -> [f32; 3] {
    Relighter::new(model, env, target).unwrap().frame(0.0).image.get(0, 0)
}

/// One camera sample on vertex 0.
fn on_vertex_zero() -> GBuffer {
    GBuffer::from_samples(1, 1, 1, vec![PrimarySample::Surface { vertices: [0, 0, 0], weights: [1.0, 0.0, 0.0] }])
}

/// Cube discretisation of the clamped cosine at R = 16: Σ_j ΔΩ_j max(0, n·ω_j)/π evaluates the
/// cosine at texel centres only (and clips whole texels at the horizon), so it differs from the
/// exact 1 — measured over the normals below: 1.28e-3 for the axes, 4e-5 to 2e-4 oblique.
const CUBE16_COSINE_DISCRETISATION: f64 = 3e-3;

#[test]
fn furnace_cube_pixel_row_relights_to_the_uniform_radiance() {
    let env_radiance = [0.7f32, 1.3, 2.0];
    let env = uniform_env(64, env_radiance);
    let r = 16;
    for normal in [DVec3::Y, DVec3::X, DVec3::NEG_Z, DVec3::new(0.3, -0.8, 0.52).normalize()] {
        let row = furnace_row(normal, r);
        let row_sum: f64 = row.iter().map(|&t| t as f64).sum();
        assert!(
            (row_sum - 1.0).abs() < CUBE16_COSINE_DISCRETISATION,
            "cosine-weighted solid angles of n={normal} sum to {row_sum}, not ≈ 1"
        );
        let model = dense(pixel_layout(Basis::Cube { resolution: r }, 1, 1, 1), vec![row]);
        let pixel = single_pixel(&model, &env, ImageTarget::Pixels { width: 1, height: 1 });
        // The uniform map gives uniform cube texels, so the result is exactly L·Σ_j T_j ...
        assert_close(pixel, env_radiance.map(|l| l as f64 * row_sum), 1e-5, "furnace, exact sum");
        // ... and ≈ L.
        assert_close(pixel, env_radiance.map(f64::from), CUBE16_COSINE_DISCRETISATION, "furnace ≈ L");
    }
}

#[test]
fn furnace_vertex_rows_are_multiplied_by_albedo() {
    let env_radiance = [0.7f32, 1.3, 2.0];
    let env = uniform_env(64, env_radiance);
    let albedo = [0.2f32, 0.5, 0.8];
    let basis = Basis::Cube { resolution: 16 };
    let row = furnace_row(DVec3::new(0.0, 0.6, 0.8), 16);
    let row_sum: f64 = row.iter().map(|&t| t as f64).sum();
    let expected: [f64; 3] = std::array::from_fn(|c| albedo[c] as f64 * env_radiance[c] as f64 * row_sum);
    let target = || ImageTarget::Vertices { gbuffer: on_vertex_zero(), albedo: vec![albedo] };

    // One albedo-separable row, albedo not applied: relight multiplies by the vertex albedo.
    let grey = dense(vertex_layout(basis, 1, 1, false), vec![row.clone()]);
    assert_close(single_pixel(&grey, &env, target()), expected, 1e-5, "1-channel × albedo");
    // Three rows without albedo: each channel × its albedo channel.
    let rgb = dense(vertex_layout(basis, 1, 3, false), vec![row.clone(), row.clone(), row.clone()]);
    assert_close(single_pixel(&rgb, &env, target()), expected, 1e-5, "3-channel × albedo");
    // Albedo already in the rows: not applied twice.
    let applied: Vec<Vec<f32>> = (0..3).map(|c| row.iter().map(|t| t * albedo[c]).collect()).collect();
    let applied = dense(vertex_layout(basis, 1, 3, true), applied);
    assert_close(single_pixel(&applied, &env, target()), expected, 1e-5, "albedo applied");
}

/// Brute-force quadrature of the outgoing radiance of a white unshadowed Lambertian point,
/// (1/π)∫ L(ω) max(0, n·ω) dω, over the lat-long texels (centre direction, exact solid angle).
fn brute_force_diffuse(env: &LatLongMap, normal: DVec3) -> [f64; 3] {
    let (w, h) = (env.width(), env.height());
    let mut sum = [0.0f64; 3];
    for y in 0..h {
        let d_omega = env.texel_solid_angle(y);
        for x in 0..w {
            let dir = LatLongMap::direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let weight = normal.dot(dir).max(0.0) * d_omega / PI;
            let l = env.image.get(x, y);
            for c in 0..3 {
                sum[c] += weight * l[c] as f64;
            }
        }
    }
    sum
}

#[test]
fn sh_clamped_cosine_row_matches_brute_force_irradiance() {
    let env = smooth_env(256);
    let order = 10;
    let mut y = vec![0.0; order * order];
    for normal in [
        DVec3::new(0.3, 0.8, -0.5).normalize(),
        DVec3::new(-0.9, -0.2, 0.1).normalize(),
        DVec3::NEG_Y,
        DVec3::new(0.5, 0.0, 0.7).normalize(),
    ] {
        // Clamped-cosine transfer about n (Ramamoorthi & Hanrahan 2001, eq. 7–8, via the
        // addition theorem): T_lm = √(4π/(2l+1))·k_l·Y_lm(n).
        formats::sh::eval(order, normal, &mut y);
        let row: Vec<f32> = (0..order * order)
            .map(|i| {
                let l = (i as f64).sqrt().floor() as usize;
                ((4.0 * PI / (2 * l + 1) as f64).sqrt() * formats::sh::clamped_cosine_band(l) * y[i]) as f32
            })
            .collect();
        let model = dense(pixel_layout(Basis::Sh { order }, 1, 1, 1), vec![row]);
        let pixel = single_pixel(&model, &env, ImageTarget::Pixels { width: 1, height: 1 });
        // SH order 10 truncates the clamped cosine (its bands fall off as l^-2.5): ~1%.
        assert_close(pixel, brute_force_diffuse(&env, normal), 1e-2, &format!("n = {normal}"));
    }
}

#[test]
fn rotate_y_90_equals_the_map_rolled_a_quarter_to_the_left() {
    let env = smooth_env(64);
    let (w, h) = (env.width(), env.height());
    let mut rolled = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            rolled.set(x, y, env.image.get((x + w / 4) % w, y));
        }
    }
    let rolled = LatLongMap { image: rolled };
    for basis in [Basis::Cube { resolution: 8 }, Basis::Sh { order: 6 }] {
        // Four pixels with different positive rows.
        let rows: Vec<Vec<f32>> =
            (0..4).map(|r| (0..basis.len()).map(|j| ((j * 7 + r * 5) % 9) as f32 * 0.01).collect()).collect();
        let model = dense(pixel_layout(basis, 2, 2, 1), rows);
        let render = |env: &LatLongMap, degrees: f64| {
            Relighter::new(&model, env, ImageTarget::Pixels { width: 2, height: 2 }).unwrap().frame(degrees).image
        };
        let (rotated, reference, unrotated) = (render(&env, 90.0), render(&rolled, 0.0), render(&env, 0.0));
        for (p, (a, b)) in rotated.pixels.iter().zip(&reference.pixels).enumerate() {
            assert_close(*a, b.map(f64::from), 1e-5, &format!("{basis}, pixel {p}"));
        }
        assert!(
            unrotated.pixels.iter().zip(&reference.pixels).any(|(a, b)| (a[0] - b[0]).abs() > 1e-3 * b[0].abs()),
            "{basis}: the test map must not be rotation invariant"
        );
    }
}

#[test]
fn rotated_background_shows_plus_z_light_at_plus_x() {
    // A map lit only around +Z (u = ½, v = ½). Rotating by 90° about +Y takes +Z to +X, so an
    // escaped camera ray towards +X sees it, one towards −X does not.
    let mut env = uniform_env(64, [0.0; 3]);
    for y in 14..18 {
        for x in 30..34 {
            env.image.set(x, y, [5.0, 5.0, 5.0]);
        }
    }
    let samples = vec![
        PrimarySample::Escaped { direction: Vec3::X },
        PrimarySample::Escaped { direction: Vec3::NEG_X },
        PrimarySample::Escaped { direction: Vec3::Z },
    ];
    let model = dense(vertex_layout(Basis::Sh { order: 1 }, 1, 1, true), vec![vec![0.0]]);
    let target = ImageTarget::Vertices { gbuffer: GBuffer::from_samples(3, 1, 1, samples), albedo: vec![[1.0; 3]] };
    let relighter = Relighter::new(&model, &env, target).unwrap();
    let frame0 = relighter.frame(0.0).image;
    let frame90 = relighter.frame(90.0).image;
    assert_eq!(frame0.get(2, 0), [5.0; 3], "unrotated: +Z is lit");
    assert_eq!(frame0.get(0, 0), [0.0; 3], "unrotated: +X is dark");
    assert_eq!(frame90.get(0, 0), [5.0; 3], "rotated 90°: +X sees the +Z light");
    assert_eq!(frame90.get(1, 0), [0.0; 3], "rotated 90°: −X is dark");
    assert_eq!(frame90.get(2, 0), [0.0; 3], "rotated 90°: +Z is dark");
}

#[test]
fn pixel_rows_are_the_image_in_row_major_order_row_0_at_the_top() {
    let env = smooth_env(32);
    let (width, height) = (5, 3);
    let basis = Basis::Cube { resolution: 4 };
    // Pixel p picks texel 7p mod 96: distinct texels, distinct values.
    let pick = |p: usize| 7 * p % basis.len();
    let rows: Vec<Vec<f32>> = (0..width * height)
        .map(|p| {
            let mut row = vec![0.0; basis.len()];
            row[pick(p)] = 1.0;
            row
        })
        .collect();
    let model = dense(pixel_layout(basis, width, height, 1), rows);
    let relighter = Relighter::new(&model, &env, ImageTarget::Pixels { width, height }).unwrap();
    let lighting = relighter.lighting(0.0);
    let image = relighter.frame(0.0).image;
    assert_eq!((image.width, image.height), (width, height));
    for y in 0..height {
        for x in 0..width {
            assert_eq!(image.get(x, y), lighting.rgb(pick(y * width + x)), "pixel ({x}, {y})");
        }
    }
}

#[test]
fn three_channel_rows_use_each_channels_lighting() {
    let env = smooth_env(32);
    let basis = Basis::Cube { resolution: 4 };
    // Output o, channel c: row o·3 + c picks texel 10·o + 3·c + 1.
    let pick = |o: usize, c: usize| 10 * o + 3 * c + 1;
    let rows: Vec<Vec<f32>> = (0..2 * 3)
        .map(|r| {
            let mut row = vec![0.0; basis.len()];
            row[pick(r / 3, r % 3)] = 1.0;
            row
        })
        .collect();
    let model = dense(pixel_layout(basis, 2, 1, 3), rows);
    let relighter = Relighter::new(&model, &env, ImageTarget::Pixels { width: 2, height: 1 }).unwrap();
    let lighting = relighter.lighting(0.0);
    let image = relighter.frame(0.0).image;
    for o in 0..2 {
        let expected: [f32; 3] = std::array::from_fn(|c| lighting.channel(c)[pick(o, c)]);
        assert_eq!(image.get(o, 0), expected, "output {o}");
        assert_ne!(expected[0], expected[1], "the picked texels must differ");
    }
}

/// A 2 × 2 quad in z = 0 facing +Z, albedo 0.2 on its left edge (x = −1) and 0.8 on its right
/// (x = +1), and a camera at z = 3 looking down −Z whose view spans [−2, 2]² at z = 0.
fn quad_scene() -> Scene {
    let positions = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let albedo = vec![[0.2; 3], [0.8; 3], [0.8; 3], [0.2; 3]];
    let mut scene =
        Scene::from_triangles("quad".into(), positions, Vec::new(), albedo, vec![[0, 1, 2], [0, 2, 3]]).unwrap();
    scene.cameras.push(Camera {
        name: "front".into(),
        to_world: DMat4::from_translation(DVec3::new(0.0, 0.0, 3.0)),
        yfov: 2.0 * (2.0f64 / 3.0).atan(),
        aspect_ratio: Some(1.0),
    });
    scene
}

#[test]
fn vertex_rows_rasterise_through_the_camera() {
    let scene = quad_scene();
    let accel = trace::SceneAccel::build(&scene);
    let (w, h, spp) = (16, 16, 4);
    let build = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| GBuffer::build(&scene, &accel, &scene.cameras[0], w, h, spp, 7).unwrap())
    };
    let gbuffer = build(1);
    assert_eq!(gbuffer.samples(), build(3).samples(), "G-buffer independent of the thread count");
    assert!((gbuffer.coverage() - 0.25).abs() < 1e-9, "the quad covers the central quarter");

    let env_radiance = [0.5f32, 1.0, 1.5];
    let env = uniform_env(64, env_radiance);
    let basis = Basis::Cube { resolution: 16 };
    let row = furnace_row(DVec3::Z, 16);
    let row_sum: f64 = row.iter().map(|&t| t as f64).sum();
    let model = dense(vertex_layout(basis, 4, 1, false), vec![row; 4]);
    let target = ImageTarget::Vertices { gbuffer, albedo: scene.albedo.clone() };
    let image = Relighter::new(&model, &env, target).unwrap().frame(0.0).image;

    // World x of pixel column i: −2 + 4i/w. Albedo is linear in x over the quad, so a fully
    // covered pixel's mean lies between the albedo at its left and right edges.
    let albedo_at = |x: f64| 0.2 + 0.6 * (x + 1.0) / 2.0;
    for j in 0..h {
        for i in 0..w {
            let p = image.get(i, j);
            let inside = (4..12).contains(&i) && (4..12).contains(&j);
            let outside = !(3..13).contains(&i) || !(3..13).contains(&j);
            for c in 0..3 {
                let l = env_radiance[c] as f64;
                if inside {
                    let (x0, x1) = (-2.0 + 4.0 * i as f64 / w as f64, -2.0 + 4.0 * (i + 1) as f64 / w as f64);
                    let (lo, hi) = (albedo_at(x0) * l * row_sum, albedo_at(x1) * l * row_sum);
                    assert!(
                        p[c] as f64 >= lo * (1.0 - 1e-5) && p[c] as f64 <= hi * (1.0 + 1e-5),
                        "pixel ({i}, {j}) channel {c}: {} not in [{lo}, {hi}]",
                        p[c]
                    );
                } else if outside {
                    assert_eq!(p[c], env_radiance[c], "background pixel ({i}, {j})");
                }
            }
        }
    }
    // Left of the image is −X: the dark (0.2) edge.
    assert!(image.get(4, 8)[0] < image.get(11, 8)[0]);
}

#[test]
fn synthesis_is_independent_of_the_thread_count() {
    let basis = Basis::Cube { resolution: 8 };
    let rows: Vec<Vec<f32>> =
        (0..301).map(|r| (0..basis.len()).map(|j| ((r * 31 + j * 17) % 101) as f32 / 101.0 - 0.3).collect()).collect();
    let model = dense(pixel_layout(basis, 301, 1, 1), rows);
    let env = smooth_env(32);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let relighter = Relighter::new(&model, &env, ImageTarget::Pixels { width: 301, height: 1 }).unwrap();
            let lighting = relighter.lighting(33.0);
            relighter.output_radiance(&lighting)
        })
    };
    assert_eq!(run(1), run(4));
    // And the model sees the basis it was built for.
    assert_eq!(model.layout().basis, basis);
}

/// A sun-like map: a dim sky and a 2×2-texel sun 10⁴ times brighter, the kind of map whose
/// truncated SH expansion rings below zero.
fn sun_env(width: usize) -> LatLongMap {
    let mut env = uniform_env(width, [0.2, 0.25, 0.3]);
    let (x, y) = (width / 3, width / 8);
    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        env.image.set(x + dx, y + dy, [3000.0, 2500.0, 2000.0]);
    }
    env
}

/// Pixel rows that show the lighting itself in one direction each (row = Y_i(ω_pixel), the
/// sharpest transfer there is: a mirror or an unoccluded view of the sky), ω over a lat-long
/// grid of the image.
fn sh_view_of_the_sky(order: usize, width: usize, height: usize) -> (Model, Vec<DVec3>) {
    let dirs: Vec<DVec3> = (0..width * height)
        .map(|p| {
            LatLongMap::direction(((p % width) as f64 + 0.5) / width as f64, ((p / width) as f64 + 0.5) / height as f64)
        })
        .collect();
    let rows = dirs
        .iter()
        .map(|&d| {
            let mut y = vec![0.0; order * order];
            formats::sh::eval(order, d, &mut y);
            y.into_iter().map(|v| v as f32).collect()
        })
        .collect();
    (dense(pixel_layout(Basis::Sh { order }, width, height, 1), rows), dirs)
}

#[test]
fn sh_windows_reduce_the_negative_pixels_of_a_sun_and_match_the_windowed_expansion() {
    use formats::sh::Window;
    use relight::negative::NegativeRadiance;
    let (order, width, height) = (10, 32, 16);
    let env = sun_env(128);
    let (model, dirs) = sh_view_of_the_sky(order, width, height);
    let coeffs = formats::sh::project_latlong(&env, order);
    let render = |window: Window| {
        let relighter = Relighter::new(&model, &env, ImageTarget::Pixels { width, height }).unwrap();
        relighter.with_sh_window(window).unwrap().frame(0.0).image
    };
    let plain = NegativeRadiance::of(&render(Window::None));
    assert!(plain.pixels > 0, "the truncated sun must ring: {plain:?}");
    for window in [Window::Hann, Window::Lanczos] {
        let image = render(window);
        let negative = NegativeRadiance::of(&image);
        assert!(
            negative.pixels < plain.pixels && negative.most_negative > plain.most_negative,
            "{window:?}: {negative:?} vs unwindowed {plain:?}"
        );
        // Each pixel is Σ_lm w_l L_lm Y_lm(ω), with w_l from the window's closed form.
        let mut windowed = coeffs.clone();
        for l in 0..order {
            let x = l as f64 / order as f64;
            let w = match window {
                Window::Hann => (1.0 + (PI * x).cos()) / 2.0,
                _ if l == 0 => 1.0,
                _ => (PI * x).sin() / (PI * x),
            };
            windowed[l * l..(l + 1) * (l + 1)].iter_mut().for_each(|c| *c = c.map(|v| v * w));
        }
        let scale = coeffs[0][0];
        for (p, &d) in dirs.iter().enumerate() {
            let expected = formats::sh::reconstruct(&windowed, d);
            for c in 0..3 {
                let found = image.pixels[p][c] as f64;
                assert!(
                    (found - expected[c]).abs() <= 1e-4 * scale,
                    "{window:?} pixel {p}: {found} vs {}",
                    expected[c]
                );
            }
        }
    }
}

#[test]
fn sh_window_is_refused_for_a_cube_model() {
    let env = uniform_env(32, [1.0; 3]);
    let model = dense(pixel_layout(Basis::Cube { resolution: 2 }, 1, 1, 1), vec![vec![0.0; 24]]);
    let relighter = Relighter::new(&model, &env, ImageTarget::Pixels { width: 1, height: 1 }).unwrap();
    let refused = relighter.with_sh_window(formats::sh::Window::Lanczos).err().map(|e| e.to_string());
    assert_eq!(
        refused.as_deref(),
        Some("an SH window (lanczos) applies to SH lighting, but the model's basis is cube:2")
    );
}
