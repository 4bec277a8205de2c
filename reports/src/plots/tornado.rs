//! The sensitivity tornado: the recommended design's change in the first objective at both
//! ends of every assumption's range, ends with another recommendation marked; read from the
//! summary's sensitivity rows ([`crate::analyses::sensitivity`]).

use super::*;
use crate::analyses::SensitivityView;

pub(super) fn tornado_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Sensitivity of the recommendation to each assumption".to_owned();
    let objective = crate::analyses::sensitivity_objective(&input.summary);
    let caption = format!(
        "One assumption at a time at the low and high end of its stated range, the others \
         nominal: change (%) of the recommended design's {} (sky blue: low end, orange: high \
         end; an end where the rule recommends another design is drawn in vermillion and \
         labelled with that design). Rows ordered by the largest change; a row without a bar \
         is one where the recommended design was not simulated (screened out) at that end.",
        if objective.is_empty() {
            "first objective"
        } else {
            &objective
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
    let mut rows = crate::analyses::sensitivity(&input.summary);
    if rows.is_empty() {
        return Err("no sensitivity analysis was run".into());
    }
    let width = |r: &SensitivityView<'_>| {
        [
            r.low.objective_change_percent,
            r.high.objective_change_percent,
        ]
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |m, v| m.max(v.abs()))
            + if r.low.flips || r.high.flips {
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
            r.low.objective_change_percent,
            r.high.objective_change_percent,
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
            let short = r
                .row
                .parameter
                .rsplit('.')
                .next()
                .unwrap_or(&r.row.parameter);
            match r.row.flips_at {
                Some(f) => format!("{short} (flips at {} {})", crate::fmt::sig(f), r.row.unit),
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
            for (end, colour, dy) in [(&r.low, SKY, -0.17), (&r.high, ORANGE, 0.17)] {
                let (value, flips, answer) = (end.objective_change_percent, end.flips, &end.answer);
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
