//! Search strategies and the executor that owns the search loop.
//!
//! The design follows argmin's: one [`Executor`] runs the loop, a strategy is a small trait
//! ([`SearchStrategy`]) with defaulted hooks, the reason for stopping is data
//! ([`Termination`]), and observers ([`SearchObserver`]) see every iteration. The candidates
//! are a FINITE list given by the caller, which a strategy may extend with designs it proposes
//! as points of the problem's encoding ([`Step::Propose`]); the executor
//!
//! 1. computes every listed candidate's features and screens every listed candidate (no
//!    simulation), unless the strategy does not use the list
//!    ([`SearchStrategy::uses_candidates`]);
//! 2. asks the strategy for an initial batch, evaluates it through the [`Evaluator`];
//!    proposed points are decoded, screened and evaluated in the same loop;
//! 3. asks the strategy for the next batch until it stops, the listed candidates run out or
//!    the evaluation is interrupted ([`Termination::Interrupted`], the results so far kept);
//! 4. ranks everything evaluated: the front holds only feasible designs that were simulated
//!    (now or in an earlier run, via the cache). Surrogate predictions are never results.
//!
//! Strategies ([`Strategy`], the study's declaration):
//!
//! * `exhaustive`: every unscreened candidate in one batch (refused for a problem whose
//!   encoding says the space cannot be enumerated);
//! * `surrogate` ([`SurrogateSettings`]): a seeded maximin space-filling start of `initial`
//!   designs, then batches of `batch` chosen by the acquisition ([`Acquisition`]) on GPs
//!   fitted to the simulated feasible designs, until `budget` designs have been evaluated, or
//!   no design's acquisition reaches the threshold (`min_acquisition_rel` × current
//!   hypervolume for EHVI, × the range of the scalarised values for ParEGO), or every
//!   candidate has been evaluated. The budget counts designs whose outcome was obtained
//!   (simulated now or read from the cache), so a re-run after an interruption retraces the
//!   same path and ends with the same result. While fewer than two feasible designs are known,
//!   batches are chosen space-filling instead. Its [`Proposal`] says where the picks come
//!   from: the unscreened candidates of the list ([`SurrogateStrategy`]), or the problem's
//!   encoding, searched by a maximiser over its neighbourhoods ([`EncodedSurrogateStrategy`],
//!   for spaces too large to list; the list is not used). Both value and stop their picks with
//!   the same batch-selection code (`batch`).
//!
//! Batch selection depends only on outcomes, never on timing, so results do not depend on the
//! number of worker threads.
//!
//! Files: the public types and traits are here; [`strategies`] holds the strategies (the
//! encoded one in `strategies/encoded.rs`) and the maximin sampler, `batch` what the two
//! surrogate proposals share, [`executor`] the loop.

mod batch;
mod executor;
mod strategies;

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::evaluator::{Interrupted, Record};
use crate::pareto::ReferencePoint;
use crate::problem::Outcome;
pub use crate::settings::SettingProblem;
use crate::settings::joined;
use crate::surrogate::{Acquisition, GpSettings, Point};

pub use executor::Executor;
pub use strategies::{EncodedSurrogateStrategy, ExhaustiveStrategy, SurrogateStrategy, maximin};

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
    pub fn validate(&self) -> Result<(), Vec<SettingProblem>> {
        match self {
            Strategy::Exhaustive => Ok(()),
            Strategy::Surrogate(s) => s.validate(),
        }
    }
}

/// How the surrogate search proposes designs ([`SurrogateSettings::proposal`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Proposal {
    /// Scores the caller's candidate list ([`SurrogateStrategy`]).
    #[default]
    List,
    /// Maximises the acquisition over the problem's encoding
    /// ([`Problem::encoding`](crate::problem::Problem::encoding)), never listing the space
    /// ([`EncodedSurrogateStrategy`]); the caller's candidate list is not used.
    Encoding,
}

impl Proposal {
    /// Every proposal, in the order the messages name them.
    pub const ALL: [Proposal; 2] = [Proposal::List, Proposal::Encoding];

    /// Its name (as serialised).
    pub fn tag(self) -> &'static str {
        match self {
            Proposal::List => "list",
            Proposal::Encoding => "encoding",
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
    /// How designs are proposed: scoring the candidate list, or maximising over the
    /// problem's encoding. Default [`Proposal::List`].
    pub proposal: Proposal,
    /// Stop when the best acquisition falls below this fraction of the current hypervolume
    /// (EHVI) or of the scalarised range (ParEGO). Default 1e-6.
    pub min_acquisition_rel: f64,
    /// Length-scale of the success model, in feature units. Default 0.1.
    pub success_length_scale: f64,
    /// Full hyperparameter refit (all starts) every this many iterations; in between, one warm
    /// start. Default 5.
    pub full_refit_every: usize,
    /// Slots of each EHVI batch of the encoded search (two objectives) given to the ends of
    /// the front, one per objective, taken after the others (a batch keeps at least one slot
    /// for the global model). Each picks, among the designs within two moves of the front's
    /// best design in its objective, the best expected hypervolume improvement under GPs fitted
    /// on the `end_neighbours` simulated designs nearest to that design (features). ParEGO and
    /// the list proposal do not use them. Default 0 (off); a study sets it with
    /// `[search] end_slots`. studies/asymmetric.toml sets 2: there, with the clutch encoding's
    /// features for a ring without sector symmetry, EHVI reached 99 % of the checked reference
    /// in fewer simulations with them than without (docs/search-benchmarks.md). Off, the
    /// search is unchanged on the studies it was not measured on.
    pub end_slots: usize,
    /// Simulated feasible designs, nearest in feature space, that each end's GPs are fitted
    /// on. Default 60.
    pub end_neighbours: usize,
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
            proposal: Proposal::List,
            min_acquisition_rel: 1e-6,
            success_length_scale: 0.1,
            full_refit_every: 5,
            end_slots: 0,
            end_neighbours: 60,
            gp: GpSettings::default(),
        }
    }
}

impl SurrogateSettings {
    /// Lists every invalid setting, each with its key.
    pub fn validate(&self) -> Result<(), Vec<SettingProblem>> {
        let mut p = Vec::new();
        if self.budget == 0 {
            p.push(SettingProblem::new("budget", "budget must be at least 1"));
        }
        if self.initial == 0 {
            p.push(SettingProblem::new("initial", "initial must be at least 1"));
        }
        if self.batch == 0 {
            p.push(SettingProblem::new("batch", "batch must be at least 1"));
        }
        if self.full_refit_every == 0 {
            p.push(SettingProblem::new(
                "full_refit_every",
                "full_refit_every must be at least 1",
            ));
        }
        if !(self.min_acquisition_rel.is_finite() && self.min_acquisition_rel >= 0.0) {
            p.push(SettingProblem::new(
                "min_acquisition_rel",
                format!(
                    "min_acquisition_rel must be finite and >= 0, got {}",
                    self.min_acquisition_rel
                ),
            ));
        }
        if !(self.success_length_scale.is_finite() && self.success_length_scale > 0.0) {
            p.push(SettingProblem::new(
                "success_length_scale",
                format!(
                    "success_length_scale must be finite and > 0, got {}",
                    self.success_length_scale
                ),
            ));
        }
        if self.end_slots > 2 {
            p.push(SettingProblem::new(
                "end_slots",
                format!(
                    "end_slots must be at most 2 (one per objective), got {}",
                    self.end_slots
                ),
            ));
        }
        if self.end_slots > 0 && self.end_neighbours < 2 {
            p.push(SettingProblem::new(
                "end_neighbours",
                format!(
                    "end_neighbours must be at least 2 when end_slots is set, got {}",
                    self.end_neighbours
                ),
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
    /// The evaluation was interrupted (the evaluator's flag): the outcome holds every design
    /// screened or evaluated before the interrupted batch, and everything completed is cached,
    /// so a re-run retraces the same path. [`Executor::run`] turns this into
    /// [`SearchError::Interrupted`]; [`Executor::search`] returns it.
    Interrupted {
        /// Distinct designs of the interrupted batch with an outcome when it stopped.
        completed: usize,
        /// Distinct designs in the interrupted batch.
        requested: usize,
    },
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
    #[error("invalid search settings: {}", joined(.0))]
    Settings(Vec<SettingProblem>),
    /// A candidate's features are unusable.
    #[error("candidate {candidate}: {message}")]
    Features {
        /// Candidate index.
        candidate: usize,
        /// What is wrong.
        message: String,
    },
}

/// What a strategy sees. Candidates are the caller's list (the first `listed`, when the
/// strategy [uses it](SearchStrategy::uses_candidates)) followed by the designs strategies
/// proposed ([`Step::Propose`]), each recorded once it is screened or evaluated.
#[derive(Debug)]
pub struct SearchState<'a> {
    /// Features of every candidate.
    pub features: &'a [Vec<f64>],
    /// Outcome of every candidate screened or evaluated so far.
    pub outcomes: &'a [Option<Outcome>],
    /// Whether each candidate was rejected by screening.
    pub screened: &'a [bool],
    /// The encoding's point of each proposed candidate (`None` for listed ones).
    pub points: &'a [Option<Point>],
    /// Candidates in the caller's list.
    pub listed: usize,
    /// The candidate of each proposed point.
    pub proposed: &'a HashMap<Point, usize>,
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
    /// Whether a point of the encoding was proposed (and recorded) already.
    pub fn knows(&self, point: &[u16]) -> bool {
        self.proposed.contains_key(point)
    }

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
    /// Evaluate these candidates next (indices among the open ones; the executor ignores
    /// the others).
    Evaluate(Vec<usize>),
    /// Evaluate these points of the problem's encoding
    /// ([`Problem::encoding`](crate::problem::Problem::encoding)), designs not in the
    /// candidate list: the executor decodes, screens and evaluates each point it has not
    /// recorded yet (screened ones cost no evaluation) and appends them to the candidates.
    Propose(Vec<Point>),
    /// Stop.
    Stop(Termination),
}

/// A search strategy. `Send`, so that the executor can run its [`next`](Self::next) on the
/// evaluator's thread pool.
pub trait SearchStrategy: Send {
    /// Name for logs.
    fn name(&self) -> &str;
    /// The first batch.
    fn initial(&mut self, state: &SearchState<'_>) -> Step;
    /// The next batch, or stop.
    fn next(&mut self, state: &SearchState<'_>) -> Step;
    /// Checked after each batch, before [`next`](Self::next); default: never stops.
    fn stop(&mut self, _state: &SearchState<'_>) -> Option<Termination> {
        None
    }
    /// Best acquisition value of the last [`next`](Self::next), for observers; default `None`.
    fn last_acquisition(&self) -> Option<f64> {
        None
    }
    /// Whether the strategy searches the caller's candidate list; default `true`. A strategy
    /// that only [proposes](Step::Propose) designs returns `false`: the executor then neither
    /// screens nor counts the list, and the search ends only when the strategy stops it.
    fn uses_candidates(&self) -> bool {
        true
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A surrogate strategy with the settings the strategy and executor tests share.
    pub(super) fn surrogate(acquisition: Acquisition, budget: usize) -> Strategy {
        Strategy::Surrogate(SurrogateSettings {
            budget,
            initial: 20,
            batch: 5,
            seed: 1,
            acquisition,
            ..SurrogateSettings::default()
        })
    }

    #[test]
    fn strategy_deserialises() {
        let s: Strategy = serde_json::from_str(
            r#"{ "kind": "surrogate", "budget": 40, "seed": 3, "acquisition": "parego" }"#,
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
        assert!(
            serde_json::from_str::<Strategy>(r#"{ "kind": "surrogate", "budgett": 40 }"#).is_err()
        );
        assert_eq!(
            serde_json::from_str::<Strategy>(r#"{ "kind": "exhaustive" }"#).unwrap(),
            Strategy::Exhaustive
        );
        s.validate().unwrap();
    }
}
