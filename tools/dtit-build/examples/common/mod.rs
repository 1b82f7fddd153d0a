//! What the DTIT bench examples share.

/// utime + stime of this process in milliseconds (Linux; USER_HZ = 100): CPU time, which a
/// busy machine does not inflate the way it does wall time.
pub fn cpu_ms() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(f64::NAN);
    // Fields after the command name: state is 0, utime 11, stime 12.
    (ticks(11) + ticks(12)) * 10.0
}
