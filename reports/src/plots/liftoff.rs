//! Lift-off bands per sprag type (the release speeds over the run's speed scale) against the
//! rated overrun speed.

use super::*;

pub(super) fn liftoff_plot(input: &ReportInput) -> PlotOutcome {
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
        .filter(|s| s.run_liftoff_rad_s_min.is_finite() && s.run_liftoff_rad_s_max.is_finite())
        .map(|s| {
            let (lo, hi) = if s.run_liftoff_rad_s_min <= s.run_liftoff_rad_s_max {
                (s.run_liftoff_rad_s_min, s.run_liftoff_rad_s_max)
            } else {
                (s.run_liftoff_rad_s_max, s.run_liftoff_rad_s_min)
            };
            let is_baseline = s.difference_mm == 0.0;
            let name = if s.difference_mm.is_finite() && !is_baseline {
                format!("{} (Δ {:.3} mm)", s.name, s.difference_mm)
            } else {
                s.name.clone()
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
