//! The triangles around each vertex, in compressed-row form: one allocation for the whole
//! scene instead of one `Vec` per vertex (on the 1.7 M-triangle benchmark scene, 0.8 M small
//! vectors were most of the cost of the per-vertex precomputations of `SceneAccel::build`).

use formats::scene::Scene;

/// Vertex v's triangles are `triangles[offsets[v]..offsets[v + 1]]`, in increasing triangle
/// order (a triangle listed once per corner at v).
pub(super) struct VertexTriangles {
    offsets: Vec<usize>,
    triangles: Vec<u32>,
}

impl VertexTriangles {
    pub(super) fn new(scene: &Scene) -> VertexTriangles {
        let n = scene.positions.len();
        let mut offsets = vec![0usize; n + 1];
        for &v in scene.triangles.iter().flatten() {
            offsets[v as usize + 1] += 1;
        }
        for v in 0..n {
            offsets[v + 1] += offsets[v];
        }
        let mut next = offsets[..n].to_vec();
        let mut triangles = vec![0u32; offsets[n]];
        for (t, tri) in scene.triangles.iter().enumerate() {
            for &v in tri {
                triangles[next[v as usize]] = t as u32;
                next[v as usize] += 1;
            }
        }
        VertexTriangles { offsets, triangles }
    }

    /// The triangles with a corner at vertex `v`.
    pub(super) fn of(&self, v: usize) -> &[u32] {
        &self.triangles[self.offsets[v]..self.offsets[v + 1]]
    }
}
