//! A results folder written whole.
//!
//! [`OutputDir::prepare`] checks, before any work, that the folder can be created and written:
//! its parent is created, a probe folder is made (and removed) beside the target, and an
//! existing target must be a folder holding nothing but a results set ([`SET_FILES`] and
//! `plots/*.svg`), so replacing it can never delete someone's other files.
//!
//! [`OutputDir::write_with`] writes the whole set into a fresh sibling folder (same parent, so
//! the final rename is atomic and never crosses a filesystem) and then moves it into place.
//! An existing set is first renamed to a sibling backup, the new set renamed in, the backup
//! deleted; if the second rename fails the backup is renamed back. A reader sees the old
//! complete set, (for a moment) no set, or the new complete set, never a mix. On any failure
//! the sibling folder is deleted and the target is left as it was.
//!
//! Files are created with mode 0666 and folders 0777, less the process's umask (0644 and
//! 0755 under the usual 022): the temporary-file crate's default of 0600 is for secrets, and
//! a results set is meant to be shared.

use std::ffi::OsString;
use std::fs;
use std::io::Write;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use crate::ReportError;

/// The entries of a results folder (what [`crate::write_all`] writes): its files and the
/// `plots` folder, which holds only `*.svg`.
pub const SET_FILES: [&str; 8] = [
    "evaluations.parquet",
    "evaluations.csv",
    "pareto.parquet",
    "pareto.csv",
    "report.md",
    "report.html",
    "summary.json",
    "plots",
];

/// A results folder checked by [`OutputDir::prepare`], to be written by
/// [`OutputDir::write_with`].
#[derive(Debug, Clone)]
pub struct OutputDir {
    /// The folder as given (used in messages).
    given: PathBuf,
    /// The folder's parent, resolved (symbolic links followed).
    parent: PathBuf,
    /// The folder's name in its parent.
    name: OsString,
}

impl OutputDir {
    /// Checks that `dir` can be written as a whole results set, before any work: creates its
    /// parent if needed, makes and removes a probe folder beside it, and checks that an
    /// existing `dir` is a folder holding only a results set (see the [module docs](self)).
    pub fn prepare(dir: &Path) -> Result<Self, ReportError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ReportError::Io { path, source }
        };
        // An existing target (or a link to one) is resolved, so a link keeps pointing at the
        // replaced folder.
        let resolved = match fs::metadata(dir) {
            Ok(_) => fs::canonicalize(dir).map_err(io(dir))?,
            Err(_) => {
                let parent = match dir.parent() {
                    Some(p) if !p.as_os_str().is_empty() => p,
                    _ => Path::new("."),
                };
                create_parent(parent)?;
                let Some(name) = dir.file_name() else {
                    return Err(ReportError::NotAFolder {
                        path: dir.to_path_buf(),
                        what: "not a folder name",
                    });
                };
                fs::canonicalize(parent).map_err(io(parent))?.join(name)
            }
        };
        let (Some(parent), Some(name)) = (resolved.parent(), resolved.file_name()) else {
            return Err(ReportError::NotAFolder {
                path: dir.to_path_buf(),
                what: "the root folder, which cannot be replaced",
            });
        };
        let out = OutputDir {
            given: dir.to_path_buf(),
            parent: parent.to_path_buf(),
            name: name.to_os_string(),
        };
        out.check_target()?;
        // The probe: the same kind of sibling folder the set is written into, with one file.
        let probe = out.sibling_dir("probe")?;
        let file = probe.path().join("probe");
        write_new_file(&file, b"probe").map_err(|source| ReportError::Io {
            path: out.parent.clone(),
            source,
        })?;
        probe.close().map_err(io(&out.parent))?;
        Ok(out)
    }

    /// The results folder as given.
    pub fn path(&self) -> &Path {
        &self.given
    }

    /// The resolved target folder.
    fn target(&self) -> PathBuf {
        self.parent.join(&self.name)
    }

    /// Runs `write` on a fresh, empty sibling folder, then moves that folder into place as
    /// the results folder (see the [module docs](self)). Errors from `write` are reported at
    /// the file's final path; on any error the target is left as it was and the sibling folder
    /// is removed. Returns `write`'s value and any note about a backup that could not be
    /// removed after the new set was in place.
    pub fn write_with<T>(
        &self,
        write: impl FnOnce(&Path) -> Result<T, ReportError>,
    ) -> Result<(T, Option<String>), ReportError> {
        let unchanged = |source: ReportError| ReportError::NotWritten {
            target: self.given.clone(),
            source: Box::new(source),
        };
        let staged = self.sibling_dir("new").map_err(unchanged)?;
        let value = write(staged.path())
            .map_err(|e| e.relocated(staged.path(), &self.given))
            .map_err(unchanged)?;
        // The set must reach the disk before the rename makes it the results folder.
        sync_dir(staged.path())
            .map_err(|source| ReportError::Io {
                path: self.given.clone(),
                source,
            })
            .map_err(unchanged)?;
        self.check_target().map_err(unchanged)?;
        let note = self.install(staged)?;
        Ok((value, note))
    }

    /// Moves the staged folder into place (see the [module docs](self)).
    fn install(&self, staged: tempfile::TempDir) -> Result<Option<String>, ReportError> {
        let target = self.target();
        let io = |source| ReportError::NotWritten {
            target: self.given.clone(),
            source: Box::new(ReportError::Io {
                path: self.given.clone(),
                source,
            }),
        };
        if fs::symlink_metadata(&target).is_err() {
            fs::rename(staged.path(), &target).map_err(io)?;
            // Renamed away: nothing left for the guard to remove.
            let _ = staged.keep();
            let _ = sync_dir(&self.parent);
            return Ok(None);
        }
        // The backup's name is reserved as an empty folder, which the rename replaces.
        let backup = self
            .sibling_dir("old")
            .map_err(|e| ReportError::NotWritten {
                target: self.given.clone(),
                source: Box::new(e),
            })?;
        fs::rename(&target, backup.path()).map_err(io)?;
        if let Err(e) = fs::rename(staged.path(), &target) {
            return match fs::rename(backup.path(), &target) {
                Ok(()) => {
                    let _ = backup.keep();
                    Err(io(e))
                }
                Err(restore) => {
                    let backup = backup.keep();
                    Err(ReportError::Restore {
                        path: self.given.clone(),
                        backup,
                        install: e,
                        source: restore,
                    })
                }
            };
        }
        let _ = staged.keep();
        let _ = sync_dir(&self.parent);
        let path = backup.path().to_path_buf();
        Ok(backup.close().err().map(|e| {
            format!(
                "the previous results set could not be deleted from {}: {}",
                path.display(),
                crate::error::cause(&e)
            )
        }))
    }

    /// A new, empty hidden folder beside the target (`.<name>.<what>-XXXXXX`), removed when
    /// dropped.
    fn sibling_dir(&self, what: &str) -> Result<tempfile::TempDir, ReportError> {
        let mut prefix = OsString::from(".");
        prefix.push(&self.name);
        prefix.push(format!(".{what}-"));
        tempfile::Builder::new()
            .prefix(&prefix)
            .permissions(fs::Permissions::from_mode(0o777))
            .tempdir_in(&self.parent)
            .map_err(|source| ReportError::Io {
                path: self.parent.clone(),
                source,
            })
    }

    /// An existing target must be a folder holding only a results set.
    fn check_target(&self) -> Result<(), ReportError> {
        let target = self.target();
        let meta = match fs::symlink_metadata(&target) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(source) => {
                return Err(ReportError::Io {
                    path: self.given.clone(),
                    source,
                });
            }
        };
        let t = meta.file_type();
        if !t.is_dir() {
            return Err(ReportError::NotAFolder {
                path: self.given.clone(),
                what: file_kind(t),
            });
        }
        let mut foreign = Vec::new();
        list_foreign(&target, "", &mut foreign).map_err(|source| ReportError::Io {
            path: self.given.clone(),
            source,
        })?;
        if foreign.is_empty() {
            Ok(())
        } else {
            foreign.sort();
            Err(ReportError::NotAResultsSet {
                path: self.given.clone(),
                foreign,
            })
        }
    }
}

/// The entries of an existing results folder that a results set does not hold (`prefix` is
/// the sub-folder's path for the names listed).
fn list_foreign(dir: &Path, prefix: &str, foreign: &mut Vec<String>) -> std::io::Result<()> {
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let t = entry.file_type()?;
        // `.tmp-*`: what the per-file atomic writer of earlier versions could leave behind.
        let ours = name.starts_with(".tmp-")
            || if prefix.is_empty() {
                if name == "plots" && t.is_dir() {
                    list_foreign(&entry.path(), "plots/", foreign)?;
                    true
                } else {
                    t.is_file() && SET_FILES.contains(&name.as_str())
                }
            } else {
                t.is_file() && name.ends_with(".svg")
            };
        if !ours {
            foreign.push(format!(
                "{prefix}{name}{}",
                if t.is_dir() { "/" } else { "" }
            ));
        }
    }
    Ok(())
}

/// Creates `parent` and its ancestors; a file in the way is named as such (the standard
/// library says only "File exists").
fn create_parent(parent: &Path) -> Result<(), ReportError> {
    let Err(source) = fs::create_dir_all(parent) else {
        return Ok(());
    };
    // The nearest ancestor that exists: if it is not a folder (following links), it is in
    // the way.
    let existing = parent.ancestors().find(|a| fs::symlink_metadata(a).is_ok());
    if let Some(a) = existing
        && let Ok(m) = fs::symlink_metadata(a)
        && !fs::metadata(a).is_ok_and(|m| m.is_dir())
    {
        return Err(ReportError::NotAFolder {
            path: a.to_path_buf(),
            what: file_kind(m.file_type()),
        });
    }
    Err(ReportError::Io {
        path: parent.to_path_buf(),
        source,
    })
}

/// Words for a file type that is not a folder.
fn file_kind(t: fs::FileType) -> &'static str {
    if t.is_file() {
        "a regular file"
    } else if t.is_symlink() {
        "a symbolic link to nothing"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a named pipe (FIFO)"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a folder"
    }
}

/// Creates `path` (which must not exist) with `bytes`, mode 0666 less the umask, and syncs it.
pub(crate) fn write_new_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o666)
        .open(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

/// Flushes a folder's entries (the names of the files in it) to disk.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn siblings(parent: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(parent)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn replaces_a_set_whole_and_leaves_no_sibling() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        let out = OutputDir::prepare(&dir).unwrap();
        assert!(!dir.exists(), "prepare creates nothing but the parent");
        out.write_with(|d| {
            write_new_file(&d.join("summary.json"), b"old").map_err(|source| ReportError::Io {
                path: d.into(),
                source,
            })
        })
        .unwrap();
        let out = OutputDir::prepare(&dir).unwrap();
        out.write_with(|d| {
            write_new_file(&d.join("report.md"), b"new").map_err(|source| ReportError::Io {
                path: d.into(),
                source,
            })
        })
        .unwrap();
        assert_eq!(siblings(tmp.path()), ["out"]);
        assert_eq!(
            siblings(&dir),
            ["report.md"],
            "nothing of the old set is left"
        );
        let mode = fs::metadata(dir.join("report.md"))
            .unwrap()
            .permissions()
            .mode();
        assert_eq!(
            mode & 0o044,
            0o044,
            "readable by group and others: {mode:o}"
        );
    }

    #[test]
    fn a_failed_write_leaves_the_old_set_and_no_sibling() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("out");
        fs::create_dir(&dir).unwrap();
        fs::write(dir.join("summary.json"), b"old").unwrap();
        let out = OutputDir::prepare(&dir).unwrap();
        let err = out
            .write_with(|d| {
                write_new_file(&d.join("pareto.csv"), b"new").unwrap();
                Err::<(), _>(ReportError::Io {
                    path: d.join("report.html"),
                    source: std::io::Error::from(std::io::ErrorKind::StorageFull),
                })
            })
            .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains(&dir.join("report.html").display().to_string()),
            "{text}"
        );
        assert!(text.contains("disk is full"), "{text}");
        assert!(text.contains("was not changed"), "{text}");
        assert_eq!(siblings(tmp.path()), ["out"]);
        assert_eq!(siblings(&dir), ["summary.json"]);
        assert_eq!(fs::read(dir.join("summary.json")).unwrap(), b"old");
    }

    #[test]
    fn refuses_a_folder_with_other_files_and_special_files() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("mine");
        fs::create_dir_all(dir.join("plots")).unwrap();
        fs::write(dir.join("summary.json"), b"{}").unwrap();
        fs::write(dir.join("plots/a.svg"), b"<svg/>").unwrap();
        fs::write(dir.join("notes.txt"), b"keep me").unwrap();
        fs::write(dir.join("plots/data.csv"), b"keep me").unwrap();
        let err = OutputDir::prepare(&dir).unwrap_err().to_string();
        assert!(
            err.contains("notes.txt") && err.contains("plots/data.csv"),
            "{err}"
        );
        assert!(!err.contains("a.svg"), "{err}");

        let file = tmp.path().join("file");
        fs::write(&file, b"x").unwrap();
        let err = OutputDir::prepare(&file).unwrap_err().to_string();
        assert!(
            err.contains("regular file") && err.contains("file"),
            "{err}"
        );
        let err = OutputDir::prepare(&file.join("sub"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("not a folder"), "{err}");
        let err = OutputDir::prepare(Path::new("/dev/full"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("/dev/full") && err.contains("character device"),
            "{err}"
        );
    }
}
