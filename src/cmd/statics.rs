//! `optimize statics STUDY [--json]`: statics and lift-off of every sprag type of a study.

use std::path::Path;

use anyhow::{Context, Result};
use optimizer::clutch::setup::ClutchSetup;

use crate::shared::{self, finite_or_null, units_note};

/// Statics of every type of a study as JSON values (the `statics --json` shape).
pub fn statics_json(setup: &ClutchSetup) -> Result<serde_json::Value> {
    let clutch = setup.clutch();
    let mut types = Vec::new();
    for entry in setup.catalog.types() {
        let st = constraints::statics::type_statics(&entry.sprag, clutch)
            .with_context(|| format!("statics of type {}", entry.sprag.name))?;
        let capacity = if entry.is_long {
            constraints::statics::capacity_table(&entry.sprag, clutch)?
                .into_iter()
                .map(|r| serde_json::json!({"count": r.count, "capacity_n_m": r.capacity_n_m}))
                .collect()
        } else {
            Vec::new()
        };
        let loaded = st.loaded.as_ref().map(|l| {
            serde_json::json!({
                "attitude_deg": l.attitude_rad.to_degrees(),
                "inner_wedge_angle_deg": l.inner_wedge_angle_rad.to_degrees(),
                "outer_wedge_angle_deg": l.outer_wedge_angle_rad.to_degrees(),
                "inner_normal_force_n": l.inner_normal_force_n,
                "outer_normal_force_n": l.outer_normal_force_n,
                "lift_used_mm": l.lift_used_m * 1e3,
            })
        });
        let constraints: serde_json::Map<String, serde_json::Value> = st
            .constraints
            .iter()
            .map(|(k, c)| {
                (
                    k.clone(),
                    serde_json::json!({"ok": c.ok, "margin": finite_or_null(c.margin), "detail": c.detail}),
                )
            })
            .collect();
        types.push(serde_json::json!({
            "name": st.name,
            "difference_mm": st.difference_m * 1e3,
            "centre_distance_mm": entry.sprag.centre_distance_m * 1e3,
            "centre_corner_deg": entry.sprag.centre_corner_rad.to_degrees(),
            "limit_attitude_deg": st.limit_attitude_rad.to_degrees(),
            "inner_wedge_angle_deg": st.limit_inner_wedge_angle_rad.to_degrees(),
            "outer_wedge_angle_deg": st.limit_outer_wedge_angle_rad.to_degrees(),
            "design_torque_n_m": st.design_torque_n_m,
            "inner_normal_force_n": st.limit_inner_normal_force_n,
            "outer_normal_force_n": st.limit_outer_normal_force_n,
            "installed_attitude_deg": st.installed_attitude_rad.to_degrees(),
            "loaded": loaded,
            "lift_needed_mm": st.lift_needed_m * 1e3,
            "lift_available_mm": st.lift_available_m * 1e3,
            "pce_margin": st.pce_margin,
            "reference_clearance_mm": st.reference_clearance_m * 1e3,
            "p0_inner_mpa": st.inner_contact.peak_pressure_pa * 1e-6,
            "p0_outer_mpa": st.outer_contact.peak_pressure_pa * 1e-6,
            "ring_hoop_stress_mpa": st.ring_stress.outer_hoop_pa * 1e-6,
            "ring_total_stress_mpa": st.ring_stress.outer_total_pa * 1e-6,
            "min_long_count": st.min_long_count,
            "long_only_capacity": capacity,
            "liftoff_rad_s_min": st.liftoff_band.min_rad_s,
            "liftoff_rad_s_max": st.liftoff_band.max_rad_s,
            "liftoff_rpm_min": st.liftoff_band.min_rpm,
            "liftoff_rpm_max": st.liftoff_band.max_rpm,
            "run_liftoff_rad_s_min": entry.liftoff_band.min_rad_s,
            "run_liftoff_rad_s_max": entry.liftoff_band.max_rad_s,
            "constraints": constraints,
        }));
    }
    // Lift-off rise per 0.005 mm of difference, from the model (not forced).
    let mut rises = Vec::new();
    for w in types.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let (da, db) = (
            a["difference_mm"].as_f64().unwrap_or(0.0),
            b["difference_mm"].as_f64().unwrap_or(0.0),
        );
        let (la, lb) = (
            a["liftoff_rad_s_min"].as_f64().unwrap_or(f64::NAN),
            b["liftoff_rad_s_min"].as_f64().unwrap_or(f64::NAN),
        );
        if db > da {
            rises.push(serde_json::json!({
                "from": a["name"], "to": b["name"],
                "rise_percent_per_0_005_mm": 100.0 * ((lb / la) - 1.0) * 0.005 / (db - da),
            }));
        }
    }
    Ok(serde_json::json!({
        "study": setup.study.name,
        "units": units_note(setup.study.unit_reading),
        "unit_reading": setup.study.unit_reading.tag(),
        "design_torque_n_m": clutch.design_torque_n_m(),
        "required_engagement_torque_n_m": clutch.params().load.required_engagement_torque_n_m,
        "lift_budget_mm": clutch.lift_budget_m() * 1e3,
        "installed_gap_mm": clutch.installed_gap_m() * 1e3,
        "installed_attitude_deg": clutch.installed_attitude_rad().to_degrees(),
        "geometry_mm": {
            "inner_race_radius": setup.geometry.inner_race_radius_m * 1e3,
            "outer_race_radius": setup.geometry.outer_race_radius_m * 1e3,
            "inner_cam_radius": setup.geometry.inner_cam_radius_m * 1e3,
            "outer_cam_radius": setup.geometry.outer_cam_radius_m * 1e3,
        },
        "types": types,
        "liftoff_rise": rises,
    }))
}

/// `optimize statics STUDY`.
pub fn statics(path: &Path, json: bool) -> Result<u8> {
    let (_s, setup) = shared::setup(path)?;
    let v = statics_json(&setup)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(0);
    }
    println!(
        "Statics of study `{}` ({})",
        setup.study.name,
        v["units"].as_str().unwrap_or("")
    );
    println!(
        "design torque {:.3} N·m, required engagement torque {:.3} N·m, lift budget {:.4} mm, installed attitude {:.2}°",
        v["design_torque_n_m"].as_f64().unwrap_or(f64::NAN),
        v["required_engagement_torque_n_m"]
            .as_f64()
            .unwrap_or(f64::NAN),
        v["lift_budget_mm"].as_f64().unwrap_or(f64::NAN),
        v["installed_attitude_deg"].as_f64().unwrap_or(f64::NAN)
    );
    println!(
        "{:<9} {:>7} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8} {:>7} {:>7} {:>7} {:>7} {:>5} {:>15} {:>15}  failing checks",
        "type",
        "Δ mm",
        "V °",
        "W °",
        "N_i N",
        "N_o N",
        "need mm",
        "avail mm",
        "PCE",
        "p0i MPa",
        "p0o MPa",
        "ring MPa",
        "min n",
        "lift-off rad/s",
        "run-scale rad/s"
    );
    let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
    for t in v["types"].as_array().into_iter().flatten() {
        let failing: Vec<String> = t["constraints"]
            .as_object()
            .into_iter()
            .flatten()
            .filter(|(_, c)| c["ok"] == serde_json::json!(false))
            .map(|(k, c)| format!("{k} ({:.4})", f(&c["margin"])))
            .collect();
        println!(
            "{:<9} {:>7.3} {:>7.4} {:>7.4} {:>9.2} {:>9.2} {:>8.4} {:>8.4} {:>7.4} {:>7.0} {:>7.0} {:>7.0} {:>5} {:>7.1}-{:<7.1} {:>7.1}-{:<7.1}  {}",
            t["name"].as_str().unwrap_or(""),
            f(&t["difference_mm"]),
            f(&t["inner_wedge_angle_deg"]),
            f(&t["outer_wedge_angle_deg"]),
            f(&t["inner_normal_force_n"]),
            f(&t["outer_normal_force_n"]),
            f(&t["lift_needed_mm"]),
            f(&t["lift_available_mm"]),
            f(&t["pce_margin"]),
            f(&t["p0_inner_mpa"]),
            f(&t["p0_outer_mpa"]),
            f(&t["ring_total_stress_mpa"]),
            t["min_long_count"]
                .as_u64()
                .map(|n| n.to_string())
                .unwrap_or_else(|| "-".into()),
            f(&t["liftoff_rad_s_min"]),
            f(&t["liftoff_rad_s_max"]),
            f(&t["run_liftoff_rad_s_min"]),
            f(&t["run_liftoff_rad_s_max"]),
            if failing.is_empty() {
                "none".to_string()
            } else {
                failing.join(", ")
            }
        );
    }
    println!(
        "(lift-off: the moment balance on the study's lift-off-table scale, and on the engagement run's scale that the engine and the wear check use — README \"Speed scale\")"
    );
    println!(
        "(checks of a single-type clutch of each type at the design torque, the study's limit state: a long type reaches its limit just before T_d because its V_lim is smaller; designs are checked at the required engagement torque and the engagement run's loads)"
    );
    println!("\nLong-only capacity (N·m carried by n long sprags alone at their limit attitude):");
    let long: Vec<&serde_json::Value> = v["types"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|t| f(&t["difference_mm"]) > 0.0)
        .collect();
    print!("{:<9}", "n");
    for t in &long {
        print!(" {:>8}", t["name"].as_str().unwrap_or(""));
    }
    println!();
    for n in 1..=setup.study.clutch.sprag_count.min(8) {
        print!("{n:<9}");
        for t in &long {
            let c = t["long_only_capacity"]
                .as_array()
                .and_then(|a| a.get(n - 1))
                .map(|r| f(&r["capacity_n_m"]))
                .unwrap_or(f64::NAN);
            print!(" {c:>8.3}");
        }
        println!();
    }
    println!("\nLift-off rise per 0.005 mm of wedge difference (model result, band minimum):");
    for r in v["liftoff_rise"].as_array().into_iter().flatten() {
        println!(
            "  {} -> {}: {:+.2} %",
            r["from"].as_str().unwrap_or(""),
            r["to"].as_str().unwrap_or(""),
            f(&r["rise_percent_per_0_005_mm"])
        );
    }
    Ok(0)
}
