//! Files written whole or not at all: a temporary sibling `.NAME.PID.tmp` in the same folder,
//! flushed to disk and renamed over the destination, so a reader sees the old file or the
//! complete new one. The build script writes generated modules with [`write_atomic`]; the
//! command line's writer (`flexdyn::output`) wraps [`write_via_temporary`] to register the
//! temporary for removal on an interrupt.

use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary sibling of `path` this process writes through: `.NAME.PID.tmp` in `path`'s
/// folder (the current one for a bare file name).
///
/// # Errors
/// `InvalidInput` when `path` names no file (`/`, `..`).
pub fn temporary_sibling(path: &Path) -> io::Result<PathBuf> {
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"))?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Ok(dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        std::process::id()
    )))
}

/// Streams `write`'s output into the file `create` makes at `tmp`, flushes it to disk and
/// renames it over `path`. On any failure the temporary is removed and `path` is left as it
/// was.
///
/// # Errors
/// The first failure of creating, writing, syncing or renaming.
pub fn write_via_temporary(
    path: &Path,
    tmp: &Path,
    create: impl FnOnce(&Path) -> io::Result<fs::File>,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let file = create(tmp)?;
    let result = (|| {
        let mut w = BufWriter::with_capacity(1 << 16, file);
        write(&mut w)?;
        let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        fs::rename(tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(tmp);
    }
    result
}

/// Writes `bytes` to `path` whole or not at all, through [`temporary_sibling`].
///
/// # Errors
/// As [`write_via_temporary`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temporary_sibling(path)?;
    write_via_temporary(path, &tmp, |t| fs::File::create(t), |w| w.write_all(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("flexdyn-atomic-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.rs");
        write_atomic(&path, b"old").unwrap();
        let tmp = temporary_sibling(&path).unwrap();
        assert_eq!(tmp, dir.join(format!(".m.rs.{}.tmp", std::process::id())));
        let failed = write_via_temporary(
            &path,
            &tmp,
            |t| fs::File::create(t),
            |w| {
                w.write_all(b"half")?;
                Err(io::Error::other("the producer failed"))
            },
        );
        assert!(failed.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert!(!tmp.exists());
        write_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        fs::remove_dir_all(&dir).unwrap();
        assert!(temporary_sibling(Path::new("/")).is_err());
        assert_eq!(
            temporary_sibling(Path::new("x.csv")).unwrap().parent(),
            Some(Path::new("."))
        );
    }
}
