//! The `main` wrapper as a process sees it: exit codes, one error message with its chain, and
//! a closed downstream pipe that ends the run with 0 and no message. Each case runs this test
//! binary again as the child process (`RELUME_CLI_CHILD=<case>`), which calls the wrapper and
//! exits with its status.

use anyhow::Context;
use cli::{Status, Tool};
use std::io::{BufRead, BufReader, Write};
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
        other => panic!("unknown case {other}"),
    };
    std::process::exit(TOOL.exit_status(outcome).into());
}

fn spawn(case: &str) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .args(["child", "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD, case)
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
fn a_closed_downstream_pipe_is_not_an_error() {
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
    assert_eq!(out.status.code(), Some(0), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "", "no message for a closed pipe");
}
