//! Search strategies and the executor that owns the search loop.
//!
//! The design follows argmin's: one [`Executor`] runs the loop, a strategy is a small trait
//! ([`SearchStrategy`]) with defaulted hooks, the reason for stopping is data
//! ([`Termination`]), and observers ([`SearchObserver`]) see every iteration. The candidates
//! are a FINITE list given by the caller; the executor
//!
//! 1. computes every candidate's features and screens every candidate (no simulation);
//! 2. asks the strategy for an initial batch, evaluates it through the [`Evaluator`];
//! 3. asks the strategy for the next batch until it stops, the candidates run out or the
//!    evaluation is interrupted;
//! 4. ranks everything evaluated: the front holds only feasible designs that were simulated
//!    (now or in an earlier run, via the cache). Surrogate predictions are never results.
//!
//! Strategies ([`Strategy`], the study's declaration):
//!
//! * `exhaustive`: every unscreened candidate in one batch;
//! * `surrogate` ([`SurrogateSettings`]): a seeded maximin space-filling sample of `initial`
//!   unscreened candidates, then batches of `batch` chosen by the acquisition
//!   ([`Acquisition`]) on GPs fitted to the simulated feasible designs, until `budget`
//!   designs have been evaluated, or no candidate's acquisition reaches the threshold
//!   (`min_acquisition_rel` × current hypervolume for EHVI, × the range of the scalarised
//!   values for ParEGO), or every candidate has been evaluated. The budget counts designs whose
//!   outcome was obtained (simulated now or read from the cache), so a re-run after an
//!   interruption retraces the same path and ends with the same result. While fewer than two
//!   feasible designs are known, batches are chosen space-filling instead.
//!
//! Batch selection depends only on outcomes, never on timing, so results do not depend on the
//! number of worker threads.

use serde::{Deserialize, Serialize};

use crate::evaluator::{Evaluator, Interrupted, Record, Source};
use crate::pareto::{ReferencePoint, hypervolume, pareto_front, rank_outcomes};
use crate::problem::{Outcome, Problem};
use crate::rng::SplitMix64;
use std::collections::{HashMap, HashSet};

use rayon::prelude::*;

use crate::surrogate::{
    Acquisition, Encoding, Gp, GpFactor, GpSettings, Hyperparameters, KernelRow, Maximiser, Point,
    Prediction, SuccessModel, augmented_tchebycheff, ehvi_2d, expected_improvement,
    simplex_weights,
};

/// A declared search strategy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Strategy {
    /// Screen and evaluate every candidate.
    Exhaustive,
    /// Surrogate-guided search under a simulation budget.
    Surrogate(SurrogateSettings),
}

impl Strategy {
    /// Lists every invalid setting.
    pub fn validate(&self) -> Result<(), Vec<String>> {
        match self {
            Strategy::Exhaustive => Ok(()),
            Strategy::Surrogate(s) => s.validate(),
        }
    }
}

/// Settings of the surrogate search (documented defaults; check with
/// [`validate`](Self::validate)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurrogateSettings {
    /// Maximum number of designs evaluated (simulated or from the cache). Default 100.
    pub budget: usize,
    /// Size of the initial space-filling sample (capped by the budget). Default 20.
    pub initial: usize,
    /// Designs per iteration. Default 4.
    pub batch: usize,
    /// Seed of every random choice. Default 0.
    pub seed: u64,
    /// Acquisition. Default EHVI (ParEGO beyond two objectives).
    pub acquisition: Acquisition,
    /// Stop when the best acquisition falls below this fraction of the current hypervolume
    /// (EHVI) or of the scalarised range (ParEGO). Default 1e-6.
    pub min_acquisition_rel: f64,
    /// Length-scale of the success model, in feature units. Default 0.1.
    pub success_length_scale: f64,
    /// Full hyperparameter refit (all starts) every this many iterations; in between, one warm
    /// start. Default 5.
    pub full_refit_every: usize,
    /// GP settings.
    pub gp: GpSettings,
}

impl Default for SurrogateSettings {
    fn default() -> Self {
        Self {
            budget: 100,
            initial: 20,
            batch: 4,
            seed: 0,
            acquisition: Acquisition::Ehvi,
            min_acquisition_rel: 1e-6,
            success_length_scale: 0.1,
            full_refit_every: 5,
            gp: GpSettings::default(),
        }
    }
}

impl SurrogateSettings {
    /// Lists every invalid setting.
    pub fn validate(&self) -> Result<(), Vec<String>> {
        let mut p = Vec::new();
        if self.budget == 0 {
            p.push("budget must be at least 1".to_owned());
        }
        if self.initial == 0 {
            p.push("initial must be at least 1".to_owned());
        }
        if self.batch == 0 {
            p.push("batch must be at least 1".to_owned());
        }
        if self.full_refit_every == 0 {
            p.push("full_refit_every must be at least 1".to_owned());
        }
        if !(self.min_acquisition_rel.is_finite() && self.min_acquisition_rel >= 0.0) {
            p.push(format!(
                "min_acquisition_rel must be finite and >= 0, got {}",
                self.min_acquisition_rel
            ));
        }
        if !(self.success_length_scale.is_finite() && self.success_length_scale > 0.0) {
            p.push(format!(
                "success_length_scale must be finite and > 0, got {}",
                self.success_length_scale
            ));
        }
        if let Err(mut g) = self.gp.validate() {
            p.append(&mut g);
        }
        if p.is_empty() { Ok(()) } else { Err(p) }
    }
}

/// Why a search stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum Termination {
    /// The candidate list was empty.
    NoCandidates,
    /// Screening rejected every candidate.
    AllScreened,
    /// Every unscreened candidate was evaluated.
    Exhausted,
    /// The evaluation budget was used up.
    BudgetReached {
        /// The budget.
        budget: usize,
    },
    /// No remaining candidate had a meaningful acquisition value.
    NoPromisingCandidate {
        /// Best acquisition value found.
        best_acquisition: f64,
        /// The threshold it fell below.
        threshold: f64,
    },
    /// The strategy proposed nothing new.
    StrategyDone,
}

/// What the search did, by category (this search only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SearchCounts {
    /// Candidates given.
    pub candidates: usize,
    /// Designs simulated in this run.
    pub simulated: usize,
    /// Designs whose outcome came from the cache.
    pub from_cache: usize,
    /// Candidates rejected by screening (constraint checks without simulation).
    pub screened_by_constraints: usize,
    /// Unscreened candidates never simulated because the surrogate judged them not worth it
    /// (or the budget ran out first).
    pub screened_by_surrogate: usize,
    /// Evaluated designs that completed but violate a constraint.
    pub infeasible: usize,
    /// Evaluated designs whose simulation failed.
    pub failed: usize,
}

/// Hypervolume of the reported front.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HypervolumeSummary {
    /// The hypervolume.
    pub value: f64,
    /// Its reference point.
    pub reference_point: ReferencePoint,
    /// Whether the reference point was declared (else derived with
    /// [`ReferencePoint::from_points`] from all feasible evaluated designs).
    pub declared: bool,
}

/// One screened or evaluated candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchRecord<D> {
    /// Index in the caller's candidate list.
    pub candidate: usize,
    /// Iteration that evaluated it (0 = initial batch); `None` if screened.
    pub iteration: Option<usize>,
    /// The evaluator's record.
    pub record: Record<D>,
}

/// The result of a search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchOutcome<D> {
    /// Every screened or evaluated candidate, by ascending candidate index.
    pub records: Vec<SearchRecord<D>>,
    /// Indices into `records` of the Pareto front (feasible, simulated, non-dominated),
    /// ascending.
    pub front: Vec<usize>,
    /// Counts by category.
    pub counts: SearchCounts,
    /// Hypervolume of the front; `None` without a feasible design.
    pub hypervolume: Option<HypervolumeSummary>,
    /// Why the search stopped.
    pub termination: Termination,
    /// Iterations after the initial batch.
    pub iterations: usize,
    /// Warnings from the evaluator (corrupt cache entries, failed writes).
    pub warnings: Vec<String>,
}

impl<D> SearchOutcome<D> {
    /// The front's records.
    pub fn front_records(&self) -> impl Iterator<Item = &SearchRecord<D>> {
        self.front.iter().map(|&i| &self.records[i])
    }
}

/// Errors of a search.
#[derive(Debug, thiserror::Error)]
pub enum SearchError {
    /// The run was interrupted; everything completed is cached.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
    /// Invalid settings (every problem listed).
    #[error("invalid search settings: {}", .0.join("; "))]
    Settings(Vec<String>),
    /// A candidate's features are unusable.
    #[error("candidate {candidate}: {message}")]
    Features {
        /// Candidate index.
        candidate: usize,
        /// What is wrong.
        message: String,
    },
}

/// What a strategy sees.
#[derive(Debug)]
pub struct SearchState<'a> {
    /// Features of every candidate.
    pub features: &'a [Vec<f64>],
    /// Outcome of every candidate screened or evaluated so far.
    pub outcomes: &'a [Option<Outcome>],
    /// Whether each candidate was rejected by screening.
    pub screened: &'a [bool],
    /// Unscreened candidates evaluated so far.
    pub evaluated: usize,
    /// Iterations completed after the initial batch.
    pub iteration: usize,
    /// Number of objectives.
    pub objective_count: usize,
    /// The declared hypervolume reference point, if any.
    pub reference: Option<&'a ReferencePoint>,
}

impl SearchState<'_> {
    /// Unscreened candidates not yet evaluated, ascending.
    pub fn open(&self) -> Vec<usize> {
        (0..self.features.len())
            .filter(|&i| self.outcomes[i].is_none())
            .collect()
    }

    /// Unscreened candidates evaluated so far, ascending.
    pub fn done(&self) -> Vec<usize> {
        (0..self.features.len())
            .filter(|&i| !self.screened[i] && self.outcomes[i].is_some())
            .collect()
    }
}

/// A strategy's answer.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Evaluate these candidates next.
    Evaluate(Vec<usize>),
    /// Stop.
    Stop(Termination),
}

/// A search strategy over a finite candidate list.
pub trait SearchStrategy {
    /// Name for logs.
    fn name(&self) -> &str;
    /// Candidates to evaluate first (indices among the open ones).
    fn initial(&mut self, state: &SearchState<'_>) -> Vec<usize>;
    /// The next batch, or stop.
    fn next(&mut self, state: &SearchState<'_>) -> Step;
    /// Checked before each [`next`](Self::next); default: never stops.
    fn stop(&self, _state: &SearchState<'_>) -> Option<Termination> {
        None
    }
    /// Best acquisition value of the last [`next`](Self::next), for observers; default `None`.
    fn last_acquisition(&self) -> Option<f64> {
        None
    }
}

/// Evaluates everything in one batch.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExhaustiveStrategy;

impl SearchStrategy for ExhaustiveStrategy {
    fn name(&self) -> &str {
        "exhaustive"
    }
    fn initial(&mut self, state: &SearchState<'_>) -> Vec<usize> {
        state.open()
    }
    fn next(&mut self, state: &SearchState<'_>) -> Step {
        let open = state.open();
        if open.is_empty() {
            Step::Stop(Termination::Exhausted)
        } else {
            Step::Evaluate(open)
        }
    }
}

/// The GP-guided strategy (see the module docs).
#[derive(Debug)]
pub struct SurrogateStrategy {
    settings: SurrogateSettings,
    warm: Vec<Option<Hyperparameters>>,
    last_acquisition: Option<f64>,
}

impl SurrogateStrategy {
    /// A strategy with validated settings.
    pub fn new(settings: SurrogateSettings) -> Result<Self, SearchError> {
        settings.validate().map_err(SearchError::Settings)?;
        Ok(Self {
            settings,
            warm: Vec::new(),
            last_acquisition: None,
        })
    }

    fn fit(&mut self, slot: usize, x: &[Vec<f64>], y: &[f64], iteration: usize) -> Option<Gp> {
        if self.warm.len() <= slot {
            self.warm.resize(slot + 1, None);
        }
        let full =
            self.warm[slot].is_none() || iteration.is_multiple_of(self.settings.full_refit_every);
        let mut gp_settings = self.settings.gp.clone();
        if !full {
            gp_settings.restarts = 0;
        }
        let mut rng = SplitMix64::derive(
            self.settings.seed,
            0x6770_0000 + (iteration as u64) * 64 + slot as u64,
        );
        let gp = Gp::fit(x, y, &gp_settings, &mut rng, self.warm[slot].as_ref()).ok()?;
        self.warm[slot] = Some(gp.hyperparameters().clone());
        Some(gp)
    }

    fn ehvi_batch(
        &mut self,
        state: &SearchState<'_>,
        open: &[usize],
        xf: &[Vec<f64>],
        yf: &[Vec<f64>],
        success: &SuccessModel,
        b: usize,
    ) -> Option<Step> {
        let mut gps = Vec::with_capacity(2);
        for j in 0..2 {
            let y: Vec<f64> = yf.iter().map(|v| v[j]).collect();
            gps.push(self.fit(j, xf, &y, state.iteration)?);
        }
        let reference = match state.reference {
            Some(r) => r.clone(),
            None => ReferencePoint::from_points(yf, ReferencePoint::DEFAULT_MARGIN).ok()?,
        };
        let r = [reference.values()[0], reference.values()[1]];
        let mut front: Vec<[f64; 2]> = pareto_front(yf)
            .into_iter()
            .map(|i| [yf[i][0], yf[i][1]])
            .collect();
        let hv_now = hypervolume(
            &front.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
            &reference,
        )
        .unwrap_or(0.0);
        let threshold = self.settings.min_acquisition_rel * hv_now.max(f64::MIN_POSITIVE);
        let preds: Vec<[Prediction; 2]> = open
            .iter()
            .map(|&i| {
                [
                    gps[0].predict(&state.features[i]),
                    gps[1].predict(&state.features[i]),
                ]
            })
            .collect();
        let p_ok: Vec<f64> = open
            .iter()
            .map(|&i| success.probability(&state.features[i]))
            .collect();
        let mut picked: Vec<usize> = Vec::with_capacity(b);
        let mut taken = vec![false; open.len()];
        for slot in 0..b {
            let mut best: Option<(f64, usize)> = None;
            for (pos, p) in preds.iter().enumerate() {
                if taken[pos] {
                    continue;
                }
                let a = ehvi_2d(&front, r, *p) * p_ok[pos];
                if best.is_none_or(|(v, _)| a > v) {
                    best = Some((a, pos));
                }
            }
            let (value, pos) = best?;
            if slot == 0 {
                self.last_acquisition = Some(value);
            }
            if value < threshold || value <= 0.0 {
                if slot == 0 {
                    return Some(Step::Stop(Termination::NoPromisingCandidate {
                        best_acquisition: value,
                        threshold,
                    }));
                }
                break;
            }
            taken[pos] = true;
            picked.push(open[pos]);
            // Kriging believer: the pick's predicted mean joins the front.
            front.push([preds[pos][0].mean, preds[pos][1].mean]);
        }
        Some(Step::Evaluate(picked))
    }

    fn parego_batch(
        &mut self,
        state: &SearchState<'_>,
        open: &[usize],
        xf: &[Vec<f64>],
        yf: &[Vec<f64>],
        success: &SuccessModel,
        b: usize,
    ) -> Option<Step> {
        let k = state.objective_count;
        let normalised = normalise_objectives(yf, k);
        let p_ok: Vec<f64> = open
            .iter()
            .map(|&i| success.probability(&state.features[i]))
            .collect();
        let mut picked = Vec::with_capacity(b);
        let mut taken = vec![false; open.len()];
        let mut overall: Option<(f64, f64)> = None;
        for slot in 0..b {
            let mut rng = SplitMix64::derive(
                self.settings.seed,
                0x7061_0000 + (state.iteration as u64) * 1024 + slot as u64,
            );
            let weights = simplex_weights(k, &mut rng);
            let t: Vec<f64> = normalised
                .iter()
                .map(|v| augmented_tchebycheff(v, &weights, 0.05))
                .collect();
            let Some(gp) = self.fit(0, xf, &t, state.iteration) else {
                continue;
            };
            let best_t = t.iter().copied().fold(f64::INFINITY, f64::min);
            let range = t.iter().copied().fold(f64::NEG_INFINITY, f64::max) - best_t;
            let threshold =
                self.settings.min_acquisition_rel * if range > 0.0 { range } else { 1.0 };
            let mut best: Option<(f64, usize)> = None;
            for (pos, &i) in open.iter().enumerate() {
                if taken[pos] {
                    continue;
                }
                let a = expected_improvement(best_t, gp.predict(&state.features[i])) * p_ok[pos];
                if best.is_none_or(|(v, _)| a > v) {
                    best = Some((a, pos));
                }
            }
            let Some((value, pos)) = best else { break };
            if overall.is_none_or(|(v, _)| value > v) {
                overall = Some((value, threshold));
            }
            if value >= threshold && value > 0.0 {
                taken[pos] = true;
                picked.push(open[pos]);
            }
        }
        self.last_acquisition = overall.map(|o| o.0);
        if picked.is_empty() {
            let (best_acquisition, threshold) = overall?;
            return Some(Step::Stop(Termination::NoPromisingCandidate {
                best_acquisition,
                threshold,
            }));
        }
        Some(Step::Evaluate(picked))
    }
}

/// Greedy maximin selection of `count` candidates from `open`, away from `chosen` (ties to the
/// lower index). With nothing chosen yet, starts from a seeded random open candidate.
pub fn maximin(
    features: &[Vec<f64>],
    open: &[usize],
    chosen: &[usize],
    count: usize,
    rng: &mut SplitMix64,
) -> Vec<usize> {
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let mut min_d: Vec<f64> = open
        .iter()
        .map(|&i| {
            chosen
                .iter()
                .map(|&c| dist2(&features[i], &features[c]))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let mut taken = vec![false; open.len()];
    let mut out = Vec::with_capacity(count.min(open.len()));
    while out.len() < count.min(open.len()) {
        let pos = if chosen.is_empty() && out.is_empty() {
            rng.below(open.len())
        } else {
            let mut best: Option<(f64, usize)> = None;
            for (pos, d) in min_d.iter().enumerate() {
                if !taken[pos] && best.is_none_or(|(v, _)| *d > v) {
                    best = Some((*d, pos));
                }
            }
            match best {
                Some((_, pos)) => pos,
                None => break,
            }
        };
        taken[pos] = true;
        out.push(open[pos]);
        let f = &features[open[pos]];
        for (p, d) in min_d.iter_mut().enumerate() {
            *d = d.min(dist2(&features[open[p]], f));
        }
    }
    out
}

impl SearchStrategy for SurrogateStrategy {
    fn name(&self) -> &str {
        "surrogate"
    }

    fn initial(&mut self, state: &SearchState<'_>) -> Vec<usize> {
        let count = self.settings.initial.min(self.settings.budget);
        let mut rng = SplitMix64::derive(self.settings.seed, 0x696e_6974);
        maximin(
            state.features,
            &state.open(),
            &state.done(),
            count,
            &mut rng,
        )
    }

    fn stop(&self, state: &SearchState<'_>) -> Option<Termination> {
        (state.evaluated >= self.settings.budget).then_some(Termination::BudgetReached {
            budget: self.settings.budget,
        })
    }

    fn next(&mut self, state: &SearchState<'_>) -> Step {
        let open = state.open();
        let b = self
            .settings
            .batch
            .min(self.settings.budget.saturating_sub(state.evaluated))
            .min(open.len());
        if b == 0 {
            return Step::Stop(Termination::Exhausted);
        }
        let done = state.done();
        let mut xf = Vec::new();
        let mut yf = Vec::new();
        let mut xs = Vec::with_capacity(done.len());
        let mut ok = Vec::with_capacity(done.len());
        for &i in &done {
            let Some(o) = &state.outcomes[i] else {
                continue;
            };
            let feasible = o.is_feasible();
            xs.push(state.features[i].clone());
            ok.push(feasible);
            if feasible && let Some(obj) = &o.objectives {
                xf.push(state.features[i].clone());
                yf.push(obj.clone());
            }
        }
        let success = SuccessModel::new(xs, ok, self.settings.success_length_scale);
        let model_step = if xf.len() >= 2 {
            let use_ehvi =
                self.settings.acquisition == Acquisition::Ehvi && state.objective_count == 2;
            if use_ehvi {
                self.ehvi_batch(state, &open, &xf, &yf, &success, b)
            } else {
                self.parego_batch(state, &open, &xf, &yf, &success, b)
            }
        } else {
            None
        };
        model_step.unwrap_or_else(|| {
            // Too few feasible designs (or no usable model): keep exploring space-filling.
            self.last_acquisition = None;
            let mut rng =
                SplitMix64::derive(self.settings.seed, 0x6669_6c6c + state.iteration as u64);
            Step::Evaluate(maximin(state.features, &open, &done, b, &mut rng))
        })
    }

    fn last_acquisition(&self) -> Option<f64> {
        self.last_acquisition
    }
}

/// Progress of one iteration, for observers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterationInfo {
    /// Iteration number (0 = initial batch).
    pub iteration: usize,
    /// Candidates evaluated in this iteration.
    pub batch: Vec<usize>,
    /// Unscreened candidates evaluated so far.
    pub evaluated: usize,
    /// Feasible designs so far.
    pub feasible: usize,
    /// Best acquisition value behind this batch, if the strategy reports one.
    pub best_acquisition: Option<f64>,
}

/// Observer of a search (argmin-style); every hook defaults to doing nothing.
pub trait SearchObserver {
    /// After each evaluated batch.
    fn observe_iteration(&mut self, _info: &IterationInfo) {}
    /// When the search stops.
    fn observe_termination(&mut self, _termination: &Termination, _counts: &SearchCounts) {}
}

/// Runs a strategy over a candidate list through an evaluator.
pub struct Executor<'e, 'p, P: Problem> {
    evaluator: &'e Evaluator<'p, P>,
    strategy: Box<dyn SearchStrategy + 'e>,
    observers: Vec<Box<dyn SearchObserver + 'e>>,
    reference: Option<ReferencePoint>,
    /// The declared strategy, when built from one (the encoded search needs its settings).
    declared: Option<Strategy>,
}

impl<'e, 'p, P: Problem> Executor<'e, 'p, P> {
    /// An executor for a declared strategy (validated here).
    pub fn new(evaluator: &'e Evaluator<'p, P>, strategy: &Strategy) -> Result<Self, SearchError> {
        let declared = strategy.clone();
        let strategy: Box<dyn SearchStrategy + 'e> = match strategy {
            Strategy::Exhaustive => Box::new(ExhaustiveStrategy),
            Strategy::Surrogate(s) => Box::new(SurrogateStrategy::new(s.clone())?),
        };
        let mut ex = Self::with_strategy(evaluator, strategy);
        ex.declared = Some(declared);
        Ok(ex)
    }

    /// An executor for a custom strategy.
    pub fn with_strategy(
        evaluator: &'e Evaluator<'p, P>,
        strategy: Box<dyn SearchStrategy + 'e>,
    ) -> Self {
        Self {
            evaluator,
            strategy,
            observers: Vec::new(),
            reference: None,
            declared: None,
        }
    }

    /// Uses a declared hypervolume reference point (else one is derived; see
    /// [`HypervolumeSummary::declared`]).
    pub fn with_reference(mut self, reference: ReferencePoint) -> Self {
        self.reference = Some(reference);
        self
    }

    /// Adds an observer.
    pub fn add_observer(mut self, observer: Box<dyn SearchObserver + 'e>) -> Self {
        self.observers.push(observer);
        self
    }

    /// Runs the search over `candidates`.
    pub fn run(
        mut self,
        candidates: &[P::Design],
    ) -> Result<SearchOutcome<P::Design>, SearchError> {
        let problem = self.evaluator.problem();
        let k = problem.objective_names().len();
        if let Some(r) = &self.reference
            && r.len() != k
        {
            return Err(SearchError::Settings(vec![format!(
                "reference point has {} values, the problem has {k} objectives",
                r.len()
            )]));
        }
        if let Some(encoding) = problem.encoding() {
            match &self.declared {
                Some(Strategy::Surrogate(settings)) => {
                    let settings = settings.clone();
                    return self.run_encoded(encoding, &settings, k);
                }
                Some(Strategy::Exhaustive) if !encoding.enumerable() => {
                    return Err(SearchError::Settings(vec![format!(
                        "the design space holds about {:.2e} designs and cannot be enumerated: exhaustive search is not possible, use the surrogate strategy",
                        encoding.size()
                    )]));
                }
                _ => {}
            }
        }
        let n = candidates.len();
        let features: Vec<Vec<f64>> = candidates.iter().map(|d| problem.features(d)).collect();
        if let Some(first) = features.first() {
            for (i, f) in features.iter().enumerate() {
                if f.len() != first.len() {
                    return Err(SearchError::Features {
                        candidate: i,
                        message: format!("{} features, candidate 0 has {}", f.len(), first.len()),
                    });
                }
                if f.iter().any(|v| !v.is_finite()) {
                    return Err(SearchError::Features {
                        candidate: i,
                        message: "non-finite feature".to_owned(),
                    });
                }
            }
        }

        let mut records: Vec<Option<SearchRecord<P::Design>>> = vec![None; n];
        let mut outcomes: Vec<Option<Outcome>> = vec![None; n];
        let mut screened = vec![false; n];
        for (i, r) in self.evaluator.screen(candidates).into_iter().enumerate() {
            if let Some(record) = r {
                screened[i] = true;
                outcomes[i] = Some(record.outcome.clone());
                records[i] = Some(SearchRecord {
                    candidate: i,
                    iteration: None,
                    record,
                });
            }
        }

        let mut iteration = 0usize;
        let mut evaluated = 0usize;
        let termination = if n == 0 {
            Termination::NoCandidates
        } else if screened.iter().all(|s| *s) {
            Termination::AllScreened
        } else {
            let state = SearchState {
                features: &features,
                outcomes: &outcomes,
                screened: &screened,
                evaluated,
                iteration,
                objective_count: k,
                reference: self.reference.as_ref(),
            };
            let mut batch = self.strategy.initial(&state);
            let mut stage = "initial".to_owned();
            loop {
                batch.sort_unstable();
                batch.dedup();
                batch.retain(|&i| i < n && outcomes[i].is_none());
                if batch.is_empty() {
                    break if outcomes.iter().all(Option::is_some) {
                        Termination::Exhausted
                    } else {
                        Termination::StrategyDone
                    };
                }
                let designs: Vec<P::Design> =
                    batch.iter().map(|&i| candidates[i].clone()).collect();
                let done = self.evaluator.evaluate_stage(&stage, &designs)?;
                for (&i, record) in batch.iter().zip(done) {
                    outcomes[i] = Some(record.outcome.clone());
                    records[i] = Some(SearchRecord {
                        candidate: i,
                        iteration: Some(iteration),
                        record,
                    });
                }
                evaluated += batch.len();
                let info = IterationInfo {
                    iteration,
                    batch: std::mem::take(&mut batch),
                    evaluated,
                    feasible: outcomes
                        .iter()
                        .flatten()
                        .filter(|o| o.is_feasible())
                        .count(),
                    best_acquisition: self.strategy.last_acquisition(),
                };
                for o in &mut self.observers {
                    o.observe_iteration(&info);
                }
                if outcomes.iter().all(Option::is_some) {
                    break Termination::Exhausted;
                }
                let state = SearchState {
                    features: &features,
                    outcomes: &outcomes,
                    screened: &screened,
                    evaluated,
                    iteration: iteration + 1,
                    objective_count: k,
                    reference: self.reference.as_ref(),
                };
                if let Some(t) = self.strategy.stop(&state) {
                    break t;
                }
                match self.strategy.next(&state) {
                    Step::Evaluate(next) => batch = next,
                    Step::Stop(t) => break t,
                }
                iteration += 1;
                stage = format!("iteration {iteration}");
            }
        };

        let records: Vec<SearchRecord<P::Design>> = records.into_iter().flatten().collect();
        Ok(self.finish(records, n, termination, iteration))
    }

    /// Ranks the records (the front holds feasible simulated designs only), counts them and
    /// computes the hypervolume.
    fn finish(
        &mut self,
        records: Vec<SearchRecord<P::Design>>,
        n: usize,
        termination: Termination,
        iteration: usize,
    ) -> SearchOutcome<P::Design> {
        let refs: Vec<&Outcome> = records.iter().map(|r| &r.record.outcome).collect();
        let ranking = rank_outcomes(&refs);
        let front = ranking.front().to_vec();
        let mut counts = SearchCounts {
            candidates: n,
            ..SearchCounts::default()
        };
        for r in &records {
            match r.record.source {
                Source::Screened => counts.screened_by_constraints += 1,
                Source::Simulated => counts.simulated += 1,
                Source::Cache => counts.from_cache += 1,
            }
            if r.record.source != Source::Screened {
                if r.record.outcome.is_failed() {
                    counts.failed += 1;
                } else if !r.record.outcome.is_feasible() {
                    counts.infeasible += 1;
                }
            }
        }
        counts.screened_by_surrogate = n.saturating_sub(records.len());

        let hypervolume = if front.is_empty() {
            None
        } else {
            let feasible: Vec<Vec<f64>> = records
                .iter()
                .filter(|r| r.record.outcome.is_feasible())
                .filter_map(|r| r.record.outcome.objectives.clone())
                .collect();
            let (reference, declared) = match &self.reference {
                Some(r) => (Some(r.clone()), true),
                None => (
                    ReferencePoint::from_points(&feasible, ReferencePoint::DEFAULT_MARGIN).ok(),
                    false,
                ),
            };
            reference.and_then(|reference_point| {
                let points: Vec<Vec<f64>> = front
                    .iter()
                    .filter_map(|&i| records[i].record.outcome.objectives.clone())
                    .collect();
                hypervolume(&points, &reference_point)
                    .ok()
                    .map(|value| HypervolumeSummary {
                        value,
                        reference_point,
                        declared,
                    })
            })
        };
        for o in &mut self.observers {
            o.observe_termination(&termination, &counts);
        }
        SearchOutcome {
            records,
            front,
            counts,
            hypervolume,
            termination,
            iterations: iteration,
            warnings: self.evaluator.warnings(),
        }
    }
}

/// Random valid points drawn per iteration of the encoded search (the maximiser's pool,
/// shared by the batch's slots).
const ENCODED_POOL: usize = 384;
/// Random valid points drawn per initial design, for the maximin start of the encoded search.
const ENCODED_INITIAL_POOL: usize = 25;
/// Consecutive iterations whose every proposal was screened before the encoded search stops.
const ENCODED_SCREENED_STREAK: usize = 25;

/// What the encoded search has seen: every screened or evaluated point, in order.
struct EncodedState<D> {
    records: Vec<SearchRecord<D>>,
    points: Vec<Point>,
    features: Vec<Vec<f64>>,
    seen: HashMap<Point, usize>,
    /// Unscreened designs evaluated (the budget counts these).
    evaluated: usize,
}

/// A factorised GP kept across iterations: hyperparameters refitted every
/// `full_refit_every` iterations, the factor extended incrementally in between.
struct KeptModel {
    factor: GpFactor,
    /// Feasible designs (in record order) already in the factor.
    included: usize,
}

impl<'e, 'p, P: Problem> Executor<'e, 'p, P> {
    /// Screens and evaluates `batch` (points not seen before), recording each; returns the
    /// indices of the new records.
    fn evaluate_points(
        &mut self,
        encoding: &dyn Encoding<P::Design>,
        st: &mut EncodedState<P::Design>,
        batch: Vec<Point>,
        iteration: usize,
        stage: &str,
    ) -> Result<Vec<usize>, SearchError> {
        let mut fresh: Vec<Point> = Vec::with_capacity(batch.len());
        for p in batch {
            if !st.seen.contains_key(&p) && !fresh.contains(&p) {
                fresh.push(p);
            }
        }
        let designs: Vec<P::Design> = fresh.iter().map(|p| encoding.decode(p)).collect();
        let screened = self.evaluator.screen(&designs);
        let mut new = Vec::with_capacity(fresh.len());
        let mut push = |st: &mut EncodedState<P::Design>,
                        p: Point,
                        iteration: Option<usize>,
                        record: Record<P::Design>| {
            let candidate = st.records.len();
            st.features.push(encoding.features(&p));
            st.seen.insert(p.clone(), candidate);
            st.points.push(p);
            st.records.push(SearchRecord {
                candidate,
                iteration,
                record,
            });
            new.push(candidate);
        };
        let mut to_run: Vec<(Point, P::Design)> = Vec::new();
        for ((p, d), sc) in fresh.into_iter().zip(designs).zip(screened) {
            match sc {
                Some(record) => push(st, p, None, record),
                None => to_run.push((p, d)),
            }
        }
        if !to_run.is_empty() {
            let designs: Vec<P::Design> = to_run.iter().map(|(_, d)| d.clone()).collect();
            let done = self.evaluator.evaluate_stage(stage, &designs)?;
            st.evaluated += done.len();
            for ((p, _), record) in to_run.into_iter().zip(done) {
                push(st, p, Some(iteration), record);
            }
        }
        Ok(new)
    }

    /// Greedy maximin choice of `count` seeded random valid points away from everything seen.
    fn fill_encoded(
        encoding: &dyn Encoding<P::Design>,
        st: &EncodedState<P::Design>,
        extra: &[Point],
        count: usize,
        rng: &mut SplitMix64,
    ) -> Vec<Point> {
        let mut pool: Vec<Point> = Vec::new();
        let mut in_pool: HashSet<Point> = HashSet::new();
        for _ in 0..count.max(1) * ENCODED_INITIAL_POOL {
            if let Some(p) = encoding.sample(rng)
                && !st.seen.contains_key(&p)
                && !extra.contains(&p)
                && in_pool.insert(p.clone())
            {
                pool.push(p);
            }
        }
        let mut features: Vec<Vec<f64>> = st.features.clone();
        features.extend(extra.iter().map(|p| encoding.features(p)));
        let chosen: Vec<usize> = (0..features.len()).collect();
        let base = features.len();
        features.extend(pool.iter().map(|p| encoding.features(p)));
        let open: Vec<usize> = (base..features.len()).collect();
        maximin(&features, &open, &chosen, count, rng)
            .into_iter()
            .map(|i| pool[i - base].clone())
            .collect()
    }

    /// Fits (every `full_refit_every` iterations, or the first time) or extends the model of
    /// `slot` on the feasible features `xf` with targets `y`.
    #[allow(clippy::too_many_arguments)]
    fn kept_model<'m>(
        models: &'m mut Vec<Option<KeptModel>>,
        slot: usize,
        xf: &[Vec<f64>],
        y: &[f64],
        settings: &SurrogateSettings,
        iteration: usize,
    ) -> Option<&'m GpFactor> {
        if models.len() <= slot {
            models.resize_with(slot + 1, || None);
        }
        let refit = models[slot].is_none() || iteration.is_multiple_of(settings.full_refit_every);
        if refit {
            let warm = models[slot]
                .as_ref()
                .map(|m| m.factor.hyperparameters().clone());
            let mut rng = SplitMix64::derive(
                settings.seed,
                0x6770_0000 + (iteration as u64) * 64 + slot as u64,
            );
            let gp = Gp::fit(xf, y, &settings.gp, &mut rng, warm.as_ref()).ok()?;
            let factor = GpFactor::new(
                settings.gp.kernel,
                gp.hyperparameters(),
                settings.gp.nugget,
                xf,
            )
            .ok()?;
            models[slot] = Some(KeptModel {
                factor,
                included: xf.len(),
            });
        } else if let Some(m) = models[slot].as_mut() {
            for x in &xf[m.included..] {
                if m.factor.push(x).is_err() {
                    models[slot] = None;
                    return None;
                }
            }
            m.included = xf.len();
        }
        models[slot].as_ref().map(|m| &m.factor)
    }

    /// The surrogate search over the problem's encoding (see [`crate::surrogate::encoding`]):
    /// the same budget, batches, acquisitions and stopping rule as over a candidate list, but
    /// each pick is the maximiser's best point of the encoding, and screening is applied to
    /// the picks only (a screened pick costs no budget and teaches the success model).
    fn run_encoded(
        mut self,
        encoding: &dyn Encoding<P::Design>,
        settings: &SurrogateSettings,
        k: usize,
    ) -> Result<SearchOutcome<P::Design>, SearchError> {
        settings.validate().map_err(SearchError::Settings)?;
        let mut st = EncodedState {
            records: Vec::new(),
            points: Vec::new(),
            features: Vec::new(),
            seen: HashMap::new(),
            evaluated: 0,
        };
        let maximiser = Maximiser::default();
        let count = settings.initial.min(settings.budget);
        let mut initial: Vec<Point> = Vec::new();
        for p in encoding.seeds() {
            if initial.len() < count && encoding.is_valid(&p) && !initial.contains(&p) {
                initial.push(p);
            }
        }
        let mut rng = SplitMix64::derive(settings.seed, 0x656e_6369);
        let fill = Self::fill_encoded(encoding, &st, &initial, count - initial.len(), &mut rng);
        initial.extend(fill);
        let mut iteration = 0usize;
        let mut last_acquisition: Option<f64> = None;
        let mut models: Vec<Option<KeptModel>> = Vec::new();
        let mut screened_streak = 0usize;
        let mut batch = initial;
        let mut stage = "initial".to_owned();
        let termination = loop {
            if batch.is_empty() {
                break Termination::StrategyDone;
            }
            let before = st.evaluated;
            let new = self.evaluate_points(encoding, &mut st, batch, iteration, &stage)?;
            screened_streak = if st.evaluated == before {
                screened_streak + 1
            } else {
                0
            };
            let info = IterationInfo {
                iteration,
                batch: new,
                evaluated: st.evaluated,
                feasible: st
                    .records
                    .iter()
                    .filter(|r| r.record.outcome.is_feasible())
                    .count(),
                best_acquisition: last_acquisition,
            };
            for o in &mut self.observers {
                o.observe_iteration(&info);
            }
            if st.evaluated >= settings.budget {
                break Termination::BudgetReached {
                    budget: settings.budget,
                };
            }
            if screened_streak >= ENCODED_SCREENED_STREAK {
                break Termination::StrategyDone;
            }
            iteration += 1;
            stage = format!("iteration {iteration}");
            let b = settings.batch.min(settings.budget - st.evaluated);
            let step = self.encoded_step(
                encoding,
                &st,
                &mut models,
                settings,
                &maximiser,
                iteration,
                b,
                k,
            );
            match step {
                Some((Step::Evaluate(_), picks, best)) => {
                    last_acquisition = best;
                    batch = picks;
                }
                Some((Step::Stop(t), _, best)) => {
                    last_acquisition = best;
                    let _ = last_acquisition;
                    break t;
                }
                None => {
                    last_acquisition = None;
                    let mut rng = SplitMix64::derive(settings.seed, 0x6669_6c6c + iteration as u64);
                    batch = Self::fill_encoded(encoding, &st, &[], b, &mut rng);
                }
            }
        };
        let n = st.records.len();
        Ok(self.finish(st.records, n, termination, iteration))
    }

    /// One batch of the encoded search: `Some((step, picks, best acquisition))`, or `None`
    /// when there is no usable model yet (fewer than two feasible designs, a failed fit).
    #[allow(clippy::too_many_arguments)]
    fn encoded_step(
        &self,
        encoding: &dyn Encoding<P::Design>,
        st: &EncodedState<P::Design>,
        models: &mut Vec<Option<KeptModel>>,
        settings: &SurrogateSettings,
        maximiser: &Maximiser,
        iteration: usize,
        b: usize,
        k: usize,
    ) -> Option<(Step, Vec<Point>, Option<f64>)> {
        let mut fidx = Vec::new();
        let mut yf: Vec<Vec<f64>> = Vec::new();
        for (i, r) in st.records.iter().enumerate() {
            if r.record.outcome.is_feasible()
                && let Some(obj) = &r.record.outcome.objectives
            {
                fidx.push(i);
                yf.push(obj.clone());
            }
        }
        if fidx.len() < 2 {
            return None;
        }
        let xf: Vec<Vec<f64>> = fidx.iter().map(|&i| st.features[i].clone()).collect();
        let success = SuccessModel::new(
            st.features.clone(),
            st.records
                .iter()
                .map(|r| r.record.outcome.is_feasible())
                .collect(),
            settings.success_length_scale,
        );
        let mut prng = SplitMix64::derive(settings.seed, 0x706f_6f6c + iteration as u64);
        let pool: Vec<Point> = (0..ENCODED_POOL)
            .filter_map(|_| encoding.sample(&mut prng))
            .collect();
        let use_ehvi = settings.acquisition == Acquisition::Ehvi && k == 2;
        let pool_threads = self.evaluator.pool().clone();
        // Kernel rows and success probability per point, shared by the batch's slots.
        type Memo = HashMap<Point, (Vec<KernelRow>, f64)>;
        let fill_memo = |memo: &mut Memo, factors: &[&GpFactor], pts: &[Point]| {
            let missing: Vec<&Point> = pts.iter().filter(|p| !memo.contains_key(*p)).collect();
            let rows: Vec<(Vec<KernelRow>, f64)> = pool_threads.install(|| {
                missing
                    .par_iter()
                    .map(|p| {
                        let f = encoding.features(p);
                        (
                            factors.iter().map(|fa| fa.row(&f)).collect(),
                            success.probability(&f),
                        )
                    })
                    .collect()
            });
            for (p, r) in missing.into_iter().zip(rows) {
                memo.insert(p.clone(), r);
            }
        };
        let mut memo: Memo = HashMap::new();
        let mut taken: Vec<Point> = Vec::new();
        let mut picks: Vec<Point> = Vec::new();
        if use_ehvi {
            let mut factors = Vec::with_capacity(2);
            let mut targets = Vec::with_capacity(2);
            for j in 0..2 {
                let y: Vec<f64> = yf.iter().map(|v| v[j]).collect();
                let f = Self::kept_model(models, j, &xf, &y, settings, iteration)?.clone();
                targets.push(f.targets(&y).ok()?);
                factors.push(f);
            }
            let fr: Vec<&GpFactor> = factors.iter().collect();
            let reference = match &self.reference {
                Some(r) => r.clone(),
                None => ReferencePoint::from_points(&yf, ReferencePoint::DEFAULT_MARGIN).ok()?,
            };
            let r = [reference.values()[0], reference.values()[1]];
            let front_idx = pareto_front(&yf);
            let mut front: Vec<[f64; 2]> =
                front_idx.iter().map(|&i| [yf[i][0], yf[i][1]]).collect();
            let hv_now = hypervolume(
                &front.iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
                &reference,
            )
            .unwrap_or(0.0);
            let threshold = settings.min_acquisition_rel * hv_now.max(f64::MIN_POSITIVE);
            let mut incumbents: Vec<Point> = front_idx
                .iter()
                .map(|&i| st.points[fidx[i]].clone())
                .collect();
            let mut first_value = None;
            for slot in 0..b {
                let excluded = |p: &[u16]| st.seen.contains_key(p) || taken.iter().any(|t| t == p);
                let front_now = front.clone();
                let mut score = |pts: &[Point]| -> Vec<f64> {
                    fill_memo(&mut memo, &fr, pts);
                    pts.iter()
                        .map(|p| {
                            let (rows, p_ok) = &memo[p];
                            let pr = [
                                fr[0].predict(&targets[0], &rows[0]),
                                fr[1].predict(&targets[1], &rows[1]),
                            ];
                            ehvi_2d(&front_now, r, pr) * p_ok
                        })
                        .collect()
                };
                let Some((value, point)) =
                    maximiser.maximise(encoding, &pool, &incumbents, &excluded, &mut score)
                else {
                    break;
                };
                if slot == 0 {
                    first_value = Some(value);
                }
                if value < threshold || value <= 0.0 {
                    if slot == 0 {
                        return Some((
                            Step::Stop(Termination::NoPromisingCandidate {
                                best_acquisition: value,
                                threshold,
                            }),
                            Vec::new(),
                            first_value,
                        ));
                    }
                    break;
                }
                let (rows, _) = &memo[&point];
                front.push([
                    fr[0].predict(&targets[0], &rows[0]).mean,
                    fr[1].predict(&targets[1], &rows[1]).mean,
                ]);
                taken.push(point.clone());
                incumbents.push(point.clone());
                picks.push(point);
            }
            return Some((Step::Evaluate(Vec::new()), picks, first_value));
        }
        // ParEGO: one factor (hyperparameters fitted on the first slot's scalarisation at a
        // refit), one set of targets per slot.
        let normalised = normalise_objectives(&yf, k);
        let mut overall: Option<(f64, f64)> = None;
        let mut factor: Option<GpFactor> = None;
        for slot in 0..b {
            let mut rng = SplitMix64::derive(
                settings.seed,
                0x7061_0000 + (iteration as u64) * 1024 + slot as u64,
            );
            let weights = simplex_weights(k, &mut rng);
            let t: Vec<f64> = normalised
                .iter()
                .map(|v| augmented_tchebycheff(v, &weights, 0.05))
                .collect();
            if factor.is_none() {
                factor = Some(Self::kept_model(models, 0, &xf, &t, settings, iteration)?.clone());
            }
            let f = factor.as_ref()?;
            let Ok(targets) = f.targets(&t) else { continue };
            let best_t = t.iter().copied().fold(f64::INFINITY, f64::min);
            let range = t.iter().copied().fold(f64::NEG_INFINITY, f64::max) - best_t;
            let threshold = settings.min_acquisition_rel * if range > 0.0 { range } else { 1.0 };
            // Incumbents: the three best simulated designs under this scalarisation.
            let mut order: Vec<usize> = (0..t.len()).collect();
            order.sort_by(|&a, &b| t[a].total_cmp(&t[b]).then(a.cmp(&b)));
            let incumbents: Vec<Point> = order
                .iter()
                .take(3)
                .map(|&i| st.points[fidx[i]].clone())
                .collect();
            let excluded = |p: &[u16]| st.seen.contains_key(p) || taken.iter().any(|q| q == p);
            let fr = [f];
            let mut score = |pts: &[Point]| -> Vec<f64> {
                fill_memo(&mut memo, &fr, pts);
                pts.iter()
                    .map(|p| {
                        let (rows, p_ok) = &memo[p];
                        expected_improvement(best_t, f.predict(&targets, &rows[0])) * p_ok
                    })
                    .collect()
            };
            let Some((value, point)) =
                maximiser.maximise(encoding, &pool, &incumbents, &excluded, &mut score)
            else {
                break;
            };
            if overall.is_none_or(|(v, _)| value > v) {
                overall = Some((value, threshold));
            }
            if value >= threshold && value > 0.0 {
                taken.push(point.clone());
                picks.push(point);
            }
        }
        let best = overall.map(|o| o.0);
        if picks.is_empty() {
            let (best_acquisition, threshold) = overall?;
            return Some((
                Step::Stop(Termination::NoPromisingCandidate {
                    best_acquisition,
                    threshold,
                }),
                Vec::new(),
                best,
            ));
        }
        Some((Step::Evaluate(Vec::new()), picks, best))
    }
}

/// The first `k` objectives of every point scaled to [0, 1] over the points (0 where an
/// objective does not vary): ParEGO's normalisation before scalarising.
fn normalise_objectives(yf: &[Vec<f64>], k: usize) -> Vec<Vec<f64>> {
    let lo: Vec<f64> = (0..k)
        .map(|j| yf.iter().map(|v| v[j]).fold(f64::INFINITY, f64::min))
        .collect();
    let hi: Vec<f64> = (0..k)
        .map(|j| yf.iter().map(|v| v[j]).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    yf.iter()
        .map(|v| {
            (0..k)
                .map(|j| {
                    if hi[j] > lo[j] {
                        (v[j] - lo[j]) / (hi[j] - lo[j])
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::Cache;
    use crate::cache::tests::temp_dir;
    use crate::testutil::{Toy, ToyDesign, grid};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    fn truth_front(toy: &Toy, designs: &[ToyDesign]) -> Vec<usize> {
        // Independent brute force: feasible designs not dominated by any feasible design.
        let ev = Evaluator::new(toy, None, 2).unwrap();
        let recs = ev.evaluate(designs).unwrap();
        let feasible: Vec<usize> = (0..designs.len())
            .filter(|&i| recs[i].outcome.is_feasible())
            .collect();
        feasible
            .iter()
            .copied()
            .filter(|&i| {
                let oi = recs[i].outcome.objectives.as_ref().unwrap();
                !feasible.iter().any(|&j| {
                    crate::pareto::dominates(recs[j].outcome.objectives.as_ref().unwrap(), oi)
                })
            })
            .collect()
    }

    fn front_points<D>(o: &SearchOutcome<D>) -> Vec<Vec<f64>> {
        o.front_records()
            .map(|r| r.record.outcome.objectives.clone().unwrap())
            .collect()
    }

    #[test]
    fn exhaustive_finds_the_true_front() {
        let toy = Toy::new(25);
        let designs = grid(25);
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let out = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&designs)
            .unwrap();
        assert_eq!(out.termination, Termination::Exhausted);
        let front: Vec<usize> = out.front_records().map(|r| r.candidate).collect();
        assert_eq!(front, truth_front(&toy, &designs));
        let c = out.counts;
        assert_eq!(c.candidates, 625);
        assert_eq!(c.simulated + c.screened_by_constraints, 625);
        assert_eq!(c.screened_by_surrogate, 0);
        assert!(
            c.failed > 0 && c.infeasible > 0 && c.screened_by_constraints > 0,
            "{c:?}"
        );
        assert!(out.front_records().all(|r| r.record.is_simulated()));
        assert!(out.hypervolume.as_ref().unwrap().value > 0.0);
        assert!(!out.hypervolume.as_ref().unwrap().declared);
        // Records are in candidate order.
        assert!(
            out.records
                .windows(2)
                .all(|w| w[0].candidate < w[1].candidate)
        );
    }

    fn surrogate(acquisition: Acquisition, budget: usize) -> Strategy {
        Strategy::Surrogate(SurrogateSettings {
            budget,
            initial: 20,
            batch: 5,
            seed: 1,
            acquisition,
            ..SurrogateSettings::default()
        })
    }

    fn run_ratio(
        acquisition: Acquisition,
        n: u32,
        budget: usize,
    ) -> (f64, SearchOutcome<ToyDesign>) {
        let toy = Toy::new(n);
        let designs = grid(n);
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let full = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&designs)
            .unwrap();
        let reference = full.hypervolume.as_ref().unwrap().reference_point.clone();
        let hv_full = full.hypervolume.unwrap().value;
        let ev = Evaluator::new(&toy, None, 2).unwrap();
        let out = Executor::new(&ev, &surrogate(acquisition, budget))
            .unwrap()
            .with_reference(reference.clone())
            .run(&designs)
            .unwrap();
        let hv = hypervolume(&front_points(&out), &reference).unwrap();
        (hv / hv_full, out)
    }

    #[test]
    fn surrogate_ehvi_reaches_99_percent_of_exhaustive_hypervolume() {
        let (ratio, out) = run_ratio(Acquisition::Ehvi, 60, 150);
        let evaluated = out.counts.simulated + out.counts.from_cache;
        eprintln!(
            "EHVI: ratio {ratio:.5} with {evaluated} of 3600 evaluations, {:?}, {:?}",
            out.termination, out.counts
        );
        assert!(ratio >= 0.99, "ratio {ratio}");
        assert!(evaluated <= 150);
        assert!(out.counts.screened_by_surrogate > 3000);
        assert!(out.front_records().all(|r| r.record.is_simulated()));
    }

    #[test]
    fn surrogate_parego_reaches_99_percent_of_exhaustive_hypervolume() {
        let (ratio, out) = run_ratio(Acquisition::Parego, 60, 150);
        let evaluated = out.counts.simulated + out.counts.from_cache;
        eprintln!(
            "ParEGO: ratio {ratio:.5} with {evaluated} of 3600 evaluations, {:?}, {:?}",
            out.termination, out.counts
        );
        assert!(ratio >= 0.99, "ratio {ratio}");
    }

    /// Budget sweep on the 3600-point toy (measurement, not a check):
    /// `cargo test --release -p optimizer budget_sweep -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn budget_sweep() {
        for acquisition in [Acquisition::Ehvi, Acquisition::Parego] {
            for budget in [40, 60, 80, 100, 150] {
                let (ratio, out) = run_ratio(acquisition, 60, budget);
                eprintln!(
                    "{acquisition:?} budget {budget}: hypervolume ratio {ratio:.5}, failed {}, infeasible {}, {:?}",
                    out.counts.failed, out.counts.infeasible, out.termination
                );
            }
        }
    }

    #[test]
    fn surrogate_identical_for_any_jobs() {
        let toy = Toy::new(30);
        let designs = grid(30);
        let strategy = surrogate(Acquisition::Ehvi, 50);
        let run = |jobs| {
            let ev = Evaluator::new(&toy, None, jobs).unwrap();
            Executor::new(&ev, &strategy)
                .unwrap()
                .run(&designs)
                .unwrap()
        };
        let a = run(1);
        let b = run(2);
        assert_eq!(a, b);
        assert!(
            matches!(a.termination, Termination::BudgetReached { budget: 50 }),
            "{:?}",
            a.termination
        );
        assert_eq!(a.counts.simulated, 50);
    }

    #[test]
    fn interrupted_search_resumes_from_cache_with_identical_result() {
        let dir = temp_dir("search-int");
        let designs = grid(30);
        let strategy = surrogate(Acquisition::Ehvi, 60);
        let reference = {
            let toy = Toy::new(30);
            let ev = Evaluator::new(&toy, None, 2).unwrap();
            Executor::new(&ev, &strategy)
                .unwrap()
                .run(&designs)
                .unwrap()
        };

        let flag = Arc::new(AtomicBool::new(false));
        let toy = Toy::new(30).interrupt_after(33, flag.clone());
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2)
            .unwrap()
            .with_interrupt(flag.clone());
        let err = Executor::new(&ev, &strategy)
            .unwrap()
            .run(&designs)
            .unwrap_err();
        assert!(matches!(err, SearchError::Interrupted(_)), "{err}");
        let before = ev.counts().simulated as usize;

        flag.store(false, Ordering::SeqCst);
        let toy = Toy::new(30);
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let resumed = Executor::new(&ev, &strategy)
            .unwrap()
            .run(&designs)
            .unwrap();
        assert_eq!(resumed.counts.from_cache, before);
        assert_eq!(resumed.counts.simulated + before, 60);
        // Same designs, same outcomes, same front as the uninterrupted run.
        let strip = |o: &SearchOutcome<ToyDesign>| {
            o.records
                .iter()
                .map(|r| (r.candidate, r.iteration, r.record.outcome.clone()))
                .collect::<Vec<_>>()
        };
        assert_eq!(strip(&resumed), strip(&reference));
        assert_eq!(resumed.front, reference.front);
        assert_eq!(resumed.hypervolume, reference.hypervolume);
    }

    #[test]
    fn stops_when_no_candidate_is_promising() {
        let toy = Toy::new(30);
        let designs = grid(30);
        for acquisition in [Acquisition::Ehvi, Acquisition::Parego] {
            let strategy = Strategy::Surrogate(SurrogateSettings {
                budget: 900,
                initial: 20,
                batch: 5,
                seed: 2,
                acquisition,
                min_acquisition_rel: 1e-2,
                ..SurrogateSettings::default()
            });
            let ev = Evaluator::new(&toy, None, 2).unwrap();
            let out = Executor::new(&ev, &strategy)
                .unwrap()
                .run(&designs)
                .unwrap();
            match out.termination {
                Termination::NoPromisingCandidate {
                    best_acquisition,
                    threshold,
                } => assert!(best_acquisition < threshold),
                other => panic!("{acquisition:?}: {other:?}"),
            }
            assert!(out.counts.screened_by_surrogate > 0);
            assert_eq!(
                out.counts.simulated
                    + out.counts.screened_by_constraints
                    + out.counts.screened_by_surrogate,
                900
            );
        }
    }

    #[test]
    fn cache_hit_on_rerun() {
        let dir = temp_dir("search-cache");
        let designs = grid(20);
        let toy = Toy::new(20);
        let first = {
            let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
            Executor::new(&ev, &Strategy::Exhaustive)
                .unwrap()
                .run(&designs)
                .unwrap()
        };
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let second = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&designs)
            .unwrap();
        assert_eq!(second.counts.simulated, 0);
        assert_eq!(second.counts.from_cache, first.counts.simulated);
        assert_eq!(second.front, first.front);
    }

    #[test]
    fn observers_and_edge_cases() {
        #[derive(Default)]
        struct Log(Vec<usize>, Option<Termination>);
        struct Obs<'a>(&'a std::cell::RefCell<Log>);
        impl SearchObserver for Obs<'_> {
            fn observe_iteration(&mut self, info: &IterationInfo) {
                self.0.borrow_mut().0.push(info.batch.len());
            }
            fn observe_termination(&mut self, t: &Termination, _c: &SearchCounts) {
                self.0.borrow_mut().1 = Some(t.clone());
            }
        }
        let log = std::cell::RefCell::new(Log::default());
        let toy = Toy::new(20);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let out = Executor::new(&ev, &surrogate(Acquisition::Ehvi, 32))
            .unwrap()
            .add_observer(Box::new(Obs(&log)))
            .run(&grid(20))
            .unwrap();
        let l = log.borrow();
        assert_eq!(l.0.iter().sum::<usize>(), 32);
        assert_eq!(l.0[0], 20);
        assert_eq!(l.1.as_ref(), Some(&out.termination));
        drop(l);

        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let empty = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&[])
            .unwrap();
        assert_eq!(empty.termination, Termination::NoCandidates);
        assert!(empty.hypervolume.is_none());
        // Only screened designs (the far corner).
        let corner = vec![ToyDesign {
            i: 19,
            j: 19,
            hostile: 0,
        }];
        let screened = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&corner)
            .unwrap();
        assert_eq!(screened.termination, Termination::AllScreened);
        assert!(screened.front.is_empty());
        // Invalid settings are listed.
        let bad = Strategy::Surrogate(SurrogateSettings {
            budget: 0,
            batch: 0,
            ..SurrogateSettings::default()
        });
        match Executor::new(&ev, &bad) {
            Err(SearchError::Settings(p)) => assert_eq!(p.len(), 2),
            _ => panic!("expected settings error"),
        }
        // A reference point of the wrong size.
        let r = ReferencePoint::new(vec![1.0]).unwrap();
        assert!(
            Executor::new(&ev, &Strategy::Exhaustive)
                .unwrap()
                .with_reference(r)
                .run(&corner)
                .is_err()
        );
    }

    #[test]
    fn strategy_deserialises() {
        let s: Strategy = toml::from_str(
            "kind = \"surrogate\"\nbudget = 40\nseed = 3\nacquisition = \"parego\"\n",
        )
        .unwrap();
        match &s {
            Strategy::Surrogate(settings) => {
                assert_eq!(settings.budget, 40);
                assert_eq!(settings.acquisition, Acquisition::Parego);
                assert_eq!(settings.batch, SurrogateSettings::default().batch);
            }
            other => panic!("{other:?}"),
        }
        assert!(toml::from_str::<Strategy>("kind = \"surrogate\"\nbudgett = 40\n").is_err());
        assert_eq!(
            toml::from_str::<Strategy>("kind = \"exhaustive\"\n").unwrap(),
            Strategy::Exhaustive
        );
        s.validate().unwrap();
    }
}
