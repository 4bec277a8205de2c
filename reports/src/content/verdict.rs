//! The verdict box at the top of the report: the pick, what decided it, the strict-front
//! pick, the designs the model cannot tell apart from it, robustness, the scatter's effect
//! and the closest constraint, each with a link to the section that shows the details. Every
//! finding is read from the typed input ([`crate::assess`] for the derived ones).

use super::*;
use crate::assess::{Indistinguishable, ScatterEffect, indistinguishable, scatter_effect};
use crate::doc::{Span, VerdictRow, strong};

/// Longest list of SPECs spelled out in one finding; the rest are counted.
const MAX_LISTED: usize = 8;

fn row(label: &str, text: Vec<Span>, section_id: &str, section_title: &str) -> VerdictRow {
    VerdictRow {
        label: label.into(),
        text,
        section_id: section_id.into(),
        section_title: section_title.into(),
    }
}

/// `specs` as a comma-separated list, at most [`MAX_LISTED`] of them, the rest counted.
pub(super) fn spec_list(specs: &[String]) -> String {
    let mut s = specs
        .iter()
        .take(MAX_LISTED)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if specs.len() > MAX_LISTED {
        s.push_str(&format!(" and {} more", specs.len() - MAX_LISTED));
    }
    s
}

/// A relative difference as a percentage with enough digits to be told from zero.
pub(crate) fn rel_pct(v: f64) -> String {
    let p = 100.0 * v;
    if p == 0.0 {
        "0 %".into()
    } else if p.abs() >= 0.1 {
        format!("{p:.2} %")
    } else if p.abs() >= 0.001 {
        format!("{p:.3} %")
    } else {
        format!("{p:.1e} %")
    }
}

fn pick_row(input: &ReportInput, rec: &str) -> VerdictRow {
    let mut text = vec![strong(rec.to_owned())];
    if let Some(r) = input.evaluations.iter().find(|r| r.design == rec) {
        text.push(t(format!(
            ": {} long sprag(s) of type {}",
            r.long_count, r.types
        )));
        if let Some(o) = r.objectives {
            text.push(t(format!(
                "; peak outer-ring acceleration {} rad/s², engagement time {} ms, response \
                 time {} ms",
                fmt::num(o.peak_accel_rad_s2, 1),
                ms(o.engagement_time_s),
                ms(o.response_time_s)
            )));
        }
        text.push(t("."));
    }
    row("Pick", text, "recommendation", "Recommendation")
}

fn strict_row(input: &ReportInput, rec: &str) -> Option<VerdictRow> {
    let entry = input.summary.recommended.as_ref()?;
    let text = match &entry.strict_front_pick {
        None => vec![t(
            "the rule picks nothing on the strict Pareto front (zero tolerance).",
        )],
        Some(sp) if sp.design == rec => vec![t(format!(
            "{rec} as well: with zero tolerance (the strict Pareto front) the rule picks the \
             same design."
        ))],
        Some(sp) => {
            let diffs: Vec<String> = sp
                .difference_percent
                .iter()
                .filter_map(|(k, d)| {
                    Some(format!(
                        "{:+.2e} % in {}",
                        (*d)?,
                        crate::labels::metric_label(k)
                    ))
                })
                .collect();
            vec![
                t("with zero tolerance the rule picks "),
                strong(sp.design.clone()),
                t(format!(
                    "; {rec} differs from it by {}.",
                    if diffs.is_empty() {
                        "an unknown amount".to_owned()
                    } else {
                        diffs.join(", ")
                    }
                )),
            ]
        }
    };
    Some(row(
        "Strict-front pick",
        text,
        "search",
        "Design search and Pareto front",
    ))
}

fn resolution_row(d: &Indistinguishable) -> VerdictRow {
    let mut text = Vec::new();
    if d.within_engine.is_empty() {
        text.push(t(format!(
            "no other feasible design lies within the engine's relative tolerance ({}) of \
             the pick in every objective",
            fmt::sig(d.engine_rtol)
        )));
    } else {
        text.push(t(format!(
            "{} design(s) lie within the engine's relative tolerance ({}) in every objective: ",
            d.within_engine.len(),
            fmt::sig(d.engine_rtol)
        )));
        text.push(strong(spec_list(&d.within_engine)));
    }
    match d.calibration_residual {
        Some(c) => text.push(t(format!(
            "; {} within the largest calibration residual on the study's objectives ({}, {}){}",
            d.within_calibration.len(),
            rel_pct(c),
            d.calibration_quantity.as_deref().unwrap_or("unnamed"),
            if d.within_calibration.len() > d.within_engine.len() {
                format!(": {}", spec_list(&d.within_calibration))
            } else {
                String::new()
            }
        ))),
        None => text.push(t("; the model is not calibrated, so no residual is known")),
    }
    if let Some((n, dist)) = &d.nearest {
        text.push(t(format!(
            ". Nearest other feasible design: {n}, {} away in its furthest objective.",
            rel_pct(*dist)
        )));
    } else {
        text.push(t("."));
    }
    row(
        "Within the model's resolution",
        text,
        "calibration",
        "Calibration",
    )
}

fn robustness_row(input: &ReportInput, rec: &str) -> VerdictRow {
    let text = match &input.summary.robustness {
        Some(rb) if rb.samples > 0 => {
            let same_share = rb.same_share.unwrap_or(f64::NAN);
            let same = (same_share * rb.samples as f64).round() as usize;
            let mut v = vec![
                strong(format!("{same} of {} samples", rb.samples)),
                t(format!(
                    " ({}) recommend {rec} again, each a whole search with {} inputs drawn \
                     within their stated ranges",
                    fmt::pct(same_share),
                    rb.inputs.len()
                )),
            ];
            if let Some(a) = rb.alternatives.iter().max_by_key(|a| a.count) {
                v.push(t(format!(
                    "; most often instead: {} ({} samples)",
                    a.answer().short(),
                    a.count
                )));
            }
            v.push(t("."));
            v
        }
        Some(_) => vec![t("no valid robustness sample was drawn.")],
        None => vec![t("not assessed.")],
    };
    row("Robustness", text, "recommendation", "Recommendation")
}

fn scatter_row(e: Option<&ScatterEffect>) -> VerdictRow {
    let Some(e) = e else {
        return row(
            "Manufacturing scatter",
            vec![t("not run.")],
            "scatter",
            "Manufacturing scatter",
        );
    };
    let p = &e.pick;
    let mut text = vec![t(format!(
        "{} builds of {}: {} 5–95 % {}–{} {}",
        p.builds,
        p.design,
        e.objective,
        fmt::sig_trim(p.p5, 5),
        fmt::sig_trim(p.p95, 5),
        e.unit
    ))];
    if let (Some(n), Some(s)) = (p.nominal, p.spread_rel) {
        text.push(t(format!(
            " (nominal {}; up to {} away, {} the rule's {} tolerance)",
            fmt::sig_trim(n, 5),
            rel_pct(s),
            if p.exceeds_tolerance {
                "outside"
            } else {
                "within"
            },
            rel_pct(e.tolerance_rel)
        )));
    }
    text.push(t(format!(
        ", {} pass every constraint. ",
        fmt::pct(p.pass_share)
    )));
    match (&e.runner_up, e.pick_survives) {
        (Some(ru), Some(true)) => text.push(strong(format!(
            "The pick survives scatter: its builds' median stays within the tolerance of \
             {}'s ({}).",
            ru.design,
            fmt::sig_trim(ru.p50, 5)
        ))),
        (Some(ru), Some(false)) => text.push(strong(format!(
            "The pick does not survive scatter: its builds' median {} is more than the \
             tolerance above {}'s {}, so judged on the builds the rule would rank {} first.",
            fmt::sig_trim(p.p50, 5),
            ru.design,
            fmt::sig_trim(ru.p50, 5),
            ru.design
        ))),
        _ => text.push(t("No runner-up scatter to compare the rank with.")),
    }
    row(
        "Manufacturing scatter",
        text,
        "scatter",
        "Manufacturing scatter",
    )
}

fn constraint_row(input: &ReportInput) -> Option<VerdictRow> {
    let c = input.decision.as_ref()?.closest_constraint.as_ref()?;
    let mut text = vec![
        strong(c.name.clone()),
        t(format!(", margin {}", fmt::num(c.margin, 4))),
    ];
    if !c.detail.is_empty() {
        text.push(t(format!(" ({})", c.detail)));
    }
    text.push(t("."));
    Some(row(
        "Closest constraint",
        text,
        "recommendation",
        "Recommendation",
    ))
}

/// The verdict box (`None` without a recommendation: the search section says why).
pub(super) fn verdict_block(input: &ReportInput) -> Block {
    let Some(rec) = input.recommended_design() else {
        return Block::Verdict {
            id: "verdict".into(),
            title: "Verdict".into(),
            rows: vec![row(
                "Pick",
                vec![strong("none"), t(": the rule found no feasible design.")],
                "recommendation",
                "Recommendation",
            )],
        };
    };
    let mut rows = vec![pick_row(input, rec)];
    if let Some(d) = &input.decision {
        rows.push(row(
            "Decided by",
            vec![t(format!("{} (Rule: {}.)", d.decided_by, input.study.rule))],
            "recommendation",
            "Recommendation",
        ));
    }
    rows.extend(strict_row(input, rec));
    if let Some(d) = indistinguishable(input) {
        rows.push(resolution_row(&d));
    }
    rows.push(robustness_row(input, rec));
    rows.push(scatter_row(scatter_effect(input).as_ref()));
    rows.extend(constraint_row(input));
    if let Some(text) = super::published::published_row_text(input) {
        rows.push(row(
            "Source study's choice",
            text,
            "study-designs",
            "The source study's designs, predicted",
        ));
    }
    Block::Verdict {
        id: "verdict".into(),
        title: "Verdict".into(),
        rows,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_finding_links_to_a_section_of_the_report() {
        let input = ReportInput::example();
        let plots = crate::plots::render_all(&input);
        let doc = build(&input, &plots, &[]);
        let ids: Vec<&str> = doc
            .blocks
            .iter()
            .filter_map(|b| match b {
                Block::Section { id, .. } => Some(id.as_str()),
                _ => None,
            })
            .collect();
        let Block::Verdict { rows, .. } = &doc.blocks[0] else {
            panic!("the verdict is the document's first block");
        };
        let labels: Vec<&str> = rows.iter().map(|r| r.label.as_str()).collect();
        for expected in [
            "Pick",
            "Decided by",
            "Strict-front pick",
            "Within the model's resolution",
            "Robustness",
            "Manufacturing scatter",
            "Closest constraint",
            "Source study's choice",
        ] {
            assert!(labels.contains(&expected), "{expected} in {labels:?}");
        }
        for r in rows {
            assert!(
                ids.contains(&r.section_id.as_str()),
                "{}: links to {} which is no section",
                r.label,
                r.section_id
            );
        }
    }

    #[test]
    fn without_a_recommendation_the_verdict_says_so() {
        let mut input = ReportInput::example();
        input.recommendation = None;
        input.recommended = None;
        let Block::Verdict { rows, .. } = verdict_block(&input) else {
            panic!("a verdict block");
        };
        assert_eq!(rows.len(), 1);
        assert!(matches!(&rows[0].text[0], Span::Strong(s) if s == "none"));
    }
}
