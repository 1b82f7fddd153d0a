//! One progress style for every tool: a bar (indicatif) when stderr is a terminal, a plain
//! line every [`LOG_INTERVAL`] when it is not (a log file or a CI job, where a redrawn bar
//! would be noise), nothing with `--quiet`. Updates may come from worker threads.

use crate::exit::Tool;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a log gets a progress line.
pub const LOG_INTERVAL: Duration = Duration::from_secs(10);

/// Progress of one stage of a run: counted (`pos/len unit`) or a spinner with a message.
pub struct Progress {
    display: Display,
}

enum Display {
    Hidden,
    Bar(ProgressBar),
    Log(Log),
}

impl Progress {
    /// Shows nothing.
    pub fn hidden() -> Progress {
        Progress { display: Display::Hidden }
    }

    /// Counts `total` `unit`s (`"rows"`, `"pixels"`, ...).
    pub fn new(tool: &Tool, quiet: bool, total: u64, unit: &str) -> Progress {
        Self::choose(
            quiet,
            || {
                let template =
                    format!("{{prefix}} {{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}}) {{msg}}");
                let style = ProgressStyle::with_template(&template).expect("valid template").progress_chars("=> ");
                ProgressBar::new(total).with_style(style).with_prefix(tool.name)
            },
            || Log::new(tool.name, Some(total), unit),
        )
    }

    /// A stage without a count (one long library call): a spinner and a message.
    pub fn spinner(tool: &Tool, quiet: bool, message: impl Into<String>) -> Progress {
        let progress = Self::choose(
            quiet,
            || {
                let style =
                    ProgressStyle::with_template("{prefix} {spinner} {elapsed_precise} {msg}").expect("valid template");
                let bar = ProgressBar::new_spinner().with_style(style).with_prefix(tool.name);
                bar.enable_steady_tick(Duration::from_millis(200));
                bar
            },
            || Log::new(tool.name, None, ""),
        );
        progress.set_message(message);
        progress
    }

    fn choose(quiet: bool, bar: impl FnOnce() -> ProgressBar, log: impl FnOnce() -> Log) -> Progress {
        let display = if quiet {
            Display::Hidden
        } else if std::io::stderr().is_terminal() {
            Display::Bar(bar())
        } else {
            Display::Log(log())
        };
        Progress { display }
    }

    pub fn set_position(&self, position: u64) {
        match &self.display {
            Display::Hidden => {}
            Display::Bar(bar) => bar.set_position(position),
            Display::Log(log) => {
                log.position.store(position, Ordering::Relaxed);
                log.tick();
            }
        }
    }

    pub fn inc(&self, delta: u64) {
        match &self.display {
            Display::Hidden => {}
            Display::Bar(bar) => bar.inc(delta),
            Display::Log(log) => {
                log.position.fetch_add(delta, Ordering::Relaxed);
                log.tick();
            }
        }
    }

    /// What the stage is doing now (e.g. `K=64 inertia 1.2e3`).
    pub fn set_message(&self, message: impl Into<String>) {
        match &self.display {
            Display::Hidden => {}
            Display::Bar(bar) => bar.set_message(message.into()),
            Display::Log(log) => {
                if let Ok(mut state) = log.state.lock() {
                    state.message = message.into();
                }
                log.tick();
            }
        }
    }

    /// Clears the bar (the summary line follows); a log keeps its lines.
    pub fn finish(&self) {
        if let Display::Bar(bar) = &self.display {
            bar.finish_and_clear();
        }
    }
}

/// Progress lines for a log.
struct Log {
    tool: &'static str,
    unit: String,
    total: Option<u64>,
    start: Instant,
    position: AtomicU64,
    state: Mutex<LogState>,
}

struct LogState {
    last_line: Instant,
    message: String,
}

impl Log {
    fn new(tool: &'static str, total: Option<u64>, unit: &str) -> Log {
        let start = Instant::now();
        Log {
            tool,
            unit: unit.into(),
            total,
            start,
            position: AtomicU64::new(0),
            state: Mutex::new(LogState { last_line: start, message: String::new() }),
        }
    }

    /// Prints a line if the last one is [`LOG_INTERVAL`] old (a busy lock skips the line: the
    /// next update prints it).
    fn tick(&self) {
        let Ok(mut state) = self.state.try_lock() else { return };
        let now = Instant::now();
        if now.duration_since(state.last_line) >= LOG_INTERVAL {
            state.last_line = now;
            eprintln!("{}", self.line(now.duration_since(self.start), &state.message));
        }
    }

    fn line(&self, elapsed: Duration, message: &str) -> String {
        let position = self.position.load(Ordering::Relaxed);
        let seconds = elapsed.as_secs_f64();
        let mut line = format!("{}:", self.tool);
        if let Some(total) = self.total {
            let fraction = if total > 0 { position as f64 / total as f64 } else { 1.0 };
            line += &format!(" {position}/{total} {} ({:.1}%)", self.unit, 100.0 * fraction);
        }
        if !message.is_empty() {
            line += &format!(" {message}");
        }
        line += &format!(", {seconds:.0} s");
        if let Some(total) = self.total {
            if position > 0 && position < total {
                line += &format!(", eta {:.0} s", seconds * (total - position) as f64 / position as f64);
            }
        }
        line
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quiet_shows_nothing_and_accepts_every_update() {
        let tool = crate::tool!("t");
        let progress = Progress::new(&tool, true, 10, "rows");
        assert!(matches!(progress.display, Display::Hidden));
        progress.inc(3);
        progress.set_position(5);
        progress.set_message("half way");
        progress.finish();
        assert!(matches!(Progress::spinner(&tool, true, "fit").display, Display::Hidden));
    }

    #[test]
    fn log_lines_say_how_far_and_how_long() {
        let log = Log::new("cluster", Some(300), "iterations");
        log.position.store(30, Ordering::Relaxed);
        assert_eq!(
            log.line(Duration::from_secs(12), "K=8 inertia 1.5e3"),
            "cluster: 30/300 iterations (10.0%) K=8 inertia 1.5e3, 12 s, eta 108 s"
        );
        let spinner = Log::new("pca-fit", None, "");
        assert_eq!(spinner.line(Duration::from_secs(40), "cpca fit of 100×96"), "pca-fit: cpca fit of 100×96, 40 s");
    }

    #[test]
    fn updates_from_many_threads_are_counted() {
        let log = Progress { display: Display::Log(Log::new("t", Some(1000), "rows")) };
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| (0..250).for_each(|_| log.inc(1)));
            }
        });
        let Display::Log(log) = &log.display else { unreachable!() };
        assert_eq!(log.position.load(Ordering::Relaxed), 1000);
    }
}
