//! The BVH's binary hierarchy as boxes over the scene's triangles, for queries other than ray
//! casts that need a bounding-volume tree of the same triangles (raytrace-transport's test of
//! which directions of a point can be occluded at all). The BVH2 that [`SceneAccel`] collapses
//! into its wide tree is such a tree already, of SAH quality (PLOC, Meister & Bittner 2018), so
//! the hierarchy is read off it in one linear pass instead of a second tree being built: on the
//! 1.66 M-triangle benchmark scene a median-split tree of its own cost 0.45 s of one thread,
//! about a tenth of a whole transport run. Its boxes are recomputed from the scene's corners, so
//! they are the exact bounds of their triangles whatever obvhs' own boxes hold.
//!
//! [`SceneAccel`]: super::SceneAccel

use formats::scene::Scene;
use glam::Vec3;
use obvhs::bvh2::Bvh2;

/// A subtree of at most this many triangles is one leaf of the hierarchy.
pub const HIERARCHY_LEAF_TRIANGLES: usize = 8;

/// A node of a [`BoxHierarchy`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxNode {
    /// The exact bounds of the node's triangles' corners.
    pub lo: Vec3,
    pub hi: Vec3,
    /// The node's triangles are `triangles[first..first + count]` of the hierarchy: a
    /// subtree's triangles are contiguous.
    pub first: u32,
    pub count: u32,
    /// Inner nodes: the index of the right child (the left one follows the node, depth-first
    /// order); leaves: 0.
    pub right: u32,
}

impl BoxNode {
    pub fn is_leaf(&self) -> bool {
        self.right == 0
    }
}

/// A binary tree of boxes over a scene's triangles, nodes in depth-first order (the root at 0),
/// leaves of at most [`HIERARCHY_LEAF_TRIANGLES`] triangles unless one BVH leaf holds more.
/// Empty for a scene without triangles.
#[derive(Clone, Debug, Default)]
pub struct BoxHierarchy {
    pub nodes: Vec<BoxNode>,
    /// `Scene::triangles` indices in leaf order.
    pub triangles: Vec<u32>,
}

impl BoxHierarchy {
    /// The hierarchy of the BVH that [`SceneAccel::build`](super::SceneAccel::build) would
    /// build over `scene` (for callers that have no use for the ray queries;
    /// [`SceneAccel::build_with_hierarchy`](super::SceneAccel::build_with_hierarchy) gives both
    /// for the price of one tree).
    pub fn build(scene: &Scene) -> BoxHierarchy {
        let tris = super::scene_triangles(scene);
        let bvh = super::build_bvh2(&tris);
        BoxHierarchy::from_bvh2(&bvh, scene)
    }

    /// Reads the hierarchy off `bvh`, built over `scene`'s triangles in `Scene::triangles`
    /// order (its primitive indices are triangle indices).
    pub(super) fn from_bvh2(bvh: &Bvh2, scene: &Scene) -> BoxHierarchy {
        if bvh.nodes.is_empty() || scene.triangles.is_empty() {
            return BoxHierarchy::default();
        }
        // Triangles per BVH2 subtree, children before parents: a pre-order walk read backwards.
        let mut preorder = Vec::with_capacity(bvh.nodes.len());
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            preorder.push(i);
            let node = &bvh.nodes[i];
            if node.prim_count == 0 {
                let first = node.first_index as usize;
                stack.extend([first + 1, first]);
            }
        }
        let mut subtree = vec![0u32; bvh.nodes.len()];
        for &i in preorder.iter().rev() {
            let node = &bvh.nodes[i];
            subtree[i] = if node.prim_count == 0 {
                let first = node.first_index as usize;
                subtree[first] + subtree[first + 1]
            } else {
                node.prim_count
            };
        }
        drop(preorder);

        // The hierarchy, depth first, left child first; a stack entry is a BVH2 node and the
        // hierarchy node whose right child it becomes (if it is one).
        let mut out = BoxHierarchy {
            nodes: Vec::with_capacity(2 * scene.triangles.len() / HIERARCHY_LEAF_TRIANGLES + 1),
            triangles: Vec::with_capacity(scene.triangles.len()),
        };
        let empty = BoxNode { lo: Vec3::INFINITY, hi: Vec3::NEG_INFINITY, first: 0, count: 0, right: 0 };
        let mut stack: Vec<(usize, Option<usize>)> = vec![(0, None)];
        let mut below: Vec<usize> = Vec::new();
        while let Some((i, parent)) = stack.pop() {
            let index = out.nodes.len();
            if let Some(p) = parent {
                out.nodes[p].right = index as u32;
            }
            let first = out.triangles.len() as u32;
            out.nodes.push(BoxNode { first, count: subtree[i], ..empty });
            let node = &bvh.nodes[i];
            if node.prim_count == 0 && subtree[i] as usize > HIERARCHY_LEAF_TRIANGLES {
                let child = node.first_index as usize;
                stack.extend([(child + 1, Some(index)), (child, None)]);
                continue;
            }
            // A leaf: the triangles of every BVH2 leaf below, in their tree order.
            below.push(i);
            while let Some(j) = below.pop() {
                let node = &bvh.nodes[j];
                if node.prim_count == 0 {
                    let child = node.first_index as usize;
                    below.extend([child + 1, child]);
                } else {
                    let prims = node.first_index as usize..(node.first_index + node.prim_count) as usize;
                    out.triangles.extend(&bvh.primitive_indices[prims]);
                }
            }
        }
        // Boxes, children before parents (depth-first order read backwards).
        for index in (0..out.nodes.len()).rev() {
            let node = out.nodes[index];
            let (lo, hi) = if node.is_leaf() {
                let range = node.first as usize..(node.first + node.count) as usize;
                out.triangles[range].iter().flat_map(|&t| scene.triangles[t as usize]).fold(
                    (Vec3::INFINITY, Vec3::NEG_INFINITY),
                    |(lo, hi), v| {
                        let p = scene.positions[v as usize];
                        (lo.min(p), hi.max(p))
                    },
                )
            } else {
                let (left, right) = (&out.nodes[index + 1], &out.nodes[node.right as usize]);
                (left.lo.min(right.lo), left.hi.max(right.hi))
            };
            out.nodes[index].lo = lo;
            out.nodes[index].hi = hi;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// Every triangle once; each node's box the bounds of its range's corners, computed here
    /// from the scene; an inner node's range the concatenation of its children's; leaves small.
    fn check(scene: &Scene, h: &BoxHierarchy) {
        let mut seen = h.triangles.clone();
        seen.sort_unstable();
        assert!(seen.iter().copied().eq(0..scene.triangles.len() as u32), "every triangle once");
        let mut leaves = 0usize;
        for (i, node) in h.nodes.iter().enumerate() {
            let range = &h.triangles[node.first as usize..(node.first + node.count) as usize];
            let corners =
                || range.iter().flat_map(|&t| scene.triangles[t as usize]).map(|v| scene.positions[v as usize]);
            let lo = corners().fold(Vec3::INFINITY, Vec3::min);
            let hi = corners().fold(Vec3::NEG_INFINITY, Vec3::max);
            assert_eq!((node.lo, node.hi), (lo, hi), "node {i}");
            if node.is_leaf() {
                leaves += node.count as usize;
                continue;
            }
            let (left, right) = (&h.nodes[i + 1], &h.nodes[node.right as usize]);
            assert!(node.count as usize > HIERARCHY_LEAF_TRIANGLES, "node {i} could be a leaf");
            assert_eq!(left.first, node.first, "node {i}");
            assert_eq!(right.first, left.first + left.count, "node {i}");
            assert_eq!(node.count, left.count + right.count, "node {i}");
            assert!(node.right as usize > i + 1, "node {i}: depth-first order");
        }
        assert_eq!(leaves, scene.triangles.len());
        assert_eq!(h.nodes[0].count as usize, scene.triangles.len());
    }

    #[test]
    fn the_hierarchy_bounds_its_triangles_exactly() {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/bunny/bunny_on_plane.gltf");
        let scene = Scene::load(&path).unwrap();
        let h = BoxHierarchy::build(&scene);
        assert!(h.nodes.len() > 100, "{} nodes", h.nodes.len());
        check(&scene, &h);
        // The same tree at one thread and two (obvhs' build is deterministic).
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let serial = pool.install(|| BoxHierarchy::build(&scene));
        assert!(serial.nodes == h.nodes && serial.triangles == h.triangles);
    }

    #[test]
    fn a_scene_of_one_leaf_is_one_node() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let scene = Scene::from_triangles(PathBuf::from("two"), p, vec![], vec![], vec![[0, 1, 2], [0, 2, 3]]).unwrap();
        let h = BoxHierarchy::build(&scene);
        assert_eq!(h.nodes.len(), 1);
        check(&scene, &h);
        assert_eq!((h.nodes[0].lo, h.nodes[0].hi), (Vec3::ZERO, Vec3::ONE));
    }
}
