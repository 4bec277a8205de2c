//! The search a study declares: its strategy (with the command line's overrides) and its
//! selection rule, checked against the problem's objectives.

use super::problem::ClutchProblem;
use crate::problem::Problem as _;
use crate::rule::SelectionRule;
use crate::search::{Strategy, SurrogateSettings};
use crate::study::{self, StrategyKind, Study};

/// The search strategy the study declares; `strategy` and `seed` override the study's
/// `search.strategy` and `search.seed` (the command line's `--strategy`, `--seed`).
pub fn strategy(study: &Study, strategy: Option<StrategyKind>, seed: Option<u64>) -> Strategy {
    let s = &study.search;
    match strategy.unwrap_or(s.strategy) {
        StrategyKind::Exhaustive => Strategy::Exhaustive,
        StrategyKind::Surrogate => Strategy::Surrogate(SurrogateSettings {
            budget: s.budget,
            initial: s.initial,
            batch: s.batch,
            seed: seed.unwrap_or(s.seed),
            acquisition: s.acquisition,
            proposal: s.proposal,
            end_slots: s.end_slots,
            ..SurrogateSettings::default()
        }),
    }
}

/// The study's selection rule (parsed and checked against the study's objectives by the
/// loader), checked against the problem's objectives; a problem names the study file, the
/// line and the key `rule`.
pub fn rule(problem: &ClutchProblem) -> Result<SelectionRule, study::Problem> {
    let study = &problem.setup.study;
    let rule = study.selection_rule.clone();
    rule.validate(&problem.objective_names())
        .map_err(|e| study.problem_at("rule", e.to_string()))?;
    Ok(rule)
}
