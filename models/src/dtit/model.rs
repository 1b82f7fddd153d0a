//! The DTIT model: what `DTIT.npz` holds ([`formats::schema::dtit`]) as relighting reads it.
//! A model is file data — the view samples, the gathers and the transfer matrices F and K in
//! the Haar basis over the gather square, both excluding albedo; binding it to its scene
//! ([`DtitModel::bind`], [`crate::dtit::relight`]) rebuilds the sample points.
//!
//! Relighting does not read the CSR matrices directly: at first use the model derives a
//! [`Transfer`] from them (compact matrices, the coarse bounce matrix; [`crate::dtit::transfer`]),
//! cached with the model. The file contract is unaffected.

use super::samples::SurfaceLocation;
use super::transfer::{BounceSolver, Transfer};
use super::view::ViewSamples;
use crate::error::Result;
use formats::npz::CsrMatrix;
use formats::schema::dtit::{DtitArchive, GatherFootprint, ViewShape};
use formats::sparse::{truncate_rows, EnergySearch, KeepRule};
use formats::FormatError;
use std::borrow::Cow;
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
    /// M > 1 points of each gather's stratum, gather-major (point j of gather g at g·M + j),
    /// where relighting averages the gather's direct light ([`DtitModel::footprint_points`]);
    /// empty: the gather point alone.
    pub gather_footprint: Vec<SurfaceLocation>,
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

/// The gather samples as a model stores them, in gather order (row-major on the square).
#[derive(Clone, Debug, PartialEq)]
pub struct StoredGathers {
    /// Side of the square: N = side².
    pub side: usize,
    pub locations: Vec<SurfaceLocation>,
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub albedo: Vec<[f32; 3]>,
    /// Area each gather stands for.
    pub area: f64,
}

impl DtitModel {
    /// A model of the scene with content hash `scene_hash` (as the precompute made it).
    pub fn new(
        scene_hash: String,
        view: ViewSamples,
        pixel_albedo: Vec<[f32; 3]>,
        gathers: StoredGathers,
        final_gather: CsrMatrix,
        bounce: Option<CsrMatrix>,
        bounces: usize,
    ) -> DtitModel {
        DtitModel {
            scene_hash,
            view,
            pixel_albedo,
            gather_side: gathers.side,
            gathers: gathers.locations,
            gather_positions: gathers.positions,
            gather_normals: gathers.normals,
            gather_albedo: gathers.albedo,
            gather_area: gathers.area,
            gather_footprint: Vec::new(),
            final_gather,
            bounce,
            bounces,
            bounce_solver: BounceSolver::default(),
            transfer: TransferCache::default(),
        }
    }

    /// The same model with `footprint` (gather-major, M > 1 points per gather; empty for
    /// none) as the gathers' footprints.
    pub fn with_footprint(self, footprint: Vec<SurfaceLocation>) -> DtitModel {
        debug_assert!(footprint.is_empty() || footprint.len().is_multiple_of(self.gathers.len()));
        DtitModel { gather_footprint: footprint, ..self }
    }

    /// Footprint points per gather: M, or 1 when the model has none (the gather itself).
    pub fn footprint_points(&self) -> usize {
        if self.gather_footprint.is_empty() {
            1
        } else {
            self.gather_footprint.len() / self.gathers.len()
        }
    }

    /// The matrices in the form relighting uses, derived from `final_gather`, `bounce` and the
    /// albedos on the first call (about a second at 16k gathers; call it before timing frames)
    /// and cached. Change the matrices only on a fresh clone: the cache is not invalidated.
    pub fn transfer(&self) -> &Transfer {
        self.transfer.0.get_or_init(|| {
            Transfer::from_parts(
                self.gather_side,
                self.bounces,
                &self.final_gather,
                self.bounce.as_ref(),
                &self.gather_albedo,
                &self.pixel_albedo,
                self.bounce_solver,
            )
        })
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
    /// it was built with; see [`formats::sparse::truncate_rows`]).
    pub fn truncated(&self, keep: KeepRule) -> DtitModel {
        DtitModel {
            final_gather: truncate_rows(&self.final_gather, keep, EnergySearch::FullSort),
            bounce: self.bounce.as_ref().map(|k| truncate_rows(k, keep, EnergySearch::FullSort)),
            ..self.clone()
        }
    }

    /// Writes the archive atomically (no partial file on failure). The sidecar is the
    /// caller's (it knows the command line).
    pub fn save(&self, path: &Path) -> Result<()> {
        let v = &self.view;
        let archive = DtitArchive {
            final_gather: Cow::Borrowed(&self.final_gather),
            bounce: self.bounce.as_ref().map(Cow::Borrowed),
            bounces: self.bounces,
            scene_hash: Cow::Borrowed(&self.scene_hash),
            view: ViewShape { width: v.width, height: v.height, samples_per_pixel: v.samples_per_pixel },
            view_triangle: v.locations.iter().map(|l| l.map_or(-1, |l| l.triangle as i32)).collect(),
            view_barycentric: v.locations.iter().map(|l| l.map_or([0.0; 2], |l| [l.b1, l.b2])).collect(),
            pixel_albedo: Cow::Borrowed(&self.pixel_albedo),
            gather_triangle: self.gathers.iter().map(|l| l.triangle).collect(),
            gather_barycentric: self.gathers.iter().map(|l| [l.b1, l.b2]).collect(),
            gather_position: Cow::Borrowed(&self.gather_positions),
            gather_normal: Cow::Borrowed(&self.gather_normals),
            gather_albedo: Cow::Borrowed(&self.gather_albedo),
            gather_area: self.gather_area,
            gather_footprint: (!self.gather_footprint.is_empty()).then(|| GatherFootprint {
                triangle: self.gather_footprint.iter().map(|l| l.triangle).collect(),
                barycentric: self.gather_footprint.iter().map(|l| [l.b1, l.b2]).collect(),
            }),
        };
        Ok(archive.write(path)?)
    }

    /// Reads and checks an archive written by [`DtitModel::save`]
    /// ([`formats::schema::dtit::DtitArchive::read`]).
    pub fn load(path: &Path) -> Result<DtitModel> {
        let a = DtitArchive::read(path)?;
        // The archive reader checks weights, albedo and area; the gathers' geometry too must be
        // finite (a NaN position would silently leave its gather dark), and the first bad one
        // is named.
        for (member, values) in [("gather_position", &a.gather_position), ("gather_normal", &a.gather_normal)] {
            if let Some(i) = values.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
                let what = format!("`{member}` of gather {i} is {:?}: a model must hold finite values", values[i]);
                return Err(FormatError::non_finite(path, what).into());
            }
        }
        let gather_side = a.gather_side();
        let locations = a
            .view_triangle
            .iter()
            .zip(a.view_barycentric.iter())
            .map(|(&t, b)| (t >= 0).then(|| SurfaceLocation { triangle: t as u32, b1: b[0], b2: b[1] }))
            .collect();
        let view = ViewSamples {
            width: a.view.width,
            height: a.view.height,
            samples_per_pixel: a.view.samples_per_pixel,
            locations,
        };
        let gathers = a
            .gather_triangle
            .iter()
            .zip(a.gather_barycentric.iter())
            .map(|(&triangle, b)| SurfaceLocation { triangle, b1: b[0], b2: b[1] })
            .collect();
        let gather_footprint = a.gather_footprint.map_or_else(Vec::new, |f| {
            f.triangle
                .iter()
                .zip(f.barycentric.iter())
                .map(|(&triangle, b)| SurfaceLocation { triangle, b1: b[0], b2: b[1] })
                .collect()
        });
        Ok(DtitModel {
            scene_hash: a.scene_hash.into_owned(),
            view,
            pixel_albedo: a.pixel_albedo.into_owned(),
            gather_side,
            gathers,
            gather_positions: a.gather_position.into_owned(),
            gather_normals: a.gather_normal.into_owned(),
            gather_albedo: a.gather_albedo.into_owned(),
            gather_area: a.gather_area,
            gather_footprint,
            final_gather: a.final_gather.into_owned(),
            bounce: a.bounce.map(Cow::into_owned),
            bounces: a.bounces,
            bounce_solver: BounceSolver::default(),
            transfer: TransferCache::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// F: 2 pixels × 4 gathers (a 2×2 square), one bounce; valid but for `edit`.
    fn archive_with(edit: impl FnOnce(&mut DtitArchive<'static>)) -> DtitArchive<'static> {
        let f = CsrMatrix { rows: 2, cols: 4, indptr: vec![0, 1, 2], indices: vec![0, 3], data: vec![0.25, 0.5] };
        let mut a = DtitArchive {
            final_gather: Cow::Owned(f),
            bounce: None,
            bounces: 1,
            scene_hash: "abc".into(),
            view: ViewShape { width: 2, height: 1, samples_per_pixel: 1 },
            view_triangle: vec![0, -1].into(),
            view_barycentric: vec![[0.1, 0.2], [0.0, 0.0]].into(),
            pixel_albedo: vec![[0.5; 3], [0.25; 3]].into(),
            gather_triangle: vec![0, 1, 2, 3].into(),
            gather_barycentric: vec![[0.2, 0.2]; 4].into(),
            gather_position: vec![[1.0, 2.0, 3.0]; 4].into(),
            gather_normal: vec![[0.0, 1.0, 0.0]; 4].into(),
            gather_albedo: vec![[0.7; 3]; 4].into(),
            gather_area: 0.125,
            gather_footprint: None,
        };
        edit(&mut a);
        a
    }

    #[test]
    fn footprints_round_trip_and_one_point_per_gather_is_refused() {
        let path = std::env::temp_dir().join(format!("relume-dtit-footprint-{}.npz", std::process::id()));
        let footprint = |m: usize| GatherFootprint {
            triangle: (0..4 * m as u32).map(|i| i % 4).collect(),
            barycentric: (0..4 * m).map(|i| [0.1 * (i % 5) as f32, 0.2]).collect(),
        };
        archive_with(|a| a.gather_footprint = Some(footprint(3))).write(&path).unwrap();
        let model = DtitModel::load(&path).unwrap();
        assert_eq!(model.footprint_points(), 3);
        assert_eq!(model.gather_footprint[5], SurfaceLocation { triangle: 1, b1: 0.0, b2: 0.2 });
        let again = std::env::temp_dir().join(format!("relume-dtit-footprint-again-{}.npz", std::process::id()));
        model.save(&again).unwrap();
        assert_eq!(DtitModel::load(&again).unwrap(), model);
        // M = 1 is the gather itself: a file claiming it is not one dtit-build writes.
        archive_with(|a| a.gather_footprint = Some(footprint(1))).write(&path).unwrap();
        let err = DtitModel::load(&path).unwrap_err().to_string();
        assert!(err.contains("gather_footprint_triangle") && err.contains("M ≥ 2"), "{err}");
        archive_with(|a| {
            let mut f = footprint(2);
            f.barycentric.to_mut()[7][0] = f32::NAN;
            a.gather_footprint = Some(f);
        })
        .write(&path)
        .unwrap();
        assert!(DtitModel::load(&path).unwrap_err().to_string().contains("gather_footprint_barycentric"));
        std::fs::remove_file(&path).unwrap();
        std::fs::remove_file(&again).unwrap();
    }

    #[test]
    fn non_finite_gather_geometry_is_refused_naming_the_member_and_gather() {
        let path = std::env::temp_dir().join(format!("relume-dtit-nan-{}.npz", std::process::id()));
        archive_with(|_| {}).write(&path).unwrap();
        assert!(DtitModel::load(&path).is_ok());
        type Edit = fn(&mut DtitArchive<'static>);
        let cases: [(Edit, &str); 2] = [
            (|a| a.gather_position.to_mut()[2][1] = f32::NAN, "`gather_position` of gather 2"),
            (|a| a.gather_normal.to_mut()[3][0] = f32::INFINITY, "`gather_normal` of gather 3"),
        ];
        for (edit, needle) in cases {
            archive_with(edit).write(&path).unwrap();
            let err = DtitModel::load(&path).unwrap_err().to_string();
            assert!(err.contains(&*path.to_string_lossy()) && err.contains(needle), "{err}");
        }
        std::fs::remove_file(&path).unwrap();
    }
}
