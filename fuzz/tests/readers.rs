//! Every reader fuzzed for a fixed number of iterations (deterministic: seed 0), the corpus of
//! earlier crashes replayed, and the harness itself checked against readers that panic,
//! abort and hang on purpose.

use fuzz::readers::{self, Mutation, Reader};
use fuzz::runner::{self, Config};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Iterations per reader in `cargo test` (about 10 s for all readers on 2 busy cores);
/// `make fuzz` runs 20000 and more.
const TEST_ITERATIONS: u64 = 800;

/// The recording panic hook, installed once for the whole test binary.
fn silence_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(runner::silence_panics);
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus")
}

fn fuzz_binary(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_relume-fuzz")).args(args).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    (out.status.success(), format!("{stdout}{}", String::from_utf8_lossy(&out.stderr)))
}

/// The summary row of `reader`: (executions, accepted, crashes).
fn row(output: &str, reader: &str) -> (u64, u64, u64) {
    let line = output
        .lines()
        .find(|l| l.split_whitespace().next() == Some(reader))
        .unwrap_or_else(|| panic!("no row for {reader}:\n{output}"));
    let n: Vec<u64> = line.split_whitespace().skip(1).take(3).map(|v| v.parse().unwrap()).collect();
    (n[0], n[1], n[2])
}

#[test]
fn every_reader_survives_a_short_deterministic_fuzz_run() {
    let crashes = scratch("short-run-crashes");
    let work = scratch("short-run-work");
    let iterations = TEST_ITERATIONS.to_string();
    let (ok, output) = fuzz_binary(&[
        "--iterations",
        &iterations,
        "--seed",
        "0",
        "--corpus",
        corpus().to_str().unwrap(),
        "--crashes",
        crashes.to_str().unwrap(),
        "--work",
        work.to_str().unwrap(),
    ]);
    println!("{output}");
    for reader in readers::all() {
        let (executions, accepted, crashed) = row(&output, reader.name);
        assert_eq!(executions, TEST_ITERATIONS, "{}: every iteration runs\n{output}", reader.name);
        assert_eq!(crashed, 0, "{}: crashes (inputs under {})\n{output}", reader.name, crashes.display());
        // Every seed is accepted (else the run only exercises the first check of a reader).
        let seeds = (reader.seeds)(&scratch("seed-count")).len() as u64;
        assert!(accepted >= seeds, "{}: {accepted} accepted, fewer than its {seeds} seeds\n{output}", reader.name);
    }
    assert!(ok, "{output}");
    assert!(!crashes.exists() || std::fs::read_dir(&crashes).unwrap().next().is_none(), "nothing saved");
}

/// Each file of `fuzz/corpus/<reader>/` crashed that reader once (named after the input's
/// hash); now it must give `Ok` or `Err` within the time budget.
#[test]
fn every_crash_of_the_corpus_is_fixed() {
    silence_panics();
    let work = scratch("replay");
    let mut replayed = 0;
    for reader in readers::all() {
        let files = runner::corpus_files(&corpus(), &reader);
        if files.is_empty() {
            continue;
        }
        runner::prepare(&reader, &work, None).unwrap();
        let path = runner::current_input(&work, &reader);
        for file in files {
            let input = std::fs::read(&file).unwrap();
            let start = Instant::now();
            let outcome = runner::execute(&reader, &path, &input).unwrap();
            assert!(outcome.is_ok(), "{}: {}", file.display(), outcome.unwrap_err());
            assert!(start.elapsed() < Duration::from_secs(2), "{}: {:?}", file.display(), start.elapsed());
            replayed += 1;
        }
    }
    assert!(replayed >= 7, "the corpus holds the crashes found so far ({replayed} replayed)");
}

#[test]
fn every_seed_is_a_valid_file_of_its_format() {
    silence_panics();
    let work = scratch("seeds");
    for reader in readers::all() {
        let seeds = runner::prepare(&reader, &work, None).unwrap();
        assert!(!seeds.is_empty(), "{}", reader.name);
        let path = runner::current_input(&work, &reader);
        for (i, seed) in seeds.iter().enumerate() {
            assert_eq!(runner::execute(&reader, &path, seed).unwrap(), Ok(true), "{} seed {i}", reader.name);
        }
    }
}

/// A reader that panics on inputs containing "boom" (which splicing its seeds finds) and is slow
/// on "slow" (one of its seeds).
fn test_reader(name: &'static str) -> Reader {
    Reader {
        name,
        file_name: "input.txt",
        companions: |_| Vec::new(),
        seeds: |_| vec![b"bo".to_vec(), b"om".to_vec(), b"slow".to_vec()],
        mutation: Mutation::Bytes,
        run: |_, bytes| {
            let text = String::from_utf8_lossy(bytes);
            if text.contains("boom") {
                panic!("found boom");
            }
            if text.contains("slow") {
                std::thread::sleep(Duration::from_millis(25));
            }
            true
        },
    }
}

#[test]
fn the_loop_saves_panicking_and_slow_inputs_and_is_deterministic() {
    silence_panics();
    let reader = test_reader("selftest-panic");
    let run_with = |seed, budget_ms| {
        let dir = scratch(&format!("loop-{seed}-{budget_ms}"));
        let config = Config {
            iterations: 1000,
            wall_limit: None,
            seed,
            input_budget: Duration::from_millis(budget_ms),
            work: dir.join("work"),
            corpus: None,
            crashes: Some(dir.join("crashes")),
        };
        runner::fuzz_reader(&reader, 0, &config, |_, _| {}).unwrap()
    };
    let run = |seed| run_with(seed, 10);
    let report = run(5);
    assert_eq!(report.executions, 1000);
    let panics: Vec<_> = report.crashes.iter().filter(|c| c.what.starts_with("panic: found boom")).collect();
    assert!(!panics.is_empty(), "splicing the seeds finds boom: {:?}", report.crashes);
    for crash in &panics {
        let saved = std::fs::read(crash.saved.as_ref().unwrap()).unwrap();
        assert!(String::from_utf8_lossy(&saved).contains("boom"), "the saved input is the crashing one");
    }
    assert!(report.crashes.iter().any(|c| c.what.starts_with("slow: ")), "{:?}", report.crashes);
    // The same inputs in the same order (which are slow depends on the machine's load).
    let again = run(5);
    let panics = |r: &runner::Report| {
        r.crashes.iter().filter(|c| c.what.starts_with("panic")).map(|c| c.saved.clone()).collect::<Vec<_>>()
    };
    let names = |r: &runner::Report| {
        panics(r).into_iter().map(|p| p.unwrap().file_name().unwrap().to_owned()).collect::<Vec<_>>()
    };
    assert_eq!(names(&report), names(&again));
    assert_eq!(report.accepted, again.accepted);
    // Timing never steers the inputs: every input slow, or none, gives the same sequence.
    let (all_slow, none_slow) = (run_with(5, 0), run_with(5, 60_000));
    assert!(all_slow.crashes.iter().filter(|c| c.what.starts_with("slow: ")).count() > 900);
    assert_eq!(names(&all_slow), names(&report));
    assert_eq!(names(&none_slow), names(&report));
    assert_eq!((all_slow.accepted, none_slow.accepted), (report.accepted, report.accepted));
}

#[test]
fn the_supervisor_survives_aborts_and_hangs_and_keeps_the_input() {
    for (reader, what) in [("selftest-abort", "abort: "), ("selftest-hang", "hang: ")] {
        let crashes = scratch(&format!("{reader}-crashes"));
        let (ok, output) = fuzz_binary(&[
            "--readers",
            reader,
            "--iterations",
            "6",
            "--budget-ms",
            "100",
            "--crashes",
            crashes.to_str().unwrap(),
            "--corpus",
            crashes.to_str().unwrap(),
        ]);
        assert!(!ok, "crashes make the exit status non-zero: {output}");
        let (executions, _, crashed) = row(&output, reader);
        assert_eq!(executions, 6, "{output}");
        assert!(crashed >= 1 && output.contains(what), "{output}");
        let saved: Vec<_> = std::fs::read_dir(crashes.join(reader)).unwrap().map(|e| e.unwrap().path()).collect();
        assert!(!saved.is_empty(), "{output}");
        for file in saved {
            assert!(std::fs::read(&file).unwrap().len() > 2, "the saved input is one that crashes: {}", file.display());
        }
    }
}
