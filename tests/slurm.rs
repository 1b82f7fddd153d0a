//! A sharded precompute on a real Slurm (issue 13): `tests/slurm/cluster.sh` starts a
//! single-node cluster on localhost (munged, slurmctld, slurmd on a slurm.conf of its own),
//! submits a raytrace-transport job through `pipelines/slurm/submit.sh` (a job array and the
//! merge after it), kills one shard's tool mid-run, waits for its task to requeue itself and
//! succeed, follows `pipelines/slurm/progress.sh` to the merge, and compares the merged file
//! with the unsharded run of the same job file. The script stops every daemon it started, also
//! when it fails or times out (its trap; the timeout here sends SIGTERM first).
//!
//! Without root, or without slurm-wlm and munge and no apt-get to install them, the script
//! exits 77 with one line saying why and the test is skipped (it prints that line).
//!
//! This side checks on its own what the script reports: the log names the array, the kill, the
//! requeue, the merge and identical bytes, and the two files it names are compared here too.

use relume_e2e::*;
use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Instant;

/// The script's own waits add up to less; this is the backstop (then SIGTERM, which the script traps to stop its daemons; SIGKILL 40 s later).
const LIMIT_SECONDS: u64 = 300;

#[test]
fn a_killed_shard_is_requeued_and_the_merge_equals_the_unsharded_run() {
    let bin = tool("raytrace-transport").parent().unwrap().to_path_buf();
    let work = scratch("slurm");
    let started = Instant::now();
    let mut child = Command::new("timeout")
        .args(["--kill-after=40", &LIMIT_SECONDS.to_string()])
        .arg(repo().join("tests/slurm/cluster.sh"))
        .arg("test")
        .arg(&bin)
        .arg(work.join("run"))
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("cannot run tests/slurm/cluster.sh (needs bash and coreutils' timeout)");
    let mut log = String::new();
    child.stdout.take().unwrap().read_to_string(&mut log).unwrap();
    let status = child.wait().unwrap();
    std::fs::write(work.join("log.txt"), &log).unwrap();
    let seconds = started.elapsed().as_secs_f64();

    if status.code() == Some(77) {
        let reason = log.lines().find(|l| l.starts_with("SKIP:")).unwrap_or("SKIP: (no reason given)");
        println!("slurm test skipped: {}", reason.trim_start_matches("SKIP:").trim());
        return;
    }
    println!("{log}");
    println!("(cluster.sh: {status}, {seconds:.1} s)");
    assert!(status.success(), "tests/slurm/cluster.sh failed ({status}) after {seconds:.1} s:\n{log}");

    for expected in [
        "array submitted: job ",
        "killed task ",
        "requeued: ",
        "healed: ",
        "Restarts=1",
        "merge: ",
        "identical bytes: ",
    ] {
        assert!(log.contains(expected), "the log lacks '{expected}':\n{log}");
    }
    assert!(log.contains("daemons stopped"), "the script did not stop its daemons:\n{log}");

    // The files the script compared, compared again here.
    let result = std::fs::read_to_string(work.join("run/result")).expect("cluster.sh wrote no result file");
    let field = |key: &str| -> PathBuf {
        let line = result
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("no {key} in {result}"));
        PathBuf::from(line)
    };
    let (merged, whole) = (std::fs::read(field("merged")).unwrap(), std::fs::read(field("whole")).unwrap());
    assert!(whole.len() > 1 << 20, "the unsharded transport is only {} bytes", whole.len());
    assert!(merged == whole, "merged ({} bytes) and unsharded ({} bytes) differ", merged.len(), whole.len());

    // Every daemon the script started has stopped (it lists them; a pid reused since by another
    // program does not count).
    let daemons = std::fs::read_to_string(work.join("run/daemons")).expect("cluster.sh listed no daemons");
    assert_eq!(daemons.lines().count(), 3, "munged, slurmctld and slurmd expected:\n{daemons}");
    for line in daemons.lines() {
        let (name, pid) = line.split_once(' ').unwrap();
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        assert!(!String::from_utf8_lossy(&cmdline).contains(name), "{name} (pid {pid}) still runs after the test");
    }
}
