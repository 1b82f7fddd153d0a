//! Up-front size budgets: before any work, a tool adds up what its run will write and hold,
//! with checked arithmetic, says so on stderr, and refuses (exit 2) a run that cannot finish:
//! more bytes than the output's file system has free, more memory than the system has available
//! (`MemAvailable` of `/proc/meminfo` on Linux; skipped where unknown), or more than
//! `--max-bytes` (default [`DEFAULT_MAX_BYTES`]). Each refusal names the number and the flags
//! that set it, so that a typo such as `--width 100000000` costs a message, not a multi-terabyte
//! write that fills the disk.
//!
//! ```
//! use cli::budget::{Estimate, Factor};
//! let f32s = Factor::product("--width/--height", &[("--width", 64), ("--height", 48), ("channels", 3)]).unwrap();
//! let estimate = Estimate::new("--width/--height (64 × 48)").write(f32s.bytes(4).unwrap());
//! assert_eq!(estimate.written(), 64 * 48 * 3 * 4);
//! ```

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The default of `--max-bytes`: well above every run in the docs and benchmarks (the largest,
/// cube:64 pixel rows at 256 × 256, is about 19 GiB), well below a disk-filling typo.
pub const DEFAULT_MAX_BYTES: ByteSize = ByteSize(64 << 30);

// ---- byte sizes ---------------------------------------------------------------------------

/// A number of bytes, parsed from `4096`, `512K`, `64G`, `1.5T`, `64GiB` (binary multiples:
/// K = 1024) or `unlimited`, and printed in binary units.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct ByteSize(pub u64);

impl ByteSize {
    /// No limit.
    pub const UNLIMITED: ByteSize = ByteSize(u64::MAX);
}

impl FromStr for ByteSize {
    type Err = String;

    fn from_str(s: &str) -> Result<ByteSize, String> {
        let text = s.trim();
        if text.eq_ignore_ascii_case("unlimited") {
            return Ok(ByteSize::UNLIMITED);
        }
        let split = text.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(text.len());
        let (number, unit) = text.split_at(split);
        if number.is_empty() {
            return Err(format!("'{s}': not a size (e.g. 4096, 512M, 64G, 1.5T or unlimited)"));
        }
        let power = match unit.trim().to_ascii_uppercase().as_str() {
            "" | "B" => 0,
            "K" | "KB" | "KIB" => 1,
            "M" | "MB" | "MIB" => 2,
            "G" | "GB" | "GIB" => 3,
            "T" | "TB" | "TIB" => 4,
            "P" | "PB" | "PIB" => 5,
            other => return Err(format!("'{s}': unknown unit '{other}' (use K, M, G, T or P, or plain bytes)")),
        };
        let multiple = 1024f64.powi(power);
        let bytes = match number.parse::<u64>() {
            // Whole numbers stay exact (f64 holds integers to 2^53 only).
            Ok(n) => n.checked_mul(1u64 << (10 * power)),
            Err(_) => match number.parse::<f64>() {
                Ok(x) if x.is_finite() && x >= 0.0 && x * multiple < u64::MAX as f64 => Some((x * multiple) as u64),
                Ok(_) => None,
                Err(_) => return Err(format!("'{s}': not a size (e.g. 4096, 512M, 64G, 1.5T or unlimited)")),
            },
        };
        match bytes {
            Some(0) => Err(format!("'{s}': must be at least 1 byte (or `unlimited`)")),
            Some(n) => Ok(ByteSize(n)),
            None => Err(format!("'{s}': more than 2^64 bytes (use `unlimited` for no limit)")),
        }
    }
}

impl fmt::Display for ByteSize {
    /// `1.5 GiB`, `512 B`; `unlimited` for [`ByteSize::UNLIMITED`].
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if *self == ByteSize::UNLIMITED {
            return f.write_str("unlimited");
        }
        const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
        let mut value = self.0 as f64;
        let mut unit = 0;
        while value >= 1024.0 && unit + 1 < UNITS.len() {
            value /= 1024.0;
            unit += 1;
        }
        if unit == 0 {
            write!(f, "{} B", self.0)
        } else {
            write!(f, "{value:.1} {}", UNITS[unit])
        }
    }
}

// ---- checked arithmetic -------------------------------------------------------------------

/// A size that does not fit 64 bits, or a count above its documented bound.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SizeError {
    /// A product of flag values and fixed factors that wraps.
    #[error("{flag}: {factors} overflows 64 bits: choose smaller values")]
    Overflow { flag: &'static str, factors: String },
    /// A count above the bound documented in `--help`.
    #[error("{flag} {value}: at most {max} ({why})")]
    AboveBound { flag: &'static str, value: u64, max: u64, why: &'static str },
    /// A size the OS cannot allocate.
    #[error("{what}: cannot allocate {bytes} bytes ({size}): lower {flag}", size = ByteSize(*bytes))]
    Allocation { what: &'static str, bytes: u64, flag: &'static str },
}

/// A count from the command line (possibly times other counts), checked for overflow, with
/// the flag that set it for the message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Factor {
    pub flag: &'static str,
    pub value: u64,
}

impl Factor {
    /// The product of named factors (`("--width", 100000000)`, `("columns", 9)`, …); an
    /// overflow is an error naming `flag` and every factor.
    pub fn product(flag: &'static str, factors: &[(&str, u64)]) -> Result<Factor, SizeError> {
        let value = factors.iter().try_fold(1u64, |n, &(_, f)| n.checked_mul(f));
        value.map(|value| Factor { flag, value }).ok_or_else(|| SizeError::Overflow {
            flag,
            factors: factors.iter().map(|(name, f)| format!("{f} {name}")).collect::<Vec<_>>().join(" × "),
        })
    }

    /// This count times `bytes` per element.
    pub fn bytes(self, bytes: u64) -> Result<u64, SizeError> {
        self.times(bytes).map(|f| f.value)
    }

    /// This count times `n`.
    pub fn times(self, n: u64) -> Result<Factor, SizeError> {
        self.value
            .checked_mul(n)
            .map(|value| Factor { value, ..self })
            .ok_or_else(|| SizeError::Overflow { flag: self.flag, factors: format!("{} × {n}", self.value) })
    }

    /// The count as a `usize` (it may not fit on a 32-bit target).
    pub fn to_usize(self) -> Result<usize, SizeError> {
        usize::try_from(self.value)
            .map_err(|_| SizeError::Overflow { flag: self.flag, factors: format!("{} as a memory size", self.value) })
    }
}

/// `value` of `flag`, refused above `max` (a documented bound).
pub fn at_most(flag: &'static str, value: u64, max: u64, why: &'static str) -> Result<(), SizeError> {
    if value > max {
        return Err(SizeError::AboveBound { flag, value, max, why });
    }
    Ok(())
}

/// A zeroed vector of `len` elements, its allocation fallible: the OS refusing is an error
/// naming `what` and `flag`, not an abort (`Vec::try_reserve_exact`).
pub fn try_zeroed<T: Clone + Default>(len: usize, what: &'static str, flag: &'static str) -> Result<Vec<T>, SizeError> {
    let mut v = Vec::new();
    let bytes = (len as u64).saturating_mul(size_of::<T>() as u64);
    v.try_reserve_exact(len).map_err(|_| SizeError::Allocation { what, bytes, flag })?;
    v.resize(len, T::default());
    Ok(v)
}

// ---- estimates and refusals ---------------------------------------------------------------

/// What a run will write and hold, and which flags set those sizes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Estimate {
    write: u64,
    hold: u64,
    /// The flags to change, with their values: `--width/--height (64 × 48) or --basis (sh:3)`.
    flags: String,
}

impl Estimate {
    pub fn new(flags: impl Into<String>) -> Estimate {
        Estimate { write: 0, hold: 0, flags: flags.into() }
    }

    /// Adds `bytes` written to the output files (saturating: an overflowing sum is above every
    /// limit anyway).
    pub fn write(mut self, bytes: u64) -> Estimate {
        self.write = self.write.saturating_add(bytes);
        self
    }

    /// Adds `bytes` held in memory at the run's peak.
    pub fn hold(mut self, bytes: u64) -> Estimate {
        self.hold = self.hold.saturating_add(bytes);
        self
    }

    pub fn written(&self) -> u64 {
        self.write
    }

    pub fn held(&self) -> u64 {
        self.hold
    }

    /// The line a tool prints before it starts.
    pub fn statement(&self) -> String {
        format!(
            "will write about {} ({} bytes) and hold about {} ({} bytes)",
            ByteSize(self.write),
            self.write,
            ByteSize(self.hold),
            self.hold
        )
    }

    /// Refuses the run when it needs more than `limits` allow.
    pub fn check(&self, limits: &Limits) -> Result<(), BudgetError> {
        let refuse =
            |kind, needed, limit, place: String| BudgetError { kind, needed, limit, place, flags: self.flags.clone() };
        if let Some((free, dir)) = &limits.free_disk {
            if self.write > *free {
                return Err(refuse(Need::Write, self.write, *free, format!("free in {}", dir.display())));
            }
        }
        if let Some(available) = limits.memory_available {
            if self.hold > available {
                return Err(refuse(Need::Hold, self.hold, available, "of memory available".into()));
            }
        }
        for (kind, needed) in [(Need::Write, self.write), (Need::Hold, self.hold)] {
            if needed > limits.max_bytes.0 {
                return Err(refuse(kind, needed, limits.max_bytes.0, "allowed by --max-bytes".into()));
            }
        }
        Ok(())
    }
}

/// What the machine and `--max-bytes` allow a run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Free bytes in the outputs' directory, and that directory (unknown for stdout).
    pub free_disk: Option<(u64, PathBuf)>,
    /// `MemAvailable` (Linux), else unknown.
    pub memory_available: Option<u64>,
    pub max_bytes: ByteSize,
}

impl Limits {
    /// The limits of a run writing into the directory of `output` (`None` or `-`: stdout only).
    pub fn for_output(output: Option<&Path>, max_bytes: ByteSize) -> Limits {
        let dir = output.filter(|p| !formats::atomic::is_stdio(p)).map(output_dir);
        Limits {
            free_disk: dir.and_then(|d| free_space(&d).map(|free| (free, d))),
            memory_available: memory_available(),
            max_bytes,
        }
    }
}

/// Whether a run writes or holds the bytes a refusal is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    Write,
    Hold,
}

/// A run refused because it needs more bytes than a limit.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "this run would {verb} {needed} bytes ({size}), more than the {limit} bytes ({limit_size}) {place}: \
     change {flags}{raise}",
    verb = match kind { Need::Write => "write", Need::Hold => "hold" },
    size = ByteSize(*needed),
    limit_size = ByteSize(*limit),
    raise = if place.ends_with("--max-bytes") { " or raise --max-bytes" } else { "" },
)]
pub struct BudgetError {
    pub kind: Need,
    pub needed: u64,
    pub limit: u64,
    /// `free in DIR`, `of memory available`, `allowed by --max-bytes`.
    pub place: String,
    pub flags: String,
}

impl crate::Tool {
    /// Says what the run will write and hold (one stderr line unless `--quiet`), then refuses
    /// it if that exceeds the free space of `output`'s directory, the memory available or
    /// `--max-bytes`. Call it before any work.
    pub fn check_budget(
        &self,
        common: &crate::CommonArgs,
        output: Option<&Path>,
        estimate: &Estimate,
    ) -> Result<(), BudgetError> {
        self.info(common.quiet, estimate.statement());
        estimate.check(&Limits::for_output(output, common.max_bytes))
    }
}

/// The shape in the header of the float32 matrix `path`, for an estimate before the data is
/// read; `None` for stdin (it cannot be read twice) and for a file the real read will refuse.
pub fn matrix_shape(path: &Path) -> Option<(u64, u64)> {
    if formats::atomic::is_stdio(path) {
        return None;
    }
    let reader = formats::npy::MatrixReader::open(path).ok()?;
    Some((reader.rows() as u64, reader.cols() as u64))
}

/// The directory an output goes to (`.` for a bare file name).
pub fn output_dir(output: &Path) -> PathBuf {
    match output.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Bytes an unprivileged process can still write on the file system of `dir` (statvfs
/// `f_bavail × f_frsize`); `None` where unknown.
#[cfg(unix)]
pub fn free_space(dir: &Path) -> Option<u64> {
    let stat = rustix::fs::statvfs(dir).ok()?;
    Some(stat.f_bavail.saturating_mul(stat.f_frsize))
}

#[cfg(not(unix))]
pub fn free_space(_dir: &Path) -> Option<u64> {
    None
}

/// `MemAvailable` of `/proc/meminfo` in bytes (Linux ≥ 3.14: the kernel's estimate of memory
/// available to new work without swapping); `None` elsewhere.
pub fn memory_available() -> Option<u64> {
    parse_mem_available(&std::fs::read_to_string("/proc/meminfo").ok()?)
}

/// The `MemAvailable:   123456 kB` line of a meminfo text, in bytes.
pub fn parse_mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find_map(|l| l.strip_prefix("MemAvailable:"))?;
    let mut words = line.split_whitespace();
    let kib: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") | None => kib.checked_mul(1024),
        Some(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_suffixes() {
        let parse = |s: &str| s.parse::<ByteSize>().map(|b| b.0);
        assert_eq!(parse("4096"), Ok(4096));
        assert_eq!(parse("512K"), Ok(512 << 10));
        assert_eq!(parse("64G"), Ok(64 << 30));
        assert_eq!(parse("64g"), Ok(64 << 30));
        assert_eq!(parse("64GiB"), Ok(64 << 30));
        assert_eq!(parse("2 TB"), Ok(2 << 40));
        assert_eq!(parse("1.5M"), Ok(3 << 19));
        assert_eq!(parse("3P"), Ok(3 << 50));
        assert_eq!(parse("unlimited"), Ok(u64::MAX));
    }

    #[test]
    fn bad_sizes_say_why() {
        for (text, why) in [
            ("", "not a size"),
            ("G", "not a size"),
            ("12X", "unknown unit 'X'"),
            ("-5", "not a size"),
            ("0", "at least 1 byte"),
            ("16777216P", "more than 2^64"),
            ("1e30", "unknown unit 'E30'"),
            ("NaN", "not a size"),
        ] {
            let err = text.parse::<ByteSize>().unwrap_err();
            assert!(err.contains(why), "{text:?}: {err}");
        }
    }

    #[test]
    fn sizes_print_in_binary_units() {
        assert_eq!(ByteSize(512).to_string(), "512 B");
        assert_eq!(ByteSize(3 << 19).to_string(), "1.5 MiB");
        assert_eq!(DEFAULT_MAX_BYTES.to_string(), "64.0 GiB");
        assert_eq!(ByteSize::UNLIMITED.to_string(), "unlimited");
    }

    #[test]
    fn products_that_wrap_name_the_flag_and_factors() {
        let ok = Factor::product("--width", &[("--width", 1 << 20), ("channels", 3)]).unwrap();
        assert_eq!(ok.bytes(4), Ok(12 << 20));
        let wrap = Factor::product("--width", &[("--width", 1_000_000_000_000_000_000), ("columns", 9), ("bytes", 4)])
            .unwrap_err();
        assert_eq!(
            wrap.to_string(),
            "--width: 1000000000000000000 --width × 9 columns × 4 bytes overflows 64 bits: choose smaller values"
        );
        assert!(matches!(ok.times(u64::MAX), Err(SizeError::Overflow { flag: "--width", .. })));
    }

    #[test]
    fn bounds_name_the_flag_and_the_bound() {
        assert_eq!(at_most("--spp", 10, 10, "paths per pixel"), Ok(()));
        let err = at_most("--spp", 11, 10, "paths per pixel").unwrap_err();
        assert_eq!(err.to_string(), "--spp 11: at most 10 (paths per pixel)");
    }

    #[test]
    fn impossible_allocations_are_errors() {
        let v: Vec<u32> = try_zeroed(5, "labels", "--clusters").unwrap();
        assert_eq!(v, vec![0; 5]);
        let err = try_zeroed::<u64>(usize::MAX / 8, "the image", "--width").unwrap_err();
        assert!(matches!(err, SizeError::Allocation { what: "the image", flag: "--width", .. }), "{err}");
    }

    fn limits(free: u64, memory: u64, max: u64) -> Limits {
        Limits {
            free_disk: Some((free, PathBuf::from("/out"))),
            memory_available: Some(memory),
            max_bytes: ByteSize(max),
        }
    }

    #[test]
    fn estimates_within_every_limit_pass() {
        let e = Estimate::new("--width (8)").write(100).hold(50);
        assert_eq!(e.check(&limits(100, 50, 100)), Ok(()));
        let unknown = Limits { free_disk: None, memory_available: None, max_bytes: ByteSize(100) };
        assert_eq!(e.check(&unknown), Ok(()));
    }

    #[test]
    fn each_limit_refuses_with_the_number_and_the_flags() {
        let e = Estimate::new("--width (8)").write(101).hold(10);
        let disk = e.check(&limits(100, 1000, 1000)).unwrap_err();
        assert_eq!(
            disk.to_string(),
            "this run would write 101 bytes (101 B), more than the 100 bytes (100 B) free in /out: change --width (8)"
        );
        let e = Estimate::new("--spp (9)").write(1).hold(2000);
        let memory = e.check(&limits(100, 1000, 5000)).unwrap_err();
        assert_eq!((memory.kind, memory.needed, memory.limit), (Need::Hold, 2000, 1000));
        assert!(memory.to_string().contains("of memory available: change --spp (9)"), "{memory}");
        let guard = e.check(&limits(100, 5000, 1024)).unwrap_err();
        assert!(
            guard.to_string().ends_with("allowed by --max-bytes: change --spp (9) or raise --max-bytes"),
            "{guard}"
        );
    }

    #[test]
    fn sums_saturate_above_every_limit() {
        let e = Estimate::new("x").write(u64::MAX).write(5);
        assert_eq!(e.written(), u64::MAX);
        assert!(e.check(&limits(u64::MAX - 1, u64::MAX, u64::MAX)).is_err());
    }

    #[test]
    fn mem_available_is_read_in_bytes() {
        let text = "MemTotal:       16000000 kB\nMemFree:         1000 kB\nMemAvailable:    8000000 kB\n";
        assert_eq!(parse_mem_available(text), Some(8_000_000 * 1024));
        assert_eq!(parse_mem_available("MemTotal: 5 kB\n"), None);
        assert_eq!(parse_mem_available("MemAvailable: lots\n"), None);
    }

    #[test]
    fn the_output_directory_and_its_free_space() {
        assert_eq!(output_dir(Path::new("T.npy")), PathBuf::from("."));
        assert_eq!(output_dir(Path::new("out/T.npy")), PathBuf::from("out"));
        if cfg!(unix) {
            assert!(free_space(Path::new(".")).is_some_and(|free| free > 0));
            assert_eq!(free_space(Path::new("/no/such/dir")), None);
        }
        let stdout = Limits::for_output(Some(Path::new("-")), DEFAULT_MAX_BYTES);
        assert_eq!(stdout.free_disk, None);
    }
}
