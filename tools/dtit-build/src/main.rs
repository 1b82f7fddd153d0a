//! `dtit-build`: the direct-to-indirect transfer precompute (Hašan, Pellacini & Bala 2006).
//! The algorithm lives in the library (`dtit_build`); this binary parses flags, loads the
//! scene, shows progress, writes the model and its sidecar; the exit codes are `cli`'s (0 ok,
//! 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{ArgGroup, Parser, ValueEnum};
use cli::provenance::{absolute, to_map};
use cli::{FlagContext, Progress};
use dtit_build::gathers::FootprintRegion;
use dtit_build::shard::DtitShard;
use dtit_build::transfer_pick::TransferPick;
use dtit_build::DtitModel;
use dtit_build::{BuildOptions, DtitError, KeepRule, Parameters, Statistics, StrataOrder};
use formats::scene::Scene;
use formats::shard::{Selection, ShardInfo};
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use trace::SceneAccel;

const TOOL: cli::Tool = cli::tool!("dtit-build");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples:
  # Direct-to-Indirect Transfer of the Cornell box: 256 gathers, 32 pixels wide, 64 terms a row
  dtit-build assets/cornell/cornell_box.gltf --gathers 256 --width 32 --keep-top 64 -o dtit.npz
  # relit under the scene's own light (total, .direct and .indirect images), then under a
  # moving point light and spot: 8 frames, moving.000.exr … moving.007.exr
  relight dtit.npz -o dtit.exr
  relight dtit.npz --lights assets/cornell/moving_lights.json --frames 8 -o moving.exr";

/// Precompute a direct-to-indirect transfer model: the matrix that turns direct light at
/// gather samples on the surfaces into indirect light at the camera's pixels, Haar-compressed
/// per row, for relighting an interior under moving point and spot lights.
///
/// Writes OUT (a `.npz`: the final-gather matrix in scipy's CSR layout, plus the gather samples,
/// the view samples and, for --bounces > 1, the gather-to-gather matrix) and OUT.json.
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, max_term_width = 100, after_help = EXAMPLES)]
#[command(group(ArgGroup::new("keep").required(true).args(["keep_top", "keep_energy"])))]
struct Args {
    /// Scene: glTF 2.0 (.gltf, .glb) with a camera and at least one KHR_lights_punctual
    /// point or spot light.
    scene: PathBuf,

    /// Gather samples N, a power of 4 (e.g. 4096, 16384, 65536): area-uniform, stratified,
    /// laid out on a √N×√N square in k-d/Morton order; at most 1048576 (4^10). The run says how
    /// many bytes it will write and hold, and is refused above the free disk, the memory
    /// available or --max-bytes.
    #[arg(long)]
    gathers: usize,

    // The image of the view samples.
    #[command(flatten)]
    size: cli::ImageSize,

    /// Which scene camera.
    #[arg(long, default_value_t = 0)]
    camera: usize,

    /// Jittered view samples per pixel (a square number; box filter) for direct light: at
    /// most one shadow ray per light and frame each; at most 4096.
    #[arg(long, default_value_t = 4)]
    pixel_samples: usize,

    /// How many of each pixel's samples (the first T, 1 ≤ T ≤ --pixel-samples) its transfer
    /// row averages: each costs N visibility rays in the precompute. Indirect light is smooth,
    /// so 1 is usually enough; T = --pixel-samples box-filters it exactly.
    #[arg(long, default_value_t = 1)]
    transfer_samples: usize,

    /// Which of a pixel's view samples are its --transfer-samples T: `random` (T distinct
    /// samples drawn per pixel, so the row is an unbiased estimate of the pixel's box-filtered
    /// mean) or `first` (samples 0..T, the builds before this flag: always the same cells of
    /// the jitter grid, so with 4 samples and T = 1 the indirect image is shifted a quarter
    /// pixel)
    #[arg(long, value_enum, default_value_t = TransferPickArg::Random)]
    transfer_pick: TransferPickArg,

    /// Footprint points M per gather (1 to 64): M > 1 stores M stratified points of each
    /// gather's patch, and relighting averages the gather's direct light (spot factor, cosine,
    /// shadow) over them instead of taking it at the gather point alone, so a spot cone's or a
    /// shadow's edge across a patch lights it in proportion. Costs M shadow rays per gather and
    /// light per frame (rays are cast only where light arrives); 1 keeps the gather point (the
    /// builds before footprints).
    #[arg(long, value_name = "M", default_value_t = 16)]
    gather_footprint: usize,

    /// Where the --gather-footprint points lie: `stratum` (all of the gather's stratum,
    /// stratified: the gathers' total direct flux is held to about a percent) or `seen` (the
    /// part of the gather's stratum joined to its own triangle that the gather point sees:
    /// floor under a block, or a split stratum's far cell, then no longer darkens or lightens
    /// a gather that receivers see; the flux is unbiased but not stratified across such parts).
    #[arg(long, value_enum, default_value_t = FootprintRegionArg::Seen)]
    footprint_region: FootprintRegionArg,

    /// How the triangles are laid end to end on the area line whose equal stretches are the
    /// gathers' strata: `scene-order` (the file's order; a tessellated quad laid out row by
    /// row then splits the strata at its row ends into two cells on opposite sides) or
    /// `connected` (runs of touching triangles chained end to end, so a row-by-row grid
    /// becomes a boustrophedon and the strata stay whole patches; scene-order is the builds
    /// before this flag).
    #[arg(long, value_enum, default_value_t = GatherStrataArg::Connected)]
    gather_strata: GatherStrataArg,

    /// Indirect bounces carried by the model: 1 = the final gather only; B > 1 adds the
    /// gather-to-gather matrix for B − 1 further bounces (indirect = F·(I + M)·direct); at most
    /// 64.
    #[arg(long, default_value_t = 1)]
    bounces: usize,

    /// Keep the K largest Haar coefficients of every row.
    #[arg(long, value_name = "K")]
    keep_top: Option<usize>,

    /// Keep the fewest largest Haar coefficients of every row that hold this fraction (0, 1]
    /// of its energy (sum of squares).
    #[arg(long, value_name = "F", value_parser = cli::values::finite_f64)]
    keep_energy: Option<f64>,

    // `--seed` (of the gather placement and sub-pixel jitter), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,

    // `--shard I/K`, `--row-range A..B`: the rows are F's pixel rows, then K's gather rows
    // (bounces > 1); a shard writes the rows' part of the model (dtit_build::shard), which
    // shard-merge joins.
    #[command(flatten)]
    shard: cli::ShardArgs,

    /// Output model (.npz); its sidecar goes to OUT.json.
    #[arg(short = 'o', long = "output", value_name = "DTIT.npz")]
    output: PathBuf,
}

/// What a run writes: the model, or one shard of it (one value per run: no need to box).
#[allow(clippy::large_enum_variant)]
enum Output {
    Model(DtitModel),
    Shard(DtitShard, Selection),
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

/// Upper bounds of the counts (documented in `--help`): 4^10 gathers make rows of 4 MiB of
/// doubles per thread and a gather-to-gather matrix of up to 2^40 entries; more is beyond
/// any interior this precompute is meant for.
const MAX_GATHERS: u64 = 1 << 20;
const MAX_PIXEL_SAMPLES: u64 = 4096;
/// Relighting applies B − 1 bounces per frame: beyond 64 the series has long converged.
const MAX_BOUNCES: u64 = 64;

/// What the build writes (the final-gather matrix F, pixels × kept coefficients of 4-byte value
/// and 4-byte index, the K matrix of --bounces > 1, gathers × kept, the gather and view
/// samples) and holds (those, plus one dense row of doubles per thread), every product checked.
fn estimate(options: &BuildOptions, threads: usize) -> Result<cli::Estimate> {
    use cli::budget::{at_most, Factor};
    at_most("--gathers", options.gathers as u64, MAX_GATHERS, "gather samples")?;
    at_most("--pixel-samples", options.pixel_samples as u64, MAX_PIXEL_SAMPLES, "view samples per pixel")?;
    at_most("--bounces", options.bounces as u64, MAX_BOUNCES, "indirect bounces")?;
    let gathers = options.gathers as u64;
    let kept = match options.keep {
        KeepRule::Top(k) => (k as u64).min(gathers),
        _ => gathers,
    };
    let flag = "--width/--height";
    let pixels = Factor::product(flag, &[("--width", options.width as u64), ("--height", options.height as u64)])?;
    let f = pixels.times(kept)?.bytes(8)?.saturating_add(pixels.bytes(8)?);
    let k = if options.bounces > 1 {
        Factor::product("--gathers", &[("gathers", gathers), ("kept", kept)])?.bytes(8)?
    } else {
        0
    };
    // Position, normal, albedo and patch of a gather; position, normal and weights of a view sample.
    let samples = (gathers * 64).saturating_add(pixels.times(options.pixel_samples as u64)?.bytes(48)?).saturating_add(
        gathers.saturating_mul(if options.footprint > 1 { options.footprint as u64 } else { 0 }).saturating_mul(12),
    );
    let rows = gathers.saturating_mul(16).saturating_mul(threads as u64);
    let flags = format!(
        "--width/--height ({} × {}), --gathers ({}) or the keep rule",
        options.width, options.height, options.gathers
    );
    Ok(cli::Estimate::new(flags).write(f).write(k).write(samples).hold(f).hold(k).hold(samples).hold(rows))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum TransferPickArg {
    First,
    Random,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum FootprintRegionArg {
    Stratum,
    Seen,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum GatherStrataArg {
    SceneOrder,
    Connected,
}

fn run(args: &Args) -> Result<()> {
    cli::output::refuse_stdout(&args.output, "the model is a .npz archive, which cannot stream")?;
    cli::RunFiles::new()
        .input_scene(&args.scene)
        .output(&args.output)
        .output(sidecar::sidecar_path(&args.output))
        .check()?;
    let keep = match (args.keep_top, args.keep_energy) {
        (Some(k), None) => KeepRule::Top(k),
        (None, Some(f)) => KeepRule::Energy(f),
        _ => bail!("give exactly one of --keep-top and --keep-energy"),
    };
    let pool = args.common.thread_pool()?;
    let threads = pool.current_num_threads();
    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    cli::warn_scene(&TOOL, &scene);
    let (width, height) = args.size.for_scene_camera(&scene, args.camera)?;
    let options = BuildOptions {
        camera: args.camera,
        width,
        height,
        pixel_samples: args.pixel_samples,
        transfer_samples: args.transfer_samples,
        transfer_pick: match args.transfer_pick {
            TransferPickArg::First => TransferPick::First,
            TransferPickArg::Random => TransferPick::Random,
        },
        gathers: args.gathers,
        bounces: args.bounces,
        keep,
        footprint: args.gather_footprint,
        footprint_region: match args.footprint_region {
            FootprintRegionArg::Stratum => FootprintRegion::Stratum,
            FootprintRegionArg::Seen => FootprintRegion::Seen,
        },
        strata: match args.gather_strata {
            GatherStrataArg::SceneOrder => StrataOrder::SceneOrder,
            GatherStrataArg::Connected => StrataOrder::Connected,
        },
        seed: args.common.seed,
    };
    // The flag behind a request error.
    let flag_of = |e: &DtitError| match e {
        DtitError::GatherCount(_) => Some("--gathers"),
        DtitError::NoCamera { .. } => Some("--camera"),
        DtitError::BadOption { option, .. } => match *option {
            "keep" if args.keep_top.is_some() => Some("--keep-top"),
            "keep" => Some("--keep-energy"),
            "bounces" => Some("--bounces"),
            "pixel_samples" => Some("--pixel-samples"),
            "transfer_samples" => Some("--transfer-samples"),
            "footprint" => Some("--gather-footprint"),
            "width" | "height" => Some("--width/--height"),
            _ => None,
        },
        _ => None,
    };
    options.validate(&scene).flagged(flag_of)?;
    let rows = args.shard.rows(options.total_rows(), "rows (pixels, then gathers when --bounces > 1)")?;
    TOOL.check_budget(&args.common, Some(&args.output), &estimate(&options, threads)?)?;

    let start = Instant::now();
    let progress = Progress::new(&TOOL, args.common.quiet, rows.len() as u64, "rows");
    let (part, stats) = pool.install(|| {
        let accel = SceneAccel::build(&scene);
        dtit_build::build_rows(&scene, &accel, &options, rows.clone(), |rows| progress.set_position(rows as u64))
    })?;
    progress.finish();
    let seconds = start.elapsed().as_secs_f64();

    let pixels = width * height;
    // The whole run's sidecar, in a shard too (its ShardInfo says which rows it holds).
    let sidecar = Sidecar {
        rows: Some(RowMeaning::Pixels { width, height, camera: options.camera, pixel_samples: options.pixel_samples }),
        scene: Some(SceneRef::new(absolute(&args.scene), &scene)),
        shape: Some([pixels, options.gathers]),
        parameters: to_map("parameters", &Parameters::new(&options, &part.gathers))?,
        statistics: to_map("statistics", &Statistics::new(&stats, &options, seconds, threads))?,
        ..TOOL.sidecar(SidecarKind::Dtit)
    };
    let output = match args.shard.selection() {
        None => Output::Model(part.into_model().expect("a run without --shard or --row-range computes every row")),
        Some(selection) => Output::Shard(part, selection),
    };
    // No model (or shard) without its sidecar: both appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        let sidecar = match &output {
            Output::Model(model) => {
                model.save(&args.output).context("cannot write the model")?;
                sidecar.clone()
            }
            Output::Shard(part, selection) => {
                part.save(&args.output).context("cannot write the shard")?;
                let shard = ShardInfo {
                    job: formats::shard::job_digest(&sidecar),
                    selection: selection.to_string(),
                    start: rows.start,
                    end: rows.end,
                    total: options.total_rows(),
                    unit: dtit_build::shard::UNIT.into(),
                    content_hash: formats::atomic::written_digest(&args.output)?,
                };
                Sidecar { shard: Some(shard), ..sidecar.clone() }
            }
        };
        sidecar::write(&sidecar::sidecar_path(&args.output), &sidecar)?;
        Ok(())
    })?;
    TOOL.info(
        args.common.quiet,
        format_args!(
            "{} gathers, {width}x{height} pixels x {} samples, {} bounce(s): {:.1} s ({threads} threads, {:.2} M rays/s); \
             F {} coefficients ({:.1}/row){}; wrote {}",
            options.gathers,
            options.pixel_samples,
            options.bounces,
            seconds,
            stats.rays as f64 / seconds / 1e6,
            stats.final_gather_nnz,
            stats.final_gather_nnz as f64 / pixels as f64,
            if options.bounces > 1 {
                format!(", K {} ({:.1}/row)", stats.bounce_nnz, stats.bounce_nnz as f64 / options.gathers as f64)
            } else {
                String::new()
            },
            args.output.display()
        ),
    );
    Ok(())
}
