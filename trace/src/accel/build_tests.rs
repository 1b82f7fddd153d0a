//! The vertex ray origins of `SceneAccel::build` (CSR adjacency, in parallel) against the
//! serial implementation they replaced (one `Vec` of triangles per vertex), bit for bit, on the
//! asset scenes and on a mesh with the cases that differ: repeated positions (seams), a vertex
//! of no triangle, a sliver, far from the origin.

use std::path::{Path, PathBuf};

use formats::scene::Scene;
use glam::Vec3;

use super::adjacency::VertexTriangles;
use super::{all_vertex_origins, vertex_origin};

/// The serial `all_vertex_origins` before the CSR adjacency.
fn reference_vertex_origins(scene: &Scene) -> Vec<[Vec3; 2]> {
    let mut adjacent: Vec<Vec<u32>> = vec![Vec::new(); scene.positions.len()];
    for (t, tri) in scene.triangles.iter().enumerate() {
        for &v in tri {
            adjacent[v as usize].push(t as u32);
        }
    }
    let mut corners = Vec::new();
    scene
        .positions
        .iter()
        .zip(&scene.normals)
        .zip(&adjacent)
        .map(|((&p, &n), tris)| {
            corners.clear();
            corners.extend(tris.iter().map(|&t| scene.triangles[t as usize].map(|i| scene.positions[i as usize])));
            [vertex_origin(p, n, &corners), vertex_origin(p, -n, &corners)]
        })
        .collect()
}

fn asset(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets").join(name);
    Scene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// A bumpy grid whose right half repeats the left half's border positions (a seam), with a
/// vertex no triangle uses and a sliver triangle, shifted far from the origin.
fn seam_scene() -> Scene {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let n = 9u32;
    for half in 0..2u32 {
        let base = positions.len() as u32;
        for j in 0..n {
            for i in 0..n {
                let x = (half * (n - 1) + i) as f32 * 0.1;
                let z = j as f32 * 0.1;
                let y = 0.03 * (7.0 * x).sin() * (5.0 * z).cos();
                positions.push(Vec3::new(x, y, z) + Vec3::splat(1e4));
            }
        }
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = base + j * n + i;
                triangles.push([a, a + n, a + 1]);
                triangles.push([a + 1, a + n, a + n + 1]);
            }
        }
    }
    positions.push(Vec3::splat(3.0)); // used by no triangle
    let p = positions.len() as u32;
    positions.extend([Vec3::new(0.0, 2.0, 0.0), Vec3::new(1.0, 2.0, 0.0), Vec3::new(0.5, 2.0, 1e-6)]);
    triangles.push([p, p + 1, p + 2]);
    Scene::from_triangles(PathBuf::from("seam"), positions, Vec::new(), Vec::new(), triangles).expect("valid scene")
}

fn assert_same_tables(scene: &Scene) {
    let adjacency = VertexTriangles::new(scene);
    let origins = all_vertex_origins(scene, &adjacency);
    let expected = reference_vertex_origins(scene);
    assert_eq!(origins.len(), expected.len());
    for (v, (got, want)) in origins.iter().zip(&expected).enumerate() {
        let bits = |o: &[Vec3; 2]| o.map(|p| p.to_array().map(f32::to_bits));
        assert_eq!(bits(got), bits(want), "{}: vertex {v} origins", scene.source.display());
    }
}

#[test]
fn vertex_origins_match_the_serial_implementation_on_the_bunny() {
    assert_same_tables(&asset("bunny/bunny_on_plane.gltf"));
}

#[test]
fn vertex_origins_match_the_serial_implementation_on_the_cornell_box() {
    assert_same_tables(&asset("cornell/cornell_box.gltf"));
}

#[test]
fn vertex_origins_match_the_serial_implementation_on_seams_far_from_the_origin() {
    let scene = seam_scene();
    // The case the test is for is there: a vertex of no triangle (no adjacency at all).
    let adjacency = VertexTriangles::new(&scene);
    assert!((0..scene.positions.len()).any(|v| adjacency.of(v).is_empty()));
    assert_same_tables(&scene);
}

#[test]
fn adjacency_lists_each_vertex_triangles_in_order() {
    let scene = asset("bunny/bunny_on_plane.gltf");
    let adjacency = VertexTriangles::new(&scene);
    for v in [0usize, 17, scene.positions.len() - 1] {
        let expected: Vec<u32> =
            (0..scene.triangles.len() as u32).filter(|&t| scene.triangles[t as usize].contains(&(v as u32))).collect();
        assert_eq!(adjacency.of(v), expected.as_slice(), "vertex {v}");
    }
}
