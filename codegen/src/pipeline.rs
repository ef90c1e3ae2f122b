//! The pipeline, phase by phase, with an error barrier between phases.

use std::path::Path;

use crate::check::{self, Checked};
use crate::classify::{self, Derived, Options};
use crate::diagnostics::{self, Diagnostic};
use crate::emit;
use crate::syntax::{self, ast};

/// A model that failed a phase: every diagnostic of that phase, and their rendering.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The diagnostics, in source order.
    pub diagnostics: Vec<Diagnostic>,
    /// The diagnostics rendered as text (`path:line:column`, source line, caret, help).
    pub rendered: String,
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.rendered)
    }
}

impl std::error::Error for Failure {}

/// One model's generated module.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The module name (the model's name).
    pub module: String,
    /// A one-line description for the module's doc comment.
    pub doc: String,
    /// The formatted Rust source.
    pub code: String,
}

fn fail(diags: Vec<Diagnostic>, path: &str, source: &str) -> Failure {
    Failure {
        rendered: diagnostics::render(&diags, path, source),
        diagnostics: diags,
    }
}

/// Parses a model. `path` is only used to label diagnostics.
pub fn parse(path: &str, source: &str) -> Result<ast::Model, Failure> {
    syntax::parse(source).map_err(|d| fail(d, path, source))
}

/// Parses and checks a model.
///
/// Both phases run on one thread with a large stack (see `syntax::parse`).
pub fn check(path: &str, source: &str) -> Result<Checked, Failure> {
    syntax::on_big_stack(|| {
        let model = parse(path, source)?;
        check::check(&model).map_err(|d| fail(d, path, source))
    })
}

/// Parses, checks and derives a model: the classified Lagrange equations.
pub fn derive(path: &str, source: &str, opts: &Options) -> Result<Derived, Failure> {
    let checked = check(path, source)?;
    classify::derive(&checked, opts).map_err(|d| fail(d, path, source))
}

/// The whole pipeline: source text to the generated Rust module.
pub fn generate(path: &str, source: &str, opts: &Options) -> Result<Generated, Failure> {
    let derived = derive(path, source, opts)?;
    let code = emit::emit(&derived, path).map_err(|e| Failure {
        diagnostics: Vec::new(),
        rendered: format!("error: {e}"),
    })?;
    Ok(Generated {
        module: derived.name.clone(),
        doc: derived
            .description
            .clone()
            .unwrap_or_else(|| format!("The model `{}`.", derived.name)),
        code,
    })
}

/// Reads a model file (reporting non-UTF-8 bytes and I/O errors as diagnostics) and runs the
/// whole pipeline. `shown` is the path printed in diagnostics and in the generated stamp.
pub fn generate_path(path: &Path, shown: &str) -> Result<Generated, Failure> {
    let source = read_model(path, shown)?;
    generate(shown, &source, &Options::default())
}

/// Reads a model file as UTF-8 text, or fails with a positioned diagnostic.
pub fn read_model(path: &Path, shown: &str) -> Result<String, Failure> {
    let bytes = std::fs::read(path).map_err(|e| Failure {
        diagnostics: Vec::new(),
        rendered: format!("error: cannot read {shown}: {e}"),
    })?;
    match String::from_utf8(bytes) {
        Ok(s) => Ok(s),
        Err(e) => {
            let bytes = e.into_bytes();
            let diags = match syntax::parse_bytes(&bytes) {
                Err(d) => d,
                Ok(_) => Vec::new(),
            };
            let lossy = String::from_utf8_lossy(&bytes).into_owned();
            Err(fail(diags, shown, &lossy))
        }
    }
}
