//! Design-review reports for the sprag-clutch optimiser.
//!
//! The crate takes one plain-data [`ReportInput`] (filled by the optimiser, or by a test)
//! and writes everything an engineer hands to a design review into one directory. It knows
//! nothing of how the numbers were produced. The output schema is owned here, in [`schema`]:
//! [`schema::Summary`] is what `summary.json` holds (so the writer and the type that reads the
//! file back are one), and the report reads its analyses from the same value:
//!
//! | file | content |
//! | --- | --- |
//! | `evaluations.parquet`, `evaluations.csv` | every design evaluated, with margins and failure reasons ([`tables`]) |
//! | `pareto.parquet`, `pareto.csv` | the reported Pareto front, same columns |
//! | `plots/pareto.svg` | peak outer-ring acceleration vs engagement time, the front labelled in a column beside the chart |
//! | `plots/speeds.svg`, `plots/accel.svg` | ring speeds and outer-ring acceleration, baseline vs recommended |
//! | `plots/sprag_forces.svg` | per-sprag normal force of the recommended design (the force the Hertz strength check reads) |
//! | `plots/liftoff.svg` | lift-off band per sprag type vs the rated overrun speed |
//! | `report.md`, `report.html` | the review document (same content; HTML self-contained), a verdict box at the top |
//! | `summary.json` | [`ReportInput::summary`] (the typed [`schema::Summary`]), pretty-printed with sorted keys, written last |
//!
//! The set is written whole ([`output`]): into a temporary sibling folder that is renamed into
//! place at the end, so a reader (or an interrupted or failed run) sees the old complete set
//! or the new one, never a mix and never half a file. `summary.json` is written last. A plot
//! without data is skipped and the report says why. Files are readable by everyone (0644
//! under the usual umask).
//!
//! The report's interpretations (designs within the model's resolution, the scatter's effect on
//! the rule's choice) are derived from the input in [`assess`], shared by the verdict box and
//! the sections.
//!
//! Crates used: optimizer (the search's and the study's types that the schema embeds: the
//! termination, the selection rule, the unit reading, the acquisition and proposal), polars (CSV + Parquet; only the `csv` and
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

mod analyses;
pub mod assess;
pub mod atomic;
pub mod content;
pub mod doc;
mod error;
#[cfg(any(test, feature = "test-support"))]
mod example;
pub mod fmt;
pub mod input;
pub mod labels;
pub mod output;
pub mod plots;
#[cfg(feature = "test-support")]
pub mod render_check;
pub mod schema;
pub mod tables;
pub mod trace;

use std::path::{Path, PathBuf};

pub use error::ReportError;
pub use input::*;
pub use output::OutputDir;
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
    /// Problems that did not stop the set from being written (a previous set that could not
    /// be deleted after the new one was in place).
    pub warnings: Vec<String>,
}

/// Write the whole report for `input` as the results folder `out_dir` (its parents created if
/// needed): [`OutputDir::prepare`] then [`write_set`].
pub fn write_all(input: &ReportInput, out_dir: &Path) -> Result<Written, ReportError> {
    write_set(input, &OutputDir::prepare(out_dir)?)
}

/// Write the whole report for `input` as the results folder `out` (checked beforehand by
/// [`OutputDir::prepare`]).
///
/// Files: see the [crate documentation](crate). The set is written whole ([`output`]): on
/// error (which names the file that failed and why) the folder is left as it was.
pub fn write_set(input: &ReportInput, out: &OutputDir) -> Result<Written, ReportError> {
    let (mut written, note) = out.write_with(|dir| write_files(input, dir))?;
    for f in &mut written.files {
        *f = out.path().join(&*f);
    }
    written.warnings.extend(note);
    Ok(written)
}

/// Writes the set into the empty folder `dir`; the files listed are relative to it.
fn write_files(input: &ReportInput, dir: &Path) -> Result<Written, ReportError> {
    let plots_dir = dir.join("plots");
    std::fs::create_dir(&plots_dir).map_err(|source| ReportError::Io {
        path: plots_dir.clone(),
        source,
    })?;
    let mut written = Written::default();
    let files = &mut written.files;
    let write_file = |files: &mut Vec<PathBuf>, name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        output::write_new_file(&path, bytes).map_err(|source| ReportError::Io { path, source })?;
        files.push(PathBuf::from(name));
        Ok::<(), ReportError>(())
    };

    // Tables.
    let table_err = |name: &str| {
        let path = dir.join(name);
        move |source| ReportError::Table { path, source }
    };
    let evaluations = tables::evaluations_frame(input).map_err(table_err("evaluations.parquet"))?;
    let pareto = tables::pareto_frame(input).map_err(table_err("pareto.parquet"))?;
    for (name, df) in [("evaluations", &evaluations), ("pareto", &pareto)] {
        let parquet = format!("{name}.parquet");
        let bytes = tables::parquet_bytes(df).map_err(table_err(&parquet))?;
        write_file(files, &parquet, &bytes)?;
        let csv = format!("{name}.csv");
        let bytes = tables::csv_bytes(df).map_err(table_err(&csv))?;
        write_file(files, &csv, &bytes)?;
    }

    // Plots.
    let plots = plots::render_all(input);
    let mut skipped_plots = Vec::new();
    for p in &plots {
        match &p.rendered {
            Ok(svg) => write_file(files, &format!("plots/{}", p.file_name), svg.as_bytes())?,
            Err(reason) => skipped_plots.push(SkippedPlot {
                file_name: p.file_name.to_owned(),
                reason: reason.clone(),
            }),
        }
    }

    // Report.
    let listed: Vec<String> = {
        let mut v: Vec<String> = files
            .iter()
            .map(|f| f.to_string_lossy().replace('\\', "/"))
            .collect();
        v.extend(["report.md", "report.html", "summary.json"].map(str::to_owned));
        v
    };
    let document = content::build(input, &plots, &listed);
    write_file(files, "report.md", doc::to_markdown(&document).as_bytes())?;
    write_file(files, "report.html", doc::to_html(&document).as_bytes())?;

    // Summary last: inside the staged folder too, its presence marks a complete set.
    let mut json = input
        .summary
        .to_json_pretty()
        .map_err(|source| ReportError::Json {
            path: dir.join("summary.json"),
            source,
        })?;
    json.push('\n');
    write_file(files, "summary.json", json.as_bytes())?;
    written.skipped_plots = skipped_plots;
    Ok(written)
}
