//! The checking pass itself: collect declarations, evaluate constants and ranges, then walk
//! every expression with its scope (bound indices, enclosing integrals).

use std::collections::{BTreeMap, BTreeSet};

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};

use super::{CheckOptions, Checked, IndexRange, Symbol, SymbolKind};
use crate::diagnostics::messages as msg;
use crate::diagnostics::messages::nearest;
use crate::diagnostics::{Diagnostic, Diagnostics, Span};
use crate::syntax::ast::{BinOp, Decl, Expr, ExprKind, Ident, Item, Model, Unit};
use crate::syntax::parser::MAX_DEPTH;

/// Elementary functions of one argument.
pub const MATH_FUNCTIONS: &[&str] = &[
    "sin", "cos", "tan", "sinh", "cosh", "tanh", "exp", "ln", "sqrt",
];

/// The builtins with special meaning.
pub const SPECIAL_FUNCTIONS: &[&str] = &["der", "diff", "integral", "sum"];

/// The name of time.
pub const TIME: &str = "t";

/// The unit names a unit may be built from (`1` is the dimensionless unit).
pub const KNOWN_UNITS: &[&str] = &["m", "kg", "s", "N", "J", "Pa", "rad", "W", "Hz"];

/// Rust's strict and reserved keywords (edition 2024), which no emitted name may be.
pub const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub",
    "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "gen", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try",
];

/// Largest exponent magnitude in exact constant arithmetic.
const MAX_CONST_EXPONENT: u32 = 4096;

/// Largest size, in bits of numerator or denominator, of an exact constant's value.
const MAX_CONST_BITS: u64 = 1 << 16;

/// What an expression depends on, as far as the checks need to know.
#[derive(Clone, Debug, Default)]
struct Info {
    /// Contains a coordinate, a prescribed coordinate, `t`, or a field of them.
    time: bool,
    /// Basis variables whose bases (or fields of bases) it contains.
    bases: BTreeSet<String>,
    /// Contains a time derivative `der(…)` (directly or through a field): a velocity, in a
    /// constraint.
    velocity: bool,
    /// Contains an input.
    input: bool,
}

impl Info {
    fn merge(mut self, other: Info) -> Info {
        self.time |= other.time;
        self.bases.extend(other.bases);
        self.velocity |= other.velocity;
        self.input |= other.input;
        self
    }
}

/// Where an expression sits, for the wording of unbound-index errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Site {
    Kinetic,
    Potential,
    Force,
    Field,
    Constraint,
}

#[derive(Clone, Debug)]
struct Scope<'a> {
    site: Site,
    /// Index names bound here, with their ranges.
    bound: Vec<(String, IndexRange)>,
    /// Variables over which an enclosing integral runs (or a field's arguments).
    vars: Vec<String>,
    /// Enclosing integrals: variable and bounds.
    integrals: Vec<(String, &'a Expr, &'a Expr)>,
    /// Product of the sizes of the enclosing sums (the number of unrolled terms).
    terms: u128,
}

/// The declared names before expressions are checked.
struct Pass<'a> {
    model: &'a Model,
    opts: &'a CheckOptions,
    diags: Diagnostics,
    /// First declaration of every name (for duplicates).
    first: BTreeMap<String, Span>,
    consts: BTreeMap<String, &'a Expr>,
    const_values: BTreeMap<String, Option<BigRational>>,
    index_decls: BTreeMap<String, (Span, &'a Expr, &'a Expr)>,
    indices: BTreeMap<String, IndexRange>,
    symbols: BTreeMap<String, Symbol>,
    /// Fields in dependency order with their summaries (absent for recursive fields).
    field_info: BTreeMap<String, Info>,
}

/// Runs the whole pass.
pub fn run(model: &Model, opts: &CheckOptions) -> Result<Checked, Vec<Diagnostic>> {
    let mut p = Pass {
        model,
        opts,
        diags: Diagnostics::new(),
        first: BTreeMap::new(),
        consts: BTreeMap::new(),
        const_values: BTreeMap::new(),
        index_decls: BTreeMap::new(),
        indices: BTreeMap::new(),
        symbols: BTreeMap::new(),
        field_info: BTreeMap::new(),
    };
    p.validate_name(&model.name);
    p.collect();
    p.eval_consts();
    p.eval_indices();
    p.check_decls();
    p.check_instances();
    p.check_fields();
    p.check_statements();
    let consts = p
        .const_values
        .iter()
        .filter_map(|(k, v)| v.clone().map(|v| (k.clone(), v)))
        .collect();
    let checked = Checked {
        ast: model.clone(),
        consts,
        indices: p.indices.clone(),
        symbols: p.symbols.clone(),
    };
    p.diags.finish(checked)
}

fn kind_name(kind: &SymbolKind) -> &'static str {
    match kind {
        SymbolKind::Param => "a parameter",
        SymbolKind::Coord => "a coordinate",
        SymbolKind::Prescribed => "a prescribed coordinate",
        SymbolKind::Basis { .. } => "a basis",
        SymbolKind::Var { .. } => "a basis variable",
        SymbolKind::Field { .. } => "a field",
        SymbolKind::Input => "an input",
        SymbolKind::Constraint => "a constraint",
    }
}

/// The declaration a `constraint` statement makes: its name with its index names.
fn constraint_decl(name: &Ident, indices: &[Ident], span: Span) -> Decl {
    Decl {
        name: name.clone(),
        indices: indices.to_vec(),
        args: Vec::new(),
        unit: None,
        doc: None,
        span,
    }
}

/// Structural equality of expressions, ignoring spans.
fn same(a: &Expr, b: &Expr) -> bool {
    match (&a.kind, &b.kind) {
        (
            ExprKind::Number {
                numer: n1,
                denom: d1,
            },
            ExprKind::Number {
                numer: n2,
                denom: d2,
            },
        ) => n1 == n2 && d1 == d2,
        (
            ExprKind::Name {
                name: a,
                indices: ia,
            },
            ExprKind::Name {
                name: b,
                indices: ib,
            },
        ) => a.name == b.name && ia.len() == ib.len() && ia.iter().zip(ib).all(|(x, y)| same(x, y)),
        (
            ExprKind::Call {
                func: fa,
                indices: ia,
                args: aa,
            },
            ExprKind::Call {
                func: fb,
                indices: ib,
                args: ab,
            },
        ) => {
            fa.name == fb.name
                && ia.len() == ib.len()
                && aa.len() == ab.len()
                && ia.iter().zip(ib).all(|(x, y)| same(x, y))
                && aa.iter().zip(ab).all(|(x, y)| same(x, y))
        }
        (ExprKind::Neg(x), ExprKind::Neg(y)) => same(x, y),
        (ExprKind::Binary(o1, a1, b1), ExprKind::Binary(o2, a2, b2)) => {
            o1 == o2 && same(a1, a2) && same(b1, b2)
        }
        _ => false,
    }
}

/// `Some(name)` if `e` is a bare name without indices.
fn bare_name(e: &Expr) -> Option<&Ident> {
    match &e.kind {
        ExprKind::Name { name, indices } if indices.is_empty() => Some(name),
        _ => None,
    }
}

fn number_value(numer: &str, denom: &str) -> Option<BigRational> {
    let n = BigInt::parse_bytes(numer.as_bytes(), 10)?;
    let d = BigInt::parse_bytes(denom.as_bytes(), 10)?;
    if d.is_zero() {
        return None;
    }
    Some(BigRational::new(n, d))
}

impl<'a> Pass<'a> {
    // ---- declarations ------------------------------------------------------------------

    /// Emitted names must be valid, non-keyword Rust identifiers and not reserved here.
    fn validate_name(&mut self, id: &Ident) {
        let name = id.name.as_str();
        if let Some(rest) = name.strip_prefix("r#") {
            self.diags.push(msg::raw_identifier(id, rest));
        } else if RUST_KEYWORDS.contains(&name) || name == "_" {
            self.diags.push(msg::rust_keyword(id));
        } else if name == TIME
            || MATH_FUNCTIONS.contains(&name)
            || SPECIAL_FUNCTIONS.contains(&name)
        {
            self.diags.push(msg::reserved_name(id));
        }
    }

    fn declare(&mut self, id: &Ident) -> bool {
        self.validate_name(id);
        if let Some(first) = self.first.get(&id.name) {
            self.diags.push(msg::duplicate_name(id, *first));
            return false;
        }
        self.first.insert(id.name.clone(), id.span);
        true
    }

    fn add_symbol(
        &mut self,
        decl: &Decl,
        kind: SymbolKind,
        order: &mut BTreeMap<&'static str, usize>,
    ) {
        if !self.declare(&decl.name) {
            return;
        }
        let key = match &kind {
            SymbolKind::Param => "param",
            SymbolKind::Coord => "coord",
            SymbolKind::Prescribed => "prescribed",
            SymbolKind::Basis { .. } => "basis",
            SymbolKind::Var { .. } => "var",
            SymbolKind::Field { .. } => "field",
            SymbolKind::Input => "input",
            SymbolKind::Constraint => "constraint",
        };
        let n = order.entry(key).or_insert(0);
        let sym = Symbol {
            name: decl.name.name.clone(),
            kind,
            indices: decl.indices.iter().map(|i| i.name.clone()).collect(),
            args: decl.args.iter().map(|a| a.name.clone()).collect(),
            unit: decl.unit.clone(),
            doc: decl.doc.clone(),
            span: decl.name.span,
            order: *n,
        };
        *n += 1;
        self.symbols.insert(sym.name.clone(), sym);
    }

    fn collect(&mut self) {
        let mut order: BTreeMap<&'static str, usize> = BTreeMap::new();
        let model = self.model;
        for item in &model.items {
            match item {
                Item::Const { name, value, .. } => {
                    if self.declare(name) {
                        self.consts.insert(name.name.clone(), value);
                    }
                }
                Item::Index {
                    names,
                    lo,
                    hi,
                    span,
                } => {
                    for n in names {
                        if self.declare(n) {
                            self.index_decls.insert(n.name.clone(), (*span, lo, hi));
                        }
                    }
                }
                Item::Param(ds) => {
                    for d in ds {
                        self.add_symbol(d, SymbolKind::Param, &mut order);
                    }
                }
                Item::Coord(ds) => {
                    for d in ds {
                        self.add_symbol(d, SymbolKind::Coord, &mut order);
                    }
                }
                Item::Prescribed(ds) => {
                    for d in ds {
                        self.add_symbol(d, SymbolKind::Prescribed, &mut order);
                    }
                }
                Item::Basis {
                    decls,
                    var,
                    var_unit,
                    lo,
                    hi,
                    ..
                } => {
                    match self.symbols.get(&var.name) {
                        Some(Symbol {
                            kind: SymbolKind::Var { lo: l0, hi: h0 },
                            span,
                            ..
                        }) => {
                            if !same(l0, lo) || !same(h0, hi) {
                                self.diags.push(msg::conflicting_interval(
                                    var,
                                    lo.span.to(hi.span),
                                    *span,
                                ));
                            }
                        }
                        _ => {
                            let decl = Decl {
                                name: var.clone(),
                                indices: Vec::new(),
                                args: Vec::new(),
                                unit: var_unit.clone(),
                                doc: None,
                                span: var.span,
                            };
                            self.add_symbol(
                                &decl,
                                SymbolKind::Var {
                                    lo: lo.clone(),
                                    hi: hi.clone(),
                                },
                                &mut order,
                            );
                        }
                    }
                    for d in decls {
                        self.add_symbol(
                            d,
                            SymbolKind::Basis {
                                var: var.name.clone(),
                            },
                            &mut order,
                        );
                    }
                }
                Item::Field { decl, value, .. } => {
                    self.add_symbol(
                        decl,
                        SymbolKind::Field {
                            value: value.clone(),
                        },
                        &mut order,
                    );
                }
                Item::Input(ds) => {
                    for d in ds {
                        self.add_symbol(d, SymbolKind::Input, &mut order);
                    }
                }
                Item::Constraint {
                    name,
                    indices,
                    span,
                    ..
                } => {
                    let decl = constraint_decl(name, indices, *span);
                    self.add_symbol(&decl, SymbolKind::Constraint, &mut order);
                }
                Item::Kinetic { .. } | Item::Potential { .. } | Item::Force { .. } => {}
            }
        }
    }

    // ---- exact constants ---------------------------------------------------------------

    fn eval_consts(&mut self) {
        let names: Vec<String> = self.consts.keys().cloned().collect();
        for n in names {
            let mut visiting = Vec::new();
            self.const_value(&n, &mut visiting);
        }
    }

    /// The value of a constant, evaluating it (and what it uses) on first need. A cycle is
    /// reported once, at the constant that closes it.
    fn const_value(&mut self, name: &str, visiting: &mut Vec<String>) -> Option<BigRational> {
        if let Some(v) = self.const_values.get(name) {
            return v.clone();
        }
        let expr = *self.consts.get(name)?;
        if visiting.iter().any(|v| v == name) {
            let span = self.first.get(name).copied().unwrap_or_default();
            self.diags.push(msg::recursive_const(name, span));
            self.const_values.insert(name.to_string(), None);
            return None;
        }
        if visiting.len() > MAX_DEPTH {
            let span = self.first.get(name).copied().unwrap_or_default();
            self.diags
                .push(crate::diagnostics::messages::too_deep(MAX_DEPTH, span));
            self.const_values.insert(name.to_string(), None);
            return None;
        }
        visiting.push(name.to_string());
        let v = self.exact(expr, visiting, "a `const`");
        visiting.pop();
        // A cycle may already have stored `None` here.
        self.const_values
            .entry(name.to_string())
            .or_insert(v.clone());
        self.const_values.get(name).cloned().flatten()
    }

    /// Evaluates an expression of numbers and constants exactly, reporting what is not.
    fn exact(&mut self, e: &Expr, visiting: &mut Vec<String>, what: &str) -> Option<BigRational> {
        match &e.kind {
            ExprKind::Number { numer, denom } => number_value(numer, denom),
            ExprKind::Name { name, indices } => {
                if self.consts.contains_key(&name.name) && indices.is_empty() {
                    return self.const_value(&name.name, visiting);
                }
                let kind = self
                    .symbols
                    .get(&name.name)
                    .map(|s| kind_name(&s.kind))
                    .or_else(|| {
                        self.index_decls
                            .contains_key(&name.name)
                            .then_some("an index")
                    })
                    .or_else(|| (name.name == TIME).then_some("the time"));
                self.diags
                    .push(msg::not_exact(e.span, what, &name.name, kind));
                None
            }
            ExprKind::Call { func, .. } => {
                self.diags.push(msg::not_exact(
                    e.span,
                    what,
                    &format!("{}(…)", func.name),
                    Some("a call"),
                ));
                None
            }
            ExprKind::Neg(x) => self.exact(x, visiting, what).map(|v| -v),
            ExprKind::Binary(op, a, b) => {
                let x = self.exact(a, visiting, what);
                let y = self.exact(b, visiting, what);
                let (x, y) = (x?, y?);
                // Keep exact arithmetic cheap: operands beyond the size limit are refused.
                let size = |v: &BigRational| v.numer().bits().max(v.denom().bits());
                if size(&x).max(size(&y)) > MAX_CONST_BITS / 2 {
                    self.diags.push(msg::const_too_large(e.span));
                    return None;
                }
                match op {
                    BinOp::Add => Some(x + y),
                    BinOp::Sub => Some(x - y),
                    BinOp::Mul => Some(x * y),
                    BinOp::Div => {
                        if y.is_zero() {
                            self.diags.push(msg::division_by_zero(b.span));
                            None
                        } else {
                            Some(x / y)
                        }
                    }
                    BinOp::Pow => {
                        let n = if y.is_integer() {
                            y.to_integer().to_i64()
                        } else {
                            None
                        };
                        match n {
                            Some(n) if n.unsigned_abs() <= u64::from(MAX_CONST_EXPONENT) => {
                                if x.is_zero() && n < 0 {
                                    self.diags.push(msg::division_by_zero(e.span));
                                    return None;
                                }
                                // Guard the size: |numer|, |denom| bits times n.
                                let bits = x.numer().bits().max(x.denom().bits());
                                if bits.saturating_mul(n.unsigned_abs()) > MAX_CONST_BITS {
                                    self.diags.push(msg::const_too_large(e.span));
                                    return None;
                                }
                                Some(num_traits::pow::Pow::pow(&x, n as i32))
                            }
                            _ => {
                                self.diags
                                    .push(msg::const_exponent(b.span, MAX_CONST_EXPONENT));
                                None
                            }
                        }
                    }
                }
            }
        }
    }

    // ---- index ranges ------------------------------------------------------------------

    fn eval_indices(&mut self) {
        let decls: Vec<(String, (Span, &Expr, &Expr))> = self
            .index_decls
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        // One diagnostic per declaration line, not per name on it.
        let mut reported: BTreeSet<Span> = BTreeSet::new();
        let mut cache: BTreeMap<Span, Option<IndexRange>> = BTreeMap::new();
        for (name, (span, lo, hi)) in decls {
            let range = if let Some(r) = cache.get(&span) {
                *r
            } else {
                let r = self.eval_range(lo, hi, span, &mut reported);
                cache.insert(span, r);
                r
            };
            if let Some(r) = range {
                self.indices.insert(name, r);
            }
        }
    }

    fn eval_range(
        &mut self,
        lo: &Expr,
        hi: &Expr,
        span: Span,
        reported: &mut BTreeSet<Span>,
    ) -> Option<IndexRange> {
        let mut v = Vec::new();
        let l = self.exact(lo, &mut v, "an index range");
        let h = self.exact(hi, &mut v, "an index range");
        let (l, h) = (l?, h?);
        let as_int = |x: &BigRational| -> Option<i64> {
            if x.is_integer() {
                x.to_integer().to_i64()
            } else {
                None
            }
        };
        let (Some(li), Some(hi_i)) = (as_int(&l), as_int(&h)) else {
            if reported.insert(span) {
                self.diags.push(msg::range_not_integer(lo.span.to(hi.span)));
            }
            return None;
        };
        if hi_i < li {
            if reported.insert(span) {
                self.diags
                    .push(msg::empty_range(lo.span.to(hi.span), li, hi_i));
            }
            return None;
        }
        let size = (i128::from(hi_i) - i128::from(li) + 1) as u128;
        if size > self.opts.max_instances as u128 {
            if reported.insert(span) {
                self.diags.push(msg::too_many_instances(
                    lo.span.to(hi.span),
                    size,
                    self.opts.max_instances,
                    "this range has",
                ));
            }
            return None;
        }
        Some(IndexRange { lo: li, hi: hi_i })
    }

    // ---- declaration shapes ------------------------------------------------------------

    fn check_unit(&mut self, unit: &Unit) {
        for (f, _) in &unit.factors {
            if !KNOWN_UNITS.contains(&f.name.as_str()) {
                self.diags.push(msg::unknown_unit(
                    f,
                    nearest(&f.name, KNOWN_UNITS.iter().copied()),
                ));
            }
        }
    }

    /// Index lists of declarations: declared index names, each once.
    fn check_decl_indices(&mut self, decl: &Decl) {
        let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
        for i in &decl.indices {
            if let Some(first) = seen.get(i.name.as_str()) {
                self.diags.push(msg::repeated_in_decl(i, *first, "index"));
                continue;
            }
            seen.insert(&i.name, i.span);
            if !self.index_decls.contains_key(&i.name) {
                let s = nearest(&i.name, self.index_decls.keys().map(String::as_str));
                self.diags.push(msg::unknown_index(i, s));
            }
        }
    }

    fn check_decls(&mut self) {
        let model = self.model;
        let mut has_coord = false;
        for item in &model.items {
            match item {
                Item::Param(ds) | Item::Coord(ds) | Item::Prescribed(ds) | Item::Input(ds) => {
                    let what = match item {
                        Item::Param(_) => "a parameter",
                        Item::Input(_) => "an input",
                        Item::Coord(_) => {
                            has_coord = true;
                            "a coordinate"
                        }
                        _ => "a prescribed coordinate",
                    };
                    for d in ds {
                        self.check_decl_indices(d);
                        if let Some(u) = &d.unit {
                            self.check_unit(u);
                        }
                        if let Some(a) = d.args.first() {
                            self.diags.push(msg::args_not_allowed(&d.name, a, what));
                        }
                    }
                }
                Item::Basis {
                    decls,
                    var,
                    var_unit,
                    lo,
                    hi,
                    ..
                } => {
                    if let Some(u) = var_unit {
                        self.check_unit(u);
                    }
                    for bound in [lo, hi] {
                        self.check_bound_expr(bound, "the interval of a basis");
                    }
                    for d in decls {
                        self.check_decl_indices(d);
                        if let Some(u) = &d.unit {
                            self.check_unit(u);
                        }
                        let ok = d.args.len() == 1 && d.args[0].name == var.name;
                        if !ok {
                            let indices: Vec<String> =
                                d.indices.iter().map(|i| i.name.clone()).collect();
                            self.diags
                                .push(msg::basis_decl_args(&d.name, d.span, &indices, var));
                        }
                    }
                }
                Item::Constraint {
                    name,
                    indices,
                    span,
                    ..
                } => self.check_decl_indices(&constraint_decl(name, indices, *span)),
                Item::Field { decl, .. } => {
                    self.check_decl_indices(decl);
                    if let Some(u) = &decl.unit {
                        self.check_unit(u);
                    }
                    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
                    for a in &decl.args {
                        if let Some(first) = seen.get(a.name.as_str()) {
                            self.diags
                                .push(msg::repeated_in_decl(a, *first, "argument"));
                            continue;
                        }
                        seen.insert(&a.name, a.span);
                        let is_var = matches!(
                            self.symbols.get(&a.name).map(|s| &s.kind),
                            Some(SymbolKind::Var { .. })
                        );
                        if !is_var {
                            self.diags.push(msg::field_arg_not_var(a, self.var_names()));
                        }
                    }
                }
                _ => {}
            }
        }
        if !has_coord {
            self.diags.push(msg::no_coordinates(&model.name));
        }
        let kinetic: Vec<Span> = model
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Kinetic { span, .. } => Some(*span),
                _ => None,
            })
            .collect();
        let potential: Vec<Span> = model
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Potential { span, .. } => Some(*span),
                _ => None,
            })
            .collect();
        if kinetic.is_empty() {
            self.diags.push(msg::missing_kinetic(&model.name));
        }
        for (what, spans) in [("kinetic", &kinetic), ("potential", &potential)] {
            for s in spans.iter().skip(1) {
                self.diags
                    .push(msg::duplicate_statement(what, *s, spans[0]));
            }
        }
    }

    fn var_names(&self) -> Vec<String> {
        self.symbols
            .values()
            .filter(|s| matches!(s.kind, SymbolKind::Var { .. }))
            .map(|s| s.name.clone())
            .collect()
    }

    /// Sizes of declared instance sets: `delta[i, j]` has |i|·|j| instances.
    fn check_instances(&mut self) {
        let mut total: u128 = 0;
        let mut largest: Option<(u128, Span)> = None;
        for s in self.symbols.values() {
            let mut n: u128 = 1;
            for i in &s.indices {
                let size = self
                    .indices
                    .get(i)
                    .map_or(1, |r| (i128::from(r.hi) - i128::from(r.lo) + 1) as u128);
                n = n.saturating_mul(size);
            }
            total = total.saturating_add(n);
            if largest.is_none_or(|(m, _)| n > m) {
                largest = Some((n, s.span));
            }
        }
        if total > self.opts.max_instances as u128 {
            if let Some((_, span)) = largest {
                self.diags.push(msg::too_many_instances(
                    span,
                    total,
                    self.opts.max_instances,
                    "the declared names have",
                ));
            }
        }
    }

    /// Integral and interval bounds: numbers, constants and parameters only.
    fn check_bound_expr(&mut self, e: &Expr, what: &str) {
        match &e.kind {
            ExprKind::Number { .. } => {}
            ExprKind::Name { name, indices } => {
                let ok = self.consts.contains_key(&name.name)
                    || matches!(
                        self.symbols.get(&name.name).map(|s| &s.kind),
                        Some(SymbolKind::Param)
                    ) && indices.is_empty();
                if !ok {
                    let kind = self.symbols.get(&name.name).map(|s| kind_name(&s.kind));
                    self.diags
                        .push(msg::bad_bound(e.span, what, &name.name, kind));
                }
            }
            ExprKind::Call { func, args, .. } if MATH_FUNCTIONS.contains(&func.name.as_str()) => {
                for a in args {
                    self.check_bound_expr(a, what);
                }
            }
            ExprKind::Call { func, .. } => {
                self.diags.push(msg::bad_bound(
                    e.span,
                    what,
                    &format!("{}(…)", func.name),
                    Some("a call"),
                ));
            }
            ExprKind::Neg(x) => self.check_bound_expr(x, what),
            ExprKind::Binary(_, a, b) => {
                self.check_bound_expr(a, what);
                self.check_bound_expr(b, what);
            }
        }
    }

    // ---- fields ------------------------------------------------------------------------

    /// Fields used directly by an expression.
    fn fields_in(&self, e: &Expr, out: &mut Vec<(String, Span)>) {
        match &e.kind {
            ExprKind::Number { .. } => {}
            ExprKind::Name { name, indices } => {
                if matches!(
                    self.symbols.get(&name.name).map(|s| &s.kind),
                    Some(SymbolKind::Field { .. })
                ) {
                    out.push((name.name.clone(), name.span));
                }
                for i in indices {
                    self.fields_in(i, out);
                }
            }
            ExprKind::Call {
                func,
                indices,
                args,
            } => {
                if matches!(
                    self.symbols.get(&func.name).map(|s| &s.kind),
                    Some(SymbolKind::Field { .. })
                ) {
                    out.push((func.name.clone(), func.span));
                }
                for x in indices.iter().chain(args) {
                    self.fields_in(x, out);
                }
            }
            ExprKind::Neg(x) => self.fields_in(x, out),
            ExprKind::Binary(_, a, b) => {
                self.fields_in(a, out);
                self.fields_in(b, out);
            }
        }
    }

    /// Finds recursive fields, then checks each field's body in dependency order.
    fn check_fields(&mut self) {
        let fields: Vec<(String, Expr)> = self
            .symbols
            .values()
            .filter_map(|s| match &s.kind {
                SymbolKind::Field { value } => Some((s.name.clone(), value.clone())),
                _ => None,
            })
            .collect();
        let mut deps: BTreeMap<String, Vec<(String, Span)>> = BTreeMap::new();
        for (name, value) in &fields {
            let mut out = Vec::new();
            self.fields_in(value, &mut out);
            deps.insert(name.clone(), out);
        }
        // Depth-first search with colours; 1 = on the stack, 2 = done.
        let mut colour: BTreeMap<String, u8> = BTreeMap::new();
        let mut order: Vec<String> = Vec::new();
        let mut recursive: BTreeSet<String> = BTreeSet::new();
        for (name, _) in &fields {
            self.visit_field(name, &deps, &mut colour, &mut order, &mut recursive, 0);
        }
        // The bodies as they sit in the tree (the scope borrows from it).
        let model = self.model;
        let mut bodies: BTreeMap<&str, &'a Expr> = BTreeMap::new();
        for item in &model.items {
            if let Item::Field { decl, value, .. } = item {
                bodies.entry(decl.name.name.as_str()).or_insert(value);
            }
        }
        for name in order {
            if recursive.contains(&name) {
                continue;
            }
            let Some(sym) = self.symbols.get(&name).cloned() else {
                continue;
            };
            let Some(value) = bodies.get(name.as_str()).copied() else {
                continue;
            };
            let mut bound = Vec::new();
            for i in &sym.indices {
                if let Some(r) = self.indices.get(i) {
                    bound.push((i.clone(), *r));
                }
            }
            let mut scope = Scope {
                site: Site::Field,
                bound,
                vars: sym.args.clone(),
                integrals: Vec::new(),
                terms: 1,
            };
            let info = self.expr(value, &mut scope);
            self.field_info.insert(name, info);
        }
        // A recursive field has no meaningful summary; assume it depends on time so that its
        // uses do not cascade into derivative errors.
        for name in recursive {
            self.field_info.insert(
                name,
                Info {
                    time: true,
                    ..Info::default()
                },
            );
        }
    }

    fn visit_field(
        &mut self,
        name: &str,
        deps: &BTreeMap<String, Vec<(String, Span)>>,
        colour: &mut BTreeMap<String, u8>,
        order: &mut Vec<String>,
        recursive: &mut BTreeSet<String>,
        depth: usize,
    ) {
        if colour.contains_key(name) {
            return;
        }
        if depth > MAX_DEPTH {
            // Substituting fields this deep would overflow later passes; treat the chain
            // like a recursive one so that its uses do not cascade.
            let span = self
                .symbols
                .get(name)
                .map_or_else(Span::default, |s| s.span);
            self.diags
                .push(crate::diagnostics::messages::too_deep(MAX_DEPTH, span));
            recursive.insert(name.to_string());
            colour.insert(name.to_string(), 2);
            return;
        }
        colour.insert(name.to_string(), 1);
        for (dep, span) in deps.get(name).into_iter().flatten() {
            match colour.get(dep.as_str()) {
                Some(1) => {
                    // A cycle: name → … → dep → … → name.
                    recursive.insert(dep.clone());
                    recursive.insert(name.to_string());
                    let decl = self.symbols.get(dep).map_or(*span, |s| s.span);
                    self.diags
                        .push(msg::recursive_field(name, dep, *span, decl));
                }
                Some(_) => {
                    if recursive.contains(dep) {
                        recursive.insert(name.to_string());
                    }
                }
                None => {
                    self.visit_field(dep, deps, colour, order, recursive, depth + 1);
                    if recursive.contains(dep) {
                        recursive.insert(name.to_string());
                    }
                }
            }
        }
        colour.insert(name.to_string(), 2);
        order.push(name.to_string());
    }

    // ---- statements --------------------------------------------------------------------

    fn check_statements(&mut self) {
        let model = self.model;
        for item in &model.items {
            match item {
                Item::Kinetic { value, .. } | Item::Potential { value, .. } => {
                    let site = if matches!(item, Item::Kinetic { .. }) {
                        Site::Kinetic
                    } else {
                        Site::Potential
                    };
                    let mut scope = Scope {
                        site,
                        bound: Vec::new(),
                        vars: Vec::new(),
                        integrals: Vec::new(),
                        terms: 1,
                    };
                    self.expr(value, &mut scope);
                }
                Item::Force { target, value, .. } => {
                    let bound = self.force_target(target);
                    let mut scope = Scope {
                        site: Site::Force,
                        bound,
                        vars: Vec::new(),
                        integrals: Vec::new(),
                        terms: 1,
                    };
                    self.expr(value, &mut scope);
                }
                Item::Constraint { indices, value, .. } => {
                    let bound = indices
                        .iter()
                        .filter_map(|i| Some((i.name.clone(), *self.indices.get(&i.name)?)))
                        .collect();
                    let mut scope = Scope {
                        site: Site::Constraint,
                        bound,
                        vars: Vec::new(),
                        integrals: Vec::new(),
                        terms: 1,
                    };
                    self.expr(value, &mut scope);
                }
                _ => {}
            }
        }
    }

    /// Checks the target of a `force` and returns the indices it binds.
    fn force_target(&mut self, target: &Expr) -> Vec<(String, IndexRange)> {
        let ExprKind::Name { name, indices } = &target.kind else {
            return Vec::new();
        };
        let Some(sym) = self.symbols.get(&name.name).cloned() else {
            let coords = self.coord_names();
            let s = nearest(&name.name, coords.iter().map(String::as_str));
            self.diags
                .push(msg::unknown_name(name, s.map(str::to_string)));
            return Vec::new();
        };
        if !matches!(sym.kind, SymbolKind::Coord) {
            self.diags
                .push(msg::force_target(name, kind_name(&sym.kind), sym.span));
            return Vec::new();
        }
        if indices.len() != sym.indices.len() {
            self.diags.push(msg::index_count(target.span, &sym));
            return Vec::new();
        }
        let mut bound: Vec<(String, IndexRange)> = Vec::new();
        for (k, ix) in indices.iter().enumerate() {
            let declared = self.indices.get(&sym.indices[k]).copied();
            match &ix.kind {
                ExprKind::Name {
                    name: iname,
                    indices: sub,
                } if sub.is_empty() && self.index_decls.contains_key(&iname.name) => {
                    if bound.iter().any(|(b, _)| b == &iname.name) {
                        self.diags.push(msg::rebound_index(iname));
                        continue;
                    }
                    if let (Some(r), Some(d)) = (self.indices.get(&iname.name).copied(), declared) {
                        if r.lo < d.lo || r.hi > d.hi {
                            self.diags.push(msg::index_range_mismatch(
                                ix.span,
                                &iname.name,
                                (r.lo, r.hi),
                                &sym,
                                k,
                                (d.lo, d.hi),
                            ));
                        }
                        bound.push((iname.name.clone(), r));
                    }
                }
                _ => self.index_literal(ix, &sym, k, declared),
            }
        }
        bound
    }

    fn coord_names(&self) -> Vec<String> {
        self.symbols
            .values()
            .filter(|s| matches!(s.kind, SymbolKind::Coord))
            .map(|s| s.name.clone())
            .collect()
    }

    /// An index position filled with something other than an index name: it must be an
    /// integer literal within the declared range.
    fn index_literal(&mut self, ix: &Expr, sym: &Symbol, k: usize, declared: Option<IndexRange>) {
        let value = match &ix.kind {
            ExprKind::Number { numer, denom } if denom == "1" => numer.parse::<i64>().ok(),
            ExprKind::Neg(inner) => match &inner.kind {
                ExprKind::Number { numer, denom } if denom == "1" => {
                    numer.parse::<i64>().ok().map(|v| -v)
                }
                _ => None,
            },
            _ => None,
        };
        match (value, declared) {
            (Some(v), Some(d)) => {
                if v < d.lo || v > d.hi {
                    self.diags
                        .push(msg::index_out_of_range(ix.span, v, sym, k, (d.lo, d.hi)));
                }
            }
            (Some(_), None) => {}
            (None, _) => {
                let is_const = bare_name(ix).is_some_and(|n| self.consts.contains_key(&n.name));
                self.diags.push(msg::bad_index(ix.span, is_const));
            }
        }
    }

    /// Indices of a use of `sym`: the count, then each position.
    fn use_indices(&mut self, span: Span, sym: &Symbol, used: &[Expr], scope: &mut Scope<'a>) {
        if used.len() != sym.indices.len() {
            self.diags.push(msg::index_count(span, sym));
            return;
        }
        for (k, ix) in used.iter().enumerate() {
            let declared = self.indices.get(&sym.indices[k]).copied();
            match bare_name(ix) {
                Some(n) if self.index_decls.contains_key(&n.name) => {
                    match scope.bound.iter().rev().find(|(b, _)| b == &n.name) {
                        Some((_, r)) => {
                            if let Some(d) = declared {
                                if r.lo < d.lo || r.hi > d.hi {
                                    self.diags.push(msg::index_range_mismatch(
                                        ix.span,
                                        &n.name,
                                        (r.lo, r.hi),
                                        sym,
                                        k,
                                        (d.lo, d.hi),
                                    ));
                                }
                            }
                        }
                        None => self.unbound(n, scope),
                    }
                }
                _ => self.index_literal(ix, sym, k, declared),
            }
        }
    }

    fn unbound(&mut self, n: &Ident, scope: &Scope<'a>) {
        let d = match scope.site {
            Site::Kinetic => msg::not_scalar(n, "the kinetic energy"),
            Site::Potential => msg::not_scalar(n, "the potential energy"),
            Site::Force => msg::unbound_index(
                n,
                "a force",
                "bind it in the target, as in `force delta[i, j] = …`, or sum over it with `sum(i, …)`",
            ),
            Site::Field => msg::unbound_index(
                n,
                "this field",
                "add it to the field's indices, as in `field W[i](x) = …`, or sum over it with `sum(i, …)`",
            ),
            Site::Constraint => msg::unbound_index(
                n,
                "a constraint",
                "bind it in the constraint's name, as in `constraint loop_x[i] = …`, or sum over it with `sum(i, …)`",
            ),
        };
        self.diags.push(d);
    }

    /// Whether the scope integrates over (or, in a field, is a function of) `var`.
    fn in_var(scope: &Scope<'a>, var: &str) -> bool {
        scope.vars.iter().any(|v| v == var)
    }

    /// Checks an expression in its scope; returns what it depends on.
    fn expr(&mut self, e: &'a Expr, scope: &mut Scope<'a>) -> Info {
        match &e.kind {
            ExprKind::Number { .. } => Info::default(),
            ExprKind::Neg(x) => self.expr(x, scope),
            ExprKind::Binary(BinOp::Pow, a, b) => {
                let info = self.expr(a, scope);
                let mut v = Vec::new();
                self.exact(b, &mut v, "an exponent");
                info
            }
            ExprKind::Binary(_, a, b) => {
                let x = self.expr(a, scope);
                let y = self.expr(b, scope);
                x.merge(y)
            }
            ExprKind::Name { name, indices } => self.name_use(e, name, indices, scope),
            ExprKind::Call {
                func,
                indices,
                args,
            } => self.call(e, func, indices, args, scope),
        }
    }

    fn name_use(
        &mut self,
        e: &Expr,
        name: &Ident,
        indices: &'a [Expr],
        scope: &mut Scope<'a>,
    ) -> Info {
        let n = name.name.as_str();
        if n == TIME {
            if !indices.is_empty() {
                self.diags.push(msg::indexed_scalar(e.span, "the time `t`"));
            }
            return Info {
                time: true,
                ..Info::default()
            };
        }
        if self.index_decls.contains_key(n) {
            self.diags.push(msg::index_as_value(name));
            return Info::default();
        }
        if self.consts.contains_key(n) {
            if !indices.is_empty() {
                self.diags
                    .push(msg::indexed_scalar(e.span, &format!("the constant `{n}`")));
            }
            return Info::default();
        }
        let Some(sym) = self.symbols.get(n).cloned() else {
            let s = self.suggest(n);
            self.diags.push(msg::unknown_name(name, s));
            return Info::default();
        };
        match &sym.kind {
            SymbolKind::Param | SymbolKind::Coord | SymbolKind::Prescribed => {
                self.use_indices(e.span, &sym, indices, scope);
                Info {
                    time: !matches!(sym.kind, SymbolKind::Param),
                    ..Info::default()
                }
            }
            SymbolKind::Basis { .. } => {
                self.diags.push(msg::function_without_args(e.span, &sym));
                Info::default()
            }
            SymbolKind::Field { .. } if !sym.args.is_empty() => {
                self.diags.push(msg::function_without_args(e.span, &sym));
                self.field_info.get(n).cloned().unwrap_or_default()
            }
            SymbolKind::Field { .. } => {
                self.use_indices(e.span, &sym, indices, scope);
                self.field_use(n, e.span, scope)
            }
            SymbolKind::Input => {
                self.use_indices(e.span, &sym, indices, scope);
                if scope.site != Site::Force {
                    self.diags.push(msg::input_outside_force(name, sym.span));
                }
                Info {
                    input: true,
                    ..Info::default()
                }
            }
            SymbolKind::Constraint => {
                self.diags.push(msg::constraint_as_value(name, sym.span));
                Info::default()
            }
            SymbolKind::Var { .. } => {
                if !indices.is_empty() {
                    self.diags
                        .push(msg::indexed_scalar(e.span, &format!("the variable `{n}`")));
                }
                if !Self::in_var(scope, n) {
                    self.diags.push(msg::var_outside_integral(name));
                }
                Info::default()
            }
        }
    }

    /// What a use of the field `n` depends on; a field with a velocity in it is reported
    /// when used in a constraint.
    fn field_use(&mut self, n: &str, span: Span, scope: &Scope<'a>) -> Info {
        let info = self.field_info.get(n).cloned().unwrap_or_default();
        if scope.site == Site::Constraint && info.velocity {
            let decl = self.symbols.get(n).map(|s| s.span);
            self.diags.push(msg::non_holonomic(span, decl));
        }
        info
    }

    fn suggest(&self, n: &str) -> Option<String> {
        let mut names: Vec<&str> = self.first.keys().map(String::as_str).collect();
        names.push(TIME);
        names.sort_unstable();
        nearest(n, names).map(str::to_string)
    }

    fn arity(
        &mut self,
        e: &Expr,
        func: &Ident,
        args: &[Expr],
        expected: &[usize],
        usage: &str,
    ) -> bool {
        if expected.contains(&args.len()) {
            true
        } else {
            self.diags
                .push(msg::arity(e.span, &func.name, args.len(), usage));
            false
        }
    }

    /// A basis variable named by the argument `v` of `diff` or `integral`.
    fn var_arg(&mut self, v: &Expr, what: &str) -> Option<String> {
        let Some(id) = bare_name(v) else {
            self.diags
                .push(msg::not_a_var(v.span, what, None, self.var_names()));
            return None;
        };
        match self.symbols.get(&id.name).map(|s| &s.kind) {
            Some(SymbolKind::Var { .. }) => Some(id.name.clone()),
            _ => {
                let hint = (id.name == TIME).then_some("for a time derivative write `der(e)`");
                self.diags
                    .push(msg::not_a_var(v.span, what, hint, self.var_names()));
                None
            }
        }
    }

    fn call(
        &mut self,
        e: &'a Expr,
        func: &Ident,
        indices: &'a [Expr],
        args: &'a [Expr],
        scope: &mut Scope<'a>,
    ) -> Info {
        let f = func.name.as_str();
        // Builtins cannot be declared (that is reported at the declaration), so a builtin
        // name always means the builtin here.
        let builtin = MATH_FUNCTIONS.contains(&f) || SPECIAL_FUNCTIONS.contains(&f);
        let declared = if builtin {
            None
        } else {
            self.symbols.get(f).cloned()
        };
        if builtin && !indices.is_empty() {
            self.diags.push(msg::indexed_scalar(
                indices[0].span.to(indices[indices.len() - 1].span),
                &format!("the builtin `{f}`"),
            ));
        }
        // `dx(e)`: sugar for `diff(e, x)` when `x` is a basis variable and `dx` is not declared.
        let sugar_var = if declared.is_none() && !builtin {
            f.strip_prefix('d').filter(|v| {
                matches!(
                    self.symbols.get(*v).map(|s| &s.kind),
                    Some(SymbolKind::Var { .. })
                )
            })
        } else {
            None
        };
        if let Some(var) = sugar_var {
            let var = var.to_string();
            if !self.arity(
                e,
                func,
                args,
                &[1],
                &format!("`{f}(e)`, the derivative ∂e/∂{var}"),
            ) {
                return self.args_info(args, scope);
            }
            return self.spatial(e, &args[0], &var, scope);
        }
        if builtin {
            return match f {
                "der" => {
                    if !self.arity(e, func, args, &[1, 2], "`der(e)` or `der(e, n)`") {
                        return self.args_info(args, scope);
                    }
                    if let Some(n) = args.get(1) {
                        let ok = matches!(&n.kind, ExprKind::Number { numer, denom }
                            if denom == "1" && numer.parse::<u32>().is_ok_and(|v| (1..=16).contains(&v)));
                        if !ok {
                            self.diags.push(msg::derivative_order(n.span));
                        }
                    }
                    let info = self.expr(&args[0], scope);
                    if scope.site == Site::Constraint {
                        self.diags.push(msg::non_holonomic(e.span, None));
                    } else if info.input {
                        self.diags.push(msg::input_derivative(args[0].span));
                    } else if !info.time {
                        self.diags.push(msg::constant_derivative(args[0].span));
                    }
                    Info {
                        time: true,
                        velocity: true,
                        ..info
                    }
                }
                "diff" => {
                    if !self.arity(e, func, args, &[2], "`diff(e, x)`, the derivative ∂e/∂x") {
                        // The arguments' roles are unknown: checking them would only cascade.
                        return Info::default();
                    }
                    match self.var_arg(&args[1], "`diff`") {
                        Some(var) => self.spatial(e, &args[0], &var, scope),
                        None => self.expr(&args[0], scope),
                    }
                }
                "integral" => self.integral(e, func, args, scope),
                "sum" => self.sum(e, func, args, scope),
                _ => {
                    self.arity(e, func, args, &[1], &format!("`{f}(e)`"));
                    self.args_info(args, scope)
                }
            };
        }
        let Some(sym) = declared else {
            let mut names: Vec<&str> = MATH_FUNCTIONS
                .iter()
                .chain(SPECIAL_FUNCTIONS)
                .copied()
                .collect();
            for s in self.symbols.values() {
                if matches!(s.kind, SymbolKind::Basis { .. } | SymbolKind::Field { .. }) {
                    names.push(&s.name);
                }
            }
            names.sort_unstable();
            let s = nearest(f, names).map(str::to_string);
            let vars = self.var_names();
            self.diags.push(msg::unknown_function(func, s, &vars));
            return self.args_info(args, scope);
        };
        match &sym.kind {
            SymbolKind::Basis { var } => {
                self.use_indices(e.span, &sym, indices, scope);
                self.function_args(e, &sym, args, std::slice::from_ref(var), scope);
                Info {
                    bases: BTreeSet::from([var.clone()]),
                    ..Info::default()
                }
            }
            SymbolKind::Field { .. } if !sym.args.is_empty() => {
                self.use_indices(e.span, &sym, indices, scope);
                let vars = sym.args.clone();
                self.function_args(e, &sym, args, &vars, scope);
                self.field_use(f, e.span, scope)
            }
            _ => {
                self.diags
                    .push(msg::not_a_function(func, &sym, kind_name(&sym.kind)));
                self.args_info(args, scope)
            }
        }
    }

    fn args_info(&mut self, args: &'a [Expr], scope: &mut Scope<'a>) -> Info {
        let mut info = Info::default();
        for a in args {
            info = info.merge(self.expr(a, scope));
        }
        info
    }

    /// The arguments of a basis or field call must be exactly its variables, and the call
    /// must sit inside integrals over them.
    fn function_args(
        &mut self,
        e: &Expr,
        sym: &Symbol,
        args: &[Expr],
        vars: &[String],
        scope: &Scope<'a>,
    ) {
        let ok = args.len() == vars.len()
            && args
                .iter()
                .zip(vars)
                .all(|(a, v)| bare_name(a).is_some_and(|n| &n.name == v));
        if !ok {
            self.diags.push(msg::basis_argument(e.span, sym, vars));
            return;
        }
        for (a, v) in args.iter().zip(vars) {
            if !Self::in_var(scope, v) {
                self.diags
                    .push(msg::basis_outside_integral(a.span, &sym.name, v));
            }
        }
    }

    fn spatial(&mut self, e: &Expr, body: &'a Expr, var: &str, scope: &mut Scope<'a>) -> Info {
        if !Self::in_var(scope, var) {
            self.diags
                .push(msg::derivative_outside_integral(e.span, var));
        }
        self.expr(body, scope)
    }

    fn integral(
        &mut self,
        e: &'a Expr,
        func: &Ident,
        args: &'a [Expr],
        scope: &mut Scope<'a>,
    ) -> Info {
        if !self.arity(
            e,
            func,
            args,
            &[4],
            "`integral(x, a, b, e)`, the integral of e over x from a to b",
        ) {
            // The arguments' roles are unknown: checking them would only cascade.
            return Info::default();
        }
        let (lo, hi, body) = (&args[1], &args[2], &args[3]);
        self.check_bound_expr(lo, "an integral bound");
        self.check_bound_expr(hi, "an integral bound");
        let Some(var) = self.var_arg(&args[0], "`integral`") else {
            return self.expr(body, scope);
        };
        if scope.integrals.iter().any(|(v, _, _)| v == &var) {
            self.diags.push(msg::nested_integral(args[0].span, &var));
        }
        scope.integrals.push((var.clone(), lo, hi));
        scope.vars.push(var.clone());
        let mut info = self.expr(body, scope);
        scope.vars.pop();
        scope.integrals.pop();
        if info.bases.contains(&var) {
            if let Some(Symbol {
                kind: SymbolKind::Var { lo: vlo, hi: vhi },
                span,
                ..
            }) = self.symbols.get(&var).cloned()
            {
                if !self.same_value(lo, &vlo) || !self.same_value(hi, &vhi) {
                    self.diags.push(msg::integral_interval(
                        lo.span.to(hi.span),
                        &var,
                        &vlo,
                        &vhi,
                        span,
                    ));
                }
            }
        }
        info.bases.remove(&var);
        info
    }

    /// Two bounds are the same if they are written the same or are equal exact numbers.
    fn same_value(&mut self, a: &Expr, b: &Expr) -> bool {
        if same(a, b) {
            return true;
        }
        let mut quiet = Pass {
            model: self.model,
            opts: self.opts,
            diags: Diagnostics::new(),
            first: BTreeMap::new(),
            consts: self.consts.clone(),
            const_values: self.const_values.clone(),
            index_decls: BTreeMap::new(),
            indices: BTreeMap::new(),
            symbols: BTreeMap::new(),
            field_info: BTreeMap::new(),
        };
        let mut v = Vec::new();
        let x = quiet.exact(a, &mut v, "");
        let y = quiet.exact(b, &mut v, "");
        matches!((x, y), (Some(x), Some(y)) if x == y)
    }

    fn sum(&mut self, e: &'a Expr, func: &Ident, args: &'a [Expr], scope: &mut Scope<'a>) -> Info {
        if !self.arity(
            e,
            func,
            args,
            &[2],
            "`sum(i, e)`, the sum of e over the range of the index i",
        ) {
            // The arguments' roles are unknown: checking them would only cascade.
            return Info::default();
        }
        let body = &args[1];
        let index = bare_name(&args[0]).filter(|n| self.index_decls.contains_key(&n.name));
        let Some(index) = index else {
            let what = bare_name(&args[0]).and_then(|n| {
                self.symbols
                    .get(&n.name)
                    .map(|s| kind_name(&s.kind))
                    .or_else(|| self.consts.contains_key(&n.name).then_some("a constant"))
            });
            let s = bare_name(&args[0])
                .and_then(|n| nearest(&n.name, self.index_decls.keys().map(String::as_str)));
            self.diags.push(msg::not_an_index(args[0].span, what, s));
            return self.expr(body, scope);
        };
        if scope.bound.iter().any(|(b, _)| b == &index.name) {
            self.diags.push(msg::rebound_index(index));
            return self.expr(body, scope);
        }
        let Some(range) = self.indices.get(&index.name).copied() else {
            // The range itself is in error (already reported).
            return self.expr(body, scope);
        };
        let size = (i128::from(range.hi) - i128::from(range.lo) + 1) as u128;
        let outer = scope.terms;
        scope.terms = scope.terms.saturating_mul(size);
        if scope.terms > self.opts.max_instances as u128 && outer <= self.opts.max_instances as u128
        {
            self.diags.push(msg::too_many_instances(
                e.span,
                scope.terms,
                self.opts.max_instances,
                "these nested sums unroll to",
            ));
        }
        scope.bound.push((index.name.clone(), range));
        let info = self.expr(body, scope);
        scope.bound.pop();
        scope.terms = outer;
        info
    }
}
