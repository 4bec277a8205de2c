//! The sprag clutch design optimiser: study schema and validation ([`study`]), the clutch
//! problem ([`clutch`]: setup, design space, designs, evaluation) and [`summary`], the typed
//! content of a run's `summary.json` (written by `reports`), built on the generic search
//! machinery of the `search` crate, which implements nothing clutch-specific.

pub mod clutch;
pub mod study;
pub mod summary;

/// The generic machinery, re-exported under the module names it had when it lived in this crate,
/// so that `optimizer::search::Strategy`, `crate::evaluator::Evaluator` and the like keep working
/// for the clutch code and for downstream crates. See the `search` crate for what each holds.
pub use ::search::{
    cache, evaluator, pareto, problem, progress, rng, rule, sampling, search, surrogate,
};
