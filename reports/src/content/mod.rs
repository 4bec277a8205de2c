//! The report's content: what a design review needs, built as a [`Document`] from a
//! [`ReportInput`] and the rendered plots. `report.md` and `report.html` are both rendered
//! from this one document.
//!
//! Order: the verdict box ([`verdict`]: the answer at a glance, each finding linked to its
//! section), study and unit reading, calibration and residuals, assumptions, statics per type
//! with pass/fail per constraint, the design search (evaluation counts, hypervolume, Pareto
//! plot and table, infeasible designs), ring speeds and acceleration (baseline vs
//! recommended), per-sprag forces, lift-off bands, the recommendation (rule, reasons,
//! margins, runner-up, robustness), the comparison with the source study's published
//! baseline, and the list of files.
//!
//! This module holds the shared block builders and [`build`]; the sections are its
//! submodules: [`study`] (study, calibration, assumptions), [`statics`], [`search`], [`runs`]
//! (ring speeds, sprag forces, lift-off, the source study's designs), [`recommendation`]
//! (with sensitivity and scatter) and [`reference`].

use crate::doc::{Block, Cell, Document, code, t};
use crate::fmt::{self, NA};
use crate::input::ReportInput;
use crate::plots::PlotOutcome;

mod published;
mod recommendation;
mod reference;
mod runs;
mod search;
mod statics;
mod study;
mod verdict;

use recommendation::{recommendation_section, scatter_section, sensitivity_section};
use reference::reference_section;
use runs::{engagement_section, forces_section, liftoff_section, study_designs_section};
use search::search_section;
use statics::statics_section;
use study::{assumptions_section, calibration_section, study_section};
use verdict::verdict_block;

/// Largest number of infeasible/failed designs listed in the report (all are in
/// `evaluations.csv`).
pub const MAX_INFEASIBLE_LISTED: usize = 40;

fn section(id: &str, title: &str, blocks: Vec<Block>) -> Block {
    Block::Section {
        id: id.into(),
        level: 2,
        title: title.into(),
        blocks,
    }
}

fn table(caption: Option<&str>, header: &[&str], rows: Vec<Vec<Cell>>) -> Block {
    Block::Table {
        caption: caption.map(str::to_owned),
        header: header.iter().map(|h| (*h).to_owned()).collect(),
        rows,
    }
}

fn figure(plot: &PlotOutcome) -> Block {
    Block::Figure {
        id: plot.html_id.into(),
        file: format!("plots/{}", plot.file_name),
        title: plot.title.clone(),
        caption: plot.caption.clone(),
        svg: plot.rendered.clone(),
    }
}

fn find_plot<'a>(plots: &'a [PlotOutcome], file: &str) -> Option<&'a PlotOutcome> {
    plots.iter().find(|p| p.file_name == file)
}

fn ms(v: f64) -> String {
    fmt::num(v * 1e3, 2)
}

fn margin_cell(margin: f64) -> Cell {
    if margin.is_finite() {
        Cell::check(fmt::num(margin, 3), margin >= 0.0)
    } else {
        Cell::plain(NA)
    }
}

/// Build the report document. `files` are the paths (relative to the output directory)
/// written alongside it.
pub fn build(input: &ReportInput, plots: &[PlotOutcome], files: &[String]) -> Document {
    let mut blocks = vec![
        verdict_block(input),
        study_section(input),
        calibration_section(input),
        assumptions_section(input),
        statics_section(input),
        search_section(input, plots),
        engagement_section(input, plots),
        forces_section(input, plots),
        liftoff_section(input, plots),
        study_designs_section(input),
        recommendation_section(input),
        sensitivity_section(input, plots),
        scatter_section(input, plots),
        reference_section(input),
    ];
    blocks.push(section(
        "files",
        "Files",
        vec![
            Block::Para(vec![t(
                "Written next to this report (tables carry units in their column names; \
                 summary.json is written last, so its presence means the set is complete):",
            )]),
            Block::List(files.iter().map(|f| vec![code(f.clone())]).collect()),
        ],
    ));
    Document {
        title: format!("Sprag clutch design review: {}", input.study.name),
        blocks,
    }
}
