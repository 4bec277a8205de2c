//! Atomic file writes: the bytes go to a temporary file in the target's directory
//! (`tempfile::NamedTempFile`), which is flushed to disk and then renamed over the target. A
//! reader (or an interrupted run) sees either the old file or the complete new one, never half
//! a file. This is the atomic writer of single files (`optimize calibrate` and
//! `optimize simulate --trace` write through it); a results set is written whole by
//! [`crate::output`]; the optimiser's cache keeps its own (no fsync, under a shard lock).
//! Files are created 0666 less the umask (0644 under the usual 022).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::ReportError;

/// Create `dir` and its parents if needed.
pub fn create_dir(dir: &Path) -> Result<(), ReportError> {
    fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_path_buf(),
        source,
    })
}

/// Write `bytes` to `path` atomically (temporary file + fsync + rename), creating the
/// parent directory if needed. On error the temporary file is removed (`NamedTempFile`
/// deletes itself when dropped unpersisted).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    create_dir(&dir)?;
    let io_err = |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    };
    // 0666 less the umask, as any new file (the temporary-file default, 0600, is for secrets).
    let mut file = tempfile::Builder::new()
        .prefix(".tmp-")
        .permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666))
        .tempfile_in(&dir)
        .map_err(io_err)?;
    file.write_all(bytes).map_err(io_err)?;
    file.as_file().sync_all().map_err(io_err)?;
    file.persist(path).map_err(|e| io_err(e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_whole_file_and_leaves_no_temporary() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("sub").join("a.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second, longer").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second, longer");
        let leftovers: Vec<_> = fs::read_dir(path.parent().unwrap())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn error_names_the_file() {
        // A directory in the way of the target makes the rename fail.
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("blocked");
        fs::create_dir_all(target.join("inner")).unwrap();
        let err = write_atomic(&target, b"x").unwrap_err();
        assert_eq!(err.path(), target.as_path());
        assert!(err.to_string().contains("blocked"));
    }
}
