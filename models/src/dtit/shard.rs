//! Shards of a DTIT precompute (`dtit-build --shard I/K`, `--row-range A..B`;
//! [`formats::shard`]) and [`merge`], which joins them into the bytes of the whole run's model.
//! It lives beside the model, not in `dtit-build`, because `shard-merge` calls it and no tool
//! crate depends on another.
//!
//! ## Rows
//!
//! The job's rows (unit `rows`) are F's pixel rows, then — only when `--bounces` > 1 — K's
//! gather rows: row r < P = width·height is pixel r (row-major, row 0 at the top), row P + g
//! is gather g (gather order, the square's row-major order), P + N rows in all. A row's bytes
//! depend only on its index and the seed: each F or K row is computed alone into a zeroed
//! dense row and compressed alone, and the gathers (`dtit-build`'s `gathers::place`: one
//! random stream per gather, then a deterministic ordering) and the view samples
//! ([`super::trace_view`]: one stream per pixel) that they read are the whole job's,
//! recomputed by every shard.
//!
//! ## A shard's file
//!
//! A `.npz` holding exactly what its rows contribute to the model, plus what every shard
//! shares, so that [`merge`] concatenates and never recomputes:
//!
//! | member | dtype, shape | meaning |
//! |---|---|---|
//! | `data`, `indices`, `indptr`, `format`, `shape` | scipy CSR, p × N | F's rows of the shard's p pixels |
//! | `bounce_data`, `bounce_indices`, `bounce_indptr`, `bounce_shape` | CSR, q × N | K's rows of its q gathers (only when bounces > 1) |
//! | `bounces` | int64 (1,) | as in the model |
//! | `scene_hash` | 0-d `\|S` | as in the model |
//! | `view_shape` | int64 (3,) | the whole view: height, width, samples per pixel |
//! | `shard_rows` | int64 (3,) | start, end, total: the job rows it holds |
//! | `view_triangle`, `view_barycentric` | int32 (p·S,), float32 (p·S, 2) | the view samples of its pixels |
//! | `pixel_albedo` | float32 (p, 3) | the albedo of its pixels |
//! | `gather_triangle`, `gather_barycentric`, `gather_position`, `gather_normal`, `gather_albedo`, `gather_area` | as in the model, all N | the gathers (every shard's are the same; the merge checks it) |
//! | `gather_footprint_triangle`, `gather_footprint_barycentric` | as in the model (optional) | the gathers' footprint points, all N·M (the same in every shard) |
//!
//! A shard may hold no row (more shards than rows): its matrices have 0 rows. Its sidecar is
//! the whole run's, with a [`formats::shard::ShardInfo`] (unit `rows`).

use super::{DtitModel, StoredGathers, SurfaceLocation, ViewSamples};
use crate::error::{ModelError, Result};
use formats::npy::NpyArray;
use formats::npz::{CsrMatrix, NpzReader, NpzWriter};
use formats::schema::dtit::{gather_square_side, ViewShape};
use formats::FormatError;
use std::ops::Range;
use std::path::Path;

/// The unit of a DTIT shard's rows, as its sidecar records it.
pub const UNIT: &str = "rows";

/// How a job's rows divide into F's pixel rows and K's gather rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JobRows {
    pub pixels: usize,
    /// Gather rows: the gather count when the model has K (bounces > 1), else 0.
    pub gathers: usize,
}

impl JobRows {
    /// The rows of a job of `pixels` pixels, `gathers` gathers and `bounces` bounces.
    pub fn new(pixels: usize, gathers: usize, bounces: usize) -> JobRows {
        JobRows { pixels, gathers: if bounces > 1 { gathers } else { 0 } }
    }

    pub fn total(&self) -> usize {
        self.pixels + self.gathers
    }

    /// Job rows `rows` as (pixels, gathers) they cover, each numbered from 0.
    pub fn split(&self, rows: &Range<usize>) -> (Range<usize>, Range<usize>) {
        let clamp = |r: usize| r.min(self.pixels);
        let pixels = clamp(rows.start)..clamp(rows.end);
        let gather = |r: usize| r.saturating_sub(self.pixels).min(self.gathers);
        (pixels, gather(rows.start)..gather(rows.end))
    }
}

/// What rows `rows` of a job contribute to its model (the file layout is the module's).
#[derive(Clone, Debug, PartialEq)]
pub struct DtitShard {
    /// The job rows held, of `total_rows`.
    pub rows: Range<usize>,
    pub total_rows: usize,
    pub scene_hash: String,
    /// The whole view.
    pub view: ViewShape,
    /// The view samples of the shard's pixels (pixel-major).
    pub view_locations: Vec<Option<SurfaceLocation>>,
    pub pixel_albedo: Vec<[f32; 3]>,
    /// All the gathers.
    pub gathers: StoredGathers,
    /// All the gathers' footprint points ([`DtitModel::gather_footprint`]; empty for none).
    pub gather_footprint: Vec<SurfaceLocation>,
    /// F's rows of the shard's pixels.
    pub final_gather: CsrMatrix,
    /// K's rows of the shard's gathers (`Some` exactly when `bounces` > 1).
    pub bounce: Option<CsrMatrix>,
    pub bounces: usize,
}

impl DtitShard {
    fn job(&self) -> JobRows {
        JobRows { pixels: self.view.pixels(), gathers: if self.bounces > 1 { self.gathers.locations.len() } else { 0 } }
    }

    /// The model, when the shard holds every row (a whole run); `None` otherwise.
    pub fn into_model(self) -> Option<DtitModel> {
        (self.rows == (0..self.total_rows)).then(|| Join::start(self).model())
    }

    /// Writes the shard atomically (no partial file on failure).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut npz = NpzWriter::new();
        npz.add_csr("", &self.final_gather);
        if let Some(k) = &self.bounce {
            npz.add_csr("bounce_", k);
        }
        npz.add_slice("bounces", &[1], &[self.bounces as i64]);
        npz.add_bytes_scalar("scene_hash", self.scene_hash.as_bytes());
        let v = &self.view;
        npz.add_slice("view_shape", &[3], &[v.height as i64, v.width as i64, v.samples_per_pixel as i64]);
        npz.add_slice("shard_rows", &[3], &[self.rows.start as i64, self.rows.end as i64, self.total_rows as i64]);
        let samples = self.view_locations.len();
        let triangles: Vec<i32> = self.view_locations.iter().map(|l| l.map_or(-1, |l| l.triangle as i32)).collect();
        let barycentric: Vec<[f32; 2]> =
            self.view_locations.iter().map(|l| l.map_or([0.0; 2], |l| [l.b1, l.b2])).collect();
        npz.add_slice("view_triangle", &[samples], &triangles);
        npz.add_slice("view_barycentric", &[samples, 2], barycentric.as_flattened());
        npz.add_slice("pixel_albedo", &[self.pixel_albedo.len(), 3], self.pixel_albedo.as_flattened());
        let g = &self.gathers;
        let n = g.locations.len();
        let triangle: Vec<u32> = g.locations.iter().map(|l| l.triangle).collect();
        let barycentric: Vec<[f32; 2]> = g.locations.iter().map(|l| [l.b1, l.b2]).collect();
        npz.add_slice("gather_triangle", &[n], &triangle);
        npz.add_slice("gather_barycentric", &[n, 2], barycentric.as_flattened());
        npz.add_slice("gather_position", &[n, 3], g.positions.as_flattened());
        npz.add_slice("gather_normal", &[n, 3], g.normals.as_flattened());
        npz.add_slice("gather_albedo", &[n, 3], g.albedo.as_flattened());
        npz.add_slice("gather_area", &[1], &[g.area]);
        if !self.gather_footprint.is_empty() {
            let len = self.gather_footprint.len();
            let triangle: Vec<u32> = self.gather_footprint.iter().map(|l| l.triangle).collect();
            let barycentric: Vec<[f32; 2]> = self.gather_footprint.iter().map(|l| [l.b1, l.b2]).collect();
            npz.add_slice("gather_footprint_triangle", &[len], &triangle);
            npz.add_slice("gather_footprint_barycentric", &[len, 2], barycentric.as_flattened());
        }
        Ok(npz.write(path)?)
    }

    /// Reads and checks a shard written by [`DtitShard::save`]: every member present with the
    /// dtype and shape its rows imply, the matrices valid CSR, the values finite.
    pub fn load(path: &Path) -> Result<DtitShard> {
        let bad = |what: String| ModelError::Format(FormatError::invalid(path, what));
        let mut npz = NpzReader::open(path)?;
        let ints = |npz: &mut NpzReader, name: &str, len: usize| -> Result<Vec<i64>> {
            let a: NpyArray<i64> = npz.get(name)?;
            if a.shape != [len] {
                return Err(bad(format!("{name}: shape {:?}, expected [{len}]", a.shape)));
            }
            Ok(a.data)
        };
        let count = |name: &str, v: i64| usize::try_from(v).map_err(|_| bad(format!("{name} holds {v}")));
        let [start, end, total] = ints(&mut npz, "shard_rows", 3)?[..] else { unreachable!("shape checked") };
        let (start, end, total) = (count("shard_rows", start)?, count("shard_rows", end)?, count("shard_rows", total)?);
        if start > end || end > total {
            return Err(bad(format!("shard_rows: rows {start}..{end} of {total}")));
        }
        let bounces = count("bounces", ints(&mut npz, "bounces", 1)?[0])?;
        if bounces == 0 {
            return Err(bad("bounces = 0".into()));
        }
        let [height, width, spp] = ints(&mut npz, "view_shape", 3)?[..] else { unreachable!("shape checked") };
        let view = ViewShape {
            width: count("view_shape", width)?,
            height: count("view_shape", height)?,
            samples_per_pixel: count("view_shape", spp)?,
        };
        let final_gather = npz.csr("")?;
        let n = final_gather.cols;
        if gather_square_side(n).is_none() {
            return Err(bad(format!("F has {n} columns, not a power of four")));
        }
        let bounce = if bounces > 1 { Some(npz.csr("bounce_")?) } else { None };
        let pixels =
            view.width.checked_mul(view.height).filter(|p| p.checked_mul(view.samples_per_pixel.max(3)).is_some());
        let Some(pixels) = pixels else {
            return Err(bad(format!("view_shape {width}×{height}×{spp} is more than this machine can count")));
        };
        let job = JobRows { pixels, gathers: if bounces > 1 { n } else { 0 } };
        if job.total() != total {
            return Err(bad(format!(
                "shard_rows: a total of {total} rows, but the job has {} ({pixels} pixels{})",
                job.total(),
                if bounces > 1 { format!(" + {n} gathers") } else { String::new() }
            )));
        }
        let (pixel_rows, gather_rows) = job.split(&(start..end));
        if final_gather.rows != pixel_rows.len() {
            return Err(bad(format!(
                "F has {} rows, rows {start}..{end} hold {} pixels",
                final_gather.rows,
                pixel_rows.len()
            )));
        }
        if let Some(k) = &bounce {
            if k.rows != gather_rows.len() || k.cols != n {
                return Err(bad(format!(
                    "K is {}×{}, rows {start}..{end} hold {} gathers of {n}",
                    k.rows,
                    k.cols,
                    gather_rows.len()
                )));
            }
        }
        let scene_hash = String::from_utf8(npz.get_bytes_scalar("scene_hash")?)
            .map_err(|_| bad("scene_hash is not UTF-8".into()))?;
        let samples = pixel_rows.len() * view.samples_per_pixel;
        let view_triangle: Vec<i32> = shaped(&mut npz, path, "view_triangle", &[samples])?;
        let view_barycentric = pairs(shaped(&mut npz, path, "view_barycentric", &[samples, 2])?);
        let pixel_albedo = triples(shaped(&mut npz, path, "pixel_albedo", &[pixel_rows.len(), 3])?);
        let gather_triangle: Vec<u32> = shaped(&mut npz, path, "gather_triangle", &[n])?;
        let gather_barycentric = pairs(shaped(&mut npz, path, "gather_barycentric", &[n, 2])?);
        let positions = triples(shaped(&mut npz, path, "gather_position", &[n, 3])?);
        let normals = triples(shaped(&mut npz, path, "gather_normal", &[n, 3])?);
        let albedo = triples(shaped(&mut npz, path, "gather_albedo", &[n, 3])?);
        let area: Vec<f64> = shaped(&mut npz, path, "gather_area", &[1])?;
        let gather_footprint = formats::schema::dtit::read_footprint(&mut npz, path, n)?.map_or_else(Vec::new, |f| {
            f.triangle
                .iter()
                .zip(f.barycentric.iter())
                .map(|(&triangle, b)| SurfaceLocation { triangle, b1: b[0], b2: b[1] })
                .collect()
        });
        let finite = view_barycentric.iter().chain(&gather_barycentric).flatten().all(|v| v.is_finite())
            && pixel_albedo.iter().chain(&albedo).chain(&positions).chain(&normals).flatten().all(|v| v.is_finite())
            && area[0].is_finite()
            && area[0] > 0.0;
        if !finite {
            return Err(FormatError::non_finite(path, "barycentric weights, albedo, gather geometry or area").into());
        }
        if let Some(&t) = view_triangle.iter().find(|&&t| t < -1) {
            return Err(bad(format!("view_triangle holds {t} (a triangle, or −1 where the ray escaped)")));
        }
        let view_locations = view_triangle
            .iter()
            .zip(&view_barycentric)
            .map(|(&t, b)| (t >= 0).then(|| SurfaceLocation { triangle: t as u32, b1: b[0], b2: b[1] }))
            .collect();
        let locations = gather_triangle
            .iter()
            .zip(&gather_barycentric)
            .map(|(&triangle, b)| SurfaceLocation { triangle, b1: b[0], b2: b[1] })
            .collect();
        let side = gather_square_side(n).expect("checked above");
        Ok(DtitShard {
            rows: start..end,
            total_rows: total,
            scene_hash,
            view,
            view_locations,
            pixel_albedo,
            gathers: StoredGathers { side, locations, positions, normals, albedo, area: area[0] },
            gather_footprint,
            final_gather,
            bounce,
            bounces,
        })
    }
}

/// What [`merge`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Merged {
    /// Job rows joined (pixels, then gathers when bounces > 1).
    pub rows: usize,
    pub final_gather_nnz: usize,
    pub bounce_nnz: usize,
}

/// Joins the shards of one job, given in row order (checked: their rows must tile the job's
/// from 0, and they must agree on the scene, view, bounces and gathers), into the model the
/// whole run writes, byte for byte, written atomically to `out`. One shard is read at a time;
/// the model is held whole (as the whole run holds it). `shard-merge` checks the sidecars
/// (job digests, coverage, content hashes) first and orders the shards; errors here name the
/// shard file.
pub fn merge(shards: &[&Path], out: &Path) -> Result<Merged> {
    let Some((&first, rest)) = shards.split_first() else {
        return Err(ModelError::Parameter("no DTIT shard to merge".into()));
    };
    let part = DtitShard::load(first)?;
    if part.rows.start != 0 {
        let (start, end) = (part.rows.start, part.rows.end);
        let what = format!("the first shard holds rows {start}..{end}: rows 0..{start} are missing");
        return Err(FormatError::invalid(first, what).into());
    }
    let mut join = Join::start(part);
    for &path in rest {
        join.push(DtitShard::load(path)?, path)?;
    }
    let last = shards[shards.len() - 1];
    let (end, total) = (join.end(), join.first.total_rows);
    if end != total {
        let what = format!("the last shard ends at row {end} of {total}: rows {end}..{total} are missing");
        return Err(FormatError::invalid(last, what).into());
    }
    let model = join.model();
    model.save(out)?;
    Ok(Merged {
        rows: join_rows(&model),
        final_gather_nnz: model.final_gather.nnz(),
        bounce_nnz: model.bounce.as_ref().map_or(0, CsrMatrix::nnz),
    })
}

fn join_rows(model: &DtitModel) -> usize {
    model.final_gather.rows + model.bounce.as_ref().map_or(0, |k| k.rows)
}

/// The model being joined: the first shard, whose shared parts every later one must equal,
/// with the rows of the later ones appended.
/// The job rows joined so far are `first.rows` = 0..end.
struct Join {
    first: DtitShard,
}

impl Join {
    fn start(first: DtitShard) -> Join {
        Join { first }
    }

    fn end(&self) -> usize {
        self.first.rows.end
    }

    fn push(&mut self, part: DtitShard, path: &Path) -> Result<()> {
        let mismatch = |what: String| Err(FormatError::invalid(path, what).into());
        let f = &self.first;
        if part.total_rows != f.total_rows {
            return mismatch(format!("a job of {} rows, the first shard's has {}", part.total_rows, f.total_rows));
        }
        let end = self.end();
        if part.rows.start != end {
            return mismatch(format!(
                "rows {}..{} follow shards that end at row {}: {} (shards are merged in row order)",
                part.rows.start,
                part.rows.end,
                end,
                if part.rows.start > end {
                    format!("rows {end}..{} are missing", part.rows.start)
                } else {
                    format!("rows {}..{} are held twice", part.rows.start, end.min(part.rows.end))
                }
            ));
        }
        if part.scene_hash != f.scene_hash || part.view != f.view || part.bounces != f.bounces {
            return mismatch("another scene, view or bounce count than the first shard's: not the same job".into());
        }
        if part.gathers != f.gathers || part.gather_footprint != f.gather_footprint {
            return mismatch("other gathers than the first shard's: not the same job (or another build)".into());
        }
        let first = &mut self.first;
        append_rows(&mut first.final_gather, &part.final_gather);
        if let (Some(k), Some(more)) = (&mut first.bounce, &part.bounce) {
            append_rows(k, more);
        }
        first.view_locations.extend(part.view_locations);
        first.pixel_albedo.extend(part.pixel_albedo);
        first.rows.end = part.rows.end;
        Ok(())
    }

    /// The model of the rows joined (all of them, as the callers check).
    fn model(self) -> DtitModel {
        let s = self.first;
        debug_assert_eq!(s.job().total(), s.total_rows);
        let view = ViewSamples {
            width: s.view.width,
            height: s.view.height,
            samples_per_pixel: s.view.samples_per_pixel,
            locations: s.view_locations,
        };
        DtitModel::new(s.scene_hash, view, s.pixel_albedo, s.gathers, s.final_gather, s.bounce, s.bounces)
            .with_footprint(s.gather_footprint)
    }
}

/// Appends `more`'s rows below `m`'s (same column count, checked when read).
fn append_rows(m: &mut CsrMatrix, more: &CsrMatrix) {
    let base = m.nnz();
    m.indptr.extend(more.indptr[1..].iter().map(|p| p + base));
    m.indices.extend_from_slice(&more.indices);
    m.data.extend_from_slice(&more.data);
    m.rows += more.rows;
}

fn shaped<T: formats::npy::NpyElement>(
    npz: &mut NpzReader,
    path: &Path,
    name: &str,
    shape: &[usize],
) -> Result<Vec<T>> {
    let a: NpyArray<T> = npz.get(name)?;
    if a.shape != shape {
        return Err(FormatError::invalid(path, format!("{name}: shape {:?}, expected {shape:?}", a.shape)).into());
    }
    Ok(a.data)
}

fn pairs(data: Vec<f32>) -> Vec<[f32; 2]> {
    data.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

fn triples(data: Vec<f32>) -> Vec<[f32; 3]> {
    data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}
