//! Engine v3 parameters and its engagement scenario. Same conventions as the v2 structs
//! ([`crate::engine::EngineParams`]): `deny_unknown_fields`, `default`, one `validate()` that
//! lists every problem; the solver settings are shared ([`crate::engine::SolverSettings`];
//! v3 runs use [`solver_settings`]).

use serde::{Deserialize, Serialize};

use crate::engine::params::Problems;
use crate::engine::{EngineError, SolverSettings};

/// The solver settings v3 runs with: the shared defaults with the largest step halved to
/// 0.5 ms, so event functions that follow the cage's gravity phase (one revolution ≈ 3 ms at
/// 2000 rad/s) are sampled finely.
pub fn solver_settings() -> SolverSettings {
    SolverSettings {
        max_step_s: 5e-4,
        ..SolverSettings::default()
    }
}

/// Physical parameters of the engine (rings, drive, load, free play, damping, friction).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EngineParams {
    /// Inner ring (input side) polar inertia I_i (kg·m²). Assumed (4.7e-3).
    pub inner_inertia_kg_m2: f64,
    /// Outer ring (output side) polar inertia I_o (kg·m²). To be calibrated.
    pub outer_inertia_kg_m2: f64,
    /// Constant motor torque T_m on the inner ring (N·m). To be calibrated.
    pub motor_torque_n_m: f64,
    /// Constant load (resistance) torque T_L on the outer ring (N·m). To be calibrated.
    pub load_torque_n_m: f64,
    /// Run-scale critical speed of a baseline sprag (rad/s): the outer-ring speed at which
    /// its lift-off moment balance is neutral at rest, gravity neutral, no ring acceleration.
    /// It sets the run's energising (spring) moment `M_T,run = k ω_c0²`, `k = m r_G L_c`;
    /// every type's moment is scaled by the same factor from the lift-off model, so the long
    /// types' thresholds follow from the model's own Δ-dependence. To be calibrated on the
    /// baseline's re-bond at 1900 rad/s; this is the one speed scale of the engine.
    pub baseline_critical_speed_rad_s: f64,
    /// Coefficient of restitution e of a sprag–race contact (–), in the physical range
    /// [0.2, 0.95]: Hunt–Crossley damping `N = N_el (1 + 1.5 χ ẋ)` with `χ = (1 − e)/v⁻`,
    /// v⁻ the approach rate when the contact episode began (floored at the rate of the
    /// lock-up tolerance). An impact at speed is lightly damped, a contact made gently is
    /// heavily damped, as in Hunt and Crossley's law. To be calibrated.
    pub restitution: f64,
    /// Static friction coefficient μ_s at the inner contact (grip check `tan V ≤ μ_s`).
    /// Default 0.10 (handbook: lubricated hardened steel 0.08–0.11).
    pub static_friction: f64,
    /// Kinetic friction coefficient μ_k when a contact slides. Default 0.08 (assumed).
    pub kinetic_friction: f64,
}

impl Default for EngineParams {
    /// **Provisional, not calibrated**: values chosen by hand so that the baseline run shows
    /// the speed-gated sequence (see the module docs of [`super`]); the v3 calibration on the
    /// baseline data is still to be run.
    fn default() -> Self {
        Self {
            inner_inertia_kg_m2: 4.7e-3,
            outer_inertia_kg_m2: 5e-3,
            motor_torque_n_m: 11.0,
            load_torque_n_m: 8.0,
            baseline_critical_speed_rad_s: 1880.0,
            restitution: 0.5,
            static_friction: 0.10,
            kinetic_friction: 0.08,
        }
    }
}

impl EngineParams {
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
        p.check(
            self.restitution.is_finite() && self.restitution > 0.0 && self.restitution <= 1.0,
            "params.restitution",
            format!("must be in (0, 1], got {}", self.restitution),
        );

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
    /// Lock-up window: |Δω| below this (rad/s). Default 0.5 (assumed).
    pub lockup_tolerance_rad_s: f64,
    /// Lock-up: |Δω| must stay inside the window this long (s). Default 5 ms (assumed).
    pub lockup_hold_s: f64,
    /// Run on this long after lock-up is confirmed (s). Default 5 ms.
    pub settle_s: f64,
    /// Hard end: at most this long after the first synchronisation (s). Default 0.3 s.
    pub max_engagement_s: f64,
    /// Hard end: absolute simulated time (s). Default 5 s.
    pub max_time_s: f64,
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
            lockup_hold_s: 5e-3,
            settle_s: 5e-3,
            max_engagement_s: 0.3,
            max_time_s: 5.0,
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
        p.positive("scenario.lockup_hold_s", self.lockup_hold_s);
        p.non_negative("scenario.settle_s", self.settle_s);
        p.positive("scenario.max_engagement_s", self.max_engagement_s);
        p.positive("scenario.max_time_s", self.max_time_s);
    }
}

