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

/// The evaluation counts of the search and of the evaluations table.
fn counts_table(input: &ReportInput) -> Block {
    let ev = &input.evaluations;
    let c = input.evaluation_counts;
    let front: BTreeSet<usize> = input.pareto_rows().into_iter().collect();
    let n_feasible = ev.iter().filter(|r| r.feasible && !r.failed).count();
    let n_failed = ev.iter().filter(|r| r.failed).count();
    table(
        Some("Evaluation counts"),
        &["count", "value"],
        vec![
            vec![
                "simulated in this run".into(),
                c.simulated.to_string().into(),
            ],
            vec![
                "read from the evaluation cache".into(),
                c.from_cache.to_string().into(),
            ],
            vec![
                "screened out by the surrogate (not simulated)".into(),
                c.screened_by_surrogate.to_string().into(),
            ],
            vec!["infeasible".into(), c.infeasible.to_string().into()],
            vec![
                "designs in evaluations table".into(),
                ev.len().to_string().into(),
            ],
            vec!["of which feasible".into(), n_feasible.to_string().into()],
            vec![
                "of which failed simulations".into(),
                n_failed.to_string().into(),
            ],
            vec!["on the Pareto front".into(), front.len().to_string().into()],
        ],
    )
}

/// The front's hypervolume and its reference point.
fn hypervolume_para(input: &ReportInput) -> Block {
    match &input.hypervolume {
        Some(h) => {
            let refp: Vec<String> = h.reference_point.iter().map(|v| fmt::sig(*v)).collect();
            Block::Para(vec![
                strong("Hypervolume: "),
                t(format!(
                    "{} (rad/s² · s · s), dominated by the front up to the reference point \
                     (peak_accel_rad_s2, engagement_time_s, response_time_s) = ({}).",
                    fmt::sig(h.value),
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
    let runner = input.runner_up.as_deref();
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
