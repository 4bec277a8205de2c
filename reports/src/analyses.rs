//! The report's reading of the summary's sensitivity and manufacturing scatter
//! ([`Summary::sensitivity`], [`Summary::scatter`]): the rows the tornado chart, the histogram
//! and the sections show, derived here from the one schema so that the report and
//! `summary.json` cannot disagree. What the summary does not hold directly is derived, not
//! stored twice: whether an end flips the answer (it differs from [`Summary::recommended`]),
//! the change of the recommendation's first objective at each end, and the labels and units
//! of the keys ([`crate::labels`]).
//!
//! A missing number is NaN here (shown as "n/a", skipped in plots), as in
//! [`crate::input`].

use crate::labels::{constraint_label, metric_label, unit_of_key};
use crate::schema::{Answer, ScatterEntry, Sensitivity, Summary};

/// One end of a sensitivity input's range, as the report shows it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SensitivityEnd {
    /// The rule's answer there: a short SPEC, "no feasible design" or "no valid clutch".
    pub answer: String,
    /// The answer differs from the nominal recommendation.
    pub flips: bool,
    /// Change (%) of the nominal recommendation's first objective there (NaN: it was not
    /// simulated at that end, or there is no nominal value).
    pub objective_change_percent: f64,
}

/// One sensitivity input as the report shows it: the summary's row with both ends read.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SensitivityView<'a> {
    /// The summary's row (parameter, unit, range, source, `flips_at`).
    pub row: &'a Sensitivity,
    /// The low end.
    pub low: SensitivityEnd,
    /// The high end.
    pub high: SensitivityEnd,
    /// What the answer changes to at `row.flips_at`, worded as [`SensitivityEnd::answer`].
    pub flips_to: Option<String>,
}

/// The sensitivity rows in the summary's order (empty: the analysis was not run).
pub(crate) fn sensitivity(summary: &Summary) -> Vec<SensitivityView<'_>> {
    let recommended = summary.recommended.as_ref();
    let nominal_design = recommended.map(|r| r.design.as_str());
    // The nominal recommendation's first objective, which the objectives at each end are
    // compared with.
    let nominal_objective = recommended
        .zip(summary.objectives.first())
        .and_then(|(r, key)| r.objectives.value(key));
    let end = |answer: &Answer, objectives: &Option<Vec<f64>>| {
        let design = answer.design();
        SensitivityEnd {
            answer: answer.short(),
            // An end without a design, or any end when there is no nominal recommendation,
            // gives another answer.
            flips: design.is_none() || design != nominal_design,
            objective_change_percent: match (
                objectives.as_ref().and_then(|v| v.first()),
                nominal_objective,
            ) {
                (Some(x), Some(y)) => 100.0 * (x / y - 1.0),
                _ => f64::NAN,
            },
        }
    };
    summary
        .sensitivity
        .iter()
        .map(|row| SensitivityView {
            row,
            low: end(&row.answer_at_low, &row.objectives_at_low),
            high: end(&row.answer_at_high, &row.objectives_at_high),
            flips_to: row.flips_to.as_ref().map(Answer::short),
        })
        .collect()
}

/// The objective whose change the sensitivity rows report, in words ("": none declared).
pub(crate) fn sensitivity_objective(summary: &Summary) -> String {
    summary
        .objectives
        .first()
        .map(|k| metric_label(k))
        .unwrap_or_default()
}

/// The spread of one objective over a design's builds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ScatterObjective<'a> {
    /// The objective's key (`peak_accel_rad_s2`, …).
    pub key: &'a str,
    /// The objective in words.
    pub name: String,
    /// Its unit, from the key.
    pub unit: String,
    /// 5th percentile, in `unit` (NaN: none).
    pub p5: f64,
    /// Median, in `unit` (NaN: none).
    pub p50: f64,
    /// 95th percentile, in `unit` (NaN: none).
    pub p95: f64,
    /// Every build's finite value, ascending, in `unit`.
    pub values: &'a [f64],
    /// The design's nominal (unscattered) value, in `unit` (`None`: not known).
    pub nominal: Option<f64>,
}

/// The Monte Carlo builds of one design, as the report shows them.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct DesignBuilds<'a> {
    /// Short SPEC.
    pub design: &'a str,
    /// Builds simulated or attempted.
    pub builds: usize,
    /// Share (0–1) of builds passing every constraint (NaN: no builds).
    pub pass_share: f64,
    /// Half-width of the uniform scatter of each long sprag's Δ, mm.
    pub tolerance_mm: f64,
    /// Each objective's spread, in the study's objective order (the histogram shows the
    /// first).
    pub objectives: Vec<ScatterObjective<'a>>,
    /// The constraints the failing builds violate in words, with their counts
    /// ("limit attitude (PCE): 2").
    pub failures: Vec<String>,
}

/// The builds of the recommendation, then of the runner-up (empty: the scatter was not run).
pub(crate) fn scatter(summary: &Summary) -> Vec<DesignBuilds<'_>> {
    let Some(scatter) = &summary.scatter else {
        return Vec::new();
    };
    std::iter::once(&scatter.recommended)
        .chain(scatter.runner_up.as_ref())
        .map(|e| design_builds(summary, e, scatter.tolerance_mm))
        .collect()
}

/// One design's builds, its objectives in the study's order.
fn design_builds<'a>(
    summary: &'a Summary,
    e: &'a ScatterEntry,
    tolerance_mm: f64,
) -> DesignBuilds<'a> {
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    DesignBuilds {
        design: &e.design,
        builds: e.builds,
        pass_share: nan(e.pass_share),
        tolerance_mm,
        objectives: summary
            .objectives
            .iter()
            .filter_map(|key| Some((key, e.objectives.get(key)?)))
            .map(|(key, p)| ScatterObjective {
                key,
                name: metric_label(key),
                unit: unit_of_key(key),
                p5: nan(p.p5),
                p50: nan(p.p50),
                p95: nan(p.p95),
                values: &p.build_values,
                nominal: e.nominal.value(key),
            })
            .collect(),
        failures: e
            .failures
            .iter()
            .map(|(k, n)| format!("{}: {n}", constraint_label(k)))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ReportInput;

    #[test]
    fn answers_are_short_and_flips_are_read_against_the_recommendation() {
        let mut summary = ReportInput::example().summary;
        let row = &mut summary.sensitivity[0];
        let no_clutch = Answer::NoValidClutch {
            reason: "no installed gap".into(),
        };
        row.answer_at_high = no_clutch.clone();
        row.flips_to = Some(no_clutch);
        let rows = sensitivity(&summary);
        let r = &rows[0];
        assert_eq!((r.low.answer.as_str(), r.low.flips), ("9E", true));
        assert_eq!(
            (r.high.answer.as_str(), r.high.flips),
            ("no valid clutch", true)
        );
        assert_eq!(r.flips_to.as_deref(), Some("no valid clutch"));
        let r = &rows[1];
        assert_eq!((r.low.answer.as_str(), r.low.flips), ("6E", false));
        assert!((r.low.objective_change_percent + 3.1).abs() < 1e-9);
        // Without a recommendation every answer is another one and no change is known.
        summary.recommended = None;
        let r = &sensitivity(&summary)[1];
        assert!(r.low.flips && r.high.flips);
        assert!(r.low.objective_change_percent.is_nan());
    }

    #[test]
    fn scatter_is_read_in_the_objective_order_with_labels_from_the_keys() {
        let summary = ReportInput::example().summary;
        let designs = scatter(&summary);
        assert_eq!(
            designs.iter().map(|d| d.design).collect::<Vec<_>>(),
            ["6E", "9E"]
        );
        let o = &designs[0].objectives[0];
        assert_eq!(
            (o.key, o.name.as_str(), o.unit.as_str()),
            (
                "peak_accel_rad_s2",
                "peak outer-ring acceleration",
                "rad/s²"
            )
        );
        assert_eq!(designs[0].failures, ["limit attitude (PCE): 2"]);
        assert!(o.nominal.is_some());
    }
}
