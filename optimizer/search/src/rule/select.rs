//! Applying a [`SelectionRule`] to the candidates: the criterion's scores, the tie-breaks, the
//! runner-up and the explanation reported with the recommendation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{Criterion, Normalise, Prefer, RuleError, RuleProblem, SelectionRule, TieBreak};
use crate::pareto::ReferencePoint;

/// A candidate for selection: a feasible, simulated design.
#[derive(Clone, Copy, Debug)]
pub struct Candidate<'a> {
    /// The caller's id (e.g. index into its records); ties end on the lowest id.
    pub id: usize,
    /// Objective values, in the problem's order.
    pub objectives: &'a [f64],
    /// Named metrics for tie-breaks.
    pub metrics: &'a BTreeMap<String, f64>,
}

/// What settled the choice against the runner-up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "by", rename_all = "snake_case")]
pub enum Decision {
    /// There was a single candidate.
    OnlyCandidate,
    /// The criterion's score.
    Score,
    /// Lexicographic: the runner-up was eliminated at this objective.
    LexicographicStage {
        /// Objective name.
        objective: String,
    },
    /// Scores tied; a tie-break metric separated them.
    TieBreak {
        /// Metric name.
        metric: String,
        /// Direction.
        prefer: Prefer,
        /// The choice's value (`None` if it lacks the metric).
        chosen_value: Option<f64>,
        /// The runner-up's value.
        runner_up_value: Option<f64>,
    },
    /// Tied on everything; the lowest id won.
    LowestId,
}

/// A candidate's score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Candidate id.
    pub id: usize,
    /// The criterion's score (lower is better); for lexicographic rules the value of the first
    /// objective in the order.
    pub score: f64,
    /// Normalised objectives used for the score (empty for lexicographic and min_objective).
    pub normalised: Vec<f64>,
}

/// One stage of a lexicographic selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LexStage {
    /// Objective name.
    pub objective: String,
    /// Best value among the stage's entrants.
    pub best: f64,
    /// Largest value still accepted.
    pub threshold: f64,
    /// Ids that went on.
    pub survivors: Vec<usize>,
}

/// Structured explanation of a selection, for the caller to turn into prose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Explanation {
    /// Criterion kind.
    pub criterion: String,
    /// Scores of all candidates, in the order given.
    pub scores: Vec<Score>,
    /// What separated the choice from the runner-up.
    pub decided_by: Decision,
    /// Runner-up's score minus the choice's (score units, `>= 0`); for a lexicographic decision
    /// the difference on the deciding objective; for a tie-break the metric difference in the
    /// preferred direction.
    pub margin: Option<f64>,
    /// `margin` relative to the magnitude of the choice's value (`None` when that is 0).
    pub margin_rel: Option<f64>,
    /// Ids whose scores tied with the choice's (within the tolerance), the choice included.
    pub tied: Vec<usize>,
    /// Lexicographic stages (empty for other criteria).
    pub stages: Vec<LexStage>,
}

/// The result of applying a rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Id of the recommended candidate.
    pub chosen: usize,
    /// Id of the runner-up, if there was more than one candidate.
    pub runner_up: Option<usize>,
    /// Why.
    pub explanation: Explanation,
}
impl SelectionRule {
    /// Applies the rule to `candidates` (feasible, simulated designs, usually the front).
    /// `reference` is needed only for `normalise = "reference"`.
    pub fn select(
        &self,
        objective_names: &[String],
        candidates: &[Candidate<'_>],
        reference: Option<&ReferencePoint>,
    ) -> Result<Selection, RuleError> {
        self.validate(objective_names)?;
        if candidates.is_empty() {
            return Err(RuleError::NoCandidates);
        }
        let k = objective_names.len();
        for c in candidates {
            let finite = c.objectives.iter().filter(|v| v.is_finite()).count();
            if c.objectives.len() != k || finite != k {
                return Err(RuleError::BadCandidate {
                    id: c.id,
                    got: finite,
                    expected: k,
                });
            }
        }
        let index_of = |name: &str| objective_names.iter().position(|n| n == name).unwrap_or(0);

        if let Criterion::Lexicographic {
            order,
            tolerance_rel,
        } = &self.criterion
        {
            let order: Vec<usize> = order.iter().map(|n| index_of(n)).collect();
            return Ok(self.select_lexicographic(
                objective_names,
                candidates,
                &order,
                *tolerance_rel,
            ));
        }

        let scores = self.scores(objective_names, candidates, reference, &index_of)?;
        let all: Vec<usize> = (0..candidates.len()).collect();
        let (chosen, tied) = self.pick(candidates, &scores, &all);
        let rest: Vec<usize> = all.iter().copied().filter(|&p| p != chosen).collect();
        let runner_up = (!rest.is_empty()).then(|| self.pick(candidates, &scores, &rest).0);

        let (decided_by, margin, base) = match runner_up {
            None => (Decision::OnlyCandidate, None, 0.0),
            Some(r) => {
                let gap = scores[r].score - scores[chosen].score;
                if gap > self.tie_tolerance {
                    (Decision::Score, Some(gap), scores[chosen].score)
                } else {
                    self.tie_decision(&candidates[chosen], &candidates[r], gap)
                }
            }
        };
        Ok(Selection {
            chosen: candidates[chosen].id,
            runner_up: runner_up.map(|r| candidates[r].id),
            explanation: Explanation {
                criterion: self.criterion.kind().to_owned(),
                scores,
                decided_by,
                margin,
                margin_rel: margin.and_then(|m| (base != 0.0).then(|| m / base.abs())),
                tied: tied.iter().map(|&p| candidates[p].id).collect(),
                stages: Vec::new(),
            },
        })
    }

    fn scores(
        &self,
        objective_names: &[String],
        candidates: &[Candidate<'_>],
        reference: Option<&ReferencePoint>,
        index_of: &dyn Fn(&str) -> usize,
    ) -> Result<Vec<Score>, RuleError> {
        let k = objective_names.len();
        let lo: Vec<f64> = (0..k)
            .map(|j| {
                candidates
                    .iter()
                    .map(|c| c.objectives[j])
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let hi: Vec<f64> = (0..k)
            .map(|j| {
                candidates
                    .iter()
                    .map(|c| c.objectives[j])
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let range_norm = |c: &Candidate<'_>| -> Vec<f64> {
            (0..k)
                .map(|j| {
                    let span = hi[j] - lo[j];
                    if span > 0.0 {
                        (c.objectives[j] - lo[j]) / span
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let scores = match &self.criterion {
            Criterion::WeightedSum { weights, normalise } => {
                let total: f64 = weights.values().sum();
                let mut w = vec![0.0; k];
                for (name, v) in weights {
                    w[index_of(name)] = v / total;
                }
                let ref_values = match normalise {
                    Normalise::FrontRange => None,
                    Normalise::Reference => {
                        let r = reference.ok_or(RuleError::NoReference)?;
                        if r.len() != k {
                            return Err(RuleError::Invalid(vec![RuleProblem::at(
                                "normalise",
                                format!("reference point has {} values, expected {k}", r.len()),
                            )]));
                        }
                        Some(r.values())
                    }
                };
                candidates
                    .iter()
                    .map(|c| {
                        let n: Vec<f64> = match ref_values {
                            None => range_norm(c),
                            Some(r) => (0..k)
                                .map(|j| {
                                    let span = r[j] - lo[j];
                                    (c.objectives[j] - lo[j]) / if span > 0.0 { span } else { 1.0 }
                                })
                                .collect(),
                        };
                        Score {
                            id: c.id,
                            score: n.iter().zip(&w).map(|(a, b)| a * b).sum(),
                            normalised: n,
                        }
                    })
                    .collect()
            }
            Criterion::Knee => {
                let norm: Vec<Vec<f64>> = candidates.iter().map(range_norm).collect();
                let plane = knee_plane(&norm, k);
                candidates
                    .iter()
                    .zip(norm)
                    .map(|(c, n)| {
                        let score = match &plane {
                            Some(normal) => {
                                let len = normal.iter().map(|v| v * v).sum::<f64>().sqrt();
                                -(1.0 - normal.iter().zip(&n).map(|(a, b)| a * b).sum::<f64>())
                                    / len
                            }
                            None => n.iter().map(|v| v * v).sum::<f64>().sqrt(),
                        };
                        Score {
                            id: c.id,
                            score,
                            normalised: n,
                        }
                    })
                    .collect()
            }
            Criterion::MinObjective { objective } => {
                let j = index_of(objective);
                candidates
                    .iter()
                    .map(|c| Score {
                        id: c.id,
                        score: c.objectives[j],
                        normalised: Vec::new(),
                    })
                    .collect()
            }
            Criterion::Lexicographic { .. } => Vec::new(),
        };
        Ok(scores)
    }

    /// Best position among `pool` by score, then tie-breaks, then id; also the tie group.
    fn pick(
        &self,
        candidates: &[Candidate<'_>],
        scores: &[Score],
        pool: &[usize],
    ) -> (usize, Vec<usize>) {
        let best = pool
            .iter()
            .map(|&p| scores[p].score)
            .fold(f64::INFINITY, f64::min);
        let group: Vec<usize> = pool
            .iter()
            .copied()
            .filter(|&p| scores[p].score <= best + self.tie_tolerance)
            .collect();
        (self.break_ties(candidates, &group), group)
    }

    /// Applies the tie-breaks to a group of positions, then the lowest id.
    fn break_ties(&self, candidates: &[Candidate<'_>], group: &[usize]) -> usize {
        let mut group = group.to_vec();
        for tb in &self.tie_break {
            if group.len() <= 1 {
                break;
            }
            let key = |p: usize| metric_key(&candidates[p], tb);
            let best = group.iter().map(|&p| key(p)).fold(f64::INFINITY, f64::min);
            group.retain(|&p| key(p) <= best);
        }
        group
            .into_iter()
            .min_by_key(|&p| candidates[p].id)
            .unwrap_or(0)
    }

    fn tie_decision(
        &self,
        chosen: &Candidate<'_>,
        runner_up: &Candidate<'_>,
        gap: f64,
    ) -> (Decision, Option<f64>, f64) {
        for tb in &self.tie_break {
            let (a, b) = (metric_key(chosen, tb), metric_key(runner_up, tb));
            if a != b {
                let value = |c: &Candidate<'_>| c.metrics.get(&tb.metric).copied();
                return (
                    Decision::TieBreak {
                        metric: tb.metric.clone(),
                        prefer: tb.prefer,
                        chosen_value: value(chosen),
                        runner_up_value: value(runner_up),
                    },
                    Some(if b.is_finite() { b - a } else { f64::INFINITY }),
                    value(chosen).unwrap_or(0.0),
                );
            }
        }
        (Decision::LowestId, Some(gap), 0.0)
    }

    fn select_lexicographic(
        &self,
        objective_names: &[String],
        candidates: &[Candidate<'_>],
        order: &[usize],
        tolerance_rel: f64,
    ) -> Selection {
        let run = |pool: Vec<usize>| -> (usize, Vec<LexStage>) {
            let mut survivors = pool;
            let mut stages = Vec::new();
            for &j in order {
                let best = survivors
                    .iter()
                    .map(|&p| candidates[p].objectives[j])
                    .fold(f64::INFINITY, f64::min);
                let threshold = best + tolerance_rel * best.abs();
                survivors.retain(|&p| candidates[p].objectives[j] <= threshold);
                stages.push(LexStage {
                    objective: objective_names[j].clone(),
                    best,
                    threshold,
                    survivors: survivors.iter().map(|&p| candidates[p].id).collect(),
                });
            }
            (self.break_ties(candidates, &survivors), stages)
        };
        let all: Vec<usize> = (0..candidates.len()).collect();
        let (chosen, stages) = run(all.clone());
        let rest: Vec<usize> = all.into_iter().filter(|&p| p != chosen).collect();
        let runner_up = (!rest.is_empty()).then(|| run(rest).0);
        let first = order.first().copied().unwrap_or(0);
        let scores = candidates
            .iter()
            .map(|c| Score {
                id: c.id,
                score: c.objectives[first],
                normalised: Vec::new(),
            })
            .collect();
        let (decided_by, margin, base) = match runner_up {
            None => (Decision::OnlyCandidate, None, 0.0),
            Some(r) => {
                let r_id = candidates[r].id;
                match stages
                    .iter()
                    .zip(order)
                    .find(|(s, _)| !s.survivors.contains(&r_id))
                {
                    Some((stage, &j)) => (
                        Decision::LexicographicStage {
                            objective: stage.objective.clone(),
                        },
                        Some(candidates[r].objectives[j] - candidates[chosen].objectives[j]),
                        candidates[chosen].objectives[j],
                    ),
                    None => self.tie_decision(&candidates[chosen], &candidates[r], 0.0),
                }
            }
        };
        let tied = stages
            .last()
            .map(|s| s.survivors.clone())
            .unwrap_or_default();
        Selection {
            chosen: candidates[chosen].id,
            runner_up: runner_up.map(|r| candidates[r].id),
            explanation: Explanation {
                criterion: self.criterion.kind().to_owned(),
                scores,
                decided_by,
                margin,
                margin_rel: margin.and_then(|m| (base != 0.0).then(|| m / base.abs())),
                tied,
                stages,
            },
        }
    }
}

/// Tie-break sort key (lower is better); a missing metric is worst.
fn metric_key(c: &Candidate<'_>, tb: &TieBreak) -> f64 {
    match (c.metrics.get(&tb.metric), tb.prefer) {
        (Some(v), Prefer::Min) if v.is_finite() => *v,
        (Some(v), Prefer::Max) if v.is_finite() => -*v,
        _ => f64::INFINITY,
    }
}

/// Normal `c` of the hyperplane `c · n = 1` through the extreme points (the candidate best in
/// each objective, ties to the smaller sum of the others, then to the earlier candidate);
/// `None` if they do not determine one.
fn knee_plane(norm: &[Vec<f64>], k: usize) -> Option<Vec<f64>> {
    if norm.len() < k || k < 2 {
        return None;
    }
    let mut extremes = Vec::with_capacity(k);
    for j in 0..k {
        let e = (0..norm.len()).min_by(|&a, &b| {
            let sa: f64 = norm[a].iter().sum::<f64>() - norm[a][j];
            let sb: f64 = norm[b].iter().sum::<f64>() - norm[b][j];
            norm[a][j]
                .total_cmp(&norm[b][j])
                .then(sa.total_cmp(&sb))
                .then(a.cmp(&b))
        })?;
        extremes.push(e);
    }
    let e = nalgebra::DMatrix::from_fn(k, k, |r, c| norm[extremes[r]][c]);
    let c = e.lu().solve(&nalgebra::DVector::from_element(k, 1.0))?;
    c.iter()
        .all(|v| v.is_finite())
        .then(|| c.iter().copied().collect())
}

#[cfg(test)]
mod tests {
    use super::super::tests::{Set, names, weighted};
    use super::*;

    #[test]
    fn weighted_sum_by_hand() {
        // Front range a: 0..10, b: 0..10. Normalised: (0,1), (0.3,0.4), (1,0).
        // Scores with w = (0.5, 0.5): 0.5, 0.35, 0.5 → the middle one, margin 0.15.
        let set = Set::new(&[[0.0, 10.0], [3.0, 4.0], [10.0, 0.0]], &[1.0, 2.0, 3.0]);
        let s = weighted(1.0, 1.0)
            .select(&names(), &set.candidates(), None)
            .unwrap();
        assert_eq!(s.chosen, 10);
        assert_eq!(s.runner_up, Some(0)); // 0 and 20 tie at 0.5; lowest id
        assert_eq!(s.explanation.decided_by, Decision::Score);
        assert!((s.explanation.margin.unwrap() - 0.15).abs() < 1e-12);
        // Heavier weight on a: (0.9,0.1): scores 0.1, 0.31, 0.9 → the first.
        let s = weighted(9.0, 1.0)
            .select(&names(), &set.candidates(), None)
            .unwrap();
        assert_eq!(s.chosen, 0);
    }

    #[test]
    fn reference_normalisation() {
        let set = Set::new(&[[0.0, 10.0], [4.0, 4.0], [10.0, 0.0]], &[0.0; 3]);
        let r = ReferencePoint::new(vec![20.0, 20.0]).unwrap();
        // n = f/20: scores 0.25, 0.2, 0.25.
        let mut rule = weighted(1.0, 1.0);
        if let Criterion::WeightedSum { normalise, .. } = &mut rule.criterion {
            *normalise = Normalise::Reference;
        }
        let s = rule.select(&names(), &set.candidates(), Some(&r)).unwrap();
        assert_eq!(s.chosen, 10);
        assert!((s.explanation.scores[1].score - 0.2).abs() < 1e-12);
        assert_eq!(
            rule.select(&names(), &set.candidates(), None),
            Err(RuleError::NoReference)
        );
    }

    #[test]
    fn tie_break_on_metric_then_id() {
        // Symmetric front: the two middle designs tie exactly.
        let set = Set::new(
            &[[0.0, 10.0], [4.0, 5.0], [5.0, 4.0], [10.0, 0.0]],
            &[3.0, 6.0, 4.0, 1.0],
        );
        let rule = weighted(1.0, 1.0).with_tie_break("long_count", Prefer::Min);
        let s = rule.select(&names(), &set.candidates(), None).unwrap();
        assert_eq!(s.chosen, 20);
        assert_eq!(s.runner_up, Some(10));
        assert_eq!(s.explanation.tied, vec![10, 20]);
        match &s.explanation.decided_by {
            Decision::TieBreak {
                metric,
                chosen_value,
                runner_up_value,
                ..
            } => {
                assert_eq!(metric, "long_count");
                assert_eq!((*chosen_value, *runner_up_value), (Some(4.0), Some(6.0)));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(s.explanation.margin, Some(2.0));
        // Without tie-breaks: the lowest id.
        let s = weighted(1.0, 1.0)
            .select(&names(), &set.candidates(), None)
            .unwrap();
        assert_eq!(s.chosen, 10);
        assert_eq!(s.explanation.decided_by, Decision::LowestId);
        // Prefer max.
        let s = weighted(1.0, 1.0)
            .with_tie_break("long_count", Prefer::Max)
            .select(&names(), &set.candidates(), None)
            .unwrap();
        assert_eq!(s.chosen, 10);
    }

    #[test]
    fn knee_by_hand() {
        // Extremes (0,10) and (10,0); normalised line x + y = 1. Distances below it:
        // (2,2) → 0.6/√2, (5,4) → 0.1/√2, (1,7) → 0.2/√2.
        let set = Set::new(
            &[[0.0, 10.0], [5.0, 4.0], [2.0, 2.0], [1.0, 7.0], [10.0, 0.0]],
            &[0.0; 5],
        );
        let rule = SelectionRule::new(Criterion::Knee);
        let s = rule.select(&names(), &set.candidates(), None).unwrap();
        assert_eq!(s.chosen, 20);
        assert_eq!(s.runner_up, Some(30));
        let sc = &s.explanation.scores;
        assert!((sc[2].score + 0.6 / 2f64.sqrt()).abs() < 1e-12);
        assert!((s.explanation.margin.unwrap() - 0.4 / 2f64.sqrt()).abs() < 1e-12);
        // Two candidates only: both on the line, tie → lowest id.
        let two = Set::new(&[[0.0, 1.0], [1.0, 0.0]], &[0.0; 2]);
        assert_eq!(
            rule.select(&names(), &two.candidates(), None)
                .unwrap()
                .chosen,
            0
        );
    }

    #[test]
    fn lexicographic_by_hand() {
        // Best a = 1.0; tolerance 10 % → a <= 1.1 go on: ids 0 (1.0, 5), 10 (1.05, 3), 30 (1.1, 4).
        let set = Set::new(
            &[[1.0, 5.0], [1.05, 3.0], [2.0, 0.0], [1.1, 4.0]],
            &[0.0; 4],
        );
        let rule = SelectionRule::new(Criterion::Lexicographic {
            order: vec!["a".into(), "b".into()],
            tolerance_rel: 0.1,
        });
        let s = rule.select(&names(), &set.candidates(), None).unwrap();
        assert_eq!(s.chosen, 10);
        assert_eq!(s.runner_up, Some(30));
        assert_eq!(s.explanation.stages[0].survivors, vec![0, 10, 30]);
        assert_eq!(
            s.explanation.decided_by,
            Decision::LexicographicStage {
                objective: "b".into()
            }
        );
        assert_eq!(s.explanation.margin, Some(1.0));
        // Zero tolerance: a alone decides.
        let strict = SelectionRule::new(Criterion::Lexicographic {
            order: vec!["a".into(), "b".into()],
            tolerance_rel: 0.0,
        });
        assert_eq!(
            strict
                .select(&names(), &set.candidates(), None)
                .unwrap()
                .chosen,
            0
        );
    }

    #[test]
    fn min_objective_and_single_candidate() {
        let set = Set::new(&[[3.0, 1.0], [1.0, 3.0]], &[0.0; 2]);
        let rule = SelectionRule::new(Criterion::MinObjective {
            objective: "b".into(),
        });
        let s = rule.select(&names(), &set.candidates(), None).unwrap();
        assert_eq!((s.chosen, s.runner_up), (0, Some(10)));
        assert_eq!(s.explanation.margin, Some(2.0));
        assert_eq!(s.explanation.margin_rel, Some(2.0));
        let one = &set.candidates()[..1];
        let s = rule.select(&names(), one, None).unwrap();
        assert_eq!(s.explanation.decided_by, Decision::OnlyCandidate);
        assert_eq!(
            rule.select(&names(), &[], None),
            Err(RuleError::NoCandidates)
        );
    }
}
