//! `mc-render`: the brute-force Monte Carlo reference renderer (thin CLI over the library).
//!
//! Exit codes: 0 ok, 2 usage or runtime error (message on stderr, no output file).

use anyhow::{bail, Context, Result};
use clap::Parser;
use formats::envmap::LatLongMap;
use formats::scene::Scene;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use indicatif::{ProgressBar, ProgressStyle};
use formats::scene::PunctualLight;
use mc_render::{render, Environment, Lighting, MaxDepth, RenderSettings};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;
use trace::SceneAccel;

/// Path-traces a scene under a lat-long environment map and/or point and spot lights
/// (next-event estimation, multiple importance sampling against the environment; one-sided
/// Lambertian or glTF metallic-roughness surfaces) and writes an RGB EXR with a JSON sidecar.
/// The independent ground truth for relume's precomputed-transfer images.
#[derive(Parser, Debug)]
#[command(name = "mc-render", version)]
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
    #[arg(long, value_name = "DEG", default_value_t = 0.0, allow_negative_numbers = true)]
    rotate_y: f64,
    /// Image width in pixels.
    #[arg(long, default_value_t = 256)]
    width: usize,
    /// Image height in pixels.
    #[arg(long, default_value_t = 256)]
    height: usize,
    /// Index of the scene camera to render through.
    #[arg(long, value_name = "N", default_value_t = 0)]
    camera: usize,
    /// Paths per pixel (stratified over the pixel and the first vertices when a square).
    #[arg(long, value_name = "N", default_value_t = 64)]
    spp: usize,
    /// Longest path in segments, as Mitsuba's `max_depth`: 1 = environment seen directly,
    /// 2 = direct lighting with shadows, 3 = plus one diffuse interreflection, -1 = unlimited
    /// (Russian roulette after 5 bounces).
    #[arg(long, value_name = "D", default_value_t = 2, allow_negative_numbers = true)]
    max_depth: i64,
    /// Seed of the random streams (one per pixel).
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). The image does not depend on it.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Output EXR (RGB float32); its sidecar goes to OUT.exr.json.
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    output: PathBuf,
    /// Also write an 8-bit sRGB PNG.
    #[arg(long, value_name = "OUT.png")]
    png: Option<PathBuf>,
    /// Exposure of the PNG in stops (pixel values × 2^EV).
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Also print the sidecar's statistics (seconds, rays, rays/s) as JSON on stdout.
    #[arg(long)]
    sidecar_stats: bool,
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(&cli) {
        eprintln!("mc-render: error: {e:#}");
        std::process::exit(2);
    }
}

fn run(cli: &Cli) -> Result<()> {
    let max_depth = MaxDepth::from_mitsuba(cli.max_depth)
        .with_context(|| format!("--max-depth {}: must be -1 (unlimited) or at least 1", cli.max_depth))?;
    for out in std::iter::once(&cli.output).chain(cli.png.as_ref()) {
        check_output_dir(out)?;
    }

    let scene = Scene::load(&cli.scene).with_context(|| format!("loading scene {}", cli.scene.display()))?;
    let map = match &cli.env {
        Some(env) => {
            let map = LatLongMap::read(env).with_context(|| format!("reading environment map {}", env.display()))?;
            Some(if cli.rotate_y != 0.0 { map.rotated_y(cli.rotate_y) } else { map })
        }
        None => None,
    };
    let punctual = punctual_lights(cli, &scene)?;
    let parameters = parameters(cli, &punctual);
    if map.is_none() && punctual.is_empty() {
        bail!(
            "{}: no light: the scene has no KHR_lights_punctual lights; give --env ENV or --lights LIGHTS.json",
            cli.scene.display()
        );
    }
    let settings = RenderSettings {
        width: cli.width,
        height: cli.height,
        camera: cli.camera,
        spp: cli.spp,
        max_depth,
        seed: cli.seed,
    };

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cli.threads.unwrap_or(0))
        .build()
        .context("building the thread pool")?;
    let threads = pool.current_num_threads();

    let started = Instant::now();
    let (image, rays) = pool.install(|| -> Result<_> {
        let accel = SceneAccel::build(&scene);
        let lighting = Lighting { environment: map.map(Environment::new), punctual };
        let progress = progress_bar(cli.quiet, cli.height as u64);
        let rays_before = accel.rays_cast();
        let image = render(&scene, &accel, &lighting, &settings, &|| progress.inc(1))?;
        progress.finish_and_clear();
        Ok((image, accel.rays_cast() - rays_before))
    })?;
    let seconds = started.elapsed().as_secs_f64();

    formats::image::write_exr(&cli.output, &image)
        .with_context(|| format!("writing {}", cli.output.display()))?;
    let mut statistics = Map::new();
    statistics.insert("seconds".into(), json!(seconds));
    statistics.insert("rays".into(), json!(rays));
    statistics.insert("rays_per_second".into(), json!(rays as f64 / seconds.max(1e-9)));
    statistics.insert("threads".into(), json!(threads));
    let sidecar = Sidecar {
        kind: SidecarKind::Image,
        basis: None,
        rows: Some(RowMeaning::Pixels {
            width: cli.width,
            height: cli.height,
            camera: cli.camera,
            pixel_samples: cli.spp,
        }),
        channels: 3,
        albedo_applied: true,
        scene: Some(SceneRef {
            path: std::path::absolute(&cli.scene).unwrap_or_else(|_| cli.scene.clone()),
            content_hash: scene.content_hash.clone(),
        }),
        shape: Some([cli.height, cli.width]),
        parameters,
        statistics: statistics.clone(),
        command: std::env::args().collect(),
        created_by: format!("mc-render {}", env!("CARGO_PKG_VERSION")),
    };
    let sidecar_file = sidecar::sidecar_path(&cli.output);
    sidecar::write(&sidecar_file, &sidecar).with_context(|| format!("writing {}", sidecar_file.display()))?;
    if let Some(png) = &cli.png {
        formats::image::write_png(png, &image, cli.exposure).with_context(|| format!("writing {}", png.display()))?;
    }
    if cli.sidecar_stats {
        println!("{}", Value::Object(statistics));
    }
    if !cli.quiet {
        eprintln!(
            "mc-render: {}x{} at {} spp, depth {}, in {seconds:.2} s ({:.2} M rays/s, {threads} threads)",
            cli.width,
            cli.height,
            cli.spp,
            cli.max_depth,
            rays as f64 / seconds.max(1e-9) / 1e6
        );
    }
    Ok(())
}

/// The punctual lights of the render: `--lights` (one frame of it), else the scene's own when
/// no `--env` is given or `--scene-lights` asks for them, else none.
fn punctual_lights(cli: &Cli, scene: &Scene) -> Result<Vec<PunctualLight>> {
    if let Some(path) = &cli.lights {
        let frames = formats::lights::read_lights(path).with_context(|| format!("reading lights {}", path.display()))?;
        let count = frames.len();
        return frames.into_iter().nth(cli.light_frame).with_context(|| {
            format!("{}: --light-frame {} but the file has {count} frame(s)", path.display(), cli.light_frame)
        });
    }
    Ok(if cli.env.is_none() || cli.scene_lights { scene.lights.clone() } else { Vec::new() })
}

fn parameters(cli: &Cli, lights: &[PunctualLight]) -> Map<String, Value> {
    let mut p = Map::new();
    let absolute = |path: &PathBuf| std::path::absolute(path).unwrap_or_else(|_| path.clone());
    p.insert("environment".into(), json!(cli.env.as_ref().map(absolute)));
    p.insert("lights_file".into(), json!(cli.lights.as_ref().map(absolute)));
    p.insert("light_frame".into(), json!(cli.lights.as_ref().map(|_| cli.light_frame)));
    p.insert("punctual_lights".into(), json!(lights));
    p.insert("rotate_y_degrees".into(), json!(cli.rotate_y));
    p.insert("spp".into(), json!(cli.spp));
    p.insert("max_depth".into(), json!(cli.max_depth));
    p.insert("seed".into(), json!(cli.seed));
    p.insert("pixel_filter".into(), json!("box"));
    p.insert(
        "integrator".into(),
        json!("path: environment NEE + BSDF sampling (power-heuristic MIS), punctual-light NEE (no MIS)"),
    );
    p
}

/// Fails before rendering when an output could not be written anyway.
fn check_output_dir(path: &Path) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!("{}: output directory {} does not exist", path.display(), dir.display());
    }
    Ok(())
}

fn progress_bar(quiet: bool, rows: u64) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(rows);
    bar.set_style(
        ProgressStyle::with_template("mc-render {bar:40} {pos}/{len} rows {elapsed}<{eta}")
            .expect("static template"),
    );
    bar
}
