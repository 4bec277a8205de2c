//! Design-review reports for the sprag-clutch optimiser.
//!
//! The crate takes one plain-data [`ReportInput`] (filled by the optimiser, or by a test)
//! and writes everything an engineer hands to a design review into one directory. It knows
//! nothing of how the numbers were produced, with one exception: `summary.json` is the
//! optimiser's own [`optimizer::summary::Summary`] type, which this crate serialises (so the
//! writer and the type that reads the file back are one):
//!
//! | file | content |
//! | --- | --- |
//! | `evaluations.parquet`, `evaluations.csv` | every design evaluated, with margins and failure reasons ([`tables`]) |
//! | `pareto.parquet`, `pareto.csv` | the reported Pareto front, same columns |
//! | `plots/pareto.svg` | peak outer-ring acceleration vs engagement time |
//! | `plots/speeds.svg`, `plots/accel.svg` | ring speeds and outer-ring acceleration, baseline vs recommended |
//! | `plots/sprag_forces.svg` | per-sprag normal force of the recommended design |
//! | `plots/liftoff.svg` | lift-off band per sprag type vs the rated overrun speed |
//! | `report.md`, `report.html` | the review document (same content; HTML self-contained) |
//! | `summary.json` | [`ReportInput::summary`] (the optimiser's typed [`optimizer::summary::Summary`]), pretty-printed with sorted keys, written last |
//!
//! Every file is written atomically (temporary file + rename, see [`atomic`]): an
//! interrupted run leaves old or complete files, never half a file. `summary.json` is
//! written last, so its presence means the whole set is complete. A plot without data is
//! skipped (its stale SVG, if any, removed) and the report says why.
//!
//! Crates used: optimizer (the `Summary` type only), polars (CSV + Parquet; only the `csv` and
//! `parquet` features), plotters (SVG backend only), serde/serde_json, tempfile (the atomic
//! writer's temporary files), thiserror. The HTML and Markdown are written by hand
//! ([`doc`]): a template engine would cost more compile time than the few hundred lines it
//! saves.
//!
//! Test support, compiled only with the `test-support` feature (the crate's own tests and the
//! binary's end-to-end tests turn it on through their dev-dependencies; the shipped binary
//! does not): `render_check`, the headless Chromium helpers of the render tests (only
//! `std::process`), and `ReportInput::example()`, a synthetic input (`example.rs`).

#![warn(missing_docs)]

pub mod atomic;
pub mod content;
pub mod doc;
mod error;
#[cfg(any(test, feature = "test-support"))]
mod example;
pub mod fmt;
pub mod input;
pub mod plots;
#[cfg(feature = "test-support")]
pub mod render_check;
pub mod tables;
pub mod trace;

use std::path::{Path, PathBuf};

pub use error::ReportError;
pub use input::*;
pub use tables::read_parquet;

/// A plot that was not drawn, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedPlot {
    /// File name under `plots/` ("speeds.svg").
    pub file_name: String,
    /// Why it was skipped (missing or non-finite data, drawing failure).
    pub reason: String,
}

/// What [`write_all`] wrote.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Written {
    /// Every file written, in the order written (absolute if `out_dir` was).
    pub files: Vec<PathBuf>,
    /// Plots that were skipped; the report names them too.
    pub skipped_plots: Vec<SkippedPlot>,
}

/// Write the whole report for `input` into `out_dir` (created with its parents if needed).
///
/// Files: see the [crate documentation](crate). Errors name the file that failed; files
/// written before the failure stay (each complete), and `summary.json` is then not written.
pub fn write_all(input: &ReportInput, out_dir: &Path) -> Result<Written, ReportError> {
    atomic::create_dir(out_dir)?;
    let plots_dir = out_dir.join("plots");
    atomic::create_dir(&plots_dir)?;
    let mut written = Written::default();

    // Tables.
    let table_err = |name: &str| {
        let path = out_dir.join(name);
        move |source| ReportError::Table { path, source }
    };
    let evaluations = tables::evaluations_frame(input).map_err(table_err("evaluations.parquet"))?;
    let pareto = tables::pareto_frame(input).map_err(table_err("pareto.parquet"))?;
    for (name, df) in [("evaluations", &evaluations), ("pareto", &pareto)] {
        let parquet = format!("{name}.parquet");
        let bytes = tables::parquet_bytes(df).map_err(table_err(&parquet))?;
        write_file(&mut written, &out_dir.join(&parquet), &bytes)?;
        let csv = format!("{name}.csv");
        let bytes = tables::csv_bytes(df).map_err(table_err(&csv))?;
        write_file(&mut written, &out_dir.join(&csv), &bytes)?;
    }

    // Plots.
    let plots = plots::render_all(input);
    for p in &plots {
        let path = plots_dir.join(p.file_name);
        match &p.rendered {
            Ok(svg) => write_file(&mut written, &path, svg.as_bytes())?,
            Err(reason) => {
                remove_stale(&path)?;
                written.skipped_plots.push(SkippedPlot {
                    file_name: p.file_name.to_owned(),
                    reason: reason.clone(),
                });
            }
        }
    }

    // Report.
    let mut listed: Vec<String> = written
        .files
        .iter()
        .filter_map(|f| f.strip_prefix(out_dir).ok())
        .map(|f| f.to_string_lossy().replace('\\', "/"))
        .collect();
    listed.extend(["report.md", "report.html", "summary.json"].map(str::to_owned));
    let document = content::build(input, &plots, &listed);
    let md = doc::to_markdown(&document);
    write_file(&mut written, &out_dir.join("report.md"), md.as_bytes())?;
    let html = doc::to_html(&document);
    write_file(&mut written, &out_dir.join("report.html"), html.as_bytes())?;

    // Summary last: its presence marks a complete set.
    let summary_path = out_dir.join("summary.json");
    let mut json = input
        .summary
        .to_json_pretty()
        .map_err(|source| ReportError::Json {
            path: summary_path.clone(),
            source,
        })?;
    json.push('\n');
    write_file(&mut written, &summary_path, json.as_bytes())?;
    Ok(written)
}

fn write_file(written: &mut Written, path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    atomic::write_atomic(path, bytes)?;
    written.files.push(path.to_path_buf());
    Ok(())
}

/// Remove a plot left by an earlier run that this run skipped, so the directory never
/// shows a plot that does not belong to the report.
fn remove_stale(path: &Path) -> Result<(), ReportError> {
    match std::fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(ReportError::Io {
            path: path.to_path_buf(),
            source,
        }),
    }
}
