//! Calibration of the engine's physical unknowns to the study's **baseline** engagement and
//! its **per-type long-sprag averages** (rad reading, see [`crate::engine`]).
//!
//! # Targets (20)
//!
//! - Baseline (study Table 4 / §3.2.1; `reference/baseline.toml`): t_r = 0.0188 s,
//!   t_e = 0.0386 s, peak outer acceleration 7673.64 rad/s², Δω_max = 74.52 rad/s and the
//!   re-bond speed 1900 rad/s, each as a relative residual `(model − target)/target`.
//! - Long types A–E (study Table 4 averaged over its counts; `reference/long_sprags.toml`):
//!   t_r, t_e and the peak, each averaged over the counts 3, 6, 9, 12 (E: 6, 9, 12) in the
//!   study's default layout, as a **change against the baseline**: the residual is
//!   `model_avg/model_base − study_avg/study_base` (a difference of relative changes, in
//!   units of 1 = 100 percentage points). 15 targets.
//!
//! Objective `Σ w r²` (weights in the calibration file). A run that never locks up is
//! charged the hard end `max_engagement_s` as its engagement time, one with no re-bond its
//! synchronisation speed.
//!
//! # Free parameters: global and physical only
//!
//! Each bounded by a stated range and fitted in log space
//! (`p = exp(ln lo + (ln hi − ln lo) σ(x))`); none is per type, per count or per design.
//! The setup lists them (the calibration file `studies/calibration/baseline.toml` gives the
//! ranges and their sources). argmin Nelder–Mead from a fixed start, then restarts from the
//! best point with smaller simplices: fully reproducible; the design runs of one objective
//! evaluation are independent and run on the rayon pool (each run stays sequential).
//!
//! # What the fit reports
//!
//! Residual per target, degrees of freedom (targets − free parameters), the parameters at a
//! bound (σ(x) within 1 % of 0 or 1), identifiability (singular values of the weighted
//! residuals' Jacobian in ln p, by central differences at the optimum, and its condition
//! number), a parameter covariance estimate `s² (JᵀJ)⁻¹` with `s² = Σ w r² / dof` (relative
//! standard deviations of the parameters: the robustness analysis draws the calibrated
//! unknowns with them), and optionally a leave-one-type-out check: refit without type X's
//! three targets, predict them.

use std::cell::Cell;

use argmin::core::{CostFunction, Error as ArgminError, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::engine::{
    ClutchModel, EngineError, EngineParams, Layout, RunResult, Scenario, SolverSettings, simulate,
};

/// Parameters of the default calibration (`optimize calibrate studies/calibration/baseline.toml`
/// with the default clutch; checked by the test `default_calibration_is_a_local_optimum`).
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
    /// [`EngineParams::contact_damping_s_per_m`].
    ContactDamping,
    /// [`EngineParams::contact_viscous_time_s`].
    ViscousTime,
    /// [`EngineParams::pocket_free_play_rad`].
    PocketFreePlay,
    /// [`EngineParams::cage_inertia_kg_m2`].
    CageInertia,
    /// [`EngineParams::cage_drag_n_m_s`].
    CageDrag,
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
            CalParam::ContactDamping => "contact_damping_s_per_m",
            CalParam::ViscousTime => "contact_viscous_time_s",
            CalParam::PocketFreePlay => "pocket_free_play_rad",
            CalParam::CageInertia => "cage_inertia_kg_m2",
            CalParam::CageDrag => "cage_drag_n_m_s",
        }
    }

    fn set(self, p: &mut EngineParams, v: f64) {
        match self {
            CalParam::InnerInertia => p.inner_inertia_kg_m2 = v,
            CalParam::OuterInertia => p.outer_inertia_kg_m2 = v,
            CalParam::MotorTorque => p.motor_torque_n_m = v,
            CalParam::LoadTorque => p.load_torque_n_m = v,
            CalParam::BaselineCriticalSpeed => p.baseline_critical_speed_rad_s = v,
            CalParam::ContactDamping => p.contact_damping_s_per_m = v,
            CalParam::ViscousTime => p.contact_viscous_time_s = v,
            CalParam::PocketFreePlay => p.pocket_free_play_rad = v,
            CalParam::CageInertia => p.cage_inertia_kg_m2 = v,
            CalParam::CageDrag => p.cage_drag_n_m_s = v,
        }
    }

    fn get(self, p: &EngineParams) -> f64 {
        match self {
            CalParam::InnerInertia => p.inner_inertia_kg_m2,
            CalParam::OuterInertia => p.outer_inertia_kg_m2,
            CalParam::MotorTorque => p.motor_torque_n_m,
            CalParam::LoadTorque => p.load_torque_n_m,
            CalParam::BaselineCriticalSpeed => p.baseline_critical_speed_rad_s,
            CalParam::ContactDamping => p.contact_damping_s_per_m,
            CalParam::ViscousTime => p.contact_viscous_time_s,
            CalParam::PocketFreePlay => p.pocket_free_play_rad,
            CalParam::CageInertia => p.cage_inertia_kg_m2,
            CalParam::CageDrag => p.cage_drag_n_m_s,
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

/// The baseline engagement targets (study Table 4 / §3.2.1, rad reading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineTargets {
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
}

impl Default for BaselineTargets {
    fn default() -> Self {
        Self {
            response_time_s: 0.0188,
            engagement_time_s: 0.0386,
            peak_outer_accel_rad_s2: 7673.64,
            max_speed_difference_rad_s: 74.52,
            rebond_speed_rad_s: 1900.0,
        }
    }
}

/// One long type's study averages over its counts (`reference/long_sprags.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TypeAverage {
    /// Type name (the study's A–E).
    #[serde(rename = "type")]
    pub type_name: String,
    /// Long-sprag counts the average is over.
    pub counts: Vec<usize>,
    /// Mean response time (s).
    pub response_time_s: f64,
    /// Mean engagement time (s).
    pub engagement_time_s: f64,
    /// Mean peak outer-ring acceleration (rad/s²).
    pub peak_outer_accel_rad_s2: f64,
}

/// The study's per-type averages (`reference/long_sprags.toml`, its Table 4 averaged).
pub fn study_type_averages() -> Vec<TypeAverage> {
    let row = |t: &str, counts: &[usize], tr: f64, te: f64, pk: f64| TypeAverage {
        type_name: t.to_string(),
        counts: counts.to_vec(),
        response_time_s: tr,
        engagement_time_s: te,
        peak_outer_accel_rad_s2: pk,
    };
    vec![
        row("A", &[3, 6, 9, 12], 0.0126, 0.0237, 5233.96),
        row("B", &[3, 6, 9, 12], 0.0095, 0.0211, 3947.51),
        row("C", &[3, 6, 9, 12], 0.0091, 0.0208, 3929.67),
        row("D", &[3, 6, 9, 12], 0.0091, 0.0225, 3457.31),
        row("E", &[6, 9, 12], 0.0084, 0.0194, 3545.20),
    ]
}

/// Everything the fit aims at, with the weights of the squared residuals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationTargets {
    /// The baseline run's targets.
    pub baseline: BaselineTargets,
    /// Weights of the baseline residuals (t_r, t_e, peak, Δω_max, re-bond speed).
    pub baseline_weights: [f64; 5],
    /// The long types' averages.
    #[serde(default)]
    pub type_average: Vec<TypeAverage>,
    /// Weight of each long-type change residual (t_r, t_e, peak).
    pub change_weights: [f64; 3],
}

impl Default for CalibrationTargets {
    fn default() -> Self {
        Self {
            baseline: BaselineTargets::default(),
            baseline_weights: [1.0, 1.0, 1.0, 1.0, 100.0],
            type_average: study_type_averages(),
            change_weights: [1.0, 1.0, 1.0],
        }
    }
}

/// A long-sprag design the fit runs: one type at one count in the study's default layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationCase {
    /// Long type name.
    pub type_name: String,
    /// Long-sprag count.
    pub count: usize,
    /// The layout.
    pub layout: Layout,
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
    /// Scenario of the runs.
    pub scenario: Scenario,
    /// Solver settings of the runs.
    pub settings: SolverSettings,
    /// The baseline layout (every slot a baseline sprag).
    pub baseline_layout: Layout,
    /// The long-sprag designs behind the type averages (every count of every type listed in
    /// `targets.type_average`).
    pub cases: Vec<CalibrationCase>,
    /// Nelder–Mead iterations per start.
    pub max_iters: u64,
    /// Restarts from the best point with a fresh simplex (after the first run).
    pub restarts: u32,
    /// Initial simplex edge in the transformed (logistic) coordinates.
    pub simplex_step: f64,
    /// Refit without each type in turn and predict it: the Nelder–Mead iterations of each
    /// refit (started from the full fit's optimum, no restart), or None to skip the check.
    pub leave_one_type_out: Option<u64>,
}

/// The study's default layouts of `count` long sprags among 15 in three sectors of five:
/// per sector the slots `[1]`, `[1, 3]`, `[1, 2, 4]`, `[1, 2, 3, 4]` (what the SPECs `3A` …
/// `12A` give on the study's problem).
pub fn study_default_layout(
    baseline: &crate::geometry::SpragGeometry,
    long: &crate::geometry::SpragGeometry,
    count: usize,
) -> Option<Layout> {
    let per_sector: &[usize] = match count {
        3 => &[1],
        6 => &[1, 3],
        9 => &[1, 2, 4],
        12 => &[1, 2, 3, 4],
        _ => return None,
    };
    let slots: Vec<usize> = (0..3)
        .flat_map(|s| per_sector.iter().map(move |k| 5 * s + k))
        .collect();
    Some(Layout::two_type(baseline.clone(), long.clone(), 15, &slots))
}

/// One residual of the fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Residual {
    /// Target name (`baseline.response_time_s`, `A.peak_outer_accel_rad_s2` …).
    pub name: String,
    /// Target value: the baseline's value, or a type's relative change against the baseline.
    pub target: f64,
    /// Model value (same kind).
    pub model: f64,
    /// Baseline: (model − target)/target; type: model change − study change.
    pub residual: f64,
    /// Weight in the objective.
    pub weight: f64,
    /// Whether this target entered the fit (false for a left-out type's targets).
    pub fitted: bool,
}

/// A free parameter's fitted value and what the fit can say of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParam {
    /// Which parameter.
    pub param: CalParam,
    /// Its key.
    pub name: String,
    /// Fitted value.
    pub value: f64,
    /// Its bounds.
    pub lower: f64,
    /// Its bounds.
    pub upper: f64,
    /// Within 1 % of a bound (logistic coordinate below 0.01 or above 0.99).
    pub at_bound: Option<String>,
    /// Estimated relative standard deviation (of ln p), from `s² (JᵀJ)⁻¹`; None where the
    /// Jacobian is singular.
    pub relative_std: Option<f64>,
}

/// Identifiability at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identifiability {
    /// Singular values of the weighted residuals' Jacobian in ln p, largest first.
    pub singular_values: Vec<f64>,
    /// Largest over smallest singular value.
    pub condition_number: f64,
    /// The right singular vector of the smallest singular value (the least determined
    /// combination of ln p), in free-parameter order.
    pub weakest_direction: Vec<f64>,
}

/// One type's leave-one-out check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LeaveOneOut {
    /// The type left out.
    pub type_name: String,
    /// Its three residuals predicted by the fit without it.
    pub predicted: Vec<Residual>,
    /// The refit's objective over the remaining targets.
    pub objective: f64,
}

/// Result of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationResult {
    /// Unit reading of the targets: `"rad"`.
    pub unit_reading: String,
    /// The fitted parameter set.
    pub params: EngineParams,
    /// Free parameters, in setup order.
    pub fitted: Vec<FittedParam>,
    /// Residuals: the five baseline targets, then three per type.
    pub residuals: Vec<Residual>,
    /// Objective: Σ w r².
    pub objective: f64,
    /// Targets minus free parameters.
    pub degrees_of_freedom: i64,
    /// Identifiability at the optimum.
    pub identifiability: Identifiability,
    /// Leave-one-type-out checks (empty unless asked for).
    pub leave_one_type_out: Vec<LeaveOneOut>,
    /// Nelder–Mead iterations over all starts.
    pub iterations: u64,
    /// Engine runs.
    pub evaluations: u64,
    /// Acceptance: baseline |r| ≤ 5 % on t_r, t_e, peak and Δω_max, and every type change
    /// within 10 percentage points of the study's.
    pub accepted: bool,
    /// The baseline run at the fitted parameters (without trace).
    pub baseline_run: RunResult,
}

/// What `optimize calibrate` writes beside the parameter file (`<file>.json`) and what the main
/// job reads back: the fit, typed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationRecord {
    /// The calibration file that produced it.
    pub calibration_file: String,
    /// Unit reading of the targets.
    pub unit_reading: String,
    /// The objective, in words.
    pub objective: String,
    /// The optimiser, in words.
    pub optimiser: String,
    /// The objective's value at the optimum.
    pub objective_value: f64,
    /// Targets minus free parameters.
    pub degrees_of_freedom: i64,
    /// Nelder–Mead iterations.
    pub iterations: u64,
    /// Engine runs.
    pub engine_runs: u64,
    /// The acceptance verdict (see [`CalibrationResult::accepted`]).
    pub accepted: bool,
    /// The free parameters with their bounds and uncertainty.
    pub fitted: Vec<FittedParam>,
    /// Identifiability at the optimum.
    pub identifiability: Identifiability,
    /// Leave-one-type-out checks.
    pub leave_one_type_out: Vec<LeaveOneOut>,
    /// The fitted parameter set.
    pub params: EngineParams,
    /// Residuals at the optimum.
    pub residuals: Vec<Residual>,
}

impl CalibrationResult {
    /// The record of this fit, for the sidecar file.
    pub fn record(&self, calibration_file: &str) -> CalibrationRecord {
        CalibrationRecord {
            calibration_file: calibration_file.to_string(),
            unit_reading: self.unit_reading.clone(),
            objective: "sum of weighted squared residuals: the baseline's five relative residuals and, per long type, its change against the baseline minus the study's change for t_r, t_e and the peak".to_string(),
            optimiser: "argmin Nelder-Mead on logistic-transformed bounded parameters, fixed start and restarts".to_string(),
            objective_value: self.objective,
            degrees_of_freedom: self.degrees_of_freedom,
            iterations: self.iterations,
            engine_runs: self.evaluations,
            accepted: self.accepted,
            fitted: self.fitted.clone(),
            identifiability: self.identifiability.clone(),
            leave_one_type_out: self.leave_one_type_out.clone(),
            params: self.params,
            residuals: self.residuals.clone(),
        }
    }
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

/// The metrics of one run the fit reads (t_r, t_e, peak, Δω_max, re-bond speed), with the
/// documented charges for a run that never locks or never re-bonds.
fn run_metrics(r: &RunResult, sc: &Scenario) -> [f64; 5] {
    let m = &r.metrics;
    [
        m.response_time_s.unwrap_or(0.0),
        m.engagement_time_s.unwrap_or(sc.max_engagement_s),
        m.peak_outer_accel_rad_s2,
        m.max_speed_difference_rad_s,
        m.rebond_speed_rad_s
            .or(m.sync_speed_rad_s)
            .unwrap_or(sc.outer_speed_rad_s),
    ]
}

const METRIC_NAMES: [&str; 5] = [
    "response_time_s",
    "engagement_time_s",
    "peak_outer_accel_rad_s2",
    "max_speed_difference_rad_s",
    "rebond_speed_rad_s",
];

struct Problem<'a, 'b> {
    clutch: &'a ClutchModel<'b>,
    setup: &'a CalibrationSetup,
    /// The type left out of the objective, if any.
    left_out: Option<&'a str>,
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

    /// Runs the baseline and every case at `p` (in parallel, each run sequential).
    fn runs(&self, p: &EngineParams) -> Result<(RunResult, Vec<RunResult>), EngineError> {
        let n = 1 + self.setup.cases.len();
        self.evals.set(self.evals.get() + n as u64);
        let layouts: Vec<&Layout> = std::iter::once(&self.setup.baseline_layout)
            .chain(self.setup.cases.iter().map(|c| &c.layout))
            .collect();
        let mut results: Vec<RunResult> = layouts
            .par_iter()
            .map(|l| {
                simulate(
                    self.clutch,
                    l,
                    p,
                    &self.setup.scenario,
                    &self.setup.settings,
                    false,
                )
            })
            .collect::<Result<_, _>>()?;
        let cases = results.split_off(1);
        Ok((results.pop().expect("the baseline run"), cases))
    }

    fn residuals(&self, base: &RunResult, cases: &[RunResult]) -> Vec<Residual> {
        let t = &self.setup.targets;
        let sc = &self.setup.scenario;
        let bm = run_metrics(base, sc);
        let bt = [
            t.baseline.response_time_s,
            t.baseline.engagement_time_s,
            t.baseline.peak_outer_accel_rad_s2,
            t.baseline.max_speed_difference_rad_s,
            t.baseline.rebond_speed_rad_s,
        ];
        let mut out: Vec<Residual> = (0..5)
            .map(|i| Residual {
                name: format!("baseline.{}", METRIC_NAMES[i]),
                target: bt[i],
                model: bm[i],
                residual: (bm[i] - bt[i]) / bt[i],
                weight: t.baseline_weights[i],
                fitted: true,
            })
            .collect();
        for ta in &t.type_average {
            let runs: Vec<[f64; 5]> = self
                .setup
                .cases
                .iter()
                .zip(cases)
                .filter(|(c, _)| c.type_name == ta.type_name && ta.counts.contains(&c.count))
                .map(|(_, r)| run_metrics(r, sc))
                .collect();
            let study = [
                ta.response_time_s,
                ta.engagement_time_s,
                ta.peak_outer_accel_rad_s2,
            ];
            for i in 0..3 {
                let mean = runs.iter().map(|m| m[i]).sum::<f64>() / runs.len().max(1) as f64;
                let model_change = mean / bm[i] - 1.0;
                let study_change = study[i] / bt[i] - 1.0;
                out.push(Residual {
                    name: format!("{}.{}", ta.type_name, METRIC_NAMES[i]),
                    target: study_change,
                    model: model_change,
                    residual: model_change - study_change,
                    weight: t.change_weights[i],
                    fitted: self.left_out != Some(ta.type_name.as_str()),
                });
            }
        }
        out
    }

    fn evaluate(&self, p: &EngineParams) -> Result<(Vec<Residual>, RunResult), EngineError> {
        let (base, cases) = self.runs(p)?;
        Ok((self.residuals(&base, &cases), base))
    }
}

fn objective(res: &[Residual]) -> f64 {
    res.iter()
        .filter(|r| r.fitted)
        .map(|r| r.weight * r.residual * r.residual)
        .sum()
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        let p = self.params_at(x);
        Ok(match self.evaluate(&p) {
            Ok((r, _)) => objective(&r),
            // Outside the engine's domain: a plateau.
            Err(_) => 1e6,
        })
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
    let b = &t.baseline;
    for (k, v) in [
        ("targets.baseline.response_time_s", b.response_time_s),
        ("targets.baseline.engagement_time_s", b.engagement_time_s),
        (
            "targets.baseline.peak_outer_accel_rad_s2",
            b.peak_outer_accel_rad_s2,
        ),
        (
            "targets.baseline.max_speed_difference_rad_s",
            b.max_speed_difference_rad_s,
        ),
        ("targets.baseline.rebond_speed_rad_s", b.rebond_speed_rad_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            p.push(format!("{k}: must be positive and finite, got {v}"));
        }
    }
    let weights = t.baseline_weights.iter().chain(&t.change_weights);
    if weights.clone().any(|w| !(w.is_finite() && *w >= 0.0)) || weights.clone().all(|w| *w == 0.0)
    {
        p.push(format!(
            "targets weights: must be finite, ≥ 0 and not all zero, got {:?} and {:?}",
            t.baseline_weights, t.change_weights
        ));
    }
    for (i, ta) in t.type_average.iter().enumerate() {
        for &c in &ta.counts {
            if !setup
                .cases
                .iter()
                .any(|k| k.type_name == ta.type_name && k.count == c)
            {
                p.push(format!(
                    "targets.type_average[{i}] ({}): no design with {c} long sprags to run",
                    ta.type_name
                ));
            }
        }
        for (k, v) in [
            ("response_time_s", ta.response_time_s),
            ("engagement_time_s", ta.engagement_time_s),
            ("peak_outer_accel_rad_s2", ta.peak_outer_accel_rad_s2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                p.push(format!(
                    "targets.type_average[{i}].{k}: must be positive and finite, got {v}"
                ));
            }
        }
    }
    if setup.max_iters == 0 {
        p.push("max_iters: must be at least 1".to_string());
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

/// The logistic coordinate of `v` within `f`'s bounds.
fn to_x(f: &FreeParam, v: f64) -> f64 {
    let s = (v.ln() - f.lower.ln()) / (f.upper.ln() - f.lower.ln());
    (s / (1.0 - s)).ln()
}

/// Nelder–Mead from `x0` with restarts; returns the best point, its cost and the iterations.
fn fit(
    prob: &Problem<'_, '_>,
    x0: Vec<f64>,
    restarts: u32,
    max_iters: u64,
    step0: f64,
) -> Result<(Vec<f64>, f64, u64), CalibrationError> {
    let opt = |e: ArgminError| CalibrationError::Optimiser(e.to_string());
    let mut x = x0;
    let mut best_cost = prob.cost(&x).map_err(opt)?;
    let mut iterations = 0;
    let n = x.len();
    for round in 0..=restarts {
        let step = step0 / (1.0 + round as f64);
        let mut simplex = vec![x.clone()];
        for i in 0..n {
            let mut v = x.clone();
            v[i] += step;
            simplex.push(v);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-7)
            .map_err(opt)?;
        let inner = Problem {
            clutch: prob.clutch,
            setup: prob.setup,
            left_out: prob.left_out,
            evals: Cell::new(0),
        };
        let res = Executor::new(inner, solver)
            .configure(|s| s.max_iters(max_iters))
            .run()
            .map_err(opt)?;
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
    Ok((x, best_cost, iterations))
}

/// Jacobian of the weighted fitted residuals in ln p at `p` (central differences, ±2 % in
/// ln p, clamped to the bounds).
fn jacobian(
    prob: &Problem<'_, '_>,
    p: &EngineParams,
) -> Result<nalgebra::DMatrix<f64>, EngineError> {
    let free = &prob.setup.free;
    let mut cols = Vec::with_capacity(free.len());
    let mut rows = 0;
    for f in free {
        let v = f.param.get(p);
        let h = 0.02;
        let (lo, hi) = (
            (v.ln() - h).max(f.lower.ln()),
            (v.ln() + h).min(f.upper.ln()),
        );
        let at = |lnv: f64| -> Result<Vec<f64>, EngineError> {
            let mut q = *p;
            f.param.set(&mut q, lnv.exp());
            let (r, _) = prob.evaluate(&q)?;
            Ok(r.iter()
                .filter(|r| r.fitted)
                .map(|r| r.weight.sqrt() * r.residual)
                .collect())
        };
        let (a, b) = (at(lo)?, at(hi)?);
        rows = a.len();
        cols.push(
            a.iter()
                .zip(&b)
                .map(|(x, y)| (y - x) / (hi - lo))
                .collect::<Vec<f64>>(),
        );
    }
    Ok(nalgebra::DMatrix::from_fn(rows, free.len(), |i, j| {
        cols[j][i]
    }))
}

/// Fits the free parameters to the baseline and the long types' averages (see the module
/// docs).
pub fn calibrate(
    clutch: &ClutchModel<'_>,
    setup: &CalibrationSetup,
) -> Result<CalibrationResult, CalibrationError> {
    validate(setup)?;
    setup.fixed.validate()?;
    setup.scenario.validate()?;
    setup.settings.validate()?;
    let prob = Problem {
        clutch,
        setup,
        left_out: None,
        evals: Cell::new(0),
    };
    let x0: Vec<f64> = setup.free.iter().map(|f| to_x(f, f.start)).collect();
    let (x, _, iterations) = fit(
        &prob,
        x0,
        setup.restarts,
        setup.max_iters,
        setup.simplex_step,
    )?;
    let params = prob.params_at(&x);
    let (residuals, baseline_run) = prob.evaluate(&params)?;
    let objective = objective(&residuals);
    let n_targets = residuals
        .iter()
        .filter(|r| r.fitted && r.weight > 0.0)
        .count() as i64;
    let dof = n_targets - setup.free.len() as i64;
    let jac = jacobian(&prob, &params)?;
    let svd = jac.clone().svd(false, true);
    let mut sv: Vec<(f64, usize)> = svd.singular_values.iter().copied().zip(0..).collect();
    sv.sort_by(|a, b| b.0.total_cmp(&a.0));
    let weakest = sv.last().map(|&(_, i)| i).unwrap_or(0);
    let weakest_direction = svd
        .v_t
        .as_ref()
        .map(|vt| vt.row(weakest).iter().copied().collect())
        .unwrap_or_default();
    let singular_values: Vec<f64> = sv.iter().map(|s| s.0).collect();
    let condition_number = singular_values.first().copied().unwrap_or(0.0)
        / singular_values.last().copied().unwrap_or(0.0);
    let s2 = if dof > 0 {
        objective / dof as f64
    } else {
        f64::NAN
    };
    let cov = (jac.transpose() * &jac).try_inverse().map(|m| m * s2);
    let fitted = setup
        .free
        .iter()
        .enumerate()
        .map(|(j, f)| {
            let s = 1.0 / (1.0 + (-x[j]).exp());
            FittedParam {
                param: f.param,
                name: f.param.key().to_string(),
                value: f.param.get(&params),
                lower: f.lower,
                upper: f.upper,
                at_bound: if s < 0.01 {
                    Some("lower".to_string())
                } else if s > 0.99 {
                    Some("upper".to_string())
                } else {
                    None
                },
                relative_std: cov
                    .as_ref()
                    .map(|c| c[(j, j)].sqrt())
                    .filter(|v| v.is_finite()),
            }
        })
        .collect();
    let mut loto = Vec::new();
    if let Some(loto_iters) = setup.leave_one_type_out {
        for ta in &setup.targets.type_average {
            let p2 = Problem {
                clutch,
                setup,
                left_out: Some(ta.type_name.as_str()),
                evals: Cell::new(0),
            };
            let (x2, c2, _) = fit(
                &p2,
                x.clone(),
                0,
                loto_iters.max(1),
                0.5 * setup.simplex_step,
            )?;
            prob.evals.set(prob.evals.get() + p2.evals.get());
            let (r2, _) = p2.evaluate(&p2.params_at(&x2))?;
            loto.push(LeaveOneOut {
                type_name: ta.type_name.clone(),
                predicted: r2.into_iter().filter(|r| !r.fitted).collect(),
                objective: c2,
            });
        }
    }
    let accepted = residuals[..4].iter().all(|r| r.residual.abs() <= 0.05)
        && residuals[5..].iter().all(|r| r.residual.abs() <= 0.10);
    Ok(CalibrationResult {
        unit_reading: "rad".to_string(),
        params,
        fitted,
        residuals,
        objective,
        degrees_of_freedom: dof,
        identifiability: Identifiability {
            singular_values,
            condition_number,
            weakest_direction,
        },
        leave_one_type_out: loto,
        iterations,
        evaluations: prob.evals.get(),
        accepted,
        baseline_run,
    })
}

/// The objective and residuals at `params` (no fit): for checks of a stored calibration.
pub fn evaluate_at(
    clutch: &ClutchModel<'_>,
    setup: &CalibrationSetup,
    params: &EngineParams,
) -> Result<(f64, Vec<Residual>), CalibrationError> {
    validate(setup)?;
    let prob = Problem {
        clutch,
        setup,
        left_out: None,
        evals: Cell::new(0),
    };
    let (r, _) = prob.evaluate(params)?;
    Ok((objective(&r), r))
}

impl CalibrationSetup {
    /// The default calibration on `clutch` (see the module docs and
    /// `studies/calibration/baseline.toml`, which states the same setup).
    pub fn study_default(installed: &crate::statics::InstalledClutch) -> Self {
        let targets = CalibrationTargets::default();
        let base = installed.baseline();
        let mut cases = Vec::new();
        for ta in &targets.type_average {
            let d = match ta.type_name.as_str() {
                "A" => 0.005e-3,
                "B" => 0.010e-3,
                "C" => 0.015e-3,
                "D" => 0.020e-3,
                _ => 0.025e-3,
            };
            let long = installed.sprag(&ta.type_name, d).expect("a study type");
            for &c in &ta.counts {
                cases.push(CalibrationCase {
                    type_name: ta.type_name.clone(),
                    count: c,
                    layout: study_default_layout(base, &long, c).expect("a study count"),
                });
            }
        }
        let free = |param, lower, upper, start| FreeParam {
            param,
            lower,
            upper,
            start,
        };
        Self {
            targets,
            free: vec![
                free(CalParam::OuterInertia, 1e-3, 3e-2, 4.7e-3),
                free(CalParam::LoadTorque, 1.0, 40.0, 8.67),
                free(CalParam::MotorTorque, 1.0, 40.0, 19.06),
                free(CalParam::BaselineCriticalSpeed, 1500.0, 2500.0, 1851.9),
                free(CalParam::ViscousTime, 1e-5, 1e-2, 9.07e-3),
                free(CalParam::PocketFreePlay, 0.005, 0.5, 0.138),
            ],
            fixed: EngineParams::DEFAULT_CALIBRATED,
            scenario: Scenario::default(),
            settings: SolverSettings::default(),
            baseline_layout: Layout::uniform(base.clone(), 15),
            cases,
            max_iters: 200,
            restarts: 1,
            simplex_step: 0.6,
            leave_one_type_out: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::ChainCompliance;
    use crate::params::ModelParams;
    use crate::statics::InstalledClutch;

    /// The shipped defaults are the fit's optimum: moving any free parameter by ±10 % (within
    /// its bounds) does not lower the objective.
    #[test]
    fn default_calibration_is_a_local_optimum() {
        let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let comp = ChainCompliance::new(&inst);
        let clutch = ClutchModel::from_installed(&inst, &comp);
        let setup = CalibrationSetup::study_default(&inst);
        let (at, res) = evaluate_at(&clutch, &setup, &DEFAULT_CALIBRATED).unwrap();
        assert_eq!(res.len(), 20);
        for f in &setup.free {
            for factor in [0.9, 1.1] {
                let mut p = DEFAULT_CALIBRATED;
                let v = (f.param.get(&p) * factor).clamp(f.lower, f.upper);
                f.param.set(&mut p, v);
                let (c, _) = evaluate_at(&clutch, &setup, &p).unwrap();
                assert!(
                    c >= at * (1.0 - 1e-9),
                    "{} × {factor}: objective {c} below the default's {at}",
                    f.param.key()
                );
            }
        }
    }

    #[test]
    fn bad_setups_are_errors() {
        let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
        let comp = ChainCompliance::new(&inst);
        let clutch = ClutchModel::from_installed(&inst, &comp);
        let mut s = CalibrationSetup::study_default(&inst);
        s.free[0].lower = -1.0;
        s.free.push(FreeParam {
            param: CalParam::MotorTorque,
            lower: 1.0,
            upper: 10.0,
            start: 50.0,
        });
        s.targets.baseline_weights = [0.0; 5];
        s.targets.change_weights = [0.0; 3];
        s.cases.retain(|c| c.type_name != "B");
        match calibrate(&clutch, &s) {
            // bounds, start, listed twice, weights, and four missing B counts
            Err(CalibrationError::Invalid(list)) => assert_eq!(list.len(), 8, "{list:?}"),
            other => panic!("{:?}", other.map(|r| r.objective)),
        }
    }
}
