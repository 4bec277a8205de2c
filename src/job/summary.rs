//! summary.json: the run's machine-readable result (study, strategy, recommendation,
//! baseline, Pareto front, hypervolume, evaluation counts, rule, robustness, sensitivity,
//! scatter and the analyses' search counts), built from the results of the steps.

use optimizer::problem::Outcome;
use optimizer::search::Strategy;

use super::Results;
use super::text::{answer_spec, answer_text, finite_json, share};

/// Objective values as a JSON object.
pub(super) fn objectives_json(o: &Outcome) -> serde_json::Value {
    serde_json::json!({
        "peak_accel_rad_s2": o.metrics.get("peak_accel_rad_s2"),
        "engagement_time_s": o.metrics.get("engagement_time_s"),
        "response_time_s": o.metrics.get("response_time_s"),
    })
}

/// summary.json's `strategy`: its kind and, for the surrogate, its settings.
pub(super) fn strategy_json(strategy: &Strategy) -> serde_json::Value {
    match strategy {
        Strategy::Exhaustive => serde_json::json!({"kind": "exhaustive"}),
        Strategy::Surrogate(s) => {
            serde_json::json!({"kind": "surrogate", "budget": s.budget, "initial": s.initial, "batch": s.batch, "seed": s.seed})
        }
    }
}

/// summary.json, with `rec_json` as its `recommended`.
pub(super) fn summary_json(r: &Results<'_>, rec_json: &serde_json::Value) -> serde_json::Value {
    let job = &r.job;
    let (problem, study, strategy, seed) = (job.problem, job.study, job.strategy, job.seed);
    let outcome = r.outcome;
    let base_o = r
        .choice
        .baseline_idx
        .map(|i| &outcome.records[i].record.outcome);
    let a = &r.analyses;
    let (robustness, sensitivity, scatter, nominal_design) =
        (&a.robustness, &a.sensitivity, &a.scatter, &a.nominal_design);
    let analysis_counts = a.counts;
    let robustness_json = robustness.as_ref().map(|r| {
        serde_json::json!({
            "nominal": nominal_design.as_ref().map(|d| problem.short_spec(d)),
            "samples": r.samples,
            "requested": r.requested,
            "resampled": r.resampled,
            "resample_reasons": r.resample_reasons,
            "same_share": share(r.same, r.samples),
            "inputs": r.inputs,
            "alternatives": r.alternatives.iter().map(|(d, n)| serde_json::json!({
                "design": d.as_ref().map(|d| problem.short_spec(d)),
                "share": share(*n, r.samples),
                "count": n,
                // Another layout of the recommendation's sprag types and counts.
                "same_types_and_count": d.as_ref().zip(nominal_design.as_ref()).map(|(a, b)| a.long_types() == b.long_types() && a.long_count() == b.long_count()),
            })).collect::<Vec<_>>(),
            "method": "each sample re-runs the whole search (static screening included) with every input drawn uniformly within its stated range; draws describing no valid clutch are drawn again and counted",
        })
    });
    let sensitivity_json: Vec<serde_json::Value> = sensitivity
        .iter()
        .map(|row| {
            let note = |a: &crate::decision::Answered| match &a.answer {
                crate::decision::Answer::Design(_) => serde_json::Value::Null,
                other => serde_json::json!(answer_text(problem, other)),
            };
            serde_json::json!({
                "parameter": row.input.key,
                "unit": row.input.unit,
                "nominal": row.input.nominal,
                "low": row.input.low,
                "high": row.input.high,
                "source": row.input.source,
                "calibrated": row.input.calibrated,
                "recommended_at_low": answer_spec(problem, &row.at_low.answer),
                "recommended_at_high": answer_spec(problem, &row.at_high.answer),
                "note_at_low": note(&row.at_low),
                "note_at_high": note(&row.at_high),
                "flips_at": row.flips_at().map(|(v, _)| v),
                "flips_to": row.flips_at().map(|(_, a)| answer_text(problem, a)),
                "objectives_at_low": row.at_low.nominal_objectives,
                "objectives_at_high": row.at_high.nominal_objectives,
            })
        })
        .collect();
    let scatter_entry = |r: &crate::decision::ScatterResult| {
        serde_json::json!({
            "design": problem.short_spec(&r.design),
            "builds": r.builds,
            "pass_share": share(r.passed, r.builds),
            "objectives": r.objectives.iter().map(|(n, v)| (n.clone(), serde_json::json!({
                "p5": finite_json(crate::decision::percentile(v, 0.05)),
                "p50": finite_json(crate::decision::percentile(v, 0.5)),
                "p95": finite_json(crate::decision::percentile(v, 0.95)),
                "values": v.len(),
            }))).collect::<serde_json::Map<_, _>>(),
            "failures": r.failures,
        })
    };
    let scatter_json = scatter.first().map(|first| {
        let mut v = scatter_entry(first);
        v["tolerance_mm"] = serde_json::json!(study.uncertainty.scatter_tolerance_m * 1e3);
        v["distribution"] = serde_json::json!(format!(
            "each long sprag's Δ uniform within ±{:.4} mm of its nominal value, independently (baseline sprags nominal: the Δ are measured against them); seed {seed}",
            study.uncertainty.scatter_tolerance_m * 1e3
        ));
        v["runner_up"] = scatter.get(1).map(scatter_entry).unwrap_or(serde_json::Value::Null);
        v
    });
    let pareto_json: Vec<serde_json::Value> = outcome
        .front
        .iter()
        .map(|&i| {
            let r = &outcome.records[i].record;
            serde_json::json!({
                "design": problem.short_spec(&r.design),
                "types": r.design.long_types(),
                "slots": r.design.long_slots(),
                "objectives": objectives_json(&r.outcome),
            })
        })
        .collect();
    let c = &outcome.counts;
    serde_json::json!({
        "study": study.name,
        "study_file": study.file.display().to_string(),
        "units": crate::shared::units_note(study.unit_reading),
        "unit_reading": study.unit_reading.tag(),
        "engine_version": model::engine::ENGINE_VERSION,
        "strategy": strategy_json(strategy),
        "recommended": rec_json.clone(),
        "baseline": base_o.map(|b| serde_json::json!({"design": "baseline", "objectives": objectives_json(b), "feasible": b.is_feasible()})),
        "pareto": pareto_json,
        "hypervolume": outcome.hypervolume.as_ref().map(|h| serde_json::json!({"value": h.value, "reference_point": h.reference_point.values(), "declared": h.declared})),
        "evaluations": {
            "candidates": c.candidates,
            "simulated": c.simulated,
            "from_cache": c.from_cache,
            "screened_by_surrogate": c.screened_by_surrogate,
            "screened_by_constraints": c.screened_by_constraints,
            "infeasible": c.infeasible,
            "failed": c.failed,
        },
        "termination": format!("{:?}", outcome.termination),
        "rule": study.rule,
        "robustness": robustness_json,
        "sensitivity": sensitivity_json,
        "scatter": scatter_json,
        "analysis_searches": {
            "searches": analysis_counts.0,
            "simulated": analysis_counts.1,
            "from_cache": analysis_counts.2,
            "scatter_builds_simulated": scatter.iter().map(|r| r.builds - r.unbuildable.0).sum::<usize>(),
        },
    })
}
