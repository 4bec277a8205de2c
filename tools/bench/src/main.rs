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
//! The criterion benches (`cargo bench -p model`, `cargo bench -p optimizer`) time the same
//! engagement run and the surrogate's model fitting statistically; these tables are the readable
//! report.

use std::collections::{BTreeMap, HashMap};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};

use model::engine::{
    self, ChainCompliance, ClutchModel, EngineParams, EventCounts, Scenario, SolverStats,
};
use optimizer::cache::{Cache, CacheKey};
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::space;
use optimizer::evaluator::{Evaluator, Source};
use optimizer::pareto::{ReferencePoint, hypervolume};
use optimizer::problem::{Outcome, Problem};
use optimizer::sampling::latin_hypercube;
use optimizer::search::{Executor, Strategy, Termination};
use optimizer::surrogate::Acquisition;

/// One timed row of the engine bench: its label and the work to time.
type BenchRow<'a> = (String, Box<dyn Fn() -> Result<()> + 'a>);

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

/// Targets of `bench study` (release build, 2 cores).
const COLD_TARGET_S: f64 = 15.0;
const WARM_TARGET_S: f64 = 2.0;
/// Acceptance of `bench surrogate`: mean hypervolume ratio and simulation share.
const HV_TARGET: f64 = 0.99;
const SIM_SHARE_TARGET: f64 = 0.20;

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

/// The source tree this tool was built from (the workspace root).
fn source_tree() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `optimize` binary the study bench times: `$OPTIMIZE_BIN`, else the one built beside this
/// tool (`cargo build --release` builds both into `target/release/`).
fn optimize_binary() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("OPTIMIZE_BIN").filter(|v| !v.is_empty()) {
        return Ok(PathBuf::from(p));
    }
    let me = std::env::current_exe().context("locating optimize-bench")?;
    let exe = me.with_file_name(format!("optimize{}", std::env::consts::EXE_SUFFIX));
    anyhow::ensure!(
        exe.exists(),
        "no optimize binary beside {} (build it: cargo build --release --bin optimize), or set OPTIMIZE_BIN",
        me.display()
    );
    Ok(exe)
}

/// Runs the named bench.
fn run(which: &str, study: Option<&Path>) -> Result<u8> {
    match which {
        "engine" => engine_bench(&study_or(study, "slow_connect.toml")),
        "study" => study_bench(&study_or(study, "slow_connect.toml")),
        "surrogate" => surrogate_bench(&study_or(study, "extended.toml"), true),
        "sweep" => sweep_bench(&study_or(study, "extended.toml")),
        "all" => {
            // `--study` applies to the benches of the main study; the surrogate and sweep
            // benches keep their larger default space.
            let main = study_or(study, "slow_connect.toml");
            let extended = study_or(None, "extended.toml");
            engine_bench(&main)?;
            println!();
            study_bench(&main)?;
            println!();
            surrogate_bench(&extended, false)?;
            println!();
            sweep_bench(&extended)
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

// ---------------------------------------------------------------------------------------------
// Shared helpers.

/// The given study, else `studies/<name>` from the current folder, else from the source tree.
fn study_or(study: Option<&Path>, name: &str) -> PathBuf {
    if let Some(s) = study {
        return s.to_path_buf();
    }
    let local = Path::new("studies").join(name);
    if local.exists() {
        return local;
    }
    source_tree().join("studies").join(name)
}

/// The clutch problem of a study.
fn problem(path: &Path) -> Result<ClutchProblem> {
    let study = optimizer::study::load(path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let setup = optimizer::clutch::setup::setup(&study).map_err(|e| anyhow::anyhow!("{e}"))?;
    ClutchProblem::new(setup).map_err(|e| anyhow::anyhow!("{e}"))
}

fn jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Median, minimum, maximum and mean of a sample.
#[derive(Debug, Clone, Copy)]
struct Stats {
    median: f64,
    min: f64,
    max: f64,
    mean: f64,
}

impl Stats {
    fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n == 0 {
            return Self {
                median: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
                mean: f64::NAN,
            };
        }
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Self {
            median,
            min: v[0],
            max: v[n - 1],
            mean: v.iter().sum::<f64>() / n as f64,
        }
    }
}

fn rule(width: usize) -> String {
    "-".repeat(width)
}

fn opt(x: Option<f64>, prec: usize) -> String {
    x.map(|v| format!("{v:.prec$}"))
        .unwrap_or_else(|| "n/a".to_string())
}

/// Total events of a run (sprag-type events count once per type).
fn event_total(e: &EventCounts) -> u64 {
    [
        e.release,
        e.first_sync,
        e.speed_forward,
        e.speed_reversal,
        e.ramp_end,
        e.detach,
        e.rebond,
        e.unload,
        e.limit_reached,
        e.saturation_start,
        e.saturation_end,
        e.lock_window_enter,
        e.lock_window_leave,
        e.lock_up,
    ]
    .iter()
    .map(|&x| u64::from(x))
    .sum()
}

/// A reason with its numbers replaced by `#`, so that runs failing the same way group together.
fn reason_class(reason: &str) -> String {
    let mut out = String::with_capacity(reason.len());
    let mut chars = reason.chars().peekable();
    while let Some(c) = chars.next() {
        let starts_number = c.is_ascii_digit()
            || ((c == '-' || c == '+' || c == '.')
                && chars.peek().is_some_and(|n| n.is_ascii_digit())
                && !out.ends_with(|p: char| p.is_alphanumeric()));
        if starts_number {
            while chars
                .peek()
                .is_some_and(|n| n.is_ascii_digit() || matches!(n, '.' | 'e' | 'E' | '-' | '+'))
            {
                chars.next();
            }
            out.push('#');
        } else {
            out.push(c);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// bench engine

fn engine_bench(path: &Path) -> Result<u8> {
    let problem = problem(path)?;
    let compliance = ChainCompliance::new(problem.setup.clutch());
    let clutch = ClutchModel::from_installed(problem.setup.clutch(), &compliance);
    let designs = [
        ("baseline", problem.parse_design("baseline")?),
        ("6E", problem.parse_design("6E")?),
    ];
    println!(
        "bench engine: one engagement run of `{}` ({}), single thread, {ENGINE_RUNS} runs after 3 warm-up runs",
        problem.setup.study.name,
        path.display()
    );
    println!(
        "{:<34} {:>5} {:>10} {:>10} {:>10}",
        "run", "runs", "median ms", "min ms", "max ms"
    );
    println!("{}", rule(73));
    let mut runs = Vec::new();
    for (label, design) in &designs {
        let layout = problem.layout(design).map_err(|e| anyhow::anyhow!(e))?;
        let once = |trace: bool| {
            engine::simulate(
                &clutch,
                std::hint::black_box(&layout),
                &problem.engine,
                &problem.scenario,
                &problem.solver,
                trace,
            )
        };
        let mut rows: Vec<BenchRow<'_>> = vec![
            (
                format!("{label}: engine::simulate"),
                Box::new(|| {
                    once(false)?;
                    Ok(())
                }),
            ),
            (
                format!("{label}: engine::simulate + trace"),
                Box::new(|| {
                    once(true)?;
                    Ok(())
                }),
            ),
            (
                format!("{label}: evaluate (checks + run)"),
                Box::new(|| {
                    std::hint::black_box(problem.evaluate(design));
                    Ok(())
                }),
            ),
        ];
        for (name, f) in rows.drain(..) {
            for _ in 0..3 {
                f()?;
            }
            let mut ms = Vec::with_capacity(ENGINE_RUNS);
            for _ in 0..ENGINE_RUNS {
                let t = Instant::now();
                f()?;
                ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let s = Stats::of(&ms);
            println!(
                "{name:<34} {ENGINE_RUNS:>5} {:>10.3} {:>10.3} {:>10.3}",
                s.median, s.min, s.max
            );
        }
        runs.push((label, once(false)?));
    }
    println!();
    println!("engine solver statistics (one run; deterministic):");
    println!(
        "{:<9} {:>6} {:>6} {:>7} {:>7} {:>7} {:>7} {:>6} {:>10} {:>10} {:>7} {:>9} {:>9}",
        "design",
        "steps",
        "rejct",
        "rhs",
        "model",
        "solves",
        "iters",
        "events",
        "min step s",
        "max step s",
        "engaged",
        "t_e s",
        "peak r/s²"
    );
    println!("{}", rule(111));
    for (label, r) in &runs {
        let s: &SolverStats = &r.solver;
        println!(
            "{:<9} {:>6} {:>6} {:>7} {:>7} {:>7} {:>7} {:>6} {:>10.3e} {:>10.3e} {:>7} {:>9} {:>9.1}",
            label,
            s.steps,
            s.rejected_steps,
            s.rhs_evaluations,
            s.model_evaluations,
            s.load_solves,
            s.load_iterations,
            event_total(&s.events),
            s.min_step_s,
            s.max_step_s,
            r.engaged,
            opt(r.metrics.engagement_time_s, 5),
            r.metrics.peak_outer_accel_rad_s2
        );
    }
    println!(
        "(rhs = right-hand-side evaluations by the integrator, model = full model evaluations, solves/iters = load solves and their Newton iterations)"
    );
    Ok(0)
}

// ---------------------------------------------------------------------------------------------
// bench study

/// A fresh temporary folder, removed when dropped.
fn temp_dir(tag: &str) -> Result<tempfile::TempDir> {
    tempfile::Builder::new()
        .prefix(&format!("optimize-bench-{tag}-"))
        .tempdir()
        .with_context(|| format!("creating a temporary folder for {tag}"))
}

/// Runs the main job in a child process (the real binary, as a user runs it); returns the wall
/// time and the printed recommendation.
fn main_job(path: &Path, out: &Path, cache: &Path) -> Result<(f64, String)> {
    let exe = optimize_binary()?;
    let started = Instant::now();
    let output = std::process::Command::new(&exe)
        .arg(path)
        .arg("--quiet")
        .arg("--out")
        .arg(out)
        .arg("--cache-dir")
        .arg(cache)
        .arg("--jobs")
        .arg(jobs().to_string())
        .env_remove(optimizer::cache::CACHE_DIR_ENV)
        .output()
        .with_context(|| format!("running {}", exe.display()))?;
    let wall = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&output.stdout);
    if output.status.code().is_none_or(|c| c > 1) {
        anyhow::bail!(
            "the main job on {} failed ({}): {}",
            path.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let recommended = stdout
        .lines()
        .find_map(|l| l.strip_prefix("recommended design: "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or("none")
        .to_string();
    Ok((wall, recommended))
}

fn study_bench(path: &Path) -> Result<u8> {
    println!(
        "bench study: the main job on {} (real binary, --quiet, --jobs {}), median of {STUDY_REPEATS}; cold = fresh cache (robustness included), warm = same cache",
        path.display(),
        jobs()
    );
    let mut cold = Vec::new();
    let mut warm = Vec::new();
    let mut recommended = Vec::new();
    for rep in 0..STUDY_REPEATS {
        let cache = temp_dir(&format!("cache{rep}"))?;
        let out = temp_dir(&format!("out{rep}"))?;
        let (t, r) = main_job(path, out.path(), cache.path())?;
        cold.push(t);
        recommended.push(r);
        let (t, r) = main_job(path, out.path(), cache.path())?;
        warm.push(t);
        recommended.push(r);
    }
    let same = recommended.windows(2).all(|w| w[0] == w[1]);
    println!(
        "{:<6} {:>5} {:>10} {:>10} {:>10} {:>10} {:>6}  recommended",
        "run", "runs", "median s", "min s", "max s", "target s", "ok"
    );
    println!("{}", rule(76));
    let mut all_ok = true;
    for (name, times, target) in [
        ("cold", &cold, COLD_TARGET_S),
        ("warm", &warm, WARM_TARGET_S),
    ] {
        let s = Stats::of(times);
        let ok = s.median <= target;
        all_ok &= ok;
        println!(
            "{name:<6} {:>5} {:>10.2} {:>10.2} {:>10.2} {:>10.1} {:>6}  {}",
            times.len(),
            s.median,
            s.min,
            s.max,
            target,
            if ok { "yes" } else { "NO" },
            if same {
                recommended[0].clone()
            } else {
                recommended.join(",")
            }
        );
    }
    println!(
        "targets (release, 2 cores): cold ≤ {COLD_TARGET_S} s, warm ≤ {WARM_TARGET_S} s: {}",
        if all_ok { "met" } else { "MISSED" }
    );
    Ok(0)
}

// ---------------------------------------------------------------------------------------------
// bench surrogate

/// The dedicated cache of the benches: `$OPTIMIZE_BENCH_CACHE_DIR`, else `target/bench-cache`
/// of the source tree.
fn bench_cache_dir() -> PathBuf {
    match std::env::var_os("OPTIMIZE_BENCH_CACHE_DIR") {
        Some(v) if !v.is_empty() => PathBuf::from(v),
        _ => source_tree().join("target/bench-cache"),
    }
}

/// What the exhaustive ground truth cost when it was first computed, and the screening
/// verdicts (static checks, no simulation) of its candidates. Kept beside the cache entries,
/// which keep the simulated outcomes; the file name hashes the problem's context and the
/// candidate list, so a changed model or space never reuses it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct GroundTruthRecord {
    study: String,
    candidates: usize,
    simulated: usize,
    screen_wall_s: f64,
    /// `None` when every outcome was already in the cache when the record was written.
    simulate_wall_s: Option<f64>,
    jobs: usize,
    /// Candidates rejected by screening, with their verdicts.
    screened: Vec<(usize, Outcome)>,
}

/// Where the record of a problem's ground truth over a candidate list lives.
fn ground_truth_record_path(
    cache_dir: &Path,
    problem: &ClutchProblem,
    candidates: &[Design],
) -> PathBuf {
    let specs: Vec<String> = candidates.iter().map(Design::explicit_spec).collect();
    let key = CacheKey::from_parts(&problem.context_key(), &specs.join(";"));
    cache_dir
        .join("ground-truth")
        .join(format!("{}.json", &key.as_str()[..32]))
}

/// The clutch problem with its screening verdicts computed once, up front.
///
/// Screening (the static checks: angle, wear, minimum long count, lift and ring stress from the
/// convex load sharing) costs about as much as a simulation here and the executor and the
/// evaluator both run it serially, for every candidate, on every search. The bench computes the
/// verdicts once, on every core, and shares them between the ground truth and the surrogate
/// runs. Everything else, `evaluate` above all, is the clutch problem's own: the simulation
/// counts are unchanged.
struct ScreenedOnce<'a> {
    inner: &'a ClutchProblem,
    verdicts: HashMap<Design, Option<Outcome>>,
}

impl Problem for ScreenedOnce<'_> {
    type Design = Design;
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn context_key(&self) -> String {
        self.inner.context_key()
    }
    fn objective_names(&self) -> Vec<String> {
        self.inner.objective_names()
    }
    fn features(&self, design: &Design) -> Vec<f64> {
        self.inner.features(design)
    }
    fn screen(&self, design: &Design) -> Option<Outcome> {
        match self.verdicts.get(design) {
            Some(v) => v.clone(),
            None => self.inner.screen(design),
        }
    }
    fn evaluate(&self, design: &Design) -> Outcome {
        self.inner.evaluate(design)
    }
}

/// Screens every candidate on `workers` threads; returns the rejected ones (index, verdict).
fn screen_all(
    problem: &ClutchProblem,
    candidates: &[Design],
    workers: usize,
) -> Vec<(usize, Outcome)> {
    let workers = workers.max(1);
    let mut out: Vec<(usize, Outcome)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                scope.spawn(move || {
                    candidates
                        .iter()
                        .enumerate()
                        .skip(w)
                        .step_by(workers)
                        .filter_map(|(i, d)| {
                            catch_unwind(AssertUnwindSafe(|| problem.screen(d)))
                                .unwrap_or_else(|_| Some(Outcome::failed("screen panicked")))
                                .map(|o| (i, o))
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    out.sort_by_key(|(i, _)| *i);
    out
}

/// Indices (ascending) of the non-dominated points of a two-objective set: the one front
/// function of the workspace, [`optimizer::pareto::pareto_front`].
fn front_2d(points: &[[f64; 2]]) -> Vec<usize> {
    let points: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
    optimizer::pareto::pareto_front(&points)
}

/// One surrogate run's result against the ground truth.
struct SurrogateRow {
    acquisition: Acquisition,
    seed: u64,
    simulated: usize,
    share: f64,
    hv_ratio: f64,
    hits: usize,
    found: String,
    to_target: Option<usize>,
    termination: String,
    wall_s: f64,
}

fn termination_text(t: &Termination) -> String {
    match t {
        Termination::BudgetReached { budget } => format!("budget {budget}"),
        Termination::NoPromisingCandidate { .. } => "no promising".into(),
        Termination::Exhausted => "exhausted".into(),
        Termination::StrategyDone => "strategy done".into(),
        Termination::AllScreened => "all screened".into(),
        Termination::NoCandidates => "no candidates".into(),
    }
}

fn acquisition_name(a: Acquisition) -> &'static str {
    match a {
        Acquisition::Parego => "parego",
        Acquisition::Ehvi => "ehvi",
    }
}

fn surrogate_bench(path: &Path, build_truth: bool) -> Result<u8> {
    let clutch_problem = problem(path)?;
    let study = clutch_problem.setup.study.clone();
    if clutch_problem.objective_names().len() != 2 {
        anyhow::bail!(
            "bench surrogate compares two-objective fronts; the study has {}",
            clutch_problem.objective_names().len()
        );
    }
    let candidates = space::candidates(&study);
    let cache_dir = bench_cache_dir();
    let record_path = ground_truth_record_path(&cache_dir, &clutch_problem, &candidates);
    let known: Option<GroundTruthRecord> = std::fs::read(&record_path)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .filter(|r: &GroundTruthRecord| r.candidates == candidates.len());
    println!(
        "bench surrogate: `{}` ({}), {} candidate designs; ground truth = every candidate screened and simulated, through the cache {}",
        study.name,
        path.display(),
        candidates.len(),
        cache_dir.display()
    );
    if known.is_none() && !build_truth {
        println!(
            "skipped: the exhaustive ground truth is not cached yet (it simulates every unscreened candidate: minutes on 2 cores); run `optimize bench surrogate` once to build it"
        );
        return Ok(0);
    }

    // Ground truth: screening verdicts (from the record, else computed on every core), then
    // every unscreened candidate through the evaluator and the cache.
    let started = Instant::now();
    let screened = match &known {
        Some(r) => r.screened.clone(),
        None => {
            eprintln!(
                "bench surrogate: screening {} candidates on {} threads",
                candidates.len(),
                jobs()
            );
            screen_all(&clutch_problem, &candidates, jobs())
        }
    };
    let screen_wall = started.elapsed().as_secs_f64();
    let mut verdicts: HashMap<Design, Option<Outcome>> =
        candidates.iter().map(|d| (d.clone(), None)).collect();
    for (i, o) in &screened {
        verdicts.insert(candidates[*i].clone(), Some(o.clone()));
    }
    let memo = ScreenedOnce {
        inner: &clutch_problem,
        verdicts,
    };
    let cache = Cache::open(&cache_dir)
        .with_context(|| format!("opening the cache {}", cache_dir.display()))?;
    let ev = Evaluator::new(&memo, Some(cache), jobs())
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_progress(optimizer::progress::auto_progress(known.is_some()));
    let started = Instant::now();
    let records = ev
        .evaluate_stage("ground truth", &candidates)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let simulate_wall = started.elapsed().as_secs_f64();
    let counts = ev.counts();
    let unscreened = (counts.simulated + counts.from_cache) as usize;
    let record = match known.clone() {
        Some(r) if counts.simulated == 0 => r,
        _ => {
            let r = GroundTruthRecord {
                study: study.name.clone(),
                candidates: candidates.len(),
                simulated: unscreened,
                screen_wall_s: known.as_ref().map_or(screen_wall, |k| k.screen_wall_s),
                simulate_wall_s: (counts.simulated > 0).then_some(simulate_wall),
                jobs: jobs(),
                screened: screened.clone(),
            };
            if let Some(dir) = record_path.parent() {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
            }
            std::fs::write(&record_path, serde_json::to_vec(&r)?)
                .with_context(|| format!("writing {}", record_path.display()))?;
            r
        }
    };
    let feasible: Vec<usize> = (0..records.len())
        .filter(|&i| records[i].outcome.is_feasible() && records[i].outcome.objectives.is_some())
        .collect();
    let points: Vec<[f64; 2]> = feasible
        .iter()
        .filter_map(|&i| records[i].outcome.objectives.as_ref().map(|o| [o[0], o[1]]))
        .collect();
    if points.is_empty() {
        anyhow::bail!("the exhaustive search found no feasible design: nothing to compare");
    }
    let truth_front: Vec<Vec<f64>> = front_2d(&points)
        .into_iter()
        .map(|k| points[k].to_vec())
        .collect();
    let all_points: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
    let reference = ReferencePoint::from_points(&all_points, ReferencePoint::DEFAULT_MARGIN)
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let hv_truth = hypervolume(&truth_front, &reference).map_err(|e| anyhow::anyhow!("{e}"))?;
    let failed = records
        .iter()
        .filter(|r| r.outcome.is_failed() && r.source != Source::Screened)
        .count();
    let infeasible = records
        .iter()
        .filter(|r| {
            r.source != Source::Screened && !r.outcome.is_failed() && !r.outcome.is_feasible()
        })
        .count();
    // Distinct points of the true front (many designs share one: the engine's results depend
    // on the types present, not on their slots), each with its designs.
    let front_idx: Vec<usize> = front_2d(&points).into_iter().map(|k| feasible[k]).collect();
    let mut distinct: Vec<([f64; 2], Vec<usize>)> = Vec::new();
    for &i in &front_idx {
        let o = records[i]
            .outcome
            .objectives
            .as_ref()
            .map(|o| [o[0], o[1]])
            .unwrap_or_default();
        match distinct.iter_mut().find(|(p, _)| *p == o) {
            Some((_, v)) => v.push(i),
            None => distinct.push((o, vec![i])),
        }
    }
    distinct.sort_by(|a, b| a.0[0].total_cmp(&b.0[0]));
    let mut by: BTreeMap<String, usize> = BTreeMap::new();
    for (_, o) in &record.screened {
        let name = o
            .binding_constraint()
            .map(|c| c.name.clone())
            .unwrap_or_else(|| "failed".into());
        *by.entry(name).or_default() += 1;
    }
    let screened_by = by
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    println!("{:<40} {:>20}", "exhaustive ground truth", "value");
    println!("{}", rule(61));
    for (k, v) in [
        ("candidates", candidates.len().to_string()),
        ("screened by constraints", record.screened.len().to_string()),
        ("  binding constraint of the screened", screened_by),
        ("simulated (unscreened)", unscreened.to_string()),
        ("feasible", feasible.len().to_string()),
        ("infeasible after simulation", infeasible.to_string()),
        ("failed simulations", failed.to_string()),
        (
            "Pareto front designs (distinct points)",
            format!("{} ({})", front_idx.len(), distinct.len()),
        ),
        (
            "cold: screening wall s",
            format!("{:.1} ({} threads)", record.screen_wall_s, record.jobs),
        ),
        (
            "cold: simulation wall s",
            match record.simulate_wall_s {
                Some(t) => format!("{t:.1} ({} jobs)", record.jobs),
                None => "n/a (was cached)".to_string(),
            },
        ),
        (
            "this run wall s",
            format!("{:.1}", screen_wall + simulate_wall),
        ),
        ("hypervolume", format!("{hv_truth:.6e}")),
    ] {
        println!("{k:<40} {v:>20}");
    }
    println!(
        "reference point (derived from the exhaustive feasible set, passed to every surrogate run): [{}]",
        reference
            .values()
            .iter()
            .map(|v| format!("{v:.6e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    println!();
    println!("true Pareto front, distinct points (peak outer-ring acceleration, engagement time):");
    println!(
        "{:>3} {:>12} {:>11} {:>8}  fewest long sprags, e.g.",
        "pt", "peak r/s²", "t_e s", "designs"
    );
    println!("{}", rule(70));
    for (k, (p, designs)) in distinct.iter().enumerate() {
        let example = designs
            .iter()
            .min_by_key(|&&i| (records[i].design.long_count(), i))
            .map(|&i| clutch_problem.short_spec(&records[i].design))
            .unwrap_or_default();
        println!(
            "{:>3} {:>12.2} {:>11.6} {:>8}  {}",
            k + 1,
            p[0],
            p[1],
            designs.len(),
            example
        );
    }
    let truth_points: Vec<[f64; 2]> = distinct.iter().map(|(p, _)| *p).collect();

    // Surrogate runs: no cache at all (so nothing of the ground truth is read back).
    let mut rows = Vec::new();
    for acquisition in [Acquisition::Parego, Acquisition::Ehvi] {
        for seed in SURROGATE_SEEDS {
            let Strategy::Surrogate(mut settings) = optimizer::clutch::plan::strategy(
                &clutch_problem.setup.study,
                Some(optimizer::study::StrategyKind::Surrogate),
                Some(seed),
            ) else {
                anyhow::bail!("expected a surrogate strategy");
            };
            settings.acquisition = acquisition;
            let ev = Evaluator::new(&memo, None, jobs()).map_err(|e| anyhow::anyhow!("{e}"))?;
            let started = Instant::now();
            let out = Executor::new(&ev, &Strategy::Surrogate(settings))
                .map_err(|e| anyhow::anyhow!("{e}"))?
                .with_reference(reference.clone())
                .run(&candidates)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let wall_s = started.elapsed().as_secs_f64();
            let pts: Vec<Vec<f64>> = out
                .front_records()
                .filter_map(|r| r.record.outcome.objectives.clone())
                .collect();
            let hv_s = hypervolume(&pts, &reference).map_err(|e| anyhow::anyhow!("{e}"))?;
            let found: String = truth_points
                .iter()
                .map(|t| {
                    if pts.iter().any(|p| p[0] == t[0] && p[1] == t[1]) {
                        '#'
                    } else {
                        '.'
                    }
                })
                .collect();
            let hits = found.chars().filter(|c| *c == '#').count();
            // Simulations after which the designs found so far first reach 99 % of the
            // hypervolume (in evaluation order: iteration by iteration).
            let mut evaluated: Vec<(usize, usize)> = out
                .records
                .iter()
                .enumerate()
                .filter_map(|(k, r)| r.iteration.map(|it| (it, k)))
                .collect();
            evaluated.sort_unstable();
            let mut so_far: Vec<[f64; 2]> = Vec::new();
            let mut to_target = None;
            let mut count = 0usize;
            let mut it_k = 0usize;
            while it_k < evaluated.len() {
                let it = evaluated[it_k].0;
                while it_k < evaluated.len() && evaluated[it_k].0 == it {
                    let o = &out.records[evaluated[it_k].1].record.outcome;
                    if o.is_feasible()
                        && let Some(v) = &o.objectives
                    {
                        so_far.push([v[0], v[1]]);
                    }
                    count += 1;
                    it_k += 1;
                }
                let f: Vec<Vec<f64>> = front_2d(&so_far)
                    .into_iter()
                    .map(|k| so_far[k].to_vec())
                    .collect();
                if to_target.is_none()
                    && hypervolume(&f, &reference).unwrap_or(0.0) >= HV_TARGET * hv_truth
                {
                    to_target = Some(count);
                }
            }
            let row = SurrogateRow {
                acquisition,
                seed,
                simulated: out.counts.simulated,
                share: out.counts.simulated as f64 / unscreened.max(1) as f64,
                hv_ratio: hv_s / hv_truth,
                hits,
                found,
                to_target,
                termination: termination_text(&out.termination),
                wall_s,
            };
            eprintln!(
                "bench surrogate: {} seed {seed}: {} simulated, HV ratio {:.4} %, {:.1} s",
                acquisition_name(acquisition),
                row.simulated,
                100.0 * row.hv_ratio,
                wall_s
            );
            rows.push(row);
        }
    }
    println!();
    println!(
        "surrogate strategy (study: budget {}, initial {}, batch {}, GP defaults), seeds {}..={}, no cache",
        study.search.budget,
        study.search.initial,
        study.search.batch,
        SURROGATE_SEEDS.start(),
        SURROGATE_SEEDS.end()
    );
    println!(
        "share = simulated / {unscreened} exhaustive simulations; to 99 % = simulations after which the designs found reach 99 % of the hypervolume; points = true front points found"
    );
    println!(
        "{:<7} {:>4} {:>9} {:>7} {:>9} {:>8} {:>6}  {:<w$}  {:<13} {:>7}",
        "acq",
        "seed",
        "simulated",
        "share",
        "HV ratio",
        "to 99 %",
        "points",
        "found",
        "termination",
        "wall s",
        w = truth_points.len().max(5)
    );
    let width = 81 + truth_points.len().max(5);
    println!("{}", rule(width));
    for r in &rows {
        println!(
            "{:<7} {:>4} {:>9} {:>6.2}% {:>8.3}% {:>8} {:>6}  {:<w$}  {:<13} {:>7.1}",
            acquisition_name(r.acquisition),
            r.seed,
            r.simulated,
            100.0 * r.share,
            100.0 * r.hv_ratio,
            r.to_target
                .map(|n| n.to_string())
                .unwrap_or_else(|| "never".into()),
            format!("{}/{}", r.hits, truth_points.len()),
            r.found,
            r.termination,
            r.wall_s,
            w = truth_points.len().max(5)
        );
    }
    println!("{}", rule(width));
    let mut means = Vec::new();
    for a in [Acquisition::Parego, Acquisition::Ehvi] {
        let sel: Vec<&SurrogateRow> = rows.iter().filter(|r| r.acquisition == a).collect();
        if sel.is_empty() {
            continue;
        }
        let mean = |f: &dyn Fn(&SurrogateRow) -> f64| {
            sel.iter().map(|r| f(r)).sum::<f64>() / sel.len() as f64
        };
        let (sim, share, hvr, hits, wall) = (
            mean(&|r| r.simulated as f64),
            mean(&|r| r.share),
            mean(&|r| r.hv_ratio),
            mean(&|r| r.hits as f64),
            mean(&|r| r.wall_s),
        );
        let reached: Vec<f64> = sel
            .iter()
            .filter_map(|r| r.to_target.map(|n| n as f64))
            .collect();
        let worst = sel.iter().map(|r| r.hv_ratio).fold(f64::INFINITY, f64::min);
        println!(
            "{:<7} {:>4} {:>9.1} {:>6.2}% {:>8.3}% {:>8} {:>6.1}  {:<w$}  {:<13} {:>7.1}",
            acquisition_name(a),
            "mean",
            sim,
            100.0 * share,
            100.0 * hvr,
            if reached.len() == sel.len() {
                format!("{:.0}", reached.iter().sum::<f64>() / reached.len() as f64)
            } else {
                format!("{}/{} hit", reached.len(), sel.len())
            },
            hits,
            "",
            format!("min HV {:.2}%", 100.0 * worst),
            wall,
            w = truth_points.len().max(5)
        );
        means.push((a, hvr, share));
    }
    for &(a, hvr, share) in &means {
        println!(
            "target (mean HV ≥ {:.0} % with ≤ {:.0} % of the simulations), {}: {} (mean HV {:.3} % with {:.2} % of the simulations)",
            100.0 * HV_TARGET,
            100.0 * SIM_SHARE_TARGET,
            acquisition_name(a),
            if hvr >= HV_TARGET && share <= SIM_SHARE_TARGET {
                "met"
            } else {
                "MISSED"
            },
            100.0 * hvr,
            100.0 * share
        );
    }
    if let [p, e] = means[..] {
        let winner = if (p.1 - e.1).abs() > 1e-4 {
            if p.1 > e.1 { p } else { e }
        } else if p.2 <= e.2 {
            p
        } else {
            e
        };
        println!(
            "better acquisition here: {} (higher mean HV ratio; within 0.01 % the one with fewer simulations); the study declares `{}`",
            acquisition_name(winner.0),
            optimizer::study::acquisition_tag(study.search.acquisition)
        );
    }
    Ok(0)
}

// ---------------------------------------------------------------------------------------------
// bench sweep

/// Log-uniform factor in `[lo, hi]` at `u ∈ [0, 1)`.
fn log_factor(u: f64, lo: f64, hi: f64) -> f64 {
    lo * (hi / lo).powf(u)
}

/// Dimensions of the sweep (name, range as printed).
const SWEEP_DIMS: [(&str, &str); 12] = [
    ("design", "uniform over the study's candidates"),
    ("inner_inertia_kg_m2", "× [0.5, 2] log-uniform"),
    ("outer_inertia_kg_m2", "× [0.5, 2] log-uniform"),
    ("motor_torque_n_m", "× [0.5, 2] log-uniform"),
    ("load_torque_n_m", "× [0.5, 2] log-uniform"),
    ("baseline_critical_speed_rad_s", "× [0.8, 1.25] log-uniform"),
    ("restitution", "[0.2, 0.95] uniform"),
    ("static_friction", "× [0.5, 2] log-uniform"),
    ("kinetic_friction", "[0.5, 1] × static"),
    ("outer_speed_rad_s", "× [0.5, 2] log-uniform"),
    ("release_ratio", "[0.80, 0.95]"),
    ("initial_inner_speed_rad_s", "[0.5, 0.95] × release speed"),
];

/// One sweep sample: its inputs and what the engine did.
enum SweepResult {
    Run {
        engaged: bool,
        reason: Option<String>,
        steps: u64,
        events: u64,
        ms: f64,
    },
    Invalid(String),
    Panic(String),
}

fn sweep_bench(path: &Path) -> Result<u8> {
    let problem = problem(path)?;
    let study = problem.setup.study.clone();
    let candidates = space::candidates(&study);
    let base: EngineParams = problem.engine;
    let base_scenario: Scenario = problem.scenario;
    let points = latin_hypercube(SWEEP_SAMPLES, SWEEP_DIMS.len(), SWEEP_SEED);
    let samples: Vec<(Design, EngineParams, Scenario)> = points
        .iter()
        .map(|u| {
            let design = candidates
                [((u[0] * candidates.len() as f64) as usize).min(candidates.len() - 1)]
            .clone();
            let mut e = base;
            e.inner_inertia_kg_m2 *= log_factor(u[1], 0.5, 2.0);
            e.outer_inertia_kg_m2 *= log_factor(u[2], 0.5, 2.0);
            e.motor_torque_n_m *= log_factor(u[3], 0.5, 2.0);
            e.load_torque_n_m *= log_factor(u[4], 0.5, 2.0);
            e.baseline_critical_speed_rad_s *= log_factor(u[5], 0.8, 1.25);
            e.restitution = 0.2 + 0.75 * u[6];
            e.static_friction *= log_factor(u[7], 0.5, 2.0);
            e.kinetic_friction = e.static_friction * (0.5 + 0.5 * u[8]);
            let mut s = base_scenario;
            s.outer_speed_rad_s *= log_factor(u[9], 0.5, 2.0);
            s.release_ratio = 0.80 + 0.15 * u[10];
            s.initial_inner_speed_rad_s =
                (0.5 + 0.45 * u[11]) * s.release_ratio * s.outer_speed_rad_s;
            (design, e, s)
        })
        .collect();
    println!(
        "bench sweep: engine robustness on `{}` ({}): {} Latin-hypercube samples (seed {SWEEP_SEED}) of (design, engine parameters, scenario), every run inside catch_unwind",
        study.name,
        path.display(),
        samples.len()
    );
    println!("{:<28} range", "dimension");
    println!("{}", rule(90));
    for (name, range) in SWEEP_DIMS {
        println!("{name:<28} {range}");
    }
    println!(
        "(× = times the study's calibrated value; {} candidate designs)",
        candidates.len()
    );

    // Run on every core, each worker with its own compliance chain; results by sample index.
    let workers = jobs().min(samples.len()).max(1);
    let started = Instant::now();
    let mut results: Vec<(usize, SweepResult)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let samples = &samples;
                let problem = &problem;
                scope.spawn(move || {
                    let compliance = ChainCompliance::new(problem.setup.clutch());
                    let clutch = ClutchModel::from_installed(problem.setup.clutch(), &compliance);
                    let mut out = Vec::new();
                    for (i, (design, e, s)) in samples.iter().enumerate().skip(w).step_by(workers) {
                        let t = Instant::now();
                        let r = catch_unwind(AssertUnwindSafe(|| {
                            let layout = problem.layout(design).map_err(|m| {
                                engine::EngineError::Invalid(vec![format!("layout: {m}")])
                            })?;
                            engine::simulate(&clutch, &layout, e, s, &problem.solver, false)
                        }));
                        let ms = t.elapsed().as_secs_f64() * 1e3;
                        out.push((
                            i,
                            match r {
                                Ok(Ok(run)) => SweepResult::Run {
                                    engaged: run.engaged,
                                    reason: run.reason.clone(),
                                    steps: run.solver.steps,
                                    events: event_total(&run.solver.events),
                                    ms,
                                },
                                Ok(Err(err)) => SweepResult::Invalid(err.to_string()),
                                Err(p) => SweepResult::Panic(
                                    p.downcast_ref::<&str>()
                                        .map(|s| s.to_string())
                                        .or_else(|| p.downcast_ref::<String>().cloned())
                                        .unwrap_or_else(|| "non-text panic".into()),
                                ),
                            },
                        ));
                    }
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    let wall = started.elapsed().as_secs_f64();
    results.sort_by_key(|(i, _)| *i);

    let mut engaged = 0usize;
    let mut failed: BTreeMap<String, usize> = BTreeMap::new();
    let mut invalid: BTreeMap<String, usize> = BTreeMap::new();
    let mut panics: BTreeMap<String, usize> = BTreeMap::new();
    let (mut steps, mut events, mut ms) = (Vec::new(), Vec::new(), Vec::new());
    for (_, r) in &results {
        match r {
            SweepResult::Run {
                engaged: e,
                reason,
                steps: st,
                events: ev,
                ms: t,
            } => {
                if *e {
                    engaged += 1;
                } else {
                    *failed
                        .entry(reason_class(reason.as_deref().unwrap_or("no reason given")))
                        .or_default() += 1;
                }
                steps.push(*st as f64);
                events.push(*ev as f64);
                ms.push(*t);
            }
            SweepResult::Invalid(m) => *invalid.entry(reason_class(m)).or_default() += 1,
            SweepResult::Panic(m) => *panics.entry(m.clone()).or_default() += 1,
        }
    }
    let completed = steps.len();
    println!();
    println!("{:<100} {:>7}", "outcome", "count");
    println!("{}", rule(108));
    println!("{:<100} {:>7}", "runs", results.len());
    println!("{:<100} {:>7}", "  completed (Ok(RunResult))", completed);
    println!("{:<100} {:>7}", "    engaged (lock-up confirmed)", engaged);
    println!(
        "{:<100} {:>7}",
        "    failed (data, with the reason)",
        completed - engaged
    );
    for (k, n) in &failed {
        println!("      {:<94} {:>7}", clip(k, 94), n);
    }
    println!(
        "{:<100} {:>7}",
        "  engine errors (invalid input)",
        invalid.values().sum::<usize>()
    );
    for (k, n) in &invalid {
        println!("      {:<94} {:>7}", clip(k, 94), n);
    }
    println!(
        "{:<100} {:>7}",
        "  panics (must be 0)",
        panics.values().sum::<usize>()
    );
    for (k, n) in &panics {
        println!("      {:<94} {:>7}", clip(k, 94), n);
    }
    println!();
    let (s, e, t) = (Stats::of(&steps), Stats::of(&events), Stats::of(&ms));
    println!(
        "{:<22} {:>10} {:>10} {:>10} {:>10}",
        "per completed run", "mean", "median", "min", "max"
    );
    println!("{}", rule(66));
    println!(
        "{:<22} {:>10.1} {:>10.0} {:>10.0} {:>10.0}",
        "accepted steps", s.mean, s.median, s.min, s.max
    );
    println!(
        "{:<22} {:>10.1} {:>10.0} {:>10.0} {:>10.0}",
        "events", e.mean, e.median, e.min, e.max
    );
    println!(
        "{:<22} {:>10.2} {:>10.2} {:>10.2} {:>10.2}",
        "wall ms", t.mean, t.median, t.min, t.max
    );
    println!("sweep wall time {wall:.1} s on {workers} threads");

    // Invalid inputs must come back as engine errors listing the problem, never as a panic.
    let inst = problem.setup.clutch();
    let compliance = ChainCompliance::new(inst);
    let clutch = ClutchModel::from_installed(inst, &compliance);
    let six_e = problem.parse_design("6E").or_else(|_| {
        candidates
            .get(1)
            .cloned()
            .ok_or_else(|| anyhow::anyhow!("no long design"))
    })?;
    let layout = problem.layout(&six_e).map_err(|e| anyhow::anyhow!(e))?;
    let probes: [(&str, EngineParams, Scenario); 6] = [
        (
            "restitution above 1",
            EngineParams {
                restitution: 1.5,
                ..base
            },
            base_scenario,
        ),
        (
            "negative outer inertia",
            EngineParams {
                outer_inertia_kg_m2: -base.outer_inertia_kg_m2,
                ..base
            },
            base_scenario,
        ),
        (
            "kinetic friction above static",
            EngineParams {
                kinetic_friction: 2.0 * base.static_friction,
                ..base
            },
            base_scenario,
        ),
        (
            "NaN load torque",
            EngineParams {
                load_torque_n_m: f64::NAN,
                ..base
            },
            base_scenario,
        ),
        (
            "release ratio 1",
            base,
            Scenario {
                release_ratio: 1.0,
                ..base_scenario
            },
        ),
        (
            "inner ring already above the release speed",
            base,
            Scenario {
                initial_inner_speed_rad_s: base_scenario.outer_speed_rad_s,
                ..base_scenario
            },
        ),
    ];
    println!();
    println!(
        "{:<44} {:<7} first problem reported",
        "invalid-input probe (design 6E)", "result"
    );
    println!("{}", rule(108));
    let mut probe_panics = 0;
    for (name, e, sc) in &probes {
        let r = catch_unwind(AssertUnwindSafe(|| {
            engine::simulate(&clutch, &layout, e, sc, &problem.solver, false)
        }));
        let (result, detail) = match r {
            Ok(Err(engine::EngineError::Invalid(p))) => {
                ("error", p.first().cloned().unwrap_or_default())
            }
            Ok(Ok(run)) => (
                "ran",
                format!(
                    "engaged {}, {}",
                    run.engaged,
                    run.reason.unwrap_or_default()
                ),
            ),
            Err(_) => {
                probe_panics += 1;
                ("PANIC", String::new())
            }
        };
        println!("{name:<44} {result:<7} {}", clip(&detail, 90));
    }
    Ok(if panics.is_empty() && probe_panics == 0 {
        0
    } else {
        2
    })
}

fn clip(s: &str, width: usize) -> String {
    if s.chars().count() <= width {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(width - 1).collect();
        t.push('…');
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_group_without_numbers() {
        assert_eq!(
            reason_class(
                "did not lock up within 0.3000 s (|Δω| = 1.5e-3 rad/s, after 2 episode(s))"
            ),
            "did not lock up within # s (|Δω| = # rad/s, after # episode(s))"
        );
        assert_eq!(
            reason_class("params.restitution: -1 m"),
            "params.restitution: # m"
        );
    }

    #[test]
    fn stats_of_a_sample() {
        let s = Stats::of(&[3.0, 1.0, 2.0, 10.0]);
        assert_eq!((s.median, s.min, s.max, s.mean), (2.5, 1.0, 10.0, 4.0));
    }
}
