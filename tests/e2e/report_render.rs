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
//! Without Chromium the test fails with a message saying what is missing.
//! Set `CHROMIUM` to use a browser binary outside `PATH`. Chromium is run by
//! [`reports::render_check`], shared with the reports crate's test.

use std::fs;
use std::path::Path;

use crate::common::*;
use reports::render_check::{chromium_for_test, dump_dom};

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

#[test]
fn real_report_renders_in_headless_chromium() {
    let bin = chromium_for_test();
    let dir = work_dir("report_render");
    let (run, out) = main_job(&dir, &study(), "out", &dir.join("cache"), &["--quiet"]);
    run.expect_code(0);
    let design = summary(&out)["recommended"]["design"]
        .as_str()
        .expect("a recommendation")
        .to_string();
    let html = fs::canonicalize(out.join("report.html")).unwrap();
    let url = format!("file://{}", html.display());

    // The rendered DOM.
    let dom = dump_dom(&bin, &dir, "dom", &url);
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
        &dir,
        "blank",
        &format!(
            "file://{}",
            fs::canonicalize(&blank_html).unwrap().display()
        ),
    );
    let shot = screenshot(&bin, &dir, "report", &url);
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
