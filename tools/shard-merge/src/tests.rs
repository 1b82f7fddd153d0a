//! Refusals and merges on small fixture shards written here (formats' writers, the digests
//! of formats::hash), one per way a shard set can be wrong.

use crate::{merge, MergeError, Provenance, ShardSet};
use formats::basis::Basis;
use formats::hash::file_digest;
use formats::npy::DenseMatrix;
use formats::shard::{job_digest, ShardInfo};
use formats::sidecar::{self, RowMeaning, Sidecar, SidecarKind};
use std::path::{Path, PathBuf};

const COLS: usize = 5;
const TOTAL: usize = 10;

/// Row r of the whole matrix: values that name the row and column.
fn whole() -> DenseMatrix {
    let data = (0..TOTAL * COLS).map(|i| (i / COLS) as f32 + 0.01 * (i % COLS) as f32).collect();
    DenseMatrix { rows: TOTAL, cols: COLS, data }
}

fn base_sidecar(kind: SidecarKind, seed: u64) -> Sidecar {
    let mut s = Sidecar::bare_matrix(TOTAL, COLS);
    s.kind = kind;
    s.basis = Some(Basis::Sh { order: 2 });
    s.rows = Some(RowMeaning::Vertices { count: TOTAL });
    s.parameters.insert("seed".into(), seed.into());
    s
}

/// Writes rows `start..end` of [`whole`] as a dense shard `name` of the job `seed`.
fn dense_shard(dir: &Path, name: &str, start: usize, end: usize, seed: u64) -> PathBuf {
    let path = dir.join(name);
    let m = whole();
    let part = DenseMatrix { rows: end - start, cols: COLS, data: m.data[start * COLS..end * COLS].to_vec() };
    formats::npy::write_matrix(&path, &part).unwrap();
    let mut s = base_sidecar(SidecarKind::Transport, seed);
    let job = job_digest(&s);
    s.shape = Some([end - start, COLS]);
    s.parameters.insert("threads".into(), (start + 1).into());
    s.statistics.insert("rays".into(), (end - start).into());
    s.shard = Some(ShardInfo {
        job,
        selection: format!("{start}..{end}"),
        start,
        end,
        total: TOTAL,
        unit: "vertices".into(),
        content_hash: file_digest(&path).unwrap(),
    });
    sidecar::write(&sidecar::sidecar_path(&path), &s).unwrap();
    path
}

fn provenance() -> Provenance {
    Provenance { command: vec!["shard-merge".into()], created_by: "shard-merge test".into() }
}

fn refusal(shards: &[PathBuf]) -> String {
    match ShardSet::read(shards) {
        Ok(_) => panic!("{shards:?} accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn shards_in_any_order_merge_into_the_whole_matrix_with_summed_statistics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let shards =
        vec![dense_shard(d, "c.npy", 7, 10, 0), dense_shard(d, "a.npy", 0, 3, 0), dense_shard(d, "b.npy", 3, 7, 0)];
    let set = ShardSet::read(&shards).unwrap();
    let out = d.join("merged.npy");
    let summary = merge(&set, &out, &sidecar::sidecar_path(&out), &provenance(), &|_| {}).unwrap();
    assert_eq!(summary.shape, [TOTAL, COLS]);
    let whole_file = d.join("whole.npy");
    formats::npy::write_matrix(&whole_file, &whole()).unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&whole_file).unwrap(), "the bytes of the whole run");
    let record = sidecar::read(&sidecar::sidecar_path(&out)).unwrap();
    assert_eq!(record.shard, None);
    assert_eq!(record.shape, Some([TOTAL, COLS]));
    assert_eq!(record.statistics["rays"], serde_json::json!(TOTAL));
    assert_eq!(record.parameters["threads"], serde_json::json!([1, 4, 8]), "per-shard values in range order");
    assert_eq!(record.parameters["seed"], serde_json::json!(0));
    assert_eq!(record.command, vec!["shard-merge".to_string()]);
}

#[test]
fn a_missing_range_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = refusal(&[dense_shard(d, "a.npy", 0, 3, 0), dense_shard(d, "c.npy", 7, 10, 0)]);
    assert!(e.contains("missing vertices 3..7 of 10"), "{e}");
    let e = refusal(&[dense_shard(d, "b.npy", 3, 7, 0)]);
    assert!(e.contains("missing vertices 0..3, 7..10 of 10"), "{e}");
}

#[test]
fn a_duplicate_shard_is_named_with_both_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, b) = (dense_shard(d, "a.npy", 0, 5, 0), dense_shard(d, "b.npy", 5, 10, 0));
    let again = d.join("b-again.npy");
    std::fs::copy(&b, &again).unwrap();
    std::fs::copy(sidecar::sidecar_path(&b), sidecar::sidecar_path(&again)).unwrap();
    let e = refusal(&[a, b, again]);
    assert!(e.contains("b.npy (vertices 5..10) and") && e.contains("b-again.npy (vertices 5..10)"), "{e}");
    assert!(e.contains("duplicate"), "{e}");
}

#[test]
fn an_overlap_is_named_with_its_range() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = refusal(&[dense_shard(d, "a.npy", 0, 6, 0), dense_shard(d, "b.npy", 4, 10, 0)]);
    assert!(e.contains("a.npy (vertices 0..6) and") && e.contains("b.npy (vertices 4..10) overlap in 4..6"), "{e}");
}

#[test]
fn a_shard_of_another_job_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let e = refusal(&[dense_shard(d, "a.npy", 0, 5, 0), dense_shard(d, "b.npy", 5, 10, 1)]);
    assert!(e.contains("b.npy: from another job") && e.contains("a.npy"), "{e}");
}

#[test]
fn a_truncated_shard_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, b) = (dense_shard(d, "a.npy", 0, 5, 0), dense_shard(d, "b.npy", 5, 10, 0));
    let bytes = std::fs::read(&b).unwrap();
    std::fs::write(&b, &bytes[..bytes.len() - 7]).unwrap();
    let e = refusal(&[a, b]);
    assert!(e.contains("b.npy: truncated") && e.contains("its header promises"), "{e}");
}

#[test]
fn an_altered_shard_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, b) = (dense_shard(d, "a.npy", 0, 5, 0), dense_shard(d, "b.npy", 5, 10, 0));
    let mut bytes = std::fs::read(&a).unwrap();
    *bytes.last_mut().unwrap() ^= 1;
    std::fs::write(&a, &bytes).unwrap();
    let e = refusal(&[b, a]);
    assert!(e.contains("a.npy: its bytes") && e.contains("altered"), "{e}");
}

#[test]
fn shards_of_another_kind_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (a, b) = (dense_shard(d, "a.npy", 0, 5, 0), dense_shard(d, "b.npy", 5, 10, 0));
    let mut s = sidecar::read(&sidecar::sidecar_path(&b)).unwrap();
    s.kind = SidecarKind::Image;
    sidecar::write(&sidecar::sidecar_path(&b), &s).unwrap();
    let e = refusal(&[a, b]);
    assert!(e.contains("b.npy: a shard of kind image, but") && e.contains("a.npy is of kind transport"), "{e}");
}

#[test]
fn a_file_without_shard_info_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = dense_shard(d, "a.npy", 0, 10, 0);
    let mut s = sidecar::read(&sidecar::sidecar_path(&a)).unwrap();
    s.shard = None;
    sidecar::write(&sidecar::sidecar_path(&a), &s).unwrap();
    let e = refusal(&[a]);
    assert!(e.contains("a.npy: not a shard") && e.contains("a.npy.json"), "{e}");
    assert!(matches!(ShardSet::read(&[]), Err(MergeError::NoShards)));
}

#[test]
fn dtit_shards_wait_for_their_merge_and_csr_or_images_do_not_stream() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = dense_shard(d, "a.npy", 0, 10, 0);
    let mut set = ShardSet::read(&[a]).unwrap();
    set.kind = SidecarKind::Dtit;
    let out = d.join("out.npz");
    let e = merge(&set, &out, &sidecar::sidecar_path(&out), &provenance(), &|_| {}).unwrap_err().to_string();
    assert_eq!(e, "dtit shards: not supported by this build");
    set.kind = SidecarKind::WaveletTransport;
    let e = merge(&set, Path::new("-"), &d.join("s.json"), &provenance(), &|_| {}).unwrap_err().to_string();
    assert!(e.contains("-o -") && e.contains("cannot be streamed"), "{e}");
    assert!(!out.exists());
}

/// CSR shards (rows start..end of one matrix) concatenate into the whole matrix's archive.
#[test]
fn csr_shards_concatenate_into_the_whole_archive() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = whole();
    let csr = |rows: std::ops::Range<usize>| {
        let mut b = formats::sparse::CsrBuilder::new(COLS);
        for r in rows {
            // Keep the columns whose value has an odd hundredth: a different pattern per row.
            let (idx, val): (Vec<u32>, Vec<f32>) =
                (0..COLS).filter(|c| (r + c) % 2 == 1).map(|c| (c as u32, m.data[r * COLS + c])).unzip();
            b.push_row(&idx, &val);
        }
        b.finish()
    };
    let mut shards = Vec::new();
    for (name, start, end) in [("b.npz", 4, 10), ("a.npz", 0, 4)] {
        let path = d.join(name);
        formats::schema::wavelet::write_transport(&path, &csr(start..end)).unwrap();
        let mut s = base_sidecar(SidecarKind::WaveletTransport, 0);
        let job = job_digest(&s);
        s.shape = Some([end - start, COLS]);
        let content_hash = file_digest(&path).unwrap();
        let unit = "vertices".to_string();
        s.shard = Some(ShardInfo { job, selection: String::new(), start, end, total: TOTAL, unit, content_hash });
        sidecar::write(&sidecar::sidecar_path(&path), &s).unwrap();
        shards.push(path);
    }
    let set = ShardSet::read(&shards).unwrap();
    let out = d.join("merged.npz");
    merge(&set, &out, &sidecar::sidecar_path(&out), &provenance(), &|_| {}).unwrap();
    let whole_file = d.join("whole.npz");
    formats::schema::wavelet::write_transport(&whole_file, &csr(0..TOTAL)).unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&whole_file).unwrap());
}

/// Image shards (scanlines start..end of the whole image) stack into the whole EXR's bytes.
#[test]
fn image_shards_stack_into_the_whole_exr() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (width, height) = (6, 5);
    let pixel = |x: usize, y: usize| [x as f32, y as f32, 0.5];
    let image = |rows: std::ops::Range<usize>| formats::image::RgbImage {
        width,
        height: rows.len(),
        pixels: rows.flat_map(|y| (0..width).map(move |x| pixel(x, y))).collect(),
    };
    let mut shards = Vec::new();
    for (name, start, end) in [("s1.exr", 2, 5), ("s0.exr", 0, 2)] {
        let path = d.join(name);
        formats::image::write_exr(&path, &image(start..end)).unwrap();
        let mut s = base_sidecar(SidecarKind::Image, 0);
        s.rows = Some(RowMeaning::Pixels { width, height, camera: 0, pixel_samples: 4 });
        s.channels = 3;
        let job = job_digest(&s);
        s.shape = Some([end - start, width]);
        let content_hash = file_digest(&path).unwrap();
        let unit = "scanlines".to_string();
        s.shard = Some(ShardInfo { job, selection: String::new(), start, end, total: height, unit, content_hash });
        sidecar::write(&sidecar::sidecar_path(&path), &s).unwrap();
        shards.push(path);
    }
    let set = ShardSet::read(&shards).unwrap();
    let out = d.join("merged.exr");
    merge(&set, &out, &sidecar::sidecar_path(&out), &provenance(), &|_| {}).unwrap();
    let whole_file = d.join("whole.exr");
    formats::image::write_exr(&whole_file, &image(0..height)).unwrap();
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&whole_file).unwrap());
    assert_eq!(sidecar::read(&sidecar::sidecar_path(&out)).unwrap().shape, Some([height, width]));
}
