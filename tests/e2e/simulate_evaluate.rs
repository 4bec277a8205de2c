//! `optimize simulate` and `optimize evaluate` on the bundled study.
//!
//! * `simulate --design 6E --json` prints the documented keys; a design with too few long
//!   sprags (`3E`) is reported as failed with a reason naming `min_long_count`.
//! * `--trace f.csv` / `--trace f.parquet` write the time history; every column name carries
//!   its unit; the Parquet file holds the same columns.
//! * A bad SPEC (or trace extension) exits 2 with a message, never a panic.
//! * `evaluate` answers 3 JSON lines with 3 JSON lines, the same numbers as `simulate`, and a
//!   second call reads the simulated designs from the cache (`"source": "cache"`).

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

use optimizer::evaluator::Source;
use workflow::single::{EvaluateAnswer, EvaluateLine};

use crate::common::*;

#[test]
fn simulate_json_has_the_documented_keys() {
    let dir = work_dir("simulate_json");
    let declared: toml::Table = study_text().parse().unwrap();
    // The documented keys, as a user's script sees them (a typed read would accept a missing
    // optional key as null).
    let raw = optimize(
        &dir,
        [
            "simulate",
            &study().display().to_string(),
            "--design",
            "6E",
            "--json",
        ],
    );
    raw.expect_code(0);
    let keys: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&raw.stdout).expect("simulate --json prints one object");
    for k in [
        "design",
        "unit_reading",
        "engaged",
        "failed",
        "reason",
        "failure",
        "metrics",
        "sprags",
        "solver",
        "wall_time_ms",
    ] {
        assert!(keys.contains_key(k), "simulate --json has `{k}`");
    }
    let v = simulate_json(&dir, &study(), "6E");
    assert_eq!(v.design, "6E");
    assert_eq!(
        Some(v.unit_reading.tag()),
        declared["study"]["unit_reading"].as_str()
    );
    assert!(v.engaged);
    assert!(!v.failed, "{:?}", v.reason);
    assert_eq!(v.reason, None);
    assert_eq!(v.failure, None);
    assert_eq!(v.run_status, Some(model::engine::RunStatus::Engaged));
    let m = v.metrics.as_ref().expect("a run has metrics");
    for (k, x) in [
        ("response_time_s", m.response_time_s),
        ("engagement_time_s", m.engagement_time_s),
        ("peak_outer_accel_rad_s2", Some(m.peak_outer_accel_rad_s2)),
        (
            "max_speed_difference_rad_s",
            Some(m.max_speed_difference_rad_s),
        ),
    ] {
        assert!(
            x.is_some_and(|x| x.is_finite() && x > 0.0),
            "metrics.{k} = {x:?}"
        );
    }
    let sprags = v.sprags.as_ref().expect("a run has its sprags");
    let count = declared["clutch"]["sprag_count"].as_integer().unwrap() as usize;
    assert_eq!(sprags.len(), count, "one entry per sprag");
    let long = sprags.iter().filter(|s| s.type_name == "E").count();
    assert_eq!(long, 6, "6E has six type-E sprags");
    let solver = v.solver.expect("a run has solver counts");
    assert!(solver.steps > 0, "{solver:?}");
    assert!(v.wall_time_ms >= 0.0);

    // Too few long sprags to carry the required torque: infeasible by a constraint, not a
    // failed run.
    let f = simulate_json(&dir, &study(), "3E");
    assert!(f.failed);
    let reason = f.reason.expect("a reason");
    assert!(reason.contains("min_long_count"), "{reason}");
    assert!(!f.constraints["min_long_count"].ok);
    assert_eq!(f.failure, None, "the run itself did not fail");
}

#[test]
fn traces_carry_units_in_csv_and_parquet() {
    let dir = work_dir("simulate_trace");
    let mut tables = Vec::new();
    for ext in ["csv", "parquet"] {
        let file = dir.join(format!("trace.{ext}"));
        let run = optimize(
            &dir,
            [
                "simulate",
                &study().display().to_string(),
                "--design",
                "6E",
                "--trace",
                &file.display().to_string(),
            ],
        );
        run.expect_code(0);
        assert!(file.is_file(), "{} written", file.display());
        tables.push(file);
    }
    let csv = Csv::read(&tables[0]);
    // Units: SI, named by the suffix; the per-sprag state codes are dimensionless codes.
    const UNITS: [&str; 6] = ["_s", "_rad_s", "_rad_s2", "_rad", "_n_m", "_n"];
    for h in &csv.header {
        assert!(
            UNITS.iter().any(|u| h.ends_with(u)) || h.ends_with("_state_code"),
            "column `{h}` names its unit"
        );
    }
    assert_eq!(csv.header[0], "t_s");
    assert!(csv.rows.len() > 10, "a time history, not a point");
    let t: Vec<f64> = csv
        .column("t_s")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(t.windows(2).all(|w| w[1] >= w[0]), "time is non-decreasing");
    for row in &csv.rows {
        for v in row {
            assert!(
                v.parse::<f64>().is_ok_and(f64::is_finite),
                "`{v}` is a finite number"
            );
        }
    }
    let declared: toml::Table = study_text().parse().unwrap();
    let n = declared["clutch"]["sprag_count"].as_integer().unwrap() as usize;
    assert_eq!(
        csv.header
            .iter()
            .filter(|h| h.ends_with("_normal_force_n"))
            .count(),
        n,
        "per-sprag forces"
    );

    // Parquet: a real Parquet file whose schema has the same column names.
    assert!(is_parquet(&tables[1]));
    let bytes = std::fs::read(&tables[1]).unwrap();
    for h in &csv.header {
        assert!(
            bytes.windows(h.len()).any(|w| w == h.as_bytes()),
            "column `{h}` in the Parquet schema"
        );
    }
}

#[test]
fn bad_specs_exit_2_with_a_message() {
    let dir = work_dir("simulate_bad");
    let s = study().display().to_string();
    for spec in ["7Q", "E@99", "E@1,1", "", "X@1+E@2"] {
        let run = optimize(&dir, ["simulate", &s, "--design", spec]);
        run.expect_code(2);
        assert!(
            run.stderr.contains("design") && run.stderr.contains(&format!("`{spec}`")),
            "the message names the SPEC `{spec}`:\n{}",
            run.stderr
        );
    }
    let run = optimize(
        &dir,
        [
            "simulate",
            &s,
            "--design",
            "6E",
            "--trace",
            &dir.join("trace.txt").display().to_string(),
        ],
    );
    run.expect_code(2);
    assert!(
        run.stderr.contains(".csv") && run.stderr.contains(".parquet"),
        "{}",
        run.stderr
    );
}

/// `optimize evaluate STUDY --cache-dir CACHE` with `input` on stdin; the typed lines.
fn evaluate(dir: &Path, cache: &Path, input: &str) -> Vec<EvaluateLine> {
    let mut child = Command::new(BIN)
        .args(["evaluate", &study().display().to_string(), "--cache-dir"])
        .arg(cache)
        .current_dir(dir)
        .env_remove("OPTIMIZE_CACHE_DIR")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start optimize evaluate");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    evaluate_lines(&String::from_utf8(out.stdout).unwrap())
}

/// The answer of an evaluated line (panics on an error line).
fn answer(line: &EvaluateLine) -> &EvaluateAnswer {
    match line {
        EvaluateLine::Answer(a) => a,
        EvaluateLine::Error(e) => panic!("line {}: an error, not an answer: {}", e.line, e.error),
    }
}

#[test]
fn evaluate_answers_json_lines_through_the_cache() {
    let dir = work_dir("evaluate");
    let cache = dir.join("cache");
    let input = "{\"design\": \"6E\"}\n{\"design\": \"3E\"}\n{\"design\": \"baseline\"}\n";
    let first = evaluate(&dir, &cache, input);
    assert_eq!(first.len(), 3, "one line per design");
    let first: Vec<&EvaluateAnswer> = first.iter().map(answer).collect();
    let designs: Vec<&str> = first.iter().map(|a| a.design.as_str()).collect();
    assert_eq!(designs, ["6E", "3E", "baseline"], "answers in input order");
    assert_eq!(first[0].source, Source::Simulated);
    assert!(first[0].feasible);
    assert!(!first[1].feasible);
    assert!(!first[1].margins["min_long_count"].ok);

    // The same numbers as `simulate` (same evaluator, deterministic engine).
    let sim = simulate_json(&dir, &study(), "6E");
    let m = sim.metrics.expect("6E runs");
    assert_eq!(
        first[0].metrics["peak_accel_rad_s2"],
        m.peak_outer_accel_rad_s2
    );
    assert_eq!(
        Some(first[0].metrics["engagement_time_s"]),
        m.engagement_time_s
    );

    let second = evaluate(&dir, &cache, input);
    assert_eq!(second.len(), 3);
    for (a, b) in first.iter().zip(second.iter().map(answer)) {
        if a.source == Source::Simulated {
            assert_eq!(b.source, Source::Cache, "{}", b.design);
        } else {
            assert_eq!(b.source, a.source, "{}", b.design);
        }
        assert_eq!(answer_numbers(a), answer_numbers(b), "{}", b.design);
    }

    // A bad line is answered in place with its line number; the others still run.
    let mixed = evaluate(&dir, &cache, "{\"design\": \"7Q\"}\n6E\n");
    assert_eq!(mixed.len(), 2);
    match &mixed[0] {
        EvaluateLine::Error(e) => {
            assert_eq!(e.line, 1);
            assert!(e.error.contains('Q'), "{}", e.error);
        }
        EvaluateLine::Answer(a) => panic!("7Q answered as a design: {}", a.design),
    }
    let six = answer(&mixed[1]);
    assert_eq!((six.design.as_str(), six.source), ("6E", Source::Cache));
}

/// A run whose Δω creeps up through zero with one sprag rubbing and the rest lifted (9A at the
/// load torque's lower sensitivity end, 6.632375 N·m) used to re-locate that crossing at the
/// same time until its 200 000-step budget was spent (the locator's point sat 3e-14 rad/s
/// short of zero, so the sprag stayed rubbing): it must engage in an ordinary number of steps.
#[test]
fn a_speed_crossing_located_a_rounding_error_short_of_zero_wedges_the_rubbing_sprags() {
    let dir = work_dir("dw_up_crossing");
    let study = write_study(&dir, "slow_connect.toml", &study_text());
    let fit = dir.join("calibration").join("baseline_fit.toml");
    let text = std::fs::read_to_string(&fit).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("load_torque_n_m ="))
        .expect("the fit sets load_torque_n_m")
        .to_owned();
    std::fs::write(
        &fit,
        text.replace(&line, "load_torque_n_m = 6.632375288357069"),
    )
    .unwrap();
    for design in ["9A", "12A"] {
        let v = simulate_json(&dir, &study, design);
        assert!(!v.failed, "{design}: {:?}", v.reason);
        assert!(v.engaged, "{design}");
        let steps = v.solver.as_ref().map(|s| s.steps);
        assert!(
            steps.is_some_and(|n| n < 5_000),
            "{design}: {steps:?} steps"
        );
    }
}
