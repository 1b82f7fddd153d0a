//! `mc-render`: the brute-force Monte Carlo reference renderer (thin CLI over the library).
//!
//! Exit codes are `cli`'s: 0 ok, 2 usage or runtime error (message on stderr, no output file).

use anyhow::{bail, Context, Result};
use clap::Parser;
use cli::provenance::{absolute, to_map};
use cli::Progress;
use formats::envmap::LatLongMap;
use formats::scene::{PunctualLight, Scene};
use formats::shard::ShardInfo;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use mc_render::{render_scanlines, Environment, Lighting, MaxDepth, Parameters, RenderSettings, Statistics};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use trace::SceneAccel;

const TOOL: cli::Tool = cli::tool!("mc-render");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples:
  # the Monte Carlo reference of raytrace-transport's T.npy view
  mc-render assets/bunny/bunny_on_plane.gltf --env assets/envmaps/courtyard.exr \\
      --width 64 --spp 16 -o ref.exr";

/// Path-traces a scene under a lat-long environment map and/or point and spot lights
/// (next-event estimation, multiple importance sampling against the environment; one-sided
/// Lambertian or glTF metallic-roughness surfaces) and writes an RGB EXR with a JSON sidecar.
/// The independent ground truth for relume's precomputed-transfer images.
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, after_help = EXAMPLES)]
struct Cli {
    /// Scene: .gltf/.glb (with a camera) or .obj.
    scene: PathBuf,
    /// Lat-long environment map (EXR or HDR, linear RGB radiance, width = 2 × height).
    /// Optional when the scene has KHR_lights_punctual lights or --lights is given.
    #[arg(long, value_name = "ENV")]
    env: Option<PathBuf>,
    /// Point/spot lights (LIGHTS.json: a list of lights, or a list of per-frame lists; format in
    /// formats::lights). They replace the scene's KHR_lights_punctual lights. Without --lights and
    /// --env the scene's own lights are used.
    #[arg(long, value_name = "LIGHTS.json")]
    lights: Option<PathBuf>,
    /// Which frame of a per-frame LIGHTS.json to render.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "lights")]
    light_frame: usize,
    /// Light the scene by its KHR_lights_punctual lights too when --env is given.
    #[arg(long, conflicts_with = "lights")]
    scene_lights: bool,
    /// Rotate the lighting by this many degrees about +Y (right-handed: +X goes to −Z at 90).
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true, value_parser = cli::values::finite_f64)]
    rotate_y: f64,
    #[command(flatten)]
    size: cli::ImageSize,
    /// Index of the scene camera to render through.
    #[arg(long, value_name = "N", default_value_t = 0)]
    camera: usize,
    /// Paths per pixel (stratified over the pixel and the first vertices when a square); at
    /// most 1048576. The run says how many bytes it will write and hold, and is refused above
    /// the free disk, the memory available or --max-bytes.
    #[arg(long, value_name = "N", default_value_t = 64, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    spp: usize,
    /// Longest path in segments, as Mitsuba's `max_depth`: 1 = environment seen directly,
    /// 2 = direct lighting with shadows, 3 = plus one diffuse interreflection, -1 = unlimited
    /// (Russian roulette after 5 bounces); at most 1024.
    #[arg(long, value_name = "D", default_value_t = 2, allow_negative_numbers = true)]
    max_depth: i64,
    // `--seed` (one random stream per pixel), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,
    // `--shard I/K`, `--row-range A..B`: rows are scanlines; the EXR holds only those (width ×
    // their count) and its sidecar says which (see `shard_info`).
    #[command(flatten)]
    shard: cli::ShardArgs,
    /// Output EXR (RGB float32); its sidecar goes to OUT.exr.json.
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    output: PathBuf,
    /// Also write an 8-bit sRGB PNG (of a shard's scanlines only, with --shard or --row-range:
    /// each pixel's bytes are those of the whole render's PNG).
    #[arg(long, value_name = "OUT.png")]
    png: Option<PathBuf>,
    /// Exposure of the PNG in stops (pixel values × 2^EV).
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_negative_numbers = true, value_parser = cli::values::finite_f32)]
    exposure: f32,
    /// Also print the sidecar's statistics (seconds, rays, rays/s) as JSON on stdout.
    #[arg(long)]
    sidecar_stats: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    TOOL.main(|| run(&cli))
}

fn run(cli: &Cli) -> Result<()> {
    let max_depth = MaxDepth::from_mitsuba(cli.max_depth)
        .with_context(|| format!("--max-depth {}: must be -1 (unlimited) or at least 1", cli.max_depth))?;
    for out in std::iter::once(&cli.output).chain(cli.png.as_ref()) {
        cli::output::check_dir(out)?;
    }
    ::cli::output::refuse_stdout(&cli.output, "the image is written with its sidecar OUT.exr.json")?;
    let mut files = ::cli::RunFiles::new().input_scene(&cli.scene);
    for input in cli.env.iter().chain(&cli.lights) {
        files = files.input(input);
    }
    let mut files = files.output(&cli.output).output(sidecar::sidecar_path(&cli.output));
    if let Some(png) = &cli.png {
        files = files.output(png);
    }
    files.check()?;

    let scene = Scene::load(&cli.scene).with_context(|| format!("loading scene {}", cli.scene.display()))?;
    cli::warn_scene(&TOOL, &scene);
    let (width, height) = cli.size.for_scene_camera(&scene, cli.camera)?;
    let scanlines = cli.shard.rows(height, "scanlines")?;
    if scanlines.is_empty() {
        // An EXR cannot be 0 pixels high: a shard of more shards than scanlines is refused.
        bail!(
            "--shard {}: the image has {height} scanlines, so this shard holds none (give at most {height} shards)",
            cli.shard.selection().map_or(String::new(), |s| s.to_string())
        );
    }
    TOOL.check_budget(&cli.common, Some(&cli.output), &estimate(cli, width, scanlines.len())?)?;
    let map = match &cli.env {
        Some(env) => {
            let map = LatLongMap::read(env).with_context(|| format!("reading environment map {}", env.display()))?;
            Some(if cli.rotate_y != 0.0 { map.rotated_y(cli.rotate_y) } else { map })
        }
        None => None,
    };
    let punctual = punctual_lights(cli, &scene)?;
    if map.is_none() && punctual.is_empty() {
        bail!(
            "{}: no light: the scene has no KHR_lights_punctual lights; give --env ENV or --lights LIGHTS.json",
            cli.scene.display()
        );
    }
    let settings = RenderSettings { width, height, camera: cli.camera, spp: cli.spp, max_depth, seed: cli.common.seed };
    let parameters = Parameters {
        environment: cli.env.as_deref().map(absolute),
        lights_file: cli.lights.as_deref().map(absolute),
        light_frame: cli.lights.as_ref().map(|_| cli.light_frame),
        ..Parameters::new(&settings, punctual.clone(), cli.rotate_y)
    };

    let pool = cli.common.thread_pool()?;
    let threads = pool.current_num_threads();

    let started = Instant::now();
    let (image, rays) = pool.install(|| -> Result<_> {
        let accel = SceneAccel::build(&scene);
        let lighting = Lighting { environment: map.map(Environment::new), punctual };
        let progress = Progress::new(&TOOL, cli.common.quiet, scanlines.len() as u64, "rows");
        let rays_before = accel.rays_cast();
        let image = render_scanlines(&scene, &accel, &lighting, &settings, scanlines.clone(), &|| progress.inc(1))?;
        progress.finish();
        Ok((image, accel.rays_cast() - rays_before))
    })?;
    let seconds = started.elapsed().as_secs_f64();

    let statistics = Statistics::new(seconds, rays, threads);
    let sidecar = Sidecar {
        rows: Some(RowMeaning::Pixels { width, height, camera: cli.camera, pixel_samples: cli.spp }),
        channels: 3,
        albedo_applied: true,
        scene: Some(SceneRef::new(absolute(&cli.scene), &scene)),
        shape: Some([height, width]),
        parameters: to_map("parameters", &parameters)?,
        statistics: to_map("statistics", &statistics)?,
        ..TOOL.sidecar(SidecarKind::Image)
    };
    // The image, its sidecar and the PNG appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        formats::image::write_exr(&cli.output, &image).with_context(|| format!("writing {}", cli.output.display()))?;
        let sidecar_file = sidecar::sidecar_path(&cli.output);
        let sidecar = Sidecar { shard: shard_info(cli, &sidecar, &scanlines, height, &cli.output)?, ..sidecar.clone() };
        sidecar::write(&sidecar_file, &sidecar).with_context(|| format!("writing {}", sidecar_file.display()))?;
        if let Some(png) = &cli.png {
            formats::image::write_png(png, &image, cli.exposure)
                .with_context(|| format!("writing {}", png.display()))?;
        }
        Ok(())
    })?;
    if cli.sidecar_stats {
        writeln!(std::io::stdout(), "{}", serde_json::Value::Object(sidecar.statistics))
            .context("writing the statistics")?;
    }
    TOOL.info(
        cli.common.quiet,
        format_args!(
            "{width}x{height} at {} spp, depth {}, in {seconds:.2} s ({:.2} M rays/s, {threads} threads)",
            cli.spp,
            cli.max_depth,
            statistics.rays_per_second / 1e6
        ),
    );
    Ok(())
}

/// What a shard's sidecar adds (nothing without `--shard`/`--row-range`, so a whole render's
/// sidecar is unchanged): the job (the whole render's sidecar, the selection kept out of its
/// parameters), scanlines `rows` of `height`, and the digest of the EXR just written.
fn shard_info(cli: &Cli, whole: &Sidecar, rows: &Range<usize>, height: usize, exr: &Path) -> Result<Option<ShardInfo>> {
    let Some(selection) = cli.shard.selection() else { return Ok(None) };
    Ok(Some(ShardInfo {
        job: formats::shard::job_digest(whole),
        selection: selection.to_string(),
        start: rows.start,
        end: rows.end,
        total: height,
        unit: "scanlines".into(),
        content_hash: formats::atomic::written_digest(exr)
            .with_context(|| format!("reading {} back", exr.display()))?,
    }))
}

/// Upper bounds of the sample counts (documented in `--help`): far above what converges, low
/// enough that a typo cannot start a render that never ends.
const MAX_SPP: u64 = 1 << 20;
const MAX_DEPTH: u64 = 1024;

/// What the render writes (the EXR, at most 12 bytes a pixel uncompressed, the PNG, 3 bytes a
/// pixel, the sidecar) and holds (the rows as rendered, the image they are gathered into and
/// the EXR encoder's copy), every product checked; `height`: the scanlines rendered.
fn estimate(cli: &Cli, width: usize, height: usize) -> Result<cli::Estimate> {
    use cli::budget::{at_most, Factor};
    at_most("--spp", cli.spp as u64, MAX_SPP, "paths per pixel")?;
    if cli.max_depth > 0 {
        at_most("--max-depth", cli.max_depth as u64, MAX_DEPTH, "path segments; -1 = unlimited with Russian roulette")?;
    }
    let flag = "--width/--height";
    let pixels = Factor::product(flag, &[("--width", width as u64), ("--height", height as u64)])?;
    let image = pixels.bytes(12)?;
    let png = if cli.png.is_some() { pixels.bytes(3)? } else { 0 };
    let flags = format!("--width/--height ({width} × {height})");
    Ok(cli::Estimate::new(flags).write(image).write(png).write(64 << 10).hold(image.saturating_mul(3)))
}

/// The punctual lights of the render: `--lights` (one frame of it), else the scene's own when
/// no `--env` is given or `--scene-lights` asks for them, else none.
fn punctual_lights(cli: &Cli, scene: &Scene) -> Result<Vec<PunctualLight>> {
    if let Some(path) = &cli.lights {
        let frames =
            formats::lights::read_lights(path).with_context(|| format!("reading lights {}", path.display()))?;
        let count = frames.len();
        return frames.into_iter().nth(cli.light_frame).with_context(|| {
            format!("{}: --light-frame {} but the file has {count} frame(s)", path.display(), cli.light_frame)
        });
    }
    Ok(if cli.env.is_none() || cli.scene_lights { scene.lights.clone() } else { Vec::new() })
}
