//! Per-sprag dynamic engagement engine, v4 (PHYSICS.md §5, §5a, §5b): the study's engagement
//! run (outer ring spun up and speed-driven in overrun, inner ring spinning up, release at
//! 90 %, engagement under a constant load) for any sprag layout, with per-sprag contact states
//! gated by **speed** (each sprag's own centrifugal lift-off balance at its own gravity phase),
//! sprags coupled through **one cage** (pocket push), and contact damping from material
//! constants. Nothing is averaged over a type.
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
//! which the calibration fits (the baseline's first re-bond at 1900 rad/s is one of its
//! targets). Every type's spring moment is scaled by the same factor, so the long types'
//! thresholds follow from the model's own Δ-dependence (≈ +2 % per 0.005 mm). The gravity and
//! Euler moments are the lift-off model's, unscaled. The wear check uses the same scale.
//!
//! # Model
//!
//! **Rings and cage.** Inner ring (I_i) under a constant motor torque T_m; outer ring (I_o)
//! speed-driven along a spin-up ramp to ω_o0, held there until ω_i = r·ω_o (r = 0.9), then
//! free under the constant load T_L and the clutch torque T_c. The cage (I_c, sprags
//! included) is one rotating body: it rides with the outer ring while no sprag is wedged
//! (the unloaded sprags' outer contacts hold it; their friction capacity is hundreds of
//! times what its inertia needs), and rolls with the wedged sprags while any is,
//! `ω_c = ω_o + f Δω`, `f = (r_o/R_o)/(r_i/R_i + r_o/R_o)` (rolling at both races). Its
//! inertia enters the ring equations through that kinematics (a 2 × 2 mass matrix), its oil
//! drag `c_d (ω_c − ω_o)` acts on both rings through it, and a change of kinematics is a
//! perfectly plastic exchange of momentum (the loss booked). The sprags' centrifugal speed is
//! the cage's, their Euler term the cage's acceleration, and slot k's gravity phase is
//! `cos(2πk/n + φ_c)`, φ_c the cage angle (a state).
//!
//! **Per-sprag contact state** (each change a located event, per slot):
//! - *lifted*: its own lift-off balance `M_k = M_T + g_k M_G + M_E(ω̇_c) − m r_G L_c ω_c²` is
//!   negative (centrifugal wins); no contact;
//! - *rubbing*: on the inner race, held by its spring with the normal force `M_k / l`,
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
//! Transitions: lifted → rubbing/wedged when M_k turns positive (*re-bond*; wedged if Δω > 0);
//! lifted → wedged when the cage pushes it (*pocket push*: the cage follows the most wound-up
//! loaded sprag, and a sprag's attitude may lag that sprag's by at most the pocket free play
//! [`EngineParams::pocket_free_play_rad`]; past it the pocket wall forces it onto the inner
//! race, whatever its balance); rubbing → lifted when M_k turns negative (*detach*); rubbing
//! → wedged when Δω turns positive (*first sync* or later); wedged → rubbing when u returns
//! to 0 (*unload*; lifted at once if M_k < 0); wedged → at limit at u = u_lim (*limit*); at
//! limit → wedged when Δω reverses (*regrip*). A sprag that joins while the races slip
//! (re-bond or push) starts from zero local approach at the relative rotation and speed it
//! meets (the interference that the rings' deflection under the sprags already loaded gives
//! its slot is offset, so no load and no stored energy appear in a jump): its contact law
//! carries the impact that follows (a second-stage impact where the physics makes one). A
//! loaded sprag does not lift: its contact force holds it.
//!
//! **Load solve, ring bending coupled.** The loaded sprags' local approaches x solve
//! `x + C F(x) = d` with F the local contact + strut law and `C = B + c_g 1 1ᵀ`, B the
//! thin-ring bending influence between the slots' angles
//! ([`SpragCompliance::ring_bending_influence_m_per_n`]) and c_g the Lamé ring growth: the
//! statics' load sharing, solved by a semismooth Newton warm-started from the last solution
//! in every right-hand-side evaluation (F = 0 for x ≤ 0, so an opened contact carries
//! nothing). Its usual path is Newton on the forces of the sprags that carried load last
//! time, `δ(N) + C N = d`, whose Jacobian `C + diag(c)` is symmetric positive definite and
//! factored by Cholesky, with a check that every other loaded sprag stays open; the
//! complementarity form in x is the fallback (a contact that closes, a force that would
//! leave (0, ∞)). The elastic torque is `Σ N_k ∂d_k/∂ψ` (virtual work).
//!
//! **Damping, material constants only**: `N = N_el (1 + 1.5 α ẋ) + τ k ẋ` on the local
//! approach: Hunt–Crossley with a constant α (s/m, a material constant, steel 0.08–0.32), so
//! an impact at approach speed v⁻ has e ≈ 1 − α v⁻, plus a viscous (Kelvin–Voigt) part with
//! the retardation time τ = c/k of the lubricated contact, the damping of a contact that
//! closes slowly; limited so a contact never pulls; it enters the torque as a Rayleigh force
//! `N_d ∂x/∂ψ` (power ≥ 0). No read-out setting enters the equations.
//! **Friction**: tan V ≤ tan V_lim = 0.063 < μ_s, so a wedged inner contact always grips
//! (no slide state); slip happens only at the limit and while rubbing.
//!
//! Why quasi-static sprags: the radial contact mode of a sprag is ~100 kHz against a ring mode
//! of tens of Hz (`examples/engine_measurements.rs`); the tilt of a lifted sprag is not
//! integrated (it rests at the cage stop), its return is taken as instantaneous. Sprag–sprag
//! contact is not modelled: the pocket push already moves every unloaded sprag with the cage,
//! which is what the sprags' touching each other would add at this level of detail.
//!
//! # Numerics
//!
//! State (ψ, ω_i, Δω, φ_c) plus energy quadratures (damping, slip, motor, load, drives,
//! centrifugal exchange, cage losses). Dormand–Prince 5(4) with dense output
//! (`engine/dopri.rs`); every mode change only at a located event (Illinois on the dense
//! output, state placed on the event's new side); `Dopri5::step` returns why it stopped.
//! Largest step 0.5 ms so the gravity phase (one revolution ≈ 3 ms) is sampled finely. Runs
//! are deterministic (no parallelism, no hash maps, pure right-hand side with a bitwise memo):
//! reruns are bit-identical.
//!
//! # Metrics (after the first synchronisation t_s): read-outs of the run
//!
//! `t_r` (to the Δω maximum, on the dense output), `t_e` (entry into the lock-up window
//! `|Δω| < max(lockup_tolerance_rad_s, lockup_relative_tolerance · Δω_max)` after the first
//! load, held to the end of the run and at least `lockup_hold_s`, read from Δω samples at
//! eight points of every step; the run goes on until the window at half the tolerance was
//! held `lockup_hold_s + settle_s`, and no read-out ever stops or shortens a step, so the
//! trajectory is the same whatever the read-out settings), with its sensitivity to them
//! ([`EngagementReadout`]: t_e at half and double the window and the dwell); peak ω̇_o,
//! Δω_max, peak torque, pop-over episodes; the re-bond speed; the first-stage limit margin of
//! mixed layouts (the dynamic minimum-count check); per sprag: peak forces and p0, limit
//! margin, first load, limit episodes, rubbing time, detach/re-bond counts; and `episodes`,
//! the run's events in time order (with the cage angle, so each sprag's gravity phase can be
//! read).
//!
//! [`scenarios`] holds the lift-off test and the impact scenario on the same state machine.
//! [`ENGINE_VERSION`] goes into cache keys.
//!
//! ```no_run
//! use model::engine::*;
//! use model::params::ModelParams;
//! use model::statics::InstalledClutch;
//! let inst = InstalledClutch::from_study(&ModelParams::default()).unwrap();
//! let comp = ChainCompliance::new(&inst);
//! let clutch = ClutchModel::from_installed(&inst, &comp);
//! let e = inst.sprag("E", 0.025e-3).unwrap();
//! let layout = Layout::two_type(inst.baseline().clone(), e, 15, &[1, 3, 6, 8, 11, 13]);
//! let r = simulate(&clutch, &layout, &EngineParams::default(), &Scenario::default(),
//!                  &SolverSettings::default(), false).unwrap();
//! println!("{:?} {:?}", r.metrics.engagement_time_s, r.episodes.len());
//! ```

mod chain;
mod compliance;
mod dopri;
mod params;
mod result;
mod run;
pub mod scenarios;
mod status;
mod system;

pub use chain::ChainCompliance;
pub use compliance::{ProvisionalCompliance, SpragCompliance};
pub use params::{EngineError, EngineParams, Scenario, SolverSettings};
pub use result::{
    EnergyBalance, EngagementReadout, Episode, EpisodeKind, EventCounts, Metrics, RunResult,
    SolverStats, SpragResult, SpragState, Trace, TracePoint,
};
pub use run::simulate;
pub use scenarios::{LiftoffResult, LiftoffTest, ReleaseStage, SlotRelease, impact, liftoff_test};
pub use status::{FailureKind, RunStatus};

use crate::geometry::{ClutchGeometry, SpragGeometry};
use params::Problems;

/// Version of the engine's results; part of every cache key. Bump whenever results change.
pub const ENGINE_VERSION: &str = "engine-4.7";

/// Sprag layout of one design: the types and which type sits in each slot.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Layout {
    /// The sprag types (all of one clutch: same race and cam radii).
    pub types: Vec<SpragGeometry>,
    /// Type index per slot (slot 0 first).
    pub slots: Vec<usize>,
}

impl Layout {
    /// Every slot holds `sprag`.
    pub fn uniform(sprag: SpragGeometry, count: usize) -> Self {
        Self {
            types: vec![sprag],
            slots: vec![0; count],
        }
    }

    /// Baseline sprags everywhere except `long_slots`, which hold `long`.
    pub fn two_type(
        baseline: SpragGeometry,
        long: SpragGeometry,
        count: usize,
        long_slots: &[usize],
    ) -> Self {
        let mut slots = vec![0; count];
        for &s in long_slots {
            if s < count {
                slots[s] = 1;
            }
        }
        Self {
            types: vec![baseline, long],
            slots,
        }
    }

    /// Lists every problem with the layout.
    pub fn validate(&self, reference: &SpragGeometry) -> Result<(), EngineError> {
        let mut p = Problems::default();
        self.validate_into(reference, &mut p);
        p.finish()
    }

    pub(crate) fn validate_into(&self, reference: &SpragGeometry, p: &mut Problems) {
        p.check(
            !self.slots.is_empty(),
            "layout.slots",
            "a layout needs at least one slot".into(),
        );
        p.check(
            !self.types.is_empty(),
            "layout.types",
            "a layout needs at least one sprag type".into(),
        );
        for (s, &t) in self.slots.iter().enumerate() {
            if t >= self.types.len() {
                p.0.push(format!(
                    "layout.slots[{s}]: type index {t} out of range (0..{})",
                    self.types.len()
                ));
            }
        }
        for (i, g) in self.types.iter().enumerate() {
            if g.clutch != reference.clutch {
                p.0.push(format!(
                    "layout.types[{i}] ({}): belongs to a different clutch geometry",
                    g.name
                ));
            }
            if !(g.centre_distance_m.is_finite() && g.centre_distance_m > 0.0) {
                p.0.push(format!(
                    "layout.types[{i}] ({}): centre distance must be positive",
                    g.name
                ));
            }
        }
    }
}

/// The clutch as the engine sees it: compliance (with ring bending coupled between sprags,
/// see [`ChainCompliance::new`]), the lift-off moment balance, the reference (Δ = 0) sprag
/// and the installed gap.
#[derive(Clone, Copy)]
pub struct ClutchModel<'a> {
    /// The compliance chain.
    pub compliance: &'a dyn SpragCompliance,
    /// The lift-off moment balance (lift-off scale; the engine rescales its spring moment).
    pub liftoff: &'a crate::liftoff::LiftoffModel,
    /// Baseline (Δ = 0) sprag of the clutch.
    pub reference: &'a SpragGeometry,
    /// Installed gap G at rest (m): the height a sprag spans when it just touches both races.
    pub installed_gap_m: f64,
}

impl std::fmt::Debug for ClutchModel<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClutchModel")
            .field("compliance", &self.compliance.describe())
            .field("reference", &self.reference.name)
            .field("installed_gap_m", &self.installed_gap_m)
            .finish()
    }
}

impl<'a> ClutchModel<'a> {
    /// The engine's view of an installed clutch (the statics' lift budget and installed gap
    /// G = H_base(θ_lim) − B, its lift-off model) with the given compliance adapter.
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
            format!(
                "must be the baseline (Δ = 0) sprag, got Δ = {}",
                r.difference_m
            ),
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
        let cg = self.compliance.global_compliance_m_per_n();
        p.check(
            cg.is_finite() && cg >= 0.0,
            "clutch.compliance",
            format!("global compliance must be finite and ≥ 0, got {cg}"),
        );
    }
}

/// Lift budget B (m): the radial take-up of `sprag_count` baseline sprags sharing the
/// design torque equally at the limit attitude, at rest (no centrifugal growth):
/// `N_d = T_d / (n R_i tan V_lim)`, `B = δ_loc(N_d) + (Σ_j b(2πj/n) + c_g n) N_d`, b the ring
/// bending influence the compliance couples (0 for a local law).
pub fn lift_budget_m(
    reference: &SpragGeometry,
    compliance: &dyn SpragCompliance,
    design_torque_n_m: f64,
    sprag_count: usize,
) -> f64 {
    let n = sprag_count as f64;
    let v = reference
        .wedge(reference.limit_attitude())
        .inner_wedge_angle_rad;
    let nd = design_torque_n_m / (n * reference.clutch.inner_race_radius_m * v.tan());
    let bending: f64 = (0..sprag_count)
        .map(|j| {
            compliance.ring_bending_influence_m_per_n(2.0 * std::f64::consts::PI * j as f64 / n)
        })
        .sum();
    compliance.local_approach_m(nd) + (bending + compliance.global_compliance_m_per_n() * n) * nd
}

/// Installed gap G = H_base(θ_lim) − B (m).
pub fn installed_gap_m(
    reference: &SpragGeometry,
    compliance: &dyn SpragCompliance,
    design_torque_n_m: f64,
    sprag_count: usize,
) -> f64 {
    reference.limit_height() - lift_budget_m(reference, compliance, design_torque_n_m, sprag_count)
}

/// The clutch torque while the rings turn together under the motor and the load (N·m), from
/// the ring equations `I_i ω̇ = T_m − T_c`, `I_o ω̇ = T_c − T_L`:
/// `T_c = (T_m I_o + T_L I_i)/(I_i + I_o)`. The torque the first-engaging (long) sprags must
/// carry alone once the speeds are matched: the study's required engagement torque where a
/// study does not declare one.
pub fn locked_clutch_torque_n_m(p: &EngineParams) -> f64 {
    (p.motor_torque_n_m * p.outer_inertia_kg_m2 + p.load_torque_n_m * p.inner_inertia_kg_m2)
        / (p.inner_inertia_kg_m2 + p.outer_inertia_kg_m2)
}

/// The study's design torque T_d = n R_i F_t with F_t = 374.43 N (Table 3) (N·m).
pub fn study_design_torque_n_m(clutch: &ClutchGeometry, sprag_count: usize) -> f64 {
    sprag_count as f64 * clutch.inner_race_radius_m * 374.43
}
