//! The recommendation section (rule, reasons, margins, runner-up, robustness), the
//! sensitivity of the recommendation to each assumption, and the manufacturing scatter.

use super::*;
use crate::doc::Span;
use crate::doc::strong;

pub(super) fn recommendation_section(input: &ReportInput) -> Block {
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
    blocks.push(Block::Para(match input.runner_up() {
        Some(r) => vec![strong("Runner-up: "), t(r)],
        None => vec![
            strong("Runner-up: "),
            t("none (the front holds one design)."),
        ],
    }));
    match &input.summary.robustness {
        Some(rb) => {
            blocks.push(Block::Para(vec![
                strong("Robustness: "),
                t(format!(
                    "in {} of {} samples — each a whole search, static screening included, with \
                     {} inputs drawn within their stated ranges — the rule recommends {} again{}.",
                    fmt::pct(rb.same_share.unwrap_or(f64::NAN)),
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
                            let share = a.share.map_or_else(|| NA.to_owned(), fmt::pct);
                            vec![
                                a.answer().short().into(),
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
    let failed = input.summary.analysis_searches.failed_simulations;
    if failed > 0 {
        blocks.push(Block::Para(vec![
            strong("Failed simulations in the analyses: "),
            t(format!(
                "{failed} of the robustness and sensitivity searches' simulations failed; each                  counts as not feasible in its search, so that search's answer is the rule's                  pick among the others (the run's warnings name the first of every search)."
            )),
        ]));
    }
    section("recommendation", "Recommendation", blocks)
}

pub(super) fn sensitivity_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let mut blocks = Vec::new();
    let sensitivity = crate::analyses::sensitivity(&input.summary);
    if sensitivity.is_empty() {
        blocks.push(Block::Para(vec![t(
            "Not run: the study states no ranges for its assumptions ([uncertainty]).",
        )]));
        return section("sensitivity", "Sensitivity to each assumption", blocks);
    }
    let changes = sensitivity
        .iter()
        .filter(|r| r.row.flips_at.is_some() || r.low.flips || r.high.flips)
        .count();
    let located = sensitivity
        .iter()
        .filter(|r| r.row.flips_at.is_some())
        .count();
    blocks.push(Block::Para(vec![t(format!(
        "Each assumption alone at the low and the high end of its stated range, every other \
         input nominal; the whole search and the declared rule are re-run at each end. {changes} \
         of {} give another answer at one end or both (another design, no feasible design, or \
         no valid clutch: inputs the model cannot build); for {located} the value where the \
         answer changes was located by bisection (where the other end is a valid clutch).",
        sensitivity.len()
    ))]));
    if let Some(p) = find_plot(plots, "tornado.svg") {
        blocks.push(figure(p));
    }
    let rows = sensitivity
        .iter()
        .map(|r| {
            let row = r.row;
            vec![
                row.parameter.clone().into(),
                row.unit.clone().into(),
                fmt::sig_trim(row.nominal, 5).into(),
                format!(
                    "{} – {}",
                    fmt::sig_trim(row.low, 5),
                    fmt::sig_trim(row.high, 5)
                )
                .into(),
                Cell::check(r.low.answer.clone(), !r.low.flips),
                Cell::check(r.high.answer.clone(), !r.high.flips),
                match (row.flips_at, &r.flips_to) {
                    (Some(v), Some(to)) => format!("{} (to {to})", fmt::sig_trim(v, 5)).into(),
                    (Some(v), None) => fmt::sig_trim(v, 5).into(),
                    _ => "—".to_owned().into(),
                },
                row.source.clone().into(),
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

pub(super) fn scatter_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
    let mut blocks = Vec::new();
    let scatter = crate::analyses::scatter(&input.summary);
    let Some(first) = scatter.first() else {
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
    blocks.extend(scatter_effect_blocks(input));
    let mut rows = Vec::new();
    for s in &scatter {
        for o in &s.objectives {
            rows.push(vec![
                s.design.to_owned().into(),
                s.builds.to_string().into(),
                fmt::pct(s.pass_share).into(),
                format!("{} [{}]", o.name, o.unit).into(),
                o.nominal
                    .map_or_else(|| "—".to_owned(), |v| fmt::sig_trim(v, 5))
                    .into(),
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
            "nominal",
            "p5",
            "p50",
            "p95",
            "failed constraints (builds)",
        ],
        rows,
    ));
    section("scatter", "Manufacturing scatter", blocks)
}

/// The scatter's effect on the rule's choice: the pick and the runner-up side by side on the
/// ranking objective, whether each one's builds leave the rule's tolerance, and whether the
/// pick survives (all from [`crate::assess::scatter_effect`]).
fn scatter_effect_blocks(input: &ReportInput) -> Vec<Block> {
    use super::verdict::rel_pct;
    let Some(e) = crate::assess::scatter_effect(input) else {
        return Vec::new();
    };
    let tol = rel_pct(e.tolerance_rel);
    let mut designs = vec![("pick", &e.pick)];
    if let Some(ru) = &e.runner_up {
        designs.push(("runner-up", ru));
    }
    let mut header: Vec<String> = vec!["quantity".into()];
    header.extend(
        designs
            .iter()
            .map(|(role, d)| format!("{} ({role})", d.design)),
    );
    let line = |name: &str, f: &dyn Fn(&crate::assess::DesignScatter) -> Cell| {
        let mut r = vec![Cell::plain(name)];
        r.extend(designs.iter().map(|(_, d)| f(d)));
        r
    };
    let num = |v: f64| Cell::plain(fmt::sig_trim(v, 5));
    let rows = vec![
        line("number of builds", &|d| Cell::plain(d.builds.to_string())),
        line("pass every constraint", &|d| {
            Cell::plain(fmt::pct(d.pass_share))
        }),
        line("nominal", &|d| {
            d.nominal.map_or_else(|| Cell::plain("—"), num)
        }),
        line("p5", &|d| num(d.p5)),
        line("p50", &|d| num(d.p50)),
        line("p95", &|d| num(d.p95)),
        line("largest distance of p5 or p95 from nominal", &|d| {
            d.spread_rel
                .map_or_else(|| Cell::plain("—"), |r| Cell::plain(rel_pct(r)))
        }),
        line(&format!("within the rule's tolerance ({tol})"), &|d| {
            if d.spread_rel.is_none() {
                Cell::plain("—")
            } else {
                Cell::check(
                    if d.exceeds_tolerance { "no" } else { "yes" },
                    !d.exceeds_tolerance,
                )
            }
        }),
    ];
    let mut blocks = Vec::new();
    let mut flags = Vec::new();
    for (role, d) in &designs {
        if d.exceeds_tolerance {
            flags.push(format!(
                "the {role} {}'s builds reach {} from its nominal value, more than the rule's \
                 tolerance of {tol}",
                d.design,
                d.spread_rel.map_or_else(String::new, rel_pct)
            ));
        }
    }
    let verdict = match (&e.runner_up, e.pick_survives) {
        (Some(ru), Some(true)) => format!(
            "The rule's pick survives scatter: judged on its builds' median ({}) against \
             {}'s ({}), it stays within the tolerance and keeps its rank.",
            fmt::sig_trim(e.pick.p50, 5),
            ru.design,
            fmt::sig_trim(ru.p50, 5)
        ),
        (Some(ru), Some(false)) => format!(
            "The rule's pick does not survive scatter: its builds' median ({}) is more than \
             the tolerance above {}'s ({}), so on the builds the rule would rank {} first.",
            fmt::sig_trim(e.pick.p50, 5),
            ru.design,
            fmt::sig_trim(ru.p50, 5),
            ru.design
        ),
        _ => "No scatter of a runner-up to compare the pick's rank with.".to_owned(),
    };
    if flags.is_empty() {
        blocks.push(Block::Para(vec![strong(verdict)]));
    } else {
        let mut spans = vec![strong("Scatter exceeds the rule's tolerance: ")];
        spans.push(t(format!("{}. ", flags.join("; "))));
        spans.push(strong(verdict));
        blocks.push(Block::Notice(spans));
    }
    blocks.push(Block::Table {
        caption: Some(format!(
            "The pick and the runner-up side by side on the rule's first objective, {} ({})",
            e.objective, e.unit
        )),
        header,
        rows,
    });
    blocks
}
