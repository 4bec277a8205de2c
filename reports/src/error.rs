//! Errors of the reports crate. Every variant names the file (or directory) it concerns, and
//! an I/O failure says its cause in words (a full disk, a file-size limit, a read-only
//! filesystem), not only the system's error number.

use std::io;
use std::path::{Path, PathBuf};

/// Why a report file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or directory could not be created, written, renamed or read.
    #[error("{}: {}", .path.display(), cause(.source))]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: io::Error,
    },
    /// polars could not build, write or read a table.
    #[error("{}: table error: {source}", .path.display())]
    Table {
        /// The table file concerned.
        path: PathBuf,
        /// The underlying polars error.
        #[source]
        source: polars::prelude::PolarsError,
    },
    /// The JSON summary could not be serialised.
    #[error("{}: JSON error: {source}", .path.display())]
    Json {
        /// The JSON file concerned.
        path: PathBuf,
        /// The underlying serde_json error.
        #[source]
        source: serde_json::Error,
    },
    /// The results folder (or a folder on its path) exists and is not a folder.
    #[error("{}: exists and is {what}, not a folder; give a folder for the results", .path.display())]
    NotAFolder {
        /// The path concerned.
        path: PathBuf,
        /// What it is instead ("a regular file", "a character device", …).
        what: &'static str,
    },
    /// The results folder exists and holds files that a results set does not, which replacing
    /// it would delete.
    #[error(
        "{}: holds files that are not part of a results set ({}); not replacing it: give a new or empty folder, or move them away",
        .path.display(),
        .foreign.join(", ")
    )]
    NotAResultsSet {
        /// The results folder.
        path: PathBuf,
        /// The entries that are not part of a set (relative; folders end in `/`).
        foreign: Vec<String>,
    },
    /// Writing the new results set failed; the results folder holds what it held before.
    #[error("{source} (the results folder {} was not changed)", .target.display())]
    NotWritten {
        /// The results folder.
        target: PathBuf,
        /// Why the new set could not be written or moved into place.
        #[source]
        source: Box<ReportError>,
    },
    /// The new set could not be moved into place, nor the previous one moved back.
    #[error(
        "{}: the new results set could not be moved into place ({}) and the previous set could not be moved back ({}): it is in {}",
        .path.display(),
        cause(.install),
        cause(.source),
        .backup.display()
    )]
    Restore {
        /// The results folder.
        path: PathBuf,
        /// Where the previous set is.
        backup: PathBuf,
        /// Why the new set could not be moved in.
        install: io::Error,
        /// Why the previous set could not be moved back.
        #[source]
        source: io::Error,
    },
}

impl ReportError {
    /// The file or directory the error concerns.
    pub fn path(&self) -> &Path {
        match self {
            Self::Io { path, .. }
            | Self::Table { path, .. }
            | Self::Json { path, .. }
            | Self::NotAFolder { path, .. }
            | Self::NotAResultsSet { path, .. }
            | Self::Restore { path, .. } => path,
            Self::NotWritten { source, .. } => source.path(),
        }
    }

    /// The same error with a path under `from` named under `to` instead: a file of a set
    /// staged in a temporary folder is reported where it was going to be.
    pub(crate) fn relocated(mut self, from: &Path, to: &Path) -> Self {
        match &mut self {
            Self::Io { path, .. }
            | Self::Table { path, .. }
            | Self::Json { path, .. }
            | Self::NotAFolder { path, .. } => {
                if let Ok(rel) = path.strip_prefix(from) {
                    *path = to.join(rel);
                }
            }
            Self::NotAResultsSet { .. } | Self::NotWritten { .. } | Self::Restore { .. } => {}
        }
        self
    }
}

/// An I/O error's cause in words, with the system's message and number for reference.
pub(crate) fn cause(e: &io::Error) -> String {
    use io::ErrorKind as K;
    let words = match e.kind() {
        K::StorageFull => "no space left on the device (the disk is full)",
        K::QuotaExceeded => "disk quota exceeded",
        K::FileTooLarge => {
            "file too large (over the process's file-size limit, `ulimit -f`, or the largest file the filesystem allows)"
        }
        K::ReadOnlyFilesystem => "the filesystem is read-only",
        K::PermissionDenied => "permission denied",
        K::NotADirectory => "a part of the path is not a folder",
        K::NotFound => "no such file or folder",
        _ => return e.to_string(),
    };
    format!("{words} [{e}]")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn causes_are_said_in_words() {
        let at = |errno: i32| {
            ReportError::Io {
                path: PathBuf::from("/r/report.html"),
                source: io::Error::from_raw_os_error(errno),
            }
            .to_string()
        };
        // Linux numbers: ENOSPC 28, EFBIG 27, EROFS 30.
        for (errno, words) in [
            (28, "the disk is full"),
            (27, "file-size limit"),
            (30, "read-only"),
        ] {
            let text = at(errno);
            assert!(text.starts_with("/r/report.html: "), "{text}");
            assert!(text.contains(words), "{errno}: {text}");
            assert!(text.contains(&format!("os error {errno}")), "{text}");
        }
    }
}
