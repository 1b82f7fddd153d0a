//! `raytrace-transport`: the shadowed transport matrix of a scene, as a float32 `.npy`
//! (rows × basis columns) with its JSON sidecar. The algorithm lives in the library
//! (`raytrace_transport`); this binary parses flags, loads the scene, connects the rows to a
//! streaming `.npy` writer; the exit codes are `cli`'s (0 ok, 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use cli::provenance::{absolute, to_map};
use cli::{FlagContext, Progress};
use formats::basis::Basis;
use formats::npy::MatrixWriter;
use formats::scene::Scene;
use formats::shard::{job_digest, ShardInfo};
use formats::sidecar::{self, SceneRef, Sidecar, SidecarKind};
use formats::stream::StreamId;
use raytrace_transport::{
    BounceEstimator, BrdfSampling, CacheSpec, GlossySpec, MisHeuristic, Parameters, PixelSpec, Plan, RowSpec,
    SampleCount, SkipBounds, TexelSamplingMode, TransportError, TransportSpec,
};
use std::path::PathBuf;
use std::process::ExitCode;
use trace::SceneAccel;

const TOOL: cli::Tool = cli::tool!("raytrace-transport");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (from the repository root; later tools' examples read the files these write):
  # pixel rows of the scene camera, 64 pixels wide, cube:8 texel columns (T.npy + T.npy.json)
  raytrace-transport assets/bunny/bunny_on_plane.gltf --rows pixels --basis cube:8 --width 64 \\
      -o T.npy
  # vertex rows in SH order 4, with one interreflection bounce
  raytrace-transport assets/bunny/bunny_on_plane.gltf --rows vertices --basis sh:4 --bounces 1 \\
      -o V.npy
  # streamed into the next stage, the sidecar beside the pipe
  raytrace-transport assets/bunny/bunny_on_plane.gltf --rows vertices --basis cube:8 \\
      -o - --sidecar C.npy.json | wavelet-encode - --sidecar C.npy.json --keep-top 64 -o C.npz
  # T.npy's pixel rows in two shards (any machines, any order; shard-merge joins them)
  raytrace-transport assets/bunny/bunny_on_plane.gltf --rows pixels --basis cube:8 --width 64 \\
      --shard 0/2 -o T.0.npy
  raytrace-transport assets/bunny/bunny_on_plane.gltf --rows pixels --basis cube:8 --width 64 \\
      --shard 1/2 -o T.1.npy";

/// Ray-trace the shadowed transport matrix of a scene: one row per vertex or camera pixel,
/// one column per lighting basis function (cube-map texel or spherical harmonic).
///
/// Transport maps environment radiance to outgoing radiance, B = ρ/π ∫ L V max(0, n·ω) dω for
/// a diffuse point, so relighting is a matrix–vector product with the lighting's coefficients
/// in the same basis. Pixel rows of glossy materials are view-dependent,
/// ∫ L f(ω, ω_o) V max(0, n·ω) dω with ω_o towards the camera; vertex rows stay Lambertian.
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, max_term_width = 100, after_help = EXAMPLES)]
struct Args {
    /// Scene: glTF 2.0 (.gltf, .glb) or OBJ (+MTL; no camera).
    scene: PathBuf,

    /// What the rows are: `vertices` (one per mesh vertex, albedo not applied: relight
    /// multiplies by it; always Lambertian, whatever the vertex's material) or `pixels` (one
    /// per pixel of the scene camera and colour channel, albedo applied, background included;
    /// view-dependent where a material is glossy: the glTF metallic-roughness BRDF towards the
    /// camera, Lambertian only for roughness 1 and metallic 0). `--shard` and `--row-range`
    /// count these outputs (vertices or pixels), not matrix rows: a shard of a 3-channel run
    /// holds 3 rows per output.
    #[arg(long, value_enum)]
    rows: Rows,

    /// Lighting basis of the columns: `cube:R` (6·R² cube-map texels, R a power of two, 4 ≤ R
    /// ≤ 1024) or `sh:L` (L² real spherical harmonics, bands 0..L−1, L ≤ 64). The run says
    /// how many bytes it will write and hold, and is refused above the free disk, the memory
    /// available or --max-bytes.
    #[arg(long)]
    basis: String,

    // The image of `--rows pixels`.
    #[command(flatten)]
    size: cli::ImageSize,

    /// Which scene camera `--rows pixels` uses.
    #[arg(long, default_value_t = 0)]
    camera: usize,

    /// Jittered camera rays per pixel (box filter), stratified on the most nearly square grid;
    /// at most 4096.
    #[arg(long, default_value_t = 4)]
    pixel_samples: usize,

    /// Stratified rays per cube texel above a point's horizon (for sh:L: per texel of the
    /// internal integration cube, resolution max(8, 2L rounded up to a power of two)): with
    /// `--texel-sampling fixed` in every texel [default 1], with `adaptive` in the texels whose
    /// visibility is mixed [default 4]; at most 4096.
    #[arg(long, value_name = "N")]
    texel_samples: Option<usize>,

    /// How texels get their rays: `adaptive` = one jittered ray per texel, then --texel-samples
    /// fresh stratified rays in each texel whose ray disagrees with one of its 8 neighbours' on
    /// the cube (where an occluder's outline crosses it; small bright sources stop aliasing);
    /// `fixed` = --texel-samples rays in every texel, the rows of earlier versions byte for
    /// byte. Where no texel is mixed (nothing occludes), and with --texel-samples 1, adaptive
    /// gives the rows of one fixed ray per texel exactly.
    #[arg(long, value_enum, default_value_t = TexelSamplingArg::Adaptive)]
    texel_sampling: TexelSamplingArg,

    /// Ignore visibility (V = 1): no shadow rays.
    #[arg(long)]
    unshadowed: bool,

    /// Interreflections (Sloan et al. 2002): `0` = direct light only, N = light after up to N
    /// bounces (Mitsuba's max_depth N + 2), `auto` = until one more bounce adds less than
    /// --bounce-tolerance of the energy (a pilot pass on every 16th output decides; the count
    /// is in the sidecar statistics). Paths continue by BRDF sampling at glossy surfaces and
    /// cosine sampling at Lambertian ones. Coloured bounce surfaces make vertex rows 3-channel
    /// (row vertex·3 + c); vertex rows still exclude the vertex's own albedo. With --shard every
    /// shard runs the whole job's pilot (so all choose the same N); for many shards run it once
    /// (`--row-range 0..1`, its sidecar's statistics.bounces) and give every shard --bounces N:
    /// the rows are the same bytes.
    #[arg(long, default_value = "0", value_name = "N|auto", allow_negative_numbers = true)]
    bounces: raytrace_transport::Bounces,

    /// With `--bounces auto`: the fraction of the energy below which one more bounce stops.
    #[arg(long, default_value_t = 0.01, value_name = "T", value_parser = cli::values::finite_f64)]
    bounce_tolerance: f64,

    /// Interreflection paths per point (stratified cosine-weighted first directions); at most
    /// 65536. With `--bounce-estimator cache` they are the paths of glossy and uncovered
    /// receivers, and what `--bounce-record-paths auto` shares among the records.
    #[arg(long, default_value_t = 128, value_name = "S")]
    bounce_samples: usize,

    /// How the bounce light of Lambertian receivers is estimated: `cache` = a transfer cache
    /// (Ward et al. 1988): rows of --bounce-record-paths paths at sparse records, placed by a
    /// deterministic pass over the whole job (pixel centres or vertices, coarse to fine) and
    /// interpolated to every receiver with Ward's position and normal weights; receivers no
    /// record covers and glossy ones take --bounce-samples paths of their own. `paths` = the
    /// older estimator: --bounce-samples independent paths per receiver (reproduces its rows).
    #[arg(long, value_enum, default_value_t = BounceEstimatorArg::Cache)]
    bounce_estimator: BounceEstimatorArg,

    /// With `--bounce-estimator cache`: interreflection paths per cache record, at most
    /// 1048576, or `auto`: the paths --bounce-samples would spend on the receivers the records
    /// serve (Lambertian camera samples or vertices), shared by the records, as a power of two
    /// from 16 to 16384 (the count is in the sidecar statistics).
    #[arg(long, default_value = "auto", value_name = "P|auto", value_parser = record_paths)]
    bounce_record_paths: RecordPaths,

    /// With `--bounce-estimator cache`: Ward's accuracy a in (0, 2]: a record is used where
    /// |x − x_i|/R_i + √(1 − n·n_i) < a (R_i: the harmonic mean distance it sees); smaller is
    /// denser records, less interpolation bias and more noise.
    #[arg(long, default_value_t = 0.2, value_name = "A", value_parser = cli::values::finite_f64)]
    bounce_cache_error: f64,

    /// Glossy pixel hits: GGX visible-normal samples per hit, combined with the texel samples
    /// by multiple importance sampling (see --brdf-sampling); at most 65536.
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

    // `--shard I/K`, `--row-range A..B`: outputs (vertices or pixels, not matrix rows) of the
    // whole job; the shard's file and sidecar are for `shard-merge`, so not `-o -`.
    #[command(flatten)]
    shard: cli::ShardArgs,

    // `--seed` (one random stream per row), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,

    // `-o OUT.npy|-` (float32, rows × columns) and `--sidecar`.
    #[command(flatten)]
    output: cli::StreamOutput,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Rows {
    Vertices,
    Pixels,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum BounceEstimatorArg {
    Cache,
    Paths,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum TexelSamplingArg {
    Adaptive,
    Fixed,
}

/// `--texel-samples` when not given: one ray per texel (fixed), the refine grid of a mixed
/// texel (adaptive; 2 × 2: 16 gains little for twice the rays, bench/texels/README.md).
const DEFAULT_FIXED_TEXEL_SAMPLES: usize = 1;
const DEFAULT_ADAPTIVE_TEXEL_SAMPLES: usize = 4;

impl Args {
    fn texel_sampling(&self) -> (TexelSamplingMode, usize) {
        match self.texel_sampling {
            TexelSamplingArg::Fixed => {
                (TexelSamplingMode::Fixed, self.texel_samples.unwrap_or(DEFAULT_FIXED_TEXEL_SAMPLES))
            }
            TexelSamplingArg::Adaptive => {
                (TexelSamplingMode::Adaptive, self.texel_samples.unwrap_or(DEFAULT_ADAPTIVE_TEXEL_SAMPLES))
            }
        }
    }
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

/// `--bounce-record-paths`: a count, or `auto` (`None`).
#[derive(Clone, Copy, Debug)]
struct RecordPaths(Option<usize>);

fn record_paths(s: &str) -> Result<RecordPaths, String> {
    if s == "auto" {
        return Ok(RecordPaths(None));
    }
    s.parse::<usize>().map(|p| RecordPaths(Some(p))).map_err(|_| format!("{s:?}: expected a path count or `auto`"))
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

fn run(args: &Args) -> Result<()> {
    let basis: Basis = args.basis.parse().with_context(|| format!("--basis {}", args.basis))?;
    if args.shard.selection().is_some() && args.output.is_stdout() {
        // A shard's sidecar records the digest of its data, known only once the last byte is
        // written, and shard-merge reads SHARD.json beside the file: a shard is a file.
        bail!(
            "{}: a shard is written to a file (shard-merge checks it against the digest its sidecar records), not to `-o -`",
            if args.shard.shard.is_some() { "--shard" } else { "--row-range" }
        );
    }
    let sidecar_path = args.output.sidecar_path()?;
    cli::RunFiles::new().input_scene(&args.scene).output(&args.output.output).output(&sidecar_path).check()?;
    let pool = args.common.thread_pool()?;
    let threads = pool.current_num_threads();

    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    cli::warn_scene(&TOOL, &scene);
    let rows = match args.rows {
        Rows::Vertices => RowSpec::Vertices,
        Rows::Pixels => {
            let (width, height) = args.size.for_scene_camera(&scene, args.camera)?;
            RowSpec::Pixels(PixelSpec::for_camera(&scene, args.camera, width, height, args.pixel_samples)?)
        }
    };
    let (texel_sampling, texel_samples) = args.texel_sampling();
    let mut spec = TransportSpec::direct(rows, basis, texel_samples, !args.unshadowed, args.common.seed);
    spec.texel_sampling = texel_sampling;
    spec.bounces = match args.bounces {
        raytrace_transport::Bounces::Auto { .. } => {
            raytrace_transport::Bounces::Auto { tolerance: args.bounce_tolerance }
        }
        fixed => fixed,
    };
    spec.bounce_samples = args.bounce_samples;
    spec.bounce_estimator = match args.bounce_estimator {
        BounceEstimatorArg::Paths => BounceEstimator::Paths,
        BounceEstimatorArg::Cache => BounceEstimator::Cache(CacheSpec {
            record_paths: args.bounce_record_paths.0,
            error: args.bounce_cache_error,
        }),
    };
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
    spec.validate(&scene).flagged(flag_of)?;
    let unit = match args.rows {
        Rows::Vertices => "vertices",
        Rows::Pixels => "pixels",
    };
    let total_outputs = match spec.rows {
        RowSpec::Vertices => scene.positions.len(),
        // Saturating: an impossible size is refused by the estimate just below, naming the flags.
        RowSpec::Pixels(p) => p.width.saturating_mul(p.height),
    };
    let range = args.shard.rows(total_outputs, unit)?;
    let output = (!args.output.is_stdout()).then_some(args.output.output.as_path());
    TOOL.check_budget(&args.common, output, &estimate(args, &scene, &spec, threads, range.len())?)?;
    // The skip test's bounds tree is the BVH's own hierarchy, read off it as it is built.
    let (accel, skip_bounds) = pool.install(|| {
        if SkipBounds::needed(&spec) {
            let (accel, hierarchy) = SceneAccel::build_with_hierarchy(&scene);
            (accel, SkipBounds::from_hierarchy(&scene, &spec, hierarchy))
        } else {
            (SceneAccel::build(&scene), SkipBounds::new(&scene, &spec))
        }
    });
    let plan = Plan::with_skip_bounds(&scene, &accel, spec, skip_bounds).flagged(flag_of)?;

    let mut record = describe(args, &scene, &plan, threads)?;
    // A stream and its sidecar carry one fresh id (formats::stream). The reader of `-` reads
    // the header first and the sidecar after it, so the sidecar is written (atomically)
    // before the first byte, and the reader refuses a stale one of an earlier run.
    let stream_id = args.output.is_stdout().then(StreamId::fresh);
    let write_sidecar = |record: &Sidecar| match stream_id {
        Some(id) => sidecar::write_streamed(&sidecar_path, record, id),
        None => sidecar::write(&sidecar_path, record),
    };
    if stream_id.is_some() {
        write_sidecar(&record)?;
    }
    let n_cols = plan.shape()[1];
    let n_rows = range.len() * plan.channels();
    // A shard's sidecar is the whole job's (its `rows` say the full job) with its own shape
    // and the shard's range; the job digest is taken before the shape changes (it reads only
    // the columns) and ignores the per-process parameters (formats::shard::job_digest).
    let shard = args.shard.selection().map(|selection| ShardInfo {
        job: job_digest(&record),
        selection: selection.to_string(),
        start: range.start,
        end: range.end,
        total: total_outputs,
        unit: unit.to_string(),
        content_hash: String::new(),
    });
    record.shape = Some([n_rows, n_cols]);
    let mut writer = MatrixWriter::create_with_id(&args.output.output, n_rows, n_cols, stream_id)?;
    let progress = Progress::new(&TOOL, args.common.quiet, range.len() as u64, unit);
    let stats = plan.compute_outputs(
        &pool,
        range.clone(),
        |chunk| writer.write_rows(chunk),
        |done| progress.set_position(done as u64),
    )?;
    progress.finish();

    // The matrix and its sidecar appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        writer.finish()?;
        record.statistics = to_map("statistics", &stats)?;
        if let Some(mut shard) = shard {
            shard.content_hash = formats::atomic::written_digest(&args.output.output)?;
            record.shard = Some(shard);
        }
        write_sidecar(&record)?;
        Ok(())
    })?;
    if let Some(selection) = args.shard.selection() {
        TOOL.info(
            args.common.quiet,
            format_args!("shard {selection}: {unit} {}..{} of {total_outputs}", range.start, range.end),
        );
    }
    TOOL.info(
        args.common.quiet,
        format_args!(
            "{} rows x {} columns, {} rays in {:.2} s ({:.2} M rays/s, {:.2} M/s per thread), \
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
        ),
    );
    Ok(())
}

// ---- sizes, before any work ----------------------------------------------------------------

/// The sample counts' upper bounds (documented in `--help`): far above what converges, low
/// enough that a typo cannot start a run that never ends.
const MAX_PIXEL_SAMPLES: u64 = 4096;
const MAX_TEXEL_SAMPLES: u64 = 4096;
const MAX_BOUNCE_SAMPLES: u64 = 65536;
const MAX_BRDF_SAMPLES: u64 = 65536;
const MAX_RECORD_PATHS: u64 = 1 << 20;

/// What the run will write (the `.npy` and its sidecar) and hold (the row chunks in flight,
/// one accumulator row per thread, the texel tables), with every product checked; `selected`
/// is the number of outputs this run computes (a shard's, else all of them). The channel
/// count is its upper bound (3 wherever colours can mix; [`Plan::new`] decides exactly, after
/// the BVH it needs).
fn estimate(
    args: &Args,
    scene: &Scene,
    spec: &TransportSpec,
    threads: usize,
    selected: usize,
) -> Result<cli::Estimate> {
    use cli::budget::{at_most, Factor};
    at_most("--pixel-samples", args.pixel_samples as u64, MAX_PIXEL_SAMPLES, "camera rays per pixel")?;
    at_most("--texel-samples", spec.texel_samples as u64, MAX_TEXEL_SAMPLES, "rays per texel")?;
    at_most("--bounce-samples", args.bounce_samples as u64, MAX_BOUNCE_SAMPLES, "paths per point")?;
    at_most("--brdf-samples", args.brdf_samples as u64, MAX_BRDF_SAMPLES, "BRDF samples per glossy hit")?;
    if let Some(paths) = args.bounce_record_paths.0 {
        at_most("--bounce-record-paths", paths as u64, MAX_RECORD_PATHS, "paths per cache record")?;
    }
    let cols = spec.basis.len() as u64;
    let coloured = !scene.albedo_is_grey();
    let (outputs, channels, flag, flags) = match spec.rows {
        RowSpec::Pixels(p) => {
            Factor::product("--width/--height", &[("--width", p.width as u64), ("--height", p.height as u64)])?;
            let flags = format!("--width/--height ({} × {}) or --basis ({})", p.width, p.height, spec.basis);
            (selected as u64, if coloured { 3 } else { 1 }, "--width/--height", flags)
        }
        RowSpec::Vertices => {
            let bounces = spec.bounces != raytrace_transport::Bounces::Fixed(0);
            let channels = if coloured && bounces { 3 } else { 1 };
            (selected as u64, channels, "--basis", format!("--basis ({})", spec.basis))
        }
    };
    let rows = Factor::product(flag, &[("outputs", outputs), ("channels", channels)])?;
    let data = Factor::product(flag, &[("rows", rows.value), ("columns", cols), ("bytes", 4)])?;
    // Header (at most a few hundred bytes) and the sidecar (a few KiB).
    let written = data.value.saturating_add(64 << 10);
    let row_bytes = channels * cols * 4;
    let chunk_outputs = ((4u64 << 20) / (channels * cols)).clamp(64, 1024).min(outputs.max(1));
    let integration = spec.integration_resolution() as u64;
    // About 64 bytes per integration texel: its frame, solid angle and cone-tree node.
    let tables = 6 * integration * integration * 64;
    let held = row_bytes.saturating_mul(chunk_outputs.saturating_add(2 * threads as u64)).saturating_add(tables);
    // The bounce cache's records: at most one per output, each at most min(P, columns) entries
    // of a column index and `channels` values, within the cache's byte cap.
    let cache = match spec.bounce_estimator {
        BounceEstimator::Cache(c) if spec.bounces != raytrace_transport::Bounces::Fixed(0) => {
            let entries = c.record_paths.map_or(cols, |p| cols.min(p as u64));
            let record = entries * (4 + 4 * channels) + 128;
            record.saturating_mul(outputs).min(raytrace_transport::compute::CACHE_BYTES as u64)
        }
        _ => 0,
    };
    let held = held.saturating_add(cache);
    Ok(cli::Estimate::new(flags).write(written).hold(held))
}

/// The flag that set the value a request error is about.
fn flag_of(e: &TransportError) -> Option<&'static str> {
    Some(match e {
        TransportError::ZeroSamples(SampleCount::Texel) => "--texel-samples",
        TransportError::ZeroSamples(SampleCount::Bounce) => "--bounce-samples",
        TransportError::ZeroSamples(SampleCount::Brdf) => "--brdf-samples",
        TransportError::ZeroSamples(SampleCount::Pixel) => "--pixel-samples",
        TransportError::ZeroSamples(SampleCount::Record) => "--bounce-record-paths",
        TransportError::BadCacheError(_) => "--bounce-cache-error",
        TransportError::ZeroResolution { .. } => "--width/--height",
        TransportError::BadTolerance(_) => "--bounce-tolerance",
        TransportError::UnshadowedBounces => "--unshadowed",
        TransportError::UnsupportedBasis(_) | TransportError::Basis(_) => "--basis",
        TransportError::NoCamera { .. } => "--camera",
    })
}

/// The sidecar, statistics still empty.
fn describe(args: &Args, scene: &Scene, plan: &Plan<'_>, threads: usize) -> Result<Sidecar> {
    Ok(Sidecar {
        basis: Some(plan.spec().basis),
        rows: Some(plan.row_meaning()),
        channels: plan.channels(),
        albedo_applied: plan.albedo_applied(),
        scene: Some(SceneRef::new(absolute(&args.scene), scene)),
        shape: Some(plan.shape()),
        parameters: to_map("parameters", &Parameters::new(plan, scene, threads))?,
        ..TOOL.sidecar(SidecarKind::Transport)
    })
}
