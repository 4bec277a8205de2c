//! The real `report.html` of a main-job run renders in headless Chromium (the approach of
//! `reports/tests/chromium.rs`, applied to the binary's output instead of the example input).
//!
//! * `--dump-dom`: the rendered DOM has the Pareto figure (`id="pareto-plot"`, an inline SVG
//!   with markers), the tornado chart (`id="tornado-plot"`) and the Monte Carlo histogram
//!   (`id="scatter-plot"`), each an SVG with bars, the recommendation section (`id="recommendation"`) naming the design that
//!   `summary.json` recommends, and one inline SVG per `plots/*.svg` file.
//! * `--screenshot`: a PNG of the window size that is far larger than the screenshot of an
//!   empty page of the same size (so something painted; this package has no PNG decoder: the
//!   pixel-level checks live in the reports crate's test).
//!
//! * Measured in the page ([`reports::render_check::measure_in_page`], a script reading
//!   `getBoundingClientRect` / `getBBox` in Chromium): the verdict box comes before and above
//!   the first section; no two Pareto labels' boxes intersect, none crosses an axis line or
//!   leaves the SVG; every numeric table cell (right-aligned, or in a column whose header
//!   names a unit) is a number.
//! * Without a browser: the recommendation's Hertz strength margin (summary.json) and the
//!   force plot's marked peak agree — the same force (the table's and the plot's peak) through
//!   the same Hertz line-contact formula (p0 ∝ √N within a sprag type).
//!
//! All of them read one main-job run ([`report_run`]).
//!
//! Without Chromium the test fails with a message saying what is missing.
//! Set `CHROMIUM` to use a browser binary outside `PATH`. Chromium is run by
//! [`reports::render_check`], shared with the reports crate's test.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::common::*;
use reports::render_check::{
    REPORT_MEASUREMENT_SCRIPT, chromium_for_test, dump_dom, measure_in_page,
};

const WIDTH: u32 = 1200;
const HEIGHT: u32 = 3000;

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(
        bytes.len() > 24 && bytes[..8] == *b"\x89PNG\r\n\x1a\n" && &bytes[12..16] == b"IHDR",
        "a PNG file"
    );
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

/// A `WIDTH` × `HEIGHT` screenshot of `url`: the PNG's bytes.
fn screenshot(bin: &Path, work: &Path, tag: &str, url: &str) -> Vec<u8> {
    let png = work.join(format!("{tag}.png"));
    reports::render_check::screenshot(bin, work, tag, url, (WIDTH, HEIGHT), &png);
    fs::read(&png).unwrap_or_else(|e| panic!("screenshot {} written: {e}", png.display()))
}

/// The main job on the bundled study, run once for every test of this module: (work
/// folder, results folder).
fn report_run() -> &'static (PathBuf, PathBuf) {
    static RUN: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = work_dir("report_render");
        let (run, out) = main_job(&dir, &study(), "out", &dir.join("cache"), &["--quiet"]);
        run.expect_code(0);
        (dir, out)
    })
}

/// The page measurement of the run's report.html ([`REPORT_MEASUREMENT_SCRIPT`]), once.
fn measurement() -> &'static serde_json::Value {
    static M: OnceLock<serde_json::Value> = OnceLock::new();
    M.get_or_init(|| {
        let (dir, out) = report_run();
        let text = measure_in_page(
            &chromium_for_test(),
            dir,
            "measure",
            &out.join("report.html"),
            REPORT_MEASUREMENT_SCRIPT,
        );
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("measurement JSON: {e}: {text}"))
    })
}

/// An axis-aligned box from a measurement entry: (x0, y0, x1, y1).
fn bbox(v: &serde_json::Value) -> (f64, f64, f64, f64) {
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    (f("x"), f("y"), f("x") + f("w"), f("y") + f("h"))
}

#[test]
fn verdict_box_is_above_the_first_section() {
    let m = measurement();
    assert!(
        m["verdict"].is_object(),
        "the report has a verdict box (id=\"verdict\")"
    );
    assert!(
        m["verdict_precedes_first_section"].as_bool().unwrap(),
        "the verdict box comes before the first section in the document"
    );
    let (v, s) = (bbox(&m["verdict"]), bbox(&m["first_section"]));
    assert!(
        v.3 <= s.1,
        "the verdict box (bottom at {} px) lies above the first section (top at {} px)",
        v.3,
        s.1
    );
    assert!(v.3 - v.1 > 50.0, "the verdict box has content: {v:?}");
}

#[test]
fn pareto_labels_overlap_neither_each_other_nor_the_axes() {
    let m = measurement();
    let labels: Vec<(String, (f64, f64, f64, f64))> = m["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| (l["text"].as_str().unwrap().to_owned(), bbox(l)))
        .collect();
    assert!(
        labels.len() >= 2,
        "the Pareto plot labels its designs: {labels:?}"
    );
    let axes: Vec<(f64, f64, f64, f64)> = m["axes"].as_array().unwrap().iter().map(bbox).collect();
    assert_eq!(
        axes.len(),
        2,
        "two axis lines found in the Pareto SVG: {axes:?}"
    );
    let (w, h) = (
        m["pareto_size"]["w"].as_f64().unwrap(),
        m["pareto_size"]["h"].as_f64().unwrap(),
    );
    let intersects = |a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)| {
        a.0 <= b.2 && b.0 <= a.2 && a.1 <= b.3 && b.1 <= a.3
    };
    for (i, (ta, a)) in labels.iter().enumerate() {
        assert!(a.2 > a.0 && a.3 > a.1, "label {ta:?} has a size: {a:?}");
        for (tb, b) in &labels[i + 1..] {
            assert!(
                !intersects(*a, *b),
                "Pareto labels {ta:?} {a:?} and {tb:?} {b:?} overlap"
            );
        }
        for axis in &axes {
            assert!(
                !intersects(*a, *axis),
                "Pareto label {ta:?} {a:?} crosses the axis {axis:?}"
            );
        }
        assert!(
            a.0 >= 0.0 && a.1 >= 0.0 && a.2 <= w && a.3 <= h,
            "Pareto label {ta:?} {a:?} leaves the {w} × {h} plot"
        );
    }
}

/// Whether a table cell's text is a number ("12.5", "-3", "+2.1 %", "40 %", "1.2e-3") or a
/// range of two ("1826.3–1877.2").
fn is_number(text: &str) -> bool {
    let one = |s: &str| {
        let s = s
            .trim()
            .trim_end_matches('%')
            .trim()
            .trim_start_matches('+');
        s.parse::<f64>().is_ok_and(f64::is_finite)
    };
    match text.split_once('–') {
        Some((a, b)) => one(a) && one(b),
        None => one(text),
    }
}

#[test]
fn numeric_table_cells_are_numbers() {
    let m = measurement();
    let tables = m["tables"].as_array().unwrap();
    assert!(tables.len() > 5, "the report has its tables");
    let mut checked = 0;
    for t in tables {
        let header: Vec<&str> = t["header"]
            .as_array()
            .unwrap()
            .iter()
            .map(|h| h.as_str().unwrap())
            .collect();
        for row in t["rows"].as_array().unwrap() {
            for (c, cell) in row.as_array().unwrap().iter().enumerate() {
                let text = cell["text"].as_str().unwrap();
                let numeric = cell["num"].as_bool().unwrap()
                    || header.get(c).is_some_and(|h| h.trim_end().ends_with(']'));
                assert!(
                    !text
                        .split(|c: char| c.is_whitespace() || c == '(' || c == ')' || c == ',')
                        .any(|w| ["NaN", "inf", "-inf", "n/a"].contains(&w)),
                    "table {header:?}: cell {text:?} holds no value"
                );
                // "—" (not applicable) and "never" (an event that did not happen) are no values.
                if numeric && !["—", "never"].contains(&text.trim()) {
                    assert!(
                        is_number(text),
                        "table {header:?}, column {:?}: the numeric cell {text:?} is not a number",
                        header.get(c)
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} numeric cells checked");
}

/// The rows of the Markdown table in `md` whose header line starts with `header_start`.
fn md_table(md: &str, header_start: &str) -> Vec<Vec<String>> {
    let at = md
        .find(header_start)
        .unwrap_or_else(|| panic!("report.md has a table headed {header_start:?}"));
    md[at..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_owned())
                .collect()
        })
        .collect()
}

#[test]
fn strength_margin_and_plotted_peak_force_agree() {
    let (_, out) = report_run();
    let s = summary(out);
    let margin = s
        .recommended
        .as_ref()
        .and_then(|r| r.margins.get("strength_hertz").copied().flatten())
        .expect("the recommendation has a strength_hertz margin");
    // The strength table: slot, type, peak checked force, p0 at it, p0 / limit, total force.
    let md = fs::read_to_string(out.join("report.md")).unwrap();
    let rows = md_table(&md, "| slot | type | peak checked force");
    assert!(!rows.is_empty(), "the strength table has rows");
    let num = |r: &Vec<String>, i: usize| -> f64 {
        r[i].parse()
            .unwrap_or_else(|e| panic!("strength table cell {:?}: {e}", r[i]))
    };
    // The checked sprag: the largest force (equal sprags tie; any of them).
    let top = rows
        .iter()
        .max_by(|a, b| num(a, 2).total_cmp(&num(b, 2)))
        .unwrap();
    // 1. The largest force's p0 / limit is the check's margin.
    assert!(
        (1.0 - num(top, 4) - margin).abs() < 2e-4,
        "strength margin {margin} against p0/limit {} at the table's largest force",
        num(top, 4)
    );
    // 2. The plot marks that force: its peak label names the same force and slot.
    let svg = fs::read_to_string(out.join("plots/sprag_forces.svg")).unwrap();
    let slot_at = svg
        .find(" N (slot ")
        .expect("the force plot labels its largest peak");
    let label_at = svg[..slot_at].rfind('>').unwrap() + 1;
    let label = svg[label_at..label_at + svg[label_at..].find("</text>").unwrap()].trim();
    assert!(label.starts_with("peak "), "the peak label: {label:?}");
    let plotted: f64 = label["peak ".len()..label.find(" N").unwrap()]
        .trim()
        .parse()
        .unwrap();
    let slot = &label[label.find("(slot ").unwrap() + 6..label.find(')').unwrap()];
    let slot_row = rows
        .iter()
        .find(|r| r[0] == slot)
        .unwrap_or_else(|| panic!("the plot's peak slot {slot} is in the strength table"));
    assert!(
        (num(slot_row, 2) - num(top, 2)).abs() <= 0.051,
        "the plot's peak ({label}) is at a sprag carrying the largest checked force"
    );
    assert!(
        (plotted - num(top, 2)).abs() <= 0.051,
        "the plot's peak {plotted} N is the table's checked force {} N",
        num(top, 2)
    );
    assert!(
        num(top, 5) > plotted,
        "the total force with damping ({}) is not the one plotted ({plotted})",
        num(top, 5)
    );
    // 3. The same Hertz formula: p0 = c √N for every loaded sprag of the type, so the check's
    //    pressure at the plotted force is the one the type's other sprags give.
    let p_check = num(top, 3);
    let c_top = p_check / plotted.sqrt();
    let same_type: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| r[1] == top[1] && r[0] != top[0] && num(r, 2) > 0.05 * plotted)
        .collect();
    for r in &same_type {
        let c = num(r, 3) / num(r, 2).sqrt();
        assert!(
            (c / c_top - 1.0).abs() < 2e-3,
            "slot {}: p0 / √N = {c} against {c_top} at the plotted peak",
            r[0]
        );
    }
}

#[test]
fn real_report_renders_in_headless_chromium() {
    let bin = chromium_for_test();
    let (dir, out) = report_run();
    let (dir, out) = (dir.as_path(), out.as_path());
    let design = summary(out).recommended.expect("a recommendation").design;
    let html = fs::canonicalize(out.join("report.html")).unwrap();
    let url = format!("file://{}", html.display());

    // The rendered DOM.
    let dom = dump_dom(&bin, dir, "dom", &url);
    let fig_at = dom
        .find("id=\"pareto-plot\"")
        .unwrap_or_else(|| panic!("rendered DOM has id=\"pareto-plot\" ({} bytes)", dom.len()));
    let fig_end = dom[fig_at..].find("</figure>").expect("the figure closes");
    let fig = &dom[fig_at..fig_at + fig_end];
    assert!(
        fig.contains("<svg") && fig.contains("<circle"),
        "Pareto SVG with markers"
    );
    let rec_at = dom
        .find("id=\"recommendation\"")
        .expect("rendered DOM has id=\"recommendation\"");
    let rec_end = dom[rec_at..]
        .find("</section>")
        .expect("the section closes");
    let rec = &dom[rec_at..rec_at + rec_end];
    assert!(
        rec.contains(&design),
        "the recommendation section names {design}"
    );
    // The tornado chart and the Monte Carlo histogram: present, with an SVG that draws bars.
    for id in ["tornado-plot", "scatter-plot"] {
        let at = dom
            .find(&format!("id=\"{id}\""))
            .unwrap_or_else(|| panic!("rendered DOM has id=\"{id}\""));
        let end = dom[at..].find("</figure>").expect("the figure closes");
        let fig = &dom[at..at + end];
        assert!(
            fig.contains("<svg") && fig.matches("<rect").count() > 3,
            "{id}: a non-blank SVG (bars drawn)"
        );
    }
    let plots = fs::read_dir(out.join("plots"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "svg"))
        .count();
    assert!(plots > 0);
    assert_eq!(
        dom.matches("<svg").count(),
        plots,
        "one inline SVG per plot file"
    );

    // The screenshot, against an empty page of the same size.
    let blank_html = dir.join("blank.html");
    fs::write(&blank_html, "<!doctype html><html><body></body></html>").unwrap();
    let blank = screenshot(
        &bin,
        dir,
        "blank",
        &format!(
            "file://{}",
            fs::canonicalize(&blank_html).unwrap().display()
        ),
    );
    let shot = screenshot(&bin, dir, "report", &url);
    assert_eq!(png_size(&shot), (WIDTH, HEIGHT), "screenshot size");
    assert_eq!(png_size(&blank), (WIDTH, HEIGHT));
    eprintln!(
        "report screenshot {} bytes, empty page {} bytes",
        shot.len(),
        blank.len()
    );
    assert!(
        shot.len() > 10 * blank.len().max(1000),
        "the report screenshot ({} bytes) is not much more than an empty page's ({} bytes)",
        shot.len(),
        blank.len()
    );
}
