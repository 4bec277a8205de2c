//! Per-sprag normal forces of the recommended design over time, long and short sprags told
//! apart, with each sprag's load onset ([`sprag_loads`]) that the report's text quotes too.

use super::*;
use crate::input::Trace;

/// Load onset of one sprag: the first time its normal force reaches
/// [`LOAD_ONSET_FRACTION`] of the largest force of any sprag in the run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpragLoad {
    /// Slot index (0–14).
    pub slot: usize,
    /// Sprag type name.
    pub type_name: String,
    /// Long sprag.
    pub long: bool,
    /// First time the force reaches the onset threshold, s (`None`: never).
    pub onset_s: Option<f64>,
    /// Peak normal force, N: the engine's recorded peak ([`Trace::sprag_peak_force_n`], over
    /// every integration point) where given, else the largest sample (`None`: neither).
    pub peak_force_n: Option<f64>,
}

/// Share of the run's largest sprag force that counts as "carrying load".
pub const LOAD_ONSET_FRACTION: f64 = 0.05;

/// Load onset and peak force of every sprag of `trace`.
pub fn sprag_loads(trace: &Trace) -> Vec<SpragLoad> {
    let mut max_all = Bounds::new();
    for f in trace.sprag_normal_force_n.iter().flatten() {
        max_all.add(*f);
    }
    let threshold = if max_all.is_empty() || max_all.hi <= 0.0 {
        f64::INFINITY
    } else {
        LOAD_ONSET_FRACTION * max_all.hi
    };
    trace
        .sprag_normal_force_n
        .iter()
        .enumerate()
        .map(|(slot, forces)| {
            let mut peak = Bounds::new();
            forces.iter().for_each(|f| peak.add(*f));
            let onset_s = trace
                .time_s
                .iter()
                .zip(forces)
                .find(|(t, f)| t.is_finite() && f.is_finite() && **f >= threshold)
                .map(|(t, _)| *t);
            SpragLoad {
                slot,
                type_name: trace.sprag_types.get(slot).cloned().unwrap_or_default(),
                long: trace.sprag_long.get(slot).copied().unwrap_or(false),
                onset_s,
                peak_force_n: trace
                    .sprag_peak_force_n
                    .get(slot)
                    .copied()
                    .filter(|f| f.is_finite())
                    .or((!peak.is_empty()).then_some(peak.hi)),
            }
        })
        .collect()
}

/// The trace the per-sprag force plot shows: the recommended design's, else the first
/// trace that is not the baseline's.
pub fn force_trace(input: &ReportInput) -> Option<&Trace> {
    input.recommended_trace().or_else(|| {
        let base = input.baseline_trace();
        input
            .traces
            .iter()
            .find(|t| !base.is_some_and(|b| std::ptr::eq(b, *t)))
    })
}

fn group_label(loads: &[SpragLoad], long: bool) -> Option<String> {
    let group: Vec<&SpragLoad> = loads.iter().filter(|l| l.long == long).collect();
    if group.is_empty() {
        return None;
    }
    let mut types: Vec<&str> = group
        .iter()
        .map(|l| l.type_name.as_str())
        .filter(|t| !t.is_empty())
        .collect();
    types.sort_unstable();
    types.dedup();
    let types = if types.is_empty() {
        String::new()
    } else {
        format!("{}, ", types.join("+"))
    };
    let onset = group
        .iter()
        .filter_map(|l| l.onset_s)
        .min_by(|a, b| a.total_cmp(b));
    let when = onset.map_or_else(
        || "never loaded".to_owned(),
        |t| format!("first loaded at {:.2} ms", t * 1e3),
    );
    Some(format!(
        "{} sprags ({types}n={}): {when}",
        if long { "long" } else { "short" },
        group.len(),
    ))
}

pub(super) fn sprag_forces_plot(input: &ReportInput) -> PlotOutcome {
    let trace = force_trace(input);
    let label = trace.map_or_else(|| "?".to_owned(), |t| t.label.clone());
    let title = format!("Per-sprag normal force, design {label}");
    let force = trace
        .map(|t| t.force.as_str())
        .filter(|f| !f.is_empty())
        .unwrap_or("normal contact force");
    let caption = format!(
        "Force plotted: the {force}, N, of each sprag against time, ms, for design {label} — \
         the force the Hertz strength check reads, so the plot, the check and the strength \
         table below show the same force. Long sprags: thick vermillion lines; short sprags: \
         thin blue lines. Triangles mark where each sprag first carries load (force ≥ {:.0} % \
         of the largest sprag force in the run); the dashed line and its label mark the largest \
         peak force, the one the check's margin comes from.",
        LOAD_ONSET_FRACTION * 100.0
    );
    let rendered = match trace {
        None => Err("no engagement trace of the recommended design was given".to_owned()),
        Some(t) if t.sprag_normal_force_n.is_empty() => Err(format!(
            "the trace of {} holds no per-sprag forces",
            t.label
        )),
        Some(t) => draw_forces(t, &title),
    };
    PlotOutcome {
        file_name: "sprag_forces.svg",
        html_id: "sprag-forces-plot",
        title,
        caption,
        rendered,
    }
}

fn draw_forces(trace: &Trace, title: &str) -> Result<String, String> {
    let loads = sprag_loads(trace);
    let runs: Vec<Vec<Vec<(f64, f64)>>> = trace
        .sprag_normal_force_n
        .iter()
        .map(|f| series(&trace.time_s, f))
        .collect();
    let (mut xb, mut yb) = (Bounds::new(), Bounds::new());
    for p in runs.iter().flatten().flatten() {
        xb.add(p.0);
        yb.add(p.1);
    }
    if xb.is_empty() {
        return Err(format!(
            "the per-sprag forces of {} hold no finite samples",
            trace.label
        ));
    }
    yb.add(0.0);
    // The largest peak, as the engine recorded it (the strength check's force).
    let top = loads
        .iter()
        .filter_map(|l| Some((l.peak_force_n?, l.slot)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((f, _)) = top {
        yb.add(f * 1.08);
    }
    let (xr, yr) = (xb.padded(0.0), yb.padded(0.05));
    let long_label = group_label(&loads, true);
    let short_label = group_label(&loads, false);
    let legend_pos = {
        let pts: Vec<(f64, f64)> = runs.iter().flatten().flatten().copied().collect();
        let labels: Vec<&String> = long_label.iter().chain(short_label.iter()).collect();
        let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(10);
        legend_corner(&pts, &xr, &yr, labels.len(), longest)
    };
    render(|root| {
        let mut chart = chart_frame(
            root,
            title,
            (&xr, &yr),
            ("time [ms]", "sprag normal force [N]"),
            XAxis::Numeric,
        )?;
        // Short sprags first so the long ones are drawn on top.
        for long in [false, true] {
            let (style, group_label) = if long {
                (VERMILLION.stroke_width(3), long_label.clone())
            } else {
                (BLUE_.stroke_width(1), short_label.clone())
            };
            let mut labelled = false;
            for (load, sprag_runs) in loads.iter().zip(&runs) {
                if load.long != long {
                    continue;
                }
                for run in sprag_runs {
                    let anno = chart.draw_series(LineSeries::new(run.iter().copied(), style))?;
                    if !labelled && let Some(l) = &group_label {
                        anno.label(l.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 22, y)], style)
                        });
                        labelled = true;
                    }
                }
            }
            let marker = if long { VERMILLION } else { BLUE_ }.filled();
            let onsets: Vec<(f64, f64)> = loads
                .iter()
                .filter(|l| l.long == long)
                .filter_map(|l| {
                    let t = l.onset_s?;
                    let forces = trace.sprag_normal_force_n.get(l.slot)?;
                    let k = trace.time_s.iter().position(|x| *x == t)?;
                    Some((t * 1e3, *forces.get(k)?))
                })
                .collect();
            chart.draw_series(
                onsets
                    .into_iter()
                    .map(|p| TriangleMarker::new(p, 8, marker)),
            )?;
        }
        if let Some((f, slot)) = top {
            let dashed = BLACK_.stroke_width(1);
            chart.draw_series(DashedLineSeries::new(
                [(xr.start, f), (xr.end, f)],
                6,
                4,
                dashed,
            ))?;
            // On the side the legend leaves free.
            let legend_left = matches!(
                legend_pos,
                SeriesLabelPosition::UpperLeft | SeriesLabelPosition::LowerLeft
            );
            let at = if legend_left {
                xr.start + 0.62 * (xr.end - xr.start)
            } else {
                xr.start
            };
            chart.draw_series(std::iter::once(
                EmptyElement::at((at, f))
                    + Text::new(
                        format!("peak {f:.1} N (slot {slot})"),
                        (8, -22),
                        text_style(LEGEND_PX).color(&BLACK_),
                    ),
            ))?;
        }
        chart
            .configure_series_labels()
            .position(legend_pos.clone())
            .label_font(text_style(LEGEND_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK_)
            .draw()?;
        Ok(())
    })
}
