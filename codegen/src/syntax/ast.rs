//! The abstract syntax tree of a `.lag` model, with a span on every node.
//!
//! This is the contract between the parser (which builds it) and the later passes (name
//! resolution and checking, lowering to symbolic expressions). The tree is exactly what the
//! user wrote: no names are resolved, no sums are unrolled.

pub use crate::diagnostics::Span;

/// A name as written, with where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it was written.
    pub span: Span,
}

impl crate::diagnostics::messages::Named for Ident {
    fn name(&self) -> &str {
        &self.name
    }
    fn span(&self) -> Span {
        self.span
    }
}

/// A whole model file.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// `model <name> "description"`.
    pub name: Ident,
    /// The optional description string of the `model` line.
    pub description: Option<String>,
    /// Every declaration and statement, in source order.
    pub items: Vec<Item>,
}

/// One declaration or statement.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// `const modes = 3` — an exact constant (integer or rational), usable in index ranges
    /// and expressions.
    Const {
        /// The constant's name.
        name: Ident,
        /// Its value, an expression of numbers and other constants.
        value: Expr,
        /// The whole declaration.
        span: Span,
    },
    /// `index i, k in 1..3` — index names ranging over the integers `lo..=hi`.
    Index {
        /// One or more index names sharing the range.
        names: Vec<Ident>,
        /// Lower bound (inclusive), an integer-valued expression of constants.
        lo: Expr,
        /// Upper bound (inclusive).
        hi: Expr,
        /// The whole declaration.
        span: Span,
    },
    /// `param rho1 [kg/m] "mass per unit length", EI [N m^2]`.
    Param(Vec<Decl>),
    /// `coord delta[i, j] [m]` — generalized coordinates (functions of time, unknown).
    Coord(Vec<Decl>),
    /// `prescribed u[i] [m]` — known functions of time (rheonomic drives).
    Prescribed(Vec<Decl>),
    /// `input F[i] [N] "actuator force"` — values supplied at run time (actuators, a
    /// controller's output), usable in `force` expressions only.
    Input(Vec<Decl>),
    /// `basis phi[j](x) [1], psi[j](x) [1/m] on x in 0..L` — shape functions of one variable
    /// on an interval, supplied by the runtime. Declaring a basis declares its variable.
    Basis {
        /// The basis families; each `Decl` has exactly one argument, the variable.
        decls: Vec<Decl>,
        /// The variable named after `on`.
        var: Ident,
        /// Optional unit of the variable, `on x [m] in 0..L`.
        var_unit: Option<Unit>,
        /// Left end of the interval.
        lo: Expr,
        /// Right end of the interval.
        hi: Expr,
        /// The whole declaration.
        span: Span,
    },
    /// `field W[i](x) = sum(j, delta[i, j] * phi[j](x))`, or, with no arguments, a named
    /// scalar definition `field r2 = x^2 + y^2`. Fields are substituted where used.
    Field {
        /// Name, free indices and arguments (the variables it is a function of).
        decl: Decl,
        /// The defining expression.
        value: Expr,
        /// The whole declaration.
        span: Span,
    },
    /// `kinetic = …`.
    Kinetic {
        /// The kinetic energy, a scalar.
        value: Expr,
        /// The whole statement.
        span: Span,
    },
    /// `potential = …`.
    Potential {
        /// The potential energy, a scalar.
        value: Expr,
        /// The whole statement.
        span: Span,
    },
    /// `force delta[i, j] = …` — the generalized force on a coordinate; free indices of the
    /// target range over their declared ranges.
    Force {
        /// The coordinate the force acts on, with index names or integer literals.
        target: Expr,
        /// The generalized force.
        value: Expr,
        /// The whole statement.
        span: Span,
    },
    /// `constraint loop_x[i] = …` — a holonomic constraint `value(q, prescribed, t) = 0`;
    /// the index names of the target range over their declared ranges (one constraint each).
    Constraint {
        /// The constraint's name, with index names.
        name: Ident,
        /// The index names after the name, `loop_x[i]` has `[i]`.
        indices: Vec<Ident>,
        /// The expression that vanishes.
        value: Expr,
        /// The whole statement.
        span: Span,
    },
}

/// One declared name: `delta[i, j](x) [m] "doc"`.
#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    /// The name.
    pub name: Ident,
    /// Index names in `[…]`, empty for a scalar.
    pub indices: Vec<Ident>,
    /// Arguments in `(…)` (bases and fields only).
    pub args: Vec<Ident>,
    /// The unit in `[…]` after the name, if given.
    pub unit: Option<Unit>,
    /// The documentation string, if given.
    pub doc: Option<String>,
    /// The whole declaration of this name.
    pub span: Span,
}

/// A unit as written: `kg m^2 / s^2`, `N*m`, `1/m`, `1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// Factors with their integer exponents: `kg m^2 / s^2` is `[(kg, 1), (m, 2), (s, -2)]`.
    /// The dimensionless unit `1` has no factors.
    pub factors: Vec<(Ident, i32)>,
    /// The text between the brackets, as written.
    pub text: String,
    /// Where the bracketed unit is, brackets included.
    pub span: Span,
}

/// An expression with its span.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What kind of expression.
    pub kind: ExprKind,
    /// Where it is.
    pub span: Span,
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^` (right associative, binds tighter than unary minus: `-x^2` is `-(x^2)`)
    Pow,
}

/// The kinds of expression.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number literal, kept exact: `3`, `0.83`, `7.1e10` is `numer / denom`.
    Number {
        /// Numerator, as decimal digits (may be long).
        numer: String,
        /// Denominator, as decimal digits, `1` for integers.
        denom: String,
    },
    /// A name, optionally indexed: `L`, `delta[i, j]`, `u[1]`.
    Name {
        /// The name.
        name: Ident,
        /// Index expressions in `[…]` (index names or integer literals).
        indices: Vec<Expr>,
    },
    /// A call, optionally indexed: `phi[j](x)`, `sin(theta)`, `der(u[i])`, `der(q, 2)`,
    /// `integral(x, 0, L, body)`, `sum(j, body)`, `diff(W[i](x), x)`, `dx(W[i](x))`.
    Call {
        /// The function, basis or field name, or a builtin.
        func: Ident,
        /// Index expressions in `[…]` before the arguments.
        indices: Vec<Expr>,
        /// The arguments.
        args: Vec<Expr>,
    },
    /// `-e`.
    Neg(Box<Expr>),
    /// `a op b`.
    Binary(BinOp, Box<Expr>, Box<Expr>),
}
