//! `relight`: relights a precomputed transport model under an environment map and writes the
//! image. Thin CLI over the `relight` library; files are read and written through `formats`.
//! The exit codes are `cli`'s: 0 ok, 2 usage or runtime error (nothing is written then).

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use cli::provenance::{absolute, to_map};
use cli::{FlagContext, NotApplicable, Progress};
use formats::envmap::LatLongMap;
use formats::npy::{DenseMatrix, MatrixReader};
use formats::scene::Scene;
use formats::sh::Window;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use formats::stream::StreamId;
use models::pca::PcaModel;
use models::{DenseTransport, LightingTerms, PcaTransport, TermRule, WaveletTransport};
use relight::gbuffer::GBuffer;
use relight::negative::NegativeRadiance;
use relight::{
    frame_rotation, ImageParameters, ImageTarget, Model, ModelKind, ModelLayout, RelightError, Relighter, TimingReport,
    TransportModel,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod dtit_cli;
mod gltf_cli;

const TOOL: cli::Tool = cli::tool!("relight");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (after raytrace-transport's):
  relight T.npy --env assets/envmaps/courtyard.exr -o relit.exr --png relit.png
  # vertex rows rasterised through the camera, the map turned 90° about +Y, 8 timed frames
  relight V.npy --env assets/envmaps/sunrise.exr --rotate-y 90 --width 64 \\
      --frames 8 --timings timings.json -o relit_v.exr";

/// Relight a precomputed transport model under an environment map, or a direct-to-indirect
/// transfer model under point and spot lights.
///
/// Environment-lit models: the map is rotated about +Y, projected into the model's basis (cube
/// texel averages, SH coefficients, or the cube's Haar wavelets) and multiplied by the
/// transport: a dense matrix, a Haar-wavelet model (the K highest-ranked lighting terms, sparse
/// × sparse product) or a (clustered) PCA model (the lighting projected onto every cluster mean
/// and basis vector, then R multiply-adds per row), by the sidecar's `kind`. Pixel rows are the
/// image directly; vertex rows are rasterised through the scene camera (jittered primary rays,
/// barycentric interpolation, the environment as background). The EXR is linear radiance,
/// written with a sidecar; the PNG is sRGB with --exposure applied.
///
/// DTIT models (kind `dtit`, from dtit-build; Hašan, Pellacini & Bala 2006) are lit by the
/// scene's KHR_lights_punctual lights, or by --lights LIGHTS.json (a list of lights: one frame;
/// a list of lists: one frame each). Per frame: direct light with shadow rays at the gathers and
/// view samples, the Haar transform of the gather vector, the sparse mat-vec(s). The scene is
/// the one in the model's sidecar (or --scene), its content hash checked. Written for each
/// frame: OUT.exr (total = direct + indirect), OUT.direct.exr, OUT.indirect.exr, each with its
/// sidecar OUT….exr.json and an sRGB PNG of the same name (OUT.png, OUT.direct.png, …). When
/// more than one frame is written, the frame index follows the stem: OUT.000.exr,
/// OUT.000.direct.exr, OUT.000.indirect.exr, OUT.001.exr, ...
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, after_help = EXAMPLES)]
struct Args {
    /// Transport model with its sidecar MODEL.json: a dense float32 `.npy` (kind `transport`,
    /// rows × basis coefficients; `-` reads it from stdin, with --sidecar), a CSR `.npz` from
    /// wavelet-encode (kind `wavelet-transport`, basis haar:R), a pca-fit `.npz` (kind
    /// `pca-model`) or a dtit-build `.npz` (kind `dtit`).
    model: PathBuf,
    /// Environment map: a lat-long EXR or HDR of linear radiance (width = 2 × height). Required
    /// for every kind but `dtit`.
    #[arg(long, value_name = "ENV")]
    env: Option<PathBuf>,
    /// DTIT models: point and spot lights replacing the scene's KHR_lights_punctual lights (a
    /// list of lights = one frame, a list of per-frame lists = a sequence; format in
    /// formats::lights).
    #[arg(long, value_name = "LIGHTS.json")]
    lights: Option<PathBuf>,
    /// Rotate the lighting by DEG about +Y (right-handed: +X → −Z at 90°; the texel at u then
    /// lights from u − DEG/360).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true, value_parser = cli::values::finite_f64)]
    rotate_y: f64,
    /// Exposure of the PNG(s) in stops (the EXR stays linear).
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_negative_numbers = true, value_parser = cli::values::finite_f32)]
    exposure: f32,
    /// Wavelet models: relight each frame with its K highest-ranked Haar lighting terms
    /// [default: every non-zero term, the exact product].
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    terms: Option<u64>,
    /// Wavelet models: how the lighting terms are ranked: `magnitude` (‖L_j‖), `area` (‖L_j‖ ×
    /// the support's solid angle) or `transport` (‖L_j‖ × the norm of transport column j, Ng
    /// et al. 2003) [default: magnitude].
    #[arg(long, value_enum, value_name = "RULE", requires = "terms")]
    select: Option<Select>,
    /// SH models (dense `sh:L` rows, PCA models on an SH basis): multiply band l of the
    /// lighting's L bands by a window w_l before the product, against ringing (negative
    /// radiance) under small bright sources; Sloan 2008, "Stupid Spherical Harmonics (SH)
    /// Tricks", §Windowing. `hann`: w_l = (1 + cos(π l/L))/2; `lanczos`: w_l = sin(π l/L)/(π l/L)
    /// (w_0 = 1); `none`: w_l = 1. Refused for a cube, Haar or DTIT model.
    #[arg(long, value_enum, value_name = "WINDOW", default_value_t = ShWindow::None)]
    sh_window: ShWindow,
    /// DTIT models: E extra jittered camera rays (a square: 1, 4, 9, 16, ...; at most 4096),
    /// each with its own shadow rays, at the frame's edge pixels: those whose view samples
    /// disagree on a light (lit or dark), whose 4-neighbours see the lights otherwise or lie on
    /// another surface at a 2:1 contrast, across which a spot factor changes by more than 0.05
    /// or a light's irradiance at the lit samples by more than a tenth of its largest value
    /// (the falloff beside a point light), or that hold a lit silhouette. Where the E samples
    /// disagree on a light or on meeting the scene (a hard shadow or silhouette edge), 4E more
    /// on the next finer grid join them. The direct value of such a pixel is the mean of its
    /// S + E (+ 4E) samples; under a spot light, of its E (+ 4E) samples, each averaging the
    /// spot factor over its stratum where the cone's edge crosses it (4×4 points, no extra
    /// ray). Other pixels are
    /// unchanged. 0: the S stored view samples only [default: 9 for DTIT models, which keeps
    /// the demo's total error under 3 % at about twice the frame time of 0].
    #[arg(long, value_name = "E")]
    edge_samples: Option<usize>,
    /// Relight N frames and report the median ms/frame of each stage. Environment maps: the
    /// lighting rotated by --rotate-y + k·360°/N, the image written is frame 0 [default: 1].
    /// DTIT: frame k is lit by frame k mod L of the L light frames (the sequence repeats), the
    /// first min(N, L) frames are written [default: L]. At most 1000000.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    frames: Option<u64>,
    /// Scene of vertex rows and of DTIT models (default: the path in the model's sidecar); its
    /// content hash must match the sidecar's.
    #[arg(long, value_name = "SCENE")]
    scene: Option<PathBuf>,
    /// Camera index in the scene (vertex rows).
    #[arg(long, value_name = "N", default_value_t = 0)]
    camera: usize,
    // The image of vertex rows (pixel rows and DTIT models fix their own: the flags must
    // agree with it).
    #[command(flatten)]
    size: cli::ImageSize,
    /// Jittered primary rays per pixel for vertex rows (a square: 1, 4, 9, ...), box filter; at
    /// most 4096. The run says how many bytes it will write and hold, and is refused above the
    /// free disk, the memory available or --max-bytes.
    #[arg(long, value_name = "S", default_value_t = 4)]
    pixel_samples: usize,
    // `--seed` (of the sub-pixel jitter of vertex rows), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,
    /// The model's sidecar, when it is not MODEL.json (required when MODEL is `-`: the file the
    /// producer's --sidecar wrote, read after the stream's header and refused unless it is that
    /// stream's).
    #[arg(long, value_name = "FILE")]
    sidecar: Option<PathBuf>,
    /// Output image (linear RGB EXR, with a sidecar OUT.exr.json).
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    output: PathBuf,
    /// Also write an sRGB PNG (DTIT models always write one beside each EXR).
    #[arg(long, value_name = "OUT.png")]
    png: Option<PathBuf>,
    /// Write the median ms/frame of each stage as JSON.
    #[arg(long, value_name = "OUT.json")]
    timings: Option<PathBuf>,
    /// Vertex-row SH models: also write the per-vertex transfer as a glTF (custom attributes
    /// _PRT_SH_n on the scene's mesh, with its camera; docs/engines.md), which relume-view and
    /// engines load.
    #[arg(long, value_name = "OUT.gltf")]
    export_gltf: Option<PathBuf>,
}

/// `--select`: the ranking of a wavelet model's lighting terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Select {
    Magnitude,
    Area,
    Transport,
}

impl Select {
    fn name(self) -> &'static str {
        match self {
            Select::Magnitude => "magnitude",
            Select::Area => "area",
            Select::Transport => "transport",
        }
    }
}

/// `--sh-window`: the per-band window of SH lighting ([`formats::sh::Window`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ShWindow {
    None,
    Hann,
    Lanczos,
}

impl From<ShWindow> for Window {
    fn from(w: ShWindow) -> Window {
        match w {
            ShWindow::None => Window::None,
            ShWindow::Hann => Window::Hann,
            ShWindow::Lanczos => Window::Lanczos,
        }
    }
}

impl From<Select> for TermRule {
    fn from(s: Select) -> TermRule {
        match s {
            Select::Magnitude => TermRule::Magnitude,
            Select::Area => TermRule::Area,
            Select::Transport => TermRule::Transport,
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

fn run(args: &Args) -> Result<()> {
    let pool = args.common.thread_pool()?;
    pool.install(|| relight(args, pool.current_num_threads()))
}

/// The flag behind a relighting error.
fn flag_of(e: &RelightError) -> Option<&'static str> {
    match e {
        RelightError::PixelSamples(_) => Some("--pixel-samples"),
        RelightError::Model(e) => model_flag_of(e),
        RelightError::Frames => Some("--frames"),
        RelightError::DtitOutputName(_) => Some("-o"),
        RelightError::NoCamera { .. } => Some("--camera"),
        RelightError::ImageSize { .. } => Some("--width/--height"),
        _ => None,
    }
}

/// The flag behind a model's error.
fn model_flag_of(e: &models::ModelError) -> Option<&'static str> {
    match e {
        models::ModelError::Terms(_) => Some("--terms"),
        models::ModelError::ShWindow { .. } => Some("--sh-window"),
        _ => None,
    }
}

fn relight(args: &Args, threads: usize) -> Result<()> {
    cli::output::refuse_stdout(&args.output, "the image is written with its sidecar OUT.exr.json")?;
    if formats::atomic::is_stdio(&args.model) && args.sidecar.is_none() {
        anyhow::bail!("reading the model from stdin (`-`) needs its sidecar: --sidecar FILE");
    }
    let sidecar_path = args.sidecar.clone().unwrap_or_else(|| sidecar::sidecar_path(&args.model));
    // The DTIT outputs beside OUT.exr (OUT.direct.exr, ...) are checked against these inputs by
    // name in dtit_cli; here every file the command line names.
    let mut files = cli::RunFiles::new().input(&args.model).input(&sidecar_path);
    for input in args.env.iter().chain(&args.lights).chain(&args.scene) {
        files = files.input(input);
    }
    let mut files = files.output(&args.output).output(sidecar::sidecar_path(&args.output));
    for output in args.png.iter().chain(&args.timings).chain(&args.export_gltf) {
        files = files.output(output);
    }
    files.check()?;
    check_bounds(args)?;
    // `-`: the stream's header first. Reading it waits for the producer, which writes its
    // sidecar before the first byte; the sidecar must carry the stream's id (formats::stream),
    // so that a stale one of an earlier run is refused.
    let stream = if formats::atomic::is_stdio(&args.model) {
        let what = "reading the model from stdin (only a dense .npy transport can stream)";
        Some(MatrixReader::open(&args.model).context(what)?)
    } else {
        None
    };
    let (model_sidecar, sidecar_id) =
        sidecar::read_with_stream_id(&sidecar_path).context("reading the model's sidecar")?;
    if let Some(reader) = &stream {
        formats::stream::check_belongs(&sidecar_path, sidecar_id, reader.name(), reader.stream_id())
            .context("reading the model's sidecar")?;
    }
    let kind =
        ModelKind::from_sidecar(&model_sidecar).with_context(|| format!("model sidecar {}", sidecar_path.display()))?;
    if kind == ModelKind::Dtit {
        if args.export_gltf.is_some() {
            let why = "the glTF carries per-vertex SH transfer (vertex rows, basis sh:L)";
            return Err(NotApplicable { flag: "--export-gltf", what: "dtit model".into(), why })
                .with_context(|| format!("model {}", args.model.display()));
        }
        return dtit_cli::relight(args, threads, &sidecar_path, &model_sidecar);
    }
    if args.edge_samples.is_some_and(|e| e != 0) {
        let why = "edge samples refine the direct light of point and spot lights of DTIT models";
        return Err(NotApplicable { flag: "--edge-samples", what: format!("{} model", kind.name()), why })
            .with_context(|| format!("model {}", args.model.display()));
    }
    if args.lights.is_some() {
        let not_here =
            NotApplicable { flag: "--lights", what: format!("{} model", kind.name()), why: "it is lit by --env" };
        return Err(not_here).with_context(|| format!("model {}", args.model.display()));
    }
    let env_path = args
        .env
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("a {} model is lit by an environment map: give --env ENV", kind.name()))?;
    let layout = ModelLayout::from_sidecar(&model_sidecar)
        .with_context(|| format!("model sidecar {}", sidecar_path.display()))?;
    gltf_cli::check(args, &layout)?;
    // The image size first (vertex rows: from the scene camera), then the budget, then the work.
    let view = match layout.rows {
        RowMeaning::Pixels { width, height, .. } => {
            if !args.size.fits(width, height) {
                anyhow::bail!(
                    "--width/--height ask for {} × {}, but the model's pixel rows are a {width} × {height} image",
                    args.size.width.unwrap_or(width),
                    args.size.height.unwrap_or(height)
                );
            }
            View::Pixels { width, height }
        }
        _ => View::Vertices(Box::new(vertex_view(args, &layout)?)),
    };
    TOOL.check_budget(&args.common, Some(&args.output), &estimate(args, kind, &layout, &view)?)?;
    let model = load_model(args, kind, ModelFiles { sidecar: &sidecar_path, sidecar_id, stream }, &layout)?;
    let env = LatLongMap::read(env_path).context("reading the environment map")?;
    let gltf = match (&args.export_gltf, &view) {
        (Some(_), View::Vertices(v)) => Some(gltf_cli::gltf_text(&model, &layout, &v.scene, args.camera)?),
        _ => None,
    };

    let (target, scene_ref) = match view {
        View::Pixels { width, height } => (ImageTarget::Pixels { width, height }, layout.scene.clone()),
        View::Vertices(view) => {
            let (target, scene_ref) = vertex_target(args, *view)?;
            (target, Some(scene_ref))
        }
    };
    let relighter = Relighter::new(&model, &env, target)
        .and_then(|r| r.with_sh_window(args.sh_window.into()))
        .flagged(flag_of)
        .with_context(|| format!("model {}", args.model.display()))?;
    TOOL.info(args.common.quiet, format_args!("{}, {threads} thread(s)", model.describe()));

    let frames = args.frames.unwrap_or(1) as usize;
    let progress =
        if frames == 1 { Progress::hidden() } else { Progress::new(&TOOL, args.common.quiet, frames as u64, "frames") };
    let mut image = None;
    let mut timings = Vec::with_capacity(frames);
    for k in 0..frames {
        let frame = relighter.frame(frame_rotation(args.rotate_y, k, frames));
        timings.push(frame.timing);
        image.get_or_insert(frame.image);
        progress.inc(1);
    }
    progress.finish();
    let image = image.expect("at least one frame");

    let report = TimingReport::new(
        &timings,
        threads,
        (layout.matrix_rows(), layout.basis.len()),
        layout.outputs(),
        layout.basis.to_string(),
        model.describe(),
    );
    let negative = NegativeRadiance::of(&image);
    let window = match args.sh_window {
        ShWindow::None => String::new(),
        w => format!("; SH window {}", Window::from(w).name()),
    };
    TOOL.info(args.common.quiet, format_args!("{}{window}; {}", report.summary(), negative.summary()));

    // The image, its sidecar, the PNG and the timings appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        formats::image::write_exr(&args.output, &image).context("writing the image")?;
        let mut out_sidecar = image_sidecar(args, &layout, model.kind(), &image, scene_ref, &report)?;
        out_sidecar.statistics.insert("negative_radiance".into(), serde_json::to_value(negative)?);
        sidecar::write(&sidecar::sidecar_path(&args.output), &out_sidecar).context("writing the image's sidecar")?;
        if let Some(png) = &args.png {
            formats::image::write_png(png, &image, args.exposure).context("writing the PNG")?;
        }
        if let Some(path) = &args.timings {
            let json = serde_json::to_vec_pretty(&report).context("encoding the timings")?;
            formats::atomic::write_atomic(path, &json).context("writing the timings")?;
        }
        if let (Some(path), Some(text)) = (&args.export_gltf, &gltf) {
            formats::atomic::write_atomic(path, text.as_bytes()).context("writing the glTF")?;
        }
        Ok(())
    })
}

/// The model's sidecar, the stream id it carries, and the model's stream when it is `-`
/// (already opened: its header was read before the sidecar).
struct ModelFiles<'a> {
    sidecar: &'a Path,
    sidecar_id: Option<StreamId>,
    stream: Option<MatrixReader>,
}

/// Reads the model file of `kind`, checked against its sidecar's layout.
fn load_model(args: &Args, kind: ModelKind, files: ModelFiles<'_>, layout: &ModelLayout) -> Result<Model> {
    let sidecar_path = files.sidecar;
    if kind != ModelKind::WaveletTransport && (args.terms.is_some() || args.select.is_some()) {
        let flag = if args.terms.is_some() { "--terms" } else { "--select" };
        let why = "--terms and --select choose the Haar lighting terms of wavelet-transport models";
        return Err(NotApplicable { flag, what: format!("{} model", kind.name()), why })
            .with_context(|| format!("model {}", args.model.display()));
    }
    if kind != ModelKind::DenseTransport && formats::atomic::is_stdio(&args.model) {
        anyhow::bail!("a {} model is a .npz archive: give its file name, not `-`", kind.name());
    }
    let fits = || format!("model {} does not fit its sidecar {}", args.model.display(), sidecar_path.display());
    Ok(match kind {
        ModelKind::DenseTransport => {
            let reader = match files.stream {
                Some(reader) => reader,
                None => {
                    let reader = MatrixReader::open(&args.model).context("reading the model")?;
                    // A file saved from a stream (`-o - > T.npy`) carries its id too.
                    formats::stream::check_belongs(sidecar_path, files.sidecar_id, &args.model, reader.stream_id())
                        .context("reading the model's sidecar")?;
                    reader
                }
            };
            let matrix = read_dense(reader, sidecar_path, layout)?;
            Model::Dense(
                DenseTransport::new(layout.clone(), matrix)
                    .with_context(|| format!("model {}", args.model.display()))?,
            )
        }
        ModelKind::WaveletTransport => {
            // Either layout: scipy's f32 CSR or wavelet-encode --packed (i8 levels, row steps).
            let csr = formats::sparse::read_csr_or_packed(&args.model).context("reading the wavelet model")?;
            let terms = LightingTerms {
                count: args.terms.map(|k| k as usize),
                rule: args.select.unwrap_or(Select::Magnitude).into(),
            };
            Model::Wavelet(
                WaveletTransport::new(layout.clone(), &csr, terms).flagged(model_flag_of).with_context(fits)?,
            )
        }
        ModelKind::PcaModel => {
            let pca = PcaModel::read(&args.model).context("reading the PCA model")?;
            Model::Pca(PcaTransport::new(layout.clone(), pca).with_context(fits)?)
        }
        ModelKind::Dtit => unreachable!("DTIT models are relit by dtit_cli"),
    })
}

/// Reads a dense model, checking the header's shape against the sidecar before the data.
fn read_dense(mut reader: MatrixReader, sidecar_path: &Path, layout: &ModelLayout) -> Result<DenseMatrix> {
    let model = reader.name().to_path_buf();
    layout
        .check_shape(reader.rows(), reader.cols())
        .with_context(|| format!("model {} does not fit its sidecar {}", model.display(), sidecar_path.display()))?;
    let mut matrix =
        DenseMatrix::try_zeros(reader.rows(), reader.cols()).with_context(|| format!("model {}", model.display()))?;
    let mut filled = 0;
    while filled < matrix.rows {
        let read = reader.read_rows(&mut matrix.data[filled * matrix.cols..]).context("reading the model")?;
        anyhow::ensure!(read > 0, "{}: truncated: {filled} of {} rows", model.display(), matrix.rows);
        filled += read;
    }
    Ok(matrix)
}

// ---- sizes, before any work ----------------------------------------------------------------

/// Upper bounds of the counts (documented in `--help`).
const MAX_PIXEL_SAMPLES: u64 = 4096;
pub(crate) const MAX_FRAMES: u64 = 1_000_000;

/// The image an environment-lit model is relit into.
enum View {
    /// Pixel rows: the model's own image.
    Pixels { width: usize, height: usize },
    /// Vertex rows: rasterised through a scene camera.
    Vertices(Box<VertexView>),
}

/// The scene, its path and the image size of vertex rows, checked against the model.
struct VertexView {
    scene: Scene,
    path: PathBuf,
    width: usize,
    height: usize,
}

/// The counts' bounds, before anything is read.
fn check_bounds(args: &Args) -> Result<()> {
    use cli::budget::at_most;
    at_most("--pixel-samples", args.pixel_samples as u64, MAX_PIXEL_SAMPLES, "primary rays per pixel")?;
    at_most("--frames", args.frames.unwrap_or(1), MAX_FRAMES, "frames relit in one run")?;
    at_most(
        "--edge-samples",
        args.edge_samples.unwrap_or(0) as u64,
        models::dtit::relight::MAX_EDGE_SAMPLES as u64,
        "extra camera rays per edge pixel",
    )?;
    Ok(())
}

/// What relighting writes (the EXR, at most 12 bytes a pixel, the PNG, the sidecars) and holds
/// (the model as loaded, the G-buffer of vertex rows, the relit outputs and the image),
/// every product checked.
fn estimate(args: &Args, kind: ModelKind, layout: &ModelLayout, view: &View) -> Result<cli::Estimate> {
    use cli::budget::Factor;
    let (width, height, flags) = match view {
        View::Pixels { width, height } => (*width, *height, format!("the model {}", args.model.display())),
        View::Vertices(v) => (
            v.width,
            v.height,
            format!("--width/--height ({} × {}) or --pixel-samples ({})", v.width, v.height, args.pixel_samples),
        ),
    };
    let flag = "--width/--height";
    let pixels = Factor::product(flag, &[("--width", width as u64), ("--height", height as u64)])?;
    let image = pixels.bytes(12)?;
    let png = if args.png.is_some() { pixels.bytes(3)? } else { 0 };
    let gbuffer = match view {
        // A primary sample and its lookup: about 64 bytes.
        View::Vertices(_) => pixels.times(args.pixel_samples as u64)?.bytes(64)?,
        View::Pixels { .. } => 0,
    };
    let model = match kind {
        ModelKind::DenseTransport => {
            Factor::product(
                "the model",
                &[("rows", layout.matrix_rows() as u64), ("columns", layout.basis.len() as u64), ("bytes", 4)],
            )?
            .value
        }
        // A compressed archive: about four times its size once inflated and indexed.
        _ => std::fs::metadata(&args.model).map_or(0, |m| m.len()).saturating_mul(4),
    };
    let outputs = (layout.outputs() as u64).saturating_mul(12);
    Ok(cli::Estimate::new(flags)
        .write(image)
        .write(png)
        .write(64 << 10)
        .hold(model)
        .hold(gbuffer)
        .hold(outputs)
        .hold(image.saturating_mul(2)))
}

/// Loads and checks the scene of vertex rows and the image size of its camera.
fn vertex_view(args: &Args, layout: &ModelLayout) -> Result<VertexView> {
    let recorded = layout.scene.as_ref().ok_or(models::ModelError::NoSceneRef)?;
    let path = args.scene.clone().unwrap_or_else(|| recorded.path.clone());
    let scene = Scene::load(&path).context("loading the model's scene")?;
    cli::warn_scene(&TOOL, &scene);
    layout.check_scene(&scene).with_context(|| format!("scene {}", path.display()))?;
    let camera = scene
        .cameras
        .get(args.camera)
        .ok_or(RelightError::NoCamera { index: args.camera, count: scene.cameras.len() })
        .flagged(flag_of)?;
    let (width, height) = args.size.for_camera(camera);
    Ok(VertexView { scene, path, width, height })
}

/// Casts the camera's primary rays of vertex rows.
fn vertex_target(args: &Args, view: VertexView) -> Result<(ImageTarget, SceneRef)> {
    let VertexView { scene, path, width, height } = view;
    let camera = &scene.cameras[args.camera];
    let accel = trace::SceneAccel::build(&scene);
    let gbuffer =
        GBuffer::build(&scene, &accel, camera, width, height, args.pixel_samples, args.common.seed).flagged(flag_of)?;
    let scene_ref = SceneRef::new(absolute(&path), &scene);
    Ok((ImageTarget::Vertices { gbuffer, albedo: scene.albedo }, scene_ref))
}

/// The sidecar of the written image.
fn image_sidecar(
    args: &Args,
    layout: &ModelLayout,
    model_kind: ModelKind,
    image: &formats::image::RgbImage,
    scene: Option<SceneRef>,
    report: &TimingReport,
) -> Result<Sidecar> {
    let (camera, pixel_samples) = match layout.rows {
        RowMeaning::Pixels { camera, pixel_samples, .. } => (camera, pixel_samples),
        _ => (args.camera, args.pixel_samples),
    };
    let parameters = ImageParameters {
        model: absolute(&args.model),
        model_kind: model_kind.name(),
        model_basis: layout.basis.to_string(),
        model_rows: match layout.rows {
            RowMeaning::Pixels { .. } => "pixels",
            _ => "vertices",
        },
        env: args.env.as_deref().map(absolute),
        terms: args.terms,
        select: args.select.map(Select::name),
        rotate_y_deg: args.rotate_y,
        exposure_ev: args.exposure,
        frames: args.frames,
        seed: args.common.seed,
        sh_window: (args.sh_window != ShWindow::None).then(|| Window::from(args.sh_window).name()),
    };
    Ok(Sidecar {
        rows: Some(RowMeaning::Pixels { width: image.width, height: image.height, camera, pixel_samples }),
        channels: 3,
        albedo_applied: true,
        scene,
        parameters: to_map("parameters", &parameters)?,
        statistics: to_map("statistics", report)?,
        ..TOOL.sidecar(SidecarKind::Image)
    })
}
