//! Lowering: the checked model becomes symbolic expressions — the kinetic energy T, the
//! potential energy V and the generalized forces Q — over numbered parameters, coordinates,
//! prescribed functions, basis functions and integrals.
//!
//! `sum` is unrolled, indices instantiated, fields substituted (with their arguments),
//! `der` becomes the total time derivative, `diff`/`dx` the partial derivative, constants
//! exact rationals. Parameters, coordinates and prescribed coordinates are numbered in
//! declaration order, indexed ones row-major (`delta[1,1], delta[1,2], …, delta[2,1]`), with
//! flat, Rust-safe names (`delta_1_2`).

use std::collections::BTreeMap;
use std::rc::Rc;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};

use crate::check::{Checked, IndexRange, SymbolKind};
use crate::diagnostics::{Diagnostic, messages};
use crate::sym::{Atom, Ctx, ExprId, Func, Name, Options};
use crate::syntax::ast::{self, BinOp, Expr, ExprKind, Span};
use crate::tables::TableEntry;

/// The model as expressions, before Lagrange's equations.
#[derive(Clone, Debug)]
pub struct Lowered {
    /// The arena (its `names` are filled for printing).
    pub ctx: Ctx,
    /// Model name.
    pub name: String,
    /// Model description.
    pub description: Option<String>,
    /// Parameters, numbered as `Atom::Param`.
    pub params: Vec<TableEntry>,
    /// Coordinates, numbered as `Atom::Coord`.
    pub coords: Vec<TableEntry>,
    /// Prescribed coordinates, numbered as `Atom::Prescribed`.
    pub prescribed: Vec<TableEntry>,
    /// Basis families, by family number.
    pub bases: Vec<TableEntry>,
    /// Inputs, numbered as `Atom::Input`.
    pub inputs: Vec<TableEntry>,
    /// The holonomic constraints φ = 0, one per instance, in statement order (indexed ones
    /// row-major), each with the flat name (`loop_x_1`) and where it is written.
    pub constraints: Vec<(TableEntry, ExprId, Span)>,
    /// The kinetic energy as written (integrals not yet linearised).
    pub kinetic: ExprId,
    /// The potential energy as written (0 if the model has none).
    pub potential: ExprId,
    /// The generalized force on each coordinate (0 if none).
    pub forces: Vec<ExprId>,
    /// Where the force on each coordinate is written (its first `force` statement; the
    /// kinetic energy's span if none), for diagnostics.
    pub force_spans: Vec<Span>,
    /// Where the kinetic energy is defined, for diagnostics.
    pub kinetic_span: Span,
    /// Where the potential energy is defined.
    pub potential_span: Span,
}

/// Which table a declared name lives in, with its first atom number and index ranges.
#[derive(Clone, Debug)]
struct Table {
    kind: TableKind,
    first: u32,
    dims: Vec<(String, IndexRange)>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TableKind {
    Param,
    Coord,
    Prescribed,
    Input,
}

/// Bindings in scope while lowering an expression.
#[derive(Clone, Debug, Default)]
struct Env {
    /// Index names bound to values (by `sum`, by a force target, by a field's indices).
    idx: BTreeMap<String, i64>,
    /// Names bound to expressions (integration variables, field arguments).
    vars: BTreeMap<String, ExprId>,
}

/// Internal results carry boxed diagnostics (they are large; errors are rare).
type Res<T> = Result<T, Box<Diagnostic>>;

/// A lowering error of a kind the checking pass normally rules out (see
/// [`messages::lowering`]).
fn err(code: &'static str, message: String, span: Span, label: &str) -> Box<Diagnostic> {
    Box::new(messages::lowering(code, message, span, label))
}

struct Lowerer<'a> {
    checked: &'a Checked,
    ctx: Ctx,
    /// Shared, so that a lookup does not copy the index names.
    tables: BTreeMap<String, Rc<Table>>,
    vars: BTreeMap<String, u32>,
    families: BTreeMap<String, u32>,
    depth: usize,
}

/// The documentation string of one instance of an indexed declaration: each `{name}` of one
/// of its indices is replaced by that instance's value (`"force on u_{i}"` documents `F[2]`
/// as `"force on u_2"`). Any other brace is left as written: doc strings are free text.
fn fill_indices(doc: &str, dims: &[(String, IndexRange)], values: &[i64]) -> String {
    let mut out = doc.to_string();
    for ((name, _), v) in dims.iter().zip(values) {
        out = out.replace(&format!("{{{name}}}"), &v.to_string());
    }
    out
}

fn product(dims: &[(String, IndexRange)]) -> Vec<Vec<i64>> {
    let mut out: Vec<Vec<i64>> = vec![Vec::new()];
    for (_, r) in dims {
        let mut next = Vec::new();
        for p in &out {
            for v in r.lo..=r.hi {
                let mut q = p.clone();
                q.push(v);
                next.push(q);
            }
        }
        out = next;
    }
    out
}

/// The model's tables, in declaration order.
struct Tables {
    params: Vec<TableEntry>,
    coords: Vec<TableEntry>,
    prescribed: Vec<TableEntry>,
    bases: Vec<TableEntry>,
    inputs: Vec<TableEntry>,
}

/// A lowerer with every declared name numbered, and the tables it numbered them in.
fn declare<'a>(
    checked: &'a Checked,
    opts: &Options,
) -> Result<(Lowerer<'a>, Tables), Vec<Diagnostic>> {
    let mut lw = Lowerer {
        checked,
        ctx: Ctx::with_options(opts),
        tables: BTreeMap::new(),
        vars: BTreeMap::new(),
        families: BTreeMap::new(),
        depth: 0,
    };
    let mut errors = Vec::new();
    let (mut params, mut coords, mut prescribed, mut bases, mut inputs) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for item in &checked.ast.items {
        let (decls, kind, list) = match item {
            ast::Item::Param(d) => (d, TableKind::Param, &mut params),
            ast::Item::Coord(d) => (d, TableKind::Coord, &mut coords),
            ast::Item::Prescribed(d) => (d, TableKind::Prescribed, &mut prescribed),
            ast::Item::Input(d) => (d, TableKind::Input, &mut inputs),
            ast::Item::Basis { decls, var, .. } => {
                let next = lw.vars.len() as u32;
                let v = *lw.vars.entry(var.name.clone()).or_insert(next);
                if v == next {
                    lw.ctx.names.vars.push(var.name.clone());
                }
                for d in decls {
                    let fam = bases.len() as u32;
                    lw.families.insert(d.name.name.clone(), fam);
                    lw.ctx.names.bases.push(d.name.name.clone());
                    bases.push(TableEntry {
                        name: d.name.name.clone(),
                        base: d.name.name.clone(),
                        indices: Vec::new(),
                        unit: d.unit.as_ref().map(|u| u.text.clone()),
                        doc: d.doc.clone(),
                    });
                }
                continue;
            }
            _ => continue,
        };
        for d in decls {
            let mut dims = Vec::new();
            for i in &d.indices {
                match checked.indices.get(&i.name) {
                    Some(r) => dims.push((i.name.clone(), *r)),
                    None => errors.push(*err(
                        "unknown-name",
                        format!("`{}` is not a declared index", i.name),
                        i.span,
                        "unknown index",
                    )),
                }
            }
            let first = list.len() as u32;
            for ix in product(&dims) {
                let name = Name::new(&d.name.name, &ix);
                list.push(TableEntry {
                    name: name.flat.clone(),
                    base: d.name.name.clone(),
                    unit: d.unit.as_ref().map(|u| u.text.clone()),
                    doc: d.doc.as_deref().map(|t| fill_indices(t, &dims, &ix)),
                    indices: ix,
                });
                let names = &mut lw.ctx.names;
                match kind {
                    TableKind::Param => names.params.push(name),
                    TableKind::Coord => names.coords.push(name),
                    TableKind::Prescribed => names.prescribed.push(name),
                    TableKind::Input => names.inputs.push(name),
                }
            }
            lw.tables
                .insert(d.name.name.clone(), Rc::new(Table { kind, first, dims }));
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok((
        lw,
        Tables {
            params,
            coords,
            prescribed,
            bases,
            inputs,
        },
    ))
}

/// Lowers a checked model to T, V and Q.
pub fn lower(checked: &Checked, opts: &Options) -> Result<Lowered, Vec<Diagnostic>> {
    let (mut lw, tables) = declare(checked, opts)?;
    let Tables {
        params,
        coords,
        prescribed,
        bases,
        inputs,
    } = tables;
    let mut constraints = Vec::new();
    let mut errors = Vec::new();
    let mut kinetic = None;
    let mut potential = None;
    let mut forces = vec![lw.ctx.zero(); coords.len()];
    let mut force_spans: Vec<Option<Span>> = vec![None; coords.len()];
    let env = Env::default();
    for item in &checked.ast.items {
        match item {
            ast::Item::Kinetic { value, span } => match lw.expr(value, &env) {
                Ok(t) => kinetic = Some((t, *span)),
                Err(e) => errors.push(*e),
            },
            ast::Item::Potential { value, span } => match lw.expr(value, &env) {
                Ok(v) => potential = Some((v, *span)),
                Err(e) => errors.push(*e),
            },
            ast::Item::Force {
                target,
                value,
                span,
            } => {
                if let Err(e) = lw.force(target, value, *span, &mut forces, &mut force_spans) {
                    errors.push(*e);
                }
            }
            ast::Item::Constraint {
                name,
                indices,
                value,
                span,
            } => {
                if let Err(e) = lw.constraint(name, indices, value, *span, &mut constraints) {
                    errors.push(*e);
                }
            }
            _ => {}
        }
    }
    let Some((kinetic, kinetic_span)) = kinetic else {
        if errors.is_empty() {
            errors.push(messages::missing_kinetic(&checked.ast.name));
        }
        return Err(errors);
    };
    if !errors.is_empty() {
        return Err(errors);
    }
    let (potential, potential_span) = potential.unwrap_or((lw.ctx.zero(), kinetic_span));
    let force_spans = force_spans
        .into_iter()
        .map(|s| s.unwrap_or(kinetic_span))
        .collect();
    Ok(Lowered {
        ctx: lw.ctx,
        name: checked.ast.name.name.clone(),
        description: checked.ast.description.clone(),
        params,
        coords,
        prescribed,
        bases,
        inputs,
        constraints,
        kinetic,
        potential,
        forces,
        force_spans,
        kinetic_span,
        potential_span,
    })
}

/// Narrows each `too-large` diagnostic that points at a whole energy or force statement to
/// the smallest sub-expression that exceeds the limit by itself: the part to simplify.
/// Runs only on the error path (it lowers and expands the statement's parts again).
pub fn pinpoint(checked: &Checked, opts: &Options, diags: Vec<Diagnostic>) -> Vec<Diagnostic> {
    let Ok((mut lw, _)) = declare(checked, opts) else {
        return diags;
    };
    diags
        .into_iter()
        .map(|mut d| {
            let value = checked.ast.items.iter().find_map(|item| match item {
                ast::Item::Kinetic { value, span }
                | ast::Item::Potential { value, span }
                | ast::Item::Force { value, span, .. }
                    if *span == d.span =>
                {
                    Some(value)
                }
                _ => None,
            });
            if d.code == "too-large"
                && let Some(value) = value
            {
                d.span = lw.narrow(value);
            }
            d
        })
        .collect()
}

impl Lowerer<'_> {
    /// The smallest sub-expression of `e` (free of unbound indices) whose expansion exceeds
    /// the size limit on its own, or `e` itself.
    fn narrow(&mut self, e: &Expr) -> Span {
        let children: Vec<&Expr> = match &e.kind {
            ExprKind::Neg(a) => vec![a],
            ExprKind::Binary(_, a, b) => vec![a, b],
            ExprKind::Call { args, .. } => args.iter().collect(),
            ExprKind::Number { .. } | ExprKind::Name { .. } => Vec::new(),
        };
        for c in children {
            if self.too_large(c) {
                return self.narrow(c);
            }
        }
        e.span
    }

    /// Whether `e`, lowered alone, exceeds the size limit when linearised and expanded.
    fn too_large(&mut self, e: &Expr) -> bool {
        let Ok(x) = self.expr(e, &Env::default()) else {
            return false;
        };
        let mut lin = crate::sym::Linearizer::default();
        matches!(
            lin.linearize(&mut self.ctx, x),
            Err(crate::sym::SymError::TooLarge { .. })
        )
    }

    fn force(
        &mut self,
        target: &Expr,
        value: &Expr,
        span: Span,
        forces: &mut [ExprId],
        spans: &mut [Option<Span>],
    ) -> Res<()> {
        let (name, indices) = match &target.kind {
            ExprKind::Name { name, indices } => (name, indices),
            _ => {
                return Err(err(
                    "force-target",
                    "the target of `force` must be a coordinate, like `q` or `delta[i, j]`".into(),
                    target.span,
                    "not a coordinate",
                ));
            }
        };
        let table = match self.tables.get(&name.name) {
            Some(t) if t.kind == TableKind::Coord => t.clone(),
            _ => {
                return Err(err(
                    "force-target",
                    format!("`{}` is not a generalized coordinate", name.name),
                    name.span,
                    "a force acts on a coordinate",
                ));
            }
        };
        // Free index names in the target range over their declared ranges.
        let mut free: Vec<(String, IndexRange)> = Vec::new();
        for ix in indices {
            if let ExprKind::Name { name, indices } = &ix.kind
                && indices.is_empty()
                && let Some(r) = self.checked.indices.get(&name.name)
                && !free.iter().any(|(n, _)| n == &name.name)
            {
                free.push((name.name.clone(), *r));
            }
        }
        for vals in product(&free) {
            let mut env = Env::default();
            for ((n, _), v) in free.iter().zip(vals) {
                env.idx.insert(n.clone(), v);
            }
            let k = self.table_index(&table, &name.name, indices, &env, target.span)?;
            let f = self.expr(value, &env)?;
            forces[k as usize] = self.ctx.add2(forces[k as usize], f);
            spans[k as usize].get_or_insert(span);
        }
        Ok(())
    }

    /// The instances of `constraint name[i, …] = value`: one expression per value of the
    /// index names, row-major.
    fn constraint(
        &mut self,
        name: &ast::Ident,
        indices: &[ast::Ident],
        value: &Expr,
        span: Span,
        out: &mut Vec<(TableEntry, ExprId, Span)>,
    ) -> Res<()> {
        let mut dims = Vec::new();
        for i in indices {
            match self.checked.indices.get(&i.name) {
                Some(r) => dims.push((i.name.clone(), *r)),
                None => return Err(self.unknown(&i.name, i.span)),
            }
        }
        for vals in product(&dims) {
            let mut env = Env::default();
            for ((n, _), v) in dims.iter().zip(&vals) {
                env.idx.insert(n.clone(), *v);
            }
            let phi = self.expr(value, &env)?;
            let flat = Name::new(&name.name, &vals);
            out.push((
                TableEntry {
                    name: flat.flat,
                    base: name.name.clone(),
                    indices: vals,
                    unit: None,
                    doc: None,
                },
                phi,
                span,
            ));
        }
        Ok(())
    }

    /// The atom number of `name[indices]` in its table.
    fn table_index(
        &mut self,
        table: &Table,
        name: &str,
        indices: &[Expr],
        env: &Env,
        span: Span,
    ) -> Res<u32> {
        if indices.len() != table.dims.len() {
            return Err(err(
                "bad-index",
                format!(
                    "`{name}` takes {} index(es), but {} were given",
                    table.dims.len(),
                    indices.len()
                ),
                span,
                "wrong number of indices",
            ));
        }
        let mut offset: i64 = 0;
        for (ix, (iname, r)) in indices.iter().zip(&table.dims) {
            let v = self.int_value(ix, env)?;
            if v < r.lo || v > r.hi {
                return Err(err(
                    "bad-index",
                    format!(
                        "index value {v} of `{name}` is outside the range {}..{} of `{iname}`",
                        r.lo, r.hi
                    ),
                    ix.span,
                    "out of range",
                ));
            }
            offset = offset * (r.hi - r.lo + 1) + (v - r.lo);
        }
        Ok(table.first + offset as u32)
    }

    /// The integer value of an index expression (`j`, `2`, `j + 1`).
    fn int_value(&mut self, e: &Expr, env: &Env) -> Res<i64> {
        let x = self.expr(e, env)?;
        match self.ctx.as_num(x) {
            Some(r) if r.is_integer() => r.to_integer().to_i64().ok_or_else(|| {
                err(
                    "bad-index",
                    "index value too large".into(),
                    e.span,
                    "too large",
                )
            }),
            _ => Err(err(
                "bad-index",
                format!(
                    "an index must be an integer, but `{}` is not",
                    self.ctx.text(x)
                ),
                e.span,
                "not an integer",
            )),
        }
    }

    fn number(&mut self, numer: &str, denom: &str, span: Span) -> Res<ExprId> {
        let n: Option<BigInt> = numer.parse().ok();
        let d: Option<BigInt> = denom.parse().ok();
        match (n, d) {
            (Some(n), Some(d)) if !d.is_zero() => Ok(self.ctx.num(BigRational::new(n, d))),
            _ => Err(err(
                "bad-number",
                format!("`{numer}/{denom}` is not a valid number"),
                span,
                "bad number",
            )),
        }
    }

    fn expr(&mut self, e: &Expr, env: &Env) -> Res<ExprId> {
        match &e.kind {
            ExprKind::Number { numer, denom } => self.number(numer, denom, e.span),
            ExprKind::Name { name, indices } => self.name(name, indices, env, e.span),
            ExprKind::Call {
                func,
                indices,
                args,
            } => self.call(func, indices, args, env, e.span),
            ExprKind::Neg(a) => {
                let x = self.expr(a, env)?;
                Ok(self.ctx.neg(x))
            }
            ExprKind::Binary(op, a, b) => {
                let x = self.expr(a, env)?;
                let y = self.expr(b, env)?;
                Ok(match op {
                    BinOp::Add => self.ctx.add2(x, y),
                    BinOp::Sub => self.ctx.sub(x, y),
                    BinOp::Mul => self.ctx.mul2(x, y),
                    BinOp::Div => {
                        if self.ctx.is_zero(y) {
                            return Err(Box::new(messages::divided_by_zero(
                                "division by zero",
                                b.span,
                                "this is zero",
                            )));
                        }
                        self.ctx.div(x, y)
                    }
                    BinOp::Pow => return self.power(x, y, b),
                })
            }
        }
    }

    fn power(&mut self, x: ExprId, y: ExprId, b: &Expr) -> Res<ExprId> {
        let Some(r) = self.ctx.as_num(y).cloned() else {
            return Err(Box::new(messages::bad_exponent(
                format!(
                    "exponents must be numbers, but `{}` is not",
                    self.ctx.text(y)
                ),
                b.span,
                "not a constant exponent",
            )));
        };
        let two = BigInt::from(2);
        let (base, n) = if r.is_integer() {
            (x, r.to_integer())
        } else if r.denom() == &two {
            (self.ctx.func(Func::Sqrt, x), r.numer().clone())
        } else {
            return Err(Box::new(messages::bad_exponent(
                format!("only integer and half-integer exponents are supported, not {r}"),
                b.span,
                "unsupported exponent",
            )));
        };
        let Some(n) = n.to_i64().filter(|n| n.abs() <= 1 << 20) else {
            return Err(Box::new(messages::bad_exponent(
                format!("the exponent {r} is too large"),
                b.span,
                "too large",
            )));
        };
        if n < 0 && self.ctx.is_zero(base) {
            return Err(Box::new(messages::divided_by_zero(
                "division by zero (0 to a negative power)",
                b.span,
                "here",
            )));
        }
        Ok(self.ctx.pow(base, n))
    }

    fn unknown(&self, name: &str, span: Span) -> Box<Diagnostic> {
        err(
            "unknown-name",
            format!("`{name}` is not defined here"),
            span,
            "unknown name",
        )
    }

    fn name(&mut self, name: &ast::Ident, indices: &[Expr], env: &Env, span: Span) -> Res<ExprId> {
        let n = name.name.as_str();
        if indices.is_empty() {
            if let Some(&x) = env.vars.get(n) {
                return Ok(x);
            }
            if let Some(&v) = env.idx.get(n) {
                return Ok(self.ctx.int(v));
            }
            if let Some(c) = self.checked.consts.get(n) {
                return Ok(self.ctx.num(c.clone()));
            }
        }
        if let Some(table) = self.tables.get(n).cloned() {
            let k = self.table_index(&table, n, indices, env, span)?;
            let a = match table.kind {
                TableKind::Param => Atom::Param(k),
                TableKind::Coord => Atom::Coord { index: k, order: 0 },
                TableKind::Prescribed => Atom::Prescribed { index: k, order: 0 },
                TableKind::Input => Atom::Input(k),
            };
            return Ok(self.ctx.atom(a));
        }
        if let Some(&v) = self.vars.get(n) {
            return Ok(self.ctx.atom(Atom::Var(v)));
        }
        // `checked` outlives `self`'s borrow: the field's definition is used in place.
        let checked = self.checked;
        if let Some(sym) = checked.symbols.get(n)
            && let SymbolKind::Field { value } = &sym.kind
        {
            return self.field(n, &sym.indices, &sym.args, value, indices, &[], env, span);
        }
        if n == "t" && indices.is_empty() && !self.checked.symbols.contains_key("t") {
            return Ok(self.ctx.atom(Atom::Time));
        }
        if self.index_name(n) && indices.is_empty() {
            return Err(err(
                "unknown-name",
                format!("the index `{n}` is used outside a `sum` that binds it"),
                span,
                "unbound index",
            ));
        }
        Err(self.unknown(n, span))
    }

    fn index_name(&self, n: &str) -> bool {
        self.checked.indices.contains_key(n)
    }

    #[allow(clippy::too_many_arguments)]
    fn field(
        &mut self,
        name: &str,
        decl_indices: &[String],
        decl_args: &[String],
        value: &Expr,
        indices: &[Expr],
        args: &[Expr],
        env: &Env,
        span: Span,
    ) -> Res<ExprId> {
        if indices.len() != decl_indices.len() || args.len() != decl_args.len() {
            return Err(err(
                "arity",
                format!(
                    "the field `{name}` takes {} index(es) and {} argument(s), but {} and {} were given",
                    decl_indices.len(),
                    decl_args.len(),
                    indices.len(),
                    args.len()
                ),
                span,
                "wrong number of indices or arguments",
            ));
        }
        if self.depth > 64 {
            return Err(err(
                "recursive-field",
                format!("the field `{name}` is defined in terms of itself"),
                span,
                "recursive field",
            ));
        }
        let mut inner = Env::default();
        for (n, ix) in decl_indices.iter().zip(indices) {
            let v = self.int_value(ix, env)?;
            inner.idx.insert(n.clone(), v);
        }
        for (n, a) in decl_args.iter().zip(args) {
            let x = self.expr(a, env)?;
            inner.vars.insert(n.clone(), x);
        }
        self.depth += 1;
        let r = self.expr(value, &inner);
        self.depth -= 1;
        r
    }

    fn arity(&self, func: &ast::Ident, args: &[Expr], n: &[usize], span: Span) -> Res<()> {
        if n.contains(&args.len()) {
            return Ok(());
        }
        let want: Vec<String> = n.iter().map(|k| k.to_string()).collect();
        Err(err(
            "arity",
            format!(
                "`{}` takes {} argument(s), but {} were given",
                func.name,
                want.join(" or "),
                args.len()
            ),
            span,
            "wrong number of arguments",
        ))
    }

    fn call(
        &mut self,
        func: &ast::Ident,
        indices: &[Expr],
        args: &[Expr],
        env: &Env,
        span: Span,
    ) -> Res<ExprId> {
        let f = func.name.as_str();
        if let Some(&fam) = self.families.get(f) {
            self.arity(func, args, &[1], span)?;
            if indices.len() != 1 {
                return Err(err(
                    "bad-index",
                    format!(
                        "the basis `{f}` takes one mode index, but {} were given",
                        indices.len()
                    ),
                    span,
                    "wrong number of indices",
                ));
            }
            let mode = self.int_value(&indices[0], env)?;
            let arg = self.expr(&args[0], env)?;
            return Ok(self.ctx.basis(fam, mode, 0, arg));
        }
        let checked = self.checked;
        if let Some(sym) = checked.symbols.get(f)
            && let SymbolKind::Field { value } = &sym.kind
        {
            return self.field(f, &sym.indices, &sym.args, value, indices, args, env, span);
        }
        match f {
            "der" => {
                self.arity(func, args, &[1, 2], span)?;
                let mut x = self.expr(&args[0], env)?;
                let n = if args.len() == 2 {
                    self.int_value(&args[1], env)?
                } else {
                    1
                };
                if !(1..=8).contains(&n) {
                    return Err(err(
                        "arity",
                        format!("the derivative order must be between 1 and 8, not {n}"),
                        args[1].span,
                        "bad order",
                    ));
                }
                for _ in 0..n {
                    x = self.ctx.dt(x);
                }
                Ok(x)
            }
            "diff" => {
                self.arity(func, args, &[2], span)?;
                let x = self.expr(&args[0], env)?;
                let v = self.expr(&args[1], env)?;
                match self.ctx.as_atom(v) {
                    Some(a) => Ok(self.ctx.diff(x, a)),
                    None => Err(err(
                        "arity",
                        "the second argument of `diff` must be a variable or coordinate".into(),
                        args[1].span,
                        "not a variable",
                    )),
                }
            }
            "integral" => {
                self.arity(func, args, &[4], span)?;
                let var = match &args[0].kind {
                    ExprKind::Name { name, indices } if indices.is_empty() => name.name.clone(),
                    _ => {
                        return Err(err(
                            "arity",
                            "the first argument of `integral` must be the variable name".into(),
                            args[0].span,
                            "not a variable",
                        ));
                    }
                };
                let v = match self.vars.get(&var) {
                    Some(&v) => v,
                    None => {
                        let v = self.vars.len() as u32;
                        self.vars.insert(var.clone(), v);
                        self.ctx.names.vars.push(var.clone());
                        v
                    }
                };
                let lo = self.expr(&args[1], env)?;
                let hi = self.expr(&args[2], env)?;
                let mut inner = env.clone();
                let xa = self.ctx.atom(Atom::Var(v));
                inner.vars.insert(var, xa);
                let body = self.expr(&args[3], &inner)?;
                Ok(self.ctx.integral(v, lo, hi, body))
            }
            "sum" => {
                self.arity(func, args, &[2], span)?;
                let (iname, range) = match &args[0].kind {
                    ExprKind::Name { name, indices } if indices.is_empty() => {
                        match self.checked.indices.get(&name.name) {
                            Some(r) => (name.name.clone(), *r),
                            None => {
                                return Err(err(
                                    "unknown-name",
                                    format!("`{}` is not a declared index", name.name),
                                    args[0].span,
                                    "not an index",
                                ));
                            }
                        }
                    }
                    _ => {
                        return Err(err(
                            "arity",
                            "the first argument of `sum` must be an index name".into(),
                            args[0].span,
                            "not an index",
                        ));
                    }
                };
                let mut terms = Vec::new();
                let mut inner = env.clone();
                for v in range.lo..=range.hi {
                    inner.idx.insert(iname.clone(), v);
                    terms.push(self.expr(&args[1], &inner)?);
                }
                Ok(self.ctx.add(terms))
            }
            _ => {
                if let Some(fun) = Func::from_name(f) {
                    self.arity(func, args, &[1], span)?;
                    let x = self.expr(&args[0], env)?;
                    if fun == Func::Ln && self.ctx.is_zero(x) {
                        return Err(Box::new(messages::log_of_zero(args[0].span)));
                    }
                    return Ok(self.ctx.func(fun, x));
                }
                // `dx(e)`: the derivative with respect to the variable `x`.
                if let Some(var) = f.strip_prefix('d')
                    && let Some(&v) = self.vars.get(var)
                {
                    self.arity(func, args, &[1], span)?;
                    let x = self.expr(&args[0], env)?;
                    return Ok(self.ctx.diff(x, Atom::Var(v)));
                }
                Err(err(
                    "unknown-name",
                    format!("`{f}` is not a function, basis or field"),
                    func.span,
                    "unknown function",
                ))
            }
        }
    }
}
