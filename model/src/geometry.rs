//! Planar two-arc sprag geometry (PHYSICS.md §2).
//!
//! A sprag has an inner cam (radius `r_i`, centre O') touching the inner race (radius `R_i`)
//! and an outer cam (radius `r_o`, centre O) touching the outer race bore (radius `R_o`). The
//! cam centres are offset by `e = |O'O|`. Everything here is exact planar geometry (no
//! small-angle approximation), SI units (metres, radians).
//!
//! **Attitude.** With O' on the inner cam-centre circle `ρ_i = R_i + r_i`, write the O'→O
//! vector in the local (radial, tangential) frame at O' as `s = −e cos θ`, `t = e sin θ`. The
//! attitude `θ` fixes the radial height the sprag spans,
//! `H(θ) = |CO| + r_o − R_i` with `|CO| = sqrt(ρ_i² − 2 ρ_i e cos θ + e²)`, and the angle `φ`
//! at the clutch centre C between the inner contact A (on CO') and the outer contact B
//! (on CO): `tan φ = e sin θ / (ρ_i − e cos θ)`. The wedge angles follow from the triangle
//! C-A-B: `tan V = R_o sin φ / (R_o cos φ − R_i)`, `W = V − φ`, so `R_i sin V = R_o sin W`.
//!
//! **Limit attitude.** `φ` (hence `V`) is largest where `ρ_i cos θ = e`, i.e. where O'O is
//! perpendicular to CO; past it the sprag rolls over (the study's "PCE" / overload
//! deflection). This is within 0.6 mrad of the textbook θ = 90° and reproduces the study's
//! static table (its "cam centres on a common circle" state differs by O((e/ρ)³) ≈ 2e-5).
//!
//! **Unequal-length sprags.** A type with wedge difference Δ has the same cams and a longer
//! middle segment: its cam-centre offset has a constant lateral part `e_x` and an axial part
//! `e_y0 − Δ` (PHYSICS §2), so `e(Δ) = hypot(e_x, e_y0 − Δ)` and the centre corner
//! `γ(Δ) = atan((e_y0 − Δ)/e_x)`. In a phased cage every sprag has the same body tilt `α`;
//! the attitude of type k is then `θ_k = π/2 + α − γ_k`, so at one tilt a long sprag stands
//! taller by ≈ Δ and reaches its own limit ≈ Δ earlier in lift than a baseline sprag.
//!
//! **Reference geometry.** The race and cam radii are not printed by the study; they are
//! derived from its baseline static table ([`ReferenceGeometry`]): `R_o/R_i = sin V / sin W`,
//! the strut |AB| = sprag length fixes `R_i`, and at the limit `sin φ = e/ρ_i` fixes the
//! cam-centre circle. The table describes the loaded limit state; the kinematic radii used
//! for V and W are those loaded radii (race deformation, ~0.3 % of a radius, is carried only
//! in the radial take-up, not in the angles).

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

/// Errors for geometry that cannot exist.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    /// A length or angle that must be positive and finite is not.
    #[error("{name} must be positive and finite, got {value}")]
    NotPositive {
        /// Which quantity.
        name: &'static str,
        /// Its value (SI).
        value: f64,
    },
    /// The wedge angles do not describe a sprag (need 0 < W < V < 90°).
    #[error("wedge angles must satisfy 0 < W < V < 90 deg (V = {v_deg} deg, W = {w_deg} deg)")]
    BadWedgeAngles {
        /// Inner wedge angle (degrees).
        v_deg: f64,
        /// Outer wedge angle (degrees).
        w_deg: f64,
    },
    /// The derived cam radii are not positive: the sprag cannot be built.
    #[error("derived cam radii are not positive (r_i = {r_i_m} m, r_o = {r_o_m} m)")]
    ImpossibleCams {
        /// Inner cam radius (m).
        r_i_m: f64,
        /// Outer cam radius (m).
        r_o_m: f64,
    },
    /// The wedge difference makes the axial offset negative or the offset vanish.
    #[error("wedge difference {difference_m} m exceeds the axial cam-centre offset {axial_m} m")]
    DifferenceTooLarge {
        /// Wedge difference Δ (m).
        difference_m: f64,
        /// Baseline axial offset e_y0 (m).
        axial_m: f64,
    },
    /// The sprag cannot span the gap at any attitude up to its limit.
    #[error("sprag of type {type_name} cannot fit the gap {gap_m} m: it spans {min_m}..{max_m} m")]
    DoesNotFit {
        /// Sprag type name.
        type_name: String,
        /// Requested gap (m).
        gap_m: f64,
        /// Smallest height (θ = 0) (m).
        min_m: f64,
        /// Height at the limit attitude (m).
        max_m: f64,
    },
}

/// The study's baseline static table and sprag data from which the radii are derived.
///
/// All SI (radians, metres). Defaults are the study's values (reference/baseline.toml).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReferenceGeometry {
    /// Inner wedge angle V at the limit state (rad). Study: 3.6308°.
    pub limit_inner_wedge_angle_rad: f64,
    /// Outer wedge angle W at the limit state (rad). Study: 2.0745°.
    pub limit_outer_wedge_angle_rad: f64,
    /// Sprag length, taken as the strut length |AB| at the limit (m). Study: 6.100 mm.
    pub strut_length_m: f64,
    /// Lateral part e_x of the baseline cam-centre offset (m). 0.3213 mm reproduces Table 1.
    pub centre_offset_lateral_m: f64,
    /// Axial part e_y0 of the baseline cam-centre offset (m). 0.0416 mm reproduces Table 1.
    pub centre_offset_axial_m: f64,
}

impl Default for ReferenceGeometry {
    fn default() -> Self {
        Self {
            limit_inner_wedge_angle_rad: 3.6308_f64.to_radians(),
            limit_outer_wedge_angle_rad: 2.0745_f64.to_radians(),
            strut_length_m: 6.100e-3,
            centre_offset_lateral_m: 0.3213e-3,
            centre_offset_axial_m: 0.0416e-3,
        }
    }
}

/// Race and cam radii of the clutch (m), shared by every sprag type.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClutchGeometry {
    /// Inner race radius R_i (m).
    pub inner_race_radius_m: f64,
    /// Outer race bore radius R_o (m).
    pub outer_race_radius_m: f64,
    /// Inner cam radius r_i (m).
    pub inner_cam_radius_m: f64,
    /// Outer cam radius r_o (m).
    pub outer_cam_radius_m: f64,
    /// Lateral cam-centre offset e_x (m), common to all types.
    pub centre_offset_lateral_m: f64,
    /// Axial cam-centre offset of the baseline sprag e_y0 (m); a type with difference Δ has e_y0 − Δ.
    pub centre_offset_axial_m: f64,
}

fn positive(name: &'static str, value: f64) -> Result<f64, GeometryError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(GeometryError::NotPositive { name, value })
    }
}

impl ClutchGeometry {
    /// Derives the radii from the study's baseline table (see the module docs).
    ///
    /// The cam radii are chosen so that the *baseline* sprag spans exactly the kinematic gap
    /// `R_o − R_i` at its limit attitude; [`crate::statics`] then places the installed gap below
    /// that by the lift budget.
    pub fn from_reference(reference: &ReferenceGeometry) -> Result<Self, GeometryError> {
        let v = positive(
            "limit inner wedge angle",
            reference.limit_inner_wedge_angle_rad,
        )?;
        let w = positive(
            "limit outer wedge angle",
            reference.limit_outer_wedge_angle_rad,
        )?;
        let strut = positive("strut length", reference.strut_length_m)?;
        let ex = positive("lateral centre offset", reference.centre_offset_lateral_m)?;
        let ey = positive("axial centre offset", reference.centre_offset_axial_m)?;
        if w >= v || v >= FRAC_PI_2 {
            return Err(GeometryError::BadWedgeAngles {
                v_deg: v.to_degrees(),
                w_deg: w.to_degrees(),
            });
        }
        let ratio = v.sin() / w.sin();
        let phi = v - w;
        let r_inner = strut / (1.0 + ratio * ratio - 2.0 * ratio * phi.cos()).sqrt();
        let r_outer = ratio * r_inner;
        let e = ex.hypot(ey);
        // At the limit attitude sin φ = e / ρ_i and |CO| = sqrt(ρ_i² − e²).
        let rho_i = e / phi.sin();
        let cam_inner = rho_i - r_inner;
        let cam_outer = r_outer - (rho_i * rho_i - e * e).sqrt();
        if !(cam_inner > 0.0 && cam_outer > 0.0) {
            return Err(GeometryError::ImpossibleCams {
                r_i_m: cam_inner,
                r_o_m: cam_outer,
            });
        }
        Ok(Self {
            inner_race_radius_m: r_inner,
            outer_race_radius_m: r_outer,
            inner_cam_radius_m: cam_inner,
            outer_cam_radius_m: cam_outer,
            centre_offset_lateral_m: ex,
            centre_offset_axial_m: ey,
        })
    }

    /// Checks every radius is positive and the cams fit between the races.
    pub fn validate(&self) -> Result<(), GeometryError> {
        positive("inner race radius", self.inner_race_radius_m)?;
        positive("outer race radius", self.outer_race_radius_m)?;
        positive("inner cam radius", self.inner_cam_radius_m)?;
        positive("outer cam radius", self.outer_cam_radius_m)?;
        positive("lateral centre offset", self.centre_offset_lateral_m)?;
        positive("axial centre offset", self.centre_offset_axial_m)?;
        if self.outer_race_radius_m <= self.inner_race_radius_m {
            return Err(GeometryError::NotPositive {
                name: "race gap (outer minus inner race radius)",
                value: self.outer_race_radius_m - self.inner_race_radius_m,
            });
        }
        Ok(())
    }

    /// Kinematic race gap `R_o − R_i` (m).
    pub fn kinematic_gap_m(&self) -> f64 {
        self.outer_race_radius_m - self.inner_race_radius_m
    }

    /// Rolling ratio `K_g = r_i/R_i + r_o/R_o`: relative race rotation per unit sprag rotation.
    pub fn rolling_ratio(&self) -> f64 {
        self.inner_cam_radius_m / self.inner_race_radius_m
            + self.outer_cam_radius_m / self.outer_race_radius_m
    }

    /// Geometry of one sprag type with wedge difference `difference_m` (Δ, m).
    pub fn sprag(&self, name: &str, difference_m: f64) -> Result<SpragGeometry, GeometryError> {
        if !difference_m.is_finite() || difference_m < 0.0 {
            return Err(GeometryError::NotPositive {
                name: "wedge difference",
                value: difference_m,
            });
        }
        let axial = self.centre_offset_axial_m - difference_m;
        if axial <= 0.0 {
            return Err(GeometryError::DifferenceTooLarge {
                difference_m,
                axial_m: self.centre_offset_axial_m,
            });
        }
        Ok(SpragGeometry {
            name: name.to_string(),
            difference_m,
            clutch: *self,
            centre_distance_m: self.centre_offset_lateral_m.hypot(axial),
            centre_corner_rad: (axial / self.centre_offset_lateral_m).atan(),
        })
    }
}

/// Wedge angles and related quantities at one attitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WedgeState {
    /// Attitude θ (rad).
    pub attitude_rad: f64,
    /// Angle φ at the clutch centre between the contacts (rad).
    pub phi_rad: f64,
    /// Inner wedge angle V (rad).
    pub inner_wedge_angle_rad: f64,
    /// Outer wedge angle W (rad).
    pub outer_wedge_angle_rad: f64,
    /// Radial height spanned H (m).
    pub height_m: f64,
}

/// The contact kinematics of a sprag at one attitude ([`SpragGeometry::contact_state`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactState {
    /// Radial height spanned H (m).
    pub height_m: f64,
    /// Lift rate dH/dθ (m/rad).
    pub lift_rate_m_per_rad: f64,
    /// Tangent of the inner wedge angle, tan V.
    pub tan_inner_wedge: f64,
}

/// One sprag type in a given clutch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpragGeometry {
    /// Type name ("baseline", "A", …).
    pub name: String,
    /// Wedge difference Δ (m).
    pub difference_m: f64,
    /// The clutch radii.
    pub clutch: ClutchGeometry,
    /// Cam-centre distance e (m).
    pub centre_distance_m: f64,
    /// Centre corner γ = atan((e_y0 − Δ)/e_x) (rad).
    pub centre_corner_rad: f64,
}

impl SpragGeometry {
    fn rho_i(&self) -> f64 {
        self.clutch.inner_race_radius_m + self.clutch.inner_cam_radius_m
    }

    /// Distance |CO| from the clutch centre to the outer cam centre at attitude θ (m).
    fn outer_centre_radius(&self, attitude_rad: f64) -> f64 {
        let (rho, e) = (self.rho_i(), self.centre_distance_m);
        (rho * rho - 2.0 * rho * e * attitude_rad.cos() + e * e).sqrt()
    }

    /// Radial height spanned at attitude θ: `H = |CO| + r_o − R_i` (m).
    pub fn height(&self, attitude_rad: f64) -> f64 {
        self.outer_centre_radius(attitude_rad) + self.clutch.outer_cam_radius_m
            - self.clutch.inner_race_radius_m
    }

    /// Lift rate dH/dθ (m/rad).
    pub fn lift_rate(&self, attitude_rad: f64) -> f64 {
        let (rho, e) = (self.rho_i(), self.centre_distance_m);
        rho * e * attitude_rad.sin() / self.outer_centre_radius(attitude_rad)
    }

    /// Height, lift rate and tan V at attitude θ from one `sin_cos` and one square root:
    /// the engine's per-evaluation contact kinematics.
    ///
    /// `H` and `dH/dθ` are bit-identical to [`Self::height`] and [`Self::lift_rate`]. tan V
    /// is [`Self::wedge`]'s `inner_wedge_angle_rad.tan()` without its two `atan2` and the
    /// `tan`: with `R = |CO|`, `sin φ = e sin θ / R` and `cos φ = (ρ_i − e cos θ)/R`, so
    /// `tan V = r_o sin φ / (r_o cos φ − R_i) = r_o e sin θ / (r_o (ρ_i − e cos θ) − R_i R)`
    /// (equal to rounding; V is a few degrees, so the denominator is far from zero).
    pub fn contact_state(&self, attitude_rad: f64) -> ContactState {
        let (rho, e) = (self.rho_i(), self.centre_distance_m);
        let (s, c) = attitude_rad.sin_cos();
        let r = (rho * rho - 2.0 * rho * e * c + e * e).sqrt();
        let (ri, ro) = (
            self.clutch.inner_race_radius_m,
            self.clutch.outer_race_radius_m,
        );
        ContactState {
            height_m: r + self.clutch.outer_cam_radius_m - ri,
            lift_rate_m_per_rad: rho * e * s / r,
            tan_inner_wedge: ro * e * s / (ro * (rho - e * c) - ri * r),
        }
    }

    /// Height and lift rate at attitude θ, bit-identical to [`Self::height`] and
    /// [`Self::lift_rate`], from one `sin_cos` and one square root.
    fn height_and_lift_rate(&self, attitude_rad: f64) -> (f64, f64) {
        let (rho, e) = (self.rho_i(), self.centre_distance_m);
        let (s, c) = attitude_rad.sin_cos();
        let r = (rho * rho - 2.0 * rho * e * c + e * e).sqrt();
        (
            r + self.clutch.outer_cam_radius_m - self.clutch.inner_race_radius_m,
            rho * e * s / r,
        )
    }

    /// Limit attitude θ_lim where φ and V peak: `cos θ_lim = e / ρ_i` (rad).
    pub fn limit_attitude(&self) -> f64 {
        (self.centre_distance_m / self.rho_i()).acos()
    }

    /// Height at the limit attitude (m).
    pub fn limit_height(&self) -> f64 {
        self.height(self.limit_attitude())
    }

    /// Wedge angles at attitude θ.
    pub fn wedge(&self, attitude_rad: f64) -> WedgeState {
        let (rho, e) = (self.rho_i(), self.centre_distance_m);
        let phi = (e * attitude_rad.sin()).atan2(rho - e * attitude_rad.cos());
        let (ri, ro) = (
            self.clutch.inner_race_radius_m,
            self.clutch.outer_race_radius_m,
        );
        let v = (ro * phi.sin()).atan2(ro * phi.cos() - ri);
        WedgeState {
            attitude_rad,
            phi_rad: phi,
            inner_wedge_angle_rad: v,
            outer_wedge_angle_rad: v - phi,
            height_m: self.height(attitude_rad),
        }
    }

    /// Attitude at which the sprag spans `gap_m`, searched on [0, θ_lim] (H rises monotonically there).
    pub fn attitude_in_gap(&self, gap_m: f64) -> Result<f64, GeometryError> {
        let lim = self.limit_attitude();
        let (lo_h, hi_h) = (self.height(0.0), self.height(lim));
        if !gap_m.is_finite() || gap_m < lo_h || gap_m > hi_h {
            return Err(GeometryError::DoesNotFit {
                type_name: self.name.clone(),
                gap_m,
                min_m: lo_h,
                max_m: hi_h,
            });
        }
        // H(θ) is smooth and monotone on [0, θ_lim]: Newton safeguarded by bisection.
        let (mut lo, mut hi) = (0.0, lim);
        let mut x = 0.5 * (lo + hi);
        for _ in 0..100 {
            let (h, d) = self.height_and_lift_rate(x);
            let f = h - gap_m;
            if f > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let newton = x - f / d;
            x = if d > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (hi - lo) < 1e-15 || f.abs() < 1e-16 {
                break;
            }
        }
        Ok(x)
    }

    /// Attitude of this type at the common (phased-cage) body tilt `tilt_rad`: θ = π/2 + α − γ.
    pub fn attitude_at_tilt(&self, tilt_rad: f64) -> f64 {
        FRAC_PI_2 + tilt_rad - self.centre_corner_rad
    }

    /// Body tilt α of this type at attitude θ (inverse of [`Self::attitude_at_tilt`]).
    pub fn tilt_at_attitude(&self, attitude_rad: f64) -> f64 {
        attitude_rad - FRAC_PI_2 + self.centre_corner_rad
    }

    /// Relative race rotation per unit of attitude while rolling at both contacts,
    /// `dθ_rel/dθ`, defined by virtual work so that `dH/dθ_rel = R_i tan V` exactly.
    ///
    /// The textbook rolling ratio [`ClutchGeometry::rolling_ratio`] `K_g` agrees with it to
    /// O(e/ρ) (≈ 0.1 % here); the exact form keeps the engine's energy balance consistent
    /// with the statics.
    pub fn race_rotation_per_attitude(&self, attitude_rad: f64) -> f64 {
        let v = self.wedge(attitude_rad).inner_wedge_angle_rad;
        self.lift_rate(attitude_rad) / (self.clutch.inner_race_radius_m * v.tan())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clutch() -> ClutchGeometry {
        ClutchGeometry::from_reference(&ReferenceGeometry::default()).unwrap()
    }

    #[test]
    fn derived_radii_match_physics_brief() {
        let c = clutch();
        assert!((c.inner_race_radius_m * 1e3 - 8.14).abs() < 0.02);
        assert!((c.outer_race_radius_m * 1e3 - 14.24).abs() < 0.03);
        assert!((c.inner_cam_radius_m * 1e3 - 3.79).abs() < 0.02);
        assert!((c.outer_cam_radius_m * 1e3 - 2.31).abs() < 0.03);
    }

    #[test]
    fn baseline_limit_angles_reproduce_table() {
        let s = clutch().sprag("baseline", 0.0).unwrap();
        let w = s.wedge(s.limit_attitude());
        let v_deg = w.inner_wedge_angle_rad.to_degrees();
        let w_deg = w.outer_wedge_angle_rad.to_degrees();
        assert!((v_deg / 3.6308 - 1.0).abs() < 1e-3, "V = {v_deg}");
        assert!((w_deg / 2.0745 - 1.0).abs() < 1e-3, "W = {w_deg}");
    }

    #[test]
    fn type_table_centre_distances() {
        let c = clutch();
        for (d_mm, e_mm, corner_deg) in [
            (0.005, 0.3233, 6.50),
            (0.010, 0.3228, 5.62),
            (0.015, 0.3224, 4.74),
            (0.020, 0.3221, 3.85),
            (0.025, 0.3218, 2.96),
        ] {
            let s = c.sprag("t", d_mm * 1e-3).unwrap();
            assert!((s.centre_distance_m * 1e3 - e_mm).abs() < 1e-4);
            assert!((s.centre_corner_rad.to_degrees() - corner_deg).abs() < 0.01);
        }
    }

    #[test]
    fn the_fused_contact_state_matches_the_separate_functions() {
        for (name, diff) in [("baseline", 0.0), ("E", 0.025e-3)] {
            let s = clutch().sprag(name, diff).unwrap();
            let mut th = 0.2;
            while th < s.limit_attitude() {
                let c = s.contact_state(th);
                assert_eq!(
                    c.height_m.to_bits(),
                    s.height(th).to_bits(),
                    "{name} H at {th}"
                );
                assert_eq!(
                    c.lift_rate_m_per_rad.to_bits(),
                    s.lift_rate(th).to_bits(),
                    "{name} dH/dθ at {th}"
                );
                let tan_v = s.wedge(th).inner_wedge_angle_rad.tan();
                assert!(
                    (c.tan_inner_wedge / tan_v - 1.0).abs() < 1e-13,
                    "{name} tan V at {th}: fused {} against {tan_v}",
                    c.tan_inner_wedge
                );
                th += 0.01;
            }
        }
    }

    #[test]
    fn identities_hold() {
        let s = clutch().sprag("baseline", 0.0).unwrap();
        let (ri, ro) = (s.clutch.inner_race_radius_m, s.clutch.outer_race_radius_m);
        for th in [0.8, 1.0, 1.2, 1.4, s.limit_attitude()] {
            let w = s.wedge(th);
            let lhs = ri * w.inner_wedge_angle_rad.sin();
            let rhs = ro * w.outer_wedge_angle_rad.sin();
            assert!((lhs / rhs - 1.0).abs() < 1e-12);
            assert!((w.inner_wedge_angle_rad - w.outer_wedge_angle_rad - w.phi_rad).abs() < 1e-15);
            let h = 1e-6;
            let fd = (s.height(th + h) - s.height(th - h)) / (2.0 * h);
            assert!((fd / s.lift_rate(th) - 1.0).abs() < 1e-7);
        }
    }

    #[test]
    fn long_sprag_is_taller_at_common_tilt() {
        let c = clutch();
        let base = c.sprag("baseline", 0.0).unwrap();
        let long = c.sprag("E", 0.025e-3).unwrap();
        let tilt = base.tilt_at_attitude(1.2);
        let dh =
            long.height(long.attitude_at_tilt(tilt)) - base.height(base.attitude_at_tilt(tilt));
        assert!((dh / 0.025e-3 - 1.0).abs() < 0.1, "dh = {dh}");
    }

    #[test]
    fn attitude_in_gap_inverts_height() {
        let s = clutch().sprag("A", 0.005e-3).unwrap();
        let th = 1.17;
        let g = s.height(th);
        assert!((s.attitude_in_gap(g).unwrap() - th).abs() < 1e-10);
        assert!(s.attitude_in_gap(1.0).is_err());
    }
}
