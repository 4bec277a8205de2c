//! `optimize STUDY`: the main job's command-line options; the job itself is [`crate::job`].

use std::path::{Path, PathBuf};

use anyhow::Result;
use optimizer::study::StrategyKind;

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

impl From<&RunArgs> for crate::job::Options {
    fn from(a: &RunArgs) -> Self {
        Self {
            out: a.out.clone(),
            jobs: a.jobs,
            cache_dir: a.cache_dir.clone(),
            no_cache: a.no_cache,
            strategy: a.strategy,
            seed: a.seed,
            quiet: a.quiet,
        }
    }
}

/// The main job. Returns the exit code (0 done, 1 no feasible design); an interrupted run
/// returns the error [`crate::selection::Interrupted`].
pub fn run(path: &Path, args: &RunArgs) -> Result<u8> {
    crate::job::run(path, &args.into())
}
