//! The recommendation in words: every `why` sentence from the results, the study file or the
//! calibration (the rule, its stages, what decided, the baseline, the closest constraint, the
//! strict-front pick, the runner-up, robustness and sensitivity), and its summary.json entry.

use std::collections::BTreeSet;

use optimizer::clutch::design::Design;
use optimizer::problem::Outcome;
use reports::input as ri;
use reports::schema::{self as summary_types, ResidualMax, StrictFrontPick, finite};

use super::Results;
use super::convert::{objective_residual_max, run_summary};
use super::summary::objectives;
use super::text::{
    answer, capitalise, constraint_label, decision_sentence, fmt_value, metric_label, pct,
    rule_text, share_text, value_text,
};

/// The recommendation as the report and summary.json state it.
pub(super) struct Recommended {
    /// The `why` sentences.
    pub why: Vec<String>,
    /// The recommended design's run summary for the report.
    pub summary: Option<ri::RunSummary>,
    /// summary.json's `recommended` (`None` without a feasible design), the runner-up in it.
    pub entry: Option<summary_types::Recommended>,
}

/// The recommendation and its reasons.
pub(super) fn recommend(r: &Results<'_>) -> Recommended {
    let job = &r.job;
    let (problem, study, rule) = (job.problem, job.study, job.rule);
    let outcome = r.outcome;
    let choice = &r.choice;
    let calibration = &r.calibration;
    let names = &choice.names;
    let (chosen_idx, runner_idx, eps) = (choice.chosen_idx, choice.runner_idx, choice.eps);
    let (selection, pool, equivalents) = (&choice.selection, &choice.pool, &choice.equivalents);
    let base_o = choice
        .baseline_idx
        .map(|i| &outcome.records[i].record.outcome);
    let spec_of = |i: usize| problem.short_spec(&outcome.records[i].record.design);
    let front_set: BTreeSet<usize> = outcome.front.iter().copied().collect();
    let residual_max = calibration
        .as_ref()
        .and_then(|(v, _)| objective_residual_max(v, &choice.names));
    let mut why = Vec::new();
    let mut rec_summary = None;
    let mut entry = None;
    let mut runner_up_spec = None;
    if let (Some(sel), Some(ci)) = (&selection, chosen_idx) {
        let rec = &outcome.records[ci].record;
        let o = &rec.outcome;
        let spec = problem.short_spec(&rec.design);
        why.push(format!(
            "Rule (declared in {} before the run): {}. It chooses among the {} feasible designs within {:.1} % of the Pareto front in every objective (an ε-approximate front with the rule's own tolerance).",
            study.file.display(),
            rule_text(rule),
            pool.len(),
            100.0 * eps
        ));
        for st in &sel.explanation.stages {
            why.push(format!(
                "{}: best {}, designs up to {} kept ({}).",
                capitalise(&metric_label(&st.objective)),
                value_text(&st.objective, st.best),
                value_text(&st.objective, st.threshold),
                st.survivors.len()
            ));
        }
        why.push(decision_sentence(
            &sel.explanation.decided_by,
            sel.runner_up.map(spec_of).as_deref(),
        ));
        if !equivalents.is_empty() {
            why.push(format!(
                "Equivalent layouts (same types and counts, identical results): {}.",
                equivalents
                    .iter()
                    .map(|&i| spec_of(i))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if let Some(b) = base_o {
            for n in names {
                if let (Some(x), Some(y)) = (o.metrics.get(n), b.metrics.get(n)) {
                    why.push(format!(
                        "{}: {} against the baseline's {} ({}).",
                        capitalise(&metric_label(n)),
                        value_text(n, *x),
                        value_text(n, *y),
                        pct(*x, *y)
                    ));
                }
            }
        }
        if let Some(bc) = o.binding_constraint() {
            why.push(format!(
                "Closest constraint: {} with margin {:.4} ({}).",
                constraint_label(&bc.name),
                bc.margin,
                bc.reason
            ));
        }
        let strict_pick = strict_front(r, o, ci, residual_max.as_ref(), &mut why);
        if let Some(ri_) = runner_idx {
            let ru = &outcome.records[ri_].record;
            let rs = problem.short_spec(&ru.design);
            why.push(format!(
                "Runner-up (the rule's pick among the feasible designs of another sprag type or count): {rs}, {} long sprag(s) of type {}; {}.",
                ru.design.long_count(),
                ru.design.long_types().join("+"),
                names
                    .iter()
                    .filter_map(|n| Some(format!("{} {}", metric_label(n), value_text(n, *ru.outcome.metrics.get(n)?))))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            runner_up_spec = Some(rs);
        }
        analysis_sentences(r, &spec, &rec.design, &mut why);
        rec_summary = Some(run_summary(problem, &rec.design, o));
        entry = Some(summary_types::Recommended {
            design: spec,
            explicit: rec.design.explicit_spec(),
            types: rec.design.long_types(),
            slots: rec.design.long_slots(),
            long_count: rec.design.long_count(),
            objectives: objectives(o, names),
            margins: o
                .constraints
                .iter()
                .map(|c| (c.name.clone(), finite(c.margin)))
                .collect(),
            why: why.clone(),
            runner_up: runner_up_spec,
            equivalents: equivalents.iter().map(|&i| spec_of(i)).collect(),
            on_strict_front: front_set.contains(&ci),
            strict_front_pick: strict_pick,
        });
    }
    Recommended {
        why,
        summary: rec_summary,
        entry,
    }
}

/// The strict-front pick beside the rule's pick, against the model's resolution: its
/// sentence and its summary.json entry.
fn strict_front(
    r: &Results<'_>,
    o: &Outcome,
    ci: usize,
    residual_max: Option<&(f64, String)>,
    why: &mut Vec<String>,
) -> Option<StrictFrontPick> {
    let problem = r.job.problem;
    let outcome = r.outcome;
    let names = &r.choice.names;
    let spec_of = |i: usize| problem.short_spec(&outcome.records[i].record.design);
    let si = r.choice.strict_pick?;
    let so = &outcome.records[si].record.outcome;
    let diffs: Vec<(String, f64)> = names
        .iter()
        .filter_map(|n| {
            let (x, y) = (o.metrics.get(n)?, so.metrics.get(n)?);
            Some((n.clone(), 100.0 * (x / y - 1.0)))
        })
        .collect();
    if si == ci {
        why.push(
            "The same rule applied to the strict Pareto front picks the same design.".to_string(),
        );
    } else {
        let resolution = format!(
            "the engine's relative integration tolerance is {:.0e}{}",
            problem.solver.rtol,
            residual_max
                .map(|(r, n)| format!(
                    " and the calibration residuals reach {:.1} % ({})",
                    100.0 * r,
                    metric_label(n)
                ))
                .unwrap_or_default()
        );
        why.push(format!(
            "The same rule applied to the strict Pareto front picks {} ({} long sprags); the recommendation differs from it by {} — {resolution}.",
            spec_of(si),
            outcome.records[si].record.design.long_count(),
            diffs
                .iter()
                .map(|(n, d)| format!("{d:+.2} % in {}", metric_label(n)))
                .collect::<Vec<_>>()
                .join(", "),
        ));
    }
    Some(StrictFrontPick {
        design: spec_of(si),
        objectives: objectives(so, names),
        difference_percent: diffs.iter().map(|(n, d)| (n.clone(), finite(*d))).collect(),
        engine_rtol: problem.solver.rtol,
        calibration_residual_max: residual_max.map(|(r, n)| ResidualMax {
            relative: *r,
            quantity: n.clone(),
        }),
    })
}

/// The robustness and sensitivity sentences of the recommendation `spec` (`design`).
fn analysis_sentences(r: &Results<'_>, spec: &str, design: &Design, why: &mut Vec<String>) {
    let problem = r.job.problem;
    let a = &r.analyses;
    let (robustness, sensitivity, nominal_design) =
        (&a.robustness, &a.sensitivity, &a.nominal_design);
    if let Some(r) = &robustness {
        why.push(format!(
            "Robustness: in {} of {} samples ({}) the whole search, static screening included, recommends {spec} again, with the {} inputs drawn within their stated ranges{}{}.",
            r.same,
            r.samples,
            share_text(r.same, r.samples),
            r.inputs.len(),
            if r.alternatives.is_empty() {
                String::new()
            } else {
                format!(
                    "; otherwise {}",
                    r.alternatives
                        .iter()
                        .map(|(d, n)| format!(
                            "{}{} in {n}",
                            summary_types::Answer::from_design(d.as_ref().map(|d| problem.short_spec(d))).short(),
                            if d.as_ref().is_some_and(|d| d.long_types() == design.long_types() && d.long_count() == design.long_count()) {
                                " (another layout of the same types and count)"
                            } else {
                                ""
                            }
                        ))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
            if r.resampled > 0 {
                format!(
                    "; {} draws described no valid clutch and were drawn again ({})",
                    r.resampled,
                    r.resample_reasons.iter().map(|(k, n)| format!("{n}× {k}")).collect::<Vec<_>>().join("; ")
                )
            } else {
                String::new()
            }
        ));
    }
    // Every input whose range holds another answer at one end or both: with the value
    // where it changes when bisection located it (the other end a valid clutch).
    let nominal_answer = nominal_design.clone().map(crate::decision::Answer::Design);
    let flips: Vec<String> = sensitivity
        .iter()
        .filter_map(|row| {
            if let Some((v, to)) = row.flips_at() {
                return Some(format!(
                    "{} at {} {} (to {})",
                    row.input.key,
                    fmt_value(v),
                    row.input.unit,
                    answer(problem, to).short()
                ));
            }
            let ends: Vec<String> = [("low", &row.at_low), ("high", &row.at_high)]
                .into_iter()
                .filter(|(_, a)| Some(&a.answer) != nominal_answer.as_ref())
                .map(|(end, a)| format!("{} at its {end} end", answer(problem, &a.answer).short()))
                .collect();
            (!ends.is_empty()).then(|| format!("{}: {}", row.input.key, ends.join(", ")))
        })
        .collect();
    if !sensitivity.is_empty() {
        why.push(if flips.is_empty() {
            format!(
                "Sensitivity: none of the {} inputs changes the recommendation anywhere in its stated range.",
                sensitivity.len()
            )
        } else {
            format!(
                "Sensitivity: {} of the {} inputs give another answer within their stated ranges: {}.",
                flips.len(),
                sensitivity.len(),
                flips.join("; ")
            )
        });
    }
}
