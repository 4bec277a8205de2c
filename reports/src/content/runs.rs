//! The sections on simulated runs: ring speeds and acceleration (baseline vs recommended),
//! per-sprag forces, lift-off bands, and the source study's own designs as the model
//! predicts them.

use super::*;
use crate::input::RunSummary;
use crate::plots::force_trace;
use crate::plots::sprag_loads;

fn run_metric(r: Option<&RunSummary>, f: impl Fn(&RunSummary) -> Option<f64>) -> Option<f64> {
    r.and_then(f).filter(|v| v.is_finite())
}

pub(super) fn engagement_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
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

pub(super) fn forces_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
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
                     sprag force) and peak of the plotted (checked) force",
                    trace.label,
                    crate::plots::LOAD_ONSET_FRACTION * 100.0
                )),
                &[
                    "slot",
                    "type",
                    "length",
                    "load onset [ms]",
                    "load order",
                    "peak checked force [N]",
                ],
                loads
                    .iter()
                    .enumerate()
                    .map(|(i, l)| {
                        vec![
                            l.slot.to_string().into(),
                            l.type_name.clone().into(),
                            (if l.long { "long" } else { "short" }).into(),
                            l.onset_s
                                .map_or_else(|| "never".to_owned(), |t| fmt::num(t * 1e3, 2))
                                .into(),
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
    blocks.extend(strength_blocks(input));
    section("sprag-forces", "Per-sprag normal forces", blocks)
}

/// The Hertz strength check of the plotted design: which force it reads, the largest
/// pressure and its margin, and per sprag the force, the pressure at it and the total force
/// with contact damping for comparison.
fn strength_blocks(input: &ReportInput) -> Vec<Block> {
    let Some(sc) = &input.strength else {
        return Vec::new();
    };
    let top = sc
        .sprags
        .iter()
        .max_by(|a, b| a.p0_mpa.total_cmp(&b.p0_mpa));
    let mut blocks = vec![Block::Para(vec![
        crate::doc::strong("Contact strength (strength_hertz): "),
        t(match top {
            Some(s) => format!(
                "the check reads the {} — the force plotted above. Its largest peak, {} N \
                 (slot {}, type {}), gives a peak Hertz line-contact pressure of {} MPa against \
                 the limit {} MPa: margin 1 − p0/limit = {}. The total force with the contact \
                 damping peaks higher ({} N at that slot); the damping term is a rate effect \
                 of the calibrated contact law that lumps the drivetrain's dissipation, not a \
                 static contact pressure, so it is shown for comparison and not checked.",
                sc.force,
                fmt::num(s.peak_force_n, 1),
                s.slot,
                s.type_name,
                fmt::num(s.p0_mpa, 1),
                fmt::num(sc.limit_mpa, 0),
                fmt::num(sc.margin, 4),
                fmt::num(s.peak_total_force_n, 1),
            ),
            None => format!(
                "no sprag of {} carried load in the run; nothing to check.",
                sc.design
            ),
        }),
    ])];
    if !sc.sprags.is_empty() {
        blocks.push(table(
            Some(&format!(
                "Hertz strength check of {} per loaded sprag: the peak of the checked force \
                 (the plot's force), the peak pressure at it, and the total force with damping",
                sc.design
            )),
            &[
                "slot",
                "type",
                "peak checked force [N]",
                "p0 at it [MPa]",
                "p0 / limit",
                "peak total force incl. damping [N]",
            ],
            sc.sprags
                .iter()
                .map(|s| {
                    vec![
                        s.slot.to_string().into(),
                        s.type_name.clone().into(),
                        fmt::num(s.peak_force_n, 1).into(),
                        fmt::num(s.p0_mpa, 1).into(),
                        fmt::num(s.p0_mpa / sc.limit_mpa, 4).into(),
                        fmt::num(s.peak_total_force_n, 1).into(),
                    ]
                })
                .collect(),
        ));
    }
    blocks
}

pub(super) fn liftoff_section(input: &ReportInput, plots: &[PlotOutcome]) -> Block {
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
                        s.run_liftoff_rad_s_min.min(s.run_liftoff_rad_s_max),
                        s.run_liftoff_rad_s_min.max(s.run_liftoff_rad_s_max),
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
                        s.name.clone().into(),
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

pub(super) fn study_designs_section(input: &ReportInput) -> Block {
    let mut blocks = Vec::new();
    if input.study_designs.is_empty() {
        blocks.push(Block::Para(vec![t("Not run.")]));
        blocks.extend(super::published::published_blocks(input));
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
        "Each of the source study's designs simulated with the calibrated engine (long sprags in the tool's default layout for a count, the study's slots for its mixes), with its change against the baseline clutch. The calibration used the per-type averages of these designs (over the study's counts) and the baseline; each design's own row, the mixes and the per-count trends are predictions.",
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
    blocks.extend(super::published::published_blocks(input));
    section(
        "study-designs",
        "The source study's designs, predicted",
        blocks,
    )
}
