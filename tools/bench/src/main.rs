//! `optimize-bench [engine|study|surrogate|sweep|all] [--study FILE]`: benchmarks that print a
//! table (DESIGN.md, "Quality bar"). A development tool of the source tree, not part of the
//! shipped `optimize` binary: it finds the bundled studies and keeps its cache through the
//! checkout's path, and times the main job by running the `optimize` binary built beside it. Timings are wall-clock on the machine at hand; the targets
//! quoted in the tables are for a release build on 2 cores.
//!
//! * `engine`: one engagement run of slow_connect (baseline and 6E), median / min / max over
//!   [`ENGINE_RUNS`] single-threaded runs, plus the engine's own solver statistics.
//! * `study`: the slow_connect main job as a user runs it (the real binary, `--quiet`, temporary
//!   output and cache folders), cold (fresh cache, robustness included) and warm (same cache),
//!   median of [`STUDY_REPEATS`].
//! * `surrogate`: on studies/extended.toml, the exhaustive search (ground truth, through a
//!   dedicated cache under `target/bench-cache/` so reruns are quick) against the surrogate
//!   strategy with seeds 1..=5 for both acquisitions (ParEGO, EHVI), each from an empty cache
//!   (no cache at all: its simulation count is what it really simulated). Hypervolumes share one
//!   reference point, derived from the exhaustive set.
//! * `sweep`: the engine robustness sweep: a seeded Latin-hypercube sample of (design, engine
//!   parameters, scenario) over declared ranges, every run inside `catch_unwind`, with counts of
//!   engaged / failed runs by reason, invalid inputs by reason and panics (must be 0).
//! * `all`: everything above; the surrogate bench only if its exhaustive ground truth is
//!   already cached (it takes minutes to build; the output says so otherwise).
//!
//! One module per bench ([`engine`], [`study`], [`surrogate`], [`sweep`]), each with its
//! entry `bench`, plus [`shared`] (study lookup, statistics, table formatting).
//!
//! The criterion benches (`cargo bench -p model`, `cargo bench -p search`) time the same
//! engagement run and the surrogate's model fitting statistically; these tables are the readable
//! report.

mod engine;
mod shared;
mod study;
mod surrogate;
mod sweep;

use std::path::{Path, PathBuf};

use anyhow::Result;

use shared::study_or;

/// Single-threaded engine runs per design in `bench engine`.
pub const ENGINE_RUNS: usize = 50;
/// Repeats of the cold / warm main job in `bench study`.
pub const STUDY_REPEATS: usize = 3;
/// Seeds of the surrogate runs in `bench surrogate`.
pub const SURROGATE_SEEDS: std::ops::RangeInclusive<u64> = 1..=5;
/// Samples of the robustness sweep.
pub const SWEEP_SAMPLES: usize = 1000;
/// Seed of the robustness sweep's Latin hypercube.
pub const SWEEP_SEED: u64 = 20_240_601;

/// Benchmarks of the sprag-clutch optimiser that print a table.
#[derive(Debug, clap::Parser)]
#[command(name = "optimize-bench", version, about)]
struct Cli {
    /// Which bench: engine, study, surrogate, sweep, all.
    #[arg(default_value = "all")]
    which: String,
    /// Study file (default depends on the bench).
    #[arg(long)]
    study: Option<PathBuf>,
}

fn main() -> std::process::ExitCode {
    let cli = <Cli as clap::Parser>::parse();
    match run(&cli.which, cli.study.as_deref()) {
        Ok(code) => std::process::ExitCode::from(code),
        Err(e) => {
            eprintln!("optimize-bench: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Runs the named bench.
fn run(which: &str, study: Option<&Path>) -> Result<u8> {
    match which {
        "engine" => engine::bench(&study_or(study, "slow_connect.toml")),
        "study" => study::bench(&study_or(study, "slow_connect.toml")),
        "surrogate" => surrogate::bench(&study_or(study, "extended.toml"), true),
        "sweep" => sweep::bench(&study_or(study, "extended.toml")),
        "all" => {
            // `--study` applies to the benches of the main study; the surrogate and sweep
            // benches keep their larger default space.
            let main = study_or(study, "slow_connect.toml");
            let extended = study_or(None, "extended.toml");
            engine::bench(&main)?;
            println!();
            study::bench(&main)?;
            println!();
            surrogate::bench(&extended, false)?;
            println!();
            sweep::bench(&extended)
        }
        other => anyhow::bail!(
            "unknown bench `{other}`: choose engine, study, surrogate, sweep or all{}",
            optimizer::study::did_you_mean(
                other,
                &["engine", "study", "surrogate", "sweep", "all"]
            )
        ),
    }
}
