//! `dtit-build`: the direct-to-indirect transfer precompute (Hašan, Pellacini & Bala 2006).
//! The algorithm lives in the library (`dtit_build`); this binary parses flags, loads the
//! scene, shows progress, writes the model and its sidecar, and maps errors to exit codes
//! (0 ok, 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{ArgGroup, Parser};
use dtit_build::{BuildOptions, BuildStatistics, DtitModel, KeepRule};
use formats::scene::Scene;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::{json, Map};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use trace::SceneAccel;

const TOOL: &str = "dtit-build";

/// Precompute a direct-to-indirect transfer model: the matrix that turns direct light at
/// gather samples on the surfaces into indirect light at the camera's pixels, Haar-compressed
/// per row, for relighting an interior under moving point and spot lights.
///
/// Writes OUT (a `.npz`: the final-gather matrix in scipy's CSR layout, plus the gather samples,
/// the view samples and, for --bounces > 1, the gather-to-gather matrix) and OUT.json.
#[derive(Parser, Debug)]
#[command(name = TOOL, version, max_term_width = 100)]
#[command(group(ArgGroup::new("keep").required(true).args(["keep_top", "keep_energy"])))]
struct Args {
    /// Scene: glTF 2.0 (.gltf, .glb) with a camera and at least one KHR_lights_punctual
    /// point or spot light.
    scene: PathBuf,

    /// Gather samples N, a power of 4 (e.g. 4096, 16384, 65536): area-uniform, stratified,
    /// laid out on a √N×√N square in k-d/Morton order.
    #[arg(long)]
    gathers: usize,

    /// Image width (view samples per row).
    #[arg(long, default_value_t = 256)]
    width: usize,

    /// Image height (default: the width divided by the camera's aspect ratio).
    #[arg(long)]
    height: Option<usize>,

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
    #[arg(long, value_name = "F")]
    keep_energy: Option<f64>,

    /// Seed of the gather placement and sub-pixel jitter; same seed → same bytes at any thread
    /// count.
    #[arg(long, default_value_t = 0)]
    seed: u64,

    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,

    /// No progress bar and no summary line.
    #[arg(long)]
    quiet: bool,

    /// Output model (.npz); its sidecar goes to OUT.json.
    #[arg(short = 'o', long = "output", value_name = "DTIT.npz")]
    output: PathBuf,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{TOOL}: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<()> {
    if formats::atomic::is_stdio(&args.output) {
        bail!("-o -: the model is a .npz archive, which cannot stream; give a file name");
    }
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let keep = match (args.keep_top, args.keep_energy) {
        (Some(k), None) => KeepRule::Top(k),
        (None, Some(f)) => KeepRule::Energy(f),
        _ => bail!("give exactly one of --keep-top and --keep-energy"),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().context("starting worker threads")?;
    let scene = Scene::load(&args.scene).context("cannot load the scene")?;
    let height = match args.height {
        Some(h) => h,
        None => {
            let aspect = scene.cameras.get(args.camera).and_then(|c| c.aspect_ratio).unwrap_or(1.0);
            ((args.width as f64 / aspect).round() as usize).max(1)
        }
    };
    let options = BuildOptions {
        camera: args.camera,
        width: args.width,
        height,
        pixel_samples: args.pixel_samples,
        transfer_samples: args.transfer_samples,
        gathers: args.gathers,
        bounces: args.bounces,
        keep,
        seed: args.seed,
    };
    options.validate(&scene)?;

    let start = Instant::now();
    let bar = progress_bar(args.quiet, options.total_rows() as u64);
    let (model, stats) = pool.install(|| {
        let accel = SceneAccel::build(&scene);
        dtit_build::build(&scene, &accel, &options, |rows| bar.set_position(rows as u64))
    })?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();

    model.save(&args.output).context("cannot write the model")?;
    let sidecar = make_sidecar(args, &scene, &options, &model, &stats, threads, seconds)?;
    sidecar::write(&sidecar::sidecar_path(&args.output), &sidecar).inspect_err(|_| {
        // No model without its sidecar.
        let _ = std::fs::remove_file(&args.output);
    })?;
    if !args.quiet {
        let pixels = options.width * options.height;
        eprintln!(
            "{TOOL}: {} gathers, {}x{} pixels x {} samples, {} bounce(s): {:.1} s ({} threads, {:.2} M rays/s); \
             F {} coefficients ({:.1}/row){}; wrote {}",
            options.gathers,
            options.width,
            options.height,
            options.pixel_samples,
            options.bounces,
            seconds,
            threads,
            stats.rays as f64 / seconds / 1e6,
            stats.final_gather_nnz,
            stats.final_gather_nnz as f64 / pixels as f64,
            if options.bounces > 1 {
                format!(", K {} ({:.1}/row)", stats.bounce_nnz, stats.bounce_nnz as f64 / options.gathers as f64)
            } else {
                String::new()
            },
            args.output.display()
        );
    }
    Ok(())
}

fn progress_bar(quiet: bool, rows: u64) -> ProgressBar {
    if quiet {
        return ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::hidden());
    }
    let bar = ProgressBar::with_draw_target(Some(rows), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} rows ({per_sec}, eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(TOOL);
    bar
}

fn make_sidecar(
    args: &Args,
    scene: &Scene,
    options: &BuildOptions,
    model: &DtitModel,
    stats: &BuildStatistics,
    threads: usize,
    seconds: f64,
) -> Result<Sidecar> {
    let absolute = std::path::absolute(&args.scene).unwrap_or_else(|_| args.scene.clone());
    let pixels = options.width * options.height;
    let mut parameters = Map::new();
    // {"top": K} or {"energy": F}.
    let keep = serde_json::to_value(options.keep)?;
    for (key, value) in [
        ("gathers", json!(options.gathers)),
        ("gather_square_side", json!(model.gather_side)),
        ("gather_order", json!("k-d tree over (position, normal·extent/4), Morton layout on the square")),
        ("gather_area", json!(model.gather_area)),
        ("bounces", json!(options.bounces)),
        ("keep", keep),
        ("column_basis", json!("orthonormal non-standard Haar over the gather square (formats::haar)")),
        ("kernel", json!("point-to-disk form factor A cos cos' / (pi r^2 + A), visibility by one segment")),
        ("pixel_samples", json!(options.pixel_samples)),
        ("transfer_samples", json!(options.transfer_samples)),
        ("seed", json!(options.seed)),
    ] {
        parameters.insert(key.into(), value);
    }
    let mut statistics = Map::new();
    for (key, value) in [
        ("seconds", json!(seconds)),
        ("threads", json!(threads)),
        ("rays", json!(stats.rays)),
        ("view_samples", json!(stats.view_samples)),
        ("view_samples_hit", json!(stats.view_samples_hit)),
        ("gather_and_view_seconds", json!(stats.gather_seconds)),
        ("final_gather_seconds", json!(stats.final_gather_seconds)),
        ("bounce_seconds", json!(stats.bounce_seconds)),
        ("final_gather_nnz", json!(stats.final_gather_nnz)),
        ("bounce_nnz", json!(stats.bounce_nnz)),
        ("dense_entries", json!(pixels * options.gathers + if options.bounces > 1 { options.gathers.pow(2) } else { 0 })),
    ] {
        statistics.insert(key.into(), value);
    }
    Ok(Sidecar {
        kind: SidecarKind::Dtit,
        basis: None,
        rows: Some(RowMeaning::Pixels {
            width: options.width,
            height: options.height,
            camera: options.camera,
            pixel_samples: options.pixel_samples,
        }),
        channels: 1,
        albedo_applied: false,
        scene: Some(SceneRef { path: absolute, content_hash: scene.content_hash.clone() }),
        shape: Some([pixels, options.gathers]),
        parameters,
        statistics,
        command: std::env::args().collect(),
        created_by: format!("{TOOL} {}", env!("CARGO_PKG_VERSION")),
    })
}
