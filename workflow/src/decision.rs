//! The analyses behind a recommendation an engineer can defend: global robustness, one-at-a-time
//! sensitivity and manufacturing scatter. Each one asks the same question as the main job —
//! what does the declared rule recommend? — under changed inputs, by re-running the whole
//! search (static screening included) on a perturbed copy of the study
//! ([`optimizer::clutch::uncertainty`]), through the evaluation cache, so a repeated analysis
//! costs nothing.
//!
//! * Robustness: `search.robustness_samples` draws; in each, every assumption of
//!   `[uncertainty]` is uniform over its stated range and every calibrated unknown uniform within
//!   `± search.robustness_spread` (relative) of its fitted value. A draw that describes no clutch
//!   (the study loader, the setup or the engine rejects it) is drawn again and counted.
//! * Sensitivity: one input at a time at the low and the high end of its range, the others
//!   nominal; where the answer differs from the nominal recommendation, the value where it flips
//!   is located by bisection (`uncertainty.bisection_steps`).
//! * Manufacturing scatter: `uncertainty.scatter_builds` builds of the recommended design and of
//!   the runner-up, every long sprag's Δ uniform within `± uncertainty.scatter_tolerance_mm` of
//!   its nominal value (seeded); each build is checked and simulated like a design.
//!
//! Each analysis shows a bar with ETA on a terminal and one plain line per step elsewhere
//! ([`Steps`]).
//!
//! Every search of an analysis (a robustness draw, a sensitivity end, a bisection step) and
//! every scatter build is an independent [`tasks::AnalysisTask`], a pure function of the study,
//! its draw and the calibration. The analyses hand them out in waves ([`Searcher::wave`]) to
//! the local pool or to a [`tasks::TaskRunner`] (a Dask cluster, through the Python package)
//! and read the results in task order, so the answer does not depend on who ran them: the
//! waves are cut so that exactly the tasks of the sequential analysis run (robustness draws
//! no more than it still needs, a bisection advances one midpoint per wave).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;

use optimizer::cache::Cache;
use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::clutch::uncertainty;
use optimizer::evaluator::Evaluator;
use optimizer::pareto::ReferencePoint;
use optimizer::problem::{Outcome, Problem, Unscreened};
use optimizer::progress::Steps;
use optimizer::rng::SplitMix64;
use optimizer::rule::SelectionRule;
use optimizer::search::{Executor, SearchError, Strategy};
use rayon::prelude::*;
use reports::labels::unit_of_key;

use crate::selection::pick;
use crate::{Error, Result};

pub mod tasks;

use tasks::{AnalysisTask, Remote, TaskOutput, TaskResult};

/// What the rule recommends under one set of inputs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Answer {
    /// This design.
    Design(Design),
    /// The search found no feasible design.
    NoFeasible,
    /// The inputs describe no clutch (the reason).
    Invalid(String),
}

/// One search's answer, with the objectives the nominal recommendation had in it.
#[derive(Clone, Debug)]
pub struct Answered {
    /// The rule's answer.
    pub answer: Answer,
    /// Objectives of the nominal recommendation under these inputs (if it was simulated).
    pub nominal_objectives: Option<Vec<f64>>,
}

/// Runs whole searches on perturbed copies of the study, sharing the cache, the thread pool and
/// the interruption flag of the main job.
pub struct Searcher<'a> {
    /// The nominal problem.
    pub problem: &'a ClutchProblem,
    /// The declared rule.
    pub rule: &'a SelectionRule,
    /// The rule's ε (relative tolerance of the candidate pool).
    pub eps: f64,
    /// The search strategy of the main job.
    pub strategy: &'a Strategy,
    /// The candidate list.
    pub candidates: &'a [Design],
    /// The cache.
    pub cache: Option<Cache>,
    /// The thread pool.
    pub pool: Arc<rayon::ThreadPool>,
    /// Interruption flag.
    pub flag: Arc<AtomicBool>,
    /// The declared hypervolume reference point, if any.
    pub reference: Option<ReferencePoint>,
    /// The nominal recommendation.
    pub nominal: Option<Design>,
    /// Searches run, designs simulated, designs read from the cache.
    pub counts: Mutex<AnalysisCounts>,
    /// Evaluator warnings (corrupt cache entries, failed writes).
    pub warnings: Mutex<Vec<String>>,
    /// Where the analyses' tasks run: `None` on this searcher's pool, else on the remote
    /// runner (e.g. a Dask cluster) with the context its workers rebuild the searcher from.
    pub remote: Option<Remote>,
}

/// What the analyses ran, summed over their searches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AnalysisCounts {
    /// Whole searches run.
    pub searches: usize,
    /// Designs simulated.
    pub simulated: usize,
    /// Designs read from the cache.
    pub from_cache: usize,
    /// Simulations (run or read from the cache) that failed: a failed design counts as not
    /// feasible in its search, so that search's answer is the rule's pick among the others.
    pub failed: usize,
}

impl AnalysisCounts {
    /// Adds `other`'s counts to these.
    fn add(&mut self, other: &AnalysisCounts) {
        self.searches += other.searches;
        self.simulated += other.simulated;
        self.from_cache += other.from_cache;
        self.failed += other.failed;
    }
}

/// What one task ran: its counts and warnings.
#[derive(Default)]
struct Tally {
    counts: AnalysisCounts,
    warnings: Vec<String>,
}

impl Searcher<'_> {
    /// The whole search on `problem`, and the rule's pick (its counts and warnings join the
    /// searcher's).
    pub fn answer(&self, problem: &ClutchProblem) -> Result<Answered> {
        let mut tally = Tally::default();
        let a = self.answer_in(problem, &mut tally, "the study's inputs");
        self.add(&tally);
        a
    }

    /// [`Searcher::answer`], counting into `tally`.
    /// `inputs` says in words which inputs the search ran with (for a warning).
    fn answer_in(
        &self,
        problem: &ClutchProblem,
        tally: &mut Tally,
        inputs: &str,
    ) -> Result<Answered> {
        let ev = Evaluator::with_pool(problem, self.cache.clone(), self.pool.clone())
            .with_interrupt(self.flag.clone());
        let mut ex = Executor::new(&ev, self.strategy).map_err(|e| Error::Search(e.to_string()))?;
        if let Some(r) = &self.reference {
            ex = ex.with_reference(r.clone());
        }
        let outcome = match ex.run(self.candidates) {
            Ok(o) => o,
            Err(SearchError::Interrupted(i)) => {
                return Err(Error::Interrupted(format!(
                    "interrupted during the robustness and sensitivity searches ({} of {} evaluations of one search); everything completed is in the cache — run the same command again to resume",
                    i.completed, i.requested
                )));
            }
            Err(e) => return Err(Error::Search(e.to_string())),
        };
        tally.counts.searches += 1;
        tally.counts.simulated += outcome.counts.simulated;
        tally.counts.from_cache += outcome.counts.from_cache;
        tally.warnings.extend(ev.warnings());
        let failed: Vec<_> = outcome
            .records
            .iter()
            .filter_map(|r| {
                let o = &r.record.outcome;
                o.failure.as_ref().map(|f| (&r.record.design, &f.message))
            })
            .collect();
        tally.counts.failed += failed.len();
        if let Some((design, message)) = failed.first() {
            tally.warnings.push(format!(
                "{} simulation(s) failed in an analysis search ({inputs}); they count as not feasible there, so its answer is the rule's pick among the others; first: {}: {message}",
                failed.len(),
                problem.short_spec(design),
            ));
        }
        let names = problem.objective_names();
        let answer = match pick(&outcome, self.rule, &names, self.eps)? {
            Some((sel, _)) => Answer::Design(outcome.records[sel.chosen].record.design.clone()),
            None => Answer::NoFeasible,
        };
        let nominal_objectives = self.nominal.as_ref().and_then(|n| {
            outcome
                .records
                .iter()
                .find(|r| &r.record.design == n)
                .and_then(|r| r.record.outcome.objectives.clone())
        });
        Ok(Answered {
            answer,
            nominal_objectives,
        })
    }

    /// The answer with the keys set (dotted study keys, file units); its counts and warnings
    /// join the searcher's.
    ///
    /// `Answer::Invalid` when the values describe no clutch: the study checks, the setup or the
    /// problem reject them, or the engine rejects the baseline clutch (evaluated first, through
    /// the cache; the search then reads it from there).
    pub fn answer_with(&self, overrides: &[(String, f64)]) -> Result<Answered> {
        let mut tally = Tally::default();
        let a = self.answer_with_in(overrides, &mut tally);
        self.add(&tally);
        a
    }

    /// [`Searcher::answer_with`], counting into `tally`.
    fn answer_with_in(&self, overrides: &[(String, f64)], tally: &mut Tally) -> Result<Answered> {
        let invalid = |reason: String| Answered {
            answer: Answer::Invalid(reason),
            nominal_objectives: None,
        };
        let p = match uncertainty::perturbed_problem(&self.problem.setup.study, overrides) {
            Ok(p) => p,
            Err(reason) => return Ok(invalid(reason)),
        };
        let ev = Evaluator::with_pool(&p, self.cache.clone(), self.pool.clone())
            .with_interrupt(self.flag.clone());
        let baseline = Design::baseline(p.setup.study.clutch.sprag_count);
        let records = ev.evaluate(&[baseline]).map_err(|e| {
            Error::Interrupted(format!(
                "interrupted ({e}); everything completed is in the cache — run the same command again to resume"
            ))
        })?;
        tally.warnings.extend(ev.warnings());
        if let Some(reason) = records
            .first()
            .and_then(|r| ClutchProblem::rejected_inputs(&r.outcome))
        {
            return Ok(invalid(reason.to_string()));
        }
        let inputs = overrides
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        self.answer_in(&p, tally, &inputs)
    }

    /// Adds a tally to the searcher's counts and warnings.
    fn add(&self, tally: &Tally) {
        self.counts
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .add(&tally.counts);
        self.warnings
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(tally.warnings.iter().cloned());
    }

    /// One task on this searcher's pool: its output with its own counts and warnings (the
    /// searcher's are left alone; [`Searcher::wave`] adds them). A scatter build counts no
    /// search (the summary counts the builds apart).
    pub fn run_task(&self, task: &AnalysisTask) -> Result<TaskResult> {
        let mut tally = Tally::default();
        let output = match task {
            AnalysisTask::Answer { overrides } => {
                let a = self.answer_with_in(overrides, &mut tally)?;
                TaskOutput::Answer {
                    answer: a.answer,
                    nominal_objectives: a.nominal_objectives,
                }
            }
            AnalysisTask::ScatterBuild { design, deltas } => {
                let build =
                    match uncertainty::scattered_problem(&self.problem.setup, design, deltas) {
                        Ok((p, d)) => Ok(build_outcome(self, &p, d, &mut tally)?),
                        Err(e) => Err(e),
                    };
                TaskOutput::Build { build }
            }
        };
        Ok(TaskResult {
            output,
            searches: tally.counts.searches,
            simulated: tally.counts.simulated,
            from_cache: tally.counts.from_cache,
            failed: tally.counts.failed,
            warnings: tally.warnings,
        })
    }

    /// Runs a wave of independent tasks, on the remote runner if there is one, else here
    /// (scatter builds in parallel on the pool, searches one after the other, each parallel
    /// inside, as the sequential analyses did), and returns their results in task order; every
    /// result's counts and warnings join the searcher's. `tick` is called as tasks finish here.
    pub fn wave(
        &self,
        tasks: Vec<AnalysisTask>,
        tick: &(dyn Fn() + Sync),
    ) -> Result<Vec<TaskResult>> {
        if tasks.is_empty() {
            return Ok(Vec::new());
        }
        let results = match &self.remote {
            Some(remote) => {
                let results = remote.runner.run(&remote.context, &tasks)?;
                if results.len() != tasks.len() {
                    return Err(Error::failed(
                        "analysis tasks",
                        format!(
                            "the task runner returned {} results for {} tasks",
                            results.len(),
                            tasks.len()
                        ),
                    ));
                }
                results
            }
            None if tasks
                .iter()
                .all(|t| matches!(t, AnalysisTask::ScatterBuild { .. })) =>
            {
                self.pool.install(|| {
                    tasks
                        .par_iter()
                        .map(|t| {
                            let r = self.run_task(t);
                            tick();
                            r
                        })
                        .collect::<Result<Vec<_>>>()
                })?
            }
            None => {
                let mut out = Vec::with_capacity(tasks.len());
                for t in &tasks {
                    out.push(self.run_task(t)?);
                    tick();
                }
                out
            }
        };
        for (task, r) in tasks.iter().zip(&results) {
            let kind_matches = matches!(
                (task, &r.output),
                (AnalysisTask::Answer { .. }, TaskOutput::Answer { .. })
                    | (AnalysisTask::ScatterBuild { .. }, TaskOutput::Build { .. })
            );
            if !kind_matches {
                return Err(Error::failed(
                    "analysis tasks",
                    "the task runner returned a result of another kind than its task",
                ));
            }
        }
        for r in &results {
            self.add(&Tally {
                counts: AnalysisCounts {
                    searches: r.searches,
                    simulated: r.simulated,
                    from_cache: r.from_cache,
                    failed: r.failed,
                },
                warnings: r.warnings.clone(),
            });
        }
        Ok(results)
    }
}

/// The answer of a search task's result (see [`Searcher::wave`], which checked the kind).
fn answered(r: TaskResult) -> Answered {
    match r.output {
        TaskOutput::Answer {
            answer,
            nominal_objectives,
        } => Answered {
            answer,
            nominal_objectives,
        },
        TaskOutput::Build { .. } => Answered {
            answer: Answer::Invalid("internal: a scatter build's result for a search".into()),
            nominal_objectives: None,
        },
    }
}

/// One perturbed input: a dotted study key with its range.
#[derive(Clone, Debug)]
pub struct Input {
    /// Dotted study key (file units).
    pub key: String,
    /// Nominal value.
    pub nominal: f64,
    /// Low end.
    pub low: f64,
    /// High end.
    pub high: f64,
    /// Unit (from the key's suffix).
    pub unit: String,
    /// Where the range comes from.
    pub source: String,
    /// A calibrated unknown (range = nominal ± spread) rather than an assumed input.
    pub calibrated: bool,
    /// The key holds an integer (e.g. `solver.max_steps`): robustness draws it uniformly among
    /// the integers of its range, and a bisection sets it to rounded midpoints and stops when
    /// its bracket is one apart (the flip is then reported half-way between two integers).
    pub integer: bool,
}

impl Input {
    /// A value drawn uniformly over the range (over its integers for an integer key).
    fn draw(&self, rng: &mut SplitMix64) -> f64 {
        let u = rng.uniform(self.low, self.high);
        if !self.integer {
            return u;
        }
        let (lo, hi) = (self.low.ceil(), self.high.floor());
        if hi < lo {
            return u.round();
        }
        // Map the same uniform draw onto the hi − lo + 1 integers.
        let share = if self.high > self.low {
            (u - self.low) / (self.high - self.low)
        } else {
            0.0
        };
        (lo + (share * (hi - lo + 1.0)).floor()).min(hi)
    }

    /// The next bisection point between `inside` and `outside`; None once an integer key's
    /// bracket holds no integer strictly inside.
    fn midpoint(&self, inside: f64, outside: f64) -> Option<f64> {
        let mid = 0.5 * (inside + outside);
        if !self.integer {
            return Some(mid);
        }
        ((outside - inside).abs() > 1.0).then(|| mid.round())
    }
}

/// The inputs the analyses perturb: the study's assumptions with their stated ranges, then the
/// calibrated unknowns (`uncertainty.calibrated`, else the calibration's fitted parameters, as
/// keys of `[engine]`). A fitted parameter whose uncertainty the fit estimated (relative
/// standard deviation σ of ln p from its covariance) ranges over `p·e^{±2σ}` within its
/// calibration bounds; any other calibrated unknown (no estimate: the fit had no degrees of
/// freedom or a singular Jacobian, or the study lists it itself) falls back to `± spread`,
/// and the input's source says which; a spread of 0 leaves every calibrated unknown at its
/// fitted value. Every problem is listed.
pub fn inputs(
    problem: &ClutchProblem,
    fitted: &[model::calibration::FittedParam],
    spread: f64,
) -> Result<Vec<Input>> {
    let study = &problem.setup.study;
    let mut out = Vec::new();
    let mut problems = Vec::new();
    for (i, a) in study.uncertainty.assumptions.iter().enumerate() {
        match uncertainty::nominal_number(problem, &a.key) {
            Some((nominal, integer)) => out.push(Input {
                key: a.key.clone(),
                nominal,
                low: a.low,
                high: a.high,
                unit: unit_of_key(&a.key),
                source: a.source.clone(),
                calibrated: false,
                integer,
            }),
            None => problems.push(study.problem_at(
                &format!("uncertainty.assumption[{i}].key"),
                format!("`{}` names no number of the study or its parameters", a.key),
            )),
        }
    }
    let calibrated: Vec<String> = if study.uncertainty.calibrated.is_empty() {
        fitted
            .iter()
            .map(|f| format!("engine.{}", f.name))
            .collect()
    } else {
        study.uncertainty.calibrated.clone()
    };
    for key in calibrated {
        let estimate = fitted
            .iter()
            .find(|f| key.strip_prefix("engine.") == Some(f.name.as_str()))
            .and_then(|f| f.relative_std.map(|s| (s, f.lower, f.upper)));
        // `search.robustness_spread = 0` keeps every calibrated unknown at its fitted value.
        if spread <= 0.0 {
            continue;
        }
        match uncertainty::nominal_number(problem, &key) {
            Some((nominal, integer)) => {
                let (a, b, source) = match estimate {
                    Some((s, lo, hi)) => (
                        (nominal * (-2.0 * s).exp()).max(lo),
                        (nominal * (2.0 * s).exp()).min(hi),
                        format!(
                            "calibrated; ±2σ of the fit's covariance (σ = {:.1} % relative), within the calibration bounds",
                            100.0 * s
                        ),
                    ),
                    None => (
                        nominal * (1.0 - spread),
                        nominal * (1.0 + spread),
                        format!(
                            "calibrated, no uncertainty estimate from the fit: ±{:.0} % (search.robustness_spread, fallback)",
                            100.0 * spread
                        ),
                    ),
                };
                out.push(Input {
                    unit: unit_of_key(&key),
                    key,
                    nominal,
                    low: a.min(b),
                    high: a.max(b),
                    source,
                    calibrated: true,
                    integer,
                });
            }
            None => problems.push(study.problem_at(
                "uncertainty.calibrated",
                format!("`{key}` names no number of the study or its parameters"),
            )),
        }
    }
    if problems.is_empty() {
        Ok(out)
    } else {
        problems.sort();
        Err(Error::Study(optimizer::study::StudyError { problems }))
    }
}

/// Result of the global robustness analysis.
#[derive(Clone, Debug)]
pub struct RobustnessResult {
    /// Valid samples (each a whole search).
    pub samples: usize,
    /// Draws that described no clutch and were drawn again.
    pub resampled: usize,
    /// Reasons of the resampled draws, with how often each came up.
    pub resample_reasons: BTreeMap<String, usize>,
    /// Samples recommending the nominal design.
    pub same: usize,
    /// Other answers: the design (`None`: no feasible design) and its count, most frequent first.
    pub alternatives: Vec<(Option<Design>, usize)>,
    /// The inputs drawn.
    pub inputs: Vec<String>,
    /// Samples asked for; fewer are valid when too many draws describe no clutch.
    pub requested: usize,
}

/// The kind of an error text, for counting reasons: the text before the first parenthesis with
/// every number replaced by `…` (so draws rejected for the same reason count together).
fn reason_head(r: &str) -> String {
    let head = r.split('(').next().unwrap_or(r).trim();
    head.split(' ')
        .map(|w| {
            if w.chars().any(|c| c.is_ascii_digit()) && !w.contains('_') {
                "…"
            } else {
                w
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Global robustness (see the module docs). `log` reports progress.
pub fn robustness(
    searcher: &Searcher<'_>,
    inputs: &[Input],
    samples: usize,
    seed: u64,
    log: &dyn Fn(&str),
) -> Result<RobustnessResult> {
    let mut rng = SplitMix64::derive(seed, 0x676c_6f62);
    let nominal = searcher.nominal.clone();
    let mut same = 0;
    let mut other: BTreeMap<Option<Design>, usize> = BTreeMap::new();
    let mut resampled = 0;
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    let mut valid = 0;
    // Give up on draws after this many impossible ones (the ranges then describe mostly
    // impossible clutches; the report says how many were valid).
    let max_resample = 10 * samples + 10;
    let steps = Steps::start("robustness", samples);
    while valid < samples && resampled <= max_resample {
        // A wave of as many draws as the sequential loop would still make at least: each one
        // ends as a valid sample or a resampled draw, so no wave overshoots either limit and
        // the draws, their order and the searches run are the sequential analysis's.
        let wave = (samples - valid).min(max_resample + 1 - resampled);
        let draws: Vec<AnalysisTask> = (0..wave)
            .map(|_| AnalysisTask::Answer {
                overrides: inputs
                    .iter()
                    .map(|i| (i.key.clone(), i.draw(&mut rng)))
                    .collect(),
            })
            .collect();
        for r in searcher.wave(draws, &|| {})? {
            match answered(r).answer {
                Answer::Invalid(r) => {
                    resampled += 1;
                    *reasons.entry(reason_head(&r)).or_default() += 1;
                    continue;
                }
                Answer::Design(d) if Some(&d) == nominal.as_ref() => same += 1,
                Answer::Design(d) => *other.entry(Some(d)).or_default() += 1,
                Answer::NoFeasible => *other.entry(None).or_default() += 1,
            }
            valid += 1;
            steps.step(
                &format!(
                    "robustness: sample {valid}/{samples} done ({same} keep the recommendation, {resampled} draws resampled)"
                ),
                log,
            );
        }
    }
    steps.finish(log);
    let mut alternatives: Vec<(Option<Design>, usize)> = other.into_iter().collect();
    alternatives.sort_by_key(|b| std::cmp::Reverse(b.1));
    Ok(RobustnessResult {
        samples: valid,
        resampled,
        resample_reasons: reasons,
        same,
        alternatives,
        inputs: inputs.iter().map(|i| i.key.clone()).collect(),
        requested: samples,
    })
}

/// One input of the sensitivity analysis.
#[derive(Clone, Debug)]
pub struct SensitivityRow {
    /// The input.
    pub input: Input,
    /// Answer at the low end.
    pub at_low: Answered,
    /// Answer at the high end.
    pub at_high: Answered,
    /// Flip on the low side: (value, answer beyond it).
    pub flip_low: Option<(f64, Answer)>,
    /// Flip on the high side.
    pub flip_high: Option<(f64, Answer)>,
}

impl SensitivityRow {
    /// The flip nearest the nominal value.
    pub fn flips_at(&self) -> Option<(f64, &Answer)> {
        let n = self.input.nominal;
        match (&self.flip_low, &self.flip_high) {
            (Some(l), Some(h)) => Some(if (n - l.0).abs() <= (h.0 - n).abs() {
                (l.0, &l.1)
            } else {
                (h.0, &h.1)
            }),
            (Some(l), None) => Some((l.0, &l.1)),
            (None, Some(h)) => Some((h.0, &h.1)),
            (None, None) => None,
        }
    }
}

/// One bisection between `inside` (nominal answer) and `outside` (a different, valid answer);
/// the flip is the midpoint of the last bracket, `beyond` the answer past it.
struct Bisection {
    /// The input's index.
    input: usize,
    inside: f64,
    outside: f64,
    beyond: Answer,
}

/// One-at-a-time sensitivity (see the module docs): one wave of every input's two ends, then
/// one wave per bisection step with the next midpoint of every bisection still open.
pub fn sensitivity(
    searcher: &Searcher<'_>,
    inputs: &[Input],
    steps: usize,
    log: &dyn Fn(&str),
) -> Result<Vec<SensitivityRow>> {
    let nominal = searcher.nominal.clone().map(Answer::Design);
    let progress = Steps::start("sensitivity", inputs.len());
    let ends: Vec<AnalysisTask> = inputs
        .iter()
        .flat_map(|i| {
            [i.low, i.high].map(|v| AnalysisTask::Answer {
                overrides: vec![(i.key.clone(), v)],
            })
        })
        .collect();
    let ends: Vec<Answered> = searcher
        .wave(ends, &|| {})?
        .into_iter()
        .map(answered)
        .collect();
    // Index 2k: input k's low side, 2k + 1 its high side.
    let mut bisections: Vec<Option<Bisection>> = ends
        .iter()
        .enumerate()
        .map(|(e, end)| {
            let input = &inputs[e / 2];
            let differs = Some(&end.answer) != nominal.as_ref();
            if !differs || matches!(end.answer, Answer::Invalid(_)) || nominal.is_none() {
                return None;
            }
            Some(Bisection {
                input: e / 2,
                inside: input.nominal,
                outside: if e % 2 == 0 { input.low } else { input.high },
                beyond: end.answer.clone(),
            })
        })
        .collect();
    for _ in 0..steps {
        let (open, mids): (Vec<&mut Bisection>, Vec<f64>) = bisections
            .iter_mut()
            .flatten()
            .filter_map(|b| {
                let mid = inputs[b.input].midpoint(b.inside, b.outside)?;
                Some((b, mid))
            })
            .unzip();
        if open.is_empty() {
            break;
        }
        let tasks = open
            .iter()
            .zip(&mids)
            .map(|(b, &mid)| AnalysisTask::Answer {
                overrides: vec![(inputs[b.input].key.clone(), mid)],
            })
            .collect();
        let results = searcher.wave(tasks, &|| {})?;
        for ((b, mid), r) in open.into_iter().zip(mids).zip(results) {
            let a = answered(r);
            if Some(&a.answer) == nominal.as_ref() {
                b.inside = mid;
            } else {
                b.outside = mid;
                b.beyond = a.answer;
            }
        }
    }
    let mut flips = bisections
        .into_iter()
        .map(|b| b.map(|b| (0.5 * (b.inside + b.outside), b.beyond)));
    let mut ends = ends.into_iter();
    let mut rows = Vec::new();
    for (k, input) in inputs.iter().enumerate() {
        let (Some(at_low), Some(at_high), Some(flip_low), Some(flip_high)) =
            (ends.next(), ends.next(), flips.next(), flips.next())
        else {
            return Err(Error::failed(
                "sensitivity",
                "internal: fewer results than inputs",
            ));
        };
        progress.step(
            &format!("sensitivity: {}/{} {} done", k + 1, inputs.len(), input.key),
            log,
        );
        rows.push(SensitivityRow {
            input: input.clone(),
            at_low,
            at_high,
            flip_low,
            flip_high,
        });
    }
    progress.finish(log);
    Ok(rows)
}

/// Percentiles of a sample (linear interpolation between order statistics).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = p * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + f * (sorted[j] - sorted[i])
}

/// Manufacturing scatter of one design.
#[derive(Clone, Debug)]
pub struct ScatterResult {
    /// The design.
    pub design: Design,
    /// Builds.
    pub builds: usize,
    /// Builds that pass every constraint.
    pub passed: usize,
    /// Per objective name: the values of the builds that produced one.
    pub objectives: BTreeMap<String, Vec<f64>>,
    /// Constraints failed, with how many builds failed each.
    pub failures: BTreeMap<String, usize>,
    /// Builds that could not be made (a Δ outside the geometry), with the first reason.
    pub unbuildable: (usize, Option<String>),
}

/// Monte Carlo of `design` with every long sprag's Δ uniform within `± tolerance_m`: the
/// builds of [`scatters`] for one design.
pub fn scatter(
    searcher: &Searcher<'_>,
    design: &Design,
    builds: usize,
    tolerance_m: f64,
    seed: u64,
    stream: u64,
) -> Result<ScatterResult> {
    scatters(
        searcher,
        &[(design.clone(), stream)],
        builds,
        tolerance_m,
        seed,
    )?
    .pop()
    .ok_or_else(|| Error::failed("scatter", "internal: no result"))
}

/// Monte Carlo of each `(design, stream)`: `builds` builds with every long sprag's Δ uniform
/// within `± tolerance_m` (drawn from the seed's stream of that number), all as one wave of
/// [`AnalysisTask::ScatterBuild`] tasks.
///
/// Each build is evaluated in full ([`Unscreened`]: a build that fails a static check still
/// reports its run) through an evaluator of its own scattered problem that shares the
/// searcher's cache, pool and interruption flag, so a warm run simulates no build and a
/// panicking build is a failed evaluation. `Err(Interrupted)` when the flag stops it.
pub fn scatters(
    searcher: &Searcher<'_>,
    designs: &[(Design, u64)],
    builds: usize,
    tolerance_m: f64,
    seed: u64,
) -> Result<Vec<ScatterResult>> {
    let problem = searcher.problem;
    let setup = &problem.setup;
    let mut tasks = Vec::new();
    for (design, stream) in designs {
        let nominal: Vec<f64> = design
            .long_slots()
            .iter()
            .map(|&s| {
                setup
                    .sprag(&design.slot_types[s])
                    .map(|g| g.difference_m)
                    .unwrap_or(0.0)
            })
            .collect();
        let mut rng = SplitMix64::derive(seed, 0x7363_6174 ^ stream);
        for _ in 0..builds {
            tasks.push(AnalysisTask::ScatterBuild {
                design: design.clone(),
                deltas: nominal
                    .iter()
                    .map(|d| d + rng.uniform(-tolerance_m, tolerance_m))
                    .collect(),
            });
        }
    }
    // The caller logs one line per scatter analysis; the bar (on a terminal) shows its builds.
    let progress = Steps::start("scatter", tasks.len());
    let results = searcher.wave(tasks, &|| progress.step("", &|_| {}))?;
    progress.finish(&|_| {});
    let mut results = results.into_iter();
    let names = problem.objective_names();
    let mut out = Vec::new();
    for (design, _) in designs {
        let mut res = ScatterResult {
            design: design.clone(),
            builds,
            passed: 0,
            objectives: names.iter().map(|n| (n.clone(), Vec::new())).collect(),
            failures: BTreeMap::new(),
            unbuildable: (0, None),
        };
        for r in results.by_ref().take(builds) {
            let TaskOutput::Build { build } = r.output else {
                return Err(Error::failed(
                    "scatter",
                    "internal: a search's result for a build",
                ));
            };
            match build {
                Err(e) => {
                    res.unbuildable.0 += 1;
                    res.unbuildable.1.get_or_insert(e);
                    *res.failures.entry("buildable".into()).or_default() += 1;
                }
                Ok(o) => {
                    if o.is_feasible() {
                        res.passed += 1;
                    }
                    if let Some(v) = &o.objectives {
                        for (n, x) in names.iter().zip(v) {
                            if let Some(list) = res.objectives.get_mut(n) {
                                list.push(*x);
                            }
                        }
                    }
                    if o.is_failed() {
                        *res.failures.entry("run failed".into()).or_default() += 1;
                    }
                    for c in o.constraints.iter().filter(|c| !c.ok) {
                        *res.failures.entry(c.name.clone()).or_default() += 1;
                    }
                }
            }
        }
        for v in res.objectives.values_mut() {
            v.sort_by(f64::total_cmp);
        }
        out.push(res);
    }
    Ok(out)
}

/// One scatter build through the evaluator (see [`scatters`]); its warnings go to `tally`.
fn build_outcome(
    searcher: &Searcher<'_>,
    problem: &ClutchProblem,
    build: Design,
    tally: &mut Tally,
) -> Result<Outcome> {
    let full = Unscreened::new(problem);
    let ev = Evaluator::with_pool(&full, searcher.cache.clone(), searcher.pool.clone())
        .with_interrupt(searcher.flag.clone());
    let records = ev.evaluate(&[build]).map_err(|e| {
        Error::Interrupted(format!(
            "interrupted during the manufacturing scatter ({e}); everything completed is in the cache — run the same command again to resume"
        ))
    })?;
    tally.warnings.extend(ev.warnings());
    records
        .into_iter()
        .next()
        .map(|r| r.outcome)
        .ok_or_else(|| {
            Error::failed(
                "scatter build",
                "internal: the evaluator returned no record",
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(low: f64, high: f64, nominal: f64, integer: bool) -> Input {
        Input {
            key: "solver.max_steps".into(),
            nominal,
            low,
            high,
            unit: String::new(),
            source: "test".into(),
            calibrated: false,
            integer,
        }
    }

    /// A bisection towards a flip at 777 (the answer differs below it).
    fn bisect(i: &Input, steps: usize) -> (f64, f64, Vec<f64>) {
        let (mut inside, mut outside) = (i.nominal, i.low);
        let mut points = Vec::new();
        for _ in 0..steps {
            let Some(mid) = i.midpoint(inside, outside) else {
                break;
            };
            points.push(mid);
            if mid >= 777.0 {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        (inside, outside, points)
    }

    #[test]
    fn an_integer_key_is_bisected_on_integers_until_its_bracket_is_one_apart() {
        let steps = bisect(&input(20.0, 200_000.0, 200_000.0, true), 60);
        let (inside, outside, points) = steps;
        // (200000 + 20) / 2 = 100010, …, 25017.5 set as a float before: the loader rejected
        // it and the bisection took the rejection for the answer beyond the flip.
        assert!(points.iter().all(|p| p.fract() == 0.0), "{points:?}");
        assert_eq!((inside, outside), (777.0, 776.0));
        assert!(points.len() < 60, "closed once one apart");
        // A real-valued key is bisected on midpoints as before, and never closes by itself.
        let (_, _, real) = bisect(&input(20.0, 200_000.0, 200_000.0, false), 20);
        assert_eq!(real.len(), 20);
        assert_eq!(real[2], 25_017.5);
    }

    #[test]
    fn an_integer_key_is_drawn_uniformly_among_its_integers() {
        let i = input(1.0, 3.0, 2.0, true);
        let mut rng = SplitMix64::derive(7, 0);
        let mut counts = [0usize; 3];
        for _ in 0..3000 {
            let v = i.draw(&mut rng);
            assert!(v.fract() == 0.0 && (1.0..=3.0).contains(&v), "{v}");
            counts[v as usize - 1] += 1;
        }
        assert!(
            counts.iter().all(|&c| (900..1100).contains(&c)),
            "{counts:?}"
        );
        // A real-valued key takes the uniform draw itself (the draws of the other inputs
        // and of the analyses' seeds are unchanged).
        let real = input(1.0, 3.0, 2.0, false);
        let (mut a, mut b) = (SplitMix64::derive(7, 0), SplitMix64::derive(7, 0));
        assert_eq!(real.draw(&mut a), b.uniform(1.0, 3.0));
    }
}
