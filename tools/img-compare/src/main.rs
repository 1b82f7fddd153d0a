//! `img-compare TEST REFERENCE [--test-minus IMAGE] [--minus IMAGE] [--mask MASK]
//! [--max-rel-rmse X] [--side-by-side PNG]`: prints the relative RMSE
//! inside the mask; exit 0 within tolerance, 1 above it, 2 on error (`cli`'s exit codes).

use anyhow::{Context, Result};
use clap::Parser;
use cli::Status;
use formats::image::{read_rgb, write_exr};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const TOOL: cli::Tool = cli::tool!("img-compare");

/// Shown after --help; tests/examples.rs runs every command in it, so each stays true.
const EXAMPLES: &str = "Examples (after relight's and mc-render's):
  img-compare relit.exr ref.exr
  # inside the reference's mask; exit 1 above 50 % relative RMSE; a figure beside
  img-compare relit.exr ref.exr --mask assets/refs/bunny_mask.exr --max-rel-rmse 0.5 \\
      --side-by-side fig.png";

/// Relative RMSE of a render against a reference inside a mask (RMSE over the mask pixels'
/// RGB / mean reference value). A reference at an integer multiple of the test's resolution is
/// box-reduced to it first (exact for box-filtered renders).
#[derive(Parser, Debug)]
#[command(name = TOOL.name, version, about, after_help = EXAMPLES)]
struct Args {
    /// The image under test (EXR or HDR).
    test: PathBuf,
    /// The reference image.
    reference: PathBuf,
    /// Compare against REFERENCE − IMAGE (IMAGE at REFERENCE's resolution), e.g. an indirect
    /// render against a full global-illumination reference minus its direct-only render.
    #[arg(long, value_name = "IMAGE")]
    minus: Option<PathBuf>,
    /// Take TEST − IMAGE (IMAGE at TEST's resolution) as the image under test, e.g. the light
    /// that bounces add: a 3-bounce render minus its 0-bounce render.
    #[arg(long, value_name = "IMAGE")]
    test_minus: Option<PathBuf>,
    /// Mask EXR: compare where R ≥ ½.
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Exit with status 1 if the relative RMSE exceeds this.
    #[arg(long, value_parser = cli::values::finite_f64)]
    max_rel_rmse: Option<f64>,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a PNG figure: the test image | the reference (at the test's resolution, after
    /// --minus/--test-minus), both at --exposure.
    #[arg(long, value_name = "PNG")]
    side_by_side: Option<PathBuf>,
    /// Exposure of the --side-by-side figure, in stops (2 is ×4).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = cli::values::finite_f32)]
    exposure: f32,
    /// Write PREFIX.test.exr and PREFIX.ref.exr: both at the test's resolution, zero outside
    /// the mask, for `idiff`.
    #[arg(long, value_name = "PREFIX")]
    write_masked: Option<PathBuf>,
    // `--seed` (the comparison draws no random numbers), `--threads`, `--quiet`.
    #[command(flatten)]
    common: cli::CommonArgs,
}

fn run(args: &Args) -> Result<Status> {
    if let Some(max) = args.max_rel_rmse.filter(|m| *m < 0.0) {
        anyhow::bail!("--max-rel-rmse {max}: a relative RMSE is never negative, so every comparison would fail");
    }
    let mut files = cli::RunFiles::new().input(&args.test).input(&args.reference);
    for input in args.minus.iter().chain(&args.test_minus).chain(&args.mask) {
        files = files.input(input);
    }
    let masked = args.write_masked.as_deref().map(masked_images);
    for output in args.json.iter().chain(&args.side_by_side).chain(masked.iter().flatten()) {
        files = files.output(output);
    }
    files.check()?;
    let pool = args.common.thread_pool()?;
    pool.install(|| compare(args))
}

/// `--write-masked PREFIX`: PREFIX.test.exr and PREFIX.ref.exr.
fn masked_images(prefix: &Path) -> [PathBuf; 2] {
    [".test.exr", ".ref.exr"].map(|suffix| {
        let mut s = prefix.as_os_str().to_owned();
        s.push(suffix);
        PathBuf::from(s)
    })
}

fn compare(args: &Args) -> Result<Status> {
    let mut test = read_rgb(&args.test)?;
    if let Some(minus) = &args.test_minus {
        test = compare::difference(&test, &read_rgb(minus)?)
            .with_context(|| format!("{} − {}", args.test.display(), minus.display()))?;
    }
    let mut reference = read_rgb(&args.reference)?;
    if let Some(minus) = &args.minus {
        reference = compare::difference(&reference, &read_rgb(minus)?)
            .with_context(|| format!("{} − {}", args.reference.display(), minus.display()))?;
    }
    let mask = args.mask.as_deref().map(read_rgb).transpose()?;
    let (reference, mask) =
        compare::match_resolution(&test, &reference, mask.as_ref()).with_context(|| match &args.mask {
            Some(m) => format!("{} vs {} (mask {})", args.test.display(), args.reference.display(), m.display()),
            None => format!("{} vs {}", args.test.display(), args.reference.display()),
        })?;
    let c = compare::compare(&test, &reference, mask.as_ref())
        .with_context(|| format!("{} vs {}", args.test.display(), args.reference.display()))?;
    // The JSON figures, the side-by-side PNG and the masked images appear together or not at all.
    formats::atomic::all_or_nothing(|| -> Result<()> {
        if let Some(j) = &args.json {
            formats::atomic::write_atomic(j, serde_json::to_string_pretty(&c)?.as_bytes())?;
        }
        if let Some(figure) = &args.side_by_side {
            formats::image::write_png(figure, &compare::side_by_side(&test, &reference)?, args.exposure)?;
        }
        if let Some(prefix) = &args.write_masked {
            let (t, r) = match &mask {
                Some(m) => (compare::apply_mask(&test, m), compare::apply_mask(&reference, m)),
                None => (test.clone(), reference.clone()),
            };
            let [test_path, ref_path] = masked_images(prefix);
            write_exr(&test_path, &t)?;
            write_exr(&ref_path, &r)?;
        }
        Ok(())
    })?;
    // The figures line comes last: a run whose files failed prints nothing (stdout is data).
    writeln!(
        std::io::stdout(),
        "rel_rmse {:.6} rmse {:.6} mean_ref {:.6} mean_ratio {:.6} max_abs {:.6} pixels {}",
        c.rel_rmse,
        c.rmse,
        c.mean_reference,
        c.mean_ratio,
        c.max_abs,
        c.pixels
    )
    .context("writing the figures")?;
    Ok(match args.max_rel_rmse {
        // NaN is above every tolerance.
        Some(max) if c.rel_rmse.is_nan() || c.rel_rmse > max => {
            Status::OutOfTolerance(format!("relative RMSE above --max-rel-rmse {max}"))
        }
        _ => Status::Success,
    })
}

fn main() -> ExitCode {
    let args = Args::parse();
    TOOL.main(|| run(&args))
}
