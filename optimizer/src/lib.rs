//! The sprag clutch design optimiser: study schema and validation ([`study`]) and the clutch
//! problem ([`clutch`]: setup, design space, designs, evaluation), built on the generic search
//! machinery of the `search` crate, which implements nothing clutch-specific. The output
//! schema (`summary.json` and the report's data) is `reports::schema`.

pub mod clutch;
pub mod study;

/// The generic machinery, re-exported under the module names it had when it lived in this crate,
/// so that `optimizer::search::Strategy`, `crate::evaluator::Evaluator` and the like keep working
/// for the clutch code and for downstream crates. See the `search` crate for what each holds.
pub use ::search::{
    cache, evaluator, pareto, problem, progress, rng, rule, sampling, search, surrogate,
};
