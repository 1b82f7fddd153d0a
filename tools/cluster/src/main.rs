//! `cluster`: k-means over the rows of a transport matrix. Thin CLI over the `cluster` library.

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use cluster::{kmeans, Init, KMeansConfig, KMeansResult, Points, Progress, StopRule};
use formats::npy::{self, NpyArray};
use formats::sidecar::{self, Sidecar, SidecarKind};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Cluster the rows of a float32 matrix (a transport matrix) with k-means.
///
/// Writes LABELS.npy (int32, one cluster index per row), LABELS.centroids.npy (float32, K ×
/// columns) and LABELS.report.json (inertia per iteration, cluster sizes, timings), each data
/// file with a JSON sidecar that keeps the input's basis, rows, channels and scene.
#[derive(Parser, Debug)]
#[command(name = "cluster", version, about, long_about)]
struct Args {
    /// Input matrix: float32 `.npy`, rows × columns; its sidecar IN.npy.json is used when present.
    input: PathBuf,
    /// Number of clusters K (at most the number of distinct rows).
    #[arg(long)]
    k: usize,
    /// Seeding: k-means++ (D²-weighted, greedy) or K distinct random rows.
    #[arg(long, value_enum, default_value_t = InitArg::KmeansPlusPlus)]
    init: InitArg,
    /// k-means++ candidates per step; default 2 + ⌊ln K⌋ (scikit-learn's greedy variant), 1 = classic.
    #[arg(long)]
    candidates: Option<usize>,
    /// Maximum number of Lloyd iterations.
    #[arg(long, default_value_t = 300)]
    max_iter: usize,
    /// Convergence tolerance, relative to the data scale. With --stop total-shift (the default,
    /// scikit-learn's `KMeans(tol=TOL)` rule): stop when Σ_k ‖Δc_k‖² ≤ TOL × mean per-column
    /// variance of the input (the summed squared centroid shifts of one update step against
    /// (1/d)·Σ_j Var(x_j), population variance). With --stop max-shift: stop when
    /// max_k ‖Δc_k‖ ≤ TOL × σ, σ² = mean squared distance of the rows to their mean. Lloyd also
    /// stops when no label changes, and after --max-iter.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Stop rule for --tol: total-shift (scikit-learn's) or max-shift (the largest single
    /// shift; stricter whenever TOL × K × columns ≤ 1).
    #[arg(long, value_enum, default_value_t = StopArg::TotalShift)]
    stop: StopArg,
    /// Random seed (seeding only; results are deterministic for a seed).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Output labels `.npy`; centroids and report are written beside it.
    #[arg(short, long)]
    output: PathBuf,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum StopArg {
    TotalShift,
    MaxShift,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum InitArg {
    #[value(name = "kmeans++")]
    KmeansPlusPlus,
    Random,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cluster: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// `out/labels.npy` + `.centroids.npy` → `out/labels.centroids.npy`.
fn beside(output: &Path, suffix: &str) -> PathBuf {
    let name = output.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = name.strip_suffix(".npy").unwrap_or(&name);
    output.with_file_name(format!("{stem}{suffix}"))
}

/// The input's sidecar when it has one; a bare one (with a warning) when not.
fn input_sidecar(input: &Path, rows: usize, cols: usize, quiet: bool) -> Result<Sidecar> {
    Ok(match sidecar::read_for_matrix(input, rows, cols)? {
        Some(sc) => sc,
        None => {
            if !quiet {
                eprintln!("cluster: warning: {} has no sidecar; basis, rows and scene are unknown", input.display());
            }
            Sidecar::bare_matrix(rows, cols)
        }
    })
}

fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    if formats::atomic::is_stdio(&args.output) {
        bail!("-o -: labels, centroids and report are files; give a path");
    }
    let matrix = npy::read_matrix(&args.input)?;
    let source = input_sidecar(&args.input, matrix.rows, matrix.cols, args.quiet)?;
    let points = Points::from_matrix(&matrix).with_context(|| args.input.display().to_string())?;
    let read_s = start.elapsed().as_secs_f64();

    let config = KMeansConfig {
        k: args.k,
        init: match args.init {
            InitArg::KmeansPlusPlus => Init::KMeansPlusPlus,
            InitArg::Random => Init::Random,
        },
        candidates: args.candidates,
        max_iter: args.max_iter,
        tol: args.tol,
        stop: match args.stop {
            StopArg::TotalShift => StopRule::TotalShift,
            StopArg::MaxShift => StopRule::MaxShift,
        },
        seed: args.seed,
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads.unwrap_or(0)).build()?;
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(args.max_iter as u64) };
    bar.set_style(ProgressStyle::with_template("cluster: {msg} [{bar:30}] {pos}/{len} iterations {elapsed}")?);
    bar.set_message(format!("K={} seeding", args.k));
    let t = Instant::now();
    let result = pool
        .install(|| {
            kmeans(&points, &config, &mut |p| match p {
                Progress::Seeded { .. } => bar.set_message(format!("K={} Lloyd", args.k)),
                Progress::Iteration { iteration, inertia, .. } => {
                    bar.set_position(iteration as u64);
                    bar.set_message(format!("K={} inertia {inertia:.6e}", args.k));
                }
            })
        })
        .with_context(|| format!("{}: cannot cluster", args.input.display()))?;
    let cluster_s = t.elapsed().as_secs_f64();
    bar.finish_and_clear();

    write_outputs(args, &source, &result, pool.current_num_threads(), [read_s, cluster_s, start.elapsed().as_secs_f64()])?;
    if !args.quiet {
        eprintln!(
            "cluster: K={} {} iterations{} inertia {:.6e} ({:.4} of the total) in {cluster_s:.3} s on {} threads",
            result.k,
            result.iterations,
            if result.converged { "" } else { " (not converged)" },
            result.inertia,
            result.inertia / result.total_sum_of_squares.max(f64::MIN_POSITIVE),
            pool.current_num_threads()
        );
    }
    Ok(())
}

/// Centroids, report and sidecars first, the labels last: a `make` target on LABELS.npy is
/// up to date only when everything beside it exists.
fn write_outputs(args: &Args, source: &Sidecar, r: &KMeansResult, threads: usize, seconds: [f64; 3]) -> Result<()> {
    let command: Vec<String> = std::env::args().collect();
    let created_by = format!("cluster {}", env!("CARGO_PKG_VERSION"));
    let parameters = json!({
        "k": r.k,
        "init": config_init_name(args.init),
        "candidates": r.candidates,
        "max_iter": args.max_iter,
        "tol": args.tol,
        "stop": args.stop.to_possible_value().map(|v| v.get_name().to_owned()),
        "seed": args.seed,
        "input": args.input,
        "input_kind": source.kind,
        "input_shape": [r.labels.len(), r.cols],
    });
    let statistics = json!({
        "iterations": r.iterations,
        "converged": r.converged,
        "inertia": r.inertia,
        "relative_inertia": r.inertia / r.total_sum_of_squares.max(f64::MIN_POSITIVE),
        "reseeded_clusters": r.reseeded,
        "threads": threads,
        "seconds": seconds[1],
    });
    let make_sidecar = |kind: SidecarKind, shape: Option<[usize; 2]>| Sidecar {
        kind,
        shape,
        parameters: parameters.as_object().cloned().unwrap_or_default(),
        statistics: statistics.as_object().cloned().unwrap_or_default(),
        command: command.clone(),
        created_by: created_by.clone(),
        ..source.clone()
    };

    let centroids_path = beside(&args.output, ".centroids.npy");
    npy::write_array(&centroids_path, &NpyArray { shape: vec![r.k, r.cols], data: r.centroids.clone() })?;
    sidecar::write(&sidecar::sidecar_path(&centroids_path), &make_sidecar(SidecarKind::ClusterCentroids, Some([r.k, r.cols])))?;

    let report = json!({
        "tool": created_by,
        "input": args.input,
        "rows": r.labels.len(),
        "cols": r.cols,
        "parameters": parameters,
        "iterations": r.iterations,
        "converged": r.converged,
        "inertia": r.inertia,
        "inertia_history": r.inertia_history,
        "total_sum_of_squares": r.total_sum_of_squares,
        "relative_inertia": r.inertia / r.total_sum_of_squares.max(f64::MIN_POSITIVE),
        "reseeded_clusters": r.reseeded,
        "cluster_sizes": r.sizes,
        "seed_rows": r.seed_rows,
        "threads": threads,
        "seconds": { "read": seconds[0], "cluster": seconds[1], "total": seconds[2] },
    });
    let report_path = beside(&args.output, ".report.json");
    let mut bytes = serde_json::to_vec_pretty(&report)?;
    bytes.push(b'\n');
    formats::atomic::write_atomic(&report_path, &bytes)?;

    sidecar::write(&sidecar::sidecar_path(&args.output), &make_sidecar(SidecarKind::ClusterLabels, None))?;
    let labels: Vec<i32> = r.labels.iter().map(|&l| l as i32).collect();
    npy::write_array(&args.output, &NpyArray { shape: vec![labels.len()], data: labels })?;
    Ok(())
}

fn config_init_name(init: InitArg) -> &'static str {
    match init {
        InitArg::KmeansPlusPlus => "kmeans++",
        InitArg::Random => "random",
    }
}
