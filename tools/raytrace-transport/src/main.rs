//! `raytrace-transport`: the shadowed transport matrix of a scene, as a float32 `.npy`
//! (rows × basis columns) with its JSON sidecar. The algorithm lives in the library
//! (`raytrace_transport`); this binary parses flags, loads the scene, connects the rows to a
//! streaming `.npy` writer and maps errors to exit codes (0 ok, 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use formats::basis::Basis;
use formats::npy::MatrixWriter;
use formats::scene::Scene;
use formats::sidecar::{self, SceneRef, Sidecar, SidecarKind};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use raytrace_transport::{
    BrdfSampling, GlossySpec, MisHeuristic, PixelSpec, Plan, RowSpec, Statistics, TransportSpec,
};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use trace::brdf::PbrBrdf;
use trace::SceneAccel;

const TOOL: &str = "raytrace-transport";

/// Ray-trace the shadowed transport matrix of a scene: one row per vertex or camera pixel,
/// one column per lighting basis function (cube-map texel or spherical harmonic).
///
/// Transport maps environment radiance to outgoing radiance, B = ρ/π ∫ L V max(0, n·ω) dω for
/// a diffuse point, so relighting is a matrix–vector product with the lighting's coefficients
/// in the same basis. Pixel rows of glossy materials are view-dependent,
/// ∫ L f(ω, ω_o) V max(0, n·ω) dω with ω_o towards the camera; vertex rows stay Lambertian.
#[derive(Parser, Debug)]
#[command(name = TOOL, version, max_term_width = 100)]
struct Args {
    /// Scene: glTF 2.0 (.gltf, .glb) or OBJ (+MTL; no camera).
    scene: PathBuf,

    /// What the rows are: `vertices` (one per mesh vertex, albedo not applied: relight
    /// multiplies by it; always Lambertian, whatever the vertex's material) or `pixels` (one
    /// per pixel of the scene camera and colour channel, albedo applied, background included;
    /// view-dependent where a material is glossy: the glTF metallic-roughness BRDF towards the
    /// camera, Lambertian only for roughness 1 and metallic 0).
    #[arg(long, value_enum)]
    rows: Rows,

    /// Lighting basis of the columns: `cube:R` (6·R² cube-map texels, R a power of two ≥ 4)
    /// or `sh:L` (L² real spherical harmonics, bands 0..L−1).
    #[arg(long)]
    basis: String,

    /// Image width for `--rows pixels` (default 256).
    #[arg(long)]
    width: Option<usize>,

    /// Image height for `--rows pixels` (default: from the width and the camera's aspect
    /// ratio).
    #[arg(long)]
    height: Option<usize>,

    /// Which scene camera `--rows pixels` uses.
    #[arg(long, default_value_t = 0)]
    camera: usize,

    /// Jittered camera rays per pixel (box filter), stratified on the most nearly square grid.
    #[arg(long, default_value_t = 4)]
    pixel_samples: usize,

    /// Stratified rays per cube texel above a point's horizon (for sh:L: per texel of the
    /// internal integration cube, resolution max(8, 2L rounded up to a power of two)).
    #[arg(long, default_value_t = 1)]
    texel_samples: usize,

    /// Ignore visibility (V = 1): no shadow rays.
    #[arg(long)]
    unshadowed: bool,

    /// Interreflections (Sloan et al. 2002): `0` = direct light only, N = light after up to N
    /// bounces (Mitsuba's max_depth N + 2), `auto` = until one more bounce adds less than
    /// --bounce-tolerance of the energy (a pilot pass on every 16th output decides; the count
    /// is in the sidecar statistics). Paths continue by BRDF sampling at glossy surfaces and
    /// cosine sampling at Lambertian ones. Coloured bounce surfaces make vertex rows 3-channel
    /// (row vertex·3 + c); vertex rows still exclude the vertex's own albedo.
    #[arg(long, default_value = "0", value_name = "N|auto")]
    bounces: raytrace_transport::Bounces,

    /// With `--bounces auto`: the fraction of the energy below which one more bounce stops.
    #[arg(long, default_value_t = 0.01, value_name = "T")]
    bounce_tolerance: f64,

    /// Interreflection paths per point (stratified cosine-weighted first directions).
    #[arg(long, default_value_t = 128, value_name = "S")]
    bounce_samples: usize,

    /// Glossy pixel hits: GGX visible-normal samples per hit, combined with the texel samples
    /// by multiple importance sampling (see --brdf-sampling).
    #[arg(long, default_value_t = 64, value_name = "N")]
    brdf_samples: usize,

    /// When glossy pixel hits add BRDF samples: `auto` = only for lobes too sharp for the
    /// texel samples (GGX α below two texel-sample spacings, π/(2R·√texel-samples)), `mis` =
    /// at every glossy hit, `texels` = never (texel-stratified samples only).
    #[arg(long, value_enum, default_value_t = BrdfSamplingArg::Auto)]
    brdf_sampling: BrdfSamplingArg,

    /// Multiple-importance-sampling weights of texel and BRDF samples (Veach 1997, §9.2):
    /// `power` (β = 2) or `balance`.
    #[arg(long, value_enum, default_value_t = MisHeuristicArg::Power)]
    mis_heuristic: MisHeuristicArg,

    /// Trace every ray, even those that provably hit nothing (a convex object alone, the sky
    /// side of a plane); the rows are the same, only slower: for measuring the skipping.
    #[arg(long)]
    no_skip: bool,

    /// Seed of the random streams (one per row); same seed → same bytes at any thread count.
    #[arg(long, default_value_t = 0)]
    seed: u64,

    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,

    /// No progress bar and no summary line.
    #[arg(long)]
    quiet: bool,

    /// Where to write the JSON sidecar (default: OUT.json; required with `-o -`, and then
    /// written before the first byte of data).
    #[arg(long)]
    sidecar: Option<PathBuf>,

    /// Output `.npy` (float32, rows × columns), or `-` for stdout.
    #[arg(short = 'o', long = "output", value_name = "OUT.npy|-")]
    output: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Rows {
    Vertices,
    Pixels,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum BrdfSamplingArg {
    Auto,
    Mis,
    Texels,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum MisHeuristicArg {
    Power,
    Balance,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{TOOL}: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// A closed downstream pipe (`| head`) is not an error of this tool.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain()
        .any(|c| c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe))
}

fn run(args: &Args) -> Result<()> {
    let basis: Basis = args.basis.parse().with_context(|| format!("--basis {}", args.basis))?;
    let streaming = formats::atomic::is_stdio(&args.output);
    let sidecar_path = match (&args.sidecar, streaming) {
        (Some(p), _) => p.clone(),
        (None, false) => sidecar::sidecar_path(&args.output),
        (None, true) => bail!("-o - streams the matrix to stdout: give --sidecar FILE for its sidecar"),
    };
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().context("starting worker threads")?;

    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    let rows = match args.rows {
        Rows::Vertices => RowSpec::Vertices,
        Rows::Pixels => RowSpec::Pixels(PixelSpec::for_camera(
            &scene,
            args.camera,
            args.width,
            args.height,
            args.pixel_samples,
        )?),
    };
    let mut spec = TransportSpec::direct(rows, basis, args.texel_samples, !args.unshadowed, args.seed);
    spec.bounces = match args.bounces {
        raytrace_transport::Bounces::Auto { .. } => raytrace_transport::Bounces::Auto { tolerance: args.bounce_tolerance },
        fixed => fixed,
    };
    spec.bounce_samples = args.bounce_samples;
    spec.skip_unoccludable = !args.no_skip;
    spec.glossy = GlossySpec {
        brdf_samples: args.brdf_samples,
        sampling: match args.brdf_sampling {
            BrdfSamplingArg::Auto => BrdfSampling::Auto,
            BrdfSamplingArg::Mis => BrdfSampling::Mis,
            BrdfSamplingArg::Texels => BrdfSampling::Texels,
        },
        heuristic: match args.mis_heuristic {
            MisHeuristicArg::Power => MisHeuristic::Power,
            MisHeuristicArg::Balance => MisHeuristic::Balance,
        },
    };
    // Validate before the (slow) BVH build, so bad requests fail at once.
    spec.validate(&scene)?;
    let accel = pool.install(|| SceneAccel::build(&scene));
    let plan = Plan::new(&scene, &accel, spec)?;

    let mut record = describe(args, &scene, &plan, threads)?;
    if streaming {
        // The stream's reader takes the sidecar after the header: it must exist first.
        sidecar::write(&sidecar_path, &record)?;
    }
    let [n_rows, n_cols] = plan.shape();
    let mut writer = MatrixWriter::create(&args.output, n_rows, n_cols)?;
    let bar = progress_bar(args.quiet, plan.outputs() as u64, args.rows);
    let stats = plan.compute(&pool, |chunk| writer.write_rows(chunk), |done| bar.set_position(done as u64))?;
    writer.finish()?;
    bar.finish_and_clear();

    record.statistics = statistics_json(&stats)?;
    sidecar::write(&sidecar_path, &record)?;
    if !args.quiet {
        eprintln!(
            "{TOOL}: {} rows x {} columns, {} rays in {:.2} s ({:.2} M rays/s, {:.2} M/s per thread), \
             {} texels ({} samples) skipped below the horizon, {} unoccludable samples skipped, \
             {} bounce(s): {} bounce rays ({} skipped); camera hits {} diffuse / {} glossy \
             ({} with {} BRDF samples), texel samples {} diffuse / {} glossy",
            stats.rows,
            n_cols,
            stats.rays_traced,
            stats.seconds,
            stats.rays_per_second * 1e-6,
            stats.rays_per_second_per_thread * 1e-6,
            stats.texels_below_horizon,
            stats.rays_skipped_below_horizon,
            stats.rays_skipped_unoccludable,
            stats.bounces,
            stats.bounce_rays,
            stats.bounce_rays_skipped,
            stats.diffuse_hits,
            stats.glossy_hits,
            stats.mis_hits,
            stats.brdf_samples,
            stats.diffuse_samples,
            stats.glossy_samples,
        );
    }
    Ok(())
}

/// The sidecar, statistics still empty.
fn describe(args: &Args, scene: &Scene, plan: &Plan, threads: usize) -> Result<Sidecar> {
    let spec = plan.spec();
    let texel = plan.texel_strata();
    let mut parameters = Map::new();
    parameters.insert("texel_samples".into(), json!(spec.texel_samples));
    parameters.insert("texel_strata".into(), json!([texel.nx, texel.ny]));
    parameters.insert("integration_cube_resolution".into(), json!(spec.integration_resolution()));
    if let (RowSpec::Pixels(p), Some(strata)) = (spec.rows, plan.pixel_strata()) {
        parameters.insert("pixel_samples".into(), json!(p.pixel_samples));
        parameters.insert("pixel_strata".into(), json!([strata.nx, strata.ny]));
    }
    parameters.insert("seed".into(), json!(spec.seed));
    parameters.insert("shadowed".into(), json!(spec.shadowed));
    parameters.insert(
        "bounces".into(),
        match spec.bounces {
            raytrace_transport::Bounces::Fixed(n) => json!(n),
            raytrace_transport::Bounces::Auto { tolerance } => json!({"auto": {"tolerance": tolerance}}),
        },
    );
    parameters.insert("bounce_samples".into(), json!(spec.bounce_samples));
    parameters.insert("skip_unoccludable".into(), json!(spec.skip_unoccludable));
    parameters.insert(
        "albedo_note".into(),
        json!(if plan.albedo_applied() {
            "rows include the albedo of every surface"
        } else {
            "rows exclude the albedo of the vertex itself (relight multiplies by it); bounce light includes the albedos it came off"
        }),
    );
    let glossy: Vec<&str> = scene
        .materials
        .iter()
        .filter(|m| !PbrBrdf { base_color: m.base_color, roughness: m.roughness, metallic: m.metallic }.is_lambertian())
        .map(|m| m.name.as_str())
        .collect();
    parameters.insert("glossy_materials".into(), json!(glossy));
    parameters.insert("vertex_rows_brdf".into(), json!("lambertian"));
    parameters.insert(
        "pixel_rows_brdf".into(),
        json!("gltf metallic-roughness (GGX, height-correlated Smith, Schlick) towards the camera; lambertian where roughness 1 and metallic 0"),
    );
    parameters.insert("bounce_vertex_brdf".into(), json!("material (BRDF sampling at glossy vertices, cosine at lambertian ones)"));
    parameters.insert("brdf_samples".into(), json!(spec.glossy.brdf_samples));
    parameters.insert("brdf_sampling".into(), json!(spec.glossy.sampling.name()));
    parameters.insert("mis_heuristic".into(), json!(spec.glossy.heuristic.name()));
    parameters.insert("threads".into(), json!(threads));
    parameters.insert("chunk_outputs".into(), json!(plan.chunk_outputs()));
    Ok(Sidecar {
        kind: SidecarKind::Transport,
        basis: Some(spec.basis),
        rows: Some(plan.row_meaning()),
        channels: plan.channels(),
        albedo_applied: plan.albedo_applied(),
        scene: Some(SceneRef { path: absolute(&args.scene)?, content_hash: scene.content_hash.clone() }),
        shape: Some(plan.shape()),
        parameters,
        statistics: Map::new(),
        command: std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect(),
        created_by: format!("{TOOL} {}", env!("CARGO_PKG_VERSION")),
    })
}

fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).with_context(|| format!("{}: cannot make the path absolute", path.display()))
}

fn statistics_json(stats: &Statistics) -> Result<Map<String, Value>> {
    match serde_json::to_value(stats)? {
        Value::Object(map) => Ok(map),
        other => bail!("statistics serialised to {other}, not an object"),
    }
}

fn progress_bar(quiet: bool, outputs: u64, rows: Rows) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let unit = match rows {
        Rows::Vertices => "vertices",
        Rows::Pixels => "pixels",
    };
    let bar = ProgressBar::with_draw_target(Some(outputs), ProgressDrawTarget::stderr());
    let template = format!("{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})");
    bar.set_style(ProgressStyle::with_template(&template).expect("valid template").progress_chars("=> "));
    bar
}
