//! `optimize STUDY`: the main job's command-line options, its signal handling and what it
//! prints; the job itself is [`workflow::job`].

use std::path::{Path, PathBuf};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;
use optimizer::study::StrategyKind;
use workflow::job::Options;

/// Options of the main job.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// Output folder (default results/<study name>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Parallel evaluations (never inside one simulation).
    #[arg(long, default_value_t = default_jobs())]
    pub jobs: usize,
    /// Cache directory (default: $OPTIMIZE_CACHE_DIR or .optimize-cache).
    #[arg(long)]
    pub cache_dir: Option<PathBuf>,
    /// Bypass the evaluation cache.
    #[arg(long)]
    pub no_cache: bool,
    /// Override the study's search strategy.
    #[arg(long, value_parser = strategy_parser())]
    pub strategy: Option<StrategyKind>,
    /// Override the study's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Run the analyses (robustness, sensitivity, scatter builds) on the Dask cluster of this
    /// scheduler (e.g. tcp://host:8786), through the Python package: runs
    /// `$OPTIMIZE_PYTHON -m sprag` (default python3) with these options. The cache directory
    /// must be one that every worker sees.
    #[arg(long, value_name = "ADDRESS")]
    pub scheduler: Option<String>,
    /// Threads of one analysis task on a Dask worker (with --scheduler).
    #[arg(long, default_value_t = 1, requires = "scheduler")]
    pub worker_jobs: usize,
}

/// `--strategy`: the study's spellings ([`StrategyKind::tag`]), listed as clap's possible values.
fn strategy_parser() -> impl clap::builder::TypedValueParser<Value = StrategyKind> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(StrategyKind::ALL.map(StrategyKind::tag))
        .try_map(|s| s.parse::<StrategyKind>())
}

/// Default `--jobs`: the machine's available parallelism.
fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

impl RunArgs {
    /// The library's options for these arguments, stopped by `interrupt`.
    fn options(&self, interrupt: Arc<AtomicBool>) -> Options {
        Options {
            out: self.out.clone(),
            jobs: self.jobs,
            cache_dir: self.cache_dir.clone(),
            no_cache: self.no_cache,
            strategy: self.strategy,
            seed: self.seed,
            quiet: self.quiet,
            interrupt: Some(interrupt),
            runner: None,
            worker_jobs: 0,
        }
    }
}

/// The main job ([`workflow::job::run`]) with SIGINT, SIGTERM and SIGHUP stopping it; prints
/// the recommendation (or the binding constraints) and returns the exit code (0 done, 1 no
/// feasible design). An interruption is the error [`workflow::Error::Interrupted`]. With
/// `--scheduler` the job runs through the Python package ([`super::cluster`]).
pub fn run(path: &Path, args: &RunArgs) -> Result<u8> {
    if let Some(scheduler) = &args.scheduler {
        return super::cluster::run(path, args, scheduler);
    }
    let report = workflow::job::run(path, &args.options(interrupt_flag()))?;
    let html = report.out_dir.join("report.html");
    match &report.summary.recommended {
        Some(rec) => {
            println!(
                "recommended design: {} ({}); report: {}",
                rec.design,
                rec.explicit,
                html.display()
            );
            Ok(0)
        }
        None => {
            println!("no feasible design. Binding constraints of the evaluated designs:");
            for b in &report.binding_constraints {
                println!(
                    "  {}: binds {} designs, worst margin {:.4}",
                    b.name, b.designs, b.worst_margin
                );
            }
            println!("report: {}", html.display());
            Ok(1)
        }
    }
}

/// Set by the handler of SIGINT, SIGTERM and SIGHUP (ctrlc's `termination` feature: a
/// `kill`, a closed terminal or a batch system's stop end the run as Ctrl-C does, nothing
/// computed lost); the evaluator stops starting new work when it is set.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    // A second signal while finishing in-flight work ends the process at once (the cache is
    // still consistent: every entry is written atomically).
    let _ = ctrlc::set_handler(move || {
        if f.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        // Not `eprintln!`: after SIGHUP the terminal may be gone, and a failed write must not
        // panic the handler.
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "optimize: interrupted — finishing in-flight evaluations and flushing the cache"
        );
    });
    flag
}
