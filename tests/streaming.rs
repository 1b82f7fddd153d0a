//! # Streaming through pipes (issue 11, class 3; the README's pipeline examples, class 9)
//!
//! `raytrace-transport … -o - --sidecar X | consumer - --sidecar X` must work for every consumer
//! of `-` even with a stale X from an earlier run in place, and give exactly the bytes of the
//! file-based run; a sidecar that is not the stream's (stale, another stream's, a file's) is
//! refused with exit 2 and nothing written; numpy loads the streamed bytes; the README's stream
//! examples run as written.

use relume_e2e::{asset, cmd, repo, run_ok, run_raw, scratch, tool};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

/// The producer's flags: a small transport of the default scene (fast, and pixel rows so that
/// relight needs no rasterisation).
fn transport_args() -> Vec<String> {
    let scene = asset("bunny/bunny_on_plane.gltf");
    [scene.to_str().unwrap(), "--rows", "pixels", "--basis", "cube:4", "--width", "16", "--height", "16"]
        .into_iter()
        .chain(["--pixel-samples", "1", "--threads", "2"])
        .map(String::from)
        .collect()
}

fn producer(dir: &Path, output: &[&str]) -> Command {
    let mut c = cmd("raytrace-transport");
    c.current_dir(dir).args(transport_args()).args(output);
    c
}

/// Runs `producer | consumer` with a real pipe; returns both outputs.
fn pipe(mut producer: Command, mut consumer: Command) -> (Output, Output) {
    let mut first = producer.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn the producer");
    let stream = first.stdout.take().unwrap();
    let second = consumer.stdin(Stdio::from(stream)).output().expect("run the consumer");
    (first.wait_with_output().unwrap(), second)
}

fn assert_ok(what: &str, out: &Output) {
    assert!(out.status.success(), "{what} failed ({}):\n{}", out.status, String::from_utf8_lossy(&out.stderr));
}

/// The `stream_id` field of a sidecar.
fn stream_id(sidecar: &Path) -> Option<String> {
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(sidecar).unwrap()).unwrap();
    json.get("stream_id").map(|v| v.as_str().expect("a string").to_string())
}

/// Files in `dir` (names) but `Y.json`, the sidecar the refusal tests' producer writes, to check
/// that a refused run left nothing.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "Y.json")
        .collect();
    v.sort();
    v
}

/// A consumer of `-`: its command for an input and a sidecar, and the files it writes whose
/// bytes must not depend on whether the input came through a pipe.
struct Consumer {
    tool: &'static str,
    args: fn(&Path, &str) -> Vec<String>,
    outputs: &'static [&'static str],
}

fn consumers() -> Vec<Consumer> {
    vec![
        Consumer {
            tool: "relight",
            args: |_, out| {
                let env = asset("envmaps/sunrise.exr").to_string_lossy().into_owned();
                vec!["--env".into(), env, "-o".into(), format!("{out}.exr")]
            },
            outputs: &[".exr"],
        },
        Consumer {
            tool: "wavelet-encode",
            args: |_, out| vec!["--keep-top".into(), "8".into(), "-o".into(), format!("{out}.npz")],
            outputs: &[".npz"],
        },
        Consumer {
            tool: "cluster",
            args: |_, out| vec!["--k".into(), "4".into(), "-o".into(), format!("{out}.npy")],
            outputs: &[".npy", ".centroids.npy"],
        },
        Consumer {
            tool: "pca-fit",
            args: |_, out| {
                vec!["--mode".into(), "pca".into(), "--rank".into(), "3".into(), "-o".into(), format!("{out}.npz")]
            },
            outputs: &[".npz"],
        },
    ]
}

fn consumer(dir: &Path, c: &Consumer, input: &str, sidecar: Option<&str>, out: &str) -> Command {
    let mut command = cmd(c.tool);
    command.current_dir(dir).arg(input);
    if let Some(s) = sidecar {
        command.args(["--sidecar", s]);
    }
    command.args((c.args)(dir, out));
    command
}

/// A sidecar at `name` left by an earlier, different run (another seed) that streamed.
fn stale_sidecar(dir: &Path, name: &str) -> String {
    let mut earlier = producer(dir, &["-o", "-", "--sidecar", name, "--seed", "7"]);
    run_ok(earlier.stdout(Stdio::null()));
    stream_id(&dir.join(name)).expect("a streamed sidecar has a stream id")
}

#[test]
fn every_consumer_reads_a_piped_transport_past_a_stale_sidecar_and_matches_the_file_run() {
    let dir = scratch("streaming/consumers");
    run_ok(&mut producer(&dir, &["-o", "T.npy"]));
    assert_eq!(stream_id(&dir.join("T.npy.json")), None, "a file output's sidecar has no stream id");
    for c in consumers() {
        let stale = stale_sidecar(&dir, "X.json");
        let (made, read) = pipe(
            producer(&dir, &["-o", "-", "--sidecar", "X.json"]),
            consumer(&dir, &c, "-", Some("X.json"), &format!("{}-piped", c.tool)),
        );
        assert_ok(&format!("{} reading the pipe", c.tool), &read);
        assert_ok("the producer", &made);
        let fresh = stream_id(&dir.join("X.json")).expect("the streamed sidecar has a stream id");
        assert_ne!(fresh, stale, "each run draws its own id");
        // The same transport from the file.
        run_ok(&mut consumer(&dir, &c, "T.npy", None, &format!("{}-file", c.tool)));
        for suffix in c.outputs {
            let piped = std::fs::read(dir.join(format!("{}-piped{suffix}", c.tool))).unwrap();
            let file = std::fs::read(dir.join(format!("{}-file{suffix}", c.tool))).unwrap();
            assert!(piped == file, "{}: the piped {suffix} differs from the file run's", c.tool);
        }
    }
}

#[test]
fn a_sidecar_that_is_not_the_streams_is_refused_by_every_consumer() {
    let dir = scratch("streaming/refused");
    run_ok(&mut producer(&dir, &["-o", "T.npy"]));
    let stale = stale_sidecar(&dir, "X.json");
    let transport = std::fs::read(dir.join("T.npy")).unwrap();
    for c in consumers() {
        let before = names(&dir);
        let out = format!("{}-refused", c.tool);
        // (what the stream is, the sidecar given, what the message must say)
        let cases: [(&str, &str, String); 3] = [
            (
                "another stream",
                "X.json",
                format!("X.json: mismatch: from another run (stream id {stale}, the stream on stdin has "),
            ),
            ("another stream", "T.npy.json", "T.npy.json: mismatch: from another run (it carries no stream id".into()),
            (
                "a file's bytes",
                "X.json",
                format!(
                    "the sidecar of a streamed run (stream id {stale}), but the stream on stdin carries no stream id"
                ),
            ),
        ];
        for (stream, sidecar, expected) in &cases {
            let result = if *stream == "another stream" {
                // The producer writes its own sidecar elsewhere: X.json and T.npy.json are not its.
                pipe(producer(&dir, &["-o", "-", "--sidecar", "Y.json"]), consumer(&dir, &c, "-", Some(sidecar), &out))
                    .1
            } else {
                let mut child = consumer(&dir, &c, "-", Some(sidecar), &out)
                    .stdin(Stdio::piped())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap();
                use std::io::Write;
                // The consumer may refuse before reading everything: a broken pipe is fine here.
                let _ = child.stdin.take().unwrap().write_all(&transport);
                child.wait_with_output().unwrap()
            };
            let stderr = String::from_utf8_lossy(&result.stderr);
            assert_eq!(result.status.code(), Some(2), "{}: {stream} with {sidecar}: {stderr}", c.tool);
            assert!(stderr.contains(expected.as_str()), "{}: {stream} with {sidecar}: {stderr}", c.tool);
            assert_eq!(names(&dir), before, "{}: a refused run leaves no file", c.tool);
        }
        // A file's bytes on stdin with the file's own sidecar: nothing shows they belong together.
        let mut child = consumer(&dir, &c, "-", Some("T.npy.json"), &out)
            .stdin(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write;
        let _ = child.stdin.take().unwrap().write_all(&transport);
        let result = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{}: {stderr}", c.tool);
        assert!(stderr.contains("give the .npy file's name instead of `-`"), "{}: {stderr}", c.tool);
    }
    // The stale sidecar is still the earlier run's: nothing rewrote it.
    assert_eq!(stream_id(&dir.join("X.json")), Some(stale));
}

#[test]
fn a_producer_that_fails_before_its_first_byte_is_reported_not_its_stale_sidecar() {
    let dir = scratch("streaming/failed-producer");
    stale_sidecar(&dir, "X.json");
    let mut failing = cmd("raytrace-transport");
    failing.current_dir(&dir).args(["missing.gltf", "--rows", "vertices", "--basis", "cube:4", "-o", "-"]);
    failing.args(["--sidecar", "X.json"]);
    let c = &consumers()[0];
    let (made, read) = pipe(failing, consumer(&dir, c, "-", Some("X.json"), "r"));
    assert_eq!(made.status.code(), Some(2));
    assert_eq!(read.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&read.stderr);
    assert!(stderr.contains("nothing arrived on stdin (did the command writing to the pipe fail?)"), "{stderr}");
    assert!(!dir.join("r.exr").exists());
}

/// Whether `python3 -c 'import numpy'` works here; prints why not.
fn numpy_available() -> bool {
    let ok = Command::new("python3").args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success());
    if !ok {
        println!("skipped: python3 with numpy is not available");
    }
    ok
}

#[test]
fn numpy_loads_the_streamed_bytes_and_the_data_are_the_files() {
    let dir = scratch("streaming/numpy");
    run_ok(&mut producer(&dir, &["-o", "T.npy"]));
    let streamed = run_ok(&mut producer(&dir, &["-o", "-", "--sidecar", "S.json"])).stdout;
    let file = std::fs::read(dir.join("T.npy")).unwrap();
    let id = stream_id(&dir.join("S.json")).unwrap();
    // One header of the same length (the id fits numpy's padding), the same data after it.
    assert_eq!(streamed.len(), file.len());
    let header_len = 10 + u16::from_le_bytes([file[8], file[9]]) as usize;
    assert_eq!(streamed[header_len..], file[header_len..]);
    let header = String::from_utf8_lossy(&streamed[10..header_len]).into_owned();
    assert!(header.contains(&format!("}} # relume-stream {id} ")), "{header:?}");
    std::fs::write(dir.join("streamed.npy"), &streamed).unwrap();
    if !numpy_available() {
        return;
    }
    let script = "import io, sys, numpy as np\n\
        data = sys.stdin.buffer.read()\n\
        a = np.load(io.BytesIO(data))\n\
        f = io.BytesIO(data); np.lib.format.read_magic(f)\n\
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)\n\
        assert (shape, fortran, dtype) == (a.shape, False, np.dtype('<f4')), (shape, fortran, dtype)\n\
        assert np.array_equal(a, np.load(sys.argv[1])), 'data differ'\n\
        assert np.array_equal(a, np.load(sys.argv[2], mmap_mode='r')), 'memory-mapped data differ'\n\
        print(a.shape, a.dtype)";
    let mut python = Command::new("python3");
    python.current_dir(&dir).args(["-c", script, "T.npy", "streamed.npy"]);
    let mut child = python.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    use std::io::Write;
    child.stdin.take().unwrap().write_all(&streamed).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_ok("numpy", &out);
    let ours = formats::npy::MatrixReader::open(&dir.join("T.npy")).unwrap();
    let expected = format!("({}, {}) float32", ours.rows(), ours.cols());
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim(), expected);
}

/// The commands of the README's `# stages stream` examples, continuation lines joined.
fn readme_stream_examples() -> (String, Vec<String>) {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let block = readme.split("## A pipeline in shell").nth(1).expect("the README's pipeline section");
    let block = block.split("```sh").nth(1).unwrap().split("```").next().unwrap();
    let scene = block.lines().find_map(|l| l.strip_prefix("S=")).expect("the README sets S=").to_string();
    let examples = block.split("# stages stream").nth(1).expect("the README's stream examples");
    let mut commands = Vec::new();
    let mut current = String::new();
    for line in examples.lines().skip(1) {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        match line.strip_suffix('\\') {
            Some(head) => current.push_str(head),
            None => {
                current.push_str(line);
                commands.push(std::mem::take(&mut current));
            }
        }
    }
    (scene, commands)
}

/// Runs `command` with bash (`set -euo pipefail`) in `dir`, the built tools first on PATH and
/// `S` set as the README sets it.
fn run_shell(dir: &Path, scene: &str, command: &str) -> Output {
    let bin_dir: PathBuf = tool("relight").parent().unwrap().to_path_buf();
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    run_raw(
        Command::new("bash")
            .current_dir(dir)
            .env("PATH", path)
            .env("S", scene)
            .args(["-c", &format!("set -euo pipefail; {command}")]),
    )
}

#[test]
fn the_readmes_stream_examples_run_as_written() {
    let (scene, commands) = readme_stream_examples();
    assert!(commands.len() >= 2 && commands.iter().all(|c| c.contains(" -o - ")), "{commands:#?}");
    let into_relight =
        commands.iter().find(|c| c.contains("| relight - ")).expect("a README example streams into relight");
    let dir = scratch("streaming/readme");
    std::os::unix::fs::symlink(repo().join("assets"), dir.join("assets")).unwrap();

    // With a stale sidecar of an earlier, different run where the example writes its own.
    let (produce, consume) = into_relight.split_once(" | ").unwrap();
    let sidecar = produce.split("--sidecar ").nth(1).unwrap().split_whitespace().next().unwrap();
    stale_sidecar(&dir, sidecar);
    assert_ok(into_relight, &run_shell(&dir, &scene, into_relight));

    // The same two commands through a file give the same image.
    let to_file = produce.replace(&format!("-o - --sidecar {sidecar}"), "-o F.npy");
    let from_file =
        consume.replace(&format!("relight - --sidecar {sidecar}"), "relight F.npy").replace("streamed.exr", "file.exr");
    assert!(to_file != produce && from_file != consume, "{to_file} / {from_file}");
    for command in [&to_file, &from_file] {
        assert_ok(command, &run_shell(&dir, &scene, command));
    }
    let streamed = std::fs::read(dir.join("streamed.exr")).expect("the README example writes streamed.exr");
    assert!(streamed == std::fs::read(dir.join("file.exr")).unwrap(), "the streamed image differs from the file run's");

    for command in commands.iter().filter(|c| c.contains("python3")) {
        if !numpy_available() {
            continue;
        }
        let out = run_shell(&dir, &scene, command);
        assert_ok(command, &out);
        let shape = String::from_utf8_lossy(&out.stdout);
        assert!(shape.trim().starts_with('(') && shape.contains(','), "{command} printed {shape:?}");
    }
}
