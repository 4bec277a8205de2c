//! Interpretations the report derives from its typed input, shared by the verdict box and
//! the sections: which designs the model cannot tell apart from the recommendation, and
//! what the manufacturing scatter does to the rule's choice.
//!
//! Nothing here re-runs a model: every figure is read from [`ReportInput`] (the evaluations,
//! the summary's scatter builds, [`crate::input::DecisionBasis`]), so the words and the tables
//! agree.

use crate::analyses::{DesignBuilds, ScatterObjective};
use crate::input::{Objectives, ReportInput};

/// An objective's value by its key (`peak_accel_rad_s2`, `engagement_time_s`,
/// `response_time_s`; `None` for another key or a non-finite value).
pub fn objective_value(o: &Objectives, key: &str) -> Option<f64> {
    let v = match key {
        "peak_accel_rad_s2" => o.peak_accel_rad_s2,
        "engagement_time_s" => o.engagement_time_s,
        "response_time_s" => o.response_time_s,
        _ => return None,
    };
    v.is_finite().then_some(v)
}

/// The feasible designs whose every objective lies within a relative resolution of the
/// recommendation's.
#[derive(Debug, Clone, PartialEq)]
pub struct Indistinguishable {
    /// The engine's relative integration tolerance.
    pub engine_rtol: f64,
    /// Designs (SPECs) within `engine_rtol` of the recommendation in every objective,
    /// layout twins included, the recommendation excluded.
    pub within_engine: Vec<String>,
    /// The largest calibration residual (fraction), if calibrated.
    pub calibration_residual: Option<f64>,
    /// The quantity of that residual, in words.
    pub calibration_quantity: Option<String>,
    /// Designs within the calibration residual in every objective (superset of
    /// `within_engine`; empty without a calibration).
    pub within_calibration: Vec<String>,
    /// The largest relative difference, over the objectives, of the nearest other feasible
    /// design (`None`: no other feasible design).
    pub nearest: Option<(String, f64)>,
}

/// The designs the model cannot tell apart from the recommendation (`None`: no
/// recommendation, or no decision basis).
pub fn indistinguishable(input: &ReportInput) -> Option<Indistinguishable> {
    let basis = input.decision.as_ref()?;
    let rec = input.recommended_design()?;
    let rec_obj = input
        .evaluations
        .iter()
        .find(|r| r.design == rec)?
        .objectives?;
    // Largest relative difference over the study's objectives.
    let distance = |o: &Objectives| -> Option<f64> {
        basis
            .objectives
            .iter()
            .map(|k| {
                let (a, b) = (objective_value(o, k)?, objective_value(&rec_obj, k)?);
                Some(if b == 0.0 {
                    (a - b).abs()
                } else {
                    (a / b - 1.0).abs()
                })
            })
            .try_fold(0.0_f64, |m, d| Some(m.max(d?)))
    };
    let mut others: Vec<(String, f64)> = input
        .evaluations
        .iter()
        .filter(|r| r.feasible && !r.failed && r.design != rec)
        .filter_map(|r| Some((r.design.clone(), distance(r.objectives.as_ref()?)?)))
        .collect();
    others.sort_by(|a, b| a.1.total_cmp(&b.1).then_with(|| a.0.cmp(&b.0)));
    let within = |tol: f64| -> Vec<String> {
        others
            .iter()
            .filter(|(_, d)| *d <= tol)
            .map(|(s, _)| s.clone())
            .collect()
    };
    Some(Indistinguishable {
        engine_rtol: basis.engine_rtol,
        within_engine: within(basis.engine_rtol),
        calibration_residual: basis.calibration_residual_max,
        calibration_quantity: basis.calibration_residual_quantity.clone(),
        within_calibration: basis
            .calibration_residual_max
            .map(within)
            .unwrap_or_default(),
        nearest: others.first().cloned(),
    })
}

/// One design's builds on the rule's ranking objective.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignScatter {
    /// Design SPEC.
    pub design: String,
    /// Builds simulated.
    pub builds: usize,
    /// Share of builds passing every constraint (0–1; NaN: no builds).
    pub pass_share: f64,
    /// The design's nominal value (`None`: not given).
    pub nominal: Option<f64>,
    /// 5th percentile, median and 95th percentile over the builds.
    pub p5: f64,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest relative distance of the 5th or 95th percentile from the nominal value
    /// (`None`: no nominal value).
    pub spread_rel: Option<f64>,
    /// The 5–95 % band of the builds leaves the rule's tolerance around the nominal value.
    pub exceeds_tolerance: bool,
}

/// What the manufacturing scatter does to the rule's choice, on the objective the rule ranks
/// by first.
#[derive(Debug, Clone, PartialEq)]
pub struct ScatterEffect {
    /// The objective's name in words.
    pub objective: String,
    /// Its unit.
    pub unit: String,
    /// The rule's relative tolerance.
    pub tolerance_rel: f64,
    /// The recommendation's builds.
    pub pick: DesignScatter,
    /// The runner-up's builds, if they were simulated.
    pub runner_up: Option<DesignScatter>,
    /// Whether the pick keeps its rank over the runner-up when both are judged at their
    /// builds' medians with the rule's tolerance (`None`: no runner-up scatter).
    pub pick_survives: Option<bool>,
}

fn ranking_objective<'a, 'b>(
    s: &'b DesignBuilds<'a>,
    key: &str,
) -> Option<&'b ScatterObjective<'a>> {
    s.objectives
        .iter()
        .find(|o| o.key == key)
        .or(s.objectives.first())
}

fn design_scatter(s: &DesignBuilds<'_>, o: &ScatterObjective<'_>, tol: f64) -> DesignScatter {
    let nominal = o.nominal.filter(|v| v.is_finite() && *v != 0.0);
    let spread_rel = nominal.map(|n| ((o.p5 / n - 1.0).abs()).max((o.p95 / n - 1.0).abs()));
    DesignScatter {
        design: s.design.to_owned(),
        builds: s.builds,
        pass_share: s.pass_share,
        nominal,
        p5: o.p5,
        p50: o.p50,
        p95: o.p95,
        spread_rel,
        exceeds_tolerance: spread_rel.is_some_and(|r| r > tol),
    }
}

/// The scatter's effect on the rule's choice (`None`: no scatter of the recommendation).
///
/// The pick survives when its builds' median stays within the rule's tolerance of the
/// runner-up's builds' median on the ranking objective (lower is better), the same test a
/// lexicographic stage applies to nominal values.
pub fn scatter_effect(input: &ReportInput) -> Option<ScatterEffect> {
    let rec = input.recommended_design()?;
    let (key, tol) = input.decision.as_ref().map_or(("", 0.0), |d| {
        (d.ranking_objective.as_str(), d.tolerance_rel)
    });
    let scatter = crate::analyses::scatter(&input.summary);
    let pick_s = scatter.iter().find(|s| s.design == rec)?;
    let pick_o = ranking_objective(pick_s, key)?;
    let pick = design_scatter(pick_s, pick_o, tol);
    let runner_up = input
        .runner_up()
        .and_then(|ru| scatter.iter().find(|s| s.design == ru))
        .and_then(|s| Some(design_scatter(s, ranking_objective(s, key)?, tol)));
    let pick_survives = runner_up.as_ref().and_then(|ru| {
        (pick.p50.is_finite() && ru.p50.is_finite()).then_some(pick.p50 <= ru.p50 * (1.0 + tol))
    });
    Some(ScatterEffect {
        objective: pick_o.name.clone(),
        unit: pick_o.unit.clone(),
        tolerance_rel: tol,
        pick,
        runner_up,
        pick_survives,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scatter_outside_tolerance_is_flagged_and_moves_the_rank() {
        let mut input = ReportInput::example();
        let key = "peak_accel_rad_s2";
        let scatter = input.summary.scatter.as_mut().unwrap();
        // The pick's builds all 3 % above its nominal value, the runner-up's on its own.
        let nominal = scatter.recommended.nominal.value(key).unwrap();
        let set = |p: &mut crate::schema::Percentiles, (p5, p50, p95): (f64, f64, f64)| {
            (p.p5, p.p50, p.p95) = (Some(p5), Some(p50), Some(p95));
        };
        let pick = scatter.recommended.objectives.get_mut(key).unwrap();
        set(pick, (nominal * 1.03, nominal * 1.035, nominal * 1.04));
        let ru = scatter.runner_up.as_mut().unwrap();
        let ru_nominal = nominal * 1.001;
        ru.nominal.0.insert(key.into(), Some(ru_nominal));
        set(
            ru.objectives.get_mut(key).unwrap(),
            (ru_nominal, ru_nominal, ru_nominal),
        );
        let e = scatter_effect(&input).unwrap();
        assert!(e.pick.exceeds_tolerance);
        assert!(!e.runner_up.as_ref().unwrap().exceeds_tolerance);
        assert_eq!(e.pick_survives, Some(false));
        // Builds inside the tolerance keep the pick.
        let scatter = input.summary.scatter.as_mut().unwrap();
        let pick = scatter.recommended.objectives.get_mut(key).unwrap();
        set(pick, (nominal * 0.995, nominal, nominal * 1.005));
        let e = scatter_effect(&input).unwrap();
        assert!(!e.pick.exceeds_tolerance);
        assert_eq!(e.pick_survives, Some(true));
    }

    #[test]
    fn indistinguishable_designs_are_those_within_the_resolution() {
        let mut input = ReportInput::example();
        let rec = input.recommended_design().unwrap().to_owned();
        let base = input
            .evaluations
            .iter()
            .find(|r| r.design == rec)
            .unwrap()
            .clone();
        for (name, f) in [("TWIN", 1.0 + 1e-7), ("NEAR", 1.005), ("FAR", 1.2)] {
            let mut r = base.clone();
            r.design = name.into();
            r.objectives.as_mut().unwrap().peak_accel_rad_s2 *= f;
            input.evaluations.push(r);
        }
        let d = indistinguishable(&input).unwrap();
        assert!(d.within_engine.contains(&"TWIN".to_owned()));
        assert!(!d.within_engine.contains(&"NEAR".to_owned()));
        assert!(d.within_calibration.contains(&"NEAR".to_owned()));
        assert!(!d.within_calibration.contains(&"FAR".to_owned()));
        assert_eq!(d.nearest.unwrap().0, "TWIN");
    }
}
