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

/// The problems of `strategy`'s settings ([`Strategy::validate`]), each placed at its key of
/// the study's `[search]` table and that key's line (`search.budget`, …; a setting the study
/// does not declare, such as the GP's, at line 0 of the study file). Empty: the settings are
/// valid.
pub fn strategy_problems(study: &Study, strategy: &Strategy) -> Vec<study::Problem> {
    match strategy.validate() {
        Ok(()) => Vec::new(),
        Err(problems) => problems
            .into_iter()
            .map(|p| study.problem_at(&format!("search.{}", p.key), p.message))
            .collect(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_problems_are_placed_at_their_search_key_and_line() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join("studies")
            .join("slow_connect.toml");
        let study = study::load(&path).unwrap_or_else(|e| panic!("bundled study: {e}"));
        let valid = strategy(&study, Some(StrategyKind::Surrogate), None);
        assert!(strategy_problems(&study, &valid).is_empty());
        let Strategy::Surrogate(mut settings) = valid else {
            panic!("a surrogate strategy")
        };
        settings.budget = 0;
        settings.gp.max_iters = 0;
        let problems = strategy_problems(&study, &Strategy::Surrogate(settings));
        let keys: Vec<&str> = problems.iter().map(|p| p.key.as_str()).collect();
        assert_eq!(keys, ["search.budget", "search.gp.max_iters"]);
        let budget_line = std::fs::read_to_string(&path)
            .unwrap()
            .lines()
            .position(|l| l.starts_with("budget"))
            .expect("the bundled study declares search.budget")
            + 1;
        assert_eq!(problems[0].line, budget_line);
        assert!(
            problems[0].message.contains("at least 1"),
            "{:?}",
            problems[0]
        );
        // The GP's settings are not in the study: no line to point at.
        assert_eq!(problems[1].line, 0);
    }
}
