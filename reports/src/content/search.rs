//! The design-search section: evaluation counts, hypervolume, the Pareto plot and table, and
//! the infeasible or failed designs.

use std::collections::BTreeSet;

use super::*;
use crate::doc::strong;
use crate::input::EvaluationRow;
use crate::tables::pareto_order;

fn row_min_margin(r: &EvaluationRow) -> Option<f64> {
    r.margins
        .iter()
        .map(|m| m.margin)
        .filter(|m| m.is_finite())
        .min_by(|a, b| a.total_cmp(b))
}

pub(super) fn search_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let ev = &input.evaluations;
    let n_plotted = ev
        .iter()
        .filter(|r| {
            r.objectives
                .is_some_and(|o| o.engagement_time_s.is_finite() && o.peak_accel_rad_s2.is_finite())
        })
        .count();
    let mut blocks = vec![counts_table(input), hypervolume_para(input)];
    let bad = input.bad_pareto_indices();
    if !bad.is_empty() {
        blocks.push(Block::Notice(vec![t(format!(
            "Ignored Pareto indices that were out of range or repeated: {bad:?}."
        ))]));
    }
    if let Some(p) = find_plot(plots, "pareto.svg") {
        blocks.push(figure(p));
    }
    if n_plotted < ev.len() {
        blocks.push(Block::Para(vec![t(format!(
            "{} of {} designs are not plotted: screened, failed or without finite objectives.",
            ev.len() - n_plotted,
            ev.len()
        ))]));
    }
    blocks.push(front_table(input));
    blocks.extend(infeasible_table(input));
    section("search", "Design search and Pareto front", blocks)
}

/// The evaluation counts: what the search did with each candidate (rows that add up to the
/// candidates), then the evaluations table's feasible, failed and front designs.
fn counts_table(input: &ReportInput) -> Block {
    let ev = &input.evaluations;
    let c = &input.summary.evaluations;
    let front: BTreeSet<usize> = input.pareto_rows().into_iter().collect();
    let n_feasible = ev.iter().filter(|r| r.feasible && !r.failed).count();
    let n_failed = ev.iter().filter(|r| r.failed).count();
    let accounted =
        c.screened_by_constraints + c.screened_by_surrogate + c.simulated + c.from_cache;
    let mut rows: Vec<Vec<Cell>> = vec![
        vec![
            "candidates in the design space".into(),
            c.candidates.to_string().into(),
        ],
        vec![
            "… screened out by the static constraint checks (not simulated)".into(),
            c.screened_by_constraints.to_string().into(),
        ],
        vec![
            "… screened out by the surrogate (not simulated)".into(),
            c.screened_by_surrogate.to_string().into(),
        ],
        vec![
            "… simulated in this run".into(),
            c.simulated.to_string().into(),
        ],
        vec![
            "… read from the evaluation cache".into(),
            c.from_cache.to_string().into(),
        ],
    ];
    if accounted != c.candidates {
        rows.push(vec![
            "… not evaluated (the search stopped before them)".into(),
            c.candidates.saturating_sub(accounted).to_string().into(),
        ]);
    }
    rows.extend([
        vec![
            "simulated or cached designs violating a constraint".into(),
            c.infeasible.to_string().into(),
        ],
        vec![
            "designs in the evaluations table".into(),
            ev.len().to_string().into(),
        ],
        vec!["of which feasible".into(), n_feasible.to_string().into()],
        vec![
            "of which failed simulations".into(),
            n_failed.to_string().into(),
        ],
        vec!["on the Pareto front".into(), front.len().to_string().into()],
    ]);
    table(
        Some("Evaluation counts (the rows marked … add up to the candidates)"),
        &["count", "designs"],
        rows,
    )
}

/// The unit of an objective key, from its suffix.
fn key_unit(key: &str) -> &'static str {
    if key.ends_with("_rad_s2") {
        "rad/s²"
    } else if key.ends_with("_rad_s") {
        "rad/s"
    } else if key.ends_with("_s") {
        "s"
    } else if key.ends_with("_mm") {
        "mm"
    } else {
        "1"
    }
}

/// The objectives the hypervolume is over: the study's declared ones (the summary's, in the
/// reference point's order) when they match the reference point's dimension, else the first
/// ones of the report's three.
fn hypervolume_objectives(input: &ReportInput, n: usize) -> Vec<String> {
    match &input.summary.objectives {
        names if names.len() == n => names.clone(),
        _ => ["peak_accel_rad_s2", "engagement_time_s", "response_time_s"]
            .iter()
            .take(n)
            .map(|s| (*s).to_owned())
            .collect(),
    }
}

/// The front's hypervolume and its reference point, in the units of the objectives used.
fn hypervolume_para(input: &ReportInput) -> Block {
    match &input.summary.hypervolume {
        Some(h) => {
            let keys = hypervolume_objectives(input, h.reference_point.len());
            let units: Vec<&str> = keys.iter().map(|k| key_unit(k)).collect();
            let refp: Vec<String> = h
                .reference_point
                .iter()
                .zip(&units)
                .map(|(v, u)| format!("{} {u}", fmt::sig(*v)))
                .collect();
            let origin = if h.declared {
                "declared in the study"
            } else {
                "derived from the results"
            };
            Block::Para(vec![
                strong("Hypervolume: "),
                t(format!(
                    "{} {}, dominated by the front in the {} objectives ({}) up to the \
                     reference point ({}), {origin}.",
                    fmt::sig(h.value),
                    units.join(" · "),
                    keys.len(),
                    keys.iter()
                        .map(|k| crate::labels::metric_label(k))
                        .collect::<Vec<_>>()
                        .join(", "),
                    refp.join(", ")
                )),
            ])
        }
        None => Block::Para(vec![t("Hypervolume: not computed.")]),
    }
}

/// The Pareto front's table, by engagement time (a notice when it is empty).
fn front_table(input: &ReportInput) -> Block {
    let ev = &input.evaluations;
    let rec = input.recommended_design();
    let runner = input.runner_up();
    let order = pareto_order(input);
    if order.is_empty() {
        return Block::Notice(vec![t(
            "The Pareto front is empty: no feasible design was simulated.",
        )]);
    }
    table(
        Some("Pareto front (all simulated), by engagement time"),
        &[
            "design",
            "types",
            "slots",
            "long count",
            "Δ [mm]",
            "peak accel [rad/s²]",
            "t_e [ms]",
            "t_r [ms]",
            "Δω_max [rad/s]",
            "binding constraint",
            "min margin",
            "note",
        ],
        order
            .iter()
            .map(|&i| {
                let r = &ev[i];
                let o = r.objectives;
                let note = if Some(r.design.as_str()) == rec {
                    "recommended"
                } else if Some(r.design.as_str()) == runner {
                    "runner-up"
                } else {
                    ""
                };
                vec![
                    r.design.clone().into(),
                    r.types.clone().into(),
                    r.slots.clone().into(),
                    r.long_count.to_string().into(),
                    fmt::num(r.difference_mm, 3).into(),
                    fmt::opt(o.map(|o| o.peak_accel_rad_s2), 1).into(),
                    fmt::opt(o.map(|o| o.engagement_time_s * 1e3), 2).into(),
                    fmt::opt(o.map(|o| o.response_time_s * 1e3), 2).into(),
                    fmt::opt(r.max_speed_difference_rad_s, 2).into(),
                    r.binding_constraint.clone().unwrap_or_default().into(),
                    row_min_margin(r).map_or(Cell::plain(NA), margin_cell),
                    note.into(),
                ]
            })
            .collect(),
    )
}

/// The infeasible or failed designs, the first [`MAX_INFEASIBLE_LISTED`] of them (`None`:
/// there are none).
fn infeasible_table(input: &ReportInput) -> Option<Block> {
    let ev = &input.evaluations;
    let bad_rows: Vec<&EvaluationRow> = crate::tables::evaluation_order(input)
        .into_iter()
        .map(|i| &ev[i])
        .filter(|r| !r.feasible || r.failed)
        .collect();
    if bad_rows.is_empty() {
        return None;
    }
    let shown = bad_rows.len().min(MAX_INFEASIBLE_LISTED);
    let caption = if shown < bad_rows.len() {
        format!(
            "Infeasible or failed designs (first {shown} of {}; all in evaluations.csv)",
            bad_rows.len()
        )
    } else {
        "Infeasible or failed designs".to_owned()
    };
    Some(table(
        Some(&caption),
        &[
            "design",
            "long count",
            "Δ [mm]",
            "status",
            "binding constraint",
            "reason",
        ],
        bad_rows
            .iter()
            .take(shown)
            .map(|r| {
                vec![
                    r.design.clone().into(),
                    r.long_count.to_string().into(),
                    fmt::num(r.difference_mm, 3).into(),
                    Cell::check(if r.failed { "failed" } else { "infeasible" }, false),
                    r.binding_constraint.clone().unwrap_or_default().into(),
                    r.reason.clone().unwrap_or_default().into(),
                ]
            })
            .collect(),
    ))
}
