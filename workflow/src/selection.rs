//! What the main job and its analyses share about choosing: the study's strategy and rule,
//! the near-front pool the rule chooses from and the rule's pick.

use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::pareto::near_front;
use optimizer::rule::{Candidate, Selection, SelectionRule};
use optimizer::search::{SearchOutcome, Strategy};

use crate::{Error, Result};

/// The search strategy the study declares, with the command line's overrides; invalid
/// settings are study problems at their `[search]` key and line.
pub fn strategy(
    problem: &ClutchProblem,
    kind: Option<optimizer::study::StrategyKind>,
    seed: Option<u64>,
) -> Result<Strategy> {
    let study = &problem.setup.study;
    let strategy = optimizer::clutch::plan::strategy(study, kind, seed);
    let problems = optimizer::clutch::plan::strategy_problems(study, &strategy);
    if problems.is_empty() {
        Ok(strategy)
    } else {
        Err(Error::Study(optimizer::study::StudyError { problems }))
    }
}

/// The study's declared rule, checked against the problem's objectives.
pub fn rule(problem: &ClutchProblem) -> Result<SelectionRule> {
    optimizer::clutch::plan::rule(problem)
        .map_err(|p| Error::Study(optimizer::study::StudyError { problems: vec![p] }))
}

/// The relative tolerance of a lexicographic rule (0 for the other criteria): the ε of the
/// near-front pool the rule chooses from.
pub fn rule_tolerance(rule: &SelectionRule) -> f64 {
    match &rule.criterion {
        optimizer::rule::Criterion::Lexicographic { tolerance_rel, .. } => *tolerance_rel,
        _ => 0.0,
    }
}

/// The declared rule applied to `pool` (indices into `outcome.records`, with their objectives
/// in `objectives`), against the search's hypervolume reference point.
pub fn select_in_pool(
    outcome: &SearchOutcome<Design>,
    rule: &SelectionRule,
    names: &[String],
    objectives: &[Option<Vec<f64>>],
    pool: &[usize],
) -> Result<optimizer::rule::Selection> {
    let cands: Vec<Candidate<'_>> = pool
        .iter()
        .map(|&i| Candidate {
            id: i,
            objectives: objectives[i].as_deref().unwrap_or(&[]),
            metrics: &outcome.records[i].record.outcome.metrics,
        })
        .collect();
    let reference = outcome
        .hypervolume
        .as_ref()
        .map(|h| h.reference_point.clone());
    rule.select(names, &cands, reference.as_ref())
        .map_err(|e| Error::failed("rule", e))
}

/// The rule's pick from a search: the selection (ids are indices into `outcome.records`) and
/// the candidate pool it chose from (the feasible designs within `eps` of the front in every
/// objective). `None` without a feasible design.
pub fn pick(
    outcome: &SearchOutcome<Design>,
    rule: &SelectionRule,
    names: &[String],
    eps: f64,
) -> Result<Option<(Selection, Vec<usize>)>> {
    let objs = feasible_objectives(outcome);
    let pool = near_front(&objs, &outcome.front, eps);
    if pool.is_empty() {
        return Ok(None);
    }
    let sel = select_in_pool(outcome, rule, names, &objs, &pool)?;
    Ok(Some((sel, pool)))
}

/// Objectives of the feasible records (`None` for the others).
pub fn feasible_objectives(outcome: &SearchOutcome<Design>) -> Vec<Option<Vec<f64>>> {
    outcome
        .records
        .iter()
        .map(|r| {
            r.record
                .outcome
                .is_feasible()
                .then(|| r.record.outcome.objectives.clone())
                .flatten()
        })
        .collect()
}
