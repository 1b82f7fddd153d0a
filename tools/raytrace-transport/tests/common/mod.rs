//! Small analytic scenes for the transport tests, built with `Scene::from_triangles`.
#![allow(dead_code)]

use formats::basis::Basis;
use formats::npy::DenseMatrix;
use formats::scene::{Camera, Scene};
use glam::{DMat4, DQuat, DVec3, Vec3};
use raytrace_transport::{compute_matrix, Plan, RowSpec, Statistics, TransportSpec};
use std::path::PathBuf;
use trace::SceneAccel;

/// Quads (corner, edge u, edge v) with one albedo each; each quad's front faces u × v and its
/// vertex normals are that direction.
#[derive(Default)]
pub struct SceneBuilder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    albedo: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

impl SceneBuilder {
    pub fn quad(mut self, corner: Vec3, u: Vec3, v: Vec3, albedo: [f32; 3]) -> Self {
        self.grid(corner, u, v, 1, albedo);
        self
    }

    /// An n × n grid of quads (shared vertices) spanning the parallelogram.
    pub fn grid_quad(mut self, corner: Vec3, u: Vec3, v: Vec3, n: usize, albedo: [f32; 3]) -> Self {
        self.grid(corner, u, v, n, albedo);
        self
    }

    fn grid(&mut self, corner: Vec3, u: Vec3, v: Vec3, n: usize, albedo: [f32; 3]) {
        let base = self.positions.len() as u32;
        let normal = u.cross(v).normalize();
        for j in 0..=n {
            for i in 0..=n {
                self.positions.push(corner + u * (i as f32 / n as f32) + v * (j as f32 / n as f32));
                self.normals.push(normal);
                self.albedo.push(albedo);
            }
        }
        let side = (n + 1) as u32;
        for j in 0..n as u32 {
            for i in 0..n as u32 {
                let a = base + j * side + i;
                self.triangles.push([a, a + 1, a + side + 1]);
                self.triangles.push([a, a + side + 1, a + side]);
            }
        }
    }

    /// Applies p → p·scale + offset to every position.
    pub fn transformed(mut self, scale: f32, offset: Vec3) -> Self {
        for p in &mut self.positions {
            *p = *p * scale + offset;
        }
        self
    }

    pub fn build(self) -> Scene {
        Scene::from_triangles(PathBuf::from("test-scene"), self.positions, self.normals, self.albedo, self.triangles)
            .expect("valid test scene")
    }
}

pub const GREY: [f32; 3] = [0.5, 0.5, 0.5];

/// A camera at `eye` looking along `forward` (not parallel to `up`).
pub fn camera_looking(eye: DVec3, forward: DVec3, up: DVec3, yfov_degrees: f64) -> Camera {
    let back = -forward.normalize();
    let right = up.cross(back).normalize();
    let true_up = back.cross(right);
    let rotation = DQuat::from_mat3(&glam::DMat3::from_cols(right, true_up, back));
    Camera {
        name: "test".into(),
        to_world: DMat4::from_rotation_translation(rotation, eye),
        yfov: yfov_degrees.to_radians(),
        aspect_ratio: Some(1.0),
    }
}

pub fn spec(rows: RowSpec, basis: &str, texel_samples: usize) -> TransportSpec {
    TransportSpec::direct(rows, basis.parse::<Basis>().expect("valid basis"), texel_samples, true, 7)
}

pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap()
}

pub fn matrix(scene: &Scene, spec: TransportSpec) -> DenseMatrix {
    let accel = SceneAccel::build(scene);
    compute_matrix(scene, &accel, spec, &pool(2)).expect("transport").0
}

/// The rows of `plan` computed as consecutive output ranges cut at `cuts` (one shard's run
/// each, on `threads` threads), concatenated, with each range's statistics.
pub fn compute_in_ranges(plan: &Plan<'_>, threads: usize, cuts: &[usize]) -> (Vec<f32>, Vec<Statistics>) {
    let pool = pool(threads);
    let mut data = Vec::new();
    let mut stats = Vec::new();
    for w in cuts.windows(2) {
        let mut sink = |chunk: &[f32]| {
            data.extend_from_slice(chunk);
            Ok::<(), ()>(())
        };
        stats.push(plan.compute_outputs(&pool, w[0]..w[1], &mut sink, |_| {}).unwrap());
    }
    (data, stats)
}

pub fn row_sum(row: &[f32]) -> f64 {
    row.iter().map(|&x| x as f64).sum()
}

/// The four corner directions of cube texel `index`.
pub fn texel_corners(index: usize, resolution: usize) -> [DVec3; 4] {
    let t = formats::cubemap::CubeMapTexel::from_index(index, resolution);
    [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
        .map(|(fs, ft)| formats::cubemap::texel_direction(t, resolution, fs, ft))
}
