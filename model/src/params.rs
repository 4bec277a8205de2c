//! Material and model parameters of the statics, compliance and lift-off models.
//!
//! Every quantity is SI (metres, newtons, pascals, kilograms, radians, seconds) unless its
//! key name says otherwise (`_deg`). Each field's doc gives its unit, its default and where
//! the value comes from:
//!
//! - **study**: printed in Zhu et al., Appl. Sci. 2023, 13, 11718 (reference/baseline.toml);
//! - **derived**: computed from study values with the relations of PHYSICS.md;
//! - **handbook**: a typical handbook value for the named material (no datasheet of the exact
//!   heat lot is available to us);
//! - **assumed**: not given by the study; a documented engineering assumption to revisit;
//! - **calibrated**: the value is fitted elsewhere (here: only the lift-off spring and
//!   gravity moments, see [`crate::liftoff`]).
//!
//! The structs deserialize with `deny_unknown_fields` (a misspelt key is an error) and
//! `default` (a missing key takes the documented default). [`ModelParams::validate`]
//! returns *every* problem found, not only the first.

#![warn(missing_docs)]

use serde::{Deserialize, Serialize};

/// The study's inner tangential force per sprag at the design torque, `F_t = N_i tan V` at the
/// limit attitude (N). Study Table 3 (5900.70 N × tan 3.6308°); the design torque is
/// `T_d = n R_i F_t` ≈ 45.66 N·m.
pub const STUDY_INNER_TANGENTIAL_FORCE_N: f64 = 374.43;

/// The source study's long sprag types (Table 1): name and wedge difference Δ (m). The tool
/// reads its types from the study file; this list serves tests and examples.
pub const STUDY_LONG_TYPES: [(&str, f64); 5] = [
    ("A", 0.005e-3),
    ("B", 0.010e-3),
    ("C", 0.015e-3),
    ("D", 0.020e-3),
    ("E", 0.025e-3),
];

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

/// One problem found by a `validate()`: the dotted key and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamProblem {
    /// Dotted key path, e.g. `rings.outer_ring_outer_radius_m`.
    pub key: String,
    /// Human-readable description of the problem.
    pub message: String,
}

/// All problems found in a parameter set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid model parameters: {}", format_problems(.problems))]
pub struct InvalidParams {
    /// Every problem found (never empty).
    pub problems: Vec<ParamProblem>,
}

fn format_problems(problems: &[ParamProblem]) -> String {
    problems
        .iter()
        .map(|p| format!("{}: {}", p.key, p.message))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Collects parameter problems under a key prefix.
#[derive(Debug, Default)]
struct Problems {
    list: Vec<ParamProblem>,
}

impl Problems {
    fn push(&mut self, key: String, message: String) {
        self.list.push(ParamProblem { key, message });
    }

    fn positive(&mut self, prefix: &str, name: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.push(
                format!("{prefix}.{name}"),
                format!("must be positive and finite, got {value}"),
            );
        }
    }

    fn non_negative(&mut self, prefix: &str, name: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.push(
                format!("{prefix}.{name}"),
                format!("must be finite and not negative, got {value}"),
            );
        }
    }

    fn check(&mut self, ok: bool, prefix: &str, name: &str, message: String) {
        if !ok {
            self.push(format!("{prefix}.{name}"), message);
        }
    }
}

/// Isotropic linear-elastic material.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Young's modulus E (Pa).
    pub youngs_modulus_pa: f64,
    /// Poisson's ratio ν (–); must lie in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density_kg_m3: f64,
}

impl Material {
    /// GCr15 through-hardened bearing steel (the sprags; AISI 52100 class).
    /// Handbook values: E = 208 GPa (GCr15/52100 handbooks give ≈ 201–210 GPa), ν = 0.30,
    /// ρ = 7810 kg/m³.
    pub const GCR15: Material = Material {
        youngs_modulus_pa: 208e9,
        poisson_ratio: 0.30,
        density_kg_m3: 7810.0,
    };

    /// 16Cr3NiWMoVNbE carburizing aero bearing steel (the races). No datasheet value is
    /// available to us; assumed typical of Cr–Ni–Mo–V alloy steels: E = 206 GPa, ν = 0.30,
    /// ρ = 7800 kg/m³.
    pub const RACE_16CR3NIWMOVNBE: Material = Material {
        youngs_modulus_pa: 206e9,
        poisson_ratio: 0.30,
        density_kg_m3: 7800.0,
    };

    /// Plane-strain modulus factor `(1 − ν²)/E` (1/Pa).
    pub fn compliance_per_pa(&self) -> f64 {
        (1.0 - self.poisson_ratio * self.poisson_ratio) / self.youngs_modulus_pa
    }

    fn validate_into(&self, prefix: &str, p: &mut Problems) {
        p.positive(prefix, "youngs_modulus_pa", self.youngs_modulus_pa);
        p.positive(prefix, "density_kg_m3", self.density_kg_m3);
        p.check(
            self.poisson_ratio.is_finite() && self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5,
            prefix,
            "poisson_ratio",
            format!("must lie in (-1, 0.5), got {}", self.poisson_ratio),
        );
    }
}

/// Materials of the races and the sprags (study: races 16Cr3NiWMoVNbE, sprags GCr15).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialParams {
    /// Inner and outer race material. Default [`Material::RACE_16CR3NIWMOVNBE`].
    pub races: Material,
    /// Sprag material. Default [`Material::GCR15`].
    pub sprags: Material,
}

impl Default for MaterialParams {
    fn default() -> Self {
        Self {
            races: Material::RACE_16CR3NIWMOVNBE,
            sprags: Material::GCR15,
        }
    }
}

/// Sprag count and the sprag body dimensions the compliance and lift-off models need.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClutchParams {
    /// Number of sprags n (–). Default 15 (study).
    pub sprag_count: usize,
    /// Sprag width = axial contact length L of both line contacts (m). Default 4.54 mm (study).
    pub sprag_width_m: f64,
    /// Sprag length (m), used for the sprag mass and inertia. Default 6.100 mm (study); a
    /// long type is longer by its wedge difference Δ.
    pub sprag_length_m: f64,
    /// Mean (effective) circumferential thickness of the sprag body (m). Default 3.0 mm
    /// (assumed: the study gives no cross-section; 15 sprags fill ~91–97 % of a ≈ 4.7 mm pitch
    /// at their widest, and the waisted body averages less). Used for the strut compression
    /// area `width × thickness` and the sprag mass `ρ × length × width × thickness`.
    pub sprag_mean_thickness_m: f64,
}

impl Default for ClutchParams {
    fn default() -> Self {
        Self {
            sprag_count: 15,
            sprag_width_m: 4.54e-3,
            sprag_length_m: 6.100e-3,
            sprag_mean_thickness_m: 3.0e-3,
        }
    }
}

/// The ring sizes the study does not print.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RingParams {
    /// Outer radius of the outer ring (m). Default 20 mm (assumed: a 5.8 mm thick ring over
    /// the 14.22 mm bore, usual proportions for an aviation freewheel).
    pub outer_ring_outer_radius_m: f64,
    /// Bore radius of the inner ring (m); 0 means a solid inner shaft. Default 4 mm (assumed:
    /// an 8 mm shaft seat inside the 8.13 mm race radius).
    pub inner_ring_bore_radius_m: f64,
    /// Axial width of both rings over which the sprag loads spread (m). Default 4.54 mm =
    /// sprag width (assumed, conservative: a wider ring carries the line loads over a width
    /// that grows only with depth, so the full ring width would understate the deformation).
    pub ring_width_m: f64,
}

impl Default for RingParams {
    fn default() -> Self {
        Self {
            outer_ring_outer_radius_m: 20e-3,
            inner_ring_bore_radius_m: 4e-3,
            ring_width_m: 4.54e-3,
        }
    }
}

/// Which line-contact approach formula the compliance chain uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ApproachModel {
    /// Palmgren's empirical steel line contact: δ = 3.84e-5 N^0.9 / L^0.8 (mm, N, mm).
    #[default]
    Palmgren,
    /// Johnson's two-cylinder formula (Contact Mechanics eq. 5.36), with the elastic
    /// constants of both bodies.
    Johnson,
}

/// Contact-model choices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContactParams {
    /// Approach formula used in the chain. Default `palmgren` (decision of the team; both are
    /// always reported).
    pub approach_model: ApproachModel,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            approach_model: ApproachModel::Palmgren,
        }
    }
}

/// Loads and speeds of the static checks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadParams {
    /// Inner tangential force per sprag at the design torque (N). Default 374.43 N (study:
    /// `N_i tan V` of Table 3); the design torque is `T_d = n R_i F_t` ≈ 45.66 N·m.
    pub design_inner_tangential_force_n: f64,
    /// Torque the long sprags must carry alone at first engagement, one quantity for the
    /// clutch (N·m). Default 15.83 N·m: the load torque T_L of the calibrated baseline
    /// engagement (`studies/calibration/baseline_fit.toml`, fitted on baseline data only) —
    /// the long sprags must at least hold the output's resistance by themselves. The study
    /// does not state the torque behind its minimum long-sprag counts; a study file declares
    /// its own value (`[constraints] required_engagement_torque_n_m`).
    pub required_engagement_torque_n_m: f64,
    /// Ring speed during the static checks (rad/s), for centrifugal ring growth. Default 0
    /// (assumed: the study's table is a static rating; its engagement speed is ambiguous,
    /// PHYSICS §6; at 1300 rad/s the net growth is only ≈ 0.2 µm).
    pub engagement_speed_rad_s: f64,
}

impl Default for LoadParams {
    fn default() -> Self {
        Self {
            design_inner_tangential_force_n: STUDY_INNER_TANGENTIAL_FORCE_N,
            required_engagement_torque_n_m: 15.83,
            engagement_speed_rad_s: 0.0,
        }
    }
}

/// Friction at the sprag–race contacts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrictionParams {
    /// Static friction coefficient μ_s for the gripping check (–). Default 0.10 (handbook:
    /// lubricated hardened steel 0.08–0.11, PHYSICS §3).
    pub static_coefficient: f64,
    /// Safety factor on grip, `tan V ≤ μ_s / SF` (–). Default 1.25 (design-guide practice
    /// 1.2–1.3, PHYSICS §3).
    pub grip_safety_factor: f64,
    /// Kinetic (sliding) friction coefficient μ_k for overrun drag (–). Default 0.05
    /// (assumed: lubricated steel in boundary/mixed film, typically 0.03–0.08).
    pub kinetic_coefficient: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        Self {
            static_coefficient: 0.10,
            grip_safety_factor: 1.25,
            kinetic_coefficient: 0.05,
        }
    }
}

/// Allowable stresses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrengthParams {
    /// Nominal allowable Hertz peak pressure (Pa). Default 4200 MPa (PHYSICS §3, hardened
    /// bearing steel); reported as a second margin.
    pub hertz_nominal_pa: f64,
    /// Maximum allowable Hertz peak pressure (Pa). Default 4600 MPa (PHYSICS §3). Governs the
    /// checks at the design torque (the study's limit state) and at peak dynamic torque.
    pub hertz_max_pa: f64,
    /// Allowable ring stress, Lamé hoop + ring bending at the outer-ring bore (Pa). Default
    /// 1000 MPa (assumed: ≈ 0.75–0.8 of the core yield of aero carburizing bearing steels,
    /// core UTS ≈ 1200–1400 MPa; no 16Cr3NiWMoVNbE datasheet available; revisit).
    pub ring_allowable_pa: f64,
}

impl Default for StrengthParams {
    fn default() -> Self {
        Self {
            hertz_nominal_pa: 4200e6,
            hertz_max_pa: 4600e6,
            ring_allowable_pa: 1000e6,
        }
    }
}

/// Which edge of a lift-off band the wear check compares with the rated overrun speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WearBasis {
    /// Band minimum (gravity helping): the sprag lifts off at least over part of each
    /// revolution below the rated speed. The team's decision (default).
    #[default]
    BandMin,
    /// Band maximum (gravity opposing): lifted over the whole revolution. Stricter.
    BandMax,
}

/// Which sprags the wear check holds to lifting off below the rated overrun speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WearScope {
    /// Every type present: no sprag may rub at rated overrun. Default.
    #[default]
    All,
    /// The shortest type present only: the longer sprags keep inner-race contact at rated
    /// overrun by design (the slow-connect idea) and their rubbing is reported, not checked.
    Short,
}

/// Centrifugal lift-off model (PHYSICS §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiftoffParams {
    /// Lever L_c of the centrifugal force about the outer contact (m). Default 30 µm (assumed,
    /// "tens of µm", PHYSICS §4; with the calibrated moments it implies a centroid-to-outer-
    /// contact distance |BG| ≈ 3.2 mm ≈ half the sprag length, a plausibility check).
    pub centrifugal_lever_m: f64,
    /// Preload deflection of the energising spring at the baseline's installed tilt (deg).
    /// A type sitting at a lower body tilt in the same gap deflects the spring more:
    /// `M_T,k = M_T0 (1 + (α_0 − α_k)/α_spring)`. Default 20° (assumed: ribbon springs of
    /// sprag clutches are typically preloaded 15–30°).
    pub spring_preload_deflection_deg: f64,
    /// Lift-off band of the baseline clutch the moments are calibrated to (rad/s), [min, max].
    /// Default [1268.32, 1340.54] (study Table 6/8: printed "rpm" in Table 8, really rad/s,
    /// PHYSICS §6).
    pub reference_band_rad_s: [f64; 2],
    /// Rated overrun speed of the clutch (rad/s) for the wear check. Default 2000 rad/s
    /// (assumed: the study's overrun drive speed read as rad/s, PHYSICS §6; set it per study).
    pub rated_overrun_speed_rad_s: f64,
    /// Band edge compared with the rated overrun speed. Default `band_min`.
    pub wear_basis: WearBasis,
    /// Which sprags the wear check applies to. Default `all`.
    pub wear_scope: WearScope,
}

impl Default for LiftoffParams {
    fn default() -> Self {
        Self {
            centrifugal_lever_m: 30e-6,
            spring_preload_deflection_deg: 20.0,
            reference_band_rad_s: [1268.32, 1340.54],
            rated_overrun_speed_rad_s: 2000.0,
            wear_basis: WearBasis::BandMin,
            wear_scope: WearScope::All,
        }
    }
}

impl LiftoffParams {
    /// Spring preload deflection α_spring (rad).
    pub fn spring_preload_deflection_rad(&self) -> f64 {
        self.spring_preload_deflection_deg.to_radians()
    }
}

/// All parameters of the statics, compliance and lift-off models.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelParams {
    /// Sprag count and body dimensions.
    pub clutch: ClutchParams,
    /// Race and sprag materials.
    pub materials: MaterialParams,
    /// Ring sizes not given by the study.
    pub rings: RingParams,
    /// Contact-model choice.
    pub contact: ContactParams,
    /// Design and required torques, speed of the static checks.
    pub load: LoadParams,
    /// Friction coefficients and grip safety factor.
    pub friction: FrictionParams,
    /// Allowable stresses.
    pub strength: StrengthParams,
    /// Lift-off model.
    pub liftoff: LiftoffParams,
}

impl ModelParams {
    /// Checks every parameter (finite, positive, physically possible) and returns all
    /// problems found. Geometry-dependent checks (e.g. the inner bore below the race radius)
    /// are done where the geometry is known ([`crate::compliance::ComplianceChain::new`]).
    pub fn validate(&self) -> Result<(), InvalidParams> {
        let mut p = Problems::default();
        let c = &self.clutch;
        p.check(
            c.sprag_count >= 1,
            "clutch",
            "sprag_count",
            format!("must be at least 1, got {}", c.sprag_count),
        );
        p.positive("clutch", "sprag_width_m", c.sprag_width_m);
        p.positive("clutch", "sprag_length_m", c.sprag_length_m);
        p.positive("clutch", "sprag_mean_thickness_m", c.sprag_mean_thickness_m);

        self.materials
            .races
            .validate_into("materials.races", &mut p);
        self.materials
            .sprags
            .validate_into("materials.sprags", &mut p);

        let r = &self.rings;
        p.positive(
            "rings",
            "outer_ring_outer_radius_m",
            r.outer_ring_outer_radius_m,
        );
        p.non_negative(
            "rings",
            "inner_ring_bore_radius_m",
            r.inner_ring_bore_radius_m,
        );
        p.positive("rings", "ring_width_m", r.ring_width_m);

        let l = &self.load;
        p.positive(
            "load",
            "design_inner_tangential_force_n",
            l.design_inner_tangential_force_n,
        );
        p.positive(
            "load",
            "required_engagement_torque_n_m",
            l.required_engagement_torque_n_m,
        );
        p.non_negative("load", "engagement_speed_rad_s", l.engagement_speed_rad_s);

        let f = &self.friction;
        p.positive("friction", "static_coefficient", f.static_coefficient);
        p.positive("friction", "grip_safety_factor", f.grip_safety_factor);
        p.non_negative("friction", "kinetic_coefficient", f.kinetic_coefficient);

        let s = &self.strength;
        p.positive("strength", "hertz_nominal_pa", s.hertz_nominal_pa);
        p.positive("strength", "hertz_max_pa", s.hertz_max_pa);
        p.positive("strength", "ring_allowable_pa", s.ring_allowable_pa);
        if s.hertz_nominal_pa.is_finite()
            && s.hertz_max_pa.is_finite()
            && s.hertz_nominal_pa > s.hertz_max_pa
        {
            p.push(
                "strength.hertz_nominal_pa".into(),
                format!(
                    "nominal allowable {} Pa exceeds the maximum allowable {} Pa",
                    s.hertz_nominal_pa, s.hertz_max_pa
                ),
            );
        }

        let o = &self.liftoff;
        p.positive("liftoff", "centrifugal_lever_m", o.centrifugal_lever_m);
        p.positive(
            "liftoff",
            "spring_preload_deflection_deg",
            o.spring_preload_deflection_deg,
        );
        p.positive(
            "liftoff",
            "rated_overrun_speed_rad_s",
            o.rated_overrun_speed_rad_s,
        );
        let [lo, hi] = o.reference_band_rad_s;
        p.check(
            lo.is_finite() && hi.is_finite() && lo > 0.0 && hi > lo,
            "liftoff",
            "reference_band_rad_s",
            format!("must be [min, max] with 0 < min < max, got [{lo}, {hi}]"),
        );

        if p.list.is_empty() {
            Ok(())
        } else {
            Err(InvalidParams { problems: p.list })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ModelParams::default().validate().unwrap();
    }

    #[test]
    fn validate_reports_every_problem() {
        let mut p = ModelParams::default();
        p.clutch.sprag_count = 0;
        p.materials.races.poisson_ratio = 0.7;
        p.rings.ring_width_m = f64::NAN;
        p.strength.hertz_nominal_pa = 5000e6;
        p.liftoff.reference_band_rad_s = [1300.0, 1200.0];
        let err = p.validate().unwrap_err();
        let keys: Vec<_> = err.problems.iter().map(|q| q.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "clutch.sprag_count",
                "materials.races.poisson_ratio",
                "rings.ring_width_m",
                "strength.hertz_nominal_pa",
                "liftoff.reference_band_rad_s"
            ]
        );
        assert!(err.to_string().contains("ring_width_m"));
    }

    #[test]
    fn default_required_torque_is_below_the_design_torque() {
        // T_d = 15 × R_i × F_t with R_i = 8.130336 mm (geometry derived from the study table).
        let td = 15.0 * 8.130_335_5e-3 * STUDY_INNER_TANGENTIAL_FORCE_N;
        let p = LoadParams::default();
        assert!(p.required_engagement_torque_n_m > 0.0 && p.required_engagement_torque_n_m < td);
    }
}
