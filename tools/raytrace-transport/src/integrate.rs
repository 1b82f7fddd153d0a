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

/// Per-thread buffers, allocated once per worker and reused for every row.
#[derive(Clone, Debug)]
pub struct Scratch {
    corner_dots: Vec<f32>,
    /// Visible samples of the current texel: direction and J·cos (SH only).
    visible: Vec<(Vec3, f64)>,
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
            visible: Vec::with_capacity(texel_samples),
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
    /// Integrates the transport of a point with unit normal `normal`, whose rays leave from
    /// `origin(dir)`, and hands each non-zero column to `emit(column, value)` (each column at
    /// most once; columns not emitted are zero).
    pub fn point(
        &self,
        normal: Vec3,
        origin: impl Fn(Vec3) -> Vec3,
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
            let face_corners = [0, r, r * side, side * side - 1];
            if face_corners.iter().all(|&c| dots[c] <= 0.0) {
                counts.texels_below_horizon += texels_per_face;
                counts.samples_below_horizon += texels_per_face * samples as u64;
                continue;
            }
            for row in 0..r {
                for col in 0..r {
                    let c00 = row * side + col;
                    if dots[c00] <= 0.0 && dots[c00 + 1] <= 0.0 && dots[c00 + side] <= 0.0 && dots[c00 + side + 1] <= 0.0 {
                        counts.texels_below_horizon += 1;
                        counts.samples_below_horizon += samples as u64;
                        continue;
                    }
                    let texel = (face * r + row) * r + col;
                    let mut jacobian_sum = 0.0f64;
                    let mut visible_sum = 0.0f64;
                    scratch.visible.clear();
                    for k in 0..samples {
                        let (fs, ft) = self.strata.sample(k, rng);
                        let (dir, jacobian) = self.table.sample(face, row, col, fs, ft);
                        jacobian_sum += jacobian as f64;
                        let cos = normal.dot(dir);
                        if cos <= 0.0 {
                            counts.samples_below_horizon += 1;
                            continue;
                        }
                        if self.shadowed {
                            counts.transport_rays += 1;
                            if self.accel.occluded(origin(dir), dir, f32::INFINITY) {
                                continue;
                            }
                        }
                        let weighted = jacobian as f64 * cos as f64;
                        visible_sum += weighted;
                        if let Projection::Sh { .. } = self.projection {
                            scratch.visible.push((dir, weighted));
                        }
                    }
                    if visible_sum == 0.0 {
                        continue;
                    }
                    // w_k = ΔΩ J_k / ΣJ, and the 1/π of the diffuse BRDF.
                    let scale = self.table.solid_angle(texel) * FRAC_1_PI / jacobian_sum;
                    match self.projection {
                        Projection::Texels => emit(texel, visible_sum * scale),
                        Projection::Sh { order } => {
                            for &(dir, weighted) in &scratch.visible {
                                formats::sh::eval(order, dir.as_dvec3(), &mut scratch.sh_values);
                                let w = weighted * scale;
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
