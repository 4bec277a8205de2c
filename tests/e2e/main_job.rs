//! The mission's CI check: the README's main job on the bundled study.
//!
//! `optimize studies/slow_connect.toml --out DIR --cache-dir DIR` exits 0, writes every
//! output file, and `summary.json` has the documented shape. Nothing about the answer is
//! hard-coded: the recommendation must be what the rule the study declares picks, re-derived
//! here from `evaluations.csv`, and the counts, front and hypervolume are checked against the
//! tables. The study's published choice (`study.published_choice`, 6 long sprags of type E)
//! is printed beside the model's, not asserted: with engine v4 the model recommends otherwise
//! (README "What the bundled study gives"), and tuning toward the published answer is not
//! allowed. Where it stands (summary.json's `published_choice`: ranks, values, designs
//! strictly better) is re-derived from `evaluations.csv`.
//! `summary.json` must also read back as the typed `reports::schema::Summary` and write
//! back to the same bytes.

use std::collections::BTreeSet;
use std::fs;

use crate::common::*;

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
    let typed: reports::schema::Summary =
        serde_json::from_str(&text).expect("summary.json reads back as reports::schema::Summary");
    assert_eq!(
        typed.to_json_pretty().unwrap() + "\n",
        text,
        "summary.json re-serialised from its type"
    );
    assert_eq!(typed.study, declared["study"]["name"].as_str().unwrap());

    // The study as declared: its unit reading and its rule.
    assert_eq!(
        Some(typed.unit_reading.tag()),
        declared["study"]["unit_reading"].as_str()
    );
    assert!(!typed.units.is_empty());
    let declared_rule: optimizer::rule::SelectionRule = declared["rule"]
        .clone()
        .try_into()
        .expect("the study's [rule] is a selection rule");
    assert_eq!(
        typed.rule, declared_rule,
        "summary.rule is the rule as declared in the study"
    );

    // The recommendation.
    let rec = typed.recommended.as_ref().expect("a recommendation");
    let rec_design = rec.design.clone();
    let rec_count = rec.long_count as u64;
    eprintln!(
        "recommended: {rec_design} ({}); the study's published choice: {}",
        rec.explicit, declared["study"]["published_choice"]
    );
    assert!(!rec.types.is_empty(), "{rec:#?}");
    assert_eq!(rec.slots.len() as u64, rec_count);
    let distinct: BTreeSet<usize> = rec.slots.iter().copied().collect();
    assert_eq!(distinct.len(), rec.slots.len(), "slots are distinct");
    let names = declared_objectives(&study());
    let rec_obj = objectives(&rec.objectives, &names);
    assert!(rec_obj.iter().all(|v| v.is_finite() && *v > 0.0));
    assert_eq!(
        rec.objectives.0.keys().collect::<BTreeSet<_>>(),
        names.iter().collect::<BTreeSet<_>>(),
        "objectives keyed by the declared names"
    );
    for c in declared["constraints"]["enabled"].as_array().unwrap() {
        let name = c.as_str().unwrap();
        let m = rec
            .margins
            .get(name)
            .copied()
            .flatten()
            .unwrap_or_else(|| panic!("margin of `{name}` reported"));
        assert!(m >= 0.0, "the recommendation violates `{name}` ({m})");
    }
    assert!(!rec.why.is_empty() && rec.why.iter().all(|t| !t.is_empty()));

    // Baseline.
    let base = objectives(
        &typed.baseline.as_ref().expect("the baseline").objectives,
        &names,
    );
    assert!(base.iter().all(|v| v.is_finite() && *v > 0.0));

    // Counts agree with each other and with the evaluation table.
    let ev = Csv::read(&out.join("evaluations.csv"));
    let candidates = s.evaluations.candidates as u64;
    assert_eq!(ev.rows.len() as u64, candidates, "one row per candidate");
    assert_eq!(
        s.evaluations.simulated as u64
            + s.evaluations.from_cache as u64
            + s.evaluations.screened_by_constraints as u64
            + s.evaluations.screened_by_surrogate as u64,
        candidates
    );
    assert_eq!(s.evaluations.from_cache as u64, 0, "fresh cache");
    assert!(s.evaluations.simulated as u64 > 0);
    let sources = ev.column("source");
    assert_eq!(
        sources.iter().filter(|v| **v == "simulated").count() as u64,
        s.evaluations.simulated as u64
    );

    // The Pareto list: entries match pareto.csv, are feasible, flagged
    // on_front in the evaluation table, and are not dominated by any feasible design.
    let pareto = &typed.pareto;
    assert!(!pareto.is_empty());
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
    for typed_p in pareto {
        let d = typed_p.design.as_str();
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

    // Where the study's published choice stands, re-derived from the table: its values, the
    // designs strictly better on each objective, and its rank under the strict rule (zero
    // tolerance: 1 + the feasible designs lexicographically before it in the rule's order).
    let published = declared["study"]["published_choice"]
        .as_str()
        .expect("the bundled study declares its published choice");
    let p = typed
        .published_choice
        .as_ref()
        .expect("summary.published_choice");
    assert_eq!(p.design, published);
    assert_eq!(p.pick, rec_design);
    assert_eq!(
        p.ranked_among,
        feasible.len(),
        "ranked among the feasible rows"
    );
    let p_row = feasible
        .iter()
        .find(|r| r[c_design] == published)
        .unwrap_or_else(|| panic!("{published} is a feasible row of evaluations.csv"));
    assert!(p.feasible);
    let p_obj = obj2(p_row);
    for (k, o) in p.objectives.iter().enumerate() {
        assert_eq!(o.objective, names[k]);
        assert_eq!(o.value, Some(p_obj[k]), "{}", o.objective);
        assert_eq!(o.pick_value, Some(rec_obj[k]), "{}", o.objective);
        let better = feasible.iter().filter(|r| obj2(r)[k] < p_obj[k]).count();
        assert_eq!(
            o.strictly_better, better,
            "designs strictly better on {}",
            o.objective
        );
    }
    let key = |x: [f64; 2]| [x[order[0]], x[order[1]]];
    let before = feasible
        .iter()
        .filter(|r| key(obj2(r)) < key(p_obj))
        .count();
    assert_eq!(
        p.rank_under_strict_rule,
        Some(before + 1),
        "the strict rank is 1 + the designs before it in the rule's order"
    );
    let rank = p.rank_under_rule.expect("a rank under the rule");
    assert!((1..=feasible.len()).contains(&rank));
    assert_eq!(rank == 1, published == rec_design);
    eprintln!(
        "{published}: rank {rank} under the rule, {} with zero tolerance, of {}",
        before + 1,
        feasible.len()
    );

    // Hypervolume: positive, with a reference point every front point improves on.
    let hv = typed.hypervolume.as_ref().expect("a hypervolume");
    assert!(hv.value.is_finite() && hv.value > 0.0);
    let reference = &hv.reference_point;
    assert_eq!(reference.len(), 2, "one coordinate per declared objective");
    for p in &front {
        assert!(p[0] < reference[0] && p[1] < reference[1]);
    }

    // Robustness is about the recommended design.
    let r = typed.robustness.as_ref().expect("robustness assessed");
    assert_eq!(
        Some(r.samples as i64),
        declared["search"]["robustness_samples"].as_integer()
    );
    let share = r.same_share.expect("robustness.same_share");
    assert!((0.0..=1.0).contains(&share));
    assert_eq!(
        r.nominal.as_deref(),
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
    assert_eq!(w.evaluations.simulated as u64, 0);
    assert_eq!(
        w.evaluations.from_cache as u64,
        s.evaluations.simulated as u64
    );
    assert_json_eq(
        &without_provenance(&w),
        &without_provenance(&s),
        "cold and warm summaries",
    );
}
