//! The statics of a study's sprag types, computed into the output schema's plain data
//! ([`reports::schema::statics`], re-exported here): what `optimize statics` prints (table or
//! `--json`) and the report's statics tables read. It sits below the subcommands and the job,
//! which both read it (see the import order in ARCHITECTURE.md).

use optimizer::clutch::setup::ClutchSetup;
pub use reports::schema::statics::{
    CapacityJson, CheckRow, GeometryMm, LiftoffRise, LoadedRow, StaticsReport, TypeStaticsRow,
};

use super::units_note;
use crate::{Error, Result};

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
        unit_reading: setup.study.unit_reading,
        units: units_note(setup.study.unit_reading),
    })
}
