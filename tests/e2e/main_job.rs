//! The mission's CI check: the README's main job on the bundled study.
//!
//! `optimize studies/slow_connect.toml --out DIR --cache-dir DIR` exits 0, writes every
//! output file, and `summary.json` has the documented shape. Nothing about the answer is
//! hard-coded: the recommendation must be what the rule the study declares picks, re-derived
//! here from `evaluations.csv`, and the counts, front and hypervolume are checked against the
//! tables. The study's published choice (6 long sprags of type E) is printed beside the
//! model's, not asserted: with engine v4 the model recommends otherwise (README "What the
//! bundled study gives"), and tuning toward the published answer is not allowed.
//! `summary.json` must also read back as the typed `optimizer::summary::Summary` and write
//! back to the same bytes.

use std::collections::BTreeSet;
use std::fs;

use crate::common::*;

/// The study's published choice (printed beside the model's, not asserted).
const PUBLISHED_DESIGN: &str = "6E";

fn f(v: &str) -> f64 {
    v.parse()
        .unwrap_or_else(|_| panic!("`{v}` is not a number"))
}

#[test]
fn main_job_recommends_the_declared_rules_pick() {
    let dir = work_dir("main");
    let cache = dir.join("cache");
    let (run, out) = main_job(&dir, &study(), "out", &cache, &[]);
    run.expect_code(0);
    eprintln!("main job, cold cache: {:.2} s wall", run.wall.as_secs_f64());
    assert!(
        run.stdout.contains("recommended design: "),
        "stdout names the recommendation:\n{}",
        run.stdout
    );

    // Every output file exists and is not empty.
    for name in OUTPUT_FILES {
        let p = out.join(name);
        let len = fs::metadata(&p)
            .unwrap_or_else(|e| panic!("{} missing: {e}", p.display()))
            .len();
        assert!(len > 0, "{} is empty", p.display());
    }
    for name in ["pareto.parquet", "evaluations.parquet"] {
        assert!(is_parquet(&out.join(name)), "{name} is not a Parquet file");
    }
    let plots: Vec<_> = fs::read_dir(out.join("plots"))
        .expect("plots/ exists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    assert!(!plots.is_empty(), "plots/*.svg written");
    for p in &plots {
        let text = fs::read_to_string(p).unwrap();
        assert!(
            text.contains("<svg") && text.len() > 500,
            "{} is not a real SVG",
            p.display()
        );
    }

    // The study as declared (read, not assumed).
    let declared: toml::Table = study_text().parse().expect("the study parses as TOML");
    let s = summary(&out);

    // summary.json is the typed `Summary`: it reads back into the type and writes back to the
    // same bytes, so a field the writer adds, drops or renames without the type fails here.
    let text = fs::read_to_string(out.join("summary.json")).unwrap();
    let typed: optimizer::summary::Summary = serde_json::from_str(&text)
        .expect("summary.json reads back as optimizer::summary::Summary");
    assert_eq!(
        typed.to_json_pretty().unwrap() + "\n",
        text,
        "summary.json re-serialised from its type"
    );
    assert_eq!(typed.study, declared["study"]["name"].as_str().unwrap());

    // Top-level shape.
    for key in [
        "study",
        "units",
        "unit_reading",
        "recommended",
        "baseline",
        "pareto",
        "evaluations",
        "hypervolume",
        "robustness",
        "rule",
    ] {
        assert!(
            s.get(key).is_some_and(|v| !v.is_null()),
            "summary.json has `{key}`"
        );
    }
    assert_eq!(s["study"].as_str(), declared["study"]["name"].as_str());
    assert_eq!(
        s["unit_reading"].as_str(),
        declared["study"]["unit_reading"].as_str()
    );
    assert!(s["units"].as_str().is_some_and(|u| !u.is_empty()));
    assert_eq!(
        s["rule"],
        serde_json::to_value(&declared["rule"]).unwrap(),
        "summary.rule is the rule as declared in the study"
    );

    // The recommendation.
    let rec = &s["recommended"];
    let rec_design = rec["design"]
        .as_str()
        .expect("recommended.design")
        .to_string();
    let rec_count = rec["long_count"].as_u64().expect("recommended.long_count");
    eprintln!(
        "recommended: {rec_design} ({}); the study's published choice: {PUBLISHED_DESIGN}",
        rec["explicit"].as_str().unwrap_or("")
    );
    assert!(
        rec["types"].as_array().is_some_and(|t| !t.is_empty()),
        "{rec:#}"
    );
    let slots = rec["slots"]
        .as_array()
        .expect("recommended.slots is a list");
    assert_eq!(slots.len() as u64, rec_count);
    let distinct: BTreeSet<u64> = slots.iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(distinct.len(), slots.len(), "slots are distinct");
    let names = declared_objectives(&study());
    let rec_obj = objectives(
        &typed
            .recommended
            .as_ref()
            .expect("a recommendation")
            .objectives,
        &names,
    );
    assert!(rec_obj.iter().all(|v| v.is_finite() && *v > 0.0));
    let margins = rec["margins"].as_object().expect("recommended.margins");
    for c in declared["constraints"]["enabled"].as_array().unwrap() {
        let name = c.as_str().unwrap();
        let m = margins
            .get(name)
            .and_then(|m| m.as_f64())
            .unwrap_or_else(|| panic!("margin of `{name}` reported"));
        assert!(m >= 0.0, "the recommendation violates `{name}` ({m})");
    }
    let why = rec["why"].as_array().expect("recommended.why is a list");
    assert!(
        !why.is_empty()
            && why
                .iter()
                .all(|w| w.as_str().is_some_and(|t| !t.is_empty()))
    );

    // Baseline.
    let base = objectives(
        &typed.baseline.as_ref().expect("the baseline").objectives,
        &names,
    );
    assert!(base.iter().all(|v| v.is_finite() && *v > 0.0));

    // Counts agree with each other and with the evaluation table.
    let ev = Csv::read(&out.join("evaluations.csv"));
    let candidates = count(&s, "candidates");
    assert_eq!(ev.rows.len() as u64, candidates, "one row per candidate");
    assert_eq!(
        count(&s, "simulated")
            + count(&s, "from_cache")
            + count(&s, "screened_by_constraints")
            + count(&s, "screened_by_surrogate"),
        candidates
    );
    assert_eq!(count(&s, "from_cache"), 0, "fresh cache");
    assert!(count(&s, "simulated") > 0);
    let sources = ev.column("source");
    assert_eq!(
        sources.iter().filter(|v| **v == "simulated").count() as u64,
        count(&s, "simulated")
    );
    for k in [
        "simulated",
        "from_cache",
        "screened_by_surrogate",
        "infeasible",
    ] {
        count(&s, k); // the documented counts are present and are counts
    }

    // The Pareto list: entries have the documented keys, match pareto.csv, are feasible, flagged
    // on_front in the evaluation table, and are not dominated by any feasible design.
    let pareto = s["pareto"].as_array().expect("summary.pareto is a list");
    assert!(!pareto.is_empty());
    for p in pareto {
        for k in ["design", "types", "slots", "objectives"] {
            assert!(p.get(k).is_some(), "pareto entry has `{k}`: {p}");
        }
    }
    assert_eq!(Csv::read(&out.join("pareto.csv")).rows.len(), pareto.len());
    let (c_design, c_feasible, c_front, c_peak, c_eng, c_count) = (
        ev.col("design"),
        ev.col("feasible"),
        ev.col("on_front"),
        ev.col("peak_accel_rad_s2"),
        ev.col("engagement_time_s"),
        ev.col("long_count"),
    );
    let feasible: Vec<&Vec<String>> = ev.rows.iter().filter(|r| r[c_feasible] == "true").collect();
    let obj2 = |r: &Vec<String>| [f(&r[c_peak]), f(&r[c_eng])];
    for (p, typed_p) in pareto.iter().zip(&typed.pareto) {
        let d = p["design"].as_str().unwrap();
        let row = feasible
            .iter()
            .find(|r| r[c_design] == d)
            .unwrap_or_else(|| panic!("front design {d} is a feasible row of evaluations.csv"));
        assert_eq!(row[c_front], "true", "{d} flagged on_front");
        let o = objectives(&typed_p.objectives, &names);
        assert_eq!(
            obj2(row),
            [o[0], o[1]],
            "{d}: same objectives in both outputs"
        );
        for r in &feasible {
            let x = obj2(r);
            assert!(
                !(x[0] <= o[0] && x[1] <= o[1] && (x[0] < o[0] || x[1] < o[1])),
                "front design {d} is dominated by {}",
                r[c_design]
            );
        }
    }

    // The recommendation is what the declared rule picks: re-derived from the table.
    let rule = &declared["rule"];
    assert_eq!(
        rule["kind"].as_str(),
        Some("lexicographic"),
        "this check knows that kind"
    );
    let tol = rule["tolerance_rel"].as_float().unwrap();
    let order: Vec<usize> = rule["order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| match n.as_str().unwrap() {
            "peak_accel_rad_s2" => 0,
            "engagement_time_s" => 1,
            other => panic!("objective {other} not in the table check"),
        })
        .collect();
    let front: Vec<[f64; 2]> = feasible
        .iter()
        .filter(|r| r[c_front] == "true")
        .map(|r| obj2(r))
        .collect();
    // The pool: feasible designs within the rule's tolerance of the front (ε-front).
    let mut pool: Vec<&Vec<String>> = feasible
        .iter()
        .copied()
        .filter(|r| {
            let x = obj2(r);
            front
                .iter()
                .any(|fv| x.iter().zip(fv).all(|(a, b)| *a <= b + tol * b.abs()))
        })
        .collect();
    for &j in &order {
        let best = pool
            .iter()
            .map(|r| obj2(r)[j])
            .fold(f64::INFINITY, f64::min);
        pool.retain(|r| obj2(r)[j] <= best + tol * best.abs());
    }
    let fewest = pool.iter().map(|r| f(&r[c_count]) as u64).min().unwrap();
    let rec_row = pool
        .iter()
        .find(|r| r[c_design] == rec_design)
        .unwrap_or_else(|| {
            panic!(
                "{rec_design} survives the declared rule's stages; survivors: {:?}",
                pool.iter().map(|r| &r[c_design]).collect::<Vec<_>>()
            )
        });
    assert_eq!(obj2(rec_row), [rec_obj[0], rec_obj[1]]);
    if rule["tie_break"]
        .as_array()
        .and_then(|t| t.first())
        .is_some_and(|t| t["metric"].as_str() == Some("long_count"))
    {
        assert_eq!(
            rec_count, fewest,
            "the first tie-break (fewest long sprags) is honoured"
        );
    }
    assert_eq!(
        ev.column("recommended")
            .iter()
            .zip(ev.column("design"))
            .filter(|(r, _)| **r == "true")
            .map(|(_, d)| d)
            .collect::<Vec<_>>(),
        vec![rec_design.as_str()],
        "exactly the recommended row is flagged"
    );

    // Hypervolume: positive, with a reference point every front point improves on.
    let hv = &s["hypervolume"];
    let value = hv["value"].as_f64().expect("hypervolume.value");
    assert!(value.is_finite() && value > 0.0);
    let reference: Vec<f64> = hv["reference_point"]
        .as_array()
        .expect("hypervolume.reference_point")
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(reference.len(), 2, "one coordinate per declared objective");
    for p in &front {
        assert!(p[0] < reference[0] && p[1] < reference[1]);
    }

    // Robustness is about the recommended design.
    let r = &s["robustness"];
    assert_eq!(
        r["samples"].as_u64(),
        declared["search"]["robustness_samples"]
            .as_integer()
            .map(|n| n as u64)
    );
    let share = r["same_share"].as_f64().expect("robustness.same_share");
    assert!((0.0..=1.0).contains(&share));
    assert_eq!(
        r["nominal"].as_str(),
        Some(rec_design.as_str()),
        "the robustness assessment's nominal choice is the recommendation"
    );

    // The reports name the recommendation.
    for name in ["report.html", "report.md"] {
        let text = fs::read_to_string(out.join(name)).unwrap();
        assert!(text.contains(&rec_design), "{name} names {rec_design}");
    }

    // The same job on the warm cache: nothing simulated, same answer.
    let (warm, out2) = main_job(&dir, &study(), "warm", &cache, &["--quiet"]);
    warm.expect_code(0);
    eprintln!(
        "main job, warm cache: {:.2} s wall",
        warm.wall.as_secs_f64()
    );
    let w = summary(&out2);
    assert_eq!(count(&w, "simulated"), 0);
    assert_eq!(count(&w, "from_cache"), count(&s, "simulated"));
    assert_json_eq(
        &without_provenance(&w),
        &without_provenance(&s),
        "cold and warm summaries",
    );
}
