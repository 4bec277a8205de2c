//! The main job, `optimize STUDY`, as named steps: [`search`] (the study's strategy over its
//! candidates, through the evaluator and cache), [`select`] (the declared rule's pick, the
//! strict-front pick, layout twins and the runner-up), [`analyse`] (global robustness,
//! sensitivity and manufacturing scatter, see [`crate::decision`]), [`runs`] (the report's
//! traces, lift-off tests and the study's own designs, through the evaluator), then the
//! report: [`recommendation`] (the `why` sentences), [`summary`] (summary.json) and [`report`]
//! (the report's input and the files written), with the row converters of [`convert`]. The
//! job's input is the plain [`Options`].

mod convert;
mod published;
mod recommendation;
mod report;
mod runs;
mod summary;
mod text;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use optimizer::cache::Cache;
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::space;
use optimizer::evaluator::Evaluator;
use optimizer::pareto::{ReferencePoint, near_front};
use optimizer::problem::Problem;
use optimizer::rule::{Selection, SelectionRule};
use optimizer::search::{Executor, SearchOutcome, Strategy, Termination};
use optimizer::study::Study;

use crate::decision::{RobustnessResult, ScatterResult, SensitivityRow};
use crate::selection::{feasible_objectives, rule, rule_tolerance, select_in_pool, strategy};
use crate::{Error, Result};

pub use report::JobReport;

/// The main job's options: plain data, so that the job does not depend on the command line
/// that fills it (the binary's clap arguments, `cmd::main_job::RunArgs`, convert into it).
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Output folder (`None`: `results/<study name>/`).
    pub out: Option<PathBuf>,
    /// Parallel evaluations (`0`: one per core; never inside one simulation).
    pub jobs: usize,
    /// Cache directory (`None`: `$OPTIMIZE_CACHE_DIR` or `.optimize-cache`).
    pub cache_dir: Option<PathBuf>,
    /// Bypass the evaluation cache.
    pub no_cache: bool,
    /// Override of the study's search strategy.
    pub strategy: Option<optimizer::study::StrategyKind>,
    /// Override of the study's seed.
    pub seed: Option<u64>,
    /// No progress output.
    pub quiet: bool,
    /// Set from outside (a signal handler, a notebook's stop button) to stop the job: the
    /// evaluator starts no new work, what completed is in the cache, and the job ends with
    /// [`Error::Interrupted`]. `None`: the job cannot be interrupted.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// Where the analyses' tasks run (robustness draws, sensitivity ends and bisection steps,
    /// scatter builds; see [`crate::decision::tasks`]): `None` on the job's own pool, else on
    /// this runner (the Python package's Dask runner). A runner needs the cache (a directory
    /// its workers see): the job fails with `no_cache`.
    pub runner: Option<Arc<dyn crate::decision::tasks::TaskRunner>>,
    /// Threads of one task on a remote runner's worker (`0`: one per core of the worker).
    pub worker_jobs: usize,
}

/// The main job: the results set written into the output folder and what it recommends. An
/// interrupted run returns [`Error::Interrupted`].
pub fn run(path: &Path, args: &Options) -> Result<JobReport> {
    let problem = crate::shared::problem(path)?;
    let study = &problem.setup.study;
    let rule = rule(&problem)?;
    let strategy = strategy(&problem, args.strategy, args.seed)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&study.name));
    // Before any simulation: an unwritable results folder is found now, not after the work.
    let out = reports::OutputDir::prepare(&out_dir).map_err(|cause| Error::Output {
        context: "results folder (--out)".into(),
        cause,
    })?;
    if args.runner.is_some() && args.no_cache {
        return Err(Error::failed(
            "analyses on a cluster (no_cache)",
            "the workers share their results through the evaluation cache: run with a cache directory that every worker sees, not without a cache",
        ));
    }
    let cache = if args.no_cache {
        None
    } else {
        let dir = Cache::resolve_dir(args.cache_dir.as_deref());
        Some(Cache::open(&dir).map_err(|cause| Error::Cache {
            path: dir.clone(),
            cause,
        })?)
    };
    let flag = args.interrupt.clone().unwrap_or_default();
    let evaluator = Evaluator::new(&problem, cache, args.jobs)
        .map_err(|e| Error::Search(e.to_string()))?
        .with_interrupt(flag.clone())
        .with_progress(optimizer::progress::auto_progress(args.quiet));
    let candidates = space::candidates(study);
    let log = |msg: &str| {
        if !args.quiet {
            eprintln!("optimize: {msg}");
        }
    };
    let outcome = search(&problem, &evaluator, &strategy, &candidates, &log)?;
    let choice = select(&problem, &rule, &outcome)?;
    let calibration = calibration_sidecar(study);
    let seed = args.seed.unwrap_or(study.search.seed);
    let job = Job {
        problem: &problem,
        study,
        rule: &rule,
        strategy: &strategy,
        candidates: &candidates,
        seed,
        remote: match &args.runner {
            Some(runner) => Some(remote(path, args, runner, &evaluator, &outcome, &choice)?),
            None => None,
        },
    };
    let analyses = analyse(
        &job,
        &evaluator,
        &flag,
        &outcome,
        &choice,
        &calibration,
        &log,
    )?;
    let runs = runs::report_runs(&evaluator, &outcome, &choice)?;
    let results = Results {
        job,
        outcome: &outcome,
        choice,
        calibration,
        analyses,
        runs,
    };
    report::write(&results, &out)
}

/// What every step reads: the problem, its study, the declared rule and strategy, the
/// candidates and the seed of the analyses.
struct Job<'a> {
    problem: &'a ClutchProblem,
    study: &'a Study,
    rule: &'a SelectionRule,
    strategy: &'a Strategy,
    candidates: &'a [Design],
    seed: u64,
    /// Where the analyses' tasks run (`None`: the job's own pool).
    remote: Option<crate::decision::tasks::Remote>,
}

/// The rule's choice from the search (indices into the outcome's records).
struct Choice {
    /// The objective names, in the study's order.
    names: Vec<String>,
    /// The baseline design and its record, if the search holds it.
    baseline_design: Design,
    baseline_idx: Option<usize>,
    /// The rule's tolerance: the ε of the near-front pool it chooses from.
    eps: f64,
    /// The near-front pool of the pick.
    pool: Vec<usize>,
    /// The rule's selection (its explanation included).
    selection: Option<Selection>,
    /// The recommendation.
    chosen_idx: Option<usize>,
    /// The same rule on the strict Pareto front.
    strict_pick: Option<usize>,
    /// Layout twins of the recommendation (same types and counts, identical objectives).
    equivalents: Vec<usize>,
    /// The rule's pick among the feasible designs of another type or count.
    runner_idx: Option<usize>,
}

/// The analyses behind the recommendation.
struct Analyses {
    nominal_design: Option<Design>,
    robustness: Option<RobustnessResult>,
    sensitivity: Vec<SensitivityRow>,
    scatter: Vec<ScatterResult>,
    /// What the analyses ran.
    counts: crate::decision::AnalysisCounts,
}

/// The calibration sidecar (`<included parameter file>.json`) and the file it belongs to.
type CalibrationSidecar = Option<(model::calibration::CalibrationRecord, PathBuf)>;

/// Everything the report steps read.
struct Results<'a> {
    job: Job<'a>,
    outcome: &'a SearchOutcome<Design>,
    choice: Choice,
    calibration: CalibrationSidecar,
    analyses: Analyses,
    runs: runs::ReportRuns,
}

/// Step 1: the study's search over its candidates.
fn search(
    problem: &ClutchProblem,
    evaluator: &Evaluator<'_, ClutchProblem>,
    strategy: &Strategy,
    candidates: &[Design],
    log: &dyn Fn(&str),
) -> Result<SearchOutcome<Design>> {
    let study = &problem.setup.study;
    log(&format!(
        "study `{}`: {}, strategy {}, unit reading {}",
        study.name,
        optimizer::clutch::space::size_in_words(study, candidates.len()),
        match strategy {
            Strategy::Exhaustive => "exhaustive".to_string(),
            Strategy::Surrogate(s) => format!("surrogate (budget {}, seed {})", s.budget, s.seed),
        },
        study.unit_reading.tag()
    ));
    let mut executor =
        Executor::new(evaluator, strategy).map_err(|e| Error::Search(e.to_string()))?;
    if let Some(r) = &study.search.hypervolume_reference {
        executor = executor.with_reference(
            ReferencePoint::new(r.clone())
                .map_err(|e| Error::failed("search.hypervolume_reference", e))?,
        );
    }
    // `search`, not `run`: an interruption ends the search with the designs done before the
    // batch in flight, which the message counts (they are in the cache too).
    let outcome: SearchOutcome<Design> = executor
        .search(candidates)
        .map_err(|e| Error::Search(e.to_string()))?;
    if let Termination::Interrupted {
        completed,
        requested,
    } = outcome.termination
    {
        return Err(Error::Interrupted(format!(
            "interrupted after {completed} of {requested} evaluations of the batch in flight ({} designs screened or evaluated before it); everything completed is in the cache — run the same command again to resume",
            outcome.records.len()
        )));
    }
    for w in &outcome.warnings {
        eprintln!("optimize: warning: {w}");
    }
    Ok(outcome)
}

/// Step 2: the declared rule over the designs within its tolerance of the front, the same rule
/// on the strict front, the recommendation's layout twins and the runner-up.
fn select(
    problem: &ClutchProblem,
    rule: &SelectionRule,
    outcome: &SearchOutcome<Design>,
) -> Result<Choice> {
    let study = &problem.setup.study;
    let names = problem.objective_names();
    let objs = feasible_objectives(outcome);
    let baseline_design = Design::baseline(study.clutch.sprag_count);
    let baseline_idx = outcome
        .records
        .iter()
        .position(|r| r.record.design == baseline_design);

    // The recommendation: the declared rule over the designs within its tolerance of the front.
    let eps = rule_tolerance(rule);
    let picked = crate::selection::pick(outcome, rule, &names, eps)?;
    let pool: Vec<usize> = picked.as_ref().map(|p| p.1.clone()).unwrap_or_default();
    let selection = picked.map(|p| p.0);
    // The same rule on the strict Pareto front (ε = 0), shown beside the rule's pick.
    let strict_pick = crate::selection::pick(outcome, rule, &names, 0.0)?.map(|p| p.0.chosen);
    let chosen_idx = selection.as_ref().map(|s| s.chosen);
    // Layout twins of the recommendation (same types and counts, identical objectives) and the
    // runner-up: the rule's pick among the feasible designs of another type or count.
    let equivalents: Vec<usize> = chosen_idx
        .map(|ci| {
            (0..objs.len())
                .filter(|&i| {
                    let (a, b) = (
                        &outcome.records[i].record.design,
                        &outcome.records[ci].record.design,
                    );
                    i != ci
                        && objs[i].is_some()
                        && objs[i] == objs[ci]
                        && a.long_types() == b.long_types()
                        && a.long_count() == b.long_count()
                })
                .collect()
        })
        .unwrap_or_default();
    let runner_idx = match chosen_idx {
        Some(ci) => runner_up(outcome, &objs, ci, rule, &names, eps)?,
        None => None,
    };

    Ok(Choice {
        names,
        baseline_design,
        baseline_idx,
        eps,
        pool,
        selection,
        chosen_idx,
        strict_pick,
        equivalents,
        runner_idx,
    })
}

/// Calibration info from the sidecar of the study's included parameter file.
fn calibration_sidecar(study: &Study) -> CalibrationSidecar {
    study.includes.iter().find_map(|inc| {
        let text = std::fs::read_to_string(inc.with_extension("json")).ok()?;
        let v: model::calibration::CalibrationRecord = serde_json::from_str(&text).ok()?;
        Some((v, inc.clone()))
    })
}

/// The remote runner of the analyses with the context its workers need: the study and the
/// cache as absolute paths (a worker's working directory is its own), the job's overrides and
/// the nominal recommendation.
fn remote(
    path: &Path,
    args: &Options,
    runner: &Arc<dyn crate::decision::tasks::TaskRunner>,
    evaluator: &Evaluator<'_, ClutchProblem>,
    outcome: &SearchOutcome<Design>,
    choice: &Choice,
) -> Result<crate::decision::tasks::Remote> {
    let absolute = |p: &Path, what: &str| -> Result<PathBuf> {
        std::path::absolute(p).map_err(|e| Error::failed(format!("{what} {}", p.display()), e))
    };
    let cache_dir = match evaluator.cache() {
        Some(c) => Some(absolute(c.dir(), "the cache directory")?),
        None => None,
    };
    Ok(crate::decision::tasks::Remote {
        runner: runner.clone(),
        context: crate::decision::tasks::TaskContext {
            study: absolute(path, "the study file")?,
            strategy: args.strategy,
            seed: args.seed,
            nominal: choice
                .chosen_idx
                .map(|ci| outcome.records[ci].record.design.clone()),
            cache_dir,
            jobs: args.worker_jobs,
        },
    })
}

/// Step 3: robustness, sensitivity and manufacturing scatter, the whole search re-run under
/// changed inputs (through the cache), see [`crate::decision`].
fn analyse(
    job: &Job<'_>,
    evaluator: &Evaluator<'_, ClutchProblem>,
    flag: &Arc<AtomicBool>,
    outcome: &SearchOutcome<Design>,
    choice: &Choice,
    calibration: &CalibrationSidecar,
    log: &dyn Fn(&str),
) -> Result<Analyses> {
    let Job {
        problem,
        study,
        rule,
        strategy,
        candidates,
        seed,
        ..
    } = *job;
    let (eps, chosen_idx, runner_idx) = (choice.eps, choice.chosen_idx, choice.runner_idx);
    let fitted: &[model::calibration::FittedParam] = calibration
        .as_ref()
        .map(|(v, _)| v.fitted.as_slice())
        .unwrap_or_default();

    // Robustness, sensitivity and manufacturing scatter: the whole search re-run under changed
    // inputs (through the cache), see `crate::decision`.
    let inputs = crate::decision::inputs(problem, fitted, study.search.robustness_spread)?;
    let nominal_design = chosen_idx.map(|ci| outcome.records[ci].record.design.clone());
    let searcher = crate::decision::Searcher {
        problem,
        rule,
        eps,
        strategy,
        candidates,
        cache: evaluator.cache().cloned(),
        pool: evaluator.pool().clone(),
        flag: flag.clone(),
        reference: study
            .search
            .hypervolume_reference
            .as_ref()
            .and_then(|r| ReferencePoint::new(r.clone()).ok()),
        nominal: nominal_design.clone(),
        counts: Default::default(),
        warnings: Default::default(),
        remote: job.remote.clone(),
    };
    let robustness = match (&nominal_design, study.search.robustness_samples) {
        (Some(_), n) if n > 0 && !inputs.is_empty() => {
            log(&format!(
                "robustness: {n} samples, each a whole search with {} inputs drawn within their stated ranges",
                inputs.len()
            ));
            Some(crate::decision::robustness(
                &searcher, &inputs, n, seed, &log,
            )?)
        }
        _ => None,
    };
    let sensitivity = match &nominal_design {
        Some(_) if !inputs.is_empty() => {
            log(&format!(
                "sensitivity: {} inputs, one at a time at both ends of their range",
                inputs.len()
            ));
            crate::decision::sensitivity(
                &searcher,
                &inputs,
                study.uncertainty.bisection_steps,
                &log,
            )?
        }
        _ => Vec::new(),
    };
    let builds = study.uncertainty.scatter_builds;
    let scatter = if builds > 0 {
        // Both designs' builds as one wave (each design draws from its own stream).
        let designs: Vec<(Design, u64)> = [chosen_idx, runner_idx]
            .into_iter()
            .flatten()
            .enumerate()
            .map(|(k, idx)| (outcome.records[idx].record.design.clone(), k as u64))
            .collect();
        for (d, _) in &designs {
            log(&format!(
                "manufacturing scatter: {builds} builds of {} (each long sprag's Δ uniform within ±{:.4} mm, seed {seed})",
                problem.short_spec(d),
                study.uncertainty.scatter_tolerance_m * 1e3
            ));
        }
        crate::decision::scatters(
            &searcher,
            &designs,
            builds,
            study.uncertainty.scatter_tolerance_m,
            seed,
        )?
    } else {
        Vec::new()
    };
    let analysis_counts = *searcher.counts.lock().unwrap_or_else(|e| e.into_inner());
    evaluator.extend_warnings(
        searcher
            .warnings
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone(),
    );
    // Warnings raised after the search (the analyses' evaluations: corrupt cache entries,
    // failed cache writes); the search's own were printed above.
    for w in evaluator.warnings().iter().skip(outcome.warnings.len()) {
        eprintln!("optimize: warning: {w}");
    }
    if flag.load(Ordering::SeqCst) {
        return Err(Error::Interrupted(
            "interrupted; everything completed is in the cache — run the same command again to resume"
                .to_owned(),
        ));
    }

    Ok(Analyses {
        nominal_design,
        robustness,
        sensitivity,
        scatter,
        counts: analysis_counts,
    })
}

/// The rule's pick among the feasible designs of another sprag type or count than `chosen`
/// (its own ε-approximate front among them): the runner-up that is not a layout twin.
fn runner_up(
    outcome: &SearchOutcome<Design>,
    objs: &[Option<Vec<f64>>],
    chosen: usize,
    rule: &SelectionRule,
    names: &[String],
    eps: f64,
) -> Result<Option<usize>> {
    let key = |d: &Design| -> Vec<(String, usize)> {
        d.assignments()
            .into_iter()
            .map(|(t, s)| (t, s.len()))
            .collect()
    };
    let ck = key(&outcome.records[chosen].record.design);
    let others: Vec<Option<Vec<f64>>> = objs
        .iter()
        .enumerate()
        .map(|(i, o)| {
            o.clone()
                .filter(|_| key(&outcome.records[i].record.design) != ck)
        })
        .collect();
    let idx: Vec<usize> = (0..others.len()).filter(|&i| others[i].is_some()).collect();
    let points: Vec<Vec<f64>> = idx
        .iter()
        .map(|&i| others[i].clone().unwrap_or_default())
        .collect();
    let front: Vec<usize> = optimizer::pareto::pareto_front(&points)
        .into_iter()
        .map(|k| idx[k])
        .collect();
    let pool = near_front(&others, &front, eps);
    if pool.is_empty() {
        return Ok(None);
    }
    Ok(Some(
        select_in_pool(outcome, rule, names, &others, &pool)?.chosen,
    ))
}
