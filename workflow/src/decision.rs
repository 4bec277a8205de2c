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

use crate::selection::pick;
use crate::{Error, Result};

/// What the rule recommends under one set of inputs.
#[derive(Clone, Debug, PartialEq)]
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
    pub counts: Mutex<(usize, usize, usize)>,
    /// Evaluator warnings (corrupt cache entries, failed writes).
    pub warnings: Mutex<Vec<String>>,
}

impl Searcher<'_> {
    /// The whole search on `problem`, and the rule's pick.
    pub fn answer(&self, problem: &ClutchProblem) -> Result<Answered> {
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
        {
            let mut c = self.counts.lock().unwrap_or_else(|e| e.into_inner());
            c.0 += 1;
            c.1 += outcome.counts.simulated;
            c.2 += outcome.counts.from_cache;
        }
        self.warnings
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(ev.warnings());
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

    /// The answer with the keys set (dotted study keys, file units).
    ///
    /// `Answer::Invalid` when the values describe no clutch: the study checks, the setup or the
    /// problem reject them, or the engine rejects the baseline clutch (evaluated first, through
    /// the cache; the search then reads it from there).
    pub fn answer_with(&self, overrides: &[(String, f64)]) -> Result<Answered> {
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
        self.warnings
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .extend(ev.warnings());
        if let Some(reason) = records
            .first()
            .and_then(|r| ClutchProblem::rejected_inputs(&r.outcome))
        {
            return Ok(invalid(reason.to_string()));
        }
        self.answer(&p)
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
}

/// Unit of a dotted key, from its suffix.
pub fn unit_of_key(key: &str) -> String {
    let k = key.rsplit('.').next().unwrap_or(key);
    for (suffix, unit) in [
        ("_kg_m2", "kg·m²"),
        ("_n_m", "N·m"),
        ("_s_m", "s/m"),
        ("_rad_s2", "rad/s²"),
        ("_rad_s", "rad/s"),
        ("_mpa", "MPa"),
        ("_pa", "Pa"),
        ("_mm", "mm"),
        ("_deg", "°"),
        ("_n", "N"),
        ("_m", "m"),
        ("_s", "s"),
    ] {
        if k.ends_with(suffix) {
            return unit.to_string();
        }
    }
    String::new()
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
        match uncertainty::nominal_value(problem, &a.key) {
            Some(nominal) => out.push(Input {
                key: a.key.clone(),
                nominal,
                low: a.low,
                high: a.high,
                unit: unit_of_key(&a.key),
                source: a.source.clone(),
                calibrated: false,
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
        match uncertainty::nominal_value(problem, &key) {
            Some(nominal) => {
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
        let overrides: Vec<(String, f64)> = inputs
            .iter()
            .map(|i| (i.key.clone(), rng.uniform(i.low, i.high)))
            .collect();
        let a = searcher.answer_with(&overrides)?;
        match a.answer {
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

/// Bisection between `inside` (nominal answer) and `outside` (a different, valid answer):
/// the value of the flip (midpoint of the last bracket) and the answer beyond it.
fn bisect(
    searcher: &Searcher<'_>,
    key: &str,
    mut inside: f64,
    mut outside: f64,
    mut beyond: Answer,
    steps: usize,
) -> Result<(f64, Answer)> {
    let nominal = searcher.nominal.clone().map(Answer::Design);
    for _ in 0..steps {
        let mid = 0.5 * (inside + outside);
        let a = searcher.answer_with(&[(key.to_string(), mid)])?;
        if Some(&a.answer) == nominal.as_ref() {
            inside = mid;
        } else {
            outside = mid;
            beyond = a.answer;
        }
    }
    Ok((0.5 * (inside + outside), beyond))
}

/// One-at-a-time sensitivity (see the module docs).
pub fn sensitivity(
    searcher: &Searcher<'_>,
    inputs: &[Input],
    steps: usize,
    log: &dyn Fn(&str),
) -> Result<Vec<SensitivityRow>> {
    let nominal = searcher.nominal.clone().map(Answer::Design);
    let mut rows = Vec::new();
    let progress = Steps::start("sensitivity", inputs.len());
    for (k, input) in inputs.iter().enumerate() {
        let at_low = searcher.answer_with(&[(input.key.clone(), input.low)])?;
        let at_high = searcher.answer_with(&[(input.key.clone(), input.high)])?;
        let flips = |end: &Answered, value: f64| -> Result<Option<(f64, Answer)>> {
            let differs = Some(&end.answer) != nominal.as_ref();
            if !differs || matches!(end.answer, Answer::Invalid(_)) || nominal.is_none() {
                return Ok(None);
            }
            bisect(
                searcher,
                &input.key,
                input.nominal,
                value,
                end.answer.clone(),
                steps,
            )
            .map(Some)
        };
        let flip_low = flips(&at_low, input.low)?;
        let flip_high = flips(&at_high, input.high)?;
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

/// Monte Carlo of `design` with every long sprag's Δ uniform within `± tolerance_m`.
///
/// Each build is evaluated in full ([`Unscreened`]: a build that fails a static check still
/// reports its run) through an evaluator of its own scattered problem that shares the
/// searcher's cache, pool and interruption flag, so a warm run simulates no build and a
/// panicking build is a failed evaluation. `Err(Interrupted)` when the flag stops it.
pub fn scatter(
    searcher: &Searcher<'_>,
    design: &Design,
    builds: usize,
    tolerance_m: f64,
    seed: u64,
    stream: u64,
) -> Result<ScatterResult> {
    let problem = searcher.problem;
    let setup = &problem.setup;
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
    let draws: Vec<Vec<f64>> = (0..builds)
        .map(|_| {
            nominal
                .iter()
                .map(|d| d + rng.uniform(-tolerance_m, tolerance_m))
                .collect()
        })
        .collect();
    // The caller logs one line per scatter analysis; the bar (on a terminal) shows its builds.
    let progress = Steps::start("scatter", builds);
    let evaluated: Vec<Result<Result<Outcome, String>>> = searcher.pool.install(|| {
        draws
            .par_iter()
            .map(|deltas| {
                let o = match uncertainty::scattered_problem(setup, design, deltas) {
                    Ok((p, d)) => build_outcome(searcher, &p, d).map(Ok),
                    Err(e) => Ok(Err(e)),
                };
                progress.step("", &|_| {});
                o
            })
            .collect()
    });
    progress.finish(&|_| {});
    let outcomes: Vec<Result<Outcome, String>> = evaluated.into_iter().collect::<Result<_>>()?;
    let names = problem.objective_names();
    let mut res = ScatterResult {
        design: design.clone(),
        builds,
        passed: 0,
        objectives: names.iter().map(|n| (n.clone(), Vec::new())).collect(),
        failures: BTreeMap::new(),
        unbuildable: (0, None),
    };
    for o in outcomes {
        match o {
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
    Ok(res)
}

/// One scatter build through the evaluator (see [`scatter`]); its warnings join the
/// searcher's.
fn build_outcome(
    searcher: &Searcher<'_>,
    problem: &ClutchProblem,
    build: Design,
) -> Result<Outcome> {
    let full = Unscreened::new(problem);
    let ev = Evaluator::with_pool(&full, searcher.cache.clone(), searcher.pool.clone())
        .with_interrupt(searcher.flag.clone());
    let records = ev.evaluate(&[build]).map_err(|e| {
        Error::Interrupted(format!(
            "interrupted during the manufacturing scatter ({e}); everything completed is in the cache — run the same command again to resume"
        ))
    })?;
    searcher
        .warnings
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .extend(ev.warnings());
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
