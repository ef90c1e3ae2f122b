//! Building a generated library crate with cargo: the machinery `flexdyn fmu` uses, and any
//! other embedding that compiles emitted Rust into a `cdylib` or `staticlib` (a C library).
//!
//! A [`CrateSpec`] names the crate, its library kinds, the flexdyn crates it depends on and
//! its source files; [`build`] writes it into its own folder under a build directory, copies
//! this repository's `Cargo.lock` beside it (so every dependency resolves to the versions
//! CI tests, as `--locked` would), and runs `cargo build --release` with one shared target
//! directory, so that the dependencies compile once for every crate built there.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository flexdyn was built from: its crates are the path dependencies of the crates
/// built here.
pub fn repository() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The default build directory: `target/embed-build` of the repository when it exists (so
/// that dependencies are reused with the rest of the workspace's outputs), else a folder in
/// the system's temporary directory.
pub fn default_build_dir() -> PathBuf {
    let target = repository().join("target");
    if target.is_dir() {
        target.join("embed-build")
    } else {
        std::env::temp_dir().join("flexdyn-embed-build")
    }
}

/// A flexdyn crate the built crate depends on, by path into [`repository`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dep {
    /// `flexdyn-runtime` (`runtime/`), which every generated module needs.
    Runtime,
    /// `flexdyn-fmi` (`fmi/`), the FMI 2.0 export.
    Fmi,
    /// `flexdyn-capi` (`capi/`), the C interface.
    Capi,
}

impl Dep {
    fn package(self) -> &'static str {
        match self {
            Self::Runtime => "flexdyn-runtime",
            Self::Fmi => "flexdyn-fmi",
            Self::Capi => "flexdyn-capi",
        }
    }

    fn folder(self) -> &'static str {
        match self {
            Self::Runtime => "runtime",
            Self::Fmi => "fmi",
            Self::Capi => "capi",
        }
    }
}

/// A library crate to build.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CrateSpec {
    /// Package name (also the folder under the build directory).
    pub package: String,
    /// Library name: the built file is `lib<name>.so` (`cdylib`) or `lib<name>.a`.
    pub lib_name: String,
    /// `cdylib`, `staticlib`, …
    pub crate_types: Vec<&'static str>,
    /// flexdyn crates it depends on.
    pub deps: Vec<Dep>,
    /// Source files, relative to the crate folder (`src/lib.rs`, `src/model.rs`).
    pub files: Vec<(String, String)>,
}

/// Why a crate could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// No cargo to run.
    #[error(
        "cannot run `{cargo}` ({cause}): building an FMU or a C library compiles the generated \
         Rust, so it needs a Rust toolchain; install one (https://rustup.rs) or put `cargo` on \
         PATH (or name it in the CARGO environment variable)"
    )]
    NoToolchain {
        /// The program tried.
        cargo: String,
        /// Why it could not be started.
        cause: std::io::Error,
    },
    /// The repository's crates are not where this program was built from.
    #[error(
        "the flexdyn sources are not at {} (the generated crate depends on its `runtime/` and \
         `fmi/` by path); run this flexdyn from its repository checkout",
        path.display()
    )]
    NoSources {
        /// The repository path.
        path: PathBuf,
    },
    /// Writing the crate failed.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// cargo ran and failed.
    #[error("cargo failed to build {package} (in {}):\n{stderr}", dir.display())]
    Cargo {
        /// The package.
        package: String,
        /// Its folder.
        dir: PathBuf,
        /// cargo's error output (its last lines).
        stderr: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BuildError + '_ {
    move |cause| BuildError::Io {
        path: path.to_path_buf(),
        cause,
    }
}

/// Writes `text` to `path` only when it differs, so cargo's fingerprints stay valid.
fn write_if_changed(path: &Path, text: &[u8]) -> Result<(), BuildError> {
    if std::fs::read(path).ok().as_deref() == Some(text) {
        return Ok(());
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    crate::output::write_atomic(path, text).map_err(|e| BuildError::Io {
        path: path.to_path_buf(),
        cause: e.cause,
    })
}

/// The `Cargo.toml` of a crate.
pub fn manifest(spec: &CrateSpec) -> Result<String, BuildError> {
    let repo = repository();
    let mut deps = String::new();
    for d in &spec.deps {
        let path = repo.join(d.folder());
        if !path.join("Cargo.toml").is_file() {
            return Err(BuildError::NoSources { path: repo });
        }
        let shown = path.display().to_string().replace('\\', "/");
        // Without the runtime's default feature `diffsol` (BDF, ESDIRK34 and faer beneath
        // them): the embedded model steps with RKF45, and leaving it out saves most of the
        // dependencies' build.
        deps.push_str(&format!(
            "{} = {{ path = \"{shown}\", default-features = false }}\n",
            d.package()
        ));
    }
    let types = spec
        .crate_types
        .iter()
        .map(|t| format!("\"{t}\""))
        .collect::<Vec<_>>()
        .join(", ");
    Ok(format!(
        "# Written by flexdyn — do not edit; it is rewritten on every build.\n\
         [package]\n\
         name = \"{package}\"\n\
         version = \"0.1.0\"\n\
         edition = \"2024\"\n\
         publish = false\n\n\
         [lib]\n\
         name = \"{lib}\"\n\
         path = \"src/lib.rs\"\n\
         crate-type = [{types}]\n\n\
         [dependencies]\n\
         {deps}\n\
         # Its own workspace: not a member of any enclosing one.\n\
         [workspace]\n\n\
         [profile.release]\n\
         opt-level = 3\n\
         debug = false\n\
         panic = \"unwind\"\n",
        package = spec.package,
        lib = spec.lib_name,
    ))
}

/// What [`build`] produced.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Built {
    /// The crate's folder.
    pub dir: PathBuf,
    /// The built library files, one per crate type, in `crate_types` order.
    pub artifacts: Vec<PathBuf>,
}

fn artifact_name(lib: &str, crate_type: &str) -> String {
    let (prefix, ext) = match crate_type {
        "staticlib" if cfg!(windows) => ("", "lib"),
        "staticlib" => ("lib", "a"),
        _ if cfg!(windows) => ("", "dll"),
        _ if cfg!(target_os = "macos") => ("lib", "dylib"),
        _ => ("lib", "so"),
    };
    format!("{prefix}{lib}.{ext}")
}

/// Writes the crate under `build_dir/<package>/` and builds it in release mode with the
/// shared target directory `build_dir/target`.
///
/// # Errors
/// No cargo, no repository sources, an I/O error, or cargo's own failure (its output is in
/// the error).
pub fn build(spec: &CrateSpec, build_dir: &Path) -> Result<Built, BuildError> {
    let dir = build_dir.join(&spec.package);
    write_if_changed(&dir.join("Cargo.toml"), manifest(spec)?.as_bytes())?;
    let lock = repository().join("Cargo.lock");
    let lock_text = std::fs::read(&lock).map_err(io(&lock))?;
    // The repository's lock file, extended by cargo with this crate's own entry only.
    if !dir.join("Cargo.lock").is_file() {
        write_if_changed(&dir.join("Cargo.lock"), &lock_text)?;
    }
    for (path, text) in &spec.files {
        write_if_changed(&dir.join(path), text.as_bytes())?;
    }
    let target = build_dir.join("target");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let output = Command::new(&cargo)
        .args(["build", "--release", "--quiet", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        // Flags meant for the enclosing build (coverage, sanitizers) are not this crate's.
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_TARGET_DIR")
        .output()
        .map_err(|cause| BuildError::NoToolchain {
            cargo: cargo.clone(),
            cause,
        })?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let lines: Vec<&str> = stderr.lines().collect();
        let tail = lines[lines.len().saturating_sub(40)..].join("\n");
        return Err(BuildError::Cargo {
            package: spec.package.clone(),
            dir,
            stderr: tail,
        });
    }
    let artifacts = spec
        .crate_types
        .iter()
        .map(|t| {
            target
                .join("release")
                .join(artifact_name(&spec.lib_name, t))
        })
        .collect();
    Ok(Built { dir, artifacts })
}
