//! JSON sidecars: every output `F` has `F.json` saying what it is, so that stages can refuse
//! inputs that do not fit (another basis, another scene) with a clear error. With `-o -` a
//! stage writes its sidecar to `--sidecar FILE` before the first byte of data.

use crate::basis::Basis;
use crate::scene::SceneRepairs;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// What a file is, as its sidecar's `kind` says. Serialised as the strings below (the JSON of
/// every sidecar stays what it was when `kind` was a free string); reading a sidecar of any
/// other kind is an error that names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SidecarKind {
    /// `transport`: a dense float32 transport matrix (`raytrace-transport`).
    Transport,
    /// `wavelet-transport`: a `haar:R` CSR transport ([`crate::schema::wavelet`]).
    WaveletTransport,
    /// `pca-model`: an SVD, PCA or CPCA model ([`crate::schema::pca`]).
    PcaModel,
    /// `dtit`: a direct-to-indirect transfer model ([`crate::schema::dtit`]).
    Dtit,
    /// `lighting`: an environment's Haar lighting coefficients ([`crate::schema::wavelet`]).
    Lighting,
    /// `cluster-labels`: one cluster index per matrix row.
    ClusterLabels,
    /// `cluster-centroids`: one centroid row per cluster.
    ClusterCentroids,
    /// `image`: a rendered or relit image.
    Image,
    /// `matrix`: a bare matrix that came without a sidecar ([`Sidecar::bare_matrix`]).
    Matrix,
}

impl SidecarKind {
    pub const ALL: [SidecarKind; 9] = [
        SidecarKind::Transport,
        SidecarKind::WaveletTransport,
        SidecarKind::PcaModel,
        SidecarKind::Dtit,
        SidecarKind::Lighting,
        SidecarKind::ClusterLabels,
        SidecarKind::ClusterCentroids,
        SidecarKind::Image,
        SidecarKind::Matrix,
    ];

    /// The `kind` string of the sidecar JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            SidecarKind::Transport => "transport",
            SidecarKind::WaveletTransport => "wavelet-transport",
            SidecarKind::PcaModel => "pca-model",
            SidecarKind::Dtit => "dtit",
            SidecarKind::Lighting => "lighting",
            SidecarKind::ClusterLabels => "cluster-labels",
            SidecarKind::ClusterCentroids => "cluster-centroids",
            SidecarKind::Image => "image",
            SidecarKind::Matrix => "matrix",
        }
    }
}

impl fmt::Display for SidecarKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for SidecarKind {
    type Err = crate::FormatError;
    fn from_str(s: &str) -> crate::Result<SidecarKind> {
        SidecarKind::ALL.into_iter().find(|k| k.as_str() == s).ok_or_else(|| {
            let known: Vec<&str> = SidecarKind::ALL.iter().map(|k| k.as_str()).collect();
            crate::FormatError::Parameter(format!("unknown sidecar kind '{s}' (known: {})", known.join(", ")))
        })
    }
}

impl PartialEq<str> for SidecarKind {
    fn eq(&self, other: &str) -> bool {
        self.as_str() == other
    }
}

impl PartialEq<&str> for SidecarKind {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl Serialize for SidecarKind {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for SidecarKind {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<SidecarKind, D::Error> {
        let name = String::deserialize(deserializer)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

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
    /// What loading the scene repaired (`crate::scene` module docs); absent when nothing was.
    #[serde(default, skip_serializing_if = "SceneRepairs::is_empty")]
    pub repairs: SceneRepairs,
}

impl SceneRef {
    /// The reference to `scene`, loaded from `path` (absolute), with its repair counts.
    pub fn new(path: PathBuf, scene: &crate::scene::Scene) -> SceneRef {
        SceneRef { path, content_hash: scene.content_hash.clone(), repairs: scene.warnings.repairs }
    }
}

/// The sidecar of a transport-like matrix (dense or compressed).
///
/// Matrix row `output·channels + c` is colour channel c of output `output`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    /// What the file is.
    pub kind: SidecarKind,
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
    let mut bytes = serde_json::to_vec_pretty(sidecar)
        .map_err(|e| crate::FormatError::invalid(path, format!("cannot encode sidecar: {e}")))?;
    bytes.push(b'\n');
    crate::atomic::write_atomic(path, &bytes)
}

/// Reads a sidecar; errors name the file.
pub fn read(path: &Path) -> crate::Result<Sidecar> {
    let bytes = std::fs::read(path).map_err(|e| crate::FormatError::io(path, e))?;
    serde_json::from_slice(&bytes)
        .map_err(|e| crate::FormatError::invalid(path, format!("not a valid relume sidecar: {e}")))
}

/// Reads the sidecar beside `data` (`F.json`), or `explicit` when given (for streams).
pub fn read_for(data: &Path, explicit: Option<&Path>) -> crate::Result<Sidecar> {
    match explicit {
        Some(p) => read(p),
        None => read(&sidecar_path(data)),
    }
}

impl Sidecar {
    /// What a tool can say of a bare matrix that came without a sidecar: its shape, one
    /// channel, everything else unknown.
    pub fn bare_matrix(rows: usize, cols: usize) -> Sidecar {
        Sidecar {
            kind: SidecarKind::Matrix,
            basis: None,
            rows: None,
            channels: 1,
            albedo_applied: false,
            scene: None,
            shape: Some([rows, cols]),
            parameters: Default::default(),
            statistics: Default::default(),
            command: vec![],
            created_by: String::new(),
        }
    }
}

/// The sidecar beside a rows × cols matrix `data`, if it has one, checked against the matrix's
/// shape (a sidecar that disagrees is an error naming it).
pub fn read_for_matrix(data: &Path, rows: usize, cols: usize) -> crate::Result<Option<Sidecar>> {
    let path = sidecar_path(data);
    if !path.exists() {
        return Ok(None);
    }
    let sc = read(&path)?;
    if let Some(shape) = sc.shape {
        if shape != [rows, cols] {
            return Err(crate::FormatError::mismatch(
                &path,
                format!("sidecar says shape {shape:?}, the matrix is {rows}×{cols}"),
            ));
        }
    }
    Ok(Some(sc))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> Sidecar {
        let mut parameters = serde_json::Map::new();
        parameters.insert("samples".into(), 256.into());
        Sidecar {
            kind: SidecarKind::Transport,
            basis: Some(Basis::Cube { resolution: 8 }),
            rows: Some(RowMeaning::Pixels { width: 4, height: 3, camera: 0, pixel_samples: 1 }),
            channels: 3,
            albedo_applied: true,
            scene: Some(SceneRef {
                path: "/scenes/a.gltf".into(),
                content_hash: "abc123".into(),
                repairs: SceneRepairs::default(),
            }),
            shape: Some([36, 384]),
            parameters,
            statistics: serde_json::Map::new(),
            command: vec!["raytrace-transport".into(), "a.gltf".into()],
            created_by: "raytrace-transport 0.1.0".into(),
        }
    }

    #[test]
    fn round_trip_beside_the_data_file() {
        let dir = tempfile::tempdir().unwrap();
        let data = dir.path().join("T.npy");
        assert_eq!(sidecar_path(&data), dir.path().join("T.npy.json"));
        write(&sidecar_path(&data), &example()).unwrap();
        assert_eq!(read_for(&data, None).unwrap(), example());
        let text = std::fs::read_to_string(sidecar_path(&data)).unwrap();
        assert!(text.contains("\n  \"kind\": \"transport\""), "pretty JSON: {text}");
        let explicit = dir.path().join("other.json");
        write(&explicit, &example()).unwrap();
        assert_eq!(read_for(Path::new("-"), Some(&explicit)).unwrap(), example());
    }

    #[test]
    fn scene_repairs_are_recorded_only_when_there_were_some() {
        let clean = serde_json::to_string(&example()).unwrap();
        assert!(!clean.contains("repairs"), "a clean scene's sidecar is unchanged: {clean}");
        let mut repaired = example();
        repaired.scene.as_mut().unwrap().repairs.degenerate_triangles = 2;
        let text = serde_json::to_string(&repaired).unwrap();
        assert!(text.contains(r#""repairs":{"degenerate_triangles":2,"normals_recomputed":0"#), "{text}");
        assert_eq!(serde_json::from_str::<Sidecar>(&text).unwrap(), repaired);
    }

    #[test]
    fn errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.json");
        std::fs::write(&path, b"{\"kind\": \"transport\"").unwrap();
        let err = read(&path).unwrap_err();
        assert!(matches!(err, crate::FormatError::Invalid { .. }) && err.to_string().contains("broken.json"), "{err}");
        let err = read(&dir.path().join("missing.json")).unwrap_err();
        assert!(matches!(err, crate::FormatError::Io { .. }) && err.to_string().contains("missing.json"), "{err}");
    }

    #[test]
    fn kinds_serialise_as_their_strings_and_unknown_kinds_are_named() {
        for kind in SidecarKind::ALL {
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(json, format!("\"{}\"", kind.as_str()));
            assert_eq!(serde_json::from_str::<SidecarKind>(&json).unwrap(), kind);
            assert_eq!(kind.as_str().parse::<SidecarKind>().unwrap(), kind);
        }
        assert_eq!(SidecarKind::WaveletTransport, "wavelet-transport");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("odd.json");
        let mut json = serde_json::to_value(example()).unwrap();
        json["kind"] = "spherical-wavelet-transport".into();
        std::fs::write(&path, serde_json::to_vec(&json).unwrap()).unwrap();
        let err = read(&path).unwrap_err().to_string();
        assert!(err.contains("odd.json") && err.contains("'spherical-wavelet-transport'"), "{err}");
    }
}
