//! Which directions of a point can be occluded at all: the conservative test behind skipping
//! visibility rays (and bounce rays) where nothing can be hit.
//!
//! A ray leaving a point x from the origin o on the front side of the plane (x, m) — m the
//! vertex normal for vertex rows, the geometric normal for hit points — in a direction with
//! m·ω ≥ 0 only reaches points p with m·(p − x) ≥ m·(o − x) = h > 0. So a triangle whose
//! three vertices all lie below h/2 can never be hit by it, and if every triangle of the scene
//! is like that (a convex object alone, the top of a sphere) the point needs no ray at all.
//! The triangles that remain ("potential occluders") are bounded by the boxes of a small
//! median-split tree; each box, seen from x and grown by |o − x| (the ray starts at o, not
//! x), subtends a cone of directions. A direction — or a whole cube texel, whose directions lie
//! within a cone of known angular radius around its centre — that misses every cone cannot be
//! occluded: its visibility is 1 without a ray. The test is exact in the sense that skipping
//! never changes a row: only rays that provably hit nothing are dropped, and the random
//! numbers are drawn as if they were traced.
//!
//! A point keeps at most [`MAX_CONES`] cones: where more boxes remain (a point deep inside
//! clutter), the point is treated as occludable everywhere and every ray is traced.

use formats::scene::Scene;
use glam::{DVec3, Vec3};

/// At most this many potential-occluder cones per point; beyond, trace everything.
pub const MAX_CONES: usize = 128;
/// A box entirely above the plane is kept as one cone once it subtends at most this sine of
/// its half-angle (about 14°); larger boxes are split into their children first.
const SMALL_CONE_SIN: f64 = 0.25;
/// Triangles per leaf.
const LEAF_SIZE: usize = 8;
/// Angular margin (radians) added to every cone test, for the f32 rounding of sample
/// directions.
const ANGLE_MARGIN: f64 = 1e-4;

#[derive(Clone, Copy, Debug)]
struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Triangles `first..first + count` of the leaf order (a subtree's triangles are
    /// contiguous).
    first: u32,
    count: u32,
    /// Inner nodes: children `children`, `children + 1`; leaves: 0.
    children: u32,
}

/// A median-split tree of triangle bounds, built once per run.
pub struct BoundsTree {
    nodes: Vec<Node>,
    /// Triangle corners in leaf order.
    corners: Vec<[DVec3; 3]>,
}

/// A cone of directions around a unit axis with half-angle θ, as (cos θ, sin θ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub axis: DVec3,
    pub cos: f64,
    pub sin: f64,
}

impl Cone {
    /// Whether a direction cone (unit `axis`, half-angle with cosine `cos`, sine `sin`)
    /// overlaps this one: the angle between the axes is at most the sum of the half-angles
    /// (plus a margin), i.e. axis·axis' ≥ cos(θ + θ' + margin).
    #[inline]
    pub fn overlaps(&self, axis: DVec3, cos: f64, sin: f64) -> bool {
        let (mc, ms) = (ANGLE_MARGIN.cos(), ANGLE_MARGIN.sin());
        // cos and sin of θ' + margin, then of θ + θ' + margin.
        let (c1, s1) = (cos * mc - sin * ms, sin * mc + cos * ms);
        let (c, s) = (self.cos * c1 - self.sin * s1, self.sin * c1 + self.cos * s1);
        if s < 0.0 {
            return true; // the summed angle passed π: everything overlaps
        }
        self.axis.dot(axis) >= c
    }
}

/// What can occlude the front-side rays of one point.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Occluders {
    /// Nothing: no front-side ray of this point can hit anything.
    #[default]
    Nothing,
    /// Only directions inside these cones can be occluded; the first cone bounds all the
    /// others (tested first, so most free directions cost one test).
    Cones(Vec<Cone>),
    /// Too many boxes, or one containing the point: every direction may be occluded.
    Everywhere,
}

impl Occluders {
    /// Whether any direction of the cone (unit `axis`, half-angle cos/sin) may be occluded.
    #[inline]
    pub fn may_occlude(&self, axis: DVec3, cos: f64, sin: f64) -> bool {
        match self {
            Occluders::Nothing => false,
            Occluders::Cones(cones) => {
                cones[0].overlaps(axis, cos, sin) && cones[1..].iter().any(|c| c.overlaps(axis, cos, sin))
            }
            Occluders::Everywhere => true,
        }
    }
    /// Whether the single direction `dir` may be occluded.
    #[inline]
    pub fn may_occlude_direction(&self, dir: Vec3) -> bool {
        self.may_occlude(dir.as_dvec3().normalize(), 1.0, 0.0)
    }
}

impl BoundsTree {
    pub fn new(scene: &Scene) -> BoundsTree {
        let corners: Vec<[DVec3; 3]> =
            scene.triangles.iter().map(|t| t.map(|v| scene.positions[v as usize].as_dvec3())).collect();
        let mut order: Vec<u32> = (0..corners.len() as u32).collect();
        let mut tree = BoundsTree { nodes: Vec::with_capacity(2 * corners.len() / LEAF_SIZE + 1), corners: Vec::new() };
        tree.nodes.push(Node { lo: DVec3::ZERO, hi: DVec3::ZERO, first: 0, count: 0, children: 0 });
        tree.build(0, &corners, &mut order, 0);
        tree.corners = order.iter().map(|&i| corners[i as usize]).collect();
        tree
    }

    /// Fills node `index` with the triangles `order[..]` (which start at `offset` in leaf
    /// order): a leaf when small, otherwise split at the median centroid on the longest axis.
    fn build(&mut self, index: usize, corners: &[[DVec3; 3]], order: &mut [u32], offset: usize) {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &t in order.iter() {
            for p in corners[t as usize] {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        let (first, count) = (offset as u32, order.len() as u32);
        if order.len() <= LEAF_SIZE {
            self.nodes[index] = Node { lo, hi, first, count, children: 0 };
            return;
        }
        let extent = hi - lo;
        let axis = if extent.x >= extent.y && extent.x >= extent.z { 0 } else if extent.y >= extent.z { 1 } else { 2 };
        let centroid = |t: u32| -> f64 {
            let [a, b, c] = corners[t as usize];
            (a + b + c)[axis]
        };
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| centroid(a).total_cmp(&centroid(b)));
        let child = self.nodes.len();
        self.nodes[index] = Node { lo, hi, first, count, children: child as u32 };
        let blank = Node { lo, hi, first: 0, count: 0, children: 0 };
        self.nodes.push(blank);
        self.nodes.push(blank);
        let (left, right) = order.split_at_mut(mid);
        self.build(child, corners, left, offset);
        self.build(child + 1, corners, right, offset + mid);
    }

    /// The potential occluders of the front-side rays of point `x` with plane normal `m`
    /// (unit), whose front ray origin is `origin` (see the module docs); `cones` is reused.
    pub fn occluders(&self, x: Vec3, m: Vec3, origin: Vec3, cones: Vec<Cone>) -> Occluders {
        let (x, m, o) = (x.as_dvec3(), m.as_dvec3(), origin.as_dvec3());
        let h = m.dot(o - x);
        let slack = (o - x).length();
        if !(h > 0.0) {
            return Occluders::Everywhere;
        }
        let limit = 0.5 * h;
        let mut cones = cones;
        cones.clear();
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = self.nodes[i];
            // Height of the box's highest corner above the plane.
            let top = m.dot(DVec3::select(m.cmpge(DVec3::ZERO), node.hi, node.lo) - x);
            if top <= limit {
                continue;
            }
            let bottom = m.dot(DVec3::select(m.cmpge(DVec3::ZERO), node.lo, node.hi) - x);
            let is_small = small(&node, x, slack);
            if node.children != 0 && !is_small {
                // A wide cone is worth splitting.
                stack.push(node.children as usize);
                stack.push(node.children as usize + 1);
                continue;
            }
            if bottom <= limit {
                // Straddles the plane: its triangles may all lie below it (a convex object's
                // own neighbourhood), so look at them, all of them for a small inner node (one
                // cone instead of one per leaf).
                let tris = &self.corners[node.first as usize..(node.first + node.count) as usize];
                if tris.iter().flatten().all(|p| m.dot(*p - x) <= limit) {
                    continue;
                }
            }
            match cone_of(&node, x, slack) {
                Some(cone) if cones.len() < MAX_CONES => cones.push(cone),
                _ => return Occluders::Everywhere,
            }
        }
        if cones.is_empty() {
            return Occluders::Nothing;
        }
        let bound = bounding_cone(&cones);
        cones.insert(0, bound);
        Occluders::Cones(cones)
    }
}

/// A cone containing every cone of `cones` (non-empty): around their normalised mean axis, with
/// the largest angle from it to a cone's axis plus that cone's half-angle (all in f64 angles,
/// capped at π).
fn bounding_cone(cones: &[Cone]) -> Cone {
    let sum: DVec3 = cones.iter().map(|c| c.axis).sum();
    let axis = sum.try_normalize().unwrap_or(cones[0].axis);
    let half = cones
        .iter()
        .map(|c| axis.dot(c.axis).clamp(-1.0, 1.0).acos() + c.sin.atan2(c.cos))
        .fold(0.0f64, f64::max)
        .min(std::f64::consts::PI);
    Cone { axis, cos: half.cos(), sin: half.sin() }
}

/// Whether the box subtends a small cone from `x`.
fn small(node: &Node, x: DVec3, slack: f64) -> bool {
    cone_of(node, x, slack).is_some_and(|c| c.sin <= SMALL_CONE_SIN)
}

/// The cone from `x` around the box's bounding sphere grown by `slack`; `None` when `x` is
/// inside it.
fn cone_of(node: &Node, x: DVec3, slack: f64) -> Option<Cone> {
    let centre = 0.5 * (node.lo + node.hi);
    let radius = 0.5 * (node.hi - node.lo).length() + slack;
    let to = centre - x;
    let d = to.length();
    if d <= radius * (1.0 + 1e-9) {
        return None;
    }
    let sin = radius / d;
    Some(Cone { axis: to / d, cos: (1.0 - sin * sin).max(0.0).sqrt(), sin })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// An octahedron (convex, closed) with outward normals.
    fn octahedron() -> Scene {
        let p = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        let tris = vec![[0, 2, 4], [4, 2, 1], [1, 2, 5], [5, 2, 0], [4, 3, 0], [1, 3, 4], [5, 3, 1], [0, 3, 5]];
        Scene::from_triangles(PathBuf::from("octahedron"), p, vec![], vec![], tris).unwrap()
    }

    #[test]
    fn a_convex_object_cannot_occlude_its_own_front_side() {
        let scene = octahedron();
        let tree = BoundsTree::new(&scene);
        for (v, (&p, &n)) in scene.positions.iter().zip(&scene.normals).enumerate() {
            let origin = p + 1e-4 * n;
            assert_eq!(tree.occluders(p, n, origin, Vec::new()), Occluders::Nothing, "vertex {v}");
        }
    }

    #[test]
    fn an_object_above_is_found_in_its_direction_only() {
        // A small quad at height 2 over a floor point at the origin.
        let p = vec![Vec3::new(-0.1, 2.0, -0.1), Vec3::new(0.1, 2.0, -0.1), Vec3::new(0.1, 2.0, 0.1), Vec3::new(-0.1, 2.0, 0.1)];
        let scene = Scene::from_triangles(PathBuf::from("quad"), p, vec![], vec![], vec![[0, 2, 1], [0, 3, 2]]).unwrap();
        let tree = BoundsTree::new(&scene);
        let occ = tree.occluders(Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 1e-6, 0.0), Vec::new());
        // One box, and the bounding cone first.
        assert!(matches!(occ, Occluders::Cones(ref c) if c.len() == 2), "{occ:?}");
        assert!(occ.may_occlude_direction(Vec3::Y));
        assert!(occ.may_occlude_direction(Vec3::new(0.05, 1.0, 0.0)));
        assert!(!occ.may_occlude_direction(Vec3::new(1.0, 1.0, 0.0)));
        // Seen from above it, the quad is below the plane: nothing.
        let above = tree.occluders(Vec3::new(0.0, 3.0, 0.0), Vec3::Y, Vec3::new(0.0, 3.0 + 1e-6, 0.0), Vec::new());
        assert_eq!(above, Occluders::Nothing);
    }

    #[test]
    fn cone_overlap_is_the_angle_sum() {
        let c = Cone { axis: DVec3::Y, cos: 0.5f64.to_radians().cos(), sin: 0.5f64.to_radians().sin() };
        let dir = |deg: f64| DVec3::new(deg.to_radians().sin(), deg.to_radians().cos(), 0.0);
        let (tc, ts) = (1f64.to_radians().cos(), 1f64.to_radians().sin());
        assert!(c.overlaps(dir(1.49), tc, ts));
        assert!(!c.overlaps(dir(1.52), tc, ts));
        // 179.2° + 1°: past π, so every direction overlaps; 154° + 1° misses the antipode.
        let wide = Cone { axis: DVec3::Y, cos: -0.9999, sin: (1.0 - 0.9999f64 * 0.9999).sqrt() };
        assert!(wide.overlaps(-DVec3::Y, tc, ts));
        let not_so_wide = Cone { axis: DVec3::Y, cos: -0.9, sin: (1.0 - 0.81f64).sqrt() };
        assert!(!not_so_wide.overlaps(-DVec3::Y, tc, ts));
    }
}
