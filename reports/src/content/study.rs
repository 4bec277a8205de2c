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
            Some("Fitted parameters"),
            &["parameter", "value", "unit"],
            c.parameters
                .iter()
                .map(|p| {
                    vec![
                        p.name.clone().into(),
                        fmt::sig_trim(p.value, 6).into(),
                        p.unit.clone().into(),
                    ]
                })
                .collect(),
        ));
    }
    if c.residuals.is_empty() {
        blocks.push(Block::Para(vec![t("No residuals were reported.")]));
    } else {
        blocks.push(table(
            Some("Residuals of the fit (relative = (model − target) / target)"),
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
