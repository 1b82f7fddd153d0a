//! # relume-fuzz: every reader fed mutated files, on stable Rust
//!
//! Nightly toolchains (and so `cargo fuzz`/libFuzzer) are not available here, so this is a
//! coverage-blind mutation fuzzer in the manner of AFL's havoc stage: each reader has a seed
//! corpus of small valid files made by relume's own writers ([`seeds`]); each iteration
//! mutates one ([`mutate`]), writes it where the reader reads it and calls the reader
//! in-process ([`runner`]). A reader must return `Ok` or `Err`: a panic, an abort (a failed
//! allocation, a stack overflow), a hang or an input slower than its time budget is a crash,
//! and the input is saved as `fuzz/corpus/<reader>/crash-<hash>.<ext>`, which the regression
//! test replays forever after. Runs are deterministic: one PCG32 stream per (seed, reader),
//! a fixed iteration count.
//!
//! - `cargo test -p relume-fuzz`: a short run of every reader (fixed iterations) and the
//!   replay of the corpus;
//! - `make fuzz` (`RELUME_FUZZ_ITERATIONS`, `RELUME_FUZZ_SECONDS`, `RELUME_FUZZ_SEED`,
//!   `RELUME_FUZZ_READERS`): long runs, executions and crashes per reader.
//!
//! The binary supervises one child process per reader, so that an abort or a hang is caught
//! too: the child's last input is still in its file (`runner::current_input`) when it dies,
//! and the child's address space is capped (`ulimit -v`) so that an absurd allocation fails
//! at once instead of succeeding lazily.

pub mod mutate;
pub mod readers;
pub mod runner;
pub mod seeds;
