//! Glossy fixed-view pixel rows against closed forms and quadratures of the BRDF: directional
//! albedo under a uniform environment, a mirror-like metal reflecting one texel, MIS against
//! pure texel stratification, glossy interreflection, and skip rule 5 (Lambertian hits keep
//! their rows and cost no glossy work).

mod common;

use common::*;
use formats::cubemap::{direction_to_texel, texel_direction, CubeFace, CubeMapTexel};
use formats::npy::DenseMatrix;
use formats::scene::{Material, Scene};
use glam::{DVec3, Vec3};
use raytrace_transport::{
    compute_matrix, Bounces, BrdfSampling, MisHeuristic, PixelSpec, RowSpec, Statistics, TransportSpec,
};
use trace::brdf::{GgxLobe, PbrBrdf, ShadingFrame};
use trace::SceneAccel;

fn material(name: &str, roughness: f32, metallic: f32) -> Material {
    Material { name: name.into(), base_color: [1.0; 3], roughness, metallic, double_sided: false }
}

/// Every triangle of `scene` gets `m`.
fn with_material(mut scene: Scene, m: Material) -> Scene {
    scene.materials = vec![m];
    scene.triangle_material = vec![0; scene.triangles.len()];
    scene
}

/// A large plane y = 0 facing +Y with base colour `albedo`.
fn ground(albedo: [f32; 3]) -> Scene {
    let s = 100.0;
    SceneBuilder::default()
        .quad(Vec3::new(-s, 0.0, -s), Vec3::new(0.0, 0.0, 2.0 * s), Vec3::new(2.0 * s, 0.0, 0.0), albedo)
        .build()
}

fn run(scene: &Scene, spec: TransportSpec) -> (DenseMatrix, Statistics) {
    let accel = SceneAccel::build(scene);
    compute_matrix(scene, &accel, spec, &pool(2)).expect("transport")
}

fn pixels(width: usize, pixel_samples: usize) -> RowSpec {
    RowSpec::Pixels(PixelSpec { camera: 0, width, height: width, pixel_samples })
}

/// ∫ g(ω_o, ω_i) cos θ_i dω_i over the upper hemisphere (local frame, normal +Z), integrated
/// over the half vector h (dω_i = 4 (ω_o·h) dω_h, Walter et al. 2007 eq. 14) with
/// tan θ_h = α s/(1 − s), so that the midpoint rule in s resolves a lobe of any width α.
fn directional_albedo(alpha: f64, wo: Vec3, g: impl Fn(Vec3, Vec3) -> f64) -> f64 {
    let (n_s, n_phi) = (3000, 720);
    let mut sum = 0.0;
    for i in 0..n_s {
        let s = (i as f64 + 0.5) / n_s as f64;
        let tan = alpha * s / (1.0 - s);
        let theta = tan.atan();
        let dtheta = alpha / ((1.0 - s) * (1.0 - s)) / (1.0 + tan * tan) / n_s as f64;
        for j in 0..n_phi {
            let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / n_phi as f64;
            let h = DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos());
            let o_h = wo.as_dvec3().dot(h);
            if o_h <= 0.0 {
                continue;
            }
            let wi = 2.0 * o_h * h - wo.as_dvec3();
            if wi.z <= 0.0 {
                continue;
            }
            let dphi = 2.0 * std::f64::consts::PI / n_phi as f64;
            sum += g(wo, wi.as_vec3()) * wi.z * 4.0 * o_h * theta.sin() * dtheta * dphi;
        }
    }
    sum
}

/// The quadrature itself against closed forms: a Lambertian f = 1/π reflects 1, the F = 1
/// GGX lobe at α = 1 seen head-on reflects 1 − ln 2 (see `trace::brdf`'s tests).
#[test]
fn the_albedo_quadrature_reproduces_closed_forms() {
    let wo = Vec3::Z;
    let lambert = directional_albedo(1.0, wo, |_, _| std::f64::consts::FRAC_1_PI);
    assert!((lambert - 1.0).abs() < 1e-3, "Lambert: {lambert}");
    let lobe = GgxLobe { alpha: 1.0 };
    let ggx = directional_albedo(1.0, wo, |o, i| lobe.f(o, i) as f64);
    assert!((ggx - (1.0 - std::f64::consts::LN_2)).abs() < 1e-3, "GGX α 1: {ggx}");
}

/// A camera at `eye` looking at the origin of the ground, narrow enough that every pixel sees
/// the ground under (almost) the same ω_o; returns ω_o of the central ray.
fn camera_at(scene: &mut Scene, eye: DVec3, fov_degrees: f64) -> Vec3 {
    let camera =
        camera_looking(eye, -eye, if eye.normalize().y.abs() > 0.99 { DVec3::Z } else { DVec3::Y }, fov_degrees);
    let wo = -camera.ray_direction(0.5, 0.5, 1, 1);
    scene.cameras.push(camera);
    wo.normalize().as_vec3()
}

/// Row sum × L under a uniform environment L is the radiance the camera sees, L · E(ω_o) with
/// E the BRDF's directional albedo ∫ f cos dω_i: at roughness 0.2, 0.5 and 1.0, dielectric
/// and metal, grey and coloured (three rows, one per channel of F₀), sampled as `auto` chooses
/// (MIS for the sharp roughness 0.2 at cube:8 × 16 samples, texel strata alone for the others)
/// and with BRDF samples by MIS everywhere.
#[test]
fn uniform_environment_relights_a_glossy_plane_to_its_directional_albedo() {
    let eye = DVec3::new(0.0, 50f64.to_radians().cos(), 50f64.to_radians().sin()) * 3.0;
    let cases: [(f32, f32, [f32; 3]); 6] = [
        (0.2, 0.0, [0.5; 3]),
        (0.2, 1.0, [0.9, 0.6, 0.3]),
        (0.5, 0.0, [0.8; 3]),
        (0.5, 1.0, [0.9; 3]),
        (1.0, 1.0, [0.7; 3]),
        (1.0, 0.5, [0.2, 0.5, 0.8]),
    ];
    for (roughness, metallic, albedo) in cases {
        let mut scene = with_material(ground(albedo), material("glossy", roughness, metallic));
        let wo = camera_at(&mut scene, eye, 1.0);
        let brdf = PbrBrdf { base_color: albedo, roughness, metallic };
        let channels = if albedo[0] == albedo[1] && albedo[1] == albedo[2] { 1 } else { 3 };
        let wo_local = ShadingFrame::new(Vec3::Y).to_local(wo);
        let want: Vec<f64> = (0..channels)
            .map(|c| directional_albedo(brdf.lobe().alpha as f64, wo_local, |o, i| brdf.f_local(o, i)[c] as f64))
            .collect();
        for sampling in [BrdfSampling::Auto, BrdfSampling::Mis] {
            let mut spec = spec(pixels(2, 1), "cube:8", 16);
            spec.glossy.sampling = sampling;
            let (m, stats) = run(&scene, spec);
            assert_eq!(stats.channels, channels);
            assert_eq!((stats.glossy_hits, stats.diffuse_hits), (4, 0));
            let mis = sampling == BrdfSampling::Mis || roughness == 0.2;
            assert_eq!(stats.mis_hits, if mis { 4 } else { 0 }, "roughness {roughness} {sampling:?}");
            for (c, want) in want.iter().enumerate() {
                for p in 0..4 {
                    let got = row_sum(m.row(p * channels + c));
                    assert!(
                        (got / want - 1.0).abs() < 0.01,
                        "roughness {roughness} metallic {metallic} {sampling:?} channel {c} pixel {p}: row sum {got}, E(ω_o) {want}"
                    );
                }
            }
        }
    }
}

/// A metal of roughness 0.05 (α = 0.0025) under an environment lit in one texel: the pixel
/// sees that texel's radiance (times E(ω_o)) when it lies in the mirror direction of the
/// view, and nothing from the others: the row's mass is in the texel of the reflected view
/// direction. With one texel sample the strata alone would miss such a lobe; BRDF samples
/// (MIS) find it.
#[test]
fn mirror_like_metal_reflects_the_texel_in_the_mirror_direction() {
    let r = 8;
    // Reflected direction: the centre of an off-axis texel of the +Y face.
    let target = CubeMapTexel { face: CubeFace::PosY, row: 2, col: 5 };
    let reflected = texel_direction(target, r, 0.5, 0.5);
    let eye = DVec3::new(-reflected.x, reflected.y, -reflected.z) * 3.0;
    let mut scene = with_material(ground([0.9; 3]), material("mirror", 0.05, 1.0));
    let wo = camera_at(&mut scene, eye, 0.5);
    let (m, stats) = run(&scene, spec(pixels(2, 4), "cube:8", 1));
    assert_eq!(stats.mis_hits, stats.glossy_hits);
    assert_eq!(stats.glossy_hits, 16);
    let brdf = PbrBrdf { base_color: [0.9; 3], roughness: 0.05, metallic: 1.0 };
    let want = directional_albedo(brdf.lobe().alpha as f64, ShadingFrame::new(Vec3::Y).to_local(wo), |o, i| {
        brdf.f_local(o, i)[0] as f64
    });
    let lit = target.index(r);
    assert_eq!(direction_to_texel(reflected, r).index(r), lit);
    for p in 0..m.rows {
        let row = m.row(p);
        // Relit by L = 1 in the target texel only: the row's entry there.
        let seen = row[lit] as f64;
        assert!((seen / want - 1.0).abs() < 0.02, "pixel {p}: sees {seen} of the lit texel, E(ω_o) = {want}");
        let total = row_sum(row);
        assert!(seen >= 0.99 * total, "pixel {p}: only {seen} of {total} in the mirror texel");
        // Lit in the texel towards the camera, or straight up, the pixel stays dark.
        for other in [direction_to_texel(eye, r).index(r), direction_to_texel(DVec3::Y, r).index(r)] {
            assert!(row[other].abs() < 1e-4, "pixel {p}: texel {other} = {}", row[other]);
        }
    }
}

/// Relative L1 distance of two rows.
fn relative_l1(a: &[f32], b: &[f32]) -> f64 {
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y).abs() as f64).sum();
    diff / b.iter().map(|y| y.abs() as f64).sum::<f64>()
}

/// MIS (texel strata + VNDF samples, balance and power heuristics) is unbiased: at high sample
/// counts it matches pure texel stratification per texel, within the noise that two estimates
/// of different seeds show (MIS against MIS, texels against texels).
#[test]
fn mis_matches_pure_texel_stratification() {
    let reflected = texel_direction(CubeMapTexel { face: CubeFace::PosY, row: 5, col: 10 }, 16, 0.5, 0.5);
    let eye = DVec3::new(-reflected.x, reflected.y, -reflected.z) * 3.0;
    let row = |scene: &Scene, spec: TransportSpec, seed: u64| {
        let (m, stats) = run(scene, TransportSpec { seed, ..spec });
        (m.row(0).to_vec(), stats)
    };
    for (roughness, metallic) in [(0.3f32, 0.0f32), (0.2, 1.0)] {
        let mut scene = with_material(ground([0.7; 3]), material("glossy", roughness, metallic));
        camera_at(&mut scene, eye, 1.0);
        let mut texels = spec(pixels(1, 1), "cube:8", 1024);
        texels.glossy.sampling = BrdfSampling::Texels;
        let (reference, s) = row(&scene, texels, 1);
        assert_eq!((s.mis_hits, s.brdf_samples), (0, 0));
        let texel_noise = relative_l1(&row(&scene, texels, 2).0, &reference);
        for heuristic in [MisHeuristic::Balance, MisHeuristic::Power] {
            let mut mis = spec(pixels(1, 1), "cube:8", 256);
            mis.glossy.sampling = BrdfSampling::Mis;
            mis.glossy.brdf_samples = 16384;
            mis.glossy.heuristic = heuristic;
            let (estimate, s) = row(&scene, mis, 1);
            assert_eq!((s.mis_hits, s.brdf_samples), (1, 16384));
            let mis_noise = relative_l1(&row(&scene, mis, 2).0, &estimate);
            let sums = (row_sum(&estimate), row_sum(&reference));
            assert!((sums.0 / sums.1 - 1.0).abs() < 2e-3, "roughness {roughness} {heuristic:?}: row sums {sums:?}");
            let distance = relative_l1(&estimate, &reference);
            assert!(
                distance < 1.5 * mis_noise.max(texel_noise),
                "roughness {roughness} {heuristic:?}: MIS vs texels {distance}, noise: MIS {mis_noise}, texels {texel_noise}"
            );
        }
    }
}

/// Skip rule 5: a plane half Lambertian, half glossy. Pixels that see only the Lambertian half
/// have the bytes of the all-Lambertian scene (no BRDF work, the same random numbers); the
/// glossy half costs BRDF samples and the statistics say so; a Lambertian scene counts no
/// glossy work at all.
#[test]
fn lambertian_hits_keep_their_rows_and_cost_no_glossy_work() {
    let s = 10.0;
    let halves = |builder: SceneBuilder| {
        builder
            .quad(Vec3::new(-s, 0.0, -s), Vec3::new(0.0, 0.0, 2.0 * s), Vec3::new(s, 0.0, 0.0), GREY)
            .quad(Vec3::new(0.0, 0.0, -s), Vec3::new(0.0, 0.0, 2.0 * s), Vec3::new(s, 0.0, 0.0), GREY)
            // A box on the Lambertian half, so that visibility matters there.
            .quad(Vec3::new(-3.0, 0.0, -1.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 2.0), GREY)
    };
    let mut lambertian = halves(SceneBuilder::default()).build();
    let eye = DVec3::new(0.0, 8.0, 0.5);
    let camera = camera_looking(eye, -eye, DVec3::Z, 60.0);
    lambertian.cameras.push(camera.clone());
    let mut mixed = lambertian.clone();
    mixed.materials.push(material("glossy", 0.2, 1.0));
    mixed.triangle_material[2] = 1;
    mixed.triangle_material[3] = 1;
    let width = 8;
    let spec = spec(pixels(width, 2), "sh:3", 4);
    let (plain, plain_stats) = run(&lambertian, spec);
    let (glossy, glossy_stats) = run(&mixed, spec);
    assert_eq!((plain_stats.glossy_hits, plain_stats.glossy_samples, plain_stats.brdf_samples), (0, 0, 0));
    assert_eq!(plain_stats.diffuse_hits, (width * width * 2) as u64);
    assert!(glossy_stats.glossy_hits > 0 && glossy_stats.diffuse_hits > 0);
    assert_eq!(glossy_stats.glossy_hits + glossy_stats.diffuse_hits, plain_stats.diffuse_hits);
    assert_eq!(glossy_stats.mis_hits, glossy_stats.glossy_hits, "roughness 0.2 at sh:3 (cube 8, 4 samples) is sharp");
    assert_eq!(glossy_stats.brdf_samples, 64 * glossy_stats.glossy_hits);
    assert!(glossy_stats.glossy_samples > 0 && glossy_stats.diffuse_samples < plain_stats.diffuse_samples);
    // Where a pixel's footprint meets the ground: x < 0 is the Lambertian half.
    let ground_x = |px: f64, py: f64| {
        let d = camera.ray_direction(px, py, width, width);
        eye.x + d.x * (-eye.y / d.y)
    };
    let (mut same, mut changed) = (0, 0);
    for p in 0..width * width {
        let (x, y) = ((p % width) as f64, (p / width) as f64);
        let xs = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].map(|(i, j)| ground_x(x + i, y + j));
        if xs.iter().all(|&gx| gx < -1e-3) {
            assert_eq!(glossy.row(p), plain.row(p), "pixel {p} sees only the Lambertian half");
            same += 1;
        } else if xs.iter().all(|&gx| gx > 1e-3) {
            assert_ne!(glossy.row(p), plain.row(p), "pixel {p} sees the glossy half");
            changed += 1;
        }
    }
    assert!(same >= 16 && changed >= 16, "same {same}, changed {changed}");
}

/// Glossy interreflection: a mirror-like metal floor in front of a Lambertian wall (albedo ρ)
/// that fills the mirror direction of the view. Direct light: the wall hides the sky from the
/// lobe, the pixel is dark. One bounce: the wall's radiance under a uniform environment is ρ
/// times the half of its cosine-weighted hemisphere above the floor, so the pixel sees
/// E(ω_o) · ρ / 2, carried by paths that start by BRDF sampling at the floor.
#[test]
fn a_mirror_floor_reflects_the_bounce_light_of_a_wall() {
    let s = 100.0;
    let rho = 0.5;
    let mut scene = SceneBuilder::default()
        .quad(Vec3::new(-s, 0.0, -s), Vec3::new(0.0, 0.0, s + 1.0), Vec3::new(2.0 * s, 0.0, 0.0), [0.9; 3])
        // The wall z = 1, facing −Z: u × v = (−1, 0, 0) × (0, 1, 0) = (0, 0, −1).
        .quad(Vec3::new(s, 0.0, 1.0), Vec3::new(-2.0 * s, 0.0, 0.0), Vec3::new(0.0, s, 0.0), [rho; 3])
        .build();
    assert!(scene.normals[4].z < -0.99, "the wall faces the camera");
    scene.materials.push(material("mirror", 0.05, 1.0));
    scene.triangle_material[0] = 1;
    scene.triangle_material[1] = 1;
    let eye = DVec3::new(0.0, 1.0, -2.0);
    let wo = camera_at(&mut scene, eye, 1.0);
    let brdf = PbrBrdf { base_color: [0.9; 3], roughness: 0.05, metallic: 1.0 };
    let albedo = directional_albedo(brdf.lobe().alpha as f64, ShadingFrame::new(Vec3::Y).to_local(wo), |o, i| {
        brdf.f_local(o, i)[0] as f64
    });
    let direct = spec(pixels(2, 4), "cube:8", 1);
    let (dark, _) = run(&scene, direct);
    let mut bounced = direct;
    bounced.bounces = Bounces::Fixed(1);
    bounced.bounce_samples = 1024;
    let (lit, stats) = run(&scene, bounced);
    assert!(stats.glossy_bounce_vertices == 0 && stats.diffuse_bounce_vertices > 0, "{stats:?}");
    let want = albedo * rho as f64 * 0.5;
    let mut mean = 0.0;
    for p in 0..4 {
        assert!(row_sum(dark.row(p)) < 1e-3, "pixel {p}: direct {}", row_sum(dark.row(p)));
        mean += row_sum(lit.row(p)) / 4.0;
    }
    // 16 camera samples × 1024 paths, each escaping the wall with probability ½: about 0.8 %
    // relative standard deviation.
    assert!((mean / want - 1.0).abs() < 0.03, "one bounce: {mean}, derived {want}");
    // A second bounce: the wall's light off the mirror floor, via BRDF sampling there.
    bounced.bounces = Bounces::Fixed(2);
    bounced.bounce_samples = 64;
    let (_, stats) = run(&scene, bounced);
    assert!(stats.glossy_bounce_vertices > 0);
}
