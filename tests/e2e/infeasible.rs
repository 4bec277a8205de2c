//! No feasible design: exit code 1, and the output names the binding constraints with their
//! margins.
//!
//! Two variants of the bundled study that no design can pass: a Hertz limit of 1 % of the
//! declared one, and a required engagement torque 1000 times the one in effect. For each, the
//! printed "binds N designs, worst margin M" lines are checked against `evaluations.csv`
//! (grouped by each design's binding constraint), the outputs are still written, and the
//! summary recommends nothing.

use std::collections::BTreeMap;
use std::path::Path;

use crate::common::*;

/// The number in `key = number` of the bundled study.
fn declared(section: &str, key: &str) -> f64 {
    let t: toml::Table = study_text().parse().unwrap();
    let v = &t[section][key];
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{section}.{key} is a number"))
}

/// `name -> (designs, worst margin)` from the "no feasible design" listing on stdout.
fn printed_binding(stdout: &str) -> BTreeMap<String, (usize, f64)> {
    stdout
        .lines()
        .filter_map(|l| {
            let (name, rest) = l.trim().split_once(": binds ")?;
            let (n, rest) = rest.split_once(" designs, worst margin ")?;
            Some((
                name.to_string(),
                (n.parse().ok()?, rest.trim().parse().ok()?),
            ))
        })
        .collect()
}

/// Runs a variant and checks the generic no-feasible-design contract; returns the printed
/// binding constraints.
fn run_infeasible(dir: &Path, file: &str, text: &str) -> BTreeMap<String, (usize, f64)> {
    let study = write_study(dir, file, text);
    let (run, out) = main_job(dir, &study, "out", &dir.join("cache"), &["--quiet"]);
    run.expect_code(1);
    let both = format!("{}\n{}", run.stdout, run.stderr);
    assert!(both.contains("no feasible design"), "{both}");

    for f in OUTPUT_FILES {
        assert!(
            out.join(f).is_file(),
            "{f} is written even without a feasible design"
        );
    }
    let s = summary(&out);
    assert!(
        s.recommended.is_none(),
        "nothing recommended: {:?}",
        s.recommended
    );
    assert!(s.pareto.is_empty());

    let printed = printed_binding(&run.stdout);
    assert!(
        !printed.is_empty(),
        "binding constraints listed:\n{}",
        run.stdout
    );

    // The listing matches the evaluation table.
    let ev = Csv::read(&out.join("evaluations.csv"));
    assert!(ev.column("feasible").iter().all(|v| *v == "false"));
    let mut expected: BTreeMap<String, (usize, f64)> = BTreeMap::new();
    for row in &ev.rows {
        let name = &row[ev.col("binding_constraint")];
        if name.is_empty() {
            continue; // a failed run has no binding constraint
        }
        let margin: f64 = row[ev.col(&format!("margin_{name}"))].parse().unwrap();
        if margin >= 0.0 {
            continue; // failed for another reason; its tightest constraint holds
        }
        let e = expected.entry(name.clone()).or_insert((0, f64::INFINITY));
        e.0 += 1;
        e.1 = e.1.min(margin);
    }
    assert_eq!(
        printed.keys().collect::<Vec<_>>(),
        expected.keys().collect::<Vec<_>>(),
        "the constraints named are the designs' binding ones"
    );
    for (name, (n, m)) in &printed {
        let (en, em) = expected[name];
        assert_eq!(*n, en, "{name}: number of designs it binds");
        assert!(
            *m < 0.0,
            "{name}: a violated constraint has a negative margin ({m})"
        );
        assert!(
            (m - em).abs() <= 0.5e-4 + 1e-9 * em.abs(),
            "{name}: worst margin {m} vs table {em}"
        );
    }
    printed
}

#[test]
fn tiny_hertz_limit_leaves_no_feasible_design() {
    let dir = work_dir("infeasible_hertz");
    let limit = declared("constraints", "hertz_limit_mpa") * 0.01;
    let text = replace_key(
        &study_text(),
        "hertz_limit_mpa",
        &format!("hertz_limit_mpa = {limit:?}"),
    );
    let printed = run_infeasible(&dir, "tiny_hertz.toml", &text);
    assert!(
        printed.contains_key("strength_hertz"),
        "the Hertz check is named: {printed:?}"
    );
}

#[test]
fn huge_required_torque_leaves_no_feasible_design() {
    let dir = work_dir("infeasible_torque");
    let torque = required_torque(&dir, &study()) * 1000.0;
    let text = with_required_torque(&study_text(), torque);
    let printed = run_infeasible(&dir, "huge_torque.toml", &text);
    // The torque enters the lift budget and the minimum long count; one of them binds.
    assert!(
        printed.keys().any(|k| k == "lift" || k == "min_long_count"),
        "{printed:?}"
    );
}
