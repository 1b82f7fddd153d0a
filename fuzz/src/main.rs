//! `relume-fuzz`: fuzzes every reader (or those named) and prints executions, accepted inputs
//! and crashes per reader; exit status 1 if anything crashed. Each crashing input is saved
//! under the crash directory (default `fuzz/corpus`), which the regression test replays.
//!
//! ```text
//! relume-fuzz [--iterations N] [--seconds S] [--seed S] [--readers a,b] [--corpus DIR]
//!             [--crashes DIR] [--budget-ms MS] [--mem-mb MB] [--list]
//! ```
//!
//! Defaults come from `RELUME_FUZZ_ITERATIONS` (per reader, 20000), `RELUME_FUZZ_SECONDS`
//! (per reader, no limit), `RELUME_FUZZ_SEED` (0), `RELUME_FUZZ_READERS` (all),
//! `RELUME_FUZZ_CORPUS` (`fuzz/corpus`), `RELUME_FUZZ_BUDGET_MS` (2000 per input) and
//! `RELUME_FUZZ_MEM_MB` (4096, the address-space cap of each child).
//!
//! Each reader runs in a child process (this binary, `--child`) so that aborts and hangs are
//! caught: the child reports every execution on stdout; if it dies without finishing, or
//! goes silent for ten input budgets, its last input — still in its file — is saved as a
//! crash and a new child continues with the remaining iterations (on the next seed stream).

use fuzz::readers::{self, Reader};
use fuzz::runner::{self, Config};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// A child that crashes more often than this is given up (its reader is broken throughout).
const MAX_RESTARTS: usize = 64;

struct Options {
    iterations: u64,
    seconds: Option<f64>,
    seed: u64,
    readers: Vec<String>,
    corpus: PathBuf,
    crashes: PathBuf,
    budget: Duration,
    mem_mb: u64,
    work: Option<PathBuf>,
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> Result<T, String> {
    match std::env::var(name) {
        Ok(v) if !v.is_empty() => v.parse().map_err(|_| format!("{name}={v}: not a valid value")),
        _ => Ok(default),
    }
}

fn parse_options(args: &[String]) -> Result<Options, String> {
    let mut o = Options {
        iterations: env_or("RELUME_FUZZ_ITERATIONS", 20_000)?,
        seconds: match std::env::var("RELUME_FUZZ_SECONDS") {
            Ok(v) if !v.is_empty() => Some(v.parse().map_err(|_| format!("RELUME_FUZZ_SECONDS={v}: not a number"))?),
            _ => None,
        },
        seed: env_or("RELUME_FUZZ_SEED", 0)?,
        readers: env_or("RELUME_FUZZ_READERS", String::new())?
            .split(',')
            .filter(|s| !s.is_empty())
            .map(String::from)
            .collect(),
        corpus: env_or("RELUME_FUZZ_CORPUS", PathBuf::from("fuzz/corpus"))?,
        crashes: PathBuf::new(),
        budget: Duration::from_millis(env_or("RELUME_FUZZ_BUDGET_MS", 2000)?),
        mem_mb: env_or("RELUME_FUZZ_MEM_MB", 4096)?,
        work: None,
    };
    let mut crashes = None;
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or_else(|| format!("{flag} needs a value"));
        let number = |v: String| v.parse::<u64>().map_err(|_| format!("{flag} {v}: not a whole number"));
        match flag.as_str() {
            "--iterations" => o.iterations = number(value()?)?,
            "--seconds" => o.seconds = Some(value()?.parse().map_err(|_| format!("{flag}: not a number"))?),
            "--seed" => o.seed = number(value()?)?,
            "--readers" => o.readers = value()?.split(',').filter(|s| !s.is_empty()).map(String::from).collect(),
            "--corpus" => o.corpus = value()?.into(),
            "--crashes" => crashes = Some(PathBuf::from(value()?)),
            "--budget-ms" => o.budget = Duration::from_millis(number(value()?)?),
            "--mem-mb" => o.mem_mb = number(value()?)?,
            "--work" => o.work = Some(value()?.into()),
            other => return Err(format!("unknown argument '{other}' (see the header of fuzz/src/main.rs)")),
        }
    }
    o.crashes = crashes.unwrap_or_else(|| o.corpus.clone());
    for name in &o.readers {
        if readers::by_name(name).is_none() {
            let known: Vec<&str> = readers::all().iter().map(|r| r.name).collect();
            return Err(format!("--readers: unknown reader '{name}' (known: {})", known.join(", ")));
        }
    }
    Ok(o)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--child") {
        return child(&args[1..]);
    }
    if args.first().map(String::as_str) == Some("--list") {
        readers::all().iter().for_each(|r| println!("{}", r.name));
        return ExitCode::SUCCESS;
    }
    match parse_options(&args).and_then(|o| supervise(&o)) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("relume-fuzz: {e}");
            ExitCode::from(2)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Child: the in-process loop of one reader
// ---------------------------------------------------------------------------------------------

/// `--child READER INDEX ITERATIONS SEED WORK CORPUS CRASHES BUDGET_MS WALL_MS`
fn child(args: &[String]) -> ExitCode {
    let run = || -> Result<(), String> {
        let [name, index, iterations, seed, work, corpus, crashes, budget_ms, wall_ms] = args else {
            return Err("--child: wrong arguments".into());
        };
        let reader = readers::by_name(name).ok_or("--child: unknown reader")?;
        let number = |s: &String| s.parse::<u64>().map_err(|_| format!("--child: bad number {s}"));
        let wall_ms = number(wall_ms)?;
        let config = Config {
            iterations: number(iterations)?,
            wall_limit: (wall_ms > 0).then(|| Duration::from_millis(wall_ms)),
            seed: number(seed)?,
            input_budget: Duration::from_millis(number(budget_ms)?),
            work: work.into(),
            corpus: Some(corpus.into()),
            crashes: Some(crashes.into()),
        };
        runner::silence_panics();
        let stdout = std::io::stdout();
        let mut out = stdout.lock();
        let report = runner::fuzz_reader(&reader, number(index)?, &config, |_, accepted| {
            // One line per execution: the supervisor's heartbeat and count.
            let _ = writeln!(out, "x{}", u8::from(accepted));
            let _ = out.flush();
        })
        .map_err(|e| format!("{}: {e}", config.work.display()))?;
        for crash in &report.crashes {
            let saved = crash.saved.as_deref().map(Path::display).map(|d| d.to_string()).unwrap_or_default();
            let _ = writeln!(out, "c {saved}\t{}", crash.what.replace('\n', " "));
        }
        let _ = writeln!(out, "done");
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("relume-fuzz child: {e}");
            ExitCode::from(2)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Supervisor
// ---------------------------------------------------------------------------------------------

#[derive(Default)]
struct Tally {
    executions: u64,
    accepted: u64,
    /// (what, saved input)
    crashes: Vec<(String, String)>,
}

enum Event {
    Line(String),
    Eof,
}

/// Runs every selected reader; `Ok(true)` if nothing crashed.
fn supervise(o: &Options) -> Result<bool, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let own_work = o.work.is_none();
    let work =
        o.work.clone().unwrap_or_else(|| std::env::temp_dir().join(format!("relume-fuzz-{}", std::process::id())));
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;
    let selected: Vec<Reader> = if o.readers.is_empty() {
        readers::all()
    } else {
        o.readers.iter().filter_map(|n| readers::by_name(n)).collect()
    };
    println!(
        "relume-fuzz: seed {}, {} iterations per reader{}, {} ms per input, children capped at {} MiB",
        o.seed,
        o.iterations,
        o.seconds.map(|s| format!(" (at most {s} s)")).unwrap_or_default(),
        o.budget.as_millis(),
        o.mem_mb
    );
    println!("{:<12} {:>11} {:>9} {:>8} {:>9}", "reader", "executions", "accepted", "crashes", "execs/s");
    let mut total = Tally::default();
    for reader in &selected {
        let index = readers::all().iter().position(|r| r.name == reader.name).unwrap_or(usize::MAX) as u64;
        let started = Instant::now();
        let tally = fuzz_in_children(&exe, reader, index, o, &work)?;
        let rate = tally.executions as f64 / started.elapsed().as_secs_f64().max(1e-9);
        println!(
            "{:<12} {:>11} {:>9} {:>8} {:>9.0}",
            reader.name,
            tally.executions,
            tally.accepted,
            tally.crashes.len(),
            rate
        );
        for (what, saved) in &tally.crashes {
            println!("  crash: {what}\n         input: {saved}");
        }
        total.executions += tally.executions;
        total.accepted += tally.accepted;
        total.crashes.extend(tally.crashes);
    }
    println!("{:<12} {:>11} {:>9} {:>8}", "total", total.executions, total.accepted, total.crashes.len());
    if own_work {
        let _ = std::fs::remove_dir_all(&work);
    }
    Ok(total.crashes.is_empty())
}

/// One reader, restarted in a fresh child after every abort or hang.
fn fuzz_in_children(exe: &Path, reader: &Reader, index: u64, o: &Options, work: &Path) -> Result<Tally, String> {
    let mut tally = Tally::default();
    let started = Instant::now();
    let silence = o.budget * 10;
    for restart in 0..MAX_RESTARTS as u64 {
        let remaining = o.iterations.saturating_sub(tally.executions);
        let wall_ms = match o.seconds {
            Some(s) => {
                let left = s - started.elapsed().as_secs_f64();
                if left <= 0.0 {
                    break;
                }
                (left * 1000.0).max(1.0) as u64
            }
            None => 0,
        };
        if remaining == 0 {
            break;
        }
        // Each restart takes the next seed stream: the same stream would replay the crash.
        let seed = o.seed.wrapping_add(restart.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let mut command = Command::new("sh");
        command
            .arg("-c")
            .arg("ulimit -v \"$1\" && shift && exec \"$@\"")
            .arg("sh")
            .arg((o.mem_mb * 1024).to_string())
            .arg(exe)
            .arg("--child")
            .args([
                reader.name.to_string(),
                index.to_string(),
                remaining.to_string(),
                seed.to_string(),
                work.display().to_string(),
                o.corpus.display().to_string(),
                o.crashes.display().to_string(),
                o.budget.as_millis().to_string(),
                wall_ms.to_string(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = command.spawn().map_err(|e| format!("cannot start a child: {e}"))?;
        let stdout = child.stdout.take().expect("piped stdout");
        let stderr = child.stderr.take().expect("piped stderr");
        let (send, events) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if send.send(Event::Line(line)).is_err() {
                    return;
                }
            }
            let _ = send.send(Event::Eof);
        });
        // The last lines of stderr say why a child aborted.
        let stderr_tail = std::thread::spawn(move || {
            let mut tail = Vec::new();
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                tail.push(line);
                if tail.len() > 4 {
                    tail.remove(0);
                }
            }
            tail.join(" | ")
        });
        let mut finished = false;
        let mut hung = false;
        loop {
            match events.recv_timeout(silence) {
                Ok(Event::Line(line)) => {
                    if let Some(flag) = line.strip_prefix('x') {
                        tally.executions += 1;
                        tally.accepted += u64::from(flag == "1");
                    } else if let Some(rest) = line.strip_prefix("c ") {
                        let (saved, what) = rest.split_once('\t').unwrap_or((rest, ""));
                        tally.crashes.push((what.to_string(), saved.to_string()));
                    } else if line == "done" {
                        finished = true;
                    }
                }
                Ok(Event::Eof) => break,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    hung = true;
                    // Our own child, by its handle.
                    let _ = child.kill();
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        let status = child.wait().map_err(|e| format!("waiting for a child: {e}"))?;
        let why = stderr_tail.join().unwrap_or_default();
        if finished && status.success() {
            break;
        }
        if !hung && status.code() == Some(2) && tally.executions == 0 {
            return Err(format!("reader {}: the child could not start: {why}", reader.name));
        }
        // The input that killed (or hung) the child is still in its file.
        let input = std::fs::read(runner::current_input(work, reader)).unwrap_or_default();
        let saved = runner::save_crash(&o.crashes, reader, &input)
            .map(|p| p.display().to_string())
            .map_err(|e| format!("saving a crash under {}: {e}", o.crashes.display()))?;
        let what = if hung {
            format!("hang: no progress in {} s", silence.as_secs())
        } else {
            format!("abort: {status}: {why}")
        };
        tally.executions += 1;
        tally.crashes.push((what, saved));
    }
    Ok(tally)
}
