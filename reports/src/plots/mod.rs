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
//!
//! This module holds what every plot shares (sizes, palette, bounds, ticks, decimation, the
//! legend corner, the chart frame); each plot is a submodule: [`pareto`], [`traces`] (ring
//! speeds and acceleration), [`forces`] (per-sprag forces), [`liftoff`], [`tornado`]
//! (sensitivity) and [`histogram`] (manufacturing scatter), the last two read from the
//! summary's analyses ([`crate::analyses`]).

use std::error::Error;
use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::input::{Objectives, ReportInput};

mod forces;
mod histogram;
mod liftoff;
mod pareto;
mod tornado;
mod traces;

use forces::sprag_forces_plot;
pub use forces::{LOAD_ONSET_FRACTION, SpragLoad, force_trace, sprag_loads};
use histogram::scatter_plot;
use liftoff::liftoff_plot;
use pareto::pareto_plot;
use tornado::tornado_plot;
use traces::{accel_plot, speeds_plot};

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

#[cfg(test)]
mod tests {
    use super::pareto::draw_pareto;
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
        input.summary.sensitivity.clear();
        input.summary.scatter = None;
        for p in render_all(&input) {
            let reason = p.rendered.expect_err(p.file_name);
            assert!(!reason.is_empty());
        }
    }

    /// The labels of a Pareto SVG: (x, y, text).
    fn front_labels(svg: &str) -> Vec<(i32, i32, String)> {
        let mut out = Vec::new();
        for chunk in svg.split("<text").skip(1) {
            if !chunk.contains("class=\"pareto-label\"") {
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
                .any(|l| l.2.starts_with(&format!("{} (+3 layouts)", base.design))),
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
            // No recorded peak either for slot 4 and beyond.
            t.sprag_peak_force_n.truncate(4);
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
            s.run_liftoff_rad_s_min = f64::NAN;
        }
        input.rated_overrun_speed_rad_s = f64::NAN;
        for r in &mut input.evaluations {
            if let Some(o) = r.objectives.as_mut() {
                o.engagement_time_s = f64::NAN;
            }
        }
        input.baseline = None;
        input.recommended = None;
        let scatter = input.summary.scatter.as_mut().unwrap();
        for s in std::iter::once(&mut scatter.recommended).chain(scatter.runner_up.as_mut()) {
            for o in s.objectives.values_mut() {
                o.build_values.iter_mut().for_each(|v| *v = f64::NAN);
            }
        }
        // Without a sensitivity analysis there is no tornado chart.
        input.summary.sensitivity.clear();
        for p in render_all(&input) {
            assert!(p.rendered.is_err(), "{} should be skipped", p.file_name);
        }
        // With one whose changes are all NaN, the chart still shows the flips.
        let mut input = ReportInput::example();
        for r in &mut input.summary.sensitivity {
            r.objectives_at_low = None;
            r.objectives_at_high = None;
        }
        assert!(tornado_plot(&input).rendered.is_ok());
    }
}
