//! Per-sprag dynamic engagement engine, v3 (PHYSICS.md §5, §5a) — **not yet the production
//! engine**: the optimizer and `optimize simulate` still run [`crate::engine`] (v2); v3 is
//! uncalibrated (its [`EngineParams::default`] are provisional) and slower than the budget
//! (≈ 0.1 s a run). What it is: the study's engagement run
//! (outer ring spun up and speed-driven in overrun, inner ring spinning up, release at 90 %,
//! engagement under a constant load) for any sprag layout, with per-sprag contact states
//! gated by **speed** (the centrifugal lift-off moment balance), not by a common free play.
//!
//! # Unit reading: "rad"
//!
//! The study's engagement figures are read as printed, rad/s and rad/s² (peak outer-ring
//! acceleration 7673.64 rad/s², maximum speed difference 74.52 rad/s, response 0.0188 s,
//! engagement 0.0386 s, re-bond near 1900 rad/s). Every [`RunResult`] carries
//! `unit_reading: "rad"`.
//!
//! # Speed scale (one, stated)
//!
//! The study's engagement run (overrun ≈ 2000 rad/s, baseline re-bond ≈ 1900 rad/s) and its
//! lift-off band (1268–1341 rad/s) cannot both hold for one clutch (PHYSICS §6). The engine
//! works on the **run's** scale: the energising (spring) moment of the lift-off model
//! ([`crate::liftoff`], calibrated to the band's shape) is scaled by one factor so that the
//! baseline sprag's critical speed at rest is [`EngineParams::baseline_critical_speed_rad_s`],
//! which is to be fitted to the baseline run's 1900 rad/s re-bond (baseline data only).
//! Every type's spring moment is scaled by the same factor, so the long types' thresholds
//! follow from the model's own Δ-dependence (≈ +2 % per 0.005 mm). The gravity and Euler
//! moments are the lift-off model's, unscaled. The wear check uses the same scale.
//!
//! # Model
//!
//! **Rings.** Inner ring (I_i) under a constant motor torque T_m; outer ring (I_o) speed-
//! driven along a spin-up ramp to ω_o0, held there until ω_i = r·ω_o (r = 0.9), then free under
//! the constant load T_L and the clutch torque T_c: `I_i ω̇_i = T_m − T_c`,
//! `I_o ω̇_o = T_c − T_L`. Cage and sprags ride with the outer ring: the centrifugal speed is
//! ω_o, the gravity phase of slot k is `cos(2πk/n + φ_o)`, φ_o the outer ring's angle.
//!
//! **Per-sprag contact state** (each change a located event, per slot):
//! - *lifted*: the lift-off balance `M = M_T + g_k M_G + M_E(ω̇_o) − m r_G L_c ω_o²` is
//!   negative (centrifugal wins); no contact;
//! - *rubbing*: on the inner race, held by its spring with the normal force `M / l`,
//!   unloaded; in overrun it drags `μ_k N R_i` (wear), it follows the gap;
//! - *wedged*: the inner race overtakes (Δω > 0): the sprag rolls from its touch attitude
//!   θ_t (where it just spans the gap, centrifugal growth included) by the wind-up
//!   `u = ψ − ψ_touch`, θ = θ_t + u/K (K the rolling ratio at θ_t), interference
//!   `d = H(θ) − G − g_c(ω)`;
//! - *at limit*: the wind-up reached `u_lim = K (θ_lim − θ_t)`: the sprag cannot rise further
//!   and the races slip past it at the torque `N R_i tan V_lim` (PCE, dissipated); it
//!   re-grips when Δω reverses;
//! - *popped over*: every loaded sprag at its limit while the inner race still overtakes:
//!   the clutch torque is saturated and the races slip (the study's overload deflection).
//!
//! Transitions: lifted → rubbing/wedged when M turns positive (*re-bond*; wedged if Δω > 0);
//! rubbing → lifted when M turns negative (*detach*); rubbing → wedged when Δω turns positive
//! (*first sync* or later); wedged → rubbing when u returns to 0 (*unload*; lifted at once if
//! M < 0); wedged → at limit at u = u_lim (*limit*); at limit → wedged when Δω reverses
//! (*regrip*). A loaded sprag does not lift: its contact force holds it. There is no common
//! free play and no cage gate: the cage stop only bounds a lifted sprag's tilt.
//!
//! **Load solve, ring bending coupled.** The loaded sprags' local approaches x solve
//! `x + C F(x) = d` with F the local contact + strut law and `C = B + c_g 1 1ᵀ`, B the
//! thin-ring bending influence between the slots' angles
//! ([`SpragCompliance::ring_bending_influence_m_per_n`]) and c_g the Lamé ring growth: the
//! statics' load sharing, solved by a semismooth Newton warm-started from the last solution
//! in every right-hand-side evaluation (F = 0 for x ≤ 0, so an opened contact carries
//! nothing). Layout therefore matters through ring bending (and through each slot's gravity
//! phase), no more. The elastic torque is `Σ N_k ∂d_k/∂ψ` (virtual work).
//!
//! **Damping**: Hunt–Crossley on the local approach, `N = N_el (1 + 1.5 χ ẋ)`,
//! `χ = (1 − e)/v_ref` from a coefficient of restitution e in a physical range, limited so a
//! contact never pulls; enters the torque as a Rayleigh force `N_d ∂x/∂ψ` (power ≥ 0).
//! **Friction**: tan V ≤ tan V_lim = 0.063 < μ_s, so a wedged inner contact always grips
//! (no slide state); slip happens only at the limit and while rubbing.
//!
//! Why quasi-static sprags: the radial contact mode of a sprag is ~100 kHz against a ring mode
//! of tens of Hz (`examples/engine_measurements.rs`); the tilt of a lifted sprag is not
//! integrated (it rests at the cage stop), its return is taken as instantaneous.
//!
//! # Numerics
//!
//! State (ψ, ω_i, Δω, φ_o) plus energy quadratures (damping, slip, motor, load, drives,
//! centrifugal exchange). Dormand–Prince 5(4) with dense output (`engine/dopri.rs`); every
//! mode change only at a located event (Illinois on the dense output, state placed on the
//! event's new side); `Dopri5::step` returns why it stopped. Largest step 0.5 ms so the gravity
//! phase (one revolution ≈ 3 ms) is sampled finely. Runs are deterministic (no parallelism,
//! no hash maps, pure right-hand side with a bitwise memo): reruns are bit-identical.
//!
//! # Metrics (after the first synchronisation t_s)
//!
//! `t_r` (to the Δω maximum, on the dense output), `t_e` (entry into the lock-up window that
//! was then held `lockup_hold_s`), peak |ω̇_o|, Δω_max, peak torque, pop-over episodes; the
//! re-bond speed; the first-stage limit margin of mixed layouts (the dynamic minimum-count
//! check); per sprag: peak forces and p0, limit margin, first load, limit episodes, rubbing
//! time, detach/re-bond counts; and `episodes`, the run's events in time order.
//!
//! [`scenarios`] holds the lift-off test and the impact scenario on the same state machine.
//! [`ENGINE_VERSION`] is for cache keys once v3 is wired in.
//!
//! ```no_run
//! use model::engine::{ChainCompliance, Layout};
//! use model::engine::v3::*;
//! use model::params::ModelParams;
//! use model::statics::InstalledClutch;
//! let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
//! let comp = ChainCompliance::coupled(&inst);
//! let clutch = Clutch::from_installed(&inst, &comp);
//! let e = inst.sprag("E", 0.025e-3).unwrap();
//! let layout = Layout::two_type(inst.baseline().clone(), e, 15, &[1, 3, 6, 8, 11, 13]);
//! let r = simulate(&clutch, &layout, &EngineParams::default(), &Scenario::default(),
//!                  &solver_settings(), false).unwrap();
//! println!("{:?} {:?}", r.metrics.engagement_time_s, r.episodes.len());
//! ```


pub mod calibration;
mod params;
mod result;
mod run;
pub mod scenarios;
mod system;

pub use params::{EngineParams, Scenario, solver_settings};
pub use result::{
    Episode, EpisodeKind, EventCounts, Metrics, RunResult, SolverStats, SpragResult, SpragState,
    Trace, TracePoint,
};
pub use run::simulate;
pub use scenarios::{LiftoffResult, LiftoffTest, ReleaseStage, SlotRelease, impact, liftoff_test};

use super::SpragCompliance;
use super::params::Problems;
use crate::geometry::SpragGeometry;

/// Version of engine v3's results, for cache keys once it is wired in.
pub const ENGINE_VERSION: &str = "engine-3";

/// The clutch as engine v3 sees it: compliance (with coupled ring bending, see
/// [`super::ChainCompliance::coupled`]), the lift-off moment balance, the reference (Δ = 0)
/// sprag and the installed gap.
#[derive(Clone, Copy)]
pub struct Clutch<'a> {
    /// The compliance chain.
    pub compliance: &'a dyn SpragCompliance,
    /// The lift-off moment balance (lift-off scale; the engine rescales its spring moment).
    pub liftoff: &'a crate::liftoff::LiftoffModel,
    /// Baseline (Δ = 0) sprag of the clutch.
    pub reference: &'a SpragGeometry,
    /// Installed gap G at rest (m).
    pub installed_gap_m: f64,
}

impl std::fmt::Debug for Clutch<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Clutch")
            .field("compliance", &self.compliance.describe())
            .field("reference", &self.reference.name)
            .field("installed_gap_m", &self.installed_gap_m)
            .finish()
    }
}

impl<'a> Clutch<'a> {
    /// Engine v3's view of an installed clutch with the given compliance adapter.
    pub fn from_installed(
        installed: &'a crate::statics::InstalledClutch,
        compliance: &'a dyn SpragCompliance,
    ) -> Self {
        Self {
            compliance,
            liftoff: installed.liftoff(),
            reference: installed.baseline(),
            installed_gap_m: installed.installed_gap_m(),
        }
    }

    pub(crate) fn validate_into(&self, p: &mut Problems) {
        let r = self.reference;
        p.check(
            r.difference_m == 0.0,
            "clutch.reference",
            format!("must be the baseline (Δ = 0) sprag, got Δ = {}", r.difference_m),
        );
        let (lo, hi) = (r.height(0.0), r.limit_height());
        p.check(
            self.installed_gap_m.is_finite() && self.installed_gap_m > lo && self.installed_gap_m < hi,
            "clutch.installed_gap_m",
            format!(
                "must lie between the baseline sprag's heights at θ = 0 ({lo} m) and at its limit ({hi} m), got {}",
                self.installed_gap_m
            ),
        );
    }
}
