//! The transport integral of one diffuse point, texel by texel (the hot loop).
//!
//! T_j = 1/π ∫ b_j(ω) V(ω) max(0, n·ω) dω, estimated per cube texel τ with S stratified,
//! jittered samples ω_k at face coordinates (s_k, t_k) and weights
//! w_k = ΔΩ_τ · J_k / Σ_k' J_k' (J = |d|⁻³, the gnomonic Jacobian; the weights sum to the exact
//! texel solid angle ΔΩ_τ, so a constant integrand is integrated exactly per texel):
//!
//! ```text
//!     cube:R   T_τ = Σ_k w_k V_k max(0, n·ω_k) / π
//!     sh:L     T_i = Σ_τ Σ_k w_k V_k max(0, n·ω_k) / π · Y_i(ω_k)
//! ```
//!
//! A texel is a rectangle on its face plane and the horizon n·ω = 0 a line on it, so the texel
//! lies wholly below the horizon iff all four corners do (n·d ≤ 0): such texels cost no ray
//! and no random number. Samples below the horizon inside a straddling texel keep their weight
//! (they are part of the texel's area) but cast no ray either.

use crate::strata::Strata;
use crate::texels::TexelTable;
use glam::Vec3;
use std::f64::consts::FRAC_1_PI;
use trace::sampling::Rng;
use trace::SceneAccel;

/// How a point's samples become matrix columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projection {
    /// One column per texel of the integration cube.
    Texels,
    /// Projected onto real SH of this order (L² columns), `formats::sh` index order.
    Sh { order: usize },
}

/// Ray and skip counts, summed over rows for the statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Visibility rays cast by the integral.
    pub transport_rays: u64,
    /// Camera rays cast (pixel rows), including continuations through back faces.
    pub camera_rays: u64,
    /// Texels wholly below a point's horizon (no ray, no random number).
    pub texels_below_horizon: u64,
    /// Samples not cast because they were below the horizon: S per skipped texel plus the
    /// individual samples below it inside straddling texels.
    pub samples_below_horizon: u64,
    /// Camera samples that escaped to the environment.
    pub escaped_camera_samples: u64,
    /// Back faces camera rays passed through (one-sided surfaces).
    pub back_faces_passed: u64,
    /// Camera samples dropped after passing through too many back faces.
    pub lost_camera_samples: u64,
    /// Points whose normal was not a finite non-zero vector (row left zero).
    pub degenerate_normals: u64,
}

impl std::ops::Add for Counts {
    type Output = Counts;
    fn add(self, o: Counts) -> Counts {
        Counts {
            transport_rays: self.transport_rays + o.transport_rays,
            camera_rays: self.camera_rays + o.camera_rays,
            texels_below_horizon: self.texels_below_horizon + o.texels_below_horizon,
            samples_below_horizon: self.samples_below_horizon + o.samples_below_horizon,
            escaped_camera_samples: self.escaped_camera_samples + o.escaped_camera_samples,
            back_faces_passed: self.back_faces_passed + o.back_faces_passed,
            lost_camera_samples: self.lost_camera_samples + o.lost_camera_samples,
            degenerate_normals: self.degenerate_normals + o.degenerate_normals,
        }
    }
}

/// Where the rays of a point leave from: the surface point pushed off to either side of its
/// (geometric) normal by a robust offset (pbrt-v4 §6.8.6). Both origins are computed once
/// per point, not per ray: the offset depends on the direction only through its side.
#[derive(Clone, Copy, Debug)]
pub struct RayOrigins {
    pub normal: Vec3,
    /// Origin for directions with normal·ω ≥ 0.
    pub front: Vec3,
    /// Origin for directions with normal·ω < 0.
    pub back: Vec3,
}

impl RayOrigins {
    /// The origins `origin(normal)` and `origin(−normal)` of a point-and-direction offset
    /// function such as `SurfacePoint::ray_origin`.
    pub fn new(normal: Vec3, origin: impl Fn(Vec3) -> Vec3) -> RayOrigins {
        RayOrigins { normal, front: origin(normal), back: origin(-normal) }
    }
    #[inline]
    fn for_direction(&self, dir: Vec3) -> Vec3 {
        if self.normal.dot(dir) >= 0.0 {
            self.front
        } else {
            self.back
        }
    }
}

/// A sample direction above the horizon waiting for its visibility ray, with its weight
/// J·cos (zeroed when occluded).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    dir: Vec3,
    weighted: f64,
}

/// A texel of the current face row: its index, its candidates `first..end` in the batch, and
/// the Jacobian sum of all its samples (those below the horizon included).
#[derive(Clone, Copy, Debug)]
struct PendingTexel {
    texel: usize,
    first: usize,
    end: usize,
    jacobian_sum: f64,
}

/// Per-thread buffers, allocated once per worker and reused for every row.
#[derive(Clone, Debug)]
pub struct Scratch {
    corner_dots: Vec<f32>,
    /// Samples of one face row of texels: generated first, then traced in one tight loop
    /// (the sampling arithmetic and the BVH traversal do not interleave), then accumulated.
    batch: Vec<Candidate>,
    pending: Vec<PendingTexel>,
    sh_sum: Vec<f64>,
    /// Values of the L² basis functions at one direction.
    pub sh_values: Vec<f64>,
}

impl Scratch {
    pub fn new(table: &TexelTable, projection: Projection, texel_samples: usize) -> Scratch {
        let r = table.resolution();
        let sh_len = match projection {
            Projection::Texels => 0,
            Projection::Sh { order } => order * order,
        };
        Scratch {
            corner_dots: vec![0.0; (r + 1) * (r + 1)],
            batch: Vec::with_capacity(r * texel_samples),
            pending: Vec::with_capacity(r),
            sh_sum: vec![0.0; sh_len],
            sh_values: vec![0.0; sh_len],
        }
    }
}

/// The transport integrator of a run: the texel tables, the sample pattern and the scene.
pub struct Integrator<'a> {
    pub accel: &'a SceneAccel,
    pub table: &'a TexelTable,
    pub strata: Strata,
    pub shadowed: bool,
    pub projection: Projection,
}

impl Integrator<'_> {
    /// Integrates the transport of a point with unit shading normal `normal`, whose rays leave
    /// from `origins`, and hands each non-zero column to `emit(column, value)` (each column at
    /// most once; columns not emitted are zero).
    pub fn point(
        &self,
        normal: Vec3,
        origins: &RayOrigins,
        rng: &mut Rng,
        scratch: &mut Scratch,
        counts: &mut Counts,
        mut emit: impl FnMut(usize, f64),
    ) {
        let r = self.table.resolution();
        let side = r + 1;
        let samples = self.strata.count();
        let texels_per_face = (r * r) as u64;
        if let Projection::Sh { .. } = self.projection {
            scratch.sh_sum.fill(0.0);
        }
        for face in 0..6 {
            let dots = &mut scratch.corner_dots[..side * side];
            for (dot, corner) in dots.iter_mut().zip(self.table.face_corners(face)) {
                *dot = normal.dot(*corner);
            }
            // The face is a rectangle too: wholly below iff its four corners are.
            if [0, r, r * side, side * side - 1].iter().all(|&c| dots[c] <= 0.0) {
                counts.texels_below_horizon += texels_per_face;
                counts.samples_below_horizon += texels_per_face * samples as u64;
                continue;
            }
            for row in 0..r {
                // 1. Sample every texel of the row that is not wholly below the horizon.
                scratch.batch.clear();
                scratch.pending.clear();
                for col in 0..r {
                    let c00 = row * side + col;
                    if dots[c00] <= 0.0 && dots[c00 + 1] <= 0.0 && dots[c00 + side] <= 0.0 && dots[c00 + side + 1] <= 0.0 {
                        counts.texels_below_horizon += 1;
                        counts.samples_below_horizon += samples as u64;
                        continue;
                    }
                    let first = scratch.batch.len();
                    let mut jacobian_sum = 0.0f64;
                    for k in 0..samples {
                        let (fs, ft) = self.strata.sample(k, rng);
                        let (dir, jacobian) = self.table.sample(face, row, col, fs, ft);
                        jacobian_sum += jacobian as f64;
                        let cos = normal.dot(dir);
                        if cos > 0.0 {
                            scratch.batch.push(Candidate { dir, weighted: jacobian as f64 * cos as f64 });
                        } else {
                            counts.samples_below_horizon += 1;
                        }
                    }
                    let texel = (face * r + row) * r + col;
                    scratch.pending.push(PendingTexel { texel, first, end: scratch.batch.len(), jacobian_sum });
                }
                // 2. Visibility.
                if self.shadowed {
                    counts.transport_rays += scratch.batch.len() as u64;
                    for c in &mut scratch.batch {
                        if self.accel.occluded(origins.for_direction(c.dir), c.dir, f32::INFINITY) {
                            c.weighted = 0.0;
                        }
                    }
                }
                // 3. Weights w_k = ΔΩ J_k / ΣJ, and the 1/π of the diffuse BRDF.
                for p in &scratch.pending {
                    let visible = &scratch.batch[p.first..p.end];
                    let visible_sum: f64 = visible.iter().map(|c| c.weighted).sum();
                    if visible_sum == 0.0 {
                        continue;
                    }
                    let scale = self.table.solid_angle(p.texel) * FRAC_1_PI / p.jacobian_sum;
                    match self.projection {
                        Projection::Texels => emit(p.texel, visible_sum * scale),
                        Projection::Sh { order } => {
                            for c in visible.iter().filter(|c| c.weighted > 0.0) {
                                formats::sh::eval(order, c.dir.as_dvec3(), &mut scratch.sh_values);
                                let w = c.weighted * scale;
                                for (sum, y) in scratch.sh_sum.iter_mut().zip(&scratch.sh_values) {
                                    *sum += w * y;
                                }
                            }
                        }
                    }
                }
            }
        }
        if let Projection::Sh { .. } = self.projection {
            for (i, &value) in scratch.sh_sum.iter().enumerate() {
                emit(i, value);
            }
        }
    }
}
