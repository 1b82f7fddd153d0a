//! `pca-fit`: SVD / PCA / clustered PCA of a transport matrix. Thin CLI over `pca_fit`.

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use formats::npy;
use formats::sidecar::{self, Sidecar, SidecarKind};
use indicatif::{ProgressBar, ProgressStyle};
use pca_fit::{fit, FitConfig, FitResult, Mode, RankRule};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Compress a float32 matrix (a transport matrix) by truncated SVD, PCA or clustered PCA.
///
/// Writes MODEL.npz (layout: labels, ranks, means, bases, coefficients; see the crate docs),
/// its sidecar MODEL.npz.json (keeps the input's basis, rows, channels and scene) and
/// MODEL.report.json (total and per-cluster relative squared error, storage, timings).
#[derive(Parser, Debug)]
#[command(name = "pca-fit", version, about, long_about)]
struct Args {
    /// Input matrix: float32 `.npy`, rows × columns; its sidecar IN.npy.json is used when present.
    input: PathBuf,
    /// svd: global truncated SVD (no centring); pca: global, mean-centred; cpca: per cluster.
    #[arg(long, value_enum)]
    mode: ModeArg,
    /// Cluster of each row (int32 `.npy` from `cluster`); required by --mode cpca.
    #[arg(long)]
    labels: Option<PathBuf>,
    /// Components per cluster (fewer where a cluster has fewer rows).
    #[arg(long, required_unless_present = "energy", conflicts_with = "energy")]
    rank: Option<usize>,
    /// Per cluster, the smallest rank keeping this fraction of its variance (0..=1).
    #[arg(long)]
    energy: Option<f64>,
    /// Iterative CPCA: at most N passes of reassigning rows by reconstruction error and refitting.
    #[arg(long, default_value_t = 0)]
    iterate: usize,
    /// Stop iterating when a pass improves the total squared error by at most this fraction.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Accepted for uniformity with the other tools; pca-fit draws no random numbers.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress indicator.
    #[arg(long)]
    quiet: bool,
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
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pca-fit: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// The input's sidecar when it has one; a bare one (with a warning) when not.
fn input_sidecar(input: &Path, rows: usize, cols: usize, quiet: bool) -> Result<Sidecar> {
    Ok(match sidecar::read_for_matrix(input, rows, cols)? {
        Some(sc) => sc,
        None => {
            if !quiet {
                eprintln!("pca-fit: warning: {} has no sidecar; assuming 1 channel, basis and scene unknown", input.display());
            }
            Sidecar::bare_matrix(rows, cols)
        }
    })
}

/// Reads the labels and checks that they were made for this matrix (length, scene).
fn read_labels(path: &Path, rows: usize, source: &Sidecar) -> Result<Vec<i32>> {
    let labels = npy::read_array::<i32>(path)?;
    if labels.shape.len() != 1 {
        bail!("{}: labels must be 1-D int32, found shape {:?}", path.display(), labels.shape);
    }
    let side = sidecar::sidecar_path(path);
    if side.exists() {
        let sc = sidecar::read(&side)?;
        if let (Some(a), Some(b)) = (&sc.scene, &source.scene) {
            if a.content_hash != b.content_hash {
                bail!("{}: labels were computed for scene {} (hash {}), the matrix for {} (hash {})",
                    path.display(), a.path.display(), a.content_hash, b.path.display(), b.content_hash);
            }
        }
    }
    if labels.data.len() != rows {
        bail!("{}: {} labels, but the matrix has {rows} rows", path.display(), labels.data.len());
    }
    Ok(labels.data)
}

fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    let matrix = npy::read_matrix(&args.input)?;
    let source = input_sidecar(&args.input, matrix.rows, matrix.cols, args.quiet)?;
    let labels = args.labels.as_deref().map(|p| read_labels(p, matrix.rows, &source)).transpose()?;
    let read_s = start.elapsed().as_secs_f64();

    let cfg = FitConfig {
        mode: match args.mode {
            ModeArg::Svd => Mode::Svd,
            ModeArg::Pca => Mode::Pca,
            ModeArg::Cpca => Mode::Cpca,
        },
        rank: match (args.rank, args.energy) {
            (Some(r), _) => RankRule::Fixed(r),
            (None, Some(e)) => RankRule::Energy(e),
            (None, None) => unreachable!("clap requires --rank or --energy"),
        },
        iterate: args.iterate,
        tol: args.tol,
        channels: source.channels,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.unwrap_or(0)).build()?;
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new_spinner() };
    bar.set_style(ProgressStyle::with_template("pca-fit: {spinner} {msg} {elapsed}")?);
    bar.set_message(format!("{} fit of {}×{}", cfg.mode.name(), matrix.rows, matrix.cols));
    bar.enable_steady_tick(Duration::from_millis(200));
    let t = Instant::now();
    let result = pool
        .install(|| fit(&matrix, labels.as_deref(), &cfg))
        .with_context(|| format!("{}: cannot fit", args.input.display()))?;
    let fit_s = t.elapsed().as_secs_f64();
    let errors = pool.install(|| result.model.cluster_errors(&matrix));
    bar.finish_and_clear();

    let total_error: f64 = errors.iter().map(|e| e.squared_error).sum();
    let total_norm: f64 = errors.iter().map(|e| e.squared_norm).sum();
    let relative = if total_norm > 0.0 { total_error / total_norm } else { 0.0 };
    write_outputs(args, &source, &result, &errors, relative, total_norm, pool.current_num_threads(),
        [read_s, fit_s, start.elapsed().as_secs_f64()])?;
    if !args.quiet {
        let m = &result.model;
        eprintln!(
            "pca-fit: {} K={} R≤{}: relative squared error {relative:.3e}, {} bytes ({:.1}× smaller) in {fit_s:.3} s",
            cfg.mode.name(), m.clusters, m.max_rank, m.storage_bytes(),
            (4 * m.rows * m.cols) as f64 / m.storage_bytes().max(1) as f64
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    args: &Args,
    source: &Sidecar,
    r: &FitResult,
    errors: &[models::pca::ClusterError],
    relative: f64,
    total_norm: f64,
    threads: usize,
    seconds: [f64; 3],
) -> Result<()> {
    let m = &r.model;
    let created_by = format!("pca-fit {}", env!("CARGO_PKG_VERSION"));
    let storage = m.storage_bytes();
    let dense = 4 * m.rows * m.cols;
    let parameters = json!({
        "mode": m.mode.name(),
        "rank": args.rank,
        "energy": args.energy,
        "iterate": args.iterate,
        "tol": args.tol,
        "input": args.input,
        "labels": args.labels,
        "input_kind": source.kind,
    });
    let statistics = json!({
        "clusters": m.clusters,
        "max_rank": m.max_rank,
        "relative_squared_error": relative,
        "storage_bytes": storage,
        "dense_bytes": dense,
        "passes": r.moved.len(),
        "threads": threads,
        "seconds": seconds[1],
    });
    let per_cluster: Vec<_> = errors
        .iter()
        .enumerate()
        .map(|(k, e)| json!({
            "cluster": k, "rows": e.rows, "rank": m.ranks[k],
            "squared_error": e.squared_error, "relative_squared_error": e.relative(),
        }))
        .collect();
    let report = json!({
        "tool": created_by,
        "input": args.input,
        "rows": m.rows,
        "cols": m.cols,
        "parameters": parameters,
        "clusters": m.clusters,
        "ranks": m.ranks,
        "relative_squared_error": relative,
        "squared_error": errors.iter().map(|e| e.squared_error).sum::<f64>(),
        "squared_norm": total_norm,
        "per_cluster": per_cluster,
        "storage_bytes": storage,
        "dense_bytes": dense,
        "compression_ratio": dense as f64 / storage.max(1) as f64,
        "fit_error_history": r.error_history,
        "relative_fit_error_history": r.error_history.iter().map(|e| e / total_norm.max(f64::MIN_POSITIVE)).collect::<Vec<_>>(),
        "rows_moved_per_pass": r.moved,
        "converged": r.converged,
        "threads": threads,
        "seconds": { "read": seconds[0], "fit": seconds[1], "total": seconds[2] },
    });
    let name = args.output.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let report_path = args.output.with_file_name(format!("{}.report.json", name.strip_suffix(".npz").unwrap_or(&name)));
    let mut bytes = serde_json::to_vec_pretty(&report)?;
    bytes.push(b'\n');
    formats::atomic::write_atomic(&report_path, &bytes)?;

    let sc = Sidecar {
        kind: SidecarKind::PcaModel,
        shape: Some([m.rows, m.cols]),
        parameters: parameters.as_object().cloned().unwrap_or_default(),
        statistics: statistics.as_object().cloned().unwrap_or_default(),
        command: std::env::args().collect(),
        created_by,
        ..source.clone()
    };
    sidecar::write(&sidecar::sidecar_path(&args.output), &sc)?;
    m.write(&args.output)?;
    Ok(())
}
