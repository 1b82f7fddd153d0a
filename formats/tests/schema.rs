//! The model archives of `formats::schema`: what is written is read back, member by member in
//! the documented dtypes, and archives that break the layout are refused naming the file.

use formats::npz::{CsrMatrix, NpzReader, NpzWriter};
use formats::schema::dtit::{gather_square_side, DtitArchive, ViewShape};
use formats::schema::pca::{Mode, PcaArchive};
use formats::FormatError;
use std::borrow::Cow;

fn pca() -> PcaArchive<'static> {
    PcaArchive {
        mode: Mode::Cpca,
        channels: 1,
        rows: 3,
        cols: 2,
        clusters: 2,
        max_rank: 1,
        labels: vec![0, 1, 0].into(),
        ranks: vec![1, 0].into(),
        means: vec![0.5, 1.0, 0.0, 0.0].into(),
        bases: vec![0.6, 0.8, 0.0, 0.0].into(),
        coefficients: vec![1.0, 0.0, -2.0].into(),
    }
}

#[test]
fn pca_archives_round_trip_in_the_documented_dtypes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.npz");
    pca().write(&path).unwrap();
    assert_eq!(PcaArchive::read(&path).unwrap(), pca());
    let mut npz = NpzReader::open(&path).unwrap();
    assert_eq!(npz.names(), ["mode", "channels", "labels", "ranks", "means", "bases", "coefficients"]);
    assert_eq!(npz.get_bytes_scalar("mode").unwrap(), b"cpca");
    for (member, descr) in [("channels", "<i8"), ("labels", "<i4"), ("ranks", "<i4"), ("bases", "<f4")] {
        assert_eq!(npz.header(member).unwrap().descr, descr, "{member}");
    }
    assert_eq!(npz.header("bases").unwrap().shape, [2, 1, 2]);
}

#[test]
fn broken_pca_archives_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.npz");
    for (archive, what) in [
        (PcaArchive { labels: vec![0, 2, 0].into(), ..pca() }, "labels[1] = 2"),
        (PcaArchive { ranks: vec![2, 0].into(), ..pca() }, "ranks[0] = 2"),
        (PcaArchive { coefficients: vec![1.0, f32::NAN, 0.0].into(), ..pca() }, "non-finite"),
        (PcaArchive { channels: 2, ..pca() }, "`channels` is 2"),
    ] {
        archive.write(&path).unwrap();
        let err = PcaArchive::read(&path).unwrap_err().to_string();
        assert!(err.contains("bad.npz") && err.contains("not a pca-fit model") && err.contains(what), "{err}");
    }
}

/// F: 2 pixels × 4 gathers (a 2×2 square), K: 4 × 4.
fn dtit() -> DtitArchive<'static> {
    let csr = |rows: usize| CsrMatrix {
        rows,
        cols: 4,
        indptr: (0..=rows).collect(),
        indices: (0..rows as u32).map(|r| r % 4).collect(),
        data: (0..rows).map(|r| 0.25 + r as f32).collect(),
    };
    DtitArchive {
        final_gather: Cow::Owned(csr(2)),
        bounce: Some(Cow::Owned(csr(4))),
        bounces: 2,
        scene_hash: "abc".into(),
        view: ViewShape { width: 2, height: 1, samples_per_pixel: 2 },
        view_triangle: vec![0, -1, 3, 1].into(),
        view_barycentric: vec![[0.1, 0.2], [0.0, 0.0], [0.3, 0.3], [0.5, 0.25]].into(),
        pixel_albedo: vec![[0.5; 3], [0.25; 3]].into(),
        gather_triangle: vec![0, 1, 2, 3].into(),
        gather_barycentric: vec![[0.2, 0.2]; 4].into(),
        gather_position: vec![[1.0, 2.0, 3.0]; 4].into(),
        gather_normal: vec![[0.0, 1.0, 0.0]; 4].into(),
        gather_albedo: vec![[0.7; 3]; 4].into(),
        gather_area: 0.125,
        gather_footprint: None,
    }
}

#[test]
fn dtit_archives_round_trip_and_f_is_a_scipy_matrix() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dtit.npz");
    dtit().write(&path).unwrap();
    let back = DtitArchive::read(&path).unwrap();
    assert_eq!(back, dtit());
    assert_eq!(back.gather_side(), 2);
    assert_eq!(formats::npz::read_csr(&path).unwrap(), *dtit().final_gather);
    let mut npz = NpzReader::open(&path).unwrap();
    assert_eq!(npz.header("gather_triangle").unwrap().descr, "<u4");
    assert_eq!(npz.header("view_barycentric").unwrap().shape, [4, 2]);
    // One bounce: no K members.
    let one = DtitArchive { bounce: None, bounces: 1, ..dtit() };
    one.write(&path).unwrap();
    assert!(!NpzReader::open(&path).unwrap().names().iter().any(|n| n.starts_with("bounce_")));
    assert_eq!(DtitArchive::read(&path).unwrap(), one);
}

#[test]
fn broken_dtit_archives_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.npz");
    let rows_mismatch = DtitArchive {
        view: ViewShape { width: 1, height: 1, samples_per_pixel: 4 },
        pixel_albedo: vec![[0.5; 3]].into(),
        ..dtit()
    };
    rows_mismatch.write(&path).unwrap();
    let err = DtitArchive::read(&path).unwrap_err().to_string();
    assert!(err.contains("bad.npz") && err.contains("F has 2 rows"), "{err}");
    let nan = DtitArchive { gather_albedo: vec![[f32::NAN; 3]; 4].into(), ..dtit() };
    nan.write(&path).unwrap();
    assert!(matches!(DtitArchive::read(&path), Err(FormatError::NonFinite { .. })));
    // A member of the wrong shape.
    let mut npz = NpzWriter::new();
    npz.add_csr("", &dtit().final_gather);
    npz.add_slice("bounces", &[1], &[1i64]);
    npz.add_bytes_scalar("scene_hash", b"abc");
    npz.add_slice("view_shape", &[3], &[1i64, 2, 2]);
    npz.add_slice("view_triangle", &[3], &[0i32, 1, 2]);
    npz.write(&path).unwrap();
    let err = DtitArchive::read(&path).unwrap_err().to_string();
    assert!(err.contains("view_triangle: shape [3], expected [4]"), "{err}");
    assert_eq!((gather_square_side(16), gather_square_side(8), gather_square_side(0)), (Some(4), None, None));
}
