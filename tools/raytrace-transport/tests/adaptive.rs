//! Adaptive texel sampling (`TexelSamplingMode::Adaptive`): exactly the one-ray rows where no
//! visibility is mixed, close to many fixed rays where it is, nearer the exact visible
//! projected solid angle than one ray per texel, and the same rows at any thread count and in
//! any range of outputs.

mod common;

use common::{camera_looking, compute_in_ranges, pool, row_sum, spec, SceneBuilder, GREY};
use formats::basis::Basis;
use formats::scene::Scene;
use glam::{DVec3, Vec3};
use raytrace_transport::{compute_matrix, Plan, RowSpec, Statistics, TexelSamplingMode, TransportSpec};
use trace::SceneAccel;

fn adaptive(mut spec: TransportSpec, max: usize) -> TransportSpec {
    spec.texel_sampling = TexelSamplingMode::Adaptive;
    spec.texel_samples = max;
    spec
}

fn run(scene: &Scene, spec: TransportSpec, threads: usize) -> (Vec<f32>, Statistics) {
    let accel = SceneAccel::build(scene);
    let (m, stats) = compute_matrix(scene, &accel, spec, &pool(threads)).expect("transport");
    (m.data, stats)
}

/// A 4 × 4 floor of 2 × 2 around the origin (25 vertices, normals +Y) under a large square
/// occluder at height `H` covering x ∈ [0, X], z ∈ [−Z, Z]: the outline of its shadow in a
/// vertex's sky crosses many texels.
const H: f32 = 0.5;
const X: f32 = 4.0;
const Z: f32 = 4.0;

fn shadowed_floor() -> Scene {
    SceneBuilder::default()
        .grid_quad(Vec3::new(-1.0, 0.0, 1.0), Vec3::X * 2.0, Vec3::new(0.0, 0.0, -2.0), 4, GREY)
        // Facing down (u × v = −Y), towards the floor.
        .quad(Vec3::new(0.0, H, -Z), Vec3::new(X, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0 * Z), GREY)
        .build()
}

/// Form factor from a differential area to a parallel rectangle a × b at height h with one
/// corner straight above it (e.g. Howell's catalogue of configuration factors, C-11):
/// F = 1/(2π) [A/√(1+A²) atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))], A = a/h, B = b/h, i.e.
/// (1/π) ∫ cos θ dω over the rectangle.
fn corner_form_factor(a: f64, b: f64, h: f64) -> f64 {
    let (a, b) = (a / h, b / h);
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * std::f64::consts::PI)
}

/// Signed corner form factor: rectangles spanning negative extents subtract (superposition).
fn signed_corner(a: f64, b: f64, h: f64) -> f64 {
    a.signum() * b.signum() * corner_form_factor(a.abs(), b.abs(), h)
}

/// (1/π) ∫ V cos θ dω of a floor point p: one minus the occluder's form factor.
fn exact_visible(p: Vec3) -> f64 {
    let (x0, x1) = ((0.0 - p.x) as f64, (X - p.x) as f64);
    let (z0, z1) = ((-Z - p.z) as f64, (Z - p.z) as f64);
    let h = H as f64;
    let f = signed_corner(x1, z1, h) - signed_corner(x0, z1, h) - signed_corner(x1, z0, h) + signed_corner(x0, z0, h);
    1.0 - f
}

#[test]
fn the_form_factor_reference_is_right() {
    // A quarter-plane covers a quarter of the projected hemisphere.
    assert!((corner_form_factor(1e6, 1e6, 1.0) - 0.25).abs() < 1e-5);
    // Against the midpoint rule of (1/π) ∫∫ h² / (x² + y² + h²)² dx dy over the rectangle.
    for (a, b, h) in [(1.0, 1.0, 1.0), (3.0, 0.5, 0.5), (0.2, 2.0, 1.5)] {
        let n = 800;
        let (dx, dy) = (a / n as f64, b / n as f64);
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let (x, y) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dy);
                sum += h * h / (x * x + y * y + h * h).powi(2) * dx * dy;
            }
        }
        let numeric = sum / std::f64::consts::PI;
        let f = corner_form_factor(a, b, h);
        assert!((f - numeric).abs() < 1e-6, "{a}×{b} at {h}: {f} vs {numeric}");
    }
}

/// Where nothing occludes (a lone plane, every ray traced), adaptive sampling is one ray per
/// texel, bit for bit, with no extra ray, for cube and SH rows.
#[test]
fn without_mixed_texels_adaptive_is_one_ray_per_texel_exactly() {
    let scene = SceneBuilder::default().grid_quad(Vec3::ZERO, Vec3::X, Vec3::new(0.0, 0.0, -1.0), 2, GREY).build();
    for basis in ["cube:8", "sh:3"] {
        let mut fixed = spec(RowSpec::Vertices, basis, 1);
        fixed.skip_unoccludable = false;
        let (one, one_stats) = run(&scene, fixed, 2);
        let (adapt, adapt_stats) = run(&scene, adaptive(fixed, 16), 2);
        assert!(one == adapt, "{basis}: rows differ");
        assert!(one_stats.transport_rays > 0);
        assert_eq!(adapt_stats.transport_rays, one_stats.transport_rays, "{basis}: no extra ray");
        assert_eq!(adapt_stats.texels_refined, 0);
    }
}

/// With at most one ray per texel there is nothing to refine: the rows of one fixed ray, bit
/// for bit, even where visibility is mixed (so `--texel-samples 1` reads the same in both modes).
#[test]
fn adaptive_with_one_ray_is_fixed_with_one_ray() {
    let scene = shadowed_floor();
    let base = spec(RowSpec::Vertices, "cube:8", 1);
    let (one, one_stats) = run(&scene, base, 2);
    let (adapt, stats) = run(&scene, adaptive(base, 1), 2);
    assert!(one == adapt);
    assert_eq!((stats.texels_refined, stats.transport_rays), (0, one_stats.transport_rays));
    assert!(run(&scene, adaptive(base, 4), 2).1.texels_refined > 0, "the scene has mixed texels");
}

/// Under a large occluder: the columns that adaptive sampling changed are the refined ones;
/// they are near many fixed rays per texel (much nearer than one ray), all others are the
/// one-ray columns bit for bit, and only a small part of the texels was refined.
#[test]
fn refined_texels_approach_many_rays_and_the_others_stay_one_ray() {
    let scene = shadowed_floor();
    let base = spec(RowSpec::Vertices, "cube:16", 1);
    let (one, _) = run(&scene, base, 2);
    let (adapt, stats) = run(&scene, adaptive(base, 16), 2);
    let mut many_spec = base;
    many_spec.texel_samples = 256;
    let (many, _) = run(&scene, many_spec, 2);
    let table = formats::cubemap::solid_angles(16);
    let cols = Basis::Cube { resolution: 16 }.len();
    let (mut changed, mut adapt_err, mut one_err, mut nonzero) = (0usize, 0.0f64, 0.0f64, 0usize);
    for (i, ((&o, &a), &m)) in one.iter().zip(&adapt).zip(&many).enumerate() {
        nonzero += (m != 0.0) as usize;
        if o == a {
            continue;
        }
        changed += 1;
        // Errors as fractions of the texel's whole (unoccluded, cos = 1) value ΔΩ/π.
        let full = table[i % cols] / std::f64::consts::PI;
        adapt_err += ((a - m) as f64).abs() / full;
        one_err += ((o - m) as f64).abs() / full;
    }
    assert!(changed > 0 && stats.texels_refined > 0);
    assert!(changed as u64 <= stats.texels_refined, "only refined texels change");
    assert!(stats.texels_refined * 3 < nonzero as u64, "{} of {nonzero} refined", stats.texels_refined);
    let (adapt_err, one_err) = (adapt_err / changed as f64, one_err / changed as f64);
    assert!(adapt_err < 0.03, "mean error of refined texels {adapt_err}");
    assert!(adapt_err * 4.0 < one_err, "refined {adapt_err} vs one ray {one_err}");
}

/// Whether the ray from floor point `p` along `d` hits the occluder rectangle (exactly).
fn hits_occluder(p: DVec3, d: DVec3) -> bool {
    if d.y <= 0.0 {
        return false;
    }
    let q = p + d * ((H as f64 - p.y) / d.y);
    (0.0..=X as f64).contains(&q.x) && (-Z as f64..=Z as f64).contains(&q.z)
}

/// Per texel that the occluder's outline crosses, (1/π) ∫_texel V cos θ dω by a 24 × 24
/// midpoint rule with the exact ray–rectangle test, against the adaptive and one-ray columns.
/// The row sums (the visible projected solid angle: one minus the form factor) agree with the
/// exact form factor too, within the texel-constant cosine noise of one ray per texel.
#[test]
fn adaptive_rows_match_the_exact_visible_projected_solid_angle() {
    let scene = shadowed_floor();
    let r = 16;
    let base = spec(RowSpec::Vertices, "cube:16", 1);
    let (one, _) = run(&scene, base, 2);
    let (adapt, stats) = run(&scene, adaptive(base, 16), 2);
    assert!(stats.texels_refined > 0);
    let cols = Basis::Cube { resolution: r }.len();
    let n = 24;
    let (mut crossed, mut adapt_err, mut one_err) = (0usize, 0.0f64, 0.0f64);
    for v in [2, 7, 12, 17, 22, 11, 13] {
        let p = scene.positions[v].as_dvec3();
        let exact = exact_visible(scene.positions[v]);
        let row_sum_adapt = row_sum(&adapt[v * cols..(v + 1) * cols]);
        assert!((row_sum_adapt - exact).abs() < 0.01, "vertex {v}: {row_sum_adapt} vs {exact}");
        for texel in 0..cols {
            let t = formats::cubemap::CubeMapTexel::from_index(texel, r);
            let (mut weight, mut value, mut hit, mut up) = (0.0, 0.0, 0, 0);
            for j in 0..n {
                for i in 0..n {
                    let (fs, ft) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
                    let u = formats::cubemap::face_direction(
                        t.face,
                        (t.col as f64 + fs) / r as f64,
                        (t.row as f64 + ft) / r as f64,
                    );
                    let jacobian = u.length().powi(-3);
                    let d = u.normalize();
                    weight += jacobian;
                    if d.y > 0.0 {
                        up += 1;
                        if hits_occluder(p, d) {
                            hit += 1;
                        } else {
                            value += jacobian * d.y;
                        }
                    }
                }
            }
            if hit == 0 || hit == up {
                continue;
            }
            crossed += 1;
            let solid = formats::cubemap::texel_solid_angle(t, r);
            let exact_texel = solid * value / weight / std::f64::consts::PI;
            let full = solid / std::f64::consts::PI;
            adapt_err += (adapt[v * cols + texel] as f64 - exact_texel).abs() / full;
            one_err += (one[v * cols + texel] as f64 - exact_texel).abs() / full;
        }
    }
    assert!(crossed > 50, "{crossed} texels crossed by the outline");
    let (adapt_err, one_err) = (adapt_err / crossed as f64, one_err / crossed as f64);
    assert!(adapt_err < 0.04, "mean error of crossed texels {adapt_err} (one ray {one_err})");
    assert!(adapt_err * 4.0 < one_err, "adaptive {adapt_err} vs one ray {one_err}");
}

/// The same adaptive pixel rows on 1 and 3 threads, and for any cut into ranges of outputs.
#[test]
fn adaptive_rows_do_not_depend_on_threads_or_shards() {
    let mut scene = shadowed_floor();
    scene.cameras.push(camera_looking(DVec3::new(-2.0, 1.5, 0.3), DVec3::new(1.0, -0.8, 0.0), DVec3::Y, 50.0));
    let rows = RowSpec::Pixels(raytrace_transport::PixelSpec { camera: 0, width: 9, height: 7, pixel_samples: 2 });
    let spec = adaptive(spec(rows, "cube:8", 1), 9);
    let (whole, stats) = run(&scene, spec, 1);
    assert!(stats.texels_refined > 0);
    let (three, _) = run(&scene, spec, 3);
    assert!(whole == three, "thread count changed the rows");
    let accel = SceneAccel::build(&scene);
    let plan = Plan::new(&scene, &accel, spec).unwrap();
    let (data, _) = compute_in_ranges(&plan, 2, &[0, 5, 6, 40, plan.outputs()]);
    assert!(data == whole, "ranges of outputs differ from the whole run");
}

/// Skipping rays that provably hit nothing leaves adaptive rows as they are, bit for bit: a
/// texel no geometry can occlude is decided as if its ray had been traced, so the texels
/// refined (and the fresh random numbers they draw) are those of tracing every ray. Vertex
/// rows of the bunny on its plane, where free texels lie beside occluded ones.
#[test]
fn skipping_does_not_change_adaptive_rows() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/bunny/bunny_on_plane.gltf");
    let scene = Scene::load(&path).unwrap();
    let skipped = adaptive(spec(RowSpec::Vertices, "cube:8", 1), 4);
    let mut traced = skipped;
    traced.skip_unoccludable = false;
    let (rows, s) = run(&scene, skipped, 2);
    let (all, t) = run(&scene, traced, 2);
    assert!(s.rays_skipped_unoccludable > 0 && s.texels_refined > 0, "{s:?}");
    assert_eq!(s.texels_refined, t.texels_refined);
    let differ = rows.iter().zip(&all).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "skipping changed {differ} entries");
    assert_eq!(s.transport_rays + s.rays_skipped_unoccludable, t.transport_rays);
}
