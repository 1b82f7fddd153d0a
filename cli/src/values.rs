//! Value parsers for floating-point flags: every `f32`/`f64` flag of every tool is parsed by
//! [`finite_f64`] or [`finite_f32`], so that `--rotate-y NaN`, `--exposure inf` or a value that
//! rounds to infinity (`--tol 1e400`) is a usage error naming the flag (clap prints
//! `invalid value 'NaN' for '--rotate-y <DEG>': …` and exits with 2) instead of a NaN that
//! surfaces later as a bad output pixel. Ranges (a fraction in (0, 1], a tolerance ≥ 0) stay
//! the libraries' to check: they know what the value means.
//!
//! ```
//! # use clap::Parser;
//! #[derive(Parser)]
//! struct Args {
//!     #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = cli::values::finite_f64)]
//!     rotate_y: f64,
//! }
//! assert!(Args::try_parse_from(["t", "--rotate-y", "NaN"]).is_err());
//! assert_eq!(Args::try_parse_from(["t", "--rotate-y", "-90"]).unwrap().rotate_y, -90.0);
//! ```

/// A finite `f64`: refuses what does not parse, NaN, ±infinity and values beyond `f64::MAX`.
pub fn finite_f64(text: &str) -> Result<f64, String> {
    let value: f64 = text.trim().parse().map_err(|_| "not a number".to_string())?;
    check_finite(text, value.is_finite(), value.is_nan(), "64")?;
    Ok(value)
}

/// A finite `f32`: as [`finite_f64`], with `f32::MAX` (≈ 3.4e38) as the limit.
pub fn finite_f32(text: &str) -> Result<f32, String> {
    let value: f32 = text.trim().parse().map_err(|_| "not a number".to_string())?;
    check_finite(text, value.is_finite(), value.is_nan(), "32")?;
    Ok(value)
}

fn check_finite(text: &str, finite: bool, nan: bool, bits: &str) -> Result<(), String> {
    if finite {
        return Ok(());
    }
    let spelled = text.trim().trim_start_matches(['+', '-']).to_ascii_lowercase();
    Err(if nan {
        "NaN is not a number this flag can use: give a finite value".to_string()
    } else if spelled.starts_with("inf") {
        "infinity is not a value this flag can use: give a finite value".to_string()
    } else {
        format!("out of range: beyond the largest {bits}-bit float (it would be infinity); give a finite value")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_values_parse_as_rust_parses_them() {
        for text in ["0", "-90", "1e-4", "0.01", "3.5e38", " 2 "] {
            assert_eq!(finite_f64(text), Ok(text.trim().parse::<f64>().unwrap()), "{text}");
        }
        assert_eq!(finite_f32("-1.5"), Ok(-1.5));
        assert_eq!(finite_f32("3.4e38"), Ok(3.4e38));
    }

    #[test]
    fn nan_infinity_and_overflow_are_refused_saying_why() {
        for text in ["NaN", "nan", "-NaN"] {
            let e = finite_f64(text).unwrap_err();
            assert!(e.starts_with("NaN is not"), "{text}: {e}");
            assert!(finite_f32(text).is_err(), "{text}");
        }
        for text in ["inf", "-inf", "+Infinity", "INF"] {
            let e = finite_f64(text).unwrap_err();
            assert!(e.starts_with("infinity is not"), "{text}: {e}");
            assert!(finite_f32(text).unwrap_err().starts_with("infinity is not"), "{text}");
        }
        assert!(finite_f64("1e400").unwrap_err().contains("64-bit"));
        assert!(finite_f64("-1e400").unwrap_err().contains("out of range"));
        // 1e39 is a fine f64 but rounds to infinity as an f32.
        assert_eq!(finite_f64("1e39"), Ok(1e39));
        assert!(finite_f32("1e39").unwrap_err().contains("32-bit"));
        assert_eq!(finite_f64("abc"), Err("not a number".to_string()));
        assert_eq!(finite_f32(""), Err("not a number".to_string()));
    }
}
