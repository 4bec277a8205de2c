//! The contract between the generic search machinery and a concrete design problem.
//!
//! A [`Problem`] says what a design is, how to screen it cheaply, how to evaluate it (the
//! expensive, deterministic simulation) and what an evaluation produced: an [`Outcome`] with
//! objective values (all minimised), constraint margins, named metrics, a failure reason if the
//! run failed, and free-form detail for reports. Nothing in this module, nor in the cache,
//! evaluator, Pareto, rule, surrogate, search or robustness modules, knows about clutches.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A design problem that the search machinery can evaluate.
///
/// Implementations must be deterministic: the same design under the same
/// [`context_key`](Problem::context_key) always gives the same [`Outcome`], bit for bit. The
/// evaluator relies on this for caching and for results that do not depend on the number of
/// worker threads.
pub trait Problem: Sync {
    /// One point of the design space.
    type Design: Clone
        + Send
        + Sync
        + std::fmt::Debug
        + Serialize
        + serde::de::DeserializeOwned
        + PartialEq;

    /// Short name used in logs.
    fn name(&self) -> &str;

    /// Everything other than the design that an outcome depends on (model parameters, scenario,
    /// engine version), as canonical text; part of the cache key, so a changed model never
    /// reuses results.
    fn context_key(&self) -> String;

    /// Names of the minimised objectives, in order (e.g. `["peak_accel_rad_s2",
    /// "engagement_time_s"]`).
    fn objective_names(&self) -> Vec<String>;

    /// Numeric features of a design for the surrogate (fixed length, roughly in `[0, 1]`).
    fn features(&self, design: &Self::Design) -> Vec<f64>;

    /// Cheap checks that need no simulation; `Some(outcome)` marks the design infeasible without
    /// simulating. The returned outcome should carry the violated constraint(s).
    fn screen(&self, _design: &Self::Design) -> Option<Outcome> {
        None
    }

    /// Expensive deterministic evaluation (a simulation). Must not panic for any design in the
    /// space; a failed run is an [`Outcome`] with `failure: Some(reason)`. (The evaluator still
    /// catches a panic and records it as a failure, but that is a bug in the problem.)
    fn evaluate(&self, design: &Self::Design) -> Outcome;

    /// The space as a mixed-integer encoding, offered to the search; default `None`. A
    /// surrogate with [`Proposal::Encoding`](crate::search::Proposal) proposes designs by
    /// optimising its acquisition over it instead of scoring a candidate list (spaces too large
    /// to list), and the exhaustive strategy is refused when it says the space cannot be
    /// enumerated. See [`crate::surrogate::encoding`].
    fn encoding(&self) -> Option<&dyn crate::surrogate::Encoding<Self::Design>> {
        None
    }
}

/// A problem evaluated in full, with no screening: every design is simulated, those the
/// screen would reject included. For analyses that need the run of any design, feasible or
/// not (e.g. the manufacturing scatter of a recommended design, where a build that violates a
/// static check still has objectives to report), while still going through the
/// [`Evaluator`](crate::evaluator::Evaluator): cache, panic capture, interruption.
///
/// Its [`context_key`](Problem::context_key) differs from the wrapped problem's (suffix
/// `|unscreened`): the evaluator reads a cached result of the wrapped problem as "this design
/// passed the screen", which a full evaluation of a screened-out design must not claim.
#[derive(Debug)]
pub struct Unscreened<'a, P: Problem> {
    /// The wrapped problem.
    pub inner: &'a P,
    context: String,
}

impl<'a, P: Problem> Unscreened<'a, P> {
    /// Wraps `inner`.
    pub fn new(inner: &'a P) -> Self {
        Self {
            context: format!("{}|unscreened", inner.context_key()),
            inner,
        }
    }
}

impl<P: Problem> Problem for Unscreened<'_, P> {
    type Design = P::Design;

    fn name(&self) -> &str {
        self.inner.name()
    }

    fn context_key(&self) -> String {
        self.context.clone()
    }

    fn objective_names(&self) -> Vec<String> {
        self.inner.objective_names()
    }

    fn features(&self, design: &Self::Design) -> Vec<f64> {
        self.inner.features(design)
    }

    fn evaluate(&self, design: &Self::Design) -> Outcome {
        self.inner.evaluate(design)
    }
}

/// One constraint's verdict on a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstraintMargin {
    /// Constraint name (e.g. `"lift_margin"`).
    pub name: String,
    /// Relative margin: `>= 0` means satisfied, `-0.2` means violated by 20 % of the limit.
    pub margin: f64,
    /// Whether the constraint is satisfied (normally `margin >= 0`).
    pub ok: bool,
    /// The check's verdict in words (what was compared with what); empty when it gave none.
    #[serde(default)]
    pub reason: String,
}

impl ConstraintMargin {
    /// A margin whose `ok` flag is `margin >= 0`.
    pub fn new(name: impl Into<String>, margin: f64) -> Self {
        Self {
            name: name.into(),
            margin,
            ok: margin >= 0.0,
            reason: String::new(),
        }
    }

    /// The same margin with its reason in words (builder style).
    pub fn with_reason(mut self, reason: impl Into<String>) -> Self {
        self.reason = reason.into();
        self
    }
}

/// What kind of failure an evaluation ended in: what code branches on, apart from the message
/// a user reads.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FailureKind {
    /// The problem rejected the design's inputs before running: no run was made (e.g. the
    /// engine refuses a free play the sprag cannot take up).
    RejectedInputs,
    /// The run started and failed; `cause` is the problem's own name for why (e.g. the
    /// engine's `no_lock_up`).
    Run {
        /// The problem's name of the failure site.
        cause: String,
    },
    /// The run completed without a usable value for an objective or a constraint (missing,
    /// not finite, or the wrong number of them).
    NoValue,
    /// The screen or the simulation panicked (caught by the evaluator).
    Panicked,
    /// The design could not be set up or stored (its layout, its serialisation, an internal
    /// error).
    Invalid,
}

/// Why an evaluation produced no result: its kind and the message a user reads.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Failure {
    /// What code branches on.
    #[serde(flatten)]
    pub kind: FailureKind,
    /// What a user reads.
    pub message: String,
}

impl Failure {
    /// A failure of `kind` with its message.
    pub fn new(kind: FailureKind, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// The result of screening or evaluating one design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outcome {
    /// Objective values in the order of [`Problem::objective_names`]; `None` if not computed
    /// (screened out or failed).
    pub objectives: Option<Vec<f64>>,
    /// Constraint margins, in the problem's order.
    #[serde(default)]
    pub constraints: Vec<ConstraintMargin>,
    /// Why the evaluation failed, if it did (a failed run is data, not a crash).
    #[serde(default)]
    pub failure: Option<Failure>,
    /// Named scalar metrics (e.g. `"long_count"`) used by tie-breaks and reports.
    #[serde(default)]
    pub metrics: BTreeMap<String, f64>,
    /// Free-form detail for reports.
    #[serde(default)]
    pub detail: serde_json::Value,
}

impl Outcome {
    /// A completed evaluation with objectives and constraint margins.
    pub fn new(objectives: Vec<f64>, constraints: Vec<ConstraintMargin>) -> Self {
        Self {
            objectives: Some(objectives),
            constraints,
            failure: None,
            metrics: BTreeMap::new(),
            detail: serde_json::Value::Null,
        }
    }

    /// A design rejected without objectives (e.g. by screening), with the margins that rejected
    /// it.
    pub fn rejected(constraints: Vec<ConstraintMargin>) -> Self {
        Self {
            objectives: None,
            constraints,
            failure: None,
            metrics: BTreeMap::new(),
            detail: serde_json::Value::Null,
        }
    }

    /// A failed evaluation of `kind` with its message.
    pub fn failed(kind: FailureKind, message: impl Into<String>) -> Self {
        Self {
            objectives: None,
            constraints: Vec::new(),
            failure: Some(Failure::new(kind, message)),
            metrics: BTreeMap::new(),
            detail: serde_json::Value::Null,
        }
    }

    /// The failure's message, if the evaluation failed.
    pub fn failure_message(&self) -> Option<&str> {
        self.failure.as_ref().map(|f| f.message.as_str())
    }

    /// Adds a named metric (builder style).
    pub fn with_metric(mut self, name: impl Into<String>, value: f64) -> Self {
        self.metrics.insert(name.into(), value);
        self
    }

    /// Feasible iff no failure, objectives present and all constraints ok.
    pub fn is_feasible(&self) -> bool {
        self.failure.is_none() && self.objectives.is_some() && self.constraints.iter().all(|c| c.ok)
    }

    /// Whether the evaluation failed (as opposed to completing and violating a constraint).
    pub fn is_failed(&self) -> bool {
        self.failure.is_some()
    }

    /// The constraint with the smallest margin (the first one on ties); `None` without
    /// constraints.
    pub fn binding_constraint(&self) -> Option<&ConstraintMargin> {
        self.constraints.iter().reduce(|best, c| {
            if c.margin.total_cmp(&best.margin).is_lt() {
                c
            } else {
                best
            }
        })
    }

    /// Sum of the violations (`-margin` of each constraint that is not ok, at least a small
    /// positive amount per violated constraint); 0 for a design that satisfies every constraint.
    pub fn total_violation(&self) -> f64 {
        self.constraints
            .iter()
            .filter(|c| !c.ok)
            .map(|c| (-c.margin).max(f64::EPSILON))
            .sum()
    }

    /// Makes the outcome safe to store and compare: a non-finite objective or margin turns the
    /// outcome into a failure (naming the culprit), a wrong number of objectives too, and
    /// non-finite metrics are dropped. Returns the reason if the outcome was changed into a
    /// failure.
    pub fn sanitise(&mut self, n_objectives: usize) -> Option<String> {
        self.metrics.retain(|_, v| v.is_finite());
        if self.failure.is_some() {
            self.objectives = None;
            return None;
        }
        let mut reason = None;
        if let Some(obj) = &self.objectives {
            if obj.len() != n_objectives {
                reason = Some(format!(
                    "problem returned {} objective values, expected {n_objectives}",
                    obj.len()
                ));
            } else if let Some(i) = obj.iter().position(|v| !v.is_finite()) {
                reason = Some(format!("objective {i} is not finite ({})", obj[i]));
            }
        }
        if reason.is_none()
            && let Some(c) = self.constraints.iter().find(|c| !c.margin.is_finite())
        {
            reason = Some(format!("margin of constraint '{}' is not finite", c.name));
        }
        if let Some(r) = &reason {
            self.objectives = None;
            self.constraints.retain(|c| c.margin.is_finite());
            self.failure = Some(Failure::new(FailureKind::NoValue, r.clone()));
        }
        reason
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feasibility_rules() {
        let ok = Outcome::new(vec![1.0, 2.0], vec![ConstraintMargin::new("a", 0.1)]);
        assert!(ok.is_feasible());
        let violated = Outcome::new(vec![1.0, 2.0], vec![ConstraintMargin::new("a", -0.1)]);
        assert!(!violated.is_feasible());
        assert!(!violated.is_failed());
        assert!(!Outcome::failed(FailureKind::NoValue, "diverged").is_feasible());
        assert!(Outcome::failed(FailureKind::NoValue, "diverged").is_failed());
        assert!(!Outcome::rejected(vec![]).is_feasible());
    }

    #[test]
    fn binding_constraint_is_smallest_margin_first_on_ties() {
        let o = Outcome::new(
            vec![0.0],
            vec![
                ConstraintMargin::new("a", 0.5),
                ConstraintMargin::new("b", 0.1),
                ConstraintMargin::new("c", 0.1),
            ],
        );
        assert_eq!(o.binding_constraint().unwrap().name, "b");
        assert!(
            Outcome::new(vec![0.0], vec![])
                .binding_constraint()
                .is_none()
        );
    }

    #[test]
    fn violation_sums_negative_margins() {
        let o = Outcome::new(
            vec![0.0],
            vec![
                ConstraintMargin::new("a", -0.5),
                ConstraintMargin::new("b", 0.1),
                ConstraintMargin::new("c", -0.25),
            ],
        );
        assert_eq!(o.total_violation(), 0.75);
    }

    #[test]
    fn sanitise_turns_non_finite_into_failure() {
        let mut o = Outcome::new(vec![1.0, f64::NAN], vec![]).with_metric("m", f64::INFINITY);
        let r = o.sanitise(2);
        assert!(r.unwrap().contains("objective 1"));
        assert!(o.is_failed());
        assert!(o.metrics.is_empty());
        let mut wrong_len = Outcome::new(vec![1.0], vec![]);
        assert!(wrong_len.sanitise(2).is_some());
        let mut fine = Outcome::new(vec![1.0, 2.0], vec![ConstraintMargin::new("a", 0.0)]);
        assert!(fine.sanitise(2).is_none());
        assert!(fine.is_feasible());
    }

    #[test]
    fn unscreened_never_screens_and_keys_apart() {
        use crate::testutil::Toy;
        let toy = Toy::new(11);
        let full = Unscreened::new(&toy);
        let rejected = crate::testutil::grid(11)
            .into_iter()
            .find(|d| toy.screen(d).is_some())
            .expect("the toy screens some design out");
        assert!(full.screen(&rejected).is_none());
        assert_eq!(full.evaluate(&rejected), toy.evaluate(&rejected));
        assert_ne!(full.context_key(), toy.context_key());
    }
}
