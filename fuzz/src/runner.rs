//! The in-process fuzzing loop of one reader: draw a base input (a seed, a regression file or
//! an input an earlier iteration's reader accepted), mutate it, write it where the reader
//! reads it, call the reader under `catch_unwind`, and time it. A panic, or an input that
//! takes longer than the budget, is a crash: the input is saved under the crash directory.
//!
//! An abort (a failed allocation, a stack overflow) or a hang cannot be caught in-process;
//! the supervisor in `main.rs` runs this loop in a child process and recovers the input from
//! the file it was written to ([`current_input`]).

use crate::mutate::{below, mutate};
use crate::readers::{input_dir, Mutation, Reader};
use crate::seeds::{stored_zip, zip_members};
use rng::Rng;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Accepted inputs kept as bases for further mutation (deeper than the seeds alone).
const POOL_SIZE: usize = 256;

/// What one run of a reader found.
#[derive(Debug, Default)]
pub struct Report {
    pub executions: u64,
    /// Inputs the reader returned `Ok` for.
    pub accepted: u64,
    pub crashes: Vec<Crash>,
}

#[derive(Debug)]
pub struct Crash {
    /// `panic: <message> at <file:line>` or `slow: <seconds>`.
    pub what: String,
    /// Where the input was saved, if a crash directory was given.
    pub saved: Option<PathBuf>,
}

pub struct Config {
    pub iterations: u64,
    /// Stop early after this much wall time (`make fuzz RELUME_FUZZ_SECONDS=…`); `None` for a
    /// reproducible run of exactly `iterations`.
    pub wall_limit: Option<Duration>,
    pub seed: u64,
    /// Longer than this for one input is a hang.
    pub input_budget: Duration,
    /// Where inputs are written (`<work>/<reader>/<file_name>`).
    pub work: PathBuf,
    /// Regression files of earlier crashes, used as seeds: `<corpus>/<reader>/*`.
    pub corpus: Option<PathBuf>,
    /// Where crashing inputs are saved: `<crashes>/<reader>/crash-<hash>.<ext>`.
    pub crashes: Option<PathBuf>,
}

/// The file the reader's current input is written to (it survives an abort).
pub fn current_input(work: &Path, reader: &Reader) -> PathBuf {
    input_dir(work, reader).join(reader.file_name)
}

/// The message of the last panic, with its location, set by the hook that
/// [`silence_panics`] installs.
static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

thread_local! {
    /// Set while a reader runs under [`execute`]: its panics are expected and caught.
    static IN_READER: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Installs a panic hook that records (instead of printing) the panics of readers run by
/// [`execute`] — thousands of caught panics would flood the output — and leaves every other
/// panic (a failing test's assertion) to the previous hook.
pub fn silence_panics() {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !IN_READER.with(|f| f.get()) {
            return previous(info);
        }
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(non-string panic)".into());
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{message}{at}"));
    }));
}

/// FNV-1a (Fowler, Noll, Vo) of the input: the name of its crash file.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// Saves a crashing input as `<dir>/<reader>/crash-<hash>.<ext>` (the reader's extension, so
/// that the file can be fed to the tools as it is).
pub fn save_crash(dir: &Path, reader: &Reader, input: &[u8]) -> std::io::Result<PathBuf> {
    let ext = Path::new(reader.file_name).extension().and_then(|e| e.to_str()).unwrap_or("bin");
    let folder = dir.join(reader.name);
    std::fs::create_dir_all(&folder)?;
    let path = folder.join(format!("crash-{:016x}.{ext}", fnv1a(input)));
    std::fs::write(&path, input)?;
    Ok(path)
}

/// The regression files of a reader (sorted, so runs are reproducible).
pub fn corpus_files(corpus: &Path, reader: &Reader) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(corpus.join(reader.name)) else { return Vec::new() };
    let mut files: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
    files.sort();
    files
}

/// Writes the companions and returns the seeds (the reader's own, then its regression files).
pub fn prepare(reader: &Reader, work: &Path, corpus: Option<&Path>) -> std::io::Result<Vec<Vec<u8>>> {
    let dir = input_dir(work, reader);
    std::fs::create_dir_all(&dir)?;
    let scratch = dir.join("scratch");
    std::fs::create_dir_all(&scratch)?;
    for (name, bytes) in (reader.companions)(&scratch) {
        std::fs::write(dir.join(name), bytes)?;
    }
    let mut seeds = (reader.seeds)(&scratch);
    std::fs::remove_dir_all(&scratch)?;
    if let Some(corpus) = corpus {
        for file in corpus_files(corpus, reader) {
            seeds.push(std::fs::read(file)?);
        }
    }
    Ok(seeds)
}

/// Runs the reader once on `input` (written to its file first): `Ok(accepted)`, or the panic
/// message.
pub fn execute(reader: &Reader, path: &Path, input: &[u8]) -> std::io::Result<Result<bool, String>> {
    std::fs::write(path, input)?;
    *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = None;
    IN_READER.with(|f| f.set(true));
    let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| (reader.run)(path, input)));
    IN_READER.with(|f| f.set(false));
    Ok(outcome
        .map_err(|_| LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()).take().unwrap_or_else(|| "panic".into())))
}

/// One mutated input derived from `base`.
fn next_input(rng: &mut Rng, reader: &Reader, base: &[u8], seeds: &[Vec<u8>]) -> Vec<u8> {
    if reader.mutation == Mutation::NpzMembers && below(rng, 2) == 0 {
        if let Some(mut members) = zip_members(base).filter(|m| !m.is_empty()) {
            match below(rng, 8) {
                // Drop a member: the reader must name the missing one.
                0 => {
                    members.remove(below(rng, members.len()));
                }
                // Replace a member by another (a dtype or shape the schema does not expect).
                1 => {
                    let (a, b) = (below(rng, members.len()), below(rng, members.len()));
                    members[a].1 = members[b].1.clone();
                }
                _ => {
                    let at = below(rng, members.len());
                    let member_seeds: Vec<Vec<u8>> = members.iter().map(|m| m.1.clone()).collect();
                    members[at].1 = mutate(rng, &members[at].1, &member_seeds);
                }
            }
            return stored_zip(&members);
        }
    }
    mutate(rng, base, seeds)
}

/// Fuzzes one reader; `progress(executions, accepted)` is called after every execution (the
/// supervisor's heartbeat).
pub fn fuzz_reader(
    reader: &Reader,
    reader_index: u64,
    config: &Config,
    mut progress: impl FnMut(u64, bool),
) -> std::io::Result<Report> {
    let seeds = prepare(reader, &config.work, config.corpus.as_deref())?;
    let path = current_input(&config.work, reader);
    let mut rng = Rng::for_stream(config.seed, reader_index);
    let mut pool: Vec<Vec<u8>> = Vec::new();
    let mut report = Report::default();
    let started = Instant::now();
    for i in 0..config.iterations {
        if config.wall_limit.is_some_and(|limit| started.elapsed() > limit) {
            break;
        }
        // The seeds themselves first (each must be accepted: a seed the reader refuses
        // makes the whole run shallow), then mutations.
        let input = if (i as usize) < seeds.len() {
            seeds[i as usize].clone()
        } else {
            let base = if !pool.is_empty() && below(&mut rng, 3) == 0 {
                &pool[below(&mut rng, pool.len())]
            } else {
                &seeds[below(&mut rng, seeds.len())]
            };
            next_input(&mut rng, reader, base, &seeds)
        };
        let start = Instant::now();
        let outcome = execute(reader, &path, &input)?;
        let took = start.elapsed();
        report.executions += 1;
        let accepted = matches!(outcome, Ok(true));
        // The pool takes every accepted input, slow or not, so the inputs a seed gives depend
        // only on the reader's verdicts, never on the machine's load.
        if accepted {
            report.accepted += 1;
            if (i as usize) >= seeds.len() {
                if pool.len() < POOL_SIZE {
                    pool.push(input.clone());
                } else {
                    let at = below(&mut rng, POOL_SIZE);
                    pool[at] = input.clone();
                }
            }
        }
        let what = match outcome {
            Err(message) => Some(format!("panic: {message}")),
            Ok(_) if took > config.input_budget => Some(format!("slow: {:.2} s", took.as_secs_f64())),
            Ok(_) => None,
        };
        if let Some(what) = what {
            let saved = config.crashes.as_deref().map(|dir| save_crash(dir, reader, &input)).transpose()?;
            report.crashes.push(Crash { what, saved });
        }
        progress(report.executions, accepted);
    }
    Ok(report)
}
