//! The `main` wrapper as a process sees it: exit codes, one error message with its chain, a
//! closed downstream pipe that ends the run with 2 and one plain line, and SIGINT / SIGTERM that
//! remove the run's temporary files and exit 130 / 143. Each case runs this test binary again as
//! the child process (`RELUME_CLI_CHILD=<case>`), which calls the wrapper and exits with its
//! status.

use anyhow::Context;
use cli::{Status, Tool};
use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Command, Output, Stdio};

const TOOL: Tool = cli::tool!("exit-test");
const CHILD: &str = "RELUME_CLI_CHILD";

/// The child's side: runs one case through the wrapper and exits with the wrapper's status.
#[test]
fn child() {
    let Ok(case) = std::env::var(CHILD) else { return };
    let outcome = match case.as_str() {
        "ok" => Ok(Status::Success),
        "tolerance" => Ok(Status::OutOfTolerance("relative RMSE 0.2 above --max-rel-rmse 0.1".into())),
        "error" => Err(anyhow::anyhow!("T.npy: truncated: 3 of 8 rows")).context("reading the model"),
        "pipe" => (|| -> anyhow::Result<Status> {
            let mut stdout = std::io::stdout();
            for row in 0.. {
                writeln!(stdout, "row {row}").context("writing the rows")?;
            }
            unreachable!()
        })(),
        "signal" => {
            // A long write in progress, as a precompute streams its rows to a temporary.
            cli::signals::remove_temps_on_signal(TOOL.name).unwrap();
            let dir = std::path::PathBuf::from(std::env::var("RELUME_CLI_DIR").unwrap());
            let mut file = formats::atomic::AtomicFile::create(&dir.join("T.npy")).unwrap();
            file.write_all(b"rows").unwrap();
            file.flush().unwrap();
            println!("writing");
            std::io::stdout().flush().unwrap();
            std::thread::sleep(std::time::Duration::from_secs(60));
            unreachable!("the signal ends the process")
        }
        other => panic!("unknown case {other}"),
    };
    std::process::exit(TOOL.exit_status(outcome).into());
}

fn spawn(case: &str) -> std::process::Child {
    spawn_in(case, Path::new("."))
}

fn spawn_in(case: &str, dir: &Path) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["child", "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD, case)
        .env("RELUME_CLI_DIR", dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn run(case: &str) -> Output {
    spawn(case).wait_with_output().unwrap()
}

#[test]
fn success_is_0_and_silent() {
    let out = run("ok");
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
}

#[test]
fn out_of_tolerance_is_1_with_its_reason() {
    let out = run("tolerance");
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "exit-test: relative RMSE 0.2 above --max-rel-rmse 0.1\n");
}

#[test]
fn an_error_is_2_and_printed_once_with_its_chain() {
    let out = run("error");
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "exit-test: error: reading the model: T.npy: truncated: 3 of 8 rows\n"
    );
}

#[test]
fn a_closed_downstream_pipe_is_an_error_in_one_plain_line() {
    let mut child = spawn("pipe");
    // Read until the rows flow (after the test harness's own lines), then hang up, as `head` does.
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("row 10") {
        line.clear();
        assert!(stdout.read_line(&mut line).unwrap() > 0, "the child stopped writing");
    }
    drop(stdout);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(2), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        String::from_utf8_lossy(&out.stderr),
        "exit-test: error: the reader of the output stream went away before its end (broken pipe)\n"
    );
}

/// Sends `signal` (a name `kill -s` takes) to the child once it is writing; its exit code and
/// what is left in its directory.
fn interrupt(signal: &str) -> (Option<i32>, String, Vec<std::ffi::OsString>) {
    let dir = std::env::temp_dir().join(format!("relume-cli-signal-{signal}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut child = spawn_in("signal", &dir);
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    // (After the harness's own "test child ... ", on the same line.)
    while !line.ends_with("writing\n") {
        line.clear();
        assert!(stdout.read_line(&mut line).unwrap() > 0, "the child stopped before writing");
    }
    // The temporary exists while the child writes.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    let sent = Command::new("kill").args(["-s", signal, &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let left = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    std::fs::remove_dir_all(&dir).unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), left)
}

#[test]
fn sigint_and_sigterm_remove_the_temporaries_and_exit_130_and_143() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let (status, stderr, left) = interrupt(signal);
        assert_eq!(status, Some(code), "SIG{signal}: {stderr}");
        assert!(left.is_empty(), "SIG{signal} left {left:?}");
        assert!(
            stderr.ends_with(&format!("exit-test: interrupted by SIG{signal}; removed 1 unfinished file\n")),
            "{stderr}"
        );
    }
}
