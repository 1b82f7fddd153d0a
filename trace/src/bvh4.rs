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
use obvhs::rt_triangle::RtTriangle;

mod packet;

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
    dir: [f32; 3],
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
        TraversalRay { origin, dir, inv_dir, negative: inv_dir.map(|d| usize::from(d < 0.0)), tmin, tmax }
    }
}

/// Four triangles in obvhs' `RtTriangle` layout (v₀, e₁ = v₀ − v₁, e₂ = v₂ − v₀, n = e₁ × e₂),
/// lane by lane, for one 4-wide Möller–Trumbore test ([`intersect4`]). Unused lanes are NaN and
/// never hit.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct Tri4 {
    v0: [[f32; WIDTH]; 3],
    e1: [[f32; WIDTH]; 3],
    e2: [[f32; WIDTH]; 3],
    ng: [[f32; WIDTH]; 3],
}

const NAN_TRI4: Tri4 = Tri4 {
    v0: [[f32::NAN; WIDTH]; 3],
    e1: [[f32::NAN; WIDTH]; 3],
    e2: [[f32::NAN; WIDTH]; 3],
    ng: [[f32::NAN; WIDTH]; 3],
};

/// The wide tree. A leaf lane points at blocks of four triangles; triangle *slot* `4·b + l` is
/// lane l of block b, and [`Bvh4::slots`] says which BVH2 primitive each slot holds.
pub(crate) struct Bvh4 {
    nodes: Vec<Node4>,
    blocks: Vec<Tri4>,
    /// Per slot, the BVH2 primitive index (`u32::MAX` for padding).
    slots: Vec<u32>,
    /// Entries the traversal stack can need (3 per level + 1).
    stack_needed: usize,
}

impl Bvh4 {
    /// Collapses `bvh` (any obvhs BVH2: its leaves and their primitive ranges are kept).
    pub(crate) fn from_bvh2(bvh: &Bvh2, triangles: &[RtTriangle]) -> Bvh4 {
        let mut tree = Bvh4 { nodes: Vec::new(), blocks: Vec::new(), slots: Vec::new(), stack_needed: 1 };
        if bvh.nodes.is_empty() {
            return tree;
        }
        tree.nodes.push(EMPTY);
        let root = &bvh.nodes[0];
        let depth = if root.is_leaf() {
            let first = tree.add_leaf(root, triangles);
            set_lane(&mut tree.nodes[0], 0, root, first);
            1
        } else {
            tree.collapse(bvh, triangles, 0, 0)
        };
        tree.stack_needed = 3 * depth + 1;
        tree
    }

    /// Fills wide node `at` from BVH2 inner node `inner` and its subtree (depth-first, so a
    /// node's children follow it closely in memory); returns the subtree's depth in wide nodes.
    fn collapse(&mut self, bvh: &Bvh2, triangles: &[RtTriangle], inner: usize, at: usize) -> usize {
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
                let first = self.add_leaf(node, triangles);
                set_lane(&mut self.nodes[at], lane, node, first);
            } else {
                let index = self.nodes.len();
                self.nodes.push(EMPTY);
                set_lane(&mut self.nodes[at], lane, node, index as u32);
                self.nodes[at].count[lane] = 0;
                depth = depth.max(1 + self.collapse(bvh, triangles, c, index));
            }
        }
        depth
    }

    /// Packs the triangles of BVH2 leaf `leaf` (`triangles` in the BVH2's primitive order) into
    /// new blocks; returns the first block.
    fn add_leaf(&mut self, leaf: &obvhs::bvh2::node::Bvh2Node, triangles: &[RtTriangle]) -> u32 {
        let first = self.blocks.len();
        let prims = leaf.first_index as usize..(leaf.first_index + leaf.prim_count) as usize;
        for chunk in prims.collect::<Vec<_>>().chunks(WIDTH) {
            let mut block = NAN_TRI4;
            for (l, &p) in chunk.iter().enumerate() {
                let t = &triangles[p];
                for axis in 0..3 {
                    block.v0[axis][l] = t.v0[axis];
                    block.e1[axis][l] = t.e1[axis];
                    block.e2[axis][l] = t.e2[axis];
                    block.ng[axis][l] = t.ng[axis];
                }
            }
            self.blocks.push(block);
            self.slots.extend((0..WIDTH).map(|l| chunk.get(l).map_or(u32::MAX, |&p| p as u32)));
        }
        first as u32
    }

    /// Per triangle slot, the BVH2 primitive it holds (`None` for padding).
    pub(crate) fn slots(&self) -> impl Iterator<Item = Option<u32>> + '_ {
        self.slots.iter().map(|&p| (p != u32::MAX).then_some(p))
    }

    /// The triangle in slot `slot`, as it was given.
    pub(crate) fn triangle(&self, slot: usize) -> RtTriangle {
        let (b, l) = (&self.blocks[slot / WIDTH], slot % WIDTH);
        let lane = |v: &[[f32; WIDTH]; 3]| glam::Vec3A::new(v[0][l], v[1][l], v[2][l]);
        RtTriangle { v0: lane(&b.v0), e1: lane(&b.e1), e2: lane(&b.e2), ng: lane(&b.ng) }
    }

    /// `true` as soon as the ray hits, with t in (tmin, tmax), a triangle slot that `skip` does
    /// not exclude (any-hit: leaves are tested as they are reached, the first hit ends the walk;
    /// `skip` is asked only about triangles the ray hits).
    #[inline(always)]
    pub(crate) fn any_hit(&self, ray: &TraversalRay, skip: impl Fn(usize) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        if self.stack_needed <= SMALL_STACK {
            self.any_hit_with(&mut [0u32; SMALL_STACK], ray, skip)
        } else if self.stack_needed <= INLINE_STACK {
            self.any_hit_with(&mut [0u32; INLINE_STACK], ray, skip)
        } else {
            self.any_hit_with(&mut vec![0u32; self.stack_needed], ray, skip)
        }
    }

    #[inline(always)]
    fn any_hit_with(&self, stack: &mut [u32], ray: &TraversalRay, skip: impl Fn(usize) -> bool) -> bool {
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
                    continue;
                }
                for b in child..child + count.div_ceil(WIDTH) {
                    let (_, _, _, mut hits) = intersect4(&self.blocks[b], ray, ray.tmax);
                    while hits != 0 {
                        let l = hits.trailing_zeros() as usize;
                        hits &= hits - 1;
                        if !skip(b * WIDTH + l) {
                            return true;
                        }
                    }
                }
            }
            if len == 0 {
                return false;
            }
            len -= 1;
            at = stack[len] as usize;
        }
    }

    /// The closest hit with t in (tmin, tmax) among the triangle slots that `skip` does not
    /// exclude: (t, slot, u, v), u and v the barycentric weights of v₁ and v₂. Leaves nearer
    /// than the closest hit so far are visited nearest box first; a leaf's triangles in their
    /// order, the first of equal distances kept.
    #[inline(always)]
    pub(crate) fn closest_hit(
        &self,
        ray: &TraversalRay,
        skip: impl Fn(usize) -> bool,
    ) -> Option<(f32, usize, f32, f32)> {
        if self.nodes.is_empty() {
            return None;
        }
        if self.stack_needed <= SMALL_STACK {
            self.closest_hit_with(&mut [(0u32, 0f32); SMALL_STACK], ray, skip)
        } else if self.stack_needed <= INLINE_STACK {
            self.closest_hit_with(&mut [(0u32, 0f32); INLINE_STACK], ray, skip)
        } else {
            self.closest_hit_with(&mut vec![(0u32, 0f32); self.stack_needed], ray, skip)
        }
    }

    #[inline(always)]
    fn closest_hit_with(
        &self,
        stack: &mut [(u32, f32)],
        ray: &TraversalRay,
        skip: impl Fn(usize) -> bool,
    ) -> Option<(f32, usize, f32, f32)> {
        let mut closest = ray.tmax;
        let mut best = None;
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
                    continue;
                }
                for b in child..child + count.div_ceil(WIDTH) {
                    let (t, u, v, mut hits) = intersect4(&self.blocks[b], ray, closest);
                    while hits != 0 {
                        let l = hits.trailing_zeros() as usize;
                        hits &= hits - 1;
                        if t[l] < closest && !skip(b * WIDTH + l) {
                            closest = t[l];
                            best = Some((t[l], b * WIDTH + l, u[l], v[l]));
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
                    return best;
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

/// Möller–Trumbore on four triangles at once, lane by lane the exact operations of
/// `triangle::intersect_triangle` (glam's dot and cross sum in the same order), so a lane's t, u, v
/// and verdict are bit for bit the scalar test's: t, u, v per lane and the mask of lanes hit
/// with t in (tmin, t_max) and u, v, 1 − u − v ≥ +0.
#[inline(always)]
fn intersect4(tri: &Tri4, ray: &TraversalRay, t_max: f32) -> ([f32; WIDTH], [f32; WIDTH], [f32; WIDTH], u32) {
    let [ox, oy, oz] = ray.origin;
    let [dx, dy, dz] = ray.dir;
    let (mut t, mut u, mut v) = ([0f32; WIDTH], [0f32; WIDTH], [0f32; WIDTH]);
    let mut mask = 0u32;
    for l in 0..WIDTH {
        let (cx, cy, cz) = (tri.v0[0][l] - ox, tri.v0[1][l] - oy, tri.v0[2][l] - oz);
        // r = d × c
        let (rx, ry, rz) = (dy * cz - cy * dz, dz * cx - cz * dx, dx * cy - cx * dy);
        let (nx, ny, nz) = (tri.ng[0][l], tri.ng[1][l], tri.ng[2][l]);
        let inv_det = 1.0 / ((nx * dx + ny * dy) + nz * dz);
        u[l] = ((rx * tri.e2[0][l] + ry * tri.e2[1][l]) + rz * tri.e2[2][l]) * inv_det;
        v[l] = ((rx * tri.e1[0][l] + ry * tri.e1[1][l]) + rz * tri.e1[2][l]) * inv_det;
        let w = (1.0 - u[l]) - v[l];
        t[l] = ((nx * cx + ny * cy) + nz * cz) * inv_det;
        let inside = (u[l].to_bits() | v[l].to_bits() | w.to_bits()) & 0x8000_0000 == 0;
        let hit = inside && inv_det.is_finite() && t[l] > ray.tmin && t[l] < t_max;
        mask |= u32::from(hit) << l;
    }
    (t, u, v, mask)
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
            let ordered: Vec<_> = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
            let wide = Bvh4::from_bvh2(&bvh, &ordered);
            let slots: Vec<Option<u32>> = wide.slots().collect();
            assert_eq!(slots.iter().flatten().count(), ordered.len(), "every triangle in one slot");
            let mut rng = Rng::for_stream(seed, 1);
            for k in 0..2000 {
                let o = [0, 1, 2].map(|_| rng.next_f32() * 12.0 - 1.0);
                let mut d = [0, 1, 2].map(|_| rng.next_f32() * 2.0 - 1.0);
                if k % 7 == 0 {
                    d[k % 3] = 0.0;
                }
                let tmax = if k % 2 == 0 { f32::INFINITY } else { rng.next_f32() * 8.0 };
                let ray = obvhs::ray::Ray::new(o.into(), d.into(), 0.0, tmax);
                let t_of = |i: usize| crate::triangle::intersect_triangle(&ordered[i], &ray).0;
                let brute = (0..ordered.len()).map(t_of).fold(f32::INFINITY, f32::min);
                let tr = TraversalRay::new(o, d, 0.0, tmax);
                let any = wide.any_hit(&tr, |_| false);
                assert_eq!(any, brute < tmax, "any-hit, {n} triangles, ray {k}");
                let closest = wide.closest_hit(&tr, |_| false);
                assert_eq!(
                    closest.map(|c| c.0),
                    (brute < tmax).then_some(brute),
                    "closest hit, {n} triangles, ray {k}"
                );
                if let Some((t, slot, u, v)) = closest {
                    // The slot's triangle, scalar-tested, gives the same bits.
                    let p = slots[slot].expect("a hit slot holds a triangle") as usize;
                    assert_eq!(crate::triangle::intersect_triangle(&ordered[p], &ray), (t, u, v));
                    assert_eq!(wide.triangle(slot).v0, ordered[p].v0);
                }
            }
        }
    }
}
