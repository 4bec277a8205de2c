//! Statics of the installed clutch and per-type static checks (PHYSICS §3).
//!
//! **Design torque.** `T_d = n R_i F_t` with the study's inner tangential force
//! `F_t = 374.43 N` per sprag (`N_i tan V` of its Table 3), ≈ 45.66 N·m
//! ([`crate::params::LoadParams::design_inner_tangential_force_n`]).
//!
//! **The study's table is the loaded limit state.** At `T_d` a full baseline clutch (n equal
//! sprags) sits exactly at its limit attitude: `N_i = F_t / tan V_lim`, `N_o = N_i cos W/cos V`.
//! The *lift budget* `B` is the lift that clutch needs at `T_d`, computed from the compliance
//! chain ([`crate::compliance`]): `B = c_g n N_i + δ_loc(N_i)` (+ centrifugal growth at the
//! engagement speed). The installed (unloaded) gap is then `G = H_base(θ_lim) − B` and the
//! installed attitude θ_0 follows from `H_base(θ_0) = G`. θ_0 is thereby **calibrated to the
//! study's table, not measured**: with the default (assumed) ring sizes B ≈ 0.140 mm and
//! θ_0 ≈ 62.8° (PHYSICS' rough 0.125 mm / 67° used fewer chain terms).
//!
//! **Lift.** Lift available of a sprag = `H_k(θ_lim,k) − G` (from its own touching state in
//! the installed gap to its limit). Lift needed at a torque = global take-up + local approach
//! of the most loaded sprag; PCE margin = `1 − needed/available` (≥ 0 ok; compared with a
//! tolerance [`MARGIN_TOLERANCE`], never exact float equality — the baseline at `T_d` is 0 by
//! construction). Torque arms in these checks are taken at each sprag's limit attitude
//! (`R_i tan V_lim`), the state the checks are about.
//!
//! **Loaded state.** For a single-type clutch at torque `T` the loaded attitude solves the
//! nonlinear balance `H_k(θ) − G = lift needed(N(θ))` with `N(θ) = T/(n R_i tan V(θ))` (exact
//! V at the current attitude); none exists when the sprag would pass its limit.
//!
//! **Common tilt.** In a phased cage every sprag has the same body tilt; at the reference
//! tilt α_0 (the baseline's installed tilt, where the short sprags just touch) a type with
//! difference Δ spans `H_k(α_0) = G + c_k`, `c_k ≈ Δ` ([`InstalledClutch::reference_clearance_m`]).
//!
//! **Checks** ([`TypeStatics::constraints`]): `angle` (`tan V_lim ≤ μ_s/SF`), `lift` and `pce`
//! (for a single-type clutch the uniform and the most loaded sprag coincide, so both are the
//! same number here; they differ for mixed designs, see the constraints crate),
//! `strength_hertz` (p0 at both contacts at `T_d` against the *maximum* allowable, since `T_d`
//! is the study's limit state; the margin against the nominal allowable is reported too),
//! `strength_ring` (Lamé hoop + ring bending at the outer-ring bore against the allowable) and
//! `wear` (the type's lift-off speed, band edge per
//! [`crate::params::LiftoffParams::wear_basis`], must lie below the rated overrun speed so the
//! sprag does not rub at rated overrun). The minimum long-sprag count needs the load-sharing
//! program and is filled in by `constraints::statics`.

#![warn(missing_docs)]

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::compliance::{ComplianceChain, ComplianceError, HertzResult, RingStress};
use crate::geometry::{ClutchGeometry, GeometryError, ReferenceGeometry, SpragGeometry};
use crate::liftoff::{LiftoffBand, LiftoffError, LiftoffModel, SpragLiftoff};
use crate::params::{InvalidParams, ModelParams, WearBasis};

/// Tolerance on margins: a margin ≥ −MARGIN_TOLERANCE passes.
pub const MARGIN_TOLERANCE: f64 = 1e-9;

/// Errors of the statics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StaticsError {
    /// Invalid parameters (every problem listed).
    #[error(transparent)]
    Params(#[from] InvalidParams),
    /// Geometry that cannot exist or does not fit.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// Compliance chain error.
    #[error(transparent)]
    Compliance(#[from] ComplianceError),
    /// Lift-off model error.
    #[error(transparent)]
    Liftoff(#[from] LiftoffError),
    /// An input value is not usable.
    #[error("{name} must be finite and not negative, got {value}")]
    BadInput {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The calibration produced an impossible installed state.
    #[error("installed state impossible: {0}")]
    Installed(String),
}

/// Result of one check: pass/fail, relative margin (≥ 0 ok) and a human reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// True when the check passes (margin ≥ −[`MARGIN_TOLERANCE`]).
    pub ok: bool,
    /// Relative margin, typically `1 − demand/capacity` (≥ 0 ok).
    pub margin: f64,
    /// What was compared; says why when it fails.
    pub detail: String,
}

impl Check {
    /// A check from its relative margin; `ok` uses [`MARGIN_TOLERANCE`]. A NaN margin fails.
    pub fn from_margin(margin: f64, detail: impl Into<String>) -> Self {
        Self {
            ok: margin >= -MARGIN_TOLERANCE,
            margin,
            detail: detail.into(),
        }
    }

    /// `margin = 1 − demand/capacity`; a non-positive capacity fails with margin −1 (or the
    /// formula's value when it is lower).
    pub fn from_ratio(demand: f64, capacity: f64, detail: impl Into<String>) -> Self {
        let margin = if capacity > 0.0 {
            1.0 - demand / capacity
        } else {
            -1.0
        };
        Self::from_margin(margin, detail)
    }

    /// A check that does not apply (passes with margin 1).
    pub fn not_applicable(detail: impl Into<String>) -> Self {
        Self {
            ok: true,
            margin: 1.0,
            detail: detail.into(),
        }
    }
}

/// The installed clutch: geometry, parameters, compliance chain and the calibrated installed
/// state (design torque, lift budget, gap, installed attitude), plus the calibrated lift-off
/// model. Build with [`InstalledClutch::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InstalledClutch {
    geometry: ClutchGeometry,
    params: ModelParams,
    chain: ComplianceChain,
    baseline: SpragGeometry,
    design_torque_n_m: f64,
    design_inner_force_n: f64,
    design_outer_force_n: f64,
    lift_budget_m: f64,
    installed_gap_m: f64,
    installed_attitude_rad: f64,
    installed_tilt_rad: f64,
    liftoff: LiftoffModel,
}

impl InstalledClutch {
    /// Calibrates the installed state (see module docs). Validates the parameters first and
    /// reports every problem.
    pub fn new(geometry: &ClutchGeometry, params: &ModelParams) -> Result<Self, StaticsError> {
        let chain = ComplianceChain::new(geometry, params)?;
        let baseline = geometry.sprag("baseline", 0.0)?;
        let n = params.clutch.sprag_count as f64;
        let ri = geometry.inner_race_radius_m;
        let ft = params.load.design_inner_tangential_force_n;
        let design_torque_n_m = n * ri * ft;
        let lim = baseline.wedge(baseline.limit_attitude());
        let ni = ft / lim.inner_wedge_angle_rad.tan();
        let ratio = lim.outer_wedge_angle_rad.cos() / lim.inner_wedge_angle_rad.cos();
        let budget = chain.uniform_lift_needed_m(ni, ratio, params.load.engagement_speed_rad_s)?;
        let h_lim = baseline.limit_height();
        let gap = h_lim - budget;
        if budget.is_nan() || budget <= 0.0 || gap <= baseline.height(0.0) {
            return Err(StaticsError::Installed(format!(
                "lift budget {budget} m does not fit the sprag's lift range (limit height {h_lim} m, \
                 height at zero attitude {} m)",
                baseline.height(0.0)
            )));
        }
        let attitude = baseline.attitude_in_gap(gap)?;
        let tilt = baseline.tilt_at_attitude(attitude);
        let liftoff = LiftoffModel::calibrate(params, &baseline, gap)?;
        Ok(Self {
            geometry: *geometry,
            params: *params,
            chain,
            baseline,
            design_torque_n_m,
            design_inner_force_n: ni,
            design_outer_force_n: ni * ratio,
            lift_budget_m: budget,
            installed_gap_m: gap,
            installed_attitude_rad: attitude,
            installed_tilt_rad: tilt,
            liftoff,
        })
    }

    /// [`Self::new`] with the geometry derived from the study's table
    /// ([`ReferenceGeometry::default`]).
    pub fn from_study(params: &ModelParams) -> Result<Self, StaticsError> {
        let g = ClutchGeometry::from_reference(&ReferenceGeometry::default())?;
        Self::new(&g, params)
    }

    /// Clutch radii.
    pub fn geometry(&self) -> &ClutchGeometry {
        &self.geometry
    }

    /// Model parameters.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    /// The compliance chain.
    pub fn chain(&self) -> &ComplianceChain {
        &self.chain
    }

    /// The baseline sprag (Δ = 0).
    pub fn baseline(&self) -> &SpragGeometry {
        &self.baseline
    }

    /// Number of sprags n.
    pub fn sprag_count(&self) -> usize {
        self.params.clutch.sprag_count
    }

    /// Design torque T_d = n R_i F_t (N·m).
    pub fn design_torque_n_m(&self) -> f64 {
        self.design_torque_n_m
    }

    /// Baseline inner normal force at T_d (N) (study: 5900.70 N).
    pub fn design_inner_force_n(&self) -> f64 {
        self.design_inner_force_n
    }

    /// Baseline outer normal force at T_d (N) (study: 5908.69 N).
    pub fn design_outer_force_n(&self) -> f64 {
        self.design_outer_force_n
    }

    /// Lift budget B (m): the baseline clutch's lift needed at T_d.
    pub fn lift_budget_m(&self) -> f64 {
        self.lift_budget_m
    }

    /// Installed gap G = H_base(θ_lim) − B (m).
    pub fn installed_gap_m(&self) -> f64 {
        self.installed_gap_m
    }

    /// Installed attitude θ_0 of the baseline sprag (rad), calibrated.
    pub fn installed_attitude_rad(&self) -> f64 {
        self.installed_attitude_rad
    }

    /// Installed body tilt α_0 of the baseline sprag (rad): the reference common tilt.
    pub fn installed_tilt_rad(&self) -> f64 {
        self.installed_tilt_rad
    }

    /// Calibrated lift-off model.
    pub fn liftoff(&self) -> &LiftoffModel {
        &self.liftoff
    }

    /// Geometry of a sprag type with difference `difference_m` in this clutch.
    pub fn sprag(&self, name: &str, difference_m: f64) -> Result<SpragGeometry, StaticsError> {
        Ok(self.geometry.sprag(name, difference_m)?)
    }

    /// Lift available of a type, `H_k(θ_lim,k) − G` (m).
    pub fn lift_available_m(&self, sprag: &SpragGeometry) -> f64 {
        sprag.limit_height() - self.installed_gap_m
    }

    /// Height of a type at the reference common tilt α_0 (m).
    pub fn height_at_reference_tilt_m(&self, sprag: &SpragGeometry) -> f64 {
        sprag.height(sprag.attitude_at_tilt(self.installed_tilt_rad))
    }

    /// Clearance by which a type is ahead of (taller than) a baseline sprag at the reference
    /// common tilt, `c_k = H_k(α_0) − G` (m) (≈ Δ; 0 for the baseline).
    pub fn reference_clearance_m(&self, sprag: &SpragGeometry) -> f64 {
        self.height_at_reference_tilt_m(sprag) - self.installed_gap_m
    }

    /// Torque arm per unit inner normal force at the limit attitude, `R_i tan V_lim` (m).
    pub fn limit_torque_arm_m(&self, sprag: &SpragGeometry) -> f64 {
        let w = sprag.wedge(sprag.limit_attitude());
        self.geometry.inner_race_radius_m * w.inner_wedge_angle_rad.tan()
    }

    /// Outer/inner normal force ratio `cos W / cos V` at the limit attitude.
    pub fn limit_force_ratio(&self, sprag: &SpragGeometry) -> f64 {
        let w = sprag.wedge(sprag.limit_attitude());
        w.outer_wedge_angle_rad.cos() / w.inner_wedge_angle_rad.cos()
    }

    /// Lift needed (m) by a clutch of `n` sprags of this type all sharing `torque_n_m`
    /// equally (torque arm at the limit), at ring speed `speed_rad_s`.
    pub fn uniform_lift_needed_m(
        &self,
        sprag: &SpragGeometry,
        torque_n_m: f64,
        speed_rad_s: f64,
    ) -> Result<f64, StaticsError> {
        let t = non_negative("torque", torque_n_m)?;
        let n = t / (self.sprag_count() as f64 * self.limit_torque_arm_m(sprag));
        Ok(self
            .chain
            .uniform_lift_needed_m(n, self.limit_force_ratio(sprag), speed_rad_s)?)
    }

    /// Loaded equilibrium of a single-type clutch at `torque_n_m` (module docs); `None` when
    /// the sprags would pass their limit attitude (roll over).
    pub fn loaded_state(
        &self,
        sprag: &SpragGeometry,
        torque_n_m: f64,
        speed_rad_s: f64,
    ) -> Result<Option<LoadedState>, StaticsError> {
        let t = non_negative("torque", torque_n_m)?;
        let speed = non_negative("speed", speed_rad_s)?;
        let theta0 = sprag.attitude_in_gap(self.installed_gap_m)?;
        let lim = sprag.limit_attitude();
        let n = self.sprag_count() as f64;
        let ri = self.geometry.inner_race_radius_m;
        let residual = |th: f64| -> Result<(f64, f64, f64), StaticsError> {
            let w = sprag.wedge(th);
            let v = w.inner_wedge_angle_rad;
            let ni = t / (n * ri * v.tan());
            let ratio = w.outer_wedge_angle_rad.cos() / v.cos();
            let need = self.chain.uniform_lift_needed_m(ni, ratio, speed)?;
            Ok((sprag.height(th) - self.installed_gap_m - need, ni, ratio))
        };
        let state = |th: f64, ni: f64, ratio: f64| {
            let w = sprag.wedge(th);
            LoadedState {
                attitude_rad: th,
                tilt_rad: sprag.tilt_at_attitude(th),
                inner_wedge_angle_rad: w.inner_wedge_angle_rad,
                outer_wedge_angle_rad: w.outer_wedge_angle_rad,
                inner_normal_force_n: ni,
                outer_normal_force_n: ni * ratio,
                lift_used_m: sprag.height(th) - self.installed_gap_m,
            }
        };
        if t == 0.0 {
            return Ok(Some(state(theta0, 0.0, 1.0)));
        }
        let (f_lim, ni_lim, r_lim) = residual(lim)?;
        let scale = self.lift_budget_m;
        if f_lim < -MARGIN_TOLERANCE * scale {
            return Ok(None);
        }
        if f_lim <= MARGIN_TOLERANCE * scale {
            return Ok(Some(state(lim, ni_lim, r_lim)));
        }
        // f(θ0) < 0 < f(θ_lim), f increasing: bisection.
        let (mut lo, mut hi) = (theta0, lim);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if residual(mid)?.0 < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-15 {
                break;
            }
        }
        let th = 0.5 * (lo + hi);
        let (_, ni, ratio) = residual(th)?;
        Ok(Some(state(th, ni, ratio)))
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, StaticsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(StaticsError::BadInput { name, value })
    }
}

/// A loaded equilibrium of a single-type clutch.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoadedState {
    /// Attitude θ (rad).
    pub attitude_rad: f64,
    /// Body tilt α (rad).
    pub tilt_rad: f64,
    /// Inner wedge angle V at θ (rad).
    pub inner_wedge_angle_rad: f64,
    /// Outer wedge angle W at θ (rad).
    pub outer_wedge_angle_rad: f64,
    /// Inner normal force N_i (N).
    pub inner_normal_force_n: f64,
    /// Outer normal force N_o (N).
    pub outer_normal_force_n: f64,
    /// Lift used from the installed state, `H(θ) − G` (m).
    pub lift_used_m: f64,
}

/// Static results of one sprag type (as a single-type clutch of n sprags at the design
/// torque, plus its lift-off band).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TypeStatics {
    /// Type name.
    pub name: String,
    /// Wedge difference Δ (m).
    pub difference_m: f64,
    /// Limit attitude θ_lim (rad).
    pub limit_attitude_rad: f64,
    /// Inner wedge angle V at the limit (rad) (study baseline: 3.6308°).
    pub limit_inner_wedge_angle_rad: f64,
    /// Outer wedge angle W at the limit (rad) (study baseline: 2.0745°).
    pub limit_outer_wedge_angle_rad: f64,
    /// Design torque T_d (N·m).
    pub design_torque_n_m: f64,
    /// Inner normal force at T_d at the limit attitude, `T_d/(n R_i tan V_lim)` (N)
    /// (study baseline: 5900.70 N).
    pub limit_inner_normal_force_n: f64,
    /// Outer normal force at T_d at the limit attitude (N) (study baseline: 5908.69 N).
    pub limit_outer_normal_force_n: f64,
    /// Attitude in the installed gap (rad).
    pub installed_attitude_rad: f64,
    /// Body tilt in the installed gap (rad).
    pub installed_tilt_rad: f64,
    /// Loaded equilibrium at T_d from the compliance solution (single-type clutch); `None`
    /// when the sprags would pass their limit.
    pub loaded: Option<LoadedState>,
    /// Lift needed at T_d (m).
    pub lift_needed_m: f64,
    /// Lift available `H_k(θ_lim) − G` (m).
    pub lift_available_m: f64,
    /// PCE margin `1 − needed/available` at T_d (–).
    pub pce_margin: f64,
    /// Clearance ahead of a baseline sprag at the reference common tilt (m).
    pub reference_clearance_m: f64,
    /// Hertz results at the inner contact at T_d (limit-attitude forces).
    pub inner_contact: HertzResult,
    /// Hertz results at the outer contact at T_d.
    pub outer_contact: HertzResult,
    /// `1 − p0,max/p_nominal` (–).
    pub hertz_margin_nominal: f64,
    /// `1 − p0,max/p_max` (–).
    pub hertz_margin_max: f64,
    /// Ring stresses at T_d.
    pub ring_stress: RingStress,
    /// Minimum count of this type that carries the required engagement torque alone; `None`
    /// for the baseline and until `constraints::statics` fills it.
    pub min_long_count: Option<usize>,
    /// Lift-off data of the type.
    pub liftoff: SpragLiftoff,
    /// Lift-off band at steady speed.
    pub liftoff_band: LiftoffBand,
    /// The checks {name: Check}.
    pub constraints: BTreeMap<String, Check>,
}

/// Per-type statics at the design torque (see the module docs). `min_long_count` is left
/// `None`; `constraints::statics::type_statics` fills it and its check.
pub fn type_statics(
    sprag: &SpragGeometry,
    clutch: &InstalledClutch,
) -> Result<TypeStatics, StaticsError> {
    let p = clutch.params();
    let chain = clutch.chain();
    let td = clutch.design_torque_n_m();
    let speed = p.load.engagement_speed_rad_s;
    let lim = sprag.limit_attitude();
    let w = sprag.wedge(lim);
    let arm = clutch.limit_torque_arm_m(sprag);
    let ratio = clutch.limit_force_ratio(sprag);
    let n = clutch.sprag_count() as f64;
    let ni = td / (n * arm);
    let no = ni * ratio;
    let installed = sprag.attitude_in_gap(clutch.installed_gap_m())?;
    let loaded = clutch.loaded_state(sprag, td, speed)?;
    let need = clutch.uniform_lift_needed_m(sprag, td, speed)?;
    let avail = clutch.lift_available_m(sprag);
    let pce = if avail > 0.0 {
        1.0 - need / avail
    } else {
        -1.0
    };
    let inner = chain.inner_contact().hertz(ni);
    let outer = chain.outer_contact().hertz(no);
    let p0 = inner.peak_pressure_pa.max(outer.peak_pressure_pa);
    let s = &p.strength;
    let ring = chain.ring_stress(n * ni, ni, ratio)?;
    let lo = clutch.liftoff().sprag(sprag)?;
    let band = lo.band(0.0);

    let mut checks = BTreeMap::new();
    let tan_v = w.inner_wedge_angle_rad.tan();
    let grip = p.friction.static_coefficient / p.friction.grip_safety_factor;
    checks.insert(
        "angle".to_string(),
        Check::from_ratio(
            tan_v,
            grip,
            format!(
                "tan V_lim = {tan_v:.5} (V = {:.4}°) against μ_s/SF = {:.3}/{:.2} = {grip:.5}",
                w.inner_wedge_angle_rad.to_degrees(),
                p.friction.static_coefficient,
                p.friction.grip_safety_factor
            ),
        ),
    );
    let lift_detail = format!(
        "lift needed {:.4} mm against available {:.4} mm at T_d = {td:.3} N·m",
        need * 1e3,
        avail * 1e3
    );
    checks.insert(
        "lift".to_string(),
        Check::from_margin(pce, lift_detail.clone()),
    );
    checks.insert(
        "pce".to_string(),
        Check::from_margin(
            pce,
            if loaded.is_some() {
                format!("{lift_detail}: stays below the limit attitude")
            } else {
                format!("{lift_detail}: passes its limit attitude (rolls over)")
            },
        ),
    );
    checks.insert(
        "strength_hertz".to_string(),
        Check::from_ratio(
            p0,
            s.hertz_max_pa,
            format!(
                "p0 = {:.0} MPa (inner {:.0}, outer {:.0}) against max {:.0} MPa at T_d (nominal {:.0} MPa: margin {:.2} %)",
                p0 / 1e6,
                inner.peak_pressure_pa / 1e6,
                outer.peak_pressure_pa / 1e6,
                s.hertz_max_pa / 1e6,
                s.hertz_nominal_pa / 1e6,
                100.0 * (1.0 - p0 / s.hertz_nominal_pa)
            ),
        ),
    );
    checks.insert(
        "strength_ring".to_string(),
        Check::from_ratio(
            ring.outer_total_pa,
            s.ring_allowable_pa,
            format!(
                "outer-ring bore hoop {:.0} + bending {:.0} = {:.0} MPa against {:.0} MPa",
                ring.outer_hoop_pa / 1e6,
                ring.outer_bending_pa / 1e6,
                ring.outer_total_pa / 1e6,
                s.ring_allowable_pa / 1e6
            ),
        ),
    );
    checks.insert("wear".to_string(), wear_check(&band, p));

    Ok(TypeStatics {
        name: sprag.name.clone(),
        difference_m: sprag.difference_m,
        limit_attitude_rad: lim,
        limit_inner_wedge_angle_rad: w.inner_wedge_angle_rad,
        limit_outer_wedge_angle_rad: w.outer_wedge_angle_rad,
        design_torque_n_m: td,
        limit_inner_normal_force_n: ni,
        limit_outer_normal_force_n: no,
        installed_attitude_rad: installed,
        installed_tilt_rad: sprag.tilt_at_attitude(installed),
        loaded,
        lift_needed_m: need,
        lift_available_m: avail,
        pce_margin: pce,
        reference_clearance_m: clutch.reference_clearance_m(sprag),
        inner_contact: inner,
        outer_contact: outer,
        hertz_margin_nominal: 1.0 - p0 / s.hertz_nominal_pa,
        hertz_margin_max: 1.0 - p0 / s.hertz_max_pa,
        ring_stress: ring,
        min_long_count: None,
        liftoff: lo,
        liftoff_band: band,
        constraints: checks,
    })
}

/// The wear check of a lift-off band: the chosen band edge must be below the rated overrun
/// speed (margin `1 − ω_lift/ω_rated`).
pub fn wear_check(band: &LiftoffBand, params: &ModelParams) -> Check {
    let l = &params.liftoff;
    let (edge, what) = match l.wear_basis {
        WearBasis::BandMin => (band.min_rad_s, "band min"),
        WearBasis::BandMax => (band.max_rad_s, "band max"),
    };
    let c = Check::from_ratio(
        edge,
        l.rated_overrun_speed_rad_s,
        format!(
            "lift-off {what} {edge:.1} rad/s against rated overrun {:.1} rad/s",
            l.rated_overrun_speed_rad_s
        ),
    );
    if c.ok {
        c
    } else {
        Check {
            detail: format!(
                "{}: the sprag still rubs the inner race at rated overrun",
                c.detail
            ),
            ..c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::STUDY_LONG_TYPES;
    use proptest::prelude::*;

    fn clutch() -> InstalledClutch {
        InstalledClutch::from_study(&ModelParams::default()).unwrap()
    }

    #[test]
    fn baseline_table_within_0_1_percent() {
        let c = clutch();
        let s = type_statics(c.baseline(), &c).unwrap();
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(rel(s.limit_inner_wedge_angle_rad.to_degrees(), 3.6308) < 1e-3);
        assert!(rel(s.limit_outer_wedge_angle_rad.to_degrees(), 2.0745) < 1e-3);
        assert!(
            rel(s.limit_inner_normal_force_n, 5900.70) < 1e-3,
            "{}",
            s.limit_inner_normal_force_n
        );
        assert!(
            rel(s.limit_outer_normal_force_n, 5908.69) < 1e-3,
            "{}",
            s.limit_outer_normal_force_n
        );
        assert!(rel(s.design_torque_n_m, 45.66) < 1e-3);
        // PCE margin 0 by construction (tolerance, not equality); loaded state at the limit.
        assert!(s.pce_margin.abs() < 1e-9, "{}", s.pce_margin);
        assert!(s.constraints["pce"].ok && s.constraints["lift"].ok);
        let l = s.loaded.unwrap();
        assert!((l.attitude_rad - s.limit_attitude_rad).abs() < 1e-6);
        assert!(rel(l.inner_normal_force_n, 5900.70) < 1e-3);
        // Lift budget and installed attitude of the expected size.
        assert!(c.lift_budget_m() > 0.11e-3 && c.lift_budget_m() < 0.16e-3);
        let th0 = c.installed_attitude_rad().to_degrees();
        assert!(th0 > 55.0 && th0 < 72.0, "{th0}");
        // Lift-off band = the study's theoretical band within 1 %.
        assert!(rel(s.liftoff_band.min_rad_s, 1268.32) < 0.01);
        assert!(rel(s.liftoff_band.max_rad_s, 1340.54) < 0.01);
        assert!(s.constraints["angle"].ok);
    }

    #[test]
    fn loaded_state_below_design_torque_is_below_limit() {
        let c = clutch();
        let b = c.baseline();
        let half = c
            .loaded_state(b, 0.5 * c.design_torque_n_m(), 0.0)
            .unwrap()
            .unwrap();
        assert!(half.attitude_rad < b.limit_attitude());
        assert!(half.attitude_rad > c.installed_attitude_rad());
        // More torque than T_d: rolls over.
        assert!(
            c.loaded_state(b, 1.05 * c.design_torque_n_m(), 0.0)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn long_types_are_ahead_by_about_delta_and_lift_off_later() {
        let c = clutch();
        let mut last = 0.0;
        for (name, d) in std::iter::once(("baseline", 0.0)).chain(STUDY_LONG_TYPES) {
            let s = c.sprag(name, d).unwrap();
            let cl = c.reference_clearance_m(&s);
            if d > 0.0 {
                assert!((cl / d - 1.0).abs() < 0.1, "{name}: {cl}");
            } else {
                assert!(cl.abs() < 1e-15);
            }
            let st = type_statics(&s, &c).unwrap();
            assert!(st.liftoff_band.min_rad_s > last);
            last = st.liftoff_band.min_rad_s;
        }
    }

    #[test]
    fn rolling_ratio_agrees_with_exact_race_rotation() {
        // K_g = r_i/R_i + r_o/R_o against the virtual-work race rotation per attitude.
        let c = clutch();
        let b = c.baseline();
        let kg = c.geometry().rolling_ratio();
        for th in [c.installed_attitude_rad(), 1.3, b.limit_attitude()] {
            let exact = b.race_rotation_per_attitude(th);
            // Agreement 0.12–0.14 % (O(e/ρ)): 0.99881 at θ_0, 0.99865 at the limit.
            assert!((exact / kg - 1.0).abs() < 2e-3, "θ = {th}: {exact} vs {kg}");
        }
    }

    #[test]
    fn lift_rate_per_race_rotation_is_ri_tan_v() {
        // dH/dθ_rel = R_i tan V with θ_rel from the rolling kinematics (finite differences).
        let c = clutch();
        let b = c.baseline();
        let ri = c.geometry().inner_race_radius_m;
        for th in [1.0, 1.2, b.limit_attitude() - 0.01] {
            let h = 1e-5;
            let dh = b.height(th + h) - b.height(th - h);
            let k = b.race_rotation_per_attitude(th);
            let dtheta_rel = 2.0 * h * k;
            let v = b.wedge(th).inner_wedge_angle_rad;
            assert!((dh / dtheta_rel / (ri * v.tan()) - 1.0).abs() < 1e-6);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn geometry_identities_hold_for_random_valid_geometries(
            v_deg in 2.0f64..8.0,
            w_frac in 0.3f64..0.8,
            strut_mm in 4.0f64..10.0,
            ex_mm in 0.2f64..0.5,
            ey_mm in 0.02f64..0.08,
            t in 0.2f64..0.999,
        ) {
            let reference = ReferenceGeometry {
                limit_inner_wedge_angle_rad: v_deg.to_radians(),
                limit_outer_wedge_angle_rad: (w_frac * v_deg).to_radians(),
                strut_length_m: strut_mm * 1e-3,
                centre_offset_lateral_m: ex_mm * 1e-3,
                centre_offset_axial_m: ey_mm * 1e-3,
            };
            // A draw that describes no clutch is rejected, not passed: proptest then draws
            // again and fails the test when rejections exceed its bound (`max_global_rejects`),
            // so the identities are checked on 64 real geometries.
            let built = ClutchGeometry::from_reference(&reference);
            prop_assume!(built.is_ok(), "no clutch with these reference figures");
            let g = built.unwrap();
            let s = g.sprag("p", 0.0).unwrap();
            let th = t * s.limit_attitude();
            let w = s.wedge(th);
            let (ri, ro) = (g.inner_race_radius_m, g.outer_race_radius_m);
            // R_i sin V = R_o sin W and V − W = φ.
            prop_assert!((ri * w.inner_wedge_angle_rad.sin() / (ro * w.outer_wedge_angle_rad.sin()) - 1.0).abs() < 1e-10);
            prop_assert!((w.inner_wedge_angle_rad - w.outer_wedge_angle_rad - w.phi_rad).abs() < 1e-14);
            // dH/dθ_rel = R_i tan V by finite differences.
            let h = 1e-6;
            let dh = s.height(th + h) - s.height(th - h);
            let dth_rel = 2.0 * h * s.race_rotation_per_attitude(th);
            prop_assert!((dh / dth_rel / (ri * w.inner_wedge_angle_rad.tan()) - 1.0).abs() < 1e-5);
            // At the limit the table's V and W are reproduced (0.1 %).
            let wl = s.wedge(s.limit_attitude());
            prop_assert!((wl.inner_wedge_angle_rad.to_degrees() / v_deg - 1.0).abs() < 1e-3);
            // Rolling ratio K_g agrees with the exact race rotation to O(e/ρ).
            let k = s.race_rotation_per_attitude(s.limit_attitude());
            let e_over_rho = s.centre_distance_m / (ri + g.inner_cam_radius_m);
            prop_assert!((k / g.rolling_ratio() - 1.0).abs() < 3.0 * e_over_rho);
        }
    }
}
