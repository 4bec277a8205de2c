//! `optimize`: the slow-connect sprag clutch optimiser's command line.
//!
//! Thin by design: argument parsing, printing and exit codes live here; every subcommand is one
//! module of [`cmd`] on top of the library crates (the main job and its analyses are the
//! `workflow` crate). Exit codes: 0 done; 1 done but no feasible
//! design; 2 bad input or error (the message names the file, key and line and lists every
//! problem found); 130 the main job was interrupted (SIGINT, SIGTERM or SIGHUP; run the same
//! command again to resume from the cache).

mod cmd;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Design tool for slow-connect (unequal-length) sprag clutches.
#[derive(Debug, Parser)]
#[command(
    name = "optimize",
    version,
    about,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    /// Study file to run (the main job): statics, design search, Pareto report.
    study: Option<PathBuf>,
    #[command(flatten)]
    run: cmd::main_job::RunArgs,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Validate a study and list every problem.
    Check {
        /// Study file.
        study: PathBuf,
    },
    /// Statics and lift-off of every sprag type of a study.
    Statics {
        /// Study file.
        study: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Simulate one engagement.
    Simulate {
        /// Study file.
        study: PathBuf,
        /// Design SPEC: baseline, 6E, E@1,3,6,8,11,13, B@1,6,11+D@2,7,12, or a named mix.
        #[arg(long)]
        design: String,
        /// Print JSON instead of a summary.
        #[arg(long)]
        json: bool,
        /// Write the time history to FILE (.csv or .parquet).
        #[arg(long)]
        trace: Option<PathBuf>,
        /// Scenario: `engagement` (the study's run, default) or `liftoff` (the study's
        /// lift-off test: inner ring held, outer ring spun up; each slot's release speed).
        #[arg(long, default_value = "engagement")]
        scenario: String,
    },
    /// Evaluate designs read as JSON lines on stdin; write metrics as JSON lines.
    #[command(after_help = cmd::evaluate::IO_HELP)]
    Evaluate {
        /// Study file.
        study: PathBuf,
        /// Cache directory (default: $OPTIMIZE_CACHE_DIR or .optimize-cache).
        #[arg(long)]
        cache_dir: Option<PathBuf>,
        /// Bypass the cache.
        #[arg(long)]
        no_cache: bool,
        /// Parallel evaluations (within a batch).
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Answer every N designs together (default 1: each line is answered and flushed as
        /// soon as it is evaluated); a blank line or the end of input answers a partial batch.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        batch: u64,
    },
    /// Fit the model's unknown parameters to the baseline reference data.
    Calibrate {
        /// Calibration file (e.g. studies/calibration/baseline.toml).
        calibration: PathBuf,
    },
}

fn main() -> ExitCode {
    ignore_file_size_signal();
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Check { study }) => cmd::check::check(&study),
        Some(Command::Statics { study, json }) => cmd::statics::statics(&study, json),
        Some(Command::Simulate {
            study,
            design,
            json,
            trace,
            scenario,
        }) => match scenario.as_str() {
            "engagement" => cmd::simulate::simulate(&study, &design, json, trace.as_deref()),
            "liftoff" => cmd::simulate::simulate_liftoff(&study, &design, json),
            other => Err(anyhow::anyhow!(
                "--scenario: expected `engagement` or `liftoff`, got `{other}`"
            )),
        },
        Some(Command::Evaluate {
            study,
            cache_dir,
            no_cache,
            jobs,
            batch,
        }) => cmd::evaluate::evaluate(&study, cache_dir, no_cache, jobs, batch as usize),
        Some(Command::Calibrate { calibration }) => cmd::calibrate::calibrate(&calibration),
        None => match cli.study {
            Some(study) => cmd::main_job::run(&study, &cli.run),
            None => {
                eprintln!(
                    "optimize: give a study file (optimize studies/slow_connect.toml) or a command; see --help"
                );
                return ExitCode::from(2);
            }
        },
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            // Not `eprintln!`: stderr may be gone (a closed terminal after SIGHUP).
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "optimize: {e:#}");
            if e.downcast_ref::<workflow::Error>()
                .is_some_and(workflow::Error::is_interrupted)
            {
                ExitCode::from(130)
            } else {
                ExitCode::from(2)
            }
        }
    }
}

/// Over a file-size limit (`ulimit -f`) the kernel sends SIGXFSZ, whose default action ends
/// the process at once, leaving a temporary folder behind and saying nothing. Ignored, the
/// write fails with EFBIG instead, which the writer reports, naming the file, and cleans up.
fn ignore_file_size_signal() {
    // SAFETY: setting a signal's disposition to SIG_IGN installs no handler code, and this
    // runs first in `main`, before any thread is started.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}
