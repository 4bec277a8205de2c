//! SVG plots drawn with plotters (SVG backend only, plotters' naive font metrics: the
//! browser or viewer picks the actual sans-serif font).
//!
//! Every plot is rendered to a `String` so the same bytes go into `plots/<name>.svg` and
//! inline into `report.html`. A plot whose data are missing or all non-finite is skipped
//! with a reason (the report says so); non-finite samples inside a series break the line
//! rather than being drawn as zeros. Nothing here panics on bad data.
//!
//! Sizes: 1000 × 620 px with 18 px tick labels and 20 px axis titles, which stays readable
//! when a plot is printed at full text width on A4. Colours are the Okabe–Ito palette
//! (colour-blind safe) and every category also differs by marker or dash pattern, so the
//! plots survive greyscale printing.

use std::collections::BTreeSet;
use std::error::Error;
use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::input::{Objectives, ReportInput, Trace};

/// Plot width, px.
pub const WIDTH_PX: u32 = 1000;
/// Plot height, px.
pub const HEIGHT_PX: u32 = 620;

const FONT: &str = "sans-serif";
const CAPTION_PX: u32 = 26;
const TICK_PX: u32 = 18;
const AXIS_PX: u32 = 20;
const LEGEND_PX: u32 = 17;
/// Series longer than this are reduced by min/max bucketing (peaks are kept).
const MAX_POINTS_PER_SERIES: usize = 1600;

const BLACK_: RGBColor = RGBColor(0, 0, 0);
const GREY: RGBColor = RGBColor(140, 140, 140);
const BLUE_: RGBColor = RGBColor(0, 114, 178);
const ORANGE: RGBColor = RGBColor(230, 159, 0);
const VERMILLION: RGBColor = RGBColor(213, 94, 0);
const GREEN_: RGBColor = RGBColor(0, 158, 115);
const PURPLE: RGBColor = RGBColor(204, 121, 167);
const SKY: RGBColor = RGBColor(86, 180, 233);

/// One plot of the report: where it goes, what it shows, and its SVG or why it was skipped.
#[derive(Debug, Clone)]
pub struct PlotOutcome {
    /// File name under `plots/` ("pareto.svg").
    pub file_name: &'static str,
    /// Element id of the figure in report.html ("pareto-plot").
    pub html_id: &'static str,
    /// Figure title.
    pub title: String,
    /// Figure caption: what is plotted, in which units.
    pub caption: String,
    /// The SVG document, or the reason the plot was skipped.
    pub rendered: Result<String, String>,
}

type DrawResult = Result<(), Box<dyn Error>>;

/// Render all plots of the report (pareto, speeds, accel, sprag forces, lift-off).
pub fn render_all(input: &ReportInput) -> Vec<PlotOutcome> {
    vec![
        pareto_plot(input),
        speeds_plot(input),
        accel_plot(input),
        sprag_forces_plot(input),
        liftoff_plot(input),
        tornado_plot(input),
        scatter_plot(input),
    ]
}

fn render(
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> DrawResult,
) -> Result<String, String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (WIDTH_PX, HEIGHT_PX)).into_drawing_area();
        let result = root
            .fill(&WHITE)
            .map_err(|e| e.to_string())
            .and_then(|()| draw(&root).map_err(|e| e.to_string()))
            .and_then(|()| root.present().map_err(|e| e.to_string()));
        result.map_err(|e| format!("drawing failed: {e}"))?;
    }
    Ok(buf)
}

/// Running min/max of finite values.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    lo: f64,
    hi: f64,
}

impl Bounds {
    fn new() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }
    fn is_empty(&self) -> bool {
        self.lo > self.hi
    }
    /// The range widened by `frac` of its span each side (a degenerate range gets a span).
    fn padded(&self, frac: f64) -> Range<f64> {
        if self.is_empty() {
            return 0.0..1.0;
        }
        let span = self.hi - self.lo;
        let pad = if span > 0.0 {
            span * frac
        } else {
            (self.lo.abs() * 0.05)
                .max(1e-9)
                .max(if self.lo == 0.0 { 1.0 } else { 0.0 })
        };
        (self.lo - pad)..(self.hi + pad)
    }
}

/// Tick label with as many decimals as the axis span needs.
fn tick(v: f64, span: f64) -> String {
    // plotters places at most 11 labels at steps of 1, 2 or 5 × 10^k, so the step is at
    // least span / 10: that many decimals always suffice.
    let step = span / 10.0;
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    let s = format!("{v:.decimals$}");
    // Avoid "-0".
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_owned()
    } else {
        s
    }
}

/// Split a series at non-finite points into runs of finite points.
fn finite_runs(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Reduce a run to at most about `max_points` points, keeping each bucket's min and max.
fn decimate(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points || max_points < 4 {
        return points.to_vec();
    }
    let buckets = max_points / 2;
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(max_points + 2);
    for chunk in points.chunks(size) {
        let (mut imin, mut imax) = (0, 0);
        for (k, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = k;
            }
            if p.1 > chunk[imax].1 {
                imax = k;
            }
        }
        let (a, b) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}

/// Runs of (time ms, value) for one trace channel, decimated.
fn series(time_s: &[f64], values: &[f64]) -> Vec<Vec<(f64, f64)>> {
    finite_runs(time_s.iter().zip(values).map(|(&t, &v)| (t * 1e3, v)))
        .into_iter()
        .map(|r| decimate(&r, MAX_POINTS_PER_SERIES))
        .collect()
}

fn objectives_point(o: Option<Objectives>) -> Option<(f64, f64)> {
    let o = o?;
    let p = (o.engagement_time_s * 1e3, o.peak_accel_rad_s2);
    (p.0.is_finite() && p.1.is_finite()).then_some(p)
}

/// The legend corner that covers the fewest data points, given the legend's entries and
/// longest label (plotters cannot place a legend automatically). Ties prefer the upper
/// right, then upper left, lower right, lower left.
fn legend_corner(
    points: &[(f64, f64)],
    xr: &Range<f64>,
    yr: &Range<f64>,
    entries: usize,
    longest_label: usize,
) -> SeriesLabelPosition {
    // Approximate plotting area and legend box, px.
    let area_w = f64::from(WIDTH_PX - 160);
    let area_h = f64::from(HEIGHT_PX - 150);
    let legend_w = 44.0 + longest_label as f64 * f64::from(LEGEND_PX) * 0.56;
    let legend_h = entries as f64 * f64::from(LEGEND_PX + 6) + 16.0;
    let fw = (legend_w / area_w + 0.03).min(0.95);
    let fh = (legend_h / area_h + 0.03).min(0.95);
    let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
    let norm: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .map(|p| ((p.0 - xr.start) / xs, (p.1 - yr.start) / ys))
        .collect();
    let count = |right: bool, upper: bool| {
        norm.iter()
            .filter(|(u, v)| {
                let in_x = if right { *u >= 1.0 - fw } else { *u <= fw };
                let in_y = if upper { *v >= 1.0 - fh } else { *v <= fh };
                in_x && in_y
            })
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ]
    .into_iter()
    .map(|(pos, right, upper)| (count(right, upper), pos))
    .min_by_key(|(n, _)| *n)
    .map_or(SeriesLabelPosition::UpperRight, |(_, pos)| pos)
}

/// Points along the straight segment a–b, for [`legend_corner`].
fn along(a: (f64, f64), b: (f64, f64), n: usize) -> impl Iterator<Item = (f64, f64)> {
    (0..=n).map(move |i| {
        let f = i as f64 / n as f64;
        (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1))
    })
}

fn text_style(px: u32) -> TextStyle<'static> {
    (FONT, px).into_font().into()
}

/// A chart with two `f64` axes, as drawn by [`chart_frame`].
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// How [`chart_frame`] labels the x axis (the y axis is always numeric).
#[derive(Debug, Clone, Copy)]
enum XAxis<'n> {
    /// Numbers, with as many decimals as the span needs ([`tick`]).
    Numeric,
    /// One name per bar: `names[i]` under x = i, no vertical grid lines. The x range must be
    /// [-0.5, n - 0.5]: with at most n + 1 labels on it plotters' tick step is 1.
    Categories(&'n [String]),
}

/// The frame shared by every plot, drawn on `root`: `title` as caption, the axes over `xr` ×
/// `yr` titled `x_desc` and `y_desc`, x tick labels as `x_axis` says (y: as many decimals as
/// the span needs, [`tick`]), and a light grid. Returns the chart to draw the series into.
fn chart_frame<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    (xr, yr): (&Range<f64>, &Range<f64>),
    (x_desc, y_desc): (&str, &str),
    x_axis: XAxis<'_>,
) -> Result<Chart<'a, 'b>, Box<dyn Error>> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, text_style(CAPTION_PX))
        .margin(20)
        .x_label_area_size(64)
        .y_label_area_size(100)
        .build_cartesian_2d(xr.clone(), yr.clone())?;
    let (xs, ys) = (xr.end - xr.start, yr.end - yr.start);
    let fx = |v: &f64| match x_axis {
        XAxis::Numeric => tick(*v, xs),
        XAxis::Categories(names) => {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        }
    };
    let fy = |v: &f64| tick(*v, ys);
    let mut mesh = chart.configure_mesh();
    if let XAxis::Categories(names) = x_axis {
        mesh.disable_x_mesh().x_labels(names.len() + 1);
    }
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(text_style(TICK_PX))
        .axis_desc_style(text_style(AXIS_PX))
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .max_light_lines(2)
        .light_line_style(RGBColor(240, 240, 240))
        .draw()?;
    Ok(chart)
}

// ---------------------------------------------------------------------------------------
// Pareto
// ---------------------------------------------------------------------------------------

fn pareto_plot(input: &ReportInput) -> PlotOutcome {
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

fn draw_pareto(input: &ReportInput, title: &str) -> Result<String, String> {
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
    if xb.is_empty() {
        return Err(
            "no simulated design has a finite peak acceleration and engagement time".into(),
        );
    }
    let (xr, yr) = (xb.padded(0.08), yb.padded(0.10));
    let xs = xr.end - xr.start;
    let legend_pos = {
        let mut pts: Vec<(f64, f64)> = infeasible.iter().chain(&feasible).copied().collect();
        // Labelled points also occupy their label, to the right.
        for (p, _) in &on_front {
            pts.extend(along(*p, (p.0 + 0.06 * xs, p.1), 4));
        }
        for p in baseline.iter().chain(recommended.iter()) {
            pts.extend(along(*p, (p.0 + 0.2 * xs, p.1), 8));
        }
        let entries = [
            !infeasible.is_empty(),
            !feasible.is_empty(),
            !on_front.is_empty(),
            baseline.is_some(),
            recommended.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        let longest = 14 + rec_design.as_deref().map_or(1, str::len);
        legend_corner(&pts, &xr, &yr, entries, longest.max(26))
    };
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
            // One label per point: designs with identical objectives (layout twins) are
            // grouped ("9E (+3 layouts)"); labels are moved apart vertically so none overlaps
            // another or the recommended design's.
            let groups = label_groups(&on_front);
            let rec = rec_design.clone();
            let mut placed: Vec<(i32, i32, i32, i32)> = Vec::new();
            if let Some(p) = recommended {
                let (px, py) = chart.backend_coord(&p);
                let w = 9 * (28 + rec.as_deref().map_or(1, str::len)) as i32;
                placed.push((px + 15, py + 10, px + 15 + w, py + 30));
            }
            if let Some(p) = baseline {
                let (px, py) = chart.backend_coord(&p);
                placed.push((px + 11, py - 24, px + 11 + 80, py - 4));
            }
            let mut labels = Vec::new();
            for (p, label) in &groups {
                if label_is_plain(label, rec.as_deref()) {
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
            chart.draw_series(labels.into_iter().map(|(p, label, dy)| {
                EmptyElement::at(p) + Text::new(label, (9, dy), text_style(15).color(&VERMILLION))
            }))?;
        }
        if let Some(p) = baseline {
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
        if let Some(p) = recommended {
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
                rec_design.clone().unwrap_or_else(|| "?".into()),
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

// ---------------------------------------------------------------------------------------
// Ring speeds and acceleration
// ---------------------------------------------------------------------------------------

/// Traces in plotting order (baseline, recommended, then the others) with their colours.
fn ordered_traces(input: &ReportInput) -> Vec<(&Trace, RGBColor)> {
    let mut out: Vec<&Trace> = Vec::new();
    if let Some(t) = input.baseline_trace() {
        out.push(t);
    }
    if let Some(t) = input.recommended_trace()
        && !out.iter().any(|o| std::ptr::eq(*o, t))
    {
        out.push(t);
    }
    for t in &input.traces {
        if !out.iter().any(|o| std::ptr::eq(*o, t)) {
            out.push(t);
        }
    }
    let base = input.baseline_trace();
    let mut others = [BLUE_, ORANGE, PURPLE, SKY, GREEN_].into_iter().cycle();
    out.into_iter()
        .map(|t| {
            let colour = if base.is_some_and(|b| std::ptr::eq(b, t)) {
                BLACK_
            } else {
                others.next().unwrap_or(BLUE_)
            };
            (t, colour)
        })
        .collect()
}

fn speeds_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Ring speeds during engagement".to_owned();
    let caption = format!(
        "Inner (solid) and outer (dashed) ring speed, rad/s, against time, ms; baseline in \
         black, recommended design in colour, on shared axes. Unit reading: {}",
        input.study.unit_reading
    );
    let traces = ordered_traces(input);
    let mut channels = Vec::new();
    for (t, colour) in &traces {
        channels.push(Channel {
            label: format!("{}: inner ring", t.label),
            runs: series(&t.time_s, &t.inner_speed_rad_s),
            colour: *colour,
            dashed: false,
        });
        channels.push(Channel {
            label: format!("{}: outer ring", t.label),
            runs: series(&t.time_s, &t.outer_speed_rad_s),
            colour: *colour,
            dashed: true,
        });
    }
    PlotOutcome {
        file_name: "speeds.svg",
        html_id: "speeds-plot",
        title: title.clone(),
        caption,
        rendered: draw_lines(&title, "ring speed [rad/s]", &channels),
    }
}

fn accel_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Outer-ring angular acceleration during engagement".to_owned();
    let caption = format!(
        "Outer-ring angular acceleration, rad/s², against time, ms; baseline in black, \
         recommended design in colour. The peak is the impact the long sprags are meant to \
         cut. Unit reading: {}",
        input.study.unit_reading
    );
    let channels: Vec<Channel> = ordered_traces(input)
        .into_iter()
        .map(|(t, colour)| Channel {
            label: t.label.clone(),
            runs: series(&t.time_s, &t.outer_accel_rad_s2),
            colour,
            dashed: false,
        })
        .collect();
    PlotOutcome {
        file_name: "accel.svg",
        html_id: "accel-plot",
        title: title.clone(),
        caption,
        rendered: draw_lines(&title, "outer-ring acceleration [rad/s²]", &channels),
    }
}

struct Channel {
    label: String,
    runs: Vec<Vec<(f64, f64)>>,
    colour: RGBColor,
    dashed: bool,
}

fn draw_lines(title: &str, y_desc: &str, channels: &[Channel]) -> Result<String, String> {
    let (mut xb, mut yb) = (Bounds::new(), Bounds::new());
    for c in channels {
        for p in c.runs.iter().flatten() {
            xb.add(p.0);
            yb.add(p.1);
        }
    }
    if channels.is_empty() {
        return Err("no engagement trace was given".into());
    }
    if xb.is_empty() {
        return Err("the engagement traces hold no finite samples".into());
    }
    let (xr, yr) = (xb.padded(0.0), yb.padded(0.06));
    let legend = {
        let pts: Vec<(f64, f64)> = channels
            .iter()
            .flat_map(|c| c.runs.iter().flatten())
            .copied()
            .collect();
        let shown: Vec<&Channel> = channels.iter().filter(|c| !c.runs.is_empty()).collect();
        let longest = shown
            .iter()
            .map(|c| c.label.chars().count())
            .max()
            .unwrap_or(10);
        legend_corner(&pts, &xr, &yr, shown.len(), longest)
    };
    render(|root| {
        let mut chart = chart_frame(
            root,
            title,
            (&xr, &yr),
            ("time [ms]", y_desc),
            XAxis::Numeric,
        )?;
        for c in channels {
            let style = c.colour.stroke_width(2);
            let dashed = c.dashed;
            let mut first = true;
            for run in &c.runs {
                let anno = if dashed {
                    chart.draw_series(DashedLineSeries::new(run.iter().copied(), 10, 6, style))?
                } else {
                    chart.draw_series(LineSeries::new(run.iter().copied(), style))?
                };
                if first {
                    anno.label(c.label.clone()).legend(move |(x, y)| {
                        // Dashed: two short strokes; solid: one continuous stroke.
                        let gap = if dashed { 14 } else { 8 };
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (8, 0)], style)
                            + PathElement::new(vec![(gap, 0), (22, 0)], style)
                    });
                    first = false;
                }
            }
        }
        chart
            .configure_series_labels()
            .position(legend.clone())
            .label_font(text_style(LEGEND_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK_)
            .draw()?;
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------
// Per-sprag forces
// ---------------------------------------------------------------------------------------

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
    /// Peak normal force, N (`None`: no finite sample).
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
                peak_force_n: (!peak.is_empty()).then_some(peak.hi),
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

fn sprag_forces_plot(input: &ReportInput) -> PlotOutcome {
    let trace = force_trace(input);
    let label = trace.map_or_else(|| "?".to_owned(), |t| t.label.clone());
    let title = format!("Per-sprag normal force, design {label}");
    let caption = format!(
        "Normal contact force of each sprag, N, against time, ms, for design {label}. Long \
         sprags: thick vermillion lines; short sprags: thin blue lines. Triangles mark where \
         each sprag first carries load (force ≥ {:.0} % of the largest sprag force in the run).",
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

// ---------------------------------------------------------------------------------------
// Lift-off bands
// ---------------------------------------------------------------------------------------

fn liftoff_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Lift-off speed band per sprag type".to_owned();
    let caption = format!(
        "Centrifugal lift-off speed band of each sprag type, rad/s (bar: lowest to highest \
         over one revolution, gravity helping or opposing), against the rated overrun speed \
         ({} rad/s, dashed line).",
        crate::fmt::num(input.rated_overrun_speed_rad_s, 1)
    );
    PlotOutcome {
        file_name: "liftoff.svg",
        html_id: "liftoff-plot",
        title: title.clone(),
        caption,
        rendered: draw_liftoff(input, &title),
    }
}

fn draw_liftoff(input: &ReportInput, title: &str) -> Result<String, String> {
    let bands: Vec<(String, f64, f64, bool)> = input
        .statics
        .iter()
        .filter(|s| s.liftoff_rad_s_min.is_finite() && s.liftoff_rad_s_max.is_finite())
        .map(|s| {
            let (lo, hi) = if s.liftoff_rad_s_min <= s.liftoff_rad_s_max {
                (s.liftoff_rad_s_min, s.liftoff_rad_s_max)
            } else {
                (s.liftoff_rad_s_max, s.liftoff_rad_s_min)
            };
            let is_baseline = s.difference_mm == 0.0;
            let name = if s.difference_mm.is_finite() && !is_baseline {
                format!("{} (Δ {:.3} mm)", s.type_name, s.difference_mm)
            } else {
                s.type_name.clone()
            };
            (name, lo, hi, is_baseline)
        })
        .collect();
    if bands.is_empty() {
        return Err("no sprag type has a finite lift-off band".into());
    }
    let rated = input.rated_overrun_speed_rad_s;
    let mut yb = Bounds::new();
    for b in &bands {
        yb.add(b.1);
        yb.add(b.2);
    }
    yb.add(rated);
    let n = bands.len();
    // With at most n + 1 labels on [-0.5, n - 0.5], plotters' tick step is 1: one label per
    // bar, at the bar's centre.
    let xr = -0.5f64..n as f64 - 0.5;
    let yr = yb.padded(0.12);
    let ys = yr.end - yr.start;
    let legend_pos = {
        let mut pts = Vec::new();
        for (i, (_, lo, hi, _)) in bands.iter().enumerate() {
            let x = i as f64;
            for dx in [-0.3, 0.0, 0.3] {
                // The bar and its value label above it.
                pts.extend(along((x + dx, *lo), (x + dx, *hi + 0.08 * ys), 10));
            }
        }
        if rated.is_finite() {
            pts.extend(along((-0.5, rated), (n as f64 - 0.5, rated), 10 * n));
        }
        let has_base = bands.iter().any(|b| b.3);
        let has_long = bands.iter().any(|b| !b.3);
        let entries =
            usize::from(has_base) + usize::from(has_long) + usize::from(rated.is_finite());
        legend_corner(&pts, &(-0.5..n as f64 - 0.5), &yr, entries, 34)
    };
    render(|root| {
        let names: Vec<String> = bands.iter().map(|b| b.0.clone()).collect();
        let mut chart = chart_frame(
            root,
            title,
            (&xr, &yr),
            ("sprag type", "lift-off speed [rad/s]"),
            XAxis::Categories(&names),
        )?;
        let fill_long = BLUE_.mix(0.75).filled();
        let fill_base = GREY.mix(0.75).filled();
        let mut have_long = false;
        let mut have_base = false;
        for (i, (_, lo, hi, is_base)) in bands.iter().enumerate() {
            let x = i as f64;
            let fill = if *is_base { fill_base } else { fill_long };
            let anno = chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, *lo), (x + 0.3, *hi)],
                fill,
            )))?;
            if *is_base && !have_base {
                anno.label("lift-off band, baseline sprag")
                    .legend(move |(x, y)| Rectangle::new([(x + 2, y - 7), (x + 20, y + 7)], fill));
                have_base = true;
            } else if !*is_base && !have_long {
                anno.label("lift-off band, long sprag")
                    .legend(move |(x, y)| Rectangle::new([(x + 2, y - 7), (x + 20, y + 7)], fill));
                have_long = true;
            }
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, *lo), (x + 0.3, *hi)],
                BLACK_.stroke_width(1),
            )))?;
            chart.draw_series(std::iter::once(
                EmptyElement::at((x - 0.3, *hi))
                    + Text::new(
                        format!("{lo:.0}–{hi:.0}"),
                        (0, -22),
                        text_style(15).color(&BLACK_),
                    ),
            ))?;
        }
        if rated.is_finite() {
            let style = VERMILLION.stroke_width(3);
            chart
                .draw_series(DashedLineSeries::new(
                    [(-0.5, rated), (n as f64 - 0.5, rated)],
                    12,
                    7,
                    style,
                ))?
                .label(format!("rated overrun speed {rated:.0} rad/s"))
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (9, 0)], style)
                        + PathElement::new(vec![(14, 0), (22, 0)], style)
                });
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

// ---------------------------------------------------------------------------------------
// Sensitivity (tornado) and manufacturing scatter (histogram)
// ---------------------------------------------------------------------------------------

fn tornado_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Sensitivity of the recommendation to each assumption".to_owned();
    let caption = format!(
        "One assumption at a time at the low and high end of its stated range, the others \
         nominal: change (%) of the recommended design's {} (sky blue: low end, orange: high \
         end; an end where the rule recommends another design is drawn in vermillion and \
         labelled with that design). Rows ordered by the largest change; a row without a bar \
         is one where the recommended design was not simulated (screened out) at that end.",
        if input.sensitivity_objective.is_empty() {
            "first objective"
        } else {
            &input.sensitivity_objective
        }
    );
    PlotOutcome {
        file_name: "tornado.svg",
        html_id: "tornado-plot",
        title: title.clone(),
        caption,
        rendered: draw_tornado(input, &title),
    }
}

fn draw_tornado(input: &ReportInput, title: &str) -> Result<String, String> {
    if input.sensitivity.is_empty() {
        return Err("no sensitivity analysis was run".into());
    }
    let mut rows: Vec<&crate::input::SensitivityRow> = input.sensitivity.iter().collect();
    let width = |r: &crate::input::SensitivityRow| {
        [
            r.objective_change_low_percent,
            r.objective_change_high_percent,
        ]
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs()))
            + if r.flips_low || r.flips_high {
                1e6
            } else {
                0.0
            }
    };
    // Largest at the top (the highest y index).
    rows.sort_by(|a, b| width(a).total_cmp(&width(b)));
    let mut xb = Bounds::new();
    xb.add(0.0);
    for r in &rows {
        for v in [
            r.objective_change_low_percent,
            r.objective_change_high_percent,
        ] {
            if v.is_finite() {
                xb.add(v);
            }
        }
    }
    if xb.hi - xb.lo < 1e-9 {
        xb.add(-1.0);
        xb.add(1.0);
    }
    let span = xb.hi - xb.lo;
    // Room for the flip labels on both sides.
    let xr = (xb.lo - 0.35 * span)..(xb.hi + 0.35 * span);
    let n = rows.len();
    let yr = -0.5f64..n as f64 - 0.5;
    // The key's last part, with the flip value when there is one (kept out of the plot area so
    // that it never collides with the bars' labels).
    let names: Vec<String> = rows
        .iter()
        .map(|r| {
            let short = r.parameter.rsplit('.').next().unwrap_or(&r.parameter);
            match r.flips_at {
                Some(f) => format!("{short} (flips at {} {})", crate::fmt::sig(f), r.unit),
                None => short.to_string(),
            }
        })
        .collect();
    render(|root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, text_style(CAPTION_PX))
            .margin(20)
            .x_label_area_size(64)
            .y_label_area_size(420)
            .build_cartesian_2d(xr.clone(), yr.clone())?;
        let xs = xr.end - xr.start;
        let fx = |v: &f64| tick(*v, xs);
        let fy = |v: &f64| {
            let i = v.round();
            if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
                names[i as usize].clone()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(n + 1)
            .x_desc("change of the recommended design's objective [%]")
            .y_desc("assumption")
            .label_style(text_style(TICK_PX))
            .axis_desc_style(text_style(AXIS_PX))
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .max_light_lines(2)
            .light_line_style(RGBColor(240, 240, 240))
            .draw()?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, -0.5), (0.0, n as f64 - 0.5)],
            BLACK_.stroke_width(1),
        )))?;
        for (i, r) in rows.iter().enumerate() {
            let y = i as f64;
            for (value, flips, answer, colour, dy) in [
                (
                    r.objective_change_low_percent,
                    r.flips_low,
                    &r.recommended_at_low,
                    SKY,
                    -0.17,
                ),
                (
                    r.objective_change_high_percent,
                    r.flips_high,
                    &r.recommended_at_high,
                    ORANGE,
                    0.17,
                ),
            ] {
                let fill = if flips { VERMILLION } else { colour };
                let v = if value.is_finite() { value } else { 0.0 };
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, y + dy - 0.15), (v, y + dy + 0.15)],
                    fill.mix(0.85).filled(),
                )))?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, y + dy - 0.15), (v, y + dy + 0.15)],
                    BLACK_.stroke_width(1),
                )))?;
                if flips {
                    let (dx, anchor_x) = if v < 0.0 { (-8, v) } else { (8, v) };
                    let label = format!("→ {answer}");
                    let px = if dx < 0 {
                        -8 - 9 * label.chars().count() as i32
                    } else {
                        dx
                    };
                    chart.draw_series(std::iter::once(
                        EmptyElement::at((anchor_x, y + dy))
                            + Text::new(label, (px, -8), text_style(15).color(&VERMILLION)),
                    ))?;
                }
            }
        }
        Ok(())
    })
}

fn scatter_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Manufacturing scatter: Monte Carlo builds".to_owned();
    let (name, unit) = input
        .scatter
        .first()
        .and_then(|s| s.objectives.first())
        .map(|o| (o.name.clone(), o.unit.clone()))
        .unwrap_or_default();
    let caption = format!(
        "Histogram of the {name} ({unit}) over the Monte Carlo builds of each design, every \
         long sprag's wedge difference Δ drawn uniformly within ±{} mm of its nominal value. \
         Legend: share of the builds that pass every constraint.",
        input
            .scatter
            .first()
            .map_or_else(|| "?".to_owned(), |s| crate::fmt::sig(s.tolerance_mm))
    );
    PlotOutcome {
        file_name: "scatter.svg",
        html_id: "scatter-plot",
        title: title.clone(),
        caption,
        rendered: draw_scatter(input, &title),
    }
}

fn draw_scatter(input: &ReportInput, title: &str) -> Result<String, String> {
    let sets: Vec<(String, Vec<f64>, f64)> = input
        .scatter
        .iter()
        .filter_map(|s| {
            let o = s.objectives.first()?;
            let v: Vec<f64> = o.values.iter().copied().filter(|x| x.is_finite()).collect();
            (!v.is_empty()).then(|| (s.design.clone(), v, s.pass_share))
        })
        .collect();
    if sets.is_empty() {
        return Err("no manufacturing-scatter build produced an objective value".into());
    }
    let unit = input
        .scatter
        .first()
        .and_then(|s| s.objectives.first())
        .map(|o| format!("{} [{}]", o.name, o.unit))
        .unwrap_or_default();
    let mut xb = Bounds::new();
    for (_, v, _) in &sets {
        for x in v {
            xb.add(*x);
        }
    }
    if xb.hi - xb.lo < 1e-12 * xb.hi.abs().max(1.0) {
        let d = 1e-3 * xb.hi.abs().max(1.0);
        xb.add(xb.lo - d);
        xb.add(xb.hi + d);
    }
    const BINS: usize = 24;
    let w = (xb.hi - xb.lo) / BINS as f64;
    let counts: Vec<Vec<usize>> = sets
        .iter()
        .map(|(_, v, _)| {
            let mut c = vec![0usize; BINS];
            for x in v {
                let b = (((x - xb.lo) / w).floor() as usize).min(BINS - 1);
                c[b] += 1;
            }
            c
        })
        .collect();
    let ymax = counts.iter().flatten().copied().max().unwrap_or(1) as f64;
    let xr = xb.padded(0.05);
    let yr = 0.0..ymax * 1.3 + 1.0;
    render(|root| {
        let mut chart = chart_frame(root, title, (&xr, &yr), (&unit, "builds"), XAxis::Numeric)?;
        let colours = [BLUE_, ORANGE, GREEN_, PURPLE];
        for (k, ((design, v, pass), c)) in sets.iter().zip(&counts).enumerate() {
            let colour = colours[k % colours.len()];
            let fill = colour.mix(0.45).filled();
            chart
                .draw_series(c.iter().enumerate().filter(|(_, n)| **n > 0).map(|(b, n)| {
                    let x0 = xb.lo + b as f64 * w;
                    Rectangle::new([(x0, 0.0), (x0 + w, *n as f64)], fill)
                }))?
                .label(format!(
                    "{design}: {} builds, {:.0} % pass",
                    v.len(),
                    100.0 * pass
                ))
                .legend(move |(x, y)| Rectangle::new([(x + 2, y - 7), (x + 20, y + 7)], fill));
            chart.draw_series(c.iter().enumerate().filter(|(_, n)| **n > 0).map(|(b, n)| {
                let x0 = xb.lo + b as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w, *n as f64)], colour.stroke_width(1))
            }))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(text_style(LEGEND_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK_)
            .draw()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_split_at_nan() {
        let runs = finite_runs([(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0), (3.0, 4.0)]);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 3.0), (3.0, 4.0)]]);
    }

    #[test]
    fn decimation_keeps_peaks() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 4321 { 100.0 } else { (i as f64).sin() }))
            .collect();
        let d = decimate(&pts, 500);
        assert!(d.len() <= 502);
        assert!(d.iter().any(|p| p.1 == 100.0));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn ticks_have_sensible_decimals() {
        assert_eq!(tick(7500.0, 4000.0), "7500");
        assert_eq!(tick(0.2, 1.0), "0.2");
        assert_eq!(tick(0.05, 0.5), "0.05");
        assert_eq!(tick(-0.0, 1.0), "0.0");
    }

    #[test]
    fn example_renders_every_plot() {
        let input = ReportInput::example();
        for p in render_all(&input) {
            let svg = p
                .rendered
                .unwrap_or_else(|e| panic!("{} skipped: {e}", p.file_name));
            assert!(svg.starts_with("<svg"), "{}", p.file_name);
            assert!(svg.trim_end().ends_with("</svg>"), "{}", p.file_name);
        }
    }

    #[test]
    fn empty_input_skips_plots_with_reasons() {
        let mut input = ReportInput::example();
        input.evaluations.clear();
        input.pareto.clear();
        input.baseline = None;
        input.recommended = None;
        input.traces.clear();
        input.statics.clear();
        input.sensitivity.clear();
        input.scatter.clear();
        for p in render_all(&input) {
            let reason = p.rendered.expect_err(p.file_name);
            assert!(!reason.is_empty());
        }
    }

    /// Vermillion (front) labels of a Pareto SVG: (x, y, text).
    fn front_labels(svg: &str) -> Vec<(i32, i32, String)> {
        let mut out = Vec::new();
        for chunk in svg.split("<text").skip(1) {
            if !chunk.contains("fill=\"#D55E00\"") {
                continue;
            }
            let attr = |name: &str| -> i32 {
                let at = chunk.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
                chunk[at..at + chunk[at..].find('"').unwrap()]
                    .parse()
                    .unwrap()
            };
            let text = chunk[chunk.find('>').unwrap() + 1..chunk.find("</text>").unwrap()]
                .trim()
                .to_string();
            out.push((attr("x"), attr("y"), text));
        }
        out
    }

    #[test]
    fn pareto_labels_group_twins_and_do_not_overlap() {
        let mut input = ReportInput::example();
        // Three layout twins of the first front design at its point, and a design a hair away.
        let first = input.pareto[0];
        let base = input.evaluations[first].clone();
        for k in 0..3 {
            let mut twin = base.clone();
            twin.design = format!("{}@{k}", base.design);
            input.pareto.push(input.evaluations.len());
            input.evaluations.push(twin);
        }
        let mut near = base.clone();
        near.design = "NEAR".into();
        if let Some(o) = near.objectives.as_mut() {
            o.peak_accel_rad_s2 *= 1.0005;
        }
        input.pareto.push(input.evaluations.len());
        input.evaluations.push(near);
        let svg = draw_pareto(&input, "t").unwrap();
        let labels = front_labels(&svg);
        assert!(
            labels
                .iter()
                .any(|l| l.2 == format!("{} (+3 layouts)", base.design)),
            "{labels:?}"
        );
        assert!(!labels.iter().any(|l| l.2.contains('@')), "{labels:?}");
        for (i, a) in labels.iter().enumerate() {
            for b in &labels[i + 1..] {
                let (wa, wb) = (
                    8 * a.2.chars().count() as i32,
                    8 * b.2.chars().count() as i32,
                );
                let overlap_x = a.0 < b.0 + wb && b.0 < a.0 + wa;
                let overlap_y = (a.1 - b.1).abs() < 14;
                assert!(!(overlap_x && overlap_y), "{a:?} overlaps {b:?}");
            }
        }
    }

    #[test]
    fn legend_avoids_the_data() {
        let pts: Vec<(f64, f64)> = (0..50).map(|i| (9.0 + i as f64 * 0.02, 9.5)).collect();
        let pos = legend_corner(&pts, &(0.0..10.0), &(0.0..10.0), 3, 20);
        assert!(!matches!(pos, SeriesLabelPosition::UpperRight));
        let pos = legend_corner(&[], &(0.0..10.0), &(0.0..10.0), 3, 20);
        assert!(matches!(pos, SeriesLabelPosition::UpperRight));
    }

    #[test]
    fn ragged_traces_do_not_panic() {
        let mut input = ReportInput::example();
        for t in &mut input.traces {
            t.sprag_types.clear();
            t.sprag_long.truncate(3);
            t.inner_speed_rad_s.truncate(10);
            t.sprag_normal_force_n[2].truncate(5);
            t.sprag_normal_force_n[4].clear();
        }
        for p in render_all(&input) {
            assert!(p.rendered.is_ok(), "{}: {:?}", p.file_name, p.rendered);
        }
        let loads = sprag_loads(input.recommended_trace().unwrap());
        assert_eq!(loads[4].onset_s, None);
        assert_eq!(loads[4].peak_force_n, None);
    }

    #[test]
    fn nan_everywhere_does_not_panic() {
        let mut input = ReportInput::example();
        for t in &mut input.traces {
            t.time_s.iter_mut().for_each(|v| *v = f64::NAN);
        }
        for s in &mut input.statics {
            s.liftoff_rad_s_min = f64::NAN;
        }
        input.rated_overrun_speed_rad_s = f64::NAN;
        for r in &mut input.evaluations {
            if let Some(o) = r.objectives.as_mut() {
                o.engagement_time_s = f64::NAN;
            }
        }
        input.baseline = None;
        input.recommended = None;
        for s in &mut input.scatter {
            for o in &mut s.objectives {
                o.values.iter_mut().for_each(|v| *v = f64::NAN);
            }
        }
        // Without a sensitivity analysis there is no tornado chart.
        input.sensitivity.clear();
        for p in render_all(&input) {
            assert!(p.rendered.is_err(), "{} should be skipped", p.file_name);
        }
        // With one whose changes are all NaN, the chart still shows the flips.
        let mut input = ReportInput::example();
        for r in &mut input.sensitivity {
            r.objective_change_low_percent = f64::NAN;
            r.objective_change_high_percent = f64::NAN;
        }
        assert!(tornado_plot(&input).rendered.is_ok());
    }
}
