//! The study section (name, file, unit reading, strategy, rule), the calibration with its
//! residuals, and the assumptions.

use super::*;
use crate::doc::strong;

pub(super) fn study_section(input: &ReportInput) -> Block {
    let s = &input.study;
    let mut blocks = Vec::new();
    if !s.description.trim().is_empty() {
        blocks.push(Block::Para(vec![t(s.description.clone())]));
    }
    blocks.push(table(
        None,
        &["item", "value"],
        vec![
            vec!["study".into(), s.name.clone().into()],
            vec!["study file".into(), s.file.clone().into()],
            vec!["search strategy".into(), s.strategy.clone().into()],
            vec!["seed".into(), s.seed.to_string().into()],
            vec![
                "selection rule (declared before the run)".into(),
                s.rule.clone().into(),
            ],
            vec!["unit reading".into(), s.unit_reading.clone().into()],
        ],
    ));
    blocks.push(Block::Notice(vec![
        strong("Unit reading: "),
        t(s.unit_reading.clone()),
        t(
            ". Every speed (rad/s) and acceleration (rad/s²) in this report, its tables and \
           plots is under this reading; the source study's own figures are compared under \
           the same reading.",
        ),
    ]));
    section("study", "Study", blocks)
}

pub(super) fn calibration_section(input: &ReportInput) -> Block {
    let Some(c) = &input.study.calibration else {
        return section(
            "calibration",
            "Calibration",
            vec![Block::Para(vec![t(
                "No calibration was used: the model parameters are as given in the study file.",
            )])],
        );
    };
    let mut blocks = vec![Block::Para(vec![
        strong("Objective: "),
        t(c.objective.clone()),
        t(". "),
        strong("Optimiser: "),
        t(c.optimiser.clone()),
        t("."),
    ])];
    if c.parameters.is_empty() {
        blocks.push(Block::Para(vec![t("No fitted parameters were reported.")]));
    } else {
        blocks.push(table(
            Some("Fitted parameters (bounds: the stated physical range; relative std: from the fit's covariance)"),
            &["parameter", "value", "unit", "lower bound", "upper bound", "at a bound", "relative std"],
            c.parameters
                .iter()
                .map(|p| {
                    vec![
                        p.name.clone().into(),
                        fmt::sig_trim(p.value, 6).into(),
                        p.unit.clone().into(),
                        p.bounds
                            .map(|b| fmt::sig_trim(b.0, 4))
                            .unwrap_or_else(|| "–".into())
                            .into(),
                        p.bounds
                            .map(|b| fmt::sig_trim(b.1, 4))
                            .unwrap_or_else(|| "–".into())
                            .into(),
                        p.at_bound.clone().unwrap_or_else(|| "no".into()).into(),
                        fmt::signed_pct_with(p.relative_std, 1)
                            .trim_start_matches('+')
                            .to_string()
                            .into(),
                    ]
                })
                .collect(),
        ));
        let mut words = Vec::new();
        if let Some(d) = c.degrees_of_freedom {
            words.push(format!(
                "{} targets, {} free parameters: {d} residual degrees of freedom.",
                c.residuals.len(),
                c.parameters.len()
            ));
        }
        if let Some(id) = &c.identifiability {
            words.push(format!("Identifiability: {id}."));
        }
        if !words.is_empty() {
            blocks.push(Block::Para(vec![t(words.join(" "))]));
        }
    }
    if c.residuals.is_empty() {
        blocks.push(Block::Para(vec![t("No residuals were reported.")]));
    } else {
        blocks.push(table(
            Some("Residuals of the fit (a baseline value: (model − target) / target; a long type's change against the baseline: model change − study change)"),
            &["quantity", "target", "model", "unit", "relative"],
            c.residuals
                .iter()
                .map(|r| {
                    vec![
                        r.name.clone().into(),
                        fmt::sig_trim(r.target, 6).into(),
                        fmt::sig_trim(r.model, 6).into(),
                        r.unit.clone().into(),
                        fmt::signed_pct_with(Some(r.relative).filter(|v| v.is_finite()), 2).into(),
                    ]
                })
                .collect(),
        ));
    }
    if !c.leave_one_out.is_empty() {
        blocks.push(table(
            Some("Leave one type out: each type's targets predicted by a fit without it"),
            &[
                "target",
                "study change",
                "predicted change",
                "error (points)",
            ],
            c.leave_one_out
                .iter()
                .map(|r| {
                    vec![
                        r.name.clone().into(),
                        fmt::signed_pct_with(Some(r.study_change), 1).into(),
                        fmt::signed_pct_with(Some(r.predicted_change), 1).into(),
                        format!("{:+.1}", 100.0 * (r.predicted_change - r.study_change)).into(),
                    ]
                })
                .collect(),
        ));
    }
    section("calibration", "Calibration", blocks)
}

pub(super) fn assumptions_section(input: &ReportInput) -> Block {
    let a = &input.study.assumptions;
    let blocks = if a.is_empty() {
        vec![Block::Para(vec![t("No assumptions were declared.")])]
    } else {
        vec![Block::List(a.iter().map(|x| vec![t(x.clone())]).collect())]
    };
    section("assumptions", "Assumptions", blocks)
}
