//! Centrifugal lift-off in overrun (PHYSICS §4).
//!
//! In overrun the sprag rides with the outer ring and slides on the inner race. Moment
//! balance about the outer contact B (positive = towards engagement, i.e. pressing the sprag
//! onto the inner race):
//!
//! `N(ω) · l = M_T ± M_G + M_E − m ω² r_G L_c`
//!
//! - `m ω² r_G L_c`: centrifugal force on the centroid (radius r_G) with lever L_c about B;
//! - `M_T`: energising spring moment;
//! - `± M_G = ± m g |BG|`: gravity, whose moment swings between ± over a revolution (the
//!   band); `gravity_factor` ∈ [−1, 1] is its phase;
//! - `M_E`: Euler (ring angular acceleration ε along the rotation) moment,
//!   `M_E = −ε (m r_G (R_o − r_G) − I_G)`: the tangential inertia force on the centroid,
//!   radially inside B by `R_o − r_G`, drives the inner end forward (energising) when the
//!   ring decelerates; the body's own rotary inertia `I_G = m(ℓ² + t²)/12` acts the other way;
//! - `N l`: the inner contact force with lever `l = |AB| (sin V + μ_k cos V)` (the normal force
//!   and the overrun sliding friction, whose moments about B add in overrun).
//!
//! Lift-off where N reaches zero: `ω_c = sqrt((M_T ± M_G + M_E)/(m r_G L_c))`, a band
//! `[ω_min, ω_max]` over the gravity sign with `(ω_max/ω_min)² = (M_T+M_G)/(M_T−M_G)`. Below
//! lift-off the sprag drags the inner race with `μ_k N(ω) R_i` per sprag.
//!
//! **Calibration (baseline data only).** Sprag mass `m = ρ ℓ w t` (sprag length, width and
//! the assumed mean thickness), `r_G = (R_i + R_o)/2` (mid-gap, derived) and L_c (assumed,
//! [`crate::params::LiftoffParams::centrifugal_lever_m`]) are fixed; the two unknowns M_T0
//! and M_G then follow *exactly* from the study's baseline band (two equations, two
//! unknowns): `M_T0 = k (ω_max² + ω_min²)/2`, `M_G = k (ω_max² − ω_min²)/2`, `k = m r_G L_c`.
//! The implied `|BG| = M_G/(m g)` (≈ 3.2 mm with the defaults, about half the sprag length)
//! is reported as a plausibility check, not fitted.
//!
//! **Δ-dependence from physics, not forced.** In the same installed gap a long sprag sits at
//! a lower body tilt α_k (it is taller at equal tilt), so its energising spring is deflected
//! further: `M_T,k = M_T0 (1 + (α_0 − α_k)/α_spring)`, α_spring the spring's preload
//! deflection (assumed). Its mass grows with its length `ℓ + Δ` (M_G scales with m). The lever
//! L_c is kept equal for all types: with the centroid fixed in the body a tilt change of ~1°
//! per 0.005 mm would move the centroid ≈ 50 µm sideways (more than L_c itself), i.e. L_c is
//! set by design details of the real sprag (centroid placement) that the study does not give;
//! modelling it would be fitting, not physics. The gap change with speed (≈ 0.2 µm at
//! 1300 rad/s, ~4 % of one Δ step) is neglected in the tilts.

#![warn(missing_docs)]

use serde::{Deserialize, Serialize};

use crate::geometry::{GeometryError, SpragGeometry};
use crate::params::{ModelParams, STANDARD_GRAVITY_M_S2};

/// rad/s → rpm.
pub const RAD_S_TO_RPM: f64 = 60.0 / (2.0 * std::f64::consts::PI);

/// Errors of the lift-off model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LiftoffError {
    /// The sprag does not fit the installed gap.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// The calibrated moments are not physical (e.g. the reference band is too wide for a
    /// positive spring moment).
    #[error("lift-off calibration impossible: {0}")]
    Calibration(String),
    /// An input is not usable.
    #[error("{name} must be finite, got {value}")]
    BadInput {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

/// A lift-off speed band.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LiftoffBand {
    /// Lowest lift-off speed over a revolution (gravity helping) (rad/s).
    pub min_rad_s: f64,
    /// Highest lift-off speed over a revolution (gravity opposing) (rad/s).
    pub max_rad_s: f64,
    /// `min_rad_s` in rpm.
    pub min_rpm: f64,
    /// `max_rad_s` in rpm.
    pub max_rpm: f64,
}

impl LiftoffBand {
    fn new(min_rad_s: f64, max_rad_s: f64) -> Self {
        Self {
            min_rad_s,
            max_rad_s,
            min_rpm: min_rad_s * RAD_S_TO_RPM,
            max_rpm: max_rad_s * RAD_S_TO_RPM,
        }
    }
}

/// The calibrated lift-off model of a clutch (shared by every sprag type).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiftoffModel {
    /// Baseline sprag mass m_0 (kg), derived.
    pub baseline_mass_kg: f64,
    /// Centroid radius r_G = (R_i + R_o)/2 (m), derived.
    pub centroid_radius_m: f64,
    /// Centrifugal lever L_c (m), assumed.
    pub centrifugal_lever_m: f64,
    /// Spring moment of the baseline sprag at its installed tilt M_T0 (N·m), calibrated.
    pub baseline_spring_moment_n_m: f64,
    /// Gravity moment amplitude of the baseline sprag M_G (N·m), calibrated.
    pub baseline_gravity_moment_n_m: f64,
    /// Implied centroid-to-outer-contact distance |BG| = M_G/(m g) (m), for plausibility.
    pub implied_gravity_lever_m: f64,
    /// Baseline installed tilt α_0 (rad).
    pub reference_tilt_rad: f64,
    /// Installed gap G (m).
    pub installed_gap_m: f64,
    /// Spring preload deflection α_spring (rad), assumed.
    pub spring_preload_deflection_rad: f64,
    /// Kinetic friction μ_k (–).
    pub kinetic_coefficient: f64,
    /// Sprag density (kg/m³).
    density_kg_m3: f64,
    /// Sprag width (m).
    width_m: f64,
    /// Sprag mean thickness (m).
    thickness_m: f64,
    /// Baseline sprag length (m).
    length_m: f64,
}

impl LiftoffModel {
    /// Calibrates M_T0 and M_G to the baseline band (exactly solvable; see module docs).
    /// `params` must have been validated.
    pub fn calibrate(
        params: &ModelParams,
        baseline: &SpragGeometry,
        installed_gap_m: f64,
    ) -> Result<Self, LiftoffError> {
        let c = &params.clutch;
        let lp = &params.liftoff;
        let rho = params.materials.sprags.density_kg_m3;
        let mass = rho * c.sprag_length_m * c.sprag_width_m * c.sprag_mean_thickness_m;
        let cg = &baseline.clutch;
        let r_g = 0.5 * (cg.inner_race_radius_m + cg.outer_race_radius_m);
        let k = mass * r_g * lp.centrifugal_lever_m;
        let [lo, hi] = lp.reference_band_rad_s;
        if !(lo > 0.0 && hi > lo && k > 0.0 && k.is_finite()) {
            return Err(LiftoffError::Calibration(format!(
                "need 0 < band min < band max and a positive m r_G L_c (band [{lo}, {hi}], m r_G L_c = {k})"
            )));
        }
        let spring = 0.5 * k * (hi * hi + lo * lo);
        let gravity = 0.5 * k * (hi * hi - lo * lo);
        let tilt = baseline.tilt_at_attitude(baseline.attitude_in_gap(installed_gap_m)?);
        Ok(Self {
            baseline_mass_kg: mass,
            centroid_radius_m: r_g,
            centrifugal_lever_m: lp.centrifugal_lever_m,
            baseline_spring_moment_n_m: spring,
            baseline_gravity_moment_n_m: gravity,
            implied_gravity_lever_m: gravity / (mass * STANDARD_GRAVITY_M_S2),
            reference_tilt_rad: tilt,
            installed_gap_m,
            spring_preload_deflection_rad: lp.spring_preload_deflection_rad(),
            kinetic_coefficient: params.friction.kinetic_coefficient,
            density_kg_m3: rho,
            width_m: c.sprag_width_m,
            thickness_m: c.sprag_mean_thickness_m,
            length_m: c.sprag_length_m,
        })
    }

    /// The factor on every type's spring moment that puts the balance on the engagement
    /// run's speed scale: the baseline sprag's critical speed at rest (gravity neutral, no ring
    /// acceleration) becomes `baseline_critical_speed_rad_s` (README "Speed scale"). Gravity
    /// and Euler moments are physical and stay as they are.
    pub fn run_spring_scale(
        &self,
        baseline: &SpragGeometry,
        baseline_critical_speed_rad_s: f64,
    ) -> Result<f64, LiftoffError> {
        if !(baseline_critical_speed_rad_s.is_finite() && baseline_critical_speed_rad_s > 0.0) {
            return Err(LiftoffError::BadInput {
                name: "baseline_critical_speed_rad_s",
                value: baseline_critical_speed_rad_s,
            });
        }
        let b = self.sprag(baseline)?;
        Ok(
            baseline_critical_speed_rad_s.powi(2) * b.centrifugal_coefficient_kg_m2
                / b.spring_moment_n_m,
        )
    }

    /// The lift-off data of one type on the run's speed scale (see [`Self::run_spring_scale`]).
    pub fn sprag_on_run_scale(
        &self,
        sprag: &SpragGeometry,
        baseline: &SpragGeometry,
        baseline_critical_speed_rad_s: f64,
    ) -> Result<SpragLiftoff, LiftoffError> {
        let scale = self.run_spring_scale(baseline, baseline_critical_speed_rad_s)?;
        let mut s = self.sprag(sprag)?;
        s.spring_moment_n_m *= scale;
        Ok(s)
    }

    /// The lift-off data of one sprag type in the installed gap.
    pub fn sprag(&self, sprag: &SpragGeometry) -> Result<SpragLiftoff, LiftoffError> {
        let attitude = sprag.attitude_in_gap(self.installed_gap_m)?;
        let tilt = sprag.tilt_at_attitude(attitude);
        let length = self.length_m + sprag.difference_m;
        let mass = self.density_kg_m3 * length * self.width_m * self.thickness_m;
        let spring = self.baseline_spring_moment_n_m
            * (1.0 + (self.reference_tilt_rad - tilt) / self.spring_preload_deflection_rad);
        let gravity = self.baseline_gravity_moment_n_m * mass / self.baseline_mass_kg;
        let wedge = sprag.wedge(attitude);
        let (ri, ro) = (
            sprag.clutch.inner_race_radius_m,
            sprag.clutch.outer_race_radius_m,
        );
        let strut = (ri * ri + ro * ro - 2.0 * ri * ro * wedge.phi_rad.cos()).sqrt();
        let v = wedge.inner_wedge_angle_rad;
        let lever = strut * (v.sin() + self.kinetic_coefficient * v.cos());
        let inertia_g = mass * (length * length + self.thickness_m * self.thickness_m) / 12.0;
        Ok(SpragLiftoff {
            name: sprag.name.clone(),
            difference_m: sprag.difference_m,
            mass_kg: mass,
            installed_attitude_rad: attitude,
            installed_tilt_rad: tilt,
            spring_moment_n_m: spring,
            gravity_moment_n_m: gravity,
            centrifugal_coefficient_kg_m2: mass * self.centroid_radius_m * self.centrifugal_lever_m,
            euler_inertia_kg_m2: mass * self.centroid_radius_m * (ro - self.centroid_radius_m)
                - inertia_g,
            contact_lever_m: lever,
            inner_race_radius_m: ri,
            kinetic_coefficient: self.kinetic_coefficient,
        })
    }
}

/// Lift-off data of one sprag type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpragLiftoff {
    /// Type name.
    pub name: String,
    /// Wedge difference Δ (m).
    pub difference_m: f64,
    /// Sprag mass (kg).
    pub mass_kg: f64,
    /// Attitude in the installed gap (rad).
    pub installed_attitude_rad: f64,
    /// Body tilt in the installed gap (rad).
    pub installed_tilt_rad: f64,
    /// Spring moment M_T,k (N·m).
    pub spring_moment_n_m: f64,
    /// Gravity moment amplitude M_G,k (N·m).
    pub gravity_moment_n_m: f64,
    /// `m r_G L_c` (kg·m²): centrifugal moment per ω².
    pub centrifugal_coefficient_kg_m2: f64,
    /// `m r_G (R_o − r_G) − I_G` (kg·m²): energising moment per unit ring deceleration.
    pub euler_inertia_kg_m2: f64,
    /// Lever of the inner contact force about B, `|AB|(sin V + μ_k cos V)` (m).
    pub contact_lever_m: f64,
    /// Inner race radius (m), for the drag torque.
    pub inner_race_radius_m: f64,
    /// Kinetic friction μ_k (–).
    pub kinetic_coefficient: f64,
}

impl SpragLiftoff {
    /// Euler moment (N·m) at ring angular acceleration `ring_accel_rad_s2` (along the rotation;
    /// negative = decelerating, which energises).
    pub fn euler_moment_n_m(&self, ring_accel_rad_s2: f64) -> f64 {
        -ring_accel_rad_s2 * self.euler_inertia_kg_m2
    }

    /// Centrifugal moment `m ω² r_G L_c` (N·m).
    pub fn centrifugal_moment_n_m(&self, speed_rad_s: f64) -> f64 {
        self.centrifugal_coefficient_kg_m2 * speed_rad_s * speed_rad_s
    }

    /// Critical speed (rad/s) at gravity phase `gravity_factor` ∈ [−1, 1] and ring
    /// acceleration; 0 if the sprag is lifted even at rest.
    pub fn critical_speed_rad_s(&self, gravity_factor: f64, ring_accel_rad_s2: f64) -> f64 {
        let m = self.spring_moment_n_m
            + gravity_factor.clamp(-1.0, 1.0) * self.gravity_moment_n_m
            + self.euler_moment_n_m(ring_accel_rad_s2);
        if m > 0.0 {
            (m / self.centrifugal_coefficient_kg_m2).sqrt()
        } else {
            0.0
        }
    }

    /// Lift-off band over a revolution at ring acceleration `ring_accel_rad_s2`.
    pub fn band(&self, ring_accel_rad_s2: f64) -> LiftoffBand {
        LiftoffBand::new(
            self.critical_speed_rad_s(-1.0, ring_accel_rad_s2),
            self.critical_speed_rad_s(1.0, ring_accel_rad_s2),
        )
    }

    /// Inner contact normal force (N) in overrun at outer-ring speed `speed_rad_s`; 0 once
    /// lifted off.
    pub fn inner_contact_force_n(
        &self,
        speed_rad_s: f64,
        gravity_factor: f64,
        ring_accel_rad_s2: f64,
    ) -> f64 {
        let m = self.spring_moment_n_m
            + gravity_factor.clamp(-1.0, 1.0) * self.gravity_moment_n_m
            + self.euler_moment_n_m(ring_accel_rad_s2)
            - self.centrifugal_moment_n_m(speed_rad_s);
        (m / self.contact_lever_m).max(0.0)
    }

    /// Overrun drag torque of this sprag on the inner race, `μ_k N(ω) R_i` (N·m).
    pub fn drag_torque_n_m(
        &self,
        speed_rad_s: f64,
        gravity_factor: f64,
        ring_accel_rad_s2: f64,
    ) -> f64 {
        self.kinetic_coefficient
            * self.inner_contact_force_n(speed_rad_s, gravity_factor, ring_accel_rad_s2)
            * self.inner_race_radius_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{ClutchGeometry, ReferenceGeometry};

    fn setup() -> (ModelParams, ClutchGeometry) {
        (
            ModelParams::default(),
            ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap(),
        )
    }

    fn gap(c: &ClutchGeometry) -> f64 {
        // A gap ≈ 0.14 mm below the baseline limit height (the calibrated value is in statics).
        c.sprag("baseline", 0.0).unwrap().limit_height() - 0.14e-3
    }

    #[test]
    fn baseline_band_is_reproduced_exactly() {
        let (p, c) = setup();
        let base = c.sprag("baseline", 0.0).unwrap();
        let m = LiftoffModel::calibrate(&p, &base, gap(&c)).unwrap();
        let s = m.sprag(&base).unwrap();
        let b = s.band(0.0);
        assert!((b.min_rad_s / 1268.32 - 1.0).abs() < 1e-12, "{b:?}");
        assert!((b.max_rad_s / 1340.54 - 1.0).abs() < 1e-12, "{b:?}");
        // rpm: the study's Table 6 (12111.55–12801.28 rpm) within 0.01 %.
        assert!((b.min_rpm / 12111.55 - 1.0).abs() < 1e-4, "{b:?}");
        assert!((b.max_rpm / 12801.28 - 1.0).abs() < 1e-4, "{b:?}");
        // (ω_max/ω_min)² = (M_T+M_G)/(M_T−M_G).
        let r = (b.max_rad_s / b.min_rad_s).powi(2);
        let q = (s.spring_moment_n_m + s.gravity_moment_n_m)
            / (s.spring_moment_n_m - s.gravity_moment_n_m);
        assert!((r / q - 1.0).abs() < 1e-12);
        // Plausibility of the implied centroid lever: 2–5 mm.
        assert!(m.implied_gravity_lever_m > 2e-3 && m.implied_gravity_lever_m < 5e-3);
    }

    #[test]
    fn contact_force_vanishes_at_critical_speed_and_drag_follows() {
        let (p, c) = setup();
        let base = c.sprag("baseline", 0.0).unwrap();
        let s = LiftoffModel::calibrate(&p, &base, gap(&c))
            .unwrap()
            .sprag(&base)
            .unwrap();
        let w = s.critical_speed_rad_s(0.3, -50.0);
        assert!(s.inner_contact_force_n(w * 0.999, 0.3, -50.0) > 0.0);
        assert!(s.inner_contact_force_n(w * 1.0001, 0.3, -50.0) == 0.0);
        let n0 = s.inner_contact_force_n(0.0, 0.0, 0.0);
        assert!(
            (s.drag_torque_n_m(0.0, 0.0, 0.0) - 0.05 * n0 * s.inner_race_radius_m).abs() < 1e-15
        );
        // Deceleration energises: band rises.
        assert!(s.band(-1000.0).min_rad_s > s.band(0.0).min_rad_s);
    }

    #[test]
    fn liftoff_rises_monotonically_with_difference() {
        let (p, c) = setup();
        let base = c.sprag("baseline", 0.0).unwrap();
        let m = LiftoffModel::calibrate(&p, &base, gap(&c)).unwrap();
        let mut last = 0.0;
        for i in 0..=5 {
            let s = c.sprag("t", i as f64 * 0.005e-3).unwrap();
            let b = m.sprag(&s).unwrap().band(0.0);
            assert!(b.min_rad_s > last, "step {i}: {b:?}");
            last = b.min_rad_s;
        }
    }
}
