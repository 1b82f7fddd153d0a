//! BVH over the scene's triangles (obvhs) and the ray queries on it.
//!
//! The tree is an obvhs BVH2 built by PLOC with reinsertion and leaf collapse ([`BUILD_PARAMS`],
//! parallel on the rayon pool), collapsed into a 4-wide tree ([`crate::bvh4`]) that every query
//! walks: on the same rays it traces 1.5–2× the BVH2's rate (`examples/bench_rays.rs`, the
//! `obvhs-bvh2` rows). obvhs' CWBVH is no faster on the bunny's incoherent rays and its node
//! test clamps t to ≥ 10⁻⁴ in absolute units (`cwbvh::node::EPSILON`), which drops every hit
//! closer than that: wrong for scenes in millimetres-of-a-metre or contact shadows; the wide
//! tree's box test has no such epsilon. Triangles are stored in the tree's primitive order so
//! a leaf reads them contiguously; `triangle_ids` maps them back to `Scene::triangles`.
//!
//! Ray origins on a surface are offset along the geometric normal by a bound on the
//! floating-point error of the point (pbrt-v4, `OffsetRayOrigin`, §6.8.6), so shadow rays
//! neither self-intersect nor leak at any scene scale (translated by 1e5, scaled by 1e-3).
//! Hit points are interpolated relative to a corner, so that bound grows with the triangle,
//! not with the distance from the world origin. Rays leaving a mesh vertex start at the vertex
//! itself and ignore the triangles with a corner there ([`SceneAccel::occluded_from_vertex`]),
//! which is exact at any translation (`tests/far_from_origin.rs` measures both end to end);
//! [`VertexOrigins`], the least offset along the normal that clears those triangles once rounded
//! to f32, remains for ray sets that need an ordinary origin (the benchmarks against other
//! tracers).

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use crate::bvh4::{Bvh4, TraversalRay};
use crate::light_buffer::{LightBuffer, Occluders};
use formats::scene::Scene;
use glam::{DVec3, Vec3, Vec3A};
use obvhs::rt_triangle::RtTriangle;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use rayon::prelude::*;

mod adjacency;
mod hierarchy;

use adjacency::VertexTriangles;
pub use hierarchy::{BoxHierarchy, BoxNode, HIERARCHY_LEAF_TRIANGLES};

/// A ray–triangle hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray direction (in units of |dir|; the distance when dir is unit).
    pub t: f32,
    /// Index into `Scene::triangles`.
    pub triangle: u32,
    /// Barycentric weights of the triangle's 2nd and 3rd vertex (the 1st is 1 − b1 − b2).
    pub b1: f32,
    pub b2: f32,
}

/// What a hit sees: position, normals and albedo interpolated from the vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    pub position: Vec3,
    /// Per-component bound on the floating-point error of `position` (see [`interpolate`]),
    /// plus the rounding margin of a ray test against the point's own triangle;
    /// [`SurfacePoint::ray_origin`] offsets by it.
    pub position_error: Vec3,
    /// Unit geometric (face) normal, on the side of the front face (counter-clockwise winding).
    pub geometric_normal: Vec3,
    /// Unit interpolated vertex normal.
    pub shading_normal: Vec3,
    pub albedo: [f32; 3],
    pub triangle: u32,
    /// Barycentric weights of the three vertices.
    pub weights: [f32; 3],
}

impl SurfacePoint {
    /// Origin for a ray leaving this point in direction `dir` (pbrt-v4 §6.8.6 with this
    /// point's own error bound).
    pub fn ray_origin(&self, dir: Vec3) -> Vec3 {
        offset_by_error(self.position, self.position_error, self.geometric_normal, dir)
    }
}

/// Wall time of each stage of [`SceneAccel::build_timed`].
#[derive(Clone, Copy, Debug, Default)]
pub struct BuildTimes {
    /// [`scene_triangles`]: obvhs' input.
    pub scene_triangles: Duration,
    /// obvhs' PLOC build with reinsertion and leaf collapse (beside the corner tolerances).
    pub bvh: Duration,
    /// The 4-wide tree collapsed from the BVH2, its triangle blocks and their corners (after `bvh`),
    /// and the [`BoxHierarchy`] where one is asked for.
    pub reorder: Duration,
    /// [`corner_tolerances`] (beside the tree).
    pub corner_tolerances: Duration,
    /// Wall time of the two above side by side: max(bvh + reorder, corner_tolerances) when
    /// each has the threads to itself.
    pub overlapped: Duration,
    /// Copies of the positions.
    pub copies: Duration,
}

/// The acceleration structure over a scene's triangles.
pub struct SceneAccel {
    /// The wide tree, holding the triangles in its leaves' blocks ([`Bvh4::slots`]).
    bvh: Bvh4,
    /// Number of scene triangles.
    triangle_count: usize,
    /// `Scene::triangles` index of each triangle slot of `bvh` (`u32::MAX`: padding).
    triangle_ids: Vec<u32>,
    /// Per vertex: its position, where its rays start ([`SceneAccel::occluded_from_vertex`]).
    positions: Vec<Vec3>,
    /// The corners (vertex indices) of each triangle slot, for telling a vertex's own triangles.
    corners: Vec<[u32; 3]>,
    /// Per vertex: how far a corner may be from it and still be it ([`corner_tolerances`]).
    corner_tolerance: Vec<f32>,
    /// The triangles as light buffers take them, prepared on the first shared-origin query
    /// that uses one ([`SceneAccel::shared_origin`]).
    occluders: OnceLock<Occluders>,
    rays: RayCounter,
}

impl SceneAccel {
    /// Builds the BVH over all triangles of `scene` (in parallel on the current rayon pool).
    pub fn build(scene: &Scene) -> SceneAccel {
        SceneAccel::build_timed(scene).0
    }

    /// [`SceneAccel::build`], and the hierarchy of the BVH2 it collapses into its wide tree
    /// (see [`BoxHierarchy`]): a second bounding-volume tree of the scene for one linear pass.
    pub fn build_with_hierarchy(scene: &Scene) -> (SceneAccel, BoxHierarchy) {
        let (accel, hierarchy, _) = SceneAccel::build_stages(scene, true);
        (accel, hierarchy.unwrap_or_default())
    }

    /// [`SceneAccel::build`], and the time each stage took (for the large-scene benchmark).
    pub fn build_timed(scene: &Scene) -> (SceneAccel, BuildTimes) {
        let (accel, _, times) = SceneAccel::build_stages(scene, false);
        (accel, times)
    }

    fn build_stages(scene: &Scene, with_hierarchy: bool) -> (SceneAccel, Option<BoxHierarchy>, BuildTimes) {
        let mut times = BuildTimes::default();
        let mut tolerance_time = Duration::ZERO;
        let mut clock = Instant::now();
        let lap = |clock: &mut Instant, slot: &mut Duration| {
            let now = Instant::now();
            *slot = now - *clock;
            *clock = now;
        };
        let tris = scene_triangles(scene);
        lap(&mut clock, &mut times.scene_triangles);
        // The tree and the per-vertex table are independent: built side by side, the latter
        // fills a thread wherever obvhs' build runs serially.
        let ((wide, triangle_ids, corners, hierarchy), corner_tolerance) = rayon::join(
            || {
                let mut clock = Instant::now();
                let tris = tris;
                let bvh = build_bvh2(&tris);
                times.bvh = clock.elapsed();
                clock = Instant::now();
                let ordered: Vec<RtTriangle> =
                    bvh.primitive_indices.par_iter().map(|&i| RtTriangle::from(&tris[i as usize])).collect();
                // obvhs' input and the reordered copy are the largest buffers of the build
                // (80 and 110 MB on the 1.66 M-triangle scene): gone before the next one.
                drop(tris);
                let wide = Bvh4::from_bvh2(&bvh, &ordered);
                drop(ordered);
                let hierarchy = with_hierarchy.then(|| BoxHierarchy::from_bvh2(&bvh, scene));
                let triangle_ids: Vec<u32> =
                    wide.slots().map(|p| p.map_or(u32::MAX, |p| bvh.primitive_indices[p as usize])).collect();
                let corners: Vec<[u32; 3]> = triangle_ids
                    .par_iter()
                    .map(|&t| scene.triangles.get(t as usize).copied().unwrap_or([0; 3]))
                    .collect();
                times.reorder = clock.elapsed();
                (wide, triangle_ids, corners, hierarchy)
            },
            || {
                let clock = Instant::now();
                let tolerances = corner_tolerances(scene);
                tolerance_time = clock.elapsed();
                tolerances
            },
        );
        times.corner_tolerances = tolerance_time;
        lap(&mut clock, &mut times.overlapped);
        let accel = SceneAccel {
            bvh: wide,
            triangle_count: scene.triangles.len(),
            triangle_ids,
            positions: scene.positions.clone(),
            corners,
            corner_tolerance,
            occluders: OnceLock::new(),
            rays: RayCounter::default(),
        };
        lap(&mut clock, &mut times.copies);
        (accel, hierarchy, times)
    }

    /// Closest hit with t in (0, t_max).
    pub fn intersect(&self, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Hit> {
        self.closest(origin, dir, t_max, |_| false)
    }

    /// `true` if anything is hit with t in (0, t_max) (any-hit, early exit).
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_max: f32) -> bool {
        self.any(origin, dir, t_max, |_| false)
    }

    /// The closest hit in (0, t_max) among the triangles that `skip` does not exclude (`skip`
    /// is asked only for triangles the ray hits). Every query shares this one walk.
    #[inline(always)]
    fn closest(&self, origin: Vec3, dir: Vec3, t_max: f32, skip: impl Fn(usize) -> bool) -> Option<Hit> {
        self.rays.add_one();
        let walk = TraversalRay::new(origin.to_array(), dir.to_array(), 0.0, t_max);
        let (t, slot, b1, b2) = self.bvh.closest_hit(&walk, skip)?;
        Some(Hit { t, triangle: self.triangle_ids[slot], b1, b2 })
    }

    /// Any hit in (0, t_max) among the triangles that `skip` does not exclude.
    #[inline(always)]
    fn any(&self, origin: Vec3, dir: Vec3, t_max: f32, skip: impl Fn(usize) -> bool) -> bool {
        self.rays.add_one();
        let walk = TraversalRay::new(origin.to_array(), dir.to_array(), 0.0, t_max);
        self.bvh.any_hit(&walk, skip)
    }

    /// Closest hit with t in (0, t_max) of a ray that starts exactly at mesh vertex `v` and
    /// ignores the triangles with a corner at the vertex (within [`CORNER_ULPS`]).
    ///
    /// A ray from a point of a triangle's plane meets that plane only there (t = 0), so the
    /// triangles around the vertex can never occlude it: ignoring them is exact, and no offset
    /// is needed. An offset origin cannot be exact far from the world origin: at 10⁵ the f32 grid
    /// is 2⁻⁷, a contact vertex one grid step above the floor has no representable origin
    /// between itself and the floor, and a pushed origin passes the floor and lights the vertex
    /// fully. The corner test (not a list of the vertex's triangles) also covers the triangles
    /// of other vertices at the same place: seams of split meshes, whose duplicated positions
    /// may differ in the last bits.
    pub fn intersect_from_vertex(&self, v: usize, dir: Vec3, t_max: f32) -> Option<Hit> {
        self.closest(self.positions[v], dir, t_max, |id| self.is_own(v, id))
    }

    /// Any-hit of a ray from mesh vertex `v`, ignoring the triangles around it (see
    /// [`SceneAccel::intersect_from_vertex`]).
    pub fn occluded_from_vertex(&self, v: usize, dir: Vec3, t_max: f32) -> bool {
        self.any(self.positions[v], dir, t_max, |id| self.is_own(v, id))
    }

    /// For every ray `(dir, t_max)` of `rays` leaving `start`, whether it is occluded: `out[i]`
    /// is exactly [`SceneAccel::occluded`] (or [`SceneAccel::occluded_from_vertex`]) of ray i.
    /// Rows whose rays share an origin (a point and its texels, a receiver and its gathers) ask
    /// here, and are traced as [`BatchTraversal::Auto`] chooses.
    pub fn occluded_batch(&self, start: RayStart, rays: &[(Vec3, f32)], out: &mut [bool]) {
        self.occluded_batch_with(BatchTraversal::Auto, start, rays, out);
    }

    /// [`SceneAccel::occluded_batch`] with the traversal chosen by the caller (benchmarks and
    /// tests; the answers are the same whichever is chosen).
    pub fn occluded_batch_with(
        &self,
        traversal: BatchTraversal,
        start: RayStart,
        rays: &[(Vec3, f32)],
        out: &mut [bool],
    ) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        let packets = match traversal {
            BatchTraversal::Auto => self.triangle_count >= PACKET_MIN_TRIANGLES && rays.len() >= PACKET_MIN_RAYS,
            BatchTraversal::Packets => true,
            BatchTraversal::PerRay => false,
        };
        if !packets {
            for (answer, &(dir, t_max)) in out.iter_mut().zip(rays) {
                *answer = match start {
                    RayStart::Point(origin) => self.occluded(origin, dir, t_max),
                    RayStart::Vertex(v) => self.occluded_from_vertex(v, dir, t_max),
                };
            }
            return;
        }
        self.rays.add(rays.len() as u64);
        let mut order = Vec::new();
        match start {
            RayStart::Point(origin) => self.bvh.any_hit_row(origin.to_array(), rays, out, &mut order, |_| false),
            RayStart::Vertex(v) => {
                self.bvh.any_hit_row(self.positions[v].to_array(), rays, out, &mut order, |id| self.is_own(v, id))
            }
        }
    }

    /// Whether triangle `id` (tree order) has a corner at vertex `v` ([`CornerTest`]).
    #[inline(always)]
    fn is_own(&self, v: usize, id: usize) -> bool {
        let corner = CornerTest { point: self.positions[v].into(), tolerance: self.corner_tolerance[v] };
        corner.may_be_corner_of(&self.bvh.triangle(id))
            && self.corners[id].iter().any(|&w| corner.is(self.positions[w as usize]))
    }

    /// Interpolated attributes at a hit.
    pub fn surface_point(&self, scene: &Scene, hit: &Hit) -> SurfacePoint {
        let tri = scene.triangles[hit.triangle as usize];
        let [p0, p1, p2] = tri.map(|v| scene.positions[v as usize]);
        let [n0, n1, n2] = tri.map(|v| scene.normals[v as usize]);
        let [a0, a1, a2] = tri.map(|v| scene.albedo[v as usize]);
        let weights = [1.0 - hit.b1 - hit.b2, hit.b1, hit.b2];
        let [w0, w1, w2] = weights;
        let (e1, e2) = (p1 - p0, p2 - p0);
        let position = interpolate(p0, e1, e2, hit.b1, hit.b2);
        let position_error = interpolation_error(position, e1, e2, hit.b1, hit.b2);
        let geometric_normal = e1.cross(e2).normalize();
        let shading = w0 * n0 + w1 * n1 + w2 * n2;
        let shading_normal = shading.try_normalize().unwrap_or(geometric_normal);
        let albedo = [0, 1, 2].map(|k| w0 * a0[k] + w1 * a1[k] + w2 * a2[k]);
        SurfacePoint {
            position,
            position_error,
            geometric_normal,
            shading_normal,
            albedo,
            triangle: hit.triangle,
            weights,
        }
    }

    /// Occlusion queries of about `rays` rays that all start at `origin` (a receiver and every
    /// gather, a point and every texel of its row). Where the scene is small next to the rays,
    /// its triangles are cast once onto a direction cube around the origin (a light buffer,
    /// Haines & Greenberg 1986, centred on the receiver: hemicube-style, Cohen & Greenberg 1985)
    /// and each ray tests only the triangles of its cell; otherwise every ray walks the BVH.
    /// Either way a ray's answer is [`SceneAccel::occluded`]'s (the same triangle test, on a
    /// conservative candidate list; `tests/shared_origin.rs` compares them ray by ray).
    pub fn shared_origin(&self, origin: Vec3, rays: usize) -> SharedOrigin<'_> {
        let triangles = self.triangle_count;
        if triangles == 0 || triangles.saturating_mul(BUFFER_RAYS_PER_TRIANGLE) > rays {
            return SharedOrigin { accel: self, origin, buffer: None };
        }
        let occluders =
            self.occluders.get_or_init(|| Occluders::from_corners(&self.scene_order_triangles(), &self.positions));
        // About BUFFER_RAYS_PER_CELL rays per cell of the 6 R² cells.
        let resolution = ((rays / (6 * BUFFER_RAYS_PER_CELL)) as f64).sqrt().clamp(2.0, 64.0) as usize;
        SharedOrigin { accel: self, origin, buffer: Some(LightBuffer::build(occluders, origin, resolution)) }
    }

    /// The triangles' corners in `Scene::triangles` order, from the tree's copy.
    fn scene_order_triangles(&self) -> Vec<[Vec3; 3]> {
        let mut corners = vec![[Vec3::ZERO; 3]; self.triangle_count];
        for (k, &id) in self.triangle_ids.iter().enumerate() {
            if let Some(c) = corners.get_mut(id as usize) {
                *c = self.corners[k].map(|v| self.positions[v as usize]);
            }
        }
        corners
    }

    /// Number of rays cast so far by this accel (all threads), for rays/s statistics.
    pub fn rays_cast(&self) -> u64 {
        self.rays.total()
    }
}

/// obvhs' medium build with PLOC's full search distance at every level: its default keeps
/// distance 1 for the top three levels (`search_depth_threshold: 3`), which on the tessellated
/// Cornell box builds a tree whose DTIT segments trace at 1.7 M rays/CPU-s against 6.1 M with
/// the full search (`bench_rays --set gathers`), at no measurable cost in build time; the
/// bunny's rays are unchanged (11 M).
const BUILD_PARAMS: BvhBuildParams = BvhBuildParams { search_depth_threshold: 0, ..BvhBuildParams::medium_build() };

/// obvhs' BVH2 over `tris` with [`BUILD_PARAMS`] (parallel on the current rayon pool).
fn build_bvh2(tris: &[Triangle]) -> obvhs::bvh2::Bvh2 {
    obvhs::bvh2::builder::build_bvh2_from_tris(tris, BUILD_PARAMS, &mut Duration::default())
}

/// Shared-origin queries use a light buffer only when the row has at least this many rays
/// per scene triangle (its build rasterises every triangle; a BVH walk costs a few dozen box
/// tests per ray).
const BUFFER_RAYS_PER_TRIANGLE: usize = 64;
/// Rays per light-buffer cell a shared-origin buffer is sized for.
const BUFFER_RAYS_PER_CELL: usize = 4;

/// How [`SceneAccel::occluded_batch_with`] traces a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BatchTraversal {
    /// Packets for rows of at least [`PACKET_MIN_RAYS`] rays on scenes of at least
    /// [`PACKET_MIN_TRIANGLES`] triangles, else ray by ray.
    Auto,
    /// The row sorted by direction and walked in packets of 16 rays through the tree, each node
    /// loaded once per packet (`bvh4::packet`; `tests/packet.rs` compares them ray by ray).
    Packets,
    /// Every ray its own walk ([`SceneAccel::occluded`]).
    PerRay,
}

/// Scenes from this many triangles trace their rows in packets. Measured with
/// `bench/rays/threshold.sh` (relume-packet against relume-bvh4, thread CPU time side by side in
/// one run, one thread, a 2-core Xeon loaded by another job; two runs) on pixel × cube:32 texel
/// rows (48², about 3000 rays a row) over fields of bunnies (`examples/large_scene`): packets
/// trace 0.69–0.87× the per-ray rate at 33 k triangles, 0.79–1.04× at 55 k, 0.94–1.06× at
/// 85 k, 1.01–1.13× at 121 k, 1.06–1.22× at 430 k and 1.07–1.16× at 1.66 M (`bench-rays`).
/// They pay once the tree (~65 bytes per triangle) is a few times a core's 2 MiB of L2; the
/// crossover lies between 33 k and 121 k, within the noise at the sizes between. On the
/// 10⁴-triangle bunny and Cornell box they lose at every row length measured.
pub const PACKET_MIN_TRIANGLES: usize = 100_000;

/// Rows shorter than this are traced ray by ray at any scene size: short rows cut into few,
/// scattered packets. In the same runs, vertex rows of 256 rays traced in packets at 0.85–1.13×
/// the per-ray rate at 121 k triangles and 0.81–0.98× at 430 k, gather rows of about 500 rays at
/// 0.97–0.98× and 0.83–0.92× (and 0.99× for 240 on the 1.66 M scene): 0.92× on average, against
/// the 1.01–1.22× of the texel rows' 3000. No length in between was measured.
pub const PACKET_MIN_RAYS: usize = 1024;

/// Where the rays of [`SceneAccel::occluded_batch`] start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayStart {
    /// An origin already offset off its surface ([`SurfacePoint::ray_origin`]).
    Point(Vec3),
    /// Mesh vertex `v` itself, the triangles around it ignored
    /// ([`SceneAccel::occluded_from_vertex`]).
    Vertex(usize),
}

/// Rays from one origin ([`SceneAccel::shared_origin`]).
pub struct SharedOrigin<'a> {
    accel: &'a SceneAccel,
    origin: Vec3,
    buffer: Option<LightBuffer<'a>>,
}

impl SharedOrigin<'_> {
    /// The origin every ray starts at.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// [`SceneAccel::occluded`]`(origin, dir, t_max)`.
    #[inline]
    pub fn occluded(&self, dir: Vec3, t_max: f32) -> bool {
        match &self.buffer {
            Some(buffer) => {
                self.accel.rays.add_one();
                buffer.occluded_from_centre(dir, t_max)
            }
            None => self.accel.occluded(self.origin, dir, t_max),
        }
    }

    /// [`SharedOrigin::occluded`] of every ray `(dir, t_max)` of `rays`, into `out`.
    pub fn occluded_batch(&self, rays: &[(Vec3, f32)], out: &mut [bool]) {
        self.occluded_batch_with(BatchTraversal::Auto, rays, out);
    }

    /// [`SharedOrigin::occluded_batch`], the tree's traversal chosen by the caller (a light
    /// buffer, where there is one, answers every ray).
    pub fn occluded_batch_with(&self, traversal: BatchTraversal, rays: &[(Vec3, f32)], out: &mut [bool]) {
        match &self.buffer {
            Some(_) => {
                assert_eq!(rays.len(), out.len(), "one answer per ray");
                for (answer, &(dir, t_max)) in out.iter_mut().zip(rays) {
                    *answer = self.occluded(dir, t_max);
                }
            }
            None => self.accel.occluded_batch_with(traversal, RayStart::Point(self.origin), rays, out),
        }
    }

    /// Whether the rays go through a light buffer (for statistics and tests).
    pub fn uses_buffer(&self) -> bool {
        self.buffer.is_some()
    }
}

/// The scene's triangles as obvhs builds its trees from them, in `Scene::triangles` order (for
/// [`SceneAccel::build`], and for benchmarks of obvhs' own trees over the same input).
pub fn scene_triangles(scene: &Scene) -> Vec<Triangle> {
    scene
        .triangles
        .par_iter()
        .map(|t| {
            let [v0, v1, v2] = t.map(|v| Vec3A::from(scene.positions[v as usize]));
            Triangle { v0, v1, v2 }
        })
        .collect()
}

/// How far (per component) a triangle's corner may be from a vertex and still count as the
/// vertex, making the triangle one of the vertex's own: seams and poles of generated or split
/// meshes round their duplicated positions apart by a few ulps of the object's coordinates
/// (sin π ≠ 0 in f32), while a distinct neighbour is a fraction of an edge away. So the
/// tolerance is [`CORNER_ULPS`] ulps of the vertex's largest coordinate, but never more than
/// 10⁻³ of its shortest edge: far from the world origin (10⁵, where an ulp is 2⁻⁷) only exact
/// duplicates count, as the rounding there puts duplicates on the same grid point.
fn corner_tolerances(scene: &Scene) -> Vec<f32> {
    let mut shortest = vec![f32::INFINITY; scene.positions.len()];
    for tri in &scene.triangles {
        let [a, b, c] = tri.map(|i| scene.positions[i as usize]);
        for (v, len) in tri.iter().zip([
            (b - a).length().min((c - a).length()),
            (b - a).length().min((c - b).length()),
            (c - a).length().min((c - b).length()),
        ]) {
            if len > 0.0 {
                shortest[*v as usize] = shortest[*v as usize].min(len);
            }
        }
    }
    scene
        .positions
        .iter()
        .zip(shortest)
        .map(|(p, edge)| {
            let ulps = CORNER_ULPS * f32::EPSILON * p.abs().max_element();
            if edge.is_finite() {
                ulps.min(1e-3 * edge)
            } else {
                0.0
            }
        })
        .collect()
}

/// Ulps of a vertex's largest coordinate within which a corner is the vertex ([`corner_tolerances`]).
pub const CORNER_ULPS: f32 = 4.0;

/// Whether a triangle's corner is a given vertex (see [`SceneAccel::intersect_from_vertex`]).
struct CornerTest {
    point: Vec3A,
    tolerance: f32,
}

impl CornerTest {
    /// A filter before [`CornerTest::is`] on the triangle data the hit test has just read: the
    /// corners rebuilt from obvhs' edge layout (v₁ = v₀ − e₁, v₂ = v₀ + e₂, each within an ulp of
    /// the triangle's largest coordinate, hence the margin). A real occluder fails it at once, so
    /// only the vertex's own triangles pay for the exact test's loads of indices and positions.
    #[inline]
    fn may_be_corner_of(&self, tri: &RtTriangle) -> bool {
        let magnitude = tri.v0.abs().max_element() + tri.e1.abs().max_element() + tri.e2.abs().max_element();
        let margin = self.tolerance + 2.0 * f32::EPSILON * magnitude;
        [tri.v0, tri.v0 - tri.e1, tri.v0 + tri.e2].iter().any(|c| (*c - self.point).abs().max_element() <= margin)
    }

    /// Whether `corner` is the point (tested only for hits: its cost is per hit, not per
    /// triangle test).
    #[inline]
    fn is(&self, corner: Vec3) -> bool {
        (Vec3A::from(corner) - self.point).abs().max_element() <= self.tolerance
    }
}

// ---------------------------------------------------------------------------------------------
// Robust ray origins
// ---------------------------------------------------------------------------------------------

/// γₙ = nε / (1 − nε), ε = 2⁻²⁴ (pbrt-v4 §6.8.1): the bound on the relative error of n
/// chained f32 operations.
fn gamma(n: i32) -> f32 {
    let eps = f32::EPSILON * 0.5;
    n as f32 * eps / (1.0 - n as f32 * eps)
}

/// `p + offset` or `p − offset`, whichever lies on the side of `offset` that `dir` points to,
/// then rounded one ulp further away from `p` in each moved component so the rounding of the
/// sum cannot pull it back (pbrt-v4 §6.8.6).
fn push_along(p: Vec3, offset: Vec3, dir: Vec3) -> Vec3 {
    let offset = if offset.dot(dir) < 0.0 { -offset } else { offset };
    let po = p + offset;
    let away = |x: f32, d: f32| {
        if d > 0.0 {
            x.next_up()
        } else if d < 0.0 {
            x.next_down()
        } else {
            x
        }
    };
    Vec3::new(away(po.x, offset.x), away(po.y, offset.y), away(po.z, offset.z))
}

/// pbrt-v4 `OffsetRayOrigin`: p moved along ±ng by d = |ng| · error, the distance along ng
/// that the error box around p can reach.
fn offset_by_error(p: Vec3, error: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    let d = ng.abs().dot(error);
    push_along(p, d * ng, dir)
}

/// A ray origin for leaving a surface point `p` (geometric normal `ng`) in direction `dir`:
/// `p` pushed to the side of `ng` that `dir` points to by a conservative bound on the
/// floating-point error of `p` (scale-relative), so no self-intersection at any scale.
///
/// The bound is γ₇·|p| per component, which covers a point interpolated from vertices no larger
/// than |p|. For hit points prefer [`SurfacePoint::ray_origin`], whose bound comes from the
/// triangle's vertices (it also holds for a point near the origin on a large triangle).
pub fn offset_ray_origin(p: Vec3, ng: Vec3, dir: Vec3) -> Vec3 {
    offset_by_error(p, gamma(7) * p.abs(), ng, dir)
}

/// Origin for rays leaving mesh vertex `v` of `scene` in direction `dir`: the vertex moved along
/// its normal, to the side `dir` points to, by the least offset [`vertex_origin`] verifies.
///
/// This scans every triangle for the vertex's neighbours (O(triangles)); loops over vertices
/// use [`VertexOrigins`], which has the origins precomputed.
pub fn vertex_ray_origin(scene: &Scene, v: usize, dir: Vec3) -> Vec3 {
    let adjacent: Vec<[Vec3; 3]> = scene
        .triangles
        .iter()
        .filter(|t| t.contains(&(v as u32)))
        .map(|t| t.map(|i| scene.positions[i as usize]))
        .collect();
    let n = scene.normals[v];
    let side = if n.dot(dir) < 0.0 { -n } else { n };
    vertex_origin(scene.positions[v], side, &adjacent)
}

/// A point p interpolated on the triangle (p₀, p₀ + e₁, p₀ + e₂) at barycentrics (b₁, b₂), as
/// p₀ + (b₁e₁ + b₂e₂): the products and their sum have the size of the triangle, and only the
/// last addition has the magnitude of p₀. (pbrt-v4 §6.8.5 sums b₀p₀ + b₁p₁ + b₂p₂, whose error
/// γ₇ Σ|bᵢpᵢ| grows with the distance from the origin: about 6 ulps of the coordinates, where
/// this form keeps one half ulp plus an error relative to the triangle.)
#[inline]
fn interpolate(p0: Vec3, e1: Vec3, e2: Vec3, b1: f32, b2: f32) -> Vec3 {
    p0 + (b1 * e1 + b2 * e2)
}

/// Per-component bound on the error of [`interpolate`] against the exact point of the same
/// barycentrics on the exact triangle, plus the margin a ray test against that triangle needs.
///
/// - The edges eᵢ = pᵢ − p₀ are rounded once each (relative ε of the edge, exact where
///   Sterbenz' lemma applies), the products bᵢeᵢ and their sum add γ₂, so the local sum is off by
///   at most γ₃(|b₁e₁| + |b₂e₂|); the final addition adds ε|p| (pbrt-v4 §6.8.1, γₙ = nε/(1 − nε)).
/// - A ray from the offset origin tests the same triangle with Möller–Trumbore, whose plane
///   distance ng·(v₀ − o) is rounded by about γ₆ |v₀ − o| (all its terms have the size of the
///   triangle, again by the exactness of the differences): γ₈ times the triangle's longest edge
///   keeps the origin out of that band, at any translation.
fn interpolation_error(p: Vec3, e1: Vec3, e2: Vec3, b1: f32, b2: f32) -> Vec3 {
    let longest = e1.length().max(e2.length()).max((e2 - e1).length());
    gamma(1) * p.abs() + gamma(3) * ((b1 * e1).abs() + (b2 * e2).abs()) + Vec3::splat(gamma(8) * longest)
}

/// Per vertex of a scene, the ordinary ray origins of [`vertex_ray_origin`], for ray sets that
/// other tracers must trace from an ordinary origin (the benchmarks against Embree). relume's
/// own vertex rows start at the vertex itself ([`SceneAccel::occluded_from_vertex`]), so the
/// table is built only where asked for, not with every [`SceneAccel`].
pub struct VertexOrigins {
    /// Per vertex: the origins on the side of its normal and on the opposite side.
    origins: Vec<[Vec3; 2]>,
    normals: Vec<Vec3>,
}

impl VertexOrigins {
    /// Every vertex's origins (in parallel on the current rayon pool).
    pub fn new(scene: &Scene) -> VertexOrigins {
        VertexOrigins {
            origins: all_vertex_origins(scene, &VertexTriangles::new(scene)),
            normals: scene.normals.clone(),
        }
    }

    /// [`vertex_ray_origin`] of vertex `v` and direction `dir`, from the table.
    pub fn ray_origin(&self, v: usize, dir: Vec3) -> Vec3 {
        self.origins[v][usize::from(self.normals[v].dot(dir) < 0.0)]
    }
}

/// Per vertex: [`vertex_origin`] on the side of the vertex normal and on the other side, in
/// parallel (each vertex's from its own triangles, listed in `adjacency` in triangle order).
fn all_vertex_origins(scene: &Scene, adjacency: &VertexTriangles) -> Vec<[Vec3; 2]> {
    (0..scene.positions.len())
        .into_par_iter()
        .map_init(Vec::new, |corners, v| {
            corners.clear();
            corners.extend(
                adjacency.of(v).iter().map(|&t| scene.triangles[t as usize].map(|i| scene.positions[i as usize])),
            );
            let (p, n) = (scene.positions[v], scene.normals[v]);
            [vertex_origin(p, n, corners), vertex_origin(p, -n, corners)]
        })
        .collect()
}

/// The first of the offsets δ₀·2ᵏ along the unit `side` whose rounded origin o = f32(p + δ·side)
/// passes the check below, for rays leaving the vertex p (a corner of each of the `adjacent`
/// triangles) into the hemisphere of `side`.
///
/// Why a checked offset rather than a formula: the vertex lies *on* its adjacent triangles, so
/// an origin at p hits them at t ≈ 0 with either sign. The vertex itself is exact (an f32 of the
/// scene), and every term of the Möller–Trumbore test against an adjacent triangle has the size
/// of that triangle (the differences v₀ − o and the edges are rounded relative to their own size,
/// not to |p|), so the offset needed depends on the mesh, not on where it stands. But the origin
/// must be an f32: far from the world origin one ulp of p can exceed any such offset, and the
/// rounded origin then moves by whole ulps, not along `side`. So each candidate is rounded and
/// checked exactly (in f64, on the f32 values the ray test sees), and the offset doubles until:
/// o lies on the `side` of p, and on the same side of every adjacent triangle's plane as
/// `side` points to, by at least γ₈·(longest adjacent edge + |o − p|)/sin α of that triangle
/// (α its smallest-sine corner: the bound on the rounding of its plane distance relative to its
/// unit normal). Near the world origin the first candidates pass; at 1e5 the origin ends a few
/// ulps off, not the γ₈|p| (≈ 6 ulps) of a bound on p's magnitude, which lit contact vertices.
///
/// δ₀ = 10⁻⁴ · (shortest adjacent edge) + γ₈ · (longest adjacent edge): the relative term keeps
/// a margin where an adjacent face is almost parallel to the ray, far below any feature of the
/// mesh (it cannot leak light through thin parts or contacts), and scales with the mesh.
fn vertex_origin(p: Vec3, side: Vec3, adjacent: &[[Vec3; 3]]) -> Vec3 {
    let mut edges = EdgeRange::default();
    for &tri in adjacent {
        edges.add_triangle(tri);
    }
    let (pd, sd) = (p.as_dvec3(), side.as_dvec3());
    let mut delta = if edges.shortest.is_finite() {
        1e-4 * f64::from(edges.shortest) + f64::from(gamma(8)) * f64::from(edges.longest)
    } else {
        0.0
    };
    // A vertex of no triangle (or of zero-length edges): one ulp of p is the least offset.
    if delta <= 0.0 || !delta.is_finite() {
        delta = f64::from(p.abs().max_element().max(f32::MIN_POSITIVE)) * f64::from(f32::EPSILON);
    }
    let mut origin = p;
    for _ in 0..MAX_DOUBLINGS {
        origin = (pd + delta * sd).as_vec3();
        if origin_clears(pd, sd, origin.as_dvec3(), adjacent, f64::from(edges.longest)) {
            return origin;
        }
        delta *= 2.0;
    }
    // Only a degenerate neighbourhood gets here (a NaN normal, say): the last candidate.
    origin
}

/// Doublings tried by [`vertex_origin`]: from 10⁻⁴ of an edge to far beyond any f32 ulp.
const MAX_DOUBLINGS: usize = 64;

/// The check of [`vertex_origin`] for the candidate origin `o` (all f32 values, in f64).
fn origin_clears(p: DVec3, side: DVec3, o: DVec3, adjacent: &[[Vec3; 3]], longest: f64) -> bool {
    let moved = o - p;
    if side.dot(moved) <= 0.0 {
        return false;
    }
    let reach = longest + moved.length();
    let g = f64::from(gamma(8));
    adjacent.iter().all(|tri| {
        let [a, b, c] = tri.map(Vec3::as_dvec3);
        let (e1, e2) = (b - a, c - a);
        let ng = e1.cross(e2);
        let area2 = ng.length();
        if area2 == 0.0 || !area2.is_finite() {
            return true; // a degenerate triangle is never hit (Möller–Trumbore's det is 0)
        }
        let unit = ng / area2;
        // 1/sin of the smallest-sine corner: the condition of the computed normal.
        let longest_product =
            (e1.length() * e2.length()).max(e1.length() * (c - b).length()).max(e2.length() * (c - b).length());
        let margin = g * reach * longest_product / area2;
        let facing = unit.dot(side);
        let height = unit.dot(moved);
        if facing > 0.0 {
            height >= margin
        } else if facing < 0.0 {
            height <= -margin
        } else {
            height.abs() >= margin
        }
    })
}

/// Shortest and longest edge of the triangles around a vertex.
#[derive(Clone, Copy, Debug)]
struct EdgeRange {
    shortest: f32,
    longest: f32,
}

impl Default for EdgeRange {
    fn default() -> Self {
        EdgeRange { shortest: f32::INFINITY, longest: 0.0 }
    }
}

impl EdgeRange {
    fn add_triangle(&mut self, [a, b, c]: [Vec3; 3]) {
        for e in [b - a, c - b, a - c] {
            let len = e.length();
            self.shortest = self.shortest.min(len);
            self.longest = self.longest.max(len);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Ray statistics
// ---------------------------------------------------------------------------------------------

/// Rays counted per thread in cache-line-padded slots (relaxed atomics): each thread writes
/// only its own slot, so counting costs an uncontended increment, not a shared cache line.
struct RayCounter {
    slots: Box<[PaddedCounter]>,
}

#[repr(align(128))]
#[derive(Default)]
struct PaddedCounter(AtomicU64);

const COUNTER_SLOTS: usize = 64;

impl Default for RayCounter {
    fn default() -> Self {
        RayCounter { slots: (0..COUNTER_SLOTS).map(|_| PaddedCounter::default()).collect() }
    }
}

impl RayCounter {
    #[inline(always)]
    fn add_one(&self) {
        self.slots[thread_slot()].0.fetch_add(1, Ordering::Relaxed);
    }
    #[inline(always)]
    fn add(&self, rays: u64) {
        self.slots[thread_slot()].0.fetch_add(rays, Ordering::Relaxed);
    }
    fn total(&self) -> u64 {
        self.slots.iter().map(|s| s.0.load(Ordering::Relaxed)).sum()
    }
}

/// A small per-thread number (threads numbered in the order they first trace, modulo the
/// slot count; threads sharing a slot still count exactly, the slot is only contended).
fn thread_slot() -> usize {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    thread_local! {
        static SLOT: usize = NEXT.fetch_add(1, Ordering::Relaxed) % COUNTER_SLOTS;
    }
    SLOT.with(|s| *s)
}

// Declared last: tests/architecture.rs reads a file's module edges up to its first
// `#[cfg(test)]`.
#[cfg(test)]
mod build_tests;
