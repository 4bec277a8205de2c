//! The search a study declares: its strategy (with the command line's overrides) and its
//! selection rule, checked against the problem's objectives.

use super::problem::ClutchProblem;
use crate::problem::Problem as _;
use crate::rule::SelectionRule;
use crate::search::{Strategy, SurrogateSettings};
use crate::study::{self, Study};
use crate::surrogate::Acquisition;

/// The search strategy the study declares; `strategy` and `seed` override the study's
/// `search.strategy` and `search.seed` (the command line's `--strategy`, `--seed`).
pub fn strategy(study: &Study, strategy: Option<&str>, seed: Option<u64>) -> Strategy {
    let s = &study.search;
    match strategy.unwrap_or(&s.strategy) {
        "exhaustive" => Strategy::Exhaustive,
        _ => Strategy::Surrogate(SurrogateSettings {
            budget: s.budget,
            initial: s.initial,
            batch: s.batch,
            seed: seed.unwrap_or(s.seed),
            acquisition: if s.acquisition == "ehvi" {
                Acquisition::Ehvi
            } else {
                Acquisition::Parego
            },
            ..SurrogateSettings::default()
        }),
    }
}

/// The study's declared selection rule, validated against the problem's objectives; a
/// problem names the study file, the line and the key `rule`.
pub fn rule(problem: &ClutchProblem) -> Result<SelectionRule, study::Problem> {
    let study = &problem.setup.study;
    let rule: SelectionRule =
        toml::Value::Table(study.rule.clone())
            .try_into()
            .map_err(|e: toml::de::Error| {
                study.problem_at(
                    "rule",
                    format!("invalid selection rule: {}", e.message().trim()),
                )
            })?;
    rule.validate(&problem.objective_names())
        .map_err(|e| study.problem_at("rule", e.to_string()))?;
    Ok(rule)
}
