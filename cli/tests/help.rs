//! Every tool's `--help`, rendered and compared with `tests/help/<tool>.txt`, so that a flag
//! cannot appear, vanish or change its meaning unnoticed; and the common flags read the same
//! on every tool. After a deliberate change: `RELUME_BLESS=1 cargo test -p relume-cli --test help`.
//!
//! The binaries come from `RELUME_BIN_DIR` (as in the end-to-end tests), else from the target
//! directory of this test (`cargo test --workspace` builds them there).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Every crate under `tools/`, named as its binary: a new tool gets a snapshot without being
/// listed anywhere.
fn tools() -> Vec<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("tools");
    let mut names: Vec<String> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert!(names.len() >= 10, "the tools under {}: {names:?}", root.display());
    names
}

/// The help lines of the flags that `cli::CommonArgs` gives every tool.
const COMMON: [&str; 3] = ["--seed <N>", "--threads <N>", "--quiet"];

fn bin_dir() -> PathBuf {
    match std::env::var_os("RELUME_BIN_DIR") {
        Some(dir) => PathBuf::from(dir),
        // target/<profile>/deps/help-<hash> → target/<profile>
        None => std::env::current_exe().unwrap().parent().and_then(Path::parent).unwrap().to_path_buf(),
    }
}

fn help(tool: &str) -> String {
    let path = bin_dir().join(tool);
    assert!(path.exists(), "{} not built: run `cargo build --profile ci --bins` first", path.display());
    // A fixed width: clap wraps the help to the terminal (of stdout, stderr or stdin), and reads
    // COLUMNS when there is none.
    let out = Command::new(&path).arg("--help").env("COLUMNS", "100").stdin(Stdio::null()).output().unwrap();
    assert!(out.status.success(), "{tool} --help: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn help_of_every_tool_matches_its_snapshot() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/help");
    let bless = std::env::var_os("RELUME_BLESS").is_some();
    let mut drifted = Vec::new();
    for tool in tools() {
        let tool = tool.as_str();
        let text = help(tool);
        let snapshot = dir.join(format!("{tool}.txt"));
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&snapshot, &text).unwrap();
        } else if std::fs::read_to_string(&snapshot).ok().as_deref() != Some(text.as_str()) {
            drifted.push(format!("{tool}: --help differs from {}:\n{text}", snapshot.display()));
        }
    }
    assert!(drifted.is_empty(), "{}\n(after a deliberate change: RELUME_BLESS=1)", drifted.join("\n"));
}

#[test]
fn every_tool_has_the_common_flags_with_one_meaning() {
    let threads_help = "Worker threads; 0 = all cores";
    for tool in tools() {
        let tool = tool.as_str();
        let text = help(tool);
        for flag in COMMON.iter().chain(&["--version", "--help"]) {
            assert!(text.contains(flag), "{tool} --help lacks {flag}:\n{text}");
        }
        assert!(text.contains(threads_help), "{tool}: --threads must mean what it means elsewhere:\n{text}");
        assert!(text.contains("[default: 0]"), "{tool}: --seed and --threads default to 0:\n{text}");
    }
}
