//! Which directions of a point can be occluded at all: the conservative test behind skipping
//! visibility rays (and bounce rays) where nothing can be hit.
//!
//! A ray leaving a point x from the origin o on the front side of the plane (x, m) — m the
//! vertex normal for vertex rows, the geometric normal for hit points — in a direction with
//! m·ω ≥ 0 only reaches points p with m·(p − x) ≥ m·(o − x) = h > 0. So a triangle whose
//! three vertices all lie below h/2 can never be hit by it, and if every triangle of the scene
//! is like that (a convex object alone, the top of a sphere) the point needs no ray at all.
//! The triangles that remain ("potential occluders") are bounded by the boxes of the BVH's
//! binary hierarchy ([`BoxHierarchy`], read off the tree the ray queries use); each box, seen from x and grown by |o − x| (the ray starts at o, not
//! x), subtends a cone of directions. A direction — or a whole cube texel, whose directions lie
//! within a cone of known angular radius around its centre — that misses every cone cannot be
//! occluded: its visibility is 1 without a ray. The test is exact in the sense that skipping
//! never changes a row: only rays that provably hit nothing are dropped, and the random
//! numbers are drawn as if they were traced.
//!
//! A point keeps at most [`MAX_CONES`] cones: where more boxes remain (a point deep inside
//! clutter), the point is treated as occludable everywhere and every ray is traced.

use crate::texels::TexelTable;
use formats::cubemap::{self, CubeFace};
use formats::scene::Scene;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use trace::accel::{BoxHierarchy, BoxNode};

/// At most this many potential-occluder cones per point; beyond, trace everything.
pub const MAX_CONES: usize = 128;
/// A box entirely above the plane is kept as one cone once it subtends at most this sine of
/// its half-angle (about 14°); larger boxes are split into their children first.
const SMALL_CONE_SIN: f64 = 0.25;
/// Angular margin (radians) added to every cone test, for the f32 rounding of sample
/// directions.
const ANGLE_MARGIN: f64 = 1e-4;

/// The bounds of the scene's triangles as the BVH's binary hierarchy ([`BoxHierarchy`]: exact
/// f32 boxes, widened where used), nodes in depth-first order.
pub struct BoundsTree {
    nodes: Vec<BoxNode>,
    /// Triangle corners in leaf order, as the scene's f32 (widened exactly where used: half
    /// the memory of f64 corners, 60 MB on the 1.66 M-triangle benchmark scene).
    corners: Vec<[Vec3; 3]>,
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
        let (c1, s1) = with_margin(cos, sin);
        self.overlaps_with_margin(axis, c1, s1)
    }

    /// Whether the cone (unit `axis`, half-angle θ' with cosine `cos`, sine `sin`, both at most
    /// 90° like this one's) lies inside this one: θ' ≤ θ and the angle between the axes is at
    /// most θ − θ'. Only ever used to stop looking (a node inside stays "may be occluded"),
    /// so rounding either way is safe.
    #[inline(always)]
    fn contains(&self, axis: DVec3, cos: f64, sin: f64) -> bool {
        // sin and cos of θ − θ'.
        let (s, c) = (self.sin * cos - self.cos * sin, self.cos * cos + self.sin * sin);
        s >= 0.0 && self.axis.dot(axis) >= c
    }

    /// [`Cone::overlaps`] for a cone whose half-angle θ' already has the margin added
    /// (`cos`, `sin` of θ' + margin, from [`with_margin`]).
    #[inline(always)]
    fn overlaps_with_margin(&self, axis: DVec3, c1: f64, s1: f64) -> bool {
        // cos and sin of θ + θ' + margin.
        let (c, s) = (self.cos * c1 - self.sin * s1, self.sin * c1 + self.cos * s1);
        if s < 0.0 {
            return true; // the summed angle passed π: everything overlaps
        }
        self.axis.dot(axis) >= c
    }
}

/// cos and sin of θ + [`ANGLE_MARGIN`], from those of θ.
#[inline(always)]
fn with_margin(cos: f64, sin: f64) -> (f64, f64) {
    let (mc, ms) = (ANGLE_MARGIN.cos(), ANGLE_MARGIN.sin());
    (cos * mc - sin * ms, sin * mc + cos * ms)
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

/// The texel cones of a cube resolution arranged as a quadtree per face, built once per run,
/// so that a point's potential-occluder cones are tested against a whole block of texels at
/// once ([`Occluders::free_texels`]). Each node is a rectangle of texels whose cone contains
/// the cones of its children: around the rectangle's centre direction, with the largest
/// angle to a child's axis plus that child's half-angle (the triangle inequality on the
/// sphere), plus [`NODE_SLACK`]. So a cone that overlaps a texel also overlaps every node
/// above it, and a cone that misses a node misses all its texels: descending only where a
/// node overlaps some cone gives the same free texels as testing every texel against every
/// cone, for a cost that grows with the outline of the occluded region instead of its area.
pub struct TexelConeTree {
    resolution: usize,
    /// Nodes in depth-first order; the root of face f is `roots[f]`.
    nodes: Vec<TexelNode>,
    roots: [u32; 6],
}

/// Extra half-angle (radians) of an inner node's cone, far above the f64 rounding of the
/// angles it sums (about 1e-12 rad at the margin's scale).
const NODE_SLACK: f64 = 1e-9;

#[derive(Clone, Copy, Debug)]
struct TexelNode {
    axis: DVec3,
    /// cos and sin of the half-angle plus [`ANGLE_MARGIN`] ([`with_margin`]).
    cos: f64,
    sin: f64,
    /// The texels `rows.0..rows.1` × `cols.0..cols.1` of the face.
    rows: (u16, u16),
    cols: (u16, u16),
    /// Children `children[..child_count]` (none for a single texel).
    children: [u32; 4],
    child_count: u8,
}

impl TexelConeTree {
    /// The tree over the texel cones of `table` ([`TexelTable::cone`]).
    pub fn new(table: &TexelTable) -> TexelConeTree {
        let r = table.resolution();
        assert!(r <= u16::MAX as usize, "cube resolution {r} too large for the texel cone tree");
        let mut tree = TexelConeTree { resolution: r, nodes: Vec::with_capacity(6 * 2 * r * r), roots: [0; 6] };
        for face in 0..6 {
            tree.roots[face] = tree.build(table, face, (0, r), (0, r)).0;
        }
        tree
    }

    /// Appends the node of texels `rows` × `cols` of `face` and its subtree; returns its index,
    /// axis and half-angle (radians, without the margin).
    fn build(
        &mut self,
        table: &TexelTable,
        face: usize,
        rows: (usize, usize),
        cols: (usize, usize),
    ) -> (u32, DVec3, f64) {
        let r = self.resolution;
        let index = self.nodes.len();
        let range = |(lo, hi): (usize, usize)| (lo as u16, hi as u16);
        let blank = TexelNode {
            axis: DVec3::Z,
            cos: 1.0,
            sin: 0.0,
            rows: range(rows),
            cols: range(cols),
            children: [0; 4],
            child_count: 0,
        };
        self.nodes.push(blank);
        let (axis, half) = if rows.1 - rows.0 == 1 && cols.1 - cols.0 == 1 {
            let (axis, cos, sin) = table.cone((face * r + rows.0) * r + cols.0);
            (axis, sin.atan2(cos))
        } else {
            let halves = |(lo, hi): (usize, usize)| {
                let mid = (lo + hi).div_ceil(2);
                if hi - lo > 1 {
                    vec![(lo, mid), (mid, hi)]
                } else {
                    vec![(lo, hi)]
                }
            };
            let texel = cubemap::CubeMapTexel { face: CubeFace::ALL[face], row: rows.0, col: cols.0 };
            let (ft, fs) = (0.5 * (rows.1 - rows.0) as f64, 0.5 * (cols.1 - cols.0) as f64);
            let axis = cubemap::texel_direction(texel, r, fs, ft);
            let mut half = 0.0f64;
            let mut count = 0;
            for row_half in halves(rows) {
                for col_half in halves(cols) {
                    let (child, child_axis, child_half) = self.build(table, face, row_half, col_half);
                    self.nodes[index].children[count] = child;
                    count += 1;
                    half = half.max(axis.dot(child_axis).clamp(-1.0, 1.0).acos() + child_half);
                }
            }
            self.nodes[index].child_count = count as u8;
            (axis, half + NODE_SLACK)
        };
        let (cos, sin) = with_margin(half.cos(), half.sin());
        let node = &mut self.nodes[index];
        (node.axis, node.cos, node.sin) = (axis, cos, sin);
        (index as u32, axis, half)
    }

    pub fn resolution(&self) -> usize {
        self.resolution
    }
}

/// Bit set of cones `cones[1..]` (at most [`MAX_CONES`], so 128 bits).
type ConeMask = u128;
const _: () = assert!(MAX_CONES <= ConeMask::BITS as usize);

impl Occluders {
    /// For every texel of `face` (row-major, `free[row · R + col]`), whether no direction of
    /// it can be occluded: the texels for which [`Occluders::may_occlude`] with the texel's
    /// cone is false, found by descending `tree` (see [`TexelConeTree`]). Texels wholly below
    /// the horizon of `normal` (unit) are left `false` unexamined: they cast no ray.
    pub fn free_texels(&self, tree: &TexelConeTree, face: usize, normal: Vec3, free: &mut [bool]) {
        let r = tree.resolution;
        let free = &mut free[..r * r];
        let cones = match self {
            Occluders::Nothing => return free.fill(true),
            Occluders::Everywhere => return free.fill(false),
            Occluders::Cones(cones) => cones,
        };
        let root = &tree.nodes[tree.roots[face] as usize];
        if !cones[0].overlaps_with_margin(root.axis, root.cos, root.sin) {
            return free.fill(true);
        }
        free.fill(false);
        let all: ConeMask = if cones.len() - 1 == ConeMask::BITS as usize { !0 } else { (1 << (cones.len() - 1)) - 1 };
        descend(tree, tree.roots[face], all, &cones[1..], normal.as_dvec3(), free);
    }
}

/// Marks free the texels of node `index` that none of `cones[j]`, j in `mask`, overlaps.
/// A node inside one of the cones stays "may be occluded" without looking further (so the
/// work follows the outline of the occluded region), and a single texel stops at the first
/// cone that overlaps it.
fn descend(tree: &TexelConeTree, index: u32, mask: ConeMask, cones: &[Cone], normal: DVec3, free: &mut [bool]) {
    let node = &tree.nodes[index as usize];
    // Wholly below the horizon (angle to the normal ≥ 90° + half-angle): no ray either way.
    if normal.dot(node.axis) <= -node.sin && node.cos >= 0.0 {
        return;
    }
    let is_texel = node.child_count == 0;
    let mut rest = mask;
    let mut overlapping: ConeMask = 0;
    while rest != 0 {
        let j = rest.trailing_zeros();
        rest &= rest - 1;
        let cone = &cones[j as usize];
        if cone.overlaps_with_margin(node.axis, node.cos, node.sin) {
            if is_texel || cone.contains(node.axis, node.cos, node.sin) {
                return;
            }
            overlapping |= 1 << j;
        }
    }
    if overlapping == 0 {
        let r = tree.resolution;
        for row in node.rows.0 as usize..node.rows.1 as usize {
            free[row * r + node.cols.0 as usize..row * r + node.cols.1 as usize].fill(true);
        }
        return;
    }
    for &child in &node.children[..node.child_count as usize] {
        descend(tree, child, overlapping, cones, normal, free);
    }
}

impl BoundsTree {
    /// The tree over the hierarchy of the BVH that `SceneAccel` builds over `scene` (for
    /// callers without one at hand; [`BoundsTree::from_hierarchy`] reuses a built one).
    pub fn new(scene: &Scene) -> BoundsTree {
        BoundsTree::from_hierarchy(scene, BoxHierarchy::build(scene))
    }

    /// The tree over `hierarchy`, the BVH's boxes over `scene`'s triangles
    /// ([`SceneAccel::build_with_hierarchy`](trace::SceneAccel::build_with_hierarchy)).
    pub fn from_hierarchy(scene: &Scene, hierarchy: BoxHierarchy) -> BoundsTree {
        let corners = hierarchy
            .triangles
            .par_iter()
            .map(|&i| scene.triangles[i as usize].map(|v| scene.positions[v as usize]))
            .collect();
        BoundsTree { nodes: hierarchy.nodes, corners }
    }

    /// The potential occluders of the front-side rays of point `x` with plane normal `m`
    /// (unit), whose front ray origin is `origin` (see the module docs); `cones` is reused.
    pub fn occluders(&self, x: Vec3, m: Vec3, origin: Vec3, cones: Vec<Cone>) -> Occluders {
        let (x, m, o) = (x.as_dvec3(), m.as_dvec3(), origin.as_dvec3());
        let h = m.dot(o - x);
        let slack = (o - x).length();
        // A NaN height (degenerate input) is treated like a non-positive one. An origin at the
        // point itself (a mesh vertex, whose rays skip the triangles around it) has h = 0: its
        // front rays reach only points with m·(p − x) > 0, so triangles entirely at or below the
        // plane still cannot be hit.
        if h.is_nan() || h < 0.0 || (h == 0.0 && o != x) {
            return Occluders::Everywhere;
        }
        let limit = 0.5 * h;
        let mut cones = cones;
        cones.clear();
        // No node: a scene without triangles.
        let mut stack = if self.nodes.is_empty() { vec![] } else { vec![0usize] };
        while let Some(i) = stack.pop() {
            let node = self.nodes[i];
            let (lo, hi) = (node.lo.as_dvec3(), node.hi.as_dvec3());
            // Height of the box's highest corner above the plane.
            let top = m.dot(DVec3::select(m.cmpge(DVec3::ZERO), hi, lo) - x);
            if top <= limit {
                continue;
            }
            let bottom = m.dot(DVec3::select(m.cmpge(DVec3::ZERO), lo, hi) - x);
            let cone = cone_of(lo, hi, x, slack);
            let is_small = cone.is_some_and(|c| c.sin <= SMALL_CONE_SIN);
            if node.right != 0 && !is_small {
                // A wide cone is worth splitting.
                stack.push(i + 1);
                stack.push(node.right as usize);
                continue;
            }
            if bottom <= limit {
                // Straddles the plane: its triangles may all lie below it (a convex object's
                // own neighbourhood), so look at them, all of them for a small inner node (one
                // cone instead of one per leaf).
                if self.all_below(i, m, x, limit) {
                    continue;
                }
            }
            match cone {
                Some(cone) if cones.len() < MAX_CONES => cones.push(cone),
                Some(_) => return Occluders::Everywhere,
                None if node.right != 0 => return Occluders::Everywhere,
                None => {
                    // A leaf around the point (its own neighbourhood): one cone per triangle
                    // that reaches above the plane, unless the point is inside its bounds too.
                    let tris = &self.corners[node.first as usize..(node.first + node.count) as usize];
                    for tri in
                        tris.iter().map(|t| t.map(Vec3::as_dvec3)).filter(|t| t.iter().any(|p| m.dot(*p - x) > limit))
                    {
                        let (lo, hi) = (tri[0].min(tri[1]).min(tri[2]), tri[0].max(tri[1]).max(tri[2]));
                        match cone_of(lo, hi, x, slack) {
                            Some(cone) if cones.len() < MAX_CONES => cones.push(cone),
                            _ => return Occluders::Everywhere,
                        }
                    }
                }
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

impl BoundsTree {
    /// Whether every triangle corner under `node` lies at most `limit` above the plane (x, m):
    /// the scan of [`BoundsTree::occluders`] over a straddling node's triangles, descending its
    /// subtree instead of reading them all, and passing over a child whose box lies wholly at
    /// or below `limit`. That skip is exact, not a bound: for a corner p inside the box and the
    /// box corner c farthest along m, each term m_i (p_i − x_i) ≤ m_i (c_i − x_i) after rounding
    /// (subtraction and multiplication round monotonically), and so does their sum, so the
    /// corner test could only pass there too. A small node far from a curved surface's own
    /// points (the rest of a bunny below a vertex's tangent plane) used to cost a read of every
    /// one of its triangles.
    fn all_below(&self, index: usize, m: DVec3, x: DVec3, limit: f64) -> bool {
        let node = &self.nodes[index];
        if node.right == 0 {
            let tris = &self.corners[node.first as usize..(node.first + node.count) as usize];
            return tris.iter().flatten().all(|p| m.dot(p.as_dvec3() - x) <= limit);
        }
        let upper = m.cmpge(DVec3::ZERO);
        [index + 1, node.right as usize].into_iter().all(|c| {
            let child = &self.nodes[c];
            m.dot(DVec3::select(upper, child.hi.as_dvec3(), child.lo.as_dvec3()) - x) <= limit
                || self.all_below(c, m, x, limit)
        })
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

/// The cone from `x` around the box's bounding sphere grown by `slack`; `None` when `x` is
/// inside it.
fn cone_of(lo: DVec3, hi: DVec3, x: DVec3, slack: f64) -> Option<Cone> {
    let centre = 0.5 * (lo + hi);
    let radius = 0.5 * (hi - lo).length() + slack;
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
        let p = vec![
            Vec3::new(-0.1, 2.0, -0.1),
            Vec3::new(0.1, 2.0, -0.1),
            Vec3::new(0.1, 2.0, 0.1),
            Vec3::new(-0.1, 2.0, 0.1),
        ];
        let scene =
            Scene::from_triangles(PathBuf::from("quad"), p, vec![], vec![], vec![[0, 2, 1], [0, 3, 2]]).unwrap();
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
    fn a_leaf_around_the_point_bounds_its_triangles_one_by_one() {
        // A floor and a small quad at height 2, four triangles: one leaf, whose box contains
        // the floor point. Only the quad reaches above the point's plane, and only it is kept.
        let mut p = vec![
            Vec3::new(-3.0, 0.0, -3.0),
            Vec3::new(3.0, 0.0, -3.0),
            Vec3::new(3.0, 0.0, 3.0),
            Vec3::new(-3.0, 0.0, 3.0),
        ];
        p.extend([
            Vec3::new(0.9, 2.0, -0.1),
            Vec3::new(1.1, 2.0, -0.1),
            Vec3::new(1.1, 2.0, 0.1),
            Vec3::new(0.9, 2.0, 0.1),
        ]);
        let tris = vec![[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6]];
        let scene = Scene::from_triangles(PathBuf::from("floor and quad"), p, vec![], vec![], tris).unwrap();
        let tree = BoundsTree::new(&scene);
        assert_eq!(tree.nodes.len(), 1, "one leaf");
        let occ = tree.occluders(Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 1e-6, 0.0), Vec::new());
        assert!(matches!(occ, Occluders::Cones(ref c) if c.len() == 3), "{occ:?}");
        assert!(occ.may_occlude_direction(Vec3::new(1.0, 2.0, 0.0)));
        assert!(!occ.may_occlude_direction(Vec3::Y));
        assert!(!occ.may_occlude_direction(Vec3::new(-1.0, 2.0, 0.0)));
    }

    /// Every direction of every texel below a node lies inside the node's cone (the property
    /// that makes skipping a whole node safe), checked at texel corners and random points.
    #[test]
    fn texel_cone_tree_nodes_hold_their_texels() {
        let mut rng = trace::sampling::Rng::for_stream(7, 0);
        for r in [1, 5, 16] {
            let table = TexelTable::new(r);
            let tree = TexelConeTree::new(&table);
            assert_eq!(tree.nodes.iter().filter(|n| n.child_count == 0).count(), 6 * r * r);
            for face in 0..6 {
                let mut stack = vec![tree.roots[face]];
                while let Some(i) = stack.pop() {
                    let node = tree.nodes[i as usize];
                    stack.extend_from_slice(&node.children[..node.child_count as usize]);
                    let half = node.sin.atan2(node.cos);
                    for row in node.rows.0 as usize..node.rows.1 as usize {
                        for col in node.cols.0 as usize..node.cols.1 as usize {
                            let texel = cubemap::CubeMapTexel { face: CubeFace::ALL[face], row, col };
                            let mut points = vec![(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
                            points.extend((0..8).map(|_| (rng.next_f32() as f64, rng.next_f32() as f64)));
                            for (fs, ft) in points {
                                let dir = cubemap::texel_direction(texel, r, fs, ft);
                                let angle = node.axis.dot(dir).clamp(-1.0, 1.0).acos();
                                assert!(angle <= half, "R {r} face {face} node {i}: {angle} > {half}");
                            }
                        }
                    }
                }
            }
        }
    }

    /// The tree descent frees exactly the texels that the texel-by-texel test frees (above the
    /// horizon; never one more anywhere), for random cone sets of every size up to the limit.
    #[test]
    fn free_texels_match_the_texel_by_texel_test() {
        let mut rng = trace::sampling::Rng::for_stream(11, 0);
        let unit = |rng: &mut trace::sampling::Rng| loop {
            let v = DVec3::new(rng.next_f32() as f64, rng.next_f32() as f64, rng.next_f32() as f64) * 2.0 - 1.0;
            if (1e-3..=1.0).contains(&v.length_squared()) {
                return v.normalize();
            }
        };
        let mut free = vec![false; 16 * 16];
        let (mut compared, mut freed) = (0, 0);
        for (r, trial) in [7, 16].into_iter().flat_map(|r| (0..40).map(move |t| (r, t))) {
            let table = TexelTable::new(r);
            let tree = TexelConeTree::new(&table);
            let count = [1, 3, 20, MAX_CONES][trial % 4];
            // Cones around a random centre (a cluster, like a real occluder), 0.5° to 25°.
            let centre = unit(&mut rng);
            let mut cones: Vec<Cone> = (0..count)
                .map(|_| {
                    let axis = (centre + 0.8 * unit(&mut rng)).normalize();
                    let half = (0.5 + 24.5 * rng.next_f32() as f64).to_radians();
                    Cone { axis, cos: half.cos(), sin: half.sin() }
                })
                .collect();
            cones.insert(0, bounding_cone(&cones));
            let occ = Occluders::Cones(cones);
            let normal = unit(&mut rng);
            for face in 0..6 {
                occ.free_texels(&tree, face, normal.as_vec3(), &mut free);
                for t in 0..r * r {
                    let (axis, cos, sin) = table.cone(face * r * r + t);
                    let flat_free = !occ.may_occlude(axis, cos, sin);
                    assert!(!free[t] || flat_free, "R {r} trial {trial} face {face} texel {t} freed wrongly");
                    if normal.dot(axis) > 0.0 {
                        assert_eq!(free[t], flat_free, "R {r} trial {trial} face {face} texel {t}");
                        compared += 1;
                        freed += free[t] as usize;
                    }
                }
            }
        }
        // Both outcomes occur often enough for the comparison to mean something.
        assert!(freed > compared / 10 && freed < compared * 9 / 10, "{freed} of {compared} free");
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
