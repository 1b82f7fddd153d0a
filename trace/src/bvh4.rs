//! A 4-wide BVH collapsed from obvhs' BVH2, traversed with one box test for four children.
//!
//! Wide trees trade the BVH2's two box tests per level for one test of four boxes laid out
//! structure-of-arrays, which the compiler maps onto 4-lane SIMD on every x86-64 (SSE2, no
//! `-C target-cpu`), and halve the depth (Wald, Benthin & Boulos 2008, "Getting rid of
//! packets"; Dammertz et al. 2008, "Shallow bounding volume hierarchies"). The collapse keeps
//! the BVH2's leaves and opens, at each wide node, the child of largest surface area until four
//! children remain (the SAH's estimate of the most often visited box).
//!
//! The box test is conservative: the far distance is scaled by 1 + 2γ₃ (Ize 2013, "Robust BVH
//! ray traversal"), so rounding can never cull a box that the ray meets, and a ray is tested
//! against every triangle it can hit whatever the tree's shape. The triangles are tested by the
//! caller's closure (the same Möller–Trumbore everywhere), so a ray's answer depends only on
//! which triangles it hits, never on the traversal.

use obvhs::bvh2::Bvh2;

/// Lanes of a wide node.
const WIDTH: usize = 4;

/// Four children: their boxes (per axis, per lane: `[lo, hi]`), and per child either an inner
/// node (`count == 0`, `child` its index) or a leaf (`count` triangles from `child`). An empty
/// lane has the inverted box [+∞, −∞]: its near distance is +∞ and its far −∞ on every ray.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node4 {
    bounds: [[[f32; WIDTH]; 2]; 3],
    child: [u32; WIDTH],
    count: [u32; WIDTH],
}

const EMPTY: Node4 = Node4 {
    bounds: [[[f32::INFINITY; WIDTH], [f32::NEG_INFINITY; WIDTH]]; 3],
    child: [u32::MAX; WIDTH],
    count: [0; WIDTH],
};

/// 1 + 2γ₃ (pbrt-v4 §6.8.1: γₙ = nε/(1 − nε), ε = 2⁻²⁴): the factor on a box's far distance
/// that covers the rounding of the slab distances (Ize 2013, §3).
const FAR_SCALE: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5 / (1.0 - 3.0 * f32::EPSILON * 0.5));

/// Entries of the traversal stack kept on the call stack: a small one for most trees (zeroing it
/// is part of every ray's cost), a larger one for deep trees; deeper still use a heap stack.
const SMALL_STACK: usize = 64;
const INLINE_STACK: usize = 192;

/// A ray as the traversal needs it: origin, reciprocal direction and its signs, and the
/// parametric range.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TraversalRay {
    origin: [f32; 3],
    inv_dir: [f32; 3],
    /// Per axis, 1 if the direction is negative: which of `[lo, hi]` is the near plane.
    negative: [usize; 3],
    pub tmin: f32,
    pub tmax: f32,
}

impl TraversalRay {
    /// The reciprocal is obvhs' `safe_inverse` (components within ε of 0 become ±1/ε), so no
    /// slab distance is a NaN; the tree's far-distance margin keeps the test conservative.
    #[inline(always)]
    pub(crate) fn new(origin: [f32; 3], dir: [f32; 3], tmin: f32, tmax: f32) -> TraversalRay {
        let inv_dir = dir.map(obvhs::ray::safe_inverse);
        TraversalRay { origin, inv_dir, negative: inv_dir.map(|d| usize::from(d < 0.0)), tmin, tmax }
    }
}

/// The wide tree. Triangle indices are those of the BVH2's primitive order.
pub(crate) struct Bvh4 {
    nodes: Vec<Node4>,
    /// Entries the traversal stack can need (3 per level + 1).
    stack_needed: usize,
}

impl Bvh4 {
    /// Collapses `bvh` (any obvhs BVH2: its leaves and their primitive ranges are kept).
    pub(crate) fn from_bvh2(bvh: &Bvh2) -> Bvh4 {
        let mut tree = Bvh4 { nodes: Vec::new(), stack_needed: 1 };
        if bvh.nodes.is_empty() {
            return tree;
        }
        tree.nodes.push(EMPTY);
        let root = &bvh.nodes[0];
        let depth = if root.is_leaf() {
            set_lane(&mut tree.nodes[0], 0, root, 0);
            1
        } else {
            tree.collapse(bvh, 0, 0)
        };
        tree.stack_needed = 3 * depth + 1;
        tree
    }

    /// Fills wide node `at` from BVH2 inner node `inner` and its subtree (depth-first, so a
    /// node's children follow it closely in memory); returns the subtree's depth in wide nodes.
    fn collapse(&mut self, bvh: &Bvh2, inner: usize, at: usize) -> usize {
        let first = bvh.nodes[inner].first_index as usize;
        let mut children = vec![first, first + 1];
        // Open the inner child of largest area until four children (or only leaves) remain.
        while children.len() < WIDTH {
            let widest = children
                .iter()
                .enumerate()
                .filter(|(_, &c)| !bvh.nodes[c].is_leaf())
                .max_by(|(_, &a), (_, &b)| bvh.nodes[a].aabb().half_area().total_cmp(&bvh.nodes[b].aabb().half_area()))
                .map(|(k, _)| k);
            let Some(k) = widest else { break };
            let c = bvh.nodes[children[k]].first_index as usize;
            children.splice(k..=k, [c, c + 1]);
        }
        let mut depth = 1;
        for (lane, &c) in children.iter().enumerate() {
            let node = &bvh.nodes[c];
            if node.is_leaf() {
                set_lane(&mut self.nodes[at], lane, node, node.first_index);
            } else {
                let index = self.nodes.len();
                self.nodes.push(EMPTY);
                set_lane(&mut self.nodes[at], lane, node, index as u32);
                self.nodes[at].count[lane] = 0;
                depth = depth.max(1 + self.collapse(bvh, c, index));
            }
        }
        depth
    }

    /// `true` as soon as `hit(triangle)` says a triangle of a leaf the ray reaches occludes it
    /// (any-hit: leaves are tested as they are reached, the first occluder ends the walk).
    #[inline(always)]
    pub(crate) fn any_hit(&self, ray: &TraversalRay, hit: impl FnMut(usize) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        if self.stack_needed <= SMALL_STACK {
            self.any_hit_with(&mut [0u32; SMALL_STACK], ray, hit)
        } else if self.stack_needed <= INLINE_STACK {
            self.any_hit_with(&mut [0u32; INLINE_STACK], ray, hit)
        } else {
            self.any_hit_with(&mut vec![0u32; self.stack_needed], ray, hit)
        }
    }

    #[inline(always)]
    fn any_hit_with(&self, stack: &mut [u32], ray: &TraversalRay, mut hit: impl FnMut(usize) -> bool) -> bool {
        let mut len = 0;
        let mut at = 0usize;
        loop {
            let node = &self.nodes[at];
            let (_, mut mask) = self.test_node(node, ray, ray.tmax);
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (child, count) = (node.child[lane] as usize, node.count[lane] as usize);
                if count == 0 {
                    stack[len] = child as u32;
                    len += 1;
                } else if (child..child + count).any(&mut hit) {
                    return true;
                }
            }
            if len == 0 {
                return false;
            }
            len -= 1;
            at = stack[len] as usize;
        }
    }

    /// Closest hit: `test(triangle, t_max)` returns the hit distance (∞ for none, or one not
    /// below `t_max`); leaves nearer than the closest hit so far are visited nearest box first.
    /// Returns the closest distance, if any.
    #[inline(always)]
    pub(crate) fn closest_hit(&self, ray: &TraversalRay, test: impl FnMut(usize, f32) -> f32) -> Option<f32> {
        if self.nodes.is_empty() {
            return None;
        }
        if self.stack_needed <= SMALL_STACK {
            self.closest_hit_with(&mut [(0u32, 0f32); SMALL_STACK], ray, test)
        } else if self.stack_needed <= INLINE_STACK {
            self.closest_hit_with(&mut [(0u32, 0f32); INLINE_STACK], ray, test)
        } else {
            self.closest_hit_with(&mut vec![(0u32, 0f32); self.stack_needed], ray, test)
        }
    }

    #[inline(always)]
    fn closest_hit_with(
        &self,
        stack: &mut [(u32, f32)],
        ray: &TraversalRay,
        mut test: impl FnMut(usize, f32) -> f32,
    ) -> Option<f32> {
        let mut closest = ray.tmax;
        let mut found = false;
        let mut len = 0;
        let mut at = 0usize;
        loop {
            let node = &self.nodes[at];
            let (near, mut mask) = self.test_node(node, ray, closest);
            // Inner children met, pushed farthest first so the nearest is walked next.
            let mut inner = [(0u32, 0f32); WIDTH];
            let mut inner_len = 0;
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let (child, count) = (node.child[lane] as usize, node.count[lane] as usize);
                if count == 0 {
                    inner[inner_len] = (child as u32, near[lane]);
                    inner_len += 1;
                } else {
                    for t in child..child + count {
                        let d = test(t, closest);
                        if d < closest {
                            closest = d;
                            found = true;
                        }
                    }
                }
            }
            let inner = &mut inner[..inner_len];
            inner.sort_unstable_by(|a, b| b.1.total_cmp(&a.1));
            for &entry in inner.iter() {
                stack[len] = entry;
                len += 1;
            }
            loop {
                if len == 0 {
                    return found.then_some(closest);
                }
                len -= 1;
                let (node, near) = stack[len];
                if near <= closest * FAR_SCALE {
                    at = node as usize;
                    break;
                }
            }
        }
    }

    /// The four slab tests of a node: per lane the near distance, and the mask of lanes whose
    /// box the ray meets within [tmin, tmax].
    #[inline(always)]
    fn test_node(&self, node: &Node4, ray: &TraversalRay, tmax: f32) -> ([f32; WIDTH], u32) {
        let mut near = [ray.tmin; WIDTH];
        let mut far = [tmax; WIDTH];
        for axis in 0..3 {
            let (o, inv, neg) = (ray.origin[axis], ray.inv_dir[axis], ray.negative[axis]);
            let lo = &node.bounds[axis][neg];
            let hi = &node.bounds[axis][1 - neg];
            for lane in 0..WIDTH {
                let tn = (lo[lane] - o) * inv;
                let tf = (hi[lane] - o) * inv;
                near[lane] = if tn > near[lane] { tn } else { near[lane] };
                far[lane] = if tf < far[lane] { tf } else { far[lane] };
            }
        }
        let mut mask = 0;
        for lane in 0..WIDTH {
            mask |= u32::from(near[lane] <= far[lane] * FAR_SCALE) << lane;
        }
        (near, mask)
    }
}

/// Lane `lane` of `node`: the box of BVH2 node `source`, pointing at `target` (a wide node or
/// the first triangle), with the BVH2 node's triangle count (0 for inner nodes).
fn set_lane(node: &mut Node4, lane: usize, source: &obvhs::bvh2::node::Bvh2Node, target: u32) {
    let aabb = source.aabb();
    for axis in 0..3 {
        node.bounds[axis][0][lane] = aabb.min[axis];
        node.bounds[axis][1][lane] = aabb.max[axis];
    }
    node.child[lane] = target;
    node.count[lane] = source.prim_count;
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::triangle::Triangle;
    use obvhs::BvhBuildParams;
    use rng::Rng;
    use std::time::Duration;

    fn random_triangles(n: usize, seed: u64) -> Vec<Triangle> {
        let mut rng = Rng::for_stream(seed, 0);
        (0..n)
            .map(|_| {
                let c = glam::Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
                let mut corner = || c + glam::Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
                Triangle { v0: corner(), v1: corner(), v2: corner() }
            })
            .collect()
    }

    /// Every triangle a ray hits by brute force is found by the wide traversal: any-hit agrees
    /// with brute force, and the closest hit is the brute-force minimum, on random soups and
    /// random rays (including axis-parallel directions).
    #[test]
    fn agrees_with_brute_force() {
        for (n, seed) in [(1usize, 1u64), (3, 2), (50, 3), (2000, 4)] {
            let tris = random_triangles(n, seed);
            let bvh = obvhs::bvh2::builder::build_bvh2_from_tris(
                &tris,
                BvhBuildParams::medium_build(),
                &mut Duration::default(),
            );
            let ordered: Vec<_> = bvh
                .primitive_indices
                .iter()
                .map(|&i| obvhs::rt_triangle::RtTriangle::from(&tris[i as usize]))
                .collect();
            let wide = Bvh4::from_bvh2(&bvh);
            let mut rng = Rng::for_stream(seed, 1);
            for k in 0..2000 {
                let o = [0, 1, 2].map(|_| rng.next_f32() * 12.0 - 1.0);
                let mut d = [0, 1, 2].map(|_| rng.next_f32() * 2.0 - 1.0);
                if k % 7 == 0 {
                    d[k % 3] = 0.0;
                }
                let tmax = if k % 2 == 0 { f32::INFINITY } else { rng.next_f32() * 8.0 };
                let ray = obvhs::ray::Ray::new(o.into(), d.into(), 0.0, tmax);
                let t_of = |i: usize| crate::accel::intersect_triangle(&ordered[i], &ray).0;
                let brute = (0..ordered.len()).map(t_of).fold(f32::INFINITY, f32::min);
                let tr = TraversalRay::new(o, d, 0.0, tmax);
                let any = wide.any_hit(&tr, |i| t_of(i) < tmax);
                assert_eq!(any, brute < tmax, "any-hit, {n} triangles, ray {k}");
                let closest = wide.closest_hit(&tr, |i, _| t_of(i));
                assert_eq!(closest, (brute < tmax).then_some(brute), "closest hit, {n} triangles, ray {k}");
            }
        }
    }
}
