//! The statics of a study's sprag types as plain data: what `optimize statics` prints (table or
//! `--json`) and the report's statics table reads. It sits below the subcommands and the job,
//! which both read it (see the import order in ARCHITECTURE.md).

use std::collections::BTreeMap;

use optimizer::clutch::setup::ClutchSetup;
use serde::Serialize;

use super::units_note;
use crate::{Error, Result};

/// Statics of every type of a study: what `optimize statics --json` prints and the report's
/// statics table reads. Fields are declared in alphabetical order so that the JSON keys keep
/// the order of the untyped output this replaced; lengths in mm and angles in degrees, as the
/// names say.
#[derive(Debug, Clone, Serialize)]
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
    /// Tag of the study's unit reading.
    pub unit_reading: String,
    /// The unit reading, in words.
    pub units: String,
}

/// Race and cam radii (mm).
#[derive(Debug, Clone, Serialize)]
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
#[derive(Debug, Clone, Serialize)]
pub struct LiftoffRise {
    /// The shorter type.
    pub from: String,
    /// Rise of the band minimum, % per 0.005 mm of difference.
    pub rise_percent_per_0_005_mm: f64,
    /// The longer type.
    pub to: String,
}

/// One check of a single-type clutch.
#[derive(Debug, Clone, Serialize)]
pub struct CheckRow {
    /// What the check found.
    pub detail: String,
    /// Margin (> 0 passes); `None` (null) where not finite.
    pub margin: Option<f64>,
    /// Whether it passes.
    pub ok: bool,
}

/// Attitude, angles and forces of a sprag at the design torque.
#[derive(Debug, Clone, Serialize)]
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
#[derive(Debug, Clone, Serialize)]
pub struct CapacityJson {
    /// Torque (N·m).
    pub capacity_n_m: f64,
    /// Long sprag count.
    pub count: usize,
}

/// Statics of one sprag type (a single-type clutch of it at its limit state).
#[derive(Debug, Clone, Serialize)]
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

/// Statics of every type of a study (the `statics --json` shape).
pub fn statics_report(setup: &ClutchSetup) -> Result<StaticsReport> {
    let clutch = setup.clutch();
    let mut types = Vec::new();
    for entry in setup.catalog.types() {
        let st = constraints::statics::type_statics(&entry.sprag, clutch)
            .map_err(|e| Error::failed(format!("statics of type {}", entry.sprag.name), e))?;
        let long_only_capacity = if entry.is_long {
            constraints::statics::capacity_table(&entry.sprag, clutch)
                .map_err(|e| {
                    Error::failed(format!("capacity table of type {}", entry.sprag.name), e)
                })?
                .into_iter()
                .map(|r| CapacityJson {
                    capacity_n_m: r.capacity_n_m,
                    count: r.count,
                })
                .collect()
        } else {
            Vec::new()
        };
        let loaded = st.loaded.as_ref().map(|l| LoadedRow {
            attitude_deg: l.attitude_rad.to_degrees(),
            inner_normal_force_n: l.inner_normal_force_n,
            inner_wedge_angle_deg: l.inner_wedge_angle_rad.to_degrees(),
            lift_used_mm: l.lift_used_m * 1e3,
            outer_normal_force_n: l.outer_normal_force_n,
            outer_wedge_angle_deg: l.outer_wedge_angle_rad.to_degrees(),
        });
        let constraints = st
            .constraints
            .iter()
            .map(|(k, c)| {
                (
                    k.clone(),
                    CheckRow {
                        detail: c.detail.clone(),
                        margin: c.margin.is_finite().then_some(c.margin),
                        ok: c.ok,
                    },
                )
            })
            .collect();
        types.push(TypeStaticsRow {
            centre_corner_deg: entry.sprag.centre_corner_rad.to_degrees(),
            centre_distance_mm: entry.sprag.centre_distance_m * 1e3,
            constraints,
            design_torque_n_m: st.design_torque_n_m,
            difference_mm: st.difference_m * 1e3,
            inner_normal_force_n: st.limit_inner_normal_force_n,
            inner_wedge_angle_deg: st.limit_inner_wedge_angle_rad.to_degrees(),
            installed_attitude_deg: st.installed_attitude_rad.to_degrees(),
            lift_available_mm: st.lift_available_m * 1e3,
            lift_needed_mm: st.lift_needed_m * 1e3,
            liftoff_rad_s_max: st.liftoff_band.max_rad_s,
            liftoff_rad_s_min: st.liftoff_band.min_rad_s,
            liftoff_rpm_max: st.liftoff_band.max_rpm,
            liftoff_rpm_min: st.liftoff_band.min_rpm,
            limit_attitude_deg: st.limit_attitude_rad.to_degrees(),
            loaded,
            long_only_capacity,
            min_long_count: st.min_long_count,
            name: st.name.clone(),
            outer_normal_force_n: st.limit_outer_normal_force_n,
            outer_wedge_angle_deg: st.limit_outer_wedge_angle_rad.to_degrees(),
            p0_inner_mpa: st.inner_contact.peak_pressure_pa * 1e-6,
            p0_outer_mpa: st.outer_contact.peak_pressure_pa * 1e-6,
            pce_margin: st.pce_margin,
            reference_clearance_mm: st.reference_clearance_m * 1e3,
            ring_hoop_stress_mpa: st.ring_stress.outer_hoop_pa * 1e-6,
            ring_total_stress_mpa: st.ring_stress.outer_total_pa * 1e-6,
            run_liftoff_rad_s_max: entry.liftoff_band.max_rad_s,
            run_liftoff_rad_s_min: entry.liftoff_band.min_rad_s,
        });
    }
    // Lift-off rise per 0.005 mm of difference, from the model (not forced).
    let liftoff_rise = types
        .windows(2)
        .filter(|w| w[1].difference_mm > w[0].difference_mm)
        .map(|w| {
            let (a, b) = (&w[0], &w[1]);
            LiftoffRise {
                from: a.name.clone(),
                rise_percent_per_0_005_mm: 100.0
                    * ((b.liftoff_rad_s_min / a.liftoff_rad_s_min) - 1.0)
                    * 0.005
                    / (b.difference_mm - a.difference_mm),
                to: b.name.clone(),
            }
        })
        .collect();
    Ok(StaticsReport {
        design_torque_n_m: clutch.design_torque_n_m(),
        geometry_mm: GeometryMm {
            inner_cam_radius: setup.geometry.inner_cam_radius_m * 1e3,
            inner_race_radius: setup.geometry.inner_race_radius_m * 1e3,
            outer_cam_radius: setup.geometry.outer_cam_radius_m * 1e3,
            outer_race_radius: setup.geometry.outer_race_radius_m * 1e3,
        },
        installed_attitude_deg: clutch.installed_attitude_rad().to_degrees(),
        installed_gap_mm: clutch.installed_gap_m() * 1e3,
        lift_budget_mm: clutch.lift_budget_m() * 1e3,
        liftoff_rise,
        required_engagement_torque_n_m: clutch.params().load.required_engagement_torque_n_m,
        study: setup.study.name.clone(),
        types,
        unit_reading: setup.study.unit_reading.tag().to_string(),
        units: units_note(setup.study.unit_reading),
    })
}
