//! `pca-fit`: SVD / PCA / clustered PCA of a transport matrix. Thin CLI over `pca_fit`.

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use cli::provenance::{to_map, write_json};
use cli::{FlagContext, Progress};
use formats::atomic::is_stdio;
use formats::npy;
use formats::sidecar::{self, Sidecar, SidecarKind};
use pca_fit::{fit, FitConfig, FitError, FitResult, Mode, Parameters, PcaError, RankRule, Report, Seconds, Statistics};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

const TOOL: cli::Tool = cli::tool!("pca-fit");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (after raytrace-transport's and cluster's):
  # clustered PCA of the vertex rows, rank 4 per cluster, relit like any model
  pca-fit V.npy --mode cpca --labels labels.npy --rank 4 -o cpca.npz
  relight cpca.npz --env assets/envmaps/courtyard.exr --width 64 -o relit_cpca.exr";

/// Compress a float32 matrix (a transport matrix) by truncated SVD, PCA or clustered PCA.
///
/// Writes MODEL.npz (layout: labels, ranks, means, bases, coefficients; see the crate docs),
/// its sidecar MODEL.npz.json (keeps the input's basis, rows, channels and scene) and
/// MODEL.report.json (total and per-cluster relative squared error, storage, timings).
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, about, long_about, after_help = EXAMPLES)]
struct Args {
    /// Input matrix: float32 `.npy`, rows × columns, or `-` for stdin; its sidecar IN.npy.json
    /// is used when present.
    input: PathBuf,
    /// The input's sidecar, when it is not IN.npy.json (for `-`: the file the producer's
    /// --sidecar wrote, read after the stream's header and refused unless it is that stream's).
    #[arg(long, value_name = "FILE")]
    sidecar: Option<PathBuf>,
    /// svd: global truncated SVD (no centring); pca: global, mean-centred; cpca: per cluster.
    #[arg(long, value_enum)]
    mode: ModeArg,
    /// Cluster of each row (int32 `.npy` from `cluster`); required by --mode cpca.
    #[arg(long)]
    labels: Option<PathBuf>,
    /// Components per cluster (fewer where a cluster has fewer rows). The run says how many
    /// bytes it will write and hold, and is refused above the free disk, the memory available
    /// or --max-bytes.
    #[arg(long, required_unless_present = "energy", conflicts_with = "energy")]
    rank: Option<usize>,
    /// Per cluster, the smallest rank keeping this fraction of its variance (0..=1).
    #[arg(long, value_parser = cli::values::finite_f64)]
    energy: Option<f64>,
    /// Iterative CPCA: at most N passes of reassigning rows by reconstruction error and refitting.
    #[arg(long, default_value_t = 0)]
    iterate: usize,
    /// Stop iterating when a pass improves the total squared error by at most this fraction.
    #[arg(long, default_value_t = 1e-4, value_parser = cli::values::finite_f64)]
    tol: f64,
    // `--seed` (pca-fit draws no random numbers), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,
    /// Output model `.npz`; the report is written beside it.
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ModeArg {
    Svd,
    Pca,
    Cpca,
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

/// The flag that set the value a fit error is about.
fn flag_of(e: &PcaError) -> Option<&'static str> {
    match e {
        PcaError::MissingLabels | PcaError::LabelsNotUsed { .. } | PcaError::LabelsLength { .. } => Some("--labels"),
        PcaError::IterateNeedsClusters => Some("--iterate"),
        PcaError::BadEnergy(_) => Some("--energy"),
        PcaError::BadTolerance(_) => Some("--tol"),
        _ => None,
    }
}

/// Reads the labels and checks that they were made for this matrix (length, scene).
fn read_labels(path: &Path, rows: usize, source: &Sidecar) -> Result<Vec<i32>> {
    let labels = npy::read_array::<i32>(path)?;
    if labels.shape.len() != 1 {
        bail!("{}: labels must be 1-D int32, found shape {:?}", path.display(), labels.shape);
    }
    let side = sidecar::sidecar_path(path);
    // Labels on stdin have no sidecar beside them (`-.json` is not theirs).
    if !is_stdio(path) && side.exists() {
        let sc = sidecar::read(&side)?;
        if let (Some(a), Some(b)) = (&sc.scene, &source.scene) {
            if a.content_hash != b.content_hash {
                bail!(
                    "{}: labels were computed for scene {} (hash {}), the matrix for {} (hash {})",
                    path.display(),
                    a.path.display(),
                    a.content_hash,
                    b.path.display(),
                    b.content_hash
                );
            }
        }
    }
    if labels.data.len() != rows {
        bail!("{}: {} labels, but the matrix has {rows} rows", path.display(), labels.data.len());
    }
    // The values are the labels file's fault, not the matrix's: name it.
    pca_fit::check_labels(&labels.data, rows).with_context(|| format!("--labels {}", path.display()))?;
    Ok(labels.data)
}

/// What fitting a `rows` × `cols` matrix writes (means, bases and coefficients of rank r ≤
/// min(rows, cols), float32) and holds (the matrix, and the double-precision copy, factors and
/// workspace of the SVD: about three more matrices of doubles), every product checked.
fn estimate(args: &Args, rows: u64, cols: u64) -> Result<cli::Estimate> {
    use cli::budget::Factor;
    let matrix = Factor::product("the input", &[("rows", rows), ("columns", cols)])?;
    let rank = args.rank.map_or(cols, |r| r as u64).min(rows).min(cols);
    let bases = Factor::product("--rank", &[("--rank", rank), ("columns", cols), ("bytes", 4)])?.value;
    let coefficients = Factor::product("--rank", &[("rows", rows), ("--rank", rank), ("bytes", 4)])?.value;
    let flags = format!("--rank or the input {} ({rows} × {cols})", args.input.display());
    Ok(cli::Estimate::new(flags)
        .write(bases)
        .write(coefficients)
        .write(cols.saturating_mul(4).saturating_add(64 << 10))
        .hold(matrix.bytes(4)?)
        .hold(matrix.bytes(24)?)
        .hold(bases)
        .hold(coefficients))
}

fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    cli::output::refuse_stdout(&args.output, "the model is a .npz archive")?;
    let mut files = cli::RunFiles::new().input_with_sidecar(&args.input);
    if let Some(sidecar) = &args.sidecar {
        files = files.input(sidecar);
    }
    if let Some(labels) = &args.labels {
        if is_stdio(labels) && is_stdio(&args.input) {
            bail!("--labels -: the matrix is read from stdin already; give the labels' file name");
        }
        files = files.input_with_sidecar(labels);
    }
    files
        .output(&args.output)
        .output(sidecar::sidecar_path(&args.output))
        .output(cli::output::beside(&args.output, ".npz", ".report.json"))
        .check()?;
    if let Some((rows, cols)) = cli::budget::matrix_shape(&args.input) {
        TOOL.check_budget(&args.common, Some(&args.output), &estimate(args, rows, cols)?)?;
    }
    let (matrix, source) =
        TOOL.read_matrix_input(&args.input, args.sidecar.as_deref(), "assuming 1 channel, basis and scene unknown")?;
    let labels = args.labels.as_deref().map(|p| read_labels(p, matrix.rows, &source)).transpose()?;
    let read_s = start.elapsed().as_secs_f64();

    let cfg = FitConfig {
        mode: match args.mode {
            ModeArg::Svd => Mode::Svd,
            ModeArg::Pca => Mode::Pca,
            ModeArg::Cpca => Mode::Cpca,
        },
        rank: match (args.rank, args.energy) {
            // A rank-0 fit is a valid approximation (the mean alone) but never a useful model.
            (Some(0), _) => {
                bail!("--rank 0: rank 0 keeps no basis vector (the model would be the mean alone): keep at least 1")
            }
            (Some(r), _) => RankRule::Fixed(r),
            (None, Some(0.0)) => {
                bail!("--energy 0: no energy to keep means no basis vector (the model would be the mean alone): give a fraction in (0, 1]")
            }
            (None, Some(e)) => RankRule::Energy(e),
            (None, None) => unreachable!("clap requires --rank or --energy"),
        },
        iterate: args.iterate,
        tol: args.tol,
        channels: source.channels,
    };
    let pool = args.common.thread_pool()?;
    let threads = pool.current_num_threads();
    let progress = Progress::spinner(
        &TOOL,
        args.common.quiet,
        format!("{} fit of {}×{}", cfg.mode.name(), matrix.rows, matrix.cols),
    );
    let t = Instant::now();
    let result = pool
        .install(|| fit(&matrix, labels.as_deref(), &cfg))
        .flagged(flag_of)
        .with_context(|| format!("{}: cannot fit", args.input.display()))?;
    let fit_s = t.elapsed().as_secs_f64();
    let errors = pool.install(|| result.model.cluster_errors(&matrix));
    progress.finish();

    let seconds = Seconds { read: read_s, fit: fit_s, total: start.elapsed().as_secs_f64() };
    let error = FitError::new(&errors);
    write_outputs(args, &cfg, &source, &result, &errors, threads, seconds)?;
    let m = &result.model;
    TOOL.info(
        args.common.quiet,
        format_args!(
            "{} K={} R≤{}: relative squared error {:.3e}, {} bytes ({:.1}× smaller) in {fit_s:.3} s",
            cfg.mode.name(),
            m.clusters,
            m.max_rank,
            error.relative,
            m.storage_bytes(),
            (4 * m.rows * m.cols) as f64 / m.storage_bytes().max(1) as f64
        ),
    );
    Ok(())
}

/// The report and sidecar first, the model last: a `make` target on MODEL.npz is up to date
/// only when everything beside it exists. All appear together or none does.
fn write_outputs(
    args: &Args,
    cfg: &FitConfig,
    source: &Sidecar,
    r: &FitResult,
    errors: &[models::pca::ClusterError],
    threads: usize,
    seconds: Seconds,
) -> Result<()> {
    let m = &r.model;
    let parameters = Parameters::new(cfg, args.input.clone(), args.labels.clone(), source.kind);
    let statistics = Statistics::new(r, &FitError::new(errors), threads, seconds.fit);
    let report = Report::new(TOOL.created_by(), r, errors, parameters.clone(), threads, seconds);
    let fresh = TOOL.sidecar(SidecarKind::PcaModel);
    let sc = Sidecar {
        kind: fresh.kind,
        shape: Some([m.rows, m.cols]),
        parameters: to_map("parameters", &parameters)?,
        statistics: to_map("statistics", &statistics)?,
        command: fresh.command,
        created_by: fresh.created_by,
        ..source.clone()
    };
    formats::atomic::all_or_nothing(|| -> Result<()> {
        write_json(&cli::output::beside(&args.output, ".npz", ".report.json"), "the report", &report)?;
        sidecar::write(&sidecar::sidecar_path(&args.output), &sc)?;
        m.write(&args.output)?;
        Ok(())
    })
}
