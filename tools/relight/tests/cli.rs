//! The `relight` binary: exit codes, no output on error, the timings JSON, `--help`.

mod common;

use formats::basis::Basis;
use formats::npy::DenseMatrix;
use formats::scene::Scene;
use formats::sidecar::{self, RowMeaning, SceneRef, Sidecar, SidecarKind};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("relight-cli").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn relight(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relight")).args(args).output().expect("runs relight")
}

fn os<P: AsRef<std::ffi::OsStr> + ?Sized>(p: &P) -> &std::ffi::OsStr {
    p.as_ref()
}

fn transport_sidecar(basis: Basis, rows: RowMeaning, channels: usize, scene: Option<SceneRef>) -> Sidecar {
    Sidecar {
        kind: SidecarKind::Transport,
        basis: Some(basis),
        rows: Some(rows),
        channels,
        albedo_applied: true,
        scene,
        shape: None,
        parameters: Default::default(),
        statistics: Default::default(),
        shard: None,
        command: vec!["tests/cli.rs".into()],
        created_by: "relight tests".into(),
    }
}

/// Writes `matrix` and its sidecar as `dir/name.npy(.json)`.
fn write_model(dir: &Path, name: &str, matrix: &DenseMatrix, sidecar: &Sidecar) -> PathBuf {
    let path = dir.join(format!("{name}.npy"));
    formats::npy::write_matrix(&path, matrix).unwrap();
    sidecar::write(&sidecar::sidecar_path(&path), sidecar).unwrap();
    path
}

/// A 4 × 2 pixel model on cube:4 and a 32 × 16 environment map.
fn pixel_fixture(dir: &Path) -> (PathBuf, PathBuf) {
    let basis = Basis::Cube { resolution: 4 };
    let mut m = DenseMatrix::zeros(8, basis.len());
    for (i, v) in m.data.iter_mut().enumerate() {
        *v = (i % 13) as f32 * 1e-2;
    }
    let rows = RowMeaning::Pixels { width: 4, height: 2, camera: 0, pixel_samples: 1 };
    let model = write_model(dir, "pixels", &m, &transport_sidecar(basis, rows, 1, None));
    let env = dir.join("env.exr");
    formats::image::write_exr(&env, &common::smooth_env(32).image).unwrap();
    (model, env)
}

fn assert_failed_without_output(out: &Output, output_file: &Path, expect_in_message: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "exit code; stderr: {stderr}");
    assert!(stderr.lines().any(|l| l.starts_with("relight: error: ")), "{stderr}");
    for what in expect_in_message {
        assert!(stderr.contains(what), "stderr should mention '{what}': {stderr}");
    }
    assert!(!output_file.exists(), "no output on error");
    assert!(!sidecar::sidecar_path(output_file).exists(), "no output sidecar on error");
}

#[test]
fn pixel_model_writes_image_sidecar_png_and_timings() {
    let dir = scratch("ok");
    let (model, env) = pixel_fixture(&dir);
    let (out, png, timings) = (dir.join("out.exr"), dir.join("out.png"), dir.join("t.json"));
    let result = relight(&[
        os(&model),
        os("--env"),
        os(&env),
        os("--frames"),
        os("3"),
        os("--threads"),
        os("2"),
        os("--rotate-y"),
        os("-45"),
        os("--quiet"),
        os("-o"),
        os(&out),
        os("--png"),
        os(&png),
        os("--timings"),
        os(&timings),
    ]);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let image = formats::image::read_rgb(&out).unwrap();
    assert_eq!((image.width, image.height), (4, 2));
    assert!(png.exists());

    let out_sidecar = sidecar::read(&sidecar::sidecar_path(&out)).unwrap();
    assert_eq!(out_sidecar.kind, "image");
    assert_eq!(out_sidecar.parameters["rotate_y_deg"], -45.0);
    assert!(out_sidecar.parameters["model"].as_str().unwrap().ends_with("pixels.npy"));
    assert!(out_sidecar.parameters["env"].as_str().unwrap().ends_with("env.exr"));

    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&timings).unwrap()).unwrap();
    assert_eq!(t["frames"], 3);
    assert_eq!(t["threads"], 2);
    assert_eq!(t["rows"], 8);
    assert_eq!(t["cols"], 96);
    for stage in ["projection", "synthesis", "image", "total"] {
        assert!(t["median_ms"][stage].as_f64().unwrap() >= 0.0, "median_ms.{stage}");
    }
}

#[test]
fn matrix_not_matching_its_sidecar_is_refused_naming_both_files() {
    let dir = scratch("shape");
    let (model, env) = pixel_fixture(&dir);
    // The sidecar claims a 3 × 3 image: 9 rows, the matrix has 8.
    let basis = Basis::Cube { resolution: 4 };
    let rows = RowMeaning::Pixels { width: 3, height: 3, camera: 0, pixel_samples: 1 };
    sidecar::write(&sidecar::sidecar_path(&model), &transport_sidecar(basis, rows, 1, None)).unwrap();
    let out = dir.join("out.exr");
    let result = relight(&[os(&model), os("--env"), os(&env), os("-o"), os(&out)]);
    assert_failed_without_output(&result, &out, &["pixels.npy", "pixels.npy.json", "8 × 96", "9 × 96"]);
}

#[test]
fn missing_sidecar_and_unknown_basis_are_refused() {
    let dir = scratch("sidecar");
    let (model, env) = pixel_fixture(&dir);
    let out = dir.join("out.exr");
    let other = dir.join("elsewhere.json");
    let result = relight(&[os(&model), os("--env"), os(&env), os("--sidecar"), os(&other), os("-o"), os(&out)]);
    assert_failed_without_output(&result, &out, &["elsewhere.json"]);

    let json = std::fs::read_to_string(sidecar::sidecar_path(&model)).unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&json).unwrap();
    value["basis"] = serde_json::json!({"kind": "spherical-wavelets", "resolution": 4});
    std::fs::write(sidecar::sidecar_path(&model), value.to_string()).unwrap();
    let result = relight(&[os(&model), os("--env"), os(&env), os("-o"), os(&out)]);
    assert_failed_without_output(&result, &out, &["pixels.npy.json"]);
}

#[test]
fn truncated_matrix_is_refused() {
    let dir = scratch("truncated");
    let (model, env) = pixel_fixture(&dir);
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() - 100]).unwrap();
    let out = dir.join("out.exr");
    let result = relight(&[os(&model), os("--env"), os(&env), os("-o"), os(&out)]);
    assert_failed_without_output(&result, &out, &["pixels.npy", "truncated"]);
}

#[test]
fn non_finite_environment_is_refused() {
    let dir = scratch("nan");
    let (model, _) = pixel_fixture(&dir);
    let env = dir.join("nan.exr");
    // formats refuses to write NaN, so write the file with the exr crate directly.
    exr::prelude::write_rgb_file(
        &env,
        32,
        16,
        |x, y| if (x, y) == (5, 3) { (f32::NAN, 0.0, 0.0) } else { (1.0, 1.0, 1.0) },
    )
    .unwrap();
    let out = dir.join("out.exr");
    let result = relight(&[os(&model), os("--env"), os(&env), os("-o"), os(&out)]);
    assert_failed_without_output(&result, &out, &["nan.exr", "environment map"]);
}

fn bunny_scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/bunny/bunny_on_plane.gltf")
}

/// A vertex model of the bunny scene (sh:2, one grey row per vertex) with the given hash.
fn vertex_fixture(dir: &Path, scene: &Scene, content_hash: &str, scene_path: &Path) -> PathBuf {
    let basis = Basis::Sh { order: 2 };
    let mut m = DenseMatrix::zeros(scene.positions.len(), basis.len());
    for v in 0..scene.positions.len() {
        // Unshadowed clamped cosine about the normal: k_0·Y_00 term + band 1.
        let n = scene.normals[v].as_dvec3();
        let mut y = [0.0; 4];
        formats::sh::eval(2, n, &mut y);
        for (i, yi) in y.iter().enumerate() {
            let l = if i == 0 { 0 } else { 1 };
            m.row_mut(v)[i] = (formats::sh::clamped_cosine_convolution(l) * yi) as f32;
        }
    }
    let scene_ref =
        SceneRef { path: scene_path.to_path_buf(), content_hash: content_hash.into(), repairs: Default::default() };
    let mut sc = transport_sidecar(basis, RowMeaning::Vertices { count: scene.positions.len() }, 1, Some(scene_ref));
    sc.albedo_applied = false;
    write_model(dir, "vertices", &m, &sc)
}

#[test]
fn vertex_model_renders_through_the_scene_camera_and_checks_the_scene_hash() {
    let dir = scratch("vertices");
    let scene_path = bunny_scene_path();
    let scene = Scene::load(&scene_path).unwrap();
    let env = dir.join("env.exr");
    formats::image::write_exr(&env, &common::smooth_env(32).image).unwrap();

    // The right hash, recorded under a path that does not exist; --scene gives the real one.
    let model = vertex_fixture(&dir, &scene, &scene.content_hash, Path::new("/nonexistent/scene.gltf"));
    let out = dir.join("out.exr");
    let args = [
        os(&model),
        os("--env"),
        os(&env),
        os("--scene"),
        os(&scene_path),
        os("--width"),
        os("24"),
        os("--pixel-samples"),
        os("1"),
        os("--quiet"),
        os("-o"),
        os(&out),
    ];
    let result = relight(&args);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let image = formats::image::read_rgb(&out).unwrap();
    assert_eq!((image.width, image.height), (24, 24), "height from the camera's aspect ratio 1");
    let out_sidecar = sidecar::read(&sidecar::sidecar_path(&out)).unwrap();
    assert_eq!(out_sidecar.scene.unwrap().content_hash, scene.content_hash);

    // A wrong hash: refused even though --scene names the file.
    std::fs::remove_file(&out).unwrap();
    std::fs::remove_file(sidecar::sidecar_path(&out)).unwrap();
    let model = vertex_fixture(&dir, &scene, "0123456789abcdef", &scene_path);
    let result = relight(&args);
    assert_failed_without_output(&result, &out, &["content hash", "0123456789abcdef", "bunny_on_plane.gltf"]);
    // Without --scene the sidecar's path is used, and the hash still checked.
    let result = relight(&[os(&model), os("--env"), os(&env), os("--quiet"), os("-o"), os(&out)]);
    assert_failed_without_output(&result, &out, &["content hash"]);
}

/// `pixel_fixture`'s 4 × 2 cube:4 model, encoded to haar:4 with every coefficient kept
/// (`wavelet.npz`), fitted as a clustered PCA model (`pca.npz`, two clusters, the second of
/// rank 0), and that model's reconstruction as a dense transport (`pca_dense.npy`).
fn compressed_fixtures(dir: &Path) -> (PathBuf, PathBuf, PathBuf, PathBuf, PathBuf) {
    let (dense, env) = pixel_fixture(dir);
    let matrix = formats::npy::read_matrix(&dense).unwrap();
    let dense_sidecar = sidecar::read(&sidecar::sidecar_path(&dense)).unwrap();

    let csr = common::encode_all(&matrix, 4);
    let wavelet = dir.join("wavelet.npz");
    formats::npz::write_csr(&wavelet, &csr).unwrap();
    let wavelet_sidecar = Sidecar {
        kind: SidecarKind::WaveletTransport,
        basis: Some(Basis::Haar { resolution: 4 }),
        ..dense_sidecar.clone()
    };
    sidecar::write(&sidecar::sidecar_path(&wavelet), &wavelet_sidecar).unwrap();

    let cols = matrix.cols;
    let (clusters, max_rank) = (2, 2);
    let ranks = vec![2, 0];
    let labels: Vec<u32> = (0..8).map(|i| (i % 3 == 0) as u32).collect();
    let means: Vec<f32> = (0..clusters * cols).map(|i| (i % 7) as f32 * 1e-2).collect();
    let mut bases: Vec<f32> = (0..clusters * max_rank * cols).map(|i| ((i % 5) as f32 - 2.0) * 1e-2).collect();
    bases[max_rank * cols..].fill(0.0);
    let coefficients: Vec<f32> =
        (0..8 * max_rank).map(|i| if labels[i / max_rank] == 0 { (i % 3) as f32 * 0.5 } else { 0.0 }).collect();
    let model = models::PcaModel::from(models::pca::PcaArchive {
        mode: models::pca::Mode::Cpca,
        channels: 1,
        rows: 8,
        cols,
        clusters,
        max_rank,
        labels: labels.into(),
        ranks: ranks.into(),
        means: means.into(),
        bases: bases.into(),
        coefficients: coefficients.into(),
    });
    let pca = dir.join("pca.npz");
    model.write(&pca).unwrap();
    sidecar::write(&sidecar::sidecar_path(&pca), &Sidecar { kind: SidecarKind::PcaModel, ..dense_sidecar.clone() })
        .unwrap();
    let pca_dense = write_model(dir, "pca_dense", &model.reconstruct_dense(), &dense_sidecar);
    (dense, wavelet, pca, pca_dense, env)
}

fn render(model: &Path, env: &Path, out: &Path, extra: &[&str]) -> formats::image::RgbImage {
    let mut args = vec![os(model), os("--env"), os(env), os("--rotate-y"), os("30"), os("--quiet"), os("-o"), os(out)];
    args.extend(extra.iter().map(os));
    let result = relight(&args);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    formats::image::read_rgb(out).unwrap()
}

fn assert_images_close(found: &formats::image::RgbImage, expected: &formats::image::RgbImage, rel: f32, what: &str) {
    for (i, (f, e)) in found.pixels.iter().zip(&expected.pixels).enumerate() {
        for c in 0..3 {
            assert!((f[c] - e[c]).abs() <= rel * e[c].abs(), "{what}: pixel {i} channel {c}: {} vs {}", f[c], e[c]);
        }
    }
}

#[test]
fn wavelet_and_pca_models_relight_like_their_dense_matrices() {
    let dir = scratch("compressed");
    let (dense, wavelet, pca, pca_dense, env) = compressed_fixtures(&dir);
    let expected = render(&dense, &env, &dir.join("dense.exr"), &[]);
    let all_terms = render(&wavelet, &env, &dir.join("wavelet.exr"), &[]);
    assert_images_close(&all_terms, &expected, 1e-5, "wavelet, all terms");
    // K = 96 (every cube:4 coefficient) by transport weight is the exact product too.
    let timings = dir.join("t.json");
    let k_all = render(
        &wavelet,
        &env,
        &dir.join("wavelet96.exr"),
        &["--terms", "96", "--select", "transport", "--frames", "2", "--timings", timings.to_str().unwrap()],
    );
    assert_images_close(&k_all, &expected, 1e-5, "wavelet, K = 96");
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&timings).unwrap()).unwrap();
    assert!(t["model"].as_str().unwrap().contains("K = 96 lighting terms by transport"), "{t}");
    let out_sidecar = sidecar::read(&sidecar::sidecar_path(&dir.join("wavelet96.exr"))).unwrap();
    assert_eq!(out_sidecar.parameters["model_kind"], "wavelet-transport");
    assert_eq!(out_sidecar.parameters["terms"], 96);
    assert_eq!(out_sidecar.parameters["select"], "transport");
    // Fewer terms: a different image.
    let k_few = render(&wavelet, &env, &dir.join("wavelet3.exr"), &["--terms", "3", "--select", "area"]);
    assert_ne!(k_few.pixels, expected.pixels);

    let from_pca = render(&pca, &env, &dir.join("pca.exr"), &[]);
    let from_reconstruction = render(&pca_dense, &env, &dir.join("pca_dense.exr"), &[]);
    assert_images_close(&from_pca, &from_reconstruction, 1e-5, "pca");
}

#[test]
fn wrong_kind_wrong_basis_and_misplaced_terms_are_refused() {
    let dir = scratch("compressed-errors");
    let (dense, wavelet, pca, _, env) = compressed_fixtures(&dir);
    let out = dir.join("out.exr");
    let run = |model: &Path, extra: &[&str]| {
        let mut args = vec![os(model), os("--env"), os(&env), os("--quiet"), os("-o"), os(&out)];
        args.extend(extra.iter().map(os));
        relight(&args)
    };
    for (model, name) in [(&dense, "transport"), (&pca, "pca-model")] {
        let result = run(model, &["--terms", "10"]);
        assert_failed_without_output(&result, &out, &["--terms", name]);
        let result = run(model, &["--terms", "10", "--select", "area"]);
        assert_failed_without_output(&result, &out, &["--select"]);
    }
    // --select needs --terms (a usage error from the parser).
    let result = run(&wavelet, &["--select", "area"]);
    assert_eq!(result.status.code(), Some(2));
    assert!(!out.exists());

    let wavelet_json = sidecar::sidecar_path(&wavelet);
    let original = sidecar::read(&wavelet_json).unwrap();
    sidecar::write(&wavelet_json, &Sidecar { basis: Some(Basis::Cube { resolution: 4 }), ..original.clone() }).unwrap();
    assert_failed_without_output(&run(&wavelet, &[]), &out, &["wavelet.npz.json", "haar:R", "cube:4"]);
    sidecar::write(&wavelet_json, &Sidecar { kind: SidecarKind::Lighting, ..original.clone() }).unwrap();
    assert_failed_without_output(&run(&wavelet, &[]), &out, &["wavelet.npz.json", "'lighting'", "wavelet-transport"]);
    // A dense matrix where the sidecar promises a wavelet model.
    sidecar::write(
        &sidecar::sidecar_path(&dense),
        &Sidecar { basis: Some(Basis::Haar { resolution: 4 }), kind: SidecarKind::WaveletTransport, ..original },
    )
    .unwrap();
    assert_failed_without_output(&run(&dense, &[]), &out, &["pixels.npy"]);
}

#[test]
fn help_renders_every_flag() {
    let result = relight(&[os("--help")]);
    assert!(result.status.success());
    let help = String::from_utf8_lossy(&result.stdout);
    for flag in [
        "--env",
        "--rotate-y",
        "--exposure",
        "--frames",
        "--scene",
        "--width",
        "--height",
        "--pixel-samples",
        "--seed",
        "--threads",
        "--quiet",
        "--sidecar",
        "--output",
        "--png",
        "--timings",
        "--version",
        "--terms",
        "--select",
        "--lights",
        "OUT.direct.exr",
        "OUT.000.exr",
    ] {
        assert!(help.contains(flag), "--help lacks {flag}:\n{help}");
    }
    let result = relight(&[os("--env")]);
    assert_eq!(result.status.code(), Some(2), "usage error");
}

// ---- DTIT models (kind `dtit`, relit by punctual lights) -----------------------------------

fn cornell_scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cornell/cornell_box.gltf")
}

/// A tiny DTIT model of the Cornell box (8×8 pixels, 16 gathers, 2 bounces) with the sidecar
/// dtit-build writes (kind `dtit`, pixel rows, the scene's path and hash): `dir/dtit.npz(.json)`.
/// The view samples are the camera's; the gathers sit at the centroids of 16 triangles spread
/// over the scene; F and K spread a gather's light evenly (their rows are the Haar transform of
/// a constant row: one scaling coefficient), which is all relight's file side needs.
fn dtit_fixture(dir: &Path) -> PathBuf {
    use models::dtit::{trace_view, DtitModel, StoredGathers, SurfaceLocation};
    let scene_path = cornell_scene_path();
    let scene = Scene::load(&scene_path).unwrap();
    let accel = trace::SceneAccel::build(&scene);
    let view = trace_view(&scene, &accel, &scene.cameras[0], 8, 8, 1, 0).unwrap();
    let pixel_albedo = view.locations.iter().map(|l| l.map_or([0.0; 3], |l| l.point(&scene, &accel).albedo)).collect();
    let triangles = scene.triangles.len() as u32;
    let locations: Vec<SurfaceLocation> =
        (0..16).map(|g| SurfaceLocation { triangle: g * triangles / 16, b1: 1.0 / 3.0, b2: 1.0 / 3.0 }).collect();
    let points: Vec<_> = locations.iter().map(|l| l.point(&scene, &accel)).collect();
    let gathers = StoredGathers {
        side: 4,
        positions: points.iter().map(|p| p.position.to_array()).collect(),
        normals: points.iter().map(|p| p.shading_normal.to_array()).collect(),
        albedo: points.iter().map(|p| p.albedo).collect(),
        locations,
        area: 0.25,
    };
    // Each row Σ_g 0.05 b_g: the Haar scaling coefficient of the 4×4 gather square is Σ_g b_g / 4.
    let spread = |rows: usize| formats::npz::CsrMatrix {
        rows,
        cols: 16,
        indptr: (0..=rows).collect(),
        indices: vec![0; rows],
        data: vec![0.2; rows],
    };
    let model =
        DtitModel::new(scene.content_hash.clone(), view, pixel_albedo, gathers, spread(64), Some(spread(16)), 2);
    let path = dir.join("dtit.npz");
    model.save(&path).unwrap();
    let sidecar = Sidecar {
        kind: SidecarKind::Dtit,
        basis: None,
        rows: Some(RowMeaning::Pixels { width: 8, height: 8, camera: 0, pixel_samples: 1 }),
        channels: 1,
        albedo_applied: false,
        scene: Some(SceneRef::new(scene_path, &scene)),
        shape: Some([64, 16]),
        parameters: Default::default(),
        statistics: Default::default(),
        shard: None,
        command: vec!["tests/cli.rs".into()],
        created_by: "relight tests".into(),
    };
    sidecar::write(&sidecar::sidecar_path(&path), &sidecar).unwrap();
    path
}

/// Every file in `dir` but the fixtures: what a run wrote.
fn outputs_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with("dtit.npz") && !n.ends_with("lights.json") && !n.starts_with("fixture"))
        .collect();
    names.sort();
    names
}

const TWO_FRAMES: &str = r#"[[{"type": "point", "position": [0.2, 0.4, 0.3], "intensity": 0.4}],
 [{"type": "spot", "position": [0.3, 0.5, 0.2], "direction": [0, -1, 0.3], "outerConeAngle": 0.7}]]"#;

#[test]
fn dtit_model_writes_direct_indirect_total_per_frame_and_timings() {
    let dir = scratch("dtit-ok");
    let model = dtit_fixture(&dir);
    // The scene's own light, one frame: OUT.exr, OUT.direct.exr, OUT.indirect.exr (+ PNG, sidecar).
    let (out, timings) = (dir.join("own.exr"), dir.join("own.json"));
    let result = relight(&[
        os(&model),
        os("--frames"),
        os("3"),
        os("--quiet"),
        os("-o"),
        os(&out),
        os("--timings"),
        os(&timings),
    ]);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let read = |name: &str| formats::image::read_rgb(&dir.join(name)).unwrap();
    let (total, direct, indirect) = (read("own.exr"), read("own.direct.exr"), read("own.indirect.exr"));
    assert_eq!((total.width, total.height), (8, 8));
    for ((t, d), i) in total.pixels.iter().zip(&direct.pixels).zip(&indirect.pixels) {
        for c in 0..3 {
            assert!((t[c] - (d[c] + i[c])).abs() <= 1e-6 * t[c].abs().max(1.0), "total = direct + indirect");
        }
    }
    assert!(indirect.pixels.iter().flatten().any(|&v| v > 0.0), "some indirect light");
    for name in ["own.png", "own.direct.png", "own.indirect.png"] {
        assert!(dir.join(name).exists(), "{name}");
    }
    let side = sidecar::read(&sidecar::sidecar_path(&dir.join("own.indirect.exr"))).unwrap();
    assert_eq!((side.kind.as_str(), side.parameters["component"].as_str()), ("image", Some("indirect")));
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&timings).unwrap()).unwrap();
    assert_eq!((t["frames"].as_u64(), t["rows"].as_u64(), t["cols"].as_u64()), (Some(3), Some(64), Some(16)));
    for stage in ["shadow_rays", "transform", "matvec", "total"] {
        assert!(t["median_ms"][stage].as_f64().unwrap() >= 0.0, "median_ms.{stage}");
    }
    assert!(t["frames_per_second"].as_f64().unwrap() > 0.0);

    // A two-frame LIGHTS.json relit 5 times: the 2 distinct frames are written, indexed.
    let seq_dir = scratch("dtit-seq");
    let lights = seq_dir.join("lights.json");
    std::fs::write(&lights, TWO_FRAMES).unwrap();
    let (out, timings) = (seq_dir.join("seq.exr"), seq_dir.join("seq.t.json"));
    let result = relight(&[
        os(&model),
        os("--lights"),
        os(&lights),
        os("--frames"),
        os("5"),
        os("--quiet"),
        os("-o"),
        os(&out),
        os("--timings"),
        os(&timings),
    ]);
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    let mut expected: Vec<String> = ["000", "001"]
        .iter()
        .flat_map(|f| ["", ".direct", ".indirect"].map(|c| format!("seq.{f}{c}")))
        .flat_map(|stem| [format!("{stem}.exr"), format!("{stem}.exr.json"), format!("{stem}.png")])
        .chain(["seq.t.json".to_string()])
        .collect();
    expected.sort();
    assert_eq!(outputs_in(&seq_dir), expected);
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&timings).unwrap()).unwrap();
    assert_eq!(t["frames"], 5);
    // The two frames differ (the lights moved).
    let f0 = formats::image::read_rgb(&seq_dir.join("seq.000.exr")).unwrap();
    let f1 = formats::image::read_rgb(&seq_dir.join("seq.001.exr")).unwrap();
    assert_ne!(f0.pixels, f1.pixels);
}

#[test]
fn dtit_bad_lights_scene_and_flags_are_refused_without_output() {
    let dir = scratch("dtit-errors");
    let model = dtit_fixture(&dir);
    let out = dir.join("out.exr");
    let run = |extra: &[&std::ffi::OsStr]| {
        let mut args = vec![os(&model), os("--quiet"), os("-o"), os(&out)];
        args.extend_from_slice(extra);
        relight(&args)
    };
    let check = |result: &Output, what: &[&str]| {
        assert_failed_without_output(result, &out, what);
        assert_eq!(outputs_in(&dir), Vec::<String>::new(), "nothing written");
    };

    // Missing and malformed LIGHTS.json: the file and the problem are named.
    let missing = dir.join("missing_lights.json");
    check(&run(&[os("--lights"), os(&missing)]), &["missing_lights.json"]);
    let bad = dir.join("bad_lights.json");
    std::fs::write(&bad, r#"[{"type": "point", "position": [0.2, 0.4, 0.3], "intesity": 2}]"#).unwrap();
    check(&run(&[os("--lights"), os(&bad)]), &["bad_lights.json", "intesity"]);
    std::fs::write(&bad, r#"[{"type": "spot", "position": [0.2, 0.4, 0.3]}]"#).unwrap();
    check(&run(&[os("--lights"), os(&bad)]), &["bad_lights.json", "direction"]);
    std::fs::write(&bad, "[{").unwrap();
    check(&run(&[os("--lights"), os(&bad)]), &["bad_lights.json", "JSON"]);

    // Another scene through --scene: its hash is not the model's.
    check(&run(&[os("--scene"), os(&bunny_scene_path())]), &["content hash", "bunny_on_plane.gltf"]);
    // The sidecar's hash edited: the sidecar and the archive disagree.
    let json = sidecar::sidecar_path(&model);
    let original = sidecar::read(&json).unwrap();
    let mut edited = original.clone();
    edited.scene.as_mut().unwrap().content_hash = "0123456789abcdef".into();
    sidecar::write(&json, &edited).unwrap();
    check(&run(&[]), &["0123456789abcdef", "content hash"]);
    sidecar::write(&json, &original).unwrap();

    // Environment-map flags do not apply, -o must be an EXR name, and --lights needs a DTIT model.
    let env = dir.join("fixture_env.exr");
    formats::image::write_exr(&env, &common::smooth_env(32).image).unwrap();
    check(&run(&[os("--env"), os(&env)]), &["--env", "dtit"]);
    check(&run(&[os("--rotate-y"), os("30")]), &["--rotate-y"]);
    check(&run(&[os("--png"), os(&dir.join("x.png"))]), &["--png"]);
    let png_out = dir.join("out.png");
    let result = relight(&[os(&model), os("--quiet"), os("-o"), os(&png_out)]);
    assert_failed_without_output(&result, &png_out, &["out.png", ".exr"]);
    // A truncated archive.
    let bytes = std::fs::read(&model).unwrap();
    std::fs::write(&model, &bytes[..bytes.len() / 2]).unwrap();
    check(&run(&[]), &["dtit.npz"]);

    let pixels = scratch("dtit-errors-dense");
    let (dense, env) = pixel_fixture(&pixels);
    let lights = pixels.join("lights.json");
    std::fs::write(&lights, TWO_FRAMES).unwrap();
    let dense_out = pixels.join("out.exr");
    let result = relight(&[os(&dense), os("--env"), os(&env), os("--lights"), os(&lights), os("-o"), os(&dense_out)]);
    assert_failed_without_output(&result, &dense_out, &["--lights", "transport"]);
    let result = relight(&[os(&dense), os("-o"), os(&dense_out)]);
    assert_failed_without_output(&result, &dense_out, &["--env"]);
}

/// Without `--edge-samples`, a DTIT frame is relit with `DEFAULT_EDGE_SAMPLES` (the bytes of
/// asking for them, and recorded in its sidecar), not with the stored view samples alone.
#[test]
fn dtit_frames_default_to_edge_samples() {
    let dir = scratch("dtit-edges-default");
    let model = dtit_fixture(&dir);
    let run = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let mut args = vec![os(&model), os("--quiet"), os("-o"), os(&out)];
        args.extend(extra.iter().map(os));
        let result = relight(&args);
        assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
        (std::fs::read(out.with_extension("direct.exr")).unwrap(), sidecar::read(&sidecar::sidecar_path(&out)).unwrap())
    };
    let default_samples = models::dtit::relight::DEFAULT_EDGE_SAMPLES.to_string();
    let (default, side) = run("default.exr", &[]);
    let (asked, _) = run("asked.exr", &["--edge-samples", &default_samples]);
    let (none, none_side) = run("none.exr", &["--edge-samples", "0"]);
    assert!(default == asked, "the default frame is the frame of --edge-samples {default_samples}");
    assert!(default != none, "the default frame has edge samples");
    assert_eq!(side.parameters["edge_samples"].as_u64(), Some(models::dtit::relight::DEFAULT_EDGE_SAMPLES as u64));
    assert!(none_side.parameters.get("edge_samples").is_none_or(|v| v.is_null()), "{:?}", none_side.parameters);
}
