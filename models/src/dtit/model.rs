//! The DTIT model and its file, `DTIT.npz`.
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
//!
//! F and K are stored in the Haar basis over the gather square ([`crate::compress`]);
//! columns are wavelet coefficients, rows pixels (row-major, row 0 at the top) or gathers.
//! Both exclude the receiver's albedo.
//!
//! Relighting does not read these CSR matrices directly: at first use the model derives a
//! [`Transfer`] from them (compact matrices, the coarse bounce matrix; [`crate::transfer`]),
//! cached with the model. The file contract is unaffected.

use crate::compress::{truncate_rows, Keep};
use crate::error::{DtitError, Result};
use crate::gathers::{square_side, Gathers};
use crate::samples::SurfaceLocation;
use crate::transfer::{BounceSolver, Transfer};
use crate::view::ViewSamples;
use formats::npy::{NpyArray, NpyElement};
use formats::npz::{CsrMatrix, NpzReader, NpzWriter};
use formats::scene::Scene;
use std::path::Path;
use std::sync::OnceLock;

/// A precomputed direct-to-indirect transfer model of one scene and camera.
#[derive(Clone, Debug, PartialEq)]
pub struct DtitModel {
    /// `Scene::content_hash` of the scene it was built from.
    pub scene_hash: String,
    pub view: ViewSamples,
    /// Mean albedo of each pixel's samples that hit (zero where none does).
    pub pixel_albedo: Vec<[f32; 3]>,
    /// Side of the gather square (N = side²).
    pub gather_side: usize,
    pub gathers: Vec<SurfaceLocation>,
    pub gather_positions: Vec<[f32; 3]>,
    pub gather_normals: Vec<[f32; 3]>,
    pub gather_albedo: Vec<[f32; 3]>,
    pub gather_area: f64,
    /// F, pixels × N, Haar coefficients over the gather square, albedo excluded.
    pub final_gather: CsrMatrix,
    /// K, N × N, Haar coefficients over the gather square, albedo excluded (bounces > 1).
    pub bounce: Option<CsrMatrix>,
    pub bounces: usize,
    /// How relighting computes the bounces (not stored in the file).
    bounce_solver: BounceSolver,
    /// The relighting form of F and K, derived at first use.
    transfer: TransferCache,
}

/// A [`Transfer`] derived on first use. It is a function of the model, so it takes no part in
/// equality, and a clone starts empty (a clone may be changed, e.g. by
/// [`DtitModel::truncated`], before it relights).
#[derive(Default)]
struct TransferCache(OnceLock<Transfer>);

impl Clone for TransferCache {
    fn clone(&self) -> Self {
        TransferCache::default()
    }
}

impl PartialEq for TransferCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl std::fmt::Debug for TransferCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.get().is_some() { "TransferCache(ready)" } else { "TransferCache(empty)" })
    }
}

impl DtitModel {
    pub(crate) fn new(
        scene: &Scene,
        view: ViewSamples,
        pixel_albedo: Vec<[f32; 3]>,
        gathers: &Gathers,
        final_gather: CsrMatrix,
        bounce: Option<CsrMatrix>,
        bounces: usize,
    ) -> DtitModel {
        DtitModel {
            scene_hash: scene.content_hash.clone(),
            view,
            pixel_albedo,
            gather_side: gathers.side,
            gathers: gathers.locations.clone(),
            gather_positions: gathers.points.iter().map(|p| p.position.to_array()).collect(),
            gather_normals: gathers.points.iter().map(|p| p.shading_normal.to_array()).collect(),
            gather_albedo: gathers.points.iter().map(|p| p.albedo).collect(),
            gather_area: gathers.area,
            final_gather,
            bounce,
            bounces,
            bounce_solver: BounceSolver::default(),
            transfer: TransferCache::default(),
        }
    }

    /// The matrices in the form relighting uses, derived from `final_gather`, `bounce` and the
    /// albedos on the first call (about a second at 16k gathers; call it before timing frames)
    /// and cached. Change the matrices only on a fresh clone: the cache is not invalidated.
    pub fn transfer(&self) -> &Transfer {
        self.transfer.0.get_or_init(|| Transfer::new(self, self.bounce_solver))
    }

    pub fn bounce_solver(&self) -> BounceSolver {
        self.bounce_solver
    }

    /// Chooses how relighting computes the bounces (default [`BounceSolver::default`]).
    pub fn set_bounce_solver(&mut self, solver: BounceSolver) {
        if solver != self.bounce_solver {
            self.bounce_solver = solver;
            self.transfer = TransferCache::default();
        }
    }

    pub fn gather_count(&self) -> usize {
        self.gathers.len()
    }

    /// Stored coefficients of F and K together.
    pub fn nnz(&self) -> usize {
        self.final_gather.nnz() + self.bounce.as_ref().map_or(0, CsrMatrix::nnz)
    }

    /// The same model with every row of F and K re-selected by `keep` (fewer coefficients than
    /// it was built with; see [`crate::compress::truncate_rows`]).
    pub fn truncated(&self, keep: Keep) -> DtitModel {
        DtitModel {
            final_gather: truncate_rows(&self.final_gather, keep),
            bounce: self.bounce.as_ref().map(|k| truncate_rows(k, keep)),
            ..self.clone()
        }
    }

    /// Writes the archive atomically (no partial file on failure). The sidecar is the
    /// caller's (it knows the command line).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut npz = NpzWriter::new();
        add_csr(&mut npz, "", &self.final_gather);
        if let Some(k) = &self.bounce {
            add_csr(&mut npz, "bounce_", k);
        }
        npz.add("bounces", &array(vec![1], vec![self.bounces as i64]));
        npz.add_bytes_scalar("scene_hash", self.scene_hash.as_bytes());
        let v = &self.view;
        npz.add("view_shape", &array(vec![3], vec![v.height as i64, v.width as i64, v.samples_per_pixel as i64]));
        let samples = v.locations.len();
        npz.add(
            "view_triangle",
            &array(vec![samples], v.locations.iter().map(|l| l.map_or(-1, |l| l.triangle as i32)).collect()),
        );
        npz.add(
            "view_barycentric",
            &array(vec![samples, 2], v.locations.iter().flat_map(|l| l.map_or([0.0; 2], |l| [l.b1, l.b2])).collect()),
        );
        npz.add("pixel_albedo", &array(vec![v.pixels(), 3], self.pixel_albedo.concat()));
        let n = self.gathers.len();
        npz.add("gather_triangle", &array(vec![n], self.gathers.iter().map(|l| l.triangle).collect()));
        npz.add("gather_barycentric", &array(vec![n, 2], self.gathers.iter().flat_map(|l| [l.b1, l.b2]).collect()));
        npz.add("gather_position", &array(vec![n, 3], self.gather_positions.concat()));
        npz.add("gather_normal", &array(vec![n, 3], self.gather_normals.concat()));
        npz.add("gather_albedo", &array(vec![n, 3], self.gather_albedo.concat()));
        npz.add("gather_area", &array(vec![1], vec![self.gather_area]));
        Ok(npz.write(path)?)
    }

    /// Reads and checks an archive written by [`DtitModel::save`]: every member present with
    /// the right dtype and shape, the matrices valid CSR of matching sizes, all values finite.
    pub fn load(path: &Path) -> Result<DtitModel> {
        let mut npz = NpzReader::open(path)?;
        let bad = |what: String| DtitError::model(path, what);
        let final_gather = read_csr(&mut npz, path, "")?;
        let bounces = scalar_int(&mut npz, path, "bounces")?;
        let bounces = usize::try_from(bounces).ok().filter(|&b| b >= 1).ok_or_else(|| bad(format!("bounces = {bounces}")))?;
        let bounce = if bounces > 1 { Some(read_csr(&mut npz, path, "bounce_")?) } else { None };
        let scene_hash = String::from_utf8(npz.get_bytes_scalar("scene_hash")?)
            .map_err(|_| bad("scene_hash is not UTF-8".into()))?;

        let shape = integers(&mut npz, path, "view_shape")?;
        let &[height, width, spp] = shape.as_slice() else {
            return Err(bad(format!("view_shape: expected 3 values, found {shape:?}")));
        };
        let (height, width, spp) = (height.max(0) as usize, width.max(0) as usize, spp.max(0) as usize);
        let pixels = width * height;
        let samples = pixels * spp;
        let triangles: NpyArray<i32> = get_shaped(&mut npz, path, "view_triangle", &[samples])?;
        let bary: NpyArray<f32> = get_shaped(&mut npz, path, "view_barycentric", &[samples, 2])?;
        let locations = triangles
            .data
            .iter()
            .zip(bary.data.chunks_exact(2))
            .map(|(&t, b)| (t >= 0).then(|| SurfaceLocation { triangle: t as u32, b1: b[0], b2: b[1] }))
            .collect();
        let view = ViewSamples { width, height, samples_per_pixel: spp, locations };
        let pixel_albedo = triples(get_shaped(&mut npz, path, "pixel_albedo", &[pixels, 3])?);

        let n = final_gather.cols;
        let gather_side = square_side(n).map_err(|_| bad(format!("F has {n} columns, not a power of four")))?;
        let gather_triangle: NpyArray<u32> = get_shaped(&mut npz, path, "gather_triangle", &[n])?;
        let gather_bary: NpyArray<f32> = get_shaped(&mut npz, path, "gather_barycentric", &[n, 2])?;
        let gathers = gather_triangle
            .data
            .iter()
            .zip(gather_bary.data.chunks_exact(2))
            .map(|(&triangle, b)| SurfaceLocation { triangle, b1: b[0], b2: b[1] })
            .collect();
        let gather_positions = triples(get_shaped(&mut npz, path, "gather_position", &[n, 3])?);
        let gather_normals = triples(get_shaped(&mut npz, path, "gather_normal", &[n, 3])?);
        let gather_albedo = triples(get_shaped(&mut npz, path, "gather_albedo", &[n, 3])?);
        let area: NpyArray<f64> = get_shaped(&mut npz, path, "gather_area", &[1])?;
        let gather_area = area.data[0];

        if final_gather.rows != pixels {
            return Err(bad(format!("F has {} rows but the view has {width}x{height} pixels", final_gather.rows)));
        }
        if let Some(k) = &bounce {
            if k.rows != n || k.cols != n {
                return Err(bad(format!("K is {}x{}, expected {n}x{n} (the gather count)", k.rows, k.cols)));
            }
        }
        let finite = bary.data.iter().chain(&gather_bary.data).all(|v| v.is_finite())
            && pixel_albedo.iter().chain(&gather_albedo).flatten().all(|v| v.is_finite())
            && gather_area.is_finite()
            && gather_area > 0.0;
        if !finite {
            return Err(DtitError::Format(formats::FormatError::non_finite(path, "barycentric weights, albedo or gather area")));
        }
        Ok(DtitModel {
            scene_hash,
            view,
            pixel_albedo,
            gather_side,
            gathers,
            gather_positions,
            gather_normals,
            gather_albedo,
            gather_area,
            final_gather,
            bounce,
            bounces,
            bounce_solver: BounceSolver::default(),
            transfer: TransferCache::default(),
        })
    }
}

fn array<T>(shape: Vec<usize>, data: Vec<T>) -> NpyArray<T> {
    NpyArray { shape, data }
}

fn triples(a: NpyArray<f32>) -> Vec<[f32; 3]> {
    a.data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// A CSR matrix as members `<prefix>data`, `<prefix>indices`, `<prefix>indptr`,
/// `<prefix>shape` (and `format` for the unprefixed one), with scipy's index dtype choice
/// (int32 while everything fits).
fn add_csr(npz: &mut NpzWriter, prefix: &str, m: &CsrMatrix) {
    let fits_i32 = [m.rows, m.cols, m.nnz()].iter().all(|&n| n <= i32::MAX as usize);
    let name = |member: &str| format!("{prefix}{member}");
    if fits_i32 {
        npz.add(&name("indices"), &array(vec![m.nnz()], m.indices.iter().map(|&c| c as i32).collect()));
        npz.add(&name("indptr"), &array(vec![m.rows + 1], m.indptr.iter().map(|&p| p as i32).collect()));
    } else {
        npz.add(&name("indices"), &array(vec![m.nnz()], m.indices.iter().map(|&c| i64::from(c)).collect()));
        npz.add(&name("indptr"), &array(vec![m.rows + 1], m.indptr.iter().map(|&p| p as i64).collect()));
    }
    if prefix.is_empty() {
        npz.add_bytes_scalar("format", b"csr");
    }
    npz.add(&name("shape"), &array(vec![2], vec![m.rows as i64, m.cols as i64]));
    npz.add(&name("data"), &array(vec![m.nnz()], m.data.clone()));
}

fn read_csr(npz: &mut NpzReader, path: &Path, prefix: &str) -> Result<CsrMatrix> {
    let name = |member: &str| format!("{prefix}{member}");
    if prefix.is_empty() {
        let format = npz.get_bytes_scalar("format")?;
        if format != b"csr" {
            return Err(DtitError::model(path, format!("F is stored as '{}', not csr", String::from_utf8_lossy(&format))));
        }
    }
    let shape = integers(npz, path, &name("shape"))?;
    let &[rows, cols] = shape.as_slice() else {
        return Err(DtitError::model(path, format!("{}: expected 2 dimensions, found {shape:?}", name("shape"))));
    };
    let to_usize = |v: i64, what: &str| {
        usize::try_from(v).map_err(|_| DtitError::model(path, format!("{}: negative value {v}", name(what))))
    };
    let indptr = integers(npz, path, &name("indptr"))?.into_iter().map(|v| to_usize(v, "indptr")).collect::<Result<_>>()?;
    let indices = integers(npz, path, &name("indices"))?
        .into_iter()
        .map(|v| u32::try_from(v).map_err(|_| DtitError::model(path, format!("{}: bad column {v}", name("indices")))))
        .collect::<Result<_>>()?;
    let data: NpyArray<f32> = npz.get(&name("data"))?;
    let m = CsrMatrix { rows: to_usize(rows, "shape")?, cols: to_usize(cols, "shape")?, indptr, indices, data: data.data };
    m.validate(path)?;
    if m.data.iter().any(|v| !v.is_finite()) {
        return Err(DtitError::Format(formats::FormatError::non_finite(path, name("data"))));
    }
    Ok(m)
}

/// A 1-D integer member stored as int32 or int64.
fn integers(npz: &mut NpzReader, path: &Path, name: &str) -> Result<Vec<i64>> {
    let header = npz.header(name)?;
    let data = match header.descr.as_str() {
        "<i4" => npz.get::<i32>(name)?.data.into_iter().map(i64::from).collect(),
        "<i8" => npz.get::<i64>(name)?.data,
        other => return Err(DtitError::model(path, format!("{name}: expected int32 or int64, found {other}"))),
    };
    Ok(data)
}

fn scalar_int(npz: &mut NpzReader, path: &Path, name: &str) -> Result<i64> {
    match integers(npz, path, name)?.as_slice() {
        &[v] => Ok(v),
        other => Err(DtitError::model(path, format!("{name}: expected one value, found {}", other.len()))),
    }
}

/// A member of element type T with exactly `shape`.
fn get_shaped<T: NpyElement>(npz: &mut NpzReader, path: &Path, name: &str, shape: &[usize]) -> Result<NpyArray<T>> {
    let a: NpyArray<T> = npz.get(name)?;
    if a.shape != shape {
        return Err(DtitError::model(path, format!("{name}: shape {:?}, expected {shape:?}", a.shape)));
    }
    Ok(a)
}
