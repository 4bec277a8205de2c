//! The manufacturing-scatter histogram: the first objective over the scattered builds of the
//! recommended design and the runner-up, with their 5th, 50th and 95th percentiles; read
//! from the summary's scatter ([`crate::analyses::scatter`]).

use super::*;
use crate::analyses::DesignBuilds;

pub(super) fn scatter_plot(input: &ReportInput) -> PlotOutcome {
    let title = "Manufacturing scatter: Monte Carlo builds".to_owned();
    let scatter = crate::analyses::scatter(&input.summary);
    let (name, unit) = scatter
        .first()
        .and_then(|s| s.objectives.first())
        .map(|o| (o.name.clone(), o.unit.clone()))
        .unwrap_or_default();
    let caption = format!(
        "Histogram of the {name} ({unit}) over the Monte Carlo builds of each design, every \
         long sprag's wedge difference Δ drawn uniformly within ±{} mm of its nominal value. \
         Dashed lines: each design's nominal value (no scatter). Legend: share of the builds \
         that pass every constraint.",
        scatter
            .first()
            .map_or_else(|| "?".to_owned(), |s| crate::fmt::sig(s.tolerance_mm))
    );
    PlotOutcome {
        file_name: "scatter.svg",
        html_id: "scatter-plot",
        title: title.clone(),
        caption,
        rendered: draw_scatter(&scatter, &title),
    }
}

fn draw_scatter(scatter: &[DesignBuilds<'_>], title: &str) -> Result<String, String> {
    let sets: Vec<(String, Vec<f64>, f64)> = scatter
        .iter()
        .filter_map(|s| {
            let o = s.objectives.first()?;
            let v: Vec<f64> = o.values.iter().copied().filter(|x| x.is_finite()).collect();
            (!v.is_empty()).then(|| (s.design.to_owned(), v, s.pass_share))
        })
        .collect();
    // Each design's nominal (unscattered) value, marked by a dashed line.
    let nominals: Vec<Option<f64>> = scatter
        .iter()
        .filter(|s| {
            s.objectives
                .first()
                .is_some_and(|o| o.values.iter().any(|x| x.is_finite()))
        })
        .map(|s| s.objectives.first()?.nominal.filter(|v| v.is_finite()))
        .collect();
    if sets.is_empty() {
        return Err("no manufacturing-scatter build produced an objective value".into());
    }
    let unit = scatter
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
    for n in nominals.iter().flatten() {
        xb.add(*n);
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
        for (k, ((design, _, _), nominal)) in sets.iter().zip(&nominals).enumerate() {
            let Some(n) = *nominal else { continue };
            let colour = colours[k % colours.len()];
            let style = colour.stroke_width(3);
            chart
                .draw_series(DashedLineSeries::new(
                    [(n, 0.0), (n, ymax * 1.12)],
                    8,
                    5,
                    style,
                ))?
                .label(format!("{design} nominal: {}", crate::fmt::sig_trim(n, 5)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            chart.draw_series(std::iter::once(
                EmptyElement::at((n, ymax * 1.12))
                    + Text::new(
                        format!("{design} nominal"),
                        (4, -4 - 18 * k as i32),
                        text_style(LEGEND_PX).color(&colour),
                    ),
            ))?;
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
