//! Where the program's output goes: standard output through one writer that maps its
//! failures, and files written whole or not at all.
//!
//! - [`print`] / [`to_stdout`]: every byte a command prints. A closed pipe (`flexdyn simulate |
//!   head -1`) is [`WriteError::is_broken_pipe`], which `main` turns into a quiet exit, as
//!   command-line tools do; any other failure (`> /dev/full`) is an error naming standard output.
//! - [`write_atomic`] / [`write_atomic_with`]: every file the command line writes, through a
//!   temporary sibling `.NAME.PID.tmp` and a rename, so that readers see the old file or the
//!   complete new one. Temporaries in flight are registered; [`remove_temporaries_on_interrupt`]
//!   removes them on SIGINT/SIGTERM, and each write first sweeps the stale temporaries of its
//!   own output name that a killed run (SIGKILL, power loss) left behind.

use std::fmt;
use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// A number as a person reads it, in Rust's shortest round-trip digits: plain when moderate,
/// scientific when huge or tiny, so that `1e-300` is not printed as three hundred digits
/// (every CSV value and every number in an error goes through this).
pub fn readable(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e7).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Where a failed write was going.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// Standard output.
    Stdout,
    /// A file.
    File(PathBuf),
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Stdout => f.write_str("standard output"),
            Self::File(p) => write!(f, "{}", p.display()),
        }
    }
}

/// A write that failed, and where it was going.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {target}: {cause}")]
pub struct WriteError {
    /// Standard output or the destination file.
    pub target: Target,
    /// The system's reason.
    pub cause: io::Error,
}

impl miette::Diagnostic for WriteError {}

impl WriteError {
    /// Whether the reader of standard output went away (`| head`): not a failure of the
    /// program, which should then stop quietly.
    pub fn is_broken_pipe(&self) -> bool {
        self.target == Target::Stdout && self.cause.kind() == io::ErrorKind::BrokenPipe
    }
}

/// Writes `text` to standard output and flushes it.
pub fn print(text: impl AsRef<[u8]>) -> Result<(), WriteError> {
    to_stdout(|w| w.write_all(text.as_ref()))
}

/// Runs `write` on a buffered, locked standard output and flushes it; every error is a
/// [`WriteError`] naming standard output.
pub fn to_stdout(write: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> Result<(), WriteError> {
    let stdout = io::stdout();
    let mut w = BufWriter::with_capacity(1 << 16, stdout.lock());
    write(&mut w)
        .and_then(|()| w.flush())
        .map_err(|cause| WriteError {
            target: Target::Stdout,
            cause,
        })
}

/// Writes `bytes` to `path` whole or not at all (see [`write_atomic_with`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Streams `write`'s output to `path` through a temporary file in the same folder, flushed to
/// disk and renamed over `path`. On any failure, and on SIGINT/SIGTERM once
/// [`remove_temporaries_on_interrupt`] is installed, the temporary is removed and `path` is
/// left as it was.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<(), WriteError> {
    let fail = |cause| WriteError {
        target: Target::File(path.to_path_buf()),
        cause,
    };
    let tmp = flexdyn_codegen::temporary_sibling(path).map_err(fail)?;
    if let (Some(dir), Some(name)) = (tmp.parent(), path.file_name()) {
        remove_stale_temporaries(dir, &name.to_string_lossy());
    }
    // Created and registered under the lock the interrupt handler holds until the process
    // exits, so no temporary can appear after the handler has removed the registered ones.
    let create = |tmp: &Path| {
        let mut in_flight = in_flight();
        let file = fs::File::create(tmp)?;
        in_flight.push(tmp.to_path_buf());
        Ok(file)
    };
    let result = flexdyn_codegen::write_via_temporary(path, &tmp, create, write);
    in_flight().retain(|p| p != &tmp);
    result.map_err(fail)
}

/// Temporary files being written now.
static IN_FLIGHT: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn in_flight() -> MutexGuard<'static, Vec<PathBuf>> {
    IN_FLIGHT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Removes `.NAME.PID.tmp` files in `dir` whose process no longer runs (checked in `/proc`
/// where there is one; elsewhere, temporaries older than a day count as stale).
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let prefix = format!(".{name}.");
    let have_proc = Path::new("/proc/self").exists();
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(pid) = file
            .to_str()
            .and_then(|f| f.strip_prefix(&prefix))
            .and_then(|rest| rest.strip_suffix(".tmp"))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let stale = if pid == std::process::id() {
            false
        } else if have_proc {
            !Path::new("/proc").join(pid.to_string()).exists()
        } else {
            entry
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age.as_secs() > 24 * 3600)
        };
        if stale {
            let _ = fs::remove_file(entry.path());
        }
    }
}

/// Installs a SIGINT/SIGTERM handler that removes the temporaries in flight and exits with
/// 128 + the signal number (130 for Ctrl-C), as shells report a process killed by it.
#[cfg(unix)]
pub fn remove_temporaries_on_interrupt() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            // Held until exit: see `write_atomic_with`.
            let in_flight = in_flight();
            for tmp in in_flight.iter() {
                let _ = fs::remove_file(tmp);
            }
            std::process::exit(128 + signal);
        }
    });
}

/// Without Unix signals there is nothing to install; stale temporaries are still swept.
#[cfg(not(unix))]
pub fn remove_temporaries_on_interrupt() {}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// No temporary under `dir` is still registered. Only this test's folder is looked at:
    /// the registry is global and the other tests of this binary write in parallel.
    fn none_in_flight(dir: &Path) -> bool {
        !in_flight().iter().any(|p| p.starts_with(dir))
    }

    #[test]
    fn writes_and_replaces_whole_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        write_atomic(&p, b"one\n").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"one\n");
        write_atomic_with(&p, |w| {
            w.write_all(b"two\n")?;
            w.write_all(b"lines\n")
        })
        .unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two\nlines\n");
        assert_eq!(names(dir.path()), ["a.csv"]);
        assert!(none_in_flight(dir.path()));
    }

    #[test]
    fn a_failed_write_leaves_the_destination_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        fs::write(&p, b"old").unwrap();
        let err = write_atomic_with(&p, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("the producer failed"))
        })
        .unwrap_err();
        assert_eq!(err.target, Target::File(p.clone()));
        assert!(
            err.to_string().contains("a.csv: the producer failed"),
            "{err}"
        );
        assert_eq!(fs::read(&p).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["a.csv"]);
        assert!(none_in_flight(dir.path()));
    }

    #[test]
    fn failure_to_rename_over_a_folder_leaves_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub");
        fs::create_dir(&p).unwrap();
        fs::write(p.join("keep"), b"x").unwrap();
        assert!(write_atomic(&p, b"data").is_err());
        assert!(p.is_dir());
        assert_eq!(names(dir.path()), ["sub"]);
    }

    #[test]
    fn missing_folder_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/folder/x.svg");
        let err = write_atomic(&p, b"x").unwrap_err();
        assert!(err.to_string().contains("no/such/folder/x.svg"), "{err}");
        assert!(!p.exists());
    }

    #[test]
    fn stale_temporaries_of_the_same_name_are_swept() {
        let dir = tempfile::tempdir().unwrap();
        // pid_max is at most 2^22 on Linux: this process cannot exist.
        let dead = dir.path().join(".a.csv.4294967295.tmp");
        // A running process: this one.
        let live = dir
            .path()
            .join(format!(".a.csv.{}.tmp", std::process::id()));
        let other = dir.path().join(".b.csv.4294967295.tmp");
        for f in [&dead, &live, &other] {
            fs::write(f, b"partial").unwrap();
        }
        fs::write(dir.path().join(".a.csv.x.tmp"), b"not ours").unwrap();
        remove_stale_temporaries(dir.path(), "a.csv");
        assert!(!dead.exists() || !Path::new("/proc/self").exists());
        assert!(live.exists(), "a temporary of a running process stays");
        assert!(other.exists(), "another output's temporary stays");
        assert!(dir.path().join(".a.csv.x.tmp").exists());
    }
}
