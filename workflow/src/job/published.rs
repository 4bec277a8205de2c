//! Where the source study's published choice (`study.published_choice`) stands against the
//! rule's pick, for summary.json and the report: its rank under the declared rule, the same
//! with the rule's tolerance at zero, and per objective its distance to the pick beside the
//! model's resolution there (the calibration's residual on that objective for the designs'
//! long types). The search and the rule never read the published choice; this only compares.
//!
//! The rank is the place at which the rule would choose the published choice if the designs
//! it prefers were removed one by one: the job's pick first, then the rule applied again to
//! the feasible designs left, until the published choice is chosen. The strict rank applies
//! the rule with zero tolerance the same way from the start (its first is the strict pick).

use optimizer::pareto::ReferencePoint;
use optimizer::problem::Outcome;
use optimizer::rule::{Candidate, Criterion, SelectionRule};
use reports::schema::{PublishedChoice, PublishedObjective};

use super::Results;
use crate::{Error, Result};

/// summary.json's `published_choice` (`None`: the study names none, or nothing was chosen).
pub(super) fn published_choice(r: &Results<'_>) -> Result<Option<PublishedChoice>> {
    let problem = r.job.problem;
    let Some(parsed) = problem.published_choice() else {
        return Ok(None);
    };
    let Some(chosen) = r.choice.chosen_idx else {
        return Ok(None);
    };
    // `shared::problem` checked the SPEC when it loaded the study.
    let design = parsed.map_err(|p| Error::failed("study.published_choice", p.message))?;
    let spec = problem
        .setup
        .study
        .published_choice
        .clone()
        .unwrap_or_default();
    let records = &r.outcome.records;
    let record = records.iter().position(|x| x.record.design == design);
    // The search's outcome where it evaluated the design, else the report's run of it.
    let outcome: Option<&Outcome> = record.map(|i| &records[i].record.outcome).or_else(|| {
        r.runs
            .study_designs
            .iter()
            .find(|(_, d, _)| d == &design)
            .map(|(_, _, o)| o)
    });
    let names = &r.choice.names;
    let feasible_rows: Vec<(usize, &Outcome)> = records
        .iter()
        .enumerate()
        .map(|(i, x)| (i, &x.record.outcome))
        .filter(|(_, o)| o.is_feasible())
        .collect();
    // The published choice as a candidate: its record's id, or one past the records for a
    // design the search did not evaluate but the report's run found feasible.
    let extra = outcome.filter(|o| record.is_none() && o.is_feasible());
    let published_id = record.unwrap_or(records.len());
    let mut pool: Vec<(usize, &Outcome)> = feasible_rows.clone();
    if let Some(o) = extra {
        pool.push((published_id, o));
    }
    let feasible = outcome.is_some_and(Outcome::is_feasible);
    // The hypervolume's reference point, as the pick was made against (a rule normalised by
    // `reference` needs it).
    let reference = r.outcome.hypervolume.as_ref().map(|h| &h.reference_point);
    let (rank, strict_rank) = if feasible {
        (
            rank_under(
                r.job.rule,
                names,
                reference,
                &pool,
                Some(chosen),
                published_id,
            )?,
            rank_under(
                &strict(r.job.rule),
                names,
                reference,
                &pool,
                None,
                published_id,
            )?,
        )
    } else {
        (None, None)
    };
    let pick = &records[chosen].record;
    let baseline = r.choice.baseline_idx.map(|i| &records[i].record.outcome);
    let residuals = r.calibration.as_ref().map(|(c, _)| &c.residuals);
    let objectives = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let value_of = |o: &Outcome| {
                o.objectives
                    .as_ref()
                    .map(|v| v[k])
                    .filter(|v| v.is_finite())
            };
            let value = outcome.and_then(value_of);
            let pick_value = value_of(&pick.outcome);
            let base = baseline.and_then(value_of);
            let types: Vec<String> = design
                .long_types()
                .into_iter()
                .chain(pick.design.long_types())
                .collect();
            PublishedObjective {
                objective: name.clone(),
                value,
                pick_value,
                relative_to_pick: value.zip(pick_value).map(|(v, p)| v / p - 1.0),
                baseline_share_of_gap: value
                    .zip(pick_value)
                    .zip(base)
                    .map(|((v, p), b)| (v - p) / b),
                strictly_better: value.map_or(0, |v| {
                    pool.iter()
                        .filter(|(_, o)| value_of(o).is_some_and(|x| x < v))
                        .count()
                }),
                calibration_residual: residuals
                    .and_then(|res| type_residual_max(res, name, &types)),
            }
        })
        .collect();
    Ok(Some(PublishedChoice {
        design: spec,
        explicit: design.explicit_spec(),
        feasible,
        reason: outcome.and_then(super::convert::why_not_feasible),
        pick: problem.short_spec(&pick.design),
        ranked_among: pool.len(),
        rank_under_rule: rank,
        rank_under_strict_rule: strict_rank,
        objectives,
    }))
}

/// The rule with its relative tolerance at zero (a lexicographic rule's stages keep only the
/// best); the other criteria have none and are returned as they are.
fn strict(rule: &SelectionRule) -> SelectionRule {
    let mut strict = rule.clone();
    if let Criterion::Lexicographic { tolerance_rel, .. } = &mut strict.criterion {
        *tolerance_rel = 0.0;
    }
    strict
}

/// The 1-based place of `target` when `rule` is applied again and again to `pool`, each pick
/// removed; `first`, when given, comes first (the job's pick, which the rule made from the
/// designs near the front). `None`: `target` is not in `pool`.
fn rank_under(
    rule: &SelectionRule,
    names: &[String],
    reference: Option<&ReferencePoint>,
    pool: &[(usize, &Outcome)],
    first: Option<usize>,
    target: usize,
) -> Result<Option<usize>> {
    if first == Some(target) {
        return Ok(Some(1));
    }
    if !pool.iter().any(|(id, _)| *id == target) {
        return Ok(None);
    }
    let mut left: Vec<Candidate<'_>> = pool
        .iter()
        .filter(|(id, _)| Some(*id) != first)
        .map(|(id, o)| Candidate {
            id: *id,
            objectives: o.objectives.as_deref().unwrap_or(&[]),
            metrics: &o.metrics,
        })
        .collect();
    let mut place = usize::from(first.is_some());
    while !left.is_empty() {
        place += 1;
        let picked = rule
            .select(names, &left, reference)
            .map_err(|e| Error::failed("rule (published choice's rank)", e))?
            .chosen;
        if picked == target {
            return Ok(Some(place));
        }
        left.retain(|c| c.id != picked);
    }
    Ok(None)
}

/// The largest |residual| of the calibration on objective `name`'s change against the
/// baseline among `types` (the residuals are named `<type>.<quantity>`; the calibration calls
/// the peak acceleration `peak_outer_accel_rad_s2`).
fn type_residual_max(
    residuals: &[model::calibration::Residual],
    name: &str,
    types: &[String],
) -> Option<f64> {
    residuals
        .iter()
        .filter(|res| {
            res.name.split_once('.').is_some_and(|(t, q)| {
                super::convert::objective_of_quantity(q) == name && types.iter().any(|x| x == t)
            })
        })
        .map(|res| res.residual.abs())
        .filter(|v| v.is_finite())
        .max_by(f64::total_cmp)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        vec!["peak".to_string(), "time".to_string()]
    }

    fn lexicographic(tolerance_rel: f64) -> SelectionRule {
        SelectionRule::new(Criterion::Lexicographic {
            order: names(),
            tolerance_rel,
        })
    }

    /// Designs 0–3 by (peak, time): 0 and 1 within 5 % on peak, 1 the faster; 2 the slowest
    /// of the three near-best; 3 far behind.
    fn pool() -> Vec<Outcome> {
        [[100.0, 30.0], [103.0, 20.0], [104.0, 40.0], [200.0, 10.0]]
            .into_iter()
            .map(|o| Outcome::new(o.to_vec(), Vec::new()))
            .collect()
    }

    fn rank(rule: &SelectionRule, first: Option<usize>, target: usize) -> Option<usize> {
        let outcomes = pool();
        let pool: Vec<(usize, &Outcome)> = outcomes.iter().enumerate().collect();
        rank_under(rule, &names(), None, &pool, first, target).unwrap()
    }

    #[test]
    fn the_rank_is_the_place_the_rule_would_choose_a_design() {
        // Within 5 %: 1 (fastest of 0, 1, 2) first, then 0 (faster than 2), then 2, then 3.
        let rule = lexicographic(0.05);
        assert_eq!(
            [0, 1, 2, 3].map(|t| rank(&rule, None, t)),
            [Some(2), Some(1), Some(3), Some(4)]
        );
        // Strict: by peak alone.
        let strict = strict(&rule);
        assert_eq!(
            [0, 1, 2, 3].map(|t| rank(&strict, None, t)),
            [Some(1), Some(2), Some(3), Some(4)]
        );
        // The job's pick comes first whatever the rule would make of the whole pool.
        assert_eq!(rank(&rule, Some(3), 3), Some(1));
        assert_eq!(rank(&rule, Some(3), 1), Some(2));
        assert_eq!(rank(&rule, Some(3), 2), Some(4));
    }

    #[test]
    fn a_design_outside_the_pool_has_no_rank() {
        assert_eq!(rank(&lexicographic(0.05), None, 7), None);
    }

    #[test]
    fn the_residual_is_the_largest_among_the_two_designs_types() {
        let residual = |name: &str, residual: f64| model::calibration::Residual {
            name: name.into(),
            target: 0.0,
            model: 0.0,
            residual,
            weight: 1.0,
            fitted: true,
        };
        let res = [
            residual("baseline.peak_outer_accel_rad_s2", -0.9),
            residual("B.peak_outer_accel_rad_s2", -0.20),
            residual("E.peak_outer_accel_rad_s2", -0.17),
            residual("A.peak_outer_accel_rad_s2", -0.29),
            residual("E.engagement_time_s", 0.15),
        ];
        let types = ["E".to_string(), "B".to_string()];
        assert_eq!(
            type_residual_max(&res, "peak_accel_rad_s2", &types),
            Some(0.20)
        );
        assert_eq!(
            type_residual_max(&res, "engagement_time_s", &types),
            Some(0.15)
        );
        assert_eq!(type_residual_max(&res, "response_time_s", &types), None);
    }
}
