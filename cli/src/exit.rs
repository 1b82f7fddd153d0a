//! One `main` for every tool: relume's exit-code table (as ripgrep's and OpenImageIO `idiff`'s):
//! 0 ok, 1 the run finished but a result is out of tolerance, 2 usage or runtime error, and
//! 130 / 143 for a run ended by SIGINT / SIGTERM ([`crate::signals`]). Errors are printed once,
//! on stderr, with their whole `anyhow` chain. (Usage errors are clap's: it prints them and
//! exits with 2 itself.)
//!
//! A closed downstream pipe is an error (2, with one plain line): relume streams are whole
//! matrices, so a reader that goes away mid-stream (`raytrace-transport -o - | relight -` where
//! relight fails or is killed) means the pipeline did not produce its result, and a producer
//! that exited 0 would hide that from `make` and from `set -o pipefail` scripts.

use std::fmt::Display;
use std::process::ExitCode;

/// A tool's name and version, for messages and sidecars: `const TOOL: Tool = cli::tool!("relight");`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tool {
    pub name: &'static str,
    pub version: &'static str,
}

/// The [`Tool`] of the calling crate, its version from the crate's `Cargo.toml`.
#[macro_export]
macro_rules! tool {
    ($name:expr) => {
        $crate::Tool::new($name, env!("CARGO_PKG_VERSION"))
    };
}

/// How a run that did not fail ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Status {
    /// Exit 0.
    Success,
    /// Exit 1: the run finished, but a result is out of tolerance (the message says which).
    OutOfTolerance(String),
}

impl From<()> for Status {
    fn from(_: ()) -> Status {
        Status::Success
    }
}

impl Tool {
    pub const fn new(name: &'static str, version: &'static str) -> Tool {
        Tool { name, version }
    }

    /// `<tool> <version>`, the sidecars' `created_by`.
    pub fn created_by(&self) -> String {
        format!("{} {}", self.name, self.version)
    }

    /// Runs the tool and maps the outcome to its exit code, printing an error once. SIGINT and
    /// SIGTERM during the run remove its temporary files ([`crate::signals`]).
    pub fn main<S: Into<Status>>(&self, run: impl FnOnce() -> anyhow::Result<S>) -> ExitCode {
        if let Err(e) = crate::signals::remove_temps_on_signal(self.name) {
            // The run itself is unaffected; only an interrupt would leave its temporaries.
            self.warn(format_args!("cannot handle SIGINT/SIGTERM ({e}); an interrupted run leaves temporary files"));
        }
        ExitCode::from(self.exit_status(run().map(Into::into)))
    }

    /// The exit status of an outcome, with its message on stderr: 0, 1 or 2.
    pub fn exit_status(&self, outcome: anyhow::Result<Status>) -> u8 {
        match outcome {
            Ok(Status::Success) => 0,
            Ok(Status::OutOfTolerance(why)) => {
                eprintln!("{}: {why}", self.name);
                1
            }
            Err(e) if is_broken_pipe(&e) => {
                eprintln!(
                    "{}: error: the reader of the output stream went away before its end (broken pipe)",
                    self.name
                );
                2
            }
            Err(e) => {
                eprintln!("{}: error: {e:#}", self.name);
                2
            }
        }
    }

    /// `<tool>: <message>` on stderr unless `quiet` (summary lines).
    pub fn info(&self, quiet: bool, message: impl Display) {
        if !quiet {
            eprintln!("{}: {message}", self.name);
        }
    }

    /// `<tool>: warning: <message>` on stderr, even under `--quiet` (which silences progress and
    /// summaries, not what a user must know about the run).
    pub fn warn(&self, message: impl Display) {
        eprintln!("{}: warning: {message}", self.name);
    }

    /// The sidecar of the matrix `input` (`rows × cols`) when it has one; when not, a bare one,
    /// with a warning that ends in `unknown` (what the tool cannot know without it).
    pub fn input_sidecar(
        &self,
        input: &std::path::Path,
        rows: usize,
        cols: usize,
        unknown: &str,
    ) -> anyhow::Result<formats::sidecar::Sidecar> {
        Ok(match formats::sidecar::read_for_matrix(input, rows, cols)? {
            Some(sc) => sc,
            None => {
                self.warn(format_args!("{} has no sidecar; {unknown}", input.display()));
                formats::sidecar::Sidecar::bare_matrix(rows, cols)
            }
        })
    }

    /// A matrix input (`-` for stdin) and its sidecar: `sidecar` when given, else the one beside
    /// the file (or a bare one, with a warning ending in `unknown`). The header comes first: for
    /// `-` reading it waits for the producer, which writes its sidecar before the first byte, and
    /// `sidecar` must then carry the stream's id (formats::stream), so a stale one of an earlier
    /// run is refused.
    pub fn read_matrix_input(
        &self,
        input: &std::path::Path,
        sidecar: Option<&std::path::Path>,
        unknown: &str,
    ) -> anyhow::Result<(formats::npy::DenseMatrix, formats::sidecar::Sidecar)> {
        let reader = formats::npy::MatrixReader::open(input)?;
        let (rows, cols) = (reader.rows(), reader.cols());
        let explicit =
            sidecar.map(|p| formats::sidecar::read_paired(p, input, reader.stream_id(), rows, cols)).transpose()?;
        let matrix = reader.into_matrix()?;
        let source = match explicit {
            Some(source) => source,
            // stdin has no file beside it.
            None if formats::atomic::is_stdio(input) => {
                self.warn(format_args!("-: no --sidecar FILE; {unknown}"));
                formats::sidecar::Sidecar::bare_matrix(rows, cols)
            }
            None => self.input_sidecar(input, rows, cols, unknown)?,
        };
        Ok((matrix, source))
    }

    /// A sidecar of kind `kind` made by this run: the command line and `created_by` filled in,
    /// everything else empty (one grey channel, no basis, rows, scene or shape), to complete
    /// with struct-update syntax.
    pub fn sidecar(&self, kind: formats::sidecar::SidecarKind) -> formats::sidecar::Sidecar {
        formats::sidecar::Sidecar {
            kind,
            basis: None,
            rows: None,
            channels: 1,
            albedo_applied: false,
            scene: None,
            shape: None,
            parameters: Default::default(),
            statistics: Default::default(),
            shard: None,
            command: crate::provenance::command_line(),
            created_by: self.created_by(),
        }
    }
}

/// Whether a closed downstream pipe caused the error, anywhere in its chain (reported as one
/// plain line: the OS's "Broken pipe (os error 32)" behind a chain of contexts says less).
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|cause| {
        cause.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;
    use std::io;

    const TOOL: Tool = tool!("test-tool");

    #[test]
    fn exit_codes() {
        assert_eq!(TOOL.exit_status(Ok(Status::Success)), 0);
        assert_eq!(TOOL.exit_status(Ok(Status::OutOfTolerance("relative RMSE 0.2 above 0.1".into()))), 1);
        assert_eq!(TOOL.exit_status(Err(anyhow::anyhow!("no such file"))), 2);
        let other_io = Err(io::Error::new(io::ErrorKind::PermissionDenied, "denied")).context("writing x");
        assert_eq!(TOOL.exit_status(other_io), 2);
    }

    #[test]
    fn a_broken_pipe_anywhere_in_the_chain_is_an_error() {
        let pipe = || io::Error::new(io::ErrorKind::BrokenPipe, "closed");
        let direct: anyhow::Result<Status> = Err(pipe().into());
        assert!(is_broken_pipe(direct.as_ref().unwrap_err()));
        assert_eq!(TOOL.exit_status(direct), 2);
        // Through a library error that keeps its source, and a context on top.
        let wrapped = Err(formats::FormatError::io("-", pipe())).context("writing the matrix");
        assert!(is_broken_pipe(wrapped.as_ref().unwrap_err()));
        assert_eq!(TOOL.exit_status(wrapped), 2);
        let other = anyhow::Error::from(io::Error::new(io::ErrorKind::PermissionDenied, "denied"));
        assert!(!is_broken_pipe(&other));
    }

    #[test]
    fn created_by_names_the_tool_and_version() {
        assert_eq!(TOOL.created_by(), format!("test-tool {}", env!("CARGO_PKG_VERSION")));
        let sidecar = TOOL.sidecar(formats::sidecar::SidecarKind::Image);
        assert_eq!((sidecar.kind.as_str(), sidecar.channels), ("image", 1));
        assert_eq!(sidecar.created_by, TOOL.created_by());
        assert!(!sidecar.command.is_empty());
    }
}
