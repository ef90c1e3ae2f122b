//! Name resolution and checking: the AST becomes a [`Checked`] model or a list of
//! diagnostics. Later passes may assume everything checked here holds.
//!
//! The types below are the contract with lowering. The pass (in `pass.rs`; its messages are
//! in [`crate::diagnostics::messages`]) guarantees, when it returns `Ok`:
//!
//! - every name is declared once, is a valid non-keyword Rust identifier, and is not `t` or
//!   a builtin; every unit is made of known unit names;
//! - `consts` holds every constant's exact value, `indices` every index's non-empty integer
//!   range, and the declared instances and nested sums stay within
//!   [`CheckOptions::max_instances`];
//! - every use of a name has the declared number of indices, each an index bound by an
//!   enclosing `sum` (or by the field / force target declaring it) whose range fits, or an
//!   integer literal in range; indices are never used as values;
//! - energies are scalars; forces act on coordinates; fields are not recursive, and no
//!   chain of field (or constant) definitions is deeper than
//!   [`crate::syntax::parser::MAX_DEPTH`], nor is any expression tree (the parser's limit),
//!   so a recursive pass over a tree with its fields substituted goes at most about
//!   `MAX_DEPTH²` levels deep;
//! - `der` applies to time-dependent expressions, with an order 1..=16; `diff`/`d<x>` and
//!   bases and fields of `x` appear only inside `integral(x, …)` (or inside a field that
//!   is a function of `x`), bases and fields are called with exactly their variables;
//!   integrals run over basis variables with bounds made of numbers, constants and
//!   unindexed parameters, and an integral whose body uses a basis of `x` runs over that
//!   basis's interval; exponents are exact constants;
//! - builtins have the right number of arguments;
//! - dimensions agree ([`units`]): every kinetic and potential term is an energy, every
//!   generalized force an energy per unit of its coordinate, fields have their declared
//!   units, interval bounds the unit of their variable — for every term whose names all
//!   have declared units (terms with an undeclared unit are not checked).

mod pass;
pub mod units;

use std::collections::BTreeMap;

use num_rational::BigRational;

use crate::diagnostics::Diagnostic;
use crate::syntax::ast;

pub use pass::{KNOWN_UNITS, MATH_FUNCTIONS, TIME};

/// The default of [`CheckOptions::max_instances`].
pub const DEFAULT_MAX_INSTANCES: usize = 10_000;

/// Limits of the checking pass.
#[derive(Clone, Debug)]
pub struct CheckOptions {
    /// The most instances a model may declare (summed over names: `delta[i, j]` with
    /// i in 1..3, j in 1..4 counts 12), and the most terms nested sums may unroll to; it
    /// also bounds each single index range. Keeps generation time and code size sane.
    pub max_instances: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        Self {
            max_instances: DEFAULT_MAX_INSTANCES,
        }
    }
}

/// Checks a parsed model with the default options; on failure, every error of the phase.
pub fn check(model: &ast::Model) -> Result<Checked, Vec<Diagnostic>> {
    check_with(model, &CheckOptions::default())
}

/// Checks a parsed model with explicit limits.
pub fn check_with(model: &ast::Model, opts: &CheckOptions) -> Result<Checked, Vec<Diagnostic>> {
    crate::syntax::on_big_stack(|| {
        let checked = pass::run(model, opts)?;
        // Dimensions are checked on a model that is otherwise sound (names resolve, fields
        // are not recursive), so their diagnostics never cascade from other errors.
        let diags = units::check(&checked);
        if diags.is_empty() {
            Ok(checked)
        } else {
            let mut all = crate::diagnostics::Diagnostics::new();
            all.extend(diags);
            Err(all.into_vec())
        }
    })
}

/// A model whose names, indices and uses have been checked.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The tree as parsed.
    pub ast: ast::Model,
    /// Every `const`, by name, with its exact value.
    pub consts: BTreeMap<String, BigRational>,
    /// Every index name with its inclusive integer range.
    pub indices: BTreeMap<String, IndexRange>,
    /// Every other declared name (parameters, coordinates, prescribed coordinates, bases,
    /// basis variables, fields), by name.
    pub symbols: BTreeMap<String, Symbol>,
}

/// The inclusive range `lo..=hi` of an index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IndexRange {
    /// First value.
    pub lo: i64,
    /// Last value (`hi >= lo`).
    pub hi: i64,
}

/// One declared name.
#[derive(Clone, Debug)]
pub struct Symbol {
    /// The name.
    pub name: String,
    /// What it is.
    pub kind: SymbolKind,
    /// The index names of its declaration, `delta[i, j]` has `["i", "j"]`.
    pub indices: Vec<String>,
    /// The argument names of a basis or field, `W[i](x)` has `["x"]`.
    pub args: Vec<String>,
    /// The declared unit, if any.
    pub unit: Option<ast::Unit>,
    /// The documentation string, if any.
    pub doc: Option<String>,
    /// Where it was declared.
    pub span: ast::Span,
    /// Position among the symbols of the same kind, in source order (0-based). For bases this
    /// is the family number the runtime's `ModeShapes` is called with.
    pub order: usize,
}

impl crate::diagnostics::messages::Declared for Symbol {
    fn name(&self) -> &str {
        &self.name
    }
    fn indices(&self) -> &[String] {
        &self.indices
    }
    fn args(&self) -> &[String] {
        &self.args
    }
    fn span(&self) -> ast::Span {
        self.span
    }
}

/// The kinds of declared name.
#[derive(Clone, Debug)]
pub enum SymbolKind {
    /// A constant parameter of the model, supplied at run time.
    Param,
    /// A generalized coordinate.
    Coord,
    /// A prescribed coordinate (known function of time).
    Prescribed,
    /// A basis family on the interval of its variable.
    Basis {
        /// The variable it is a function of.
        var: String,
    },
    /// The variable of one or more bases, on an interval.
    Var {
        /// Left end of the interval.
        lo: ast::Expr,
        /// Right end.
        hi: ast::Expr,
    },
    /// A field or named definition, substituted where used.
    Field {
        /// The defining expression.
        value: ast::Expr,
    },
    /// A value supplied at run time (`input`), usable in forces only.
    Input,
    /// The name of a holonomic constraint (`constraint name = …`); not a value.
    Constraint,
}
