//! summary.json: the run's machine-readable result as the typed [`Summary`] (study, strategy,
//! recommendation, baseline, Pareto front, hypervolume, evaluation counts, rule, robustness,
//! sensitivity, scatter and the analyses' search counts), built from the results of the steps.

use optimizer::problem::Outcome;
use optimizer::search::Strategy;
use reports::schema::{
    self as s, AnalysisSearches, Baseline, EvaluationCounts, Hypervolume, ParetoEntry, Percentiles,
    Recommended, Robustness, RobustnessAlternative, Scatter, ScatterEntry, Sensitivity,
    StrategySummary, Summary, finite,
};

use super::Results;
use super::text::{answer, share};
use crate::decision::{RobustnessResult, ScatterResult, SensitivityRow};

/// The values of the study's declared objectives `names` of an outcome, by name.
pub(super) fn objectives(o: &Outcome, names: &[String]) -> s::Objectives {
    s::Objectives(
        names
            .iter()
            .map(|n| (n.clone(), o.metrics.get(n).copied().and_then(finite)))
            .collect(),
    )
}

/// summary.json's `strategy`: its kind and, for the surrogate, its settings.
pub(super) fn strategy_summary(strategy: &Strategy) -> StrategySummary {
    match strategy {
        Strategy::Exhaustive => StrategySummary::Exhaustive,
        Strategy::Surrogate(s) => StrategySummary::Surrogate {
            budget: s.budget,
            initial: s.initial,
            batch: s.batch,
            seed: s.seed,
            acquisition: s.acquisition,
            proposal: s.proposal,
        },
    }
}

/// summary.json, with `recommended` as its recommendation.
pub(super) fn summary(r: &Results<'_>, recommended: Option<Recommended>) -> Summary {
    let job = &r.job;
    let (problem, study) = (job.problem, job.study);
    let outcome = r.outcome;
    let a = &r.analyses;
    let c = &outcome.counts;
    let names = &r.choice.names;
    let pareto = outcome
        .front
        .iter()
        .map(|&i| {
            let r = &outcome.records[i].record;
            ParetoEntry {
                design: problem.short_spec(&r.design),
                types: r.design.long_types(),
                slots: r.design.long_slots(),
                objectives: objectives(&r.outcome, names),
            }
        })
        .collect();
    Summary {
        study: study.name.clone(),
        study_file: study.file.display().to_string(),
        units: crate::shared::units_note(study.unit_reading),
        unit_reading: study.unit_reading,
        engine_version: model::engine::ENGINE_VERSION.to_string(),
        objectives: names.clone(),
        strategy: strategy_summary(job.strategy),
        recommended,
        baseline: r.choice.baseline_idx.map(|i| {
            let b = &outcome.records[i].record.outcome;
            Baseline {
                design: "baseline".into(),
                objectives: objectives(b, names),
                feasible: b.is_feasible(),
            }
        }),
        pareto,
        hypervolume: outcome.hypervolume.as_ref().map(|h| Hypervolume {
            value: h.value,
            reference_point: h.reference_point.values().to_vec(),
            declared: h.declared,
        }),
        evaluations: EvaluationCounts {
            candidates: c.candidates,
            simulated: c.simulated,
            from_cache: c.from_cache,
            screened_by_surrogate: c.screened_by_surrogate,
            screened_by_constraints: c.screened_by_constraints,
            infeasible: c.infeasible,
            failed: c.failed,
        },
        termination: outcome.termination.clone(),
        rule: job.rule.clone(),
        robustness: a.robustness.as_ref().map(|rb| robustness(r, rb)),
        sensitivity: a
            .sensitivity
            .iter()
            .map(|row| sensitivity(r, row))
            .collect(),
        scatter: scatter(r),
        analysis_searches: AnalysisSearches {
            searches: a.counts.searches,
            simulated: a.counts.simulated,
            from_cache: a.counts.from_cache,
            failed_simulations: a.counts.failed,
            scatter_builds_simulated: a.scatter.iter().map(|r| r.builds - r.unbuildable.0).sum(),
        },
        // Set by the report step (`super::published`), which can fail.
        published_choice: None,
    }
}

/// summary.json's `robustness`.
fn robustness(r: &Results<'_>, rb: &RobustnessResult) -> Robustness {
    let problem = r.job.problem;
    let nominal_design = &r.analyses.nominal_design;
    Robustness {
        nominal: nominal_design.as_ref().map(|d| problem.short_spec(d)),
        samples: rb.samples,
        requested: rb.requested,
        resampled: rb.resampled,
        resample_reasons: rb.resample_reasons.clone(),
        same_share: finite(share(rb.same, rb.samples)),
        inputs: rb.inputs.clone(),
        alternatives: rb
            .alternatives
            .iter()
            .map(|(d, n)| RobustnessAlternative {
                design: d.as_ref().map(|d| problem.short_spec(d)),
                share: finite(share(*n, rb.samples)),
                count: *n,
                // Another layout of the recommendation's sprag types and counts.
                same_types_and_count: d.as_ref().zip(nominal_design.as_ref()).map(|(a, b)| {
                    a.long_types() == b.long_types() && a.long_count() == b.long_count()
                }),
            })
            .collect(),
        method: "each sample re-runs the whole search (static screening included) with every input drawn uniformly within its stated range; draws describing no valid clutch are drawn again and counted".into(),
    }
}

/// One row of summary.json's `sensitivity`.
fn sensitivity(r: &Results<'_>, row: &SensitivityRow) -> Sensitivity {
    let problem = r.job.problem;
    Sensitivity {
        parameter: row.input.key.clone(),
        unit: row.input.unit.clone(),
        nominal: row.input.nominal,
        low: row.input.low,
        high: row.input.high,
        source: row.input.source.clone(),
        calibrated: row.input.calibrated,
        answer_at_low: answer(problem, &row.at_low.answer),
        answer_at_high: answer(problem, &row.at_high.answer),
        flips_at: row.flips_at().map(|(v, _)| v),
        flips_to: row.flips_at().map(|(_, a)| answer(problem, a)),
        objectives_at_low: row.at_low.nominal_objectives.clone(),
        objectives_at_high: row.at_high.nominal_objectives.clone(),
    }
}

/// summary.json's `scatter`: the recommendation's builds, with the runner-up's.
fn scatter(r: &Results<'_>) -> Option<Scatter> {
    let (problem, study, seed) = (r.job.problem, r.job.study, r.job.seed);
    let (scatter, records, names) = (&r.analyses.scatter, &r.outcome.records, &r.choice.names);
    let entry = |r: &ScatterResult| ScatterEntry {
        design: problem.short_spec(&r.design),
        builds: r.builds,
        pass_share: finite(share(r.passed, r.builds)),
        // The scattered design is one the search evaluated (the pick or the runner-up).
        nominal: records
            .iter()
            .find(|rec| rec.record.design == r.design)
            .map(|rec| objectives(&rec.record.outcome, names))
            .unwrap_or_default(),
        objectives: r
            .objectives
            .iter()
            .map(|(n, v)| {
                let p = |q| finite(crate::decision::percentile(v, q));
                let percentiles = Percentiles {
                    p5: p(0.05),
                    p50: p(0.5),
                    p95: p(0.95),
                    values: v.len(),
                    build_values: v.iter().copied().filter(|x| x.is_finite()).collect(),
                };
                (n.clone(), percentiles)
            })
            .collect(),
        failures: r.failures.clone(),
    };
    let tolerance_mm = study.uncertainty.scatter_tolerance_m * 1e3;
    scatter.first().map(|first| Scatter {
        recommended: entry(first),
        tolerance_mm,
        distribution: format!(
            "each long sprag's Δ uniform within ±{tolerance_mm:.4} mm of its nominal value, independently (baseline sprags nominal: the Δ are measured against them); seed {seed}"
        ),
        runner_up: scatter.get(1).map(entry),
    })
}
