//! Robustness of the recommendation: is the same design still picked when the calibrated
//! unknowns and the rule's weights are a little different?
//!
//! [`assess`] re-evaluates the front's designs under `samples` seeded perturbations:
//!
//! * of the problem's calibrated unknowns ([`Problem::perturbed`]): each factor in
//!   `[1 − s, 1 + s]` (`s = spread`, default 0.1), by Latin-hypercube sampling (default) or plain
//!   uniform sampling;
//! * of the rule's weights, if it has any ([`SelectionRule::with_weight_factors`]): each weight
//!   multiplied by a factor in `[1 − s, 1 + s]`, then renormalised to the original sum.
//!
//! In each sample the rule is re-applied to the re-evaluated front: the designs still feasible
//! and non-dominated among themselves under the perturbed model, widened to every feasible
//! design within [`RobustnessSettings::front_tolerance_rel`] of that front in every objective
//! (the ε-approximate front a caller's own selection may choose from; set it to the same ε so
//! the nominal sample reproduces the caller's recommendation). The report gives the share of
//! samples recommending the nominal choice and how often each alternative won. All evaluations
//! go through the [`Evaluator`] (same cache, pool and interruption flag), so a repeated
//! assessment costs nothing.

use serde::{Deserialize, Serialize};

use crate::evaluator::{Evaluator, Interrupted};
use crate::pareto::{ReferencePoint, near_front, pareto_front};
use crate::problem::Problem;
use crate::rng::SplitMix64;
use crate::rule::{Candidate, RuleError, SelectionRule};
use crate::sampling::stratified_column;

/// How perturbation factors are sampled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Latin hypercube: each factor's range is cut into `samples` strata, each used once.
    #[default]
    LatinHypercube,
    /// Independent uniform draws.
    Uniform,
}

/// Settings of a robustness assessment (documented defaults; check with
/// [`validate`](Self::validate)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobustnessSettings {
    /// Number of perturbed samples. Default 32.
    pub samples: usize,
    /// Relative spread `s`: factors in `[1 − s, 1 + s]`. Default 0.1.
    pub spread: f64,
    /// Seed. Default 0.
    pub seed: u64,
    /// Sampling scheme. Default Latin hypercube.
    pub sampling: Sampling,
    /// Perturb the problem's calibrated unknowns. Default true.
    pub perturb_model: bool,
    /// Perturb the rule's weights (if it has any). Default true.
    pub perturb_weights: bool,
    /// Relative tolerance ε of the candidate pool: in every sample the rule chooses among the
    /// feasible designs within ε (relative, per objective) of that sample's Pareto front.
    /// Default 0 (the strict front).
    pub front_tolerance_rel: f64,
}

impl Default for RobustnessSettings {
    fn default() -> Self {
        Self {
            samples: 32,
            spread: 0.1,
            seed: 0,
            sampling: Sampling::LatinHypercube,
            perturb_model: true,
            perturb_weights: true,
            front_tolerance_rel: 0.0,
        }
    }
}

impl RobustnessSettings {
    /// Lists every invalid setting.
    pub fn validate(&self) -> Result<(), Vec<String>> {
        let mut p = Vec::new();
        if self.samples == 0 {
            p.push("robustness samples must be at least 1".to_owned());
        }
        if !(self.spread.is_finite() && (0.0..1.0).contains(&self.spread)) {
            p.push(format!(
                "robustness spread must be in [0, 1), got {}",
                self.spread
            ));
        }
        if !(self.front_tolerance_rel.is_finite() && self.front_tolerance_rel >= 0.0) {
            p.push(format!(
                "robustness front tolerance must be finite and at least 0, got {}",
                self.front_tolerance_rel
            ));
        }
        if p.is_empty() { Ok(()) } else { Err(p) }
    }
}

/// One perturbed sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustnessSample {
    /// Factors applied to the calibrated unknowns (empty if not perturbed).
    pub model_factors: Vec<f64>,
    /// Factors applied to the rule's weights before renormalising (empty if not perturbed).
    pub weight_factors: Vec<f64>,
    /// Index (into the front given) of the design the rule picked; `None` if no front design
    /// was feasible.
    pub chosen: Option<usize>,
    /// Front designs still feasible in this sample.
    pub feasible: usize,
}

/// How often an alternative design was recommended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Alternative {
    /// Index into the front given.
    pub front_index: usize,
    /// Samples in which it was recommended.
    pub count: usize,
}

/// Result of [`assess`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobustnessReport {
    /// Index (into the front given) of the nominal recommendation.
    pub nominal: usize,
    /// Number of samples.
    pub samples: usize,
    /// Samples recommending the nominal design.
    pub same: usize,
    /// `same / samples`.
    pub same_share: f64,
    /// Other designs recommended, most frequent first (ties by index).
    pub alternatives: Vec<Alternative>,
    /// Samples in which no front design was feasible.
    pub no_feasible: usize,
    /// Names of the perturbed unknowns.
    pub perturbation_names: Vec<String>,
    /// The spread used.
    pub spread: f64,
    /// Every sample, in order.
    pub per_sample: Vec<RobustnessSample>,
}

/// Errors of a robustness assessment.
#[derive(Debug, thiserror::Error)]
pub enum RobustnessError {
    /// Invalid settings (every problem listed).
    #[error("invalid robustness settings: {}", .0.join("; "))]
    Settings(Vec<String>),
    /// The problem declares unknowns but returned no perturbed copy.
    #[error("the problem declares {dims} perturbable unknowns but cannot be perturbed")]
    NotPerturbable {
        /// Declared unknowns.
        dims: usize,
    },
    /// The front is empty.
    #[error("the front is empty")]
    EmptyFront,
    /// No front design is feasible under the nominal model.
    #[error("no front design is feasible under the nominal model")]
    NominalInfeasible,
    /// The rule failed.
    #[error(transparent)]
    Rule(#[from] RuleError),
    /// Interrupted; completed evaluations are cached.
    #[error(transparent)]
    Interrupted(#[from] Interrupted),
}

/// Factors in `[1 − s, 1 + s]`, `samples` rows of `dims` values.
fn sample_factors(
    samples: usize,
    dims: usize,
    spread: f64,
    sampling: Sampling,
    rng: &mut SplitMix64,
) -> Vec<Vec<f64>> {
    let mut rows = vec![vec![0.0; dims]; samples];
    for j in 0..dims {
        let column = match sampling {
            Sampling::LatinHypercube => stratified_column(samples, rng),
            Sampling::Uniform => (0..samples).map(|_| rng.next_f64()).collect(),
        };
        for (row, u) in rows.iter_mut().zip(column) {
            row[j] = 1.0 - spread + 2.0 * spread * u;
        }
    }
    rows
}

/// Applies `rule` to the feasible designs among `designs` (as evaluated by `evaluator`) that are
/// within `eps` (relative, every objective) of their own Pareto front; returns (choice as index
/// into `designs`, feasible count).
fn choose<P: Problem>(
    evaluator: &Evaluator<'_, P>,
    designs: &[P::Design],
    rule: &SelectionRule,
    reference: Option<&ReferencePoint>,
    eps: f64,
) -> Result<(Option<usize>, usize), RobustnessError> {
    let records = evaluator.evaluate_stage("robustness", designs)?;
    let objectives: Vec<Option<Vec<f64>>> = records
        .iter()
        .map(|r| {
            r.outcome
                .is_feasible()
                .then(|| r.outcome.objectives.clone())
                .flatten()
        })
        .collect();
    let feasible: Vec<usize> = (0..records.len())
        .filter(|&i| objectives[i].is_some())
        .collect();
    let points: Vec<Vec<f64>> = feasible
        .iter()
        .filter_map(|&i| objectives[i].clone())
        .collect();
    let front: Vec<usize> = pareto_front(&points)
        .into_iter()
        .map(|k| feasible[k])
        .collect();
    if front.is_empty() {
        return Ok((None, 0));
    }
    let pool = near_front(&objectives, &front, eps);
    let candidates: Vec<Candidate<'_>> = pool
        .iter()
        .map(|&i| Candidate {
            id: i,
            objectives: objectives[i].as_deref().unwrap_or(&[]),
            metrics: &records[i].outcome.metrics,
        })
        .collect();
    let names = evaluator.problem().objective_names();
    let selection = rule.select(&names, &candidates, reference)?;
    Ok((Some(selection.chosen), feasible.len()))
}

/// Assesses how robust the rule's recommendation among `front` is (see the module docs).
/// `evaluator` is the nominal problem's evaluator; its cache, pool and interruption flag are
/// shared with the perturbed problems. `reference` is passed to the rule (needed for
/// `normalise = "reference"`).
pub fn assess<P: Problem>(
    evaluator: &Evaluator<'_, P>,
    front: &[P::Design],
    rule: &SelectionRule,
    reference: Option<&ReferencePoint>,
    settings: &RobustnessSettings,
) -> Result<RobustnessReport, RobustnessError> {
    settings.validate().map_err(RobustnessError::Settings)?;
    if front.is_empty() {
        return Err(RobustnessError::EmptyFront);
    }
    let problem = evaluator.problem();
    let eps = settings.front_tolerance_rel;
    let (nominal, _) = choose(evaluator, front, rule, reference, eps)?;
    let nominal = nominal.ok_or(RobustnessError::NominalInfeasible)?;

    let dims = if settings.perturb_model {
        problem.perturbation_dims()
    } else {
        0
    };
    let wdims = if settings.perturb_weights {
        rule.weight_count()
    } else {
        0
    };
    let mut rng = SplitMix64::derive(settings.seed, 0x726f_6275);
    let model = sample_factors(
        settings.samples,
        dims,
        settings.spread,
        settings.sampling,
        &mut rng,
    );
    let weights = sample_factors(
        settings.samples,
        wdims,
        settings.spread,
        settings.sampling,
        &mut rng,
    );

    let mut per_sample = Vec::with_capacity(settings.samples);
    for (model_factors, weight_factors) in model.into_iter().zip(weights) {
        let sample_rule = rule.with_weight_factors(&weight_factors);
        let (chosen, feasible) = if model_factors.is_empty() {
            choose(evaluator, front, &sample_rule, reference, eps)?
        } else {
            let perturbed = problem
                .perturbed(&model_factors)
                .ok_or(RobustnessError::NotPerturbable { dims })?;
            let ev = Evaluator::with_pool(
                &perturbed,
                evaluator.cache().cloned(),
                evaluator.pool().clone(),
            )
            .with_interrupt(evaluator.interrupt_flag().clone());
            let chosen = choose(&ev, front, &sample_rule, reference, eps);
            // The perturbed evaluator's warnings (corrupt cache entries, failed writes) are the
            // caller's too: it only reads the nominal evaluator's.
            evaluator.extend_warnings(ev.warnings());
            chosen?
        };
        per_sample.push(RobustnessSample {
            model_factors,
            weight_factors,
            chosen,
            feasible,
        });
    }

    let mut counts = vec![0usize; front.len()];
    let mut no_feasible = 0;
    for s in &per_sample {
        match s.chosen {
            Some(c) => counts[c] += 1,
            None => no_feasible += 1,
        }
    }
    let same = counts[nominal];
    let mut alternatives: Vec<Alternative> = counts
        .iter()
        .enumerate()
        .filter(|&(i, &c)| i != nominal && c > 0)
        .map(|(front_index, &count)| Alternative { front_index, count })
        .collect();
    alternatives.sort_by(|a, b| {
        b.count
            .cmp(&a.count)
            .then(a.front_index.cmp(&b.front_index))
    });
    Ok(RobustnessReport {
        nominal,
        samples: settings.samples,
        same,
        same_share: same as f64 / settings.samples as f64,
        alternatives,
        no_feasible,
        perturbation_names: if dims > 0 {
            problem.perturbation_names()
        } else {
            Vec::new()
        },
        spread: settings.spread,
        per_sample,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cache::Cache;
    use crate::cache::tests::temp_dir;
    use crate::pareto::dominates;
    use crate::rule::{Criterion, Normalise};
    use crate::search::{Executor, Strategy};
    use crate::testutil::{Toy, ToyDesign, grid};
    use std::collections::BTreeMap;

    fn front_of(toy: &Toy, n: u32) -> Vec<ToyDesign> {
        let ev = Evaluator::new(toy, None, 2).unwrap();
        let out = Executor::new(&ev, &Strategy::Exhaustive)
            .unwrap()
            .run(&grid(n))
            .unwrap();
        out.front_records()
            .map(|r| r.record.design.clone())
            .collect()
    }

    fn weighted() -> SelectionRule {
        SelectionRule::new(Criterion::WeightedSum {
            weights: BTreeMap::from([("f1".to_owned(), 0.5), ("f2".to_owned(), 0.5)]),
            normalise: Normalise::FrontRange,
        })
    }

    #[test]
    fn latin_hypercube_covers_every_stratum() {
        let mut g = SplitMix64::new(1);
        let rows = sample_factors(10, 3, 0.1, Sampling::LatinHypercube, &mut g);
        for j in 0..3 {
            let mut strata: Vec<usize> = rows
                .iter()
                .map(|r| ((r[j] - 0.9) / 0.02).floor() as usize)
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..10).collect::<Vec<_>>());
        }
        assert!(rows.iter().flatten().all(|v| (0.9..=1.1).contains(v)));
    }

    #[test]
    fn assess_counts_and_is_cached() {
        let toy = Toy::new(15);
        let front = front_of(&toy, 15);
        assert!(front.len() >= 3);
        let dir = temp_dir("robust");
        let settings = RobustnessSettings {
            samples: 12,
            ..RobustnessSettings::default()
        };
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 2).unwrap();
        let report = assess(&ev, &front, &weighted(), None, &settings).unwrap();
        assert_eq!(report.per_sample.len(), 12);
        let alt: usize = report.alternatives.iter().map(|a| a.count).sum();
        assert_eq!(report.same + alt + report.no_feasible, 12);
        assert!((report.same_share - report.same as f64 / 12.0).abs() < 1e-15);
        assert_eq!(report.perturbation_names, vec!["u0", "u1"]);
        assert!(
            report
                .per_sample
                .iter()
                .all(|s| s.model_factors.len() == 2 && s.weight_factors.len() == 2)
        );

        // Deterministic and, second time round, served from the cache.
        let cache = Cache::open(&dir).unwrap();
        let ev2 = Evaluator::new(&toy, Some(cache.clone()), 1).unwrap();
        let again = assess(&ev2, &front, &weighted(), None, &settings).unwrap();
        assert_eq!(again, report);
        // The perturbed evaluators share the handle: nothing was written, everything hit.
        assert_eq!(cache.stats().writes, 0);
        assert_eq!(cache.stats().hits as usize, 13 * front.len());
    }

    #[test]
    fn front_tolerance_widens_the_pool_to_near_front_designs() {
        // Every score ties (huge tie tolerance), so the tie-break (most `long_count`, then the
        // lowest id) decides among whatever pool the assessment builds. With ε = 0 that pool is
        // the strict front; with a huge ε it is every feasible design given.
        let toy = Toy::new(12);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let designs: Vec<ToyDesign> = grid(12);
        let records = ev.evaluate(&designs).unwrap();
        let mut rule = SelectionRule::new(Criterion::MinObjective {
            objective: "f1".to_owned(),
        });
        rule.tie_tolerance = 1e9;
        rule.tie_break = vec![crate::rule::TieBreak {
            metric: "long_count".to_owned(),
            prefer: crate::rule::Prefer::Max,
        }];
        let feasible: Vec<usize> = (0..designs.len())
            .filter(|&i| records[i].outcome.is_feasible())
            .collect();
        let objectives = |i: usize| records[i].outcome.objectives.as_deref().unwrap();
        let on_front = |i: usize| {
            !feasible
                .iter()
                .any(|&j| dominates(objectives(j), objectives(i)))
        };
        let expected_wide = rule
            .select(
                &toy.objective_names(),
                &feasible
                    .iter()
                    .map(|&i| Candidate {
                        id: i,
                        objectives: objectives(i),
                        metrics: &records[i].outcome.metrics,
                    })
                    .collect::<Vec<_>>(),
                None,
            )
            .unwrap()
            .chosen;
        assert!(!on_front(expected_wide), "the case must discriminate");

        let strict = RobustnessSettings {
            samples: 1,
            spread: 0.0,
            ..RobustnessSettings::default()
        };
        let wide = RobustnessSettings {
            front_tolerance_rel: 1e9,
            ..strict.clone()
        };
        let a = assess(&ev, &designs, &rule, None, &strict).unwrap();
        let b = assess(&ev, &designs, &rule, None, &wide).unwrap();
        assert!(on_front(a.nominal));
        assert_eq!(b.nominal, expected_wide);
        assert_eq!((a.same, b.same), (1, 1));
    }

    #[test]
    fn perturbed_evaluators_report_corrupt_entries_to_the_caller() {
        let toy = Toy::new(10);
        let front = front_of(&toy, 10);
        let dir = temp_dir("robust-warn");
        let settings = RobustnessSettings {
            samples: 3,
            ..RobustnessSettings::default()
        };
        let ev = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 1).unwrap();
        let first = assess(&ev, &front, &weighted(), None, &settings).unwrap();
        assert!(ev.warnings().is_empty());
        // Truncate every entry: nominal and perturbed ones alike.
        let mut entries = 0;
        for shard in std::fs::read_dir(&dir).unwrap() {
            let shard = shard.unwrap().path();
            if shard.is_dir() {
                for f in std::fs::read_dir(&shard).unwrap() {
                    let f = f.unwrap().path();
                    if f.extension().is_some_and(|e| e == "json") {
                        std::fs::write(&f, b"{\"format_version\":").unwrap();
                        entries += 1;
                    }
                }
            }
        }
        assert_eq!(entries, 4 * front.len());
        let ev2 = Evaluator::new(&toy, Some(Cache::open(&dir).unwrap()), 1).unwrap();
        let again = assess(&ev2, &front, &weighted(), None, &settings).unwrap();
        assert_eq!(again, first, "recomputed, same result");
        let warnings = ev2.warnings();
        assert_eq!(warnings.len(), entries, "{warnings:#?}");
        assert!(warnings.iter().all(|w| w.contains("corrupt")));
    }

    #[test]
    fn zero_spread_always_agrees() {
        let toy = Toy::new(12);
        let front = front_of(&toy, 12);
        let settings = RobustnessSettings {
            samples: 4,
            spread: 0.0,
            ..RobustnessSettings::default()
        };
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        let report = assess(&ev, &front, &weighted(), None, &settings).unwrap();
        assert_eq!(report.same, 4);
        assert!(report.alternatives.is_empty());
        assert_eq!(report.same_share, 1.0);
    }

    #[test]
    fn errors() {
        let toy = Toy::new(12);
        let ev = Evaluator::new(&toy, None, 1).unwrap();
        assert!(matches!(
            assess(&ev, &[], &weighted(), None, &RobustnessSettings::default()),
            Err(RobustnessError::EmptyFront)
        ));
        let bad = RobustnessSettings {
            samples: 0,
            spread: 2.0,
            ..RobustnessSettings::default()
        };
        match assess(&ev, &front_of(&toy, 12), &weighted(), None, &bad) {
            Err(RobustnessError::Settings(p)) => assert_eq!(p.len(), 2),
            other => panic!("{other:?}"),
        }
        let bad_eps = RobustnessSettings {
            front_tolerance_rel: -0.1,
            ..RobustnessSettings::default()
        };
        assert!(matches!(
            assess(&ev, &front_of(&toy, 12), &weighted(), None, &bad_eps),
            Err(RobustnessError::Settings(p)) if p.len() == 1
        ));
    }
}
