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
//! extraction, integral linearisation ([`integral`]), text/LaTeX printing ([`print`]) and
//! reading the text form back ([`text`]: `ctx.parse(&ctx.text(e)) == Ok(e)`).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::sync::Arc;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

mod calculus;
pub mod integral;
mod order;
pub mod print;
pub mod text;

pub use integral::{Factor, Linearizer, ModalIntegral};
pub use text::{Expr, ParseError, ParseErrorKind, Shown};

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
    /// A run-time input (`input F [N]`): index into `Derived::inputs`. It changes from one
    /// evaluation to the next but has no time derivative (inputs appear in forces only).
    Input(u32),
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
#[derive(Clone, PartialEq, Eq, Debug)]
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

impl Hash for Node {
    // Written out because `Ratio`'s own hash walks a continued fraction (divisions); the
    // numbers here are always reduced, so hashing numerator and denominator is consistent
    // with equality.
    fn hash<H: Hasher>(&self, h: &mut H) {
        match self {
            Node::Num(r) => {
                0u8.hash(h);
                r.numer().hash(h);
                r.denom().hash(h);
            }
            Node::Atom(a) => {
                1u8.hash(h);
                a.hash(h);
            }
            Node::Add(v) => {
                2u8.hash(h);
                v.hash(h);
            }
            Node::Mul(v) => {
                3u8.hash(h);
                v.hash(h);
            }
            Node::Pow(b, e) => {
                4u8.hash(h);
                b.hash(h);
                e.hash(h);
            }
            Node::Func(f, a) => {
                5u8.hash(h);
                f.hash(h);
                a.hash(h);
            }
            Node::Basis {
                family,
                mode,
                deriv,
                arg,
            } => {
                6u8.hash(h);
                (family, mode, deriv, arg).hash(h);
            }
            Node::Integral { var, lo, hi, body } => {
                7u8.hash(h);
                (var, lo, hi, body).hash(h);
            }
        }
    }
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
/// `p0`, `q0`, `u0`, `x0`, `b0`, `I0`, `in0`.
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
    /// Inputs, by `Atom::Input` index.
    pub inputs: Vec<Name>,
}

/// The arena: interns nodes, owns the caches, and carries the names for printing.
#[derive(Clone, Debug)]
pub struct Ctx {
    nodes: Vec<Node>,
    /// Per node, its [`order::head`]: most comparisons of the canonical order stop there.
    heads: Vec<u64>,
    /// Hash of a node ([`node_hash`]) → the first node with that hash; `collisions` holds the
    /// rest. Sums and products are looked up by their children's ids, without building a
    /// `Node` (so a hit allocates nothing).
    ids: FxMap<u64, ExprId>,
    collisions: FxMap<u64, Vec<ExprId>>,
    /// Small numbers `(n, d)` → their node: coefficients are interned without a `BigRational`.
    small_nums: FxMap<(i64, i64), ExprId>,
    /// `Mul` node → the product of its factors after the numeric coefficient.
    rest_of: IdMap,
    /// Node → its expansion.
    expanded: IdMap,
    /// The atoms of each node, by id, filled on demand.
    atoms: Vec<Option<Arc<[Atom]>>>,
    /// Per node: 0 not yet known, 1 holds no integral, 2 holds one.
    has_integral: Vec<u8>,
    /// The atoms of a number: none.
    no_atoms: Arc<[Atom]>,
    scratch: Scratch,
    zero: ExprId,
    one: ExprId,
    /// The largest number of terms an expansion may produce.
    pub max_terms: usize,
    /// Names for printing.
    pub names: Names,
}

/// A dense map from node to node, indexed by id (the caches are filled for most nodes).
#[derive(Clone, Debug, Default)]
struct IdMap(Vec<u32>);

impl IdMap {
    const NONE: u32 = u32::MAX;

    fn get(&self, k: ExprId) -> Option<ExprId> {
        match self.0.get(k.index()) {
            Some(&v) if v != IdMap::NONE => Some(ExprId(v)),
            _ => None,
        }
    }

    fn insert(&mut self, k: ExprId, v: ExprId) {
        if self.0.len() <= k.index() {
            // grow geometrically, like a Vec
            let n = (k.index() + 1).max(2 * self.0.len());
            self.0.resize(n, IdMap::NONE);
        }
        self.0[k.index()] = v.0;
    }
}

/// Reusable buffers for the constructors. A constructor takes one and puts it back, so a
/// reentrant call simply gets a fresh one; a clone of the arena starts with none.
#[derive(Default)]
struct Scratch {
    ids: Vec<Vec<ExprId>>,
    pairs: Vec<Vec<(ExprId, i64)>>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Scratch::default()
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Scratch")
    }
}

/// Buffers kept for reuse; more are simply dropped.
const SCRATCH_KEEP: usize = 16;

const TAG_ADD: u64 = 2;
const TAG_MUL: u64 = 3;

/// The interning hash of a sum (`TAG_ADD`) or product (`TAG_MUL`) with these children.
fn list_hash(tag: u64, kids: &[ExprId]) -> u64 {
    let mut h = FxHasher::default();
    h.add(tag);
    h.add(kids.len() as u64);
    for k in kids {
        h.add(u64::from(k.0));
    }
    h.finish()
}

/// The interning hash of any node (lists as [`list_hash`], the rest by `Node`'s `Hash`).
fn node_hash(node: &Node) -> u64 {
    match node {
        Node::Add(v) => list_hash(TAG_ADD, v),
        Node::Mul(v) => list_hash(TAG_MUL, v),
        _ => {
            let mut h = FxHasher::default();
            node.hash(&mut h);
            h.finish()
        }
    }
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
            heads: Vec::new(),
            ids: FxMap::default(),
            collisions: FxMap::default(),
            small_nums: FxMap::default(),
            rest_of: IdMap::default(),
            expanded: IdMap::default(),
            atoms: Vec::new(),
            has_integral: Vec::new(),
            no_atoms: Arc::from(Vec::new()),
            scratch: Scratch::default(),
            zero: ExprId(0),
            one: ExprId(0),
            max_terms: Options::default().max_terms,
            names: Names::default(),
        };
        ctx.zero = ctx.small_num(0, 1);
        ctx.one = ctx.small_num(1, 1);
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

    fn find(&self, h: u64, same: impl Fn(&Node) -> bool) -> Option<ExprId> {
        let &id = self.ids.get(&h)?;
        if same(&self.nodes[id.index()]) {
            return Some(id);
        }
        self.collisions
            .get(&h)?
            .iter()
            .copied()
            .find(|o| same(&self.nodes[o.index()]))
    }

    fn insert(&mut self, h: u64, node: Node) -> ExprId {
        let id = ExprId(u32::try_from(self.nodes.len()).unwrap_or(u32::MAX));
        self.heads.push(order::head(&node));
        self.nodes.push(node);
        match self.ids.entry(h) {
            std::collections::hash_map::Entry::Vacant(v) => {
                v.insert(id);
            }
            std::collections::hash_map::Entry::Occupied(_) => {
                self.collisions.entry(h).or_default().push(id);
            }
        }
        id
    }

    fn intern(&mut self, node: Node) -> ExprId {
        let h = node_hash(&node);
        match self.find(h, |n| *n == node) {
            Some(id) => id,
            None => self.insert(h, node),
        }
    }

    /// Interns the canonical product (`mul`) or sum with these children, comparing by id;
    /// allocates only for a new node.
    fn intern_list(&mut self, mul: bool, kids: &[ExprId]) -> ExprId {
        let h = list_hash(if mul { TAG_MUL } else { TAG_ADD }, kids);
        let found = self.find(h, |n| match n {
            Node::Mul(v) => mul && v[..] == *kids,
            Node::Add(v) => !mul && v[..] == *kids,
            _ => false,
        });
        match found {
            Some(id) => id,
            None => {
                let v = kids.to_vec();
                self.insert(h, if mul { Node::Mul(v) } else { Node::Add(v) })
            }
        }
    }

    pub(crate) fn take_ids(&mut self) -> Vec<ExprId> {
        self.scratch.ids.pop().unwrap_or_default()
    }

    pub(crate) fn put_ids(&mut self, mut v: Vec<ExprId>) {
        if self.scratch.ids.len() < SCRATCH_KEEP {
            v.clear();
            self.scratch.ids.push(v);
        }
    }

    fn take_pairs(&mut self) -> Vec<(ExprId, i64)> {
        self.scratch.pairs.pop().unwrap_or_default()
    }

    fn put_pairs(&mut self, mut v: Vec<(ExprId, i64)>) {
        if self.scratch.pairs.len() < SCRATCH_KEEP {
            v.clear();
            self.scratch.pairs.push(v);
        }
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
        match small_parts(&r) {
            Some((n, d)) => self.small_num(n, d),
            None => self.intern(Node::Num(r)),
        }
    }

    /// The number `n/d` given as machine integers (as stored: callers pass reduced forms).
    fn small_num(&mut self, n: i64, d: i64) -> ExprId {
        if let Some(&id) = self.small_nums.get(&(n, d)) {
            return id;
        }
        let r = BigRational::new_raw(BigInt::from(n), BigInt::from(d));
        let id = self.intern(Node::Num(r));
        self.small_nums.insert((n, d), id);
        id
    }

    /// The number behind a [`Coef`].
    pub(crate) fn num_coef(&mut self, c: &Coef) -> ExprId {
        match c {
            Coef::Small(n, d) => self.small_num(*n, *d),
            Coef::Big(r) => self.intern(Node::Num((**r).clone())),
        }
    }

    /// An integer.
    pub fn int(&mut self, i: i64) -> ExprId {
        self.small_num(i, 1)
    }

    /// The rational `n/d` (`d ≠ 0`; a zero denominator gives 0 rather than panicking).
    pub fn rational(&mut self, n: i64, d: i64) -> ExprId {
        if d == 0 {
            return self.zero;
        }
        match Coef::from_i128(i128::from(n), i128::from(d)) {
            Some(c) => self.num_coef(&c),
            None => self.num(BigRational::new(BigInt::from(n), BigInt::from(d))),
        }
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
        let (c, r) = self.split(id);
        (c.into_big(), r)
    }

    /// [`Ctx::split_coeff`] with the coefficient as a [`Coef`] (no allocation when small).
    pub(crate) fn split(&mut self, id: ExprId) -> (Coef, Option<ExprId>) {
        let (len, second) = match self.node(id) {
            Node::Num(r) => return (Coef::from_big(r), None),
            Node::Mul(fs) => match self.node(fs[0]) {
                Node::Num(c) => {
                    let c = Coef::from_big(c);
                    if let Some(r) = self.rest_of.get(id) {
                        return (c, Some(r));
                    }
                    (fs.len(), fs[1])
                }
                _ => return (Coef::ONE, Some(id)),
            },
            _ => return (Coef::ONE, Some(id)),
        };
        let rest = if len == 2 {
            second
        } else {
            let mut buf = self.take_ids();
            if let Node::Mul(fs) = &self.nodes[id.index()] {
                buf.extend_from_slice(&fs[1..]);
            }
            let r = self.intern_list(true, &buf);
            self.put_ids(buf);
            r
        };
        self.rest_of.insert(id, rest);
        let Node::Mul(fs) = &self.nodes[id.index()] else {
            return (Coef::ONE, Some(id));
        };
        let Node::Num(c) = self.node(fs[0]) else {
            return (Coef::ONE, Some(id));
        };
        (Coef::from_big(c), Some(rest))
    }

    /// The terms of a sum (a non-sum is its own single term; 0 has none).
    pub fn terms(&self, id: ExprId) -> Vec<ExprId> {
        let mut v = Vec::new();
        self.terms_into(id, &mut v);
        v
    }

    /// Appends the terms of `id` (as [`Ctx::terms`]) to `out`.
    pub(crate) fn terms_into(&self, id: ExprId, out: &mut Vec<ExprId>) {
        match self.node(id) {
            Node::Add(ts) => out.extend_from_slice(ts),
            _ if id == self.zero => {}
            _ => out.push(id),
        }
    }

    /// The factors of a product (a non-product is its own single factor).
    pub fn factors(&self, id: ExprId) -> Vec<ExprId> {
        let mut v = Vec::new();
        self.factors_into(id, &mut v);
        v
    }

    /// Appends the factors of `id` (as [`Ctx::factors`]) to `out`.
    pub(crate) fn factors_into(&self, id: ExprId, out: &mut Vec<ExprId>) {
        match self.node(id) {
            Node::Mul(fs) => out.extend_from_slice(fs),
            _ => out.push(id),
        }
    }

    /// Canonical sum of `terms`.
    pub fn add(&mut self, terms: Vec<ExprId>) -> ExprId {
        self.add_slice(&terms)
    }

    /// Canonical sum of `terms`.
    pub(crate) fn add_slice(&mut self, terms: &[ExprId]) -> ExprId {
        let mut acc = TermMap::default();
        for &t in terms {
            acc.push_one(self, t);
        }
        acc.build(self)
    }

    /// `a + b`.
    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add_slice(&[a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add_slice(&[a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let m1 = self.int(-1);
        self.mul_slice(&[m1, a])
    }

    /// `r * a` for an exact rational `r`.
    pub fn scale(&mut self, r: &BigRational, a: ExprId) -> ExprId {
        let c = self.num(r.clone());
        self.mul_slice(&[c, a])
    }

    /// Canonical product of `factors`.
    pub fn mul(&mut self, factors: Vec<ExprId>) -> ExprId {
        self.mul_slice(&factors)
    }

    /// Canonical product of `factors`.
    pub(crate) fn mul_slice(&mut self, factors: &[ExprId]) -> ExprId {
        let mut coeff = Coef::ONE;
        // base → exponent, in first-seen order (sorted structurally below)
        let mut bases = self.take_pairs();
        let mut index: FxMap<ExprId, usize> = FxMap::default();
        let mut stack = self.take_pairs();
        stack.extend(factors.iter().rev().map(|&f| (f, 1)));
        let mut zero = false;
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
                        zero = true;
                        break;
                    }
                    let c = Coef::from_big(r);
                    coeff = if e == 1 {
                        coeff.mul(&c)
                    } else {
                        coeff.mul(&c.pow(e))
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
        self.put_pairs(stack);
        if zero || coeff.is_zero() {
            self.put_pairs(bases);
            return self.zero;
        }
        let mut out = self.take_ids();
        for &(b, e) in &bases {
            match e {
                0 => {}
                1 => out.push(b),
                _ => {
                    let p = self.intern(Node::Pow(b, e));
                    out.push(p);
                }
            }
        }
        self.put_pairs(bases);
        out.sort_by(|&a, &b| self.cmp_factor(a, b));
        if !coeff.is_one() {
            let c = self.num_coef(&coeff);
            out.insert(0, c);
        }
        let r = match out.len() {
            0 => self.one,
            1 => out[0],
            _ => self.intern_list(true, &out),
        };
        self.put_ids(out);
        r
    }

    /// `a * b` for two canonical non-sum terms, by merging their sorted factor lists (the
    /// hot path of expansion); same result as [`Ctx::mul`].
    pub fn mul_terms(&mut self, a: ExprId, b: ExprId) -> ExprId {
        if matches!(self.node(a), Node::Add(_)) || matches!(self.node(b), Node::Add(_)) {
            return self.mul_slice(&[a, b]);
        }
        let (ca, ra) = self.split(a);
        let (cb, rb) = self.split(b);
        let c = ca.mul(&cb);
        if c.is_zero() {
            return self.zero;
        }
        let mut fa = self.take_ids();
        let mut fb = self.take_ids();
        if let Some(r) = ra {
            self.factors_into(r, &mut fa);
        }
        if let Some(r) = rb {
            self.factors_into(r, &mut fb);
        }
        let r = self.merge_factors(&c, &fa, &fb, ra, rb);
        self.put_ids(fa);
        self.put_ids(fb);
        r
    }

    /// `c * Π fa * Π fb` for sorted, coefficient-free factor lists (of `ra` and `rb`).
    fn merge_factors(
        &mut self,
        c: &Coef,
        fa: &[ExprId],
        fb: &[ExprId],
        ra: Option<ExprId>,
        rb: Option<ExprId>,
    ) -> ExprId {
        let split = |ctx: &Ctx, f: ExprId| match ctx.node(f) {
            Node::Pow(b, e) => (*b, *e),
            _ => (f, 1),
        };
        let mut out = self.take_ids();
        out.reserve(fa.len() + fb.len() + 1);
        let (mut i, mut j) = (0, 0);
        while i < fa.len() && j < fb.len() {
            let (ba, ea) = split(self, fa[i]);
            let (bb, eb) = split(self, fb[j]);
            match self.cmp_base_pub(ba, bb) {
                std::cmp::Ordering::Less => {
                    out.push(fa[i]);
                    i += 1;
                }
                std::cmp::Ordering::Greater => {
                    out.push(fb[j]);
                    j += 1;
                }
                std::cmp::Ordering::Equal => {
                    if matches!(self.node(ba), Node::Num(_)) {
                        // only the unevaluated 1/0 has a numeric base: use the general path
                        self.put_ids(out);
                        let cn = self.num_coef(c);
                        let (one, ra, rb) = (self.one, ra, rb);
                        return self.mul_slice(&[cn, ra.unwrap_or(one), rb.unwrap_or(one)]);
                    }
                    match ea + eb {
                        0 => {}
                        1 => out.push(ba),
                        e => {
                            let p = self.intern(Node::Pow(ba, e));
                            out.push(p);
                        }
                    }
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend_from_slice(&fa[i..]);
        out.extend_from_slice(&fb[j..]);
        if !c.is_one() {
            let cn = self.num_coef(c);
            out.insert(0, cn);
        }
        let r = match out.len() {
            0 => self.one,
            1 => out[0],
            _ => self.intern_list(true, &out),
        };
        self.put_ids(out);
        r
    }

    /// `a * b`.
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul_slice(&[a, b])
    }

    /// `a / b` (`b` a non-zero expression).
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let ib = self.pow(b, -1);
        self.mul_slice(&[a, ib])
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
                let v = Coef::from_big(r).pow(exp);
                self.num_coef(&v)
            }
            Node::Pow(b, k) => {
                let (b, k) = (*b, *k);
                self.pow(b, k * exp)
            }
            Node::Mul(_) => {
                let mut fs = self.take_ids();
                self.factors_into(base, &mut fs);
                let mut out = self.take_ids();
                for &f in &fs {
                    let p = self.pow(f, exp);
                    out.push(p);
                }
                let r = self.mul_slice(&out);
                self.put_ids(fs);
                self.put_ids(out);
                r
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
            Node::Add(_) => self.add_slice(kids),
            Node::Mul(_) => self.mul_slice(kids),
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
        let mut v = Vec::new();
        self.children_into(id, &mut v);
        v
    }

    /// Appends the children of `id` (as [`Ctx::children`]) to `out`.
    pub(crate) fn children_into(&self, id: ExprId, out: &mut Vec<ExprId>) {
        match self.node(id) {
            Node::Num(_) | Node::Atom(_) => {}
            Node::Add(v) | Node::Mul(v) => out.extend_from_slice(v),
            Node::Pow(b, _) => out.push(*b),
            Node::Func(_, a) => out.push(*a),
            Node::Basis { arg, .. } => out.push(*arg),
            Node::Integral { lo, hi, body, .. } => out.extend_from_slice(&[*lo, *hi, *body]),
        }
    }
}

/// Numerator and denominator of `r` as machine integers, if both fit.
fn small_parts(r: &BigRational) -> Option<(i64, i64)> {
    Some((r.numer().to_i64()?, r.denom().to_i64()?))
}

fn gcd(a: u128, b: u128) -> u128 {
    if let (Ok(a), Ok(b)) = (u64::try_from(a), u64::try_from(b)) {
        return u128::from(gcd64(a, b));
    }
    let (mut a, mut b) = (a, b);
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

fn gcd64(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// An exact rational coefficient: an `i64` numerator and denominator while they fit (no
/// allocation), a `BigRational` beyond. Arithmetic is exact: a result that overflows the
/// machine integers falls back to `BigRational`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) enum Coef {
    /// `n/d` in lowest terms, `d > 0`.
    Small(i64, i64),
    /// A reduced rational whose numerator or denominator does not fit an `i64` (boxed: it
    /// is rare, and keeps a `Coef` small).
    Big(Box<BigRational>),
}

impl Default for Coef {
    fn default() -> Self {
        Coef::ZERO
    }
}

impl Coef {
    pub(crate) const ZERO: Coef = Coef::Small(0, 1);
    pub(crate) const ONE: Coef = Coef::Small(1, 1);

    pub(crate) fn from_big(r: &BigRational) -> Coef {
        match small_parts(r) {
            Some((n, d)) => Coef::Small(n, d),
            None => Coef::Big(Box::new(r.clone())),
        }
    }

    fn from_big_owned(r: BigRational) -> Coef {
        match small_parts(&r) {
            Some((n, d)) => Coef::Small(n, d),
            None => Coef::Big(Box::new(r)),
        }
    }

    /// `n/d` in lowest terms (`d ≠ 0`), if it fits the machine integers.
    fn from_i128(n: i128, d: i128) -> Option<Coef> {
        let g = gcd(n.unsigned_abs(), d.unsigned_abs());
        let g = i128::try_from(g).ok()?.max(1);
        let (n, d) = if d < 0 {
            (-(n / g), -(d / g))
        } else {
            (n / g, d / g)
        };
        Some(Coef::Small(i64::try_from(n).ok()?, i64::try_from(d).ok()?))
    }

    pub(crate) fn to_big(&self) -> BigRational {
        match self {
            Coef::Small(n, d) => BigRational::new_raw(BigInt::from(*n), BigInt::from(*d)),
            Coef::Big(r) => (**r).clone(),
        }
    }

    pub(crate) fn into_big(self) -> BigRational {
        match self {
            Coef::Small(n, d) => BigRational::new_raw(BigInt::from(n), BigInt::from(d)),
            Coef::Big(r) => *r,
        }
    }

    pub(crate) fn is_zero(&self) -> bool {
        matches!(self, Coef::Small(0, _))
    }

    pub(crate) fn is_one(&self) -> bool {
        matches!(self, Coef::Small(1, 1))
    }

    /// `self * o`, exactly.
    pub(crate) fn mul(&self, o: &Coef) -> Coef {
        if let (Coef::Small(a, b), Coef::Small(c, d)) = (self, o) {
            if *b == 1
                && *d == 1
                && let Some(p) = a.checked_mul(*c)
            {
                return Coef::Small(p, 1);
            }
            // |a c| ≤ 2^126 and 0 < b d < 2^126: no i128 overflow.
            let n = i128::from(*a) * i128::from(*c);
            let den = i128::from(*b) * i128::from(*d);
            if let Some(r) = Coef::from_i128(n, den) {
                return r;
            }
        }
        if self.is_one() {
            return o.clone();
        }
        if o.is_one() {
            return self.clone();
        }
        Coef::from_big_owned(self.to_big() * o.to_big())
    }

    /// `self + o`, exactly.
    pub(crate) fn add(&self, o: &Coef) -> Coef {
        if let (Coef::Small(a, b), Coef::Small(c, d)) = (self, o) {
            if *b == 1
                && *d == 1
                && let Some(s) = a.checked_add(*c)
            {
                return Coef::Small(s, 1);
            }
            // Each product is below 2^126 in magnitude, so the sum fits an i128.
            let n = i128::from(*a) * i128::from(*d) + i128::from(*c) * i128::from(*b);
            let den = i128::from(*b) * i128::from(*d);
            if let Some(r) = Coef::from_i128(n, den) {
                return r;
            }
        }
        if self.is_zero() {
            return o.clone();
        }
        if o.is_zero() {
            return self.clone();
        }
        Coef::from_big_owned(self.to_big() + o.to_big())
    }

    /// `self ^ e` exactly (`self ≠ 0` when `e < 0`).
    pub(crate) fn pow(&self, e: i64) -> Coef {
        Coef::from_big_owned(rat_pow(&self.to_big(), e))
    }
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

/// Terms kept in a plain list (searched linearly) before an index is built.
const TERMMAP_LINEAR: usize = 16;

/// Accumulates `coeff * rest` terms, combining like terms, then interns one canonical sum.
#[derive(Default)]
pub struct TermMap {
    constant: Coef,
    rests: Vec<(ExprId, Coef)>,
    index: FxMap<ExprId, usize>,
}

impl TermMap {
    /// An empty map with room for about `n` distinct terms (a bound the caller knows).
    pub(crate) fn with_capacity(n: usize) -> TermMap {
        let n = n.min(1 << 16);
        TermMap {
            constant: Coef::ZERO,
            rests: Vec::with_capacity(n),
            index: if n > TERMMAP_LINEAR {
                FxMap::with_capacity_and_hasher(n, Default::default())
            } else {
                FxMap::default()
            },
        }
    }

    /// Add `term` (a sum is added term by term).
    pub fn push_one(&mut self, ctx: &mut Ctx, term: ExprId) {
        self.push_scaled(ctx, term, None);
    }

    /// Add `scale * term` (a sum is added term by term).
    pub fn push(&mut self, ctx: &mut Ctx, term: ExprId, scale: &BigRational) {
        self.push_scaled(ctx, term, Some(&Coef::from_big(scale)));
    }

    /// Add `scale * term` (a sum is added term by term).
    pub(crate) fn push_scaled(&mut self, ctx: &mut Ctx, term: ExprId, scale: Option<&Coef>) {
        let n = match ctx.node(term) {
            Node::Add(ts) => ts.len(),
            _ => return self.push_term(ctx, term, scale),
        };
        for i in 0..n {
            // the terms of a sum are never sums
            let Node::Add(ts) = ctx.node(term) else {
                return;
            };
            let t = ts[i];
            self.push_term(ctx, t, scale);
        }
    }

    fn push_term(&mut self, ctx: &mut Ctx, term: ExprId, scale: Option<&Coef>) {
        let (c, rest) = ctx.split(term);
        let c = match scale {
            Some(s) => c.mul(s),
            None => c,
        };
        let Some(r) = rest else {
            self.constant = self.constant.add(&c);
            return;
        };
        let found = if self.index.is_empty() {
            let found = self.rests.iter().position(|(x, _)| *x == r);
            if found.is_none() && self.rests.len() >= TERMMAP_LINEAR {
                for (i, (x, _)) in self.rests.iter().enumerate() {
                    self.index.insert(*x, i);
                }
            }
            found
        } else {
            self.index.get(&r).copied()
        };
        match found {
            Some(i) => self.rests[i].1 = self.rests[i].1.add(&c),
            None => {
                if !self.index.is_empty() {
                    self.index.insert(r, self.rests.len());
                }
                self.rests.push((r, c));
            }
        }
    }

    /// Number of distinct terms so far.
    pub fn len(&self) -> usize {
        self.rests.len() + usize::from(!self.constant.is_zero())
    }

    /// The canonical sum.
    pub fn build(self, ctx: &mut Ctx) -> ExprId {
        let mut rests = self.rests;
        rests.retain(|(_, c)| !c.is_zero());
        rests.sort_by(|a, b| ctx.cmp_expr(a.0, b.0));
        let mut out = ctx.take_ids();
        out.reserve(rests.len() + 1);
        if !self.constant.is_zero() {
            let c = ctx.num_coef(&self.constant);
            out.push(c);
        }
        let mut fs = ctx.take_ids();
        for (r, c) in &rests {
            if c.is_one() {
                out.push(*r);
            } else {
                // `r` is a canonical coefficient-free product or factor: prepend the number.
                fs.clear();
                fs.push(ctx.num_coef(c));
                ctx.factors_into(*r, &mut fs);
                let t = ctx.intern_list(true, &fs);
                ctx.rest_of.insert(t, *r);
                out.push(t);
            }
        }
        let sum = match out.len() {
            0 => ctx.zero,
            1 => out[0],
            _ => ctx.intern_list(false, &out),
        };
        ctx.put_ids(out);
        ctx.put_ids(fs);
        sum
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

#[cfg(test)]
mod tests {
    use super::*;

    fn big(n: i128, d: i128) -> BigRational {
        BigRational::new(BigInt::from(n), BigInt::from(d))
    }

    /// Overflowing machine arithmetic falls back to `Big` (exactly), and a big result that
    /// fits again comes back as `Small`, so equal values have one representation.
    #[test]
    fn coef_overflow_falls_back_exactly() {
        let max = Coef::Small(i64::MAX, 1);
        let s = max.add(&Coef::ONE);
        assert!(matches!(s, Coef::Big(_)));
        assert_eq!(s.to_big(), big(i128::from(i64::MAX) + 1, 1));
        let p = max.mul(&max);
        assert!(matches!(p, Coef::Big(_)));
        assert_eq!(
            p.to_big(),
            big(i128::from(i64::MAX) * i128::from(i64::MAX), 1)
        );
        let q = Coef::Small(1, i64::MAX).add(&Coef::Small(1, i64::MAX - 1));
        assert!(matches!(q, Coef::Big(_)));
        assert_eq!(
            q.to_big(),
            big(1, i128::from(i64::MAX)) + big(1, i128::from(i64::MAX) - 1)
        );
        let back = p.mul(&Coef::Small(1, i64::MAX));
        assert_eq!(back, max);
        let neg = Coef::Small(i64::MIN, 1).mul(&Coef::Small(-1, 1));
        assert_eq!(neg.to_big(), big(-i128::from(i64::MIN), 1));
        assert_eq!(Coef::Small(2, 3).add(&Coef::Small(1, 3)), Coef::ONE);
        assert_eq!(
            Coef::Small(-2, 3).mul(&Coef::Small(3, 2)).to_big(),
            big(-1, 1)
        );
    }
}
