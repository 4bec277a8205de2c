//! `optimize statics --json` on the bundled study: regression checks of values the model is
//! built from, and checks of the physics it must show.
//!
//! Regression checks (they cannot validate the model: the geometry is derived from the
//! study's baseline static table and the lift-off balance is calibrated to its band, so these
//! values are inputs or fitted exactly; they fail when a change breaks that derivation):
//!
//! * every type carries the keys of the documented JSON shape;
//! * baseline V, W, N_i, N_o within 0.1 % of the study's static table
//!   (`studies/reference/baseline.toml`, a verbatim copy of the project's reference data), the
//!   lift-off band within 1 % of the study's theoretical band.
//!
//! Physics (results of the model, not inputs):
//!
//! * lift-off rises monotonically with Δ, and the human table prints the rise per step;
//! * the minimum long count never falls as Δ grows, 3 E cannot carry the required torque, and
//!   the counts rise when the required torque rises and fall when it falls.
//!
//! The study's own counts (A–C 4, D–E 5) are printed next to the computed ones, not asserted:
//! they are a prediction of the model that it does not fully reproduce (README, "Required
//! engagement torque and the minimum long counts").

use std::fs;
use std::path::Path;

use crate::common::*;

fn reference() -> toml::Table {
    let path = repo()
        .join("studies")
        .join("reference")
        .join("baseline.toml");
    fs::read_to_string(&path)
        .expect("read studies/reference/baseline.toml")
        .parse()
        .expect("reference is TOML")
}

fn statics_json(dir: &Path, study: &Path) -> serde_json::Value {
    let run = optimize(dir, ["statics", &study.display().to_string(), "--json"]);
    run.expect_code(0);
    serde_json::from_str(&run.stdout)
        .unwrap_or_else(|e| panic!("statics --json prints JSON ({e}):\n{}", run.stdout))
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("`{key}` is a number in {v}"))
}

fn counts(v: &serde_json::Value) -> Vec<(String, Option<u64>)> {
    v["types"]
        .as_array()
        .unwrap()
        .iter()
        .skip(1)
        .map(|t| {
            (
                t["name"].as_str().unwrap().to_string(),
                t["min_long_count"].as_u64(),
            )
        })
        .collect()
}

/// The bundled study (and its include) copied into `dir`, with the required torque scaled.
fn study_with_required_torque(dir: &Path, factor: f64) -> std::path::PathBuf {
    let studies = dir.join(format!("studies_{factor}"));
    copy_dir(&repo().join("studies"), &studies);
    let t = required_torque(dir, &study());
    let text = with_required_torque(&study_text(), t * factor);
    let path = studies.join("slow_connect.toml");
    fs::write(&path, text).unwrap();
    path
}

#[test]
fn regression_json_shape_and_baseline_inputs_reproduced() {
    let dir = work_dir("statics_baseline");
    let v = statics_json(&dir, &study());
    let types = v["types"].as_array().expect("types is an array");
    let names: Vec<&str> = types.iter().map(|t| t["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["baseline", "A", "B", "C", "D", "E"]);
    for t in types {
        for key in [
            "difference_mm",
            "inner_wedge_angle_deg",
            "outer_wedge_angle_deg",
            "inner_normal_force_n",
            "outer_normal_force_n",
            "lift_needed_mm",
            "lift_available_mm",
            "pce_margin",
            "p0_inner_mpa",
            "p0_outer_mpa",
            "ring_hoop_stress_mpa",
            "liftoff_rpm_min",
            "liftoff_rpm_max",
        ] {
            num(t, key);
        }
        // The loaded state at T_d exists unless that single-type clutch passes its limit
        // there (the long types do, by 0.2–0.6 %), and then the PCE check says so.
        if t["loaded"].is_null() {
            assert_eq!(t["constraints"]["pce"]["ok"], false, "{}", t["name"]);
        } else {
            for key in [
                "attitude_deg",
                "inner_wedge_angle_deg",
                "outer_wedge_angle_deg",
                "inner_normal_force_n",
                "outer_normal_force_n",
            ] {
                num(&t["loaded"], key);
            }
        }
        assert!(t.get("min_long_count").is_some());
        let checks = t["constraints"].as_object().expect("constraints object");
        for name in [
            "angle",
            "lift",
            "pce",
            "strength_hertz",
            "strength_ring",
            "wear",
        ] {
            assert!(checks[name]["ok"].is_boolean(), "{name}");
            num(&checks[name], "margin");
        }
    }
    let r = reference();
    let table = r["baseline"]["statics"].as_table().unwrap();
    let base = &types[0];
    assert!(base["min_long_count"].is_null());
    for (json_key, ref_key) in [
        ("inner_wedge_angle_deg", "inner_wedge_angle_deg"),
        ("outer_wedge_angle_deg", "outer_wedge_angle_deg"),
        ("inner_normal_force_n", "inner_normal_force_N"),
        ("outer_normal_force_n", "outer_normal_force_N"),
    ] {
        let want = table[ref_key].as_float().unwrap();
        let got = num(base, json_key);
        assert!(
            (got / want - 1.0).abs() < 1e-3,
            "{json_key}: model {got} vs study {want}"
        );
    }
    let band = r["baseline"]["liftoff"]["theory_band_rpm"]
        .as_array()
        .unwrap();
    for (key, want) in [("liftoff_rpm_min", &band[0]), ("liftoff_rpm_max", &band[1])] {
        let want = want.as_float().unwrap();
        let got = num(base, key);
        assert!((got / want - 1.0).abs() < 0.01, "{key}: {got} vs {want}");
    }
}

#[test]
fn liftoff_rises_with_the_wedge_difference_and_the_rise_is_printed() {
    let dir = work_dir("statics_liftoff");
    let v = statics_json(&dir, &study());
    let mins: Vec<f64> = v["types"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| num(t, "liftoff_rpm_min"))
        .collect();
    assert!(mins.windows(2).all(|w| w[1] > w[0]), "{mins:?}");
    let run = optimize(&dir, ["statics", &study().display().to_string()]);
    run.expect_code(0);
    assert!(
        run.stdout.contains("Lift-off rise per 0.005 mm"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("D -> E: +"), "{}", run.stdout);
}

#[test]
fn minimum_long_counts_follow_the_physics() {
    let dir = work_dir("statics_counts");
    let v = statics_json(&dir, &study());
    let computed = counts(&v);
    let r = reference();
    let study_counts = r["validation"]["min_long_count"].as_table().unwrap();
    for (name, n) in &computed {
        eprintln!(
            "type {name}: computed minimum long count {n:?}, the study's {}",
            study_counts[name.as_str()]
        );
    }
    // Every type has a count and it never falls as Δ grows (less lift left per long sprag).
    let n: Vec<u64> = computed.iter().map(|(_, n)| n.expect("a count")).collect();
    assert!(n.windows(2).all(|w| w[1] >= w[0]), "{computed:?}");
    // "3 E cannot transmit torque".
    assert!(n[4] > 3, "{computed:?}");

    // The count rises with the required torque and falls with it. The counts are steps (the
    // capacity of n long sprags jumps where ring bending between few loads stops dominating),
    // so the factors are chosen to cross at least one step either way for every type.
    let higher = statics_json(&dir, &study_with_required_torque(&dir, 2.0));
    let lower = statics_json(&dir, &study_with_required_torque(&dir, 0.25));
    for ((mid, hi), lo) in computed.iter().zip(counts(&higher)).zip(counts(&lower)) {
        let (m, h, l) = (mid.1.unwrap(), hi.1.unwrap(), lo.1.unwrap());
        assert!(h > m && l < m, "{}: {l} < {m} < {h} expected", mid.0);
    }
}
