//! Every example a user is shown is run (issue 11, class 9): the "Examples" section at the end
//! of each tool's `--help`, in the order the tools feed one another, and the shell pipeline of
//! the README, line for line. An example that stops working (a renamed flag, a stream that
//! fails, numpy that cannot read a pipe) fails here instead of in a user's first session.
//!
//! The examples are run by `bash -eu -o pipefail` in a scratch directory whose `assets` is the
//! repository's, with the tools of `RELUME_BIN_DIR` first on `PATH`. The README's two first
//! commands (`make demo`, `make test`) are the entry points of the suite itself and are not run
//! here (tests/make_rebuild.rs runs the demo's graph with small knobs); its `cargo build
//! --release` line becomes the `PATH` of the built tools. Python in the README's stream
//! example is an optional consumer: without numpy, the test says so and lets `cat` read the
//! stream instead (the producer's exit status still counts, through `pipefail`).

use relume_e2e::*;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The tools in the order their examples feed one another (relight reads raytrace-transport's
/// T.npy, img-compare relight's and mc-render's images, pca-fit cluster's labels, shard-merge
/// raytrace-transport's and wavelet-encode's shards).
const ORDER: [&str; 9] = [
    "raytrace-transport",
    "relight",
    "mc-render",
    "img-compare",
    "wavelet-encode",
    "cluster",
    "pca-fit",
    "dtit-build",
    "shard-merge",
];

/// The tools whose examples are not run: relume-view's start a server that runs until stopped.
const NOT_RUN: [&str; 1] = ["relume-view"];

fn bin_dir() -> PathBuf {
    tool("relight").parent().unwrap().to_path_buf()
}

/// A scratch directory that sees the repository's assets at `assets/`.
fn workdir(name: &str) -> PathBuf {
    let dir = scratch(name);
    std::os::unix::fs::symlink(repo().join("assets"), dir.join("assets")).unwrap();
    dir
}

fn bash(dir: &Path, script: &str) -> Command {
    let path = format!("{}:{}", bin_dir().display(), std::env::var("PATH").unwrap_or_default());
    let mut c = Command::new("bash");
    c.args(["-eu", "-o", "pipefail", "-c", script]).current_dir(dir).env("PATH", path);
    c
}

/// Shell lines with their `\` continuations joined, comments and blank lines dropped.
fn commands(block: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut current = String::new();
    for line in block.lines() {
        let line = line.trim();
        if current.is_empty() && (line.is_empty() || line.starts_with('#')) {
            continue;
        }
        match line.strip_suffix('\\') {
            Some(head) => {
                current.push_str(head.trim_end());
                current.push(' ');
            }
            None => {
                current.push_str(line);
                out.push(std::mem::take(&mut current));
            }
        }
    }
    assert!(current.is_empty(), "a continuation line ends the block: {current}");
    out
}

/// The commands of the "Examples" section of `tool --help`.
fn help_examples(tool_name: &str) -> Vec<String> {
    let out = run_ok(Command::new(tool(tool_name)).arg("--help").env("COLUMNS", "100"));
    let help = String::from_utf8(out.stdout).unwrap();
    let start = help.lines().position(|l| l.starts_with("Examples")).unwrap_or_else(|| {
        panic!("{tool_name} --help has no Examples section:\n{help}");
    });
    commands(&help.lines().skip(start + 1).collect::<Vec<_>>().join("\n"))
}

#[test]
fn the_parser_joins_continuations_and_drops_comments() {
    let block = "  # a comment\n  tool a \\\n      --b c\n\n  other -o x\n";
    assert_eq!(commands(block), vec!["tool a --b c".to_string(), "other -o x".to_string()]);
}

#[test]
fn every_example_in_every_tools_help_runs() {
    let mut listed: Vec<String> = ORDER.iter().chain(&NOT_RUN).map(|s| s.to_string()).collect();
    listed.sort();
    assert_eq!(listed, tools(), "every tool is in ORDER (its examples run) or in NOT_RUN");
    let dir = workdir("examples_help");
    let mut ran = 0;
    for tool_name in ORDER {
        let examples = help_examples(tool_name);
        assert!(!examples.is_empty(), "{tool_name} --help shows no example");
        for example in examples {
            // An example runs relume's tools and nothing else, so it is one a user can copy.
            let stages: Vec<&str> = example.split('|').map(|s| s.split_whitespace().next().unwrap_or("")).collect();
            assert!(
                stages.iter().all(|s| ORDER.contains(s)),
                "{tool_name} example runs a non-relume command: {example}"
            );
            let out = run_raw(&mut bash(&dir, &example));
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "{tool_name} --help example failed ({}):\n  {example}\n{stderr}", out.status);
            assert!(!stderr.contains("panicked"), "{example}:\n{stderr}");
            // Each `-o FILE` the example names was written (a sequence of frames: its first).
            let words: Vec<&str> = example.split_whitespace().collect();
            for pair in words.windows(2).filter(|w| w[0] == "-o" && w[1] != "-") {
                let (stem, ext) = pair[1].rsplit_once('.').unwrap_or((pair[1], ""));
                let first_frame = format!("{stem}.000.{ext}");
                assert!(
                    dir.join(pair[1]).is_file() || dir.join(&first_frame).is_file(),
                    "{example}: wrote no {}",
                    pair[1]
                );
            }
            ran += 1;
        }
    }
    eprintln!("ran {ran} --help examples");
}

/// The body of the README's fenced block that follows the heading `heading`.
fn readme_block(heading: &str) -> String {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let after = readme.split_once(heading).unwrap_or_else(|| panic!("README has no {heading:?}")).1;
    let body = after.split_once("```sh\n").expect("a ```sh block after the heading").1;
    body.split_once("```").expect("the block is closed").0.to_string()
}

fn numpy_available() -> bool {
    Command::new("python3").args(["-c", "import numpy"]).output().is_ok_and(|o| o.status.success())
}

#[test]
fn the_readme_pipeline_runs_as_written() {
    let dir = workdir("examples_readme");
    let mut script = String::new();
    let mut built = false;
    for command in commands(&readme_block("## A pipeline in shell")) {
        let command = if command.starts_with("cargo build") {
            // The tools are built already; this is where the README puts them on PATH.
            assert!(command.contains("export PATH=$PWD/target/release:$PATH"), "{command}");
            built = true;
            continue;
        } else if command.contains("python3") && !numpy_available() {
            eprintln!("python3 with numpy not found: the README's stream goes to `cat` instead of numpy");
            let (producer, _) = command.split_once("| python3").expect("python reads the stream from a pipe");
            format!("{producer} | cat > /dev/null")
        } else {
            command
        };
        script.push_str(&command);
        script.push('\n');
    }
    assert!(built, "the README's pipeline no longer starts by building the tools");
    let out = run_raw(&mut bash(&dir, &script));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the README pipeline failed ({}):\n{script}\n{stdout}\n{stderr}", out.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
    for written in ["T.npy", "T.npy.json", "relit.exr", "relit.png", "timings.json", "ref.exr", "T.json"] {
        assert!(dir.join(written).is_file(), "the README pipeline wrote no {written}");
    }
    if numpy_available() {
        // numpy read the streamed vertex rows: one row per vertex, 6·16² columns.
        assert!(stdout.lines().any(|l| l.trim_end().ends_with(", 1536)")), "numpy printed no shape:\n{stdout}");
    }
}
