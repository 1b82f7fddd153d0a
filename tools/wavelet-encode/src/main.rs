//! `wavelet-encode`: compress a `cube:R` transport matrix into Haar wavelets (`haar:R`, CSR
//! `.npz` in scipy's layout), or project an environment map onto `haar:R` for inspection.
//! The algorithm lives in the library (`wavelet_encode`); this binary parses flags, opens the
//! files; the exit codes are `cli`'s (0 ok, 2 usage or runtime error).

use anyhow::{bail, Context, Result};
use clap::{Parser, ValueEnum};
use cli::provenance::{absolute, to_map};
use cli::Progress;
use formats::atomic::is_stdio;
use formats::basis::Basis;
use formats::cubemap::CubeMap;
use formats::envmap::LatLongMap;
use formats::npy::MatrixReader;
use formats::shard::{job_digest, ShardInfo};
use formats::sidecar::{self, Sidecar, SidecarKind};
use models::Lighting;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use wavelet_encode::parameters::{top_energy_fractions, LightingParameters};
use wavelet_encode::{encode_stream, EncodeConfig, KeepRule, Parameters, PriorPooling, Quantizer, Statistics};

const TOOL: cli::Tool = cli::tool!("wavelet-encode");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (after raytrace-transport's):
  # Haar wavelets of T.npy's cube:8 rows, the 32 largest terms per row (a scipy CSR .npz)
  wavelet-encode T.npy --keep-top 32 -o T.npz
  relight T.npz --env assets/envmaps/courtyard.exr -o relit_wavelet.exr
  # one shard of raytrace-transport --shard: a CSR shard of its rows, for shard-merge
  wavelet-encode T.0.npy --keep-top 32 -o T.0.npz";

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
#[command(name = TOOL.name, version, max_term_width = 100, after_help = EXAMPLES)]
struct Args {
    /// Input transport: a float32 `.npy` with 6R² columns (basis cube:R), or `-` for stdin.
    #[arg(value_name = "IN.npy|-", required_unless_present = "env")]
    input: Option<PathBuf>,

    /// The input's sidecar (default IN.npy.json; for `-`, the file the producer's --sidecar
    /// wrote, read after the stream's header and refused unless it is that stream's). Without
    /// one, R is taken from the columns and the output's sidecar records the rows and channels
    /// as unknown.
    #[arg(long, value_name = "FILE")]
    sidecar: Option<PathBuf>,

    /// Keep the N highest-ranked coefficients of each row.
    #[arg(long, value_name = "N", group = "keep")]
    keep_top: Option<usize>,

    /// Keep N coefficients per row on average: the N × rows highest-ranked coefficients of the
    /// whole matrix, so rows whose coefficients rank higher (that meet more of the expected
    /// light) keep more and the sum of the dropped scores² is the least for that total. The
    /// input is read twice (a threshold pass first): a file, not `-`.
    #[arg(long, value_name = "N", group = "keep")]
    keep_mean: Option<usize>,

    /// Keep, per row, the fewest highest-ranked coefficients holding fraction F ∈ (0, 1] of
    /// the row's energy.
    #[arg(long, value_name = "F", group = "keep", value_parser = cli::values::finite_f64)]
    keep_energy: Option<f64>,

    /// Keep every coefficient whose ranking score |c|·w is at least T.
    #[arg(long, value_name = "T", group = "keep", value_parser = cli::values::finite_f64)]
    threshold: Option<f64>,

    /// How a row's coefficients are ranked: `magnitude` (|c|), `area` (|c| × the support's
    /// solid angle), `lighting` (|c| × the RMS lighting coefficient over the --lighting maps).
    #[arg(long, value_enum, default_value_t = Weight::Magnitude)]
    weight: Weight,

    /// Environment maps (lat-long EXR/HDR) whose expected lighting ranks coefficients for
    /// `--weight lighting`; repeat for several.
    #[arg(long, value_name = "ENV.exr")]
    lighting: Vec<PathBuf>,

    /// With `--weight lighting`: which coefficients share a lighting second moment:
    /// `coefficient` (each its own: exact for the --lighting maps, blind where they are dark),
    /// `level` (pooled over each wavelet level: how much light each scale carries, wherever it
    /// sits), `face-level` (per level, the top, bottom and side faces apart).
    #[arg(long, value_enum, default_value_t = Pooling::Coefficient)]
    lighting_pool: Pooling,

    /// With `--weight lighting`: each --lighting map also counts turned by k·360°/N about +Y,
    /// k = 1 … N−1 (relight --rotate-y turns maps so), so its sources rank coefficients at
    /// every azimuth, not only where that map put them; at most 360.
    #[arg(long, value_name = "N", default_value_t = 1)]
    lighting_rotations: u32,

    /// Quantise kept values uniformly with a per-row step (max|c| / (2^(BITS−1) − 1)),
    /// BITS in 6..=16.
    #[arg(long, value_name = "BITS")]
    quantize: Option<u32>,

    /// Store the quantised matrix packed: u16 column indices, i8 levels and one f32 step per
    /// row (`row_step`), 3 bytes per kept value instead of 8; needs --quantize 6..=8 and at
    /// most 65536 columns (cube:64). scipy reads it as
    /// `diags(np.load(f)["row_step"]) @ load_npz(f).astype(np.float32)`; relight reads either.
    #[arg(long, requires = "quantize")]
    packed: bool,

    /// With --quantize: one step per row (`row`), or one per row and wavelet level (`level`:
    /// 7 steps a row at cube:64, so a row's fine coefficients are not rounded by its coarse
    /// ones' step), or one per row, face and level (`face-level`: 42 steps a row at cube:64).
    #[arg(long, value_enum, default_value_t = QuantizeScale::Row, requires = "quantize")]
    quantize_scale: QuantizeScale,

    /// Noise-aware threshold: never keep a coefficient below K × the row's noise level σ
    /// (σ = median |finest-level detail| / 0.6745, Donoho and Johnstone 1994), so kept slots
    /// are not spent on Monte Carlo noise.
    #[arg(long, value_name = "K", value_parser = cli::values::finite_f64)]
    noise_floor: Option<f64>,

    /// Dense input per chunk, in MiB (the memory bound of the stream); at most 4096. The run
    /// says how many bytes it will write and hold, and is refused above the free disk, the
    /// memory available or --max-bytes.
    #[arg(long, default_value_t = 32)]
    chunk_mib: usize,

    /// Environment map (lat-long EXR/HDR) to project onto `haar:R` instead of encoding a
    /// transport (needs --basis).
    #[arg(long, value_name = "ENV.exr", conflicts_with_all = ["input", "keep"])]
    env: Option<PathBuf>,

    /// With --env: the cube resolution, `cube:R`.
    #[arg(long, requires = "env")]
    basis: Option<String>,

    // `--seed` (the encoding is deterministic: recorded only), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,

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

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum QuantizeScale {
    Row,
    Level,
    FaceLevel,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Pooling {
    Coefficient,
    Level,
    FaceLevel,
}

impl Pooling {
    fn prior(self) -> PriorPooling {
        match self {
            Pooling::Coefficient => PriorPooling::Coefficient,
            Pooling::Level => PriorPooling::Level,
            Pooling::FaceLevel => PriorPooling::FaceLevel,
        }
    }
}

impl Weight {
    fn name(self) -> &'static str {
        match self {
            Weight::Magnitude => "magnitude",
            Weight::Area => "area",
            Weight::Lighting => "lighting",
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}

fn run(args: &Args) -> Result<()> {
    cli::output::refuse_stdout(&args.output, "the output is a zip archive (or a small .npy with --env)")?;
    // Flags that only mean something with another one are refused rather than ignored.
    if args.basis.is_some() && args.env.is_none() {
        bail!("--basis is the cube resolution of --env's projection; a transport's basis comes from its sidecar (or its 6R² columns)");
    }
    if !args.lighting.is_empty() && args.weight != Weight::Lighting {
        bail!("--lighting maps rank coefficients only with --weight lighting");
    }
    if !(1..=360).contains(&args.lighting_rotations) {
        bail!("--lighting-rotations {}: give 1 to 360 turns", args.lighting_rotations);
    }
    if args.lighting_rotations > 1 && args.weight != Weight::Lighting {
        bail!("--lighting-rotations turns the --lighting maps: it needs --weight lighting");
    }
    if args.lighting_pool != Pooling::Coefficient && args.weight != Weight::Lighting {
        bail!("--lighting-pool pools the --lighting maps' prior: it needs --weight lighting");
    }
    let mut files = cli::RunFiles::new();
    for input in args.input.iter().chain(&args.env).chain(&args.lighting) {
        files = files.input_with_sidecar(input);
    }
    if let Some(sidecar) = &args.sidecar {
        files = files.input(sidecar);
    }
    files.output(&args.output).output(sidecar::sidecar_path(&args.output)).check()?;
    cli::budget::at_most("--chunk-mib", args.chunk_mib as u64, MAX_CHUNK_MIB, "MiB of dense input per chunk")?;
    let pool = args.common.thread_pool()?;
    let threads = pool.current_num_threads();
    match (&args.env, &args.input) {
        (Some(env), _) => encode_env(args, env),
        (None, Some(input)) => pool.install(|| encode_transport(args, input, threads)),
        (None, None) => bail!("give a transport IN.npy (or -), or --env ENV.exr"),
    }
}

// ---- --env: lighting coefficients ---------------------------------------------------------

fn encode_env(args: &Args, env: &Path) -> Result<()> {
    let Some(basis) = &args.basis else { bail!("--env needs --basis cube:R (the cube resolution)") };
    let resolution = match basis.parse::<Basis>().with_context(|| format!("--basis {basis}"))? {
        Basis::Cube { resolution } => resolution,
        other => bail!("--basis {other}: the lighting is projected from a cube map, give cube:R"),
    };
    // Coefficients: 6R² × 3 float32; the cube map and its transform in memory.
    let coefficients = 6 * (resolution as u64).pow(2) * 3 * 4;
    let estimate =
        cli::Estimate::new(format!("--basis ({basis})")).write(coefficients + (64 << 10)).hold(coefficients * 4);
    TOOL.check_budget(&args.common, Some(&args.output), &estimate)?;
    let lighting = project_env(env, resolution)?;
    let array = lighting.to_array();
    let out = Sidecar {
        basis: Some(Basis::Haar { resolution }),
        channels: 3,
        shape: Some([array.shape[0], 3]),
        parameters: to_map("parameters", &LightingParameters { env: absolute(env) })?,
        statistics: to_map("statistics", &top_energy_fractions(&lighting))?,
        ..TOOL.sidecar(SidecarKind::Lighting)
    };
    // The coefficients and their sidecar appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        formats::npy::write_array(&args.output, &array).context("cannot write the lighting coefficients")?;
        sidecar::write(&sidecar::sidecar_path(&args.output), &out)?;
        Ok(())
    })
}

fn project_env(env: &Path, resolution: usize) -> Result<Lighting> {
    let map = LatLongMap::read(env).context("cannot read the environment map")?;
    Ok(Lighting::haar(&CubeMap::from_latlong(&map, resolution)))
}

// ---- transport encoding -------------------------------------------------------------------

fn keep_rule(args: &Args) -> Result<KeepRule> {
    let (rule, flag) = match (args.keep_top, args.keep_energy, args.threshold, args.keep_mean) {
        (Some(n), None, None, None) => (KeepRule::Top(n), "--keep-top"),
        (None, Some(f), None, None) => (KeepRule::Energy(f), "--keep-energy"),
        (None, None, Some(t), None) => (KeepRule::Threshold(t), "--threshold"),
        // The threshold itself comes from the first pass (`mean_budget`); N = 0 keeps nothing.
        (None, None, None, Some(n)) => (KeepRule::Top(n), "--keep-mean"),
        _ => bail!("give exactly one of --keep-top N, --keep-mean N, --keep-energy F, --threshold T"),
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
                    bail!(
                        "{name}: mismatch: basis cube:{resolution} has {} columns, the matrix {cols}",
                        6 * resolution * resolution
                    );
                }
                return Ok(resolution);
            }
            Some(Basis::Haar { .. }) => bail!("{name}: already in the haar basis (kind {})", side.kind),
            Some(other) => {
                bail!("{name}: basis {other}: wavelet-encode transforms cube:R transport (make it with --basis cube:R)")
            }
            None => {}
        }
    }
    let resolution = (cols / 6).isqrt();
    let basis = Basis::Cube { resolution };
    if !cols.is_multiple_of(6) || 6 * resolution * resolution != cols || basis.validate().is_err() {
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
            let n = args.lighting_rotations;
            let mut maps = Vec::new();
            for env in &args.lighting {
                let map = LatLongMap::read(env).with_context(|| format!("--lighting {}", env.display()))?;
                for k in 0..n {
                    let turned = if k == 0 { map.clone() } else { map.rotated_y(f64::from(k) * 360.0 / f64::from(n)) };
                    maps.push(Lighting::haar(&CubeMap::from_latlong(&turned, resolution)));
                }
            }
            Some(wavelet_encode::pooled_lighting_prior(&maps, resolution, args.lighting_pool.prior())?)
        }
    })
}

/// The largest `--chunk-mib`.
const MAX_CHUNK_MIB: u64 = 4096;

/// What encoding a `rows` × `cols` transport writes and holds: the CSR matrix (a 4-byte value
/// and a 4-byte index per kept coefficient, at most --keep-top or every column per row, plus
/// the row pointers), held until it is written, and two dense chunks in flight.
fn transport_estimate(args: &Args, rows: u64, cols: u64) -> Result<cli::Estimate> {
    let kept = args.keep_top.or(args.keep_mean).map_or(cols, |k| (k as u64).min(cols));
    let csr = cli::Factor::product("--keep-top", &[("rows", rows), ("kept", kept), ("bytes", 8)])?
        .value
        .saturating_add(rows.saturating_mul(8));
    let chunks = (args.chunk_mib.max(1) as u64) << 21;
    let flags = format!("the keep rule or --chunk-mib ({}) (the input is {rows} × {cols})", args.chunk_mib);
    Ok(cli::Estimate::new(flags).write(csr.saturating_add(64 << 10)).hold(csr).hold(chunks))
}

fn encode_transport(args: &Args, input: &Path, threads: usize) -> Result<()> {
    let rule = keep_rule(args)?;
    if args.keep_mean.is_some() && is_stdio(input) {
        bail!("--keep-mean reads the input twice (a threshold pass, then the encoding): give a file, not -");
    }
    let quantizer = args.quantize.map(Quantizer::new).transpose().context("--quantize")?;
    if args.packed && args.quantize.is_some_and(|b| b > 8) {
        bail!("--packed stores i8 levels: give --quantize 6..=8 (not {})", args.quantize.unwrap_or(0));
    }
    if let Some(k) = args.noise_floor {
        if k < 0.0 {
            bail!("--noise-floor {k}: must be at least 0 (a multiple of the row's noise level)");
        }
    }
    let start = Instant::now();
    // Open the stream first: a producer writes its sidecar before the first byte of data, and
    // the sidecar must carry the id of the stream's header (formats::stream): a stale one of an
    // earlier run is refused.
    let mut reader = MatrixReader::open(input).context("cannot read the transport")?;
    let (rows, cols) = (reader.rows(), reader.cols());
    let paired = |p: &Path| sidecar::read_paired(p, input, reader.stream_id(), rows, cols);
    let input_sidecar = match (&args.sidecar, is_stdio(input)) {
        (Some(p), _) => Some(paired(p)?),
        (None, true) => None,
        (None, false) => {
            let p = sidecar::sidecar_path(input);
            if p.exists() {
                Some(paired(&p)?)
            } else {
                None
            }
        }
    };
    if input_sidecar.is_none() {
        let hint =
            if reader.stream_id().is_some() { " (its producer wrote one: give it with --sidecar FILE)" } else { "" };
        TOOL.warn(format_args!("{}: no sidecar{hint}; R from the columns, rows and channels unknown", input.display()));
    }
    let resolution = input_resolution(input, input_sidecar.as_ref(), rows, cols)?;
    if args.packed && cols > 1 << 16 {
        bail!("--packed stores u16 column indices: {cols} columns (cube:{resolution}) do not fit 65536");
    }
    TOOL.check_budget(&args.common, Some(&args.output), &transport_estimate(args, rows as u64, cols as u64)?)?;
    let mut config = EncodeConfig {
        resolution,
        rule,
        weights: ranking_weights(args, resolution)?,
        quantizer,
        noise_floor: args.noise_floor,
        quantize_groups: match args.quantize_scale {
            QuantizeScale::Row => None,
            QuantizeScale::Level => Some(wavelet_encode::encode::face_level_groups(resolution, false)),
            QuantizeScale::FaceLevel => Some(wavelet_encode::encode::face_level_groups(resolution, true)),
        },
        chunk_rows: EncodeConfig::chunk_rows_for(args.chunk_mib.max(1) << 20, resolution),
    };

    if let Some(mean) = args.keep_mean {
        // The first of the two passes: the one threshold that keeps at most mean × rows.
        let mut first = MatrixReader::open(input).context("cannot read the transport")?;
        let found = wavelet_encode::mean_budget(&mut first, &config, mean)
            .with_context(|| format!("{}: --keep-mean {mean}", input.display()))?;
        config.rule = KeepRule::Threshold(f64::from(found.threshold));
        TOOL.info(
            args.common.quiet,
            format_args!(
                "--keep-mean {mean}: threshold {:e} keeps {} of {} non-zero coefficients",
                found.threshold, found.kept, found.nonzero
            ),
        );
    }
    let progress = Progress::new(&TOOL, args.common.quiet, rows as u64, "rows");
    let (csr, stats) = encode_stream(&mut reader, &config, &|done| progress.set_position(done as u64))
        .with_context(|| format!("{}: cannot encode", input.display()))?;
    progress.finish();
    let seconds = start.elapsed().as_secs_f64();

    // The transport and its sidecar appear together or not at all; the sidecar records the
    // archive's size, read from its (staged) file.
    let npz_bytes = formats::atomic::all_or_nothing(|| -> Result<u64> {
        if args.packed {
            // Every kept value is a level × its row's step (the quantiser wrote them so).
            let packed = formats::sparse::PackedCsr::pack(&csr, &stats.row_steps, config.quantize_groups.as_deref())
                .context("internal: the quantised rows do not pack into i8 levels")?;
            packed.write(&args.output).context("cannot write the compressed transport")?;
        } else {
            formats::schema::wavelet::write_transport(&args.output, &csr)
                .context("cannot write the compressed transport")?;
        }
        let npz_bytes = formats::atomic::written_len(&args.output)?;
        let mut parameters = Parameters::new(
            &config,
            args.weight.name(),
            input.to_path_buf(),
            args.common.seed,
            input_sidecar.is_some(),
        );
        if args.weight == Weight::Lighting {
            parameters.lighting = Some(args.lighting.clone());
            if args.lighting_rotations > 1 {
                parameters.lighting_rotations = Some(args.lighting_rotations);
            }
            if args.lighting_pool != Pooling::Coefficient {
                parameters.lighting_pool = Some(args.lighting_pool.prior().name());
            }
        }
        // A transport shard encodes into a CSR shard of the same rows (shard-merge concatenates
        // them, so the dense matrix never exists anywhere): the input's job digest goes into the
        // parameters, which the encoding's own job digest covers.
        let input_shard = input_sidecar.as_ref().and_then(|s| s.shard.clone());
        if let Some(q) = parameters.quantization.as_mut() {
            q.scale = match args.quantize_scale {
                QuantizeScale::Row => None,
                QuantizeScale::Level => Some("level"),
                QuantizeScale::FaceLevel => Some("face-level"),
            };
            if args.packed {
                q.scheme = "uniform, step max|c|/(2^(bits-1)-1) per row (or per row and group); stored as i8 levels";
            }
        }
        if args.packed {
            parameters.layout = Some("packed: indices <u2, data |i1 levels, row_step <f4 per row");
        }
        parameters.noise_floor = args.noise_floor;
        parameters.keep_mean = args.keep_mean;
        parameters.input_job = input_shard.as_ref().map(|s| s.job.clone());
        let mut statistics = Statistics::new(&stats, &config, [rows, cols], npz_bytes, seconds, threads);
        statistics.below_noise_floor = args.noise_floor.map(|_| stats.below_noise);
        // The rows, channels and scene are the input's; a bare stream's are unknown.
        let base = input_sidecar.unwrap_or_else(|| TOOL.sidecar(SidecarKind::Matrix));
        let mut out = Sidecar {
            basis: Some(Basis::Haar { resolution: config.resolution }),
            rows: base.rows,
            channels: base.channels,
            albedo_applied: base.albedo_applied,
            scene: base.scene,
            shape: Some([rows, cols]),
            parameters: to_map("parameters", &parameters)?,
            statistics: to_map("statistics", &statistics)?,
            ..TOOL.sidecar(SidecarKind::WaveletTransport)
        };
        if let Some(input_shard) = input_shard {
            out.shard = Some(ShardInfo {
                job: job_digest(&out),
                content_hash: formats::atomic::written_digest(&args.output)?,
                ..input_shard
            });
        }
        sidecar::write(&sidecar::sidecar_path(&args.output), &out)?;
        Ok(npz_bytes)
    })?;
    TOOL.info(
        args.common.quiet,
        format_args!(
            "{rows} rows, {:.1} kept/row, energy kept {:.6}, relative error {:.3e}, {} → {} bytes ({:.1}×), {:.0} rows/s",
            stats.nnz as f64 / rows.max(1) as f64,
            stats.kept_energy_fraction(),
            stats.relative_error(),
            rows * cols * 4,
            npz_bytes,
            (rows * cols * 4) as f64 / npz_bytes as f64,
            rows as f64 / seconds
        ),
    );
    Ok(())
}
