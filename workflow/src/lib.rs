//! The sprag-clutch optimiser's workflows as a library: what `optimize` does, callable from
//! any front end (the command line in the root package, the Python package).
//!
//! - [`shared`]: loading a study into its [`ClutchProblem`](optimizer::clutch::problem::ClutchProblem),
//!   the unit and speed-scale sentences, the statics of a study's types ([`shared::statics`]);
//! - [`single`]: one design's engagement run, lift-off test or evaluation as a typed answer
//!   (what `optimize simulate` and `optimize evaluate` print);
//! - [`selection`]: the study's strategy and rule, the near-front pool, the rule's pick;
//! - [`decision`]: the analyses behind a recommendation (robustness, sensitivity, scatter),
//!   each a whole search through the cache on a perturbed copy of the study;
//! - [`calibrate`]: `optimize calibrate` (the engine's unknowns fitted to the reference data,
//!   the parameter file and its sidecar written) with the typed [`calibrate::CalibrateReport`];
//! - [`job`]: the main job as named steps (search → select → analyse → runs → report), with
//!   the plain [`job::Options`] as its input and [`job::JobReport`] as its answer.
//!
//! Imports go one way: `job` → `decision` → `selection` → `single` → `calibrate` → `shared` (the `layering` test fails
//! otherwise). Nothing here parses a command line, installs a signal handler or decides an
//! exit code: the caller passes an interrupt flag ([`job::Options::interrupt`]) and reads the
//! typed [`Error`].

pub mod calibrate;
pub mod decision;
pub mod job;
#[cfg(test)]
mod layering;
pub mod selection;
pub mod shared;
pub mod single;

use std::path::PathBuf;

/// Why a workflow stopped without its answer. The message names the file, key and line where
/// the cause is in the input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The study (or a file it includes) is invalid: every problem with its file, key and line.
    #[error(transparent)]
    Study(#[from] optimizer::study::StudyError),
    /// A design SPEC that does not parse or does not fit the study.
    #[error("{0}")]
    Spec(String),
    /// The run was stopped through its interrupt flag; everything completed is in the cache and
    /// running the same job again resumes.
    #[error("{0}")]
    Interrupted(String),
    /// The results folder cannot be prepared or written.
    #[error("{context}: {cause}")]
    Output {
        /// What was being done (`results folder (--out)`, `writing the results`).
        context: String,
        /// The writer's error (path and cause in words; part of this message, so not a
        /// `source` that a chain printer would repeat).
        cause: reports::ReportError,
    },
    /// The evaluation cache cannot be opened.
    #[error("opening the cache {}: {cause}", .path.display())]
    Cache {
        /// The cache directory.
        path: PathBuf,
        /// Why (part of this message).
        cause: optimizer::cache::CacheError,
    },
    /// A search could not run (invalid settings, unusable candidates, …).
    #[error("{0}")]
    Search(String),
    /// A computation failed on valid input (an impossible geometry at a type, an engine that
    /// rejects its inputs, …); `context` says where.
    #[error("{context}: {message}")]
    Failed {
        /// Where (e.g. `statics of type E`).
        context: String,
        /// What went wrong.
        message: String,
    },
}

impl Error {
    /// A [`Error::Failed`] from any displayable cause.
    pub fn failed(context: impl Into<String>, cause: impl std::fmt::Display) -> Self {
        Error::Failed {
            context: context.into(),
            message: cause.to_string(),
        }
    }

    /// Whether this is an interruption (the command line exits 130 for it).
    pub fn is_interrupted(&self) -> bool {
        matches!(self, Error::Interrupted(_))
    }
}

/// The result of a workflow step.
pub type Result<T, E = Error> = std::result::Result<T, E>;
