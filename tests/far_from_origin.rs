//! Geometry far from the origin or at another scale gives the same rows and images
//! (issue 11, class 6).
//!
//! Each pipeline runs on a scene and on the same scene translated by +1e5 on every axis, or
//! scaled by 1e-3 or 1e3 (point-light intensities × s²), and the outputs are compared (Σ|a − b|
//! / Σ|b| "mean", Σa / Σb "energy", max |a − b| / max |b| "max"). For the translation the
//! reference holds the f32 geometry of the translated scene less the translation (positions,
//! camera and lights rounded to its grid, see [`scene_pair`]), so any difference comes from the
//! ray arithmetic, not from the input. Vertex and pixel rows (raytrace-transport cube:4 and
//! sh:3), bounce rows (--bounces 2), DTIT (dtit-build gathers, relit by two lights) and
//! mc-render (the bunny under an environment, the Cornell box under its point light).
//!
//! Measured (`cargo test --profile ci -p relume-e2e --test far_from_origin -- --nocapture`),
//! at 1e5 translation: before any fix → hit points interpolated as p₀ + b₁e₁ + b₂e₂ with an
//! error bound free of |p| and vertex origins the least offset checked against the adjacent
//! triangles → vertex rays starting at the vertex itself, skipping the triangles with a corner
//! there (`SceneAccel::occluded_from_vertex`):
//!
//! | pipeline | mean | energy | max |
//! |---|---|---|---|
//! | vertex cube:4, white light | 0.0504 → 0.0149 → 0 | 1.0436 → 1.0132 → 1 | 0.975 → 0.958 → 0 |
//! | vertex sh:3, white light | 0.0486 → 0.0147 → 0 | 1.0436 → 1.0133 → 1 | 0.997 → 0.994 → 0 |
//! | pixels cube:4, white light | 0.0076 → 0.0029 → 0.0029 | 1.0057 → 1.0018 → 1.0018 | 0.232 → 0.038 → 0.038 |
//! | bounces sh:3, all values | 0.105 → 0.045 → 0.020 | 1.0039 → 1.0037 → 1.0011 | 1.23 → 1.14 → 0.83 |
//! | bounces sh:3, white light | 0.0486 → 0.0214 → 0.0093 | 1.0339 → 1.0161 → 1.0057 | 0.909 → 0.941 → 0.715 |
//! | DTIT direct, frames 0, 1 | 0.028, 0.053 → 0.009, 0.023 | 0.987, 1.022 → 1.000, 1.009 | 0.05, 0.10 → 0.04, 0.11 |
//! | DTIT indirect, frames 0, 1 | 0.048, 0.066 → 0.038, 0.050 | 0.981, 1.014 → 0.984, 0.992 | — |
//! | mc-render bunny, environment | 0.036 → 0.017 | 0.991 → 0.999 | 0.25 → 0.25 |
//! | mc-render Cornell, point light | 0.136 → 0.074 | 1.010 → 1.010 | 0.10 → 0.07 |
//!
//! Scaled by 1e-3 or 1e3, every row and mc-render image is bit-identical before and after; the
//! DTIT indirect images differed by up to 9.6e-3 (mean 2.8e-3) before and 2.5e-4 (1e-5) after.
//!
//! The bounds are the measured values with a margin of about 1.5 (all runs are seeded, so the
//! figures reproduce exactly); each translated bound fails the old code.
//!
//! Vertex rows are now bit-identical at 1e5: a vertex is known exactly, and the ray arithmetic
//! against nearby triangles (differences of nearby f32 values) is exact too. What remains
//! elsewhere is the f32 grid itself (2⁻⁷ ≈ 0.0078 at 1e5): a hit point is known to half a grid
//! step only (pixel rows, bounce paths after their first segment, DTIT gathers, mc-render), so
//! their single worst pixel or row is not bounded here, only their means.

use formats::image::read_rgb;
use formats::npy::read_matrix;
use relume_e2e::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

/// How a test scene is moved.
#[derive(Clone, Copy, Debug)]
enum Move {
    /// By +t on every axis.
    Translate(f64),
    /// By the factor s about the origin.
    Scale(f64),
}

impl Move {
    fn name(self) -> String {
        match self {
            Move::Translate(t) => format!("translated {t:e}"),
            Move::Scale(s) => format!("scaled {s:e}"),
        }
    }

    fn point(self, p: [f64; 3]) -> [f64; 3] {
        match self {
            Move::Translate(t) => p.map(|c| c + t),
            Move::Scale(s) => p.map(|c| c * s),
        }
    }

    /// The point of the reference scene that stands for `p`: for a translation, p rounded to
    /// the f32 grid of the translated scene (q = f32(p + t) − t, exact), so that q + t, the
    /// moved point, is an f32 itself and both scenes place it identically up to t.
    fn on_grid(self, p: [f64; 3]) -> [f64; 3] {
        match self {
            Move::Translate(t) => p.map(|c| f64::from((c + t) as f32) - t),
            Move::Scale(_) => p,
        }
    }

    /// Radiant intensity that gives the same radiance at the moved distances (∝ r²).
    fn intensity(self, i: f64) -> f64 {
        match self {
            Move::Translate(_) => i,
            Move::Scale(s) => i * s * s,
        }
    }
}

/// A pair of scenes describing the same f32 geometry: `reference` near the origin and `moved`.
struct ScenePair {
    reference: PathBuf,
    moved: PathBuf,
}

/// Writes the pair for `src` (a glTF whose mesh nodes have no transform) into `dir`.
///
/// Both files share one `.bin`. For a translation its positions are first rounded to the f32
/// grid of the translated scene, q = f32(p + t) − t (exact: q + t is an f32 near t, and t is an
/// f32), so the moved scene's vertices — q + t, computed by the loader in f64 from the root
/// node's translation — are exactly f32(p + t) and the reference holds the same f32 geometry
/// less the translation. A scale keeps the positions: f32(s·p) changes the geometry only by
/// relative rounding, the same everywhere. The camera and lights are children of the root node,
/// so they move with it; point-light intensities scale with distance².
fn scene_pair(dir: &Path, src: &Path, how: Move) -> ScenePair {
    let mut gltf: Value = serde_json::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    let bin_name = gltf["buffers"][0]["uri"].as_str().unwrap().to_string();
    let mut bin = std::fs::read(src.parent().unwrap().join(&bin_name)).unwrap();
    for node in gltf["nodes"].as_array_mut().unwrap() {
        // Cameras and lights on the grid too: a camera eye or light position that the f32
        // translated scene cannot hold would move the view, not test the rays.
        if let Some(p) = node.get("translation") {
            let p: [f64; 3] = serde_json::from_value(p.clone()).unwrap();
            node["translation"] = json!(how.on_grid(p));
        }
        if node.get("mesh").is_some() {
            assert!(
                node.get("translation").is_none() && node.get("matrix").is_none() && node.get("scale").is_none(),
                "{}: mesh nodes must have no transform",
                src.display()
            );
        }
    }
    if let Move::Translate(t) = how {
        assert_eq!(t as f32 as f64, t, "the translation must be an f32");
        let accessors: Vec<u64> = gltf["meshes"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|m| {
                m["primitives"].as_array().unwrap().iter().map(|p| p["attributes"]["POSITION"].as_u64().unwrap())
            })
            .collect();
        for a in accessors {
            let accessor = &gltf["accessors"][a as usize];
            let count = accessor["count"].as_u64().unwrap() as usize;
            let view_index = accessor["bufferView"].as_u64().unwrap() as usize;
            let offset = accessor.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            let view = &gltf["bufferViews"][view_index];
            assert!(view.get("byteStride").is_none_or(|s| s.as_u64() == Some(12)), "packed POSITION only");
            let start = offset + view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            for i in 0..count * 3 {
                let at = start + 4 * i;
                let c = f32::from_le_bytes(bin[at..at + 4].try_into().unwrap());
                let q = ((f64::from(c) + t) as f32 as f64 - t) as f32;
                assert_eq!(f64::from(q) + t, f64::from((f64::from(c) + t) as f32), "quantisation must be exact");
                bin[at..at + 4].copy_from_slice(&q.to_le_bytes());
                lo[i % 3] = lo[i % 3].min(q);
                hi[i % 3] = hi[i % 3].max(q);
            }
            let accessor = &mut gltf["accessors"][a as usize];
            accessor["min"] = json!(lo);
            accessor["max"] = json!(hi);
        }
    }
    let stem = src.file_stem().unwrap().to_str().unwrap().to_string();
    let bin_out = format!("{stem}.{}.bin", tag(how));
    std::fs::write(dir.join(&bin_out), &bin).unwrap();
    gltf["buffers"][0]["uri"] = json!(bin_out);

    let roots = gltf["scenes"][0]["nodes"].clone();
    let world = gltf["nodes"].as_array().unwrap().len();
    gltf["nodes"].as_array_mut().unwrap().push(json!({"name": "world", "children": roots}));
    gltf["scenes"][0]["nodes"] = json!([world]);
    let reference = dir.join(format!("{stem}.{}.reference.gltf", tag(how)));
    std::fs::write(&reference, serde_json::to_string_pretty(&gltf).unwrap()).unwrap();

    match how {
        Move::Translate(t) => gltf["nodes"][world]["translation"] = json!([t, t, t]),
        Move::Scale(s) => gltf["nodes"][world]["scale"] = json!([s, s, s]),
    }
    if let Some(lights) = gltf.pointer_mut("/extensions/KHR_lights_punctual/lights") {
        for light in lights.as_array_mut().unwrap() {
            let i = light.get("intensity").and_then(Value::as_f64).unwrap_or(1.0);
            light["intensity"] = json!(how.intensity(i));
        }
    }
    let moved = dir.join(format!("{stem}.{}.moved.gltf", tag(how)));
    std::fs::write(&moved, serde_json::to_string_pretty(&gltf).unwrap()).unwrap();
    ScenePair { reference, moved }
}

/// A file-name tag for a move.
fn tag(how: Move) -> String {
    match how {
        Move::Translate(t) => format!("t{t:e}"),
        Move::Scale(s) => format!("s{s:e}"),
    }
}

/// The moves every pipeline is tested at.
const MOVES: [Move; 3] = [Move::Translate(1e5), Move::Scale(1e-3), Move::Scale(1e3)];

// ---------------------------------------------------------------------------------------------
// Differences
// ---------------------------------------------------------------------------------------------

/// How far `moved` is from `reference`: Σ|a − b| / Σ|b| (mean relative), Σa / Σb (energy) and
/// max |a − b| / max |b| (the worst single value, e.g. a shadowed vertex come out lit).
#[derive(Clone, Copy, Debug)]
struct Diff {
    mean_rel: f64,
    ratio: f64,
    max_rel: f64,
}

impl Diff {
    fn of(moved: &[f64], reference: &[f64]) -> Diff {
        assert_eq!(moved.len(), reference.len());
        let sum_abs: f64 = reference.iter().map(|b| b.abs()).sum();
        let peak = reference.iter().fold(0.0f64, |m, b| m.max(b.abs()));
        let err: f64 = moved.iter().zip(reference).map(|(a, b)| (a - b).abs()).sum();
        let worst = moved.iter().zip(reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        Diff {
            mean_rel: err / sum_abs,
            ratio: moved.iter().sum::<f64>() / reference.iter().sum::<f64>(),
            max_rel: worst / peak,
        }
    }

    /// Within `bounds`; the energy ratio must be within the mean bound of 1.
    fn within(&self, bounds: Bounds) -> bool {
        self.mean_rel <= bounds.mean
            && bounds.max.is_none_or(|max| self.max_rel <= max)
            && (self.ratio - 1.0).abs() <= bounds.mean
    }
}

impl std::fmt::Display for Diff {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "mean rel {:.2e}, energy ratio {:.6}, max rel {:.2e}", self.mean_rel, self.ratio, self.max_rel)
    }
}

/// A transport matrix's values and its rows' responses to white light (the sum of the cube
/// texel columns; the constant SH column 0).
fn transport(path: &Path, sh: bool) -> (Vec<f64>, Vec<f64>) {
    let m = read_matrix(path).unwrap();
    let values: Vec<f64> = m.data.iter().map(|&v| f64::from(v)).collect();
    let white = (0..m.rows)
        .map(|r| {
            let row = &values[r * m.cols..(r + 1) * m.cols];
            if sh {
                row[0]
            } else {
                row.iter().sum()
            }
        })
        .collect();
    (values, white)
}

fn image(path: &Path) -> Vec<f64> {
    read_rgb(path).unwrap().pixels.iter().flatten().map(|&v| f64::from(v)).collect()
}

/// Allowed differences: the mean relative one (and the energy ratio's distance from 1), and the
/// largest single one where it is bounded at all (see the module docs for where it is not).
#[derive(Clone, Copy, Debug)]
struct Bounds {
    mean: f64,
    max: Option<f64>,
}

/// Scaling leaves every f32 relation of the geometry as it is, up to the rounding of s·p, so
/// the rows agree to the last bits (measured: identical) and the images within the DTIT
/// compression's reaction to that rounding (measured ≤ 2.5e-4 max, 1e-5 mean; 9.6e-3 max and
/// 2.8e-3 mean before the fix, from the old γ₇Σ|bᵢpᵢ| offsets).
const SCALED: Bounds = Bounds { mean: 1e-4, max: Some(2e-3) };

/// `translated` for a translation, [`SCALED`] for a scale.
fn bounds(how: Move, translated: Bounds) -> Bounds {
    match how {
        Move::Translate(_) => translated,
        Move::Scale(_) => SCALED,
    }
}

/// Collects failures so that every move and pipeline is measured before the test fails.
#[derive(Default)]
struct Report(Vec<String>);

impl Report {
    fn check(&mut self, what: &str, diff: Diff, bounds: Bounds) {
        eprintln!("{what}: {diff}");
        if !diff.within(bounds) {
            self.0.push(format!("{what}: {diff} (allowed {bounds:?})"));
        }
    }

    fn finish(self) {
        assert!(self.0.is_empty(), "far-from-origin differences:\n{}", self.0.join("\n"));
    }
}

// ---------------------------------------------------------------------------------------------
// Pipelines
// ---------------------------------------------------------------------------------------------

fn bunny() -> PathBuf {
    asset("bunny/bunny_on_plane.gltf")
}

fn cornell() -> PathBuf {
    asset("cornell/cornell_box.gltf")
}

/// `raytrace-transport` of `scene` with `args`; returns the matrix path.
fn transport_run(dir: &Path, scene: &Path, name: &str, args: &[&str]) -> PathBuf {
    let out = dir.join(format!("{name}.npy"));
    run_ok(cmd("raytrace-transport").arg(scene).args(args).args(["--seed", "1"]).arg("-o").arg(&out));
    out
}

/// Runs `args` on both scenes of every move and checks the matrices (all values, and the
/// rows' white-light responses) against the bounds `(mean, max)` of `values` and `white`.
fn transport_case(test: &str, args: &[&str], sh: bool, values: Bounds, white: Bounds) {
    let dir = scratch(&format!("far_from_origin/{test}"));
    let mut report = Report::default();
    for how in MOVES {
        let pair = scene_pair(&dir, &bunny(), how);
        let a = transport_run(&dir, &pair.moved, &format!("{}.moved", tag(how)), args);
        let b = transport_run(&dir, &pair.reference, &format!("{}.reference", tag(how)), args);
        let ((va, wa), (vb, wb)) = (transport(&a, sh), transport(&b, sh));
        report.check(&format!("{test} {}: values", how.name()), Diff::of(&va, &vb), bounds(how, values));
        report.check(&format!("{test} {}: white light", how.name()), Diff::of(&wa, &wb), bounds(how, white));
    }
    report.finish();
}

#[test]
fn vertex_rows_cube_far_from_origin() {
    // Measured: bit-identical (vertex rays start at the vertex itself).
    let bounds = Bounds { mean: 1e-6, max: Some(1e-5) };
    transport_case("vertex_cube", &["--rows", "vertices", "--basis", "cube:4"], false, bounds, bounds);
}

#[test]
fn vertex_rows_sh_far_from_origin() {
    let bounds = Bounds { mean: 1e-6, max: Some(1e-5) };
    transport_case("vertex_sh", &["--rows", "vertices", "--basis", "sh:3"], true, bounds, bounds);
}

#[test]
fn pixel_rows_far_from_origin() {
    // The same rays in both scenes: fixed texel sampling. Adaptive sampling (the default)
    // refines a texel where its first-pass ray disagrees with a neighbour's, so the half-grid-step
    // shift of a camera hit at 1e5 can change which texels of a 22° cube:4 texel grid are
    // refined: a different, equally valid sample set (8.3e-3 mean here), which measures sampling
    // and not the robustness of ray origins that this test is about.
    transport_case(
        "pixels",
        &["--rows", "pixels", "--basis", "cube:4", "--width", "24", "--height", "24", "--texel-sampling", "fixed"],
        false,
        Bounds { mean: 0.005, max: Some(0.03) },
        Bounds { mean: 0.005, max: Some(0.06) },
    );
}

#[test]
fn bounce_rows_far_from_origin() {
    transport_case(
        "bounces",
        &["--rows", "vertices", "--basis", "sh:3", "--bounces", "2", "--bounce-samples", "16"],
        true,
        // The bounce paths' later vertices are hit points, known to half an f32 grid step.
        Bounds { mean: 0.03, max: None },
        Bounds { mean: 0.015, max: None },
    );
}

/// LIGHTS.json of two frames (a point light and a spot, in the Cornell box's metres) moved by
/// `how` (`None`: as they are).
fn dtit_lights(how: Option<Move>) -> String {
    let grid = |p: [f64; 3]| MOVES.iter().fold(p, |p, m| m.on_grid(p));
    let place = |p: [f64; 3]| how.map_or(grid(p), |h| h.point(grid(p)));
    let power = |i: f64| how.map_or(i, |h| h.intensity(i));
    json!([
        [{"type": "point", "position": place([0.17, 0.33, 0.41]), "intensity": power(0.4)}],
        [{"type": "spot", "position": place([0.40, 0.50, 0.20]), "direction": [-0.15, -0.5, 0.2],
          "intensity": power(0.8), "innerConeAngle": 0.5, "outerConeAngle": 0.8}]
    ])
    .to_string()
}

/// `dtit-build` + `relight --lights` of `scene`; returns the relit images' prefix.
fn dtit_run(dir: &Path, scene: &Path, name: &str, lights: &str) -> PathBuf {
    let model = dir.join(format!("{name}.npz"));
    run_ok(
        cmd("dtit-build")
            .arg(scene)
            .args(["--gathers", "256", "--width", "16", "--height", "16", "--pixel-samples", "4"])
            .args(["--bounces", "2", "--keep-top", "64", "--seed", "1"])
            .arg("-o")
            .arg(&model),
    );
    let lights_path = dir.join(format!("{name}.lights.json"));
    std::fs::write(&lights_path, lights).unwrap();
    let relit = dir.join(format!("{name}.exr"));
    run_ok(cmd("relight").arg(&model).arg("--lights").arg(&lights_path).arg("-o").arg(&relit));
    dir.join(name)
}

#[test]
fn dtit_gathers_far_from_origin() {
    let dir = scratch("far_from_origin/dtit");
    let mut report = Report::default();
    for how in MOVES {
        let pair = scene_pair(&dir, &cornell(), how);
        let a = dtit_run(&dir, &pair.moved, &format!("{}.moved", tag(how)), &dtit_lights(Some(how)));
        let b = dtit_run(&dir, &pair.reference, &format!("{}.reference", tag(how)), &dtit_lights(None));
        for frame in 0..2 {
            for part in ["direct", "indirect"] {
                let file = |p: &Path| PathBuf::from(format!("{}.{frame:03}.{part}.exr", p.display()));
                let d = Diff::of(&image(&file(&a)), &image(&file(&b)));
                let translated = match part {
                    "direct" => Bounds { mean: 0.035, max: Some(0.15) },
                    _ => Bounds { mean: 0.06, max: None },
                };
                report.check(&format!("dtit {} frame {frame} {part}", how.name()), d, bounds(how, translated));
            }
        }
    }
    report.finish();
}

/// `mc-render` of `scene` with `args`; returns the image.
fn mc_run(dir: &Path, scene: &Path, name: &str, args: &[&str]) -> Vec<f64> {
    let out = dir.join(format!("{name}.exr"));
    run_ok(
        cmd("mc-render")
            .arg(scene)
            .args(["--width", "24", "--height", "24", "--spp", "16", "--seed", "1"])
            .args(args)
            .arg("-o")
            .arg(&out),
    );
    image(&out)
}

#[test]
fn mc_render_far_from_origin() {
    let dir = scratch("far_from_origin/mc_render");
    let env = asset("envmaps/sunrise.exr");
    let env = env.to_str().unwrap();
    let mut report = Report::default();
    for how in MOVES {
        // The bunny under the environment (shadow rays to infinity, one bounce), the Cornell
        // box under its own point light (shadow rays ending at the light, two bounces).
        for (scene, what, args, translated) in [
            (bunny(), "bunny_env", vec!["--env", env, "--max-depth", "3"], 0.025),
            (cornell(), "cornell_light", vec!["--max-depth", "4"], 0.10),
        ] {
            let pair = scene_pair(&dir, &scene, how);
            let a = mc_run(&dir, &pair.moved, &format!("{what}.{}.moved", tag(how)), &args);
            let b = mc_run(&dir, &pair.reference, &format!("{what}.{}.reference", tag(how)), &args);
            let translated = Bounds { mean: translated, max: None };
            report.check(&format!("mc-render {what} {}", how.name()), Diff::of(&a, &b), bounds(how, translated));
        }
    }
    report.finish();
}
