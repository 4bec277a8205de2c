//! Per-sprag dynamic engagement engine (PHYSICS.md §5): the study's engagement run
//! (speed-driven outer ring, inner ring spinning up, release at 90 %, engagement under a
//! constant load) for any sprag layout, with per-sprag forces, states and events.
//!
//! # Unit reading: "rad"
//!
//! The study's engagement figures are read as printed, rad/s and rad/s²: peak outer-ring
//! acceleration 7673.64 rad/s², maximum speed difference 74.52 rad/s, response 0.0188 s,
//! engagement 0.0386 s. Only under this reading can the baseline's documented overload/slip
//! ("PCE") episode happen: its relative race rotation over the response, ≈ ½ · 74.52 · 0.0188
//! ≈ 0.7 rad, exceeds the ≈ 0.26 rad take-up to the limit attitude, and the torque level
//! I_o · a ≈ T_d for a plausible output inertia (~6e-3 kg·m²). Under the deg reading the
//! take-up would be ~6 µm, 5 % of the lift budget: no PCE would be possible and the wedge
//! differences Δ (5–25 µm) would exceed the whole engagement take-up. The study's absolute
//! speed level (2000 rad/s) conflicts with its centrifugal lift-off band only for a clutch
//! that relies on centrifugal lift-off; here the cage holds the sprags off in overrun (below),
//! so the run keeps the study's speeds. Every [`RunResult`] carries `unit_reading: "rad"`.
//!
//! # Model
//!
//! **Rings.** Inner ring (inertia I_i) driven by a constant motor torque T_m; outer ring
//! (I_o) speed-driven at ω_o0 until ω_i = r·ω_o (r = 0.9), then free under the constant load
//! torque T_L and the clutch torque T_c: `I_i ω̇_i = T_m − T_c`, `I_o ω̇_o = T_c − T_L`.
//!
//! **Drag-phased cage.** The cage phases every sprag to one common body tilt α
//! ([`SpragGeometry::attitude_at_tilt`]: θ_k = π/2 + α − γ_k) and is dragged by the inner race.
//! In overrun the drag holds it at its disengaged stop α_stop, defined by the baseline
//! sprag's clearance c_0 (the free play, calibrated): `H_base(θ(α_stop)) = G − c_0`; a long
//! type then has the clearance `G − H_k(θ_k(α_stop)) ≈ c_0 − Δ`. After the first speed
//! synchronisation the drag advances the tilt with the relative race rotation ψ = θ_i − θ_o,
//! `dα = dψ / K_ref(α)` with `K_ref = dθ_rel/dθ` of the reference (Δ = 0) sprag
//! ([`SpragGeometry::race_rotation_per_attitude`]). Long sprags meet the inner race first
//! (by ≈ K_g Δ / t of relative rotation, PHYSICS §2) and carry the first torque while
//! rolling; the shorter ones join when the long ones' local approach has grown by their
//! extra clearance. After contact the tilt is driven by the rolling of the sprags in contact
//! (same kinematic relation). A sprag that reaches its limit attitude θ_lim,k cannot rise
//! further (PCE / overload deflection): its height is clamped at H_k(θ_lim) and it slips
//! (torque `N R_i tan V_lim`, dissipated). If every sprag in contact is at its limit the
//! cage cannot advance (the drag clip slips): α freezes and the races slip at the saturated
//! torque until the relative speed reverses (a *saturation* episode). When Δω reverses,
//! held sprags unroll from where they are (their tilt offset is kept) and the cage follows
//! ψ back, down to its stop.
//!
//! **Per-sprag contact, quasi-static.** For every sprag, the interference
//! `δ_k = H_k(θ_k) − G − g_c(ω_i, ω_o) − c_g S`, with the installed gap G, the centrifugal
//! gap growth g_c and the global ring growth `c_g S` shared by all (S = Σ N), and the local
//! law `N_k = F(δ_k)` of the compliance chain. The coupled set is solved in every right-hand
//! side evaluation by a scalar monotone Newton on S (φ(S) = S − Σ F(d_k − c_g S) is concave
//! and increasing; from S = 0 the iterates rise monotonically; bisection guards), to a
//! relative tolerance `load_tolerance_factor × rtol` (1e-12 by default), 1–2 iterations per
//! solve on average (measured: 1418 iterations in 1246 solves for the baseline run).
//! The elastic torque follows from virtual work on the reduced coordinate,
//! `T_el = Σ N_k ∂H_k/∂ψ` (= Σ N_k R_i tan V_k for the reference type; for other types it
//! carries the factor K_k/K_ref, |K_k/K_ref − 1| < 2e-3, which keeps the energy balance exact).
//! **Damping** is Hunt–Crossley on the local approach, `N_k = N_el,k (1 + 1.5 χ δ̇_k)`, with
//! `δ̇_k = ∂δ_k/∂ψ · ψ̇` from the linearised load solve (`∂S/∂ψ = Σ k_j ∂H_j/∂ψ / (1 + c_g Σ k_j)`);
//! the damping force enters the torque as a Rayleigh generalised force `N_d,k ∂δ_k/∂ψ`, so
//! its power is `Σ N_d,k δ̇_k ≥ 0`. The damping force is limited to `−N_el` (a contact never
//! pulls); it keeps the sign of δ̇, so dissipation stays ≥ 0. No force jump at contact
//! (N_el(0) = 0). **Friction:** the inner contact grips while the needed traction ratio
//! tan V_k ≤ μ_s; above it the sprag slides with μ_k (torque μ_k N R_i, attitude held) — an
//! event that never fires with these geometries (tan V ≤ tan V_lim = 0.063 < 0.10) but is
//! implemented and counted. In overrun the sprags do not touch (cage stop) unless a type's
//! stop clearance is ≤ 0; such a contact drags with `−μ_k N R_i`.
//!
//! Why quasi-static (measured, `examples/engine_measurements.rs`, default parameters): sprag
//! mass 6.5e-4 kg, tilt inertia 2.5e-9 kg·m²; the radial contact mode of a sprag between its
//! two contacts is 92–126 kHz from 10 N to 20 kN (local stiffness 5.4e7–1.0e8 N/m), against a
//! ring torsional mode of 34–39 Hz (torsional stiffness 130–177 N·m/rad from the statics'
//! torque–twist curve, I_red = 2.9e-3 kg·m²): a ratio of ~3000. Along the calibrated baseline
//! run the largest tilt acceleration is 3.4e4 rad/s², i.e. a tilt inertia moment of 8.4e-5
//! N·m against contact moments of order N_max e = 5.6 N·m (ratio 1.5e-5; 6E: 9.4e-6), and the
//! sprag's radial inertia force m|Ḧ| ≤ 7 mN against N_max = 17 kN. The comparison run is the
//! test `slow_torque_ramp_reproduces_the_static_curve`: an undamped wind-up to 40 N·m whose
//! take-up matches the statics' loaded equilibrium (an independent solve through the chain) to
//! better than 1 % at every step. Before contact the free cage/sprag tilt is kinematic
//! (dragged).
//!
//! # Numerics
//!
//! The reduced state is (ψ, ω_i, Δω, α) plus quadratures for the energy balance (damping and
//! slip dissipation, motor, load and drive work, centrifugal exchange; not error-controlled).
//! Δω rather than ω_o is integrated so that the error control acts on the relative speed
//! (70 rad/s) rather than on the absolute speed (1900 rad/s). The system is **not stiff**:
//! explicit Dormand–Prince 5(4) with Hairer's PI controller and 5th-order dense output
//! (`engine/dopri.rs`); measured h·ω_max = 0.25 for the median post-sync step (limit ≈ 3.3 on the real
//! axis), and the heavy contact damping of the calibration gives a decay rate
//! c_eff/I_red ≲ 500 1/s, h·λ ≲ 0.5. Every mode change happens **only** at a located event:
//! Illinois root finding on the dense output of the accepted step, the state placed at the
//! right end of the final bracket (the event function already on its new side); never inside
//! a stage. Events: release, first synchronisation, cage back at its stop, Δω reversal (only
//! while a sprag is held or the cage frozen — otherwise the zero crossings of a locked Δω
//! would be noise), per sprag type: contact onset/loss, limit reached, friction slide;
//! lock-up window enter/leave (a brief excursion out of and back into the window within one
//! step is found on the dense output too). `Dopri5::step` returns why it stopped
//! (internal step, event, stop time, failure), diffsol style. Runs are deterministic (no
//! parallelism inside a run, no hash-map iteration, pure right-hand side with a bitwise
//! memo of the last evaluation): reruns are bit-identical (tested).
//!
//! Per-run statistics ([`SolverStats`]): accepted/rejected steps, right-hand-side and model
//! evaluations, load solves and their iterations, events by kind, step range. Typical
//! baseline run: 217 steps, 5 rejected, 1340 RHS evaluations, ≈ 2 ms (criterion median,
//! `benches/engagement.rs`; 6E ≈ 3–4 ms on the shared 2-core machine).
//!
//! Sprags of one type share every input (tilt, gap, ring growth): in this model a sprag's
//! history depends on its slot only through its type, so the engine computes each type once
//! and reports per slot. Per-slot effects (gravity during engagement, ring bending between
//! point loads, tolerances) would break this symmetry; the lift-off ramp has the gravity phase
//! per slot.
//!
//! # Metrics (all after the first synchronisation t_s)
//!
//! - response time `t_r = t(max Δω) − t_s`, the maximum of Δω = ω_i − ω_o located on the
//!   dense output (root of d(Δω)/dt);
//! - engagement time `t_e = t_in − t_s`, t_in the time Δω entered the lock-up window
//!   |Δω| < `lockup_tolerance_rad_s` for the last time before staying inside for
//!   `lockup_hold_s` (only after the first sprag contact);
//! - peak outer-ring acceleration: max |ω̇_o| from the right-hand side at every accepted step
//!   end, at both sides of every event, and at interior extrema suggested by the dense output
//!   (parabola through start, middle and end rates, right-hand side at its vertex);
//! - maximum speed difference Δω_max; peak clutch torque; saturation episodes and time;
//! - per sprag ([`SpragResult`]): stop clearance, peak normal force (with damping), Hertz p0 at
//!   it, minimum margin to the limit `1 − (H − G)/(H_lim − G)`, time of first load (the
//!   staged engagement), slip-at-limit and friction-slide episodes and durations.
//!
//! A run that does not lock up within the simulated time is `failed` with the reason (e.g.
//! "torque saturated: the sprags in contact slipped at their limit attitude and never
//! locked"); invalid input is an [`EngineError`] listing every problem, never a panic.
//!
//! # API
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
//! println!("{:?} {:?}", r.metrics.engagement_time_s, r.metrics.peak_outer_accel_rad_s2);
//! ```
//!
//! [`SpragCompliance`] is the small interface to the compliance chain; [`ChainCompliance`]
//! adapts [`crate::compliance::ComplianceChain`] (production), [`ProvisionalCompliance`] is a
//! closed-form test double. [`liftoff_ramp`] runs the overrun lift-off scenario through
//! [`crate::liftoff`]. [`ENGINE_VERSION`] goes into cache keys.

mod chain;
mod compliance;
mod dopri;
mod liftoff_ramp;
mod params;
mod result;
mod run;
mod system;
pub mod v3;

pub use chain::ChainCompliance;
pub use compliance::{ProvisionalCompliance, SpragCompliance};
pub use liftoff_ramp::{LiftoffRamp, LiftoffRampResult, SlotLiftoff, liftoff_ramp};
pub use params::{EngineError, EngineParams, Scenario, SolverSettings};
pub use result::{
    EnergyBalance, EventCounts, Metrics, RunResult, SolverStats, SpragResult, SpragState, Trace,
    TracePoint,
};
pub use run::simulate;

use crate::geometry::{ClutchGeometry, SpragGeometry};
use params::Problems;

/// Version of the engine's results; part of every cache key. Bump whenever results change.
pub const ENGINE_VERSION: &str = "engine-2";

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

/// The clutch as the engine sees it: compliance, the reference (Δ = 0) sprag that defines
/// the cage kinematics and the free play, and the installed gap.
#[derive(Clone, Copy)]
pub struct ClutchModel<'a> {
    /// The compliance chain.
    pub compliance: &'a dyn SpragCompliance,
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
    /// The engine's view of an installed clutch (the other engineer's statics: lift budget
    /// and installed gap G = H_base(θ_lim) − B) with the given compliance adapter.
    pub fn from_installed(
        installed: &'a crate::statics::InstalledClutch,
        compliance: &'a dyn SpragCompliance,
    ) -> Self {
        Self {
            compliance,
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
/// `N_d = T_d / (n R_i tan V_lim)`, `B = δ_loc(N_d) + c_g n N_d`.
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
    compliance.local_approach_m(nd) + compliance.global_compliance_m_per_n() * n * nd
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

/// The study's design torque T_d = n R_i F_t with F_t = 374.43 N (Table 3) (N·m).
pub fn study_design_torque_n_m(clutch: &ClutchGeometry, sprag_count: usize) -> f64 {
    sprag_count as f64 * clutch.inner_race_radius_m * 374.43
}
