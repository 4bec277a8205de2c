//! Calibration of the engine's unknown parameters to the study's **baseline** engagement
//! (rad reading, see [`crate::engine`]). No long-sprag information enters: the fit runs the
//! all-baseline layout only.
//!
//! # The default fit ([`CalibrationSetup::study_baseline`])
//!
//! Targets (study Table 4 / §3.2.1): t_r = 0.0188 s, t_e = 0.0386 s, peak outer acceleration
//! 7673.64 rad/s², Δω_max = 74.52 rad/s, and the **re-bond speed** 1900 rad/s (the outer
//! speed at which the baseline sprags, lifted at the first synchronisation, return to the
//! inner race). Objective: `Σ w_i ((model_i − target_i)/target_i)²`, weights 1 on the four
//! metrics and 100 on the re-bond speed (a 1 % miss of the speed then costs as much as a 10 %
//! miss of a time: the speed is the better-defined datum). Acceptance: |relative residual|
//! ≤ 15 % on the four metrics. A run that does not lock up is charged the hard end as its
//! engagement time; one with no re-bond is charged its synchronisation speed.
//!
//! Free (all physically bounded, fitted in log space, `p = exp(ln lo + (ln hi − ln lo) σ(x))`):
//! I_o ∈ [1e-3, 3e-2] kg·m², T_L ∈ [1, 40] N·m, T_m ∈ [1, 40] N·m, the run-scale baseline
//! critical speed ω_c0 ∈ [1500, 2500] rad/s and the restitution e ∈ [0.2, 0.95] (lubricated
//! hardened steel line contacts at these approach speeds: 0.3–0.9; the bounds are wider so a
//! fit at a bound is visible). **I_i = 4.7e-3 kg·m² is fixed (assumed)**: with it free the
//! inertias are not separately identifiable from ring-level times (only their ratio and the
//! torques enter). argmin Nelder–Mead from fixed starts, then restarts from the best point
//! with smaller simplices: fully reproducible. Each candidate is also run at 5× tighter
//! tolerances and the worse objective counts (`robust_tightening`), so the fit cannot sit on
//! a numerical knife edge of the lock-up threshold.
//!
//! Result (real compliance chain, default `ModelParams`; [`DEFAULT_CALIBRATED`], reproduced
//! bit for bit by the test; `optimize calibrate studies/calibration/baseline.toml` writes the
//! same numbers with their residuals into `studies/calibration/baseline_fit.toml`): five
//! unknowns against five targets, so the fit is exactly determined and its residuals are
//! ≈ 0 (≤ 0.02 %); they measure the optimiser, not the model's adequacy, which the long-sprag
//! predictions and the study's trends test instead. The restitution lands at e ≈ 0.81,
//! inside its physical range; no parameter sits at a bound.

use std::cell::Cell;

use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};

use crate::engine::{
    ClutchModel, EngineError, EngineParams, Layout, RunResult, Scenario, SolverSettings, simulate,
};

/// Parameters of the default calibration ([`CalibrationSetup::study_baseline`] run with the
/// default clutch; reproduced by the test `default_calibration_is_reproduced_and_accepted`).
/// The values live with the engine's parameters ([`EngineParams::DEFAULT_CALIBRATED`], the
/// engine's defaults), so that the engine does not depend on its calibration.
pub const DEFAULT_CALIBRATED: EngineParams = EngineParams::DEFAULT_CALIBRATED;

/// An engine parameter the fit may vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalParam {
    /// [`EngineParams::inner_inertia_kg_m2`].
    InnerInertia,
    /// [`EngineParams::outer_inertia_kg_m2`].
    OuterInertia,
    /// [`EngineParams::motor_torque_n_m`] (not allowed together with a re-bond tie).
    MotorTorque,
    /// [`EngineParams::load_torque_n_m`].
    LoadTorque,
    /// [`EngineParams::baseline_critical_speed_rad_s`].
    BaselineCriticalSpeed,
    /// [`EngineParams::restitution`].
    Restitution,
}

impl CalParam {
    /// Key name (as in [`EngineParams`]).
    pub fn key(self) -> &'static str {
        match self {
            CalParam::InnerInertia => "inner_inertia_kg_m2",
            CalParam::OuterInertia => "outer_inertia_kg_m2",
            CalParam::MotorTorque => "motor_torque_n_m",
            CalParam::LoadTorque => "load_torque_n_m",
            CalParam::BaselineCriticalSpeed => "baseline_critical_speed_rad_s",
            CalParam::Restitution => "restitution",
        }
    }

    fn set(self, p: &mut EngineParams, v: f64) {
        match self {
            CalParam::InnerInertia => p.inner_inertia_kg_m2 = v,
            CalParam::OuterInertia => p.outer_inertia_kg_m2 = v,
            CalParam::MotorTorque => p.motor_torque_n_m = v,
            CalParam::LoadTorque => p.load_torque_n_m = v,
            CalParam::BaselineCriticalSpeed => p.baseline_critical_speed_rad_s = v,
            CalParam::Restitution => p.restitution = v,
        }
    }

    fn get(self, p: &EngineParams) -> f64 {
        match self {
            CalParam::InnerInertia => p.inner_inertia_kg_m2,
            CalParam::OuterInertia => p.outer_inertia_kg_m2,
            CalParam::MotorTorque => p.motor_torque_n_m,
            CalParam::LoadTorque => p.load_torque_n_m,
            CalParam::BaselineCriticalSpeed => p.baseline_critical_speed_rad_s,
            CalParam::Restitution => p.restitution,
        }
    }
}

/// A free parameter with its bounds and start value (all > 0; fitted in log space).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeParam {
    /// Which parameter.
    pub param: CalParam,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
    /// Start value (strictly inside the bounds).
    pub start: f64,
}

/// The baseline engagement targets (study Table 4 / §3.2.1, rad reading) and their weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationTargets {
    /// Response time t_r (s). Study: 0.0188.
    pub response_time_s: f64,
    /// Engagement time t_e (s). Study: 0.0386.
    pub engagement_time_s: f64,
    /// Peak outer-ring angular acceleration (rad/s²). Study: 7673.64.
    pub peak_outer_accel_rad_s2: f64,
    /// Maximum speed difference (rad/s). Study: 74.52.
    pub max_speed_difference_rad_s: f64,
    /// Outer speed at the baseline's re-bond after the first synchronisation (rad/s).
    /// Study: 1900.
    pub rebond_speed_rad_s: f64,
    /// Weights of the squared relative residuals, in the order above.
    pub weights: [f64; 5],
}

impl Default for CalibrationTargets {
    fn default() -> Self {
        Self {
            response_time_s: 0.0188,
            engagement_time_s: 0.0386,
            peak_outer_accel_rad_s2: 7673.64,
            max_speed_difference_rad_s: 74.52,
            rebond_speed_rad_s: 1900.0,
            weights: [1.0, 1.0, 1.0, 1.0, 100.0],
        }
    }
}

/// Everything a calibration needs besides the clutch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSetup {
    /// Targets and weights.
    pub targets: CalibrationTargets,
    /// Free parameters.
    pub free: Vec<FreeParam>,
    /// Values of the parameters that are not free.
    pub fixed: EngineParams,
    /// Scenario of the baseline run.
    pub scenario: Scenario,
    /// Solver settings of the baseline runs.
    pub settings: SolverSettings,
    /// Nelder–Mead iterations per start.
    pub max_iters: u64,
    /// Restarts from the best point with a fresh simplex (after the first run).
    pub restarts: u32,
    /// Initial simplex edge in the transformed (logistic) coordinates.
    pub simplex_step: f64,
    /// If set, every candidate is also run with the tolerances tightened by this factor and
    /// the worse objective counts: the lock-up criterion is a threshold, and a fit must not
    /// sit on a numerical knife edge of it (a Δω extremum grazing the window).
    pub robust_tightening: Option<f64>,
}

impl CalibrationSetup {
    /// The default calibration (see the module docs).
    pub fn study_baseline() -> Self {
        Self {
            targets: CalibrationTargets::default(),
            free: vec![
                FreeParam {
                    param: CalParam::OuterInertia,
                    lower: 1e-3,
                    upper: 3e-2,
                    start: 5.3e-3,
                },
                FreeParam {
                    param: CalParam::LoadTorque,
                    lower: 1.0,
                    upper: 40.0,
                    start: 8.0,
                },
                FreeParam {
                    param: CalParam::MotorTorque,
                    lower: 1.0,
                    upper: 40.0,
                    start: 11.7,
                },
                FreeParam {
                    param: CalParam::BaselineCriticalSpeed,
                    lower: 1500.0,
                    upper: 2500.0,
                    start: 1860.0,
                },
                FreeParam {
                    param: CalParam::Restitution,
                    lower: 0.2,
                    upper: 0.95,
                    start: 0.3,
                },
            ],
            // Only I_i, v_ref, μ_s and μ_k are used as given; the rest are overwritten by the
            // free parameters.
            fixed: EngineParams {
                inner_inertia_kg_m2: 4.7e-3,
                outer_inertia_kg_m2: 5e-3,
                motor_torque_n_m: 11.0,
                load_torque_n_m: 8.0,
                baseline_critical_speed_rad_s: 1880.0,
                restitution: 0.5,
                static_friction: 0.10,
                kinetic_friction: 0.08,
            },
            scenario: Scenario::default(),
            settings: SolverSettings::default(),
            max_iters: 300,
            restarts: 2,
            simplex_step: 0.6,
            robust_tightening: Some(0.2),
        }
    }
}

/// One residual of the fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// Metric name.
    pub name: String,
    /// Target value.
    pub target: f64,
    /// Model value.
    pub model: f64,
    /// (model − target) / target.
    pub relative: f64,
    /// Weight in the objective.
    pub weight: f64,
}

/// Result of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationResult {
    /// Unit reading of the targets: `"rad"`.
    pub unit_reading: String,
    /// The fitted parameter set.
    pub params: EngineParams,
    /// Free parameters and their fitted values, in setup order.
    pub fitted: Vec<(CalParam, f64)>,
    /// Residuals (t_r, t_e, peak accel, Δω_max, re-bond speed).
    pub residuals: Vec<Residual>,
    /// Objective: Σ w (relative residual)².
    pub objective: f64,
    /// Nelder–Mead iterations over all starts.
    pub iterations: u64,
    /// Engine runs.
    pub evaluations: u64,
    /// Acceptance: |relative residual| ≤ 15 % on t_r, t_e, peak acceleration and Δω_max.
    pub accepted: bool,
    /// The baseline run at the fitted parameters (without trace).
    pub baseline_run: RunResult,
}

/// Calibration errors (bad setup); a poor fit is a result, not an error.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// The setup is invalid (every problem listed).
    #[error("invalid calibration setup: {}", .0.join("; "))]
    Invalid(Vec<String>),
    /// The engine rejected the fixed parameters.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The optimiser failed.
    #[error("optimiser: {0}")]
    Optimiser(String),
}

struct Problem<'a, 'b> {
    clutch: &'a ClutchModel<'b>,
    layout: &'a Layout,
    setup: &'a CalibrationSetup,
    evals: Cell<u64>,
}

impl Problem<'_, '_> {
    fn params_at(&self, x: &[f64]) -> EngineParams {
        let mut p = self.setup.fixed;
        for (f, &xi) in self.setup.free.iter().zip(x) {
            let (lo, hi) = (f.lower.ln(), f.upper.ln());
            let s = 1.0 / (1.0 + (-xi).exp());
            f.param.set(&mut p, (lo + (hi - lo) * s).exp());
        }
        p
    }

    fn run(&self, p: &EngineParams) -> Result<RunResult, EngineError> {
        self.evals.set(self.evals.get() + 1);
        simulate(
            self.clutch,
            self.layout,
            p,
            &self.setup.scenario,
            &self.setup.settings,
            false,
        )
    }

    fn residuals(&self, r: &RunResult) -> Vec<Residual> {
        let t = &self.setup.targets;
        let m = &r.metrics;
        // A run that never locks is charged the hard end as its engagement time.
        let te = m
            .engagement_time_s
            .unwrap_or(self.setup.scenario.max_engagement_s);
        let tr = m.response_time_s.unwrap_or(0.0);
        let rows = [
            ("response_time_s", t.response_time_s, tr),
            ("engagement_time_s", t.engagement_time_s, te),
            (
                "peak_outer_accel_rad_s2",
                t.peak_outer_accel_rad_s2,
                m.peak_outer_accel_rad_s2,
            ),
            (
                "max_speed_difference_rad_s",
                t.max_speed_difference_rad_s,
                m.max_speed_difference_rad_s,
            ),
            (
                "rebond_speed_rad_s",
                t.rebond_speed_rad_s,
                m.rebond_speed_rad_s
                    .or(m.sync_speed_rad_s)
                    .unwrap_or(self.setup.scenario.outer_speed_rad_s),
            ),
        ];
        rows.iter()
            .zip(t.weights)
            .map(|(&(name, target, model), weight)| Residual {
                name: name.to_string(),
                target,
                model,
                relative: (model - target) / target,
                weight,
            })
            .collect()
    }
}

fn objective(res: &[Residual]) -> f64 {
    res.iter().map(|r| r.weight * r.relative * r.relative).sum()
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        let p = self.params_at(x);
        let mut cost = match self.run(&p) {
            Ok(r) => objective(&self.residuals(&r)),
            // Outside the engine's domain (e.g. free play beyond the geometry): a plateau.
            Err(_) => 1e6,
        };
        if let Some(f) = self.setup.robust_tightening {
            self.evals.set(self.evals.get() + 1);
            let tight = self.setup.settings.tightened(f);
            let c2 = match simulate(
                self.clutch,
                self.layout,
                &p,
                &self.setup.scenario,
                &tight,
                false,
            ) {
                Ok(r) => objective(&self.residuals(&r)),
                Err(_) => 1e6,
            };
            cost = cost.max(c2);
        }
        Ok(cost)
    }
}

fn validate(setup: &CalibrationSetup) -> Result<(), CalibrationError> {
    let mut p = Vec::new();
    if setup.free.is_empty() {
        p.push("free: at least one free parameter is needed".to_string());
    }
    for (i, f) in setup.free.iter().enumerate() {
        if !(f.lower.is_finite() && f.upper.is_finite() && f.lower > 0.0 && f.upper > f.lower) {
            p.push(format!(
                "free[{i}] ({}): bounds must satisfy 0 < lower < upper, got [{}, {}]",
                f.param.key(),
                f.lower,
                f.upper
            ));
        } else if !(f.start > f.lower && f.start < f.upper) {
            p.push(format!(
                "free[{i}] ({}): start {} must lie strictly inside [{}, {}]",
                f.param.key(),
                f.start,
                f.lower,
                f.upper
            ));
        }
        if setup.free[..i].iter().any(|g| g.param == f.param) {
            p.push(format!("free[{i}] ({}): listed twice", f.param.key()));
        }
    }
    let t = &setup.targets;
    for (k, v) in [
        ("targets.response_time_s", t.response_time_s),
        ("targets.engagement_time_s", t.engagement_time_s),
        ("targets.peak_outer_accel_rad_s2", t.peak_outer_accel_rad_s2),
        (
            "targets.max_speed_difference_rad_s",
            t.max_speed_difference_rad_s,
        ),
        ("targets.rebond_speed_rad_s", t.rebond_speed_rad_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            p.push(format!("{k}: must be positive and finite, got {v}"));
        }
    }
    if t.weights.iter().any(|w| !(w.is_finite() && *w >= 0.0))
        || t.weights.iter().all(|w| *w == 0.0)
    {
        p.push(format!(
            "targets.weights: must be finite, ≥ 0 and not all zero, got {:?}",
            t.weights
        ));
    }
    if setup.max_iters == 0 {
        p.push("max_iters: must be at least 1".to_string());
    }
    if let Some(f) = setup.robust_tightening
        && !(f.is_finite() && f > 0.0 && f < 1.0)
    {
        p.push(format!("robust_tightening: must be in (0, 1), got {f}"));
    }
    if !(setup.simplex_step.is_finite() && setup.simplex_step > 0.0) {
        p.push(format!(
            "simplex_step: must be positive, got {}",
            setup.simplex_step
        ));
    }
    if p.is_empty() {
        Ok(())
    } else {
        Err(CalibrationError::Invalid(p))
    }
}

/// Fits the free parameters to the baseline engagement (baseline layout of the clutch's
/// reference sprag only; no long-sprag information enters).
pub fn calibrate(
    clutch: &ClutchModel<'_>,
    sprag_count: usize,
    setup: &CalibrationSetup,
) -> Result<CalibrationResult, CalibrationError> {
    validate(setup)?;
    setup.fixed.validate()?;
    setup.scenario.validate()?;
    setup.settings.validate()?;
    let layout = Layout::uniform(clutch.reference.clone(), sprag_count);
    let prob = Problem {
        clutch,
        layout: &layout,
        setup,
        evals: Cell::new(0),
    };
    let mut x: Vec<f64> = setup
        .free
        .iter()
        .map(|f| {
            let s = (f.start.ln() - f.lower.ln()) / (f.upper.ln() - f.lower.ln());
            (s / (1.0 - s)).ln()
        })
        .collect();
    let mut iterations = 0;
    let mut best_cost = prob
        .cost(&x)
        .map_err(|e| CalibrationError::Optimiser(e.to_string()))?;
    let n = x.len();
    for round in 0..=setup.restarts {
        let step = setup.simplex_step / (1.0 + round as f64);
        let mut simplex = vec![x.clone()];
        for i in 0..n {
            let mut v = x.clone();
            v[i] += step;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(|e| CalibrationError::Optimiser(e.to_string()))?;
        let problem = Problem {
            clutch,
            layout: &layout,
            setup,
            evals: Cell::new(0),
        };
        let res = Executor::new(problem, solver)
            .configure(|s| s.max_iters(setup.max_iters))
            .run()
            .map_err(|e| CalibrationError::Optimiser(e.to_string()))?;
        iterations += res.state().get_iter();
        if let Some(p) = res.problem().problem.as_ref() {
            prob.evals.set(prob.evals.get() + p.evals.get());
        }
        let c = res.state().get_best_cost();
        if c <= best_cost
            && let Some(bx) = res.state().get_best_param()
        {
            best_cost = c;
            x = bx.clone();
        }
    }
    let params = prob.params_at(&x);
    let run = prob.run(&params)?;
    let residuals = prob.residuals(&run);
    let objective = objective(&residuals);
    let accepted = residuals[..4].iter().all(|r| r.relative.abs() <= 0.15);
    Ok(CalibrationResult {
        unit_reading: "rad".to_string(),
        params,
        fitted: setup
            .free
            .iter()
            .map(|f| (f.param, f.param.get(&params)))
            .collect(),
        residuals,
        objective,
        iterations,
        evaluations: prob.evals.get(),
        accepted,
        baseline_run: run,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ChainCompliance;
    use crate::params::ModelParams;
    use crate::statics::InstalledClutch;

    #[test]
    fn default_calibration_is_reproduced_and_accepted() {
        let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let comp = ChainCompliance::new(&inst);
        let clutch = ClutchModel::from_installed(&inst, &comp);
        let r = calibrate(&clutch, 15, &CalibrationSetup::study_baseline()).unwrap();
        assert!(r.accepted, "{:?}", r.residuals);
        assert_eq!(r.unit_reading, "rad");
        // Deterministic: the shipped defaults are exactly this fit.
        assert_eq!(r.params, DEFAULT_CALIBRATED, "{:?}", r.params);
        // The documented episode emerges: lifted at the first sync, re-bond, pop-over.
        let m = &r.baseline_run.metrics;
        assert_eq!(m.lifted_at_sync, 15);
        assert!(m.rebond_speed_rad_s.is_some());
        assert!(m.saturation_episodes >= 1);
    }

    #[test]
    fn bad_setups_are_errors() {
        let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let comp = ChainCompliance::new(&inst);
        let clutch = ClutchModel::from_installed(&inst, &comp);
        let mut s = CalibrationSetup::study_baseline();
        s.free[0].lower = -1.0;
        s.free.push(FreeParam {
            param: CalParam::MotorTorque,
            lower: 1.0,
            upper: 10.0,
            start: 50.0,
        });
        s.targets.weights = [0.0; 5];
        match calibrate(&clutch, 15, &s) {
            Err(CalibrationError::Invalid(list)) => assert_eq!(list.len(), 4, "{list:?}"),
            other => panic!("{:?}", other.map(|r| r.objective)),
        }
    }
}
