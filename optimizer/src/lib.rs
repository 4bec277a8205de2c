//! Design search for the sprag clutch optimiser: study schema and validation, design space,
//! evaluator with a persistent cache, surrogate screening, Pareto front and the declared
//! recommendation rule. The search machinery is free of clutch knowledge; the clutch problem
//! lives in [`clutch`] and implements [`problem::Problem`].
//!
//! Generic machinery, bottom up:
//!
//! * [`problem`]: the [`Problem`](problem::Problem) trait and the [`Outcome`](problem::Outcome)
//!   of an evaluation;
//! * [`cache`]: persistent, verified, atomically written outcome cache;
//! * [`evaluator`]: the only way designs are run (dedup, screening, cache, parallel simulation,
//!   interruption), with [`progress`] observers;
//! * [`pareto`]: constrained non-dominated sorting, crowding, hypervolume;
//! * [`rule`]: the declared rule that picks one recommended design from the front;
//! * [`surrogate`]: Gaussian-process models and multi-objective acquisitions;
//! * [`search`]: strategies (exhaustive, surrogate) and the executor that owns the loop;
//! * [`robustness`]: does the recommendation survive perturbed unknowns and weights?
//! * [`rng`]: the small seeded generator all of the above use.
//!
//! [`summary`] is the typed content of a run's `summary.json` (written by `reports`).

pub mod cache;
pub mod clutch;
pub mod evaluator;
pub mod pareto;
pub mod problem;
pub mod progress;
pub mod rng;
pub mod robustness;
pub mod rule;
pub mod sampling;
pub mod search;
pub mod study;
pub mod summary;
pub mod surrogate;

#[cfg(test)]
mod testutil;
