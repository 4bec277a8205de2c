//! The README's headline tables ("What the bundled study gives", between the
//! `<!-- study-table:begin -->` and `<!-- study-table:end -->` markers) are what this module
//! prints: the engine's figures for the source study's designs on `studies/slow_connect.toml`
//! (the baseline, 3–12 sprags of every type, the study's named mixes), each from
//! `optimize simulate STUDY --design SPEC --json`, and the per-type averages beside the
//! study's own (the calibration's targets, `studies/calibration/baseline.toml`).
//!
//! The command (documented in the README):
//!
//! ```text
//! cargo test --release --test e2e readme_table -- --nocapture
//! ```
//!
//! prints the tables and fails when the README's differ; with `README_TABLE_WRITE=1` it writes
//! them into the README between the markers instead.

use std::fmt::Write as _;
use std::fs;

use crate::common::*;

const BEGIN: &str = "<!-- study-table:begin -->";
const END: &str = "<!-- study-table:end -->";

/// One design's run: response time, engagement time (`None`: never engaged), peak outer-ring
/// acceleration, feasible, the reason it is not.
struct Sim {
    response_s: f64,
    engagement_s: Option<f64>,
    peak: f64,
    feasible: bool,
    reason: String,
    /// The long types, "B+D".
    types: String,
}

fn simulate(dir: &std::path::Path, design: &str) -> Sim {
    let v = simulate_json(dir, &study(), design);
    let m = v
        .metrics
        .unwrap_or_else(|| panic!("simulate {design}: no run, so no metrics"));
    Sim {
        response_s: m
            .response_time_s
            .unwrap_or_else(|| panic!("simulate {design}: no response time")),
        engagement_s: m.engagement_time_s,
        peak: m.peak_outer_accel_rad_s2,
        feasible: v.feasible,
        reason: v.reason.unwrap_or_default(),
        types: v.types.join("+"),
    }
}

/// The relative change of `v` against `b`, "+x.x %".
fn pct(v: Option<f64>, b: Option<f64>) -> String {
    match (v, b) {
        (Some(v), Some(b)) => format!("{:+.1} %", 100.0 * (v / b - 1.0)),
        _ => "—".to_owned(),
    }
}

/// One type's average in the study: type name, the counts it averages over, and
/// [t_r, t_e, peak].
type TypeAverage = (String, Vec<i64>, [f64; 3]);

/// The study's per-type averages and its baseline, from the calibration's targets: the
/// averages and the baseline's [t_r, t_e, peak].
fn study_targets() -> (Vec<TypeAverage>, [f64; 3]) {
    let path = repo().join("studies/calibration/baseline.toml");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc: toml::Table = toml::from_str(&text).unwrap();
    let three = |t: &toml::Value| -> [f64; 3] {
        [
            "response_time_s",
            "engagement_time_s",
            "peak_outer_accel_rad_s2",
        ]
        .map(|k| {
            t[k].as_float()
                .unwrap_or_else(|| panic!("{k} in the targets"))
        })
    };
    let targets = &doc["targets"];
    let base = three(&targets["baseline"]);
    let types = targets["type_average"]
        .as_array()
        .expect("targets.type_average")
        .iter()
        .map(|t| {
            (
                t["type"].as_str().unwrap().to_owned(),
                t["counts"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c.as_integer().unwrap())
                    .collect(),
                three(t),
            )
        })
        .collect();
    (types, base)
}

/// The README's tables, as Markdown.
fn study_table() -> String {
    let dir = work_dir("readme_table");
    let (targets, study_base) = study_targets();
    let base = simulate(&dir, "baseline");
    let mut out = String::new();
    out.push_str(
        "| design | t_r (ms) | t_e (ms) | peak (rad/s²) | Δ t_r | Δ t_e | Δ peak | screen |\n",
    );
    out.push_str("|---|---|---|---|---|---|---|---|\n");
    let te = |s: &Sim| {
        s.engagement_s
            .map_or("—".to_owned(), |t| format!("{:.2}", t * 1e3))
    };
    let _ = writeln!(
        out,
        "| baseline | {:.2} | {} | {:.0} | | | | |",
        base.response_s * 1e3,
        te(&base),
        base.peak
    );
    let row = |out: &mut String, name: &str, s: &Sim, screen: &str| {
        let _ = writeln!(
            out,
            "| {name} | {:.2} | {} | {:.0} | {} | {} | {} | {screen} |",
            s.response_s * 1e3,
            te(s),
            s.peak,
            pct(Some(s.response_s), Some(base.response_s)),
            pct(s.engagement_s, base.engagement_s),
            pct(Some(s.peak), Some(base.peak)),
        );
    };
    let mut averages: Vec<(String, [f64; 3], Vec<Sim>)> = Vec::new();
    for (t, counts, study) in &targets {
        let mut sims = Vec::new();
        for c in [3, 6, 9, 12] {
            let s = simulate(&dir, &format!("{c}{t}"));
            // The failed check, as the binary names it ("min_long_count (margin -0.3333)").
            let screen = if s.feasible {
                "passes".to_owned()
            } else {
                s.reason
                    .split(':')
                    .nth(1)
                    .map_or(s.reason.clone(), |x| x.trim().to_owned())
            };
            row(&mut out, &format!("{c}{t}"), &s, &screen);
            if counts.contains(&c) {
                sims.push(s);
            }
        }
        averages.push((t.clone(), *study, sims));
    }
    let study_text = fs::read_to_string(study()).unwrap();
    let study_doc: toml::Table = toml::from_str(&study_text).unwrap();
    let mixes: Vec<String> = study_doc["space"]
        .get("mixed")
        .and_then(|m| m.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|m| Some(m.get("name")?.as_str()?.to_owned()))
                .collect()
        })
        .unwrap_or_default();
    for name in &mixes {
        let s = simulate(&dir, name);
        row(
            &mut out,
            &format!("{name} ({})", s.types),
            &s,
            if s.feasible { "passes" } else { "fails" },
        );
    }
    out.push('\n');
    out.push_str("| type (avg over the study's counts) | Δ t_r model / study | Δ t_e model / study | Δ peak model / study |\n");
    out.push_str("|---|---|---|---|\n");
    let base3 = [Some(base.response_s), base.engagement_s, Some(base.peak)];
    for (t, study, sims) in &averages {
        let cells: Vec<String> = (0..3)
            .map(|i| {
                let vals: Vec<f64> = sims
                    .iter()
                    .filter_map(|s| [Some(s.response_s), s.engagement_s, Some(s.peak)][i])
                    .collect();
                let model = match base3[i] {
                    Some(b) if !vals.is_empty() => {
                        format!(
                            "{:+.1}",
                            100.0 * (vals.iter().sum::<f64>() / vals.len() as f64 / b - 1.0)
                        )
                    }
                    _ => "—".to_owned(),
                };
                format!(
                    "{model} / {:+.1} %",
                    100.0 * (study[i] / study_base[i] - 1.0)
                )
            })
            .collect();
        let _ = writeln!(out, "| {t} | {} |", cells.join(" | "));
    }
    out
}

#[test]
fn readme_table_matches_the_binary() {
    let table = study_table();
    eprintln!("{table}");
    let path = repo().join("README.md");
    let readme = fs::read_to_string(&path).unwrap();
    let (Some(b), Some(e)) = (readme.find(BEGIN), readme.find(END)) else {
        panic!("README.md has no {BEGIN} … {END} markers around its headline table");
    };
    assert!(b < e, "README.md: {BEGIN} comes before {END}");
    let current = readme[b + BEGIN.len()..e].trim();
    if std::env::var_os("README_TABLE_WRITE").is_some() {
        let updated = format!(
            "{}{BEGIN}\n{}\n{}",
            &readme[..b],
            table.trim(),
            &readme[e..]
        );
        fs::write(&path, updated).unwrap();
        return;
    }
    assert_eq!(
        current,
        table.trim(),
        "README.md's headline table differs from what the binary gives (above); \
         README_TABLE_WRITE=1 cargo test --release --test e2e readme_table writes it"
    );
}
