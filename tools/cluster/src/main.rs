//! `cluster`: k-means over the rows of a transport matrix. Thin CLI over the `cluster` library.

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use cli::provenance::{to_map, write_json};
use cli::{FlagContext, Progress};
use cluster::{
    kmeans, ClusterError, Init, KMeansConfig, KMeansResult, Parameters, Points, Report, Seconds, Statistics, StopRule,
};
use formats::npy::{self, NpyArray};
use formats::sidecar::{self, Sidecar, SidecarKind};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

const TOOL: cli::Tool = cli::tool!("cluster");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (after raytrace-transport's):
  # k-means++ of the vertex rows into 8 clusters (labels; centroids and report beside)
  cluster V.npy --k 8 --init kmeans++ -o labels.npy";

/// Cluster the rows of a float32 matrix (a transport matrix) with k-means.
///
/// Writes LABELS.npy (int32, one cluster index per row), LABELS.centroids.npy (float32, K ×
/// columns) and LABELS.report.json (inertia per iteration, cluster sizes, timings), each data
/// file with a JSON sidecar that keeps the input's basis, rows, channels and scene.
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
    /// Number of clusters K (at most the number of distinct rows, and at most 1048576). The run
    /// says how many bytes it will write and hold, and is refused above the free disk, the
    /// memory available or --max-bytes.
    #[arg(long)]
    k: usize,
    /// Seeding: k-means++ (D²-weighted, greedy) or K distinct random rows.
    #[arg(long, value_enum, default_value_t = InitArg::KmeansPlusPlus)]
    init: InitArg,
    /// k-means++ candidates per step; default 2 + ⌊ln K⌋ (scikit-learn's greedy variant), 1 = classic.
    #[arg(long)]
    candidates: Option<usize>,
    /// Maximum number of Lloyd iterations (at most 1000000).
    #[arg(long, default_value_t = 300)]
    max_iter: usize,
    /// Convergence tolerance, relative to the data scale. With --stop total-shift (the default,
    /// scikit-learn's `KMeans(tol=TOL)` rule): stop when Σ_k ‖Δc_k‖² ≤ TOL × mean per-column
    /// variance of the input (the summed squared centroid shifts of one update step against
    /// (1/d)·Σ_j Var(x_j), population variance). With --stop max-shift: stop when
    /// max_k ‖Δc_k‖ ≤ TOL × σ, σ² = mean squared distance of the rows to their mean. Lloyd also
    /// stops when no label changes, and after --max-iter.
    #[arg(long, default_value_t = 1e-4, value_parser = cli::values::finite_f64)]
    tol: f64,
    /// Stop rule for --tol: total-shift (scikit-learn's) or max-shift (the largest single
    /// shift; stricter whenever TOL × K × columns ≤ 1).
    #[arg(long, value_enum, default_value_t = StopArg::TotalShift)]
    stop: StopArg,
    // `--seed` (of the seeding only; results are deterministic for a seed), `--threads`,
    // `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,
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
    TOOL.main(|| run(&args))
}

/// The flag that set the value a clustering error is about.
fn flag_of(e: &ClusterError) -> Option<&'static str> {
    match e {
        ClusterError::ZeroClusters | ClusterError::TooFewDistinctRows { .. } => Some("--k"),
        ClusterError::ZeroCandidates => Some("--candidates"),
        ClusterError::BadTolerance(_) => Some("--tol"),
        _ => None,
    }
}

/// Upper bounds of the counts (documented in `--help`).
const MAX_K: u64 = 1 << 20;
const MAX_ITER: u64 = 1_000_000;

/// What clustering a `rows` × `cols` matrix writes (int32 labels, float32 centroids, the
/// report) and holds (the matrix, its points with norms, centroids in double precision, the
/// labels and distances), every product checked.
fn estimate(args: &Args, rows: u64, cols: u64) -> Result<cli::Estimate> {
    use cli::budget::Factor;
    let matrix = Factor::product("the input", &[("rows", rows), ("columns", cols), ("bytes", 4)])?.value;
    let centroids = Factor::product("--k", &[("--k", args.k as u64), ("columns", cols)])?;
    let labels = rows.saturating_mul(4);
    let report = (args.k as u64).saturating_mul(256).saturating_add(64 << 10);
    let flags = format!("--k ({}) or the input {} ({rows} × {cols})", args.k, args.input.display());
    Ok(cli::Estimate::new(flags)
        .write(labels)
        .write(centroids.bytes(4)?)
        .write(report)
        .hold(matrix.saturating_mul(2))
        .hold(centroids.bytes(16)?)
        .hold(rows.saturating_mul(16)))
}

fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    cli::output::refuse_stdout(&args.output, "labels, centroids and report are files")?;
    let labels_sidecar = sidecar::sidecar_path(&args.output);
    let centroids = cli::output::beside(&args.output, ".npy", ".centroids.npy");
    let mut files = cli::RunFiles::new().input_with_sidecar(&args.input);
    if let Some(sidecar) = &args.sidecar {
        files = files.input(sidecar);
    }
    files
        .output(&args.output)
        .output(&labels_sidecar)
        .output(&centroids)
        .output(sidecar::sidecar_path(&centroids))
        .output(cli::output::beside(&args.output, ".npy", ".report.json"))
        .check()?;
    cli::budget::at_most("--k", args.k as u64, MAX_K, "clusters")?;
    cli::budget::at_most("--max-iter", args.max_iter as u64, MAX_ITER, "Lloyd iterations")?;
    if let Some((rows, cols)) = cli::budget::matrix_shape(&args.input) {
        TOOL.check_budget(&args.common, Some(&args.output), &estimate(args, rows, cols)?)?;
    }
    let (matrix, source) =
        TOOL.read_matrix_input(&args.input, args.sidecar.as_deref(), "basis, rows and scene are unknown")?;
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
        seed: args.common.seed,
    };
    let pool = args.common.thread_pool()?;
    let threads = pool.current_num_threads();
    let progress = Progress::new(&TOOL, args.common.quiet, args.max_iter as u64, "iterations");
    progress.set_message(format!("K={} seeding", args.k));
    let t = Instant::now();
    let result = pool
        .install(|| {
            kmeans(&points, &config, &mut |p| match p {
                cluster::Progress::Seeded { .. } => progress.set_message(format!("K={} Lloyd", args.k)),
                cluster::Progress::Iteration { iteration, inertia, .. } => {
                    progress.set_position(iteration as u64);
                    progress.set_message(format!("K={} inertia {inertia:.6e}", args.k));
                }
            })
        })
        .flagged(flag_of)
        .with_context(|| format!("{}: cannot cluster", args.input.display()))?;
    let cluster_s = t.elapsed().as_secs_f64();
    progress.finish();

    let seconds = Seconds { read: read_s, cluster: cluster_s, total: start.elapsed().as_secs_f64() };
    write_outputs(args, &config, &source, &result, threads, seconds)?;
    TOOL.info(
        args.common.quiet,
        format_args!(
            "K={} {} iterations{} inertia {:.6e} ({:.4} of the total) in {cluster_s:.3} s on {threads} threads",
            result.k,
            result.iterations,
            if result.converged { "" } else { " (not converged)" },
            result.inertia,
            result.relative_inertia(),
        ),
    );
    Ok(())
}

/// Centroids, report and sidecars first, the labels last: a `make` target on LABELS.npy is
/// up to date only when everything beside it exists. All appear together or none does.
fn write_outputs(
    args: &Args,
    config: &KMeansConfig,
    source: &Sidecar,
    r: &KMeansResult,
    threads: usize,
    seconds: Seconds,
) -> Result<()> {
    let parameters = Parameters::new(config, r, args.input.clone(), source.kind);
    let make_sidecar = |kind: SidecarKind, shape: Option<[usize; 2]>| -> Result<Sidecar> {
        let fresh = TOOL.sidecar(kind);
        Ok(Sidecar {
            kind: fresh.kind,
            shape,
            parameters: to_map("parameters", &parameters)?,
            statistics: to_map("statistics", &Statistics::new(r, threads, seconds.cluster))?,
            command: fresh.command,
            created_by: fresh.created_by,
            ..source.clone()
        })
    };

    formats::atomic::all_or_nothing(|| -> Result<()> {
        let centroids_path = cli::output::beside(&args.output, ".npy", ".centroids.npy");
        npy::write_array(&centroids_path, &NpyArray { shape: vec![r.k, r.cols], data: r.centroids.clone() })?;
        sidecar::write(
            &sidecar::sidecar_path(&centroids_path),
            &make_sidecar(SidecarKind::ClusterCentroids, Some([r.k, r.cols]))?,
        )?;

        let report = Report::new(TOOL.created_by(), r, parameters.clone(), threads, seconds);
        write_json(&cli::output::beside(&args.output, ".npy", ".report.json"), "the report", &report)?;

        sidecar::write(&sidecar::sidecar_path(&args.output), &make_sidecar(SidecarKind::ClusterLabels, None)?)?;
        let labels: Vec<i32> = r.labels.iter().map(|&l| l as i32).collect();
        npy::write_array(&args.output, &NpyArray { shape: vec![labels.len()], data: labels })?;
        Ok(())
    })
}
