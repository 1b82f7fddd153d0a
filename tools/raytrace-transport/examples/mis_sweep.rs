//! Where BRDF samples pay at glossy pixel hits: the error of one pixel row of a glossy plane
//! against a converged row, for texel strata alone and with GGX visible-normal samples by MIS,
//! over roughness, basis and texel samples. The data behind `--brdf-sampling auto`
//! (`raytrace_transport::glossy`, "Where BRDF samples pay"); run by `bench/bounces/glossy.sh`.
//!
//! ```text
//! cargo run --release -p raytrace-transport --example mis_sweep -- assets/envmaps/courtyard.exr > sweep.csv
//! ```
//!
//! Columns: basis, texel samples S, roughness, α, α/δ (δ = π/(2R√S), the texel-sample
//! spacing), sampling, BRDF samples, heuristic, and three errors, each the mean over 8 seeds:
//! `l1` = Σ_j |T_j − T*_j| / Σ_j |T*_j| (the worst case over environments of one sign),
//! `uniform` = relative error under a uniform environment (the row sum for cube:R, the
//! Y₀₀ coefficient for sh:L), `env` = relative error
//! of the pixel relit by the environment map given (its green channel), and the seconds per
//! row.

use anyhow::{Context, Result};
use formats::basis::Basis;
use formats::cubemap::{texel_direction, CubeFace, CubeMap, CubeMapTexel};
use formats::envmap::LatLongMap;
use formats::scene::{Camera, Material, Scene};
use glam::{DMat3, DMat4, DQuat, DVec3, Vec3};
use raytrace_transport::{compute_matrix, BrdfSampling, MisHeuristic, PixelSpec, RowSpec, TransportSpec};
use std::path::{Path, PathBuf};
use std::time::Instant;
use trace::SceneAccel;

/// A metal plane y = 0 seen by a narrow camera whose mirror direction is the centre of a
/// cube:16 texel (so that jitter does not move the lobe across texel edges).
fn glossy_plane(roughness: f32) -> Result<Scene> {
    let s = 100.0;
    let p = vec![Vec3::new(-s, 0.0, -s), Vec3::new(s, 0.0, -s), Vec3::new(s, 0.0, s), Vec3::new(-s, 0.0, s)];
    let mut scene = Scene::from_triangles(
        PathBuf::from("glossy-plane"),
        p,
        vec![Vec3::Y; 4],
        vec![[0.7; 3]; 4],
        vec![[0, 2, 1], [0, 3, 2]],
    )?;
    scene.materials =
        vec![Material { name: "glossy".into(), base_color: [1.0; 3], roughness, metallic: 1.0, double_sided: false }];
    let reflected = texel_direction(CubeMapTexel { face: CubeFace::PosY, row: 5, col: 10 }, 16, 0.5, 0.5);
    let eye = DVec3::new(-reflected.x, reflected.y, -reflected.z) * 3.0;
    let back = eye.normalize();
    let right = DVec3::Y.cross(back).normalize();
    let rotation = DQuat::from_mat3(&DMat3::from_cols(right, back.cross(right), back));
    scene.cameras.push(Camera {
        name: "sweep".into(),
        to_world: DMat4::from_rotation_translation(rotation, eye),
        yfov: 1f64.to_radians(),
        aspect_ratio: Some(1.0),
    });
    Ok(scene)
}

/// The environment's green channel in the columns of `basis`.
fn lighting(map: &LatLongMap, basis: Basis) -> Vec<f64> {
    match basis {
        Basis::Sh { order } => formats::sh::project_latlong(map, order).iter().map(|c| c[1]).collect(),
        Basis::Cube { resolution } | Basis::Haar { resolution } => {
            CubeMap::from_latlong(map, resolution).texels.iter().map(|t| t[1] as f64).collect()
        }
    }
}

fn main() -> Result<()> {
    let env_path = std::env::args().nth(1).unwrap_or_else(|| "assets/envmaps/courtyard.exr".into());
    let map =
        LatLongMap::read(Path::new(&env_path)).with_context(|| format!("{env_path}: cannot read the environment"))?;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    println!("basis,texel_samples,roughness,alpha,alpha_over_delta,sampling,brdf_samples,heuristic,l1,uniform,env,seconds_per_row");
    let seeds = 8u64;
    for (basis_name, texel_samples) in [("cube:8", 4usize), ("cube:16", 1), ("sh:8", 1), ("sh:3", 4)] {
        let basis: Basis = basis_name.parse()?;
        let light = lighting(&map, basis);
        for roughness in [0.05f32, 0.1, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8] {
            let scene = glossy_plane(roughness)?;
            let accel = SceneAccel::build(&scene);
            let rows = RowSpec::Pixels(PixelSpec { camera: 0, width: 1, height: 1, pixel_samples: 1 });
            let mut spec = TransportSpec::direct(rows, basis, texel_samples, true, 0);
            let row = |spec: TransportSpec| -> Result<(Vec<f64>, f64)> {
                let start = Instant::now();
                let (m, _) = compute_matrix(&scene, &accel, spec, &pool)?;
                Ok((m.row(0).iter().map(|&x| x as f64).collect(), start.elapsed().as_secs_f64()))
            };
            let converged = {
                let mut reference = TransportSpec::direct(rows, basis, 256, true, 1000);
                reference.glossy.sampling = BrdfSampling::Mis;
                reference.glossy.brdf_samples = 16384;
                row(reference)?.0
            };
            let relit = |r: &[f64]| r.iter().zip(&light).map(|(t, l)| t * l).sum::<f64>();
            // Relit by L = 1: every texel, or only the constant SH function.
            let uniform_of = |r: &[f64]| match basis {
                Basis::Sh { .. } => r[0],
                _ => r.iter().sum::<f64>(),
            };
            let (reference_sum, reference_env) = (uniform_of(&converged), relit(&converged));
            let reference_l1: f64 = converged.iter().map(|t| t.abs()).sum();
            let alpha = (roughness * roughness).max(trace::brdf::MIN_ALPHA);
            let resolution = spec.integration_resolution();
            let delta = std::f32::consts::PI / (2.0 * resolution as f32 * (texel_samples as f32).sqrt());
            let variants = [
                (BrdfSampling::Texels, 1, MisHeuristic::Power),
                (BrdfSampling::Mis, 16, MisHeuristic::Power),
                (BrdfSampling::Mis, 64, MisHeuristic::Power),
                (BrdfSampling::Mis, 64, MisHeuristic::Balance),
            ];
            for (sampling, brdf_samples, heuristic) in variants {
                spec.glossy.sampling = sampling;
                spec.glossy.brdf_samples = brdf_samples;
                spec.glossy.heuristic = heuristic;
                let (mut l1, mut uniform, mut env, mut seconds) = (0.0, 0.0, 0.0, 0.0);
                for seed in 0..seeds {
                    spec.seed = seed;
                    let (r, s) = row(spec)?;
                    l1 += r.iter().zip(&converged).map(|(a, b)| (a - b).abs()).sum::<f64>() / reference_l1;
                    uniform += (uniform_of(&r) / reference_sum - 1.0).abs();
                    env += (relit(&r) / reference_env - 1.0).abs();
                    seconds += s;
                }
                let n = seeds as f64;
                println!(
                    "{basis_name},{texel_samples},{roughness},{alpha},{:.3},{},{},{},{:.5},{:.5},{:.5},{:.6}",
                    alpha / delta,
                    sampling.name(),
                    if sampling == BrdfSampling::Texels { 0 } else { brdf_samples },
                    heuristic.name(),
                    l1 / n,
                    uniform / n,
                    env / n,
                    seconds / n
                );
            }
        }
    }
    Ok(())
}
