//! Engine parameters, the engagement scenario and the solver settings.
//!
//! Every struct deserializes with `deny_unknown_fields` and `default` (a missing key takes
//! its documented default) and has one `validate()` that lists *every* problem. Field docs
//! give unit, default and source: **study** (printed in the study), **derived** (from study
//! values), **assumed** (documented engineering choice), **calibrated** (fitted by
//! [`crate::calibration`] to the baseline engagement only; the default is the result of the
//! default calibration, see the module docs of [`crate::calibration`]).

use serde::{Deserialize, Serialize};

/// An input the engine cannot run with. A physically failed run is *not* an error: it is
/// `Ok(RunResult { failed: true, .. })`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    /// One or more parameters are invalid; every problem is listed as `key: message`.
    #[error("invalid engine input: {}", .0.join("; "))]
    Invalid(Vec<String>),
}

#[derive(Default)]
pub(crate) struct Problems(pub Vec<String>);

impl Problems {
    pub fn positive(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v > 0.0) {
            self.0
                .push(format!("{key}: must be positive and finite, got {v}"));
        }
    }
    pub fn non_negative(&mut self, key: &str, v: f64) {
        if !(v.is_finite() && v >= 0.0) {
            self.0
                .push(format!("{key}: must be finite and not negative, got {v}"));
        }
    }
    pub fn check(&mut self, ok: bool, key: &str, msg: String) {
        if !ok {
            self.0.push(format!("{key}: {msg}"));
        }
    }
    pub fn finish(self) -> Result<(), EngineError> {
        if self.0.is_empty() {
            Ok(())
        } else {
            Err(EngineError::Invalid(self.0))
        }
    }
}

/// Physical parameters of the engine (rings, drive, load, free play, damping, friction).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineParams {
    /// Inner ring (input side) polar inertia I_i (kg·m²). Assumed (4.7e-3, fixed in the
    /// calibration: the ring-level targets do not separate the two inertias).
    pub inner_inertia_kg_m2: f64,
    /// Outer ring (output side) polar inertia I_o (kg·m²). Calibrated.
    pub outer_inertia_kg_m2: f64,
    /// Constant motor torque T_m on the inner ring (N·m). Calibrated.
    pub motor_torque_n_m: f64,
    /// Constant load (resistance) torque T_L on the outer ring (N·m). Calibrated.
    pub load_torque_n_m: f64,
    /// Run-scale critical speed of a baseline sprag (rad/s): the outer-ring speed at which
    /// its lift-off moment balance is neutral at rest, gravity neutral, no ring acceleration.
    /// It sets the run's energising (spring) moment `M_T,run = k ω_c0²`, `k = m r_G L_c`;
    /// every type's moment is scaled by the same factor from the lift-off model, so the long
    /// types' thresholds follow from the model's own Δ-dependence. Calibrated (on the
    /// baseline's re-bond at 1900 rad/s, see [`crate::calibration`]); this is the one speed
    /// scale of the engine (README "Speed scale").
    pub baseline_critical_speed_rad_s: f64,
    /// Hunt–Crossley damping constant α of a sprag–race contact (s/m): the contact force is
    /// `N = N_el (1 + 1.5 α ẋ) + τ k ẋ` (ẋ the local approach rate, k the local stiffness).
    /// α is a material constant: 0.08–0.32 s/m for steel, bronze and ivory (Hunt & Crossley,
    /// J. Appl. Mech. 42, 1975, from Goldsmith's impact data); an impact at approach speed v⁻
    /// then has the restitution e ≈ 1 − α v⁻, and a contact that closes slowly is barely
    /// damped by this term. Default 0.2 (middle of the range; fixed: at the engagement's
    /// approach speeds, ≤ 0.04 m/s, it damps ≤ 1 % of the elastic force, and a fit with it free
    /// left it unidentified).
    pub contact_damping_s_per_m: f64,
    /// Viscous (Kelvin–Voigt) retardation time τ of the lubricated contact (s): the oil film
    /// and the structure's loss, `τ k ẋ`, the damping of contacts that close at a near-zero
    /// approach speed, where Hunt–Crossley gives almost none. Its loss factor at the engaged
    /// clutch's torsional mode (ω ≈ 100–300 rad/s) is η = ω τ. Bounds [1e-5, 1e-2] s: the
    /// study's multibody "impact" contact has a damping it does not print, and multibody
    /// practice sets the damping coefficient at 0.1–1 % of the stiffness per mm/s, i.e.
    /// τ = c/k ≈ 1e-3–1e-2 s; the lower end reaches a dry steel contact. Calibrated (it lands
    /// at 9.1e-3 s, near the upper bound: the fit wants a heavily damped contact).
    pub contact_viscous_time_s: f64,
    /// Free play of a sprag in its cage pocket, as sprag attitude (rad): an unloaded sprag's
    /// attitude may lag the attitude of the most wound-up loaded sprag by at most this; at
    /// that lag the pocket wall pushes it onto the inner race whatever its moment balance.
    /// Bounds [0.005, 0.5] rad (a pocket clearance of a few µm to ≈ 0.3 mm at the sprag's
    /// ≈ 0.6 mm cage lever; assumed, stated). Calibrated (0.14 rad).
    pub pocket_free_play_rad: f64,
    /// Polar inertia of the cage with its sprags I_c (kg·m²). Default 3e-6 (derived: a steel
    /// cage of ≈ 10 g and 15 sprags of ≈ 1 g at the 11 mm pitch radius).
    pub cage_inertia_kg_m2: f64,
    /// Oil drag of the cage against the outer ring (N·m·s per rad/s of relative speed).
    /// Default 1e-5 (assumed: a thin oil film between the cage rims and the outer race; it
    /// acts only while the cage rolls with wedged sprags and so turns relative to the ring).
    pub cage_drag_n_m_s: f64,
    /// Static friction coefficient μ_s at the inner contact (grip check `tan V ≤ μ_s`).
    /// Default 0.10 (handbook: lubricated hardened steel 0.08–0.11).
    pub static_friction: f64,
    /// Kinetic friction coefficient μ_k when a contact slides. Default 0.08 (assumed).
    pub kinetic_friction: f64,
}

impl Default for EngineParams {
    /// The default calibration ([`EngineParams::DEFAULT_CALIBRATED`]).
    fn default() -> Self {
        Self::DEFAULT_CALIBRATED
    }
}

impl EngineParams {
    /// Parameters of the default calibration: the result of `optimize calibrate
    /// studies/calibration/baseline.toml` (the same numbers as
    /// `studies/calibration/baseline_fit.toml`; the calibration module's test
    /// `default_calibration_is_a_local_optimum` checks that no free parameter moved by ±10 %
    /// lowers its objective; the module re-exports them as `DEFAULT_CALIBRATED`; it depends on
    /// the engine, not the reverse).
    pub const DEFAULT_CALIBRATED: EngineParams = EngineParams {
        inner_inertia_kg_m2: 4.7e-3,
        outer_inertia_kg_m2: 0.00470204248494275,
        motor_torque_n_m: 19.08994312925649,
        load_torque_n_m: 8.666548520083403,
        baseline_critical_speed_rad_s: 1852.010059269825,
        contact_damping_s_per_m: 0.2,
        contact_viscous_time_s: 0.008967434877545128,
        pocket_free_play_rad: 0.13461336183883557,
        cage_inertia_kg_m2: 3e-6,
        cage_drag_n_m_s: 1e-5,
        static_friction: 0.10,
        kinetic_friction: 0.08,
    };

    /// Lists every invalid parameter.
    pub fn validate(&self) -> Result<(), EngineError> {
        let mut p = Problems::default();
        self.validate_into(&mut p);
        p.finish()
    }

    pub(crate) fn validate_into(&self, p: &mut Problems) {
        p.positive("params.inner_inertia_kg_m2", self.inner_inertia_kg_m2);
        p.positive("params.outer_inertia_kg_m2", self.outer_inertia_kg_m2);
        p.non_negative("params.motor_torque_n_m", self.motor_torque_n_m);
        p.non_negative("params.load_torque_n_m", self.load_torque_n_m);
        p.positive(
            "params.baseline_critical_speed_rad_s",
            self.baseline_critical_speed_rad_s,
        );
        p.non_negative(
            "params.contact_damping_s_per_m",
            self.contact_damping_s_per_m,
        );
        p.non_negative("params.contact_viscous_time_s", self.contact_viscous_time_s);
        p.non_negative("params.pocket_free_play_rad", self.pocket_free_play_rad);
        p.non_negative("params.cage_inertia_kg_m2", self.cage_inertia_kg_m2);
        p.non_negative("params.cage_drag_n_m_s", self.cage_drag_n_m_s);

        p.positive("params.static_friction", self.static_friction);
        p.non_negative("params.kinetic_friction", self.kinetic_friction);
        if self.kinetic_friction.is_finite()
            && self.static_friction.is_finite()
            && self.kinetic_friction > self.static_friction
        {
            p.0.push(format!(
                "params.kinetic_friction: {} exceeds the static coefficient {}",
                self.kinetic_friction, self.static_friction
            ));
        }
    }
}

/// The engagement scenario (study §3.2: speed-driven outer ring in overrun, inner ring
/// spinning up, release at 90 % of the outer speed, engagement under a constant load). The
/// outer ring first spins up from `initial_outer_speed_rad_s` along a ramp, so the sprags
/// start on the inner race (installed, at rest relative to it) and lift off in the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Outer ring speed while speed-driven ω_o0 (rad/s). Default 2000 (study, read as rad/s).
    pub outer_speed_rad_s: f64,
    /// Outer ring speed at t = 0, where its spin-up ramp starts (rad/s). Default 1700
    /// (assumed: below every sprag's threshold, so the run starts with the sprags on the
    /// inner race).
    pub initial_outer_speed_rad_s: f64,
    /// Spin-up ramp of the outer ring to `outer_speed_rad_s` (rad/s²). Default 6000 (assumed:
    /// the ramp ends (50 ms) well before the inner ring reaches the release speed).
    pub outer_ramp_rad_s2: f64,
    /// The outer ring is released when ω_i reaches this fraction of ω_o. Default 0.9 (study).
    pub release_ratio: f64,
    /// Inner ring speed at t = 0 (rad/s). Default 1600 (assumed; only shifts the spin-up,
    /// which is integrated exactly in a few steps).
    pub initial_inner_speed_rad_s: f64,
    /// Lock-up window: |Δω| below this (rad/s). Default 0.5 (assumed). A read-out setting:
    /// it reads the run and never enters the equations of motion (the trace is the same at
    /// any value; the run only goes on until the window at half this value has been held
    /// `lockup_hold_s + settle_s`, so that the read-out at half and at double the tolerance
    /// can be reported beside the nominal one).
    pub lockup_tolerance_rad_s: f64,
    /// Lock-up window relative to the run's maximum speed difference: the window is
    /// `max(lockup_tolerance_rad_s, lockup_relative_tolerance · Δω_max)`. Default 0 (the
    /// absolute window alone). A read-out setting, like the absolute one.
    pub lockup_relative_tolerance: f64,
    /// Lock-up: |Δω| must stay inside the window this long (s). Default 5 ms (assumed).
    pub lockup_hold_s: f64,
    /// Run on this long after lock-up is confirmed (s). Default 5 ms.
    pub settle_s: f64,
    /// Hard end: at most this long after the first synchronisation (s). Default 0.3 s.
    pub max_engagement_s: f64,
    /// Hard end: absolute simulated time (s). Default 5 s.
    pub max_time_s: f64,
    /// Outer ring (and cage) angle at t = 0 (rad): where gravity stands against every slot
    /// when the run starts. Default 0. A layout that a turn of the ring by one sector leaves
    /// unchanged engages alike at every angle (gravity cancels in each type's set, to a few
    /// 1e-7); others do not: `A@4,6,7,8,9+C@2,3,11,12,13+E@1,14` on slow_connect's clutch
    /// engages in 13.4 ms at 0 and in 17.5 ms from about 1 rad on.
    pub initial_outer_angle_rad: f64,
    /// Start angles over which the optimizer judges a layout without that symmetry (one engine
    /// run each; `simulate` itself runs at `initial_outer_angle_rad` only): this many, evenly
    /// spaced over a revolution from `initial_outer_angle_rad`, each objective and constraint
    /// taken at its worst. The angle at which an engagement starts is not controlled in a real
    /// clutch. Default 6 (every 60°: a multiple of three, so a turn by one of three sectors
    /// maps the set onto itself; 1 keeps the single run).
    pub start_angles: usize,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            outer_speed_rad_s: 2000.0,
            initial_outer_speed_rad_s: 1700.0,
            outer_ramp_rad_s2: 6000.0,
            release_ratio: 0.9,
            initial_inner_speed_rad_s: 1600.0,
            lockup_tolerance_rad_s: 0.5,
            lockup_relative_tolerance: 0.0,
            lockup_hold_s: 5e-3,
            settle_s: 5e-3,
            max_engagement_s: 0.3,
            max_time_s: 5.0,
            initial_outer_angle_rad: 0.0,
            start_angles: 6,
        }
    }
}

impl Scenario {
    /// Lists every invalid scenario value.
    pub fn validate(&self) -> Result<(), EngineError> {
        let mut p = Problems::default();
        self.validate_into(&mut p);
        p.finish()
    }

    pub(crate) fn validate_into(&self, p: &mut Problems) {
        p.positive("scenario.outer_speed_rad_s", self.outer_speed_rad_s);
        p.non_negative(
            "scenario.initial_outer_speed_rad_s",
            self.initial_outer_speed_rad_s,
        );
        p.positive("scenario.outer_ramp_rad_s2", self.outer_ramp_rad_s2);
        if self.initial_outer_speed_rad_s.is_finite()
            && self.initial_outer_speed_rad_s > self.outer_speed_rad_s
        {
            p.0.push(format!(
                "scenario.initial_outer_speed_rad_s: {} must not exceed outer_speed_rad_s {}",
                self.initial_outer_speed_rad_s, self.outer_speed_rad_s
            ));
        }
        p.check(
            self.release_ratio.is_finite() && self.release_ratio > 0.0 && self.release_ratio < 1.0,
            "scenario.release_ratio",
            format!("must be in (0, 1), got {}", self.release_ratio),
        );
        p.non_negative(
            "scenario.initial_inner_speed_rad_s",
            self.initial_inner_speed_rad_s,
        );
        if self.initial_inner_speed_rad_s.is_finite()
            && self.release_ratio.is_finite()
            && self.outer_speed_rad_s.is_finite()
            && self.initial_inner_speed_rad_s >= self.release_ratio * self.outer_speed_rad_s
        {
            p.0.push(format!(
                "scenario.initial_inner_speed_rad_s: {} must be below the release speed {}",
                self.initial_inner_speed_rad_s,
                self.release_ratio * self.outer_speed_rad_s
            ));
        }
        p.positive(
            "scenario.lockup_tolerance_rad_s",
            self.lockup_tolerance_rad_s,
        );
        p.check(
            self.lockup_relative_tolerance.is_finite()
                && (0.0..1.0).contains(&self.lockup_relative_tolerance),
            "scenario.lockup_relative_tolerance",
            format!("must be in [0, 1), got {}", self.lockup_relative_tolerance),
        );
        p.positive("scenario.lockup_hold_s", self.lockup_hold_s);
        p.non_negative("scenario.settle_s", self.settle_s);
        p.positive("scenario.max_engagement_s", self.max_engagement_s);
        p.positive("scenario.max_time_s", self.max_time_s);
        p.check(
            self.initial_outer_angle_rad.is_finite(),
            "scenario.initial_outer_angle_rad",
            format!("must be finite, got {}", self.initial_outer_angle_rad),
        );
        p.check(
            self.start_angles >= 1,
            "scenario.start_angles",
            "must be at least 1, got 0".to_owned(),
        );
    }
}

/// Integrator and solver tolerances (Clarabel-style: documented defaults, `serde(default)`,
/// one `validate()`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Relative tolerance of the Dormand–Prince error control. Default 1e-6.
    pub rtol: f64,
    /// Absolute tolerance on angles ψ, α (rad). Default 1e-9.
    pub atol_angle_rad: f64,
    /// Absolute tolerance on speeds (rad/s). Default 1e-6.
    pub atol_speed_rad_s: f64,
    /// Initial step (s). Default 1e-5.
    pub initial_step_s: f64,
    /// Largest step (s). Default 0.5 ms (keeps event detection fine against the cage's
    /// gravity phase, one revolution ≈ 3 ms at 2000 rad/s, and peak sampling against the ring
    /// mode).
    pub max_step_s: f64,
    /// Smallest step before the run is declared a numerical failure (s). Default 1e-14.
    pub min_step_s: f64,
    /// Most accepted + rejected steps per run. Default 200 000.
    pub max_steps: u64,
    /// The load solve (sum of sprag forces) stops at a relative residual of
    /// `load_tolerance_factor × rtol`. Default 1e-6 (far below the integrator's error so the
    /// right-hand side is smooth to the step-size controller).
    pub load_tolerance_factor: f64,
    /// Event location: relative time tolerance of the bracket. Default 1e-12.
    pub event_time_rtol: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol_angle_rad: 1e-9,
            atol_speed_rad_s: 1e-6,
            initial_step_s: 1e-5,
            max_step_s: 5e-4,
            min_step_s: 1e-14,
            max_steps: 200_000,
            load_tolerance_factor: 1e-6,
            event_time_rtol: 1e-12,
        }
    }
}

impl SolverSettings {
    /// Every tolerance tightened by `factor` (< 1 tightens): rtol, atol, max step is kept.
    pub fn tightened(&self, factor: f64) -> Self {
        Self {
            rtol: self.rtol * factor,
            atol_angle_rad: self.atol_angle_rad * factor,
            atol_speed_rad_s: self.atol_speed_rad_s * factor,
            ..*self
        }
    }

    /// Lists every invalid setting.
    pub fn validate(&self) -> Result<(), EngineError> {
        let mut p = Problems::default();
        self.validate_into(&mut p);
        p.finish()
    }

    pub(crate) fn validate_into(&self, p: &mut Problems) {
        p.check(
            self.rtol.is_finite() && self.rtol >= 1e-14 && self.rtol < 1.0,
            "solver.rtol",
            format!("must be in [1e-14, 1), got {}", self.rtol),
        );
        p.positive("solver.atol_angle_rad", self.atol_angle_rad);
        p.positive("solver.atol_speed_rad_s", self.atol_speed_rad_s);
        p.positive("solver.initial_step_s", self.initial_step_s);
        p.positive("solver.max_step_s", self.max_step_s);
        p.positive("solver.min_step_s", self.min_step_s);
        if self.min_step_s.is_finite()
            && self.max_step_s.is_finite()
            && self.min_step_s >= self.max_step_s
        {
            p.0.push(format!(
                "solver.min_step_s: {} must be below max_step_s {}",
                self.min_step_s, self.max_step_s
            ));
        }
        p.check(
            self.max_steps >= 10,
            "solver.max_steps",
            format!("must be at least 10, got {}", self.max_steps),
        );
        p.check(
            self.load_tolerance_factor.is_finite()
                && self.load_tolerance_factor > 0.0
                && self.load_tolerance_factor <= 1.0,
            "solver.load_tolerance_factor",
            format!("must be in (0, 1], got {}", self.load_tolerance_factor),
        );
        p.check(
            self.event_time_rtol.is_finite()
                && self.event_time_rtol >= 1e-15
                && self.event_time_rtol < 1e-3,
            "solver.event_time_rtol",
            format!("must be in [1e-15, 1e-3), got {}", self.event_time_rtol),
        );
    }
}
