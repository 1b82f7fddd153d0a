//! Packets of rays from one origin walked through the wide tree together.
//!
//! A row of rays that share an origin (a pixel's texels, a receiver's gathers) is sorted by
//! direction ([`coherent_order`]: octant, then the cube face of the major axis, then a Morton
//! code of the face coordinates) and cut into packets of up to [`PACKET`] rays of one octant.
//! A packet walks the tree once (Wald, Slusallek, Benthin & Wagner 2001, "Interactive rendering
//! with coherent ray tracing"; on wide trees Dammertz et al. 2008): every node is loaded once
//! for all its rays, and each ray that is still active tests the node's four boxes with its own
//! reciprocal direction and its own t_max, which are exactly the single-ray test's operations
//! (the shared origin makes `lo − o` one subtraction per plane for the whole packet, the same
//! value the single ray computes). A child is pushed with the mask of the rays that meet it; a
//! leaf tests each of those rays with [`intersect4`]'s operations (its direction-independent
//! terms, v₀ − o and the plane distance, once per block for the packet); a ray retires on its
//! first hit that `skip` does not exclude, and the packet ends when every ray has retired or
//! the stack is empty. Since a ray visits every box its own conservative test accepts, it meets every
//! triangle the single-ray walk can hit, with the same triangle test: its verdict is the
//! single ray's, bit for bit, whatever the packet's other rays do. A pushed child is touched
//! at once, so its cache misses overlap the rest of the node's work (a load as prefetch; it
//! took the large scene's texel rows from 0.90× to about 1.1× the per-ray rate).
//!
//! A packet-wide interval cull of the boxes before the per-ray tests (Boulos et al. 2006,
//! "Geometric and arithmetic culling methods for entire ray packets") was tried and dropped:
//! it culled 1.7 of a node's 4 boxes on the large scene's texel rows, but the packets traced
//! 0.84–0.93× as fast as without it (separate runs on a loaded machine; the per-ray tests
//! skip inactive quads anyway).

#[cfg(doc)]
use super::intersect4;
use super::{Bvh4, Node4, TraversalRay, Tri4, FAR_SCALE, INLINE_STACK, SMALL_STACK, WIDTH};

/// Rays per packet (the width of the per-ray masks).
pub(crate) const PACKET: usize = 16;

/// Rays per SIMD register in the node test.
const QUAD: usize = 4;

/// Up to [`PACKET`] rays with one origin, one tmin and one sign per axis, structure-of-arrays
/// for the node and triangle tests. Lanes past `len` repeat ray 0 and are never active.
pub(crate) struct Packet {
    origin: [f32; 3],
    negative: [usize; 3],
    tmin: f32,
    dir: [[f32; PACKET]; 3],
    inv: [[f32; PACKET]; 3],
    tmax: [f32; PACKET],
    len: usize,
}

impl Packet {
    /// The packet of rays `index` of `row` (1 to [`PACKET`] rays, equal origin, tmin and signs).
    pub(crate) fn new(row: &[TraversalRay], index: &[u32]) -> Packet {
        assert!(!index.is_empty() && index.len() <= PACKET, "1 to {PACKET} rays per packet");
        let first = row[index[0] as usize];
        let mut packet = Packet {
            origin: first.origin,
            negative: first.negative,
            tmin: first.tmin,
            dir: first.dir.map(|d| [d; PACKET]),
            inv: first.inv_dir.map(|i| [i; PACKET]),
            tmax: [first.tmax; PACKET],
            len: index.len(),
        };
        for (r, &i) in index.iter().enumerate() {
            let ray = &row[i as usize];
            debug_assert!(ray.origin == first.origin && ray.negative == first.negative && ray.tmin == first.tmin);
            packet.tmax[r] = ray.tmax;
            for axis in 0..3 {
                packet.inv[axis][r] = ray.inv_dir[axis];
                packet.dir[axis][r] = ray.dir[axis];
            }
        }
        packet
    }

    fn dir(&self, r: usize) -> [f32; 3] {
        [self.dir[0][r], self.dir[1][r], self.dir[2][r]]
    }

    fn all(&self) -> u32 {
        u32::MAX >> (32 - self.len)
    }

    /// Per lane of `node`, the mask of the `active` rays whose own box test
    /// ([`Bvh4::test_node`]'s operations) accepts that lane's box. Rays are tested four at a
    /// time (one SIMD register), skipping quads with no active ray.
    #[inline(always)]
    fn test_node(&self, node: &Node4, active: u32) -> [u32; WIDTH] {
        // The planes relative to the shared origin: the single ray's `lo − o`, once per packet.
        let mut near_plane = [[0f32; WIDTH]; 3];
        let mut far_plane = [[0f32; WIDTH]; 3];
        for axis in 0..3 {
            let neg = self.negative[axis];
            for lane in 0..WIDTH {
                near_plane[axis][lane] = node.bounds[axis][neg][lane] - self.origin[axis];
                far_plane[axis][lane] = node.bounds[axis][1 - neg][lane] - self.origin[axis];
            }
        }
        let mut out = [0u32; WIDTH];
        for q in 0..PACKET / QUAD {
            if (active >> (QUAD * q)) & ((1 << QUAD) - 1) == 0 {
                continue;
            }
            let rays = QUAD * q..QUAD * (q + 1);
            for (lane, mask) in out.iter_mut().enumerate() {
                let mut near = [self.tmin; QUAD];
                let mut far: [f32; QUAD] = self.tmax[rays.clone()].try_into().expect("a quad");
                for axis in 0..3 {
                    let (lo, hi) = (near_plane[axis][lane], far_plane[axis][lane]);
                    let inv = &self.inv[axis][rays.clone()];
                    for r in 0..QUAD {
                        let tn = lo * inv[r];
                        let tf = hi * inv[r];
                        near[r] = if tn > near[r] { tn } else { near[r] };
                        far[r] = if tf < far[r] { tf } else { far[r] };
                    }
                }
                let mut hits = 0u32;
                for r in 0..QUAD {
                    hits |= u32::from(near[r] <= far[r] * FAR_SCALE) << r;
                }
                *mask |= hits << (QUAD * q);
            }
        }
        out.map(|m| m & active)
    }
}

impl Bvh4 {
    /// The mask of the packet's rays that hit, with t in (tmin, tmax), a triangle slot that
    /// `skip` does not exclude: bit r is [`Bvh4::any_hit`] of ray r (see the module docs).
    pub(crate) fn any_hit_packet(&self, packet: &Packet, skip: impl Fn(usize) -> bool) -> u32 {
        if self.nodes.is_empty() {
            return 0;
        }
        if self.stack_needed <= SMALL_STACK {
            self.any_hit_packet_with(&mut [(0u32, 0u32); SMALL_STACK], packet, skip)
        } else if self.stack_needed <= INLINE_STACK {
            self.any_hit_packet_with(&mut [(0u32, 0u32); INLINE_STACK], packet, skip)
        } else {
            self.any_hit_packet_with(&mut vec![(0u32, 0u32); self.stack_needed], packet, skip)
        }
    }

    #[inline(always)]
    fn any_hit_packet_with(&self, stack: &mut [(u32, u32)], packet: &Packet, skip: impl Fn(usize) -> bool) -> u32 {
        let all = packet.all();
        let mut hit = 0u32;
        let mut len = 0;
        let (mut at, mut active) = (0usize, all);
        loop {
            let node = &self.nodes[at];
            let masks = packet.test_node(node, active);
            for (lane, &mask) in masks.iter().enumerate() {
                if mask == 0 {
                    continue;
                }
                let (child, count) = (node.child[lane] as usize, node.count[lane] as usize);
                if count == 0 {
                    stack[len] = (child as u32, mask);
                    len += 1;
                    // Touch both cache lines of the child now, so its loads overlap the rest
                    // of this node's work (a read as prefetch: safe Rust has no prefetch).
                    let next = &self.nodes[child];
                    std::hint::black_box((next.bounds[0][0][0], next.count[0]));
                    continue;
                }
                for b in child..child + count.div_ceil(WIDTH) {
                    let block = &self.blocks[b];
                    let from_origin = BlockFromOrigin::new(block, packet.origin);
                    let mut todo = mask & !hit;
                    while todo != 0 {
                        let r = todo.trailing_zeros() as usize;
                        todo &= todo - 1;
                        let mut hits = from_origin.intersect(block, packet.dir(r), packet.tmin, packet.tmax[r]);
                        while hits != 0 {
                            let l = hits.trailing_zeros() as usize;
                            hits &= hits - 1;
                            if !skip(b * WIDTH + l) {
                                hit |= 1 << r;
                                break;
                            }
                        }
                    }
                }
                if hit == all {
                    return hit;
                }
            }
            loop {
                if len == 0 {
                    return hit;
                }
                len -= 1;
                let (node, mask) = stack[len];
                active = mask & !hit;
                if active != 0 {
                    at = node as usize;
                    break;
                }
            }
        }
    }

    /// For every ray `(dir, tmax)` of `rays` from `origin` (tmin 0), whether it hits a slot
    /// that `skip` does not exclude, into `out`: `out[i]` is [`Bvh4::any_hit`] of ray i. The
    /// rays are walked in coherent packets ([`coherent_order`]); `order` is scratch.
    pub(crate) fn any_hit_row(
        &self,
        origin: [f32; 3],
        rays: &[(glam::Vec3, f32)],
        out: &mut [bool],
        order: &mut Vec<u64>,
        skip: impl Fn(usize) -> bool,
    ) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        let walks: Vec<TraversalRay> =
            rays.iter().map(|&(dir, tmax)| TraversalRay::new(origin, dir.to_array(), 0.0, tmax)).collect();
        coherent_order(&walks, order);
        let mut index = [0u32; PACKET];
        let mut len = 0;
        let flush = |index: &[u32], out: &mut [bool]| {
            let hits = self.any_hit_packet(&Packet::new(&walks, index), &skip);
            for (r, &i) in index.iter().enumerate() {
                out[i as usize] = hits & (1 << r) != 0;
            }
        };
        for (k, &key) in order.iter().enumerate() {
            if len == PACKET || (len > 0 && octant_of(key) != octant_of(order[k - 1])) {
                flush(&index[..len], out);
                len = 0;
            }
            index[len] = key as u32;
            len += 1;
        }
        if len > 0 {
            flush(&index[..len], out);
        }
    }
}

/// One block's triangles seen from a packet's origin: c = v₀ − o and the plane distance
/// n · c, the terms of [`intersect4`] that do not depend on the direction, once for all the
/// packet's rays.
struct BlockFromOrigin {
    c: [[f32; WIDTH]; 3],
    plane: [f32; WIDTH],
}

impl BlockFromOrigin {
    #[inline(always)]
    fn new(tri: &Tri4, origin: [f32; 3]) -> BlockFromOrigin {
        let mut c = [[0f32; WIDTH]; 3];
        let mut plane = [0f32; WIDTH];
        for l in 0..WIDTH {
            let (cx, cy, cz) = (tri.v0[0][l] - origin[0], tri.v0[1][l] - origin[1], tri.v0[2][l] - origin[2]);
            (c[0][l], c[1][l], c[2][l]) = (cx, cy, cz);
            plane[l] = (tri.ng[0][l] * cx + tri.ng[1][l] * cy) + tri.ng[2][l] * cz;
        }
        BlockFromOrigin { c, plane }
    }

    /// [`intersect4`]'s mask of lanes hit by the ray of direction `d` from the packet's origin, with the same
    /// operations in the same order, so the same bits.
    #[inline(always)]
    fn intersect(&self, tri: &Tri4, [dx, dy, dz]: [f32; 3], t_min: f32, t_max: f32) -> u32 {
        let mut mask = 0u32;
        for l in 0..WIDTH {
            let (cx, cy, cz) = (self.c[0][l], self.c[1][l], self.c[2][l]);
            let (rx, ry, rz) = (dy * cz - cy * dz, dz * cx - cz * dx, dx * cy - cx * dy);
            let (nx, ny, nz) = (tri.ng[0][l], tri.ng[1][l], tri.ng[2][l]);
            let inv_det = 1.0 / ((nx * dx + ny * dy) + nz * dz);
            let u = ((rx * tri.e2[0][l] + ry * tri.e2[1][l]) + rz * tri.e2[2][l]) * inv_det;
            let v = ((rx * tri.e1[0][l] + ry * tri.e1[1][l]) + rz * tri.e1[2][l]) * inv_det;
            let w = (1.0 - u) - v;
            let t = self.plane[l] * inv_det;
            let inside = (u.to_bits() | v.to_bits() | w.to_bits()) & 0x8000_0000 == 0;
            let hit = inside && inv_det.is_finite() && t > t_min && t < t_max;
            mask |= u32::from(hit) << l;
        }
        mask
    }
}

/// Bits of a sort key ([`coherent_order`]) above the ray index: octant (3), major axis (2),
/// Morton code of the two face coordinates (2 × [`FACE_BITS`]).
const FACE_BITS: u32 = 10;

fn octant_of(key: u64) -> u64 {
    key >> (32 + 2 + 2 * FACE_BITS)
}

/// Sorts the rays' indices by direction into `order` (each entry `key << 32 | index`): by the
/// octant of the reciprocal direction's signs (the node test's near planes, so a run of one
/// octant shares them), then the major axis, then the Morton code (Morton 1966) of the other two
/// components over the major one's, so nearby entries point nearly the same way.
pub(crate) fn coherent_order(rays: &[TraversalRay], order: &mut Vec<u64>) {
    assert!(rays.len() <= u32::MAX as usize, "at most 2³² rays per row");
    order.clear();
    order.extend(rays.iter().enumerate().map(|(i, ray)| {
        let octant = (ray.negative[0] | ray.negative[1] << 1 | ray.negative[2] << 2) as u64;
        let a = ray.dir.map(f32::abs);
        let major = if a[0] >= a[1] && a[0] >= a[2] {
            0
        } else if a[1] >= a[2] {
            1
        } else {
            2
        };
        let scale = ((1u32 << FACE_BITS) - 1) as f32;
        let face = |axis: usize| -> u32 {
            let q = if a[major] > 0.0 { a[axis] / a[major] } else { 0.0 };
            // NaN and out-of-range values clamp (`as` saturates); only the order depends on it.
            (q * scale) as u32
        };
        let (u, v) = (face((major + 1) % 3), face((major + 2) % 3));
        let key = octant << (2 + 2 * FACE_BITS) | (major as u64) << (2 * FACE_BITS) | morton2(u, v);
        key << 32 | i as u64
    }));
    order.sort_unstable();
}

/// Interleaves the low [`FACE_BITS`] bits of `u` (even bits) and `v` (odd bits).
fn morton2(u: u32, v: u32) -> u64 {
    let spread = |x: u32| -> u64 {
        let mut x = u64::from(x & ((1 << FACE_BITS) - 1));
        x = (x | x << 8) & 0x00ff_00ff;
        x = (x | x << 4) & 0x0f0f_0f0f;
        x = (x | x << 2) & 0x3333_3333;
        (x | x << 1) & 0x5555_5555
    };
    spread(u) | spread(v) << 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use obvhs::rt_triangle::RtTriangle;
    use obvhs::triangle::Triangle;
    use obvhs::BvhBuildParams;
    use rng::Rng;
    use std::time::Duration;

    fn tree(n: usize, seed: u64) -> Bvh4 {
        let mut rng = Rng::for_stream(seed, 0);
        let tris: Vec<Triangle> = (0..n)
            .map(|_| {
                let c = glam::Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
                let mut corner = || c + glam::Vec3A::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
                Triangle { v0: corner(), v1: corner(), v2: corner() }
            })
            .collect();
        let bvh =
            obvhs::bvh2::builder::build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let ordered: Vec<_> = bvh.primitive_indices.iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
        Bvh4::from_bvh2(&bvh, &ordered)
    }

    /// A row's answers are the single-ray any-hit's, with and without a skip rule, on an empty
    /// tree and on soups, with every octant and ±0 components in one row.
    #[test]
    fn rows_answer_as_single_rays() {
        for (n, seed) in [(0usize, 1u64), (1, 2), (40, 3), (3000, 4)] {
            let wide = tree(n, seed);
            let mut rng = Rng::for_stream(seed, 1);
            let mut order = Vec::new();
            let (mut hits, mut rays_total) = (0, 0);
            for row in 0..30 {
                let origin = [0, 1, 2].map(|_| rng.next_f32() * 12.0 - 1.0);
                let rays: Vec<(glam::Vec3, f32)> = (0..1 + 37 * row)
                    .map(|k: usize| {
                        let mut d = [0, 1, 2].map(|_| rng.next_f32() * 2.0 - 1.0);
                        if k.is_multiple_of(5) {
                            d[k % 3] = if k.is_multiple_of(2) { 0.0 } else { -0.0 };
                        }
                        (d.into(), if k.is_multiple_of(2) { f32::INFINITY } else { rng.next_f32() * 8.0 })
                    })
                    .collect();
                // Skip every third slot: the row must honour the rule exactly as single rays do.
                let skip = |slot: usize| row % 2 == 1 && slot.is_multiple_of(3);
                let mut out = vec![false; rays.len()];
                wide.any_hit_row(origin, &rays, &mut out, &mut order, skip);
                for (k, &(d, tmax)) in rays.iter().enumerate() {
                    let single = wide.any_hit(&TraversalRay::new(origin, d.to_array(), 0.0, tmax), skip);
                    assert_eq!(out[k], single, "{n} triangles, row {row}, ray {k}");
                }
                hits += out.iter().filter(|&&b| b).count();
                rays_total += rays.len();
            }
            if n == 3000 {
                assert!(hits > rays_total / 20 && hits < rays_total - rays_total / 20, "{hits} of {rays_total} hit");
            }
        }
    }

    /// The per-block precomputation gives [`intersect4`]'s lanes bit for bit.
    #[test]
    fn block_from_origin_is_intersect4() {
        let wide = tree(500, 9);
        let mut rng = Rng::for_stream(9, 1);
        let mut hits = 0;
        for k in 0..20000usize {
            let o = [0, 1, 2].map(|_| rng.next_f32() * 12.0 - 1.0);
            let mut d = [0, 1, 2].map(|_| rng.next_f32() * 2.0 - 1.0);
            if k.is_multiple_of(5) {
                d[k % 3] = 0.0;
            }
            let tmax = if k.is_multiple_of(2) { f32::INFINITY } else { rng.next_f32() * 8.0 };
            let ray = TraversalRay::new(o, d, 0.0, tmax);
            let block = &wide.blocks[k % wide.blocks.len()];
            let expected = super::super::intersect4(block, &ray, tmax).3;
            assert_eq!(BlockFromOrigin::new(block, o).intersect(block, d, 0.0, tmax), expected, "ray {k}");
            hits += expected.count_ones();
        }
        assert!(hits > 5, "{hits} lanes hit");
    }

    /// Packets hold one octant, and the order is a permutation of the rays.
    #[test]
    fn coherent_order_is_a_permutation_grouped_by_octant() {
        let mut rng = Rng::for_stream(3, 0);
        let rays: Vec<TraversalRay> = (0..500)
            .map(|_| TraversalRay::new([0.0; 3], [0, 1, 2].map(|_| rng.next_f32() * 2.0 - 1.0), 0.0, 1.0))
            .collect();
        let mut order = Vec::new();
        coherent_order(&rays, &mut order);
        let mut seen: Vec<usize> = order.iter().map(|&k| (k & 0xffff_ffff) as usize).collect();
        let octants: Vec<u64> = order.iter().map(|&k| octant_of(k)).collect();
        assert!(octants.windows(2).all(|w| w[0] <= w[1]), "sorted by octant");
        for (&key, &i) in order.iter().zip(&seen) {
            let n = rays[i].negative;
            assert_eq!(octant_of(key), (n[0] | n[1] << 1 | n[2] << 2) as u64);
        }
        seen.sort_unstable();
        assert_eq!(seen, (0..500).collect::<Vec<_>>());
    }
}
