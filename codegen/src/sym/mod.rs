//! The symbolic engine: a hash-consed arena of canonical expressions with exact rational
//! coefficients.
//!
//! Every expression lives in a [`Ctx`] and is addressed by an [`ExprId`]. Constructors
//! ([`Ctx::add`], [`Ctx::mul`], [`Ctx::pow`], …) always return the canonical form, so two
//! expressions are equal exactly when their ids are equal:
//!
//! - sums and products are flattened, their operands sorted by a *structural* total order
//!   (never by creation order, so the result does not depend on the order terms were built);
//! - like terms are combined (`2*x + 3*x` is `5*x`) and like factors merged (`x*x^2` is
//!   `x^3`); numbers are folded, so a sum holds at most one number and a product at most one
//!   (its coefficient, first);
//! - powers have integer exponents other than 0 and 1; a power of a product is the product of
//!   the powers; a power of a power multiplies the exponents.
//!
//! On top of that: partial derivatives ([`Ctx::diff`]), the total time derivative
//! ([`Ctx::dt`]), expansion ([`Ctx::expand`]), substitution, numeric evaluation, coefficient
//! extraction, integral linearisation ([`integral`]) and text/LaTeX printing ([`print`]).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::rc::Rc;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

mod calculus;
pub mod integral;
mod order;
pub mod print;

pub use integral::{Factor, Linearizer, ModalIntegral};

/// The handle of an interned expression; equal ids mean equal (canonical) expressions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(u32);

impl ExprId {
    /// The position of the node in its [`Ctx`], for dense side tables (emission's CSE).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// The elementary functions the DSL knows.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Func {
    /// `sin`
    Sin,
    /// `cos`
    Cos,
    /// `tan`
    Tan,
    /// `sinh`
    Sinh,
    /// `cosh`
    Cosh,
    /// `tanh`
    Tanh,
    /// `exp`
    Exp,
    /// `ln` (natural logarithm)
    Ln,
    /// `sqrt`
    Sqrt,
}

impl Func {
    /// Every function, for name lookup.
    pub const ALL: [Func; 9] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Exp,
        Func::Ln,
        Func::Sqrt,
    ];

    /// The DSL (and Rust `f64` method) name.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Sqrt => "sqrt",
        }
    }

    /// The function named `name` in the DSL, if any.
    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    /// Numeric value, for the interpreter.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Sinh => x.sinh(),
            Func::Cosh => x.cosh(),
            Func::Tanh => x.tanh(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Sqrt => x.sqrt(),
        }
    }
}

/// Leaves that refer to the model's tables (parameters, coordinates, …) by number.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Atom {
    /// A constant parameter: index into `Derived::params`.
    Param(u32),
    /// A generalized coordinate `q` (order 0), its velocity (1) or acceleration (2).
    Coord {
        /// Index into `Derived::coords`.
        index: u32,
        /// Time-derivative order.
        order: u8,
    },
    /// A prescribed coordinate (known function of time) or one of its derivatives.
    Prescribed {
        /// Index into `Derived::prescribed`.
        index: u32,
        /// Time-derivative order.
        order: u8,
    },
    /// Explicit time `t`.
    Time,
    /// An integration variable (only inside `Integral`, before linearisation).
    Var(u32),
    /// A modal integral: index into `Derived::integrals` (after linearisation).
    ModalIntegral(u32),
}

impl Atom {
    /// Whether the atom changes with time (coordinates, prescribed functions, `t`).
    pub fn is_time_dependent(self) -> bool {
        matches!(
            self,
            Atom::Coord { .. } | Atom::Prescribed { .. } | Atom::Time
        )
    }
}

/// One interned node. Children are [`ExprId`]s into the same [`Ctx`].
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// An exact rational number.
    Num(BigRational),
    /// A leaf.
    Atom(Atom),
    /// A sum: ≥ 2 terms, canonical order, like terms combined, at most one `Num`.
    Add(Vec<ExprId>),
    /// A product: ≥ 2 factors, canonical order, at most one `Num` (the coefficient, first).
    Mul(Vec<ExprId>),
    /// An integer power, exponent ∉ {0, 1}; the base is never a number, product or power.
    Pow(ExprId, i64),
    /// An elementary function of one argument.
    Func(Func, ExprId),
    /// A basis function `family[mode]` differentiated `deriv` times, at `arg`.
    Basis {
        /// Family number (declaration order of the bases).
        family: u32,
        /// Mode number (the index value as written, usually 1-based).
        mode: i64,
        /// Order of the spatial derivative.
        deriv: u32,
        /// The argument, usually an integration variable.
        arg: ExprId,
    },
    /// A definite integral `∫_lo^hi body d(var)`.
    Integral {
        /// The bound variable, `Atom::Var(var)`.
        var: u32,
        /// Lower bound.
        lo: ExprId,
        /// Upper bound.
        hi: ExprId,
        /// The integrand.
        body: ExprId,
    },
}

/// Limits that keep a derivation from exhausting memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// The largest number of terms one expansion may produce; beyond it the derivation stops
    /// with an error that says how to raise the limit.
    pub max_terms: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options { max_terms: 200_000 }
    }
}

/// Errors of the symbolic engine (turned into diagnostics with spans by the passes).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SymError {
    /// Expansion would exceed [`Options::max_terms`].
    #[error(
        "the expression is too large: expanding it needs {terms} terms, more than the limit of {limit}; raise the limit (`Options::max_terms`, `flexdyn derive --max-terms N`) or use fewer modes"
    )]
    TooLarge {
        /// Terms the expansion reached.
        terms: usize,
        /// The limit in force.
        limit: usize,
    },
    /// An integrand depends on its variable other than through powers and basis functions.
    #[error(
        "cannot integrate over `{var}`: the integrand depends on it through `{factor}`; only integer powers of `{var}` and basis functions of `{var}` can be integrated"
    )]
    NotIntegrable {
        /// The integration variable.
        var: String,
        /// The offending factor, printed.
        factor: String,
    },
    /// The bounds of an integral depend on time or on coordinates.
    #[error(
        "the bounds of an integral over `{var}` must be constant (numbers and parameters); `{bound}` is not"
    )]
    BoundNotConstant {
        /// The integration variable.
        var: String,
        /// The offending bound, printed.
        bound: String,
    },
    /// A division by an exact zero.
    #[error("division by zero")]
    DivisionByZero,
}

/// A printable name of a table entry: flat (`delta_1_2`) plus its parts for LaTeX.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Name {
    /// The flat, Rust-safe name, `delta_1_2`.
    pub flat: String,
    /// The base name as declared, `delta`.
    pub base: String,
    /// The index values, `[1, 2]`.
    pub indices: Vec<i64>,
}

impl Name {
    /// A name with its flat form built from base and indices (`delta`, `[1, 2]` →
    /// `delta_1_2`).
    pub fn new(base: &str, indices: &[i64]) -> Name {
        let mut flat = base.to_string();
        for i in indices {
            flat.push('_');
            if *i < 0 {
                flat.push('m');
            }
            flat.push_str(&i.unsigned_abs().to_string());
        }
        Name {
            flat,
            base: base.to_string(),
            indices: indices.to_vec(),
        }
    }
}

/// The names the printers use for atoms and basis families; missing entries print as
/// `p0`, `q0`, `u0`, `x0`, `b0`, `I0`.
#[derive(Clone, Debug, Default)]
pub struct Names {
    /// Parameters, by `Atom::Param` index.
    pub params: Vec<Name>,
    /// Coordinates, by `Atom::Coord` index.
    pub coords: Vec<Name>,
    /// Prescribed coordinates, by `Atom::Prescribed` index.
    pub prescribed: Vec<Name>,
    /// Integration variables, by `Atom::Var` index.
    pub vars: Vec<String>,
    /// Basis families, by family number.
    pub bases: Vec<String>,
    /// Modal integrals, by `Atom::ModalIntegral` index.
    pub integrals: Vec<String>,
}

/// The arena: interns nodes, owns the caches, and carries the names for printing.
#[derive(Clone, Debug)]
pub struct Ctx {
    nodes: Vec<Node>,
    ids: FxMap<Node, ExprId>,
    expanded: FxMap<ExprId, ExprId>,
    atoms: FxMap<ExprId, Rc<[Atom]>>,
    zero: ExprId,
    one: ExprId,
    /// The largest number of terms an expansion may produce.
    pub max_terms: usize,
    /// Names for printing.
    pub names: Names,
}

impl Default for Ctx {
    fn default() -> Self {
        Ctx::new()
    }
}

impl Ctx {
    /// An empty arena with the default [`Options`].
    pub fn new() -> Ctx {
        let mut ctx = Ctx {
            nodes: Vec::new(),
            ids: FxMap::default(),
            expanded: FxMap::default(),
            atoms: FxMap::default(),
            zero: ExprId(0),
            one: ExprId(0),
            max_terms: Options::default().max_terms,
            names: Names::default(),
        };
        ctx.zero = ctx.intern(Node::Num(BigRational::zero()));
        ctx.one = ctx.intern(Node::Num(BigRational::one()));
        ctx
    }

    /// An empty arena with the given limits.
    pub fn with_options(opts: &Options) -> Ctx {
        let mut ctx = Ctx::new();
        ctx.max_terms = opts.max_terms;
        ctx
    }

    /// The node behind an id.
    pub fn node(&self, id: ExprId) -> &Node {
        &self.nodes[id.index()]
    }

    /// How many distinct nodes exist (a measure of derivation size).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the arena is empty (it never is: 0 and 1 are interned at creation).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.ids.get(&node) {
            return id;
        }
        let id = ExprId(u32::try_from(self.nodes.len()).unwrap_or(u32::MAX));
        self.nodes.push(node.clone());
        self.ids.insert(node, id);
        id
    }

    // ----- leaves ---------------------------------------------------------------------------

    /// The number 0.
    pub fn zero(&self) -> ExprId {
        self.zero
    }

    /// The number 1.
    pub fn one(&self) -> ExprId {
        self.one
    }

    /// An exact rational.
    pub fn num(&mut self, r: BigRational) -> ExprId {
        self.intern(Node::Num(r))
    }

    /// An integer.
    pub fn int(&mut self, i: i64) -> ExprId {
        self.num(BigRational::from_integer(BigInt::from(i)))
    }

    /// The rational `n/d` (`d ≠ 0`; a zero denominator gives 0 rather than panicking).
    pub fn rational(&mut self, n: i64, d: i64) -> ExprId {
        if d == 0 {
            return self.zero;
        }
        self.num(BigRational::new(BigInt::from(n), BigInt::from(d)))
    }

    /// A leaf.
    pub fn atom(&mut self, a: Atom) -> ExprId {
        self.intern(Node::Atom(a))
    }

    /// The number behind `id`, if it is one.
    pub fn as_num(&self, id: ExprId) -> Option<&BigRational> {
        match self.node(id) {
            Node::Num(r) => Some(r),
            _ => None,
        }
    }

    /// The atom behind `id`, if it is one.
    pub fn as_atom(&self, id: ExprId) -> Option<Atom> {
        match self.node(id) {
            Node::Atom(a) => Some(*a),
            _ => None,
        }
    }

    /// Whether `id` is the number 0.
    pub fn is_zero(&self, id: ExprId) -> bool {
        id == self.zero
    }

    // ----- arithmetic -----------------------------------------------------------------------

    /// `coeff * rest` split of a term: a product's numeric coefficient and the product of its
    /// other factors (`None` for a bare number).
    pub fn split_coeff(&mut self, id: ExprId) -> (BigRational, Option<ExprId>) {
        match self.node(id) {
            Node::Num(r) => (r.clone(), None),
            Node::Mul(fs) => {
                if let Node::Num(c) = self.node(fs[0]) {
                    let c = c.clone();
                    let rest: Vec<ExprId> = fs[1..].to_vec();
                    let rest = if rest.len() == 1 {
                        rest[0]
                    } else {
                        self.intern(Node::Mul(rest))
                    };
                    (c, Some(rest))
                } else {
                    (BigRational::one(), Some(id))
                }
            }
            _ => (BigRational::one(), Some(id)),
        }
    }

    /// The terms of a sum (a non-sum is its own single term; 0 has none).
    pub fn terms(&self, id: ExprId) -> Vec<ExprId> {
        match self.node(id) {
            Node::Add(ts) => ts.clone(),
            _ if id == self.zero => Vec::new(),
            _ => vec![id],
        }
    }

    /// The factors of a product (a non-product is its own single factor).
    pub fn factors(&self, id: ExprId) -> Vec<ExprId> {
        match self.node(id) {
            Node::Mul(fs) => fs.clone(),
            _ => vec![id],
        }
    }

    /// Canonical sum of `terms`.
    pub fn add(&mut self, terms: Vec<ExprId>) -> ExprId {
        let mut acc = TermMap::default();
        for t in terms {
            acc.push_one(self, t);
        }
        acc.build(self)
    }

    /// `a + b`.
    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(vec![a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(vec![a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let m1 = self.int(-1);
        self.mul(vec![m1, a])
    }

    /// `r * a` for an exact rational `r`.
    pub fn scale(&mut self, r: &BigRational, a: ExprId) -> ExprId {
        let c = self.num(r.clone());
        self.mul(vec![c, a])
    }

    /// Canonical product of `factors`.
    pub fn mul(&mut self, factors: Vec<ExprId>) -> ExprId {
        let mut coeff = BigRational::one();
        // base → exponent, in first-seen order (sorted structurally below)
        let mut bases: Vec<(ExprId, i64)> = Vec::new();
        let mut index: FxMap<ExprId, usize> = FxMap::default();
        let mut stack: Vec<(ExprId, i64)> = factors.into_iter().rev().map(|f| (f, 1)).collect();
        while let Some((f, e)) = stack.pop() {
            match self.node(f) {
                Node::Num(r) => {
                    if r.is_zero() {
                        if e < 0 {
                            // 1/0 is kept as an unevaluated power; lowering rejects it earlier.
                            let p = self.intern(Node::Pow(f, e));
                            bases.push((p, 1));
                            continue;
                        }
                        return self.zero;
                    }
                    coeff = if e == 1 {
                        rmul(&coeff, r)
                    } else {
                        rmul(&coeff, &rat_pow(r, e))
                    };
                }
                Node::Mul(fs) => {
                    for &g in fs.iter().rev() {
                        stack.push((g, e));
                    }
                }
                Node::Pow(b, k) => {
                    let (b, k) = (*b, *k);
                    stack.push((b, k * e));
                }
                _ => {
                    let found = if bases.len() < 16 {
                        bases.iter().position(|(b, _)| *b == f)
                    } else {
                        if index.is_empty() {
                            for (i, (b, _)) in bases.iter().enumerate() {
                                index.insert(*b, i);
                            }
                        }
                        index.get(&f).copied()
                    };
                    if let Some(i) = found {
                        bases[i].1 += e;
                    } else {
                        if !index.is_empty() {
                            index.insert(f, bases.len());
                        }
                        bases.push((f, e));
                    }
                }
            }
        }
        if coeff.is_zero() {
            return self.zero;
        }
        let mut out: Vec<ExprId> = Vec::with_capacity(bases.len() + 1);
        for (b, e) in bases {
            match e {
                0 => {}
                1 => out.push(b),
                _ => out.push(self.intern(Node::Pow(b, e))),
            }
        }
        out.sort_by(|&a, &b| self.cmp_factor(a, b));
        if !coeff.is_one() {
            let c = self.num(coeff);
            out.insert(0, c);
        }
        match out.len() {
            0 => self.one,
            1 => out[0],
            _ => self.intern(Node::Mul(out)),
        }
    }

    /// `a * b`.
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(vec![a, b])
    }

    /// `a / b` (`b` a non-zero expression).
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let ib = self.pow(b, -1);
        self.mul(vec![a, ib])
    }

    /// `base ^ exp` for an integer exponent.
    pub fn pow(&mut self, base: ExprId, exp: i64) -> ExprId {
        match exp {
            0 => return self.one,
            1 => return base,
            _ => {}
        }
        match self.node(base) {
            Node::Num(r) => {
                if r.is_zero() {
                    if exp > 0 {
                        return self.zero;
                    }
                    return self.intern(Node::Pow(base, exp));
                }
                let v = rat_pow(r, exp);
                self.num(v)
            }
            Node::Pow(b, k) => {
                let (b, k) = (*b, *k);
                self.pow(b, k * exp)
            }
            Node::Mul(fs) => {
                let fs = fs.clone();
                let mut out = Vec::with_capacity(fs.len());
                for f in fs {
                    out.push(self.pow(f, exp));
                }
                self.mul(out)
            }
            _ => self.intern(Node::Pow(base, exp)),
        }
    }

    /// An elementary function, with exact folding at the obvious points (sin 0 = 0, …).
    pub fn func(&mut self, f: Func, arg: ExprId) -> ExprId {
        if arg == self.zero {
            match f {
                Func::Sin | Func::Tan | Func::Sinh | Func::Tanh | Func::Sqrt => return self.zero,
                Func::Cos | Func::Cosh | Func::Exp => return self.one,
                Func::Ln => {}
            }
        }
        if arg == self.one && matches!(f, Func::Ln) {
            return self.zero;
        }
        if arg == self.one && matches!(f, Func::Sqrt) {
            return self.one;
        }
        if let (Func::Sqrt, Node::Num(r)) = (f, self.node(arg))
            && !r.is_negative()
        {
            let (n, d) = (r.numer().sqrt(), r.denom().sqrt());
            if &(&n * &n) == r.numer() && &(&d * &d) == r.denom() {
                return self.num(BigRational::new(n, d));
            }
        }
        self.intern(Node::Func(f, arg))
    }

    /// A basis function `family[mode]^(deriv)(arg)`.
    pub fn basis(&mut self, family: u32, mode: i64, deriv: u32, arg: ExprId) -> ExprId {
        self.intern(Node::Basis {
            family,
            mode,
            deriv,
            arg,
        })
    }

    /// A definite integral (not evaluated; see [`integral::Linearizer`]).
    pub fn integral(&mut self, var: u32, lo: ExprId, hi: ExprId, body: ExprId) -> ExprId {
        if body == self.zero {
            return self.zero;
        }
        self.intern(Node::Integral { var, lo, hi, body })
    }

    /// Rebuild a node from (possibly new) children, canonicalising.
    pub fn rebuild(&mut self, node: &Node, kids: &[ExprId]) -> ExprId {
        match node {
            Node::Num(_) | Node::Atom(_) => self.intern(node.clone()),
            Node::Add(_) => self.add(kids.to_vec()),
            Node::Mul(_) => self.mul(kids.to_vec()),
            Node::Pow(_, e) => self.pow(kids[0], *e),
            Node::Func(f, _) => self.func(*f, kids[0]),
            Node::Basis {
                family,
                mode,
                deriv,
                ..
            } => self.basis(*family, *mode, *deriv, kids[0]),
            Node::Integral { var, .. } => self.integral(*var, kids[0], kids[1], kids[2]),
        }
    }

    /// The children of a node, in a fixed order (the order [`Ctx::rebuild`] expects).
    pub fn children(&self, id: ExprId) -> Vec<ExprId> {
        match self.node(id) {
            Node::Num(_) | Node::Atom(_) => Vec::new(),
            Node::Add(v) | Node::Mul(v) => v.clone(),
            Node::Pow(b, _) => vec![*b],
            Node::Func(_, a) => vec![*a],
            Node::Basis { arg, .. } => vec![*arg],
            Node::Integral { lo, hi, body, .. } => vec![*lo, *hi, *body],
        }
    }
}

fn small(r: &BigRational) -> Option<(i128, i128)> {
    Some((
        i128::from(r.numer().to_i64()?),
        i128::from(r.denom().to_i64()?),
    ))
}

fn gcd(mut a: i128, mut b: i128) -> i128 {
    a = a.abs();
    b = b.abs();
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// `n/d` from machine integers (`d > 0`), if the reduced form fits in `i64`.
fn from_small(n: i128, d: i128) -> Option<BigRational> {
    let g = gcd(n, d).max(1);
    let (n, d) = (n / g, d / g);
    let (n, d) = (i64::try_from(n).ok()?, i64::try_from(d).ok()?);
    Some(BigRational::new_raw(BigInt::from(n), BigInt::from(d)))
}

/// `a * b`, with a fast path for small numbers (the common case).
pub(crate) fn rmul(a: &BigRational, b: &BigRational) -> BigRational {
    if a.is_one() {
        return b.clone();
    }
    if b.is_one() {
        return a.clone();
    }
    if let (Some((an, ad)), Some((bn, bd))) = (small(a), small(b))
        && let (Some(n), Some(d)) = (an.checked_mul(bn), ad.checked_mul(bd))
        && let Some(r) = from_small(n, d)
    {
        return r;
    }
    a * b
}

/// `a + b`, with a fast path for small numbers.
pub(crate) fn radd(a: &BigRational, b: &BigRational) -> BigRational {
    if a.is_zero() {
        return b.clone();
    }
    if b.is_zero() {
        return a.clone();
    }
    if let (Some((an, ad)), Some((bn, bd))) = (small(a), small(b)) {
        if ad == 1 && bd == 1 {
            if let Some(n) = an.checked_add(bn).and_then(|n| i64::try_from(n).ok()) {
                return BigRational::new_raw(BigInt::from(n), BigInt::from(1));
            }
        } else if let Some(r) = from_small(an * bd + bn * ad, ad * bd) {
            return r;
        }
    }
    a + b
}

/// `r^e` exactly (`r ≠ 0` when `e < 0`).
fn rat_pow(r: &BigRational, e: i64) -> BigRational {
    let n = e.unsigned_abs();
    let mut acc = BigRational::one();
    let mut base = r.clone();
    let mut k = n;
    while k > 0 {
        if k & 1 == 1 {
            acc *= &base;
        }
        base = &base * &base;
        k >>= 1;
    }
    if e < 0 {
        if acc.is_zero() { acc } else { acc.recip() }
    } else {
        acc
    }
}

/// Accumulates `coeff * rest` terms, combining like terms, then interns one canonical sum.
#[derive(Default)]
pub struct TermMap {
    constant: BigRational,
    rests: Vec<(ExprId, BigRational)>,
    index: FxMap<ExprId, usize>,
}

impl TermMap {
    /// Add `term` (a sum is added term by term).
    pub fn push_one(&mut self, ctx: &mut Ctx, term: ExprId) {
        self.push_scaled(ctx, term, None);
    }

    /// Add `scale * term` (a sum is added term by term).
    pub fn push(&mut self, ctx: &mut Ctx, term: ExprId, scale: &BigRational) {
        self.push_scaled(ctx, term, Some(scale));
    }

    fn push_scaled(&mut self, ctx: &mut Ctx, term: ExprId, scale: Option<&BigRational>) {
        if let Node::Add(ts) = ctx.node(term) {
            let ts = ts.clone();
            for t in ts {
                self.push_scaled(ctx, t, scale);
            }
            return;
        }
        let (c, rest) = ctx.split_coeff(term);
        let c = match scale {
            Some(s) => rmul(&c, s),
            None => c,
        };
        match rest {
            None => self.constant = radd(&self.constant, &c),
            Some(r) => {
                if let Some(&i) = self.index.get(&r) {
                    self.rests[i].1 = radd(&self.rests[i].1, &c);
                } else {
                    self.index.insert(r, self.rests.len());
                    self.rests.push((r, c));
                }
            }
        }
    }

    /// Number of distinct terms so far.
    pub fn len(&self) -> usize {
        self.rests.len() + usize::from(!self.constant.is_zero())
    }

    /// Whether no term has been added.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The canonical sum.
    pub fn build(self, ctx: &mut Ctx) -> ExprId {
        let mut rests: Vec<(ExprId, BigRational)> = self
            .rests
            .into_iter()
            .filter(|(_, c)| !c.is_zero())
            .collect();
        rests.sort_by(|a, b| ctx.cmp_expr(a.0, b.0));
        let mut out = Vec::with_capacity(rests.len() + 1);
        if !self.constant.is_zero() {
            out.push(ctx.num(self.constant));
        }
        for (r, c) in rests {
            if c.is_one() {
                out.push(r);
            } else {
                let cn = ctx.num(c);
                out.push(ctx.mul(vec![cn, r]));
            }
        }
        match out.len() {
            0 => ctx.zero,
            1 => out[0],
            _ => ctx.intern(Node::Add(out)),
        }
    }
}

/// FxHash: a fast, deterministic hasher for the arena's internal maps (which are looked
/// up, never iterated for output).
#[derive(Default, Clone, Copy)]
pub struct FxHasher(u64);

const FX_SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl FxHasher {
    #[inline]
    fn add(&mut self, w: u64) {
        self.0 = (self.0.rotate_left(5) ^ w).wrapping_mul(FX_SEED);
    }
}

impl Hasher for FxHasher {
    #[inline]
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            self.add(u64::from_le_bytes(b));
        }
        for &b in chunks.remainder() {
            self.add(u64::from(b));
        }
    }
    #[inline]
    fn write_u8(&mut self, i: u8) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }
    #[inline]
    fn write_u64(&mut self, i: u64) {
        self.add(i);
    }
    #[inline]
    fn write_usize(&mut self, i: usize) {
        self.add(i as u64);
    }
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }
}

/// A `HashMap` with [`FxHasher`].
pub type FxMap<K, V> = HashMap<K, V, BuildHasherDefault<FxHasher>>;

/// Converts an exact rational to the nearest `f64` (for evaluation and printing).
pub fn rat_to_f64(r: &BigRational) -> f64 {
    match (r.numer().to_f64(), r.denom().to_f64()) {
        (Some(n), Some(d)) if n.is_finite() && d.is_finite() => n / d,
        _ => {
            // very large numerator/denominator: scale down digit by digit
            let s = r.numer().to_string().len() as i32 - r.denom().to_string().len() as i32;
            let scaled = r / BigRational::from_integer(BigInt::from(10).pow(s.unsigned_abs()));
            let scaled = if s < 0 {
                r * BigRational::from_integer(BigInt::from(10).pow(s.unsigned_abs()))
            } else {
                scaled
            };
            let v = scaled.numer().to_f64().unwrap_or(f64::NAN)
                / scaled.denom().to_f64().unwrap_or(f64::NAN);
            v * 10f64.powi(s)
        }
    }
}
