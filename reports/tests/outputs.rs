//! End-to-end tests of `write_all` on the synthetic `ReportInput::example()`: tables
//! round-trip through Parquet, CSV headers carry units, the HTML is self-contained, the
//! Markdown links the plots, output is deterministic, and missing data degrade gracefully.

use std::fs;
use std::path::{Path, PathBuf};

use polars::prelude::*;
use reports::{ReportInput, read_parquet, tables, write_all};

fn fresh(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = fs::remove_dir_all(&dir);
    dir
}

fn str_at(df: &DataFrame, col: &str, i: usize) -> Option<String> {
    df.column(col)
        .unwrap()
        .str()
        .unwrap()
        .get(i)
        .map(str::to_owned)
}

fn f64_at(df: &DataFrame, col: &str, i: usize) -> Option<f64> {
    df.column(col).unwrap().f64().unwrap().get(i)
}

fn assert_frames_equal(a: &DataFrame, b: &DataFrame) {
    assert_eq!(a.height(), b.height());
    assert_eq!(a.get_column_names(), b.get_column_names());
    for (ca, cb) in a.columns().iter().zip(b.columns()) {
        assert_eq!(ca.dtype(), cb.dtype(), "dtype of {}", ca.name());
        assert!(ca.equals_missing(cb), "values of {}", ca.name());
    }
}

#[test]
fn parquet_round_trips_and_matches_the_input() {
    let input = ReportInput::example();
    let dir = fresh("roundtrip");
    write_all(&input, &dir).unwrap();

    let back = read_parquet(&dir.join("evaluations.parquet")).unwrap();
    assert_frames_equal(&back, &tables::evaluations_frame(&input).unwrap());
    assert_eq!(back.height(), input.evaluations.len());

    // Compare with the input itself, not only with our own frame.
    let margin_names: Vec<String> = input.evaluations[0]
        .margins
        .iter()
        .map(|m| format!("margin_{}", tables::sanitize_column_suffix(&m.constraint)))
        .collect();
    for c in &margin_names {
        assert!(back.column(c).is_ok(), "missing column {c}");
    }
    let mut seen = std::collections::BTreeSet::new();
    for i in 0..back.height() {
        let design = str_at(&back, "design", i).unwrap();
        assert!(seen.insert(design.clone()), "{design} twice");
        let row = input
            .evaluations
            .iter()
            .find(|r| r.design == design)
            .unwrap();
        assert_eq!(
            f64_at(&back, "peak_accel_rad_s2", i),
            row.objectives.map(|o| o.peak_accel_rad_s2)
        );
        assert_eq!(
            f64_at(&back, "engagement_time_s", i),
            row.objectives.map(|o| o.engagement_time_s)
        );
        assert_eq!(
            f64_at(&back, "response_time_s", i),
            row.objectives.map(|o| o.response_time_s)
        );
        assert_eq!(f64_at(&back, "difference_mm", i), Some(row.difference_mm));
        assert_eq!(
            back.column("long_count").unwrap().u32().unwrap().get(i),
            Some(row.long_count)
        );
        assert_eq!(
            back.column("feasible").unwrap().bool().unwrap().get(i),
            Some(row.feasible)
        );
        assert_eq!(str_at(&back, "reason", i), row.reason);
        assert_eq!(
            str_at(&back, "source", i).as_deref(),
            Some(row.source.as_str())
        );
        for (m, col) in row.margins.iter().zip(&margin_names) {
            assert_eq!(f64_at(&back, col, i), Some(m.margin), "{design} {col}");
        }
        if row.failed {
            assert_eq!(f64_at(&back, "peak_accel_rad_s2", i), None);
        }
    }
    // Failed rows exist in the example and their objective columns are null.
    let nulls = back.column("engagement_time_s").unwrap().null_count();
    let expected = input
        .evaluations
        .iter()
        .filter(|r| r.objectives.is_none())
        .count();
    assert!(expected > 0);
    assert_eq!(nulls, expected);

    let pareto = read_parquet(&dir.join("pareto.parquet")).unwrap();
    assert_frames_equal(&pareto, &tables::pareto_frame(&input).unwrap());
    assert_eq!(pareto.height(), input.pareto.len());
    let mut want: Vec<String> = input
        .pareto
        .iter()
        .map(|&i| input.evaluations[i].design.clone())
        .collect();
    let mut got: Vec<String> = (0..pareto.height())
        .map(|i| str_at(&pareto, "design", i).unwrap())
        .collect();
    let times: Vec<f64> = (0..pareto.height())
        .map(|i| f64_at(&pareto, "engagement_time_s", i).unwrap())
        .collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "sorted by t_e");
    want.sort();
    got.sort();
    assert_eq!(got, want);
}

#[test]
fn csv_header_carries_units() {
    let input = ReportInput::example();
    let dir = fresh("csv");
    write_all(&input, &dir).unwrap();
    for name in ["evaluations.csv", "pareto.csv"] {
        let text = fs::read_to_string(dir.join(name)).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        for col in [
            "design",
            "difference_mm",
            "peak_accel_rad_s2",
            "engagement_time_s",
            "response_time_s",
            "max_speed_difference_rad_s",
            "margin_pce",
            "margin_min_long_count",
        ] {
            assert!(header.contains(&col), "{name} lacks {col}: {header:?}");
        }
        let rows = text.lines().count() - 1;
        let expected = if name == "pareto.csv" {
            input.pareto.len()
        } else {
            input.evaluations.len()
        };
        assert_eq!(rows, expected, "{name}");
    }
}

#[test]
fn html_is_self_contained_and_md_links_plots() {
    let input = ReportInput::example();
    let dir = fresh("html");
    let written = write_all(&input, &dir).unwrap();
    assert!(
        written.skipped_plots.is_empty(),
        "{:?}",
        written.skipped_plots
    );

    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for bad in [
        "src=\"http",
        "src='http",
        "<link",
        "<script",
        "<img",
        "url(http",
        "@import",
    ] {
        assert!(!html.contains(bad), "report.html contains {bad}");
    }
    assert!(html.contains("id=\"pareto-plot\""));
    assert!(html.contains("id=\"recommendation\""));
    assert_eq!(html.matches("<svg").count(), 7, "seven inline plots");
    assert!(html.contains("id=\"tornado-plot\""));
    assert!(html.contains("id=\"scatter-plot\""));
    // The Pareto figure holds an SVG with plotted markers.
    let start = html.find("id=\"pareto-plot\"").unwrap();
    let fig = &html[start..start + html[start..].find("</figure>").unwrap()];
    assert!(fig.contains("<svg") && fig.contains("<circle"));
    let rec = &html[html.find("id=\"recommendation\"").unwrap()..];
    assert!(rec.contains("6E"));
    assert!(rec.contains(&input.study.rule.replace('\'', "&#39;")));

    let md = fs::read_to_string(dir.join("report.md")).unwrap();
    for plot in [
        "pareto",
        "speeds",
        "accel",
        "sprag_forces",
        "liftoff",
        "tornado",
        "scatter",
    ] {
        let rel = format!("plots/{plot}.svg");
        assert!(md.contains(&format!("]({rel})")), "report.md links {rel}");
        let svg = fs::read_to_string(dir.join(&rel)).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    }
    // Same content: every section title and key facts are in both.
    for needle in [
        "Study",
        "Calibration",
        "Assumptions",
        "Statics per sprag type",
        "Design search and Pareto front",
        "Per-sprag normal forces",
        "Lift-off speed bands",
        "Recommendation",
        "Comparison with the source study",
        "Runner-up",
        "Hypervolume",
        "Long sprags carry load first",
        "rad: the source study",
    ] {
        assert!(md.contains(needle), "report.md lacks {needle}");
        assert!(html.contains(needle), "report.html lacks {needle}");
    }

    // Verbatim: byte-equal to the summary's pretty form, and it reads back as the same type.
    let summary = fs::read_to_string(dir.join("summary.json")).unwrap();
    assert_eq!(summary, input.summary.to_json_pretty().unwrap() + "\n");
    let back: reports::schema::Summary = serde_json::from_str(&summary).unwrap();
    assert_eq!(
        back.to_json_pretty().unwrap(),
        input.summary.to_json_pretty().unwrap()
    );

    // Every file listed was written, and no temporary file is left.
    for f in &written.files {
        assert!(f.is_file(), "{}", f.display());
    }
    for d in [dir.clone(), dir.join("plots")] {
        for e in fs::read_dir(&d).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!name.contains(".tmp-"), "left over {name}");
        }
    }
}

#[test]
fn output_is_deterministic() {
    let input = ReportInput::example();
    let (a, b) = (fresh("det-a"), fresh("det-b"));
    let wa = write_all(&input, &a).unwrap();
    write_all(&input, &b).unwrap();
    for f in &wa.files {
        let rel = f.strip_prefix(&a).unwrap();
        assert_eq!(
            fs::read(f).unwrap(),
            fs::read(b.join(rel)).unwrap(),
            "{} differs between runs",
            rel.display()
        );
    }
}

#[test]
fn missing_data_skips_plots_and_says_so() {
    let dir = fresh("empty");
    // A full run first, so stale plots exist.
    write_all(&ReportInput::example(), &dir).unwrap();
    assert!(dir.join("plots/speeds.svg").is_file());

    let mut input = ReportInput::example();
    input.evaluations.clear();
    input.pareto = vec![3, 3]; // out of range: ignored and reported
    input.baseline = None;
    input.recommended = None;
    input.recommendation = None;
    input.summary.recommended = None;
    input.traces.clear();
    input.statics.clear();
    input.reference.clear();
    input.summary.hypervolume = None;
    input.study.calibration = None;
    input.rated_overrun_speed_rad_s = f64::NAN;
    let written = write_all(&input, &dir).unwrap();
    assert_eq!(written.skipped_plots.len(), 5);
    for p in &written.skipped_plots {
        assert!(
            !dir.join("plots").join(&p.file_name).exists(),
            "stale {}",
            p.file_name
        );
    }
    let html = fs::read_to_string(dir.join("report.html")).unwrap();
    let md = fs::read_to_string(dir.join("report.md")).unwrap();
    assert_eq!(html.matches("Plot skipped").count(), 5);
    assert_eq!(md.matches("Plot skipped").count(), 5);
    assert!(html.contains("id=\"pareto-plot\""), "id kept on the notice");
    assert!(html.contains("id=\"recommendation\""));
    assert!(html.contains("No design is recommended"));
    assert!(md.contains("Ignored Pareto indices"));
    let ev = read_parquet(&dir.join("evaluations.parquet")).unwrap();
    assert_eq!(ev.height(), 0);
    assert!(
        ev.column("peak_accel_rad_s2").is_ok(),
        "schema kept when empty"
    );
}

#[test]
fn nan_values_do_not_panic() {
    let mut input = ReportInput::example();
    for t in &mut input.traces {
        for v in t.outer_speed_rad_s.iter_mut().step_by(7) {
            *v = f64::NAN;
        }
        t.sprag_normal_force_n[0] = vec![f64::NAN; t.time_s.len()];
    }
    input.statics[1].run_liftoff_rad_s_max = f64::INFINITY;
    if let Some(o) = input.evaluations[5].objectives.as_mut() {
        o.peak_accel_rad_s2 = f64::NAN;
    }
    input.summary.hypervolume = Some(reports::schema::Hypervolume {
        value: f64::NAN,
        reference_point: vec![],
        declared: false,
    });
    let dir = fresh("nan");
    let written = write_all(&input, &dir).unwrap();
    assert!(
        written.skipped_plots.is_empty(),
        "{:?}",
        written.skipped_plots
    );
    let speeds = fs::read_to_string(dir.join("plots/speeds.svg")).unwrap();
    assert!(!speeds.contains("NaN"));
    let back = read_parquet(&dir.join("evaluations.parquet")).unwrap();
    let missing = input
        .evaluations
        .iter()
        .filter(|r| {
            r.objectives
                .is_none_or(|o| !o.peak_accel_rad_s2.is_finite())
        })
        .count();
    assert_eq!(
        back.column("peak_accel_rad_s2").unwrap().null_count(),
        missing
    );
    assert!(
        missing
            > input
                .evaluations
                .iter()
                .filter(|r| r.objectives.is_none())
                .count()
    );
}

#[test]
fn errors_name_the_file() {
    let dir = fresh("blocked");
    fs::create_dir_all(&dir).unwrap();
    let file = dir.join("not-a-dir");
    fs::write(&file, b"x").unwrap();
    let err = write_all(&ReportInput::example(), &file).unwrap_err();
    assert!(err.to_string().contains("not-a-dir"), "{err}");

    let err = read_parquet(&dir.join("missing.parquet")).unwrap_err();
    assert!(err.to_string().contains("missing.parquet"), "{err}");
}
