//! Dimension checking: the declared units are propagated through the energies, the forces
//! and the fields, and every kinetic or potential term must be an energy (kg·m²/s²), every
//! generalized force an energy per unit of its coordinate.
//!
//! The rules (`docs/dsl.md`, "Dimensions", says the same for users):
//!
//! - numbers and `const`s are dimensionless, except the literal `0`, which fits any
//!   dimension (`0..L`, `x - 0`);
//! - `t` is s; a parameter, coordinate, prescribed coordinate or basis has its declared unit;
//!   a basis variable its declared unit or, without one, the unit of its interval bounds;
//!   a field the dimension of its definition (or its declared unit, which is then checked);
//! - `a * b`, `a / b` and `a ^ n` multiply, divide and scale the dimensions; `+` and `-` need
//!   equal ones; `der(e, n)` divides by sⁿ, `diff(e, x)` / `dx(e)` by the unit of `x`,
//!   `integral(x, a, b, e)` multiplies by it (and its bounds must have it); `sum` keeps it;
//! - `sqrt` halves the exponents; the other elementary functions need a dimensionless
//!   argument and are dimensionless; `rad` counts as dimensionless;
//! - a name without a declared unit has an unknown dimension, and a term that contains one is
//!   not checked (no error): [`undeclared`] lists such names for tools that want to say so.
//!
//! When an energy term is wrong inside — `integral(x, 0, L, EI * dx(W)^2 + KAG * …)` with one
//! side of the `+` wrong — the expected dimension is carried down through the known factors,
//! so the diagnostic points at the side that is wrong rather than at the `+`.

use std::collections::BTreeMap;
use std::fmt;

use num_bigint::BigInt;
use num_rational::{BigRational, Rational64};
use num_traits::{One, Signed, ToPrimitive, Zero};

use super::{Checked, Symbol, SymbolKind};
use crate::diagnostics::messages as msg;
use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{BinOp, Expr, ExprKind, Item, Unit};

/// Largest exponent magnitude (numerator or denominator) a dimension may carry; beyond it
/// the dimension is treated as unknown rather than risk overflow.
const MAX_EXPONENT: i64 = 1 << 20;

/// A physical dimension as exponents of the SI base units kg, m and s (the only ones the
/// known unit names need). Exponents are rational because `sqrt` and `^(1/2)` halve them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Dim {
    /// Exponent of kg.
    pub kg: Rational64,
    /// Exponent of m.
    pub m: Rational64,
    /// Exponent of s.
    pub s: Rational64,
}

fn bounded(r: Rational64) -> Option<Rational64> {
    (r.numer().abs() <= MAX_EXPONENT && *r.denom() <= MAX_EXPONENT).then_some(r)
}

impl Dim {
    /// The dimension of pure numbers.
    pub const ONE: Dim = Dim::new(0, 0, 0);

    /// kg^kg · m^m · s^s with integer exponents.
    pub const fn new(kg: i64, m: i64, s: i64) -> Dim {
        Dim {
            kg: Rational64::new_raw(kg, 1),
            m: Rational64::new_raw(m, 1),
            s: Rational64::new_raw(s, 1),
        }
    }

    /// Energy, kg·m²/s², what every kinetic and potential term must be.
    pub const ENERGY: Dim = Dim::new(1, 2, -2);

    /// The second, the dimension of `t` (what `der` divides by).
    pub const SECOND: Dim = Dim::new(0, 0, 1);

    /// Whether this is the dimension of pure numbers.
    pub fn is_one(&self) -> bool {
        *self == Dim::ONE
    }

    fn map2(self, o: Dim, f: impl Fn(Rational64, Rational64) -> Rational64) -> Option<Dim> {
        Some(Dim {
            kg: bounded(f(self.kg, o.kg))?,
            m: bounded(f(self.m, o.m))?,
            s: bounded(f(self.s, o.s))?,
        })
    }

    /// The product's dimension (`None` if exponents would grow past the bound).
    pub fn times(self, o: Dim) -> Option<Dim> {
        self.map2(o, |a, b| a + b)
    }

    /// The quotient's dimension.
    pub fn over(self, o: Dim) -> Option<Dim> {
        self.map2(o, |a, b| a - b)
    }

    /// The dimension raised to a rational power.
    pub fn pow(self, r: Rational64) -> Option<Dim> {
        let r = bounded(r)?;
        self.map2(Dim::ONE, |a, _| a * r)
    }

    /// The dimension of a known unit name (`None` for names flexdyn does not know).
    pub fn of_name(name: &str) -> Option<Dim> {
        Some(match name {
            "m" => Dim::new(0, 1, 0),
            "kg" => Dim::new(1, 0, 0),
            "s" => Dim::new(0, 0, 1),
            "N" => Dim::new(1, 1, -2),
            "J" => Dim::new(1, 2, -2),
            "Pa" => Dim::new(1, -1, -2),
            "W" => Dim::new(1, 2, -3),
            "Hz" => Dim::new(0, 0, -1),
            "rad" => Dim::ONE,
            _ => return None,
        })
    }

    /// The dimension of a unit as written (`None` if it names an unknown unit).
    pub fn of_unit(unit: &Unit) -> Option<Dim> {
        let mut d = Dim::ONE;
        for (name, exp) in &unit.factors {
            let f = Dim::of_name(&name.name)?.pow(Rational64::from(i64::from(*exp)))?;
            d = d.times(f)?;
        }
        Some(d)
    }
}

fn superscript(r: Rational64) -> String {
    if r.is_one() {
        return String::new();
    }
    if !r.is_integer() {
        return format!("^({r})");
    }
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let n = r.to_integer();
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().chars() {
        let k = c.to_digit(10).unwrap_or(0) as usize;
        s.push(DIGITS[k]);
    }
    s
}

impl msg::Dimension for Dim {
    fn over(self, other: Self) -> Option<Self> {
        Dim::over(self, other)
    }

    fn time_only(self) -> Option<bool> {
        (self.kg.is_zero() && self.m.is_zero()).then(|| self.s.is_positive())
    }

    fn length_only(self) -> bool {
        self.kg.is_zero() && self.s.is_zero()
    }
}

/// Base SI units, numerator then one `/`: `kg·m²/s²`, `kg/(m·s²)`, `1/s`, `dimensionless`.
impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts = [("kg", self.kg), ("m", self.m), ("s", self.s)];
        let num: Vec<String> = parts
            .iter()
            .filter(|(_, e)| e.is_positive())
            .map(|(n, e)| format!("{n}{}", superscript(*e)))
            .collect();
        let den: Vec<String> = parts
            .iter()
            .filter(|(_, e)| e.is_negative())
            .map(|(n, e)| format!("{n}{}", superscript(-*e)))
            .collect();
        if num.is_empty() && den.is_empty() {
            return f.write_str("dimensionless");
        }
        let top = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("·")
        };
        match den.len() {
            0 => f.write_str(&top),
            1 => write!(f, "{top}/{}", den[0]),
            _ => write!(f, "{top}/({})", den.join("·")),
        }
    }
}

/// What is known of an expression's dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum D {
    /// The literal 0 (or a product with it): fits any dimension.
    Any,
    /// Depends on a name without a declared unit: not checked.
    Unknown,
    /// Contains a mismatch already reported (or, in quiet mode, found): not checked further.
    Poison,
    /// Known.
    Known(Dim),
}

impl D {
    fn known(d: Option<Dim>) -> D {
        d.map_or(D::Unknown, D::Known)
    }

    fn mul(self, o: D) -> D {
        match (self, o) {
            (D::Poison, _) | (_, D::Poison) => D::Poison,
            (D::Any, _) | (_, D::Any) => D::Any,
            (D::Unknown, _) | (_, D::Unknown) => D::Unknown,
            (D::Known(a), D::Known(b)) => D::known(a.times(b)),
        }
    }

    fn div(self, o: D) -> D {
        match (self, o) {
            (D::Poison, _) | (_, D::Poison) => D::Poison,
            (D::Any, _) => D::Any,
            (D::Unknown, _) | (_, D::Unknown) | (_, D::Any) => D::Unknown,
            (D::Known(a), D::Known(b)) => D::known(a.over(b)),
        }
    }

    fn pow(self, r: Option<Rational64>) -> D {
        match (self, r) {
            (D::Known(a), Some(r)) => D::known(a.pow(r)),
            (D::Known(_), None) => D::Unknown,
            (other, _) => other,
        }
    }
}

/// What a term must be: the whole energy, force, argument or field it belongs to.
struct Goal<'g> {
    /// The diagnostic code of a mismatch.
    code: &'static str,
    /// The sentence that states the requirement, e.g. "energy is kg·m²/s²".
    phrase: &'g str,
    /// The dimension of the whole.
    dim: Dim,
}

/// The names, in source order, whose unit is not declared and that therefore leave the
/// terms they appear in unchecked (parameters, coordinates, prescribed coordinates, bases;
/// basis variables whose bounds give no unit either).
pub fn undeclared(checked: &Checked) -> Vec<String> {
    let c = Units::new(checked);
    let mut out: Vec<(Span, String)> = checked
        .symbols
        .values()
        .filter(|s| match &s.kind {
            SymbolKind::Param | SymbolKind::Coord | SymbolKind::Prescribed | SymbolKind::Input => {
                s.unit.is_none()
            }
            SymbolKind::Basis { .. } => s.unit.is_none(),
            SymbolKind::Var { .. } => matches!(c.vars.get(&s.name), Some(D::Unknown) | None),
            SymbolKind::Field { .. } | SymbolKind::Constraint => false,
        })
        .map(|s| (s.span, s.name.clone()))
        .collect();
    out.sort();
    out.into_iter().map(|(_, n)| n).collect()
}

/// Checks the dimensions of a model that passed the other checks; every mismatch found.
pub(crate) fn check(checked: &Checked) -> Vec<Diagnostic> {
    let mut c = Units::new(checked);
    c.check_intervals();
    let fields: Vec<String> = checked
        .ast
        .items
        .iter()
        .filter_map(|it| match it {
            Item::Field { decl, .. } => Some(decl.name.name.clone()),
            _ => None,
        })
        .collect();
    for f in &fields {
        c.field(f);
    }
    let energy = format!("energy is {}", Dim::ENERGY);
    for item in &checked.ast.items {
        match item {
            Item::Kinetic { value, .. } | Item::Potential { value, .. } => {
                let goal = Goal {
                    code: "energy-dimension",
                    phrase: &energy,
                    dim: Dim::ENERGY,
                };
                c.term(value, Dim::ENERGY, &goal);
            }
            Item::Force { target, value, .. } => {
                let ExprKind::Name { name, .. } = &target.kind else {
                    continue;
                };
                let Some(sym) = checked.symbols.get(&name.name) else {
                    continue;
                };
                let unit = c.declared(sym);
                match unit {
                    D::Known(u) => {
                        let Some(want) = Dim::ENERGY.over(u) else {
                            c.dim(value);
                            continue;
                        };
                        let written = sym.unit.as_ref().map_or(String::new(), |u| u.text.clone());
                        let phrase = format!(
                            "a generalized force on `{}` is {want} (energy per [{}])",
                            name.name,
                            written.trim()
                        );
                        let goal = Goal {
                            code: "force-dimension",
                            phrase: &phrase,
                            dim: want,
                        };
                        c.term(value, want, &goal);
                    }
                    _ => {
                        c.dim(value);
                    }
                }
            }
            // A constraint may have any dimension, but one: its terms must agree.
            Item::Constraint { value, .. } => {
                c.dim(value);
            }
            _ => {}
        }
    }
    c.diags
}

struct Units<'c> {
    checked: &'c Checked,
    diags: Vec<Diagnostic>,
    /// In quiet mode dimensions are computed but nothing is reported.
    quiet: bool,
    /// The unit of every basis variable.
    vars: BTreeMap<String, D>,
    /// The dimension of every field computed so far.
    fields: BTreeMap<String, D>,
    /// Variables whose interval is already reported as wrong (their integrals' bounds are
    /// then not reported again).
    bad_vars: Vec<String>,
}

impl<'c> Units<'c> {
    fn new(checked: &'c Checked) -> Self {
        let mut u = Units {
            checked,
            diags: Vec::new(),
            quiet: true,
            vars: BTreeMap::new(),
            fields: BTreeMap::new(),
            bad_vars: Vec::new(),
        };
        // Variable units from declarations or bounds; the interval checks report later.
        for s in checked.symbols.values() {
            if let SymbolKind::Var { lo, hi } = &s.kind {
                let d = match &s.unit {
                    Some(unit) => D::known(Dim::of_unit(unit)),
                    None => match (u.dim(lo), u.dim(hi)) {
                        (D::Any, D::Any) => D::Known(Dim::ONE),
                        (D::Any, d) | (d, D::Any) => d,
                        (D::Known(a), D::Known(b)) if a == b => D::Known(a),
                        _ => D::Unknown,
                    },
                };
                u.vars.insert(s.name.clone(), d);
            }
        }
        u.quiet = false;
        u
    }

    fn push(&mut self, d: Diagnostic) {
        if !self.quiet {
            self.diags.push(d);
        }
    }

    /// The dimension of an expression without reporting anything.
    fn quiet(&mut self, e: &Expr) -> D {
        let was = std::mem::replace(&mut self.quiet, true);
        let d = self.dim(e);
        self.quiet = was;
        d
    }

    fn declared(&self, sym: &Symbol) -> D {
        sym.unit
            .as_ref()
            .map_or(D::Unknown, |u| D::known(Dim::of_unit(u)))
    }

    /// The bounds of each basis interval against each other and the variable's unit.
    fn check_intervals(&mut self) {
        let checked = self.checked;
        for s in checked.symbols.values() {
            let SymbolKind::Var { lo, hi } = &s.kind else {
                continue;
            };
            let (dlo, dhi) = (self.dim(lo), self.dim(hi));
            match &s.unit {
                Some(unit) => {
                    if let Some(want) = Dim::of_unit(unit) {
                        for (b, d) in [(lo, dlo), (hi, dhi)] {
                            if let D::Known(d) = d {
                                if d != want {
                                    self.push(msg::bound_dimension(b.span, d, &s.name, want));
                                    // Which of the two is meant is unknown: the variable's
                                    // integrals are not checked, so nothing cascades.
                                    self.bad_vars.push(s.name.clone());
                                    self.vars.insert(s.name.clone(), D::Unknown);
                                }
                            }
                        }
                    }
                }
                None => {
                    if let (D::Known(a), D::Known(b)) = (dlo, dhi) {
                        if a != b {
                            self.push(msg::interval_dimension(lo.span.to(hi.span), a, b, &s.name));
                            self.bad_vars.push(s.name.clone());
                        }
                    }
                }
            }
        }
    }

    /// The dimension of a field, computed (and its errors reported) once.
    fn field(&mut self, name: &str) -> D {
        if let Some(d) = self.fields.get(name) {
            return *d;
        }
        // Fields are not recursive (checked before); the placeholder guards regardless.
        self.fields.insert(name.to_string(), D::Unknown);
        let checked = self.checked;
        let Some(sym) = checked.symbols.get(name) else {
            return D::Unknown;
        };
        let SymbolKind::Field { value } = &sym.kind else {
            return D::Unknown;
        };
        let was = std::mem::replace(&mut self.quiet, false);
        let d = match (&sym.unit, sym.unit.as_ref().and_then(Dim::of_unit)) {
            (Some(unit), Some(want)) => {
                let phrase = format!(
                    "the field `{name}` is declared [{}], which is {want}",
                    unit.text.trim()
                );
                let goal = Goal {
                    code: "field-dimension",
                    phrase: &phrase,
                    dim: want,
                };
                self.term(value, want, &goal);
                D::Known(want)
            }
            _ => self.dim(value),
        };
        self.quiet = was;
        self.fields.insert(name.to_string(), d);
        d
    }

    /// The exact value of an exponent (numbers and constants), if small enough.
    fn exponent(&self, e: &Expr) -> Option<Rational64> {
        let v = self.exact(e, 0)?;
        let n = v.numer().to_i64()?;
        let d = v.denom().to_i64()?;
        if d == 0 {
            return None;
        }
        bounded(Rational64::new(n, d))
    }

    fn exact(&self, e: &Expr, depth: usize) -> Option<BigRational> {
        if depth > 64 {
            return None;
        }
        match &e.kind {
            ExprKind::Number { numer, denom } => {
                let n = BigInt::parse_bytes(numer.as_bytes(), 10)?;
                let d = BigInt::parse_bytes(denom.as_bytes(), 10)?;
                (!d.is_zero()).then(|| BigRational::new(n, d))
            }
            ExprKind::Name { name, .. } => self.checked.consts.get(&name.name).cloned(),
            ExprKind::Neg(x) => Some(-self.exact(x, depth + 1)?),
            ExprKind::Binary(op, a, b) => {
                let a = self.exact(a, depth + 1)?;
                let b = self.exact(b, depth + 1)?;
                match op {
                    BinOp::Add => Some(a + b),
                    BinOp::Sub => Some(a - b),
                    BinOp::Mul => Some(a * b),
                    BinOp::Div => (!b.is_zero()).then(|| a / b),
                    BinOp::Pow => {
                        if !b.is_integer() {
                            return None;
                        }
                        let k = b.to_integer().to_i32()?;
                        if k.unsigned_abs() > 64 || (k < 0 && a.is_zero()) {
                            return None;
                        }
                        let p = num_traits::pow(a, k.unsigned_abs() as usize);
                        Some(if k < 0 { p.recip() } else { p })
                    }
                }
            }
            ExprKind::Call { .. } => None,
        }
    }

    /// The unit of a variable used by `diff`, `dx` or `integral`.
    fn var(&self, name: &str) -> D {
        self.vars.get(name).copied().unwrap_or(D::Unknown)
    }

    /// The variable `x` of `d<x>(e)` sugar, if `f` is such a call.
    fn sugar_var(&self, f: &str) -> Option<String> {
        if self.checked.symbols.contains_key(f) {
            return None;
        }
        let v = f.strip_prefix('d')?;
        matches!(
            self.checked.symbols.get(v).map(|s| &s.kind),
            Some(SymbolKind::Var { .. })
        )
        .then(|| v.to_string())
    }

    /// Checks that `e` has the dimension `want`, carrying the expectation down through sums
    /// and known factors to the term that breaks it.
    fn term(&mut self, e: &Expr, want: Dim, goal: &Goal<'_>) {
        match &e.kind {
            ExprKind::Binary(BinOp::Add | BinOp::Sub, a, b) => {
                self.term(a, want, goal);
                self.term(b, want, goal);
                return;
            }
            ExprKind::Neg(a) => return self.term(a, want, goal),
            ExprKind::Binary(op @ (BinOp::Mul | BinOp::Div), a, b) => {
                let (qa, qb) = (self.quiet(a), self.quiet(b));
                let inner = match (op, qa, qb) {
                    (BinOp::Mul, D::Known(da), D::Poison) => want.over(da).map(|w| (b, w, a)),
                    (BinOp::Mul, D::Poison, D::Known(db)) => want.over(db).map(|w| (a, w, b)),
                    (BinOp::Div, D::Poison, D::Known(db)) => want.times(db).map(|w| (a, w, b)),
                    (BinOp::Div, D::Known(da), D::Poison) => da.over(want).map(|w| (b, w, a)),
                    _ => None,
                };
                if let Some((wrong, w, other)) = inner {
                    self.dim(other);
                    return self.term(wrong, w, goal);
                }
            }
            ExprKind::Binary(BinOp::Pow, a, n) if self.quiet(a) == D::Poison => {
                let r = self.exponent(n).filter(|r| !r.is_zero());
                if let Some(w) = r.and_then(|r| want.pow(r.recip())) {
                    return self.term(a, w, goal);
                }
            }
            ExprKind::Call { func, args, .. } => {
                let f = func.name.as_str();
                if f == "sum" && args.len() == 2 {
                    return self.term(&args[1], want, goal);
                }
                let poisoned = |s: &mut Self, body: &Expr| s.quiet(body) == D::Poison;
                match (f, args.len()) {
                    ("integral", 4) if poisoned(self, &args[3]) => {
                        let var = bare(&args[0]).unwrap_or_default();
                        if let D::Known(u) = self.var(&var) {
                            if let Some(w) = want.over(u) {
                                self.bounds(&var, &args[1], &args[2]);
                                return self.term(&args[3], w, goal);
                            }
                        }
                    }
                    ("der", 1 | 2) if poisoned(self, &args[0]) => {
                        let n = args.get(1).and_then(|n| self.exponent(n));
                        let s = D::Known(Dim::SECOND).pow(Some(n.unwrap_or(Rational64::one())));
                        if let D::Known(s) = s {
                            if let Some(w) = want.times(s) {
                                return self.term(&args[0], w, goal);
                            }
                        }
                    }
                    _ => {
                        let var = match (f, args.len()) {
                            ("diff", 2) => bare(&args[1]),
                            (_, 1) => self.sugar_var(f),
                            _ => None,
                        };
                        if let Some(var) = var {
                            if poisoned(self, &args[0]) {
                                if let D::Known(u) = self.var(&var) {
                                    if let Some(w) = want.times(u) {
                                        return self.term(&args[0], w, goal);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            _ => {}
        }
        // A leaf term: compare.
        if let D::Known(d) = self.dim(e) {
            if d != want {
                let hint = self.suspect(e, d, want);
                self.push(msg::dimension_of_term(
                    goal.code,
                    e.span,
                    d,
                    want,
                    goal.phrase,
                    goal.dim == want,
                    hint,
                ));
            }
        }
    }

    /// A factor of the term whose dimension is exactly the excess (or the lack), to point
    /// at in the diagnostic.
    fn suspect(&mut self, e: &Expr, got: Dim, want: Dim) -> Option<(Span, Dim, bool)> {
        let excess = got.over(want)?;
        let lack = Dim::ONE.over(excess)?;
        let mut factors = Vec::new();
        factors_of(e, &mut factors);
        let mut dims = Vec::new();
        for (f, inverted) in factors {
            if let D::Known(d) = self.quiet(f) {
                if !d.is_one() {
                    let d_eff = if inverted { Dim::ONE.over(d)? } else { d };
                    dims.push((f.span, d, d_eff));
                }
            }
        }
        // A factor that is exactly the excess is the likelier culprit than one whose
        // square is missing.
        let extra = dims.iter().find(|(_, _, de)| *de == excess);
        let missing = dims.iter().find(|(_, _, de)| *de == lack);
        extra
            .map(|(s, d, _)| (*s, *d, true))
            .or_else(|| missing.map(|(s, d, _)| (*s, *d, false)))
    }

    fn bounds(&mut self, var: &str, lo: &Expr, hi: &Expr) {
        if self.bad_vars.iter().any(|v| v == var) {
            return;
        }
        let u = self.var(var);
        for b in [lo, hi] {
            let d = self.dim(b);
            if let (D::Known(u), D::Known(d)) = (u, d) {
                if u != d {
                    self.push(msg::bound_dimension(b.span, d, var, u));
                }
            }
        }
    }

    /// The dimension of an expression, reporting mismatches inside it.
    fn dim(&mut self, e: &Expr) -> D {
        match &e.kind {
            ExprKind::Number { numer, .. } => {
                if numer.bytes().all(|b| b == b'0') {
                    D::Any
                } else {
                    D::Known(Dim::ONE)
                }
            }
            ExprKind::Neg(a) => self.dim(a),
            ExprKind::Binary(BinOp::Add | BinOp::Sub, a, b) => {
                let (da, db) = (self.dim(a), self.dim(b));
                match (da, db) {
                    (D::Poison, _) | (_, D::Poison) => D::Poison,
                    (D::Any, d) | (d, D::Any) => d,
                    (D::Unknown, _) | (_, D::Unknown) => D::Unknown,
                    (D::Known(x), D::Known(y)) if x == y => D::Known(x),
                    (D::Known(x), D::Known(y)) => {
                        let op = match &e.kind {
                            ExprKind::Binary(BinOp::Sub, ..) => '-',
                            _ => '+',
                        };
                        self.push(msg::sum_dimensions(e.span, op, a.span, x, b.span, y));
                        D::Poison
                    }
                }
            }
            ExprKind::Binary(BinOp::Mul, a, b) => {
                let da = self.dim(a);
                da.mul(self.dim(b))
            }
            ExprKind::Binary(BinOp::Div, a, b) => {
                let da = self.dim(a);
                da.div(self.dim(b))
            }
            ExprKind::Binary(BinOp::Pow, a, n) => {
                let da = self.dim(a);
                // The exponent is an exact number (checked): dimensionless.
                if matches!(da, D::Known(d) if d.is_one()) {
                    return da;
                }
                let r = self.exponent(n);
                da.pow(r)
            }
            ExprKind::Name { name, .. } => {
                let n = name.name.as_str();
                if n == super::TIME {
                    return D::Known(Dim::SECOND);
                }
                if self.checked.consts.contains_key(n) || self.checked.indices.contains_key(n) {
                    return D::Known(Dim::ONE);
                }
                let checked = self.checked;
                match checked.symbols.get(n) {
                    Some(s) => match &s.kind {
                        SymbolKind::Field { .. } => self.field(n),
                        SymbolKind::Var { .. } => self.var(n),
                        _ => self.declared(s),
                    },
                    None => D::Unknown,
                }
            }
            ExprKind::Call { func, args, .. } => self.call(&func.name, func.span, args),
        }
    }

    fn call(&mut self, f: &str, span: Span, args: &[Expr]) -> D {
        match (f, args.len()) {
            ("sum", 2) => return self.dim(&args[1]),
            ("der", 1 | 2) => {
                let d = self.dim(&args[0]);
                let n = match args.get(1) {
                    Some(n) => self.exponent(n),
                    None => Some(Rational64::one()),
                };
                return d.div(D::Known(Dim::SECOND).pow(n));
            }
            ("diff", 2) => {
                let d = self.dim(&args[0]);
                let var = bare(&args[1]).unwrap_or_default();
                return d.div(self.var(&var));
            }
            ("integral", 4) => {
                let var = bare(&args[0]).unwrap_or_default();
                self.bounds(&var, &args[1], &args[2]);
                let d = self.dim(&args[3]);
                return d.mul(self.var(&var));
            }
            ("sqrt", 1) => {
                let d = self.dim(&args[0]);
                return d.pow(Some(Rational64::new(1, 2)));
            }
            _ => {}
        }
        if super::MATH_FUNCTIONS.contains(&f) && args.len() == 1 {
            let phrase = format!("the argument of `{f}` must be dimensionless");
            let goal = Goal {
                code: "dimensioned-argument",
                phrase: &phrase,
                dim: Dim::ONE,
            };
            self.term(&args[0], Dim::ONE, &goal);
            let _ = span;
            return D::Known(Dim::ONE);
        }
        if let Some(var) = self.sugar_var(f) {
            if args.len() == 1 {
                let d = self.dim(&args[0]);
                return d.div(self.var(&var));
            }
        }
        let checked = self.checked;
        match checked.symbols.get(f) {
            Some(s) => match &s.kind {
                SymbolKind::Basis { .. } => self.declared(s),
                SymbolKind::Field { .. } => self.field(f),
                _ => D::Unknown,
            },
            None => D::Unknown,
        }
    }
}

/// `Some(name)` of a bare name.
fn bare(e: &Expr) -> Option<String> {
    match &e.kind {
        ExprKind::Name { name, indices } if indices.is_empty() => Some(name.name.clone()),
        _ => None,
    }
}

/// The factors of a product or quotient, each with whether it divides.
fn factors_of<'e>(e: &'e Expr, out: &mut Vec<(&'e Expr, bool)>) {
    fn go<'e>(e: &'e Expr, inv: bool, out: &mut Vec<(&'e Expr, bool)>) {
        match &e.kind {
            ExprKind::Binary(BinOp::Mul, a, b) => {
                go(a, inv, out);
                go(b, inv, out);
            }
            ExprKind::Binary(BinOp::Div, a, b) => {
                go(a, inv, out);
                go(b, !inv, out);
            }
            ExprKind::Neg(a) => go(a, inv, out),
            ExprKind::Call { func, args, .. } if func.name == "integral" && args.len() == 4 => {
                go(&args[3], inv, out);
            }
            ExprKind::Call { func, args, .. } if func.name == "sum" && args.len() == 2 => {
                go(&args[1], inv, out);
            }
            _ => out.push((e, inv)),
        }
    }
    go(e, false, out);
}
