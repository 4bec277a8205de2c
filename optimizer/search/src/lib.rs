//! Generic design search: a problem is anything that implements [`problem::Problem`]; this crate
//! evaluates designs with a persistent cache, screens them with surrogates, ranks them into a
//! Pareto front and picks one with a declared rule. It knows nothing of clutches, studies or
//! their file formats (no `toml` dependency): the clutch optimiser (`optimizer`) builds on it,
//! and the compiler keeps that knowledge out of here.
//!
//! Modules, bottom up:
//!
//! * [`problem`]: the [`Problem`](problem::Problem) trait and the [`Outcome`](problem::Outcome)
//!   of an evaluation;
//! * [`cache`]: persistent, verified, atomically written outcome cache;
//! * [`evaluator`]: the only way designs are run (dedup, screening, cache, parallel simulation,
//!   interruption), with [`progress`] observers;
//! * [`pareto`]: constrained non-dominated sorting, crowding, hypervolume;
//! * [`rule`]: the declared rule that picks one recommended design from the front;
//! * [`surrogate`]: Gaussian-process models and multi-objective acquisitions;
//! * [`search`]: strategies (exhaustive, surrogate over a list or an encoding) and the executor
//!   that owns the one loop;
//! * [`sampling`]: Latin-hypercube sampling;
//! * [`rng`]: the small seeded generator all of the above use;
//! * [`settings`]: an invalid setting with its key ([`settings::SettingProblem`]).

pub mod cache;
pub mod evaluator;
pub mod pareto;
pub mod problem;
pub mod progress;
pub mod rng;
pub mod rule;
pub mod sampling;
pub mod search;
pub mod settings;
pub mod surrogate;

#[cfg(test)]
mod testutil;
