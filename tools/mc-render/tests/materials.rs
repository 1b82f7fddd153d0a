//! Glossy materials through the whole renderer: white furnaces for the glTF metallic–roughness
//! BRDF. An unoccluded plane under a uniform sky L reflects L · E(ωo), E the material's
//! directional albedo ∫ f cos θᵢ dωᵢ — whatever mix of BRDF sampling and environment sampling
//! the integrator used, MIS must add up to it. E comes from a deterministic quadrature of the
//! BRDF here, independent of every sampler.
//!
//! The camera looks at the plane's centre from polar angle θo with a narrow field of view, so
//! ωo is almost the same in every pixel; the check is on the image mean, with a tolerance from
//! the pixels' own spread (their mean's standard error) plus the quadrature's accuracy.

use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::scene::{Camera, Scene};
use glam::{DMat4, DVec3, Vec3};
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use std::f64::consts::PI;
use std::path::PathBuf;
use trace::brdf::{ggx_albedo_quadrature, GgxLobe, PbrBrdf};
use trace::SceneAccel;

const SKY: f32 = 1.5;

/// The 20 × 20 plane y = 0 (normal +Y) with one material, seen from polar angle `theta_o`
/// (in the x–y plane) at distance 4, field of view 0.04 rad: ωo varies by < 0.02 rad.
fn glossy_plane(roughness: f32, metallic: f32, base_color: [f32; 3], theta_o: f64) -> Scene {
    let s = 10.0;
    let positions = vec![Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s)];
    let mut scene = Scene::from_triangles(
        PathBuf::from("glossy plane"),
        positions,
        vec![Vec3::Y; 4],
        vec![base_color; 4],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .expect("a valid plane");
    scene.materials[0].roughness = roughness;
    scene.materials[0].metallic = metallic;
    let eye = 4.0 * DVec3::new(theta_o.sin(), theta_o.cos(), 0.0);
    let forward = -eye.normalize();
    let right = forward.cross(DVec3::Z).normalize();
    let up = right.cross(forward);
    scene.cameras.push(Camera {
        name: "grazing".into(),
        to_world: DMat4::from_cols(right.extend(0.0), up.extend(0.0), (-forward).extend(0.0), eye.extend(1.0)),
        yfov: 0.04,
        aspect_ratio: None,
    });
    scene
}

fn uniform_sky() -> Lighting {
    let mut image = RgbImage::new(64, 32);
    for p in &mut image.pixels {
        *p = [SKY; 3];
    }
    Lighting::from(Environment::new(LatLongMap { image }))
}

/// Local direction at polar angle θ, azimuth 0.
fn at_angle(theta: f64) -> Vec3 {
    Vec3::new(theta.sin() as f32, 0.0, theta.cos() as f32)
}

/// Directional albedo of the F = 1 GGX lobe, by quadrature over the microfacet normal
/// ([`ggx_albedo_quadrature`]: independent of every sampler).
fn ggx_albedo(alpha: f32, wo: Vec3) -> f64 {
    ggx_albedo_quadrature(alpha, wo, 800, 400)
}

/// ∫ f cos θᵢ dωᵢ of the full material (green channel), midpoint rule in (cos θᵢ, φ) —
/// fine for lobes no narrower than roughness 0.5.
fn material_albedo(brdf: &PbrBrdf, wo: Vec3) -> f64 {
    let (n_cos, n_phi) = (1500, 600);
    let mut sum = 0.0f64;
    for i in 0..n_cos {
        let z = (i as f64 + 0.5) / n_cos as f64;
        let s = (1.0 - z * z).sqrt();
        for j in 0..n_phi {
            let phi = 2.0 * PI * (j as f64 + 0.5) / n_phi as f64;
            let wi = Vec3::new((s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32);
            sum += brdf.f_local(wo, wi)[1] as f64 * z;
        }
    }
    sum * 2.0 * PI / (n_cos * n_phi) as f64
}

/// Mean green value of the image and the standard error of that mean.
fn mean_and_error(image: &RgbImage) -> (f64, f64) {
    let values: Vec<f64> = image.pixels.iter().map(|p| p[1] as f64).collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

fn render_plane(scene: &Scene, spp: usize, depth: u32) -> RgbImage {
    let accel = SceneAccel::build(scene);
    let settings = RenderSettings { width: 8, height: 8, camera: 0, spp, max_depth: MaxDepth::Limited(depth), seed: 7 };
    render(scene, &accel, &uniform_sky(), &settings, &|| {}).unwrap()
}

#[test]
fn ggx_metal_white_furnace_returns_the_lobe_albedo_at_several_roughnesses() {
    for roughness in [0.2f32, 0.5, 0.8, 1.0] {
        for theta_o in [0.3f64, 1.2] {
            // Metal with base colour 1: F₀ = 1, so Schlick's F = 1 and f is the bare lobe.
            let scene = glossy_plane(roughness, 1.0, [1.0; 3], theta_o);
            let image = render_plane(&scene, 256, 3);
            let expected = SKY as f64 * ggx_albedo(GgxLobe::from_roughness(roughness).alpha, at_angle(theta_o));
            let (mean, error) = mean_and_error(&image);
            let tolerance = 4.0 * error + 2e-3 * expected;
            eprintln!("roughness {roughness} θo {theta_o}: {mean:.5} vs {expected:.5} (±{tolerance:.5})");
            assert!((mean - expected).abs() <= tolerance, "roughness {roughness} θo {theta_o}: {mean} vs {expected}");
            // Single scattering loses energy, more so when rough and grazing: not a Lambertian 1.
            assert!(expected < SKY as f64 * 0.999);
        }
    }
}

#[test]
fn glossy_dielectric_white_furnace_returns_the_material_albedo() {
    let base = [0.5f32, 0.5, 0.5];
    for (roughness, metallic) in [(0.5f32, 0.0f32), (0.7, 0.5)] {
        let theta_o = 0.9;
        let scene = glossy_plane(roughness, metallic, base, theta_o);
        let image = render_plane(&scene, 256, 2);
        let brdf = PbrBrdf { base_color: base, roughness, metallic };
        let expected = SKY as f64 * material_albedo(&brdf, at_angle(theta_o));
        let (mean, error) = mean_and_error(&image);
        let tolerance = 4.0 * error + 2e-3 * expected;
        eprintln!("roughness {roughness} metallic {metallic}: {mean:.5} vs {expected:.5} (±{tolerance:.5})");
        assert!(
            (mean - expected).abs() <= tolerance,
            "roughness {roughness} metallic {metallic}: {mean} vs {expected}"
        );
    }
}
