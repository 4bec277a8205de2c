//! The statics of a study's sprag types as plain data, owned once: what `optimize statics
//! --json` prints and what the report's statics and lift-off tables and plot read
//! ([`crate::ReportInput::statics`]). `workflow::shared::statics` fills it. Lengths in mm,
//! angles in degrees, forces in N, stresses in MPa, speeds in rad/s or rpm, as the names say.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Statics of every type of a study: what `optimize statics --json` prints and the report's
/// statics table reads. Fields are declared in alphabetical order so that the JSON keys keep
/// the order of the untyped output this replaced; lengths in mm and angles in degrees, as the
/// names say.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticsReport {
    /// Design torque T_d (N·m).
    pub design_torque_n_m: f64,
    /// Race and cam radii (mm).
    pub geometry_mm: GeometryMm,
    /// Installed attitude of the baseline sprag (°).
    pub installed_attitude_deg: f64,
    /// Installed radial gap (mm).
    pub installed_gap_mm: f64,
    /// Lift budget of the baseline (mm).
    pub lift_budget_mm: f64,
    /// Lift-off rise between consecutive types, per 0.005 mm of difference (model result).
    pub liftoff_rise: Vec<LiftoffRise>,
    /// Required engagement torque T_req (N·m).
    pub required_engagement_torque_n_m: f64,
    /// Study name.
    pub study: String,
    /// Every sprag type, in catalogue order.
    pub types: Vec<TypeStaticsRow>,
    /// The study's unit reading (`"rad"` or `"deg"`).
    pub unit_reading: optimizer::study::UnitReading,
    /// The unit reading, in words.
    pub units: String,
}

/// Race and cam radii (mm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeometryMm {
    /// Inner cam radius.
    pub inner_cam_radius: f64,
    /// Inner race radius.
    pub inner_race_radius: f64,
    /// Outer cam radius.
    pub outer_cam_radius: f64,
    /// Outer race radius.
    pub outer_race_radius: f64,
}

/// Lift-off rise from one type to the next.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LiftoffRise {
    /// The shorter type.
    pub from: String,
    /// Rise of the band minimum, % per 0.005 mm of difference.
    pub rise_percent_per_0_005_mm: f64,
    /// The longer type.
    pub to: String,
}

/// One check of a single-type clutch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckRow {
    /// What the check found.
    pub detail: String,
    /// Margin (> 0 passes); `None` (null) where not finite.
    pub margin: Option<f64>,
    /// Whether it passes.
    pub ok: bool,
}

/// Attitude, angles and forces of a sprag at the design torque.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadedRow {
    /// Attitude (°).
    pub attitude_deg: f64,
    /// Inner normal force (N).
    pub inner_normal_force_n: f64,
    /// Inner wedge angle V (°).
    pub inner_wedge_angle_deg: f64,
    /// Lift used (mm).
    pub lift_used_mm: f64,
    /// Outer normal force (N).
    pub outer_normal_force_n: f64,
    /// Outer wedge angle W (°).
    pub outer_wedge_angle_deg: f64,
}

/// Torque `count` long sprags carry alone at their limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CapacityJson {
    /// Torque (N·m).
    pub capacity_n_m: f64,
    /// Long sprag count.
    pub count: usize,
}

/// Statics of one sprag type (a single-type clutch of it at its limit state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TypeStaticsRow {
    /// Centre corner γ (°).
    pub centre_corner_deg: f64,
    /// Centre distance (mm).
    pub centre_distance_mm: f64,
    /// Checks by name.
    pub constraints: BTreeMap<String, CheckRow>,
    /// Design torque (N·m).
    pub design_torque_n_m: f64,
    /// Wedge difference Δ (mm).
    pub difference_mm: f64,
    /// Inner normal force at the limit (N).
    pub inner_normal_force_n: f64,
    /// Inner wedge angle V at the limit (°).
    pub inner_wedge_angle_deg: f64,
    /// Installed attitude (°).
    pub installed_attitude_deg: f64,
    /// Lift available (mm).
    pub lift_available_mm: f64,
    /// Lift needed (mm).
    pub lift_needed_mm: f64,
    /// Top of the lift-off band on the study's lift-off-table scale (rad/s).
    pub liftoff_rad_s_max: f64,
    /// Bottom of that band (rad/s).
    pub liftoff_rad_s_min: f64,
    /// Top of that band (rpm).
    pub liftoff_rpm_max: f64,
    /// Bottom of that band (rpm).
    pub liftoff_rpm_min: f64,
    /// Limit attitude (°).
    pub limit_attitude_deg: f64,
    /// At the design torque, if the type carries it.
    pub loaded: Option<LoadedRow>,
    /// Long-only capacity table (long types; empty for the baseline).
    pub long_only_capacity: Vec<CapacityJson>,
    /// Minimum count of this type that carries T_req alone (long types).
    pub min_long_count: Option<usize>,
    /// Type name.
    pub name: String,
    /// Outer normal force at the limit (N).
    pub outer_normal_force_n: f64,
    /// Outer wedge angle W at the limit (°).
    pub outer_wedge_angle_deg: f64,
    /// Peak Hertz pressure, inner contact (MPa).
    pub p0_inner_mpa: f64,
    /// Peak Hertz pressure, outer contact (MPa).
    pub p0_outer_mpa: f64,
    /// PCE margin.
    pub pce_margin: f64,
    /// Clearance to the tallest at the reference tilt (mm).
    pub reference_clearance_mm: f64,
    /// Outer ring hoop stress (MPa).
    pub ring_hoop_stress_mpa: f64,
    /// Outer ring total stress (MPa).
    pub ring_total_stress_mpa: f64,
    /// Top of the lift-off band on the engagement run's speed scale (rad/s).
    pub run_liftoff_rad_s_max: f64,
    /// Bottom of that band (rad/s).
    pub run_liftoff_rad_s_min: f64,
}
