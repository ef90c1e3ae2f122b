//! The pipeline, pass by pass, with an error barrier between phases:
//!
//! ```text
//! parse → check → lower → lagrange → classify → emit
//! ```
//!
//! Each function below runs the passes up to one point and stops at the first phase that
//! reports errors, with every diagnostic of that phase.

use std::collections::BTreeMap;
use std::path::Path;

use crate::check::{self, Checked};
use crate::classify::{self, Derived};
use crate::diagnostics::{self, Diagnostic};
use crate::sym::Options;
use crate::syntax::{self, ast};
use crate::{emit, lagrange, lower};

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

/// How to run the generator on a model: the symbolic engine's limits, and variants of the
/// model without editing its text (the benches and `FLEXDYN_BENCH_MODES` build the 3-RPR
/// model at other mode counts this way).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GenerateOptions {
    /// Limits of the symbolic engine.
    pub limits: Options,
    /// Values that replace the model's `const` declarations, by name (`modes` → 5). Naming a
    /// constant the model does not declare is an error.
    pub consts: BTreeMap<String, i64>,
    /// A name that replaces the model's own (so a variant gets a module of its own).
    pub name: Option<String>,
}

impl GenerateOptions {
    /// The options with one `const` replaced.
    pub fn with_const(mut self, name: &str, value: i64) -> Self {
        self.consts.insert(name.to_string(), value);
        self
    }

    /// The options with the model renamed.
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = Some(name.into());
        self
    }

    /// What the options change in the model, for the generated file's header:
    /// `` (`const modes = 5`) ``, or nothing.
    fn variant(&self) -> String {
        let mut parts: Vec<String> = self
            .consts
            .iter()
            .map(|(k, v)| format!("`const {k} = {v}`"))
            .collect();
        if let Some(n) = &self.name {
            parts.push(format!("`model {n}`"));
        }
        if parts.is_empty() {
            String::new()
        } else {
            format!(" with {}", parts.join(", "))
        }
    }
}

/// One model's generated Rust module.
#[derive(Debug, Clone)]
pub struct RustModule {
    /// The module name (the model's name).
    pub module: String,
    /// A one-line description for the module's doc comment.
    pub doc: String,
    /// The formatted Rust source.
    pub code: String,
    /// How many holonomic constraints the model declares (a closed chain when non-zero).
    pub constraints: usize,
    /// How many run-time inputs (`input` statements, indexed ones counted per index).
    pub inputs: usize,
}

fn fail(diags: Vec<Diagnostic>, path: &str, source: &str) -> Failure {
    Failure {
        rendered: diagnostics::render(&diags, path, source),
        diagnostics: diags,
    }
}

/// A failure without a position in the model (an I/O error, an option naming nothing).
fn plain(message: String) -> Failure {
    Failure {
        diagnostics: Vec::new(),
        rendered: format!("error: {message}"),
    }
}

/// Parses a model. `path` is only used to label diagnostics.
pub fn parse(path: &str, source: &str) -> Result<ast::Model, Failure> {
    syntax::parse(source).map_err(|d| fail(d, path, source))
}

/// Parses and checks a model.
///
/// Both phases run on one thread with a large stack (see `syntax::parse`).
pub fn check(path: &str, source: &str, opts: &GenerateOptions) -> Result<Checked, Failure> {
    syntax::on_big_stack(|| {
        let mut model = parse(path, source)?;
        apply(&mut model, opts).map_err(|e| plain(format!("{path}: {e}")))?;
        check::check(&model).map_err(|d| fail(d, path, source))
    })
}

/// The variant `opts` asks for, on the syntax tree: `const` values and the name replaced.
fn apply(model: &mut ast::Model, opts: &GenerateOptions) -> Result<(), String> {
    if let Some(name) = &opts.name {
        model.name.name = name.clone();
    }
    for (name, value) in &opts.consts {
        let decl = model.items.iter_mut().find_map(|item| match item {
            ast::Item::Const { name: n, value, .. } if &n.name == name => Some(value),
            _ => None,
        });
        let Some(expr) = decl else {
            return Err(format!(
                "the model declares no `const {name}` to set to {value}"
            ));
        };
        let span = expr.span;
        *expr = ast::Expr {
            kind: ast::ExprKind::Number {
                numer: value.to_string(),
                denom: "1".to_string(),
            },
            span,
        };
    }
    Ok(())
}

/// The passes after checking, in order: lower (symbolic T, V, Q) → lagrange (one residual
/// per coordinate) → classify (M, K0, K(t), N, C, F).
pub fn derive_checked(checked: &Checked, limits: &Options) -> Result<Derived, Vec<Diagnostic>> {
    let lowered = lower::lower(checked, limits)?;
    let equations = lagrange::lagrange(lowered).map_err(|d| lower::pinpoint(checked, limits, d))?;
    classify::classify(equations)
}

/// Parses, checks and derives a model: the classified Lagrange equations.
pub fn derive(path: &str, source: &str, opts: &GenerateOptions) -> Result<Derived, Failure> {
    let checked = check(path, source, opts)?;
    derive_checked(&checked, &opts.limits).map_err(|d| fail(d, path, source))
}

/// The whole pipeline: source text to the generated Rust module. The generated file's
/// header names the model file by its file name (plus the variant `opts` asks for), so the
/// text is the same wherever the generator runs from.
pub fn generate(path: &str, source: &str, opts: &GenerateOptions) -> Result<RustModule, Failure> {
    let derived = derive(path, source, opts)?;
    let file = Path::new(path)
        .file_name()
        .map_or_else(|| path.to_string(), |f| f.to_string_lossy().into_owned());
    let code = emit::emit(&derived, &format!("{file}{}", opts.variant()))
        .map_err(|e| plain(e.to_string()))?;
    Ok(RustModule {
        module: derived.name.clone(),
        doc: derived
            .description
            .clone()
            .unwrap_or_else(|| format!("The model `{}`.", derived.name)),
        code,
        constraints: derived.constraints.len(),
        inputs: derived.inputs.len(),
    })
}

/// Reads a model file (reporting non-UTF-8 bytes and I/O errors as diagnostics) and runs the
/// whole pipeline. `shown` is the path printed in diagnostics.
pub fn generate_path(
    path: &Path,
    shown: &str,
    opts: &GenerateOptions,
) -> Result<RustModule, Failure> {
    let source = read_model(path, shown)?;
    generate(shown, &source, opts)
}

/// Reads a model file as UTF-8 text, or fails with a positioned diagnostic.
pub fn read_model(path: &Path, shown: &str) -> Result<String, Failure> {
    let bytes = std::fs::read(path).map_err(|e| plain(format!("cannot read {shown}: {e}")))?;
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

/// The name of a modal-integral-free, prescribed-free model's `BTreeMap` of constants,
/// for the tests below.
#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: &str = "model m\nconst n = 2\nindex i in 1..n\nparam k [N/m], m [kg]\ncoord q[i] [m]\nkinetic = sum(i, 1/2 * m * der(q[i])^2)\npotential = sum(i, 1/2 * k * q[i]^2)\n";

    #[test]
    fn a_const_option_replaces_the_declaration() {
        let opts = GenerateOptions::default()
            .with_const("n", 3)
            .with_name("m3");
        let d = derive("m.lag", MODEL, &opts).expect("the variant derives");
        assert_eq!(d.coords.len(), 3);
        assert_eq!(d.name, "m3");
        let d = derive("m.lag", MODEL, &GenerateOptions::default()).expect("the model derives");
        assert_eq!(d.coords.len(), 2);
        assert_eq!(d.name, "m");
    }

    #[test]
    fn a_const_option_naming_nothing_is_an_error() {
        let opts = GenerateOptions::default().with_const("modes", 3);
        let e = derive("m.lag", MODEL, &opts).expect_err("no `const modes`");
        assert_eq!(
            e.rendered,
            "error: m.lag: the model declares no `const modes` to set to 3"
        );
    }

    #[test]
    fn an_indexed_declarations_doc_names_each_instance() {
        let model = "model m\nindex i in 1..2\nindex j in 1..2\nparam k [N/m], m [kg]\n\
                     coord q[i, j] [m] \"mode {j} of link {i}, not {k} or {i \"\n\
                     kinetic = sum(i, sum(j, 1/2 * m * der(q[i, j])^2))\n\
                     potential = sum(i, sum(j, 1/2 * k * q[i, j]^2))\n";
        let d = derive("m.lag", model, &GenerateOptions::default()).expect("the model derives");
        let docs: Vec<_> = d.coords.iter().map(|c| c.doc.as_deref()).collect();
        assert_eq!(
            docs,
            [
                Some("mode 1 of link 1, not {k} or {i "),
                Some("mode 2 of link 1, not {k} or {i "),
                Some("mode 1 of link 2, not {k} or {i "),
                Some("mode 2 of link 2, not {k} or {i "),
            ]
        );
        // A declaration without indices keeps its text whole, braces and all.
        let plain = MODEL.replace("param k [N/m]", "param k [N/m] \"stiffness {i}\"");
        let d = derive("m.lag", &plain, &GenerateOptions::default()).expect("derives");
        assert_eq!(d.params[0].doc.as_deref(), Some("stiffness {i}"));
    }

    #[test]
    fn the_header_names_the_file_and_the_variant() {
        let opts = GenerateOptions::default().with_const("n", 3);
        let g = generate("/somewhere/else/m.lag", MODEL, &opts).expect("generates");
        let first = g.code.lines().next().unwrap_or_default();
        assert!(
            first.ends_with("from m.lag with `const n = 3` — do not edit"),
            "{first}"
        );
    }
}
