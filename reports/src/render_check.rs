//! Headless Chromium helpers used by the render tests.
//!
//! Shared by this crate's `tests/chromium.rs` (the example report, with pixel checks) and the
//! binary's `tests/e2e/report_render.rs` (the report of a real main-job run). Compiled only
//! with the `test-support` feature, which the tests turn on; the shipped binary does not have it. The report
//! itself never calls them. Only `std` is used (`std::process` to run the browser), so the
//! module adds no dependency.
//!
//! The helpers are for tests: they panic, with a message that says what went wrong, instead
//! of returning errors.
//!
//! Without Chromium a render test fails, saying what is missing and how to install it (see
//! [`chromium_for_test`]): a render check that did not run must not report ok. `scripts/test.sh`
//! installs Debian's `chromium` first. Set `CHROMIUM` to use a browser binary outside `PATH`.

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long one Chromium run may take before it is killed and the test fails.
pub const TIMEOUT: Duration = Duration::from_secs(120);

/// The Chromium binary: `$CHROMIUM` if set and not empty, else `chromium` or
/// `chromium-browser` on `PATH`.
pub fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

/// The Chromium binary for a render test.
///
/// # Panics
///
/// If Chromium is missing (neither `$CHROMIUM` nor `chromium` / `chromium-browser` on
/// `PATH`): the message says what is missing and how to install it, so that the test fails
/// instead of passing without rendering.
pub fn chromium_for_test() -> PathBuf {
    find_chromium().unwrap_or_else(|| {
        panic!(
            "chromium is missing: this render test needs a headless Chromium. Install it \
             (Debian: apt-get install -y chromium; `bash scripts/test.sh` does this) or set CHROMIUM to \
             the browser binary"
        )
    })
}

/// Runs Chromium headless on `url` with `extra` arguments, in a fresh profile under `work`
/// (removed afterwards); returns the file its stdout went to (`work/<tag>.stdout`; stderr
/// goes to `work/<tag>.stderr`).
///
/// # Panics
///
/// If Chromium cannot be started, does not finish within [`TIMEOUT`] (it is killed), or
/// exits unsuccessfully (the message quotes the last 20 lines of its stderr).
pub fn run_chromium(bin: &Path, work: &Path, tag: &str, extra: &[String], url: &str) -> PathBuf {
    let profile = work.join(format!("profile-{tag}"));
    let _ = fs::remove_dir_all(&profile);
    let stdout_file = work.join(format!("{tag}.stdout"));
    let stderr_file = work.join(format!("{tag}.stderr"));
    let mut child = Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .stdin(Stdio::null())
        .stdout(File::create(&stdout_file).unwrap())
        .stderr(File::create(&stderr_file).unwrap())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", bin.display()));
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium ({tag}) did not finish within {TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let stderr = fs::read_to_string(&stderr_file).unwrap_or_default();
    let tail: Vec<&str> = stderr.lines().rev().take(20).collect();
    assert!(
        status.success(),
        "chromium ({tag}) failed with {status}; stderr tail:\n{}",
        tail.into_iter().rev().collect::<Vec<_>>().join("\n")
    );
    let _ = fs::remove_dir_all(&profile);
    stdout_file
}

/// Screenshot of `url` in a `width` × `height` window, written to `png`.
///
/// # Panics
///
/// As [`run_chromium`].
pub fn screenshot(
    bin: &Path,
    work: &Path,
    tag: &str,
    url: &str,
    (width, height): (u32, u32),
    png: &Path,
) {
    run_chromium(
        bin,
        work,
        tag,
        &[
            format!("--window-size={width},{height}"),
            format!("--screenshot={}", png.display()),
        ],
        url,
    );
}

/// The DOM of `url` after rendering (`--dump-dom`).
///
/// # Panics
///
/// As [`run_chromium`], and if the dumped DOM cannot be read.
pub fn dump_dom(bin: &Path, work: &Path, tag: &str, url: &str) -> String {
    let stdout_file = run_chromium(bin, work, tag, &["--dump-dom".to_owned()], url);
    fs::read_to_string(&stdout_file)
        .unwrap_or_else(|e| panic!("reading the DOM dumped to {}: {e}", stdout_file.display()))
}

/// Element id of the `<pre>` a measuring script writes its JSON into (see
/// [`measure_in_page`]).
pub const MEASUREMENT_ID: &str = "render-check-measurement";

/// Runs `script` in the rendered page of the HTML file `html` and returns what it measured.
///
/// The HTML is copied into `work` (`<tag>.html`) with the script appended before `</body>`;
/// the script must set the text of `<pre id="render-check-measurement">` (which this helper
/// adds to the page) to its result, e.g. `JSON.stringify(...)`. Chromium loads the copy, runs
/// the script, and the dumped DOM's `<pre>` is returned, HTML entities decoded.
///
/// # Panics
///
/// As [`run_chromium`], if `html` cannot be read or the copy written, and if the dumped DOM
/// holds no measurement.
pub fn measure_in_page(bin: &Path, work: &Path, tag: &str, html: &Path, script: &str) -> String {
    let text = fs::read_to_string(html)
        .unwrap_or_else(|e| panic!("reading {} to measure it: {e}", html.display()));
    let at = text.rfind("</body>").unwrap_or(text.len());
    let page = format!(
        "{}<pre id=\"{MEASUREMENT_ID}\"></pre>\n<script>\n{script}\n</script>\n{}",
        &text[..at],
        &text[at..]
    );
    let copy = work.join(format!("{tag}.html"));
    fs::write(&copy, page).unwrap_or_else(|e| panic!("writing {}: {e}", copy.display()));
    let copy = fs::canonicalize(&copy).unwrap();
    let dom = dump_dom(bin, work, tag, &format!("file://{}", copy.display()));
    let open = format!("<pre id=\"{MEASUREMENT_ID}\">");
    let start = dom
        .find(&open)
        .unwrap_or_else(|| panic!("the dumped DOM of {tag} holds no measurement"))
        + open.len();
    let end = start
        + dom[start..]
            .find("</pre>")
            .expect("the measurement's <pre> closes");
    dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&amp;", "&")
}

/// A script for [`measure_in_page`] that measures a report: the verdict box's and the first
/// section's positions and document order, the bounding boxes (SVG user units, `getBBox`) of
/// the Pareto plot's labels (`text.pareto-label`) and of its axes (the long black polylines
/// plotters draws), the SVG's size, and every table's header and cells.
pub const REPORT_MEASUREMENT_SCRIPT: &str = r#"(function () {
  const box = (b) => ({ x: b.x, y: b.y, w: b.width, h: b.height });
  const out = {};
  const verdict = document.getElementById('verdict');
  const first = document.querySelector('section');
  out.verdict = verdict ? box(verdict.getBoundingClientRect()) : null;
  out.first_section = first ? box(first.getBoundingClientRect()) : null;
  out.verdict_precedes_first_section = !!(verdict && first &&
    (verdict.compareDocumentPosition(first) & Node.DOCUMENT_POSITION_FOLLOWING));
  const svg = document.querySelector('#pareto-plot svg');
  out.pareto_size = svg ? { w: svg.width.baseVal.value, h: svg.height.baseVal.value } : null;
  out.labels = svg ? [...svg.querySelectorAll('text.pareto-label')].map((t) =>
    Object.assign({ text: t.textContent }, box(t.getBBox()))) : [];
  out.axes = svg ? [...svg.querySelectorAll('polyline')]
    .filter((p) => (p.getAttribute('stroke') || '').toUpperCase() === '#000000' &&
      !p.classList.contains('pareto-leader'))
    .map((p) => box(p.getBBox()))
    .filter((b) => b.w > 200 || b.h > 200) : [];
  out.tables = [...document.querySelectorAll('table')].map((t) => ({
    header: [...t.querySelectorAll('thead th')].map((th) => th.textContent),
    rows: [...t.querySelectorAll('tbody tr')].map((tr) =>
      [...tr.querySelectorAll('td')].map((td) => ({ text: td.textContent, num: td.classList.contains('num') }))),
  }));
  document.getElementById('render-check-measurement').textContent = JSON.stringify(out);
})();"#;
