//! SIGINT (Ctrl-C) and SIGTERM end a run without leaving temporary files: a thread of its own
//! waits for either, removes every live temporary of the process
//! ([`formats::atomic::abandon_live_temps`]) and exits with 128 + the signal's number (130 for
//! SIGINT, 143 for SIGTERM), as a shell reports a process killed by it. The temporaries'
//! registry stays locked until the exit, so no output is committed after the signal; outputs
//! already committed (a finished `all_or_nothing` group) stay. `kill -9` cannot be caught: the
//! temporaries it leaves are removed by the next run writing into that directory
//! ([`formats::atomic::remove_stale_temps`]) and by `make clean`.
//!
//! signal-hook's iterator keeps the signal handler itself to an async-signal-safe write to a
//! self-pipe; everything else runs on the waiting thread, as ordinary code.

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::iterator::Signals;
use std::io::Write;
use std::sync::OnceLock;

/// The signals that end a run cleanly.
pub const HANDLED: [i32; 2] = [SIGINT, SIGTERM];

/// Installs the handler once per process (later calls return the first call's outcome). `tool`
/// names the process in its one line on stderr.
pub fn remove_temps_on_signal(tool: &'static str) -> Result<(), String> {
    static INSTALLED: OnceLock<Result<(), String>> = OnceLock::new();
    INSTALLED.get_or_init(|| install(tool).map_err(|e| e.to_string())).clone()
}

fn install(tool: &'static str) -> std::io::Result<()> {
    let mut signals = Signals::new(HANDLED)?;
    std::thread::Builder::new().name("relume-signals".into()).spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let abandoned = formats::atomic::abandon_live_temps();
            let removed = match abandoned.removed() {
                0 => String::new(),
                1 => "; removed 1 unfinished file".to_string(),
                n => format!("; removed {n} unfinished files"),
            };
            // Not `eprintln!`: it panics when stderr is gone, and this thread must reach the exit.
            let _ = writeln!(std::io::stderr(), "{tool}: interrupted by {}{removed}", name(signal));
            // `abandoned` keeps the registry locked until the process is gone.
            std::process::exit(128 + signal);
        }
    })?;
    Ok(())
}

fn name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_are_those_a_shell_reports() {
        assert_eq!(HANDLED.map(|s| 128 + s), [130, 143]);
        assert_eq!(HANDLED.map(name), ["SIGINT", "SIGTERM"]);
    }
}
