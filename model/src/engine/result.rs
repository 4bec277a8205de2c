//! Results of one engine run.

use serde::{Deserialize, Serialize};

use super::status::RunStatus;

/// Ring-level metrics of one run (definitions in the module docs of [`super`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Time the outer ring was released (s), if it was.
    pub release_time_s: Option<f64>,
    /// Time of the first speed synchronisation (s), if any.
    pub sync_time_s: Option<f64>,
    /// Outer ring speed at the first synchronisation (rad/s).
    pub sync_speed_rad_s: Option<f64>,
    /// Outer ring speed at the first re-bond after the first synchronisation (rad/s): a
    /// sprag lifted at the synchronisation returns to the inner race. None if no sprag was
    /// lifted then or none returned.
    pub rebond_speed_rad_s: Option<f64>,
    /// Sprags lifted off the inner race at the first synchronisation.
    pub lifted_at_sync: u32,
    /// Dynamic first-stage margin (the study's §2.2.4 minimum-count question): the smallest
    /// limit margin `1 − u/u_lim` of the longer sprags from the first synchronisation until
    /// a sprag of the shortest type in the layout takes load (or the run ends). None for a
    /// layout of one type. Negative when a long sprag reached its limit alone (−1 per
    /// limit episode beyond the first reach, so the depth of the failure is visible).
    pub first_stage_limit_margin: Option<f64>,
    /// Response time t_r (s): first synchronisation → maximum of Δω = ω_i − ω_o after it.
    pub response_time_s: Option<f64>,
    /// Engagement time t_e (s): first synchronisation → entry into the lock-up window
    /// (`|Δω| < max(lockup_tolerance_rad_s, lockup_relative_tolerance · Δω_max)`, after the
    /// first sprag took load) that was then held to the end of the run and at least
    /// `lockup_hold_s`. A read-out of the run: its settings never enter the equations.
    pub engagement_time_s: Option<f64>,
    /// The engagement time's sensitivity to its read-out settings.
    pub engagement_time_readout: EngagementReadout,
    /// Peak outer-ring angular acceleration ω̇_o after the first synchronisation (rad/s²),
    /// the impact on the output (largest positive value; the free deceleration under the load
    /// is not an impact), from the right-hand side at every accepted step end, at both sides
    /// of every event and at interior extrema suggested by the dense output.
    pub peak_outer_accel_rad_s2: f64,
    /// Maximum Δω = ω_i − ω_o after the first synchronisation (rad/s), located on the dense
    /// output.
    pub max_speed_difference_rad_s: f64,
    /// Peak clutch torque after the first synchronisation (N·m).
    pub peak_clutch_torque_n_m: f64,
    /// Saturation episodes: every sprag in contact at its limit, races slipping.
    pub saturation_episodes: u32,
    /// Total time in saturation (s).
    pub saturation_time_s: f64,
    /// End time of the run (s).
    pub end_time_s: f64,
}

/// The engagement time read out with other settings from the same run (s after the first
/// synchronisation; None where that window was not held in the run).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EngagementReadout {
    /// The nominal window (rad/s).
    pub window_rad_s: f64,
    /// The nominal dwell (s).
    pub hold_s: f64,
    /// t_e with half the window.
    pub half_window_s: Option<f64>,
    /// t_e with double the window.
    pub double_window_s: Option<f64>,
    /// t_e with half the dwell.
    pub half_hold_s: Option<f64>,
    /// t_e with double the dwell.
    pub double_hold_s: Option<f64>,
}

/// State of one sprag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpragState {
    /// Centrifugally lifted off the inner race.
    Lifted,
    /// Spring-held on the inner race, unloaded (rubs in overrun).
    Rubbing,
    /// Wedged between the races, rolling, carrying load.
    Wedged,
    /// At its limit attitude, height clamped, the races slipping past it (PCE).
    AtLimit,
    /// At its limit while every loaded sprag is: the set has popped over and the races slip
    /// at the saturated torque; when the slip ends the sprag drops back to its touch attitude
    /// rather than unrolling.
    PoppedOver,
}

impl SpragState {
    /// A number for plots and tables: 0 lifted, 1 rubbing, 2 wedged, 3 at limit, 4 popped
    /// over.
    pub fn code(self) -> f64 {
        match self {
            SpragState::Lifted => 0.0,
            SpragState::Rubbing => 1.0,
            SpragState::Wedged => 2.0,
            SpragState::AtLimit => 3.0,
            SpragState::PoppedOver => 4.0,
        }
    }
}

/// Kind of a run episode (event).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeKind {
    /// The outer ring reached its overrun speed (end of the spin-up ramp).
    RampEnd,
    /// The outer ring was released.
    Release,
    /// First speed synchronisation.
    FirstSync,
    /// A sprag lost inner-race contact (centrifugal lift-off).
    Detach,
    /// A lifted sprag returned to the inner race.
    Rebond,
    /// A wedged sprag's load returned to zero (it rubs, or lifts).
    Unload,
    /// A sprag reached its limit attitude and slips there.
    Limit,
    /// Every loaded sprag at its limit: the set popped over, the races slip.
    PopOver,
    /// The races stopped slipping (Δω reversed): sprags at their limit re-grip there; a set
    /// that popped over drops back to its touch attitude (its elastic energy lost in the flip).
    Regrip,
    /// Lock-up (at the time the window was entered; read out after the run).
    LockUp,
    /// A lifted sprag pushed onto the inner race by its cage pocket (the cage follows the
    /// most wound-up loaded sprag).
    PocketPush,
}

/// One event of a run, in time order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// What happened.
    pub kind: EpisodeKind,
    /// When (s).
    pub time_s: f64,
    /// The slot, where it concerns one sprag.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slot: Option<usize>,
    /// Inner ring speed (rad/s).
    pub omega_inner_rad_s: f64,
    /// Outer ring speed (rad/s).
    pub omega_outer_rad_s: f64,
    /// Cage angle (rad): slot k's gravity phase is `2πk/n` plus it. None for the lock-up,
    /// which is read out after the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cage_angle_rad: Option<f64>,
}

/// Per-sprag results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpragResult {
    /// Slot index (0-based).
    pub slot: usize,
    /// Type name.
    pub type_name: String,
    /// Wedge difference Δ (m).
    pub difference_m: f64,
    /// Run-scale critical speed at rest, gravity neutral, no ring acceleration (rad/s).
    pub critical_speed_rad_s: f64,
    /// Time spent rubbing the inner race in overrun (s).
    pub rubbing_time_s: f64,
    /// Lift-offs (detach events).
    pub detach_count: u32,
    /// Returns to the inner race (re-bond events).
    pub rebond_count: u32,
    /// Peak normal force (inner contact, incl. damping) after first sync (N).
    pub peak_normal_force_n: f64,
    /// Peak Hertz pressure at the peak force (Pa).
    pub peak_pressure_pa: f64,
    /// Peak elastic (Hertz) part of the normal force, damping excluded (N).
    pub peak_elastic_force_n: f64,
    /// Hertz pressure at the peak elastic force (Pa): the strength check uses this, because
    /// the Hunt–Crossley term is a rate effect of the contact law, not a static contact
    /// pressure (see `optimizer::clutch::problem`).
    pub peak_elastic_pressure_pa: f64,
    /// Minimum margin to the limit attitude over the run, `1 − u/u_lim`: the wind-up u
    /// (relative race rotation since the sprag touched) against the wind-up that brings it
    /// from its touch attitude to its limit attitude. 1 for a sprag never loaded, 0 at the
    /// limit.
    pub min_limit_margin: f64,
    /// Time of first load after the first synchronisation (s), if ever loaded.
    pub first_load_time_s: Option<f64>,
    /// Slip-at-limit episodes (count).
    pub limit_episodes: u32,
    /// Total time at the limit (s).
    pub limit_time_s: f64,
}

/// Event counts by kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EventCounts {
    /// End of the outer ring's spin-up ramp.
    pub ramp_end: u32,
    /// Outer ring released.
    pub release: u32,
    /// First speed synchronisation.
    pub first_sync: u32,
    /// Δω turned positive with rubbing sprags (they start to wedge).
    pub speed_forward: u32,
    /// Δω turned negative with sprags at their limit (they re-grip).
    pub speed_reversal: u32,
    /// Sprag lift-offs.
    pub detach: u32,
    /// Sprag returns to the inner race.
    pub rebond: u32,
    /// Wedged sprags unloaded to zero.
    pub unload: u32,
    /// Sprag limit attitude reached.
    pub limit_reached: u32,
    /// Saturation (all loaded sprags at the limit: pop-over) starts.
    pub saturation_start: u32,
    /// Saturation ends.
    pub saturation_end: u32,
    /// Lock-up window entries.
    pub lock_window_enter: u32,
    /// Lock-up window exits.
    pub lock_window_leave: u32,
    /// Lock-up confirmed.
    pub lock_up: u32,
    /// Lifted sprags pushed onto the inner race by their cage pocket.
    pub pocket_push: u32,
    /// Changes of the cage's kinematics (riding with the outer ring / rolling with the
    /// wedged sprags).
    pub cage_mode: u32,
}

/// Solver statistics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations by the integrator (stages, restarts).
    pub rhs_evaluations: u64,
    /// Full model evaluations actually computed (stages, events, metrics; cache misses).
    pub model_evaluations: u64,
    /// Load solves (one per model evaluation).
    pub load_solves: u64,
    /// Newton/bisection iterations of all load solves.
    pub load_iterations: u64,
    /// Events by kind (the sprag-type events count once per type, not per slot).
    pub events: EventCounts,
    /// Smallest accepted step (s).
    pub min_step_s: f64,
    /// Largest accepted step (s).
    pub max_step_s: f64,
}

/// Energy balance over the engagement window `[first sync, end]` (or the whole run if it
/// never synchronised): `ΔKE + ΔU = W_motor − W_load + W_drive − E_damp − E_slip − E_cage + W_cf`
/// (KE of the rings and the cage).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnergyBalance {
    /// Change of the kinetic energy of the rings and the cage (J).
    pub kinetic_change_j: f64,
    /// Change of stored elastic energy (J).
    pub elastic_change_j: f64,
    /// Motor work on the inner ring (J).
    pub motor_work_j: f64,
    /// Work done against the load torque (J).
    pub load_work_j: f64,
    /// Work of the outer-ring speed drive (J) (speed-driven phase only).
    pub drive_work_j: f64,
    /// Hunt–Crossley damping dissipation (J), ≥ 0.
    pub damping_dissipation_j: f64,
    /// Slip dissipation (limit slip, saturation, friction sliding, overrun drag) (J), ≥ 0.
    pub slip_dissipation_j: f64,
    /// Cage losses: its oil drag and the plastic exchange when it starts or stops rolling
    /// with the wedged sprags (J), ≥ 0.
    pub cage_dissipation_j: f64,
    /// Elastic energy change from the speed-dependent centrifugal gap growth (J).
    pub centrifugal_exchange_j: f64,
    /// Residual = left − right (J).
    pub residual_j: f64,
    /// |residual| / (dissipation + |ΔU| + peak stored elastic energy), the scale of the
    /// engagement's own energy flows.
    pub relative_residual: f64,
}

/// One trace sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TracePoint {
    /// Time (s).
    pub t_s: f64,
    /// Inner ring speed (rad/s).
    pub omega_inner_rad_s: f64,
    /// Outer ring speed (rad/s).
    pub omega_outer_rad_s: f64,
    /// Outer ring angular acceleration (rad/s²).
    pub outer_accel_rad_s2: f64,
    /// Relative race rotation ψ (rad).
    pub relative_rotation_rad: f64,
    /// Clutch torque (N·m).
    pub clutch_torque_n_m: f64,
    /// Per slot: normal force (N), the contact's total (elastic plus damping).
    pub normal_force_n: Vec<f64>,
    /// Per slot: the elastic (Hertz) part of the normal force, damping excluded (N); 0 for a
    /// sprag that carries no load. The strength check reads its peak
    /// ([`SpragResult::peak_elastic_force_n`]).
    #[serde(default)]
    pub elastic_force_n: Vec<f64>,
    /// Per slot: state.
    pub state: Vec<SpragState>,
}

/// Time history (every accepted step end and every event).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trace {
    /// Samples in time order.
    pub points: Vec<TracePoint>,
}

/// Everything one engagement run produces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Unit reading of the study's engagement figures used by this model: always `"rad"`.
    pub unit_reading: String,
    /// [`super::ENGINE_VERSION`].
    pub engine_version: String,
    /// Lock-up reached and confirmed.
    pub engaged: bool,
    /// The run failed physically or numerically (never locked up, etc.).
    pub failed: bool,
    /// Why it failed (or, for a run whose settle time after lock-up was cut short, why it
    /// ended early).
    pub reason: Option<String>,
    /// How the run ended, typed: agrees with `failed` and `reason` (see [`RunStatus`]).
    pub status: RunStatus,
    /// Ring-level metrics.
    pub metrics: Metrics,
    /// Per-slot results.
    pub sprags: Vec<SpragResult>,
    /// Solver statistics.
    pub solver: SolverStats,
    /// Energy balance.
    pub energy: EnergyBalance,
    /// The run's events in time order.
    pub episodes: Vec<Episode>,
    /// Time history, if asked for.
    pub trace: Option<Trace>,
}
