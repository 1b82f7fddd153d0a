//! Writing the merged output of a checked [`ShardSet`], by kind:
//! - `transport`: a dense float32 `.npy`, streamed shard by shard in chunks of rows (memory: one
//!   chunk, never a whole shard), to a file or `-`;
//! - `wavelet-transport`: a CSR `.npz` (scipy layout, [`formats::schema::wavelet`]): the shards'
//!   `indptr` (shifted by the values before each), `indices` and `data` concatenated;
//! - `image`: the shards' scanlines stacked into the whole EXR (RGB float32, the compression
//!   `formats::image::write_exr` gives every relume image);
//! - `dtit`: not here yet (see [`MergeError::DtitUnsupported`]).
//!
//! Outputs are atomic: the data and its sidecar appear together or not at all
//! ([`formats::atomic::all_or_nothing`]); with `-o -` the sidecar is written before the first
//! byte (carrying the stream's id) and again at the end.

use crate::error::MergeError;
use crate::record::merged_sidecar;
use crate::set::{ShardFile, ShardSet};
use formats::atomic::{all_or_nothing, is_stdio};
use formats::image::RgbImage;
use formats::npy::{MatrixReader, MatrixWriter};
use formats::npz::CsrMatrix;
use formats::sidecar::{self, RowMeaning, Sidecar, SidecarKind};
use formats::stream::StreamId;
use std::path::Path;

/// Who writes the merged output (its sidecar's `command` and `created_by`).
#[derive(Clone, Debug)]
pub struct Provenance {
    pub command: Vec<String>,
    pub created_by: String,
}

/// What was written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Summary {
    pub shards: usize,
    /// Outputs (vertices, pixels, scanlines) and stored rows × columns.
    pub outputs: usize,
    pub shape: [usize; 2],
}

/// Dense rows per chunk: about 4 MiB of float32.
const CHUNK_BYTES: usize = 4 << 20;

/// Merges `set` into `out` (`-`: stdout, dense transport only) with its sidecar at
/// `sidecar_path`; `progress` gets the outputs written so far.
pub fn merge(
    set: &ShardSet,
    out: &Path,
    sidecar_path: &Path,
    provenance: &Provenance,
    progress: &dyn Fn(usize),
) -> Result<Summary, MergeError> {
    match set.kind {
        SidecarKind::Transport => merge_dense(set, out, sidecar_path, provenance, progress),
        SidecarKind::WaveletTransport => {
            refuse_stream(set, out, "a CSR .npz (a zip archive)")?;
            merge_csr(set, out, sidecar_path, provenance, progress)
        }
        SidecarKind::Image => {
            refuse_stream(set, out, "an EXR image")?;
            merge_image(set, out, sidecar_path, provenance, progress)
        }
        // Integration: `dtit_build::shard::merge(&shards, out)` (dtit-build's own layout of
        // gather-sample shards) is wired here once that crate offers it.
        SidecarKind::Dtit => Err(MergeError::DtitUnsupported),
        other => Err(MergeError::Unsupported { file: set.shards[0].data.clone(), kind: other.to_string() }),
    }
}

fn refuse_stream(set: &ShardSet, out: &Path, what: &'static str) -> Result<(), MergeError> {
    if is_stdio(out) {
        return Err(MergeError::NotStreamable { kind: set.kind.to_string(), what });
    }
    Ok(())
}

/// The stored matrix rows per output (channels) and the columns, checked against every
/// shard's recorded shape.
fn matrix_layout(set: &ShardSet) -> Result<(usize, usize), MergeError> {
    let first = &set.shards[0];
    let channels = first.sidecar.channels.max(1);
    let cols = first.sidecar.shape.map(|s| s[1]).ok_or_else(|| shape_error(first, "the sidecar records no shape"))?;
    for s in &set.shards {
        let want = [s.len() * channels, cols];
        if s.sidecar.shape != Some(want) {
            return Err(shape_error(
                s,
                &format!(
                    "the sidecar records shape {:?}; {} {} × {channels} channels of {cols} columns are {want:?}",
                    s.sidecar.shape,
                    s.len(),
                    set.unit
                ),
            ));
        }
    }
    Ok((channels, cols))
}

fn shape_error(s: &ShardFile, what: &str) -> MergeError {
    MergeError::Shape { file: s.data.clone(), what: what.to_string() }
}

fn merge_dense(
    set: &ShardSet,
    out: &Path,
    sidecar_path: &Path,
    provenance: &Provenance,
    progress: &dyn Fn(usize),
) -> Result<Summary, MergeError> {
    let (channels, cols) = matrix_layout(set)?;
    let shape = [set.total * channels, cols];
    let record = merged_sidecar(set, shape, provenance.command.clone(), provenance.created_by.clone());
    // The reader of `-` reads the header first and the sidecar after it (formats::stream).
    let stream_id = is_stdio(out).then(StreamId::fresh);
    let write_sidecar = |record: &Sidecar| match stream_id {
        Some(id) => sidecar::write_streamed(sidecar_path, record, id),
        None => sidecar::write(sidecar_path, record),
    };
    if stream_id.is_some() {
        write_sidecar(&record)?;
    }
    let mut writer = MatrixWriter::create_with_id(out, shape[0], cols, stream_id)?;
    let chunk_rows = (CHUNK_BYTES / (4 * cols.max(1))).max(1);
    let mut buffer = vec![0.0f32; chunk_rows * cols.max(1)];
    let mut done = 0;
    for s in &set.shards {
        let mut reader = MatrixReader::open(&s.data)?;
        if [reader.rows(), reader.cols()] != [s.len() * channels, cols] {
            return Err(shape_error(
                s,
                &format!(
                    "the file is {} × {}, its sidecar says {:?}",
                    reader.rows(),
                    reader.cols(),
                    [s.len() * channels, cols]
                ),
            ));
        }
        loop {
            let rows = reader.read_rows(&mut buffer)?;
            if rows == 0 {
                break;
            }
            writer.write_rows(&buffer[..rows * cols])?;
        }
        done += s.len();
        progress(done);
    }
    all_or_nothing(|| -> Result<(), MergeError> {
        writer.finish()?;
        write_sidecar(&record)?;
        Ok(())
    })?;
    Ok(Summary { shards: set.shards.len(), outputs: set.total, shape })
}

fn merge_csr(
    set: &ShardSet,
    out: &Path,
    sidecar_path: &Path,
    provenance: &Provenance,
    progress: &dyn Fn(usize),
) -> Result<Summary, MergeError> {
    let (channels, cols) = matrix_layout(set)?;
    let shape = [set.total * channels, cols];
    let mut merged = CsrMatrix { rows: shape[0], cols, indptr: vec![0], indices: Vec::new(), data: Vec::new() };
    let mut done = 0;
    for s in &set.shards {
        let part = formats::schema::wavelet::read_transport(&s.data)?;
        if [part.rows, part.cols] != [s.len() * channels, cols] {
            return Err(shape_error(
                s,
                &format!(
                    "the archive is {} × {}, its sidecar says {:?}",
                    part.rows,
                    part.cols,
                    [s.len() * channels, cols]
                ),
            ));
        }
        let offset = merged.data.len();
        merged.indptr.extend(part.indptr[1..].iter().map(|&p| p + offset));
        merged.indices.extend_from_slice(&part.indices);
        merged.data.extend_from_slice(&part.data);
        done += s.len();
        progress(done);
    }
    let record = merged_sidecar(set, shape, provenance.command.clone(), provenance.created_by.clone());
    all_or_nothing(|| -> Result<(), MergeError> {
        formats::schema::wavelet::write_transport(out, &merged)?;
        sidecar::write(sidecar_path, &record)?;
        Ok(())
    })?;
    Ok(Summary { shards: set.shards.len(), outputs: set.total, shape })
}

fn merge_image(
    set: &ShardSet,
    out: &Path,
    sidecar_path: &Path,
    provenance: &Provenance,
    progress: &dyn Fn(usize),
) -> Result<Summary, MergeError> {
    let first = &set.shards[0];
    let width = match first.sidecar.rows {
        Some(RowMeaning::Pixels { width, height, .. }) if height == set.total => width,
        _ => {
            return Err(shape_error(
                first,
                &format!("an image shard's sidecar must record the whole image's pixels, {} scanlines high", set.total),
            ))
        }
    };
    let mut image = RgbImage { width, height: set.total, pixels: Vec::with_capacity(width * set.total) };
    let mut done = 0;
    for s in &set.shards {
        let part = formats::image::read_rgb(&s.data)?;
        if [part.width, part.height] != [width, s.len()] {
            return Err(shape_error(
                s,
                &format!(
                    "the image is {}×{}; scanlines {} of a {width}-pixel-wide image are {width}×{}",
                    part.width,
                    part.height,
                    s.range(),
                    s.len()
                ),
            ));
        }
        image.pixels.extend_from_slice(&part.pixels);
        done += s.len();
        progress(done);
    }
    let shape = [set.total, width];
    let record = merged_sidecar(set, shape, provenance.command.clone(), provenance.created_by.clone());
    all_or_nothing(|| -> Result<(), MergeError> {
        formats::image::write_exr(out, &image)?;
        sidecar::write(sidecar_path, &record)?;
        Ok(())
    })?;
    Ok(Summary { shards: set.shards.len(), outputs: set.total, shape })
}
