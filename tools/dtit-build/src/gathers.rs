//! Gather samples: N points spread area-uniformly over every surface, laid out on a √N × √N
//! square so that a 2-D Haar transform over the gather index compresses transfer rows.
//!
//! ## Placement
//! Stratified in area: the triangles' areas are laid end to end on [0, A) (A the total area,
//! in the scene's triangle order or chained into touching runs, [`crate::strata`]) and
//! gather k takes the point at (k + ξ)/N · A of that line, uniformly within its triangle
//! (pbrt-v4 `SampleUniformTriangle`). Every gather stands for the same area A/N: its
//! *stratum*, the stretch [k/N · A, (k+1)/N · A) of that line. A triangle t overlapping it by a
//! length a holds the gather with probability a/(A/N), uniformly over the whole triangle, so
//! the gather's position is distributed as Σ_t (a_t/area_t) · uniform(t): its [`PatchPiece`]s.
//! [`crate::kernel`] integrates near pairs over exactly that distribution.
//!
//! ## Order (Hašan, Pellacini & Bala 2006, §4: "we organise the gather samples into a
//! hierarchy ... and map it onto a 2-D domain so that 2-D Haar wavelets apply")
//! A balanced 2-way k-d tree over 6-D keys (position, normal · w), w = ¼ of the scene's
//! bounding diagonal (so a 90° crease separates samples as much as ~0.35 diagonals of
//! distance and a corner's two walls fall into different subtrees early): each node splits its
//! samples at the median of its widest key axis into two equal halves. N = 4ᴸ, so 2L levels
//! leave single samples. The depth-first leaf position m (a 2L-bit number, the first split in
//! the top bit) is read as a Morton code: its odd bits give the square's row, its even bits
//! its column, so every pair of consecutive tree levels is one quadtree level and each 2 × 2
//! block of the square at every scale is one k-d subtree. The non-standard Haar transform of
//! [`formats::haar`] then averages and differences exactly the tree's nodes, coarsest last:
//! a transfer row that is smooth over the surfaces is sparse in it.
//!
//! Gather index g = row · √N + column (row-major on the square, the texel order of
//! [`formats::haar::forward_face`]).

use crate::error::{DtitError, Result};
use crate::strata::{self, area_line, StrataOrder};
use formats::scene::Scene;
use glam::DVec3;
use models::dtit::{StoredGathers, SurfaceLocation};
use trace::sampling::Rng;
use trace::{Hit, SceneAccel, SurfacePoint};

/// Offset mixed into the seed for gather placement, so gather and view streams differ.
const GATHER_STREAM: u64 = 0x6761_7468_6572; // "gather"
/// Offset mixed into the seed for the footprint points ([`Gathers::footprint`]), a stream per
/// stratum apart from the placement's, so the gathers are the same with and without them.
const FOOTPRINT_STREAM: u64 = 0x666f_6f74_7072_696e; // "footprin"
/// How far, in units of √(A/N) (the side of a gather's patch), both ends of the segment
/// between a gather and a footprint point are lifted off their surfaces: a segment between
/// two points of one plane offset only by the rounding bound grazes that plane and reports
/// about one point in ten hidden; at a hundredth of the patch's side it clears the plane and
/// still passes under nothing thinner than that (a block's wall standing on the floor stops it).
const FOOTPRINT_LIFT: f64 = 0.01;
/// The segment stops this fraction short of the footprint point (as [`crate::kernel`]'s).
const FOOTPRINT_SHADOW_EPSILON: f32 = 1e-4;

/// Where a gather's footprint points lie ([`Gathers::footprint`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FootprintRegion {
    /// The whole stratum, stratified: the gathers' total flux is held tightly.
    Stratum,
    /// The part of the gather's run of its stratum that the gather point sees.
    #[default]
    Seen,
}

impl FootprintRegion {
    /// The name the CLI and the sidecar use.
    pub fn name(self) -> &'static str {
        match self {
            FootprintRegion::Stratum => "stratum",
            FootprintRegion::Seen => "seen",
        }
    }
}

/// The gather samples of a model, in gather-index order (row-major on the square).
#[derive(Clone, Debug)]
pub struct Gathers {
    /// Side of the square: N = side².
    pub side: usize,
    pub locations: Vec<SurfaceLocation>,
    /// The surface points at `locations` (of the scene the gathers were placed on).
    pub points: Vec<SurfacePoint>,
    /// Area each gather stands for (total surface area / N).
    pub area: f64,
    /// Gather g's stratum is `pieces[patch_start[g]..patch_start[g + 1]]` (N + 1 entries).
    pub patch_start: Vec<u32>,
    pub pieces: Vec<PatchPiece>,
    /// Per stratum, a sphere holding every piece's bounding sphere ([`Gathers::patch_bound`]).
    pub patch_bounds: Vec<(DVec3, f64)>,
    /// Gather g's stratum number k (its stretch [k/N · A, (k+1)/N · A) of the area line).
    pub strata: Vec<usize>,
    /// The triangles' cumulative areas in line order: the area line.
    pub cumulative: Vec<f64>,
    /// The triangle at each position of the area line ([`crate::strata::area_line`]).
    pub line: Vec<u32>,
    /// Each triangle's position on the area line (the inverse of `line`).
    pub line_position: Vec<u32>,
}

/// One triangle's share of a gather's stratum (see the module docs): the stratum holds the
/// fraction `weight` ∈ (0, 1] of the triangle's area, spread uniformly over the triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchPiece {
    pub vertices: [DVec3; 3],
    /// Unit normal of the front face (counter-clockwise winding): the side it emits to.
    pub normal: DVec3,
    pub weight: f64,
    /// Bounding sphere of the triangle: its centroid and the farthest vertex's distance.
    pub centre: DVec3,
    pub radius: f64,
}

impl Gathers {
    pub fn len(&self) -> usize {
        self.locations.len()
    }
    pub fn is_empty(&self) -> bool {
        self.locations.is_empty()
    }

    /// The pieces of gather g's stratum.
    /// A sphere (centre, radius) holding every piece sphere of gather g's stratum: a point
    /// farther than `radius + r` from its centre is farther than `r` from every piece, so the
    /// near-field test of a stratum of thousands of pieces (a large scene, few gathers) is one
    /// distance for most receivers.
    pub fn patch_bound(&self, g: usize) -> (DVec3, f64) {
        self.patch_bounds[g]
    }

    pub fn patch(&self, g: usize) -> &[PatchPiece] {
        &self.pieces[self.patch_start[g] as usize..self.patch_start[g + 1] as usize]
    }

    /// `m` points of every gather's patch, gather-major (empty for `m` ≤ 1), where relighting
    /// averages its direct light; the patch is the gather's stratum or the part of its run it
    /// sees, by `region` ([`FootprintRegion`]). Streams are per stratum (deterministic per
    /// seed, the same for every gather order).
    pub fn footprint(
        &self,
        scene: &Scene,
        accel: &SceneAccel,
        m: usize,
        seed: u64,
        region: FootprintRegion,
    ) -> Vec<SurfaceLocation> {
        if m <= 1 {
            return Vec::new();
        }
        let points = match region {
            FootprintRegion::Stratum => self.stratum_footprint(m, seed),
            FootprintRegion::Seen => self.seen_footprint(scene, accel, m, seed),
        };
        debug_assert!(points.iter().all(|l| (l.triangle as usize) < scene.triangles.len()));
        points
    }

    /// [`FootprintRegion::Stratum`]: the stratum's stretch of the area line cut into m equal
    /// parts, point j at a uniform position in part j. On the triangle there, the position's
    /// fraction u of the triangle's own stretch is the first coordinate of pbrt-v4's
    /// `SampleUniformTriangle` (barycentrics (1 − √u, √u(1 − v), √u v), v uniform): a point of
    /// part j lies in the band of the triangle that part j's share of it maps to, and the bands
    /// of all parts of all strata tile every triangle exactly. So the mean of a function over
    /// a gather's m points is a stratified, unbiased estimate of its mean over the gather's
    /// share of the surface, and the sum over all gathers (times A/N) of the whole-surface
    /// integral: the gathers' total direct flux no longer depends on which side of a spot
    /// cone's or a shadow's edge each gather point fell.
    fn stratum_footprint(&self, m: usize, seed: u64) -> Vec<SurfaceLocation> {
        let (count, total) = (self.len(), self.cumulative[self.cumulative.len() - 1]);
        let mut points = Vec::with_capacity(count * m);
        for &k in &self.strata {
            let mut rng = Rng::for_stream(seed ^ FOOTPRINT_STREAM, k as u64);
            for j in 0..m {
                let target = (k as f64 + (j as f64 + rng.next_f64()) / m as f64) / count as f64 * total;
                points.push(band_point(&self.cumulative, &self.line, target, &mut rng));
            }
        }
        points
    }

    /// [`FootprintRegion::Seen`]: the gather's *run* — the stretch of its stratum on the
    /// triangles joined to the gather's own by an unbroken chain of touching neighbours along
    /// the area line ([`Gathers::run_stretch`]) — cut into m equal parts, point j in part j
    /// (in its triangle's band, as [`Gathers::stratum_footprint`]), kept when the segment
    /// between it and the gather point, both lifted [`FOOTPRINT_LIFT`] · √(A/N) off their
    /// surfaces, is unoccluded; a point the gather does not see is drawn again uniformly over
    /// the run (4m draws per gather in all, then the gather's own location). Kept and redrawn
    /// points are both uniform over the seen part, so their mean estimates its mean.
    ///
    /// Why: the transfer takes a gather's position and visibility from its point (the far
    /// field's point form, the near field's visibility ray), so the estimate of a receiver's
    /// light, V·B, must pair that visibility with the radiance of the same place. Averaged over
    /// the whole stratum, a stratum split across a row end (two cells on opposite sides of a
    /// quad, [`crate::strata`]) moves light between its cells, and floor under a block — dark,
    /// and seen by no receiver — darkens a gather beside the block that every receiver sees:
    /// E[V]·E[B] for E[V·B]. The run is a fixed partition of the stratum and the gather lands
    /// in each part with probability proportional to its area, so the gathers' total flux
    /// stays unbiased (the visibility classes are a partition up to points seen from only some
    /// of a class) — but it is no longer stratified across the parts: where a stratum
    /// straddles a block's foot, which side the gather falls on decides it, as for the gather
    /// point alone.
    fn seen_footprint(&self, scene: &Scene, accel: &SceneAccel, m: usize, seed: u64) -> Vec<SurfaceLocation> {
        let lift = (FOOTPRINT_LIFT * self.area.sqrt()) as f32;
        let lifted = |p: &SurfacePoint| p.ray_origin(p.geometric_normal) + p.geometric_normal * lift;
        let mut points = Vec::with_capacity(self.len() * m);
        for (g, &k) in self.strata.iter().enumerate() {
            let (lo, hi) = self.run_stretch(scene, g, k);
            let mut rng = Rng::for_stream(seed ^ FOOTPRINT_STREAM, k as u64);
            let from = lifted(&self.points[g]);
            let seen = |l: &SurfaceLocation| {
                let to = lifted(&accel.surface_point(scene, &Hit { t: 0.0, triangle: l.triangle, b1: l.b1, b2: l.b2 }));
                !accel.occluded(from, to - from, 1.0 - FOOTPRINT_SHADOW_EPSILON)
            };
            let mut redraws = 4 * m;
            for j in 0..m {
                let target = lo + (j as f64 + rng.next_f64()) / m as f64 * (hi - lo);
                let mut point = band_point(&self.cumulative, &self.line, target, &mut rng);
                while !seen(&point) {
                    if redraws == 0 {
                        point = self.locations[g];
                        break;
                    }
                    redraws -= 1;
                    let target = lo + rng.next_f64() * (hi - lo);
                    point = band_point(&self.cumulative, &self.line, target, &mut rng);
                }
                points.push(point);
            }
        }
        points
    }

    /// The stretch [lo, hi) of the area line of gather g's run in its stratum k: the stratum's
    /// part on the triangles reached from the gather's own through consecutive triangles that
    /// share a vertex position.
    pub fn run_stretch(&self, scene: &Scene, g: usize, k: usize) -> (f64, f64) {
        let (count, total) = (self.len(), self.cumulative[self.cumulative.len() - 1]);
        let (lo, hi) = (k as f64 / count as f64 * total, (k + 1) as f64 / count as f64 * total);
        let start = |position: usize| if position == 0 { 0.0 } else { self.cumulative[position - 1] };
        let touch = |a: usize, b: usize| strata::touch(scene, self.line[a] as usize, self.line[b] as usize);
        let own = self.line_position[self.locations[g].triangle as usize] as usize;
        let (mut first, mut last) = (own, own);
        while first > 0 && start(first) > lo && touch(first - 1, first) {
            first -= 1;
        }
        while last + 1 < self.cumulative.len() && start(last + 1) < hi && touch(last, last + 1) {
            last += 1;
        }
        (start(first).max(lo), self.cumulative[last].min(hi))
    }

    /// What a model stores of the gathers: locations, the points for inspection, the area.
    pub fn stored(&self) -> StoredGathers {
        StoredGathers {
            side: self.side,
            locations: self.locations.clone(),
            positions: self.points.iter().map(|p| p.position.to_array()).collect(),
            normals: self.points.iter().map(|p| p.shading_normal.to_array()).collect(),
            albedo: self.points.iter().map(|p| p.albedo).collect(),
            area: self.area,
        }
    }
}

/// The side √N of a gather square, or an error unless N is a power of four.
pub fn square_side(count: usize) -> Result<usize> {
    formats::schema::dtit::gather_square_side(count).ok_or(DtitError::GatherCount(count))
}

/// Places `count` gathers (a power of four) on the scene, the area line in scene order, and
/// orders them on the square. Deterministic for a given seed.
pub fn place(scene: &Scene, accel: &SceneAccel, count: usize, seed: u64) -> Result<Gathers> {
    place_on(scene, accel, count, seed, StrataOrder::SceneOrder)
}

/// [`place`] with the triangles laid along the area line in `order`.
pub fn place_on(scene: &Scene, accel: &SceneAccel, count: usize, seed: u64, order: StrataOrder) -> Result<Gathers> {
    let side = square_side(count)?;
    let line = area_line(scene, order);
    let mut line_position = vec![0u32; line.len()];
    for (position, &t) in line.iter().enumerate() {
        line_position[t as usize] = position as u32;
    }
    // Cumulative triangle areas in f64 (tens of thousands of small terms).
    let mut cumulative = Vec::with_capacity(scene.triangles.len());
    let mut total = 0.0f64;
    for &t in &line {
        let [a, b, c] = scene.triangles[t as usize].map(|v| scene.positions[v as usize].as_dvec3());
        total += 0.5 * (b - a).cross(c - a).length();
        cumulative.push(total);
    }
    let placed: Vec<SurfaceLocation> = (0..count)
        .map(|k| {
            let mut rng = Rng::for_stream(seed ^ GATHER_STREAM, k as u64);
            let target = (k as f64 + rng.next_f64()) / count as f64 * total;
            point_on_line(&cumulative, &line, target, &mut rng)
        })
        .collect();
    let points: Vec<SurfacePoint> = placed
        .iter()
        .map(|l| accel.surface_point(scene, &Hit { t: 0.0, triangle: l.triangle, b1: l.b1, b2: l.b2 }))
        .collect();

    let normal_weight = 0.25 * scene.extent();
    let keys: Vec<[f32; 6]> = points
        .iter()
        .map(|p| {
            let n = p.shading_normal * normal_weight;
            [p.position.x, p.position.y, p.position.z, n.x, n.y, n.z]
        })
        .collect();
    let mut tree_order: Vec<u32> = (0..count as u32).collect();
    kd_order(&mut tree_order, &keys);

    let mut locations = vec![placed[0]; count];
    let mut ordered_points = vec![points[0]; count];
    let mut stratum = vec![0; count];
    for (m, &sample) in tree_order.iter().enumerate() {
        let g = square_index(m, side);
        locations[g] = placed[sample as usize];
        ordered_points[g] = points[sample as usize];
        stratum[g] = sample as usize;
    }
    let mut patch_start = Vec::with_capacity(count + 1);
    let mut pieces = Vec::new();
    patch_start.push(0);
    for &k in &stratum {
        stratum_pieces(scene, &cumulative, &line, k, count, &mut pieces);
        patch_start.push(pieces.len() as u32);
    }
    let patch_bounds =
        (0..count).map(|g| bound(&pieces[patch_start[g] as usize..patch_start[g + 1] as usize])).collect();
    Ok(Gathers {
        side,
        locations,
        points: ordered_points,
        area: total / count as f64,
        patch_start,
        pieces,
        patch_bounds,
        strata: stratum,
        cumulative,
        line,
        line_position,
    })
}

/// The triangle at `target` on the area line of `cumulative` areas (`line` the triangle at
/// each position), and a point in its band at `target` (see [`Gathers::footprint`]): u = the
/// fraction of the triangle's stretch before `target`, barycentrics (1 − √u, √u(1 − v), √u v)
/// with v uniform.
fn band_point(cumulative: &[f64], line: &[u32], target: f64, rng: &mut Rng) -> SurfaceLocation {
    let position = cumulative.partition_point(|&c| c <= target).min(cumulative.len() - 1);
    let start = if position == 0 { 0.0 } else { cumulative[position - 1] };
    let area = cumulative[position] - start;
    let u = if area > 0.0 { ((target - start) / area).clamp(0.0, 1.0) } else { rng.next_f64() };
    let su = u.sqrt() as f32;
    let v = rng.next_f32();
    SurfaceLocation { triangle: line[position], b1: su * (1.0 - v), b2: su * v }
}

/// The triangle at `target` on the area line of `cumulative` areas (`line` the triangle at
/// each position), and a uniform point on it: barycentric weights (1 − √u₁, √u₁(1 − u₂), √u₁ u₂).
fn point_on_line(cumulative: &[f64], line: &[u32], target: f64, rng: &mut Rng) -> SurfaceLocation {
    let position = cumulative.partition_point(|&c| c <= target).min(cumulative.len() - 1);
    let su = rng.next_f32().sqrt();
    let u2 = rng.next_f32();
    SurfaceLocation { triangle: line[position], b1: su * (1.0 - u2), b2: su * u2 }
}

/// Appends the pieces of stratum k of `count`: every triangle overlapping [k/count · A,
/// (k+1)/count · A) on the line of `cumulative` areas (A its last entry).
fn stratum_pieces(
    scene: &Scene,
    cumulative: &[f64],
    line: &[u32],
    k: usize,
    count: usize,
    pieces: &mut Vec<PatchPiece>,
) {
    let total = cumulative[cumulative.len() - 1];
    let (lo, hi) = (k as f64 / count as f64 * total, (k + 1) as f64 / count as f64 * total);
    let first = cumulative.partition_point(|&c| c <= lo);
    for t in first..cumulative.len() {
        let start = if t == 0 { 0.0 } else { cumulative[t - 1] };
        if start >= hi {
            break;
        }
        let (area, overlap) = (cumulative[t] - start, cumulative[t].min(hi) - start.max(lo));
        if overlap <= 0.0 || area <= 0.0 {
            continue;
        }
        let vertices = scene.triangles[line[t] as usize].map(|v| scene.positions[v as usize].as_dvec3());
        let [a, b, c] = vertices;
        let centre = (a + b + c) / 3.0;
        let radius = vertices.iter().map(|v| v.distance(centre)).fold(0.0, f64::max);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        pieces.push(PatchPiece { vertices, normal, weight: (overlap / area).min(1.0), centre, radius });
    }
}

/// Sorts `samples` (a power-of-two count) into the depth-first leaf order of a balanced
/// median-split k-d tree over `keys` (widest axis first at every node).
fn kd_order(samples: &mut [u32], keys: &[[f32; 6]]) {
    if samples.len() <= 1 {
        return;
    }
    let mut lo = [f32::INFINITY; 6];
    let mut hi = [f32::NEG_INFINITY; 6];
    for &s in samples.iter() {
        for (d, &v) in keys[s as usize].iter().enumerate() {
            lo[d] = lo[d].min(v);
            hi[d] = hi[d].max(v);
        }
    }
    let axis = (0..6).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a))).unwrap_or(0);
    let half = samples.len() / 2;
    // Total order (key, then sample index): the split does not depend on the input order.
    samples.select_nth_unstable_by(half, |&a, &b| {
        keys[a as usize][axis].total_cmp(&keys[b as usize][axis]).then(a.cmp(&b))
    });
    let (left, right) = samples.split_at_mut(half);
    kd_order(left, keys);
    kd_order(right, keys);
}

/// Square index (row · side + column) of depth-first leaf m: its bits de-interleaved as a
/// Morton code (odd bits → row, even bits → column).
pub fn square_index(m: usize, side: usize) -> usize {
    let (mut row, mut col) = (0, 0);
    let bits = side.trailing_zeros();
    for level in 0..bits {
        col |= ((m >> (2 * level)) & 1) << level;
        row |= ((m >> (2 * level + 1)) & 1) << level;
    }
    row * side + col
}

/// The sphere about the pieces' mean centre through the farthest piece sphere, its radius
/// rounded up by a relative 10⁻⁹ so that rounding can only make it larger.
fn bound(pieces: &[PatchPiece]) -> (DVec3, f64) {
    if pieces.is_empty() {
        return (DVec3::ZERO, -f64::INFINITY);
    }
    let centre = pieces.iter().map(|p| p.centre).sum::<DVec3>() / pieces.len() as f64;
    let radius = pieces.iter().map(|p| centre.distance(p.centre) + p.radius).fold(0.0, f64::max);
    (centre, radius * (1.0 + 1e-9))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_powers_of_four_fill_a_square() {
        assert_eq!(square_side(1).unwrap(), 1);
        assert_eq!(square_side(4).unwrap(), 2);
        assert_eq!(square_side(16384).unwrap(), 128);
        for bad in [0, 2, 8, 32, 1000, 2048] {
            assert!(matches!(square_side(bad), Err(DtitError::GatherCount(n)) if n == bad));
        }
    }

    #[test]
    fn morton_layout_is_a_bijection_with_2x2_blocks_consecutive() {
        for side in [1usize, 2, 4, 8, 32] {
            let n = side * side;
            let mut seen = vec![false; n];
            for m in 0..n {
                let g = square_index(m, side);
                assert!(!seen[g], "side {side}: leaf {m} collides");
                seen[g] = true;
            }
            // Leaves 4q..4q+4 fill one 2×2 block, read row-major as a b / c d.
            for q in 0..n / 4 {
                let g: Vec<usize> = (0..4).map(|k| square_index(4 * q + k, side)).collect();
                assert_eq!(g[1], g[0] + 1);
                assert_eq!(g[2], g[0] + side);
                assert_eq!(g[3], g[0] + side + 1);
                assert_eq!((g[0] / side) % 2, 0);
                assert_eq!(g[0] % 2, 0);
            }
        }
    }
}
