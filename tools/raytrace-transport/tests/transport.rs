//! The transport rows against closed forms: the furnace, orientation, occluders of known solid
//! angle, the SH clamped-cosine lobe, scale invariance, determinism, and pixel rows.

mod common;

use common::*;
use formats::cubemap::{direction_to_texel, CubeMapTexel};
use glam::{DVec3, Vec3};
use raytrace_transport::{compute_matrix, PixelSpec, RowSpec};
use trace::SceneAccel;

fn upward_plane() -> formats::scene::Scene {
    // u × v = (0,0,2) × (2,0,0) = +Y.
    SceneBuilder::default()
        .quad(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 2.0), Vec3::new(2.0, 0.0, 0.0), GREY)
        .build()
}

#[test]
fn furnace_unoccluded_vertex_rows_sum_to_one() {
    let scene = upward_plane();
    for r in [4, 8, 16] {
        let m = matrix(&scene, spec(RowSpec::Vertices, &format!("cube:{r}"), 64));
        assert_eq!((m.rows, m.cols), (4, 6 * r * r));
        for v in 0..m.rows {
            let sum = row_sum(m.row(v));
            assert!((sum - 1.0).abs() < 1e-3, "R={r} vertex {v}: row sum {sum}");
            assert!(m.row(v).iter().all(|&x| x >= 0.0));
        }
    }
}

#[test]
fn orientation_plus_x_normal_sees_only_plus_x_texels() {
    // u × v = (0,1,0) × (0,0,1) = +X.
    let scene = SceneBuilder::default()
        .quad(Vec3::new(0.0, -0.5, -0.5), Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 1.0), GREY)
        .build();
    let r = 8;
    let m = matrix(&scene, spec(RowSpec::Vertices, "cube:8", 16));
    let row = m.row(0);
    for (j, &value) in row.iter().enumerate() {
        if texel_corners(j, r).iter().all(|c| c.x <= 0.0) {
            assert_eq!(value, 0.0, "texel {j} lies behind the +X normal but got {value}");
        }
    }
    let centre = CubeMapTexel { face: formats::cubemap::CubeFace::PosX, row: r / 2, col: r / 2 }.index(r);
    assert!(row[centre] > 0.0);
    assert_eq!(direction_to_texel(DVec3::new(1.0, 1e-3, 1e-3), r).face, formats::cubemap::CubeFace::PosX);
    assert!((row_sum(row) - 1.0).abs() < 2e-3, "row sum {}", row_sum(row));
}

/// A small floor patch with its first vertex at the origin, under a ceiling at height 1.
fn floor_under(ceiling_corner: Vec3, ceiling_u: Vec3, ceiling_v: Vec3) -> formats::scene::Scene {
    SceneBuilder::default()
        .quad(Vec3::ZERO, Vec3::new(0.0, 0.0, 0.01), Vec3::new(0.01, 0.0, 0.0), GREY)
        .quad(ceiling_corner, ceiling_u, ceiling_v, GREY)
        .build()
}

#[test]
fn infinite_ceiling_blocks_everything() {
    let s = 1e4;
    let scene = floor_under(Vec3::new(-s, 1.0, -s), Vec3::new(2.0 * s, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0 * s));
    let m = matrix(&scene, spec(RowSpec::Vertices, "cube:8", 4));
    for v in 0..4 {
        // Uncovered: directions below elevation atan(1/10⁴) (cos-weighted fraction ~ 10⁻⁸).
        assert!(row_sum(m.row(v)) < 1e-4, "vertex {v}: {}", row_sum(m.row(v)));
    }
}

#[test]
fn half_plane_ceiling_blocks_exactly_the_texels_it_covers() {
    let s = 1e4;
    let scene = floor_under(Vec3::new(0.0, 1.0, -s), Vec3::new(s, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0 * s));
    let r = 16;
    let shadowed = matrix(&scene, spec(RowSpec::Vertices, "cube:16", 16));
    let mut unshadowed_spec = spec(RowSpec::Vertices, "cube:16", 16);
    unshadowed_spec.shadowed = false;
    let unshadowed = matrix(&scene, unshadowed_spec);
    // Vertex 0 sits at the origin, right under the ceiling's edge x = 0: the ceiling covers
    // exactly the directions with x > 0 (up to elevation atan(1/10⁴) near ±z), so half of the
    // cosine-weighted hemisphere.
    let (row, free) = (shadowed.row(0), unshadowed.row(0));
    let sum = row_sum(row);
    assert!((sum - 0.5).abs() < 2e-3, "row sum {sum}");
    let (mut covered, mut open) = (0, 0);
    for j in 0..row.len() {
        let corners = texel_corners(j, r);
        if corners.iter().all(|c| c.x >= 0.0 && c.y >= 1e-3 * c.length()) {
            assert_eq!(row[j], 0.0, "texel {j} is under the ceiling");
            covered += 1;
        } else if corners.iter().all(|c| c.x <= 0.0) {
            // Same seed → same sample directions: the open texels are bit-identical.
            assert_eq!(row[j], free[j], "texel {j} is open sky");
            open += usize::from(free[j] > 0.0);
        }
    }
    assert!(covered > 0 && open > 0, "covered {covered}, open {open}");
}

#[test]
fn sh_rows_of_an_unoccluded_point_are_the_clamped_cosine_lobe() {
    let n = Vec3::new(1.0, 2.0, 3.0).normalize();
    let u = n.cross(Vec3::X).normalize();
    let v = n.cross(u); // u × v = n
    let scene = SceneBuilder::default().quad(-0.5 * (u + v), u, v, GREY).build();
    let order = 6;
    let m = matrix(&scene, spec(RowSpec::Vertices, "sh:6", 16));
    assert_eq!(m.cols, 36);
    // a_l = 2∫₀¹ t P_l(t) dt (Ramamoorthi & Hanrahan 2001, A_l/π): the lobe max(0, n·ω)/π has
    // coefficients a_l · Y_lm(n) (Funk–Hecke).
    let a = [1.0, 2.0 / 3.0, 0.25, 0.0, -1.0 / 24.0, 0.0];
    let mut y = vec![0.0; order * order];
    formats::sh::eval(order, n.as_dvec3(), &mut y);
    for vertex in 0..4 {
        for (l, a_l) in a.iter().enumerate() {
            for mm in -(l as i64)..=l as i64 {
                let i = formats::sh::index(l, mm);
                let want = a_l * y[i];
                let got = m.row(vertex)[i] as f64;
                assert!((got - want).abs() < 1e-3, "vertex {vertex} l={l} m={mm}: {got} vs {want}");
            }
        }
    }
}

/// Floor and a wall standing on it (a contact), plus a floating roof, 64 units across: the
/// coordinates are whole numbers, so translation by 10⁵ is exact in f32. (At 10⁵ the f32 ulp
/// is 1/128 and the robust ray offset grows to ~0.05 to match; visibility of rays grazing an
/// occluder's edge shifts by that over the distance to the edge, which is why the test scene
/// is not tiny: the same relative change as a 1-unit scene translated by ~10³.)
fn contact_scene(scale: f32, offset: Vec3) -> formats::scene::Scene {
    SceneBuilder::default()
        .grid_quad(Vec3::new(-32.0, 0.0, -32.0), Vec3::new(0.0, 0.0, 64.0), Vec3::new(64.0, 0.0, 0.0), 8, GREY)
        .grid_quad(Vec3::new(0.0, 0.0, -16.0), Vec3::new(0.0, 16.0, 0.0), Vec3::new(0.0, 0.0, 32.0), 4, GREY)
        .quad(Vec3::new(-24.0, 24.0, -8.0), Vec3::new(16.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 16.0), GREY)
        .transformed(scale, offset)
        .build()
}

#[test]
fn rows_do_not_depend_on_scene_scale_or_position() {
    let spec = spec(RowSpec::Vertices, "cube:8", 4);
    let reference = matrix(&contact_scene(1.0, Vec3::ZERO), spec);
    for (scale, offset) in [(1.0, Vec3::splat(1e5)), (1e-3, Vec3::ZERO), (1e-3, Vec3::new(-2.0, 5.0, 1.0))] {
        let m = matrix(&contact_scene(scale, offset), spec);
        let mut worst: f64 = 0.0;
        let mut total = 0.0;
        for v in 0..m.rows {
            let diff: f64 = m.row(v).iter().zip(reference.row(v)).map(|(a, b)| (a - b).abs() as f64).sum();
            worst = worst.max(diff);
            total += diff;
        }
        // Same seed, same directions: only rays grazing an occluder's edge may change.
        assert!(total / (m.rows as f64) < 1e-3, "scale {scale} offset {offset}: mean L1 {}", total / m.rows as f64);
        assert!(worst < 1e-2, "scale {scale} offset {offset}: worst row L1 {worst}");
    }
}

#[test]
fn flat_floor_never_shadows_itself_at_any_scale() {
    for (scale, offset) in [(1.0, Vec3::ZERO), (1.0, Vec3::splat(1e5)), (1e-3, Vec3::ZERO)] {
        let scene = SceneBuilder::default()
            .grid_quad(Vec3::new(-4.0, 0.0, -4.0), Vec3::new(0.0, 0.0, 8.0), Vec3::new(8.0, 0.0, 0.0), 8, GREY)
            .transformed(scale, offset)
            .build();
        let shadowed = matrix(&scene, spec(RowSpec::Vertices, "cube:8", 2));
        let mut open = spec(RowSpec::Vertices, "cube:8", 2);
        open.shadowed = false;
        let unshadowed = matrix(&scene, open);
        assert_eq!(shadowed.data, unshadowed.data, "self-shadowing speckle at scale {scale}, offset {offset}");
    }
}

#[test]
fn same_seed_gives_identical_bytes_at_any_thread_count() {
    let scene = contact_scene(1.0, Vec3::ZERO);
    let accel = SceneAccel::build(&scene);
    let vertices = spec(RowSpec::Vertices, "cube:4", 3);
    let one = compute_matrix(&scene, &accel, vertices, &pool(1)).unwrap().0;
    let three = compute_matrix(&scene, &accel, vertices, &pool(3)).unwrap().0;
    assert_eq!(one.data, three.data);
    let mut reseeded = vertices;
    reseeded.seed += 1;
    assert_ne!(one.data, compute_matrix(&scene, &accel, reseeded, &pool(3)).unwrap().0.data, "the seed must matter");

    let mut scene = scene;
    scene.cameras.push(camera_looking(DVec3::new(-3.0, 2.0, 0.5), DVec3::new(1.0, -0.6, 0.0), DVec3::Y, 50.0));
    let accel = SceneAccel::build(&scene);
    let pixels = spec(RowSpec::Pixels(PixelSpec { camera: 0, width: 6, height: 5, pixel_samples: 2 }), "sh:3", 2);
    let one = compute_matrix(&scene, &accel, pixels, &pool(1)).unwrap().0;
    let three = compute_matrix(&scene, &accel, pixels, &pool(3)).unwrap().0;
    assert_eq!(one.data, three.data);
}

fn pixel_spec(width: usize, pixel_samples: usize) -> RowSpec {
    RowSpec::Pixels(PixelSpec { camera: 0, width, height: width, pixel_samples })
}

#[test]
fn sky_pixels_are_exactly_their_escape_texels() {
    let mut scene = upward_plane();
    let camera = camera_looking(DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.3, 1.0, 0.2), DVec3::Z, 60.0);
    scene.cameras.push(camera.clone());
    let (w, r) = (8, 4);
    let m = matrix(&scene, spec(pixel_spec(w, 4), "cube:4", 1));
    assert_eq!((m.rows, m.cols), (w * w, 6 * r * r));
    for p in 0..m.rows {
        let row = m.row(p);
        assert_eq!(row_sum(row), 1.0, "pixel {p}");
        // Nonzero only in texels that the pixel's footprint touches.
        let (x, y) = ((p % w) as f64, (p / w) as f64);
        let mut footprint = std::collections::HashSet::new();
        for j in 0..=8 {
            for i in 0..=8 {
                let d = camera.ray_direction(x + i as f64 / 8.0, y + j as f64 / 8.0, w, w);
                footprint.insert(direction_to_texel(d, r).index(r));
            }
        }
        for (j, &value) in row.iter().enumerate() {
            assert!(value == 0.0 || footprint.contains(&j), "pixel {p}: texel {j} = {value} outside the footprint");
            assert!(value == 0.0 || value == 0.25 || value == 0.5 || value == 0.75 || value == 1.0);
        }
    }
}

#[test]
fn plane_pixels_sum_to_the_albedo() {
    let down = camera_looking(DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.1, -1.0, 0.0), DVec3::Z, 60.0);
    // Grey: one channel.
    let mut grey = SceneBuilder::default()
        .quad(Vec3::new(-50.0, 0.0, -50.0), Vec3::new(0.0, 0.0, 100.0), Vec3::new(100.0, 0.0, 0.0), GREY)
        .build();
    grey.cameras.push(down.clone());
    let m = matrix(&grey, spec(pixel_spec(4, 2), "cube:8", 16));
    assert_eq!(m.rows, 16);
    for p in 0..m.rows {
        assert!((row_sum(m.row(p)) - 0.5).abs() < 1e-3, "pixel {p}: {}", row_sum(m.row(p)));
    }
    // Coloured: three rows per pixel, row pixel·3 + c, each summing to albedo[c].
    let albedo = [0.2, 0.5, 0.8];
    let mut rgb = SceneBuilder::default()
        .quad(Vec3::new(-50.0, 0.0, -50.0), Vec3::new(0.0, 0.0, 100.0), Vec3::new(100.0, 0.0, 0.0), albedo)
        .build();
    rgb.cameras.push(down);
    let m = matrix(&rgb, spec(pixel_spec(4, 2), "cube:8", 16));
    assert_eq!(m.rows, 48);
    for p in 0..16 {
        for (c, a) in albedo.iter().enumerate() {
            let sum = row_sum(m.row(3 * p + c));
            assert!((sum - *a as f64).abs() < 1e-3, "pixel {p} channel {c}: {sum}");
        }
    }
}

#[test]
fn camera_rays_stop_at_back_faces() {
    // A quad facing down (u × v = −Y) seen from above: one-sided, so black from the camera, and
    // it hides the sky below it (trace::camera's rule, as mc-render and Mitsuba 3 render it):
    // every pixel row is zero, no sample escapes, and no transport ray is cast.
    let mut scene = SceneBuilder::default()
        .quad(Vec3::new(-50.0, 0.0, -50.0), Vec3::new(100.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 100.0), GREY)
        .build();
    scene.cameras.push(camera_looking(DVec3::new(0.0, 1.0, 0.0), DVec3::NEG_Y, DVec3::Z, 60.0));
    let accel = SceneAccel::build(&scene);
    let (m, stats) = compute_matrix(&scene, &accel, spec(pixel_spec(4, 1), "cube:4", 4), &pool(2)).unwrap();
    assert_eq!(stats.back_faces_passed, 16);
    assert_eq!(stats.camera_rays, 16);
    assert_eq!(stats.escaped_camera_samples, 0);
    assert_eq!(stats.lost_camera_samples, 0);
    assert_eq!(stats.transport_rays, 0);
    for p in 0..m.rows {
        assert!(m.row(p).iter().all(|&value| value == 0.0), "pixel {p} sees the back face: black");
    }
    // From below the same quad is the front face: lit by the lower hemisphere, sum = albedo.
    scene.cameras[0] = camera_looking(DVec3::new(0.0, -1.0, 0.0), DVec3::Y, DVec3::Z, 60.0);
    let m = matrix(&scene, spec(pixel_spec(4, 1), "cube:8", 16));
    for p in 0..m.rows {
        assert!((row_sum(m.row(p)) - 0.5).abs() < 1e-3, "pixel {p}: {}", row_sum(m.row(p)));
    }
}

#[test]
fn statistics_count_rays_and_skipped_texels() {
    let scene = upward_plane();
    let accel = SceneAccel::build(&scene);
    let r = 8;
    let (_, stats) = compute_matrix(&scene, &accel, spec(RowSpec::Vertices, "cube:8", 4), &pool(1)).unwrap();
    // Normal +Y with R even: the horizon runs along texel edges, so exactly the lower half of
    // the four side faces and the whole −Y face are skipped: (4·R²/2 + R²) texels per vertex.
    let skipped = (4 * r * r / 2 + r * r) as u64;
    assert_eq!(stats.texels_below_horizon, 4 * skipped);
    assert_eq!(stats.rays_skipped_below_horizon, 4 * skipped * 4);
    let above = 4 * (6 * r * r) as u64 * 4 - stats.rays_skipped_below_horizon;
    // Nothing lies above a lone plane: every sample above the horizon is unoccludable (rule b).
    assert_eq!(stats.rays_skipped_unoccludable, above);
    assert_eq!(stats.points_without_occluders, 4);
    assert_eq!(stats.transport_rays, 0);
    assert_eq!(accel.rays_cast(), stats.rays_traced);
    // Without skipping, those samples are traced (and all miss: the same rows).
    let mut traced = spec(RowSpec::Vertices, "cube:8", 4);
    traced.skip_unoccludable = false;
    let (_, stats) = compute_matrix(&scene, &accel, traced, &pool(1)).unwrap();
    assert_eq!(stats.transport_rays, above);
    assert_eq!(stats.rays_skipped_unoccludable, 0);
    assert_eq!(stats.texels_below_horizon, 4 * skipped);
    assert_eq!(stats.rays_traced, stats.transport_rays);
}

#[test]
fn sh_band_zero_is_the_cube_row_sum_under_shadowing() {
    // sh:4 integrates over the cube of resolution 8 (R ≥ 2L, at least 8) with the same
    // per-row streams as cube:8, so the same samples and the same visibility: the constant
    // term is Y₀₀ = 1/(2√π) times the cube row's sum.
    let scene = contact_scene(1.0, Vec3::ZERO);
    let sh = matrix(&scene, spec(RowSpec::Vertices, "sh:4", 4));
    let cube = matrix(&scene, spec(RowSpec::Vertices, "cube:8", 4));
    let y00 = 0.5 / std::f64::consts::PI.sqrt();
    for v in 0..scene.positions.len() {
        let want = y00 * row_sum(cube.row(v));
        assert!((sh.row(v)[0] as f64 - want).abs() < 1e-5, "vertex {v}: {} vs {want}", sh.row(v)[0]);
    }
}
