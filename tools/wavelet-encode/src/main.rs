//! `wavelet-encode`: compress a `cube:R` transport matrix into Haar wavelets (`haar:R`, CSR
//! `.npz` in scipy's layout), or project an environment map onto `haar:R` for inspection.
//! The algorithm lives in the library (`wavelet_encode`); this binary parses flags, opens the
//! files, and maps errors to exit codes (0 ok, 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use formats::atomic::is_stdio;
use formats::basis::Basis;
use formats::cubemap::CubeMap;
use formats::envmap::LatLongMap;
use formats::npy::MatrixReader;
use formats::sidecar::{self, Sidecar, SidecarKind};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use models::Lighting;
use wavelet_encode::{encode_stream, EncodeConfig, EncodeStatistics, KeepRule, Quantizer};

const TOOL: &str = "wavelet-encode";

/// Compress a cube-map transport matrix into per-face Haar wavelets (Ng et al. 2003): each
/// row is transformed to the orthonormal non-standard Haar basis `haar:R`, only its
/// significant coefficients are kept (and optionally quantised), and the result is written
/// as a CSR `.npz` (scipy layout) with a JSON sidecar of kept-energy statistics.
///
/// Rows are streamed in chunks (file or `-` for stdin), so memory is one chunk plus the kept
/// entries, not the dense matrix.
///
/// With `--env ENV.exr --basis cube:R` it instead writes the environment's `haar:R`
/// lighting coefficients, a float32 `.npy` of shape (6R², 3).
#[derive(Parser, Debug)]
#[command(name = TOOL, version, max_term_width = 100)]
struct Args {
    /// Input transport: a float32 `.npy` with 6R² columns (basis cube:R), or `-` for stdin.
    #[arg(value_name = "IN.npy|-", required_unless_present = "env")]
    input: Option<PathBuf>,

    /// The input's sidecar (default IN.npy.json; for `-`, the file the producer's --sidecar
    /// wrote, read after the stream's header). Without one, R is taken from the columns and
    /// the output's sidecar records the rows and channels as unknown.
    #[arg(long, value_name = "FILE")]
    sidecar: Option<PathBuf>,

    /// Keep the N highest-ranked coefficients of each row.
    #[arg(long, value_name = "N", group = "keep")]
    keep_top: Option<usize>,

    /// Keep, per row, the fewest highest-ranked coefficients holding fraction F ∈ (0, 1] of
    /// the row's energy.
    #[arg(long, value_name = "F", group = "keep")]
    keep_energy: Option<f64>,

    /// Keep every coefficient whose ranking score |c|·w is at least T.
    #[arg(long, value_name = "T", group = "keep")]
    threshold: Option<f64>,

    /// How a row's coefficients are ranked: `magnitude` (|c|), `area` (|c| × the support's
    /// solid angle), `lighting` (|c| × the RMS lighting coefficient over the --lighting maps).
    #[arg(long, value_enum, default_value_t = Weight::Magnitude)]
    weight: Weight,

    /// Environment maps (lat-long EXR/HDR) whose expected lighting ranks coefficients for
    /// `--weight lighting`; repeat for several.
    #[arg(long, value_name = "ENV.exr")]
    lighting: Vec<PathBuf>,

    /// Quantise kept values uniformly with a per-row step (max|c| / (2^(BITS−1) − 1)),
    /// BITS in 6..=16.
    #[arg(long, value_name = "BITS")]
    quantize: Option<u32>,

    /// Dense input per chunk, in MiB (the memory bound of the stream).
    #[arg(long, default_value_t = 32)]
    chunk_mib: usize,

    /// Environment map (lat-long EXR/HDR) to project onto `haar:R` instead of encoding a
    /// transport (needs --basis).
    #[arg(long, value_name = "ENV.exr", conflicts_with_all = ["input", "keep"])]
    env: Option<PathBuf>,

    /// With --env: the cube resolution, `cube:R`.
    #[arg(long, requires = "env")]
    basis: Option<String>,

    /// Accepted for uniformity with the other tools; the encoding is deterministic.
    #[arg(long, default_value_t = 0)]
    seed: u64,

    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,

    /// No progress bar and no summary line.
    #[arg(long)]
    quiet: bool,

    /// Output: `.npz` (CSR) for a transport, `.npy` for --env. Its sidecar is OUT.json.
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    output: PathBuf,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Weight {
    Magnitude,
    Area,
    Lighting,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{TOOL}: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<()> {
    if is_stdio(&args.output) {
        bail!("-o -: the output is a zip archive (or a small .npy with --env), give a file name");
    }
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().context("starting worker threads")?;
    match (&args.env, &args.input) {
        (Some(env), _) => encode_env(args, env),
        (None, Some(input)) => pool.install(|| encode_transport(args, input, threads)),
        (None, None) => bail!("give a transport IN.npy (or -), or --env ENV.exr"),
    }
}

fn command_line() -> Vec<String> {
    std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect()
}

fn created_by() -> String {
    format!("{TOOL} {}", env!("CARGO_PKG_VERSION"))
}

// ---- --env: lighting coefficients ---------------------------------------------------------

fn encode_env(args: &Args, env: &Path) -> Result<()> {
    let Some(basis) = &args.basis else { bail!("--env needs --basis cube:R (the cube resolution)") };
    let resolution = match basis.parse::<Basis>().with_context(|| format!("--basis {basis}"))? {
        Basis::Cube { resolution } => resolution,
        other => bail!("--basis {other}: the lighting is projected from a cube map, give cube:R"),
    };
    let lighting = project_env(env, resolution)?;
    let array = lighting.to_array();
    formats::npy::write_array(&args.output, &array).context("cannot write the lighting coefficients")?;

    // How much of the lighting's energy its K largest coefficients hold: how sparse it is.
    let mut energies: Vec<f64> =
        lighting.iter_rgb().map(|v| v.iter().map(|&c| (c as f64).powi(2)).sum()).collect();
    energies.sort_unstable_by(|a, b| b.total_cmp(a));
    let total: f64 = energies.iter().sum();
    let mut statistics = Map::new();
    for k in [10, 20, 50, 100, 200, 500, 1000] {
        let kept: f64 = energies.iter().take(k).sum();
        statistics.insert(format!("energy_fraction_top_{k}"), json!(if total > 0.0 { kept / total } else { 1.0 }));
    }
    let mut parameters = Map::new();
    parameters.insert("env".into(), json!(std::path::absolute(env)?));
    let out = Sidecar {
        kind: SidecarKind::Lighting,
        basis: Some(Basis::Haar { resolution }),
        rows: None,
        channels: 3,
        albedo_applied: false,
        scene: None,
        shape: Some([array.shape[0], 3]),
        parameters,
        statistics,
        command: command_line(),
        created_by: created_by(),
    };
    sidecar::write(&sidecar::sidecar_path(&args.output), &out)?;
    Ok(())
}

fn project_env(env: &Path, resolution: usize) -> Result<Lighting> {
    let map = LatLongMap::read(env).context("cannot read the environment map")?;
    Ok(Lighting::haar(&CubeMap::from_latlong(&map, resolution)))
}

// ---- transport encoding -------------------------------------------------------------------

fn keep_rule(args: &Args) -> Result<KeepRule> {
    let (rule, flag) = match (args.keep_top, args.keep_energy, args.threshold) {
        (Some(n), None, None) => (KeepRule::Top(n), "--keep-top"),
        (None, Some(f), None) => (KeepRule::Energy(f), "--keep-energy"),
        (None, None, Some(t)) => (KeepRule::Threshold(t), "--threshold"),
        _ => bail!("give exactly one of --keep-top N, --keep-energy F, --threshold T"),
    };
    rule.validate().context(flag)?;
    Ok(rule)
}

/// The cube resolution of the input: from its sidecar's basis, else from 6R² columns.
fn input_resolution(input: &Path, side: Option<&Sidecar>, rows: usize, cols: usize) -> Result<usize> {
    let name = input.display();
    if let Some(side) = side {
        if let Some(shape) = side.shape {
            if shape != [rows, cols] {
                bail!("{name}: mismatch: the sidecar says {shape:?}, the matrix is [{rows}, {cols}]");
            }
        }
        match side.basis {
            Some(Basis::Cube { resolution }) => {
                if 6 * resolution * resolution != cols {
                    bail!("{name}: mismatch: basis cube:{resolution} has {} columns, the matrix {cols}", 6 * resolution * resolution);
                }
                return Ok(resolution);
            }
            Some(Basis::Haar { .. }) => bail!("{name}: already in the haar basis (kind {})", side.kind),
            Some(other) => bail!("{name}: basis {other}: wavelet-encode transforms cube:R transport (make it with --basis cube:R)"),
            None => {}
        }
    }
    let resolution = (cols / 6).isqrt();
    let basis = Basis::Cube { resolution };
    if cols % 6 != 0 || 6 * resolution * resolution != cols || basis.validate().is_err() {
        bail!("{name}: {cols} columns are not a cube map (6·R², R a power of two ≥ 4)");
    }
    Ok(resolution)
}

fn ranking_weights(args: &Args, resolution: usize) -> Result<Option<Vec<f32>>> {
    Ok(match args.weight {
        Weight::Magnitude => None,
        Weight::Area => Some(formats::haar::support_solid_angles(resolution).into_iter().map(|w| w as f32).collect()),
        Weight::Lighting => {
            if args.lighting.is_empty() {
                bail!("--weight lighting needs at least one --lighting ENV.exr");
            }
            let maps = args.lighting.iter().map(|e| project_env(e, resolution)).collect::<Result<Vec<_>>>()?;
            Some(wavelet_encode::lighting_prior(&maps)?)
        }
    })
}

fn encode_transport(args: &Args, input: &Path, threads: usize) -> Result<()> {
    let rule = keep_rule(args)?;
    let quantizer = args.quantize.map(Quantizer::new).transpose()?;
    let start = Instant::now();
    // Open the stream first: a producer writes its sidecar before the first byte of data.
    let mut reader = MatrixReader::open(input).context("cannot read the transport")?;
    let input_sidecar = match (&args.sidecar, is_stdio(input)) {
        (Some(p), _) => Some(sidecar::read(p)?),
        (None, true) => None,
        (None, false) => {
            let p = sidecar::sidecar_path(input);
            if p.exists() { Some(sidecar::read(&p)?) } else { None }
        }
    };
    if input_sidecar.is_none() && !args.quiet {
        eprintln!("{TOOL}: warning: {}: no sidecar; R from the columns, rows and channels unknown", input.display());
    }
    let (rows, cols) = (reader.rows(), reader.cols());
    let resolution = input_resolution(input, input_sidecar.as_ref(), rows, cols)?;
    let config = EncodeConfig {
        resolution,
        rule,
        weights: ranking_weights(args, resolution)?,
        quantizer,
        chunk_rows: EncodeConfig::chunk_rows_for(args.chunk_mib.max(1) << 20, resolution),
    };

    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::with_draw_target(Some(rows as u64), ProgressDrawTarget::stderr()) };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} rows {per_sec} eta {eta}")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_prefix(TOOL);
    let (csr, stats) = encode_stream(&mut reader, &config, &|done| bar.set_position(done as u64))
        .with_context(|| format!("{}: cannot encode", input.display()))?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();

    formats::schema::wavelet::write_transport(&args.output, &csr).context("cannot write the compressed transport")?;
    let npz_bytes = std::fs::metadata(&args.output).with_context(|| format!("{}", args.output.display()))?.len();
    let out = output_sidecar(args, input, input_sidecar, &config, &stats, [rows, cols], npz_bytes, seconds, threads);
    sidecar::write(&sidecar::sidecar_path(&args.output), &out)?;
    if !args.quiet {
        eprintln!(
            "{TOOL}: {rows} rows, {:.1} kept/row, energy kept {:.6}, relative error {:.3e}, {} → {} bytes ({:.1}×), {:.0} rows/s",
            stats.nnz as f64 / rows.max(1) as f64,
            stats.kept_energy_fraction(),
            stats.relative_error(),
            rows * cols * 4,
            npz_bytes,
            (rows * cols * 4) as f64 / npz_bytes as f64,
            rows as f64 / seconds
        );
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn output_sidecar(
    args: &Args,
    input: &Path,
    input_sidecar: Option<Sidecar>,
    config: &EncodeConfig,
    stats: &EncodeStatistics,
    shape: [usize; 2],
    npz_bytes: u64,
    seconds: f64,
    threads: usize,
) -> Sidecar {
    let [rows, cols] = shape;
    let mut parameters = Map::new();
    let keep = match config.rule {
        KeepRule::Top(n) => json!({ "rule": "top", "n": n }),
        KeepRule::Energy(f) => json!({ "rule": "energy", "fraction": f }),
        KeepRule::Threshold(t) => json!({ "rule": "threshold", "t": t }),
    };
    parameters.insert("keep".into(), keep);
    parameters.insert("weight".into(), json!(format!("{:?}", args.weight).to_lowercase()));
    if args.weight == Weight::Lighting {
        parameters.insert("lighting".into(), json!(args.lighting));
    }
    parameters.insert("decomposition".into(), json!("non-standard"));
    let quantization = match config.quantizer {
        Some(q) => json!({
            "scheme": "uniform, per-row step max|c|/(2^(bits-1)-1); data stored dequantised as float32",
            "bits": q.bits(),
            "max_abs_error": "step/2 per value",
        }),
        None => Value::Null,
    };
    parameters.insert("quantization".into(), quantization);
    parameters.insert("input".into(), json!(input));
    parameters.insert("seed".into(), json!(args.seed));
    if input_sidecar.is_none() {
        parameters.insert("unknown".into(), json!(["rows", "channels", "albedo_applied", "scene"]));
    }

    // A packed layout would store b-bit values (f32 without quantisation), u16 column indices
    // when the columns fit, u32 row offsets, and one f32 step per row when quantised.
    let value_bytes = config.quantizer.map_or(4.0, |q| q.bits() as f64 / 8.0);
    let index_bytes = if cols <= 1 << 16 { 2.0 } else { 4.0 };
    let steps = if config.quantizer.is_some() { 4.0 * rows as f64 } else { 0.0 };
    let packed = stats.nnz as f64 * (value_bytes + index_bytes) + 4.0 * (rows + 1) as f64 + steps;
    let dense_bytes = (rows * cols * 4) as f64;
    let statistics = json!({
        "rows": rows,
        "nnz": stats.nnz,
        "nnz_per_row": stats.nnz as f64 / rows.max(1) as f64,
        "kept_coefficient_fraction": stats.nnz as f64 / (rows * cols).max(1) as f64,
        "kept_energy_fraction": stats.kept_energy_fraction(),
        "row_kept_energy_fraction_min": stats.min_row_kept_fraction,
        "row_kept_energy_fraction_mean": stats.mean_row_kept_fraction(),
        "relative_frobenius_error": stats.relative_error(),
        "row_relative_error_rms": stats.row_relative_error_rms(),
        "max_quantization_step": stats.max_quantization_step,
        "dense_f32_bytes": dense_bytes,
        "npz_bytes": npz_bytes,
        "compression_ratio": dense_bytes / npz_bytes as f64,
        "packed_bytes_estimate": packed,
        "packed_compression_ratio": dense_bytes / packed,
        "seconds": seconds,
        "rows_per_second": rows as f64 / seconds,
        "threads": threads,
    });
    let Value::Object(statistics) = statistics else { unreachable!("a json! object") };
    let base = input_sidecar.unwrap_or(Sidecar {
        kind: SidecarKind::Matrix,
        basis: None,
        rows: None,
        channels: 1,
        albedo_applied: false,
        scene: None,
        shape: None,
        parameters: Map::new(),
        statistics: Map::new(),
        command: Vec::new(),
        created_by: String::new(),
    });
    Sidecar {
        kind: SidecarKind::WaveletTransport,
        basis: Some(Basis::Haar { resolution: config.resolution }),
        rows: base.rows,
        channels: base.channels,
        albedo_applied: base.albedo_applied,
        scene: base.scene,
        shape: Some(shape),
        parameters,
        statistics,
        command: command_line(),
        created_by: created_by(),
    }
}
