//! `img-compare TEST REFERENCE [--test-minus IMAGE] [--minus IMAGE] [--mask MASK]
//! [--max-rel-rmse X] [--side-by-side PNG]`: prints the relative RMSE
//! inside the mask; exit 0 within tolerance, 1 above it, 2 on error.

use anyhow::{Context, Result};
use clap::Parser;
use formats::image::{read_rgb, write_exr};
use std::path::PathBuf;
use std::process::ExitCode;

/// Relative RMSE of a render against a reference inside a mask (RMSE over the mask pixels'
/// RGB / mean reference value). A reference at an integer multiple of the test's resolution is
/// box-reduced to it first (exact for box-filtered renders).
#[derive(Parser, Debug)]
#[command(name = "img-compare", version, about)]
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
    #[arg(long)]
    max_rel_rmse: Option<f64>,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write a PNG figure: the test image | the reference (at the test's resolution, after
    /// --minus/--test-minus), both at --exposure.
    #[arg(long, value_name = "PNG")]
    side_by_side: Option<PathBuf>,
    /// Exposure of the --side-by-side figure, in stops (2 is ×4).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Write PREFIX.test.exr and PREFIX.ref.exr: both at the test's resolution, zero outside
    /// the mask, for `idiff`.
    #[arg(long, value_name = "PREFIX")]
    write_masked: Option<PathBuf>,
}

fn run(args: &Args) -> Result<bool> {
    let mut test = read_rgb(&args.test)?;
    if let Some(minus) = &args.test_minus {
        test = img_compare::difference(&test, &read_rgb(minus)?)
            .with_context(|| format!("{} − {}", args.test.display(), minus.display()))?;
    }
    let mut reference = read_rgb(&args.reference)?;
    if let Some(minus) = &args.minus {
        reference = img_compare::difference(&reference, &read_rgb(minus)?)
            .with_context(|| format!("{} − {}", args.reference.display(), minus.display()))?;
    }
    let mask = args.mask.as_deref().map(read_rgb).transpose()?;
    let (reference, mask) = img_compare::match_resolution(&test, &reference, mask.as_ref())
        .with_context(|| format!("{} vs {}", args.test.display(), args.reference.display()))?;
    let c = img_compare::compare(&test, &reference, mask.as_ref())
        .with_context(|| format!("{} vs {}", args.test.display(), args.reference.display()))?;
    println!(
        "rel_rmse {:.6} rmse {:.6} mean_ref {:.6} mean_ratio {:.6} max_abs {:.6} pixels {}",
        c.rel_rmse, c.rmse, c.mean_reference, c.mean_ratio, c.max_abs, c.pixels
    );
    if let Some(j) = &args.json {
        formats::atomic::write_atomic(j, serde_json::to_string_pretty(&c)?.as_bytes())?;
    }
    if let Some(figure) = &args.side_by_side {
        formats::image::write_png(figure, &img_compare::side_by_side(&test, &reference)?, args.exposure)?;
    }
    if let Some(prefix) = &args.write_masked {
        let (t, r) = match &mask {
            Some(m) => (img_compare::apply_mask(&test, m), img_compare::apply_mask(&reference, m)),
            None => (test.clone(), reference.clone()),
        };
        let name = |suffix: &str| {
            let mut s = prefix.as_os_str().to_owned();
            s.push(suffix);
            PathBuf::from(s)
        };
        write_exr(&name(".test.exr"), &t)?;
        write_exr(&name(".ref.exr"), &r)?;
    }
    Ok(args.max_rel_rmse.is_none_or(|max| c.rel_rmse <= max))
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("img-compare: relative RMSE above --max-rel-rmse {}", args.max_rel_rmse.unwrap());
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("img-compare: error: {e:#}");
            ExitCode::from(2)
        }
    }
}
