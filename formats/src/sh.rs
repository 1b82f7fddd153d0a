//! Real spherical harmonics, orthonormal on the sphere (∫ Y_i Y_j dω = δ_ij).
//!
//! # Definition (the spec)
//!
//! Index order: coefficient `i = l² + l + m` for band l ≥ 0 and −l ≤ m ≤ l; order L means bands
//! 0..L−1, L² coefficients.
//!
//! +Y is the polar axis (relume is +Y up). For a unit direction ω = (x, y, z):
//!
//! - cos θ = y, and the azimuth φ is measured in the z–x plane from +Z towards +X:
//!   sin θ cos φ = z, sin θ sin φ = x. (This is the textbook frame with
//!   (x_book, y_book, z_book) = (z, x, y), a proper rotation, so a right-handed rotation about
//!   +Y by α is φ → φ + α.)
//! - Y_l^0 = K_l^0 P_l^0(cos θ),
//!   Y_l^m = √2 K_l^m P_l^m(cos θ) cos(mφ) for m > 0,
//!   Y_l^{−m} = √2 K_l^m P_l^m(cos θ) sin(mφ) for m > 0,
//!   with K_l^m = √((2l+1)/(4π) · (l−m)!/(l+m)!) and P_l^m the associated Legendre functions
//!   **without** the Condon–Shortley phase: P_l^m(t) = (1−t²)^{m/2} dᵐ/dtᵐ P_l(t) ≥ 0 near t = 1.
//!   (Sloan, "Stupid Spherical Harmonics Tricks", 2008, §2, with its (−1)^m removed, as in
//!   Ramamoorthi & Hanrahan 2001.)
//!
//! So the first bands are, with c₁ = √(3/4π) ≈ 0.488603:
//! Y₀ = 1/(2√π); Y₁ = c₁·x, Y₂ = c₁·y, Y₃ = c₁·z (index 1, 2, 3 ↔ x, y, z);
//! Y₄ = ½√(15/π)·xz, Y₅ = ½√(15/π)·xy, Y₆ = ¼√(5/π)·(3y²−1), Y₇ = ½√(15/π)·yz,
//! Y₈ = ¼√(15/π)·(z²−x²).
//!
//! # Evaluation
//!
//! No factorials and no trigonometric calls. With t = cos θ, the "sine-free" normalised
//! Legendre functions Q_l^m(t) = K_l^m P_l^m(t) / sin^m θ obey the stable three-term
//! recurrences (the normalised form of the standard ones, e.g. Sloan 2013 "Efficient Spherical
//! Harmonic Evaluation", §2; shtools' `PlmBar` without the sin^m θ factor):
//!
//! - Q_0^0 = 1/√(4π),  Q_m^m = √((2m+1)/(2m)) · Q_{m−1}^{m−1},
//! - Q_{m+1}^m = √(2m+3) · t · Q_m^m,
//! - Q_l^m = a_lm (t Q_{l−1}^m − b_lm Q_{l−2}^m),
//!   a_lm = √((4l²−1)/(l²−m²)), b_lm = √(((l−1)²−m²)/(4(l−1)²−1)),
//!
//! and sin^m θ cos(mφ), sin^m θ sin(mφ) are the real and imaginary parts of (z + i x)^m,
//! by complex multiplication. Q stays within f64 far beyond order 64 ([`MAX_ORDER`]).

use crate::cubemap::{face_direction, texel_solid_angle, CubeMap, CubeMapTexel};
use crate::envmap::LatLongMap;
use crate::quadrature::gauss_legendre;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::{PI, SQRT_2};
use std::ops::Range;
use std::sync::OnceLock;

/// Largest order [`eval`] supports (the recurrence tables are built once up to it).
pub const MAX_ORDER: usize = 128;

/// Index of (l, m).
pub fn index(l: usize, m: i64) -> usize {
    ((l * l + l) as i64 + m) as usize
}

/// Number of coefficients of order L.
pub fn coefficient_count(order: usize) -> usize {
    order * order
}

/// The order L of an expansion with `n` coefficients, if n is a square.
pub fn order_of(n: usize) -> Option<usize> {
    let l = (n as f64).sqrt().round() as usize;
    (l * l == n).then_some(l)
}

/// Recurrence constants up to MAX_ORDER: Q_m^m, and (a_lm, b_lm) in triangular order.
struct Recurrence {
    diagonal: Vec<f64>,
    ab: Vec<(f64, f64)>,
}

fn triangular(l: usize, m: usize) -> usize {
    l * (l + 1) / 2 + m
}

fn recurrence() -> &'static Recurrence {
    static TABLE: OnceLock<Recurrence> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut diagonal = vec![0.0; MAX_ORDER];
        diagonal[0] = 0.5 / PI.sqrt();
        for m in 1..MAX_ORDER {
            diagonal[m] = diagonal[m - 1] * ((2 * m + 1) as f64 / (2 * m) as f64).sqrt();
        }
        let mut ab = vec![(0.0, 0.0); triangular(MAX_ORDER, 0)];
        for l in 2..MAX_ORDER {
            for m in 0..l - 1 {
                let (lf, mf) = (l as f64, m as f64);
                let a = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
                let b = (((lf - 1.0).powi(2) - mf * mf) / (4.0 * (lf - 1.0).powi(2) - 1.0)).sqrt();
                ab[triangular(l, m)] = (a, b);
            }
        }
        Recurrence { diagonal, ab }
    })
}

/// Runs the Q_l^m recurrence in l for one m at t = cos θ, calling `emit(l, Q_l^m)` for
/// l = m..order−1.
fn sine_free_legendre(order: usize, m: usize, t: f64, mut emit: impl FnMut(usize, f64)) {
    let table = recurrence();
    let mut q_prev = table.diagonal[m];
    emit(m, q_prev);
    if m + 1 >= order {
        return;
    }
    let mut q = ((2 * m + 3) as f64).sqrt() * t * q_prev;
    emit(m + 1, q);
    for l in m + 2..order {
        let (a, b) = table.ab[triangular(l, m)];
        let next = a * (t * q - b * q_prev);
        q_prev = q;
        q = next;
        emit(l, q);
    }
}

fn check_order(order: usize) {
    assert!(order <= MAX_ORDER, "SH order {order} exceeds the supported maximum {MAX_ORDER}");
}

/// Evaluates all L² basis functions at a unit direction into `out` (length ≥ L²).
/// (The direction is normalised first, so any non-zero vector works.)
pub fn eval(order: usize, dir: DVec3, out: &mut [f64]) {
    check_order(order);
    assert!(out.len() >= order * order, "SH eval: buffer of {} for order {order}", out.len());
    let d = dir.normalize();
    let t = d.y;
    // (c, s) = Re, Im of (z + i x)^m = sin^m θ (cos mφ, sin mφ).
    let (mut c, mut s) = (1.0, 0.0);
    for m in 0..order {
        if m == 0 {
            sine_free_legendre(order, 0, t, |l, q| out[index(l, 0)] = q);
        } else {
            (c, s) = (c * d.z - s * d.x, s * d.z + c * d.x);
            let (cm, sm) = (SQRT_2 * c, SQRT_2 * s);
            sine_free_legendre(order, m, t, |l, q| {
                out[index(l, m as i64)] = q * cm;
                out[index(l, -(m as i64))] = q * sm;
            });
        }
    }
}

/// Number of coefficient chunks a projection is split into (fixed, so that the summation
/// order and therefore the result do not depend on the thread count).
const PROJECTION_CHUNKS: usize = 64;

fn add_into(total: &mut [[f64; 3]], part: &[[f64; 3]]) {
    for (t, p) in total.iter_mut().zip(part) {
        (0..3).for_each(|c| t[c] += p[c]);
    }
}

/// Runs `project_rows(rows, acc)` over `rows` rows split into [`PROJECTION_CHUNKS`] fixed
/// chunks in parallel, each adding its rows' contributions to a zeroed order-L accumulator,
/// then adds the chunks' sums in chunk order.
fn sum_over_row_chunks(
    rows: usize,
    order: usize,
    project_rows: impl Fn(Range<usize>, &mut [[f64; 3]]) + Sync + Send,
) -> Vec<[f64; 3]> {
    let rows_per_chunk = rows.div_ceil(PROJECTION_CHUNKS);
    let parts: Vec<Vec<[f64; 3]>> = (0..rows.div_ceil(rows_per_chunk))
        .into_par_iter()
        .map(|chunk| {
            let mut acc = vec![[0.0f64; 3]; order * order];
            project_rows(chunk * rows_per_chunk..((chunk + 1) * rows_per_chunk).min(rows), &mut acc);
            acc
        })
        .collect();
    let mut total = vec![[0.0f64; 3]; order * order];
    for part in &parts {
        add_into(&mut total, part);
    }
    total
}

/// Projects a lat-long map (piecewise constant, exact texel solid angles) onto order L:
/// L² RGB coefficients.
///
/// Each texel's integral ∫_texel Y_i dω is computed exactly rather than sampled at its centre:
/// the basis separates into a θ part and a φ part, the φ integral over a column of width Δ
/// centred on φ_c is Δ·sinc(mΔ/2)·{cos, sin}(mφ_c), and the θ integral over a row is a
/// Gauss–Legendre rule in θ with enough nodes for the band limit (error ≲ 1e-14). Summing a
/// row over x first makes the cost O(H·(W·L + n·L²)) instead of O(W·H·L²) — the separable SH
/// transform (Driscoll & Healy 1994, §2).
pub fn project_latlong(map: &LatLongMap, order: usize) -> Vec<[f64; 3]> {
    check_order(order);
    let (w, h) = (map.width(), map.height());
    let dphi = 2.0 * PI / w as f64;
    // Column integrals ∫ cos(mφ) dφ, ∫ sin(mφ) dφ in the SH azimuth: a lat-long column at
    // φ_ll = 2πu has direction (sin φ_ll, ·, −cos φ_ll) in (x, z), so φ_sh = π − φ_ll.
    let columns: Vec<Vec<(f64, f64)>> = (0..order)
        .map(|m| {
            let half = 0.5 * m as f64 * dphi;
            let sinc = if m == 0 { 1.0 } else { half.sin() / half };
            (0..w)
                .map(|x| {
                    let phi = PI - (x as f64 + 0.5) * dphi;
                    let (s, c) = (m as f64 * phi).sin_cos();
                    (dphi * sinc * c, dphi * sinc * s)
                })
                .collect()
        })
        .collect();
    // θ nodes per row: the integrand P_l^m(cos θ) sin θ is a trigonometric polynomial of
    // degree ≤ L in θ, i.e. at most L·π/H radians of phase per row.
    let dtheta = PI / h as f64;
    let nodes = gauss_legendre(4 + 2 * (order as f64 * dtheta).ceil() as usize);
    sum_over_row_chunks(h, order, |rows, acc| {
        // θ-integrals of K_l^m P_l^m over the row, triangular (l, m).
        let mut theta_part = vec![0.0f64; triangular(order, 0)];
        // Σ_x L(x, y) · column integral, per m: (cos part, sin part) × RGB.
        let mut row_sums = vec![([0.0f64; 3], [0.0f64; 3]); order];
        for y in rows {
            theta_part.iter_mut().for_each(|v| *v = 0.0);
            let theta0 = y as f64 * dtheta;
            for &(node, weight) in &nodes {
                let theta = theta0 + 0.5 * (node + 1.0) * dtheta;
                let (sin_t, cos_t) = theta.sin_cos();
                let mut sin_m = weight * 0.5 * dtheta * sin_t;
                for m in 0..order {
                    sine_free_legendre(order, m, cos_t, |l, q| {
                        theta_part[triangular(l, m)] += q * sin_m;
                    });
                    sin_m *= sin_t;
                }
            }
            for (m, sums) in row_sums.iter_mut().enumerate() {
                *sums = ([0.0; 3], [0.0; 3]);
                for (x, &(cm, sm)) in columns[m].iter().enumerate() {
                    for (c, &v) in map.image.get(x, y).iter().enumerate() {
                        sums.0[c] += cm * v as f64;
                        sums.1[c] += sm * v as f64;
                    }
                }
            }
            for l in 0..order {
                let g = theta_part[triangular(l, 0)];
                (0..3).for_each(|c| acc[index(l, 0)][c] += g * row_sums[0].0[c]);
                for m in 1..=l {
                    let g = SQRT_2 * theta_part[triangular(l, m)];
                    let (cos_sum, sin_sum) = row_sums[m];
                    for c in 0..3 {
                        acc[index(l, m as i64)][c] += g * cos_sum[c];
                        acc[index(l, -(m as i64))][c] += g * sin_sum[c];
                    }
                }
            }
        }
    })
}

/// Projects a cube map (each texel constant over its solid angle) onto order L: L² RGB
/// coefficients. Each texel's ∫ Y_i dω is an n×n Gauss–Legendre rule in face coordinates
/// (a, b) with the gnomonic Jacobian (1 + a² + b²)^{−3/2}, n growing with L/R, its weights
/// rescaled to the texel's exact solid angle (so a constant map projects exactly).
pub fn project_cubemap(cube: &CubeMap, order: usize) -> Vec<[f64; 3]> {
    check_order(order);
    let r = cube.resolution;
    // A texel spans ≤ 2/R radians; the basis has ≤ L·2/R radians of phase across it.
    let rule = gauss_legendre(2 + (2.0 * order as f64 / r as f64).ceil() as usize);
    let texel_rows = 6 * r;
    sum_over_row_chunks(texel_rows, order, |rows, acc| {
        let mut basis = vec![0.0f64; order * order];
        let mut integral = vec![0.0f64; order * order];
        for face_row in rows {
            for col in 0..r {
                let texel = CubeMapTexel::from_index(face_row * r + col, r);
                integral.iter_mut().for_each(|v| *v = 0.0);
                let mut weight_sum = 0.0;
                for &(ns, ws) in &rule {
                    for &(nt, wt) in &rule {
                        let s = (col as f64 + 0.5 * (ns + 1.0)) / r as f64;
                        let t = (texel.row as f64 + 0.5 * (nt + 1.0)) / r as f64;
                        let d = face_direction(texel.face, s, t);
                        let weight = ws * wt * d.length_squared().powf(-1.5);
                        weight_sum += weight;
                        eval(order, d, &mut basis);
                        integral.iter_mut().zip(&basis).for_each(|(i, b)| *i += weight * b);
                    }
                }
                let scale = texel_solid_angle(texel, r) / weight_sum;
                let l = cube.texel(texel);
                for (a, &i) in acc.iter_mut().zip(&integral) {
                    (0..3).for_each(|c| a[c] += scale * i * l[c] as f64);
                }
            }
        }
    })
}

/// Evaluates an SH expansion (RGB) at a direction.
pub fn reconstruct(coeffs: &[[f64; 3]], dir: DVec3) -> [f64; 3] {
    let order = order_of(coeffs.len())
        .unwrap_or_else(|| panic!("SH reconstruct: {} coefficients is not a square", coeffs.len()));
    let mut basis = vec![0.0; coeffs.len()];
    eval(order, dir, &mut basis);
    let mut out = [0.0; 3];
    for (c, y) in coeffs.iter().zip(&basis) {
        (0..3).for_each(|k| out[k] += c[k] * y);
    }
    out
}

/// A per-band window of an SH expansion: band l of an order-L expansion (bands 0..L−1) is
/// multiplied by w_l, which tapers the truncation that makes a bright small source ring (the
/// Gibbs phenomenon) into negative lobes. Sloan, "Stupid Spherical Harmonics (SH) Tricks",
/// GDC 2008, §"Windowing", with the window width h = L:
///
/// - `None`: w_l = 1 (the truncated expansion as projected);
/// - `Hann`: w_l = (1 + cos(π l / L)) / 2;
/// - `Lanczos`: w_l = sinc(l / L) = sin(π l / L) / (π l / L), w_0 = 1.
///
/// Both keep band 0 (w_0 = 1, so a constant function is unchanged) and fall monotonically to
/// near 0 at l = L − 1. A window is a zonal filter, so it commutes with rotations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Window {
    #[default]
    None,
    Hann,
    Lanczos,
}

impl Window {
    /// The name used by flags and sidecars (`none`, `hann`, `lanczos`).
    pub fn name(self) -> &'static str {
        match self {
            Window::None => "none",
            Window::Hann => "hann",
            Window::Lanczos => "lanczos",
        }
    }

    /// w_l for band `l` of an order-`order` expansion.
    pub fn band_weight(self, l: usize, order: usize) -> f64 {
        let x = l as f64 / order as f64;
        match self {
            Window::None => 1.0,
            Window::Hann => 0.5 * (1.0 + (PI * x).cos()),
            Window::Lanczos if l == 0 => 1.0,
            Window::Lanczos => (PI * x).sin() / (PI * x),
        }
    }

    /// Multiplies each band of `coeffs` (order² RGB coefficients) by its weight; `None` leaves
    /// them untouched (bit for bit).
    pub fn apply(self, coeffs: &mut [[f64; 3]], order: usize) {
        assert_eq!(coeffs.len(), order * order, "order {order} has {} coefficients", order * order);
        if self == Window::None {
            return;
        }
        for l in 0..order {
            let w = self.band_weight(l, order);
            for c in &mut coeffs[l * l..(l + 1) * (l + 1)] {
                c.iter_mut().for_each(|v| *v *= w);
            }
        }
    }
}

/// Zonal coefficient k_l of the clamped cosine max(0, cos θ)/π about the pole: the
/// coefficient of Y_l^0 in its expansion, k_l = 2·√((2l+1)/4π)·∫₀¹ t P_l(t) dt.
///
/// Convolving a lighting expansion with this kernel (Funk–Hecke) multiplies band l by
/// √(4π/(2l+1))·k_l = A_l/π ([`clamped_cosine_convolution`]; Ramamoorthi & Hanrahan 2001,
/// "An Efficient Representation for Irradiance Environment Maps", eq. 8: A_0 = π,
/// A_1 = 2π/3, A_2 = π/4, 0 for odd l > 1).
pub fn clamped_cosine_band(l: usize) -> f64 {
    clamped_cosine_convolution(l) / (4.0 * PI / (2 * l + 1) as f64).sqrt()
}

/// A_l/π = 2∫₀¹ t P_l(t) dt: the factor by which band l of a radiance expansion is multiplied
/// to give irradiance/π (the outgoing radiance of a white Lambertian surface), i.e.
/// E(n)/π = Σ_lm (A_l/π) L_lm Y_lm(n).
pub fn clamped_cosine_convolution(l: usize) -> f64 {
    match l {
        0 => 1.0,
        1 => 2.0 / 3.0,
        _ if l % 2 == 1 => 0.0,
        _ => {
            // R&H eq. 8: A_l = 2π (−1)^{l/2−1} / ((l+2)(l−1)) · l! / (2^l ((l/2)!)²), the
            // central binomial term as a product (no factorials).
            let central: f64 = (1..=l / 2).map(|j| (2 * j - 1) as f64 / (2 * j) as f64).product();
            let sign = if (l / 2) % 2 == 1 { 1.0 } else { -1.0 };
            2.0 * sign * central / ((l + 2) * (l - 1)) as f64
        }
    }
}

/// Coefficients of the zonal function with zonal coefficients `zonal[l]` (about +Y) turned to
/// point along `axis`: c_lm = √(4π/(2l+1))·`zonal[l]`·Y_lm(axis) (the addition theorem).
/// For example the transfer vector of an unshadowed white Lambertian point with normal n is
/// `zonal_about(n, [clamped_cosine_band(l) for l < L])`.
pub fn zonal_about(axis: DVec3, zonal: &[f64]) -> Vec<f64> {
    let order = zonal.len();
    let mut out = vec![0.0; order * order];
    eval(order, axis, &mut out);
    for (l, z) in zonal.iter().enumerate() {
        let scale = (4.0 * PI / (2 * l + 1) as f64).sqrt() * z;
        for m in -(l as i64)..=l as i64 {
            out[index(l, m)] *= scale;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::RgbImage;

    #[test]
    fn windows_follow_sloans_formulas_band_by_band() {
        let order = 6;
        let mut coeffs: Vec<[f64; 3]> = (0..36).map(|i| [1.0 + i as f64, -2.0, 0.5]).collect();
        let original = coeffs.clone();
        Window::None.apply(&mut coeffs, order);
        assert_eq!(coeffs, original);
        for window in [Window::Hann, Window::Lanczos] {
            let mut windowed = original.clone();
            window.apply(&mut windowed, order);
            for l in 0..order {
                let x = l as f64 / order as f64;
                let expected = match window {
                    Window::Hann => (1.0 + (PI * x).cos()) / 2.0,
                    _ if l == 0 => 1.0,
                    _ => (PI * x).sin() / (PI * x),
                };
                for i in l * l..(l + 1) * (l + 1) {
                    for c in 0..3 {
                        assert!((windowed[i][c] - expected * original[i][c]).abs() < 1e-12, "{window:?} l={l}");
                    }
                }
            }
            // Band 0 kept, strictly decreasing, positive at the last band.
            let w: Vec<f64> = (0..order).map(|l| window.band_weight(l, order)).collect();
            assert_eq!(w[0], 1.0);
            assert!(w.windows(2).all(|p| p[1] < p[0]) && w[order - 1] > 0.0, "{window:?}: {w:?}");
        }
        // Known values: Hann at l = L/2 is ½; Lanczos at l = L/2 is 2/π.
        assert!((Window::Hann.band_weight(3, 6) - 0.5).abs() < 1e-15);
        assert!((Window::Lanczos.band_weight(3, 6) - 2.0 / PI).abs() < 1e-15);
    }

    /// Legendre polynomial P_l by Bonnet's recurrence (independent of the normalised one).
    fn legendre(l: usize, t: f64) -> f64 {
        let (mut p0, mut p1) = (1.0, t);
        if l == 0 {
            return 1.0;
        }
        for k in 2..=l {
            let p2 = ((2 * k - 1) as f64 * t * p1 - (k - 1) as f64 * p0) / k as f64;
            p0 = p1;
            p1 = p2;
        }
        p1
    }

    fn directions() -> Vec<DVec3> {
        let mut out = vec![DVec3::X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::new(1.0, -2.0, 0.5).normalize()];
        for k in 0..40 {
            // A spiral over the sphere.
            let t = 1.0 - 2.0 * (k as f64 + 0.5) / 40.0;
            let phi = k as f64 * 2.399963;
            let s = (1.0 - t * t).sqrt();
            out.push(DVec3::new(s * phi.cos(), t, s * phi.sin()));
        }
        out
    }

    fn map_of(w: usize, h: usize, f: impl Fn(DVec3) -> [f64; 3]) -> LatLongMap {
        let mut image = RgbImage::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let d = LatLongMap::direction((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                image.set(x, y, f(d).map(|v| v as f32));
            }
        }
        LatLongMap { image }
    }

    #[test]
    fn first_bands_match_closed_forms() {
        let c1 = (3.0 / (4.0 * PI)).sqrt();
        let c2 = 0.5 * (15.0 / PI).sqrt();
        let c20 = 0.25 * (5.0 / PI).sqrt();
        let c22 = 0.25 * (15.0 / PI).sqrt();
        let mut y = vec![0.0; 9];
        for d in directions() {
            eval(3, d, &mut y);
            let (x, yy, z) = (d.x, d.y, d.z);
            let expect = [
                0.5 / PI.sqrt(),
                c1 * x,
                c1 * yy,
                c1 * z,
                c2 * x * z,
                c2 * x * yy,
                c20 * (3.0 * yy * yy - 1.0),
                c2 * yy * z,
                c22 * (z * z - x * x),
            ];
            for i in 0..9 {
                assert!((y[i] - expect[i]).abs() < 1e-14, "Y_{i}({d}) = {} vs {}", y[i], expect[i]);
            }
        }
        assert!((0.5 / PI.sqrt() - 0.282095).abs() < 1e-6 && (c1 - 0.488603).abs() < 1e-6);
    }

    #[test]
    fn zonal_functions_match_bonnet_legendre_up_to_order_64() {
        let order = 64;
        let mut y = vec![0.0; order * order];
        for d in directions() {
            eval(order, d, &mut y);
            for l in 0..order {
                let expect = ((2 * l + 1) as f64 / (4.0 * PI)).sqrt() * legendre(l, d.y);
                assert!((y[index(l, 0)] - expect).abs() < 1e-11, "l={l} at {d}");
            }
        }
    }

    #[test]
    fn addition_theorem_holds_up_to_order_64() {
        // Σ_m Y_lm(a) Y_lm(b) = (2l+1)/(4π) P_l(a·b): checks every m of every band against
        // Bonnet's recurrence, and rotation invariance of each band.
        let order = 64;
        let (mut ya, mut yb) = (vec![0.0; order * order], vec![0.0; order * order]);
        let dirs = directions();
        for pair in dirs.windows(2) {
            eval(order, pair[0], &mut ya);
            eval(order, pair[1], &mut yb);
            for l in 0..order {
                let sum: f64 = (-(l as i64)..=l as i64).map(|m| ya[index(l, m)] * yb[index(l, m)]).sum();
                let expect = (2 * l + 1) as f64 / (4.0 * PI) * legendre(l, pair[0].dot(pair[1]));
                assert!((sum - expect).abs() < 1e-10, "l={l}: {sum} vs {expect}");
            }
        }
    }

    /// Gram matrix entries G_ij = ∫ Y_i Y_j dω for the given indices, by a quadrature that is
    /// exact for the band limit: Gauss–Legendre in cos θ × uniform in φ.
    fn gram(order: usize, indices: &[usize]) -> Vec<Vec<f64>> {
        let nodes = gauss_legendre(order + 1);
        let n_phi = 2 * order + 2;
        let mut g = vec![vec![0.0; indices.len()]; indices.len()];
        let mut y = vec![0.0; order * order];
        for &(t, w) in &nodes {
            for k in 0..n_phi {
                let phi = 2.0 * PI * k as f64 / n_phi as f64;
                let s = (1.0 - t * t).sqrt();
                eval(order, DVec3::new(s * phi.cos(), t, s * phi.sin()), &mut y);
                let weight = w * 2.0 * PI / n_phi as f64;
                for (a, &i) in indices.iter().enumerate() {
                    for (b, &j) in indices.iter().enumerate() {
                        g[a][b] += weight * y[i] * y[j];
                    }
                }
            }
        }
        g
    }

    #[test]
    fn basis_is_orthonormal() {
        for order in [10, 20] {
            let all: Vec<usize> = (0..order * order).collect();
            let g = gram(order, &all);
            for (i, row) in g.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    let expect = if i == j { 1.0 } else { 0.0 };
                    assert!((v - expect).abs() < 1e-11, "order {order}: G[{i}][{j}] = {v}");
                }
            }
        }
        // Spot check at order 64: the first and last bands, and every m of band 40.
        let order = 64;
        let mut some: Vec<usize> = (0..9).chain(index(40, -40)..=index(40, 40)).step_by(3).collect();
        some.extend([index(63, -63), index(63, -1), index(63, 0), index(63, 62), index(63, 63)]);
        let g = gram(order, &some);
        for (a, row) in g.iter().enumerate() {
            for (b, &v) in row.iter().enumerate() {
                let expect = if a == b { 1.0 } else { 0.0 };
                assert!((v - expect).abs() < 1e-10, "order 64: G[{}][{}] = {v}", some[a], some[b]);
            }
        }
    }

    #[test]
    fn clamped_cosine_bands_match_quadrature_and_ramamoorthi() {
        assert!((clamped_cosine_convolution(0) * PI - PI).abs() < 1e-15);
        assert!((clamped_cosine_convolution(1) * PI - 2.0 * PI / 3.0).abs() < 1e-15);
        assert!((clamped_cosine_convolution(2) * PI - PI / 4.0).abs() < 1e-15);
        assert!((clamped_cosine_convolution(4) * PI + PI / 24.0).abs() < 1e-15);
        // k_l = 2π ∫₀¹ (t/π) Y_l0(t) dt, by Gauss–Legendre on [0, 1] (exact: polynomial).
        let rule = gauss_legendre(40);
        let order = 30;
        let mut y = vec![0.0; order * order];
        for l in 0..order {
            let mut k = 0.0;
            for &(x, w) in &rule {
                let t = 0.5 * (x + 1.0);
                eval(order, DVec3::new((1.0 - t * t).sqrt(), t, 0.0), &mut y);
                k += 0.5 * w * 2.0 * PI * (t / PI) * y[index(l, 0)];
            }
            assert!((clamped_cosine_band(l) - k).abs() < 1e-13, "l={l}: {} vs {k}", clamped_cosine_band(l));
        }
    }

    #[test]
    fn single_texel_projection_is_the_exact_texel_integral() {
        // ∫_texel Y_i dω by a fine tensor Gauss–Legendre rule in (θ, φ), against the
        // separable exact projection: pins the φ convention of the projection too.
        let (w, h, order) = (16, 8, 9);
        let rule = gauss_legendre(24);
        let mut y = vec![0.0; order * order];
        for (tx, ty) in [(0, 0), (3, 2), (10, 5), (15, 7)] {
            let mut image = RgbImage::new(w, h);
            image.set(tx, ty, [1.0, 2.0, 0.0]);
            let got = project_latlong(&LatLongMap { image }, order);
            let mut expect = vec![0.0; order * order];
            for &(a, wa) in &rule {
                for &(b, wb) in &rule {
                    let u = (tx as f64 + 0.5 * (a + 1.0)) / w as f64;
                    let v = (ty as f64 + 0.5 * (b + 1.0)) / h as f64;
                    let jac = (v * PI).sin() * (2.0 * PI / w as f64) * (PI / h as f64) * 0.25;
                    eval(order, LatLongMap::direction(u, v), &mut y);
                    expect.iter_mut().zip(&y).for_each(|(e, yi)| *e += wa * wb * jac * yi);
                }
            }
            for i in 0..order * order {
                assert!(
                    (got[i][0] - expect[i]).abs() < 1e-13,
                    "texel ({tx},{ty}) Y_{i}: {} vs {}",
                    got[i][0],
                    expect[i]
                );
                assert!((got[i][1] - 2.0 * expect[i]).abs() < 2e-13);
                assert_eq!(got[i][2], 0.0);
            }
        }
    }

    #[test]
    fn clamped_cosine_lobe_projects_to_rotated_zonal_coefficients() {
        let order = 8;
        let zonal: Vec<f64> = (0..order).map(clamped_cosine_band).collect();
        for axis in [DVec3::new(0.3, -0.5, 0.81).normalize(), DVec3::new(-0.9, 0.2, -0.1).normalize()] {
            let map = map_of(512, 256, |d| [axis.dot(d).max(0.0) / PI; 3]);
            let got = project_latlong(&map, order);
            let expect = zonal_about(axis, &zonal);
            for i in 0..order * order {
                assert!((got[i][0] - expect[i]).abs() < 2e-4, "axis {axis} Y_{i}: {} vs {}", got[i][0], expect[i]);
            }
        }
    }

    #[test]
    fn band_limited_function_is_recovered_from_latlong_and_cube_maps() {
        let order = 6;
        let coeffs: Vec<[f64; 3]> = (0..order * order)
            .map(|i| {
                let v = ((i * 2654435761) % 1000) as f64 / 500.0 - 1.0;
                [v, 0.5 * v, if i == 0 { 3.0 } else { 0.0 }]
            })
            .collect();
        let check = |got: &[[f64; 3]], what: &str, tol: f64| {
            for i in 0..order * order {
                for c in 0..3 {
                    assert!(
                        (got[i][c] - coeffs[i][c]).abs() < tol,
                        "{what} Y_{i}[{c}]: {} vs {}",
                        got[i][c],
                        coeffs[i][c]
                    );
                }
            }
        };
        let map = map_of(256, 128, |d| reconstruct(&coeffs, d));
        check(&project_latlong(&map, order), "lat-long", 2e-3);
        // Projecting to a higher order finds nothing above the band limit.
        let higher = project_latlong(&map, order + 2);
        assert!(higher[order * order..].iter().all(|c| c.iter().all(|v| v.abs() < 2e-3)));
        let r = 32;
        let cube = CubeMap {
            resolution: r,
            texels: (0..6 * r * r)
                .map(|i| {
                    let d = crate::cubemap::texel_direction(CubeMapTexel::from_index(i, r), r, 0.5, 0.5);
                    reconstruct(&coeffs, d).map(|v| v as f32)
                })
                .collect(),
        };
        check(&project_cubemap(&cube, order), "cube", 5e-3);
        // A constant cube projects exactly onto Y_0 = 1/(2√π): c_0 = 2√π·L.
        let uniform = CubeMap { resolution: 4, texels: vec![[1.0, 2.0, 0.5]; 96] };
        let c = project_cubemap(&uniform, 4);
        assert!((c[0][1] - 4.0 * PI.sqrt()).abs() < 1e-12);
        assert!(c[1..].iter().all(|v| v.iter().all(|x| x.abs() < 1e-12)));
    }

    #[test]
    fn reconstruct_is_the_sum_of_coefficients_times_basis() {
        let coeffs = vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [2.0, 0.0, 0.0]];
        let d = DVec3::new(0.2, 0.7, -0.3).normalize();
        let v = reconstruct(&coeffs, d);
        let c1 = (3.0 / (4.0 * PI)).sqrt();
        assert!((v[0] - (0.5 / PI.sqrt() + 2.0 * c1 * d.z)).abs() < 1e-14);
        assert!((v[1] - c1 * d.x).abs() < 1e-14 && (v[2] - c1 * d.y).abs() < 1e-14);
        assert_eq!(order_of(16), Some(4));
        assert_eq!(order_of(15), None);
    }
}
