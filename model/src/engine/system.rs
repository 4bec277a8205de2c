//! The reduced engagement system of engine v4: state, per-sprag contact modes, the coupled
//! quasi-static load solve, torques and event functions (see the module docs of [`super`]).
//!
//! One file on purpose: state layout, modes, load solve, torques and event functions are one
//! coupled system whose evaluation order the integrator depends on bit for bit.

use nalgebra::{DMatrix, DVector};

use super::compliance::SpragCompliance;
use super::dopri::{Direction, OdeSystem};
use super::params::{EngineParams, Scenario};
use crate::geometry::SpragGeometry;
use crate::liftoff::SpragLiftoff;

/// State vector layout.
pub(crate) const PSI: usize = 0; // relative race rotation θ_i − θ_o (rad)
pub(crate) const WI: usize = 1; // inner ring speed (rad/s)
pub(crate) const DW: usize = 2; // relative speed Δω = ω_i − ω_o (rad/s)
pub(crate) const PHI: usize = 3; // cage angle (rad): the sprags' gravity phase
pub(crate) const E_DAMP: usize = 4; // damping dissipation (J)
pub(crate) const E_SLIP: usize = 5; // slip dissipation (at the limit and rubbing) (J)
pub(crate) const W_MOTOR: usize = 6; // motor work (J)
pub(crate) const W_LOAD: usize = 7; // work against the load torque (J)
pub(crate) const W_DRIVE: usize = 8; // work of the speed drives (J)
pub(crate) const W_CF: usize = 9; // elastic energy change from centrifugal gap growth (J)
pub(crate) const E_CAGE: usize = 10; // cage drag and cage pick-up losses (J)
pub(crate) const N_STATE: usize = 11;
/// Error-controlled components (the rest are quadratures).
pub(crate) const N_CONTROLLED: usize = 4;

/// Outer ring speed from the state.
pub(crate) fn w_outer(y: &[f64]) -> f64 {
    y[WI] - y[DW]
}

/// Ring-level event indices (fixed layout; per-sprag events follow).
pub(crate) const EV_RAMP_END: usize = 0;
pub(crate) const EV_RELEASE: usize = 1;
pub(crate) const EV_SYNC: usize = 2;
pub(crate) const EV_DW_UP: usize = 3;
pub(crate) const EV_DW_DOWN: usize = 4;
pub(crate) const EV_SPRAG_BASE: usize = 5;
pub(crate) const EV_PER_SPRAG: usize = 5;
/// Lifted sprag: the lift-off moment balance turns energising (re-bond).
pub(crate) const EV_REBOND: usize = 0;
/// Rubbing sprag: the balance turns lifting (detach).
pub(crate) const EV_DETACH: usize = 1;
/// Wedged sprag: its wind-up returns below zero (unload).
pub(crate) const EV_UNLOAD: usize = 2;
/// A wedged sprag returns to rubbing only when the races have turned back this far past its
/// touch point (rad). Between 0 and −this it carries nothing (x ≤ 0 ⇒ F = 0), exactly as a
/// rubbing sprag at Δω ≈ 0; without the band the noise of a locked Δω around zero would
/// switch every touching sprag back and forth at every crossing (a Zeno cascade of events).
pub(crate) const UNLOAD_HYSTERESIS_RAD: f64 = 1e-6;
/// A sprag that re-gripped at its limit reaches the limit again only this far past it (rad).
/// At a limit whose slip torque just exceeds what the rings need, Δω reverses, the set
/// re-grips, and its damping (which the slipping set does not have) lets Δω turn forward
/// again at once: without the band the limit and the re-grip would alternate with no time
/// between them (a Zeno cascade). 1e-6 rad changes the elastic force by a few ppm.
pub(crate) const LIMIT_HYSTERESIS_RAD: f64 = 1e-6;
/// Wedged sprag: its wind-up reaches the limit attitude.
pub(crate) const EV_LIMIT: usize = 3;
/// Lifted sprag: the cage, driven by the most wound-up loaded sprag, has taken up the
/// pocket's free play and pushes it onto the inner race.
pub(crate) const EV_PUSH: usize = 4;

/// Drive phase of the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Outer ring speed-driven along its spin-up ramp; inner ring under the motor (or held).
    Ramp,
    /// Outer ring speed-driven at its overrun speed, inner ring spinning up.
    Driven,
    /// Outer ring released, speeds not yet synchronised.
    Released,
    /// After the first synchronisation.
    Engaged,
}

/// Contact state of one sprag with the inner race.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Contact {
    /// Centrifugally lifted off the inner race (resting against the cage stop).
    Lifted,
    /// Held on the inner race by its spring, unloaded: rubs in overrun, follows the gap.
    Rubbing,
    /// Wedged between the races, rolling: its wind-up follows the relative race rotation.
    Wedged,
    /// At its limit attitude: cannot rise further; the races slip past it (PCE).
    AtLimit,
}

/// Mode of one sprag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SpragMode {
    pub contact: Contact,
    /// ψ at which the current wedged episode started from zero wind-up (rad).
    pub psi_touch: f64,
    /// Attitude at zero wind-up of the current episode (rad).
    pub theta_touch: f64,
    /// Relative race rotation per attitude at the touch attitude, K (–).
    pub k_roll: f64,
    /// Wind-up that brings the sprag to its limit attitude, `K (θ_lim − θ_touch)` (rad).
    pub u_lim: f64,
    /// Wind-up past `u_lim` at which the limit is reached again (rad): 0, or
    /// [`LIMIT_HYSTERESIS_RAD`] after a re-grip at the limit.
    pub limit_slack: f64,
    /// Interference the rings' deflection under the other loaded sprags already gave this
    /// slot when the episode started (m, ≥ 0), taken off its imposed approach: a sprag joins
    /// at zero local approach, so no load (and no elastic energy) appears in a jump.
    pub approach_offset_m: f64,
}

impl SpragMode {
    pub fn lifted() -> Self {
        Self {
            contact: Contact::Lifted,
            psi_touch: 0.0,
            theta_touch: 0.0,
            k_roll: 1.0,
            u_lim: 0.0,
            limit_slack: 0.0,
            approach_offset_m: 0.0,
        }
    }
}

/// The discrete mode of the system.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Mode {
    pub phase: Phase,
    pub sprags: Vec<SpragMode>,
    pub contact_seen: bool,
    /// Every loaded sprag at its limit while the races advance (the set popped over).
    pub saturated: bool,
    /// The inner ring is speed-driven (lift-off scenario) instead of motor-driven.
    pub inner_held: bool,
    /// The cage rolls with the wedged sprags (`ω_c = ω_o + f Δω`) instead of riding with the
    /// outer ring (`ω_c = ω_o`, held by the unloaded sprags' outer contacts).
    pub cage_rolling: bool,
}

/// Precomputed data of one sprag (slot).
#[derive(Debug, Clone)]
pub(crate) struct SpragData {
    pub slot: usize,
    pub geom: SpragGeometry,
    /// Angular position of the slot on the cage (rad).
    pub angle: f64,
    /// `angle.sin_cos()`, so a gravity phase needs one `sin_cos` of the cage angle per
    /// evaluation rather than a cosine per sprag.
    pub angle_sin_cos: (f64, f64),
    /// Lift-off moment balance on the run's speed scale.
    pub lift: SpragLiftoff,
    pub theta_lim: f64,
}

/// Per-sprag quantities of one evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Kin {
    /// Attitude (rad).
    pub theta: f64,
    /// Wind-up u = ψ − ψ_touch (rad), 0 when not wedged.
    pub u: f64,
    /// Interference H − G − growth (m).
    pub d: f64,
    /// Local approach x (m) of the load solve.
    pub x: f64,
    pub n_el: f64,
    pub k: f64,
    /// ∂d/∂ψ (m/rad).
    pub gain: f64,
    /// ∂x/∂ψ (m/rad).
    pub beta: f64,
    /// Total normal force including damping, ≥ 0 (N).
    pub n_total: f64,
    /// Spring-held normal force of a rubbing sprag (N).
    pub n_rub: f64,
    /// Torque contribution (N·m).
    pub torque: f64,
    /// Lift-off moment balance of this sprag at its own gravity phase: > 0 energising, < 0
    /// lifting (N·m); computed for unloaded (lifted or rubbing) sprags only, 0 for loaded
    /// ones. It alone decides the sprag's return and lift-off (nothing is averaged).
    pub moment: f64,
    pub tan_v: f64,
}

/// Scalar results of one evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Eval {
    pub torque: f64,
    pub psi_dot: f64,
    pub dw_i: f64,
    pub dw_o: f64,
    pub p_damp: f64,
    pub p_slip: f64,
    pub p_drive: f64,
    pub p_cf: f64,
    /// Cage speed (rad/s).
    pub w_cage: f64,
    /// Power of the cage's oil drag (W, ≥ 0).
    pub p_cage: f64,
}

/// Key of the touch-attitude memo: the sprag's Δ, its centre distance and the gap growth, as
/// bits.
type TouchKey = (u64, u64, u64);

/// Factor of the rate system `J β = g`, `J = I + C diag(k)`, of the last load solve (in
/// loaded order).
enum RateSolver {
    /// From the force-form Newton. The carrying sprags A have `k = 1/c > 0`, so
    /// `J_AA = (C_AA + diag(c)) diag(1/c)` and `β_A = diag(c) z` with
    /// `z = (C_AA + diag(c))⁻¹ g_A`, by the Cholesky factor of that symmetric positive definite
    /// matrix that the Newton step used. The open sprags I have `k = 0`, so their rows read
    /// `β_I + C_IA z = g_I`.
    Symmetric {
        chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
        comp: DVector<f64>,
        /// Positions (in loaded order) of the carrying sprags.
        active: Vec<usize>,
        /// Positions of the open ones.
        open: Vec<usize>,
        /// `C_IA`, open rows by carrying columns.
        coupling_open: DMatrix<f64>,
    },
    /// From the complementarity form: LU of `J`.
    General(nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
}

impl RateSolver {
    /// `J⁻¹ g` (in loaded order), or None if the factor is singular.
    fn solve(&self, g: &DVector<f64>) -> Option<DVector<f64>> {
        match self {
            Self::Symmetric {
                chol,
                comp,
                active,
                open,
                coupling_open,
            } => {
                let z = chol.solve(&DVector::from_fn(active.len(), |a, _| g[active[a]]));
                let mut beta = g.clone();
                for (a, &pa) in active.iter().enumerate() {
                    beta[pa] = z[a] * comp[a];
                }
                for (i, &pi) in open.iter().enumerate() {
                    beta[pi] -= coupling_open.row(i).dot(&z.transpose());
                }
                Some(beta)
            }
            Self::General(lu) => lu.solve(g),
        }
    }
}

/// The clutch system.
pub(crate) struct Engine<'a> {
    pub sprags: Vec<SpragData>,
    pub compliance: &'a dyn SpragCompliance,
    pub gap: f64,
    pub r_i: f64,
    /// Coupled compliance between loaded sprags, `C = B + c_g 1 1ᵀ` (m/N), n × n.
    pub coupling: DMatrix<f64>,
    /// `1.5 α` of the Hunt–Crossley law (s/m).
    pub hc_factor: f64,
    /// Share f of the relative speed at which the cage turns ahead of the outer ring while
    /// it rolls with wedged sprags, `(r_o/R_o)/(r_i/R_i + r_o/R_o)` (rolling at both races).
    pub roll_share: f64,
    pub p: EngineParams,
    pub sc: Scenario,
    pub load_rtol: f64,
    pub mode: Mode,
    pub kin: Vec<Kin>,
    pub last: Eval,
    /// Bitwise memo of the last evaluation's (t, controlled state).
    memo: Option<(f64, [f64; N_CONTROLLED])>,
    /// Touch attitudes by (Δ, centre distance, growth) bits (see [`Self::touch_attitude`]).
    touch_memo: std::cell::RefCell<Vec<(TouchKey, f64)>>,
    pub load_solves: u64,
    pub load_iters: u64,
    pub real_evals: u64,
}

impl<'a> Engine<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sprags: Vec<SpragData>,
        compliance: &'a dyn SpragCompliance,
        gap: f64,
        r_i: f64,
        hc_factor: f64,
        p: EngineParams,
        sc: Scenario,
        load_rtol: f64,
    ) -> Self {
        let n = sprags.len();
        let cg = compliance.global_compliance_m_per_n();
        let coupling = DMatrix::from_fn(n, n, |a, b| {
            compliance.ring_bending_influence_m_per_n(sprags[a].angle - sprags[b].angle) + cg
        });
        let roll_share = sprags.first().map_or(0.0, |s| {
            let c = &s.geom.clutch;
            let (inner, outer) = (
                c.inner_cam_radius_m / c.inner_race_radius_m,
                c.outer_cam_radius_m / c.outer_race_radius_m,
            );
            outer / (inner + outer)
        });
        Self {
            sprags,
            compliance,
            gap,
            r_i,
            coupling,
            hc_factor,
            roll_share,
            p,
            sc,
            load_rtol,
            mode: Mode {
                phase: Phase::Ramp,
                sprags: vec![SpragMode::lifted(); n],
                contact_seen: false,
                saturated: false,
                inner_held: false,
                cage_rolling: false,
            },
            kin: vec![Kin::default(); n],
            last: Eval::default(),
            memo: None,
            touch_memo: std::cell::RefCell::new(Vec::new()),
            load_solves: 0,
            load_iters: 0,
            real_evals: 0,
        }
    }

    /// Forget the cached evaluation (call after every mode change).
    pub fn invalidate(&mut self) {
        self.memo = None;
    }

    /// Outer ring acceleration imposed by the drive in the driven phases (rad/s²).
    pub fn drive_accel(&self) -> f64 {
        match self.mode.phase {
            Phase::Ramp => self.sc.outer_ramp_rad_s2,
            _ => 0.0,
        }
    }

    /// Lift-off moment balance of sprag `k` (N·m; > 0 keeps it on the inner race) at cage
    /// speed `w_c`, cage angle φ given as `φ.sin_cos()` (the sprag's gravity phase is its slot
    /// angle plus φ: `cos(slot + φ) = cos slot cos φ − sin slot sin φ`, one `sin_cos` per
    /// evaluation for all the sprags) and cage acceleration `eps`.
    pub fn moment(&self, k: usize, w_c: f64, (sin_phi, cos_phi): (f64, f64), eps: f64) -> f64 {
        let s = &self.sprags[k];
        let (sin_a, cos_a) = s.angle_sin_cos;
        let g = cos_a * cos_phi - sin_a * sin_phi;
        s.lift.spring_moment_n_m + g * s.lift.gravity_moment_n_m + s.lift.euler_moment_n_m(eps)
            - s.lift.centrifugal_moment_n_m(w_c)
    }

    /// The cage's share of the relative speed: `ω_c = ω_o + a Δω` (0 while it rides with the
    /// outer ring).
    pub fn cage_share(&self) -> f64 {
        if self.mode.cage_rolling {
            self.roll_share
        } else {
            0.0
        }
    }

    /// Whether the cage should roll with the sprags in the current mode: some sprag is
    /// wedged (rolling between the races) after the first synchronisation.
    pub fn cage_should_roll(&self) -> bool {
        self.mode.phase == Phase::Engaged
            && self
                .mode
                .sprags
                .iter()
                .any(|m| m.contact == Contact::Wedged)
    }

    /// Kinetic energy of the rings and the cage at state `y` in the current mode (J).
    pub fn kinetic_energy(&self, y: &[f64]) -> f64 {
        let (w_i, w_o) = (y[WI], w_outer(y));
        let w_c = w_o + self.cage_share() * (w_i - w_o);
        0.5 * self.p.inner_inertia_kg_m2 * w_i * w_i
            + 0.5 * self.p.outer_inertia_kg_m2 * w_o * w_o
            + 0.5 * self.p.cage_inertia_kg_m2 * w_c * w_c
    }

    /// Ring accelerations `(ω̇_i, ω̇_o)`, the drives' power and the cage drag's power at
    /// clutch torque `torque`: Lagrange's equations of the rings with the cage's inertia
    /// through its kinematics `ω_c = a ω_i + (1 − a) ω_o`, mass matrix
    /// `[[I_i + I_c a², I_c a b], [I_c a b, I_o + I_c b²]]` (b = 1 − a), generalised forces
    /// `T_m − T_c − a T_d` and `T_c − T_L + a T_d` (T_d the cage's oil drag against the
    /// outer ring). A speed-driven ring's acceleration is imposed and its drive supplies the
    /// rest.
    fn ring_accels(&self, torque: f64, w_i: f64, w_o: f64) -> (f64, f64, f64, f64) {
        let a = self.cage_share();
        let b = 1.0 - a;
        let ic = self.p.cage_inertia_kg_m2;
        let t_drag = self.p.cage_drag_n_m_s * a * (w_i - w_o);
        let q_i = self.p.motor_torque_n_m - torque - a * t_drag;
        let q_o = torque - self.p.load_torque_n_m + a * t_drag;
        let m00 = self.p.inner_inertia_kg_m2 + ic * a * a;
        let m01 = ic * a * b;
        let m11 = self.p.outer_inertia_kg_m2 + ic * b * b;
        let outer_driven = matches!(self.mode.phase, Phase::Ramp | Phase::Driven);
        let (dw_i, dw_o, p_drive) = match (self.mode.inner_held, outer_driven) {
            (false, false) => {
                let det = m00 * m11 - m01 * m01;
                (
                    (m11 * q_i - m01 * q_o) / det,
                    (m00 * q_o - m01 * q_i) / det,
                    0.0,
                )
            }
            (false, true) => {
                let dw_o = self.drive_accel();
                let dw_i = (q_i - m01 * dw_o) / m00;
                (dw_i, dw_o, (m01 * dw_i + m11 * dw_o - q_o) * w_o)
            }
            (true, driven) => {
                let dw_o = if driven {
                    self.drive_accel()
                } else {
                    q_o / m11
                };
                let p_outer = if driven {
                    (m11 * dw_o - q_o) * w_o
                } else {
                    0.0
                };
                (0.0, dw_o, p_outer + (m01 * dw_o - q_i) * w_i)
            }
        };
        (dw_i, dw_o, p_drive, a * t_drag * (w_i - w_o))
    }

    /// Attitude at which sprag `k` just spans the gap at growth `growth` (rad). A pure memo
    /// keeps the last few solutions by their exact inputs (the sprag's geometry and the
    /// growth, bit for bit): the pocket-push events ask it for every lifted sprag at every
    /// step, and sprags of one type share it.
    pub fn touch_attitude(&self, k: usize, growth: f64) -> f64 {
        let g = &self.sprags[k].geom;
        let key = (
            g.difference_m.to_bits(),
            g.centre_distance_m.to_bits(),
            growth.to_bits(),
        );
        if let Some(&(_, th)) = self.touch_memo.borrow().iter().find(|(k2, _)| *k2 == key) {
            return th;
        }
        let th = g
            .attitude_in_gap(self.gap + growth)
            .unwrap_or_else(|_| g.limit_attitude());
        let mut memo = self.touch_memo.borrow_mut();
        if memo.len() >= 16 {
            memo.clear();
        }
        memo.push((key, th));
        th
    }

    /// Starts a wedged episode of sprag `k` from zero interference at ψ = `psi`: it meets the
    /// races at the relative speed it finds, and its contact law (material damping included)
    /// carries the impact that follows.
    ///
    /// The load state must be current (an evaluation at the event's `t`, `y`): the rings'
    /// deflection at slot `k` under the loads of the sprags already loaded, `(C N)_k`, closes
    /// the slot's gap by `−(C N)_k` where it is negative (ring bending ovalises the rings), and
    /// that interference is not the sprag's: it is offset, so the sprag starts at zero local
    /// approach. Where the deflection opens the gap the sprag starts short of contact and takes
    /// load once its wind-up closes it.
    pub fn start_wedge(&mut self, k: usize, psi: f64, w_i: f64, w_o: f64) {
        let growth = self.compliance.centrifugal_gap_growth_m(w_i, w_o);
        let th = self.touch_attitude(k, growth);
        let deflection: f64 = (0..self.sprags.len())
            .filter(|&b| b != k && self.is_loaded(b))
            .map(|b| self.coupling[(k, b)] * self.kin[b].n_el)
            .sum();
        let g = &self.sprags[k].geom;
        let kr = g.race_rotation_per_attitude(th);
        let m = &mut self.mode.sprags[k];
        m.approach_offset_m = (-deflection).max(0.0);
        m.contact = Contact::Wedged;
        m.psi_touch = psi;
        m.theta_touch = th;
        m.k_roll = kr;
        m.u_lim = kr * (self.sprags[k].theta_lim - th).max(0.0);
        m.limit_slack = 0.0;
    }

    /// Pocket push margin of unloaded sprag `k` (rad of attitude): the attitude the cage
    /// forces on it (that of the most wound-up loaded sprag less the pocket's free play)
    /// minus the attitude at which it touches the inner race. ≥ 0: the pocket pushes it on.
    /// NaN when no sprag is loaded (the cage then forces nothing).
    pub fn push_margin(&self, k: usize, psi: f64, growth: f64) -> f64 {
        // The loaded sprags' attitudes follow from ψ and their episodes alone (the same
        // expression as the kinematics of an evaluation), so no load solve is needed here.
        let lead = (0..self.sprags.len())
            .filter_map(|j| {
                let m = &self.mode.sprags[j];
                match m.contact {
                    Contact::Wedged => Some(m.theta_touch + (psi - m.psi_touch) / m.k_roll),
                    Contact::AtLimit => Some(m.theta_touch + m.u_lim / m.k_roll),
                    _ => None,
                }
            })
            .fold(f64::NEG_INFINITY, f64::max);
        if !lead.is_finite() {
            return f64::NAN;
        }
        lead - self.p.pocket_free_play_rad - self.touch_attitude(k, growth)
    }

    /// Solves `x + C F(x) = d` over the loaded sprags (semismooth Newton, warm-started from
    /// the last solution; F = 0 for x ≤ 0, so an opened contact takes no load) and returns
    /// the factor of the Jacobian for the rate solve.
    fn solve_load(&mut self, loaded: &[usize]) -> Option<RateSolver> {
        self.load_solves += 1;
        let m = loaded.len();
        if m == 0 {
            return None;
        }
        if let Some(rates) = self.solve_load_in_forces(loaded) {
            return Some(rates);
        }
        let tol = self.load_tolerance(loaded);
        let mut x = DVector::from_fn(m, |a, _| {
            let kj = &self.kin[loaded[a]];
            if kj.x > 0.0 && kj.x <= kj.d {
                kj.x
            } else {
                kj.d
            }
        });
        let mut f = DVector::from_fn(m, |a, _| self.kin[loaded[a]].n_el);
        let mut kd = DVector::zeros(m);
        let mut jac = DMatrix::zeros(m, m);
        let residual = |x: &DVector<f64>, f: &mut DVector<f64>, kd: &mut DVector<f64>| {
            for a in 0..m {
                let (fa, ka) = if x[a] > 0.0 {
                    self.compliance.local_force_and_stiffness_near(x[a], f[a])
                } else {
                    (0.0, 0.0)
                };
                f[a] = fa;
                kd[a] = ka;
            }
            load_residual(&self.coupling, &self.kin, loaded, x, f)
        };
        let mut r = residual(&x, &mut f, &mut kd);
        for _ in 0..60 {
            let rn = r.amax();
            if rn <= tol {
                break;
            }
            self.load_iters += 1;
            self.approach_jacobian(loaded, |c, b| c * kd[b], &mut jac);
            let dx = match jac.clone().lu().solve(&r) {
                Some(v) => v,
                None => break,
            };
            // Backtracking on the residual's max norm (the map is only piecewise smooth).
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let xt = &x - &dx * step;
                let mut ft = f.clone();
                let mut kt = DVector::zeros(m);
                let rt = residual(&xt, &mut ft, &mut kt);
                if rt.amax() < rn || step < 1e-6 {
                    x = xt;
                    f = ft;
                    kd = kt;
                    r = rt;
                    accepted = true;
                    break;
                }
                step *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        for (a, &k) in loaded.iter().enumerate() {
            let kj = &mut self.kin[k];
            kj.x = x[a];
            kj.n_el = f[a];
            kj.k = kd[a];
        }
        // The LU of the final Jacobian (stiffnesses at the solution).
        self.approach_jacobian(loaded, |c, b| c * kd[b], &mut jac);
        Some(RateSolver::General(jac.lu()))
    }

    /// Convergence tolerance of the load solve (m): `load_rtol` of the largest interference.
    fn load_tolerance(&self, loaded: &[usize]) -> f64 {
        let scale = loaded
            .iter()
            .map(|&k| self.kin[k].d.abs())
            .fold(0.0, f64::max)
            .max(1e-12);
        self.load_rtol * scale
    }

    /// `J = I + C diag(k)` over the loaded sprags: the Jacobian of the load solve in the
    /// approaches (and of its rate system); `scaled(c, b)` is the coupling entry `c` times the
    /// local stiffness of the b-th loaded sprag.
    fn approach_jacobian(
        &self,
        loaded: &[usize],
        scaled: impl Fn(f64, usize) -> f64,
        jac: &mut DMatrix<f64>,
    ) {
        for (a, &ka) in loaded.iter().enumerate() {
            for (b, &kb) in loaded.iter().enumerate() {
                jac[(a, b)] = scaled(self.coupling[(ka, kb)], b) + if a == b { 1.0 } else { 0.0 };
            }
        }
    }

    /// The fast path of the load solve: Newton on the forces, `δ(N) + C N = d`, from the last
    /// solution, over the sprags that carried load last time (the forward law is explicit in
    /// N); the others must stay open, `d − (C N)_i ≤ 0`, which is checked. Its Jacobian
    /// `C + diag(c)` is symmetric positive definite (ring compliance plus local compliances),
    /// so one Cholesky factor per iteration serves the Newton step and, at the solution, the
    /// rate system. Gives up (None) if none carried load, a force would leave (0, ∞), an open
    /// sprag would close, the factor fails or it does not converge in a few iterations; the
    /// caller then solves the complementarity form from scratch.
    fn solve_load_in_forces(&mut self, loaded: &[usize]) -> Option<RateSolver> {
        if loaded.iter().any(|&k| self.kin[k].n_el.is_nan()) {
            return None;
        }
        let (active, open): (Vec<usize>, Vec<usize>) =
            (0..loaded.len()).partition(|&a| self.kin[loaded[a]].n_el > 0.0);
        if active.is_empty() {
            return None;
        }
        let carrying: Vec<usize> = active.iter().map(|&a| loaded[a]).collect();
        let m = carrying.len();
        let tol = self.load_tolerance(loaded);
        let mut n = DVector::from_fn(m, |a, _| self.kin[carrying[a]].n_el);
        let mut delta = DVector::zeros(m);
        let mut comp = DVector::zeros(m);
        for _ in 0..8 {
            self.load_iters += 1;
            for a in 0..m {
                let (d, c) = self.compliance.local_approach_and_compliance(n[a]);
                delta[a] = d;
                comp[a] = c;
            }
            let r = load_residual(&self.coupling, &self.kin, &carrying, &delta, &n);
            // Only the lower triangle is read by the factor.
            let jac = DMatrix::from_fn(m, m, |a, b| {
                self.coupling[(carrying[a], carrying[b])] + if a == b { comp[a] } else { 0.0 }
            });
            let chol = jac.cholesky()?;
            if r.amax() <= tol {
                return self.accept_force_solution(loaded, active, open, n, delta, comp, chol);
            }
            n -= chol.solve(&r);
            if n.iter().any(|v| !(*v > 0.0 && v.is_finite())) {
                return None;
            }
        }
        None
    }

    /// Completes a converged force-form solve: checks that every open sprag stays open
    /// (approach `d − (C N)_i ≤ 0`, so F = 0 is its complementarity solution), then stores the
    /// forces, approaches and stiffnesses and returns the rate factor. None if one would close.
    #[allow(clippy::too_many_arguments)]
    fn accept_force_solution(
        &mut self,
        loaded: &[usize],
        active: Vec<usize>,
        open: Vec<usize>,
        n: DVector<f64>,
        delta: DVector<f64>,
        comp: DVector<f64>,
        chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    ) -> Option<RateSolver> {
        let coupling_open = DMatrix::from_fn(open.len(), active.len(), |i, a| {
            self.coupling[(loaded[open[i]], loaded[active[a]])]
        });
        let x_open = DVector::from_fn(open.len(), |i, _| {
            self.kin[loaded[open[i]]].d - coupling_open.row(i).dot(&n.transpose())
        });
        if x_open.iter().any(|&x| x > 0.0 || x.is_nan()) {
            return None;
        }
        for (a, &pa) in active.iter().enumerate() {
            let kj = &mut self.kin[loaded[pa]];
            kj.x = delta[a];
            kj.n_el = n[a];
            kj.k = 1.0 / comp[a];
        }
        for (i, &pi) in open.iter().enumerate() {
            let kj = &mut self.kin[loaded[pi]];
            kj.x = x_open[i];
            kj.n_el = 0.0;
            kj.k = 0.0;
        }
        Some(RateSolver::Symmetric {
            chol,
            comp,
            active,
            open,
            coupling_open,
        })
    }

    /// Full evaluation at `(t, y)` in the current mode; fills `self.kin` and `self.last`.
    pub fn evaluate(&mut self, t: f64, y: &[f64]) -> Eval {
        let key = (t, [y[PSI], y[WI], y[DW], y[PHI]]);
        if self.memo_matches(&key) {
            return self.last;
        }
        self.real_evals += 1;
        let (psi, w_i, w_o, phi) = (y[PSI], y[WI], w_outer(y), y[PHI]);
        let psi_dot = w_i - w_o;
        let a = self.cage_share();
        let w_cage = w_o + a * psi_dot;
        let growth = self.compliance.centrifugal_gap_growth_m(w_i, w_o);
        let loaded = self.update_kinematics(psi, growth);
        self.solve_approach_rates(&loaded);
        let (s, t_el, t_damp, t_slip) = self.loaded_torques(&loaded, psi_dot);
        // Clutch torque without the rubbing drag, for the Euler term of the balance.
        let t_main = t_el + t_damp + t_slip;
        let (ei, eo, _, _) = self.ring_accels(t_main, w_i, w_o);
        let eps_cage = eo + a * (ei - eo);
        let t_rub = self.unloaded_balance(w_cage, phi, eps_cage, psi_dot);
        let torque = t_main + t_rub;
        let (dw_i, dw_o, p_drive, p_cage) = self.ring_accels(torque, w_i, w_o);
        let g_rate = if s > 0.0 {
            self.compliance
                .centrifugal_gap_growth_rate_m_s(w_i, w_o, dw_i, dw_o)
        } else {
            0.0
        };
        let ev = Eval {
            torque,
            psi_dot,
            dw_i,
            dw_o,
            p_damp: t_damp * psi_dot,
            p_slip: (t_slip + t_rub) * psi_dot,
            p_drive,
            p_cf: -s * g_rate,
            w_cage,
            p_cage,
        };
        self.last = ev;
        self.memo = Some(key);
        ev
    }

    /// Whether `key` is bit for bit the point of the memoised last evaluation.
    fn memo_matches(&self, key: &(f64, [f64; 4])) -> bool {
        if let Some(m) = &self.memo
            && m.0.to_bits() == key.0.to_bits()
            && m.1
                .iter()
                .zip(key.1.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits())
        {
            return true;
        }
        false
    }

    /// Per-sprag kinematics at rotation `psi` and centrifugal gap growth `growth`; returns the
    /// indices of the loaded (wedged or at-limit) sprags in order.
    fn update_kinematics(&mut self, psi: f64, growth: f64) -> Vec<usize> {
        let n = self.sprags.len();
        let mut loaded = Vec::with_capacity(n);
        // Rubbing sprags of one geometry share their touch attitude and wedge angle at this
        // evaluation (same gap, same growth): solved once per geometry, reused bit for bit.
        let mut rub_solved: Vec<(usize, f64, f64)> = Vec::new();
        for k in 0..n {
            let m = self.mode.sprags[k];
            let g = &self.sprags[k].geom;
            let (prev_x, prev_n) = (self.kin[k].x, self.kin[k].n_el);
            let mut kin = Kin {
                x: prev_x,
                n_el: prev_n,
                ..Kin::default()
            };
            match m.contact {
                Contact::Wedged | Contact::AtLimit => {
                    let u = if m.contact == Contact::AtLimit {
                        m.u_lim
                    } else {
                        psi - m.psi_touch
                    };
                    let th = m.theta_touch + u / m.k_roll;
                    let state = g.contact_state(th);
                    kin.theta = th;
                    kin.u = u;
                    kin.d = state.height_m - self.gap - growth - m.approach_offset_m;
                    if u < 0.0 {
                        // Turned back past the touch point (within the unload band): the
                        // contact is open, whatever the periodic height function says.
                        kin.d = kin.d.min(0.0);
                    }
                    kin.gain = if m.contact == Contact::Wedged {
                        state.lift_rate_m_per_rad / m.k_roll
                    } else {
                        0.0
                    };
                    kin.tan_v = state.tan_inner_wedge;
                    loaded.push(k);
                }
                Contact::Rubbing => {
                    kin.n_el = 0.0;
                    kin.x = 0.0;
                    let same = rub_solved
                        .iter()
                        .find(|(j, _, _)| self.sprags[*j].geom == *g);
                    (kin.theta, kin.tan_v) = match same {
                        Some(&(_, theta, tan_v)) => (theta, tan_v),
                        None => {
                            let theta = self.touch_attitude(k, growth);
                            let tan_v = g.contact_state(theta).tan_inner_wedge;
                            rub_solved.push((k, theta, tan_v));
                            (theta, tan_v)
                        }
                    };
                }
                Contact::Lifted => {
                    kin.n_el = 0.0;
                    kin.x = 0.0;
                }
            }
            self.kin[k] = kin;
        }
        loaded
    }

    /// Solves the load of the loaded sprags and the rates of their local approaches.
    fn solve_approach_rates(&mut self, loaded: &[usize]) {
        let rates = self.solve_load(loaded);
        // Rates of the local approaches: J β = gain.
        if let Some(rates) = &rates {
            let g = DVector::from_fn(loaded.len(), |a, _| self.kin[loaded[a]].gain);
            if let Some(beta) = rates.solve(&g) {
                for (a, &k) in loaded.iter().enumerate() {
                    self.kin[k].beta = beta[a];
                }
            }
        }
    }

    /// Torques of the loaded sprags; returns `(Σ N_el, elastic, damping, slip)` torques.
    fn loaded_torques(&mut self, loaded: &[usize], psi_dot: f64) -> (f64, f64, f64, f64) {
        let mut s = 0.0;
        let (mut t_el, mut t_damp, mut t_slip) = (0.0, 0.0, 0.0);
        for &k in loaded {
            let kj = &mut self.kin[k];
            s += kj.n_el;
            let dx = kj.beta * psi_dot;
            // Material damping on the local approach (Hunt–Crossley plus the viscous film),
            // limited so the contact never pulls; it keeps the sign of ẋ, so its power
            // N_d ẋ is never negative.
            let n_d = ((self.hc_factor * kj.n_el + self.p.contact_viscous_time_s * kj.k) * dx)
                .max(-kj.n_el);
            kj.n_total = kj.n_el + n_d;
            let el = kj.n_el * kj.gain;
            let damp = n_d * kj.beta;
            let slip = if self.mode.sprags[k].contact == Contact::AtLimit {
                kj.n_el * self.r_i * kj.tan_v
            } else {
                0.0
            };
            kj.torque = el + damp + slip;
            t_el += el;
            t_damp += damp;
            t_slip += slip;
        }
        (s, t_el, t_damp, t_slip)
    }

    /// Moment balance of the unloaded sprags and the rubbing drag; returns the rubbing torque.
    fn unloaded_balance(&mut self, w_c: f64, phi: f64, eps_c: f64, psi_dot: f64) -> f64 {
        let n = self.sprags.len();
        let mut t_rub = 0.0;
        let phase = phi.sin_cos();
        for k in 0..n {
            // The balance matters only to unloaded sprags (the gate of their return).
            if !matches!(
                self.mode.sprags[k].contact,
                Contact::Lifted | Contact::Rubbing
            ) {
                continue;
            }
            let m = self.moment(k, w_c, phase, eps_c);
            self.kin[k].moment = m;
            if self.mode.sprags[k].contact == Contact::Rubbing {
                let lever = self.sprags[k].lift.contact_lever_m;
                let nr = (m / lever).max(0.0);
                self.kin[k].n_rub = nr;
                self.kin[k].n_total = nr;
                // Overrun friction opposes the relative sliding of the inner race.
                let tr = self.p.kinetic_friction * nr * self.r_i * psi_dot.signum();
                self.kin[k].torque = tr;
                t_rub += tr;
            }
        }
        t_rub
    }

    /// Stored elastic energy at the last evaluation (J): local springs + coupled rings,
    /// `Σ U_loc(x_k) + ½ Nᵀ C N`.
    pub fn elastic_energy(&self) -> f64 {
        let n = self.sprags.len();
        let mut u = 0.0;
        for a in 0..n {
            let na = self.kin[a].n_el;
            if na <= 0.0 || !self.is_loaded(a) {
                continue;
            }
            u += self.compliance.local_energy_j(self.kin[a].x);
            for b in 0..n {
                if self.is_loaded(b) {
                    u += 0.5 * na * self.coupling[(a, b)] * self.kin[b].n_el;
                }
            }
        }
        u
    }

    pub fn is_loaded(&self, k: usize) -> bool {
        matches!(
            self.mode.sprags[k].contact,
            Contact::Wedged | Contact::AtLimit
        )
    }

    /// Number of event functions.
    pub fn event_count(&self) -> usize {
        EV_SPRAG_BASE + EV_PER_SPRAG * self.sprags.len()
    }

    fn any(&self, c: Contact) -> bool {
        self.mode.sprags.iter().any(|m| m.contact == c)
    }
}

/// The load solve's residual `x + C N − d` over the loaded sprags, for local approaches `x`
/// and forces `n` (in loaded order).
fn load_residual(
    coupling: &DMatrix<f64>,
    kin: &[Kin],
    loaded: &[usize],
    x: &DVector<f64>,
    n: &DVector<f64>,
) -> DVector<f64> {
    let mut r = x.clone();
    for (a, &ka) in loaded.iter().enumerate() {
        let mut s = 0.0;
        for (b, &kb) in loaded.iter().enumerate() {
            s += coupling[(ka, kb)] * n[b];
        }
        r[a] += s - kin[ka].d;
    }
    r
}

impl OdeSystem for Engine<'_> {
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let e = self.evaluate(t, y);
        let w_o = w_outer(y);
        dy[PSI] = e.psi_dot;
        dy[WI] = e.dw_i;
        dy[DW] = e.dw_i - e.dw_o;
        dy[PHI] = e.w_cage;
        dy[E_DAMP] = e.p_damp;
        dy[E_SLIP] = e.p_slip;
        dy[W_MOTOR] = if self.mode.inner_held {
            0.0
        } else {
            self.p.motor_torque_n_m * y[WI]
        };
        dy[W_LOAD] = self.p.load_torque_n_m * w_o;
        dy[W_DRIVE] = e.p_drive;
        dy[W_CF] = e.p_cf;
        dy[E_CAGE] = e.p_cage;
    }

    fn n_events(&self) -> usize {
        self.event_count()
    }

    fn event_direction(&self, i: usize) -> Direction {
        match i {
            EV_RAMP_END | EV_RELEASE | EV_SYNC | EV_DW_UP => Direction::Up,
            EV_DW_DOWN => Direction::Down,
            _ => match (i - EV_SPRAG_BASE) % EV_PER_SPRAG {
                EV_REBOND | EV_LIMIT | EV_PUSH => Direction::Up,
                _ => Direction::Down,
            },
        }
    }

    fn event(&mut self, i: usize, t: f64, y: &[f64]) -> f64 {
        let dw = y[DW];
        let phase = self.mode.phase;
        let engaged = phase == Phase::Engaged;
        let nan = f64::NAN;
        match i {
            EV_RAMP_END => {
                if phase == Phase::Ramp {
                    w_outer(y) - self.sc.outer_speed_rad_s
                } else {
                    nan
                }
            }
            EV_RELEASE => {
                if phase == Phase::Driven && !self.mode.inner_held {
                    y[WI] - self.sc.release_ratio * w_outer(y)
                } else {
                    nan
                }
            }
            EV_SYNC => {
                if phase == Phase::Released {
                    dw
                } else {
                    nan
                }
            }
            EV_DW_UP => {
                if engaged && self.any(Contact::Rubbing) {
                    dw
                } else {
                    nan
                }
            }
            EV_DW_DOWN => {
                if engaged && self.any(Contact::AtLimit) {
                    dw
                } else {
                    nan
                }
            }
            _ => {
                let k = (i - EV_SPRAG_BASE) / EV_PER_SPRAG;
                let m = self.mode.sprags[k];
                match ((i - EV_SPRAG_BASE) % EV_PER_SPRAG, m.contact) {
                    (EV_REBOND, Contact::Lifted) | (EV_DETACH, Contact::Rubbing) => {
                        self.evaluate(t, y);
                        self.kin[k].moment
                    }
                    (EV_PUSH, Contact::Lifted) if engaged => {
                        let growth = self.compliance.centrifugal_gap_growth_m(y[WI], w_outer(y));
                        self.push_margin(k, y[PSI], growth)
                    }
                    (EV_UNLOAD, Contact::Wedged) => y[PSI] - m.psi_touch + UNLOAD_HYSTERESIS_RAD,
                    (EV_LIMIT, Contact::Wedged) => y[PSI] - m.psi_touch - m.u_lim - m.limit_slack,
                    _ => nan,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compliance::RingBending;

    /// The symmetric rate factor (carrying sprags by Cholesky, open ones back-substituted)
    /// solves the same `J β = g`, `J = I + C diag(k)`, as an LU of the whole `J`.
    #[test]
    fn the_symmetric_rate_factor_solves_the_full_rate_system() {
        let n = 9;
        let scale = 2.0e-9; // m/N, the order of a ring's bending influence
        let c_g = 3.0e-10;
        let coupling = DMatrix::from_fn(n, n, |a, b| {
            let angle = 2.0 * std::f64::consts::PI * (a as f64 - b as f64) / n as f64;
            scale * RingBending::influence_factor(angle) + c_g
        });
        let open = vec![1, 4, 5];
        let active: Vec<usize> = (0..n).filter(|a| !open.contains(a)).collect();
        // Local compliances of the carrying sprags, spread over a decade (m/N).
        let comp = DVector::from_fn(active.len(), |a, _| 1.0e-9 * (1.0 + 1.3 * a as f64));
        let mut stiffness = vec![0.0; n];
        for (a, &pa) in active.iter().enumerate() {
            stiffness[pa] = 1.0 / comp[a];
        }
        let full = DMatrix::from_fn(n, n, |a, b| {
            coupling[(a, b)] * stiffness[b] + if a == b { 1.0 } else { 0.0 }
        });
        let g = DVector::from_fn(n, |a, _| (0.7 * a as f64 + 0.3).sin() * 1.0e-4);
        let expected = full.lu().solve(&g).expect("J is regular");

        let chol = DMatrix::from_fn(active.len(), active.len(), |a, b| {
            coupling[(active[a], active[b])] + if a == b { comp[a] } else { 0.0 }
        })
        .cholesky()
        .expect("C_AA + diag(c) is positive definite");
        let coupling_open = DMatrix::from_fn(open.len(), active.len(), |i, a| {
            coupling[(open[i], active[a])]
        });
        let solver = RateSolver::Symmetric {
            chol,
            comp,
            active,
            open,
            coupling_open,
        };
        let beta = solver.solve(&g).expect("factor is regular");
        let scale = expected.amax();
        for a in 0..n {
            assert!(
                (beta[a] - expected[a]).abs() <= 1e-12 * scale,
                "β[{a}]: symmetric {:e}, LU {:e}",
                beta[a],
                expected[a]
            );
        }
    }
}
