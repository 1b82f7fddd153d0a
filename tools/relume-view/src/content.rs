//! What the viewer serves: the model, read once at start from the files on the command line
//! (and only those), and one frame for a [`FrameQuery`]. Environment-lit pixel rows are relit
//! exactly as `relight` does it (the map rotated about +Y and projected into the model's basis
//! by [`LightingProjector`], then the model's synthesis), DTIT models by
//! [`DtitRelighter::relight`] with the scene's lights, the first one moved or aimed by the
//! query. Vertex-row SH models are relit by the page: here they become the glTF of
//! [`gltf_export`] (the per-vertex transfer read back through the model's own kernel, one unit
//! lighting vector per SH coefficient, so that dense and CPCA models give the same numbers
//! their synthesis would) and the unrotated SH projection of every map.
//!
//! The model, maps and scene live as long as the process (a server relights them until it is
//! stopped), so they are leaked once at start and borrowed `'static` by the projectors and the
//! DTIT relighter.

use crate::request::{FrameQuery, RequestError};
use anyhow::{Context, Result};
use formats::basis::Basis;
use formats::envmap::LatLongMap;
use formats::image::RgbImage;
use formats::npy::{DenseMatrix, MatrixReader};
use formats::scene::gltf_export::{self, PrtMesh};
use formats::scene::{PunctualLight, Scene};
use formats::sidecar::{self, RowMeaning};
use glam::DVec3;
use models::dtit::{DtitModel, DtitRelighter};
use models::pca::PcaModel;
use models::{
    DenseTransport, LightingProjector, LightingTerms, Model, ModelKind, ModelLayout, PcaTransport, TransportModel,
    WaveletTransport,
};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Highest SH order the page's shader takes: 3·n² floats in ⌈3n²/4⌉ vertex attributes, with
/// position and albedo within WebGL2's guaranteed 16.
pub const MAX_PAGE_SH_ORDER: usize = 4;

/// The files the viewer was started with.
pub struct Inputs<'a> {
    pub model: &'a Path,
    pub envs: &'a [PathBuf],
    pub scene: Option<&'a Path>,
    /// `--width/--height`: the page's image of vertex rows.
    pub size: cli::ImageSize,
    /// `--seed`: the jitter of a DTIT model's edge samples (relight's `--seed`).
    pub seed: u64,
    /// `--edge-samples` (DTIT models; their default when `None`).
    pub edge_samples: Option<usize>,
}

/// One frame: linear radiance and the time its relighting took.
pub struct Frame {
    pub image: RgbImage,
    pub relight_ms: f64,
}

/// The loaded model, by how it is relit.
pub enum Content {
    /// Environment-lit pixel rows, relit here.
    Pixels { model: Model, projectors: Vec<LightingProjector<'static>>, width: usize, height: usize },
    /// A DTIT model bound to its scene, relit here.
    Dtit { relighter: DtitRelighter<'static>, lights: Vec<PunctualLight>, width: usize, height: usize },
    /// Vertex-row SH, relit by the page.
    Vertices { gltf: String, maps: &'static [LatLongMap], sh: Vec<Vec<[f64; 3]>>, order: usize },
}

/// What `/info.json` says, with the content.
pub struct Viewer {
    pub content: Content,
    pub info: Value,
}

fn leak<T>(value: T) -> &'static T {
    Box::leak(Box::new(value))
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

impl Viewer {
    /// Reads and checks everything before the server binds: a bad file is an error here
    /// (exit 2), never a failing request later.
    pub fn load(inputs: &Inputs<'_>) -> Result<Viewer> {
        let model_path = inputs.model;
        let sidecar_path = sidecar::sidecar_path(model_path);
        let model_sidecar = sidecar::read(&sidecar_path).context("reading the model's sidecar")?;
        let kind = ModelKind::from_sidecar(&model_sidecar)
            .with_context(|| format!("model sidecar {}", sidecar_path.display()))?;
        let maps_named = inputs.envs.iter().map(|p| file_name(p)).collect::<Vec<_>>();
        if kind == ModelKind::Dtit {
            if !inputs.envs.is_empty() {
                anyhow::bail!(
                    "--env: model {} is a dtit model, lit by its scene's point and spot lights, not by a map",
                    model_path.display()
                );
            }
            let viewer = load_dtit(model_path, &sidecar_path, &model_sidecar, inputs)?;
            check_size(inputs, &viewer.info)?;
            return Ok(viewer);
        }
        if inputs.envs.is_empty() {
            anyhow::bail!("a {} model is lit by an environment map: give --env MAP (one or more)", kind.name());
        }
        if inputs.edge_samples.is_some_and(|e| e != 0) {
            anyhow::bail!(
                "--edge-samples: model {} is a {} model; edge samples refine the direct light of DTIT models",
                model_path.display(),
                kind.name()
            );
        }
        let layout = ModelLayout::from_sidecar(&model_sidecar)
            .with_context(|| format!("model sidecar {}", sidecar_path.display()))?;
        let model = load_model(model_path, &sidecar_path, kind, &layout)?;
        let mut maps = Vec::with_capacity(inputs.envs.len());
        for path in inputs.envs {
            maps.push(LatLongMap::read(path).context("reading the environment map")?);
        }
        let maps: &'static [LatLongMap] = Box::leak(maps.into_boxed_slice());
        let describe = model.describe();
        match layout.rows {
            RowMeaning::Pixels { width, height, .. } => {
                if inputs.scene.is_some() {
                    anyhow::bail!("--scene: model {} has pixel rows, which need no scene", model_path.display());
                }
                if !layout.albedo_applied {
                    anyhow::bail!("model {}: pixel rows must include the albedo", model_path.display());
                }
                let projectors = maps.iter().map(|m| LightingProjector::new(m, layout.basis)).collect();
                let terms = match (&model, layout.basis) {
                    (Model::Wavelet(_), basis) => json!({"max": basis.len()}),
                    _ => Value::Null,
                };
                check_size(inputs, &json!({"width": width, "height": height}))?;
                let info = json!({
                    "mode": "pixels", "kind": kind.name(), "model": describe, "basis": layout.basis.to_string(),
                    "width": width, "height": height, "maps": maps_named, "terms": terms,
                });
                Ok(Viewer { content: Content::Pixels { model, projectors, width, height }, info })
            }
            RowMeaning::Vertices { .. } => {
                let Basis::Sh { order } = layout.basis else {
                    anyhow::bail!(
                        "model {}: vertex rows in basis {} are not shown by the viewer (the page relights \
                         per-vertex SH, sh:1 to sh:{MAX_PAGE_SH_ORDER}; pixel rows of any basis are relit by the server)",
                        model_path.display(),
                        layout.basis
                    );
                };
                if order > MAX_PAGE_SH_ORDER {
                    anyhow::bail!(
                        "model {}: sh:{order} has more per-vertex coefficients than the page's shader takes \
                         (at most sh:{MAX_PAGE_SH_ORDER})",
                        model_path.display()
                    );
                }
                let recorded = layout.scene.as_ref().ok_or(models::ModelError::NoSceneRef)?;
                let scene_path = inputs.scene.map_or_else(|| recorded.path.clone(), Path::to_path_buf);
                let scene = Scene::load(&scene_path).context("loading the model's scene")?;
                layout.check_scene(&scene).with_context(|| format!("scene {}", scene_path.display()))?;
                let camera = scene.cameras.first().ok_or_else(|| {
                    anyhow::anyhow!("scene {}: no camera to view the model from", scene_path.display())
                })?;
                let transfer = model.transfer_vectors();
                let gltf = gltf_export::prt_gltf(&PrtMesh {
                    positions: &scene.positions,
                    normals: &scene.normals,
                    albedo: &scene.albedo,
                    triangles: &scene.triangles,
                    camera: Some(camera),
                    order,
                    channels: 3,
                    transfer: &transfer,
                    albedo_applied: layout.albedo_applied,
                })?;
                let sh: Vec<Vec<[f64; 3]>> = maps.iter().map(|m| formats::sh::project_latlong(m, order)).collect();
                let (width, height) = inputs.size.for_camera(camera);
                let info = json!({
                    "mode": "vertices", "kind": kind.name(), "model": describe, "basis": layout.basis.to_string(),
                    "maps": maps_named, "order": order, "sh": sh,
                    "env_sizes": maps.iter().map(|m| [m.width(), m.height()]).collect::<Vec<_>>(),
                    "width": width, "height": height, "vertices": scene.positions.len(), "triangles": scene.triangles.len(),
                });
                Ok(Viewer { content: Content::Vertices { gltf, maps, sh, order }, info })
            }
            RowMeaning::GatherSamples { .. } => anyhow::bail!("model {}: gather-sample rows", model_path.display()),
        }
    }

    /// The frame of `query` (pixel rows and DTIT; vertex models are drawn by the page).
    pub fn frame(&self, query: &FrameQuery) -> Result<Frame, RequestError> {
        let bad = |why: String| Err(RequestError::Bad(why));
        let start = Instant::now();
        let image = match &self.content {
            Content::Pixels { model, projectors, width, height } => {
                if query.light.is_some() || query.aim.is_some() {
                    return bad("light/aim: only DTIT models are lit by point and spot lights".into());
                }
                let Some(projector) = projectors.get(query.map) else {
                    return bad(format!("map={}: the viewer has {} map(s)", query.map, projectors.len()));
                };
                let lighting = projector.lighting(query.rotate_deg);
                let mut out = vec![[0.0f32; 3]; width * height];
                match (model, query.terms) {
                    (Model::Wavelet(wavelet), Some(k)) => wavelet.synthesize_terms(&lighting, Some(k), &mut out),
                    (_, Some(_)) => return bad("terms: only Haar (wavelet-transport) models take K".into()),
                    (model, None) => model.synthesize(&lighting, &mut out),
                }
                RgbImage { width: *width, height: *height, pixels: out }
            }
            Content::Dtit { relighter, lights, .. } => {
                if query.rotate_deg != 0.0 || query.map != 0 || query.terms.is_some() {
                    return bad("rotate/map/terms: a DTIT model is lit by its lights (light=x,y,z, aim=x,y,z)".into());
                }
                let mut lights = lights.clone();
                if let Some(position) = query.light {
                    lights[0].position = position;
                }
                if let Some(aim) = query.aim {
                    lights[0].direction = DVec3::from_array(aim).normalize().to_array();
                }
                relighter.relight(&lights).total
            }
            Content::Vertices { .. } => {
                return bad("vertex models are relit by the page's WebGL (see /model.gltf); no server frame".into())
            }
        };
        Ok(Frame { image, relight_ms: start.elapsed().as_secs_f64() * 1e3 })
    }
}

/// `--width/--height` must agree with the image a pixel-row or DTIT model fixes.
fn check_size(inputs: &Inputs<'_>, info: &Value) -> Result<()> {
    let side = |k: &str| info[k].as_u64().unwrap_or(0) as usize;
    let (width, height) = (side("width"), side("height"));
    if !inputs.size.fits(width, height) {
        anyhow::bail!(
            "--width/--height ask for {} × {}, but model {} is a {width} × {height} image",
            inputs.size.width.unwrap_or(width),
            inputs.size.height.unwrap_or(height),
            inputs.model.display()
        );
    }
    Ok(())
}

/// Reads the model file of `kind`, checked against its sidecar's layout (relight's reading).
fn load_model(path: &Path, sidecar_path: &Path, kind: ModelKind, layout: &ModelLayout) -> Result<Model> {
    let fits = || format!("model {} does not fit its sidecar {}", path.display(), sidecar_path.display());
    Ok(match kind {
        ModelKind::DenseTransport => {
            let mut reader = MatrixReader::open(path).context("reading the model")?;
            layout.check_shape(reader.rows(), reader.cols()).with_context(fits)?;
            let mut matrix = DenseMatrix::try_zeros(reader.rows(), reader.cols())
                .with_context(|| format!("model {}", path.display()))?;
            let mut filled = 0;
            while filled < matrix.rows {
                let read = reader.read_rows(&mut matrix.data[filled * matrix.cols..]).context("reading the model")?;
                anyhow::ensure!(read > 0, "{}: truncated: {filled} of {} rows", path.display(), matrix.rows);
                filled += read;
            }
            Model::Dense(DenseTransport::new(layout.clone(), matrix).with_context(fits)?)
        }
        ModelKind::WaveletTransport => {
            let csr = formats::npz::read_csr(path).context("reading the wavelet model")?;
            Model::Wavelet(WaveletTransport::new(layout.clone(), &csr, LightingTerms::ALL).with_context(fits)?)
        }
        ModelKind::PcaModel => {
            let pca = PcaModel::read(path).context("reading the PCA model")?;
            Model::Pca(PcaTransport::new(layout.clone(), pca).with_context(fits)?)
        }
        ModelKind::Dtit => unreachable!("DTIT models are loaded by load_dtit"),
    })
}

fn load_dtit(
    model_path: &Path,
    sidecar_path: &Path,
    model_sidecar: &sidecar::Sidecar,
    inputs: &Inputs<'_>,
) -> Result<Viewer> {
    let model = DtitModel::load(model_path).context("reading the DTIT model")?;
    let recorded = model_sidecar
        .scene
        .as_ref()
        .ok_or(models::ModelError::NoSceneRef)
        .with_context(|| format!("model sidecar {}", sidecar_path.display()))?;
    let scene_path = inputs.scene.map_or_else(|| recorded.path.clone(), Path::to_path_buf);
    let scene = Scene::load(&scene_path).context("loading the model's scene")?;
    if scene.lights.is_empty() {
        anyhow::bail!("scene {}: no KHR_lights_punctual light to move", scene_path.display());
    }
    let (width, height) = (model.view.width, model.view.height);
    let describe =
        format!("dtit: {width}x{height} pixels, {} gathers, {} bounce(s)", model.gather_count(), model.bounces);
    let lights = scene.lights.clone();
    let scene = leak(scene);
    let accel = leak(trace::SceneAccel::build(scene));
    let model = leak(model);
    let mut relighter = model
        .bind(scene, accel)
        .with_context(|| format!("binding model {} to scene {}", model_path.display(), scene_path.display()))?;
    // relight's frames for the same E: its edge samples, drawn from the same seed.
    let edge_samples = inputs.edge_samples.unwrap_or(models::dtit::relight::DEFAULT_EDGE_SAMPLES);
    if edge_samples > 0 {
        models::dtit::relight::model_camera(scene, model_sidecar.rows.as_ref())
            .and_then(|camera| relighter.set_edge_samples(scene, camera, edge_samples, inputs.seed))
            .map_err(|e| anyhow::anyhow!("--edge-samples: {e}"))?;
    }
    let (min, max) = scene.bounds();
    let (min, max) = (min.as_vec3(), max.as_vec3());
    let info = json!({
        "mode": "dtit", "kind": "dtit", "model": describe, "width": width, "height": height, "maps": [],
        "lights": lights, "bounds": [min.to_array(), max.to_array()],
    });
    Ok(Viewer { content: Content::Dtit { relighter, lights, width, height }, info })
}
