//! The report's content: what a design review needs, built as a [`Document`] from a
//! [`ReportInput`] and the rendered plots. `report.md` and `report.html` are both rendered
//! from this one document.
//!
//! Order: study and unit reading, calibration and residuals, assumptions, statics per type
//! with pass/fail per constraint, the design search (evaluation counts, hypervolume, Pareto
//! plot and table, infeasible designs), ring speeds and acceleration (baseline vs
//! recommended), per-sprag forces, lift-off bands, the recommendation (rule, reasons,
//! margins, runner-up, robustness), the comparison with the source study's published
//! baseline, and the list of files.

use std::collections::BTreeSet;

use crate::doc::{Block, Cell, Document, Span, code, strong, t};
use crate::fmt::{self, NA};
use crate::input::{EvaluationRow, ReportInput, RunSummary};
use crate::plots::{PlotOutcome, force_trace, sprag_loads};
use crate::tables::pareto_order;

/// Largest number of infeasible/failed designs listed in the report (all are in
/// `evaluations.csv`).
pub const MAX_INFEASIBLE_LISTED: usize = 40;

fn section(id: &str, title: &str, blocks: Vec<Block>) -> Block {
    Block::Section {
        id: id.into(),
        level: 2,
        title: title.into(),
        blocks,
    }
}

fn table(caption: Option<&str>, header: &[&str], rows: Vec<Vec<Cell>>) -> Block {
    Block::Table {
        caption: caption.map(str::to_owned),
        header: header.iter().map(|h| (*h).to_owned()).collect(),
        rows,
    }
}

fn figure(plot: &PlotOutcome) -> Block {
    Block::Figure {
        id: plot.html_id.into(),
        file: format!("plots/{}", plot.file_name),
        title: plot.title.clone(),
        caption: plot.caption.clone(),
        svg: plot.rendered.clone(),
    }
}

fn find_plot<'a>(plots: &'a [PlotOutcome], file: &str) -> Option<&'a PlotOutcome> {
    plots.iter().find(|p| p.file_name == file)
}

fn ms(v: f64) -> String {
    fmt::num(v * 1e3, 2)
}

fn margin_cell(margin: f64) -> Cell {
    if margin.is_finite() {
        Cell::check(fmt::num(margin, 3), margin >= 0.0)
    } else {
        Cell::plain(NA)
    }
}

/// Build the report document. `files` are the paths (relative to the output directory)
/// written alongside it.
pub fn build(input: &ReportInput, plots: &[PlotOutcome], files: &[String]) -> Document {
    let mut blocks = vec![
        study_section(input),
        calibration_section(input),
        assumptions_section(input),
        statics_section(input),
        search_section(input, plots),
        engagement_section(input, plots),
        forces_section(input, plots),
        liftoff_section(input, plots),
        study_designs_section(input),
        recommendation_section(input),
        sensitivity_section(input, plots),
        scatter_section(input, plots),
        reference_section(input),
    ];
    blocks.push(section(
        "files",
        "Files",
        vec![
            Block::Para(vec![t(
                "Written next to this report (tables carry units in their column names; \
                 summary.json is written last, so its presence means the set is complete):",
            )]),
            Block::List(files.iter().map(|f| vec![code(f.clone())]).collect()),
        ],
    ));
    Document {
        title: format!("Sprag clutch design review: {}", input.study.name),
        blocks,
    }
}

fn study_section(input: &ReportInput) -> Block {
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

fn calibration_section(input: &ReportInput) -> Block {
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

fn assumptions_section(input: &ReportInput) -> Block {
    let a = &input.study.assumptions;
    let blocks = if a.is_empty() {
        vec![Block::Para(vec![t("No assumptions were declared.")])]
    } else {
        vec![Block::List(a.iter().map(|x| vec![t(x.clone())]).collect())]
    };
    section("assumptions", "Assumptions", blocks)
}

fn statics_section(input: &ReportInput) -> Block {
    let rows = &input.statics;
    if rows.is_empty() {
        return section(
            "statics",
            "Statics per sprag type",
            vec![Block::Notice(vec![t("No statics were given.")])],
        );
    }
    let geometry = table(
        Some("Wedge angles and contact forces at the design torque"),
        &[
            "type",
            "Δ [mm]",
            "inner wedge angle [deg]",
            "outer wedge angle [deg]",
            "N_i [N]",
            "N_o [N]",
            "min long count",
        ],
        rows.iter()
            .map(|s| {
                vec![
                    s.type_name.clone().into(),
                    fmt::num(s.difference_mm, 3).into(),
                    fmt::num(s.inner_wedge_angle_deg, 4).into(),
                    fmt::num(s.outer_wedge_angle_deg, 4).into(),
                    fmt::num(s.inner_normal_force_n, 1).into(),
                    fmt::num(s.outer_normal_force_n, 1).into(),
                    s.min_long_count
                        .map_or_else(|| "—".to_owned(), |n| n.to_string())
                        .into(),
                ]
            })
            .collect(),
    );
    let stress = table(
        Some("Contact pressure, ring stress, lift and lift-off"),
        &[
            "type",
            "p0 inner [MPa]",
            "p0 outer [MPa]",
            "ring hoop stress [MPa]",
            "lift needed [mm]",
            "lift available [mm]",
            "PCE margin",
            "lift-off min [rad/s]",
            "lift-off max [rad/s]",
        ],
        rows.iter()
            .map(|s| {
                vec![
                    s.type_name.clone().into(),
                    fmt::num(s.p0_inner_mpa, 0).into(),
                    fmt::num(s.p0_outer_mpa, 0).into(),
                    fmt::num(s.ring_hoop_stress_mpa, 1).into(),
                    fmt::num(s.lift_needed_mm, 4).into(),
                    fmt::num(s.lift_available_mm, 4).into(),
                    margin_cell(s.pce_margin),
                    fmt::num(s.liftoff_rad_s_min, 1).into(),
                    fmt::num(s.liftoff_rad_s_max, 1).into(),
                ]
            })
            .collect(),
    );
    let mut names: Vec<String> = Vec::new();
    for s in rows {
        for c in &s.constraints {
            if !names.contains(&c.name) {
                names.push(c.name.clone());
            }
        }
    }
    let mut header: Vec<String> = vec!["type".into()];
    header.extend(names.iter().cloned());
    header.push("all".into());
    let check_rows: Vec<Vec<Cell>> = rows
        .iter()
        .map(|s| {
            let mut cells = vec![Cell::plain(s.type_name.clone())];
            for n in &names {
                cells.push(match s.constraints.iter().find(|c| c.name == *n) {
                    Some(c) => Cell::check(
                        format!(
                            "{} ({})",
                            if c.ok { "pass" } else { "FAIL" },
                            fmt::num(c.margin, 3)
                        ),
                        c.ok,
                    ),
                    None => Cell::plain("—"),
                });
            }
            let all = s.constraints.iter().all(|c| c.ok);
            cells.push(Cell::check(if all { "pass" } else { "FAIL" }, all));
            cells
        })
        .collect();
    let checks = Block::Table {
        caption: Some(
            "Design checks per type: pass/fail with the dimensionless margin (≥ 0 passes)".into(),
        ),
        header,
        rows: check_rows,
    };
    section(
        "statics",
        "Statics per sprag type",
        vec![
            Block::Para(vec![t(
                "Per sprag type at the design torque. The minimum long count is the smallest \
                 number of long sprags of that type that carry the torque alone without \
                 exceeding the limit attitude (computed, not looked up).",
            )]),
            geometry,
            stress,
            checks,
        ],
    )
}

fn row_min_margin(r: &EvaluationRow) -> Option<f64> {
    r.margins
        .iter()
        .map(|m| m.margin)
        .filter(|m| m.is_finite())
        .min_by(|a, b| a.total_cmp(b))
}

fn search_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let ev = &input.evaluations;
    let c = input.evaluation_counts;
    let front: BTreeSet<usize> = input.pareto_rows().into_iter().collect();
    let n_feasible = ev.iter().filter(|r| r.feasible && !r.failed).count();
    let n_failed = ev.iter().filter(|r| r.failed).count();
    let n_plotted = ev
        .iter()
        .filter(|r| {
            r.objectives
                .is_some_and(|o| o.engagement_time_s.is_finite() && o.peak_accel_rad_s2.is_finite())
        })
        .count();
    let mut blocks = vec![table(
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
    )];
    blocks.push(match &input.hypervolume {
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
    });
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
    let rec = input.recommended_design();
    let runner = input.runner_up.as_deref();
    let order = pareto_order(input);
    if order.is_empty() {
        blocks.push(Block::Notice(vec![t(
            "The Pareto front is empty: no feasible design was simulated.",
        )]));
    } else {
        blocks.push(table(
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
        ));
    }
    let bad_rows: Vec<&EvaluationRow> = crate::tables::evaluation_order(input)
        .into_iter()
        .map(|i| &ev[i])
        .filter(|r| !r.feasible || r.failed)
        .collect();
    if !bad_rows.is_empty() {
        let shown = bad_rows.len().min(MAX_INFEASIBLE_LISTED);
        let caption = if shown < bad_rows.len() {
            format!(
                "Infeasible or failed designs (first {shown} of {}; all in evaluations.csv)",
                bad_rows.len()
            )
        } else {
            "Infeasible or failed designs".to_owned()
        };
        blocks.push(table(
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
        ));
    }
    section("search", "Design search and Pareto front", blocks)
}

fn run_metric(r: Option<&RunSummary>, f: impl Fn(&RunSummary) -> Option<f64>) -> Option<f64> {
    r.and_then(f).filter(|v| v.is_finite())
}

fn engagement_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let b = input.baseline.as_ref();
    let r = input.recommended.as_ref();
    let mut blocks = Vec::new();
    if b.is_some() || r.is_some() {
        let rec_name = r.map_or("recommended".to_owned(), |r| {
            format!("recommended ({})", r.design)
        });
        type Metric = fn(&RunSummary) -> Option<f64>;
        // (label, value, scale to the shown unit, decimals)
        let metrics: [(&str, Metric, f64, usize); 4] = [
            (
                "peak outer-ring acceleration [rad/s²]",
                |x| x.objectives.map(|o| o.peak_accel_rad_s2),
                1.0,
                1,
            ),
            (
                "engagement time t_e [ms]",
                |x| x.objectives.map(|o| o.engagement_time_s),
                1e3,
                2,
            ),
            (
                "response time t_r [ms]",
                |x| x.objectives.map(|o| o.response_time_s),
                1e3,
                2,
            ),
            (
                "max speed difference Δω_max [rad/s]",
                |x| x.max_speed_difference_rad_s,
                1.0,
                2,
            ),
        ];
        let header = ["metric", "baseline", rec_name.as_str(), "change"];
        let rows = metrics
            .iter()
            .map(|(name, f, scale, dec)| {
                let bv = run_metric(b, *f);
                let rv = run_metric(r, *f);
                vec![
                    (*name).into(),
                    fmt::opt(bv.map(|v| v * scale), *dec).into(),
                    fmt::opt(rv.map(|v| v * scale), *dec).into(),
                    fmt::signed_pct(bv.zip(rv).and_then(|(bv, rv)| fmt::rel_change(bv, rv))).into(),
                ]
            })
            .collect();
        blocks.push(table(
            Some("Ring-level metrics, baseline vs recommended"),
            &header,
            rows,
        ));
    } else {
        blocks.push(Block::Notice(vec![t(
            "Neither the baseline nor a recommended design was run.",
        )]));
    }
    for f in ["speeds.svg", "accel.svg"] {
        if let Some(p) = find_plot(plots, f) {
            blocks.push(figure(p));
        }
    }
    section(
        "engagement",
        "Engagement: ring speeds and outer-ring acceleration",
        blocks,
    )
}

fn forces_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let mut blocks = Vec::new();
    if let Some(p) = find_plot(plots, "sprag_forces.svg") {
        blocks.push(figure(p));
    }
    if let Some(trace) = force_trace(input) {
        let loads = sprag_loads(trace);
        if !loads.is_empty() {
            let first = |long: bool| {
                loads
                    .iter()
                    .filter(|l| l.long == long)
                    .filter_map(|l| l.onset_s)
                    .min_by(|a, b| a.total_cmp(b))
            };
            let sentence = match (first(true), first(false)) {
                (Some(l), Some(s)) if l < s => format!(
                    "Long sprags carry load first: from {} ms, the short sprags join {} ms later \
                     (at {} ms).",
                    ms(l),
                    fmt::num((s - l) * 1e3, 2),
                    ms(s)
                ),
                (Some(l), Some(s)) if s < l => format!(
                    "Short sprags carry load first (from {} ms); the long sprags join at {} ms: \
                     no segmented engagement in this run.",
                    ms(s),
                    ms(l)
                ),
                (Some(l), Some(_)) => format!(
                    "Long and short sprags start carrying load together, at {} ms.",
                    ms(l)
                ),
                (Some(l), None) => format!(
                    "Only the long sprags carry load (from {} ms); the short sprags never reach \
                     the onset threshold.",
                    ms(l)
                ),
                (None, Some(s)) => format!("Sprags first carry load at {} ms.", ms(s)),
                (None, None) => "No sprag reaches the load-onset threshold.".to_owned(),
            };
            blocks.push(Block::Para(vec![t(sentence)]));
            let mut order: Vec<usize> = (0..loads.len()).collect();
            order.sort_by(|&a, &b| {
                let key = |i: usize| loads[i].onset_s.unwrap_or(f64::INFINITY);
                key(a).total_cmp(&key(b)).then(a.cmp(&b))
            });
            let rank: Vec<usize> = {
                let mut r = vec![0; loads.len()];
                for (k, &i) in order.iter().enumerate() {
                    r[i] = k + 1;
                }
                r
            };
            blocks.push(table(
                Some(&format!(
                    "Sprags of {} by slot: load onset (force ≥ {:.0} % of the run's largest \
                     sprag force) and peak normal force",
                    trace.label,
                    crate::plots::LOAD_ONSET_FRACTION * 100.0
                )),
                &[
                    "slot",
                    "type",
                    "length",
                    "load onset [ms]",
                    "load order",
                    "peak force [N]",
                ],
                loads
                    .iter()
                    .enumerate()
                    .map(|(i, l)| {
                        vec![
                            l.slot.to_string().into(),
                            l.type_name.clone().into(),
                            (if l.long { "long" } else { "short" }).into(),
                            fmt::opt(l.onset_s.map(|t| t * 1e3), 2).into(),
                            if l.onset_s.is_some() {
                                rank[i].to_string()
                            } else {
                                "—".to_owned()
                            }
                            .into(),
                            fmt::opt(l.peak_force_n, 1).into(),
                        ]
                    })
                    .collect(),
            ));
        }
    }
    section("sprag-forces", "Per-sprag normal forces", blocks)
}

fn liftoff_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let mut blocks = Vec::new();
    if let Some(p) = find_plot(plots, "liftoff.svg") {
        blocks.push(figure(p));
    }
    let rated = input.rated_overrun_speed_rad_s;
    if !input.statics.is_empty() {
        blocks.push(table(
            Some(&format!(
                "Lift-off band against the rated overrun speed ({} rad/s)",
                fmt::num(rated, 1)
            )),
            &[
                "type",
                "band [rad/s]",
                "band width [rad/s]",
                "at rated overrun speed",
            ],
            input
                .statics
                .iter()
                .map(|s| {
                    let (lo, hi) = (
                        s.liftoff_rad_s_min.min(s.liftoff_rad_s_max),
                        s.liftoff_rad_s_min.max(s.liftoff_rad_s_max),
                    );
                    let finite = lo.is_finite() && hi.is_finite();
                    let state = if !finite || !rated.is_finite() {
                        NA.to_owned()
                    } else if hi < rated {
                        "lifted off (band below)".to_owned()
                    } else if lo > rated {
                        "in contact (band above)".to_owned()
                    } else {
                        "within the band".to_owned()
                    };
                    vec![
                        s.type_name.clone().into(),
                        if finite {
                            format!("{}–{}", fmt::num(lo, 1), fmt::num(hi, 1))
                        } else {
                            NA.to_owned()
                        }
                        .into(),
                        (if finite {
                            fmt::num(hi - lo, 1)
                        } else {
                            NA.to_owned()
                        })
                        .into(),
                        state.into(),
                    ]
                })
                .collect(),
        ));
    }
    for test in &input.liftoff_tests {
        // Group slots that release at the same speed (a type's set lifts together).
        let mut groups: Vec<(String, Option<f64>, Vec<usize>)> = Vec::new();
        for (slot, ty, speed) in &test.releases {
            let key = speed.map(|v| (v * 10.0).round() / 10.0);
            match groups.iter_mut().find(|g| g.0 == *ty && g.1 == key) {
                Some(g) => g.2.push(*slot),
                None => groups.push((ty.clone(), key, vec![*slot])),
            }
        }
        blocks.push(table(
            Some(&format!(
                "Lift-off test of {} on the engine (inner ring held, outer ring spun up; the run's speed scale): release speed per slot",
                test.design
            )),
            &["type", "slots", "release [rad/s]"],
            groups
                .into_iter()
                .map(|(ty, speed, slots)| {
                    vec![
                        ty.into(),
                        slots
                            .iter()
                            .map(|s| s.to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                            .into(),
                        speed
                            .map(|v| fmt::num(v, 1))
                            .unwrap_or_else(|| "stays on".to_owned())
                            .into(),
                    ]
                })
                .collect(),
        ));
    }
    section("liftoff", "Lift-off speed bands", blocks)
}

fn study_designs_section(input: &ReportInput) -> Block {
    let mut blocks = Vec::new();
    if input.study_designs.is_empty() {
        blocks.push(Block::Para(vec![t("Not run.")]));
        return section(
            "study-designs",
            "The source study's designs, predicted",
            blocks,
        );
    }
    let base = input.baseline.as_ref().and_then(|b| b.objectives.as_ref());
    let change = |v: Option<f64>, b: Option<f64>| match (v, b) {
        (Some(v), Some(b)) if b != 0.0 => format!("{:+.1} %", 100.0 * (v / b - 1.0)),
        _ => NA.to_owned(),
    };
    blocks.push(Block::Para(vec![t(
        "Each of the source study's designs simulated with the calibrated engine (long sprags in the tool's default layout for a count, the study's slots for its mixes), with its change against the baseline clutch. These are predictions: no long-sprag result entered the calibration.",
    )]));
    blocks.push(table(
        None,
        &[
            "design",
            "slots",
            "response time [ms]",
            "Δ",
            "engagement time [ms]",
            "Δ",
            "peak accel [rad/s²]",
            "Δ",
            "feasible",
        ],
        input
            .study_designs
            .iter()
            .map(|d| {
                vec![
                    d.design.clone().into(),
                    d.explicit.clone().into(),
                    d.response_time_s
                        .map(ms)
                        .unwrap_or_else(|| NA.to_owned())
                        .into(),
                    change(d.response_time_s, base.map(|b| b.response_time_s)).into(),
                    d.engagement_time_s
                        .map(ms)
                        .unwrap_or_else(|| NA.to_owned())
                        .into(),
                    change(d.engagement_time_s, base.map(|b| b.engagement_time_s)).into(),
                    d.peak_accel_rad_s2
                        .map(|v| fmt::num(v, 1))
                        .unwrap_or_else(|| NA.to_owned())
                        .into(),
                    change(d.peak_accel_rad_s2, base.map(|b| b.peak_accel_rad_s2)).into(),
                    Cell::check(
                        if d.feasible {
                            "yes".to_owned()
                        } else {
                            format!("no: {}", d.note)
                        },
                        d.feasible,
                    ),
                ]
            })
            .collect(),
    ));
    section(
        "study-designs",
        "The source study's designs, predicted",
        blocks,
    )
}

fn recommendation_section(input: &ReportInput) -> Block {
    let rule = &input.study.rule;
    let Some(rec) = &input.recommendation else {
        return section(
            "recommendation",
            "Recommendation",
            vec![
                Block::Notice(vec![
                    strong("No design is recommended: "),
                    t("the selection rule found no feasible design on the Pareto front."),
                ]),
                Block::Para(vec![strong("Selection rule: "), t(rule.clone())]),
            ],
        );
    };
    let row = input.evaluations.iter().find(|r| r.design == rec.design);
    let mut head: Vec<Span> = vec![t("Recommended design: "), strong(rec.design.clone())];
    if let Some(r) = row {
        head.push(t(format!(
            " — {} long sprag(s) of type {} in slots {} (largest Δ {} mm).",
            r.long_count,
            r.types,
            r.slots,
            fmt::num(r.difference_mm, 3)
        )));
    }
    let mut blocks = vec![
        Block::Para(head),
        Block::Para(vec![
            strong("Selection rule (declared in the study before the run): "),
            t(rule.clone()),
        ]),
    ];
    if let Some(o) = row.and_then(|r| r.objectives) {
        blocks.push(Block::Para(vec![t(format!(
            "Objectives: peak outer-ring acceleration {} rad/s², engagement time {} ms, \
             response time {} ms.",
            fmt::num(o.peak_accel_rad_s2, 1),
            ms(o.engagement_time_s),
            ms(o.response_time_s)
        ))]));
    }
    if rec.why.is_empty() {
        blocks.push(Block::Para(vec![t("The rule gave no reasons.")]));
    } else {
        blocks.push(Block::Para(vec![strong("Why:")]));
        blocks.push(Block::List(
            rec.why.iter().map(|w| vec![t(w.clone())]).collect(),
        ));
    }
    if !rec.margins.is_empty() {
        blocks.push(table(
            Some("Constraint margins of the recommended design (dimensionless, ≥ 0 holds)"),
            &["constraint", "margin", "status"],
            rec.margins
                .iter()
                .map(|m| {
                    let ok = m.margin.is_finite() && m.margin >= 0.0;
                    vec![
                        m.constraint.clone().into(),
                        fmt::num(m.margin, 3).into(),
                        Cell::check(if ok { "holds" } else { "VIOLATED" }, ok),
                    ]
                })
                .collect(),
        ));
    }
    blocks.push(Block::Para(match &input.runner_up {
        Some(r) => vec![strong("Runner-up: "), t(r.clone())],
        None => vec![
            strong("Runner-up: "),
            t("none (the front holds one design)."),
        ],
    }));
    match &rec.robustness {
        Some(rb) => {
            blocks.push(Block::Para(vec![
                strong("Robustness: "),
                t(format!(
                    "in {} of {} samples — each a whole search, static screening included, with \
                     {} inputs drawn within their stated ranges — the rule recommends {} again{}.",
                    fmt::pct(rb.same_share),
                    rb.samples,
                    rb.inputs.len(),
                    rec.design,
                    if rb.resampled > 0 {
                        format!(
                            "; {} draws described no valid clutch and were drawn again",
                            rb.resampled
                        )
                    } else {
                        String::new()
                    }
                )),
            ]));
            if !rb.alternatives.is_empty() {
                blocks.push(table(
                    Some("Other designs the rule chose under perturbation"),
                    &["design", "samples", "share"],
                    rb.alternatives
                        .iter()
                        .map(|a| {
                            let share = if rb.samples > 0 {
                                fmt::pct(f64::from(a.count) / f64::from(rb.samples))
                            } else {
                                NA.to_owned()
                            };
                            vec![
                                a.design.clone().into(),
                                a.count.to_string().into(),
                                share.into(),
                            ]
                        })
                        .collect(),
                ));
            }
        }
        None => blocks.push(Block::Para(vec![
            strong("Robustness: "),
            t("not assessed."),
        ])),
    }
    section("recommendation", "Recommendation", blocks)
}

fn sensitivity_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let mut blocks = Vec::new();
    if input.sensitivity.is_empty() {
        blocks.push(Block::Para(vec![t(
            "Not run: the study states no ranges for its assumptions ([uncertainty]).",
        )]));
        return section("sensitivity", "Sensitivity to each assumption", blocks);
    }
    let changes = input
        .sensitivity
        .iter()
        .filter(|r| r.flips_at.is_some() || r.flips_low || r.flips_high)
        .count();
    let located = input
        .sensitivity
        .iter()
        .filter(|r| r.flips_at.is_some())
        .count();
    blocks.push(Block::Para(vec![t(format!(
        "Each assumption alone at the low and the high end of its stated range, every other \
         input nominal; the whole search and the declared rule are re-run at each end. {changes} \
         of {} give another answer at one end or both (another design, no feasible design, or \
         no valid clutch: inputs the model cannot build); for {located} the value where the \
         answer changes was located by bisection (where the other end is a valid clutch).",
        input.sensitivity.len()
    ))]));
    if let Some(p) = find_plot(plots, "tornado.svg") {
        blocks.push(figure(p));
    }
    let rows = input
        .sensitivity
        .iter()
        .map(|r| {
            vec![
                r.parameter.clone().into(),
                r.unit.clone().into(),
                fmt::sig_trim(r.nominal, 5).into(),
                format!("{} – {}", fmt::sig_trim(r.low, 5), fmt::sig_trim(r.high, 5)).into(),
                Cell::check(r.recommended_at_low.clone(), !r.flips_low),
                Cell::check(r.recommended_at_high.clone(), !r.flips_high),
                match (r.flips_at, &r.flips_to) {
                    (Some(v), Some(to)) => format!("{} (to {to})", fmt::sig_trim(v, 5)).into(),
                    (Some(v), None) => fmt::sig_trim(v, 5).into(),
                    _ => "—".to_owned().into(),
                },
                r.source.clone().into(),
            ]
        })
        .collect();
    blocks.push(table(
        Some("Recommendation at the ends of each assumption's range"),
        &[
            "assumption",
            "unit",
            "nominal",
            "range",
            "at low",
            "at high",
            "flips at",
            "range source",
        ],
        rows,
    ));
    section("sensitivity", "Sensitivity to each assumption", blocks)
}

fn scatter_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let mut blocks = Vec::new();
    let Some(first) = input.scatter.first() else {
        blocks.push(Block::Para(vec![t(
            "Not run (uncertainty.scatter_builds = 0 or no recommendation).",
        )]));
        return section("scatter", "Manufacturing scatter", blocks);
    };
    blocks.push(Block::Para(vec![t(format!(
        "Monte Carlo of the recommended design and the runner-up: in each build every long \
         sprag's wedge difference Δ is drawn uniformly within ±{} mm of its nominal value \
         (independently, seeded; the baseline sprags are the reference the Δ are measured \
         against), and the build is checked and simulated like a design.",
        fmt::sig(first.tolerance_mm)
    ))]));
    if let Some(p) = find_plot(plots, "scatter.svg") {
        blocks.push(figure(p));
    }
    let mut rows = Vec::new();
    for s in &input.scatter {
        for o in &s.objectives {
            rows.push(vec![
                s.design.clone().into(),
                s.builds.to_string().into(),
                fmt::pct(s.pass_share).into(),
                format!("{} [{}]", o.name, o.unit).into(),
                fmt::sig_trim(o.p5, 5).into(),
                fmt::sig_trim(o.p50, 5).into(),
                fmt::sig_trim(o.p95, 5).into(),
                if s.failures.is_empty() {
                    "—".to_owned()
                } else {
                    s.failures.join(", ")
                }
                .into(),
            ]);
        }
    }
    blocks.push(table(
        Some("Spread of each objective over the builds"),
        &[
            "design",
            "builds",
            "pass every constraint",
            "objective",
            "p5",
            "p50",
            "p95",
            "failed constraints (builds)",
        ],
        rows,
    ));
    section("scatter", "Manufacturing scatter", blocks)
}

fn reference_section(input: &ReportInput) -> Block {
    if input.reference.is_empty() {
        return section(
            "reference",
            "Comparison with the source study's published baseline",
            vec![Block::Para(vec![t("No reference figures were given.")])],
        );
    }
    let rows = input
        .reference
        .iter()
        .map(|r| {
            vec![
                r.quantity.clone().into(),
                fmt::sig_trim(r.study_value, 6).into(),
                r.model_value
                    .map_or_else(|| NA.to_owned(), |v| fmt::sig_trim(v, 6))
                    .into(),
                fmt::signed_pct_with(
                    r.model_value
                        .and_then(|m| fmt::rel_change(r.study_value, m)),
                    2,
                )
                .into(),
                r.unit.clone().into(),
                r.note.clone().into(),
            ]
        })
        .collect();
    section(
        "reference",
        "Comparison with the source study's published baseline",
        vec![
            Block::Para(vec![t(format!(
                "The source study's published baseline figures against the model's, under the \
                 unit reading stated above ({}). Difference = (model − study) / study.",
                input.study.unit_reading
            ))]),
            table(
                None,
                &["quantity", "study", "model", "difference", "unit", "note"],
                rows,
            ),
        ],
    )
}
