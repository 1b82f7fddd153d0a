//! # Orthonormal Haar wavelets on cube-map faces (the `haar:R` basis)
//!
//! Ng, Ramamoorthi and Hanrahan, "All-Frequency Shadows Using Non-linear Wavelet Lighting
//! Approximation" (SIGGRAPH 2003), §4: transform each R×R face of a cube map with the 2-D Haar
//! wavelet, keep the few large coefficients. Both the lighting vector and every transport row
//! are transformed with the same orthonormal matrix W, so a relit value Σⱼ Tⱼ·Lⱼ equals
//! Σₖ (WT)ₖ·(WL)ₖ: the product can be taken in wavelet space, where both vectors are sparse.
//!
//! ## Which inner product
//! W is orthonormal for the plain texel dot product Σⱼ xⱼyⱼ, not for a solid-angle weighted
//! one. That is the inner product of relighting: a transport column of `cube:R` already
//! integrates its texel's solid angle (B = Σⱼ Tⱼ Lⱼ with Tⱼ ∝ ΔΩⱼ), so no weight enters here.
//! The support solid angle of each coefficient ([`support_solid_angles`]) is used only to
//! *rank* coefficients (area-weighted selection, Ng 2003 §5).
//!
//! ## The non-standard decomposition (the `haar:R` basis)
//! One step maps each 2×2 block of the current approximation, read row-major as
//!
//! ```text
//!   a b      (row 2i,   columns 2j, 2j+1)
//!   c d      (row 2i+1, columns 2j, 2j+1)
//! ```
//!
//! to four coefficients (an orthonormal 4×4 matrix, symmetric, its own inverse):
//!
//! | k | name                     | value           | responds to            |
//! |---|--------------------------|-----------------|------------------------|
//! | 0 | scaling (approximation)  | (a+b+c+d)/2     | mean                   |
//! | 1 | [`DetailKind::AlongColumns`] | (a−b+c−d)/2 | change along s (left − right) |
//! | 2 | [`DetailKind::AlongRows`]    | (a+b−c−d)/2 | change along t (top − bottom) |
//! | 3 | [`DetailKind::Diagonal`]     | (a−b−c+d)/2 | checkerboard           |
//!
//! and recurses on the (R/2)×(R/2) approximation until one scaling coefficient is left
//! (Stollnitz, DeRose, Salesin, "Wavelets for Computer Graphics", 1995, §3.2). The standard
//! decomposition (a full 1-D transform of every row, then of every column) is also provided
//! ([`forward_face_standard`]) for comparison; `haar:R` means the non-standard one.
//!
//! ## Coefficient order within a face (R² coefficients)
//! Index 0 is the scaling coefficient. Then the levels, coarsest first: the level whose
//! detail grid is s×s (s = 1, 2, 4, …, R/2) occupies indices `[s², 4s²)`, and within it the
//! detail of kind k ∈ {1, 2, 3} at grid cell (i, j) (i along rows, j along columns) is at
//!
//! ```text
//!   index = k·s² + i·s + j
//! ```
//!
//! so the first 4ᵉ coefficients are exactly the coefficients of a face of resolution 2ᵉ.
//! A detail at level s, cell (i, j), has the support rows `[i·w, (i+1)·w)`, columns
//! `[j·w, (j+1)·w)` with w = R/s, and its basis function is ±1/w on it (signs as in the
//! table, per w/2 × w/2 quadrant); the scaling function is 1/R on the whole face.
//! (This is PyWavelets' `wavedec2(face, 'haar')` with cA → k 0, cV (`ad`) → k 1,
//! cH (`da`) → k 2, cD → k 3; `bench/wavelet/pywt_crosscheck.py` checks it.)
//!
//! ## Order on the cube (6R² coefficients)
//! Face-major like the texels ([`crate::cubemap`]): coefficient `face·R² + index`.

use crate::cubemap::{self, CubeFace};
use std::ops::{Add, Mul, Sub};

/// The floating-point types the transform runs in: f32 (storage precision) or f64.
pub trait HaarReal:
    Copy + Default + Send + Sync + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + 'static
{
    const HALF: Self;
    const FRAC_1_SQRT_2: Self;
    fn from_f32(value: f32) -> Self;
    /// Rounds to f32 (the storage precision).
    fn to_f32(self) -> f32;
}

impl HaarReal for f32 {
    const HALF: f32 = 0.5;
    const FRAC_1_SQRT_2: f32 = std::f32::consts::FRAC_1_SQRT_2;
    fn from_f32(value: f32) -> f32 {
        value
    }
    fn to_f32(self) -> f32 {
        self
    }
}

impl HaarReal for f64 {
    const HALF: f64 = 0.5;
    const FRAC_1_SQRT_2: f64 = std::f64::consts::FRAC_1_SQRT_2;
    fn from_f32(value: f32) -> f64 {
        value as f64
    }
    fn to_f32(self) -> f32 {
        self as f32
    }
}

/// The face resolution R of a face with `len` = R² texels; panics unless R is a power of two.
fn face_resolution(len: usize) -> usize {
    let r = len.isqrt();
    assert!(r * r == len && r.is_power_of_two(), "a Haar face has R² texels, R a power of two (got {len})");
    r
}

// ---------------------------------------------------------------------------------------------
// Non-standard decomposition
// ---------------------------------------------------------------------------------------------

/// Reusable scratch space for the transforms (two ping-pong approximation grids), so that a
/// loop over many rows allocates nothing. One per thread.
#[derive(Clone, Debug, Default)]
pub struct HaarScratch<T> {
    current: Vec<T>,
    next: Vec<T>,
}

impl<T: HaarReal> HaarScratch<T> {
    pub fn new() -> Self {
        HaarScratch { current: Vec::new(), next: Vec::new() }
    }
    fn prepare(&mut self, quarter: usize) -> (&mut Vec<T>, &mut Vec<T>) {
        for buf in [&mut self.current, &mut self.next] {
            if buf.len() < quarter.max(1) {
                buf.resize(quarter.max(1), T::default());
            }
        }
        (&mut self.current, &mut self.next)
    }
}

/// One analysis step on an n×n grid `src`: writes the (n/2)² approximations to `approx` and
/// the three detail blocks of level s = n/2 into `coeffs` at `k·s² + i·s + j`.
fn forward_step<T: HaarReal>(src: &[T], n: usize, approx: &mut [T], coeffs: &mut [T]) {
    let s = n / 2;
    let ss = s * s;
    for i in 0..s {
        let top = &src[2 * i * n..(2 * i + 1) * n];
        let bottom = &src[(2 * i + 1) * n..(2 * i + 2) * n];
        for j in 0..s {
            let (a, b, c, d) = (top[2 * j], top[2 * j + 1], bottom[2 * j], bottom[2 * j + 1]);
            let (p, q, u, w) = (a + b, a - b, c + d, c - d);
            let at = i * s + j;
            approx[at] = (p + u) * T::HALF;
            coeffs[ss + at] = (q + w) * T::HALF;
            coeffs[2 * ss + at] = (p - u) * T::HALF;
            coeffs[3 * ss + at] = (q - w) * T::HALF;
        }
    }
}

/// One synthesis step, the inverse of [`forward_step`]: the s×s approximation `approx` and
/// level s's details in `coeffs` → the 2s×2s grid `dst`.
fn inverse_step<T: HaarReal>(approx: &[T], coeffs: &[T], s: usize, dst: &mut [T]) {
    let ss = s * s;
    let n = 2 * s;
    for i in 0..s {
        for j in 0..s {
            let at = i * s + j;
            let (m, h, v, g) = (approx[at], coeffs[ss + at], coeffs[2 * ss + at], coeffs[3 * ss + at]);
            let (p, q, u, w) = (m + v, h + g, m - v, h - g);
            dst[2 * i * n + 2 * j] = (p + q) * T::HALF;
            dst[2 * i * n + 2 * j + 1] = (p - q) * T::HALF;
            dst[(2 * i + 1) * n + 2 * j] = (u + w) * T::HALF;
            dst[(2 * i + 1) * n + 2 * j + 1] = (u - w) * T::HALF;
        }
    }
}

/// Non-standard Haar analysis of one R×R face (`texels` row-major, R² long) into `coeffs`
/// (R² long, the order in the module docs).
pub fn forward_face<T: HaarReal>(texels: &[T], coeffs: &mut [T], scratch: &mut HaarScratch<T>) {
    let r = face_resolution(texels.len());
    assert_eq!(coeffs.len(), texels.len(), "Haar face: coefficient buffer length");
    if r == 1 {
        coeffs[0] = texels[0];
        return;
    }
    let (mut current, mut next) = scratch.prepare(r * r / 4);
    forward_step(texels, r, current, coeffs);
    let mut n = r / 2;
    while n > 1 {
        forward_step(&current[..n * n], n, &mut next[..n * n / 4], coeffs);
        std::mem::swap(&mut current, &mut next);
        n /= 2;
    }
    coeffs[0] = current[0];
}

/// Non-standard Haar synthesis of one face: the inverse (and, W being orthonormal, the
/// transpose) of [`forward_face`].
pub fn inverse_face<T: HaarReal>(coeffs: &[T], texels: &mut [T], scratch: &mut HaarScratch<T>) {
    let r = face_resolution(coeffs.len());
    assert_eq!(coeffs.len(), texels.len(), "Haar face: texel buffer length");
    if r == 1 {
        texels[0] = coeffs[0];
        return;
    }
    let (mut current, mut next) = scratch.prepare(r * r / 4);
    current[0] = coeffs[0];
    let mut s = 1;
    while 2 * s < r {
        inverse_step(&current[..s * s], coeffs, s, &mut next[..4 * s * s]);
        std::mem::swap(&mut current, &mut next);
        s *= 2;
    }
    inverse_step(&current[..s * s], coeffs, s, texels);
}

/// Runs `per_face` on each of the six faces of a 6R² cube vector.
fn for_each_face<T>(input: &[T], output: &mut [T], mut per_face: impl FnMut(&[T], &mut [T])) {
    assert_eq!(input.len(), output.len(), "Haar cube: buffer lengths");
    assert!(input.len().is_multiple_of(6), "a cube vector has 6R² entries (got {})", input.len());
    let face_len = input.len() / 6;
    for (src, dst) in input.chunks_exact(face_len).zip(output.chunks_exact_mut(face_len)) {
        per_face(src, dst);
    }
}

/// Non-standard Haar analysis of a whole cube vector (6R², texel order `face·R² + row·R +
/// col`) into the `haar:R` coefficient order (`face·R² + index`).
pub fn forward_cube<T: HaarReal>(texels: &[T], coeffs: &mut [T], scratch: &mut HaarScratch<T>) {
    for_each_face(texels, coeffs, |src, dst| forward_face(src, dst, scratch));
}

/// Inverse of [`forward_cube`].
pub fn inverse_cube<T: HaarReal>(coeffs: &[T], texels: &mut [T], scratch: &mut HaarScratch<T>) {
    for_each_face(coeffs, texels, |src, dst| inverse_face(src, dst, scratch));
}

// ---------------------------------------------------------------------------------------------
// Colour: one transform per channel
// ---------------------------------------------------------------------------------------------

/// Runs `transform` (a face or cube transform above, e.g. [`forward_cube`])
/// on each colour channel of `len` values, computing in `T` and rounding the result to f32;
/// `value(c, i)` is channel c of value i. The channels run in parallel (rayon, in the current
/// pool); each is a plane of its own, so the result does not depend on the thread count.
pub fn transform_channels<T: HaarReal>(
    len: usize,
    value: impl Fn(usize, usize) -> f32 + Sync,
    transform: impl Fn(&[T], &mut [T], &mut HaarScratch<T>) + Sync,
) -> [Vec<f32>; 3] {
    use rayon::prelude::*;
    let mut planes: Vec<Vec<f32>> = (0..3)
        .into_par_iter()
        .map(|c| {
            let plane: Vec<T> = (0..len).map(|i| T::from_f32(value(c, i))).collect();
            let mut coeffs = vec![T::default(); len];
            transform(&plane, &mut coeffs, &mut HaarScratch::new());
            coeffs.into_iter().map(T::to_f32).collect()
        })
        .collect();
    let blue = planes.pop().expect("three channels");
    let green = planes.pop().expect("three channels");
    let red = planes.pop().expect("three channels");
    [red, green, blue]
}

/// [`transform_channels`] of RGB values padded to `L` ≥ 3 lanes, back in that layout (lanes
/// after the third zero).
pub fn transform_rgb<T: HaarReal, const L: usize>(
    values: &[[f32; L]],
    transform: impl Fn(&[T], &mut [T], &mut HaarScratch<T>) + Sync,
) -> Vec<[f32; L]> {
    assert!(L >= 3, "an RGB value has three channels");
    let planes = transform_channels(values.len(), |c, i| values[i][c], transform);
    (0..values.len()).map(|i| std::array::from_fn(|l| if l < 3 { planes[l][i] } else { 0.0 })).collect()
}

// ---------------------------------------------------------------------------------------------
// Standard decomposition (for comparison)
// ---------------------------------------------------------------------------------------------

/// Full 1-D orthonormal Haar analysis of a line in place: (x₀, x₁) → ((x₀+x₁)/√2, (x₀−x₁)/√2)
/// recursively; result order: scaling, then level s (s = 1, 2, …, n/2) at `[s, 2s)`.
fn forward_line<T: HaarReal>(x: &mut [T], tmp: &mut [T]) {
    let mut n = x.len();
    while n > 1 {
        let h = n / 2;
        for k in 0..h {
            tmp[k] = (x[2 * k] + x[2 * k + 1]) * T::FRAC_1_SQRT_2;
            tmp[h + k] = (x[2 * k] - x[2 * k + 1]) * T::FRAC_1_SQRT_2;
        }
        x[..n].copy_from_slice(&tmp[..n]);
        n = h;
    }
}

/// Inverse of [`forward_line`].
fn inverse_line<T: HaarReal>(x: &mut [T], tmp: &mut [T]) {
    let mut h = 1;
    while h < x.len() {
        for k in 0..h {
            tmp[2 * k] = (x[k] + x[h + k]) * T::FRAC_1_SQRT_2;
            tmp[2 * k + 1] = (x[k] - x[h + k]) * T::FRAC_1_SQRT_2;
        }
        x[..2 * h].copy_from_slice(&tmp[..2 * h]);
        h *= 2;
    }
}

/// Applies `line_op` to every row, then to every column, of an R×R grid in place.
fn rows_then_columns<T: HaarReal>(grid: &mut [T], r: usize, line_op: fn(&mut [T], &mut [T])) {
    let mut tmp = vec![T::default(); r];
    let mut column = vec![T::default(); r];
    for row in grid.chunks_exact_mut(r) {
        line_op(row, &mut tmp);
    }
    for col in 0..r {
        for (row, c) in column.iter_mut().enumerate() {
            *c = grid[row * r + col];
        }
        line_op(&mut column, &mut tmp);
        for (row, c) in column.iter().enumerate() {
            grid[row * r + col] = *c;
        }
    }
}

/// Standard (separable) Haar analysis of one face: the full 1-D transform of every row, then
/// of every column. Coefficient `p·R + q` is the product of the 1-D basis function p (in the
/// order of the 1-D transform: scaling, then levels s at `[s, 2s)`) along t and q along s.
pub fn forward_face_standard<T: HaarReal>(texels: &[T], coeffs: &mut [T]) {
    let r = face_resolution(texels.len());
    coeffs.copy_from_slice(texels);
    rows_then_columns(coeffs, r, forward_line);
}

/// Inverse of [`forward_face_standard`] (row and column passes commute).
pub fn inverse_face_standard<T: HaarReal>(coeffs: &[T], texels: &mut [T]) {
    let r = face_resolution(coeffs.len());
    texels.copy_from_slice(coeffs);
    rows_then_columns(texels, r, inverse_line);
}

/// Standard decomposition of each face of a cube vector.
pub fn forward_cube_standard<T: HaarReal>(texels: &[T], coeffs: &mut [T]) {
    for_each_face(texels, coeffs, forward_face_standard);
}

/// Inverse of [`forward_cube_standard`].
pub fn inverse_cube_standard<T: HaarReal>(coeffs: &[T], texels: &mut [T]) {
    for_each_face(coeffs, texels, inverse_face_standard);
}

// ---------------------------------------------------------------------------------------------
// What each coefficient is: kind, level, support
// ---------------------------------------------------------------------------------------------

/// The three detail functions of a non-standard level (k = 1, 2, 3 in the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DetailKind {
    /// (a−b+c−d)/2: left half minus right half (PyWavelets' cV, `ad`).
    AlongColumns = 1,
    /// (a+b−c−d)/2: top half minus bottom half (PyWavelets' cH, `da`).
    AlongRows = 2,
    /// (a−b−c+d)/2: the checkerboard (PyWavelets' cD, `dd`).
    Diagonal = 3,
}

/// One coefficient of one face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FaceCoefficient {
    Scaling,
    /// Level `size` (the detail grid is size×size, size = 1, 2, …, R/2), cell (`row`, `col`).
    Detail {
        kind: DetailKind,
        size: usize,
        row: usize,
        col: usize,
    },
}

impl FaceCoefficient {
    /// Decodes a within-face index (the order in the module docs); `index < R²`.
    pub fn from_index(index: usize) -> FaceCoefficient {
        if index == 0 {
            return FaceCoefficient::Scaling;
        }
        // Level s holds [s², 4s²): s = 2^⌊log₂(index)/2⌋.
        let size = 1usize << (index.ilog2() / 2);
        let ss = size * size;
        let kind = match index / ss {
            1 => DetailKind::AlongColumns,
            2 => DetailKind::AlongRows,
            _ => DetailKind::Diagonal,
        };
        let within = index % ss;
        FaceCoefficient::Detail { kind, size, row: within / size, col: within % size }
    }
    pub fn index(&self) -> usize {
        match *self {
            FaceCoefficient::Scaling => 0,
            FaceCoefficient::Detail { kind, size, row, col } => kind as usize * size * size + row * size + col,
        }
    }
    /// The texels (of a face of resolution R) on which the basis function is non-zero.
    pub fn support(&self, resolution: usize) -> TexelRect {
        match *self {
            FaceCoefficient::Scaling => TexelRect { row0: 0, col0: 0, size: resolution },
            FaceCoefficient::Detail { size, row, col, .. } => {
                let w = resolution / size;
                TexelRect { row0: row * w, col0: col * w, size: w }
            }
        }
    }
}

/// A square of texels within a face: rows `[row0, row0+size)`, columns `[col0, col0+size)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TexelRect {
    pub row0: usize,
    pub col0: usize,
    pub size: usize,
}

/// One coefficient of the `haar:R` basis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct HaarCoefficient {
    pub face: CubeFace,
    pub within: FaceCoefficient,
}

impl HaarCoefficient {
    pub fn from_index(index: usize, resolution: usize) -> HaarCoefficient {
        let face_len = resolution * resolution;
        HaarCoefficient { face: CubeFace::ALL[index / face_len], within: FaceCoefficient::from_index(index % face_len) }
    }
    pub fn index(&self, resolution: usize) -> usize {
        self.face as usize * resolution * resolution + self.within.index()
    }
}

/// Solid angle (sr) of the support of every `haar:R` coefficient, in coefficient order:
/// the texel solid angles ([`cubemap::solid_angles`]) summed over each support, by a pyramid
/// of 2×2 sums (one pass per level, like the transform). The three details of a cell share
/// a support; each face's scaling coefficient gets the whole face (4π/6).
pub fn support_solid_angles(resolution: usize) -> Vec<f64> {
    let r = resolution;
    let texel_sa = cubemap::solid_angles(r);
    let mut out = vec![0.0; 6 * r * r];
    for (face_sa, face_out) in texel_sa.chunks_exact(r * r).zip(out.chunks_exact_mut(r * r)) {
        let mut grid = face_sa.to_vec();
        let mut n = r;
        while n > 1 {
            let s = n / 2;
            let coarse: Vec<f64> = (0..s * s)
                .map(|at| {
                    let (i, j) = (at / s, at % s);
                    grid[2 * i * n + 2 * j]
                        + grid[2 * i * n + 2 * j + 1]
                        + grid[(2 * i + 1) * n + 2 * j]
                        + grid[(2 * i + 1) * n + 2 * j + 1]
                })
                .collect();
            for k in 1..=3 {
                face_out[k * s * s..(k + 1) * s * s].copy_from_slice(&coarse);
            }
            grid = coarse;
            n = s;
        }
        face_out[0] = grid[0];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_by_two_step_is_the_documented_matrix() {
        let (a, b, c, d) = (1.0f64, 2.0, 4.0, 8.0);
        let mut coeffs = [0.0; 4];
        forward_face(&[a, b, c, d], &mut coeffs, &mut HaarScratch::new());
        let expected = [(a + b + c + d) / 2.0, (a - b + c - d) / 2.0, (a + b - c - d) / 2.0, (a - b - c + d) / 2.0];
        assert_eq!(coeffs, expected);
    }

    #[test]
    fn colour_transforms_are_the_per_channel_transforms() {
        let values: Vec<[f32; 4]> =
            (0..16).map(|i| [i as f32, (i * i % 5) as f32, 1.0 - i as f32 * 0.1, 7.0]).collect();
        let rgb = transform_rgb::<f64, 4>(&values, forward_face);
        for c in 0..3 {
            let plane: Vec<f64> = values.iter().map(|v| v[c] as f64).collect();
            let mut coeffs = vec![0.0; 16];
            forward_face(&plane, &mut coeffs, &mut HaarScratch::new());
            assert!(rgb.iter().zip(&coeffs).all(|(v, &k)| v[c] == k as f32), "channel {c}");
        }
        assert!(rgb.iter().all(|v| v[3] == 0.0), "the padding lane stays zero");
    }

    #[test]
    fn index_decoding_round_trips() {
        for index in 0..64 * 64 {
            assert_eq!(FaceCoefficient::from_index(index).index(), index);
        }
        assert_eq!(
            FaceCoefficient::from_index(6),
            FaceCoefficient::Detail { kind: DetailKind::AlongColumns, size: 2, row: 1, col: 0 }
        );
    }
}
