//! The bad-input corpus (issue 11): what a new user may type, each case refused cleanly.
//!
//! Every case runs one tool on bad input in a directory of its own and must
//! - exit with 2 (not 0, not 1, not a panic's 101 or an abort's 134, not a signal, not a hang),
//! - say on stderr, in plain words, which file or flag is wrong and why (the case's substrings,
//!   compared case-insensitively), printing an OS error once,
//! - write nothing: no output file, no temporary `.NAME.tmp.*`, nothing on stdout,
//! - leave every input byte-identical.
//!
//! The corpus is data: a [`Case`] is a name, a tool, its arguments (relative to the case's
//! directory; `{dir}` stands for that directory), a setup that writes the fixtures, and the
//! substrings the message must hold. One runner runs them all (in parallel, each under
//! [`Limits`], so that an impossible size that is not refused fails the case instead of the
//! machine) and reports every failing case at once. A case the tools do not pass yet keeps its
//! right expectation and says why in `known_failure` ("class N: what happens today", the
//! classes of issue 11); the runner prints those and fails, telling to remove the mark, as soon
//! as such a case passes.
//!
//! Of the classes of issue 11 the table holds 1 (outputs that are inputs), 2 (impossible sizes,
//! bounded here by [`Limits`]: an abort, a kill at the file-size limit or a hang fails the
//! case), 3 (a stream read with a sidecar that is not its own), 5 (outputs left by a failed
//! run), 7 (degenerate input accepted) and 8 (messages); every case also checks class 4's
//! "no temp file left". Interrupted runs (4), far-from-origin geometry (6), the README's
//! examples (9) and fuzzing (10) are not bad inputs and have tests of their own.

use relume_e2e::*;
use serde_json::{json, Value};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

// ---- Cases ----------------------------------------------------------------------------------

/// Writes a case's fixtures into its directory.
type Setup = fn(&Fixture);

/// One bad input and how it must be refused.
struct Case {
    /// Unique, also the name of the case's directory.
    name: &'static str,
    tool: &'static str,
    /// The arguments after `TOOL --quiet`; `{dir}` is replaced by the case's directory.
    args: Vec<String>,
    setup: Setup,
    /// Substrings of stderr (case-insensitive): the file or flag, and the problem.
    expect: Vec<&'static str>,
    /// `Some("class N: what happens today")` while the tools fail this case.
    known_failure: Option<&'static str>,
    /// A fixture file fed to the tool's stdin (else stdin is empty).
    stdin: Option<&'static str>,
}

fn case(name: &'static str, tool: &'static str, args: &[&str], setup: Setup, expect: &[&'static str]) -> Case {
    Case {
        name,
        tool,
        args: args.iter().map(|a| a.to_string()).collect(),
        setup,
        expect: expect.to_vec(),
        known_failure: None,
        stdin: None,
    }
}

impl Case {
    /// Marks a case the tools do not pass yet (see the module docs). Every case passes today;
    /// a new case for a bug not yet fixed is marked with it, and the runner fails once it passes.
    #[allow(dead_code)]
    fn known(mut self, why: &'static str) -> Case {
        self.known_failure = Some(why);
        self
    }
    /// Feeds the case's fixture `name` to stdin.
    fn stdin(mut self, name: &'static str) -> Case {
        self.stdin = Some(name);
        self
    }
}

// ---- Fixtures -------------------------------------------------------------------------------

/// The good inputs every case copies from, made once per test run in `target/e2e/bad_inputs/base`:
/// - `T.npy` (+ `.json`): dense transport, cube:4, 16×16 pixel rows (256 × 96, the golden file);
/// - `V.npy` (+ `.json`): dense transport, sh:2, bunny vertex rows;
/// - `W.npz`: wavelet model of `T.npy`; `P.npz`: PCA model (rank 2); `L.npy`: 2 clusters of
///   `T.npy`'s rows (with `L.centroids.npy`); `D.npz`: DTIT model of the Cornell box (16
///   gathers, 8 × 8); each with its sidecar;
/// - `env.exr`: a 16 × 8 lat-long map; `a.exr`, `b.exr`: 8 × 8 images; `c.exr`: 12 × 12;
/// - the bunny (glTF, OBJ) and Cornell box scenes and `moving_lights.json`.
fn base() -> &'static Path {
    static BASE: OnceLock<PathBuf> = OnceLock::new();
    BASE.get_or_init(|| {
        let root = scratch("bad_inputs");
        let b = root.join("base");
        std::fs::create_dir_all(&b).unwrap();
        for f in ["bunny/bunny_on_plane.gltf", "bunny/bunny_on_plane.bin", "bunny/bunny.obj"] {
            std::fs::copy(asset(f), b.join(Path::new(f).file_name().unwrap())).unwrap();
        }
        for f in ["cornell_box.gltf", "cornell_box.bin", "cornell_box_spot.gltf", "moving_lights.json"] {
            std::fs::copy(asset(&format!("cornell/{f}")), b.join(f)).unwrap();
        }
        let golden = repo().join("tests/golden");
        std::fs::copy(golden.join("transport_cube4_pixels.npy"), b.join("T.npy")).unwrap();
        // The golden sidecar names the scene where it was made: point it at the copy here.
        let mut t: Value =
            serde_json::from_slice(&std::fs::read(golden.join("transport_cube4_pixels.npy.json")).unwrap()).unwrap();
        t["scene"]["path"] = json!(b.join("bunny_on_plane.gltf"));
        std::fs::write(b.join("T.npy.json"), serde_json::to_vec_pretty(&t).unwrap()).unwrap();
        write_image(&b.join("env.exr"), 16, 8, |x, y| [1.0 + x as f32 / 16.0, 0.5 + y as f32 / 8.0, 0.8]);
        write_image(&b.join("a.exr"), 8, 8, |x, y| [0.5 + x as f32 / 8.0, 0.5, 0.1 * y as f32]);
        write_image(&b.join("b.exr"), 8, 8, |x, _| [0.6, 0.5 + x as f32 / 16.0, 0.2]);
        write_image(&b.join("c.exr"), 12, 12, |_, _| [0.5, 0.5, 0.5]);
        let made = |tool_name: &str, args: &[&str]| {
            run_ok(cmd(tool_name).current_dir(&b).args(args));
        };
        made("wavelet-encode", &["T.npy", "--keep-top", "8", "-o", "W.npz"]);
        made("pca-fit", &["T.npy", "--mode", "pca", "--rank", "2", "-o", "P.npz"]);
        made("cluster", &["T.npy", "--k", "2", "-o", "L.npy"]);
        made(
            "dtit-build",
            &["cornell_box.gltf", "--gathers", "16", "--keep-top", "4", "--width", "8", "--height", "8", "-o", "D.npz"],
        );
        made(
            "raytrace-transport",
            &["bunny_on_plane.gltf", "--rows", "vertices", "--basis", "sh:2", "--unshadowed", "-o", "V.npy"],
        );
        // V.npy's two shards (V0: vertices 0..3032, V1: 3032..6064), and shard 1/2 of
        // another job (seed 1).
        for (shard, seed, out) in [("0/2", "0", "V0.npy"), ("1/2", "0", "V1.npy"), ("1/2", "1", "S1.npy")] {
            made(
                "raytrace-transport",
                &[
                    "bunny_on_plane.gltf",
                    "--rows",
                    "vertices",
                    "--basis",
                    "sh:2",
                    "--unshadowed",
                    "--shard",
                    shard,
                    "--seed",
                    seed,
                    "-o",
                    out,
                ],
            );
        }
        b
    })
}

fn write_image(path: &Path, width: usize, height: usize, pixel: impl Fn(usize, usize) -> [f32; 3]) {
    let mut img = formats::image::RgbImage::new(width, height);
    for y in 0..height {
        for x in 0..width {
            img.set(x, y, pixel(x, y));
        }
    }
    formats::image::write_exr(path, &img).unwrap();
}

/// A case's directory, with helpers to fill it.
struct Fixture {
    dir: PathBuf,
}

impl Fixture {
    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
    /// Copies base files under the same names.
    fn copy(&self, names: &[&str]) {
        for n in names {
            std::fs::copy(base().join(n), self.path(n)).unwrap_or_else(|e| panic!("copying {n}: {e}"));
        }
    }
    /// Copies base file `from` as `to`.
    fn copy_as(&self, from: &str, to: &str) {
        std::fs::copy(base().join(from), self.path(to)).unwrap_or_else(|e| panic!("copying {from}: {e}"));
    }
    fn write(&self, name: &str, bytes: impl AsRef<[u8]>) {
        std::fs::write(self.path(name), bytes).unwrap();
    }
    fn mkdir(&self, name: &str) {
        std::fs::create_dir_all(self.path(name)).unwrap();
    }
    fn read_json(&self, name: &str) -> Value {
        serde_json::from_slice(&std::fs::read(self.path(name)).unwrap()).unwrap()
    }
    /// Rewrites the JSON file `name` (copied already) after `edit`.
    fn edit_json(&self, name: &str, edit: impl FnOnce(&mut Value)) {
        let mut v = self.read_json(name);
        edit(&mut v);
        self.write(name, serde_json::to_vec_pretty(&v).unwrap());
    }
    /// A float32 `.npy` of `shape` holding `data`.
    fn npy_f32(&self, name: &str, shape: &[usize], data: &[f32]) {
        self.write(name, formats::npy::encode_slice(shape, data));
    }
    /// `T.npy` with `edit` applied to its values (256 × 96).
    fn dense_edited(&self, name: &str, edit: impl FnOnce(&mut [f32])) {
        let mut m = formats::npy::read_matrix(&base().join("T.npy")).unwrap();
        edit(&mut m.data);
        self.npy_f32(name, &[m.rows, m.cols], &m.data);
    }
    /// Overwrites bytes of a file (copied already) at `offset`.
    fn patch(&self, name: &str, offset: usize, bytes: &[u8]) {
        let mut data = std::fs::read(self.path(name)).unwrap();
        data[offset..offset + bytes.len()].copy_from_slice(bytes);
        self.write(name, data);
    }
    /// The first `len` bytes of base file `from`, as `to`.
    fn truncated(&self, from: &str, to: &str, len: usize) {
        let data = std::fs::read(base().join(from)).unwrap();
        self.write(to, &data[..len.min(data.len())]);
    }
    fn image(&self, name: &str, width: usize, height: usize, value: [f32; 3]) {
        write_image(&self.path(name), width, height, |_, _| value);
    }
    /// An EXR of one `value` (any float, NaN included), written by the `exr` crate itself.
    fn exr_any(&self, name: &str, width: usize, height: usize, value: [f32; 3]) {
        exr::prelude::write_rgb_file(self.path(name), width, height, |_, _| (value[0], value[1], value[2])).unwrap();
    }
    /// `W.npz`'s CSR matrix after `edit`, written member by member (as scipy lays them out)
    /// without any check, so that its arrays may disagree with each other.
    fn csr_edited(&self, name: &str, edit: impl FnOnce(&mut formats::npz::CsrMatrix)) {
        let mut m = formats::npz::read_csr(&base().join("W.npz")).unwrap();
        edit(&mut m);
        self.npz(name, |w| {
            let indices: Vec<i32> = m.indices.iter().map(|&c| c as i32).collect();
            w.add_slice("indices", &[indices.len()], &indices);
            let indptr: Vec<i32> = m.indptr.iter().map(|&p| p as i32).collect();
            w.add_slice("indptr", &[indptr.len()], &indptr);
            w.add_bytes_scalar("format", b"csr");
            w.add_slice("shape", &[2], &[m.rows as i64, m.cols as i64]);
            w.add_slice("data", &[m.data.len()], &m.data);
        });
    }
    /// An `.npz` whose members `build` adds.
    fn npz(&self, name: &str, build: impl FnOnce(&mut formats::npz::NpzWriter)) {
        let mut w = formats::npz::NpzWriter::new();
        build(&mut w);
        w.write(&self.path(name)).unwrap();
    }
}

/// A `.npy` file with the header dictionary `dict` (padded as numpy pads) and `body`.
fn npy_raw(dict: &str, body: &[u8]) -> Vec<u8> {
    let mut header = dict.to_string();
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    out.extend_from_slice(body);
    out
}

/// The dense transport `T.npy` (cube:4, 16 × 16 pixel rows), its sidecar and `env.exr`.
fn dense(fx: &Fixture) {
    fx.copy(&["T.npy", "T.npy.json", "env.exr"]);
}
/// `V.npy` (sh:2 bunny vertex rows; the scene is the base's), its sidecar and `env.exr`.
fn vertex(fx: &Fixture) {
    fx.copy(&["V.npy", "V.npy.json", "env.exr"]);
}
fn wavelet(fx: &Fixture) {
    fx.copy(&["W.npz", "W.npz.json", "env.exr"]);
}
fn pca(fx: &Fixture) {
    fx.copy(&["P.npz", "P.npz.json", "env.exr"]);
}
/// `T.npy` with its cluster labels `L.npy`.
fn labelled(fx: &Fixture) {
    fx.copy(&["T.npy", "T.npy.json", "L.npy", "L.npy.json"]);
}
/// The DTIT model (its scene is the base's Cornell box) and the moving lights.
fn dtit(fx: &Fixture) {
    fx.copy(&["D.npz", "D.npz.json", "moving_lights.json"]);
}
fn bunny(fx: &Fixture) {
    fx.copy(&["bunny_on_plane.gltf", "bunny_on_plane.bin", "env.exr"]);
}
fn cornell(fx: &Fixture) {
    fx.copy(&["cornell_box.gltf", "cornell_box.bin", "moving_lights.json"]);
}
fn images(fx: &Fixture) {
    fx.copy(&["a.exr", "b.exr", "c.exr"]);
}
fn nothing(_: &Fixture) {}
/// The two shards of `V.npy` (`V0.npy`, `V1.npy`) with their sidecars.
fn shards(fx: &Fixture) {
    fx.copy(&["V0.npy", "V0.npy.json", "V1.npy", "V1.npy.json"]);
}

// ---- The runner -----------------------------------------------------------------------------

/// A refusal is immediate; these only stop a run that was not refused. The time bound is
/// generous (the machine may be loaded by a parallel build); a known failure that runs away
/// is stopped sooner, since it fails either way.
const LIMITS: Limits = Limits { address_space_bytes: 4 << 30, file_bytes: 64 << 20, seconds: 60.0 };
const KNOWN_FAILURE_SECONDS: f64 = 10.0;

/// What a case did wrong (empty: refused cleanly), with its stderr for the report.
struct Outcome {
    problems: Vec<String>,
    stderr: String,
    seconds: f64,
}

fn run_case(case: &Case) -> Outcome {
    let root = base().parent().unwrap();
    let dir = root.join("cases").join(case.name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let logs = root.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    (case.setup)(&Fixture { dir: dir.clone() });
    let dir_text = dir.to_str().unwrap();
    let mut args = vec!["--quiet".to_string()];
    args.extend(case.args.iter().map(|a| a.replace("{dir}", dir_text)));
    let before = snapshot_tree(&dir);
    let started = std::time::Instant::now();
    let stdin = case.stdin.map(|name| dir.join(name));
    let limits = match case.known_failure {
        Some(_) => Limits { seconds: KNOWN_FAILURE_SECONDS, ..LIMITS },
        None => LIMITS,
    };
    let ran = run_bounded(&tool(case.tool), &args, &dir, stdin.as_deref(), limits, &logs.join(case.name));
    let seconds = started.elapsed().as_secs_f64();
    let after = snapshot_tree(&dir);
    let mut problems = Vec::new();
    match (ran.code, ran.signal) {
        _ if ran.timed_out => problems.push(format!("still running after {} s (killed)", limits.seconds)),
        (Some(2), _) => {}
        (Some(101), _) => problems.push("exit 101 (panic)".into()),
        (Some(code), _) => problems.push(format!("exit {code}, not 2")),
        (None, Some(6)) => problems.push("killed by SIGABRT (abort, 134)".into()),
        (None, Some(25)) => problems.push(format!("killed by SIGXFSZ: wrote more than {} bytes", LIMITS.file_bytes)),
        (None, signal) => problems.push(format!("killed by signal {signal:?}")),
    }
    if ran.stderr.contains("panicked") {
        problems.push("panicked".into());
    }
    let stderr_lower = ran.stderr.to_lowercase();
    for want in &case.expect {
        if !stderr_lower.contains(&want.to_lowercase()) {
            problems.push(format!("message lacks «{want}»"));
        }
    }
    if let Some(os) = repeated_os_error(&ran.stderr) {
        problems.push(format!("OS error printed twice: «{os}»"));
    }
    if !ran.stdout.is_empty() {
        problems.push(format!("wrote {} bytes to stdout", ran.stdout.len()));
    }
    problems.extend(tree_changes(&before, &after));
    Outcome { problems, stderr: ran.stderr, seconds }
}

/// An OS error's text (`… (os error N)`) that stderr holds twice: the chain printed the
/// source under its own message.
fn repeated_os_error(stderr: &str) -> Option<String> {
    for (at, _) in stderr.match_indices("(os error ") {
        let line_start = stderr[..at].rfind(['\n', ':']).map_or(0, |i| i + 1);
        let text = stderr[line_start..at + stderr[at..].find(')').unwrap_or(0) + 1].trim();
        if stderr.matches(text).count() > 1 {
            return Some(text.to_string());
        }
    }
    None
}

/// Runs every case (in parallel) and returns the report lines of those that break the rules:
/// a case not refused cleanly, or a known failure that now passes.
fn run_corpus(cases: &[Case]) -> (Vec<String>, Vec<String>) {
    let next = AtomicUsize::new(0);
    let outcomes: Vec<std::sync::Mutex<Option<Outcome>>> = cases.iter().map(|_| Default::default()).collect();
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get()).clamp(2, 8) * 2;
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(i) else { break };
                // A broken fixture fails its case, not the whole corpus.
                let outcome =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_case(case))).unwrap_or_else(|_| {
                        Outcome {
                            problems: vec!["the case itself panicked (see above)".into()],
                            stderr: String::new(),
                            seconds: 0.0,
                        }
                    });
                *outcomes[i].lock().unwrap() = Some(outcome);
            });
        }
    });
    let outcomes: Vec<Outcome> =
        outcomes.into_iter().map(|o| o.into_inner().unwrap().expect("every case ran")).collect();
    let mut by_time: Vec<(f64, &str)> = outcomes.iter().zip(cases).map(|(o, c)| (o.seconds, c.name)).collect();
    by_time.sort_by(|a, b| b.0.total_cmp(&a.0));
    let slowest: Vec<String> = by_time.iter().take(8).map(|(s, n)| format!("{n} {s:.2} s")).collect();
    println!("slowest cases: {}", slowest.join(", "));
    let (mut failures, mut known) = (Vec::new(), Vec::new());
    for (case, outcome) in cases.iter().zip(outcomes) {
        let command = format!("{} {}", case.tool, case.args.join(" "));
        let stderr: String = outcome.stderr.trim().chars().take(400).collect();
        match (case.known_failure, outcome.problems.is_empty()) {
            (None, true) => {}
            (None, false) => failures.push(format!(
                "{}: `{command}`: {}\n    stderr: {stderr}",
                case.name,
                outcome.problems.join("; ")
            )),
            (Some(why), true) => {
                failures.push(format!("{}: `{command}` now passes: remove known_failure (\"{why}\")", case.name))
            }
            (Some(why), false) => known.push(format!(
                "{} [{why}]: `{command}`: {}\n    stderr: {stderr}",
                case.name,
                outcome.problems.join("; ")
            )),
        }
    }
    (failures, known)
}

#[test]
fn every_bad_input_is_refused_cleanly() {
    let cases = corpus();
    let base_before = snapshot_tree(base());
    let (failures, known) = run_corpus(&cases);
    assert!(tree_changes(&base_before, &snapshot_tree(base())).is_empty(), "a case changed the shared inputs");
    if !known.is_empty() {
        println!("{} known failure(s), not asserted:\n{}", known.len(), known.join("\n"));
    }
    assert!(failures.is_empty(), "{} of {} case(s) fail:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

#[test]
fn the_corpus_covers_every_tool() {
    let cases = corpus();
    assert!(cases.len() >= 150, "{} cases, the issue asks for at least 150", cases.len());
    let mut names = BTreeSet::new();
    for c in &cases {
        assert!(names.insert(c.name), "two cases named {}", c.name);
        assert!(!c.expect.is_empty(), "{}: no expected message", c.name);
        if let Some(why) = c.known_failure {
            assert!(why.starts_with("class "), "{}: a known failure names its class of issue 11: {why}", c.name);
        }
    }
    let covered: BTreeSet<&str> = cases.iter().map(|c| c.tool).collect();
    let every = tools();
    for t in &every {
        let n = cases.iter().filter(|c| c.tool == t).count();
        assert!(n >= 10, "{t}: only {n} cases");
    }
    assert_eq!(covered, every.iter().map(String::as_str).collect::<BTreeSet<_>>());
}

/// The checks of the runner bite: runs that are not refusals fail it, each for its reason.
#[test]
fn the_runner_reports_what_is_not_a_clean_refusal() {
    let problems = |c: Case| run_case(&c).problems.join("; ");
    // Exit 0, stdout written.
    let p = problems(case("selftest_success", "img-compare", &["a.exr", "b.exr"], images, &["a.exr"]));
    assert!(p.contains("exit 0") && p.contains("stdout"), "{p}");
    // Outputs created.
    let p = problems(case("selftest_outputs", "cluster", &["T.npy", "--k", "2", "-o", "o.npy"], dense, &["T.npy"]));
    assert!(p.contains("exit 0") && p.contains("created o.npy") && p.contains("created o.centroids.npy"), "{p}");
    // A refusal whose message lacks the expected words.
    let p =
        problems(case("selftest_message", "cluster", &["nope.npy", "--k", "2", "-o", "o.npy"], nothing, &["zebra"]));
    assert!(p.contains("message lacks «zebra»") && !p.contains("exit"), "{p}");
    // An existing file overwritten.
    let p = problems(case(
        "selftest_changed",
        "img-compare",
        &["a.exr", "b.exr", "--json", "old.json"],
        |fx| {
            images(fx);
            fx.write("old.json", b"{}");
        },
        &["a.exr"],
    ));
    assert!(p.contains("changed old.json"), "{p}");
    // A temporary left behind, and a removed file.
    let before = [(PathBuf::from("T.npy"), Entry::File(vec![1]))].into_iter().collect();
    let after = [(PathBuf::from(".o.npy.tmp.123.0"), Entry::File(vec![]))].into_iter().collect();
    assert_eq!(tree_changes(&before, &after), ["temp file left: .o.npy.tmp.123.0", "removed T.npy"]);
    assert_eq!(
        repeated_os_error("x: No such file (os error 2): No such file (os error 2)").as_deref(),
        Some("No such file (os error 2)")
    );
    assert_eq!(repeated_os_error("x: No such file (os error 2)"), None);
}

// ---- The corpus -----------------------------------------------------------------------------

fn corpus() -> Vec<Case> {
    let mut all = Vec::new();
    all.extend(raytrace_transport());
    all.extend(relight());
    all.extend(mc_render());
    all.extend(img_compare());
    all.extend(wavelet_encode());
    all.extend(cluster());
    all.extend(pca_fit());
    all.extend(dtit_build());
    all.extend(shard_merge());
    all.extend(relume_view());
    all
}

// ---- raytrace-transport ---------------------------------------------------------------------

/// The NaN of a poisoned vertex coordinate (little-endian f32).
const NAN_F32: [u8; 4] = f32::NAN.to_le_bytes();
const INF_F32: [u8; 4] = f32::INFINITY.to_le_bytes();

fn raytrace_transport() -> Vec<Case> {
    let t = "raytrace-transport";
    let scene = "bunny_on_plane.gltf";
    // `--rows pixels` at 4 × 4, one sample: every case is cheap even when it is not refused.
    let px = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a =
            vec!["bunny_on_plane.gltf", "--rows", "pixels", "--basis", "cube:4", "--width", "4", "--height", "4"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "T.npy"]);
        a
    };
    let basis = |b: &'static str| -> Vec<&'static str> {
        vec!["bunny_on_plane.gltf", "--rows", "vertices", "--basis", b, "--unshadowed", "-o", "T.npy"]
    };
    vec![
        case(
            "rt_scene_missing",
            t,
            &["nope.gltf", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            nothing,
            &["nope.gltf", "no such file"],
        ),
        case(
            "rt_scene_directory",
            t,
            &["dir.gltf", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            |fx| fx.mkdir("dir.gltf"),
            &["dir.gltf", "directory"],
        ),
        case(
            "rt_scene_empty_gltf",
            t,
            &["e.gltf", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            |fx| fx.write("e.gltf", b""),
            &["e.gltf", "empty"],
        ),
        case(
            "rt_scene_garbage_gltf",
            t,
            &["g.gltf", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            |fx| fx.write("g.gltf", b"{not json"),
            &["g.gltf", "line 1"],
        ),
        case(
            "rt_scene_unknown_extension",
            t,
            &["scene.ply", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            |fx| fx.write("scene.ply", b"ply\n"),
            &["scene.ply", "ply"],
        ),
        case(
            "rt_scene_gltf_without_bin",
            t,
            &basis("sh:2"),
            |fx| fx.copy(&["bunny_on_plane.gltf"]),
            &["bunny_on_plane.bin", "no such file"],
        ),
        case(
            "rt_scene_bin_too_short",
            t,
            &basis("sh:2"),
            |fx| {
                fx.copy(&["bunny_on_plane.gltf"]);
                fx.truncated("bunny_on_plane.bin", "bunny_on_plane.bin", 1000);
            },
            &["bunny_on_plane.bin", "1000"],
        ),
        case(
            "rt_scene_buffer_garbage_json",
            t,
            &basis("sh:2"),
            |fx| {
                fx.copy(&["bunny_on_plane.gltf", "bunny_on_plane.bin"]);
                fx.edit_json("bunny_on_plane.gltf", |g| g["accessors"][0]["bufferView"] = json!(99));
            },
            &["bunny_on_plane.gltf", "accessors[0].bufferView"],
        ),
        case(
            "rt_scene_nan_vertex",
            t,
            &basis("sh:2"),
            |fx| {
                fx.copy(&["bunny_on_plane.gltf", "bunny_on_plane.bin"]);
                fx.patch("bunny_on_plane.bin", 0, &NAN_F32);
            },
            &["bunny_on_plane", "NaN"],
        ),
        case(
            "rt_scene_inf_vertex",
            t,
            &basis("sh:2"),
            |fx| {
                fx.copy(&["bunny_on_plane.gltf", "bunny_on_plane.bin"]);
                fx.patch("bunny_on_plane.bin", 4, &INF_F32);
            },
            &["bunny_on_plane", "inf"],
        ),
        case(
            "rt_obj_garbage",
            t,
            &["g.obj", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            |fx| fx.write("g.obj", b"v 1 2\nf 1 2 3 4 5\nvn x y z\n"),
            &["g.obj", "line 2", "out of range"],
        ),
        case(
            "rt_obj_empty",
            t,
            &["e.obj", "--rows", "vertices", "--basis", "sh:2", "-o", "T.npy"],
            |fx| fx.write("e.obj", b""),
            &["e.obj", "no triangles"],
        ),
        case(
            "rt_obj_has_no_camera",
            t,
            &["bunny.obj", "--rows", "pixels", "--basis", "cube:4", "--width", "4", "-o", "T.npy"],
            |fx| fx.copy(&["bunny.obj"]),
            &["bunny.obj", "camera"],
        ),
        case("rt_basis_cube_not_power_of_two", t, &basis("cube:5"), bunny, &["--basis", "power of two"]),
        case("rt_basis_cube_too_small", t, &basis("cube:2"), bunny, &["--basis", "cube:2"]),
        case("rt_basis_cube_zero", t, &basis("cube:0"), bunny, &["--basis", "cube:0"]),
        case("rt_basis_cube_empty", t, &basis("cube:"), bunny, &["--basis", "cube:"]),
        case("rt_basis_sh_zero", t, &basis("sh:0"), bunny, &["--basis", "sh:0"]),
        case("rt_basis_sh_negative", t, &basis("sh:-1"), bunny, &["--basis", "sh:-1"]),
        case("rt_basis_haar", t, &basis("haar:4"), bunny, &["--basis", "haar"]),
        case("rt_basis_unknown", t, &basis("fourier:3"), bunny, &["--basis", "fourier"]),
        case("rt_basis_trailing_garbage", t, &basis("cube:4x"), bunny, &["--basis", "cube:4x"]),
        case("rt_basis_sh_huge", t, &basis("sh:100000"), bunny, &["--basis", "sh:100000"]),
        case("rt_basis_cube_huge", t, &basis("cube:65536"), bunny, &["--basis", "cube:65536"]),
        case("rt_rows_missing", t, &[scene, "--basis", "sh:2", "-o", "T.npy"], bunny, &["--rows"]),
        case(
            "rt_rows_unknown",
            t,
            &[scene, "--rows", "edges", "--basis", "sh:2", "-o", "T.npy"],
            bunny,
            &["--rows", "edges"],
        ),
        case(
            "rt_width_zero",
            t,
            &[scene, "--rows", "pixels", "--basis", "cube:4", "--width", "0", "--height", "4", "-o", "T.npy"],
            bunny,
            &["--width"],
        ),
        case(
            "rt_height_zero",
            t,
            &[scene, "--rows", "pixels", "--basis", "cube:4", "--width", "4", "--height", "0", "-o", "T.npy"],
            bunny,
            &["--height"],
        ),
        case(
            "rt_width_negative",
            t,
            &[scene, "--rows", "pixels", "--basis", "cube:4", "--width", "-4", "-o", "T.npy"],
            bunny,
            &["--width"],
        ),
        case(
            "rt_width_negative_joined",
            t,
            &[scene, "--rows", "pixels", "--basis", "cube:4", "--width=-4", "-o", "T.npy"],
            bunny,
            &["--width", "-4"],
        ),
        case(
            "rt_width_float",
            t,
            &[scene, "--rows", "pixels", "--basis", "cube:4", "--width", "1e18", "-o", "T.npy"],
            bunny,
            &["--width", "1e18"],
        ),
        case(
            "rt_size_huge",
            t,
            &[
                scene,
                "--rows",
                "pixels",
                "--basis",
                "cube:4",
                "--width",
                "1000000000",
                "--height",
                "1000000000",
                "-o",
                "T.npy",
            ],
            bunny,
            &["--width"],
        ),
        case(
            "rt_size_wraps",
            t,
            &[
                scene,
                "--rows",
                "pixels",
                "--basis",
                "cube:4",
                "--width",
                "4294967296",
                "--height",
                "4294967296",
                "-o",
                "T.npy",
            ],
            bunny,
            &["--width"],
        ),
        case("rt_camera_out_of_range", t, &px(&["--camera", "3"]), bunny, &["bunny_on_plane.gltf", "camera 3"]),
        case("rt_pixel_samples_zero", t, &px(&["--pixel-samples", "0"]), bunny, &["--pixel-samples"]),
        case("rt_texel_samples_zero", t, &px(&["--texel-samples", "0"]), bunny, &["--texel-samples"]),
        case(
            "rt_texel_samples_zero_fixed",
            t,
            &px(&["--texel-sampling", "fixed", "--texel-samples", "0"]),
            bunny,
            &["--texel-samples"],
        ),
        case("rt_texel_sampling_unknown", t, &px(&["--texel-sampling", "some"]), bunny, &["--texel-sampling", "some"]),
        case(
            "rt_bounce_samples_zero",
            t,
            &px(&["--bounces", "1", "--bounce-samples", "0"]),
            bunny,
            &["--bounce-samples"],
        ),
        case("rt_brdf_samples_zero", t, &px(&["--brdf-samples", "0"]), bunny, &["--brdf-samples"]),
        case(
            "rt_bounce_estimator_unknown",
            t,
            &px(&["--bounces", "1", "--bounce-estimator", "photons"]),
            bunny,
            &["--bounce-estimator", "photons"],
        ),
        case(
            "rt_bounce_record_paths_zero",
            t,
            &px(&["--bounces", "1", "--bounce-record-paths", "0"]),
            bunny,
            &["--bounce-record-paths"],
        ),
        case(
            "rt_bounce_record_paths_word",
            t,
            &px(&["--bounces", "1", "--bounce-record-paths", "many"]),
            bunny,
            &["--bounce-record-paths", "many"],
        ),
        case(
            "rt_bounce_record_paths_huge",
            t,
            &px(&["--bounces", "1", "--bounce-record-paths", "4000000000"]),
            bunny,
            &["--bounce-record-paths"],
        ),
        case(
            "rt_bounce_cache_error_zero",
            t,
            &px(&["--bounces", "1", "--bounce-cache-error", "0"]),
            bunny,
            &["--bounce-cache-error"],
        ),
        case(
            "rt_bounce_cache_error_nan",
            t,
            &px(&["--bounces", "1", "--bounce-cache-error", "NaN"]),
            bunny,
            &["--bounce-cache-error"],
        ),
        case(
            "rt_bounce_tolerance_zero",
            t,
            &px(&["--bounces", "auto", "--bounce-tolerance", "0"]),
            bunny,
            &["--bounce-tolerance"],
        ),
        case(
            "rt_bounce_tolerance_nan",
            t,
            &px(&["--bounces", "auto", "--bounce-tolerance", "NaN"]),
            bunny,
            &["--bounce-tolerance"],
        ),
        case(
            "rt_bounce_tolerance_above_one",
            t,
            &px(&["--bounces", "auto", "--bounce-tolerance", "2"]),
            bunny,
            &["--bounce-tolerance"],
        ),
        case("rt_bounces_negative", t, &px(&["--bounces", "-1"]), bunny, &["--bounces"]),
        case("rt_bounces_word", t, &px(&["--bounces", "many"]), bunny, &["--bounces", "many"]),
        case("rt_unshadowed_bounces", t, &px(&["--unshadowed", "--bounces", "1"]), bunny, &["--unshadowed"]),
        case("rt_brdf_sampling_unknown", t, &px(&["--brdf-sampling", "always"]), bunny, &["--brdf-sampling", "always"]),
        case("rt_seed_negative", t, &px(&["--seed", "-1"]), bunny, &["--seed"]),
        case("rt_unknown_flag", t, &px(&["--frobnicate"]), bunny, &["--frobnicate"]),
        case(
            "rt_texel_samples_huge",
            t,
            &basis_with("sh:2", &["--texel-samples", "4000000000"]),
            bunny,
            &["--texel-samples"],
        ),
        case("rt_pixel_samples_huge", t, &px(&["--pixel-samples", "4000000000"]), bunny, &["--pixel-samples"]),
        case(
            "rt_bounce_samples_huge",
            t,
            &px(&["--bounces", "1", "--bounce-samples", "4000000000"]),
            bunny,
            &["--bounce-samples"],
        ),
        case(
            "rt_stdout_without_sidecar",
            t,
            &[scene, "--rows", "vertices", "--basis", "sh:2", "-o", "-"],
            bunny,
            &["--sidecar"],
        ),
        case(
            "rt_output_dir_missing",
            t,
            &[scene, "--rows", "vertices", "--basis", "sh:2", "--unshadowed", "-o", "nodir/T.npy"],
            bunny,
            &["nodir", "does not exist"],
        ),
        case(
            "rt_sidecar_dir_missing",
            t,
            &[
                scene,
                "--rows",
                "vertices",
                "--basis",
                "sh:2",
                "--unshadowed",
                "--sidecar",
                "nodir/T.json",
                "-o",
                "T.npy",
            ],
            bunny,
            &["nodir", "does not exist"],
        ),
        case(
            "rt_output_is_directory",
            t,
            &[scene, "--rows", "vertices", "--basis", "sh:2", "--unshadowed", "-o", "out"],
            |fx| {
                bunny(fx);
                fx.mkdir("out");
            },
            &["out", "directory"],
        ),
        case(
            "rt_output_is_scene",
            t,
            &[scene, "--rows", "vertices", "--basis", "sh:2", "-o", scene],
            bunny,
            &["bunny_on_plane.gltf", "would destroy the input"],
        ),
        case(
            "rt_output_is_scene_bin",
            t,
            &[scene, "--rows", "vertices", "--basis", "sh:2", "--unshadowed", "-o", "bunny_on_plane.bin"],
            bunny,
            &["bunny_on_plane.bin", "would destroy the input"],
        ),
        case(
            "rt_sidecar_is_output",
            t,
            &[scene, "--rows", "vertices", "--basis", "sh:2", "--sidecar", "T.npy", "-o", "T.npy"],
            bunny,
            &["another output of the same run"],
        ),
        case("rt_threads_huge", t, &basis_with("sh:2", &["--threads", "1000000"]), bunny, &["--threads"]),
    ]
}

/// Vertex rows of the bunny in `basis`, unshadowed, with `extra` flags.
fn basis_with(basis: &'static str, extra: &[&'static str]) -> Vec<&'static str> {
    let mut a = vec!["bunny_on_plane.gltf", "--rows", "vertices", "--basis", basis, "--unshadowed"];
    a.extend_from_slice(extra);
    a.extend_from_slice(&["-o", "T.npy"]);
    a
}

// ---- relight --------------------------------------------------------------------------------

/// A `.npy` header of `T.npy`'s shape with another dtype (`descr`) and a body of `bytes` each.
fn dense_with_descr(descr: &str, bytes: usize) -> Vec<u8> {
    npy_raw(
        &format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': (256, 96), }}"),
        &vec![0; 256 * 96 * bytes],
    )
}

/// Sets `key` of the sidecar `T.npy.json` (with `T.npy` and `env.exr`).
fn dense_sidecar(fx: &Fixture, edit: impl FnOnce(&mut Value)) {
    dense(fx);
    fx.edit_json("T.npy.json", edit);
}

fn relight() -> Vec<Case> {
    let t = "relight";
    // The dense pixel-row model `T.npy` under `env.exr`, with `extra` flags.
    let dense_run = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["T.npy", "--env", "env.exr"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "o.exr"]);
        a
    };
    let run = dense_run(&[]);
    let vertex_run = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["V.npy", "--env", "env.exr", "--width", "4", "--height", "4"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "o.exr"]);
        a
    };
    let wavelet_run = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["W.npz", "--env", "env.exr"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "o.exr"]);
        a
    };
    let dtit_run = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["D.npz"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "o.exr"]);
        a
    };
    let lights = |extra: &'static str| -> Vec<&'static str> { vec!["D.npz", "--lights", extra, "-o", "o.exr"] };
    vec![
        // The model file.
        case(
            "rl_model_missing",
            t,
            &["nope.npy", "--env", "env.exr", "-o", "o.exr"],
            dense,
            &["nope.npy", "no such file"],
        ),
        case(
            "rl_model_directory",
            t,
            &["M.npy", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.mkdir("M.npy");
                fx.copy_as("T.npy.json", "M.npy.json");
            },
            &["M.npy", "directory"],
        ),
        case(
            "rl_model_empty",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy", b"");
            },
            &["T.npy", "0 bytes"],
        ),
        case(
            "rl_model_truncated_header",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.truncated("T.npy", "T.npy", 90);
            },
            &["T.npy", "truncated"],
        ),
        case(
            "rl_model_truncated_body",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.truncated("T.npy", "T.npy", 5000);
            },
            &["T.npy", "truncated"],
        ),
        case(
            "rl_model_bad_magic",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.patch("T.npy", 0, b"PK\x03\x04");
            },
            &["T.npy", ".npy"],
        ),
        case(
            "rl_model_float64",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy", dense_with_descr("<f8", 8));
            },
            &["T.npy", "<f8"],
        ),
        case(
            "rl_model_int32",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy", dense_with_descr("<i4", 4));
            },
            &["T.npy", "<i4"],
        ),
        case(
            "rl_model_big_endian",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy", dense_with_descr(">f4", 4));
            },
            &["T.npy", ">f4"],
        ),
        case(
            "rl_model_fortran_order",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write(
                    "T.npy",
                    npy_raw("{'descr': '<f4', 'fortran_order': True, 'shape': (256, 96), }", &vec![0; 256 * 96 * 4]),
                );
            },
            &["T.npy", "fortran"],
        ),
        case(
            "rl_model_one_dimensional",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write(
                    "T.npy",
                    npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (24576,), }", &vec![0; 256 * 96 * 4]),
                );
            },
            &["T.npy", "shape"],
        ),
        case(
            "rl_model_three_dimensional",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write(
                    "T.npy",
                    npy_raw(
                        "{'descr': '<f4', 'fortran_order': False, 'shape': (256, 96, 1), }",
                        &vec![0; 256 * 96 * 4],
                    ),
                );
            },
            &["T.npy", "shape"],
        ),
        case(
            "rl_model_header_garbage",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy", npy_raw("{'descr': '<f4', 'shape': (256, 96 }", &vec![0; 256 * 96 * 4]));
            },
            &["T.npy", "header"],
        ),
        case(
            "rl_model_header_huge_shape",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write(
                    "T.npy",
                    npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000, 96), }", &[0; 64]),
                );
            },
            &["T.npy", "1000000000000"],
        ),
        case(
            "rl_model_columns_not_the_basis",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.npy_f32("T.npy", &[256, 48], &vec![0.5; 256 * 48]);
            },
            &["T.npy", "48"],
        ),
        case(
            "rl_model_nan",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.dense_edited("T.npy", |d| d[1000] = f32::NAN);
            },
            &["T.npy", "NaN"],
        ),
        case(
            "rl_model_inf",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.dense_edited("T.npy", |d| d[7] = f32::INFINITY);
            },
            &["T.npy", "inf"],
        ),
        // The model's sidecar.
        case("rl_sidecar_missing", t, &run, |fx| fx.copy(&["T.npy", "env.exr"]), &["T.npy.json", "no such file"]),
        case(
            "rl_sidecar_empty",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy.json", b"");
            },
            &["T.npy.json", "empty"],
        ),
        case(
            "rl_sidecar_garbage",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy.json", b"{\"kind\": \"transport\", ");
            },
            &["T.npy.json", "line 1"],
        ),
        case(
            "rl_sidecar_not_an_object",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy.json", b"[1, 2, 3]");
            },
            &["T.npy.json", "not a valid relume sidecar"],
        ),
        case(
            "rl_sidecar_kind_image",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["kind"] = json!("image")),
            &["T.npy.json", "image"],
        ),
        case(
            "rl_sidecar_kind_unknown",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["kind"] = json!("transprot")),
            &["T.npy.json", "transprot"],
        ),
        case(
            "rl_sidecar_kind_missing",
            t,
            &run,
            |fx| {
                dense_sidecar(fx, |v| {
                    v.as_object_mut().unwrap().remove("kind");
                })
            },
            &["T.npy.json", "kind"],
        ),
        case(
            "rl_sidecar_basis_other_cube",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["basis"] = json!({"kind": "cube", "resolution": 8})),
            &["T.npy.json", "[256, 384]"],
        ),
        case(
            "rl_sidecar_basis_sh",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["basis"] = json!({"kind": "sh", "order": 3})),
            &["T.npy.json", "[256, 9]"],
        ),
        case(
            "rl_sidecar_basis_and_shape_other",
            t,
            &run,
            |fx| {
                dense_sidecar(fx, |v| {
                    v["basis"] = json!({"kind": "cube", "resolution": 8});
                    v["shape"] = json!([256, 384]);
                })
            },
            &["T.npy", "96"],
        ),
        case(
            "rl_sidecar_basis_invalid",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["basis"] = json!({"kind": "cube", "resolution": 5})),
            &["T.npy.json", "power of two"],
        ),
        case(
            "rl_sidecar_basis_missing",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["basis"] = Value::Null),
            &["T.npy.json", "basis"],
        ),
        case(
            "rl_sidecar_rows_other_image",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["rows"]["width"] = json!(8)),
            &["T.npy", "256"],
        ),
        case(
            "rl_sidecar_shape_other",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["shape"] = json!([128, 96])),
            &["T.npy", "128"],
        ),
        case(
            "rl_sidecar_channels_two",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["channels"] = json!(2)),
            &["T.npy.json", "channels"],
        ),
        case(
            "rl_sidecar_channels_zero",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["channels"] = json!(0)),
            &["T.npy.json", "channels"],
        ),
        case(
            "rl_sidecar_rows_zero_width",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["rows"]["width"] = json!(0)),
            &["T.npy"],
        ),
        case(
            "rl_sidecar_rows_gathers",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["rows"] = json!({"kind": "gather_samples", "count": 256})),
            &["T.npy.json", "gather"],
        ),
        case(
            "rl_sidecar_flag_missing_file",
            t,
            &dense_run(&["--sidecar", "nope.json"]),
            dense,
            &["nope.json", "no such file"],
        ),
        // The environment map.
        case("rl_env_missing", t, &["T.npy", "--env", "nope.exr", "-o", "o.exr"], dense, &["nope.exr", "no such file"]),
        case(
            "rl_env_directory",
            t,
            &["T.npy", "--env", "d.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.mkdir("d.exr");
            },
            &["d.exr", "directory"],
        ),
        case(
            "rl_env_empty",
            t,
            &["T.npy", "--env", "e.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.write("e.exr", b"");
            },
            &["e.exr", "empty"],
        ),
        case(
            "rl_env_garbage",
            t,
            &["T.npy", "--env", "g.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.write("g.exr", b"this is not an image at all");
            },
            &["g.exr", "not an"],
        ),
        case(
            "rl_env_truncated",
            t,
            &["T.npy", "--env", "cut.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.truncated("env.exr", "cut.exr", 200);
            },
            &["cut.exr", "truncated"],
        ),
        case(
            "rl_env_square",
            t,
            &["T.npy", "--env", "sq.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.image("sq.exr", 8, 8, [1.0; 3]);
            },
            &["sq.exr", "twice as wide"],
        ),
        case(
            "rl_env_tall",
            t,
            &["T.npy", "--env", "tall.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.image("tall.exr", 4, 8, [1.0; 3]);
            },
            &["tall.exr", "twice as wide"],
        ),
        case(
            "rl_env_nan",
            t,
            &["T.npy", "--env", "nan.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.exr_any("nan.exr", 16, 8, [f32::NAN, 1.0, 1.0]);
            },
            &["nan.exr", "NaN"],
        ),
        case(
            "rl_env_inf",
            t,
            &["T.npy", "--env", "inf.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.exr_any("inf.exr", 16, 8, [1.0, f32::INFINITY, 1.0]);
            },
            &["inf.exr", "inf"],
        ),
        case(
            "rl_env_negative",
            t,
            &["T.npy", "--env", "neg.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.exr_any("neg.exr", 16, 8, [-1.0, 1.0, 1.0]);
            },
            &["neg.exr", "negative"],
        ),
        case(
            "rl_env_png",
            t,
            &["T.npy", "--env", "env.png", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.write("env.png", b"\x89PNG\r\n\x1a\n");
            },
            &["env.png", "unsupported"],
        ),
        case(
            "rl_env_hdr_garbage",
            t,
            &["T.npy", "--env", "env.hdr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.write("env.hdr", b"#?RADIANCE\nnonsense\n");
            },
            &["env.hdr", "header"],
        ),
        case("rl_env_is_the_model", t, &["T.npy", "--env", "T.npy", "-o", "o.exr"], dense, &["T.npy", "unsupported"]),
        case("rl_env_not_given", t, &["T.npy", "-o", "o.exr"], dense, &["--env"]),
        // Flags.
        case("rl_rotate_nan", t, &dense_run(&["--rotate-y", "NaN"]), dense, &["--rotate-y", "NaN"]),
        case("rl_rotate_inf", t, &dense_run(&["--rotate-y", "inf"]), dense, &["--rotate-y", "inf"]),
        case("rl_exposure_nan", t, &dense_run(&["--exposure", "NaN", "--png", "o.png"]), dense, &["--exposure", "NaN"]),
        case("rl_frames_zero", t, &dense_run(&["--frames", "0"]), dense, &["--frames", "0"]),
        case("rl_frames_word", t, &dense_run(&["--frames", "ten"]), dense, &["--frames", "ten"]),
        case("rl_terms_zero", t, &wavelet_run(&["--terms", "0"]), wavelet, &["--terms", "0"]),
        case("rl_terms_on_dense", t, &dense_run(&["--terms", "4"]), dense, &["--terms", "does not apply"]),
        case("rl_select_without_terms", t, &wavelet_run(&["--select", "area"]), wavelet, &["--terms"]),
        case("rl_sh_window_unknown", t, &vertex_run(&["--sh-window", "gauss"]), vertex, &["--sh-window", "gauss"]),
        case("rl_sh_window_on_cube", t, &dense_run(&["--sh-window", "hann"]), dense, &["--sh-window", "cube:4"]),
        case(
            "rl_sh_window_on_wavelet",
            t,
            &wavelet_run(&["--sh-window", "lanczos"]),
            wavelet,
            &["--sh-window", "haar:4"],
        ),
        case("rl_sh_window_on_dtit", t, &dtit_run(&["--sh-window", "hann"]), dtit, &["--sh-window", "does not apply"]),
        case("rl_edge_samples_not_square", t, &dtit_run(&["--edge-samples", "8"]), dtit, &["--edge-samples", "square"]),
        case("rl_edge_samples_too_many", t, &dtit_run(&["--edge-samples", "9999"]), dtit, &["--edge-samples", "9999"]),
        case(
            "rl_edge_samples_on_dense",
            t,
            &dense_run(&["--edge-samples", "4"]),
            dense,
            &["--edge-samples", "does not apply"],
        ),
        case(
            "rl_select_unknown",
            t,
            &wavelet_run(&["--terms", "4", "--select", "biggest"]),
            wavelet,
            &["--select", "biggest"],
        ),
        case(
            "rl_lights_on_dense",
            t,
            &dense_run(&["--lights", "moving_lights.json"]),
            |fx| {
                dense(fx);
                fx.copy(&["moving_lights.json"]);
            },
            &["--lights", "does not apply"],
        ),
        case("rl_width_on_pixel_rows", t, &dense_run(&["--width", "8"]), dense, &["--width", "16"]),
        case("rl_pixel_samples_zero", t, &vertex_run(&["--pixel-samples", "0"]), vertex, &["--pixel-samples"]),
        case(
            "rl_pixel_samples_not_square",
            t,
            &vertex_run(&["--pixel-samples", "3"]),
            vertex,
            &["--pixel-samples", "square"],
        ),
        case("rl_camera_out_of_range", t, &vertex_run(&["--camera", "4"]), vertex, &["--camera", "4"]),
        case(
            "rl_vertex_width_zero",
            t,
            &["V.npy", "--env", "env.exr", "--width", "0", "--height", "4", "-o", "o.exr"],
            vertex,
            &["--width"],
        ),
        case(
            "rl_vertex_size_huge",
            t,
            &[
                "V.npy",
                "--env",
                "env.exr",
                "--width",
                "1000000000",
                "--height",
                "1000000000",
                "--pixel-samples",
                "1",
                "-o",
                "o.exr",
            ],
            vertex,
            &["--width"],
        ),
        case(
            "rl_vertex_other_scene",
            t,
            &vertex_run(&["--scene", "cornell_box.gltf"]),
            |fx| {
                vertex(fx);
                fx.copy(&["cornell_box.gltf", "cornell_box.bin"]);
            },
            &["cornell_box.gltf", "hash"],
        ),
        case(
            "rl_vertex_scene_gone",
            t,
            &vertex_run(&[]),
            |fx| {
                vertex(fx);
                fx.edit_json("V.npy.json", |v| v["scene"]["path"] = json!("gone/bunny.gltf"));
            },
            &["gone/bunny.gltf", "no such file"],
        ),
        case(
            "rl_vertex_scene_unrecorded",
            t,
            &vertex_run(&[]),
            |fx| {
                vertex(fx);
                fx.edit_json("V.npy.json", |v| v["scene"] = Value::Null);
            },
            &["scene"],
        ),
        case(
            "rl_vertex_rows_other_count",
            t,
            &vertex_run(&[]),
            |fx| {
                vertex(fx);
                fx.edit_json("V.npy.json", |v| v["rows"]["count"] = json!(5));
            },
            &["V.npy"],
        ),
        // Wavelet models.
        case(
            "rl_wavelet_not_a_zip",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.write("W.npz", b"not a zip archive at all");
            },
            &["W.npz", "zip"],
        ),
        case(
            "rl_wavelet_empty",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.write("W.npz", b"");
            },
            &["W.npz", "zip"],
        ),
        case(
            "rl_wavelet_truncated",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.truncated("W.npz", "W.npz", 700);
            },
            &["W.npz"],
        ),
        case(
            "rl_csr_column_out_of_range",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| m.indices[3] = 96);
            },
            &["W.npz", "column 96"],
        ),
        case(
            "rl_csr_indptr_decreasing",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| m.indptr.swap(10, 11));
            },
            &["W.npz", "indptr"],
        ),
        case(
            "rl_csr_indptr_short",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| {
                    m.indptr.pop();
                });
            },
            &["W.npz", "indptr"],
        ),
        case(
            "rl_csr_data_short",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| {
                    m.data.pop();
                });
            },
            &["W.npz", "values"],
        ),
        case(
            "rl_csr_columns_unsorted",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| m.indices.swap(0, 1));
            },
            &["W.npz", "increasing"],
        ),
        case(
            "rl_csr_nan",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| m.data[5] = f32::NAN);
            },
            &["W.npz", "NaN"],
        ),
        case(
            "rl_csr_member_missing",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.npz("W.npz", |w| w.add_slice("data", &[2], &[1.0f32, 2.0]));
            },
            &["W.npz", "no member"],
        ),
        case(
            "rl_csr_rows_not_the_sidecar",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.csr_edited("W.npz", |m| {
                    m.rows = 128;
                    m.indptr.truncate(129);
                    let nnz = m.indptr[128];
                    m.indices.truncate(nnz);
                    m.data.truncate(nnz);
                });
            },
            &["W.npz", "128"],
        ),
        case(
            "rl_wavelet_sidecar_says_transport",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.edit_json("W.npz.json", |v| v["kind"] = json!("transport"));
            },
            &["W.npz"],
        ),
        case(
            "rl_wavelet_sidecar_cube_basis",
            t,
            &wavelet_run(&[]),
            |fx| {
                wavelet(fx);
                fx.edit_json("W.npz.json", |v| v["basis"] = json!({"kind": "cube", "resolution": 4}));
            },
            &["W.npz.json", "haar"],
        ),
        case(
            "rl_wavelet_from_stdin",
            t,
            &["-", "--sidecar", "W.npz.json", "--env", "env.exr", "-o", "o.exr"],
            wavelet,
            &["only a dense .npy transport can stream"],
        ),
        // PCA models.
        case(
            "rl_pca_is_a_wavelet_archive",
            t,
            &["P.npz", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                pca(fx);
                fx.copy_as("W.npz", "P.npz");
            },
            &["P.npz", "no member 'mode'"],
        ),
        case(
            "rl_pca_sidecar_says_wavelet",
            t,
            &["P.npz", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                pca(fx);
                fx.edit_json("P.npz.json", |v| {
                    v["kind"] = json!("wavelet-transport");
                    v["basis"] = json!({"kind": "haar", "resolution": 4});
                });
            },
            &["P.npz"],
        ),
        case(
            "rl_pca_nan_mean",
            t,
            &["P.npz", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                pca(fx);
                pca_edited(fx, |m| m.means.to_mut()[3] = f32::NAN);
            },
            &["P.npz", "finite"],
        ),
        case(
            "rl_pca_label_out_of_range",
            t,
            &["P.npz", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                pca(fx);
                pca_edited(fx, |m| m.labels.to_mut()[0] = 9);
            },
            &["P.npz", "label"],
        ),
        case(
            "rl_labels_as_model",
            t,
            &["L.npy", "--env", "env.exr", "-o", "o.exr"],
            |fx| fx.copy(&["L.npy", "L.npy.json", "env.exr"]),
            &["L.npy.json", "cluster-labels"],
        ),
        case(
            "rl_centroids_as_model",
            t,
            &["L.centroids.npy", "--env", "env.exr", "-o", "o.exr"],
            |fx| fx.copy(&["L.centroids.npy", "L.centroids.npy.json", "env.exr"]),
            &["L.centroids.npy.json", "cluster-centroids"],
        ),
        case(
            "rl_output_dir_missing_absolute",
            t,
            &["T.npy", "--env", "env.exr", "-o", "{dir}/nodir/o.exr"],
            dense,
            &["nodir", "does not exist"],
        ),
        case(
            "rl_pca_garbage",
            t,
            &["P.npz", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                pca(fx);
                fx.write("P.npz", b"PK\x03\x04 garbage");
            },
            &["P.npz"],
        ),
        // DTIT models and LIGHTS.json.
        case(
            "rl_lights_missing_position",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "intensity": 1}]"#);
            },
            &["L.json", "position"],
        ),
        case(
            "rl_lights_negative_intensity",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, 0.4, 0.3], "intensity": -2}]"#);
            },
            &["L.json", "intensity"],
        ),
        case(
            "rl_lights_unknown_type",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "area", "position": [0.3, 0.4, 0.3]}]"#);
            },
            &["L.json", "area"],
        ),
        case(
            "rl_lights_number_overflow",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, 1e999, 0.3]}]"#);
            },
            &["L.json", "out of range"],
        ),
        case(
            "rl_lights_nan_string",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, "NaN", 0.3]}]"#);
            },
            &["L.json", "light 0"],
        ),
        case(
            "rl_lights_intensity_1e38",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, 0.4, 0.3], "intensity": 1e38}]"#);
            },
            &["L.json", "intensity"],
        ),
        case(
            "rl_lights_misspelt_field",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, 0.4, 0.3], "intesity": 2}]"#);
            },
            &["L.json", "intesity"],
        ),
        case(
            "rl_lights_empty_list",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", b"[]");
            },
            &["L.json", "empty"],
        ),
        case(
            "rl_lights_not_json",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", b"point light at 0 0 0");
            },
            &["L.json", "JSON"],
        ),
        case(
            "rl_lights_mixed",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0, 0, 0]}, []]"#);
            },
            &["L.json", "mixes"],
        ),
        case(
            "rl_lights_spot_without_direction",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "spot", "position": [0.3, 0.4, 0.3]}]"#);
            },
            &["L.json", "direction"],
        ),
        case(
            "rl_lights_cone_inverted",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "spot", "position": [0.3, 0.4, 0.3], "direction": [0, -1, 0], "innerConeAngle": 0.7, "outerConeAngle": 0.2}]"#);
            },
            &["L.json", "cone"],
        ),
        case(
            "rl_lights_zero_direction",
            t,
            &lights("L.json"),
            |fx| {
                dtit(fx);
                fx.write("L.json", br#"[{"type": "spot", "position": [0.3, 0.4, 0.3], "direction": [0, 0, 0]}]"#);
            },
            &["L.json", "direction"],
        ),
        case("rl_lights_file_missing", t, &lights("nope.json"), dtit, &["nope.json", "no such file"]),
        case(
            "rl_dtit_with_env",
            t,
            &dtit_run(&["--env", "env.exr"]),
            |fx| {
                dtit(fx);
                fx.copy(&["env.exr"]);
            },
            &["--env", "does not apply"],
        ),
        case("rl_dtit_with_rotate", t, &dtit_run(&["--rotate-y", "30"]), dtit, &["--rotate-y", "does not apply"]),
        case("rl_dtit_with_terms", t, &dtit_run(&["--terms", "3"]), dtit, &["--terms", "does not apply"]),
        case(
            "rl_dtit_other_scene",
            t,
            &dtit_run(&["--scene", "bunny_on_plane.gltf"]),
            |fx| {
                dtit(fx);
                fx.copy(&["bunny_on_plane.gltf", "bunny_on_plane.bin"]);
            },
            &["bunny_on_plane.gltf", "hash"],
        ),
        case("rl_dtit_output_not_exr", t, &["D.npz", "-o", "o.png"], dtit, &["-o", "o.png"]),
        case("rl_dtit_width", t, &dtit_run(&["--width", "16"]), dtit, &["--width"]),
        case(
            "rl_dtit_garbage",
            t,
            &dtit_run(&[]),
            |fx| {
                dtit(fx);
                fx.write("D.npz", b"garbage");
            },
            &["D.npz", "zip"],
        ),
        case(
            "rl_dtit_member_missing",
            t,
            &dtit_run(&[]),
            |fx| {
                dtit(fx);
                fx.copy_as("W.npz", "D.npz");
            },
            &["D.npz"],
        ),
        // Outputs.
        case(
            "rl_output_dir_missing",
            t,
            &["T.npy", "--env", "env.exr", "-o", "nodir/o.exr"],
            dense,
            &["nodir", "does not exist"],
        ),
        case("rl_png_dir_missing", t, &dense_run(&["--png", "nodir/o.png"]), dense, &["nodir", "does not exist"]),
        case(
            "rl_timings_dir_missing",
            t,
            &dense_run(&["--timings", "nodir/t.json"]),
            dense,
            &["nodir", "does not exist"],
        ),
        case(
            "rl_output_is_directory",
            t,
            &["T.npy", "--env", "env.exr", "-o", "out.exr"],
            |fx| {
                dense(fx);
                fx.mkdir("out.exr");
            },
            &["out.exr", "directory"],
        ),
        case(
            "rl_output_is_model",
            t,
            &["T.npy", "--env", "env.exr", "-o", "T.npy"],
            dense,
            &["T.npy", "would destroy the input"],
        ),
        case(
            "rl_output_sidecar_is_env",
            t,
            &["T.npy", "--env", "o.exr.json", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.copy_as("env.exr", "o.exr.json");
            },
            &["o.exr.json", "would destroy the input"],
        ),
        case("rl_stdin_without_sidecar", t, &["-", "--env", "env.exr", "-o", "o.exr"], dense, &["--sidecar"]),
        case(
            "rl_stdin_truncated",
            t,
            &["-", "--sidecar", "T.npy.json", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.truncated("T.npy", "cut.npy", 5000);
            },
            // A file piped in carries no stream id: refused before its length matters (a
            // truncated stream of a relume producer is tests/crash_safety.rs's).
            &["T.npy.json", "no relume stream id"],
        )
        .stdin("cut.npy"),
        case(
            "rl_stdin_not_the_sidecars_shape",
            t,
            &["-", "--sidecar", "T.npy.json", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.copy(&["V.npy"]);
            },
            &["-", "T.npy.json"],
        )
        .stdin("V.npy"),
        case(
            "rl_stdin_stale_sidecar",
            t,
            &["-", "--sidecar", "stale.json", "--env", "env.exr", "-o", "o.exr"],
            |fx| {
                dense(fx);
                fx.copy_as("T.npy.json", "stale.json");
                fx.edit_json("stale.json", |v| v["parameters"]["seed"] = json!(7));
            },
            &["stale.json", "stream"],
        )
        .stdin("T.npy"),
        case("rl_frames_huge", t, &dense_run(&["--frames", "1000000000000"]), dense, &["--frames"]),
        case(
            "rl_stdin_empty",
            t,
            &["-", "--sidecar", "T.npy.json", "--env", "env.exr", "-o", "o.exr"],
            dense,
            &["-", "0 bytes"],
        ),
    ]
}

/// `P.npz` after `edit`, written back without validation.
fn pca_edited(fx: &Fixture, edit: impl FnOnce(&mut formats::schema::pca::PcaArchive<'static>)) {
    let mut m = formats::schema::pca::PcaArchive::read(&base().join("P.npz")).unwrap();
    edit(&mut m);
    m.write(&fx.path("P.npz")).unwrap();
}

// ---- mc-render ------------------------------------------------------------------------------

fn mc_render() -> Vec<Case> {
    let t = "mc-render";
    // The bunny under `env.exr` at 4 × 4, 1 path per pixel, with `extra` flags.
    let run = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["bunny_on_plane.gltf", "--env", "env.exr", "--width", "4", "--height", "4", "--spp", "1"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "o.exr"]);
        a
    };
    let scene = |s: &'static str| -> Vec<&'static str> {
        vec![s, "--env", "env.exr", "--width", "4", "--height", "4", "--spp", "1", "-o", "o.exr"]
    };
    let env = |e: &'static str| -> Vec<&'static str> {
        vec!["bunny_on_plane.gltf", "--env", e, "--width", "4", "--height", "4", "--spp", "1", "-o", "o.exr"]
    };
    let lit = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["cornell_box.gltf", "--width", "4", "--height", "4", "--spp", "1"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "o.exr"]);
        a
    };
    vec![
        case("mc_scene_missing", t, &scene("nope.gltf"), |fx| fx.copy(&["env.exr"]), &["nope.gltf", "no such file"]),
        case(
            "mc_scene_directory",
            t,
            &scene("d.gltf"),
            |fx| {
                fx.copy(&["env.exr"]);
                fx.mkdir("d.gltf");
            },
            &["d.gltf", "directory"],
        ),
        case(
            "mc_scene_garbage",
            t,
            &scene("g.glb"),
            |fx| {
                fx.copy(&["env.exr"]);
                fx.write("g.glb", b"glTF\x02\x00\x00\x00garbage");
            },
            &["g.glb", "truncated"],
        ),
        case(
            "mc_scene_empty_obj",
            t,
            &scene("e.obj"),
            |fx| {
                fx.copy(&["env.exr"]);
                fx.write("e.obj", b"");
            },
            &["e.obj", "no triangles"],
        ),
        case(
            "mc_scene_obj_has_no_camera",
            t,
            &scene("bunny.obj"),
            |fx| fx.copy(&["bunny.obj", "env.exr"]),
            &["bunny.obj", "camera"],
        ),
        case(
            "mc_scene_without_bin",
            t,
            &run(&[]),
            |fx| fx.copy(&["bunny_on_plane.gltf", "env.exr"]),
            &["bunny_on_plane.bin", "no such file"],
        ),
        case(
            "mc_scene_nan_vertex",
            t,
            &run(&[]),
            |fx| {
                bunny(fx);
                fx.patch("bunny_on_plane.bin", 8, &NAN_F32);
            },
            &["bunny_on_plane", "NaN"],
        ),
        case(
            "mc_no_light",
            t,
            &["bunny_on_plane.gltf", "--width", "4", "--height", "4", "-o", "o.exr"],
            bunny,
            &["bunny_on_plane.gltf", "no light"],
        ),
        case("mc_env_missing", t, &env("nope.exr"), bunny, &["nope.exr", "no such file"]),
        case(
            "mc_env_square",
            t,
            &env("sq.exr"),
            |fx| {
                bunny(fx);
                fx.image("sq.exr", 8, 8, [1.0; 3]);
            },
            &["sq.exr", "twice as wide"],
        ),
        case(
            "mc_env_garbage",
            t,
            &env("g.exr"),
            |fx| {
                bunny(fx);
                fx.write("g.exr", b"v/1\x01garbage garbage garbage");
            },
            // The OpenEXR signature, then garbage: a damaged file, not another format.
            &["g.exr", "damaged"],
        ),
        case(
            "mc_env_empty",
            t,
            &env("e.exr"),
            |fx| {
                bunny(fx);
                fx.write("e.exr", b"");
            },
            &["e.exr", "empty"],
        ),
        case(
            "mc_env_nan",
            t,
            &env("nan.exr"),
            |fx| {
                bunny(fx);
                fx.exr_any("nan.exr", 16, 8, [1.0, f32::NAN, 1.0]);
            },
            &["nan.exr", "NaN"],
        ),
        case(
            "mc_env_negative",
            t,
            &env("neg.exr"),
            |fx| {
                bunny(fx);
                fx.exr_any("neg.exr", 16, 8, [1.0, 1.0, -3.0]);
            },
            &["neg.exr", "negative"],
        ),
        case(
            "mc_lights_negative_intensity",
            t,
            &lit(&["--lights", "L.json"]),
            |fx| {
                cornell(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, 0.4, 0.3], "intensity": -1}]"#);
            },
            &["L.json", "intensity"],
        ),
        case(
            "mc_lights_unknown_type",
            t,
            &lit(&["--lights", "L.json"]),
            |fx| {
                cornell(fx);
                fx.write("L.json", br#"[{"type": "sun", "position": [0.3, 0.4, 0.3]}]"#);
            },
            &["L.json", "sun"],
        ),
        case(
            "mc_lights_missing_field",
            t,
            &lit(&["--lights", "L.json"]),
            |fx| {
                cornell(fx);
                fx.write("L.json", br#"[{"type": "point"}]"#);
            },
            &["L.json", "position"],
        ),
        case(
            "mc_lights_intensity_1e38",
            t,
            &lit(&["--lights", "L.json"]),
            |fx| {
                cornell(fx);
                fx.write("L.json", br#"[{"type": "point", "position": [0.3, 0.4, 0.3], "intensity": 1e38}]"#);
            },
            &["L.json", "intensity"],
        ),
        case("mc_lights_missing", t, &lit(&["--lights", "nope.json"]), cornell, &["nope.json", "no such file"]),
        case(
            "mc_light_frame_out_of_range",
            t,
            &lit(&["--lights", "moving_lights.json", "--light-frame", "99"]),
            cornell,
            &["--light-frame", "99"],
        ),
        case(
            "mc_light_frame_without_lights",
            t,
            &lit(&["--light-frame", "1"]),
            cornell,
            &["--light-frame", "--lights"],
        ),
        case(
            "mc_scene_lights_with_lights",
            t,
            &lit(&["--lights", "moving_lights.json", "--scene-lights"]),
            cornell,
            &["--scene-lights", "--lights"],
        ),
        case("mc_max_depth_zero", t, &run(&["--max-depth", "0"]), bunny, &["--max-depth", "0"]),
        case("mc_max_depth_below_unlimited", t, &run(&["--max-depth", "-2"]), bunny, &["--max-depth", "-2"]),
        case("mc_max_depth_huge", t, &run(&["--max-depth", "100000000000"]), bunny, &["--max-depth"]),
        case(
            "mc_spp_zero",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--width", "4", "--height", "4", "--spp", "0", "-o", "o.exr"],
            bunny,
            &["--spp"],
        ),
        case(
            "mc_spp_huge",
            t,
            &[
                "bunny_on_plane.gltf",
                "--env",
                "env.exr",
                "--width",
                "4",
                "--height",
                "4",
                "--spp",
                "4000000000000",
                "-o",
                "o.exr",
            ],
            bunny,
            &["--spp"],
        ),
        case(
            "mc_width_zero",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--width", "0", "--height", "4", "-o", "o.exr"],
            bunny,
            &["--width"],
        ),
        case(
            "mc_height_zero",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--width", "4", "--height", "0", "-o", "o.exr"],
            bunny,
            &["--height"],
        ),
        case(
            "mc_size_huge",
            t,
            &[
                "bunny_on_plane.gltf",
                "--env",
                "env.exr",
                "--width",
                "1000000000",
                "--height",
                "1000000000",
                "--spp",
                "1",
                "-o",
                "o.exr",
            ],
            bunny,
            &["--width"],
        ),
        case("mc_camera_out_of_range", t, &run(&["--camera", "2"]), bunny, &["bunny_on_plane.gltf", "camera 2"]),
        case("mc_rotate_nan", t, &run(&["--rotate-y", "NaN"]), bunny, &["--rotate-y", "NaN"]),
        case("mc_exposure_nan", t, &run(&["--exposure", "NaN", "--png", "o.png"]), bunny, &["--exposure", "NaN"]),
        case(
            "mc_output_dir_missing",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--width", "4", "-o", "nodir/o.exr"],
            bunny,
            &["nodir", "does not exist"],
        ),
        case("mc_png_dir_missing", t, &run(&["--png", "nodir/o.png"]), bunny, &["nodir", "does not exist"]),
        case(
            "mc_output_is_scene",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--width", "4", "-o", "bunny_on_plane.gltf"],
            bunny,
            &["would destroy the input"],
        ),
        case(
            "mc_output_is_directory",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--width", "4", "--spp", "1", "-o", "out.exr"],
            |fx| {
                bunny(fx);
                fx.mkdir("out.exr");
            },
            &["out.exr", "directory"],
        ),
        case("mc_png_is_output", t, &run(&["--png", "o.exr"]), bunny, &["another output of the same run"]),
        case(
            "mc_spp_word",
            t,
            &["bunny_on_plane.gltf", "--env", "env.exr", "--spp", "lots", "-o", "o.exr"],
            bunny,
            &["--spp", "lots"],
        ),
    ]
}

// ---- img-compare ----------------------------------------------------------------------------

fn img_compare() -> Vec<Case> {
    let t = "img-compare";
    vec![
        case("ic_test_missing", t, &["nope.exr", "b.exr"], images, &["nope.exr", "no such file"]),
        case("ic_reference_missing", t, &["a.exr", "nope.exr"], images, &["nope.exr", "no such file"]),
        case(
            "ic_test_directory",
            t,
            &["d.exr", "b.exr"],
            |fx| {
                images(fx);
                fx.mkdir("d.exr");
            },
            &["d.exr", "directory"],
        ),
        case(
            "ic_test_empty",
            t,
            &["e.exr", "b.exr"],
            |fx| {
                images(fx);
                fx.write("e.exr", b"");
            },
            &["e.exr", "empty"],
        ),
        case(
            "ic_test_garbage",
            t,
            &["g.exr", "b.exr"],
            |fx| {
                images(fx);
                fx.write("g.exr", b"GIF89a not an exr");
            },
            &["g.exr", "not an"],
        ),
        case(
            "ic_test_truncated",
            t,
            &["cut.exr", "b.exr"],
            |fx| {
                images(fx);
                fx.truncated("a.exr", "cut.exr", 300);
            },
            &["cut.exr", "truncated"],
        ),
        case(
            "ic_test_unsupported_type",
            t,
            &["a.tiff", "b.exr"],
            |fx| {
                images(fx);
                fx.write("a.tiff", b"II*\x00");
            },
            &["a.tiff", "unsupported"],
        ),
        case(
            "ic_test_png",
            t,
            &["a.png", "b.exr"],
            |fx| {
                images(fx);
                fx.write("a.png", b"\x89PNG\r\n\x1a\n");
            },
            &["a.png", "unsupported"],
        ),
        case(
            "ic_hdr_garbage",
            t,
            &["a.hdr", "b.exr"],
            |fx| {
                images(fx);
                fx.write("a.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y x +X y\n");
            },
            &["a.hdr", "height"],
        ),
        case("ic_sizes_not_a_multiple", t, &["a.exr", "c.exr"], images, &["a.exr", "c.exr"]),
        case("ic_reference_smaller", t, &["c.exr", "a.exr"], images, &["c.exr", "a.exr"]),
        case("ic_mask_other_size", t, &["a.exr", "b.exr", "--mask", "c.exr"], images, &["c.exr"]),
        case("ic_mask_missing", t, &["a.exr", "b.exr", "--mask", "nope.exr"], images, &["nope.exr", "no such file"]),
        case("ic_minus_other_size", t, &["a.exr", "b.exr", "--minus", "c.exr"], images, &["b.exr", "c.exr"]),
        case("ic_test_minus_other_size", t, &["a.exr", "b.exr", "--test-minus", "c.exr"], images, &["a.exr", "c.exr"]),
        case(
            "ic_test_nan",
            t,
            &["nan.exr", "b.exr"],
            |fx| {
                images(fx);
                fx.exr_any("nan.exr", 8, 8, [f32::NAN, 0.0, 0.0]);
            },
            &["nan.exr", "NaN"],
        ),
        case(
            "ic_reference_inf",
            t,
            &["a.exr", "inf.exr"],
            |fx| {
                images(fx);
                fx.exr_any("inf.exr", 8, 8, [f32::INFINITY, 0.0, 0.0]);
            },
            &["inf.exr", "inf"],
        ),
        case(
            "ic_max_rel_rmse_nan",
            t,
            &["a.exr", "b.exr", "--max-rel-rmse", "NaN"],
            images,
            &["--max-rel-rmse", "NaN"],
        ),
        case(
            "ic_max_rel_rmse_negative",
            t,
            &["a.exr", "b.exr", "--max-rel-rmse=-1"],
            images,
            &["--max-rel-rmse", "-1"],
        ),
        case(
            "ic_json_dir_missing",
            t,
            &["a.exr", "b.exr", "--json", "nodir/c.json"],
            images,
            &["nodir", "does not exist"],
        ),
        case(
            "ic_side_by_side_dir_missing",
            t,
            &["a.exr", "b.exr", "--side-by-side", "nodir/s.png"],
            images,
            &["nodir", "does not exist"],
        ),
        case(
            "ic_write_masked_dir_missing",
            t,
            &["a.exr", "b.exr", "--write-masked", "nodir/m"],
            images,
            &["nodir", "does not exist"],
        ),
        case(
            "ic_json_is_test",
            t,
            &["a.exr", "b.exr", "--json", "a.exr"],
            images,
            &["a.exr", "would destroy the input"],
        ),
        case(
            "ic_json_and_figure_same",
            t,
            &["a.exr", "b.exr", "--json", "x.png", "--side-by-side", "x.png"],
            images,
            &["another output of the same run"],
        ),
        case(
            "ic_write_masked_over_test",
            t,
            &["p.test.exr", "b.exr", "--write-masked", "p"],
            |fx| {
                images(fx);
                fx.copy_as("a.exr", "p.test.exr");
            },
            &["p.test.exr", "would destroy the input"],
        ),
        case(
            "ic_exposure_nan",
            t,
            &["a.exr", "b.exr", "--side-by-side", "s.png", "--exposure", "NaN"],
            images,
            &["--exposure", "NaN"],
        ),
        case("ic_reference_not_given", t, &["a.exr"], images, &["<REFERENCE>"]),
        case(
            "ic_json_is_directory",
            t,
            &["a.exr", "b.exr", "--json", "out"],
            |fx| {
                images(fx);
                fx.mkdir("out");
            },
            &["out", "directory"],
        ),
    ]
}

// ---- wavelet-encode -------------------------------------------------------------------------

fn wavelet_encode() -> Vec<Case> {
    let t = "wavelet-encode";
    let enc = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["T.npy"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "W.npz"]);
        a
    };
    let top = enc(&["--keep-top", "8"]);
    let env = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["--env", "env.exr"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "L.npy"]);
        a
    };
    vec![
        case(
            "we_input_missing",
            t,
            &["nope.npy", "--keep-top", "8", "-o", "W.npz"],
            nothing,
            &["nope.npy", "no such file"],
        ),
        case(
            "we_input_directory",
            t,
            &["d.npy", "--keep-top", "8", "-o", "W.npz"],
            |fx| fx.mkdir("d.npy"),
            &["d.npy", "directory"],
        ),
        case("we_input_empty", t, &top, |fx| fx.write("T.npy", b""), &["T.npy", "0 bytes"]),
        case(
            "we_input_truncated_header",
            t,
            &top,
            |fx| {
                dense(fx);
                fx.truncated("T.npy", "T.npy", 60);
            },
            &["T.npy", "truncated"],
        ),
        case(
            "we_input_truncated_body",
            t,
            &top,
            |fx| {
                dense(fx);
                fx.truncated("T.npy", "T.npy", 50_000);
            },
            &["T.npy", "truncated"],
        ),
        case("we_input_float64", t, &top, |fx| fx.write("T.npy", dense_with_descr("<f8", 8)), &["T.npy", "<f8"]),
        case("we_input_one_dimensional", t, &top, |fx| fx.npy_f32("T.npy", &[96], &[1.0; 96]), &["T.npy", "shape"]),
        case(
            "we_input_nan",
            t,
            &top,
            |fx| {
                dense(fx);
                fx.dense_edited("T.npy", |d| d[500] = f32::NAN);
            },
            &["T.npy", "NaN"],
        ),
        case(
            "we_input_inf",
            t,
            &top,
            |fx| {
                dense(fx);
                fx.dense_edited("T.npy", |d| d[501] = f32::NEG_INFINITY);
            },
            &["T.npy", "inf"],
        ),
        case(
            "we_columns_not_a_cube",
            t,
            &["V.npy", "--keep-top", "2", "-o", "W.npz"],
            |fx| fx.copy(&["V.npy"]),
            &["V.npy", "columns"],
        ),
        case("we_sidecar_basis_sh", t, &["V.npy", "--keep-top", "2", "-o", "W.npz"], vertex, &["V.npy", "sh:2"]),
        case(
            "we_sidecar_basis_haar",
            t,
            &top,
            |fx| dense_sidecar(fx, |v| v["basis"] = json!({"kind": "haar", "resolution": 4})),
            &["T.npy", "haar"],
        ),
        case(
            "we_sidecar_other_cube",
            t,
            &top,
            |fx| dense_sidecar(fx, |v| v["basis"] = json!({"kind": "cube", "resolution": 8})),
            &["T.npy", "cube:8"],
        ),
        case(
            "we_sidecar_shape_other",
            t,
            &top,
            |fx| dense_sidecar(fx, |v| v["shape"] = json!([255, 96])),
            &["T.npy", "mismatch"],
        ),
        case(
            "we_sidecar_garbage",
            t,
            &top,
            |fx| {
                dense(fx);
                fx.write("T.npy.json", b"{\"kind\"");
            },
            &["T.npy.json", "not a valid relume sidecar"],
        ),
        case(
            "we_sidecar_kind_unknown",
            t,
            &top,
            |fx| dense_sidecar(fx, |v| v["kind"] = json!("tranpsort")),
            &["T.npy.json", "tranpsort"],
        ),
        case(
            "we_sidecar_flag_missing_file",
            t,
            &enc(&["--keep-top", "8", "--sidecar", "nope.json"]),
            dense,
            &["nope.json", "no such file"],
        ),
        case(
            "we_input_is_a_wavelet_model",
            t,
            &["W.npz", "--keep-top", "8", "-o", "X.npz"],
            |fx| fx.copy(&["W.npz", "W.npz.json"]),
            &["W.npz"],
        ),
        case("we_keep_top_zero", t, &enc(&["--keep-top", "0"]), dense, &["--keep-top"]),
        case("we_keep_energy_zero", t, &enc(&["--keep-energy", "0"]), dense, &["--keep-energy"]),
        case("we_keep_energy_above_one", t, &enc(&["--keep-energy", "1.5"]), dense, &["--keep-energy", "1.5"]),
        case("we_keep_energy_nan", t, &enc(&["--keep-energy", "NaN"]), dense, &["--keep-energy", "NaN"]),
        case("we_threshold_negative", t, &enc(&["--threshold=-1"]), dense, &["--threshold", "-1"]),
        case("we_threshold_nan", t, &enc(&["--threshold", "NaN"]), dense, &["--threshold", "NaN"]),
        case("we_no_keep_rule", t, &enc(&[]), dense, &["--keep-top", "--keep-energy", "--threshold"]),
        case(
            "we_two_keep_rules",
            t,
            &enc(&["--keep-top", "8", "--keep-energy", "0.9"]),
            dense,
            &["--keep-top", "--keep-energy"],
        ),
        case("we_quantize_too_few_bits", t, &enc(&["--keep-top", "8", "--quantize", "5"]), dense, &["--quantize", "5"]),
        case(
            "we_quantize_too_many_bits",
            t,
            &enc(&["--keep-top", "8", "--quantize", "17"]),
            dense,
            &["--quantize", "17"],
        ),
        case(
            "we_packed_more_than_8_bits",
            t,
            &enc(&["--keep-top", "8", "--quantize", "12", "--packed"]),
            dense,
            &["--packed", "12"],
        ),
        case("we_noise_floor_negative", t, &enc(&["--keep-top", "8", "--noise-floor=-1"]), dense, &["--noise-floor"]),
        case("we_keep_mean_zero", t, &enc(&["--keep-mean", "0"]), dense, &["--keep-mean", "keeps nothing"]),
        case("we_keep_mean_and_top", t, &enc(&["--keep-mean", "8", "--keep-top", "8"]), dense, &["--keep-mean"]),
        case("we_keep_mean_stdin", t, &["-", "--keep-mean", "8", "-o", "W.npz"], dense, &["--keep-mean", "twice"])
            .stdin("T.npy"),
        case(
            "we_lighting_rotations_zero",
            t,
            &enc(&["--keep-top", "8", "--weight", "lighting", "--lighting", "env.exr", "--lighting-rotations", "0"]),
            dense,
            &["--lighting-rotations", "0"],
        ),
        case(
            "we_weight_lighting_without_maps",
            t,
            &enc(&["--keep-top", "8", "--weight", "lighting"]),
            dense,
            &["--weight lighting", "--lighting"],
        ),
        case(
            "we_lighting_garbage",
            t,
            &enc(&["--keep-top", "8", "--weight", "lighting", "--lighting", "g.exr"]),
            |fx| {
                dense(fx);
                fx.write("g.exr", b"nonsense");
            },
            &["g.exr", "not an"],
        ),
        case(
            "we_lighting_square",
            t,
            &enc(&["--keep-top", "8", "--weight", "lighting", "--lighting", "sq.exr"]),
            |fx| {
                dense(fx);
                fx.image("sq.exr", 8, 8, [1.0; 3]);
            },
            &["sq.exr", "twice as wide"],
        ),
        case(
            "we_lighting_without_weight",
            t,
            &enc(&["--keep-top", "8", "--lighting", "env.exr"]),
            dense,
            &["--lighting", "--weight"],
        ),
        case("we_env_without_basis", t, &env(&[]), |fx| fx.copy(&["env.exr"]), &["--basis"]),
        case("we_env_basis_sh", t, &env(&["--basis", "sh:3"]), |fx| fx.copy(&["env.exr"]), &["--basis", "sh:3"]),
        case(
            "we_env_basis_not_power_of_two",
            t,
            &env(&["--basis", "cube:6"]),
            |fx| fx.copy(&["env.exr"]),
            &["--basis", "cube:6"],
        ),
        case(
            "we_env_basis_huge",
            t,
            &env(&["--basis", "cube:65536"]),
            |fx| fx.copy(&["env.exr"]),
            &["--basis", "cube:65536"],
        ),
        case(
            "we_env_garbage",
            t,
            &["--env", "g.exr", "--basis", "cube:4", "-o", "L.npy"],
            |fx| fx.write("g.exr", b"\x76\x2f\x31\x01\x02\x00\x00\x00"),
            &["g.exr", "truncated"],
        ),
        case(
            "we_env_missing",
            t,
            &["--env", "nope.exr", "--basis", "cube:4", "-o", "L.npy"],
            nothing,
            &["nope.exr", "no such file"],
        ),
        case(
            "we_env_with_input",
            t,
            &["T.npy", "--env", "env.exr", "--basis", "cube:4", "-o", "L.npy"],
            dense,
            &["--env"],
        ),
        case("we_basis_without_env", t, &enc(&["--keep-top", "8", "--basis", "cube:4"]), dense, &["--basis", "--env"]),
        case("we_output_stdout", t, &["T.npy", "--keep-top", "8", "-o", "-"], dense, &["-o -", "archive"]),
        case(
            "we_output_dir_missing",
            t,
            &["T.npy", "--keep-top", "8", "-o", "nodir/W.npz"],
            dense,
            &["nodir", "does not exist"],
        ),
        case(
            "we_output_is_input_sidecar",
            t,
            &["T.npy", "--keep-top", "8", "--sidecar", "T.npy.json", "-o", "T.npy"],
            dense,
            &["would destroy the input"],
        ),
        case(
            "we_output_is_input",
            t,
            &["T.npy", "--keep-top", "8", "-o", "T.npy"],
            dense,
            &["T.npy", "would destroy the input"],
        ),
        case(
            "we_output_is_directory",
            t,
            &["T.npy", "--keep-top", "8", "-o", "out.npz"],
            |fx| {
                dense(fx);
                fx.mkdir("out.npz");
            },
            &["out.npz", "directory"],
        ),
        case(
            "we_stdin_truncated",
            t,
            &["-", "--keep-top", "8", "-o", "W.npz"],
            |fx| fx.truncated("T.npy", "cut.npy", 20_000),
            &["-", "truncated"],
        )
        .stdin("cut.npy"),
        case(
            "we_stdin_nan",
            t,
            &["-", "--keep-top", "8", "-o", "W.npz"],
            |fx| fx.dense_edited("nan.npy", |d| d[3000] = f32::NAN),
            &["-", "NaN"],
        )
        .stdin("nan.npy"),
        case(
            "we_stdin_stale_sidecar",
            t,
            &["-", "--sidecar", "stale.json", "--keep-top", "8", "-o", "W.npz"],
            |fx| {
                dense(fx);
                fx.copy_as("T.npy.json", "stale.json");
                fx.edit_json("stale.json", |v| v["parameters"]["seed"] = json!(7));
            },
            &["stale.json", "stream"],
        )
        .stdin("T.npy"),
        case("we_stdin_empty", t, &["-", "--keep-top", "8", "-o", "W.npz"], nothing, &["-", "0 bytes"]),
        case("we_chunk_mib_word", t, &enc(&["--keep-top", "8", "--chunk-mib", "big"]), dense, &["--chunk-mib", "big"]),
    ]
}

// ---- cluster --------------------------------------------------------------------------------

fn cluster() -> Vec<Case> {
    let t = "cluster";
    let k2 = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["T.npy", "--k", "2"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "l.npy"]);
        a
    };
    let run = k2(&[]);
    vec![
        case("cl_input_missing", t, &["nope.npy", "--k", "2", "-o", "l.npy"], nothing, &["nope.npy", "no such file"]),
        case(
            "cl_input_directory",
            t,
            &["d.npy", "--k", "2", "-o", "l.npy"],
            |fx| fx.mkdir("d.npy"),
            &["d.npy", "directory"],
        ),
        case("cl_input_empty", t, &run, |fx| fx.write("T.npy", b""), &["T.npy", "0 bytes"]),
        case("cl_input_truncated_header", t, &run, |fx| fx.truncated("T.npy", "T.npy", 100), &["T.npy", "truncated"]),
        case("cl_input_truncated_body", t, &run, |fx| fx.truncated("T.npy", "T.npy", 98_000), &["T.npy", "truncated"]),
        case("cl_input_int32", t, &run, |fx| fx.write("T.npy", dense_with_descr("<i4", 4)), &["T.npy", "<i4"]),
        case("cl_input_one_dimensional", t, &run, |fx| fx.npy_f32("T.npy", &[10], &[1.0; 10]), &["T.npy", "shape"]),
        case("cl_input_nan", t, &run, |fx| fx.dense_edited("T.npy", |d| d[0] = f32::NAN), &["T.npy", "NaN"]),
        case("cl_input_inf", t, &run, |fx| fx.dense_edited("T.npy", |d| d[99] = f32::INFINITY), &["T.npy", "inf"]),
        case(
            "cl_input_header_huge_shape",
            t,
            &run,
            |fx| {
                fx.write(
                    "T.npy",
                    npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000000, 96), }", &[0; 64]),
                )
            },
            &["T.npy", "truncated"],
        ),
        case(
            "cl_input_header_shape_wraps",
            t,
            &run,
            |fx| {
                fx.write(
                    "T.npy",
                    npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296), }", &[0; 64]),
                )
            },
            &["T.npy", "shape"],
        ),
        case("cl_input_is_npz", t, &["W.npz", "--k", "2", "-o", "l.npy"], wavelet, &["W.npz", ".npy"]),
        case(
            "cl_output_is_input_by_absolute_path",
            t,
            &["T.npy", "--k", "2", "-o", "{dir}/T.npy"],
            dense,
            &["T.npy", "would destroy the input"],
        ),
        case(
            "cl_input_is_labels",
            t,
            &["L.npy", "--k", "2", "-o", "l.npy"],
            |fx| fx.copy(&["L.npy", "L.npy.json"]),
            &["L.npy", "<i4"],
        ),
        case("cl_k_zero", t, &["T.npy", "--k", "0", "-o", "l.npy"], dense, &["--k"]),
        case("cl_k_above_rows", t, &["T.npy", "--k", "1000", "-o", "l.npy"], dense, &["--k", "1000"]),
        case("cl_k_huge", t, &["T.npy", "--k", "18446744073709551615", "-o", "l.npy"], dense, &["--k"]),
        case("cl_k_negative", t, &["T.npy", "--k=-2", "-o", "l.npy"], dense, &["--k", "-2"]),
        case("cl_k_missing", t, &["T.npy", "-o", "l.npy"], dense, &["--k"]),
        case(
            "cl_too_few_distinct_rows",
            t,
            &run,
            |fx| fx.npy_f32("T.npy", &[20, 4], &[0.25; 80]),
            &["--k", "distinct"],
        ),
        case("cl_candidates_zero", t, &k2(&["--candidates", "0"]), dense, &["--candidates"]),
        case("cl_tol_negative", t, &k2(&["--tol=-1"]), dense, &["--tol"]),
        case("cl_tol_nan", t, &k2(&["--tol", "NaN"]), dense, &["--tol", "NaN"]),
        case("cl_init_unknown", t, &k2(&["--init", "kmeans||"]), dense, &["--init", "kmeans||"]),
        case("cl_stop_unknown", t, &k2(&["--stop", "never"]), dense, &["--stop", "never"]),
        case(
            "cl_sidecar_garbage",
            t,
            &run,
            |fx| {
                dense(fx);
                fx.write("T.npy.json", b"not json");
            },
            &["T.npy.json", "not a valid relume sidecar"],
        ),
        case(
            "cl_sidecar_other_shape",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["shape"] = json!([100, 96])),
            &["T.npy", "100"],
        ),
        case(
            "cl_sidecar_kind_unknown",
            t,
            &run,
            |fx| dense_sidecar(fx, |v| v["kind"] = json!("nonsense")),
            &["T.npy.json", "nonsense"],
        ),
        case("cl_output_stdout", t, &["T.npy", "--k", "2", "-o", "-"], dense, &["-o -"]),
        case(
            "cl_output_dir_missing",
            t,
            &["T.npy", "--k", "2", "-o", "nodir/l.npy"],
            dense,
            &["nodir", "does not exist"],
        ),
        case(
            "cl_output_is_input",
            t,
            &["T.npy", "--k", "2", "-o", "T.npy"],
            dense,
            &["T.npy", "would destroy the input"],
        ),
        case(
            "cl_output_is_directory",
            t,
            &["T.npy", "--k", "2", "-o", "out.npy"],
            |fx| {
                dense(fx);
                fx.mkdir("out.npy");
            },
            &["out.npy", "directory"],
        ),
        case(
            "cl_centroids_dir_is_file",
            t,
            &["T.npy", "--k", "2", "-o", "l.npy"],
            |fx| {
                dense(fx);
                fx.mkdir("l.centroids.npy");
            },
            &["l.centroids.npy", "directory"],
        ),
    ]
}

// ---- pca-fit --------------------------------------------------------------------------------

/// `L.npy` replaced by int32 `labels` of `shape`.
fn labels_file(fx: &Fixture, shape: &[usize], labels: &[i32]) {
    fx.write("L.npy", formats::npy::encode_slice(shape, labels));
}

fn pca_fit() -> Vec<Case> {
    let t = "pca-fit";
    let fit = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["T.npy"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "m.npz"]);
        a
    };
    let run = fit(&["--mode", "pca", "--rank", "2"]);
    let cpca = fit(&["--mode", "cpca", "--labels", "L.npy", "--rank", "2"]);
    vec![
        case(
            "pf_input_missing",
            t,
            &["nope.npy", "--mode", "pca", "--rank", "2", "-o", "m.npz"],
            nothing,
            &["nope.npy", "no such file"],
        ),
        case(
            "pf_input_directory",
            t,
            &["d.npy", "--mode", "pca", "--rank", "2", "-o", "m.npz"],
            |fx| fx.mkdir("d.npy"),
            &["d.npy", "directory"],
        ),
        case("pf_input_empty", t, &run, |fx| fx.write("T.npy", b""), &["T.npy", "0 bytes"]),
        case("pf_input_truncated_body", t, &run, |fx| fx.truncated("T.npy", "T.npy", 1000), &["T.npy", "truncated"]),
        case("pf_input_float64", t, &run, |fx| fx.write("T.npy", dense_with_descr("<f8", 8)), &["T.npy", "<f8"]),
        case(
            "pf_input_three_dimensional",
            t,
            &run,
            |fx| fx.write("T.npy", npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 2, 2), }", &[0; 32])),
            &["T.npy", "shape"],
        ),
        case(
            "pf_input_header_huge_shape",
            t,
            &run,
            |fx| {
                fx.write(
                    "T.npy",
                    npy_raw("{'descr': '<f4', 'fortran_order': False, 'shape': (96, 1000000000000), }", &[0; 64]),
                )
            },
            &["T.npy", "truncated"],
        ),
        case("pf_input_nan", t, &run, |fx| fx.dense_edited("T.npy", |d| d[10] = f32::NAN), &["T.npy", "NaN"]),
        case("pf_input_inf", t, &run, |fx| fx.dense_edited("T.npy", |d| d[11] = f32::INFINITY), &["T.npy", "inf"]),
        case("pf_rank_zero", t, &fit(&["--mode", "pca", "--rank", "0"]), dense, &["--rank 0"]),
        case("pf_energy_zero", t, &fit(&["--mode", "pca", "--energy", "0"]), dense, &["--energy", "0"]),
        case("pf_energy_above_one", t, &fit(&["--mode", "pca", "--energy", "1.5"]), dense, &["--energy", "1.5"]),
        case("pf_energy_nan", t, &fit(&["--mode", "pca", "--energy", "NaN"]), dense, &["--energy", "NaN"]),
        case("pf_energy_negative", t, &fit(&["--mode", "pca", "--energy=-0.5"]), dense, &["--energy", "-0.5"]),
        case(
            "pf_rank_and_energy",
            t,
            &fit(&["--mode", "pca", "--rank", "2", "--energy", "0.9"]),
            dense,
            &["--rank", "--energy"],
        ),
        case("pf_neither_rank_nor_energy", t, &fit(&["--mode", "pca"]), dense, &["--rank"]),
        case("pf_mode_unknown", t, &fit(&["--mode", "ica", "--rank", "2"]), dense, &["--mode", "ica"]),
        case("pf_cpca_without_labels", t, &fit(&["--mode", "cpca", "--rank", "2"]), dense, &["--labels"]),
        case(
            "pf_labels_not_used",
            t,
            &fit(&["--mode", "pca", "--labels", "L.npy", "--rank", "2"]),
            labelled,
            &["--labels"],
        ),
        case(
            "pf_labels_wrong_length",
            t,
            &cpca,
            |fx| {
                labelled(fx);
                fx.write("L.npy", formats::npy::encode_slice(&[100], &[0i32; 100]));
                fx.write("L.npy.json", b"");
                std::fs::remove_file(fx.path("L.npy.json")).unwrap();
            },
            &["L.npy", "100"],
        ),
        case(
            "pf_labels_negative",
            t,
            &cpca,
            |fx| {
                labelled(fx);
                let mut l = vec![0i32; 256];
                l[7] = -1;
                labels_file(fx, &[256], &l);
            },
            &["L.npy", "-1"],
        ),
        case(
            "pf_labels_two_dimensional",
            t,
            &cpca,
            |fx| {
                labelled(fx);
                labels_file(fx, &[128, 2], &[0; 256]);
            },
            &["L.npy", "1-D"],
        ),
        case(
            "pf_labels_float",
            t,
            &cpca,
            |fx| {
                labelled(fx);
                fx.npy_f32("L.npy", &[256], &[0.0; 256]);
            },
            &["L.npy", "<f4"],
        ),
        case(
            "pf_labels_missing",
            t,
            &fit(&["--mode", "cpca", "--labels", "nope.npy", "--rank", "2"]),
            dense,
            &["nope.npy", "no such file"],
        ),
        case(
            "pf_labels_other_scene",
            t,
            &cpca,
            |fx| {
                labelled(fx);
                fx.edit_json("L.npy.json", |v| v["scene"]["content_hash"] = json!("0000000000000000"));
            },
            &["L.npy", "scene"],
        ),
        case(
            "pf_labels_sidecar_garbage",
            t,
            &cpca,
            |fx| {
                labelled(fx);
                fx.write("L.npy.json", b"]");
            },
            &["L.npy.json", "not a valid relume sidecar"],
        ),
        case(
            "pf_labels_are_the_matrix",
            t,
            &fit(&["--mode", "cpca", "--labels", "T.npy", "--rank", "2"]),
            dense,
            &["T.npy", "<f4"],
        ),
        case(
            "pf_iterate_without_clusters",
            t,
            &fit(&["--mode", "pca", "--rank", "2", "--iterate", "3"]),
            dense,
            &["--iterate"],
        ),
        case(
            "pf_tol_nan",
            t,
            &fit(&["--mode", "cpca", "--labels", "L.npy", "--rank", "2", "--iterate", "2", "--tol", "NaN"]),
            labelled,
            &["--tol", "NaN"],
        ),
        case("pf_output_stdout", t, &["T.npy", "--mode", "pca", "--rank", "2", "-o", "-"], dense, &["-o -"]),
        case(
            "pf_output_dir_missing",
            t,
            &["T.npy", "--mode", "pca", "--rank", "2", "-o", "nodir/m.npz"],
            dense,
            &["nodir", "does not exist"],
        ),
        case(
            "pf_input_is_a_model",
            t,
            &["P.npz", "--mode", "pca", "--rank", "2", "-o", "m.npz"],
            pca,
            &["P.npz", ".npy"],
        ),
        case(
            "pf_output_is_input",
            t,
            &["T.npy", "--mode", "pca", "--rank", "2", "-o", "T.npy"],
            dense,
            &["T.npy", "would destroy the input"],
        ),
        case(
            "pf_output_is_labels",
            t,
            &["T.npy", "--mode", "cpca", "--labels", "L.npy", "--rank", "2", "-o", "L.npy"],
            labelled,
            &["L.npy", "would destroy the input"],
        ),
        case(
            "pf_output_is_directory",
            t,
            &["T.npy", "--mode", "pca", "--rank", "2", "-o", "out.npz"],
            |fx| {
                dense(fx);
                fx.mkdir("out.npz");
            },
            &["out.npz", "directory"],
        ),
    ]
}

// ---- dtit-build -----------------------------------------------------------------------------

fn dtit_build() -> Vec<Case> {
    let t = "dtit-build";
    // The Cornell box with 16 gathers at 4 × 4, with `extra` flags (a keep rule among them).
    let build = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["cornell_box.gltf", "--width", "4", "--height", "4"];
        a.extend_from_slice(extra);
        a.extend_from_slice(&["-o", "D.npz"]);
        a
    };
    let g16 = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["--gathers", "16", "--keep-top", "4"];
        a.extend_from_slice(extra);
        build(&a)
    };
    let scene = |s: &'static str| -> Vec<&'static str> {
        vec![s, "--gathers", "16", "--keep-top", "4", "--width", "4", "--height", "4", "-o", "D.npz"]
    };
    vec![
        case("db_scene_missing", t, &scene("nope.gltf"), nothing, &["nope.gltf", "no such file"]),
        case("db_scene_directory", t, &scene("d.gltf"), |fx| fx.mkdir("d.gltf"), &["d.gltf", "directory"]),
        case("db_scene_garbage", t, &scene("g.gltf"), |fx| fx.write("g.gltf", b"\x00\x01\x02"), &["g.gltf", "JSON"]),
        case("db_scene_obj", t, &scene("bunny.obj"), |fx| fx.copy(&["bunny.obj"]), &["bunny.obj", "camera"]),
        case("db_scene_without_lights", t, &scene("bunny_on_plane.gltf"), bunny, &["bunny_on_plane.gltf", "light"]),
        case(
            "db_scene_without_bin",
            t,
            &g16(&[]),
            |fx| fx.copy(&["cornell_box.gltf"]),
            &["cornell_box.bin", "no such file"],
        ),
        case(
            "db_scene_nan_vertex",
            t,
            &g16(&[]),
            |fx| {
                cornell(fx);
                fx.patch("cornell_box.bin", 12, &NAN_F32);
            },
            &["cornell_box", "NaN"],
        ),
        case(
            "db_scene_bad_light",
            t,
            &g16(&[]),
            |fx| {
                cornell(fx);
                fx.edit_json("cornell_box.gltf", |g| {
                    g["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = json!(-5.0)
                });
            },
            &["cornell_box.gltf", "intensity"],
        ),
        case("db_gathers_zero", t, &build(&["--gathers", "0", "--keep-top", "4"]), cornell, &["--gathers", "0"]),
        case(
            "db_gathers_not_power_of_four",
            t,
            &build(&["--gathers", "8", "--keep-top", "4"]),
            cornell,
            &["--gathers", "8"],
        ),
        case("db_gathers_odd", t, &build(&["--gathers", "17", "--keep-top", "4"]), cornell, &["--gathers", "17"]),
        case("db_gathers_huge", t, &build(&["--gathers", "4294967296", "--keep-top", "4"]), cornell, &["--gathers"]),
        case("db_gathers_missing", t, &build(&["--keep-top", "4"]), cornell, &["--gathers"]),
        case("db_keep_top_zero", t, &build(&["--gathers", "16", "--keep-top", "0"]), cornell, &["--keep-top"]),
        case("db_keep_energy_zero", t, &build(&["--gathers", "16", "--keep-energy", "0"]), cornell, &["--keep-energy"]),
        case(
            "db_keep_energy_above_one",
            t,
            &build(&["--gathers", "16", "--keep-energy", "1.5"]),
            cornell,
            &["--keep-energy", "1.5"],
        ),
        case(
            "db_keep_energy_nan",
            t,
            &build(&["--gathers", "16", "--keep-energy", "NaN"]),
            cornell,
            &["--keep-energy", "NaN"],
        ),
        case(
            "db_keep_both",
            t,
            &build(&["--gathers", "16", "--keep-top", "4", "--keep-energy", "0.9"]),
            cornell,
            &["--keep-top", "--keep-energy"],
        ),
        case("db_keep_neither", t, &build(&["--gathers", "16"]), cornell, &["--keep-top", "--keep-energy"]),
        case("db_bounces_zero", t, &g16(&["--bounces", "0"]), cornell, &["--bounces"]),
        case("db_pixel_samples_zero", t, &g16(&["--pixel-samples", "0"]), cornell, &["--pixel-samples"]),
        case(
            "db_pixel_samples_not_square",
            t,
            &g16(&["--pixel-samples", "3"]),
            cornell,
            &["--pixel-samples", "square"],
        ),
        case("db_transfer_samples_zero", t, &g16(&["--transfer-samples", "0"]), cornell, &["--transfer-samples"]),
        case(
            "db_gather_footprint_zero",
            t,
            &g16(&["--gather-footprint", "0"]),
            cornell,
            &["--gather-footprint", "1 ("],
        ),
        case(
            "db_gather_footprint_too_many",
            t,
            &g16(&["--gather-footprint", "65"]),
            cornell,
            &["--gather-footprint", "64"],
        ),
        case("db_gather_footprint_word", t, &g16(&["--gather-footprint", "many"]), cornell, &["--gather-footprint"]),
        case(
            "db_transfer_pick_unknown",
            t,
            &g16(&["--transfer-pick", "centre"]),
            cornell,
            &["--transfer-pick", "first", "random"],
        ),
        case(
            "db_footprint_region_unknown",
            t,
            &g16(&["--gather-footprint", "4", "--footprint-region", "disk"]),
            cornell,
            &["--footprint-region", "stratum", "seen"],
        ),
        case(
            "db_gather_strata_unknown",
            t,
            &g16(&["--gather-strata", "hilbert"]),
            cornell,
            &["--gather-strata", "scene-order", "connected"],
        ),
        case(
            "db_transfer_samples_above_pixel_samples",
            t,
            &g16(&["--transfer-samples", "9"]),
            cornell,
            &["--transfer-samples", "1..=4"],
        ),
        case(
            "db_width_zero",
            t,
            &["cornell_box.gltf", "--gathers", "16", "--keep-top", "4", "--width", "0", "--height", "4", "-o", "D.npz"],
            cornell,
            &["--width"],
        ),
        case(
            "db_size_huge",
            t,
            &[
                "cornell_box.gltf",
                "--gathers",
                "16",
                "--keep-top",
                "4",
                "--width",
                "1000000000",
                "--height",
                "1000000000",
                "-o",
                "D.npz",
            ],
            cornell,
            &["--width"],
        ),
        case("db_camera_out_of_range", t, &g16(&["--camera", "2"]), cornell, &["cornell_box.gltf", "camera 2"]),
        case(
            "db_output_stdout",
            t,
            &["cornell_box.gltf", "--gathers", "16", "--keep-top", "4", "-o", "-"],
            cornell,
            &["-o -", "archive"],
        ),
        case(
            "db_output_dir_missing",
            t,
            &["cornell_box.gltf", "--gathers", "16", "--keep-top", "4", "--width", "4", "-o", "nodir/D.npz"],
            cornell,
            &["nodir", "does not exist"],
        ),
        case(
            "db_output_is_scene",
            t,
            &["cornell_box.gltf", "--gathers", "16", "--keep-top", "4", "-o", "cornell_box.gltf"],
            cornell,
            &["would destroy the input"],
        ),
        case(
            "db_output_is_directory",
            t,
            &[
                "cornell_box.gltf",
                "--gathers",
                "16",
                "--keep-top",
                "4",
                "--width",
                "4",
                "--height",
                "4",
                "-o",
                "out.npz",
            ],
            |fx| {
                cornell(fx);
                fx.mkdir("out.npz");
            },
            &["out.npz", "directory"],
        ),
        case("db_gathers_word", t, &build(&["--gathers", "many", "--keep-top", "4"]), cornell, &["--gathers", "many"]),
    ]
}

// ---- shards (issue 13): raytrace-transport's selection flags and shard-merge -----------------

fn shard_merge() -> Vec<Case> {
    let t = "shard-merge";
    let rt = "raytrace-transport";
    let vertices = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut a = vec!["bunny_on_plane.gltf", "--rows", "vertices", "--basis", "sh:2", "--unshadowed"];
        a.extend_from_slice(extra);
        a
    };
    vec![
        case(
            "rt_shard_to_stdout",
            rt,
            &vertices(&["--shard", "0/2", "-o", "-", "--sidecar", "s.json"]),
            bunny,
            &["--shard", "not to `-o -`"],
        ),
        case(
            "rt_row_range_to_stdout",
            rt,
            &vertices(&["--row-range", "0..10", "-o", "-", "--sidecar", "s.json"]),
            bunny,
            &["--row-range", "not to `-o -`"],
        ),
        case("rt_shard_past_the_last", rt, &vertices(&["--shard", "2/2", "-o", "T.npy"]), bunny, &["--shard", "2/2"]),
        case("rt_shard_zero_count", rt, &vertices(&["--shard", "0/0", "-o", "T.npy"]), bunny, &["--shard", "0 shards"]),
        case("rt_shard_word", rt, &vertices(&["--shard", "half", "-o", "T.npy"]), bunny, &["--shard", "I/K"]),
        case(
            "rt_row_range_past_the_end",
            rt,
            &vertices(&["--row-range", "6000..7000", "-o", "T.npy"]),
            bunny,
            &["--row-range", "6064 vertices"],
        ),
        case(
            "rt_row_range_empty",
            rt,
            &vertices(&["--row-range", "5..5", "-o", "T.npy"]),
            bunny,
            &["--row-range", "empty"],
        ),
        case(
            "rt_shard_and_row_range",
            rt,
            &vertices(&["--shard", "0/2", "--row-range", "0..5", "-o", "T.npy"]),
            bunny,
            &["--shard", "--row-range"],
        ),
        case("sm_missing_shard", t, &["V0.npy", "-o", "o.npy"], shards, &["missing vertices 3032..6064 of 6064"]),
        case(
            "sm_missing_shard_stream",
            t,
            &["V1.npy", "-o", "-", "--sidecar", "o.json"],
            shards,
            &["missing vertices 0..3032"],
        ),
        case(
            "sm_duplicate_shard",
            t,
            &["V0.npy", "V1.npy", "again.npy", "-o", "o.npy"],
            |fx| {
                shards(fx);
                fx.copy_as("V1.npy", "again.npy");
                fx.copy_as("V1.npy.json", "again.npy.json");
            },
            &["v1.npy (vertices 3032..6064)", "again.npy", "duplicate"],
        ),
        case("sm_same_file_twice", t, &["V0.npy", "V0.npy", "V1.npy", "-o", "o.npy"], shards, &["v0.npy", "duplicate"]),
        case(
            "sm_overlap",
            t,
            &["V0.npy", "V1.npy", "-o", "o.npy"],
            |fx| {
                shards(fx);
                fx.edit_json("V1.npy.json", |v| v["shard"]["start"] = json!(3000));
            },
            &["v0.npy (vertices 0..3032)", "v1.npy (vertices 3000..6064)", "overlap in 3000..3032"],
        ),
        case(
            "sm_another_job",
            t,
            &["V0.npy", "S1.npy", "-o", "o.npy"],
            |fx| fx.copy(&["V0.npy", "V0.npy.json", "S1.npy", "S1.npy.json"]),
            &["s1.npy", "another job", "v0.npy"],
        ),
        case(
            "sm_truncated_shard",
            t,
            &["V0.npy", "V1.npy", "-o", "o.npy"],
            |fx| {
                shards(fx);
                fx.truncated("V1.npy", "V1.npy", 1000);
            },
            &["v1.npy", "truncated"],
        ),
        case(
            "sm_altered_shard",
            t,
            &["V0.npy", "V1.npy", "-o", "o.npy"],
            |fx| {
                shards(fx);
                fx.patch("V0.npy", 200, &[0x7f, 0x7f]);
            },
            &["v0.npy", "altered"],
        ),
        case(
            "sm_another_kind",
            t,
            &["V0.npy", "V1.npy", "-o", "o.npy"],
            |fx| {
                shards(fx);
                fx.edit_json("V1.npy.json", |v| v["kind"] = json!("image"));
            },
            &["v1.npy", "kind image", "kind transport"],
        ),
        case("sm_not_a_shard", t, &["V.npy", "-o", "o.npy"], vertex, &["v.npy", "not a shard"]),
        case(
            "sm_shard_without_sidecar",
            t,
            &["V0.npy", "V1.npy", "-o", "o.npy"],
            |fx| fx.copy(&["V0.npy", "V1.npy", "V1.npy.json"]),
            &["v0.npy.json", "no such file"],
        ),
        case("sm_shard_missing", t, &["nope.npy", "-o", "o.npy"], nothing, &["nope.npy", "no such file"]),
        case(
            "sm_range_outside_the_total",
            t,
            &["V0.npy", "V1.npy", "-o", "o.npy"],
            |fx| {
                shards(fx);
                fx.edit_json("V1.npy.json", |v| v["shard"]["end"] = json!(7000));
            },
            &["v1.npy.json", "3032..7000", "0..6064"],
        ),
        case("sm_output_is_a_shard", t, &["V0.npy", "V1.npy", "-o", "V0.npy"], shards, &["would destroy the input"]),
        case("sm_stream_without_sidecar", t, &["V0.npy", "V1.npy", "-o", "-"], shards, &["--sidecar"]),
        case("sm_no_shards", t, &["-o", "o.npy"], nothing, &["<SHARD>"]),
        case(
            "sm_output_directory_missing",
            t,
            &["V0.npy", "V1.npy", "-o", "no/o.npy"],
            shards,
            &["no/o.npy", "does not exist"],
        ),
    ]
}

// ---- relume-view (issue 15): everything is refused before the server listens -----------------

fn vertex_and_cornell(fx: &Fixture) {
    vertex(fx);
    cornell(fx);
}

fn broken_sidecar(fx: &Fixture) {
    dense(fx);
    fx.write("T.npy.json", "{ not json");
}

fn relume_view() -> Vec<Case> {
    let t = "relume-view";
    // --port 0: a case that were not refused would listen on a free port (and hang until the
    // runner's limit fails it), never on a fixed one another test uses.
    let with = |args: &[&'static str]| -> Vec<&'static str> {
        let mut a = args.to_vec();
        a.extend_from_slice(&["--port", "0"]);
        a
    };
    vec![
        case("view_missing_model", t, &with(&["nope.npy", "--env", "env.exr"]), dense, &["nope.npy"]),
        case("view_no_env", t, &with(&["T.npy"]), dense, &["--env"]),
        case("view_env_missing", t, &with(&["T.npy", "--env", "none.exr"]), dense, &["none.exr"]),
        case("view_env_not_a_map", t, &with(&["T.npy", "--env", "T.npy.json"]), dense, &["T.npy.json"]),
        case("view_port_word", t, &["T.npy", "--env", "env.exr", "--port", "http"], dense, &["--port", "http"]),
        case("view_port_too_large", t, &["T.npy", "--env", "env.exr", "--port", "70000"], dense, &["--port", "70000"]),
        case(
            "view_bind_not_an_address",
            t,
            &with(&["T.npy", "--env", "env.exr", "--bind", "localhost"]),
            dense,
            &["--bind"],
        ),
        case("view_dtit_with_env", t, &with(&["D.npz", "--env", "moving_lights.json"]), dtit, &["--env", "dtit"]),
        case(
            "view_pixels_with_scene",
            t,
            &with(&["T.npy", "--env", "env.exr", "--scene", "env.exr"]),
            dense,
            &["--scene", "pixel rows"],
        ),
        case(
            "view_width_mismatch",
            t,
            &with(&["T.npy", "--env", "env.exr", "--width", "17"]),
            dense,
            &["--width/--height", "16"],
        ),
        case("view_broken_sidecar", t, &with(&["T.npy", "--env", "env.exr"]), broken_sidecar, &["T.npy.json"]),
        case(
            "view_vertex_wrong_scene",
            t,
            &with(&["V.npy", "--env", "env.exr", "--scene", "cornell_box.gltf"]),
            vertex_and_cornell,
            &["cornell_box.gltf", "hash"],
        ),
        case(
            "relight_export_gltf_pixel_rows",
            "relight",
            &["T.npy", "--env", "env.exr", "--export-gltf", "T.gltf", "-o", "o.exr"],
            dense,
            &["--export-gltf", "pixel rows"],
        ),
        case(
            "relight_export_gltf_dtit",
            "relight",
            &["D.npz", "--export-gltf", "D.gltf", "-o", "o.exr"],
            dtit,
            &["--export-gltf", "dtit"],
        ),
        case("view_terms_flag", t, &with(&["W.npz", "--env", "env.exr", "--terms", "5"]), wavelet, &["--terms"]),
        case(
            "view_edge_samples_not_square",
            t,
            &with(&["D.npz", "--edge-samples", "8"]),
            dtit,
            &["--edge-samples", "square"],
        ),
        case(
            "view_edge_samples_too_many",
            t,
            &with(&["D.npz", "--edge-samples", "9999"]),
            dtit,
            &["--edge-samples", "9999"],
        ),
        case(
            "view_edge_samples_on_pixel_rows",
            t,
            &with(&["T.npy", "--env", "env.exr", "--edge-samples", "4"]),
            dense,
            &["--edge-samples", "DTIT"],
        ),
    ]
}
