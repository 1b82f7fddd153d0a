//! `shard-merge`: joins the shards of one sharded run (`--shard I/K`, `--row-range A..B`) into
//! the bytes the whole run writes, with its sidecar. The checks and the merge live in the
//! library (`shard_merge`); this binary parses flags and reports; the exit codes are `cli`'s
//! (0 ok, 2 usage or runtime error, a refused shard set included).

use anyhow::Result;
use clap::Parser;
use cli::Progress;
use shard_merge::{merge, Provenance, ShardSet};
use std::path::PathBuf;
use std::process::ExitCode;

const TOOL: cli::Tool = cli::tool!("shard-merge");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (after raytrace-transport's and wavelet-encode's):
  # raytrace-transport's two shards, in any order, into the bytes of the unsharded T.npy
  shard-merge T.1.npy T.0.npy -o T.merged.npy
  # streamed into the next stage, the sidecar beside the pipe
  shard-merge T.0.npy T.1.npy -o - --sidecar M.npy.json | wavelet-encode - --sidecar M.npy.json \\
      --keep-top 32 -o M.npz
  # wavelet-encoded shards joined as CSR rows: the dense matrix never exists anywhere
  wavelet-encode T.1.npy --keep-top 32 -o T.1.npz
  shard-merge T.0.npz T.1.npz -o T.merged.npz";

/// Join the shards of one run into the output the whole run writes: a transport (.npy, rows
/// streamed shard by shard), a wavelet transport (.npz, CSR rows concatenated) or an image
/// (.exr, scanlines stacked).
///
/// Each shard's sidecar (SHARD.json) must record a shard of the same job (the same kind,
/// scene, basis, parameters and seed: its job digest), the ranges must cover every row
/// exactly once (a gap, an overlap or a duplicate is refused, naming the ranges and files),
/// and each file must still have the content digest its sidecar recorded (a truncated or
/// altered shard is refused, naming it). The merged sidecar is the whole run's: no `shard`
/// field, counts summed over the shards, the shards listed in `statistics.shards`.
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, max_term_width = 100, after_help = EXAMPLES)]
struct Args {
    /// The shards (data files; each with its sidecar SHARD.json), in any order.
    #[arg(value_name = "SHARD", required = true)]
    shards: Vec<PathBuf>,

    // `--seed` and `--threads` (accepted for uniformity: a merge draws nothing and copies in
    // order), `--quiet`, `--max-bytes`.
    #[command(flatten)]
    common: cli::CommonArgs,

    // `-o OUT|-` (`-` for a dense transport only) and `--sidecar`.
    #[command(flatten)]
    output: cli::StreamOutput,
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

fn run(args: &Args) -> Result<()> {
    let sidecar_path = args.output.sidecar_path()?;
    let mut files = cli::RunFiles::new();
    for shard in &args.shards {
        files = files.input_with_sidecar(shard);
    }
    files.output(&args.output.output).output(&sidecar_path).check()?;
    let set = ShardSet::read(&args.shards)?;
    let output = (!args.output.is_stdout()).then_some(args.output.output.as_path());
    TOOL.check_budget(&args.common, output, &estimate(&set)?)?;

    let provenance = Provenance { command: cli::provenance::command_line(), created_by: TOOL.created_by() };
    let progress = Progress::new(&TOOL, args.common.quiet, set.total as u64, &set.unit);
    let summary =
        merge(&set, &args.output.output, &sidecar_path, &provenance, &|done| progress.set_position(done as u64))?;
    progress.finish();
    TOOL.info(
        args.common.quiet,
        format_args!(
            "{} {} shards: {} {} ({} rows × {} columns)",
            summary.shards, set.kind, summary.outputs, set.unit, summary.shape[0], summary.shape[1]
        ),
    );
    Ok(())
}

/// What the merge writes (about the shards' bytes, and a sidecar) and holds (a dense chunk; a
/// CSR matrix or an image whole, about twice its shards' files).
fn estimate(set: &ShardSet) -> Result<cli::Estimate> {
    let mut bytes = 0u64;
    for s in &set.shards {
        bytes = bytes.saturating_add(std::fs::metadata(&s.data).map(|m| m.len()).unwrap_or(0));
    }
    let held = match set.kind {
        formats::sidecar::SidecarKind::Transport => 8 << 20,
        _ => bytes.saturating_mul(2),
    };
    Ok(cli::Estimate::new("the shards given").write(bytes.saturating_add(64 << 10)).hold(held))
}
