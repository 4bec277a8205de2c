//! Ring speeds and outer-ring acceleration over time: the baseline against the recommended
//! design (and any other traces), one line per trace and ring.

use super::*;
use crate::input::Trace;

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

pub(super) fn speeds_plot(input: &ReportInput) -> PlotOutcome {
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

pub(super) fn accel_plot(input: &ReportInput) -> PlotOutcome {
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
