//! Writing files so that a failed run never leaves a partial one.
//!
//! Every output of `simulate`, `sweep` and `reproduce` goes through [`atomic_write`]: the bytes
//! are written to a temporary file in the destination's own folder (so the final rename never
//! crosses a file system), flushed to disk, and renamed over the destination. A reader sees
//! either the old file or the complete new one, never a half-written CSV, SVG or HTML page.

use std::fs;
use std::path::Path;

use super::AppError;

/// Writes `bytes` to `path` atomically: temporary sibling file, flush, rename.
///
/// On any failure the temporary file is removed and the destination is left untouched. (The
/// mechanics are the crate's [`crate::output::write_atomic`]; this adds the typed error.)
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), AppError> {
    crate::output::write_atomic(path, bytes).map_err(|cause| AppError::Io {
        path: path.to_path_buf(),
        cause,
    })
}

/// Creates `dir` and its parents if they do not exist, as a typed error.
pub fn ensure_dir(dir: &Path) -> Result<(), AppError> {
    fs::create_dir_all(dir).map_err(|cause| AppError::Io {
        path: dir.to_path_buf(),
        cause,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_whole_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        atomic_write(&p, b"one\n").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"one\n");
        atomic_write(&p, b"two\nlines\n").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two\nlines\n");
        // No temporary file is left behind.
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn failure_leaves_destination_untouched() {
        let dir = tempfile::tempdir().unwrap();
        // The destination is an existing directory: the rename must fail, the directory stays,
        // and the temporary file is cleaned up.
        let p = dir.path().join("sub");
        fs::create_dir(&p).unwrap();
        fs::write(p.join("keep"), b"x").unwrap();
        let err = atomic_write(&p, b"data").unwrap_err();
        assert!(matches!(err, AppError::Io { .. }), "{err}");
        assert!(p.is_dir());
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");
    }

    #[test]
    fn missing_folder_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/folder/x.svg");
        assert!(matches!(atomic_write(&p, b"x"), Err(AppError::Io { .. })));
        assert!(!p.exists());
    }
}
