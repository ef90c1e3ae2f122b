//! flexdyn's generator: the `.lag` energy DSL → symbolic Lagrange equations → Rust.
//!
//! The pipeline is a sequence of small passes, each in its own module, with an error barrier
//! between phases (a phase reports all of its diagnostics, and the next phase runs only on a
//! clean result); [`generate`] calls them in this order:
//!
//! ```text
//! syntax (parse) → check (resolve names, indices, uses) → lower (symbolic T, V, Q)
//!   → lagrange (one residual per coordinate) → classify (M, K0, K(t), N, C, F) → emit (Rust)
//! ```
//!
//! # API
//!
//! Every module is private to the crate; what callers use is re-exported here, and nothing
//! else is reachable, so the passes can change without a caller noticing.
//!
//! - **The pipeline** (the build script, `flexdyn emit`, `check`, `derive`, `eval`, the
//!   benches): [`generate`] / [`generate_path`], [`derive`], [`check`], [`parse`],
//!   [`read_model`], [`derive_checked`] (the passes after checking), with
//!   [`GenerateOptions`]; the results [`RustModule`], [`Derived`] and [`Failure`].
//! - **The classified equations** a [`Derived`] holds and their renderings:
//!   [`Equation`], [`TableEntry`], [`ModalIntegral`], [`Jacobians`], [`Constraint`],
//!   [`render_text`], [`render_latex`], [`summary`] (`flexdyn derive`).
//! - **Evaluation** (`flexdyn eval`, the generated-code tests): [`evaluate`],
//!   [`evaluate_jacobian`], [`value_name`], [`required_names`].
//! - **Emission** of a [`Derived`] (`flexdyn emit-c`, `fmu`, the benches): [`emit()`],
//!   [`si_exponents`].
//! - **Diagnostics**: [`Diagnostic`], [`Span`], [`render`], the table of [`CODES`], and
//!   [`nearest`], the one did-you-mean rule (the command line's suggestions use it too).
//! - **Files** written whole or not at all: [`write_atomic`] (the build script; the command
//!   line's writer builds on [`write_via_temporary`]).
//! - **The symbolic engine** (the arena [`Ctx`] a [`Derived`] points into) and its text form
//!   [`Expr`] (`FromStr` / `Display`), and **the front end** ([`ast`], [`parse_syntax`],
//!   [`check_model`], [`Checked`]): for the tests of those passes, which drive them directly.
//!
//! The passes in between (lowering, Lagrange's equations, classification, emission's
//! internals) and the pipeline's order are not part of it.
#![warn(missing_docs)]

mod atomic;
mod check;
mod classify;
mod constraints;
mod diagnostics;
mod emit;
mod interp;
mod jacobian;
mod lagrange;
mod lower;
mod pipeline;
mod sym;
mod syntax;
mod tables;

pub use pipeline::{
    Failure, GenerateOptions, RustModule, check, derive, derive_checked, generate, generate_path,
    parse, read_model,
};

pub use classify::{
    ConstraintSummary, Derived, EntrySummary, Equation, EquationSummary, IntegralSummary, Summary,
    render_latex, render_text, summary,
};
pub use constraints::Constraint;
pub use jacobian::Jacobians;
pub use sym::{Factor, ModalIntegral, Options};
pub use tables::TableEntry;

pub use interp::{
    CONSTRAINT_TOLERANCE, ConstraintEvaluation, Evaluation, InterpError, JacobianEvaluation,
    Solver, evaluate, jacobian as evaluate_jacobian, required_names, value_name,
};

pub use emit::contract::si_exponents;
pub use emit::{EmitError, GENERATOR, emit};

pub use diagnostics::messages::{CODES, nearest};
pub use diagnostics::{Diagnostic, Span, render};

pub use atomic::{temporary_sibling, write_atomic, write_via_temporary};

pub use sym::text::MAX_DEPTH as TEXT_MAX_DEPTH;
pub use sym::{
    Atom, Ctx, Expr, ExprId, Func, Linearizer, Name, Node, ParseError, ParseErrorKind, Shown,
    SymError,
};

pub use check::units::{Dim, undeclared as undeclared_units};
pub use check::{
    CheckOptions, Checked, IndexRange, KNOWN_UNITS, Symbol, SymbolKind, check as check_model,
    check_with,
};
pub use syntax::{ast, parse as parse_syntax, parse_bytes};
