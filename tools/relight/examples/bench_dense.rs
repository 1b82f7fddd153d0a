//! Relight ms/frame of dense vertex models with random data on the default scene, by stage.
//!
//! `cargo run --release -p relight --example bench_dense -- [THREADS] [FRAMES]` (defaults 2, 20)
//!
//! Models: 6064 × 6144 (cube:32) and 6064 × 100 (sh:10), one albedo-separable row per vertex of
//! `assets/bunny/bunny_on_plane.gltf`, under `assets/envmaps/courtyard.exr`, 256 × 256, 4
//! samples per pixel. The rotation changes every frame, so every frame rotates and re-projects
//! the map. Setup (reading, the cube filter, the G-buffer) is reported apart.

use formats::basis::Basis;
use formats::envmap::LatLongMap;
use formats::npy::DenseMatrix;
use formats::scene::Scene;
use formats::sidecar::{RowMeaning, SceneRef};
use models::DenseTransport;
use relight::gbuffer::GBuffer;
use relight::{frame_rotation, ImageTarget, Model, ModelLayout, Relighter, TimingReport, TransportModel};
use std::path::Path;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let threads: usize = args.next().map_or(2, |a| a.parse().expect("THREADS"));
    let frames: usize = args.next().map_or(20, |a| a.parse().expect("FRAMES"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let scene = Scene::load(&root.join("bunny/bunny_on_plane.gltf")).expect("default scene");
        let env = LatLongMap::read(&root.join("envmaps/courtyard.exr")).expect("default map");
        let accel = trace::SceneAccel::build(&scene);
        let t = Instant::now();
        let gbuffer = GBuffer::build(&scene, &accel, &scene.cameras[0], 256, 256, 4, 0).unwrap();
        println!("G-buffer 256×256×4: {:.1} ms (coverage {:.3})", t.elapsed().as_secs_f64() * 1e3, gbuffer.coverage());
        for basis in [Basis::Cube { resolution: 32 }, Basis::Sh { order: 10 }] {
            let vertices = scene.positions.len();
            let mut m = DenseMatrix::zeros(vertices, basis.len());
            let mut state = 0x2545_F491_4F6C_DD1Du64;
            let signed = matches!(basis, Basis::Sh { .. });
            for v in &mut m.data {
                // xorshift64*: random data, the values do not matter for timing.
                state ^= state >> 12;
                state ^= state << 25;
                state ^= state >> 27;
                let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32 / (1u64 << 24) as f32;
                *v = if signed { u - 0.5 } else { u * 3e-4 };
            }
            let layout = ModelLayout {
                basis,
                rows: RowMeaning::Vertices { count: vertices },
                channels: 1,
                albedo_applied: false,
                scene: Some(SceneRef::new(scene.source.clone(), &scene)),
            };
            let model = Model::Dense(DenseTransport::new(layout, m).unwrap());
            let t = Instant::now();
            let target = ImageTarget::Vertices { gbuffer: gbuffer.clone(), albedo: scene.albedo.clone() };
            let relighter = Relighter::new(&model, &env, target).unwrap();
            println!("{basis}: projector setup {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
            let timings: Vec<_> =
                (0..frames).map(|k| relighter.frame(frame_rotation(10.0, k, frames)).timing).collect();
            let report = TimingReport::new(
                &timings,
                threads,
                (vertices, basis.len()),
                vertices,
                basis.to_string(),
                model.describe(),
            );
            println!("{}\n  {}", report.model, report.summary());
        }
    });
}
