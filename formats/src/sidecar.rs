//! JSON sidecars: every output `F` has `F.json` saying what it is, so that stages can refuse
//! inputs that do not fit (another basis, another scene) with a clear error. With `-o -` a
//! stage writes its sidecar to `--sidecar FILE` before the first byte of data, with the field
//! `stream_id` that the stream's header carries too ([`crate::stream`]): the reader of `-`
//! takes the sidecar only if the ids agree ([`read_paired`]). `stream_id` is not a field of
//! [`Sidecar`]: it belongs to one stream, so a tool that copies its input's sidecar into its
//! own outputs (struct-update syntax) cannot carry it over to a file.

use crate::basis::Basis;
use crate::scene::SceneRepairs;
use crate::stream::StreamId;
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

/// What a shard's sidecar adds to the whole run's (field `shard`; absent in a whole output).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// [`crate::shard::job_digest`] of the run: equal for every shard of one job.
    pub job: String,
    /// The selection as given (`3/8` or `100..200`).
    pub selection: String,
    /// This shard holds rows `start..end` of `total` (in `unit`s).
    pub start: usize,
    pub end: usize,
    pub total: usize,
    /// What a row is: `vertices`, `pixels`, `scanlines`, `rows` (a tool's own unit).
    pub unit: String,
    /// [`crate::hash::file_digest`] of the shard's data file.
    pub content_hash: String,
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
    /// The rows this file holds when it is one shard of a run (`crate::shard`); absent in a
    /// whole output.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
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
    write_json(path, sidecar)
}

/// The sidecar of a streamed output: the sidecar's fields, then `stream_id`.
#[derive(Serialize)]
struct Streamed<'a> {
    #[serde(flatten)]
    sidecar: &'a Sidecar,
    stream_id: StreamId,
}

/// The field a streamed output's sidecar adds ([`Sidecar`] ignores it when read).
#[derive(Deserialize)]
struct StreamIdField {
    #[serde(default)]
    stream_id: Option<StreamId>,
}

/// Writes the sidecar of the stream `stream_id` atomically to `path`: [`write`]'s JSON plus
/// the field `stream_id`. Written before the stream's first byte, and again (same id) with the
/// final statistics.
pub fn write_streamed(path: &Path, sidecar: &Sidecar, stream_id: StreamId) -> crate::Result<()> {
    write_json(path, &Streamed { sidecar, stream_id })
}

fn write_json(path: &Path, value: &impl Serialize) -> crate::Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)
        .map_err(|e| crate::FormatError::invalid(path, format!("cannot encode sidecar: {e}")))?;
    bytes.push(b'\n');
    crate::atomic::write_atomic(path, &bytes)
}

/// Reads a sidecar; errors name the file.
pub fn read(path: &Path) -> crate::Result<Sidecar> {
    Ok(read_with_stream_id(path)?.0)
}

/// Reads a sidecar and the stream id it carries (`None`: the sidecar of a file).
pub fn read_with_stream_id(path: &Path) -> crate::Result<(Sidecar, Option<StreamId>)> {
    let bytes = std::fs::read(path).map_err(|e| crate::FormatError::io(path, e))?;
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(crate::FormatError::invalid(path, "empty file (expected a relume JSON sidecar)"));
    }
    let invalid = |e: serde_json::Error| crate::FormatError::invalid(path, format!("not a valid relume sidecar: {e}"));
    let sidecar: Sidecar = serde_json::from_slice(&bytes).map_err(invalid)?;
    check_sizes(&sidecar)
        .map_err(|what| crate::FormatError::invalid(path, format!("not a valid relume sidecar: {what}")))?;
    let StreamIdField { stream_id } = serde_json::from_slice(&bytes).map_err(invalid)?;
    Ok((sidecar, stream_id))
}

/// Reads the sidecar `path` of the rows × cols matrix `data` (`-` for stdin) whose header
/// carried `data_id`: refused when it belongs to another stream
/// ([`crate::stream::check_belongs`]) or records another shape.
pub fn read_paired(
    path: &Path,
    data: &Path,
    data_id: Option<StreamId>,
    rows: usize,
    cols: usize,
) -> crate::Result<Sidecar> {
    let (sidecar, sidecar_id) = read_with_stream_id(path)?;
    crate::stream::check_belongs(path, sidecar_id, data, data_id)?;
    check_shape(path, &sidecar, rows, cols)?;
    Ok(sidecar)
}

/// Refuses sizes whose products overflow: every stage computes the basis length, the output
/// count and outputs × channels from a sidecar before comparing it with its input.
fn check_sizes(sidecar: &Sidecar) -> Result<(), String> {
    if let Some(basis) = sidecar.basis {
        let count = match basis {
            Basis::Cube { resolution } | Basis::Haar { resolution } => {
                resolution.checked_mul(resolution).and_then(|n| n.checked_mul(6))
            }
            Basis::Sh { order } => order.checked_mul(order),
        };
        if count.is_none() {
            return Err(format!("basis {basis} has more coefficients than this machine can count"));
        }
    }
    if let Some(rows) = &sidecar.rows {
        let outputs = match *rows {
            RowMeaning::Vertices { count } | RowMeaning::GatherSamples { count } => Some(count),
            RowMeaning::Pixels { width, height, .. } => width.checked_mul(height),
        };
        if outputs.and_then(|n| n.checked_mul(sidecar.channels.max(1))).is_none() {
            return Err(format!("{rows:?} × {} channels is more rows than this machine can count", sidecar.channels));
        }
    }
    Ok(())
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
            shard: None,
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
    check_shape(&path, &sc, rows, cols)?;
    Ok(Some(sc))
}

/// A sidecar that records a shape must record `rows × cols`.
fn check_shape(path: &Path, sc: &Sidecar, rows: usize, cols: usize) -> crate::Result<()> {
    match sc.shape {
        Some(shape) if shape != [rows, cols] => Err(crate::FormatError::mismatch(
            path,
            format!("sidecar says shape {shape:?}, the matrix is {rows}×{cols}"),
        )),
        _ => Ok(()),
    }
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
            shard: None,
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
    fn a_streamed_sidecar_adds_only_its_stream_id_and_is_checked_against_the_stream() {
        let dir = tempfile::tempdir().unwrap();
        let (file, streamed) = (dir.path().join("file.json"), dir.path().join("streamed.json"));
        let id = StreamId::from_u128(0xfeed);
        write(&file, &example()).unwrap();
        write_streamed(&streamed, &example(), id).unwrap();
        let (file_text, streamed_text) =
            (std::fs::read_to_string(&file).unwrap(), std::fs::read_to_string(&streamed).unwrap());
        // The same JSON, one field more before the closing brace.
        let expected =
            format!("{},\n  \"stream_id\": \"{id}\"\n}}\n", file_text.trim_end().strip_suffix("\n}").unwrap());
        assert_eq!(streamed_text, expected);
        assert!(!file_text.contains("stream_id"), "file outputs are unchanged");
        assert_eq!(read(&streamed).unwrap(), example(), "every reader still takes it");
        assert_eq!(read_with_stream_id(&streamed).unwrap(), (example(), Some(id)));
        assert_eq!(read_with_stream_id(&file).unwrap(), (example(), None));

        let stdin = Path::new("-");
        assert_eq!(read_paired(&streamed, stdin, Some(id), 36, 384).unwrap(), example());
        let other = read_paired(&streamed, stdin, Some(StreamId::from_u128(1)), 36, 384).unwrap_err().to_string();
        assert!(other.contains("streamed.json: mismatch: from another run (stream id"), "{other}");
        let stale = read_paired(&file, stdin, Some(id), 36, 384).unwrap_err().to_string();
        assert!(stale.contains("file.json") && stale.contains("carries no stream id"), "{stale}");
        assert!(read_paired(&file, stdin, None, 36, 384).unwrap_err().to_string().contains("instead of `-`"));
        assert_eq!(read_paired(&file, Path::new("T.npy"), None, 36, 384).unwrap(), example());
        let shape = read_paired(&streamed, stdin, Some(id), 36, 385).unwrap_err().to_string();
        assert!(shape.contains("sidecar says shape [36, 384], the matrix is 36×385"), "{shape}");

        let mut json: serde_json::Value = serde_json::from_str(&streamed_text).unwrap();
        json["stream_id"] = "not-an-id".into();
        std::fs::write(&streamed, serde_json::to_vec(&json).unwrap()).unwrap();
        let e = read_with_stream_id(&streamed).unwrap_err().to_string();
        assert!(e.contains("streamed.json") && e.contains("'not-an-id' is not 32 hex digits"), "{e}");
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
