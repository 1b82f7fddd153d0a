//! `relight DTIT.npz`: the file side of relighting a direct-to-indirect transfer model (the
//! frame logic is `relight::dtit`, the per-frame work `models::dtit`). Everything is read and
//! checked before the first ray; the images are written only after every frame was relit, and
//! a failed write removes what was written before it.

use crate::{flag_of, Args, TOOL};
use anyhow::{Context, Result};
use cli::provenance::{absolute, to_map};
use cli::{FlagContext, NotApplicable, Progress};
use formats::lights::read_lights;
use formats::scene::Scene;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use models::dtit::DtitModel;
use relight::dtit::{check_scene, describe, relight_frames, Component, DtitTimingReport, FramePlan, OutputNames};
use relight::{DtitImageParameters, RelightError};
use std::path::Path;

const KIND: &str = "dtit";

pub fn relight(args: &Args, threads: usize, sidecar_path: &Path, model_sidecar: &Sidecar) -> Result<()> {
    let model_name = || format!("model {}", args.model.display());
    check_flags(args).with_context(model_name)?;
    if formats::atomic::is_stdio(&args.model) {
        anyhow::bail!("a {KIND} model is a .npz archive: give its file name, not `-`");
    }
    OutputNames::new(&args.output, 1).flagged(flag_of)?;

    let model = DtitModel::load(&args.model).context("reading the DTIT model")?;
    if let Some(RowMeaning::Pixels { width, height, .. }) = model_sidecar.rows {
        if (width, height) != (model.view.width, model.view.height) {
            anyhow::bail!(
                "model {} is {}x{} pixels, its sidecar {} says {width}x{height}",
                args.model.display(),
                model.view.width,
                model.view.height,
                sidecar_path.display()
            );
        }
    }
    let (width, height) = (model.view.width, model.view.height);
    if !args.size.fits(width, height) {
        anyhow::bail!(
            "--width/--height ask for {} × {}, but the DTIT model's view samples are a {width} × {height} image",
            args.size.width.unwrap_or(width),
            args.size.height.unwrap_or(height)
        );
    }

    let recorded = model_sidecar
        .scene
        .as_ref()
        .ok_or(models::ModelError::NoSceneRef)
        .with_context(|| format!("model sidecar {}", sidecar_path.display()))?;
    let scene_path = args.scene.clone().unwrap_or_else(|| recorded.path.clone());
    let scene = Scene::load(&scene_path).context("loading the model's scene")?;
    cli::warn_scene(&TOOL, &scene);
    check_scene(model_sidecar, &model, &scene)
        .with_context(|| format!("scene {} for model {}", scene_path.display(), args.model.display()))?;

    let sequence = match &args.lights {
        Some(path) => read_lights(path).context("reading the lights")?,
        None if scene.lights.is_empty() => {
            return Err(RelightError::NoLights)
                .with_context(|| format!("scene {} (give --lights LIGHTS.json)", scene_path.display()));
        }
        None => vec![scene.lights.clone()],
    };
    let plan = FramePlan::new(sequence, args.frames.map(|n| n as usize)).flagged(flag_of)?;
    let names = OutputNames::new(&args.output, plan.written()).flagged(flag_of)?;
    // Every image, sidecar and PNG the frames will write, against every file this run reads.
    let mut files = cli::RunFiles::new().input(&args.model).input(sidecar_path).input_scene(&scene_path);
    if let Some(lights) = &args.lights {
        files = files.input(lights);
    }
    for k in 0..plan.written() {
        for component in Component::ALL {
            let exr = names.path(k, component, "exr");
            files = files.output(sidecar::sidecar_path(&exr)).output(&exr).output(names.path(k, component, "png"));
        }
    }
    if let Some(timings) = &args.timings {
        files = files.output(timings);
    }
    files.check()?;
    TOOL.check_budget(&args.common, Some(&args.output), &estimate(args, &plan, width, height)?)?;

    let accel = trace::SceneAccel::build(&scene);
    let mut relighter = model.bind(&scene, &accel).context("binding the model to its scene")?;
    let edge_samples = edge_samples(args);
    if edge_samples > 0 {
        models::dtit::relight::model_camera(&scene, model_sidecar.rows.as_ref())
            .and_then(|camera| relighter.set_edge_samples(&scene, camera, edge_samples, args.common.seed))
            .map_err(|e| anyhow::anyhow!("--edge-samples: {e}"))?;
    }
    TOOL.info(args.common.quiet, format_args!("{}, {threads} thread(s)", describe(&model)));
    let progress = if plan.frames == 1 {
        Progress::hidden()
    } else {
        Progress::new(&TOOL, args.common.quiet, plan.frames as u64, "frames")
    };
    let relit = relight_frames(&relighter, &plan, || progress.inc(1));
    progress.finish();
    let report = DtitTimingReport::new(&relit.timings, threads, &model);
    TOOL.info(args.common.quiet, report.summary());

    let scene_ref = SceneRef::new(absolute(&scene_path), &scene);
    let base = base_sidecar(args, &model, &model_sidecar.rows, &plan, scene_ref, &report)?;
    // Every frame's images, sidecars and PNGs and the timings appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        for (k, frame) in relit.frames.iter().enumerate() {
            for component in Component::ALL {
                let image = component.image(frame);
                let exr = names.path(k, component, "exr");
                formats::image::write_exr(&exr, image).context("writing the image")?;
                let side = image_sidecar(&base, &plan, k, component)?;
                sidecar::write(&sidecar::sidecar_path(&exr), &side).context("writing the image's sidecar")?;
                let png = names.path(k, component, "png");
                formats::image::write_png(&png, image, args.exposure).context("writing the PNG")?;
            }
        }
        if let Some(path) = &args.timings {
            let json = serde_json::to_vec_pretty(&report).context("encoding the timings")?;
            formats::atomic::write_atomic(path, &json).context("writing the timings")?;
        }
        Ok(())
    })
}

/// What relighting the frames writes (per written frame three EXRs of at most 12 bytes a
/// pixel, their PNGs and sidecars) and holds (the model, about four times its archive once
/// inflated, and the written frames' images until they are committed together).
fn estimate(args: &Args, plan: &FramePlan, width: usize, height: usize) -> Result<cli::Estimate> {
    use cli::budget::Factor;
    let images = Factor::product(
        "--frames",
        &[("frames", plan.written() as u64), ("images", 3), ("--width", width as u64), ("--height", height as u64)],
    )?;
    let exr = images.bytes(12)?;
    let png = images.bytes(3)?;
    let sidecars = (plan.written() as u64).saturating_mul(3 * (64 << 10));
    let model = std::fs::metadata(&args.model).map_or(0, |m| m.len()).saturating_mul(4);
    let flags = format!("--frames ({}) or --lights", plan.written());
    Ok(cli::Estimate::new(flags).write(exr).write(png).write(sidecars).hold(model).hold(exr))
}

/// Flags of environment-lit models are errors here, not silently ignored.
fn check_flags(args: &Args) -> Result<(), NotApplicable> {
    let not_here = |flag, why| Err(NotApplicable { flag, what: format!("{KIND} model"), why });
    if args.env.is_some() {
        return not_here("--env", "it is lit by point and spot lights: the scene's, or --lights LIGHTS.json");
    }
    if args.rotate_y != 0.0 {
        return not_here("--rotate-y", "move the lights with --lights LIGHTS.json instead");
    }
    if args.terms.is_some() || args.select.is_some() {
        return not_here("--terms/--select", "they choose Haar lighting terms of wavelet-transport models");
    }
    if args.png.is_some() {
        return not_here("--png", "a PNG is written beside every EXR, named after -o");
    }
    if args.sh_window != super::ShWindow::None {
        return not_here("--sh-window", "it is lit by point and spot lights, not SH lighting");
    }
    Ok(())
}

/// The sidecar every image of the run shares, and its parameters; [`image_sidecar`] adds
/// which image it is.
/// `--edge-samples`, or the DTIT default ([`models::dtit::relight::DEFAULT_EDGE_SAMPLES`]).
fn edge_samples(args: &Args) -> usize {
    args.edge_samples.unwrap_or(models::dtit::relight::DEFAULT_EDGE_SAMPLES)
}

fn base_sidecar(
    args: &Args,
    model: &DtitModel,
    model_rows: &Option<RowMeaning>,
    plan: &FramePlan,
    scene: SceneRef,
    report: &DtitTimingReport,
) -> Result<(Sidecar, DtitImageParameters)> {
    let view = &model.view;
    let camera = match model_rows {
        Some(RowMeaning::Pixels { camera, .. }) => *camera,
        _ => 0,
    };
    let lights = args
        .lights
        .as_deref()
        .map_or_else(|| "scene KHR_lights_punctual".into(), |p| absolute(p).display().to_string());
    let parameters = DtitImageParameters {
        model: absolute(&args.model),
        model_kind: KIND,
        frames: plan.frames,
        lights,
        exposure_ev: args.exposure,
        frame: 0,
        component: Component::ALL[0].name(),
        light_count: 0,
        edge_samples: Some(edge_samples(args)).filter(|&e| e > 0),
    };
    let sidecar = Sidecar {
        rows: Some(RowMeaning::Pixels {
            width: view.width,
            height: view.height,
            camera,
            pixel_samples: view.samples_per_pixel,
        }),
        channels: 3,
        albedo_applied: true,
        scene: Some(scene),
        statistics: to_map("statistics", report)?,
        ..TOOL.sidecar(SidecarKind::Image)
    };
    Ok((sidecar, parameters))
}

/// The sidecar of one image: the run's, with its frame, component and light count.
fn image_sidecar(
    (base, parameters): &(Sidecar, DtitImageParameters),
    plan: &FramePlan,
    frame: usize,
    component: Component,
) -> Result<Sidecar> {
    let parameters = DtitImageParameters {
        frame,
        component: component.name(),
        light_count: plan.lights(frame).len(),
        ..parameters.clone()
    };
    Ok(Sidecar { parameters: to_map("parameters", &parameters)?, ..base.clone() })
}
