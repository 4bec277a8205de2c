//! Load sharing of a (mixed) sprag set under unilateral contact: minimum complementary
//! energy, solved as a convex conic program with clarabel.
//!
//! **Problem.** Sprags of different heights stand in one phased cage. At the common tilt the
//! tallest touches first; sprag k starts with a clearance `c_k = H_tallest − H_k` (≈ the
//! difference of their Δ). A common relative race rotation λ raises every sprag's radial
//! interference by `λ · a_k` (`a_k = R_i tan V_k`, since `dH/dθ_rel = R_i tan V`). A loaded
//! sprag's interference is absorbed by its local approach `δ_loc,k` (its two contacts, its
//! body, and the bending of both rings under all the loads) and the common global take-up
//! `c_g Σ N`; an unloaded one keeps a gap. Minimum complementary energy:
//!
//! ```text
//! minimise   Σ_k Ψ_k(N_k) + ½ Nᵀ B N + ½ c_g (Σ_k N_k)² + Σ_k c_k N_k
//! subject to Σ_k N_k a_k = T,   N_k ≥ 0,
//! ```
//!
//! `Ψ_k(N) = k_k N^p/p + ½ l N²` with the contact approach as a power law `δ_H = k N^β`,
//! `p = 1 + β` (exact for Palmgren, β = 0.9; a two-point fit for Johnson,
//! [`model::compliance::ComplianceChain::contact_power_law`]) and `l` the strut compliance.
//! `B_kj` is the ring-bending influence between the sprags at angles `φ_k`, `φ_j`
//! ([`model::compliance::ComplianceChain::ring_bending_influence_m_per_n`], thin-ring Fourier
//! series; symmetric positive semi-definite), so ring bending is taken between the sprags
//! that actually carry load: few loaded sprags bend the rings far more than fifteen. The KKT
//! conditions are exactly the contact law: `δ_k + (B N)_k + c_g ΣN + c_k = λ a_k` for loaded
//! sprags, `≥` for unloaded ones; the multiplier λ of the torque equality is the common race
//! rotation, and `U = λ a_tallest` the common take-up (the interference of the first-touching
//! sprag). [`kkt_residual`] checks a solution against these conditions with the exact chain.
//!
//! **Conic form.** Variables `x_k = N_k/N_ref`, `t_k ≥ x_k^p` through clarabel's 3-D power
//! cone `(t_k, 1, x_k) ∈ K_pow(1/p)` (`t^α · 1^{1−α} ≥ |x|`); the quadratic part goes into P
//! (upper triangle), the clearances into q. Everything is scaled by `N_ref = T/Σ a_k` and
//! `U_ref = δ_loc(N_ref) + c_g n N_ref` so that the data are O(1).
//!
//! **Simplifications (documented).** `c_g` uses the mean outer/inner force ratio (the types'
//! ratios differ by < 1e-4); torque arms are taken at each sprag's limit attitude (exact at
//! the feasibility boundary, where the critical sprag *is* at its limit; below it V is up to
//! ~8 % smaller, so forces and margins away from the boundary are approximate); `B` uses
//! the mean force ratio too and thin-ring theory for thick rings (module docs of
//! [`model::compliance`]); a net radial force on a ring (mode 1, zero for sector-symmetric
//! sets) is taken by the shaft bearings. Centrifugal ring growth is a constant
//! shift of the take-up and is not part of this program: callers add
//! [`model::compliance::ComplianceChain::centrifugal_take_up_m`] to the lift needed.
//!
//! The solver's status is returned in [`LoadSharing::status`] (Clarabel style: a solution
//! that did not converge is still returned, flagged), separate from real errors
//! ([`LoadSharingError`]).
//!
//! **Cyclic symmetry.** A set that repeats itself `r` times around the clutch (period
//! `p = m/r`: the same sprags at the same spacing, so `B` is invariant under the shift by `p`;
//! every sector-symmetric layout, the uniform baseline with `p = 1`) has a cyclically
//! symmetric optimum, since the program is strictly convex and the average of the optimum's
//! rotations is optimal too. Its forces `N_k = n_{k mod p}` solve the same program over one
//! period: objective divided by `r`, `B̃_ab = Σ_t B_{a, b+tp}` (folded), global compliance
//! `r c_g`, torque `T/r`; its multiplier is the whole set's λ, and the scales `N_ref`, `U_ref`
//! are the whole set's. [`solve_uncached`] solves that program (exact up to the solver's
//! tolerance, about 3× fewer variables for three sectors) and fills the result from the whole
//! set; other sets are solved whole.
//!
//! **Memo.** [`solve`] is a deterministic function of its inputs, and the same solves recur:
//! the robustness and sensitivity searches of one run re-screen the same designs under inputs
//! that leave the statics unchanged (engine parameters, limits). Solutions are therefore kept
//! in a process-wide memo keyed by the exact inputs (the set, the torque's bits and the chain,
//! serialised; floats in shortest round-trip form, so equal keys mean bit-equal inputs); a hit
//! returns a bit-identical copy of what the solve would return. Errors are not kept. The memo
//! holds at most [`MEMO_CAPACITY`] solutions and is emptied when full (a few MB).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use model::compliance::ComplianceChain;
use model::geometry::SpragGeometry;
use model::statics::InstalledClutch;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{LazyLock, Mutex};

/// Most solutions the memo of [`solve`] holds before it is emptied.
pub const MEMO_CAPACITY: usize = 8192;

/// Solutions by their inputs (module docs, "Memo").
static MEMO: LazyLock<Mutex<HashMap<String, LoadSharing>>> =
    LazyLock::new(|| Mutex::new(HashMap::new()));

/// One sprag in a set to be loaded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpragInSet {
    /// Initial clearance to first touch, relative to the tallest sprag of the set (m, ≥ 0).
    pub clearance_m: f64,
    /// Torque per newton of inner normal force, `R_i tan V` (m).
    pub torque_arm_m: f64,
    /// Outer/inner normal force ratio `cos W / cos V` (–).
    pub force_ratio: f64,
    /// Angular position of the sprag around the clutch (rad), for ring bending between the
    /// loaded sprags.
    pub angle_rad: f64,
}

impl SpragInSet {
    /// A sprag of `sprag`'s type at its limit attitude with the given clearance, at angle
    /// `angle_rad` around the clutch.
    pub fn at_limit(
        clutch: &InstalledClutch,
        sprag: &SpragGeometry,
        clearance_m: f64,
        angle_rad: f64,
    ) -> Self {
        Self {
            clearance_m,
            torque_arm_m: clutch.limit_torque_arm_m(sprag),
            force_ratio: clutch.limit_force_ratio(sprag),
            angle_rad,
        }
    }
}

/// `count` sprags of one type, equally spaced around the clutch, all touching at once.
pub fn equally_spaced(
    clutch: &InstalledClutch,
    sprag: &SpragGeometry,
    count: usize,
) -> Vec<SpragInSet> {
    (0..count)
        .map(|i| SpragInSet::at_limit(clutch, sprag, 0.0, slot_angle_rad(i, count)))
        .collect()
}

/// Angle (rad) of slot `slot` of `slots` equally spaced slots.
pub fn slot_angle_rad(slot: usize, slots: usize) -> f64 {
    std::f64::consts::TAU * slot as f64 / slots as f64
}

/// The set for a list of sprags (one entry per slot, slots equally spaced in order around
/// the clutch): clearances relative to the tallest at the reference common tilt
/// ([`InstalledClutch::reference_clearance_m`]).
pub fn set_for_sprags(clutch: &InstalledClutch, sprags: &[&SpragGeometry]) -> Vec<SpragInSet> {
    let heights: Vec<f64> = sprags
        .iter()
        .map(|s| clutch.height_at_reference_tilt_m(s))
        .collect();
    let tallest = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    sprags
        .iter()
        .zip(&heights)
        .enumerate()
        .map(|(i, (s, h))| {
            SpragInSet::at_limit(
                clutch,
                s,
                (tallest - h).max(0.0),
                slot_angle_rad(i, sprags.len()),
            )
        })
        .collect()
}

/// Solver status (mirrors clarabel's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveStatus {
    /// Converged to the requested accuracy.
    Solved,
    /// Converged to reduced accuracy (usable).
    AlmostSolved,
    /// Iteration limit reached.
    MaxIterations,
    /// Time limit reached.
    MaxTime,
    /// Numerical trouble.
    NumericalError,
    /// No progress.
    InsufficientProgress,
    /// Reported (primal or dual) infeasible — cannot happen for valid inputs.
    Infeasible,
    /// Anything else.
    Other,
}

impl SolveStatus {
    /// True for `Solved` and `AlmostSolved`.
    pub fn is_usable(&self) -> bool {
        matches!(self, SolveStatus::Solved | SolveStatus::AlmostSolved)
    }

    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => SolveStatus::Solved,
            SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
            SolverStatus::MaxIterations => SolveStatus::MaxIterations,
            SolverStatus::MaxTime => SolveStatus::MaxTime,
            SolverStatus::NumericalError => SolveStatus::NumericalError,
            SolverStatus::InsufficientProgress => SolveStatus::InsufficientProgress,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => SolveStatus::Infeasible,
            _ => SolveStatus::Other,
        }
    }
}

/// Result of a load-sharing solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadSharing {
    /// Inner normal force of each sprag (N), in set order.
    pub forces_n: Vec<f64>,
    /// Common take-up U = λ a_tallest (m): interference of the first-touching sprag
    /// (centrifugal growth excluded).
    pub take_up_m: f64,
    /// Common relative race rotation λ, the multiplier of the torque equality (rad).
    pub race_rotation_rad: f64,
    /// Global (Lamé) take-up `c_g Σ N` (m).
    pub global_take_up_m: f64,
    /// Local approach δ_loc of each sprag (m): contacts, body and ring bending under all the
    /// loads.
    pub local_approach_m: Vec<f64>,
    /// Lift needed by each sprag, global + local for loaded sprags, 0 for unloaded (m).
    pub lift_needed_m: Vec<f64>,
    /// Which sprags carry load.
    pub loaded: Vec<bool>,
    /// Solver status.
    pub status: SolveStatus,
    /// Interior-point iterations (0 for the trivial zero-torque solve).
    pub iterations: u32,
}

impl LoadSharing {
    /// Total torque carried, Σ N_k a_k (N·m).
    pub fn torque_n_m(&self, set: &[SpragInSet]) -> f64 {
        self.forces_n
            .iter()
            .zip(set)
            .map(|(n, s)| n * s.torque_arm_m)
            .sum()
    }

    /// Index of the most loaded sprag.
    pub fn most_loaded(&self) -> Option<usize> {
        self.forces_n
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
    }
}

/// Real errors of the load-sharing solve (bad input, solver setup failure).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadSharingError {
    /// The set has no sprags.
    #[error("the sprag set is empty")]
    EmptySet,
    /// An input is not usable.
    #[error("{name} must be {need}, got {value}")]
    BadInput {
        /// Which input.
        name: String,
        /// What it must be.
        need: &'static str,
        /// Its value.
        value: f64,
    },
    /// clarabel refused the problem data.
    #[error("solver setup failed: {0}")]
    Setup(String),
}

fn check_inputs(set: &[SpragInSet], torque_n_m: f64) -> Result<(), LoadSharingError> {
    if set.is_empty() {
        return Err(LoadSharingError::EmptySet);
    }
    if !(torque_n_m.is_finite() && torque_n_m >= 0.0) {
        return Err(LoadSharingError::BadInput {
            name: "torque".into(),
            need: "finite and not negative",
            value: torque_n_m,
        });
    }
    for (k, s) in set.iter().enumerate() {
        if !(s.clearance_m.is_finite() && s.clearance_m >= 0.0) {
            return Err(LoadSharingError::BadInput {
                name: format!("set[{k}].clearance_m"),
                need: "finite and not negative",
                value: s.clearance_m,
            });
        }
        if !(s.torque_arm_m.is_finite() && s.torque_arm_m > 0.0) {
            return Err(LoadSharingError::BadInput {
                name: format!("set[{k}].torque_arm_m"),
                need: "positive and finite",
                value: s.torque_arm_m,
            });
        }
        if !(s.force_ratio.is_finite() && s.force_ratio > 0.0) {
            return Err(LoadSharingError::BadInput {
                name: format!("set[{k}].force_ratio"),
                need: "positive and finite",
                value: s.force_ratio,
            });
        }
        if !s.angle_rad.is_finite() {
            return Err(LoadSharingError::BadInput {
                name: format!("set[{k}].angle_rad"),
                need: "finite",
                value: s.angle_rad,
            });
        }
    }
    Ok(())
}

fn mean_ratio(set: &[SpragInSet]) -> f64 {
    set.iter().map(|s| s.force_ratio).sum::<f64>() / set.len() as f64
}

/// Ring-bending influence matrix `B` (m/N), row-major `m × m`. The influence depends only
/// on the angle between two sprags, so it is evaluated once per distinct angle (a set of
/// equally spaced slots has only `m` of them).
fn bending_matrix(set: &[SpragInSet], chain: &ComplianceChain) -> Vec<f64> {
    let m = set.len();
    let ratio = mean_ratio(set);
    let mut seen: Vec<(f64, f64)> = Vec::new();
    let mut b = vec![0.0; m * m];
    for i in 0..m {
        for j in i..m {
            let d = (set[i].angle_rad - set[j].angle_rad).rem_euclid(std::f64::consts::TAU);
            let d = d.min(std::f64::consts::TAU - d);
            let v = match seen.iter().find(|(a, _)| (a - d).abs() < 1e-12) {
                Some(&(_, v)) => v,
                None => {
                    let v = chain.ring_bending_influence_m_per_n(d, ratio);
                    seen.push((d, v));
                    v
                }
            };
            b[i * m + j] = v;
            b[j * m + i] = v;
        }
    }
    b
}

/// Builds the result fields that follow from the forces (`bend`: the set's
/// [`bending_matrix`]).
fn finish(
    set: &[SpragInSet],
    chain: &ComplianceChain,
    bend: &[f64],
    forces: Vec<f64>,
    lambda: f64,
    status: SolveStatus,
    iterations: u32,
) -> LoadSharing {
    let cg = chain.global_compliance_m_per_n(mean_ratio(set));
    let total: f64 = forces.iter().sum();
    let global = cg * total;
    let max = forces.iter().copied().fold(0.0, f64::max);
    let threshold = 1e-7 * max;
    let m = set.len();
    let local: Vec<f64> = forces
        .iter()
        .zip(set)
        .enumerate()
        .map(|(k, (n, s))| {
            let ring: f64 = (0..m).map(|j| bend[k * m + j] * forces[j]).sum();
            chain.contact_body_approach_m(*n, s.force_ratio) + ring
        })
        .collect();
    let loaded: Vec<bool> = forces.iter().map(|n| max > 0.0 && *n > threshold).collect();
    let need = local
        .iter()
        .zip(&loaded)
        .map(|(l, on)| if *on { global + l } else { 0.0 })
        .collect();
    let tallest = set
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.clearance_m.total_cmp(&b.1.clearance_m))
        .map(|(i, _)| i)
        .unwrap_or(0);
    LoadSharing {
        forces_n: forces,
        take_up_m: lambda * set[tallest].torque_arm_m,
        race_rotation_rad: lambda,
        global_take_up_m: global,
        local_approach_m: local,
        lift_needed_m: need,
        loaded,
        status,
        iterations,
    }
}

/// Solves the load sharing of `set` carrying `torque_n_m` with clarabel (module docs), or
/// returns the memo's bit-identical copy of an earlier solve of the same inputs.
pub fn solve(
    set: &[SpragInSet],
    torque_n_m: f64,
    chain: &ComplianceChain,
) -> Result<LoadSharing, LoadSharingError> {
    check_inputs(set, torque_n_m)?;
    // A key that cannot be built (never for validated inputs) only skips the memo.
    let key = serde_json::to_string(&(set, torque_n_m.to_bits(), chain)).ok();
    let memo = || MEMO.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(hit) = key.as_ref().and_then(|k| memo().get(k).cloned()) {
        return Ok(hit);
    }
    let solved = solve_uncached(set, torque_n_m, chain)?;
    if let Some(k) = key {
        let mut m = memo();
        if m.len() >= MEMO_CAPACITY {
            m.clear();
        }
        m.insert(k, solved.clone());
    }
    Ok(solved)
}

/// The clarabel solve behind [`solve`], without the memo.
///
/// A set that repeats itself around the clutch (module docs, "Cyclic symmetry") is solved
/// on one period and the forces are repeated; any other set is solved whole.
pub fn solve_uncached(
    set: &[SpragInSet],
    torque_n_m: f64,
    chain: &ComplianceChain,
) -> Result<LoadSharing, LoadSharingError> {
    check_inputs(set, torque_n_m)?;
    let m = set.len();
    let bend = bending_matrix(set, chain);
    if torque_n_m == 0.0 {
        return Ok(finish(
            set,
            chain,
            &bend,
            vec![0.0; m],
            0.0,
            SolveStatus::Solved,
            0,
        ));
    }
    let period = symmetry_period(set, &bend);
    let repeats = m / period;
    // One period: its own sprags, the folded bending matrix, the global take-up of all
    // `repeats` periods and its share of the torque.
    let folded: Vec<f64> = (0..period * period)
        .map(|ab| {
            let (a, b) = (ab / period, ab % period);
            (0..repeats).map(|t| bend[a * m + b + t * period]).sum()
        })
        .collect();
    let program = ConicProgram {
        set: &set[..period],
        bend: &folded,
        force_ratio: mean_ratio(set),
        global_factor: repeats as f64,
        total_count: m,
        torque_n_m: torque_n_m / repeats as f64,
    };
    let (forces, lambda, status, iterations) = program.solve(chain)?;
    let forces: Vec<f64> = (0..m).map(|k| forces[k % period]).collect();
    Ok(finish(
        set, chain, &bend, forces, lambda, status, iterations,
    ))
}

/// The shortest period `p` (a divisor of the set's size) under which the set repeats
/// itself: `set[k + p]` equals `set[k]` in clearance, torque arm and force ratio, bit for
/// bit, and the bending matrix is invariant under the shift, `B[k+p][j+p] = B[k][j]` (the
/// sprags are spaced alike, module docs "Cyclic symmetry"). The set's size if none shorter.
fn symmetry_period(set: &[SpragInSet], bend: &[f64]) -> usize {
    let m = set.len();
    let same = |a: &SpragInSet, b: &SpragInSet| {
        a.clearance_m.to_bits() == b.clearance_m.to_bits()
            && a.torque_arm_m.to_bits() == b.torque_arm_m.to_bits()
            && a.force_ratio.to_bits() == b.force_ratio.to_bits()
    };
    (1..m)
        .filter(|&p| m.is_multiple_of(p))
        .find(|&p| {
            (0..m).all(|k| same(&set[k], &set[(k + p) % m]))
                && (0..m).all(|k| {
                    (0..m).all(|j| {
                        bend[k * m + j].to_bits() == bend[((k + p) % m) * m + (j + p) % m].to_bits()
                    })
                })
        })
        .unwrap_or(m)
}

/// The conic program of the module docs over `set` (a whole set, or one period of a
/// cyclically symmetric one with its folded bending matrix).
struct ConicProgram<'a> {
    /// The sprags solved for.
    set: &'a [SpragInSet],
    /// Their bending matrix, row-major `set.len()²` (folded over the periods).
    bend: &'a [f64],
    /// The whole set's mean outer/inner force ratio (for `c_g` and the scales).
    force_ratio: f64,
    /// Multiplier of the global compliance: the number of periods (1 for a whole set).
    global_factor: f64,
    /// Sprags in the whole set (for the take-up scale).
    total_count: usize,
    /// Torque the sprags solved for carry (N·m).
    torque_n_m: f64,
}

impl ConicProgram<'_> {
    /// Forces (N, in `set` order), the race rotation λ (rad), the status and the
    /// iterations.
    fn solve(
        &self,
        chain: &ComplianceChain,
    ) -> Result<(Vec<f64>, f64, SolveStatus, u32), LoadSharingError> {
        let (set, bend, torque_n_m) = (self.set, self.bend, self.torque_n_m);
        let m = set.len();
        let ratio = self.force_ratio;
        let cg = chain.global_compliance_m_per_n(ratio);
        let arm_sum: f64 = set.iter().map(|s| s.torque_arm_m).sum();
        let n_ref = torque_n_m / arm_sum;
        let u_ref = chain.local_approach_m(n_ref, ratio) + cg * self.total_count as f64 * n_ref;
        if !(u_ref > 0.0 && u_ref.is_finite()) {
            return Err(LoadSharingError::Setup(format!(
                "reference take-up {u_ref} m is not positive"
            )));
        }

        // Variables: x_0..x_{m-1} (scaled forces), t_0..t_{m-1} (epigraphs of x^p).
        let nvar = 2 * m;
        let g = self.global_factor * cg * n_ref / u_ref;
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        let mut q = vec![0.0; nvar];
        let mut alphas = Vec::with_capacity(m);
        for (k, s) in set.iter().enumerate() {
            let law = chain.contact_power_law(s.force_ratio, n_ref);
            let p = 1.0 + law.exponent;
            alphas.push(1.0 / p);
            q[k] = s.clearance_m / u_ref;
            q[m + k] = law.coefficient * n_ref.powf(p - 1.0) / (p * u_ref);
            let body = chain.body_compliance_m_per_n() * n_ref / u_ref;
            for j in k..m {
                pi.push(k);
                pj.push(j);
                let ring = bend[k * m + j] * n_ref / u_ref;
                pv.push(if j == k { g + ring + body } else { g + ring });
            }
        }
        let pmat = CscMatrix::new_from_triplets(nvar, nvar, pi, pj, pv);

        // Rows: 1 equality, m non-negativity, 3m power-cone rows.
        let nrow = 1 + m + 3 * m;
        let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = vec![0.0; nrow];
        for (k, s) in set.iter().enumerate() {
            ai.push(0);
            aj.push(k);
            av.push(s.torque_arm_m / arm_sum);
        }
        b[0] = 1.0;
        for k in 0..m {
            ai.push(1 + k);
            aj.push(k);
            av.push(-1.0);
        }
        let mut cones = vec![
            SupportedConeT::ZeroConeT(1),
            SupportedConeT::NonnegativeConeT(m),
        ];
        for (k, alpha) in alphas.iter().enumerate() {
            let r = 1 + m + 3 * k;
            ai.push(r);
            aj.push(m + k);
            av.push(-1.0);
            b[r + 1] = 1.0;
            ai.push(r + 2);
            aj.push(k);
            av.push(-1.0);
            cones.push(SupportedConeT::PowerConeT(*alpha));
        }
        let amat = CscMatrix::new_from_triplets(nrow, nvar, ai, aj, av);

        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(200)
            // Force accuracy goes as the square root of the objective gap: tight gaps.
            .tol_gap_abs(1e-14)
            .tol_gap_rel(1e-14)
            .tol_feas(1e-12)
            .tol_ktratio(1e-10)
            .build()
            .map_err(|e| LoadSharingError::Setup(e.to_string()))?;
        let mut solver = DefaultSolver::new(&pmat, &q, &amat, &b, &cones, settings)
            .map_err(|e| LoadSharingError::Setup(e.to_string()))?;
        solver.solve();
        let sol = &solver.solution;
        let status = SolveStatus::from_clarabel(sol.status);
        let x: Vec<f64> = sol.x[..m].iter().map(|x| x.max(0.0)).collect();
        let forces: Vec<f64> = x.iter().map(|x| x * n_ref).collect();
        // The torque multiplier from the primal: a loaded sprag's gradient is λ_s a_k/Σa
        // (scaled), an unloaded one carries x_k = 0, and Σ x_k a_k/Σa = 1, so
        // λ_s = Σ_k x_k ∂f/∂x_k with ∂f/∂x_k = (P x)_k + q_k + p q_{m+k} x_k^{p−1}. The forces
        // are far more accurate than the dual z_0 (clarabel's KKT `P x + q + Aᵀz = 0` gives
        // λ_s = −z_0 to about 1e-7, the forces to about 1e-10).
        let mut px = vec![0.0; m];
        for (col, w) in pmat.colptr.windows(2).enumerate().take(m) {
            for idx in w[0]..w[1] {
                let (row, v) = (pmat.rowval[idx], pmat.nzval[idx]);
                if row < m {
                    px[row] += v * x[col];
                    if row != col {
                        px[col] += v * x[row];
                    }
                }
            }
        }
        let lambda_scaled: f64 = (0..m)
            .map(|k| {
                let p = 1.0 / alphas[k];
                let power = if x[k] > 0.0 {
                    p * q[m + k] * x[k].powf(p - 1.0)
                } else {
                    0.0
                };
                x[k] * (px[k] + q[k] + power)
            })
            .sum();
        let lambda = lambda_scaled * u_ref * n_ref / torque_n_m;
        Ok((forces, lambda, status, sol.iterations))
    }
}

/// Largest violation of the optimality conditions of a load sharing, evaluated with the
/// *exact* chain (not the power-law form the program uses), each relative to the take-up
/// scale `λ · max a_k`, and the torque balance relative to `torque_n_m`:
///
/// - torque: `|Σ N_k a_k − T| / T`;
/// - loaded sprags: `|δ_k(N_k) + (B N)_k + c_g ΣN + c_k − λ a_k|` (the contact law);
/// - unloaded sprags: `max(0, λ a_k − (B N)_k − c_g ΣN − c_k)` (no penetration).
///
/// A convex program's KKT conditions are sufficient, so a small residual certifies the
/// solution independently of how it was found.
pub fn kkt_residual(
    set: &[SpragInSet],
    torque_n_m: f64,
    chain: &ComplianceChain,
    result: &LoadSharing,
) -> f64 {
    let m = set.len();
    let cg = chain.global_compliance_m_per_n(mean_ratio(set));
    let bend = bending_matrix(set, chain);
    let n = &result.forces_n;
    let total: f64 = n.iter().sum();
    let lambda = result.race_rotation_rad;
    let scale = lambda * set.iter().map(|s| s.torque_arm_m).fold(0.0, f64::max);
    let mut worst = if torque_n_m > 0.0 {
        (result.torque_n_m(set) / torque_n_m - 1.0).abs()
    } else {
        0.0
    };
    for (k, s) in set.iter().enumerate() {
        let ring: f64 = (0..m).map(|j| bend[k * m + j] * n[j]).sum();
        let reach = lambda * s.torque_arm_m - ring - cg * total - s.clearance_m;
        let v = if result.loaded[k] {
            (chain.contact_body_approach_m(n[k], s.force_ratio) - reach).abs()
        } else {
            reach.max(0.0)
        };
        worst = worst.max(v / scale);
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::compliance::RingBending;
    use model::params::{ApproachModel, ModelParams};

    fn clutch(model: ApproachModel) -> InstalledClutch {
        let mut p = ModelParams::default();
        p.contact.approach_model = model;
        InstalledClutch::from_study(&p).unwrap()
    }

    fn mixed_set(
        c: &InstalledClutch,
        long: &SpragGeometry,
        long_slots: &[usize],
    ) -> Vec<SpragInSet> {
        let base = c.baseline().clone();
        let sprags: Vec<&SpragGeometry> = (0..c.sprag_count())
            .map(|i| if long_slots.contains(&i) { long } else { &base })
            .collect();
        set_for_sprags(c, &sprags)
    }

    /// Largest KKT residual (exact chain) a solve may show: Palmgren's law is the program's
    /// own, so solver accuracy; Johnson's is a two-point power-law fit, so the fit's error.
    fn kkt_tolerance(model: ApproachModel) -> f64 {
        if model == ApproachModel::Palmgren {
            1e-5
        } else {
            2e-2
        }
    }

    /// The program over the whole set, without the cyclic reduction.
    fn solve_whole(set: &[SpragInSet], t: f64, c: &InstalledClutch) -> (Vec<f64>, f64) {
        let bend = bending_matrix(set, c.chain());
        let program = ConicProgram {
            set,
            bend: &bend,
            force_ratio: mean_ratio(set),
            global_factor: 1.0,
            total_count: set.len(),
            torque_n_m: t,
        };
        let (forces, lambda, status, _) = program.solve(c.chain()).unwrap();
        assert!(status.is_usable(), "{status:?}");
        (forces, lambda)
    }

    #[test]
    fn a_cyclically_symmetric_set_solved_on_one_period_matches_the_whole_solve() {
        for model in [ApproachModel::Palmgren, ApproachModel::Johnson] {
            let c = clutch(model);
            let e = c.sprag("E", 0.025e-3).unwrap();
            let t = c.design_torque_n_m();
            let cases: Vec<(&str, Vec<SpragInSet>, usize)> = vec![
                ("baseline", mixed_set(&c, c.baseline(), &[]), 1),
                ("6E", mixed_set(&c, &e, &[1, 2, 6, 7, 11, 12]), 5),
                ("3E", mixed_set(&c, &e, &[4, 9, 14]), 5),
                ("asymmetric", mixed_set(&c, &e, &[1, 2, 6, 7, 11]), 15),
            ];
            for (name, set, period) in cases {
                let bend = bending_matrix(&set, c.chain());
                assert_eq!(symmetry_period(&set, &bend), period, "{name}");
                let reduced = solve_uncached(&set, t, c.chain()).unwrap();
                assert!(reduced.status.is_usable(), "{name}: {:?}", reduced.status);
                let (forces, lambda) = solve_whole(&set, t, &c);
                let max = forces.iter().copied().fold(0.0, f64::max);
                for (k, (a, b)) in reduced.forces_n.iter().zip(&forces).enumerate() {
                    assert!(
                        (a - b).abs() < 1e-6 * max,
                        "{model:?} {name} sprag {k}: one period {a} N, whole {b} N"
                    );
                }
                assert!(
                    (reduced.race_rotation_rad / lambda - 1.0).abs() < 1e-9,
                    "{model:?} {name}: λ one period {}, whole {lambda}",
                    reduced.race_rotation_rad
                );
                let kkt = kkt_residual(&set, t, c.chain(), &reduced);
                let tol = kkt_tolerance(model);
                assert!(kkt < tol, "{model:?} {name}: KKT residual {kkt}");
            }
        }
    }

    #[test]
    fn memo_returns_what_the_solve_returns_and_tells_inputs_apart() {
        let c = clutch(ApproachModel::Johnson);
        let e = c.sprag("E", 0.025e-3).unwrap();
        let set = mixed_set(&c, &e, &[0, 2, 5, 7, 10, 12]);
        let t = c.design_torque_n_m();
        let first = solve(&set, t, c.chain()).unwrap();
        let again = solve(&set, t, c.chain()).unwrap();
        let fresh = solve_uncached(&set, t, c.chain()).unwrap();
        assert_eq!(again, fresh);
        assert_eq!(first, fresh);
        // A torque one ulp away and a changed clearance are different inputs.
        let nudged = f64::from_bits(t.to_bits() + 1);
        assert_eq!(
            solve(&set, nudged, c.chain()).unwrap(),
            solve_uncached(&set, nudged, c.chain()).unwrap()
        );
        let mut other = set.clone();
        other[1].clearance_m += 1e-6;
        let o = solve(&other, t, c.chain()).unwrap();
        assert_eq!(o, solve_uncached(&other, t, c.chain()).unwrap());
        assert_ne!(o.forces_n, fresh.forces_n);
    }

    #[test]
    fn uniform_baseline_at_design_torque_reproduces_the_table() {
        let c = clutch(ApproachModel::Palmgren);
        let set = mixed_set(&c, c.baseline(), &[]);
        let r = solve(&set, c.design_torque_n_m(), c.chain()).unwrap();
        assert!(r.status.is_usable(), "{:?}", r.status);
        for n in &r.forces_n {
            assert!((n / c.design_inner_force_n() - 1.0).abs() < 1e-6, "{n}");
        }
        // Take-up = lift budget (all sprags touch at once, c = 0).
        assert!(
            (r.take_up_m / c.lift_budget_m() - 1.0).abs() < 1e-5,
            "{}",
            r.take_up_m
        );
        assert!((r.lift_needed_m[0] / c.lift_budget_m() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn mixed_set_satisfies_the_exact_optimality_conditions() {
        for model in [ApproachModel::Palmgren, ApproachModel::Johnson] {
            let c = clutch(model);
            let e = c.sprag("E", 0.025e-3).unwrap();
            let set = mixed_set(&c, &e, &[0, 1, 5, 6, 10, 11]);
            for frac in [0.05, 0.3, 1.0] {
                let t = frac * c.design_torque_n_m();
                let a = solve(&set, t, c.chain()).unwrap();
                assert!(a.status.is_usable());
                let tol = kkt_tolerance(model);
                let res = kkt_residual(&set, t, c.chain(), &a);
                assert!(res < tol, "{model:?} at {frac} T_d: residual {res}");
                // The check can fail: perturbed forces violate it.
                let mut off = a.clone();
                off.forces_n[0] *= 1.02;
                assert!(kkt_residual(&set, t, c.chain(), &off) > tol.min(1e-3));
                assert!((a.torque_n_m(&set) / t - 1.0).abs() < 1e-6);
                if frac == 0.05 {
                    // Small torque: only the six long sprags carry.
                    assert_eq!(a.loaded.iter().filter(|l| **l).count(), 6);
                } else {
                    assert!(a.loaded.iter().all(|l| *l));
                }
            }
        }
    }

    #[test]
    fn equally_spaced_sets_bend_the_rings_as_roarks_n_loads() {
        // n equal sprags equally spaced: the coupled bending under each is Roark's n-load
        // deflection, far above the 15-load value for few sprags.
        let c = clutch(ApproachModel::Palmgren);
        let e = c.sprag("E", 0.025e-3).unwrap();
        let mut previous = f64::INFINITY;
        for n in [3usize, 4, 5, 6, 9, 15] {
            let set = equally_spaced(&c, &e, n);
            let t = 15.0;
            let r = solve(&set, t, c.chain()).unwrap();
            let force = r.forces_n[0];
            let ratio = set[0].force_ratio;
            let ring = r.local_approach_m[0] - c.chain().contact_body_approach_m(force, ratio);
            let (inner, outer) = (
                RingBending {
                    load_count: n,
                    ..*c.chain().inner_ring_bending()
                },
                RingBending {
                    load_count: n,
                    ..*c.chain().outer_ring_bending()
                },
            );
            let roark = inner.deflection_m(force) + ratio * outer.deflection_m(force);
            // (ring is a small difference of two approaches: solver accuracy ~1e-5)
            assert!(
                (ring / roark - 1.0).abs() < 1e-4,
                "n = {n}: {ring} vs {roark}"
            );
            let per_newton = ring / force;
            assert!(per_newton < previous, "n = {n}");
            previous = per_newton;
            for f in &r.forces_n {
                assert!((f / force - 1.0).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn multiplier_is_the_contact_law_take_up() {
        // For every loaded sprag: δ_loc + c_g ΣN + c_k = λ a_k.
        let c = clutch(ApproachModel::Palmgren);
        let d = c.sprag("D", 0.020e-3).unwrap();
        let set = mixed_set(&c, &d, &[0, 5, 10]);
        let r = solve(&set, 0.6 * c.design_torque_n_m(), c.chain()).unwrap();
        for (k, s) in set.iter().enumerate() {
            let lhs = r.local_approach_m[k] + r.global_take_up_m + s.clearance_m;
            let rhs = r.race_rotation_rad * s.torque_arm_m;
            if r.loaded[k] {
                assert!((lhs / rhs - 1.0).abs() < 1e-5, "{k}: {lhs} vs {rhs}");
            } else {
                assert!(lhs >= rhs * (1.0 - 1e-6));
            }
        }
    }

    #[test]
    fn long_sprags_carry_more() {
        let c = clutch(ApproachModel::Palmgren);
        let e = c.sprag("E", 0.025e-3).unwrap();
        let set = mixed_set(&c, &e, &[0, 5, 10]);
        let r = solve(&set, c.design_torque_n_m(), c.chain()).unwrap();
        assert!(r.forces_n[0] > r.forces_n[1]);
        assert_eq!(r.most_loaded().map(|i| i % 5), Some(0));
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let c = clutch(ApproachModel::Palmgren);
        assert_eq!(solve(&[], 1.0, c.chain()), Err(LoadSharingError::EmptySet));
        let s = SpragInSet {
            clearance_m: 0.0,
            torque_arm_m: 0.0,
            force_ratio: 1.0,
            angle_rad: 0.0,
        };
        assert!(matches!(
            solve(&[s], 1.0, c.chain()),
            Err(LoadSharingError::BadInput { .. })
        ));
        let s = SpragInSet {
            torque_arm_m: 1e-3,
            ..s
        };
        assert!(solve(&[s], f64::NAN, c.chain()).is_err());
        let r = solve(&[s], 0.0, c.chain()).unwrap();
        assert_eq!(r.forces_n, vec![0.0]);
    }
}
