//! The recommendation comes from the search and the rule, not from a constant: with type E
//! taken out of the design space the same job recommends another feasible design, one without
//! E, chosen from what was simulated.

use crate::common::*;

const REMOVED: &str = "E";

/// The bundled study's published choice (`study.published_choice`, 6E): what must *not* come
/// back once its type is gone.
fn published_design(text: &str) -> String {
    let declared: toml::Table = text.parse().unwrap();
    let spec = declared["study"]["published_choice"].as_str().unwrap();
    assert!(
        spec.ends_with(REMOVED),
        "the published choice {spec} uses {REMOVED}"
    );
    spec.to_string()
}

/// The study without type E: out of `[space] long_types`, and its `[[sprag_type]]` block
/// removed too (no named mix uses it), so nothing in the copy can produce an E design; and its
/// `study.published_choice` dropped (a study without E cannot name an E design).
fn study_without_e(text: &str) -> String {
    let declared: toml::Table = text.parse().unwrap();
    let types: Vec<String> = declared["space"]["long_types"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .filter(|t| t != REMOVED)
        .collect();
    assert!(!types.is_empty());
    let quoted: Vec<String> = types.iter().map(|t| format!("\"{t}\"")).collect();
    let text = replace_key(
        text,
        "long_types",
        &format!("long_types = [{}]", quoted.join(", ")),
    );
    // Drop the `[[sprag_type]]` block whose name is E (up to the next table header).
    let mut out = Vec::new();
    let mut block: Vec<&str> = Vec::new();
    let flush = |block: &mut Vec<&str>, out: &mut Vec<String>| {
        let is_e = block.first().is_some_and(|h| h.trim() == "[[sprag_type]]")
            && block
                .iter()
                .any(|l| l.replace(' ', "") == format!("name=\"{REMOVED}\""));
        if !is_e {
            out.extend(block.iter().map(|l| l.to_string()));
        }
        block.clear();
    };
    for line in text
        .lines()
        .filter(|l| !l.trim_start().starts_with("published_choice"))
    {
        if line.trim_start().starts_with('[') {
            flush(&mut block, &mut out);
        }
        block.push(line);
    }
    flush(&mut block, &mut out);
    let copy = out.join("\n") + "\n";
    let parsed: toml::Table = copy.parse().unwrap();
    let names: Vec<&str> = parsed["sprag_type"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert!(
        !names.contains(&REMOVED),
        "type {REMOVED} removed: {names:?}"
    );
    assert_eq!(names.len(), types.len());
    copy
}

#[test]
fn without_type_e_another_feasible_design_is_recommended() {
    let dir = work_dir("rule_is_real");
    // Analyses off: the question is what the search and the rule recommend without E.
    let full = study_text();
    let published = published_design(&full);
    let text = search_only(&study_without_e(&full));
    let path = write_study(&dir, "no_e.toml", &text);
    let (run, out) = main_job(&dir, &path, "out", &dir.join("cache"), &["--quiet"]);
    run.expect_code(0);

    let s = summary(&out);
    let rec = s.recommended.as_ref().expect("a recommendation");
    let design = rec.design.clone();
    assert_ne!(design, published);
    let types: Vec<&str> = rec.types.iter().map(String::as_str).collect();
    assert!(!types.is_empty(), "a design with long sprags: {rec:?}");
    assert!(
        !types.contains(&REMOVED),
        "{design} uses {REMOVED}: {types:?}"
    );
    assert!(!design.contains(REMOVED), "{design}");
    for (name, m) in &rec.margins {
        assert!(
            m.expect("a finite margin") >= 0.0,
            "{design} violates {name}"
        );
    }

    // Nothing with E was evaluated; the recommended row is feasible and was simulated.
    let ev = Csv::read(&out.join("evaluations.csv"));
    assert!(
        ev.column("types")
            .iter()
            .all(|t| !t.split('+').any(|x| x == REMOVED)),
        "no E design in the evaluations"
    );
    let i = ev
        .column("design")
        .iter()
        .position(|d| *d == design)
        .expect("the recommendation is in evaluations.csv");
    assert_eq!(ev.rows[i][ev.col("feasible")], "true");
    assert_ne!(ev.rows[i][ev.col("source")], "screened");
    assert_eq!(ev.rows[i][ev.col("recommended")], "true");
    // Its objectives are the simulated ones.
    let typed = typed_summary(&out);
    let o = objectives(
        &typed
            .recommended
            .as_ref()
            .expect("a recommendation")
            .objectives,
        &declared_objectives(&path),
    );
    assert_eq!(
        ev.rows[i][ev.col("peak_accel_rad_s2")]
            .parse::<f64>()
            .unwrap(),
        o[0]
    );
    eprintln!(
        "without {REMOVED}: recommended {design} (peak {:.1} rad/s², engagement {:.5} s)",
        o[0], o[1]
    );
}
