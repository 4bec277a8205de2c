//! Converters from the optimiser's outcomes to the report's rows (`reports::input`), shared by
//! the report ([`super::report`]) and the recommendation ([`super::recommendation`]); they live
//! apart from both so that neither imports the other's helpers (the recommendation is called
//! by the report).

use optimizer::clutch::design::Design;
use optimizer::clutch::problem::ClutchProblem;
use optimizer::problem::{Outcome, Problem};
use reports::input as ri;

/// The report's objective columns of an outcome (`None` without peak and engagement time).
pub(super) fn objectives_of(o: &Outcome, names: &[String]) -> Option<ri::Objectives> {
    let get = |n: &str| o.metrics.get(n).copied();
    let _ = names;
    Some(ri::Objectives {
        peak_accel_rad_s2: get("peak_accel_rad_s2")?,
        engagement_time_s: get("engagement_time_s")?,
        response_time_s: get("response_time_s").unwrap_or(f64::NAN),
    })
}

/// Every constraint's margin of an outcome.
pub(super) fn margins(o: &Outcome) -> Vec<ri::Margin> {
    o.constraints
        .iter()
        .map(|c| ri::Margin {
            constraint: c.name.clone(),
            margin: c.margin,
        })
        .collect()
}

/// A design's long slots, comma-separated.
pub(super) fn slots_text(d: &Design) -> String {
    d.long_slots()
        .iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// The report's summary row of one design.
pub(super) fn run_summary(problem: &ClutchProblem, d: &Design, o: &Outcome) -> ri::RunSummary {
    ri::RunSummary {
        design: problem.short_spec(d),
        types: d.long_types().join("+"),
        slots: slots_text(d),
        objectives: objectives_of(o, &problem.objective_names()),
        max_speed_difference_rad_s: o.metrics.get("max_speed_difference_rad_s").copied(),
    }
}

/// The study's objective name of a calibration quantity (the calibration calls the peak
/// acceleration `peak_outer_accel_rad_s2`; the other names are shared).
pub(super) fn objective_of_quantity(quantity: &str) -> &str {
    match quantity {
        "peak_outer_accel_rad_s2" => "peak_accel_rad_s2",
        other => other,
    }
}

/// The model's resolution on the quantities the rule compares: the largest |relative
/// residual| of the calibration's baseline figures among `names` (the study's objective
/// names; the calibration calls the peak acceleration `peak_outer_accel_rad_s2`), with the
/// objective it belongs to. The recommendation's sentences and the report's verdict both read
/// this one figure.
pub(super) fn objective_residual_max(
    record: &model::calibration::CalibrationRecord,
    names: &[String],
) -> Option<(f64, String)> {
    record
        .residuals
        .iter()
        .filter_map(|r| {
            let n = objective_of_quantity(r.name.strip_prefix("baseline.")?).to_string();
            names.contains(&n).then_some((r.residual.abs(), n))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// Why a design is not feasible, as evaluations.csv says it: its failure, else its binding
/// constraint when violated (`None`: feasible).
pub(super) fn why_not_feasible(o: &Outcome) -> Option<String> {
    o.failure_message().map(str::to_owned).or_else(|| {
        o.binding_constraint().filter(|c| !c.ok).map(|c| {
            let why = if c.reason.is_empty() {
                "violated"
            } else {
                &c.reason
            };
            format!("{}: {why}", c.name)
        })
    })
}
