//! Name resolution and checking: the AST becomes a [`Checked`] model or a list of
//! diagnostics. Later passes may assume everything checked here holds.
//!
//! (The types below are the contract with lowering; the pass itself is under construction.)

use std::collections::BTreeMap;

use num_rational::BigRational;

use crate::syntax::ast;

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
}
