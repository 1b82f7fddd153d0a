//! Direct-to-indirect transfer models (`kind: "dtit"`, written by `dtit-build`; Hašan,
//! Pellacini and Bala 2006).
//!
//! The archive is the final-gather matrix F in the exact layout of `scipy.sparse.save_npz`
//! (members `data`, `indices`, `indptr`, `format`, `shape`: `scipy.sparse.load_npz` reads F
//! and ignores the rest), plus:
//!
//! | member | dtype, shape | meaning |
//! |---|---|---|
//! | `bounce_data`, `bounce_indices`, `bounce_indptr`, `bounce_shape` | as F's | K, gathers × gathers (only when bounces > 1) |
//! | `bounces` | int64 (1,) | light bounces the model carries (1 = final gather only) |
//! | `scene_hash` | 0-d `\|S` | `Scene::content_hash` of the scene it was built from |
//! | `view_shape` | int64 (3,) | height, width, samples per pixel |
//! | `view_triangle` | int32 (P·S,) | triangle hit by each view sample, −1 where the ray escaped |
//! | `view_barycentric` | float32 (P·S, 2) | its barycentric weights b1, b2 |
//! | `pixel_albedo` | float32 (P, 3) | mean albedo of each pixel's samples that hit |
//! | `gather_triangle` | uint32 (N,) | triangle of each gather (gather order = the √N×√N square, row-major) |
//! | `gather_barycentric` | float32 (N, 2) | its barycentric weights b1, b2 |
//! | `gather_position`, `gather_normal`, `gather_albedo` | float32 (N, 3) | the gather points (for inspection; relight rebuilds them from the locations) |
//! | `gather_area` | float64 (1,) | area each gather stands for |
//! | `gather_footprint_triangle` | uint32 (N·M,) | optional (`dtit-build --gather-footprint M`, M > 1): M points of each gather's stratum, gather-major, at which relighting averages the gather's direct light |
//! | `gather_footprint_barycentric` | float32 (N·M, 2) | their barycentric weights b1, b2 (present exactly when the triangles are) |
//!
//! F and K are stored in the Haar basis over the gather square ([`crate::haar`]); columns are
//! wavelet coefficients, rows pixels (row-major, row 0 at the top) or gathers. Both exclude the
//! receiver's albedo.

use crate::npy::{NpyArray, NpyElement};
use crate::npz::{CsrMatrix, NpzReader, NpzWriter};
use crate::FormatError;
use std::borrow::Cow;
use std::path::Path;

/// The view the samples were cast for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewShape {
    pub width: usize,
    pub height: usize,
    pub samples_per_pixel: usize,
}

impl ViewShape {
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }
    pub fn samples(&self) -> usize {
        self.pixels() * self.samples_per_pixel
    }
}

/// The members of a DTIT archive: borrowed to write, owned when read.
#[derive(Clone, Debug, PartialEq)]
pub struct DtitArchive<'a> {
    /// F, pixels × N.
    pub final_gather: Cow<'a, CsrMatrix>,
    /// K, N × N (stored only when `bounces` > 1).
    pub bounce: Option<Cow<'a, CsrMatrix>>,
    pub bounces: usize,
    pub scene_hash: Cow<'a, str>,
    pub view: ViewShape,
    /// Per view sample (pixel-major), its triangle or −1.
    pub view_triangle: Cow<'a, [i32]>,
    pub view_barycentric: Cow<'a, [[f32; 2]]>,
    pub pixel_albedo: Cow<'a, [[f32; 3]]>,
    pub gather_triangle: Cow<'a, [u32]>,
    pub gather_barycentric: Cow<'a, [[f32; 2]]>,
    pub gather_position: Cow<'a, [[f32; 3]]>,
    pub gather_normal: Cow<'a, [[f32; 3]]>,
    pub gather_albedo: Cow<'a, [[f32; 3]]>,
    pub gather_area: f64,
    /// M > 1 points of every gather's stratum (gather-major), or `None` (the gather point
    /// alone stands for its stratum).
    pub gather_footprint: Option<GatherFootprint<'a>>,
}

/// Points of each gather's stratum at which relighting averages its direct light: point j of
/// gather g is entry g·M + j.
#[derive(Clone, Debug, PartialEq)]
pub struct GatherFootprint<'a> {
    pub triangle: Cow<'a, [u32]>,
    pub barycentric: Cow<'a, [[f32; 2]]>,
}

/// The side √N of the gather square of N gathers, or `None` unless N is a power of four.
pub fn gather_square_side(count: usize) -> Option<usize> {
    if count == 0 || !count.is_power_of_two() || !count.trailing_zeros().is_multiple_of(2) {
        return None;
    }
    Some(1 << (count.trailing_zeros() / 2))
}

impl DtitArchive<'_> {
    /// Side of the gather square (F's columns are its N = side² Haar coefficients).
    pub fn gather_side(&self) -> usize {
        gather_square_side(self.final_gather.cols).expect("checked when read, and when built by dtit-build")
    }

    /// Writes the archive atomically (no partial file on failure).
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        let mut npz = NpzWriter::new();
        npz.add_csr("", &self.final_gather);
        if let Some(k) = &self.bounce {
            npz.add_csr("bounce_", k);
        }
        npz.add_slice("bounces", &[1], &[self.bounces as i64]);
        npz.add_bytes_scalar("scene_hash", self.scene_hash.as_bytes());
        let v = &self.view;
        npz.add_slice("view_shape", &[3], &[v.height as i64, v.width as i64, v.samples_per_pixel as i64]);
        let samples = self.view_triangle.len();
        npz.add_slice("view_triangle", &[samples], &self.view_triangle);
        npz.add_slice("view_barycentric", &[samples, 2], self.view_barycentric.as_flattened());
        npz.add_slice("pixel_albedo", &[v.pixels(), 3], self.pixel_albedo.as_flattened());
        let n = self.gather_triangle.len();
        npz.add_slice("gather_triangle", &[n], &self.gather_triangle);
        npz.add_slice("gather_barycentric", &[n, 2], self.gather_barycentric.as_flattened());
        npz.add_slice("gather_position", &[n, 3], self.gather_position.as_flattened());
        npz.add_slice("gather_normal", &[n, 3], self.gather_normal.as_flattened());
        npz.add_slice("gather_albedo", &[n, 3], self.gather_albedo.as_flattened());
        npz.add_slice("gather_area", &[1], &[self.gather_area]);
        if let Some(f) = &self.gather_footprint {
            let len = f.triangle.len();
            npz.add_slice("gather_footprint_triangle", &[len], &f.triangle);
            npz.add_slice("gather_footprint_barycentric", &[len, 2], f.barycentric.as_flattened());
        }
        npz.write(path)
    }

    /// Reads and checks an archive written by [`DtitArchive::write`]: every member present with
    /// the right dtype and shape, the matrices valid CSR of matching sizes (N a power of four),
    /// all values finite.
    pub fn read(path: &Path) -> crate::Result<DtitArchive<'static>> {
        let mut npz = NpzReader::open(path)?;
        let bad = |what: String| FormatError::invalid(path, what);
        let final_gather = npz.csr("")?;
        let bounces = scalar_int(&mut npz, path, "bounces")?;
        let bounces =
            usize::try_from(bounces).ok().filter(|&b| b >= 1).ok_or_else(|| bad(format!("bounces = {bounces}")))?;
        let bounce = if bounces > 1 { Some(npz.csr("bounce_")?) } else { None };
        let scene_hash = String::from_utf8(npz.get_bytes_scalar("scene_hash")?)
            .map_err(|_| bad("scene_hash is not UTF-8".into()))?;

        let shape = npz.get_integers("view_shape")?.data;
        let &[height, width, spp] = shape.as_slice() else {
            return Err(bad(format!("view_shape: expected 3 values, found {shape:?}")));
        };
        let view = ViewShape {
            width: width.max(0) as usize,
            height: height.max(0) as usize,
            samples_per_pixel: spp.max(0) as usize,
        };
        // Checked here: every later use multiplies them unchecked.
        let sizes = view.width.checked_mul(view.height).and_then(|p| Some((p, p.checked_mul(view.samples_per_pixel)?)));
        let Some((pixels, samples)) = sizes.filter(|&(_, s)| s.checked_mul(3).is_some()) else {
            return Err(bad(format!("view_shape {shape:?} has more samples than this machine can count")));
        };
        let view_triangle: NpyArray<i32> = get_shaped(&mut npz, path, "view_triangle", &[samples])?;
        let view_barycentric = pairs(get_shaped(&mut npz, path, "view_barycentric", &[samples, 2])?);
        let pixel_albedo = triples(get_shaped(&mut npz, path, "pixel_albedo", &[pixels, 3])?);

        let n = final_gather.cols;
        if gather_square_side(n).is_none() {
            return Err(bad(format!("F has {n} columns, not a power of four")));
        }
        let gather_triangle: NpyArray<u32> = get_shaped(&mut npz, path, "gather_triangle", &[n])?;
        let gather_barycentric = pairs(get_shaped(&mut npz, path, "gather_barycentric", &[n, 2])?);
        let gather_position = triples(get_shaped(&mut npz, path, "gather_position", &[n, 3])?);
        let gather_normal = triples(get_shaped(&mut npz, path, "gather_normal", &[n, 3])?);
        let gather_albedo = triples(get_shaped(&mut npz, path, "gather_albedo", &[n, 3])?);
        let area: NpyArray<f64> = get_shaped(&mut npz, path, "gather_area", &[1])?;
        let gather_area = area.data[0];
        let gather_footprint = read_footprint(&mut npz, path, n)?;

        if final_gather.rows != pixels {
            return Err(bad(format!(
                "F has {} rows but the view has {}x{} pixels",
                final_gather.rows, view.width, view.height
            )));
        }
        if let Some(k) = &bounce {
            if k.rows != n || k.cols != n {
                return Err(bad(format!("K is {}x{}, expected {n}x{n} (the gather count)", k.rows, k.cols)));
            }
        }
        let finite = view_barycentric.iter().chain(&gather_barycentric).flatten().all(|v| v.is_finite())
            && pixel_albedo.iter().chain(&gather_albedo).flatten().all(|v| v.is_finite())
            && gather_area.is_finite()
            && gather_area > 0.0;
        if !finite {
            return Err(FormatError::non_finite(path, "barycentric weights, albedo or gather area"));
        }
        Ok(DtitArchive {
            final_gather: Cow::Owned(final_gather),
            bounce: bounce.map(Cow::Owned),
            bounces,
            scene_hash: Cow::Owned(scene_hash),
            view,
            view_triangle: Cow::Owned(view_triangle.data),
            view_barycentric: Cow::Owned(view_barycentric),
            pixel_albedo: Cow::Owned(pixel_albedo),
            gather_triangle: Cow::Owned(gather_triangle.data),
            gather_barycentric: Cow::Owned(gather_barycentric),
            gather_position: Cow::Owned(gather_position),
            gather_normal: Cow::Owned(gather_normal),
            gather_albedo: Cow::Owned(gather_albedo),
            gather_area,
            gather_footprint,
        })
    }
}

/// The optional footprint members of a model or shard archive with N = `n` gathers: both or
/// neither, M = len / N ≥ 2 points per gather, finite weights.
pub fn read_footprint(npz: &mut NpzReader, path: &Path, n: usize) -> crate::Result<Option<GatherFootprint<'static>>> {
    let names = npz.names();
    let has = |name: &str| names.iter().any(|m| m == name);
    let (triangle, barycentric) = ("gather_footprint_triangle", "gather_footprint_barycentric");
    match (has(triangle), has(barycentric)) {
        (false, false) => return Ok(None),
        (true, true) => {}
        _ => return Err(FormatError::invalid(path, format!("{triangle} and {barycentric} come together"))),
    }
    let t: NpyArray<u32> = npz.get(triangle)?;
    let len = t.data.len();
    if t.shape != [len] || len == 0 || !len.is_multiple_of(n) || len / n < 2 {
        return Err(FormatError::invalid(
            path,
            format!("{triangle}: shape {:?}, expected M·{n} points (M ≥ 2 per gather)", t.shape),
        ));
    }
    let b = pairs(get_shaped(npz, path, barycentric, &[len, 2])?);
    if !b.iter().flatten().all(|v| v.is_finite()) {
        return Err(FormatError::non_finite(path, barycentric));
    }
    Ok(Some(GatherFootprint { triangle: Cow::Owned(t.data), barycentric: Cow::Owned(b) }))
}

fn pairs(a: NpyArray<f32>) -> Vec<[f32; 2]> {
    a.data.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

fn triples(a: NpyArray<f32>) -> Vec<[f32; 3]> {
    a.data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

fn scalar_int(npz: &mut NpzReader, path: &Path, name: &str) -> crate::Result<i64> {
    match npz.get_integers(name)?.data.as_slice() {
        &[v] => Ok(v),
        other => Err(FormatError::invalid(path, format!("{name}: expected one value, found {}", other.len()))),
    }
}

/// A member of element type T with exactly `shape`.
fn get_shaped<T: NpyElement>(
    npz: &mut NpzReader,
    path: &Path,
    name: &str,
    shape: &[usize],
) -> crate::Result<NpyArray<T>> {
    let a: NpyArray<T> = npz.get(name)?;
    if a.shape != shape {
        return Err(FormatError::invalid(path, format!("{name}: shape {:?}, expected {shape:?}", a.shape)));
    }
    Ok(a)
}
