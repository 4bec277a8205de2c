//! `optimize statics STUDY [--json]`: statics and lift-off of every sprag type of a study.

use std::path::Path;

use anyhow::Result;

use workflow::shared;
use workflow::shared::statics::{TypeStaticsRow, statics_report};

/// `optimize statics STUDY`.
pub fn statics(path: &Path, json: bool) -> Result<u8> {
    let (_s, setup) = shared::setup(path)?;
    let v = statics_report(&setup)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(0);
    }
    println!("Statics of study `{}` ({})", v.study, v.units);
    println!(
        "design torque {:.3} N·m, required engagement torque {:.3} N·m, lift budget {:.4} mm, installed attitude {:.2}°",
        v.design_torque_n_m,
        v.required_engagement_torque_n_m,
        v.lift_budget_mm,
        v.installed_attitude_deg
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
    for t in &v.types {
        let failing: Vec<String> = t
            .constraints
            .iter()
            .filter(|(_, c)| !c.ok)
            .map(|(k, c)| format!("{k} ({:.4})", c.margin.unwrap_or(f64::NAN)))
            .collect();
        println!(
            "{:<9} {:>7.3} {:>7.4} {:>7.4} {:>9.2} {:>9.2} {:>8.4} {:>8.4} {:>7.4} {:>7.0} {:>7.0} {:>7.0} {:>5} {:>7.1}-{:<7.1} {:>7.1}-{:<7.1}  {}",
            t.name,
            t.difference_mm,
            t.inner_wedge_angle_deg,
            t.outer_wedge_angle_deg,
            t.inner_normal_force_n,
            t.outer_normal_force_n,
            t.lift_needed_mm,
            t.lift_available_mm,
            t.pce_margin,
            t.p0_inner_mpa,
            t.p0_outer_mpa,
            t.ring_total_stress_mpa,
            t.min_long_count
                .map(|n| n.to_string())
                .unwrap_or_else(|| "-".into()),
            t.liftoff_rad_s_min,
            t.liftoff_rad_s_max,
            t.run_liftoff_rad_s_min,
            t.run_liftoff_rad_s_max,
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
    let long: Vec<&TypeStaticsRow> = v.types.iter().filter(|t| t.difference_mm > 0.0).collect();
    print!("{:<9}", "n");
    for t in &long {
        print!(" {:>8}", t.name);
    }
    println!();
    for n in 1..=setup.study.clutch.sprag_count.min(8) {
        print!("{n:<9}");
        for t in &long {
            let c = t
                .long_only_capacity
                .get(n - 1)
                .map(|r| r.capacity_n_m)
                .unwrap_or(f64::NAN);
            print!(" {c:>8.3}");
        }
        println!();
    }
    println!("\nLift-off rise per 0.005 mm of wedge difference (model result, band minimum):");
    for r in &v.liftoff_rise {
        println!(
            "  {} -> {}: {:+.2} %",
            r.from, r.to, r.rise_percent_per_0_005_mm
        );
    }
    Ok(0)
}
