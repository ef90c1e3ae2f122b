//! Emission: a classified model → one Rust module, as text.
//!
//! The fixed scaffolding is written as `quote` tokens and parsed into `syn::File`s; the large
//! parts (function bodies, the integral table, one line per integral) are built directly as
//! `syn` trees (module `ast`) and spliced into them, then the files are printed with
//! `prettyplease` and joined, so the output is formatted without shelling out and is
//! byte-identical from run to run (every iteration here is over vectors in model order, never
//! over a hash map). Two parts are built on two threads (see [`emit`]).
//!
//! What the generated module holds (the contract of `flexdyn_runtime::Dynamics`; ARCHITECTURE.md):
//! `Params`, `Integrals` (the modal-integral table with `Integrals::compute` from a
//! `ModeShapes`), dimension constants, and `Model` with the mass, stiffness, parametric
//! stiffness, coupling, Coriolis, forcing, right-hand side, accelerations and energy, plus the
//! runtime's `Dynamics` (and, when the equations have that form, `LinearParametric`) traits.
//! Everything that depends on neither time nor state is computed once, in `Model::new`.

mod ast;
mod blocks;
mod constraints;
pub mod contract;
mod cse;
mod tangent;

use std::fmt::Write as _;

use num_traits::{Signed, ToPrimitive, Zero};
use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use syn::{Expr, Stmt, parse_quote};

use crate::classify::{Derived, Equation};
use crate::sym::{Atom, Ctx, ExprId, Node};

use cse::{Analysis, Plan, Pool};

/// Why a derived model could not be emitted. These are internal errors: a checked model
/// always emits; the message asks for a bug report.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "internal error while emitting Rust for model `{model}`: {detail} (please report this with the model file)"
)]
pub struct EmitError {
    /// The model's name.
    pub model: String,
    /// What went wrong.
    pub detail: String,
}

/// Most terms summed in one emitted statement; longer sums become `let` partial sums.
const TERMS_PER_STATEMENT: usize = 64;

/// Most modal integrals that `Integrals` names one field each. A larger table (the 3-RPR
/// model has 175 integrals at 7 modes, 224 at 8 and 3 200 at 32) is one array `values` in the
/// order of `NAMES`: thousands of named fields, with their struct literals in `compute` and
/// `from_lookup` and a `match` arm each in `get`, cost rustc seconds (more than half of the
/// r = 32 module's compile time, BENCHMARKS.md) and no reader scans them; `NAMES` and
/// `TABLE` still say what each index integrates. Small models keep the names, which are what
/// a reader of `Model::new` wants. The bound sits at the same size as the constant blocks
/// ([`blocks::MIN_BLOCK`], 8 modes), so one module (r = 8, compiled warning-free by the tests)
/// exercises both.
const NAMED_INTEGRALS_MAX: usize = 200;

/// Longest list of equations written into the `Model` doc comment, in characters.
const EQUATIONS_DOC_LIMIT: usize = 20_000;

/// The version stamped into generated files.
pub const GENERATOR: &str = concat!("flexdyn-codegen ", env!("CARGO_PKG_VERSION"));

/// Emits the Rust module of a derived model. `source_path` is shown in the stamp line, e.g.
/// `models/compliant_3rpr.lag`.
///
/// The module is built and printed in two parts on two threads, each with an emitter of its
/// own (`syn` trees cannot cross threads): the frame (the items before and after `Model`,
/// which need no constant pool) on a worker, `Model` and its methods here. `prettyplease`
/// prints a file item by item, so the parts joined are the whole file's text (tested). The
/// worker also writes `Model`'s doc text (the equations) and sends it over, and prints the
/// `GeneratedModel` impl.
pub fn emit(d: &Derived, source_path: &str) -> Result<String, EmitError> {
    let (frame, model) = std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::channel();
        let worker = std::thread::Builder::new()
            .name("flexdyn-emit".into())
            .spawn_scoped(scope, move || {
                let e = Emitter::new(d);
                // Dropped unsent only if the worker panics; then `Model` writes it itself.
                let _ = tx.send(e.summary_doc());
                let frame = e.print(Part::Frame, None);
                // The `GeneratedModel` impl reads only the tables: printed here too, off the
                // critical path (`Model`'s bodies on the calling thread).
                (frame, contract::contract_impl(d))
            });
        let model = Emitter::new(d).print(Part::Model, Some(rx));
        let frame = match worker {
            Ok(handle) => handle
                .join()
                .unwrap_or_else(|payload| std::panic::resume_unwind(payload)),
            // No thread to be had: print the frame here.
            Err(_) => (
                Emitter::new(d).print(Part::Frame, None),
                contract::contract_impl(d),
            ),
        };
        (frame, model)
    });
    let ((frame, contract), model) = (frame, model?);
    let frame = frame?;
    let contract = contract.map_err(|detail| EmitError {
        model: d.name.clone(),
        detail,
    })?;
    let mut out = String::with_capacity(frame.iter().map(String::len).sum::<usize>() + 200);
    let _ = writeln!(
        out,
        "// @generated by {GENERATOR} from {source_path} — do not edit"
    );
    out.push_str(&frame[0]);
    out.push_str(&model[0]);
    out.push_str(&frame[1]);
    out.push_str(&contract);
    Ok(out)
}

/// The two halves of a module that [`emit`] builds on separate threads.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Part {
    /// Imports, constants, `Params`, `Integrals` (text 0); `check_finite` and the trait
    /// impls (text 1).
    Frame,
    /// `Model` and its inherent methods (text 0).
    Model,
}

/// Where a function body finds parameters and integrals.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Inside `Model::new`: locals `params`, `integrals`.
    Ctor,
    /// Inside a method: `self.params`, `self.integrals`, and the pool `self.c`.
    Method,
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    Add = 1,
    Mul = 2,
    Unary = 3,
    Atom = 4,
}

struct Emitter<'d> {
    d: &'d Derived,
    /// A copy of the model's context: emission adds the grouped constant factors and terms
    /// it hoists (`ρ₁ ∫φ₁²` out of `ρ₁ β̇² ∫φ₁² δ`) as nodes of their own.
    ctx: Ctx,
    an: Analysis,
    pool: Pool,
    /// Grouped constant products and sums made during rendering, by their pool slot.
    grouped: crate::sym::FxMap<ExprId, usize>,
    /// Function bodies built as `syn` statements, spliced into the parsed scaffolding.
    bodies: Vec<Vec<Stmt>>,
    /// Values of associated constants built as `syn` trees, spliced likewise.
    exprs: Vec<Expr>,
    /// Fields of structs, by the struct's name, spliced likewise.
    struct_fields: Vec<(String, syn::Fields)>,
    /// Whether the body being rendered takes the accelerations as an argument `qdd` (the
    /// tangents); elsewhere an acceleration is an internal error.
    qdd_argument: bool,
    /// The distinct constant blocks ([`blocks`]) of `K(t)` (`"parametric"`) and of the
    /// energy's quadratic forms (`"energy"`): fields `{prefix}_block_{k}` of `Model`,
    /// computed in `Model::new`.
    const_blocks: Vec<(&'static str, blocks::Block)>,
    err: Option<String>,
}

/// One planned function body being rendered.
struct Body<'p> {
    plan: &'p Plan,
    mode: Mode,
}

impl<'d> Emitter<'d> {
    /// `, p: &Prescribed<P>` for an inherent method's parameters; nothing for a model without
    /// prescribed coordinates, so that its callers pass nothing for them.
    pub(super) fn p_param(&self) -> TokenStream {
        if self.d.prescribed.is_empty() {
            TokenStream::new()
        } else {
            quote!(, p: &Prescribed<P>)
        }
    }

    /// `, p` where an inherent method is called with the prescribed motion (see [`Self::p_param`]).
    pub(super) fn p_arg(&self) -> TokenStream {
        if self.d.prescribed.is_empty() {
            TokenStream::new()
        } else {
            quote!(, p)
        }
    }

    /// The runtime traits' `p` parameter: `_p` for a model that reads no prescribed motion.
    pub(super) fn p_trait(&self) -> TokenStream {
        if self.d.prescribed.is_empty() {
            quote!(_p: &Prescribed<P>)
        } else {
            quote!(p: &Prescribed<P>)
        }
    }

    /// Builds, parses, splices and prints one part: its texts in output order. `summary`
    /// brings `Model`'s doc text from another thread (written here if it brings none).
    fn print(
        mut self,
        part: Part,
        summary: Option<std::sync::mpsc::Receiver<String>>,
    ) -> Result<Vec<String>, EmitError> {
        let streams = self.module(part, summary)?;
        let mut files = Vec::with_capacity(streams.len());
        for tokens in streams {
            let file: syn::File = syn::parse2(tokens).map_err(|err| EmitError {
                model: self.d.name.clone(),
                detail: format!("generated tokens do not parse: {err}"),
            })?;
            files.push(file);
        }
        splice(
            &mut files,
            &mut self.bodies,
            &mut self.exprs,
            &mut self.struct_fields,
        )
        .map_err(|detail| EmitError {
            model: self.d.name.clone(),
            detail,
        })?;
        for file in &mut files {
            allow_unused(file);
        }
        Ok(files.iter().map(prettyplease::unparse).collect())
    }

    fn new(d: &'d Derived) -> Self {
        Self {
            d,
            ctx: d.ctx.clone(),
            an: Analysis::new(),
            pool: Pool::default(),
            grouped: Default::default(),
            bodies: Vec::new(),
            exprs: Vec::new(),
            struct_fields: Vec::new(),
            qdd_argument: false,
            const_blocks: Vec::new(),
            err: None,
        }
    }

    fn fail(&mut self, detail: impl Into<String>) {
        if self.err.is_none() {
            self.err = Some(detail.into());
        }
    }

    /// Whether `Integrals` is one array rather than named fields ([`NAMED_INTEGRALS_MAX`]).
    fn integrals_array(&self) -> bool {
        self.d.integrals.len() > NAMED_INTEGRALS_MAX
    }

    fn is_zero(&self, id: ExprId) -> bool {
        matches!(self.ctx.node(id), Node::Num(r) if r.is_zero())
    }

    // ----- expressions -------------------------------------------------------------------

    fn num_lit(&mut self, r: &num_rational::BigRational) -> Expr {
        let mut v = r.abs().to_f64().unwrap_or(f64::NAN);
        if !v.is_finite() {
            self.fail(format!("the number {r} does not fit an f64"));
            v = 0.0; // a literal must be finite; the error is reported instead
        }
        let lit = ast::f64_lit(v);
        if r.is_negative() { ast::neg(lit) } else { lit }
    }

    fn atom(&mut self, a: &Atom, mode: Mode) -> Expr {
        let d = self.d;
        let owner = |local: &str| match mode {
            Mode::Ctor => ast::var(local),
            Mode::Method => ast::field(ast::var("self"), local),
        };
        match *a {
            Atom::Param(i) => ast::field(owner("params"), &d.params[i as usize].name),
            Atom::ModalIntegral(i) if self.integrals_array() => ast::index(
                ast::field(owner("integrals"), "values"),
                ast::usize_lit(i as usize),
            ),
            Atom::ModalIntegral(i) => ast::field(owner("integrals"), &d.integrals[i as usize].name),
            Atom::Coord { index, order } => {
                let i = ast::usize_lit(index as usize);
                match order {
                    0 => ast::index(ast::var("q"), i),
                    1 => ast::index(ast::var("qd"), i),
                    2 if self.qdd_argument => ast::index(ast::var("qdd"), i),
                    _ => {
                        self.fail("an acceleration outside the mass matrix");
                        zero()
                    }
                }
            }
            Atom::Prescribed { index, order } => {
                let i = ast::usize_lit(index as usize);
                let part = match order {
                    0 => "value",
                    1 => "rate",
                    2 => "accel",
                    _ => {
                        self.fail("a prescribed derivative above the second");
                        return zero();
                    }
                };
                ast::index(ast::field(ast::var("p"), part), i)
            }
            Atom::Time => ast::var("t"),
            Atom::Input(i) => {
                if mode == Mode::Ctor {
                    self.fail("an input in a constant");
                }
                ast::index(
                    ast::field(ast::var("self"), "inputs"),
                    ast::usize_lit(i as usize),
                )
            }
            Atom::Var(_) => {
                self.fail("an integration variable left after linearisation");
                zero()
            }
        }
    }

    /// Renders `id` with the precedence of its top operator.
    fn expr(&mut self, id: ExprId, b: &Body<'_>) -> (Expr, Prec) {
        if let Some(&k) = b.plan.temp_of.get(&id) {
            return (ast::var(&format!("t{k}")), Prec::Atom);
        }
        let grouped = if b.mode == Mode::Method {
            self.grouped.get(&id)
        } else {
            None
        };
        if let Some(&k) = b.plan.hoisted.get(&id).or(grouped) {
            let c = ast::field(ast::var("self"), "c");
            return (ast::index(c, ast::usize_lit(k)), Prec::Atom);
        }
        self.node(id, b)
    }

    /// Renders `id` as one expression, or — when it is a sum of more than
    /// [`TERMS_PER_STATEMENT`] terms — as `let name_k = …;` partial sums pushed onto `body`,
    /// returning their sum. The energy of the 3-RPR model has ~3 r² terms; as one left-nested
    /// expression it is ~40 000 operators deep at r = 32, past what rustc's stack compiles.
    fn sum_in_parts(&mut self, id: ExprId, b: &Body<'_>, name: &str, body: &mut Vec<Stmt>) -> Expr {
        let planned = b.plan.temp_of.contains_key(&id) || b.plan.hoisted.contains_key(&id);
        let terms = match self.ctx.node(id) {
            Node::Add(terms) if !planned && terms.len() > TERMS_PER_STATEMENT => terms.clone(),
            _ => return self.expr(id, b).0,
        };
        let terms = self.group_constant_terms(&terms, b);
        let mut total: Option<Expr> = None;
        for (k, chunk) in terms.chunks(TERMS_PER_STATEMENT).enumerate() {
            let mut part: Option<Expr> = None;
            for &term in chunk {
                let (neg, e) = self.signed_term(term, b);
                push_signed(&mut part, neg, e);
            }
            let part_name = format!("{name}_{k}");
            body.push(ast::let_stmt(&part_name, part.unwrap_or_else(zero)));
            push_signed(&mut total, false, ast::var(&part_name));
        }
        total.unwrap_or_else(zero)
    }

    /// Renders the node itself (ignoring whether it is a temporary).
    fn node(&mut self, id: ExprId, b: &Body<'_>) -> (Expr, Prec) {
        let node = self.ctx.node(id).clone();
        match &node {
            Node::Num(r) => {
                let prec = if r.is_negative() {
                    Prec::Unary
                } else {
                    Prec::Atom
                };
                (self.num_lit(r), prec)
            }
            Node::Atom(a) => (self.atom(a, b.mode), Prec::Atom),
            Node::Add(terms) => {
                let terms = self.group_constant_terms(terms, b);
                let mut out: Option<Expr> = None;
                for &term in &terms {
                    let (neg, e) = self.signed_term(term, b);
                    push_signed(&mut out, neg, e);
                }
                (out.unwrap_or_else(zero), Prec::Add)
            }
            Node::Mul(_) => {
                let (neg, e) = self.signed_term_inline(id, b);
                if neg {
                    (ast::neg(e), Prec::Unary)
                } else {
                    (e, Prec::Mul)
                }
            }
            Node::Pow(base, n) => {
                let (bt, bp) = self.expr(*base, b);
                let bt = self.postfix_receiver(bt, bp, *base);
                let n =
                    Literal::i32_unsuffixed((*n).clamp(i32::MIN as i64, i32::MAX as i64) as i32);
                (ast::method(bt, "powi", vec![ast::lit(n)]), Prec::Atom)
            }
            Node::Func(f, arg) => {
                let (at, ap) = self.expr(*arg, b);
                let at = self.postfix_receiver(at, ap, *arg);
                // The DSL's function names are the `f64` methods'.
                (ast::method(at, f.name(), Vec::new()), Prec::Atom)
            }
            Node::Basis { .. } | Node::Integral { .. } => {
                self.fail("a basis function or integral left after linearisation");
                (zero(), Prec::Atom)
            }
        }
    }

    /// A method receiver: parenthesised unless atomic; number literals get an `f64` suffix.
    fn postfix_receiver(&mut self, e: Expr, prec: Prec, id: ExprId) -> Expr {
        if let Node::Num(r) = self.ctx.node(id) {
            let v = r.to_f64().filter(|v| v.is_finite());
            if v.is_none() {
                self.fail(format!("the number {r} does not fit an f64"));
            }
            return ast::paren(ast::f64_suffixed_lit(v.unwrap_or(0.0)));
        }
        if prec == Prec::Atom { e } else { ast::paren(e) }
    }

    fn wrap(e: Expr, prec: Prec, min: Prec) -> Expr {
        if prec < min { ast::paren(e) } else { e }
    }

    /// A product (or any term) as `(is_negative, magnitude)`, with factors of negative
    /// power moved to a denominator: `-3 * a * b^-2` renders as `(true, 3.0 * a / b.powi(2))`.
    fn signed_term(&mut self, id: ExprId, b: &Body<'_>) -> (bool, Expr) {
        if b.plan.temp_of.contains_key(&id) || b.plan.hoisted.contains_key(&id) {
            let (t, _) = self.expr(id, b);
            return (false, t);
        }
        self.signed_term_inline(id, b)
    }

    /// [`Self::signed_term`] of the node itself, even when it is a temporary (used to define
    /// the temporary).
    fn signed_term_inline(&mut self, id: ExprId, b: &Body<'_>) -> (bool, Expr) {
        let node = self.ctx.node(id).clone();
        match &node {
            Node::Num(r) => {
                let lit = self.num_lit(&r.abs());
                (r.is_negative(), lit)
            }
            Node::Mul(factors) => {
                let factors = self.group_constant_factors(factors, b);
                let mut neg = false;
                let mut coef: Option<Expr> = None;
                let mut num: Vec<Expr> = Vec::new();
                let mut den: Vec<Expr> = Vec::new();
                for &f in &factors {
                    let fnode = self.ctx.node(f).clone();
                    let named = b.plan.temp_of.contains_key(&f)
                        || b.plan.hoisted.contains_key(&f)
                        || (b.mode == Mode::Method && self.grouped.contains_key(&f));
                    match &fnode {
                        Node::Num(r) if !named => {
                            neg ^= r.is_negative();
                            let m = r.abs();
                            if m != num_rational::BigRational::from_integer(1.into()) {
                                coef = Some(self.num_lit(&m));
                            }
                        }
                        Node::Pow(base, n) if *n < 0 && !named => {
                            let (bt, bp) = self.expr(*base, b);
                            if *n == -1 {
                                den.push(Self::wrap(bt, bp, Prec::Atom));
                            } else {
                                let bt = self.postfix_receiver(bt, bp, *base);
                                let k = Literal::i32_unsuffixed((-*n).min(i32::MAX as i64) as i32);
                                den.push(ast::method(bt, "powi", vec![ast::lit(k)]));
                            }
                        }
                        _ => {
                            let (t, p) = self.expr(f, b);
                            num.push(Self::wrap(t, p, Prec::Unary));
                        }
                    }
                }
                let mut out: Option<Expr> = coef;
                for t in num {
                    out = Some(match out {
                        None => t,
                        Some(o) => ast::join(o, ast::Op::Mul, t),
                    });
                }
                let mut out = out.unwrap_or_else(|| ast::f64_lit(1.0));
                let mut den = den.into_iter();
                if let Some(first) = den.next() {
                    let rest: Vec<Expr> = den.collect();
                    let d = if rest.is_empty() {
                        first
                    } else {
                        ast::paren(
                            rest.into_iter()
                                .fold(first, |acc, d| ast::join(acc, ast::Op::Mul, d)),
                        )
                    };
                    out = ast::join(out, ast::Op::Div, d);
                }
                (neg, out)
            }
            _ => {
                let (t, p) = self.expr(id, b);
                (false, Self::wrap(t, p, Prec::Mul))
            }
        }
    }

    /// In varying code, the constant factors of a product (numbers, parameters, integrals,
    /// hoisted subexpressions) are multiplied once, in `Model::new`: `[c, ρ₁, β̇², ∫φ₁²]`
    /// becomes `[self.c[k], β̇²]`.
    fn group_constant_factors(&mut self, factors: &[ExprId], b: &Body<'_>) -> Vec<ExprId> {
        self.group_constants(factors, b, true)
    }

    /// The same for the constant terms of a sum.
    fn group_constant_terms(&mut self, terms: &[ExprId], b: &Body<'_>) -> Vec<ExprId> {
        self.group_constants(terms, b, false)
    }

    fn group_constants(&mut self, xs: &[ExprId], b: &Body<'_>, product: bool) -> Vec<ExprId> {
        if b.mode != Mode::Method {
            return xs.to_vec();
        }
        let (consts, rest): (Vec<ExprId>, Vec<ExprId>) = xs
            .iter()
            .partition(|&&x| self.an.deps(&self.ctx, x).is_constant());
        // A lone number stays a literal; group only what saves work at run time.
        let worth = consts.len() >= 2 && !rest.is_empty();
        if !worth {
            return xs.to_vec();
        }
        let mut magnitude = consts.clone();
        let mut sign_flip = false;
        if product {
            // Keep the sign outside so `-` renders as subtraction.
            let negative =
                magnitude
                    .iter()
                    .enumerate()
                    .find_map(|(i, &x)| match self.ctx.node(x) {
                        Node::Num(r) if r.is_negative() => Some((i, -r.clone())),
                        _ => None,
                    });
            if let Some((pos, r)) = negative {
                magnitude[pos] = self.ctx.num(r);
                sign_flip = true;
            }
        }
        let grouped = if product {
            self.ctx.mul(magnitude)
        } else {
            self.ctx.add(magnitude)
        };
        let slot = self.pool.slot(grouped);
        self.grouped.insert(grouped, slot);
        let mut out = Vec::with_capacity(rest.len() + 2);
        if sign_flip {
            out.push(self.ctx.int(-1));
        }
        out.push(grouped);
        out.extend(rest);
        out
    }

    /// `let tK = …;` for every temporary of a plan, in order.
    fn temps(&mut self, b: &Body<'_>) -> Vec<Stmt> {
        let mut out = Vec::with_capacity(b.plan.temps.len());
        for (k, &id) in b.plan.temps.iter().enumerate() {
            let (t, _) = self.node(id, b);
            out.push(ast::let_stmt(&format!("t{k}"), t));
        }
        out
    }

    /// Hands a constant's value over to [`splice`], like [`Self::body`].
    fn expr_slot(&mut self, e: Expr) -> TokenStream {
        let k = Literal::usize_unsuffixed(self.exprs.len());
        self.exprs.push(e);
        quote!(__flexdyn_expr!(#k))
    }

    /// Hands a function body over to [`splice`]: the scaffolding parsed from tokens holds
    /// only a placeholder statement for it.
    fn body(&mut self, stmts: Vec<Stmt>) -> TokenStream {
        let k = Literal::usize_unsuffixed(self.bodies.len());
        self.bodies.push(stmts);
        quote!(__flexdyn_body!(#k);)
    }

    fn plan(&mut self, roots: &[ExprId], mode: Mode) -> Plan {
        let roots: Vec<ExprId> = roots
            .iter()
            .copied()
            .filter(|&r| !self.is_zero(r))
            .collect();
        cse::plan(
            &self.ctx,
            &mut self.an,
            &roots,
            &mut self.pool,
            mode == Mode::Method,
        )
    }

    // ----- the module --------------------------------------------------------------------

    /// The token streams of one part (see [`Part`]), each parsed as a file of its own.
    fn module(
        &mut self,
        part: Part,
        summary: Option<std::sync::mpsc::Receiver<String>>,
    ) -> Result<Vec<TokenStream>, EmitError> {
        let d = self.d;
        let analysis = self.analyse();
        let mass_const = analysis.mass_constant;
        let lin_reason = analysis.linear_reason.clone();
        let linear = lin_reason.is_none();

        if part == Part::Frame {
            return self.frame(mass_const, lin_reason);
        }
        // Bodies of the methods (they fill the constant pool as they go).
        let (pp, pa) = (self.p_param(), self.p_arg());
        let mass_fn = self.mass_fn(mass_const);
        let kt_fn = self.matrix_fn(
            quote!(parametric_stiffness),
            "The parametric stiffness `K(t)`: stiffness whose coefficients depend on the prescribed motion or on time.",
            |e: &Equation| e.kt.clone(),
            quote!(t: f64 #pp),
            quote!(N),
            true,
        );
        let n_fn = self.matrix_fn(
            quote!(coupling),
            "The coupling `N` to the prescribed accelerations: `N a_p` enters the equations.",
            |e: &Equation| e.coupling.clone(),
            quote!(t: f64, q: &SVector<f64, N> #pp),
            quote!(P),
            false,
        );
        let c_fn = self.vector_fn(
            quote!(coriolis),
            "The Coriolis and centrifugal terms `C`: products of velocities.",
            |e: &Equation| e.coriolis,
        );
        let f_fn = self.vector_fn(
            quote!(forces),
            "The forces `F`: everything else — external and generalized forces, gravity, nonlinear terms — on the right-hand side.",
            |e: &Equation| e.forcing,
        );
        let rhs_fn = self.rhs_fn();
        let tangent_fn = self.tangent_fn();
        let prescribed_tangent_fn = self.prescribed_tangent_fn();
        let energy_fn = self.energy_fn();
        let excitation_fn = if linear {
            self.excitation_fn()
        } else {
            TokenStream::new()
        };

        let constraint_items = self.constraint_items();

        // The constructor computes the pool, the constant stiffness and a constant mass.
        let ctor = self.ctor(mass_const)?;
        let nc = Literal::usize_unsuffixed(self.pool.exprs.len());
        let c_field = if self.pool.exprs.is_empty() {
            TokenStream::new()
        } else {
            quote! {
                /// Subexpressions that depend on neither time nor state, computed once.
                c: [f64; #nc],
            }
        };

        let names = self.block_field_names();
        let kt_fields = self.const_blocks.iter().zip(names).map(|((prefix, block), name)| {
            let (rows, cols) = (lit_usize(block.rows), lit_usize(block.cols));
            let what = if *prefix == "energy" {
                "A constant block of a quadratic form of the energy: `xᵀ B y` times a varying factor."
            } else {
                "A constant block of `K(t)`, which is this block times a varying factor wherever it appears."
            };
            quote! {
                #[doc = #what]
                #name: SMatrix<f64, #rows, #cols>,
            }
        });
        let kt_fields = quote!(#(#kt_fields)*);
        let blocks = if mass_const {
            self.mass_blocks()
        } else {
            Vec::new()
        };
        let accel_doc = doc(&accel_doc(&blocks));
        let accel_body = if blocks.len() > 1 {
            let rows = blocks.iter().flat_map(|block| {
                let contiguous = block.windows(2).all(|w| w[1] == w[0] + 1);
                if contiguous && block.len() >= blocks::MIN_BLOCK {
                    // A large block: one fixed-size product with the view of `M⁻¹`.
                    let (n, o) = (lit_usize(block.len()), lit_usize(block[0]));
                    let stmt = quote! {
                        a.fixed_rows_mut::<#n>(#o).gemv(1.0, &self.mass_inverse.fixed_view::<#n, #n>(#o, #o), &f.fixed_rows::<#n>(#o), 0.0);
                    };
                    return vec![stmt];
                }
                block.iter().map(move |&i| {
                    let terms = block.iter().map(move |&j| {
                        let (il, jl) = (Literal::usize_unsuffixed(i), Literal::usize_unsuffixed(j));
                        quote!(self.mass_inverse[(#il, #jl)] * f[#jl])
                    });
                    let il = Literal::usize_unsuffixed(i);
                    quote!(a[#il] = #(#terms)+*;)
                })
                .collect()
            });
            quote! {
                let f = self.rhs(t, q, qd #pa);
                let mut a = SVector::<f64, N>::zeros();
                #(#rows)*
                check_finite(t, &a)?;
                Ok(a)
            }
        } else if mass_const {
            quote! {
                let f = self.rhs(t, q, qd #pa);
                let a = self.mass_inverse * f;
                check_finite(t, &a)?;
                Ok(a)
            }
        } else {
            quote! {
                let m = self.mass_matrix(t, q #pa);
                let f = self.rhs(t, q, qd #pa);
                let chol = m.cholesky().ok_or(DynamicsError::SingularMass { t })?;
                let a = chol.solve(&f);
                check_finite(t, &a)?;
                Ok(a)
            }
        };
        let mass_fields = if mass_const {
            quote! {
                mass: SMatrix<f64, N, N>,
                /// `M⁻¹`, from the Cholesky factor, computed once: a matrix–vector product per
                /// evaluation is cheaper than two triangular solves.
                mass_inverse: SMatrix<f64, N, N>,
            }
        } else {
            TokenStream::new()
        };

        let (input_field, _) = self.input_field();
        let summary = summary.and_then(|rx| rx.recv().ok());
        let summary = doc(&summary.unwrap_or_else(|| self.summary_doc()));

        if let Some(detail) = self.err.take() {
            return Err(EmitError {
                model: d.name.clone(),
                detail,
            });
        }

        Ok(vec![quote! {
            #summary
            #[derive(Clone, Debug)]
            pub struct Model {
                /// The parameter values this model was built with.
                pub params: Params,
                /// The modal integrals this model was built with.
                pub integrals: Integrals,
                #c_field
                /// The constant stiffness `K0`.
                stiffness: SMatrix<f64, N, N>,
                #mass_fields
                #input_field
                #kt_fields
            }

            impl Model {
                #ctor
                #mass_fn
                /// The constant stiffness `K0` (computed once, in `Model::new`).
                pub fn stiffness(&self) -> SMatrix<f64, N, N> {
                    self.stiffness
                }
                #kt_fn
                #n_fn
                #c_fn
                #f_fn
                #rhs_fn
                #excitation_fn
                #accel_doc
                pub fn accelerations(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N> #pp) -> Result<SVector<f64, N>, DynamicsError> {
                    #accel_body
                }
                #tangent_fn
                #prescribed_tangent_fn
                #energy_fn
            }
            #constraint_items
        }])
    }

    /// The frame: everything of the module but `Model` (see [`Part::Frame`]).
    fn frame(
        &mut self,
        mass_const: bool,
        lin_reason: Option<String>,
    ) -> Result<Vec<TokenStream>, EmitError> {
        let d = self.d;
        let (pa, pt) = (self.p_arg(), self.p_trait());
        let n_lit = Literal::usize_unsuffixed(d.coords.len());
        let p_lit = Literal::usize_unsuffixed(d.prescribed.len());
        let name = &d.name;
        let coord_names: Vec<&str> = d.coords.iter().map(|c| c.name.as_str()).collect();
        let presc_names: Vec<&str> = d.prescribed.iter().map(|c| c.name.as_str()).collect();
        let linear = lin_reason.is_none();
        let params = self.params_struct();
        let integrals = self.integrals_struct();
        let table_use = if d.integrals.is_empty() {
            TokenStream::new()
        } else {
            quote!(
                use flexdyn_runtime::quadrature::{Factor, ModalEntry};
            )
        };

        let lin_impl = if linear {
            quote! {
                impl LinearParametric<N, P> for Model {
                    fn mass_matrix(&self) -> SMatrix<f64, N, N> {
                        self.mass
                    }
                    fn stiffness(&self) -> SMatrix<f64, N, N> {
                        self.stiffness
                    }
                    fn parametric_stiffness(&self, t: f64, #pt) -> SMatrix<f64, N, N> {
                        Model::parametric_stiffness(self, t #pa)
                    }
                    fn excitation(&self, t: f64, #pt) -> SVector<f64, N> {
                        Model::excitation(self, t #pa)
                    }
                }
            }
        } else {
            TokenStream::new()
        };
        let lin_method = if linear {
            quote! {
                fn linear_parametric(&self) -> Result<&dyn LinearParametric<N, P>, NotLinearParametric> {
                    Ok(self)
                }
            }
        } else {
            let reason = lin_reason.clone().unwrap_or_default();
            quote! {
                fn linear_parametric(&self) -> Result<&dyn LinearParametric<N, P>, NotLinearParametric> {
                    Err(NotLinearParametric { reason: #reason.to_string() })
                }
            }
        };
        let lin_reason_doc = match &lin_reason {
            None => {
                "The equations read `M q̈ + K0 q + K(t) q = f(t)`; the perturbation solver applies."
                    .to_string()
            }
            Some(r) => format!("Not of the form `M q̈ + K0 q + K(t) q = f(t)`: {r}."),
        };
        let description = d.description.clone().unwrap_or_default();
        let name_doc = doc(&format!(
            "The model's name, `{name}`{}.",
            if description.is_empty() {
                String::new()
            } else {
                format!(": {description}")
            }
        ));
        let lin_reason_doc = doc(&lin_reason_doc);
        let [use_value, use_rate, use_accel] = self.prescribed_use(mass_const);
        let use_doc = doc(&use_doc(&presc_names, [&use_value, &use_rate, &use_accel]));
        let tangent_methods = tangent::dynamics_methods(&pt, &pa);
        if let Some(detail) = self.err.take() {
            return Err(EmitError {
                model: d.name.clone(),
                detail,
            });
        }
        let head = quote! {
            use flexdyn_runtime::nalgebra::{SMatrix, SVector};
            use flexdyn_runtime::{
                Dynamics, DynamicsError, LinearParametric, ModeShapes, NotLinearParametric,
                ParamError, Prescribed,
            };
            #table_use

            #name_doc
            pub const NAME: &str = #name;
            /// Number of generalized coordinates.
            pub const N: usize = #n_lit;
            /// Number of prescribed coordinates.
            pub const P: usize = #p_lit;
            /// Names of the generalized coordinates, in the order of `q`.
            pub const COORDINATES: [&str; N] = [#(#coord_names),*];
            /// Names of the prescribed coordinates, in the order of `Prescribed`.
            pub const PRESCRIBED: [&str; P] = [#(#presc_names),*];
            /// Whether the mass matrix is constant (factored once, in `Model::new`).
            pub const MASS_IS_CONSTANT: bool = #mass_const;
            #lin_reason_doc
            pub const LINEAR_PARAMETRIC: bool = #linear;

            #params
            #integrals

        };
        let tail = quote! {
            fn check_finite(t: f64, a: &SVector<f64, N>) -> Result<(), DynamicsError> {
                match a.iter().position(|v| !v.is_finite()) {
                    None => Ok(()),
                    Some(k) => Err(DynamicsError::NonFinite { t, what: format!("the acceleration of {}", COORDINATES[k]) }),
                }
            }

            impl Dynamics<N, P> for Model {
                const COORDINATES: [&'static str; N] = COORDINATES;
                const PRESCRIBED: [&'static str; P] = PRESCRIBED;
                #use_doc
                const PRESCRIBED_USE: flexdyn_runtime::PrescribedUse<P> = flexdyn_runtime::PrescribedUse {
                    value: [#(#use_value),*],
                    rate: [#(#use_rate),*],
                    accel: [#(#use_accel),*],
                };
                fn mass(&self, t: f64, q: &SVector<f64, N>, #pt) -> SMatrix<f64, N, N> {
                    self.mass_matrix(t, q #pa)
                }
                fn rhs(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, #pt) -> SVector<f64, N> {
                    Model::rhs(self, t, q, qd #pa)
                }
                fn accelerations(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, #pt) -> Result<SVector<f64, N>, DynamicsError> {
                    Model::accelerations(self, t, q, qd #pa)
                }
                fn energy(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>, #pt) -> (f64, f64) {
                    Model::energy(self, t, q, qd #pa)
                }
                #tangent_methods
                #lin_method
            }

            #lin_impl
        };
        Ok(vec![head, tail])
    }

    // ----- analysis ----------------------------------------------------------------------

    fn analyse(&mut self) -> ModelAnalysis {
        let d = self.d;
        let mut mass_constant = true;
        for e in &d.equations {
            for &m in &e.mass {
                if !self.an.deps(&self.ctx, m).is_constant() {
                    mass_constant = false;
                }
            }
        }
        // The signatures of the generated functions fix what each piece may depend on; the
        // classifier guarantees it, and a violation would be Rust that does not compile.
        for e in &d.equations {
            let coord = d.coords[e.coord].name.clone();
            for &m in &e.mass {
                let dep = self.an.deps(&self.ctx, m);
                if dep.qd || dep.qdd {
                    self.fail(format!("the mass row of `{coord}` depends on velocities"));
                }
            }
            for &k in &e.kt {
                if !self.an.deps(&self.ctx, k).is_state_free() {
                    self.fail(format!(
                        "the parametric stiffness row of `{coord}` depends on the state"
                    ));
                }
            }
            for &c in &e.coupling {
                let dep = self.an.deps(&self.ctx, c);
                if dep.qd || dep.qdd {
                    self.fail(format!(
                        "the coupling row of `{coord}` depends on velocities"
                    ));
                }
            }
        }
        let mut reason: Option<String> = None;
        if !mass_constant {
            reason = Some("the mass matrix depends on the state or on time".into());
        }
        for e in &d.equations {
            let coord = &d.coords[e.coord].name;
            if reason.is_some() {
                break;
            }
            if e.coupling
                .iter()
                .any(|&c| !self.an.deps(&self.ctx, c).is_state_free())
            {
                reason = Some(format!(
                    "in the equation of `{coord}`, the coupling to prescribed accelerations depends on the state"
                ));
            } else if !self.an.deps(&self.ctx, e.coriolis).is_state_free() {
                reason = Some(format!(
                    "in the equation of `{coord}`, the Coriolis terms depend on the velocities or coordinates"
                ));
            } else if !self.an.deps(&self.ctx, e.forcing).is_state_free() {
                reason = Some(format!(
                    "in the equation of `{coord}`, the forces depend on the state (nonlinear or velocity-dependent terms)"
                ));
            } else if e
                .kt
                .iter()
                .any(|&k| !self.an.deps(&self.ctx, k).is_state_free())
            {
                reason = Some(format!(
                    "in the equation of `{coord}`, the parametric stiffness depends on the state"
                ));
            }
        }
        ModelAnalysis {
            mass_constant,
            linear_reason: reason,
        }
    }

    fn summary_doc(&self) -> String {
        let d = self.d;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "The dynamics of `{}`: `M q̈ + K0 q + K(t) q + N a_p + C = F`, with {} coordinates, {} prescribed coordinates and {} modal integrals.",
            d.name,
            d.coords.len(),
            d.prescribed.len(),
            d.integrals.len()
        );
        if let Some(desc) = &d.description {
            let _ = writeln!(s, "\n{desc}");
        }
        // The equations themselves, so the generated code says where every term came from
        // (`flexdyn derive` prints them with their classified pieces).
        // Printing stops at the first equation past the limit: the list is not shown then,
        // and the rest would be printed only to be dropped.
        let mut eqs = String::new();
        for e in &d.equations {
            if eqs.len() > EQUATIONS_DOC_LIMIT {
                break;
            }
            let _ = writeln!(
                eqs,
                "- `{}`: `0 = {}`",
                d.coords[e.coord].name,
                self.ctx.text(e.residual)
            );
        }
        if eqs.len() <= EQUATIONS_DOC_LIMIT {
            let _ = write!(s, "\n# Equations (d/dt ∂L/∂q̇ − ∂L/∂q − Q = 0)\n\n{eqs}");
        } else {
            let _ = writeln!(
                s,
                "\nThe equations are too long to list here; `flexdyn derive` prints them."
            );
        }
        s
    }

    // ----- Params and Integrals ----------------------------------------------------------

    fn params_struct(&mut self) -> TokenStream {
        let d = self.d;
        let fields: Vec<_> = d
            .params
            .iter()
            .map(|p| format_ident!("{}", p.name))
            .collect();
        let names: Vec<&str> = d.params.iter().map(|p| p.name.as_str()).collect();
        let docs: Vec<TokenStream> = d
            .params
            .iter()
            .map(|p| {
                let unit = p.unit.as_deref().unwrap_or("unit not declared");
                doc(&match &p.doc {
                    Some(text) => format!("{text} [{unit}]"),
                    None => format!("`{}` [{unit}]", p.name),
                })
            })
            .collect();
        let np = Literal::usize_unsuffixed(fields.len());
        let idx: Vec<Literal> = (0..fields.len()).map(Literal::usize_unsuffixed).collect();
        let unknown = quote! {
            Err(ParamError::Unknown {
                name: name.to_string(),
                valid: Self::NAMES.iter().map(|n| n.to_string()).collect(),
            })
        };
        let (get_body, set_body) = if fields.is_empty() {
            (
                quote! { let _ = name; None },
                quote! { let _ = value; #unknown },
            )
        } else {
            (
                quote! {
                    match name {
                        #(#names => Some(self.#fields),)*
                        _ => None,
                    }
                },
                quote! {
                    match name {
                        #(#names => self.#fields = value,)*
                        _ => return #unknown,
                    }
                    Ok(())
                },
            )
        };
        quote! {
            /// The model's parameters, in SI units as declared in the model.
            #[allow(non_snake_case)]
            #[derive(Clone, Copy, Debug, PartialEq)]
            pub struct Params {
                #(#docs pub #fields: f64,)*
            }

            #[allow(non_snake_case)]
            impl Params {
                /// Parameter names, in declaration order.
                pub const NAMES: [&'static str; #np] = [#(#names),*];

                /// Builds the parameters from a lookup by name; every name the lookup does not
                /// know is reported at once.
                #[allow(unused_variables)]
                pub fn from_lookup(lookup: impl FnMut(&str) -> Option<f64>) -> Result<Self, ParamError> {
                    let values = flexdyn_runtime::dynamics::lookup_all(&Self::NAMES, lookup)?;
                    Ok(Self { #(#fields: values[#idx],)* })
                }

                /// The value of a parameter by name.
                pub fn get(&self, name: &str) -> Option<f64> {
                    #get_body
                }

                /// Sets a parameter by name.
                pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
                    #set_body
                }
            }
        }
    }

    fn integrals_struct(&mut self) -> TokenStream {
        let d = self.d;
        let fields: Vec<_> = d
            .integrals
            .iter()
            .map(|m| format_ident!("{}", m.name))
            .collect();
        let names: Vec<&str> = d.integrals.iter().map(|m| m.name.as_str()).collect();
        let docs: Vec<String> = d.integrals.iter().map(|m| doc_line(&m.text)).collect();
        let ni = Literal::usize_unsuffixed(fields.len());
        // The distinct integration intervals, in first-use order.
        let mut intervals: Vec<(ExprId, ExprId)> = Vec::new();
        let mut interval_of = Vec::with_capacity(d.integrals.len());
        for m in &d.integrals {
            let k = match intervals.iter().position(|&iv| iv == (m.lo, m.hi)) {
                Some(k) => k,
                None => {
                    intervals.push((m.lo, m.hi));
                    intervals.len() - 1
                }
            };
            interval_of.push(k);
        }
        let plan_roots: Vec<ExprId> = intervals.iter().flat_map(|&(lo, hi)| [lo, hi]).collect();
        let plan = self.plan(&plan_roots, Mode::Ctor);
        let body = Body {
            plan: &plan,
            mode: Mode::Ctor,
        };
        let temps = self.temps(&body);
        let mut bounds = Vec::new();
        for &(lo, hi) in &intervals {
            let (lo, _) = self.expr(lo, &body);
            let (hi, _) = self.expr(hi, &body);
            bounds.push(quote!((#lo, #hi)));
        }
        let mut entries = Vec::with_capacity(d.integrals.len());
        for (m, &iv) in d.integrals.iter().zip(&interval_of) {
            let mut factors = Vec::with_capacity(m.factors.len());
            for f in &m.factors {
                if f.mode < 0 {
                    self.fail(format!("the negative mode number {} in {}", f.mode, m.name));
                }
                let der = Literal::u8_unsuffixed(f.deriv.min(255) as u8);
                factors.push(ast::call(
                    &["Factor", "new"],
                    vec![
                        ast::usize_lit(f.family as usize),
                        ast::usize_lit(f.mode.max(0) as usize),
                        ast::lit(der),
                    ],
                ));
            }
            let args = vec![
                ast::reference(ast::array(factors)),
                ast::lit(Literal::u32_unsuffixed(m.x_power)),
                ast::usize_lit(iv),
            ];
            entries.push(ast::call(&["ModalEntry", "new"], args));
        }
        // A model without integrals has an empty table: `Integrals::default()` builds it.
        let default = if d.integrals.is_empty() {
            quote!(, Default)
        } else {
            TokenStream::new()
        };
        let uses_params = !plan_roots.is_empty();
        let params_arg = if uses_params {
            quote!(params)
        } else {
            quote!(_params)
        };
        let doc_struct = if self.integrals_array() {
            doc(&wrap(&format!(
                "The modal integrals of the model: one number per distinct product of basis \
                 functions (with derivative orders) and a power of the variable, evaluated by \
                 quadrature once per parameter set. With {} of them they are one array, in the \
                 order of `NAMES` (`TABLE` says what each one integrates).",
                fields.len()
            )))
        } else {
            quote! {
                /// The modal integrals of the model: one number per distinct product of basis
                /// functions (with derivative orders) and a power of the variable, evaluated by
                /// quadrature once per parameter set.
            }
        };
        let (fields_tokens, names_expr, table, compute_body, lookup_body, get_body) = if fields
            .is_empty()
        {
            (
                quote!({}),
                quote!([]),
                TokenStream::new(),
                quote!(Ok(Self {})),
                quote! {
                    let values = flexdyn_runtime::dynamics::lookup_all(&Self::NAMES, lookup)?;
                    Ok(Self {})
                },
                quote! {
                    let _ = name;
                    None
                },
            )
        } else if self.integrals_array() {
            let names_expr =
                self.expr_slot(ast::array(names.iter().map(|n| ast::str_lit(n)).collect()));
            let table_expr = self.expr_slot(ast::array(entries));
            let mut compute = temps;
            compute.push(parse_quote!(let mut values = [0.0; #ni];));
            compute.push(parse_quote!(
                    flexdyn_runtime::quadrature::modal_table(shapes, &Self::TABLE, &[#(#bounds),*], &mut values)?;
                ));
            compute.push(Stmt::Expr(parse_quote!(Ok(Self { values })), None));
            (
                quote!({
                    /// The values, in the order of `NAMES` and `TABLE`.
                    pub values: [f64; #ni],
                }),
                names_expr,
                quote! {
                    /// The table, in the order of `NAMES`: each integral's shape factors
                    /// (family, mode, x-derivative), power of x and interval (the bounds
                    /// `compute` passes).
                    pub const TABLE: [ModalEntry<'static>; #ni] = #table_expr;
                },
                self.body(compute),
                quote! {
                    Ok(Self { values: flexdyn_runtime::dynamics::lookup_all(&Self::NAMES, lookup)? })
                },
                quote! {
                    Self::NAMES.iter().position(|n| *n == name).map(|k| self.values[k])
                },
            )
        } else {
            // Everything of one line per integral is built as `syn` trees (at r = 32
            // there are 3 200 integrals); the rest is parsed.
            let struct_fields = ast::f64_fields(
                d.integrals
                    .iter()
                    .zip(&docs)
                    .map(|(m, doc)| (m.name.clone(), doc.clone())),
            );
            self.struct_fields.push(("Integrals".into(), struct_fields));
            let names_expr =
                self.expr_slot(ast::array(names.iter().map(|n| ast::str_lit(n)).collect()));
            let table_expr = self.expr_slot(ast::array(entries));
            let from = |var: &str| {
                let values: Vec<(proc_macro2::Ident, Expr)> = fields
                    .iter()
                    .enumerate()
                    .map(|(k, f)| (f.clone(), ast::index(ast::var(var), ast::usize_lit(k))))
                    .collect();
                Stmt::Expr(ast::call(&["Ok"], vec![ast::self_struct(values)]), None)
            };
            let mut compute = temps;
            compute.push(parse_quote!(let mut v = [0.0; #ni];));
            compute.push(parse_quote!(
                    flexdyn_runtime::quadrature::modal_table(shapes, &Self::TABLE, &[#(#bounds),*], &mut v)?;
                ));
            compute.push(from("v"));
            let lookup = vec![
                parse_quote!(let values = flexdyn_runtime::dynamics::lookup_all(&Self::NAMES, lookup)?;),
                from("values"),
            ];
            let get = vec![Stmt::Expr(ast::get_by_name(&names), None)];
            (
                quote!({}),
                names_expr,
                quote! {
                    /// The table, in the order of `NAMES`: each integral's shape factors
                    /// (family, mode, x-derivative), power of x and interval (the bounds
                    /// `compute` passes).
                    pub const TABLE: [ModalEntry<'static>; #ni] = #table_expr;
                },
                self.body(compute),
                self.body(lookup),
                self.body(get),
            )
        };
        quote! {
            #doc_struct
            #[derive(Clone, Copy, Debug, PartialEq #default)]
            pub struct Integrals #fields_tokens

            impl Integrals {
                /// Integral names, in table order.
                pub const NAMES: [&'static str; #ni] = #names_expr;

                #table

                /// Evaluates every integral with the given mode shapes (family numbers are the
                /// model's basis declaration order), the whole table in one pass of quadrature.
                #[allow(non_snake_case, unused_variables)]
                pub fn compute<S: ModeShapes + ?Sized>(#params_arg: &Params, shapes: &S) -> Result<Self, flexdyn_runtime::quadrature::QuadratureError> {
                    #compute_body
                }

                /// Builds the table from a lookup by name (for values computed elsewhere).
                #[allow(unused_variables)]
                pub fn from_lookup(lookup: impl FnMut(&str) -> Option<f64>) -> Result<Self, ParamError> {
                    #lookup_body
                }

                /// The value of an integral by name.
                pub fn get(&self, name: &str) -> Option<f64> {
                    #get_body
                }
            }
        }
    }

    // ----- methods -----------------------------------------------------------------------

    /// Assigns the non-zero entries of a matrix from a body; symmetric pairs with the same
    /// expression are computed once and mirrored.
    fn matrix_assign(
        &mut self,
        var: &str,
        entries: &[(usize, usize, ExprId)],
        b: &Body<'_>,
    ) -> Vec<Stmt> {
        let mut out = Vec::new();
        let mut done: std::collections::BTreeMap<(usize, usize), ExprId> = Default::default();
        for &(i, j, id) in entries {
            if self.is_zero(id) {
                continue;
            }
            let place = ast::index2(ast::var(var), i, j);
            if i > j && done.get(&(j, i)) == Some(&id) {
                out.push(ast::assign_stmt(place, ast::index2(ast::var(var), j, i)));
                continue;
            }
            let (t, _) = self.expr(id, b);
            out.push(ast::assign_stmt(place, t));
            done.insert((i, j), id);
        }
        out
    }

    fn mass_fn(&mut self, constant: bool) -> TokenStream {
        let pp = self.p_param();
        if constant {
            let pp = if self.d.prescribed.is_empty() {
                TokenStream::new()
            } else {
                quote!(, _p: &Prescribed<P>)
            };
            return quote! {
                /// The mass matrix `M` (constant for this model: computed and factored once,
                /// in `Model::new`).
                pub fn mass_matrix(&self, _t: f64, _q: &SVector<f64, N> #pp) -> SMatrix<f64, N, N> {
                    self.mass
                }
            };
        }
        let entries = self.mass_entries();
        let roots: Vec<ExprId> = entries.iter().map(|e| e.2).collect();
        let plan = self.plan(&roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let temps = self.temps(&b);
        let assign = self.matrix_assign("m", &entries, &b);
        let body = fill(temps, "m", quote!(SMatrix::<f64, N, N>), assign);
        let body = self.body(body);
        quote! {
            /// The mass matrix `M(t, q)`, symmetric.
            #[allow(unused_variables)]
            pub fn mass_matrix(&self, t: f64, q: &SVector<f64, N> #pp) -> SMatrix<f64, N, N> {
                #body
            }
        }
    }

    /// The connected components of the structural non-zero pattern of `M`, each sorted, in
    /// order of their first coordinate: `M` (and so `M⁻¹`) is block-diagonal on them.
    fn mass_blocks(&self) -> Vec<Vec<usize>> {
        let n = self.d.equations.len();
        let mut root: Vec<usize> = (0..n).collect();
        fn find(root: &mut [usize], mut i: usize) -> usize {
            while root[i] != i {
                root[i] = root[root[i]];
                i = root[i];
            }
            i
        }
        for (i, e) in self.d.equations.iter().enumerate() {
            for (j, &m) in e.mass.iter().enumerate() {
                if !self.is_zero(m) {
                    let (a, b) = (find(&mut root, i), find(&mut root, j));
                    root[a.max(b)] = a.min(b);
                }
            }
        }
        let mut blocks: Vec<Vec<usize>> = Vec::new();
        let mut block_of = vec![usize::MAX; n];
        for i in 0..n {
            let r = find(&mut root, i);
            if block_of[r] == usize::MAX {
                block_of[r] = blocks.len();
                blocks.push(Vec::new());
            }
            blocks[block_of[r]].push(i);
        }
        blocks
    }

    /// Which prescribed values, rates and accelerations `rhs`, `accelerations` and `mass`
    /// read: the atoms of every expression they print, plus the accelerations the coupling
    /// multiplies.
    fn prescribed_use(&self, mass_const: bool) -> [Vec<bool>; 3] {
        let np = self.d.prescribed.len();
        let mut used = [vec![false; np], vec![false; np], vec![false; np]];
        let mut stack = Vec::new();
        for e in &self.d.equations {
            stack.push(e.forcing);
            stack.push(e.coriolis);
            stack.extend(e.kt.iter().copied());
            for (m, &c) in e.coupling.iter().enumerate() {
                if !self.is_zero(c) {
                    used[2][m] = true;
                    stack.push(c);
                }
            }
            if !mass_const {
                stack.extend(e.mass.iter().copied());
            }
        }
        let mut seen = vec![false; self.ctx.len()];
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            if let Some(Atom::Prescribed { index, order }) = self.ctx.as_atom(id)
                && let Some(slot) = used.get_mut(order as usize)
            {
                slot[index as usize] = true;
            }
            self.ctx.children_into(id, &mut stack);
        }
        used
    }

    fn mass_entries(&self) -> Vec<(usize, usize, ExprId)> {
        let mut v = Vec::new();
        for (i, e) in self.d.equations.iter().enumerate() {
            for (j, &m) in e.mass.iter().enumerate() {
                v.push((i, j, m));
            }
        }
        v
    }

    fn matrix_fn(
        &mut self,
        name: TokenStream,
        doc_text: &str,
        row: impl Fn(&Equation) -> Vec<ExprId>,
        args: TokenStream,
        cols: TokenStream,
        blocked: bool,
    ) -> TokenStream {
        let mut entries = Vec::new();
        for (i, e) in self.d.equations.iter().enumerate() {
            for (j, id) in row(e).into_iter().enumerate() {
                entries.push((i, j, id));
            }
        }
        let split = if blocked {
            self.kt_split()
        } else {
            blocks::Split {
                blocks: Vec::new(),
                rest: entries,
            }
        };
        let mut roots: Vec<ExprId> = split.rest.iter().map(|e| e.2).collect();
        roots.extend(split.blocks.iter().map(|(v, _)| *v));
        let plan = self.plan(&roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let temps = self.temps(&b);
        let mut assign = self.matrix_assign("k", &split.rest, &b);
        for (v, block) in &split.blocks {
            let field = self.block_field("parametric", block);
            let (rows, cols) = (lit_usize(block.rows), lit_usize(block.cols));
            let (r0, c0) = (lit_usize(block.row0), lit_usize(block.col0));
            let value = if *v == self.ctx.one() {
                quote!(self.#field)
            } else {
                let (e, p) = self.expr(*v, &b);
                let e = Self::wrap(e, p, Prec::Mul);
                quote!(self.#field * #e)
            };
            assign.push(parse_quote!(
                k.fixed_view_mut::<#rows, #cols>(#r0, #c0).copy_from(&(#value));
            ));
        }
        let body = fill(temps, "k", quote!(SMatrix::<f64, N, #cols>), assign);
        let body = self.body(body);
        let doc = doc(doc_text);
        quote! {
            #doc
            #[allow(unused_variables)]
            pub fn #name(&self, #args) -> SMatrix<f64, N, #cols> {
                #body
            }
        }
    }

    fn vector_fn(
        &mut self,
        name: TokenStream,
        doc_text: &str,
        pick: impl Fn(&Equation) -> ExprId,
    ) -> TokenStream {
        let pp = self.p_param();
        let roots: Vec<ExprId> = self.d.equations.iter().map(&pick).collect();
        let plan = self.plan(&roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let temps = self.temps(&b);
        let mut assign = Vec::new();
        for (i, &id) in roots.iter().enumerate() {
            if self.is_zero(id) {
                continue;
            }
            let (t, _) = self.expr(id, &b);
            assign.push(ast::assign_stmt(
                ast::index(ast::var("v"), ast::usize_lit(i)),
                t,
            ));
        }
        let body = fill(temps, "v", quote!(SVector::<f64, N>), assign);
        let body = self.body(body);
        let doc = doc(doc_text);
        quote! {
            #doc
            #[allow(unused_variables)]
            pub fn #name(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N> #pp) -> SVector<f64, N> {
                #body
            }
        }
    }

    /// Row `i` of `F − K(t) q − N a_p − C` as one sum of (negate, expression, multiplier)
    /// parts, with the constant-stiffness part `K0 q` added from the precomputed matrix.
    /// Entries of `K(t)` in `blocked` are left out: a block product adds them.
    fn rhs_parts(
        &self,
        i: usize,
        e: &Equation,
        include_state: bool,
        blocked: &std::collections::HashSet<(usize, usize)>,
    ) -> Vec<(bool, ExprId, Option<Expr>)> {
        let mut parts = Vec::new();
        if !self.is_zero(e.forcing) {
            parts.push((false, e.forcing, None));
        }
        if include_state {
            for (j, &k) in e.kt.iter().enumerate() {
                if !self.is_zero(k) && !blocked.contains(&(i, j)) {
                    let m = ast::index(ast::var("q"), ast::usize_lit(j));
                    parts.push((true, k, Some(m)));
                }
            }
        }
        for (m, &c) in e.coupling.iter().enumerate() {
            if !self.is_zero(c) {
                let a = ast::index(ast::field(ast::var("p"), "accel"), ast::usize_lit(m));
                parts.push((true, c, Some(a)));
            }
        }
        if !self.is_zero(e.coriolis) {
            parts.push((true, e.coriolis, None));
        }
        parts
    }

    fn rhs_body(&mut self, include_state: bool) -> Vec<Stmt> {
        let d = self.d;
        let (kt_split, k0_split) = if include_state {
            let k0 = self.k0_entries();
            (self.kt_split(), self.constant_split(&k0))
        } else {
            let none = || blocks::Split {
                blocks: Vec::new(),
                rest: Vec::new(),
            };
            (none(), none())
        };
        let blocked: std::collections::HashSet<(usize, usize)> = kt_split
            .blocks
            .iter()
            .flat_map(|(_, b)| {
                (0..b.rows).flat_map(move |i| (0..b.cols).map(move |j| (b.row0 + i, b.col0 + j)))
            })
            .collect();
        let rows: Vec<Vec<(bool, ExprId, Option<Expr>)>> = d
            .equations
            .iter()
            .enumerate()
            .map(|(i, e)| self.rhs_parts(i, e, include_state, &blocked))
            .collect();
        let mut roots: Vec<ExprId> = rows.iter().flatten().map(|p| p.1).collect();
        roots.extend(kt_split.blocks.iter().map(|(v, _)| *v));
        let plan = self.plan(&roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let temps = self.temps(&b);
        let mut assign = Vec::new();
        let k0 = k0_split.rest.clone();
        for (i, parts) in rows.into_iter().enumerate() {
            let mut row: Option<Expr> = None;
            for (neg, id, mult) in parts {
                let (inner_neg, t) = self.signed_term(id, &b);
                let term = match mult {
                    Some(m) => ast::join(t, ast::Op::Mul, m),
                    None => t,
                };
                push_signed(&mut row, neg ^ inner_neg, term);
            }
            if include_state {
                for &(r, j, _) in &k0 {
                    if r != i {
                        continue;
                    }
                    let k = ast::index2(ast::field(ast::var("self"), "stiffness"), i, j);
                    let q = ast::index(ast::var("q"), ast::usize_lit(j));
                    push_signed(&mut row, true, ast::join(k, ast::Op::Mul, q));
                }
            }
            if let Some(row) = row {
                assign.push(ast::assign_stmt(
                    ast::index(ast::var("v"), ast::usize_lit(i)),
                    row,
                ));
            }
        }
        // The blocks: `v[rows] -= factor · block · q[cols]`, one fixed-size product each.
        let one = self.ctx.one();
        let mut products: Vec<(Expr, TokenStream, &blocks::Block)> = Vec::new();
        for (_, block) in &k0_split.blocks {
            let (rows, cols) = (lit_usize(block.rows), lit_usize(block.cols));
            let (r0, c0) = (lit_usize(block.row0), lit_usize(block.col0));
            let matrix = quote!(self.stiffness.fixed_view::<#rows, #cols>(#r0, #c0));
            products.push((ast::f64_lit(1.0), matrix, block));
        }
        for (v, block) in &kt_split.blocks {
            let field = self.block_field("parametric", block);
            let factor = if *v == one {
                ast::f64_lit(1.0)
            } else {
                let (e, p) = self.expr(*v, &b);
                Self::wrap(e, p, Prec::Unary)
            };
            products.push((factor, quote!(self.#field), block));
        }
        for (factor, matrix, block) in products {
            let (rows, cols) = (lit_usize(block.rows), lit_usize(block.cols));
            let (r0, c0) = (lit_usize(block.row0), lit_usize(block.col0));
            let alpha = ast::neg(factor);
            assign.push(parse_quote!(
                v.fixed_rows_mut::<#rows>(#r0).gemv(#alpha, &#matrix, &q.fixed_rows::<#cols>(#c0), 1.0);
            ));
        }
        fill(temps, "v", quote!(SVector::<f64, N>), assign)
    }

    fn rhs_fn(&mut self) -> TokenStream {
        let pp = self.p_param();
        let body = self.rhs_body(true);
        let body = self.body(body);
        quote! {
            /// The right-hand side `F − K0 q − K(t) q − N a_p − C`, so that `M q̈` equals it.
            /// Shared subexpressions are computed once; `K0` is the precomputed matrix, with
            /// only its non-zero entries multiplied.
            #[allow(unused_variables)]
            pub fn rhs(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N> #pp) -> SVector<f64, N> {
                #body
            }
        }
    }

    fn excitation_fn(&mut self) -> TokenStream {
        let pp = self.p_param();
        let body = self.rhs_body(false);
        let body = self.body(body);
        quote! {
            /// The excitation `f(t) = F − N a_p − C` of the form `M q̈ + K0 q + K(t) q = f(t)`
            /// (none of its terms depends on the state for this model).
            #[allow(unused_variables)]
            pub fn excitation(&self, t: f64 #pp) -> SVector<f64, N> {
                #body
            }
        }
    }

    /// The terms of an energy and its quadratic forms with large constant blocks
    /// ([`blocks::quadratic_split`]).
    fn energy_split(&mut self, id: ExprId) -> (Vec<ExprId>, Vec<blocks::Form>) {
        let terms = match self.ctx.node(id) {
            Node::Add(terms) => terms.clone(),
            _ => vec![id],
        };
        let (forms, rest) = blocks::quadratic_split(&mut self.ctx, &mut self.an, &terms);
        (rest, forms)
    }

    /// `T` or `V` as its remaining terms (partial sums of [`TERMS_PER_STATEMENT`]) plus one
    /// `factor · x[rows] · (B y[cols])` per quadratic form.
    fn energy_in_parts(
        &mut self,
        terms: &[ExprId],
        forms: &[blocks::Form],
        b: &Body<'_>,
        name: &str,
        body: &mut Vec<Stmt>,
    ) -> Expr {
        let terms = self.group_constant_terms(terms, b);
        let mut total: Option<Expr> = None;
        for (k, chunk) in terms.chunks(TERMS_PER_STATEMENT).enumerate() {
            let mut part: Option<Expr> = None;
            for &term in chunk {
                let (neg, e) = self.signed_term(term, b);
                push_signed(&mut part, neg, e);
            }
            let part_name = format!("{name}_{k}");
            body.push(ast::let_stmt(&part_name, part.unwrap_or_else(zero)));
            push_signed(&mut total, false, ast::var(&part_name));
        }
        let one = self.ctx.one();
        for (k, form) in forms.iter().enumerate() {
            let field = self.block_field("energy", &form.block);
            let state = |order: u32| if order == 0 { quote!(q) } else { quote!(qd) };
            let (x, y) = (state(form.x), state(form.y));
            let (rows, cols) = (lit_usize(form.block.rows), lit_usize(form.block.cols));
            let (r0, c0) = (lit_usize(form.block.row0), lit_usize(form.block.col0));
            let form_name = format_ident!("{}_form_{}", name, k);
            body.push(parse_quote!(
                let #form_name = #x.fixed_rows::<#rows>(#r0).dot(&(self.#field * #y.fixed_rows::<#cols>(#c0)));
            ));
            let term = if form.factor == one {
                ast::var(&form_name.to_string())
            } else {
                let (e, p) = self.expr(form.factor, b);
                ast::join(
                    Self::wrap(e, p, Prec::Mul),
                    ast::Op::Mul,
                    ast::var(&form_name.to_string()),
                )
            };
            push_signed(&mut total, false, term);
        }
        total.unwrap_or_else(zero)
    }

    fn energy_fn(&mut self) -> TokenStream {
        let pp = self.p_param();
        let d = self.d;
        let (kin_terms, kin_forms) = self.energy_split(d.kinetic);
        let (pot_terms, pot_forms) = self.energy_split(d.potential);
        let blocked = !kin_forms.is_empty() || !pot_forms.is_empty();
        let roots: Vec<ExprId> = if blocked {
            let mut roots = kin_terms.clone();
            roots.extend(&pot_terms);
            roots.extend(kin_forms.iter().chain(&pot_forms).map(|f| f.factor));
            roots
        } else {
            vec![d.kinetic, d.potential]
        };
        let plan = self.plan(&roots, Mode::Method);
        let b = Body {
            plan: &plan,
            mode: Mode::Method,
        };
        let mut body = self.temps(&b);
        let (kt, vt) = if blocked {
            (
                self.energy_in_parts(&kin_terms, &kin_forms, &b, "kinetic", &mut body),
                self.energy_in_parts(&pot_terms, &pot_forms, &b, "potential", &mut body),
            )
        } else {
            (
                self.sum_in_parts(d.kinetic, &b, "kinetic", &mut body),
                self.sum_in_parts(d.potential, &b, "potential", &mut body),
            )
        };
        let pair = Expr::Tuple(syn::ExprTuple {
            attrs: Vec::new(),
            paren_token: Default::default(),
            elems: [kt, vt].into_iter().collect(),
        });
        body.push(Stmt::Expr(pair, None));
        let body = self.body(body);
        quote! {
            /// The kinetic and potential energy `(T, V)` in joules, the model's own
            /// expressions with the modal integrals substituted.
            #[allow(unused_variables)]
            pub fn energy(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N> #pp) -> (f64, f64) {
                #body
            }
        }
    }

    /// `K(t)` split into constant blocks times varying factors and scalar entries
    /// ([`blocks::split`]).
    fn kt_split(&mut self) -> blocks::Split {
        let mut entries = Vec::new();
        for (i, e) in self.d.equations.iter().enumerate() {
            for (j, &k) in e.kt.iter().enumerate() {
                if !self.is_zero(k) {
                    entries.push((i, j, k));
                }
            }
        }
        blocks::split(&mut self.ctx, &mut self.an, &entries)
    }

    /// A constant matrix `entries` (`K0`, a constant `M`) split into blocks and scalar
    /// entries.
    fn constant_split(&mut self, entries: &[(usize, usize, ExprId)]) -> blocks::Split {
        let entries: Vec<_> = entries
            .iter()
            .copied()
            .filter(|e| !self.is_zero(e.2))
            .collect();
        blocks::split(&mut self.ctx, &mut self.an, &entries)
    }

    /// The field of `Model` holding a constant block (`prefix` says of what), shared by
    /// every block of that prefix with the same entries.
    fn block_field(&mut self, prefix: &'static str, block: &blocks::Block) -> proc_macro2::Ident {
        let same: Vec<&blocks::Block> = self
            .const_blocks
            .iter()
            .filter(|(p, _)| *p == prefix)
            .map(|(_, b)| b)
            .collect();
        let k = match same.iter().position(|b| b.same_values(block)) {
            Some(k) => k,
            None => {
                let k = same.len();
                self.const_blocks.push((prefix, block.clone()));
                k
            }
        };
        format_ident!("{}_block_{}", prefix, k)
    }

    /// The names of the constant-block fields, in `const_blocks` order.
    fn block_field_names(&self) -> Vec<proc_macro2::Ident> {
        let mut count: std::collections::BTreeMap<&str, usize> = Default::default();
        self.const_blocks
            .iter()
            .map(|(prefix, _)| {
                let k = count.entry(prefix).or_default();
                *k += 1;
                format_ident!("{}_block_{}", prefix, *k - 1)
            })
            .collect()
    }

    /// Statements of `Model::new` that compute a constant block into the local `name`: its
    /// entries (the upper triangle only when it is symmetric).
    fn block_local(
        &mut self,
        name: &proc_macro2::Ident,
        block: &blocks::Block,
        b: &Body<'_>,
    ) -> Vec<Stmt> {
        let (rows, cols) = (lit_usize(block.rows), lit_usize(block.cols));
        let symmetric = block.symmetric();
        let mut out: Vec<Stmt> = vec![parse_quote!(
            let mut #name = SMatrix::<f64, #rows, #cols>::zeros();
        )];
        for i in 0..block.rows {
            for j in 0..block.cols {
                if symmetric && j < i {
                    continue;
                }
                if let Some(c) = block.coef[i * block.cols + j] {
                    let (t, _) = self.expr(c, b);
                    out.push(ast::assign_stmt(
                        ast::index2(ast::var(&name.to_string()), i, j),
                        t,
                    ));
                }
            }
        }
        if symmetric {
            out.push(parse_quote!(#name.fill_lower_triangle_with_upper_triangle();));
        }
        out
    }

    /// Statements of `Model::new` that fill the constant matrix `var` (already zeroed) from
    /// its split: each distinct block computed once into a local and copied into place, then
    /// the scalar entries.
    fn assign_split(&mut self, var: &str, split: &blocks::Split, b: &Body<'_>) -> Vec<Stmt> {
        let mut out = Vec::new();
        let mut locals: Vec<&blocks::Block> = Vec::new();
        let target = format_ident!("{}", var);
        for (_, block) in &split.blocks {
            let k = match locals.iter().position(|l| l.same_values(block)) {
                Some(k) => k,
                None => {
                    locals.push(block);
                    let name = format_ident!("{}_block_{}", var, locals.len() - 1);
                    out.extend(self.block_local(&name, block, b));
                    locals.len() - 1
                }
            };
            let name = format_ident!("{}_block_{}", var, k);
            let (rows, cols) = (lit_usize(block.rows), lit_usize(block.cols));
            let (r0, c0) = (lit_usize(block.row0), lit_usize(block.col0));
            out.push(parse_quote!(
                #target.fixed_view_mut::<#rows, #cols>(#r0, #c0).copy_from(&#name);
            ));
        }
        out.extend(self.matrix_assign(var, &split.rest, b));
        out
    }

    fn k0_entries(&self) -> Vec<(usize, usize, ExprId)> {
        let mut v = Vec::new();
        for (i, e) in self.d.equations.iter().enumerate() {
            for (j, &k) in e.k0.iter().enumerate() {
                if !self.is_zero(k) {
                    v.push((i, j, k));
                }
            }
        }
        v
    }

    fn ctor(&mut self, mass_const: bool) -> Result<TokenStream, EmitError> {
        let k0 = self.k0_entries();
        let mass = if mass_const {
            self.mass_entries()
        } else {
            Vec::new()
        };
        let k0_split = self.constant_split(&k0);
        let mass_split = self.constant_split(&mass);
        let kt_blocks: Vec<blocks::Block> =
            self.const_blocks.iter().map(|(_, b)| b.clone()).collect();
        let pool: Vec<ExprId> = self.pool.exprs.clone();
        let mut roots = pool.clone();
        for split in [&k0_split, &mass_split] {
            roots.extend(split.rest.iter().map(|e| e.2));
            for (_, block) in &split.blocks {
                roots.extend(block.coef.iter().flatten().copied());
            }
        }
        for block in &kt_blocks {
            roots.extend(block.coef.iter().flatten().copied());
        }
        let plan = self.plan(&roots, Mode::Ctor);
        let b = Body {
            plan: &plan,
            mode: Mode::Ctor,
        };
        let mut body = self.temps(&b);
        let mut cs = Vec::with_capacity(pool.len());
        for &id in &pool {
            let (t, _) = self.expr(id, &b);
            cs.push(t);
        }
        if !cs.is_empty() {
            body.push(ast::let_stmt("c", ast::array(cs)));
        }
        let kt_fields = self.block_field_names();
        for (name, block) in kt_fields.iter().zip(&kt_blocks) {
            body.extend(self.block_local(name, block, &b));
        }
        let kassign = self.assign_split("stiffness", &k0_split, &b);
        body.push(if k0.is_empty() {
            parse_quote!(let stiffness = SMatrix::<f64, N, N>::zeros();)
        } else {
            parse_quote!(let mut stiffness = SMatrix::<f64, N, N>::zeros();)
        });
        body.extend(kassign);
        if mass_const {
            let massign = self.assign_split("mass", &mass_split, &b);
            body.push(parse_quote!(let mut mass = SMatrix::<f64, N, N>::zeros();));
            body.extend(massign);
            body.push(parse_quote!(
                let mass_inverse = mass.cholesky().ok_or(DynamicsError::ConstantMassNotPositiveDefinite)?.inverse();
            ));
        }
        let (_, input_init) = self.input_field();
        let c_use = if pool.is_empty() {
            quote!()
        } else {
            quote!(c,)
        };
        let mass_fields = if mass_const {
            quote!(mass, mass_inverse,)
        } else {
            quote!()
        };
        body.push(Stmt::Expr(
            parse_quote!(Ok(Self { params, integrals, #c_use stiffness, #mass_fields #input_init #(#kt_fields,)* })),
            None,
        ));
        let body = self.body(body);
        let with_params = if self.d.integrals.is_empty() {
            quote! {
                /// Builds the model for one parameter set: this model has no modal integrals,
                /// so this is `Model::new(params, Integrals::default())`.
                pub fn with_params(params: Params) -> Result<Self, DynamicsError> {
                    Self::new(params, Integrals::default())
                }
            }
        } else {
            TokenStream::new()
        };
        Ok(quote! {
            #with_params
            /// Builds the model for one parameter set and table of modal integrals: computes
            /// every constant subexpression and the constant stiffness once
            /// (and, when the mass is constant, the mass matrix and its inverse, through Cholesky).
            #[allow(non_snake_case, unused_variables)]
            pub fn new(params: Params, integrals: Integrals) -> Result<Self, DynamicsError> {
                #body
            }
        })
    }
}

struct ModelAnalysis {
    mass_constant: bool,
    linear_reason: Option<String>,
}

/// The doc comment of `accelerations`: how `M⁻¹` is applied.
fn accel_doc(blocks: &[Vec<usize>]) -> String {
    let head = "The accelerations `q̈ = M⁻¹ (F − K0 q − K(t) q − N a_p − C)`.";
    if blocks.len() <= 1 {
        return head.to_string();
    }
    let list: Vec<String> = blocks
        .iter()
        .map(|b| {
            let idx: Vec<String> = b.iter().map(|i| i.to_string()).collect();
            format!("{{{}}}", idx.join(", "))
        })
        .collect();
    wrap(&format!(
        "{head} `M` is block-diagonal on the coordinates {} (its structural zeros, known at \
         generation), and so is `M⁻¹`: only the entries inside the blocks are multiplied.",
        list.join(", ")
    ))
}

/// The doc comment of `PRESCRIBED_USE`: what a drive may skip during a solve.
fn use_doc(names: &[&str], used: [&[bool]; 3]) -> String {
    let mut unread = Vec::new();
    for (u, what) in used.iter().zip(["values", "rates", "accelerations"]) {
        let list: Vec<String> = names
            .iter()
            .zip(u.iter())
            .filter(|(_, read)| !**read)
            .map(|(n, _)| format!("`{n}`"))
            .collect();
        if !list.is_empty() {
            unread.push(format!("the {what} of {}", list.join(", ")));
        }
    }
    let tail = if unread.is_empty() {
        "every one".to_string()
    } else {
        format!("all but {}", unread.join("; "))
    };
    wrap(&format!(
        "The prescribed values, rates and accelerations that `mass`, `rhs` and \
         `accelerations` read (found in the expressions they print): {tail}."
    ))
}

/// Breaks a paragraph into lines of at most 90 characters, at spaces.
fn wrap(text: &str) -> String {
    let mut out = String::new();
    let mut line = String::new();
    for word in text.split(' ') {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > 90 {
            out.push_str(&line);
            out.push('\n');
            line.clear();
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    out.push_str(&line);
    out
}

/// Appends `± term` to a sum (a leading `-` when it is the first term).
fn push_signed(row: &mut Option<Expr>, neg: bool, term: Expr) {
    *row = Some(match (row.take(), neg) {
        (None, false) => term,
        (None, true) => ast::neg(term),
        (Some(r), false) => ast::join(r, ast::Op::Add, term),
        (Some(r), true) => ast::join(r, ast::Op::Sub, term),
    });
}

/// An unsuffixed `usize` literal token.
fn lit_usize(n: usize) -> Literal {
    Literal::usize_unsuffixed(n)
}

/// `0.0`, the placeholder of what could not be emitted (an error is recorded with it).
fn zero() -> Expr {
    ast::f64_lit(0.0)
}

/// A function body that fills a zeroed matrix or vector `var` with the assignments, or just
/// the zero value when nothing is assigned.
fn fill(temps: Vec<Stmt>, var: &str, ty: TokenStream, assign: Vec<Stmt>) -> Vec<Stmt> {
    if assign.is_empty() {
        return vec![Stmt::Expr(parse_quote!(#ty::zeros()), None)];
    }
    let v = format_ident!("{}", var);
    let mut out = temps;
    out.push(parse_quote!(let mut #v = #ty::zeros();));
    out.extend(assign);
    out.push(Stmt::Expr(ast::var(var), None));
    out
}

/// Marks every top-level item a caller may leave unused (constants, structs, inherent impls,
/// functions; not trait impls) `#[allow(dead_code)]`: a generated module is a library, and
/// `mod m { include!("m.rs"); }` in a crate that uses part of it must compile under
/// `-D warnings`.
fn allow_unused(file: &mut syn::File) {
    let allow: syn::Attribute = syn::parse_quote!(#[allow(dead_code)]);
    for item in &mut file.items {
        let attrs = match item {
            syn::Item::Const(i) => &mut i.attrs,
            syn::Item::Struct(i) => &mut i.attrs,
            syn::Item::Fn(i) => &mut i.attrs,
            syn::Item::Impl(i) if i.trait_.is_none() => &mut i.attrs,
            _ => continue,
        };
        attrs.push(allow.clone());
    }
}

/// Replaces every `__flexdyn_body!(k);` placeholder of a parsed file (the only statement of
/// a function in an `impl`) by the statements built for body `k`, and every
/// `__flexdyn_expr!(k)` (the value of an associated constant) by expression `k`, and gives
/// the structs named in `fields` their fields.
fn splice(
    files: &mut [syn::File],
    bodies: &mut [Vec<Stmt>],
    exprs: &mut [Expr],
    fields: &mut [(String, syn::Fields)],
) -> Result<(), String> {
    fn slot(m: &syn::Macro, name: &str) -> Result<Option<usize>, String> {
        if !m.path.is_ident(name) {
            return Ok(None);
        }
        let k: syn::LitInt = m.parse_body().map_err(|e| e.to_string())?;
        k.base10_parse().map(Some).map_err(|e| e.to_string())
    }
    let mut left = bodies.len() + exprs.len() + fields.len();
    for item in files.iter_mut().flat_map(|f| &mut f.items) {
        if let syn::Item::Struct(st) = item {
            if let Some((_, f)) = fields.iter_mut().find(|(name, _)| st.ident == name) {
                st.fields = std::mem::replace(f, syn::Fields::Unit);
                left -= 1;
            }
            continue;
        }
        let syn::Item::Impl(imp) = item else { continue };
        for it in &mut imp.items {
            match it {
                syn::ImplItem::Fn(f) => {
                    let [Stmt::Macro(m)] = f.block.stmts.as_slice() else {
                        continue;
                    };
                    let Some(k) = slot(&m.mac, "__flexdyn_body")? else {
                        continue;
                    };
                    let stmts = bodies.get_mut(k).ok_or("a body placeholder out of range")?;
                    f.block.stmts = std::mem::take(stmts);
                }
                syn::ImplItem::Const(c) => {
                    let Expr::Macro(m) = &c.expr else { continue };
                    let Some(k) = slot(&m.mac, "__flexdyn_expr")? else {
                        continue;
                    };
                    let e = exprs
                        .get_mut(k)
                        .ok_or("an expression placeholder out of range")?;
                    c.expr = std::mem::replace(e, Expr::Verbatim(TokenStream::new()));
                }
                _ => continue,
            }
            left -= 1;
        }
    }
    if left == 0 {
        Ok(())
    } else {
        Err(format!("{left} generated bodies have no placeholder"))
    }
}

/// Doc text as one `#[doc = " line"]` attribute per line, which `prettyplease` prints as
/// `/// line` (a single attribute holding several lines would print as a `/** */` block).
fn doc(text: &str) -> TokenStream {
    let attrs = text.lines().map(|line| {
        let line = doc_line(line);
        quote!(#[doc = #line])
    });
    quote!(#(#attrs)*)
}

/// One line of doc text as `prettyplease` prints it: `#[doc = " text"]` becomes `/// text`.
fn doc_line(line: &str) -> String {
    if line.is_empty() {
        String::new()
    } else {
        format!(" {line}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every shipped model, and the 3-RPR model at other mode counts.
    fn models() -> Vec<(String, String, crate::GenerateOptions)> {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
        let mut out = Vec::new();
        let mut paths: Vec<_> = std::fs::read_dir(dir)
            .expect("models/ is readable")
            .map(|e| e.expect("a directory entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "lag"))
            .collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read_to_string(&p).expect("a model file is readable");
            out.push((p.display().to_string(), text, Default::default()));
        }
        let rpr = out
            .iter()
            .find(|(p, _, _)| p.ends_with("compliant_3rpr.lag"))
            .map(|(_, t, _)| t.clone())
            .expect("the 3-RPR model is shipped");
        for r in [1, 2, 5] {
            let opts = crate::GenerateOptions::default().with_const("modes", r);
            out.push((format!("compliant_3rpr at r = {r}"), rpr.clone(), opts));
        }
        out
    }

    /// The parts printed on their own and joined are the whole file printed at once.
    #[test]
    fn parts_printed_apart_are_the_whole_file_printed() {
        for (name, text, opts) in models() {
            let d = crate::derive(&name, &text, &opts).unwrap_or_else(|f| panic!("{name}:\n{f}"));
            let mut items = Vec::new();
            let mut parts = Vec::new();
            for part in [Part::Frame, Part::Model] {
                let mut e = Emitter::new(&d);
                let mut files: Vec<syn::File> = e
                    .module(part, None)
                    .expect("the model emits")
                    .into_iter()
                    .map(|t| syn::parse2(t).expect("the tokens parse"))
                    .collect();
                splice(
                    &mut files,
                    &mut e.bodies,
                    &mut e.exprs,
                    &mut e.struct_fields,
                )
                .expect("every placeholder is filled");
                files.iter_mut().for_each(allow_unused);
                parts.push(files);
            }
            let [frame, model] = &mut parts[..] else {
                unreachable!()
            };
            items.append(&mut frame[0].items);
            items.append(&mut model[0].items);
            items.append(&mut frame[1].items);
            let mut whole: syn::File = syn::parse_str("").expect("an empty file parses");
            whole.items = items;
            // The contract impl is printed on its own and appended after the parts.
            let expected = prettyplease::unparse(&whole)
                + &contract::contract_impl(&d).expect("the contract impl prints");
            let got = emit(&d, &name).expect("the model emits");
            let got = got.split_once('\n').expect("a stamp line").1;
            assert_eq!(got, expected, "{name}");
        }
    }
}
