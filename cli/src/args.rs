//! The flags every tool shares, flattened into each tool's `clap` parser
//! (`#[command(flatten)]`), so that they are defined, documented and parsed once.

use crate::error::CliError;
use formats::scene::{Camera, Scene};
use std::path::PathBuf;

/// The most worker threads `--threads` accepts: far more than any machine relume runs on has
/// cores, and few enough that a mistyped count is refused instead of spawning a million threads.
pub const MAX_THREADS: u64 = 4096;

/// `--seed`, `--threads`, `--quiet`: on every tool, with one meaning each.
#[derive(clap::Args, Clone, Copy, Debug, PartialEq, Eq)]
pub struct CommonArgs {
    /// Seed of the random streams (tools that draw none accept it for uniformity); the same
    /// seed gives the same bytes at any thread count.
    // A negative number after a space is this flag's (bad) value, not an unknown flag, so the
    // refusal names the flag.
    #[arg(long, value_name = "N", default_value_t = 0, allow_negative_numbers = true)]
    pub seed: u64,

    /// Worker threads; 0 = all cores. Results do not depend on it. At most 4096.
    #[arg(long, value_name = "N", default_value_t = 0, allow_negative_numbers = true,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..=MAX_THREADS))]
    pub threads: usize,

    /// No progress and no summary line (errors and warnings still go to stderr).
    #[arg(long)]
    pub quiet: bool,

    /// Refuse a run that would write or hold more than SIZE bytes (e.g. 512M, 64G, 2T; K =
    /// 1024; `unlimited`). Runs are also refused when they need more than the output's file
    /// system has free or than the memory available; each tool says what it will need first.
    #[arg(long, value_name = "SIZE", default_value = "64G")]
    pub max_bytes: crate::budget::ByteSize,
}

impl CommonArgs {
    /// The number of worker threads `--threads` asks for (0 → every core the system offers).
    pub fn thread_count(&self) -> usize {
        match self.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
    }

    /// The worker pool of a run: [`CommonArgs::thread_count`] threads.
    pub fn thread_pool(&self) -> Result<rayon::ThreadPool, CliError> {
        Ok(rayon::ThreadPoolBuilder::new().num_threads(self.thread_count()).build()?)
    }
}

/// `-o OUT|-` and `--sidecar FILE`, for tools that can stream their output to stdout: the
/// stream stays a plain file format, its sidecar goes to a file of its own.
#[derive(clap::Args, Clone, Debug, PartialEq, Eq)]
pub struct StreamOutput {
    /// Where to write the JSON sidecar (default: OUT.json; required with `-o -`, and then
    /// written before the first byte of data, with an id that the stream's header carries too).
    #[arg(long, value_name = "FILE")]
    pub sidecar: Option<PathBuf>,

    /// Output file, or `-` for stdout.
    #[arg(short = 'o', long = "output", value_name = "OUT|-")]
    pub output: PathBuf,
}

impl StreamOutput {
    /// `-o -`.
    pub fn is_stdout(&self) -> bool {
        formats::atomic::is_stdio(&self.output)
    }

    /// `--sidecar FILE`, else OUT.json; a stream without `--sidecar` is an error.
    pub fn sidecar_path(&self) -> Result<PathBuf, CliError> {
        match (&self.sidecar, self.is_stdout()) {
            (Some(path), _) => Ok(path.clone()),
            (None, false) => Ok(formats::sidecar::sidecar_path(&self.output)),
            (None, true) => Err(CliError::StreamNeedsSidecar),
        }
    }
}

/// `--width` and `--height` of an image seen through a scene camera; a side not given follows
/// the camera's aspect ratio ([`crate::size::image_size`]).
#[derive(clap::Args, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImageSize {
    /// Image width in pixels [default: 256, or from --height and the camera's aspect ratio].
    #[arg(long, value_name = "W", allow_negative_numbers = true, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub width: Option<usize>,

    /// Image height in pixels [default: from the width and the camera's aspect ratio; square
    /// when the camera gives none].
    #[arg(long, value_name = "H", allow_negative_numbers = true, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub height: Option<usize>,
}

impl ImageSize {
    /// The size for `camera`.
    pub fn for_camera(&self, camera: &Camera) -> (usize, usize) {
        crate::size::image_size(camera, self.width, self.height)
    }

    /// The size for camera `index` of `scene`; a scene without it is an error naming the file.
    pub fn for_scene_camera(&self, scene: &Scene, index: usize) -> Result<(usize, usize), CliError> {
        let camera = scene.cameras.get(index).ok_or_else(|| CliError::NoCamera {
            scene: scene.source.clone(),
            index,
            count: scene.cameras.len(),
        })?;
        Ok(self.for_camera(camera))
    }

    /// Whether either side was given (to refuse the flags where a model fixes the size).
    pub fn is_given(&self) -> bool {
        self.width.is_some() || self.height.is_some()
    }

    /// Whether the flags agree with an image of `width` × `height` (sides not given agree).
    pub fn fits(&self, width: usize, height: usize) -> bool {
        self.width.is_none_or(|w| w == width) && self.height.is_none_or(|h| h == height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Args {
        #[command(flatten)]
        common: CommonArgs,
        #[command(flatten)]
        out: StreamOutput,
    }

    #[test]
    fn zero_threads_means_all_cores() {
        let args = Args::parse_from(["t", "--threads", "0", "-o", "x"]);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(args.common.thread_count(), cores);
        assert_eq!(args.common.thread_pool().unwrap().current_num_threads(), cores);
        // The default is 0 too: all cores.
        assert_eq!(Args::parse_from(["t", "-o", "x"]).common.threads, 0);
        let args = Args::parse_from(["t", "--threads", "3", "-o", "x"]);
        assert_eq!(args.common.thread_pool().unwrap().current_num_threads(), 3);
    }

    #[test]
    fn seed_defaults_to_zero() {
        let args = Args::parse_from(["t", "-o", "x"]);
        assert_eq!(
            args.common,
            CommonArgs { seed: 0, threads: 0, quiet: false, max_bytes: crate::budget::DEFAULT_MAX_BYTES }
        );
    }

    #[test]
    fn a_stream_needs_its_sidecar_file() {
        let stream = Args::parse_from(["t", "-o", "-"]).out;
        assert!(stream.is_stdout());
        assert!(matches!(stream.sidecar_path(), Err(CliError::StreamNeedsSidecar)));
        let stream = Args::parse_from(["t", "-o", "-", "--sidecar", "s.json"]).out;
        assert_eq!(stream.sidecar_path().unwrap(), PathBuf::from("s.json"));
        let file = Args::parse_from(["t", "-o", "T.npy"]).out;
        assert_eq!(file.sidecar_path().unwrap(), PathBuf::from("T.npy.json"));
    }
}
