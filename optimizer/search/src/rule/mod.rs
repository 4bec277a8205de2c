//! The selection rule: picks ONE recommended design from the feasible Pareto front.
//!
//! The rule is declared in the study before the run and reported with the result; the
//! recommendation is whatever the rule picks from simulated results, never hard-coded. A rule
//! is a [`Criterion`] plus an ordered list of [`TieBreak`]s for exact or near ties:
//!
//! ```toml
//! [rule]
//! kind = "weighted_sum"            # or "knee", "lexicographic", "min_objective"
//! weights = { peak_accel_rad_s2 = 0.7, engagement_time_s = 0.3 }
//! normalise = "front_range"        # or "reference" (ideal point .. hypervolume reference)
//! tie_break = [{ metric = "long_count", prefer = "min" }]
//! tie_tolerance = 1e-9             # optional; scores this close count as tied
//! ```
//!
//! Criteria (all objectives minimised):
//!
//! * `weighted_sum { weights, normalise }`: score `Σ w_j n_j` with weights rescaled to sum 1 and
//!   `n_j` the objective normalised over the front's range (`front_range`, 0 = best on the
//!   front, 1 = worst) or between the front's best and the reference point (`reference`).
//! * `knee`: objectives normalised over the front's range; the knee is the design farthest
//!   below the hyperplane through the extreme designs (in 2-D, the line between the two ends of
//!   the front); score = minus that distance. If the extremes do not span a hyperplane (fewer
//!   distinct extremes than objectives), the score is the distance to the ideal point instead.
//! * `lexicographic { order, tolerance_rel }`: minimise the first objective; designs within
//!   `tolerance_rel · |best|` of the best go on to the next objective, and so on.
//! * `min_objective { objective }`: minimise one objective.
//!
//! Ties: candidates whose score is within `tie_tolerance` (absolute, default 1e-9) of the best
//! are separated by the tie-breaks in order (a candidate without the metric loses), then by the
//! lowest candidate id. The runner-up is what the rule picks once the choice is removed. The
//! whole procedure is deterministic: stable orderings, ties broken by id.
//!
//! This file holds the declaration (what a study writes, validated against the objective
//! names); [`select`](SelectionRule::select) and the scoring live in `select.rs`.

mod select;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub use select::{Candidate, Decision, Explanation, LexStage, Score, Selection};

/// How weighted-sum objectives are normalised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normalise {
    /// `(f − min) / (max − min)` over the front.
    #[default]
    FrontRange,
    /// `(f − min) / (reference − min)`: the front's best to the hypervolume reference point.
    Reference,
}

/// The scoring part of a rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Criterion {
    /// Weighted sum of normalised objectives.
    WeightedSum {
        /// Weight per objective name (missing objectives weigh 0).
        weights: BTreeMap<String, f64>,
        /// Normalisation.
        #[serde(default)]
        normalise: Normalise,
    },
    /// The knee of the front.
    Knee,
    /// Lexicographic order with a relative tolerance.
    Lexicographic {
        /// Objective names, most important first.
        order: Vec<String>,
        /// Relative tolerance for going on to the next objective.
        #[serde(default)]
        tolerance_rel: f64,
    },
    /// Minimise a single objective.
    MinObjective {
        /// The objective's name.
        objective: String,
    },
}

impl Criterion {
    /// The criterion's kind as written in the study.
    pub fn kind(&self) -> &'static str {
        match self {
            Criterion::WeightedSum { .. } => "weighted_sum",
            Criterion::Knee => "knee",
            Criterion::Lexicographic { .. } => "lexicographic",
            Criterion::MinObjective { .. } => "min_objective",
        }
    }
}

/// Preferred direction of a tie-break metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Prefer {
    /// Smaller is better.
    Min,
    /// Larger is better.
    Max,
}

/// One tie-break: a metric of [`Outcome::metrics`](crate::problem::Outcome::metrics) and a
/// direction.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TieBreak {
    /// Metric name, e.g. `"long_count"`.
    pub metric: String,
    /// Preferred direction.
    pub prefer: Prefer,
}

/// Default absolute tolerance under which scores count as tied.
pub const DEFAULT_TIE_TOLERANCE: f64 = 1e-9;

/// A declared selection rule (serde: a flat table, see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawRule", into = "RawRule")]
pub struct SelectionRule {
    /// How candidates are scored.
    pub criterion: Criterion,
    /// Tie-breaks, in order.
    pub tie_break: Vec<TieBreak>,
    /// Scores within this absolute distance of the best count as tied.
    pub tie_tolerance: f64,
}

/// The flat serde form of a rule.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRule {
    kind: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    weights: Option<BTreeMap<String, f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    normalise: Option<Normalise>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    order: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tolerance_rel: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    objective: Option<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    tie_break: Vec<TieBreak>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    tie_tolerance: Option<f64>,
}

impl TryFrom<RawRule> for SelectionRule {
    type Error = RuleError;

    fn try_from(raw: RawRule) -> Result<Self, RuleError> {
        let mut problems = Vec::new();
        let mut unexpected = |name: &str, present: bool, kind: &str| {
            if present {
                problems.push(RuleProblem::at(
                    name,
                    format!("rule kind '{kind}' does not take '{name}'"),
                ));
            }
        };
        let kind = raw.kind.as_str();
        let criterion = match kind {
            "weighted_sum" => {
                unexpected("order", raw.order.is_some(), kind);
                unexpected("tolerance_rel", raw.tolerance_rel.is_some(), kind);
                unexpected("objective", raw.objective.is_some(), kind);
                match raw.weights {
                    Some(weights) => Some(Criterion::WeightedSum {
                        weights,
                        normalise: raw.normalise.unwrap_or_default(),
                    }),
                    None => {
                        problems.push(RuleProblem::at(
                            "weights",
                            "rule kind 'weighted_sum' needs 'weights'",
                        ));
                        None
                    }
                }
            }
            "knee" => {
                unexpected("weights", raw.weights.is_some(), kind);
                unexpected("normalise", raw.normalise.is_some(), kind);
                unexpected("order", raw.order.is_some(), kind);
                unexpected("tolerance_rel", raw.tolerance_rel.is_some(), kind);
                unexpected("objective", raw.objective.is_some(), kind);
                Some(Criterion::Knee)
            }
            "lexicographic" => {
                unexpected("weights", raw.weights.is_some(), kind);
                unexpected("normalise", raw.normalise.is_some(), kind);
                unexpected("objective", raw.objective.is_some(), kind);
                match raw.order {
                    Some(order) => Some(Criterion::Lexicographic {
                        order,
                        tolerance_rel: raw.tolerance_rel.unwrap_or(0.0),
                    }),
                    None => {
                        problems.push(RuleProblem::at(
                            "order",
                            "rule kind 'lexicographic' needs 'order'",
                        ));
                        None
                    }
                }
            }
            "min_objective" => {
                unexpected("weights", raw.weights.is_some(), kind);
                unexpected("normalise", raw.normalise.is_some(), kind);
                unexpected("order", raw.order.is_some(), kind);
                unexpected("tolerance_rel", raw.tolerance_rel.is_some(), kind);
                match raw.objective {
                    Some(objective) => Some(Criterion::MinObjective { objective }),
                    None => {
                        problems.push(RuleProblem::at(
                            "objective",
                            "rule kind 'min_objective' needs 'objective'",
                        ));
                        None
                    }
                }
            }
            other => {
                problems.push(RuleProblem::at("kind", format!(
                    "unknown rule kind '{other}' (expected weighted_sum, knee, lexicographic or min_objective)"
                )));
                None
            }
        };
        let tie_tolerance = raw.tie_tolerance.unwrap_or(DEFAULT_TIE_TOLERANCE);
        if !(tie_tolerance.is_finite() && tie_tolerance >= 0.0) {
            problems.push(RuleProblem::at(
                "tie_tolerance",
                format!("'tie_tolerance' must be finite and >= 0, got {tie_tolerance}"),
            ));
        }
        match criterion {
            Some(criterion) if problems.is_empty() => Ok(SelectionRule {
                criterion,
                tie_break: raw.tie_break,
                tie_tolerance,
            }),
            _ => Err(RuleError::Invalid(problems)),
        }
    }
}

impl From<SelectionRule> for RawRule {
    fn from(rule: SelectionRule) -> Self {
        let mut raw = RawRule {
            kind: rule.criterion.kind().to_owned(),
            weights: None,
            normalise: None,
            order: None,
            tolerance_rel: None,
            objective: None,
            tie_break: rule.tie_break,
            tie_tolerance: (rule.tie_tolerance != DEFAULT_TIE_TOLERANCE)
                .then_some(rule.tie_tolerance),
        };
        match rule.criterion {
            Criterion::WeightedSum { weights, normalise } => {
                raw.weights = Some(weights);
                raw.normalise = Some(normalise);
            }
            Criterion::Knee => {}
            Criterion::Lexicographic {
                order,
                tolerance_rel,
            } => {
                raw.order = Some(order);
                raw.tolerance_rel = Some(tolerance_rel);
            }
            Criterion::MinObjective { objective } => raw.objective = Some(objective),
        }
        raw
    }
}

/// One problem of a rule, with the rule key it is about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RuleProblem {
    /// The key of the rule table (`order`, `weights`, `tie_break`, …) the problem is about.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl RuleProblem {
    /// A problem about the rule key `key`.
    pub fn at(key: &str, message: impl Into<String>) -> Self {
        Self {
            key: key.to_owned(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for RuleProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// The messages of `problems`, joined.
fn join_problems(problems: &[RuleProblem]) -> String {
    problems
        .iter()
        .map(|p| p.message.as_str())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Errors of rule validation and application.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RuleError {
    /// The rule is malformed or does not fit the problem; every problem found is listed, each
    /// with the rule key it is about.
    #[error("invalid selection rule: {}", join_problems(.0))]
    Invalid(Vec<RuleProblem>),
    /// There is nothing to choose from.
    #[error("no feasible candidate to choose from")]
    NoCandidates,
    /// A candidate has the wrong number of objectives or a non-finite value.
    #[error("candidate {id} has {got} finite objective values, expected {expected}")]
    BadCandidate {
        /// Candidate id.
        id: usize,
        /// Count found.
        got: usize,
        /// Count expected.
        expected: usize,
    },
    /// `normalise = "reference"` without a reference point.
    #[error("normalise = \"reference\" needs a reference point")]
    NoReference,
}
impl SelectionRule {
    /// A rule without tie-breaks and the default tie tolerance.
    pub fn new(criterion: Criterion) -> Self {
        Self {
            criterion,
            tie_break: Vec::new(),
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }

    /// Adds a tie-break (builder style).
    pub fn with_tie_break(mut self, metric: impl Into<String>, prefer: Prefer) -> Self {
        self.tie_break.push(TieBreak {
            metric: metric.into(),
            prefer,
        });
        self
    }

    /// Checks the rule against the problem's objective names; lists every problem found.
    pub fn validate(&self, objective_names: &[String]) -> Result<(), RuleError> {
        let mut problems = Vec::new();
        let known = |name: &str| objective_names.iter().any(|n| n == name);
        let list = objective_names.join(", ");
        match &self.criterion {
            Criterion::WeightedSum { weights, .. } => {
                for (name, w) in weights {
                    if !known(name) {
                        problems.push(RuleProblem::at(
                            "weights",
                            format!("weight for unknown objective '{name}' (objectives: {list})"),
                        ));
                    }
                    if !(w.is_finite() && *w >= 0.0) {
                        problems.push(RuleProblem::at(
                            "weights",
                            format!("weight of '{name}' must be finite and >= 0, got {w}"),
                        ));
                    }
                }
                if weights.values().filter(|w| w.is_finite()).sum::<f64>() <= 0.0 {
                    problems.push(RuleProblem::at("weights", "weights must not all be zero"));
                }
            }
            Criterion::Knee => {
                if objective_names.len() < 2 {
                    problems.push(RuleProblem::at(
                        "kind",
                        "knee needs at least two objectives",
                    ));
                }
            }
            Criterion::Lexicographic {
                order,
                tolerance_rel,
            } => {
                if order.is_empty() {
                    problems.push(RuleProblem::at("order", "lexicographic 'order' is empty"));
                }
                for (i, name) in order.iter().enumerate() {
                    if !known(name) {
                        problems.push(RuleProblem::at(
                            "order",
                            format!("unknown objective '{name}' in 'order' (objectives: {list})"),
                        ));
                    }
                    if order[..i].contains(name) {
                        problems.push(RuleProblem::at(
                            "order",
                            format!("objective '{name}' appears twice in 'order'"),
                        ));
                    }
                }
                if !(tolerance_rel.is_finite() && *tolerance_rel >= 0.0) {
                    problems.push(RuleProblem::at(
                        "tolerance_rel",
                        format!("'tolerance_rel' must be finite and >= 0, got {tolerance_rel}"),
                    ));
                }
            }
            Criterion::MinObjective { objective } => {
                if !known(objective) {
                    problems.push(RuleProblem::at(
                        "objective",
                        format!("unknown objective '{objective}' (objectives: {list})"),
                    ));
                }
            }
        }
        if !(self.tie_tolerance.is_finite() && self.tie_tolerance >= 0.0) {
            problems.push(RuleProblem::at(
                "tie_tolerance",
                format!(
                    "'tie_tolerance' must be finite and >= 0, got {}",
                    self.tie_tolerance
                ),
            ));
        }
        for (i, tb) in self.tie_break.iter().enumerate() {
            if self.tie_break[..i].iter().any(|t| t.metric == tb.metric) {
                problems.push(RuleProblem::at(
                    "tie_break",
                    format!("tie-break metric '{}' appears twice", tb.metric),
                ));
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(RuleError::Invalid(problems))
        }
    }

    /// Number of weights that robustness analysis may perturb (0 unless weighted sum).
    pub fn weight_count(&self) -> usize {
        match &self.criterion {
            Criterion::WeightedSum { weights, .. } => weights.len(),
            _ => 0,
        }
    }

    /// A copy whose weights (in name order) are multiplied by `factors` and rescaled to the
    /// original sum. Rules without weights, or a wrong number of factors, are returned as is.
    pub fn with_weight_factors(&self, factors: &[f64]) -> Self {
        let mut rule = self.clone();
        if let Criterion::WeightedSum { weights, .. } = &mut rule.criterion
            && factors.len() == weights.len()
        {
            let before: f64 = weights.values().sum();
            for (w, f) in weights.values_mut().zip(factors) {
                *w *= f;
            }
            let after: f64 = weights.values().sum();
            if after > 0.0 {
                for w in weights.values_mut() {
                    *w *= before / after;
                }
            }
        }
        rule
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) fn names() -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    pub(super) struct Set {
        objs: Vec<Vec<f64>>,
        metrics: Vec<BTreeMap<String, f64>>,
    }

    impl Set {
        pub(super) fn new(objs: &[[f64; 2]], long: &[f64]) -> Self {
            Self {
                objs: objs.iter().map(|o| o.to_vec()).collect(),
                metrics: long
                    .iter()
                    .map(|&l| BTreeMap::from([("long_count".to_owned(), l)]))
                    .collect(),
            }
        }
        pub(super) fn candidates(&self) -> Vec<Candidate<'_>> {
            self.objs
                .iter()
                .zip(&self.metrics)
                .enumerate()
                .map(|(i, (o, m))| Candidate {
                    id: i * 10,
                    objectives: o,
                    metrics: m,
                })
                .collect()
        }
    }

    pub(super) fn weighted(wa: f64, wb: f64) -> SelectionRule {
        SelectionRule::new(Criterion::WeightedSum {
            weights: BTreeMap::from([("a".to_owned(), wa), ("b".to_owned(), wb)]),
            normalise: Normalise::FrontRange,
        })
    }
    #[test]
    fn deserialise_and_validate() {
        let rule: SelectionRule = serde_json::from_str(
            r#"{
                "kind": "weighted_sum",
                "weights": { "a": 0.7, "b": 0.3 },
                "normalise": "reference",
                "tie_break": [{ "metric": "long_count", "prefer": "min" }]
            }"#,
        )
        .unwrap();
        assert_eq!(rule.tie_break.len(), 1);
        rule.validate(&names()).unwrap();
        // Round trip through serde.
        let back: SelectionRule =
            serde_json::from_str(&serde_json::to_string(&rule).unwrap()).unwrap();
        assert_eq!(back, rule);

        let err =
            serde_json::from_str::<SelectionRule>(r#"{ "kind": "knee", "weights": { "a": 1.0 } }"#)
                .unwrap_err()
                .to_string();
        assert!(err.contains("does not take 'weights'"), "{err}");
        let err = serde_json::from_str::<SelectionRule>(r#"{ "kind": "nope" }"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown rule kind"), "{err}");
        let err = serde_json::from_str::<SelectionRule>(r#"{ "kind": "knee", "bogus": 1 }"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("bogus"), "{err}");

        let bad = SelectionRule::new(Criterion::Lexicographic {
            order: vec!["a".into(), "zz".into(), "a".into()],
            tolerance_rel: -1.0,
        });
        match bad.validate(&names()) {
            Err(RuleError::Invalid(p)) => assert_eq!(p.len(), 3, "{p:?}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn weight_factors_renormalise() {
        let rule = weighted(0.5, 0.5).with_weight_factors(&[1.1, 0.9]);
        if let Criterion::WeightedSum { weights, .. } = &rule.criterion {
            assert!((weights["a"] - 0.55).abs() < 1e-12);
            assert!((weights.values().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert_eq!(rule.weight_count(), 2);
        assert_eq!(SelectionRule::new(Criterion::Knee).weight_count(), 0);
    }
}
