//! `make` reruns no stage whose inputs are unchanged (issue 4, "skipping what a scene does not
//! need", item 6): the real `make demo` graph (every pipeline the Makefile includes) run three
//! times into a scratch OUT:
//!
//! 1. from nothing: every stage runs;
//! 2. again: no stage runs and no file under OUT changes — including through the tools' rule,
//!    which always calls `cargo build` (FORCE), since cargo leaves up-to-date binaries untouched
//!    and make only remakes a target whose prerequisite's timestamp moved;
//! 3. after touching only the environment map (a copy in the scratch directory, given as ENV):
//!    the lighting-dependent stages (relight, and mc-render, the reference under that lighting)
//!    and the reports rerun; no precompute stage (raytrace-transport, wavelet-encode, cluster,
//!    pca-fit) runs and no transport or model file changes.
//!
//! "A stage ran" is read two ways, each able to fail on its own: the lines `pipelines/timed.sh`
//! prints for every timed stage, and the modification times of every file under OUT.
//!
//! To keep the three runs to seconds the scene is generated here: a floor and a box (24
//! vertices) seen by one camera, at DEMO_RES 16 with a few samples everywhere; the make graph is
//! the demo's, only the knobs are small. The wall time of the second run is printed, not
//! asserted: a no-op `make` is a property of the graph, and on a shared machine `cargo build`'s
//! own up-to-date check (and its wait for the target directory's lock) dominates it.

use relume_e2e::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Instant, SystemTime};

/// Stages that precompute from the scene alone: none may rerun when only the lighting changes.
const PRECOMPUTE_STAGES: &[&str] = &["raytrace-transport", "wavelet-encode", "cluster", "pca-fit"];
/// Stages whose input is the lighting.
const LIGHTING_STAGES: &[&str] = &["relight", "mc-render"];

/// Six axis-aligned quads as a glTF 2.0 scene (external .bin, u32 indices, normals left to the
/// loader): a 2×2 floor at y = 0 and a 0.5-unit box standing on it (no bottom face), one grey
/// Lambertian material, and a camera 2.5 units away looking 12° down at the box.
fn write_scene(dir: &Path) -> PathBuf {
    type V = [f32; 3];
    let add = |a: V, b: V| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
    // (corner, u, v): the quad corner, corner+u, corner+u+v, corner+v, counter-clockwise seen
    // from u × v, the outward side.
    let (h, s) = (0.25f32, 0.5f32);
    let quads: [(V, V, V); 6] = [
        ([-1.0, 0.0, -1.0], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0]), // floor, +Y
        ([-h, s, -h], [0.0, 0.0, s], [s, 0.0, 0.0]),           // top, +Y
        ([h, 0.0, -h], [0.0, s, 0.0], [0.0, 0.0, s]),          // +X
        ([-h, 0.0, -h], [0.0, 0.0, s], [0.0, s, 0.0]),         // −X
        ([-h, 0.0, h], [s, 0.0, 0.0], [0.0, s, 0.0]),          // +Z
        ([-h, 0.0, -h], [0.0, s, 0.0], [s, 0.0, 0.0]),         // −Z
    ];
    let mut positions: Vec<f32> = Vec::new();
    let mut indices: Vec<u32> = Vec::new();
    for (k, &(o, u, v)) in quads.iter().enumerate() {
        for p in [o, add(o, u), add(add(o, u), v), add(o, v)] {
            positions.extend(p);
        }
        let b = 4 * k as u32;
        indices.extend([b, b + 1, b + 2, b, b + 2, b + 3]);
    }
    let mut bin: Vec<u8> = positions.iter().flat_map(|x| x.to_le_bytes()).collect();
    let index_offset = bin.len();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("scene.bin"), &bin).unwrap();
    // Rotation about +X by −12° (the camera looks down its −Z).
    let half = -12f64.to_radians() / 2.0;
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0, 1]}}],
  "nodes": [{{"mesh": 0}}, {{"camera": 0, "translation": [0, 0.8, 2.5], "rotation": [{qx}, 0, 0, {qw}]}}],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.7, "aspectRatio": 1.0, "znear": 0.01}}}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}}],
  "materials": [{{"name": "grey", "pbrMetallicRoughness": {{"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": {nv}, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0.5, 1]}},
    {{"bufferView": 1, "componentType": 5125, "count": {ni}, "type": "SCALAR"}}],
  "bufferViews": [{{"buffer": 0, "byteLength": {index_offset}}}, {{"buffer": 0, "byteOffset": {index_offset}, "byteLength": {ib}}}],
  "buffers": [{{"byteLength": {len}, "uri": "scene.bin"}}]
}}"#,
        qx = half.sin(),
        qw = half.cos(),
        nv = positions.len() / 3,
        ni = indices.len(),
        ib = 4 * indices.len(),
        len = bin.len(),
    );
    let path = dir.join("scene.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// One `make demo` run: the labels of the stages that ran (timed.sh's lines on stderr) and the
/// wall time.
struct Run {
    stages: Vec<String>,
    seconds: f64,
}

fn make_demo(knobs: &[String]) -> Run {
    let mut c = Command::new("make");
    c.arg("-C").arg(repo()).arg("demo").args(knobs);
    // Under `make test` the outer make's jobserver and flags would leak into this one.
    for var in ["MAKEFLAGS", "MFLAGS", "MAKELEVEL"] {
        c.env_remove(var);
    }
    let start = Instant::now();
    let out = run_ok(&mut c);
    let seconds = start.elapsed().as_secs_f64();
    let stages = String::from_utf8_lossy(&out.stderr).lines().filter_map(stage_label).collect();
    Run { stages, seconds }
}

/// The label of a `pipelines/timed.sh` line ("LABEL   12.345 s"), `None` for any other line.
fn stage_label(line: &str) -> Option<String> {
    let rest = line.strip_suffix(" s")?.trim_end();
    let (label, time) = rest.rsplit_once(' ')?;
    let (secs, millis) = time.split_once('.')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(secs) && millis.len() == 3 && digits(millis)).then(|| label.trim().to_string())
}

/// Every file under `dir` with its modification time.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, SystemTime> {
    fn walk(d: &Path, into: &mut BTreeMap<PathBuf, SystemTime>) {
        for entry in std::fs::read_dir(d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, into);
            } else {
                let modified = std::fs::metadata(&path).unwrap().modified().unwrap();
                into.insert(path, modified);
            }
        }
    }
    let mut files = BTreeMap::new();
    walk(dir, &mut files);
    files
}

/// The files whose modification time differs between two snapshots, that appeared, or that
/// vanished (make deletes intermediate files it made).
fn changed(before: &BTreeMap<PathBuf, SystemTime>, after: &BTreeMap<PathBuf, SystemTime>) -> Vec<PathBuf> {
    let moved = after.iter().filter(|(p, t)| before.get(*p) != Some(*t)).map(|(p, _)| p.clone());
    let vanished = before.keys().filter(|p| !after.contains_key(*p)).cloned();
    moved.chain(vanished).collect()
}

/// The tools' binaries (the Makefile's `TOOLS`) under `bin_dir`, with their modification times.
fn tool_binaries(bin_dir: &Path) -> BTreeMap<PathBuf, SystemTime> {
    let makefile = std::fs::read_to_string(repo().join("Makefile")).unwrap();
    let tools = makefile.lines().find_map(|l| l.strip_prefix("TOOLS :=")).expect("no `TOOLS :=` line in the Makefile");
    tools
        .split_whitespace()
        .map(|t| {
            let p = bin_dir.join(t);
            let modified = std::fs::metadata(&p).and_then(|m| m.modified()).unwrap_or(SystemTime::UNIX_EPOCH);
            (p, modified)
        })
        .collect()
}

/// Panics when cargo relinked a tool during a run: its sources changed meanwhile (a shared
/// working tree), and make then rightly reruns that tool's stages, which is not what is tested.
fn assert_tools_unchanged(before: &BTreeMap<PathBuf, SystemTime>, bin_dir: &Path, run: &str) {
    let relinked = changed(before, &tool_binaries(bin_dir));
    assert!(
        relinked.is_empty(),
        "cargo rebuilt {relinked:?} during the {run} run (their sources changed meanwhile), so make \
         rightly reran their stages; rerun on an unchanging tree"
    );
}

fn is_stage(label: &str, tools: &[&str]) -> bool {
    tools.iter().any(|t| label.starts_with(&format!("{t} ")))
}

/// Transport matrices, their compressed forms, cluster labels and PCA models: precompute output.
fn is_precompute_file(path: &Path) -> bool {
    let name = path.file_name().unwrap().to_string_lossy();
    name.starts_with("T_") || name.starts_with("labels_") || name.ends_with(".npz") || name.ends_with(".npz.json")
}

#[test]
fn second_demo_rebuilds_nothing_and_new_lighting_reruns_only_relight() {
    let dir = scratch("make_rebuild");
    let scene = write_scene(&dir);
    let env = dir.join("env.exr");
    std::fs::copy(asset("envmaps/courtyard.exr"), &env).unwrap();
    let out = dir.join("out");
    // The binaries under test are the ones `make` builds and runs: target/<PROFILE>.
    let bin_dir = tool("relight").parent().unwrap().canonicalize().unwrap();
    let profile = bin_dir.file_name().unwrap().to_string_lossy().to_string();
    assert_eq!(
        Some(bin_dir.clone()),
        repo().join("target").join(&profile).canonicalize().ok(),
        "RELUME_BIN_DIR must be target/<profile> of this repository: make builds and runs those"
    );
    let knobs: Vec<String> = [
        format!("OUT={}", out.display()),
        format!("SCENE={}", scene.display()),
        format!("ENV={}", env.display()),
        format!("PROFILE={profile}"),
        "THREADS=2".into(),
        "DEMO_RES=16".into(),
        "MC_SPP=16".into(),
        "BN_MC_SPP=16".into(),
        "BN_BOUNCE_SAMPLES=16".into(),
        "CPCA_K=4".into(),
        "CPCA_R=2".into(),
        // pipelines/dtit.mk, once the Makefile includes it.
        "DTIT_GATHERS=64".into(),
        "DTIT_KEEP=16".into(),
        "DTIT_SPP=1".into(),
        "DTIT_BOUNCES=2".into(),
        "DTIT_FRAMES=2".into(),
    ]
    .into();

    // 1. From nothing: the precompute and the lighting stages all run.
    let first = make_demo(&knobs);
    eprintln!("first make demo: {:.1} s, {} stages", first.seconds, first.stages.len());
    for tool in PRECOMPUTE_STAGES.iter().chain(LIGHTING_STAGES) {
        assert!(
            first.stages.iter().any(|s| is_stage(s, &[tool])),
            "first run: no {tool} stage ran: {:?}",
            first.stages
        );
    }
    let built = snapshot(&out);

    // 2. Nothing changed: nothing runs, no file moves.
    let tools = tool_binaries(&bin_dir);
    let second = make_demo(&knobs);
    assert_tools_unchanged(&tools, &bin_dir, "second");
    eprintln!("second make demo: {:.3} s wall (no-op; includes cargo's up-to-date check)", second.seconds);
    assert!(second.stages.is_empty(), "second run reran stages: {:?}", second.stages);
    let after_second = snapshot(&out);
    assert_eq!(changed(&built, &after_second), Vec::<PathBuf>::new(), "second run rewrote files");

    // 3. Only the lighting changed (its timestamp: make goes by that).
    std::fs::File::options().write(true).open(&env).unwrap().set_modified(SystemTime::now()).unwrap();
    let third = make_demo(&knobs);
    assert_tools_unchanged(&tools, &bin_dir, "third");
    eprintln!("after touching ENV: {:.1} s, reran {:?}", third.seconds, third.stages);
    let foreign: Vec<&String> = third.stages.iter().filter(|s| !is_stage(s, LIGHTING_STAGES)).collect();
    assert!(foreign.is_empty(), "new lighting reran non-lighting stages: {foreign:?}");
    assert!(third.stages.iter().any(|s| is_stage(s, &["relight"])), "new lighting reran no relight");
    let rewritten = changed(&after_second, &snapshot(&out));
    let precompute: Vec<&PathBuf> = rewritten.iter().filter(|p| is_precompute_file(p)).collect();
    assert!(precompute.is_empty(), "new lighting rewrote precompute output: {precompute:?}");
    // Every image made under ENV (its sidecar names the map) must be new: a stale one would be
    // a missing prerequisite.
    let env_quoted = format!("\"{}\"", env.display());
    let lit_by_env: Vec<&PathBuf> = after_second
        .keys()
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .filter(|p| std::fs::read_to_string(p.with_extension("exr.json")).is_ok_and(|j| j.contains(&env_quoted)))
        .collect();
    // DTIT's relight stages are lit by point lights (the scene's, LIGHTS.json), not by ENV.
    let lighting_stages =
        first.stages.iter().filter(|s| is_stage(s, LIGHTING_STAGES) && !s.starts_with("relight dtit")).count();
    assert_eq!(lit_by_env.len(), lighting_stages, "one image naming ENV per lighting stage: {lit_by_env:?}");
    for path in lit_by_env {
        assert!(rewritten.contains(path), "{} not rebuilt under the new lighting", path.display());
    }
}
