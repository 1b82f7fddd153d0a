//! JSON sidecars: every output `F` has `F.json` saying what it is, so that stages can refuse
//! inputs that do not fit (another basis, another scene) with a clear error. With `-o -` a
//! stage writes its sidecar to `--sidecar FILE` before the first byte of data.

use crate::basis::Basis;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a matrix row means.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RowMeaning {
    /// One output per vertex of the flattened scene, in its vertex order.
    Vertices { count: usize },
    /// One output per pixel of a camera, row-major, row 0 at the top.
    Pixels { width: usize, height: usize, camera: usize, pixel_samples: usize },
    /// One output per DTIT gather sample.
    GatherSamples { count: usize },
}

impl RowMeaning {
    pub fn outputs(&self) -> usize {
        match *self {
            RowMeaning::Vertices { count } | RowMeaning::GatherSamples { count } => count,
            RowMeaning::Pixels { width, height, .. } => width * height,
        }
    }
}

/// The scene an output was computed from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneRef {
    /// Path as given on the command line, and made absolute.
    pub path: PathBuf,
    pub content_hash: String,
}

/// The sidecar of a transport-like matrix (dense or compressed).
///
/// Matrix row `output·channels + c` is colour channel c of output `output`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    /// What the file is: "transport", "wavelet-transport", "pca-model", "dtit", ...
    pub kind: String,
    pub basis: Option<Basis>,
    pub rows: Option<RowMeaning>,
    /// 1 (grey, or albedo-separable) or 3 (RGB).
    pub channels: usize,
    /// `false`: the rows exclude albedo and relight multiplies by each output's albedo.
    pub albedo_applied: bool,
    pub scene: Option<SceneRef>,
    /// Shape of the stored matrix (rows, columns).
    pub shape: Option<[usize; 2]>,
    /// Tool-specific parameters (samples, seed, shadowing, ...).
    #[serde(default)]
    pub parameters: serde_json::Map<String, serde_json::Value>,
    /// Tool-specific statistics (rays traced, rays skipped, seconds, ...).
    #[serde(default)]
    pub statistics: serde_json::Map<String, serde_json::Value>,
    /// The command line that made the file.
    pub command: Vec<String>,
    /// `<tool> <version>`.
    pub created_by: String,
}

/// `F` → `F.json`.
pub fn sidecar_path(data: &Path) -> PathBuf {
    let mut s = data.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// Writes a sidecar atomically to `path` (itself the `.json` path).
pub fn write(path: &Path, sidecar: &Sidecar) -> crate::Result<()> {
    todo!("{} {}", path.display(), sidecar.kind)
}

/// Reads a sidecar; errors name the file.
pub fn read(path: &Path) -> crate::Result<Sidecar> {
    todo!("{}", path.display())
}

/// Reads the sidecar beside `data` (`F.json`), or `explicit` when given (for streams).
pub fn read_for(data: &Path, explicit: Option<&Path>) -> crate::Result<Sidecar> {
    match explicit {
        Some(p) => read(p),
        None => read(&sidecar_path(data)),
    }
}
