//! `flexdyn emit-c`: a model file → a C library (shared and static) and its header.
//!
//! The model is generated in-process; the library is a crate of the generated module and
//! `flexdyn_capi::export_c!`, built by [`super::cargo`] in the shared build directory; the
//! header is printed from the model's tables by `flexdyn_capi::header`. The output folder
//! receives `<model>.h`, `libflexdyn_<model>.so` (`.dylib`, `.dll`), `libflexdyn_<model>.a`
//! and, under `crate/`, the crate's sources.

use std::path::{Path, PathBuf};

use flexdyn_capi::{CModelInfo, Named};
use flexdyn_codegen::Derived;

use super::cargo::{self, CrateSpec, Dep};

/// Why a C library could not be made.
#[derive(Debug, thiserror::Error, miette::Diagnostic)]
pub enum CLibError {
    /// The model file is bad: its diagnostics, rendered (`path:line:column`, caret, help).
    #[error("{}", .0.rendered.trim_end())]
    Diagnostics(#[from] flexdyn_codegen::Failure),
    /// The generator could not emit the model's Rust (an internal error).
    #[error(transparent)]
    Emit(#[from] flexdyn_codegen::EmitError),
    /// The model does not fit this route (constraints or run-time inputs, an unknown
    /// parameter, a drive or interface that does not fit), said in a sentence.
    #[error("{0}")]
    Model(String),
    /// Building the library failed.
    #[error(transparent)]
    Build(#[from] cargo::BuildError),
    /// Writing an output failed.
    #[error("cannot write {}: {cause}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        cause: String,
    },
}

/// What `flexdyn emit-c` was asked for.
#[derive(Clone, Debug)]
pub struct CLibRequest {
    /// The model file.
    pub model: PathBuf,
    /// The output folder (created when missing).
    pub out: PathBuf,
    /// The build directory (default [`cargo::default_build_dir`]).
    pub build_dir: Option<PathBuf>,
}

/// What was written.
#[derive(Clone, Debug)]
pub struct CLibReport {
    /// The model's tables, as the header shows them.
    pub info: CModelInfo,
    /// The header.
    pub header: PathBuf,
    /// The shared library.
    pub shared: PathBuf,
    /// The static library.
    pub static_lib: PathBuf,
}

fn named(item: &flexdyn_codegen::TableEntry) -> Named {
    Named {
        name: item.name.clone(),
        unit: item.unit.as_deref().unwrap_or("").trim().to_string(),
        doc: item.doc.clone().unwrap_or_default(),
    }
}

/// The header information of a derived model (what `CModelInfo::of` gives for the compiled
/// one: both read the same tables).
pub fn model_info(d: &Derived) -> CModelInfo {
    CModelInfo {
        name: d.name.clone(),
        description: d.description.clone().unwrap_or_default(),
        params: d.params.iter().map(named).collect(),
        coords: d.coords.iter().map(named).collect(),
        prescribed: d.prescribed.iter().map(named).collect(),
        integrals: d.integrals.iter().map(|i| i.name.clone()).collect(),
    }
}

/// The library crate's `src/lib.rs`.
pub fn lib_rs(info: &CModelInfo) -> String {
    let f = |w: &str| info.function(w);
    format!(
        "//! C library of the model `{name}`, written by `flexdyn emit-c`; do not edit.\n\
         //! `model.rs` is the generated module (`flexdyn emit`); `flexdyn_capi::export_c!`\n\
         //! defines the C functions of `{name}.h` over its `GeneratedModel` implementation.\n\n\
         #[allow(dead_code, clippy::all)]\n\
         mod model;\n\n\
         flexdyn_capi::export_c!(model::Model, model::N, model::P;\n    \
             new = {new}, free = {free}, mass = {mass}, rhs = {rhs},\n    \
             accelerations = {acc}, energy = {energy}, last_error = {err});\n",
        name = info.name,
        new = f("new"),
        free = f("free"),
        mass = f("mass"),
        rhs = f("rhs"),
        acc = f("accelerations"),
        energy = f("energy"),
        err = f("last_error"),
    )
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), CLibError> {
    let fail = |cause: String| CLibError::Write {
        path: path.to_path_buf(),
        cause,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| fail(e.to_string()))?;
    }
    crate::output::write_atomic(path, bytes).map_err(|e| fail(e.cause.to_string()))
}

/// Builds the C library a request describes and writes it with its header.
///
/// # Errors
/// A model error (rendered diagnostics), a build failure (no toolchain, cargo's output), a
/// write failure.
pub fn emit_c(req: &CLibRequest) -> Result<CLibReport, CLibError> {
    let shown = req.model.display().to_string();
    let source = flexdyn_codegen::read_model(&req.model, &shown)?;
    let derived = flexdyn_codegen::derive(
        &shown,
        &source,
        &flexdyn_codegen::GenerateOptions::default(),
    )?;
    super::refuse_unsupported(&derived, "the C library").map_err(CLibError::Model)?;
    let code = flexdyn_codegen::emit(&derived, &shown)?;
    let info = model_info(&derived);
    let name = info.name.clone();
    let lib = lib_rs(&info);
    let spec = CrateSpec {
        package: format!("c-{}", name.replace('_', "-")),
        lib_name: format!("flexdyn_{name}"),
        crate_types: vec!["cdylib", "staticlib"],
        deps: vec![Dep::Runtime, Dep::Capi],
        files: vec![("src/lib.rs".into(), lib), ("src/model.rs".into(), code)],
    };
    let build_dir = req
        .build_dir
        .clone()
        .unwrap_or_else(cargo::default_build_dir);
    let built = cargo::build(&spec, &build_dir)?;

    let header = req.out.join(format!("{name}.h"));
    write(&header, flexdyn_capi::header(&info).as_bytes())?;
    let mut libs = Vec::new();
    for artifact in &built.artifacts {
        let bytes = std::fs::read(artifact).map_err(|e| CLibError::Write {
            path: artifact.clone(),
            cause: e.to_string(),
        })?;
        let file = artifact.file_name().map(PathBuf::from).unwrap_or_default();
        let dest = req.out.join(file);
        write(&dest, &bytes)?;
        libs.push(dest);
    }
    write(
        &req.out.join("crate/Cargo.toml"),
        cargo::manifest(&spec)?.as_bytes(),
    )?;
    for (path, text) in &spec.files {
        write(&req.out.join("crate").join(path), text.as_bytes())?;
    }
    Ok(CLibReport {
        info,
        header,
        shared: libs[0].clone(),
        static_lib: libs[1].clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bad model is the generator's own error, kept whole (its positioned diagnostics), and
    /// is refused before anything is built or written.
    #[test]
    fn a_bad_model_is_the_generators_failure_with_its_diagnostics() {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let model = dir.path().join("bad.lag");
        std::fs::write(
            &model,
            "model bad\nparam m [kg]\ncoord q [m]\nkinetic = 1/2 * m * der(qq)^2\n",
        )
        .expect("a model file");
        let out = dir.path().join("out");
        let req = CLibRequest {
            model,
            out: out.clone(),
            build_dir: Some(dir.path().join("build")),
        };
        match emit_c(&req) {
            Err(CLibError::Diagnostics(f)) => {
                assert!(!f.diagnostics.is_empty(), "{f}");
                let text = CLibError::Diagnostics(f).to_string();
                assert!(text.starts_with("error[unknown-name]"), "{text}");
                assert!(text.contains("bad.lag:4:"), "{text}");
            }
            other => panic!("expected the generator's diagnostics, got {other:?}"),
        }
        assert!(!out.exists(), "nothing is written for a bad model");
    }
}
