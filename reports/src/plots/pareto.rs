//! The Pareto plot: every simulated design's peak outer-ring acceleration against its
//! engagement time, the front and the recommendation marked and labelled.
//!
//! Scale: the axes span the feasible designs and the front (the baseline and designs far off
//! that range would squash the front into one band); what lies outside is not drawn but
//! named, with its values, at the top of the label column.
//!
//! Labels never overlap each other or the axes: they sit in a column right of the plotting
//! area, each at its point's height where there is room (a placement pass keeps them at least
//! a line apart and inside the area's height), joined to its point by a thin leader line.
//! The labels are SVG `<text class="pareto-label">` elements, so a render test can measure
//! them in the page.

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::ops::Range;

use plotters::prelude::*;

use super::{
    BLACK_, BLUE_, Bounds, Chart, DrawResult, FONT, GREEN_, GREY, LEGEND_PX, PlotOutcome,
    VERMILLION, WIDTH_PX, XAxis, along, chart_frame, legend_corner, objectives_point, render,
    text_style,
};
use crate::doc::html_escape;
use crate::input::ReportInput;

/// Width of the label column right of the chart, px.
const LABEL_COLUMN_PX: u32 = 250;
/// Label font size, px.
const LABEL_PX: i32 = 15;
/// Vertical distance between two labels' baselines, px (a line of [`LABEL_PX`] text and a gap).
const LABEL_PITCH_PX: i32 = 20;
/// Longest label text, characters (longer SPEC lists are cut and counted).
const MAX_LABEL_CHARS: usize = 30;

pub(super) fn pareto_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Peak outer-ring acceleration vs engagement time".to_owned();
    let pts = points(input);
    let off = pts.off_range_text();
    let caption = format!(
        "Every simulated design: peak outer-ring angular acceleration (rad/s²) against \
         engagement time t_e (ms), on axes spanning the feasible designs and the front{}. \
         Grey crosses: infeasible or failed; blue circles: feasible; vermillion discs: on the \
         Pareto front, labelled in the column on the right (layout twins with identical \
         results share a label); green ring: recommended. Speeds and accelerations under the \
         unit reading: {}",
        if off.is_empty() {
            String::new()
        } else {
            format!(
                " (off that range, named above the labels: {})",
                off.join("; ")
            )
        },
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

/// The points of the Pareto plot, by the way they are drawn, and the plotted range.
struct Points {
    /// Infeasible or failed designs within the range.
    infeasible: Vec<(f64, f64)>,
    /// Feasible designs off the front, within the range.
    feasible: Vec<(f64, f64)>,
    /// Designs on the front, with their SPEC.
    on_front: Vec<((f64, f64), String)>,
    /// The baseline's point.
    baseline: Option<(f64, f64)>,
    /// The recommended design's point.
    recommended: Option<(f64, f64)>,
    /// The recommended design's SPEC.
    rec_design: Option<String>,
    /// Plotted ranges (x: engagement time ms, y: peak acceleration).
    xr: Range<f64>,
    yr: Range<f64>,
    /// Designs with objectives outside the range (not drawn), the baseline excepted.
    off_feasible: usize,
    off_infeasible: usize,
}

impl Points {
    fn inside(&self, p: (f64, f64)) -> bool {
        self.xr.contains(&p.0) && self.yr.contains(&p.1)
    }

    /// What lies off the plotted range, in words (empty: nothing).
    fn off_range_text(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(b) = self.baseline.filter(|b| !self.inside(*b)) {
            v.push(format!(
                "baseline {} rad/s², {} ms",
                crate::fmt::num(b.1, 0),
                crate::fmt::num(b.0, 2)
            ));
        }
        if self.off_feasible > 0 {
            v.push(format!("{} feasible design(s)", self.off_feasible));
        }
        if self.off_infeasible > 0 {
            v.push(format!("{} infeasible or failed", self.off_infeasible));
        }
        v
    }
}

/// Sorts the designs into the plot's point groups and sets the range.
fn points(input: &ReportInput) -> Points {
    let front: BTreeSet<usize> = input.pareto_rows().into_iter().collect();
    let base_design = input.baseline.as_ref().map(|b| b.design.as_str());
    let mut all: Vec<((f64, f64), u8, String)> = Vec::new(); // 0 infeasible, 1 feasible, 2 front
    for (i, r) in input.evaluations.iter().enumerate() {
        let Some(p) = objectives_point(r.objectives) else {
            continue;
        };
        if Some(r.design.as_str()) == base_design && !front.contains(&i) {
            continue;
        }
        let kind = if front.contains(&i) {
            2
        } else if r.feasible && !r.failed {
            1
        } else {
            0
        };
        all.push((p, kind, r.design.clone()));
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
    // The range: the front, the feasible designs and the recommendation; without any, every
    // point (the baseline included).
    let (mut xb, mut yb) = (Bounds::new(), Bounds::new());
    for (p, _, _) in all.iter().filter(|(_, k, _)| *k > 0) {
        xb.add(p.0);
        yb.add(p.1);
    }
    for p in recommended.iter() {
        xb.add(p.0);
        yb.add(p.1);
    }
    if xb.is_empty() {
        for p in all.iter().map(|a| &a.0).chain(baseline.iter()) {
            xb.add(p.0);
            yb.add(p.1);
        }
    }
    let (xr, yr) = (xb.padded(0.08), yb.padded(0.10));
    let mut pts = Points {
        infeasible: Vec::new(),
        feasible: Vec::new(),
        on_front: Vec::new(),
        baseline,
        recommended,
        rec_design,
        xr,
        yr,
        off_feasible: 0,
        off_infeasible: 0,
    };
    for (p, kind, design) in all {
        let inside = pts.inside(p);
        match (kind, inside) {
            (2, _) => pts.on_front.push((p, design)),
            (1, true) => pts.feasible.push(p),
            (1, false) => pts.off_feasible += 1,
            (_, true) => pts.infeasible.push(p),
            (_, false) => pts.off_infeasible += 1,
        }
    }
    pts
}

/// One label of the column: its text, colour, the point it names (pixels) if any.
#[derive(Debug, Clone)]
struct Label {
    text: String,
    colour: RGBColor,
    /// The labelled point, px (`None`: a note, no leader line).
    anchor: Option<(i32, i32)>,
    /// Baseline y of the text after placement, px.
    y: i32,
}

/// Places labels in a column: each at its anchor's height where possible, at least
/// [`LABEL_PITCH_PX`] apart, inside `top..=bottom`; notes (no anchor) first, at the top.
/// Labels beyond the column's capacity are merged into the last one ("+k more").
fn place(mut labels: Vec<Label>, top: i32, bottom: i32) -> Vec<Label> {
    labels.sort_by_key(|l| l.anchor.map_or(i32::MIN, |a| a.1));
    let capacity = (((bottom - top) / LABEL_PITCH_PX) + 1).max(1) as usize;
    if labels.len() > capacity {
        let extra = labels.len() - capacity + 1;
        labels.truncate(capacity - 1);
        labels.push(Label {
            text: format!("+{extra} more on the front (table)"),
            colour: VERMILLION,
            anchor: None,
            y: 0,
        });
    }
    // Wanted heights, then a forward pass (push down) and a backward pass (push up).
    let first = top + LABEL_PX;
    let mut ys: Vec<i32> = labels
        .iter()
        .map(|l| l.anchor.map_or(first, |a| a.1 + LABEL_PX / 3))
        .collect();
    for i in 0..ys.len() {
        let min = if i == 0 {
            first
        } else {
            ys[i - 1] + LABEL_PITCH_PX
        };
        ys[i] = ys[i].max(min);
    }
    for i in (0..ys.len()).rev() {
        let max = if i + 1 == ys.len() {
            bottom
        } else {
            ys[i + 1] - LABEL_PITCH_PX
        };
        ys[i] = ys[i].min(max);
    }
    for (l, y) in labels.iter_mut().zip(ys) {
        l.y = y;
    }
    labels
}

/// The label column as SVG elements: leader lines from each point to its label and the
/// labels (`class="pareto-label"`) starting at `x`.
fn label_svg(labels: &[Label], x: i32) -> String {
    let mut out = String::new();
    let hex = |c: RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
    for l in labels {
        if let Some((ax, ay)) = l.anchor {
            let _ = writeln!(
                out,
                "<polyline class=\"pareto-leader\" fill=\"none\" stroke=\"#8C8C8C\" \
                 stroke-width=\"1\" stroke-dasharray=\"2,3\" points=\"{},{ay} {},{} \"/>",
                ax + 8,
                x - 4,
                l.y - LABEL_PX / 3
            );
        }
        let _ = writeln!(
            out,
            "<text class=\"pareto-label\" x=\"{x}\" y=\"{}\" font-family=\"{FONT}\" \
             font-size=\"{LABEL_PX}\" fill=\"{}\">{}</text>",
            l.y,
            hex(l.colour),
            html_escape(&l.text)
        );
    }
    out
}

pub(super) fn draw_pareto(input: &ReportInput, title: &str) -> Result<String, String> {
    let pts = points(input);
    if pts.on_front.is_empty()
        && pts.feasible.is_empty()
        && pts.infeasible.is_empty()
        && pts.recommended.is_none()
    {
        return Err(
            "no simulated design has a finite peak acceleration and engagement time".into(),
        );
    }
    let (xr, yr) = (pts.xr.clone(), pts.yr.clone());
    let legend_pos = {
        let mut covered: Vec<(f64, f64)> = pts
            .infeasible
            .iter()
            .chain(&pts.feasible)
            .copied()
            .collect();
        // Labelled points also occupy their leader line, to the right edge.
        for p in pts
            .on_front
            .iter()
            .map(|(p, _)| p)
            .chain(pts.recommended.iter())
            .chain(pts.baseline.iter())
        {
            covered.extend(along(*p, (xr.end, p.1), 12));
        }
        legend_corner(&covered, &xr, &yr, 4, 26)
    };
    let column: RefCell<Option<(Vec<Label>, i32)>> = RefCell::new(None);
    let mut svg = render(|root| {
        let (left, _) = root.split_horizontally(WIDTH_PX - LABEL_COLUMN_PX);
        let mut chart = chart_frame(
            &left,
            title,
            (&xr, &yr),
            (
                "engagement time t_e [ms]",
                "peak outer-ring acceleration [rad/s²]",
            ),
            XAxis::Numeric,
        )?;
        draw_designs(&mut chart, &pts)?;
        if let Some(p) = pts.baseline.filter(|p| pts.inside(*p)) {
            let style = BLACK_.filled();
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(p) + Rectangle::new([(-7, -7), (7, 7)], style),
                ))?
                .label("baseline")
                .legend(move |(x, y)| Rectangle::new([(x + 4, y - 6), (x + 16, y + 6)], style));
        }
        if let Some(p) = pts.recommended {
            let style = GREEN_.stroke_width(3);
            chart
                .draw_series(std::iter::once(Circle::new(p, 13, style)))?
                .label("recommended")
                .legend(move |(x, y)| Circle::new((x + 10, y), 8, style));
        }
        chart
            .configure_series_labels()
            .position(legend_pos.clone())
            .label_font(text_style(LEGEND_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK_)
            .draw()?;
        let area = chart.plotting_area().get_pixel_range();
        let labels = column_labels(&chart, &pts, input);
        *column.borrow_mut() = Some((place(labels, area.1.start, area.1.end - 4), area.0.end + 14));
        Ok(())
    })?;
    if let Some((labels, x)) = column.into_inner() {
        let at = svg.rfind("</svg>").unwrap_or(svg.len());
        svg.insert_str(at, &label_svg(&labels, x));
    }
    Ok(svg)
}

/// The column's labels: what lies off the range (notes), the front's groups of identical
/// points, and the recommendation.
fn column_labels(chart: &Chart<'_, '_>, pts: &Points, input: &ReportInput) -> Vec<Label> {
    let mut labels: Vec<Label> = Vec::new();
    let off = pts.off_range_text();
    if !off.is_empty() {
        labels.push(Label {
            text: "off the range (not drawn):".into(),
            colour: BLACK_,
            anchor: None,
            y: 0,
        });
        for o in off {
            labels.push(Label {
                text: o,
                colour: BLACK_,
                anchor: None,
                y: 0,
            });
        }
    }
    if let Some(p) = pts.baseline.filter(|p| pts.inside(*p)) {
        labels.push(Label {
            text: "baseline".into(),
            colour: BLACK_,
            anchor: Some(chart.backend_coord(&p)),
            y: 0,
        });
    }
    let rec = pts.rec_design.as_deref();
    for (p, members) in label_groups(&pts.on_front) {
        let is_rec = rec.is_some_and(|r| members.iter().any(|m| m == r));
        let text = group_text(&members, is_rec.then_some(rec).flatten());
        labels.push(Label {
            text,
            colour: if is_rec { GREEN_ } else { VERMILLION },
            anchor: Some(chart.backend_coord(&p)),
            y: 0,
        });
    }
    if let (Some(p), Some(r)) = (pts.recommended, rec)
        && !pts.on_front.iter().any(|(_, d)| d == r)
    {
        let twins = input
            .evaluations
            .iter()
            .filter(|e| objectives_point(e.objectives) == Some(p))
            .count()
            .saturating_sub(1);
        labels.push(Label {
            text: cut(&if twins > 0 {
                format!("{r} (+{twins} layouts), recommended")
            } else {
                format!("{r}, recommended")
            }),
            colour: GREEN_,
            anchor: Some(chart.backend_coord(&p)),
            y: 0,
        });
    }
    labels
}

/// `s` cut to [`MAX_LABEL_CHARS`] with an ellipsis.
fn cut(s: &str) -> String {
    if s.chars().count() <= MAX_LABEL_CHARS {
        s.to_owned()
    } else {
        let mut c: String = s.chars().take(MAX_LABEL_CHARS - 1).collect();
        c.push('…');
        c
    }
}

/// A group's label: the shortest SPEC (the recommendation if it is one of them), with
/// "+k layouts" for the others, and ", recommended".
fn group_text(members: &[String], rec: Option<&str>) -> String {
    let lead = rec.map_or_else(|| members[0].clone(), str::to_owned);
    let others = members.len() - 1;
    let twins = if others > 0 {
        format!(" (+{others} layouts)")
    } else {
        String::new()
    };
    let tail = if rec.is_some() { ", recommended" } else { "" };
    let full = format!("{lead}{twins}{tail}");
    if full.chars().count() <= MAX_LABEL_CHARS {
        return full;
    }
    // Keep the suffix; cut the SPEC.
    let keep = MAX_LABEL_CHARS.saturating_sub(twins.chars().count() + tail.chars().count() + 1);
    format!(
        "{}…{twins}{tail}",
        lead.chars().take(keep.max(1)).collect::<String>()
    )
}

/// The infeasible, feasible and front designs.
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
    }
    Ok(())
}

/// Front points grouped by identical objectives: (point, SPECs, shortest first).
fn label_groups(on_front: &[((f64, f64), String)]) -> Vec<((f64, f64), Vec<String>)> {
    let mut groups: Vec<((f64, f64), Vec<String>)> = Vec::new();
    for (p, d) in on_front {
        match groups.iter_mut().find(|(q, _)| q == p) {
            Some((_, ds)) => ds.push(d.clone()),
            None => groups.push((*p, vec![d.clone()])),
        }
    }
    for (_, ds) in &mut groups {
        ds.sort_by(|a, b| a.len().cmp(&b.len()).then(a.cmp(b)));
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(y: i32) -> Label {
        Label {
            text: "x".into(),
            colour: VERMILLION,
            anchor: Some((10, y)),
            y: 0,
        }
    }

    #[test]
    fn placement_keeps_labels_a_line_apart_and_inside() {
        let labels: Vec<Label> = [100, 101, 102, 103, 500, 499].map(label).to_vec();
        let placed = place(labels, 50, 530);
        let mut ys: Vec<i32> = placed.iter().map(|l| l.y).collect();
        ys.sort_unstable();
        assert!(
            ys.windows(2).all(|w| w[1] - w[0] >= LABEL_PITCH_PX),
            "{ys:?}"
        );
        assert!(ys.iter().all(|y| (50..=530).contains(y)), "{ys:?}");
    }

    #[test]
    fn too_many_labels_are_merged_into_a_count() {
        let labels: Vec<Label> = (0..100).map(|i| label(60 + i)).collect();
        let placed = place(labels, 50, 530);
        assert!(placed.len() <= ((530 - 50) / LABEL_PITCH_PX + 1) as usize);
        assert!(placed.last().unwrap().text.contains("more"));
        let mut ys: Vec<i32> = placed.iter().map(|l| l.y).collect();
        ys.sort_unstable();
        assert!(ys.windows(2).all(|w| w[1] - w[0] >= LABEL_PITCH_PX));
        assert!(ys.iter().all(|y| (50..=530).contains(y)));
    }

    #[test]
    fn long_labels_are_cut() {
        let t = group_text(&["B@1,2,3,4,6,7,8,9,11,12,13,14".into(), "x".into()], None);
        assert!(t.chars().count() <= MAX_LABEL_CHARS, "{t}");
        assert!(t.ends_with("(+1 layouts)"), "{t}");
    }

    #[test]
    fn the_range_leaves_out_a_far_baseline_and_names_it() {
        let mut input = ReportInput::example();
        if let Some(b) = input.baseline.as_mut() {
            b.objectives.as_mut().unwrap().peak_accel_rad_s2 = 1e6;
        }
        let pts = points(&input);
        assert!(pts.yr.end < 1e5);
        assert!(pts.off_range_text()[0].starts_with("baseline"));
        let svg = draw_pareto(&input, "t").unwrap();
        assert!(svg.contains("class=\"pareto-label\""));
        assert!(svg.contains("baseline 1000000"));
    }
}
