//! # cli: what every relume binary shares
//!
//! Each tool is a thin `main.rs` over its library: parse the flags, call the library, write the
//! files. Everything else a binary needs is the same for all eight and lives here, once, in the
//! spirit of ripgrep's `grep-cli` (`crates/cli`): the common flags (`--seed`, `--threads` where
//! 0 means all cores, `--quiet`, and `-o`/`--sidecar` for tools that stream), the image size
//! taken from the camera, the `main` wrapper with relume's exit codes (0 ok, 1 ran but out of
//! tolerance, 2 usage or runtime error, a closed downstream pipe included; 130 / 143 after
//! SIGINT / SIGTERM, which remove the run's temporary files first), one progress
//! style (a bar on a terminal, a periodic line in a log), provenance sidecars built from
//! `#[derive(Serialize)]` parameter structs, and the flag names that the CLI adds to library
//! errors, which speak domain terms only.
//!
//! ```no_run
//! use clap::Parser;
//!
//! const TOOL: cli::Tool = cli::tool!("example");
//!
//! #[derive(Parser)]
//! struct Args {
//!     #[command(flatten)]
//!     common: cli::CommonArgs,
//! }
//!
//! fn main() -> std::process::ExitCode {
//!     let args = Args::parse();
//!     TOOL.main(|| {
//!         let pool = args.common.thread_pool()?;
//!         pool.install(|| TOOL.info(args.common.quiet, "done"));
//!         Ok(())
//!     })
//! }
//! ```

pub mod args;
pub mod budget;
pub mod error;
pub mod exit;
pub mod flags;
pub mod output;
pub mod progress;
pub mod provenance;
pub mod scene_warnings;
pub mod shard;
pub mod signals;
pub mod size;
pub mod values;

pub use args::{CommonArgs, ImageSize, StreamOutput};
pub use budget::{ByteSize, Estimate, Factor, SizeError};
pub use error::CliError;
pub use exit::{Status, Tool};
pub use flags::{FlagContext, NotApplicable};
pub use output::RunFiles;
pub use progress::Progress;
pub use scene_warnings::warn_scene;
pub use shard::ShardArgs;
pub use size::image_size;
