//! `dtit-build`: the direct-to-indirect transfer precompute (Hašan, Pellacini & Bala 2006).
//! The algorithm lives in the library (`dtit_build`); this binary parses flags, loads the
//! scene, shows progress, writes the model and its sidecar; the exit codes are `cli`'s (0 ok,
//! 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{ArgGroup, Parser};
use cli::provenance::{absolute, to_map};
use cli::{FlagContext, Progress};
use dtit_build::{BuildOptions, DtitError, KeepRule, Parameters, Statistics};
use formats::scene::Scene;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use trace::SceneAccel;

const TOOL: cli::Tool = cli::tool!("dtit-build");

/// Precompute a direct-to-indirect transfer model: the matrix that turns direct light at
/// gather samples on the surfaces into indirect light at the camera's pixels, Haar-compressed
/// per row, for relighting an interior under moving point and spot lights.
///
/// Writes OUT (a `.npz`: the final-gather matrix in scipy's CSR layout, plus the gather samples,
/// the view samples and, for --bounces > 1, the gather-to-gather matrix) and OUT.json.
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, max_term_width = 100)]
#[command(group(ArgGroup::new("keep").required(true).args(["keep_top", "keep_energy"])))]
struct Args {
    /// Scene: glTF 2.0 (.gltf, .glb) with a camera and at least one KHR_lights_punctual
    /// point or spot light.
    scene: PathBuf,

    /// Gather samples N, a power of 4 (e.g. 4096, 16384, 65536): area-uniform, stratified,
    /// laid out on a √N×√N square in k-d/Morton order.
    #[arg(long)]
    gathers: usize,

    // The image of the view samples.
    #[command(flatten)]
    size: cli::ImageSize,

    /// Which scene camera.
    #[arg(long, default_value_t = 0)]
    camera: usize,

    /// Jittered view samples per pixel (a square number; box filter) for direct light: at
    /// most one shadow ray per light and frame each.
    #[arg(long, default_value_t = 4)]
    pixel_samples: usize,

    /// How many of each pixel's samples (the first T, 1 ≤ T ≤ --pixel-samples) its transfer
    /// row averages: each costs N visibility rays in the precompute. Indirect light is smooth,
    /// so 1 is usually enough; T = --pixel-samples box-filters it exactly.
    #[arg(long, default_value_t = 1)]
    transfer_samples: usize,

    /// Indirect bounces carried by the model: 1 = the final gather only; B > 1 adds the
    /// gather-to-gather matrix for B − 1 further bounces (indirect = F·(I + M)·direct).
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

    /// Output model (.npz); its sidecar goes to OUT.json.
    #[arg(short = 'o', long = "output", value_name = "DTIT.npz")]
    output: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

fn run(args: &Args) -> Result<()> {
    cli::output::refuse_stdout(&args.output, "the model is a .npz archive, which cannot stream")?;
    cli::RunFiles::new().input(&args.scene).output(&args.output).output(sidecar::sidecar_path(&args.output)).check()?;
    let keep = match (args.keep_top, args.keep_energy) {
        (Some(k), None) => KeepRule::Top(k),
        (None, Some(f)) => KeepRule::Energy(f),
        _ => bail!("give exactly one of --keep-top and --keep-energy"),
    };
    let pool = args.common.thread_pool()?;
    let threads = pool.current_num_threads();
    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    cli::warn_scene(&TOOL, args.common.quiet, &scene);
    let (width, height) = args.size.for_scene_camera(&scene, args.camera)?;
    let options = BuildOptions {
        camera: args.camera,
        width,
        height,
        pixel_samples: args.pixel_samples,
        transfer_samples: args.transfer_samples,
        gathers: args.gathers,
        bounces: args.bounces,
        keep,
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
            "width" | "height" => Some("--width/--height"),
            _ => None,
        },
        _ => None,
    };
    options.validate(&scene).flagged(flag_of)?;

    let start = Instant::now();
    let progress = Progress::new(&TOOL, args.common.quiet, options.total_rows() as u64, "rows");
    let (model, stats) = pool.install(|| {
        let accel = SceneAccel::build(&scene);
        dtit_build::build(&scene, &accel, &options, |rows| progress.set_position(rows as u64))
    })?;
    progress.finish();
    let seconds = start.elapsed().as_secs_f64();

    model.save(&args.output).context("cannot write the model")?;
    let pixels = width * height;
    let sidecar = Sidecar {
        rows: Some(RowMeaning::Pixels { width, height, camera: options.camera, pixel_samples: options.pixel_samples }),
        scene: Some(SceneRef::new(absolute(&args.scene), &scene)),
        shape: Some([pixels, options.gathers]),
        parameters: to_map("parameters", &Parameters::new(&options, &model))?,
        statistics: to_map("statistics", &Statistics::new(&stats, &options, seconds, threads))?,
        ..TOOL.sidecar(SidecarKind::Dtit)
    };
    sidecar::write(&sidecar::sidecar_path(&args.output), &sidecar).inspect_err(|_| {
        // No model without its sidecar.
        let _ = std::fs::remove_file(&args.output);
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
