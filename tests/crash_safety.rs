//! Interrupted runs, broken pipes and failed runs leave nothing behind (issue 11, classes 3–5):
//! - SIGINT and SIGTERM remove the run's temporaries and exit 130 / 143, with no output;
//! - `kill -9` leaves its temporary, which the next run of any tool in that directory removes
//!   (and only it: a live process's temporary and look-alike names stay);
//! - a pipe killed on either side: the consumer of a truncated stream exits 2, the producer
//!   whose reader went away exits 2 with one plain line, and neither leaves output or temporary;
//! - a run whose last output cannot be written leaves none of the others (all-or-nothing).
//!
//! The long runs are sized to last seconds on one thread and are always interrupted: each test
//! waits for an event it can see (the temporary appearing, the sidecar of a stream, the first
//! bytes of the stream, the handlers installed) before it acts, never for a fixed time.

use relume_e2e::*;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Generous: the test machine is shared, and a wait ends as soon as its event is seen.
const PATIENCE: Duration = Duration::from_secs(120);

fn bunny() -> PathBuf {
    asset("bunny/bunny_on_plane.gltf")
}

/// A transport precompute of several seconds on one thread (64×64 pixels, cube:8, 16 rays per
/// texel: 6.3 MB), streamed by rows into `out`.
fn long_transport(out: &Path) -> Command {
    let mut c = cmd("raytrace-transport");
    c.args(["--threads", "1", "--rows", "pixels", "--basis", "cube:8", "--width", "64", "--texel-samples", "16"])
        .arg(bunny())
        .arg("-o")
        .arg(out);
    c
}

/// Sorted names in `dir`.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// The names in `dir` that are relume temporaries (`.NAME.tmp.<pid>.<n>`).
fn temps(dir: &Path) -> Vec<String> {
    entries(dir).into_iter().filter(|n| formats::atomic::temp_owner(n).is_some()).collect()
}

/// Polls `done` until it holds; panics naming `what` after [`PATIENCE`], or when `child` exits
/// first.
fn wait_for(what: &str, child: &mut Child, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the process exited ({status}) before {what}");
        }
        assert!(start.elapsed() < PATIENCE, "waited {PATIENCE:?} for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// `kill -s SIGNAL pid` (the tests need no unsafe code and no libc binding).
fn send(signal: &str, child: &Child) {
    let sent = Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().unwrap();
    assert!(sent.success(), "kill -s {signal} failed");
}

/// Whether process `pid` has handlers for SIGINT (2) and SIGTERM (15): the `SigCgt` mask of
/// `/proc/<pid>/status`, bit n − 1 for signal n.
fn catches_int_and_term(pid: u32) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else { return false };
    let Some(mask) = status.lines().find_map(|l| l.strip_prefix("SigCgt:")) else { return false };
    let mask = u64::from_str_radix(mask.trim(), 16).unwrap();
    mask & (1 << 1) != 0 && mask & (1 << 14) != 0
}

/// Stderr of a finished child, as text.
fn stderr_of(child: Child) -> (Option<i32>, String) {
    let out = child.wait_with_output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn sigint_and_sigterm_remove_the_transport_temporary_and_leave_no_output() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir = scratch(&format!("crash_safety/transport_sig{signal}"));
        let mut child = long_transport(&dir.join("T.npy")).stderr(Stdio::piped()).spawn().unwrap();
        // The header is written at once: the temporary exists while the rows are computed.
        wait_for("the temporary of T.npy", &mut child, || !temps(&dir).is_empty());
        send(signal, &child);
        let (status, stderr) = stderr_of(child);
        assert_eq!(status, Some(code), "SIG{signal}: {stderr}");
        assert!(stderr.contains(&format!("interrupted by SIG{signal}; removed 1 unfinished file")), "{stderr}");
        assert_eq!(entries(&dir), Vec::<String>::new(), "SIG{signal} left files");
    }
}

#[test]
fn sigint_and_sigterm_end_a_render_with_no_output() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir = scratch(&format!("crash_safety/render_sig{signal}"));
        // Seconds of path tracing on one thread, its outputs written only at the end.
        let mut child = cmd("mc-render")
            .args(["--threads", "1", "--width", "64", "--spp", "1024", "--env"])
            .arg(asset("envmaps/courtyard.exr"))
            .arg(bunny())
            .arg("-o")
            .arg(dir.join("mc.exr"))
            .arg("--png")
            .arg(dir.join("mc.png"))
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pid = child.id();
        wait_for("the signal handlers", &mut child, || catches_int_and_term(pid));
        send(signal, &child);
        let (status, stderr) = stderr_of(child);
        assert_eq!(status, Some(code), "SIG{signal}: {stderr}");
        assert!(stderr.contains(&format!("mc-render: interrupted by SIG{signal}")), "{stderr}");
        assert_eq!(entries(&dir), Vec::<String>::new(), "SIG{signal} left files");
    }
}

#[test]
fn kill_9_leaves_a_temporary_that_the_next_run_in_that_directory_removes() {
    let dir = scratch("crash_safety/kill9");
    // Beside it: a temporary of a live process (this test) and names that only look alike.
    let live = format!(".L.npy.tmp.{}.0", std::process::id());
    let look_alike = [".T.npy.tmp.notes".to_string(), "T.npy.tmp.1.0".to_string()];
    for name in look_alike.iter().chain([&live]) {
        std::fs::write(dir.join(name), b"keep").unwrap();
    }
    let mut child = long_transport(&dir.join("T.npy")).spawn().unwrap();
    let pid = child.id();
    let stale = format!(".T.npy.tmp.{pid}.");
    wait_for("the temporary of T.npy", &mut child, || entries(&dir).iter().any(|n| n.starts_with(&stale)));
    send("KILL", &child);
    assert_eq!(child.wait().unwrap().code(), None, "killed by the signal");
    let left = temps(&dir);
    assert!(left.iter().any(|n| n.starts_with(&stale)), "kill -9 cannot clean up, yet nothing is left: {left:?}");
    assert!(!dir.join("T.npy").exists());

    // Another tool writing into the directory removes the dead process's temporary, only it.
    run_ok(
        cmd("wavelet-encode")
            .arg("--env")
            .arg(asset("envmaps/courtyard.exr"))
            .args(["--basis", "cube:4", "-o"])
            .arg(dir.join("L.npy")),
    );
    let mut expected: Vec<String> = look_alike.to_vec();
    expected.extend([live, "L.npy".to_string(), "L.npy.json".to_string()]);
    expected.sort();
    assert_eq!(entries(&dir), expected);
}

/// Copies a producer's stream into a consumer's stdin until `bytes` have passed, then kills the
/// producer (`kill -9`, mid-stream) and passes on what it had already written: the consumer
/// sees exactly the truncated stream a pipe would give it.
fn relay_then_kill_producer(producer: &mut Child, consumer: &mut Child, bytes: usize) {
    let mut from = producer.stdout.take().unwrap();
    let mut to = consumer.stdin.take().unwrap();
    let mut buf = vec![0u8; 1 << 16];
    let mut passed = 0;
    while passed < bytes {
        let n = from.read(&mut buf).unwrap();
        assert!(n > 0, "the producer ended its stream after {passed} bytes");
        if let Err(e) = to.write_all(&buf[..n]) {
            let _ = producer.kill();
            panic!("the consumer stopped reading after {passed} bytes ({e}): {:?}", consumer.try_wait());
        }
        passed += n;
    }
    send("KILL", producer);
    producer.wait().unwrap();
    let mut rest = Vec::new();
    from.read_to_end(&mut rest).unwrap();
    to.write_all(&rest).unwrap();
    // Dropping `to` closes the consumer's stdin: the stream ends there.
}

#[test]
fn a_producer_killed_mid_stream_fails_its_consumer_with_no_output() {
    let consumers: [(&str, &[&str], &str); 2] = [
        ("wavelet-encode", &["-", "--keep-top", "4"], "T.npz"),
        ("relight", &["-", "--sidecar", "X.json", "--env", "env.exr"], "image.exr"),
    ];
    for (consumer_name, args, output) in consumers {
        let dir = scratch(&format!("crash_safety/producer_killed_{consumer_name}"));
        std::fs::copy(asset("envmaps/courtyard.exr"), dir.join("env.exr")).unwrap();
        let mut producer = long_transport(Path::new("-"))
            .arg("--sidecar")
            .arg(dir.join("X.json"))
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        // A consumer started before the producer has written the sidecar would not find it (the
        // stream has no bytes yet); here the test decides when the stream's bytes arrive.
        let sidecar = dir.join("X.json");
        wait_for("the stream's sidecar", &mut producer, || sidecar.exists());
        let mut consumer = cmd(consumer_name)
            .current_dir(&dir)
            .args(args)
            .arg("-o")
            .arg(output)
            .stdin(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Two of the stream's six megabytes: the header and the first rows.
        relay_then_kill_producer(&mut producer, &mut consumer, 2 << 20);
        let (status, stderr) = stderr_of(consumer);
        assert_eq!(status, Some(2), "{consumer_name}: {stderr}");
        assert!(stderr.contains("truncated"), "{consumer_name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{consumer_name}: {stderr}");
        // The stream's sidecar (written before its first byte) and the map; nothing else.
        assert_eq!(entries(&dir), ["X.json", "env.exr"], "{consumer_name} left files");
    }
}

#[test]
fn a_producer_whose_consumer_is_killed_exits_2_in_one_line_with_no_temporary() {
    let dir = scratch("crash_safety/consumer_killed");
    let sidecar = dir.join("X.json");
    let mut producer = long_transport(Path::new("-"))
        .current_dir(&dir)
        .arg("--sidecar")
        .arg(&sidecar)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut consumer = cmd("wavelet-encode")
        .current_dir(&dir)
        .args(["-", "--keep-top", "4", "-o", "T.npz"])
        .stdin(Stdio::from(producer.stdout.take().unwrap()))
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // The sidecar comes just before the stream's first byte; the rows take seconds more.
    wait_for("the stream's sidecar", &mut producer, || sidecar.exists());
    send("KILL", &consumer);
    consumer.wait().unwrap();
    let (status, stderr) = stderr_of(producer);
    assert_eq!(status, Some(2), "{stderr}");
    assert_eq!(
        stderr, "raytrace-transport: error: the reader of the output stream went away before its end (broken pipe)\n",
        "one plain line"
    );
    assert_eq!(entries(&dir), ["X.json"], "no temporary, no output");
}

/// `parent/x` where `parent` is a file: no file can be created there.
fn under_a_file(dir: &Path, name: &str) -> PathBuf {
    let parent = dir.join("a-file");
    std::fs::write(&parent, b"not a directory").unwrap();
    parent.join(name)
}

/// Runs `c` and checks it fails (2, naming `culprit`) leaving exactly `expected` in `dir`.
fn fails_leaving(c: &mut Command, culprit: &str, dir: &Path, expected: &[&str]) {
    let out = run_raw(c);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{c:?}: {stderr}");
    assert!(stderr.contains(culprit), "{c:?}: expected «{culprit}» in {stderr}");
    let mut expected: Vec<String> = expected.iter().map(|s| s.to_string()).collect();
    expected.sort();
    assert_eq!(entries(dir), expected, "{c:?} left outputs");
}

#[test]
fn relight_writes_nothing_when_its_png_or_timings_cannot_be_written() {
    let golden = repo().join("tests/golden");
    for flag in ["--png", "--timings"] {
        let dir = scratch(&format!("crash_safety/relight{flag}"));
        std::fs::copy(golden.join("transport_cube4_pixels.npy"), dir.join("T.npy")).unwrap();
        std::fs::copy(golden.join("transport_cube4_pixels.npy.json"), dir.join("T.npy.json")).unwrap();
        std::fs::copy(asset("envmaps/courtyard.exr"), dir.join("env.exr")).unwrap();
        let blocked = under_a_file(&dir, "side.file");
        fails_leaving(
            cmd("relight").current_dir(&dir).args(["T.npy", "--env", "env.exr", "-o", "image.exr", flag]).arg(&blocked),
            "side.file",
            &dir,
            &["T.npy", "T.npy.json", "a-file", "env.exr"],
        );
    }
}

#[test]
fn raytrace_transport_writes_no_matrix_when_its_sidecar_cannot_be_written() {
    let dir = scratch("crash_safety/transport_sidecar");
    // The sidecar's name is taken by a directory.
    std::fs::create_dir(dir.join("T.npy.json")).unwrap();
    fails_leaving(
        cmd("raytrace-transport")
            .current_dir(&dir)
            .args(["--rows", "pixels", "--basis", "cube:4", "--width", "8"])
            .arg(bunny())
            .args(["-o", "T.npy"]),
        "T.npy.json",
        &dir,
        &["T.npy.json"],
    );
    assert!(dir.join("T.npy.json").is_dir());
}

#[test]
fn cluster_writes_no_centroids_or_report_when_the_labels_cannot_be_written() {
    let dir = scratch("crash_safety/cluster_labels");
    let golden = repo().join("tests/golden");
    std::fs::copy(golden.join("transport_cube4_pixels.npy"), dir.join("T.npy")).unwrap();
    std::fs::copy(golden.join("transport_cube4_pixels.npy.json"), dir.join("T.npy.json")).unwrap();
    // The labels' name is taken by a directory; centroids, report and sidecars come before them.
    std::fs::create_dir(dir.join("labels.npy")).unwrap();
    fails_leaving(
        cmd("cluster").current_dir(&dir).args(["T.npy", "--k", "2", "-o", "labels.npy"]),
        "labels.npy",
        &dir,
        &["T.npy", "T.npy.json", "labels.npy"],
    );
}
