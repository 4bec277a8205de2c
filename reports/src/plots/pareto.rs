//! The Pareto plot: every simulated design's peak outer-ring acceleration against its
//! engagement time, the front labelled, the baseline and the recommendation marked.

use std::collections::BTreeSet;
use std::ops::Range;

use plotters::prelude::*;

use super::{
    BLACK_, BLUE_, Bounds, Chart, DrawResult, GREEN_, GREY, LEGEND_PX, PlotOutcome, VERMILLION,
    XAxis, along, chart_frame, legend_corner, objectives_point, render, text_style,
};
use crate::input::ReportInput;

pub(super) fn pareto_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Peak outer-ring acceleration vs engagement time".to_owned();
    let caption = format!(
        "Every simulated design: peak outer-ring angular acceleration (rad/s²) against \
         engagement time t_e (ms). Grey crosses: infeasible or failed; blue circles: feasible; \
         vermillion discs: on the Pareto front (labelled with their SPEC); black square: \
         baseline; green ring: recommended. Speeds and accelerations under the unit reading: \
         {}",
        input.study.unit_reading
    );
    PlotOutcome {
        file_name: "pareto.svg",
        html_id: "pareto-plot",
        title: title.clone(),
        caption,
        rendered: draw_pareto(input, &title),
    }
}

/// The points of the Pareto plot, by the way they are drawn.
struct Points {
    /// Infeasible or failed designs.
    infeasible: Vec<(f64, f64)>,
    /// Feasible designs off the front.
    feasible: Vec<(f64, f64)>,
    /// Designs on the front, with their SPEC.
    on_front: Vec<((f64, f64), String)>,
    baseline: Option<(f64, f64)>,
    recommended: Option<(f64, f64)>,
    /// The recommended design's SPEC.
    rec_design: Option<String>,
    /// Bounds of every point above (x: engagement time, y: peak acceleration).
    xb: Bounds,
    yb: Bounds,
}

/// Sorts the designs into the plot's point groups.
fn points(input: &ReportInput) -> Points {
    let front: BTreeSet<usize> = input.pareto_rows().into_iter().collect();
    let mut infeasible = Vec::new();
    let mut feasible = Vec::new();
    let mut on_front: Vec<((f64, f64), String)> = Vec::new();
    let (mut xb, mut yb) = (Bounds::new(), Bounds::new());
    for (i, r) in input.evaluations.iter().enumerate() {
        let Some(p) = objectives_point(r.objectives) else {
            continue;
        };
        xb.add(p.0);
        yb.add(p.1);
        if front.contains(&i) {
            on_front.push((p, r.design.clone()));
        } else if r.feasible && !r.failed {
            feasible.push(p);
        } else {
            infeasible.push(p);
        }
    }
    let baseline = input
        .baseline
        .as_ref()
        .and_then(|b| objectives_point(b.objectives));
    let rec_design = input.recommended_design().map(str::to_owned);
    let recommended = input
        .recommended
        .as_ref()
        .and_then(|r| objectives_point(r.objectives))
        .or_else(|| {
            let d = rec_design.as_deref()?;
            input
                .evaluations
                .iter()
                .find(|r| r.design == d)
                .and_then(|r| objectives_point(r.objectives))
        });
    for p in baseline.iter().chain(recommended.iter()) {
        xb.add(p.0);
        yb.add(p.1);
    }
    Points {
        infeasible,
        feasible,
        on_front,
        baseline,
        recommended,
        rec_design,
        xb,
        yb,
    }
}

/// The legend corner that hides the fewest points and labels.
fn legend_position(pts: &Points, xr: &Range<f64>, yr: &Range<f64>) -> SeriesLabelPosition {
    let xs = xr.end - xr.start;
    let mut covered: Vec<(f64, f64)> = pts
        .infeasible
        .iter()
        .chain(&pts.feasible)
        .copied()
        .collect();
    // Labelled points also occupy their label, to the right.
    for (p, _) in &pts.on_front {
        covered.extend(along(*p, (p.0 + 0.06 * xs, p.1), 4));
    }
    for p in pts.baseline.iter().chain(pts.recommended.iter()) {
        covered.extend(along(*p, (p.0 + 0.2 * xs, p.1), 8));
    }
    let entries = [
        !pts.infeasible.is_empty(),
        !pts.feasible.is_empty(),
        !pts.on_front.is_empty(),
        pts.baseline.is_some(),
        pts.recommended.is_some(),
    ]
    .iter()
    .filter(|b| **b)
    .count();
    let longest = 14 + pts.rec_design.as_deref().map_or(1, str::len);
    legend_corner(&covered, xr, yr, entries, longest.max(26))
}

pub(super) fn draw_pareto(input: &ReportInput, title: &str) -> Result<String, String> {
    let pts = points(input);
    if pts.xb.is_empty() {
        return Err(
            "no simulated design has a finite peak acceleration and engagement time".into(),
        );
    }
    let (xr, yr) = (pts.xb.padded(0.08), pts.yb.padded(0.10));
    let legend_pos = legend_position(&pts, &xr, &yr);
    render(|root| {
        let mut chart = chart_frame(
            root,
            title,
            (&xr, &yr),
            (
                "engagement time t_e [ms]",
                "peak outer-ring acceleration [rad/s²]",
            ),
            XAxis::Numeric,
        )?;
        draw_designs(&mut chart, &pts)?;
        if let Some(p) = pts.baseline {
            let style = BLACK_.filled();
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(p)
                        + Rectangle::new([(-7, -7), (7, 7)], style)
                        + Text::new("baseline", (11, -24), text_style(19).color(&BLACK_)),
                ))?
                .label("baseline")
                .legend(move |(x, y)| Rectangle::new([(x + 4, y - 6), (x + 16, y + 6)], style));
        }
        if let Some(p) = pts.recommended {
            draw_recommended(&mut chart, input, p, pts.rec_design.as_deref())?;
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

/// The infeasible, feasible and front designs, the front labelled.
fn draw_designs(chart: &mut Chart<'_, '_>, pts: &Points) -> DrawResult {
    let (infeasible, feasible, on_front) = (&pts.infeasible, &pts.feasible, &pts.on_front);
    if !infeasible.is_empty() {
        let style = GREY.stroke_width(2);
        chart
            .draw_series(infeasible.iter().map(|&p| Cross::new(p, 6, style)))?
            .label(format!("infeasible or failed ({})", infeasible.len()))
            .legend(move |(x, y)| Cross::new((x + 10, y), 6, style));
    }
    if !feasible.is_empty() {
        let style = BLUE_.stroke_width(2);
        chart
            .draw_series(feasible.iter().map(|&p| Circle::new(p, 6, style)))?
            .label(format!("feasible ({})", feasible.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 6, style));
    }
    if !on_front.is_empty() {
        let style = VERMILLION.filled();
        chart
            .draw_series(on_front.iter().map(|&(p, _)| Circle::new(p, 7, style)))?
            .label(format!("Pareto front ({})", on_front.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 7, style));
        let labels = front_labels(chart, pts);
        chart.draw_series(labels.into_iter().map(|(p, label, dy)| {
            EmptyElement::at(p) + Text::new(label, (9, dy), text_style(15).color(&VERMILLION))
        }))?;
    }
    Ok(())
}

/// One label per front point, with its vertical offset: designs with identical objectives
/// (layout twins) are grouped ("9E (+3 layouts)"); labels are moved apart vertically so none
/// overlaps another or the recommended design's.
fn front_labels(chart: &Chart<'_, '_>, pts: &Points) -> Vec<((f64, f64), String, i32)> {
    let groups = label_groups(&pts.on_front);
    let rec = pts.rec_design.as_deref();
    let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
    if let Some(p) = pts.recommended {
        let (px, py) = chart.backend_coord(&p);
        let w = 9 * (28 + rec.map_or(1, str::len)) as i32;
        placed.push((px + 15, py + 10, px + 15 + w, py + 30));
    }
    if let Some(p) = pts.baseline {
        let (px, py) = chart.backend_coord(&p);
        placed.push((px + 11, py - 24, px + 11 + 80, py - 4));
    }
    let mut labels = Vec::new();
    for (p, label) in &groups {
        if label_is_plain(label, rec) {
            continue;
        }
        let (px, py) = chart.backend_coord(p);
        let w = 8 * label.chars().count() as i32 + 4;
        let mut dy = 4;
        for k in 0..40 {
            let off = if k % 2 == 0 {
                18 * (k / 2)
            } else {
                -18 * (k / 2 + 1)
            };
            let b = (px + 9, py + 4 + off - 12, px + 9 + w, py + 4 + off + 4);
            if !placed
                .iter()
                .any(|q| b.0 < q.2 && q.0 < b.2 && b.1 < q.3 && q.1 < b.3)
            {
                dy = 4 + off;
                placed.push(b);
                break;
            }
        }
        labels.push((*p, label.clone(), dy));
    }
    labels
}

/// The recommended design's ring and label.
fn draw_recommended(
    chart: &mut Chart<'_, '_>,
    input: &ReportInput,
    p: (f64, f64),
    rec_design: Option<&str>,
) -> DrawResult {
    let style = GREEN_.stroke_width(3);
    // Layout twins of the recommendation (the same point) are counted, not drawn.
    let twins = input
        .evaluations
        .iter()
        .filter(|r| objectives_point(r.objectives) == Some(p))
        .count()
        .saturating_sub(1);
    let label = format!(
        "recommended: {}{}",
        rec_design.unwrap_or("?"),
        if twins > 0 {
            format!(" (+{twins} layouts)")
        } else {
            String::new()
        }
    );
    chart
        .draw_series(std::iter::once(
            EmptyElement::at(p)
                + Circle::new((0, 0), 13, style)
                + Text::new(label.clone(), (15, 10), text_style(19).color(&GREEN_)),
        ))?
        .label(label)
        .legend(move |(x, y)| Circle::new((x + 10, y), 8, style));
    Ok(())
}

/// Front points grouped by identical objectives: (point, label). The label is the shortest
/// SPEC of the group, with "(+k layouts)" for the others.
fn label_groups(on_front: &[((f64, f64), String)]) -> Vec<((f64, f64), String)> {
    let mut groups: Vec<((f64, f64), Vec<String>)> = Vec::new();
    for (p, d) in on_front {
        match groups.iter_mut().find(|(q, _)| q == p) {
            Some((_, ds)) => ds.push(d.clone()),
            None => groups.push((*p, vec![d.clone()])),
        }
    }
    groups
        .into_iter()
        .map(|(p, mut ds)| {
            ds.sort_by(|a, b| a.len().cmp(&b.len()).then(a.cmp(b)));
            let label = if ds.len() > 1 {
                format!("{} (+{} layouts)", ds[0], ds.len() - 1)
            } else {
                ds[0].clone()
            };
            (p, label)
        })
        .collect()
}

/// Whether a group's label is just the recommended design (already labelled in green).
fn label_is_plain(label: &str, rec: Option<&str>) -> bool {
    rec.is_some_and(|r| r == label)
}
