//! The text form of expressions: what [`Ctx::text`] prints, [`Ctx::parse`] reads back.
//!
//! It is the DSL's infix syntax (`m*der(q, 2) + k*q`, `1/2*rho1*der(delta_1_1)^2`) extended
//! to every node kind, so that printing and reading are inverse on canonical expressions:
//! `ctx.parse(&ctx.text(e)) == Ok(e)`, the same hash-consed id (tested on random
//! expressions, `codegen/tests/sym_text.rs`).
//!
//! | node | text |
//! | --- | --- |
//! | number | `3`, `-3`, `3/4`; exact rationals (`0.25` reads as `1/4`) |
//! | parameter, coordinate, prescribed coordinate, integration variable, modal integral | the flat name (`delta_1_2`, `x`, `i_phi_1_phi_2`); `p0`, `q0`, `u0`, `x0`, `I0` for an index the [`Names`](super::Names) table lacks |
//! | time derivative of order n of a coordinate | `der(q)`, `der(q, 2)` |
//! | time | `t` |
//! | sum, product, quotient, integer power | `a + b`, `a - b`, `a*b`, `a/b`, `a^2`, `a^-1` |
//! | elementary function | `sin(a)`, …, `ln(a)`, `sqrt(a)` |
//! | basis function: family, mode, spatial derivative, argument | `phi_1(x)`, `phi_1'(x)`, `phi_m1''(x)` (mode −1), `phi_2^(4)(x)`; `b0_1(x)` for a family without a name |
//! | definite integral | `integral(x, 0, L, body)` |
//!
//! Reading builds through the canonical constructors, so every spelling of an expression
//! reads as its canonical form (`b + a` and `a + b` give the same id). A name resolves
//! against the context's tables in the order parameters, coordinates, prescribed
//! coordinates, variables, modal integrals, then `t`, then the numbered fallbacks. A name
//! two tables share reads as the first one's, so it does not round-trip: the checker keeps
//! declared names distinct, but nothing keeps a parameter from being called like a modal
//! integral (`i_phi_1`) or like an indexed name's flat form (`delta_1_2`).
//!
//! Errors are values, never panics: a [`ParseError`] carries the byte position and what was
//! expected there. Nesting is limited ([`MAX_DEPTH`]) so no input exhausts the stack, and
//! so is the size of a power ([`MAX_POWER`]) so no input makes the exact arithmetic hang
//! (`10^100000000`) or overflow an exponent.

use std::collections::HashSet;
use std::fmt;
use std::str::FromStr;

use num_bigint::BigInt;
use num_rational::BigRational;

use super::{Atom, Ctx, ExprId, Func, Node};

/// The deepest nesting (parentheses, function and basis arguments, integrals) the reader
/// accepts.
pub const MAX_DEPTH: usize = 200;

/// The largest power the reader builds: exponent magnitude, and bits of a number raised to
/// a power, at most this (larger ones are [`ParseErrorKind::TooLarge`]).
pub const MAX_POWER: u64 = 1 << 16;

/// The weight of a product's exponents above which [`Ctx::parse`] refuses to multiply (far
/// below `i64` overflow of the merged exponents).
const MAX_PRODUCT_WEIGHT: u64 = 1 << 40;

/// Why a text is not an expression, and where.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("at byte {pos}: {kind}")]
pub struct ParseError {
    /// Byte offset into the text where the problem starts.
    pub pos: usize,
    /// What went wrong.
    pub kind: ParseErrorKind,
}

/// The kinds of [`ParseError`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParseErrorKind {
    /// A token other than the one the grammar needs here.
    #[error("expected {expected}, found {found}")]
    Expected {
        /// What the grammar needs, in words (`` `)` ``, "an expression").
        expected: &'static str,
        /// What is there, quoted (`` `+` ``), or "the end".
        found: String,
    },
    /// A name in none of the context's tables.
    #[error(
        "unknown name `{0}`: not a parameter, coordinate, prescribed coordinate, variable or modal integral of this context, nor `t`"
    )]
    UnknownName(String),
    /// A basis function whose family is not in the context's table.
    #[error("unknown basis function `{0}`: write it as `<family>_<mode>(arg)`, e.g. `phi_1(x)`")]
    UnknownBasis(String),
    /// `der` of something that is not a coordinate or a prescribed coordinate.
    #[error("`der` applies to coordinates and prescribed coordinates, and `{0}` is neither")]
    NotTimeDependent(String),
    /// The first argument of `integral` is not an integration variable.
    #[error("the first argument of `integral` must be an integration variable, not `{0}`")]
    NotAVariable(String),
    /// A number that does not fit where it stands (exponent, derivative order, mode).
    #[error("{what} `{text}` is out of range")]
    OutOfRange {
        /// What the number is ("exponent", "derivative order", "mode").
        what: &'static str,
        /// The number as written.
        text: String,
    },
    /// Nesting deeper than [`MAX_DEPTH`].
    #[error("the expression nests deeper than {MAX_DEPTH} levels")]
    TooDeep,
    /// A power larger than [`MAX_POWER`] (exponent, or bits of a number's power).
    #[error("the power is too large: exponents and powers of numbers are limited to {MAX_POWER}")]
    TooLarge,
}

impl ParseError {
    fn new(pos: usize, kind: ParseErrorKind) -> ParseError {
        ParseError { pos, kind }
    }
}

/// A token of the text form.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tok<'s> {
    /// Digits, optionally with a decimal point and more digits.
    Num(&'s str),
    /// `[A-Za-z_][A-Za-z0-9_]*`.
    Ident(&'s str),
    /// One of `+ - * / ^ ( ) , '`.
    Punct(u8),
    /// Any other character.
    Bad(char),
    End,
}

impl Tok<'_> {
    fn describe(self) -> String {
        match self {
            Tok::Num(s) | Tok::Ident(s) => format!("`{s}`"),
            Tok::Punct(c) => format!("`{}`", c as char),
            Tok::Bad(c) => format!("`{c}`"),
            Tok::End => "the end".to_string(),
        }
    }
}

/// The token at or after `pos` (whitespace skipped): `(token, start, end)`.
fn lex(src: &str, pos: usize) -> (Tok<'_>, usize, usize) {
    let bytes = src.as_bytes();
    let mut i = pos;
    while i < bytes.len() && bytes[i].is_ascii_whitespace() {
        i += 1;
    }
    let start = i;
    let Some(&c) = bytes.get(i) else {
        return (Tok::End, start, start);
    };
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    if c.is_ascii_digit() {
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            i += 1;
        }
        if bytes.get(i) == Some(&b'.') && bytes.get(i + 1).is_some_and(u8::is_ascii_digit) {
            i += 1;
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
        }
        return (Tok::Num(&src[start..i]), start, i);
    }
    if c.is_ascii_alphabetic() || c == b'_' {
        while i < bytes.len() && word(bytes[i]) {
            i += 1;
        }
        return (Tok::Ident(&src[start..i]), start, i);
    }
    if b"+-*/^(),'".contains(&c) {
        return (Tok::Punct(c), start, i + 1);
    }
    // `start` is a char boundary: everything before it was ASCII or whole characters.
    let ch = src[start..].chars().next().unwrap_or('\u{fffd}');
    (Tok::Bad(ch), start, start + ch.len_utf8())
}

/// A number token (`12`, `0.25`) as an exact rational.
fn number(text: &str) -> Option<BigRational> {
    let (int, frac) = text.split_once('.').unwrap_or((text, ""));
    let digits: BigInt = format!("{int}{frac}").parse().ok()?;
    let scale = num_traits::pow(BigInt::from(10u32), frac.len());
    Some(BigRational::new(digits, scale))
}

/// `rest` as an index printed by the fallback names: canonical decimal digits.
fn fallback_index(rest: &str) -> Option<u32> {
    let canonical = !rest.is_empty()
        && rest.bytes().all(|b| b.is_ascii_digit())
        && (rest == "0" || !rest.starts_with('0'));
    if canonical { rest.parse().ok() } else { None }
}

/// A mode as printed in a basis name: `1`, `m1` (−1).
fn mode_of(text: &str) -> Option<i64> {
    let (negative, digits) = match text.strip_prefix('m') {
        Some(d) => (true, d),
        None => (false, text),
    };
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let v: i64 = digits.parse().ok()?;
    Some(if negative { -v } else { v })
}

/// The largest exponent magnitude a power of `e` multiplies, for the size guards: a power's
/// exponent, the sum over a product's factors, 1 for anything else.
fn weight(ctx: &Ctx, e: ExprId) -> u64 {
    match ctx.node(e) {
        Node::Pow(_, k) => k.unsigned_abs(),
        Node::Mul(fs) => fs.iter().map(|&f| weight(ctx, f)).sum(),
        _ => 1,
    }
}

/// Bits of the numeric coefficient of `e` (numerator plus denominator), 0 if none.
fn coef_bits(ctx: &Ctx, e: ExprId) -> u64 {
    let bits = |r: &BigRational| r.numer().bits() + r.denom().bits();
    match ctx.node(e) {
        Node::Num(r) => bits(r),
        Node::Mul(fs) => ctx.as_num(fs[0]).map_or(0, bits),
        _ => 0,
    }
}

struct Parser<'s, 'c> {
    src: &'s str,
    pos: usize,
    depth: usize,
    ctx: &'c mut Ctx,
}

type Parsed = Result<ExprId, ParseError>;

impl<'s> Parser<'s, '_> {
    fn peek(&self) -> (Tok<'s>, usize, usize) {
        lex(self.src, self.pos)
    }

    /// Consumes the next token and returns it with its start.
    fn next(&mut self) -> (Tok<'s>, usize) {
        let (t, s, e) = self.peek();
        self.pos = e;
        (t, s)
    }

    fn is(&self, c: u8) -> bool {
        self.peek().0 == Tok::Punct(c)
    }

    fn expected(&self, expected: &'static str) -> ParseError {
        let (t, s, _) = self.peek();
        ParseError::new(
            s,
            ParseErrorKind::Expected {
                expected,
                found: t.describe(),
            },
        )
    }

    fn expect(&mut self, c: u8, what: &'static str) -> Result<(), ParseError> {
        if self.is(c) {
            self.pos = self.peek().2;
            Ok(())
        } else {
            Err(self.expected(what))
        }
    }

    fn ident(&mut self, what: &'static str) -> Result<(&'s str, usize), ParseError> {
        match self.peek() {
            (Tok::Ident(name), s, e) => {
                self.pos = e;
                Ok((name, s))
            }
            _ => Err(self.expected(what)),
        }
    }

    /// An integer token parsed as `T`, out of range reported as `what`.
    fn integer<T: FromStr>(
        &mut self,
        what: &'static str,
        expected: &'static str,
    ) -> Result<T, ParseError> {
        match self.peek() {
            (Tok::Num(text), s, e) if !text.contains('.') => {
                self.pos = e;
                text.parse().map_err(|_| {
                    ParseError::new(
                        s,
                        ParseErrorKind::OutOfRange {
                            what,
                            text: text.to_string(),
                        },
                    )
                })
            }
            _ => Err(self.expected(expected)),
        }
    }

    /// `sum := term (('+' | '-') term)*`
    fn sum(&mut self) -> Parsed {
        let mut terms = vec![self.term()?];
        loop {
            if self.is(b'+') {
                self.next();
                terms.push(self.term()?);
            } else if self.is(b'-') {
                self.next();
                let t = self.term()?;
                terms.push(self.ctx.neg(t));
            } else {
                break;
            }
        }
        Ok(match terms[..] {
            [t] => t,
            _ => self.ctx.add(terms),
        })
    }

    /// `term := unary (('*' | '/') unary)*`
    fn term(&mut self) -> Parsed {
        let start = self.peek().1;
        let mut factors = vec![self.unary()?];
        loop {
            if self.is(b'*') {
                self.next();
                factors.push(self.unary()?);
            } else if self.is(b'/') {
                self.next();
                let at = self.peek().1;
                let d = self.unary()?;
                factors.push(self.power(d, -1, at)?);
            } else {
                break;
            }
        }
        if let [f] = factors[..] {
            return Ok(f);
        }
        let w: u64 = factors.iter().map(|&f| weight(self.ctx, f)).sum();
        if w > MAX_PRODUCT_WEIGHT {
            return Err(ParseError::new(start, ParseErrorKind::TooLarge));
        }
        Ok(self.ctx.mul(factors))
    }

    /// `unary := '-'* factor`
    fn unary(&mut self) -> Parsed {
        let mut negative = false;
        while self.is(b'-') {
            self.next();
            negative = !negative;
        }
        let x = self.factor()?;
        Ok(if negative { self.ctx.neg(x) } else { x })
    }

    /// `factor := primary ('^' exponent)?`, `exponent := '-'? int | '(' '-'? int ')'`
    fn factor(&mut self) -> Parsed {
        let start = self.peek().1;
        let x = self.primary()?;
        if !self.is(b'^') {
            return Ok(x);
        }
        self.next();
        let paren = self.is(b'(');
        if paren {
            self.next();
        }
        let negative = self.is(b'-');
        if negative {
            self.next();
        }
        let n: i64 = self.integer("exponent", "an integer exponent")?;
        if paren {
            self.expect(b')', "`)`")?;
        }
        self.power(x, if negative { -n } else { n }, start)
    }

    /// `x^n`, refused beyond [`MAX_POWER`].
    fn power(&mut self, x: ExprId, n: i64, at: usize) -> Parsed {
        let m = n.unsigned_abs();
        if m >= 2 {
            let big = |v: u64| u128::from(v) * u128::from(m) > u128::from(MAX_POWER);
            if big(weight(self.ctx, x)) || big(coef_bits(self.ctx, x)) {
                return Err(ParseError::new(at, ParseErrorKind::TooLarge));
            }
        }
        Ok(self.ctx.pow(x, n))
    }

    fn primary(&mut self) -> Parsed {
        let (_, start, _) = self.peek();
        if self.depth >= MAX_DEPTH {
            return Err(ParseError::new(start, ParseErrorKind::TooDeep));
        }
        self.depth += 1;
        let r = self.primary_inner();
        self.depth -= 1;
        r
    }

    fn primary_inner(&mut self) -> Parsed {
        let (tok, start) = match self.peek() {
            (Tok::Num(_) | Tok::Ident(_) | Tok::Punct(b'('), _, _) => self.next(),
            _ => return Err(self.expected("an expression (a number, a name or `(`)")),
        };
        match tok {
            Tok::Num(text) => match number(text) {
                Some(r) => Ok(self.ctx.num(r)),
                None => Err(ParseError::new(
                    start,
                    ParseErrorKind::OutOfRange {
                        what: "number",
                        text: text.to_string(),
                    },
                )),
            },
            Tok::Ident(name) => self.named(name, start),
            _ => {
                let e = self.sum()?;
                self.expect(b')', "`)` or an operator")?;
                Ok(e)
            }
        }
    }

    /// What follows a name: a call (`der`, `integral`, a function, a basis function) or an
    /// atom.
    fn named(&mut self, name: &'s str, start: usize) -> Parsed {
        let call = self.is(b'(');
        if call && name == "der" {
            return self.der();
        }
        if call && name == "integral" {
            return self.integral();
        }
        if call && let Some(f) = Func::from_name(name) {
            self.next();
            let a = self.sum()?;
            self.expect(b')', "`)` or an operator")?;
            return Ok(self.ctx.func(f, a));
        }
        if name == "der" || name == "integral" || Func::from_name(name).is_some() {
            return Err(self.expected("`(` and the arguments"));
        }
        if call || self.is(b'\'') || self.derivative_marker() {
            return self.basis(name, start);
        }
        let a = self.known(name, start)?;
        Ok(self.ctx.atom(a))
    }

    /// Whether `^(n)(` follows: a basis function's n-th derivative, not a power.
    fn derivative_marker(&self) -> bool {
        let mut p = self.pos;
        for want in [Some(b'^'), Some(b'('), None, Some(b')'), Some(b'(')] {
            let (t, _, e) = lex(self.src, p);
            let ok = match want {
                Some(c) => t == Tok::Punct(c),
                None => matches!(t, Tok::Num(_)),
            };
            if !ok {
                return false;
            }
            p = e;
        }
        true
    }

    /// `der(name)`, `der(name, n)`: after `der`.
    fn der(&mut self) -> Parsed {
        self.next();
        let (name, at) = self.ident("a coordinate name")?;
        let order: u8 = if self.is(b',') {
            self.next();
            self.integer("derivative order", "a derivative order (an integer)")?
        } else {
            1
        };
        self.expect(b')', "`)` or `, order`")?;
        let atom = match self.known(name, at)? {
            Atom::Coord { index, .. } => Atom::Coord { index, order },
            Atom::Prescribed { index, .. } => Atom::Prescribed { index, order },
            _ => {
                return Err(ParseError::new(
                    at,
                    ParseErrorKind::NotTimeDependent(name.to_string()),
                ));
            }
        };
        Ok(self.ctx.atom(atom))
    }

    /// `integral(var, lo, hi, body)`: after `integral`.
    fn integral(&mut self) -> Parsed {
        self.next();
        let (name, at) = self.ident("an integration variable")?;
        let Atom::Var(var) = self.known(name, at)? else {
            return Err(ParseError::new(
                at,
                ParseErrorKind::NotAVariable(name.to_string()),
            ));
        };
        self.expect(b',', "`,`")?;
        let lo = self.sum()?;
        self.expect(b',', "`,` or an operator")?;
        let hi = self.sum()?;
        self.expect(b',', "`,` or an operator")?;
        let body = self.sum()?;
        self.expect(b')', "`)` or an operator")?;
        Ok(self.ctx.integral(var, lo, hi, body))
    }

    /// `family_mode` followed by primes or `^(n)`, then `(arg)`.
    fn basis(&mut self, name: &'s str, start: usize) -> Parsed {
        let unknown = || ParseError::new(start, ParseErrorKind::UnknownBasis(name.to_string()));
        let (family, mode) = name.rsplit_once('_').ok_or_else(unknown)?;
        let family = self.resolve_family(family).ok_or_else(unknown)?;
        let mode = mode_of(mode).ok_or_else(|| {
            ParseError::new(
                start,
                ParseErrorKind::OutOfRange {
                    what: "mode",
                    text: mode.to_string(),
                },
            )
        })?;
        let mut deriv: u32 = 0;
        if self.is(b'^') {
            self.next();
            self.next(); // `(`, checked by `derivative_marker`
            deriv = self.integer("derivative order", "a derivative order (an integer)")?;
            self.expect(b')', "`)`")?;
        } else {
            while self.is(b'\'') {
                self.next();
                deriv = deriv.checked_add(1).ok_or_else(|| {
                    ParseError::new(
                        start,
                        ParseErrorKind::OutOfRange {
                            what: "derivative order",
                            text: "'".into(),
                        },
                    )
                })?;
            }
        }
        self.expect(b'(', "`(` and the argument of the basis function")?;
        let arg = self.sum()?;
        self.expect(b')', "`)` or an operator")?;
        Ok(self.ctx.basis(family, mode, deriv, arg))
    }

    /// [`Parser::resolve`], or an unknown-name error at `at`.
    fn known(&self, name: &str, at: usize) -> Result<Atom, ParseError> {
        self.resolve(name)
            .ok_or_else(|| ParseError::new(at, ParseErrorKind::UnknownName(name.to_string())))
    }

    /// The atom printed as `name` (see the module documentation for the order).
    fn resolve(&self, name: &str) -> Option<Atom> {
        let n = &self.ctx.names;
        let flat = |v: &[super::Name]| v.iter().position(|x| x.flat == name);
        let plain = |v: &[String]| v.iter().position(|x| x == name);
        let ix = |i: usize| u32::try_from(i).ok();
        if let Some(i) = flat(&n.params) {
            return Some(Atom::Param(ix(i)?));
        }
        if let Some(i) = flat(&n.coords) {
            let index = ix(i)?;
            return Some(Atom::Coord { index, order: 0 });
        }
        if let Some(i) = flat(&n.prescribed) {
            let index = ix(i)?;
            return Some(Atom::Prescribed { index, order: 0 });
        }
        if let Some(i) = flat(&n.inputs) {
            return Some(Atom::Input(ix(i)?));
        }
        if let Some(i) = plain(&n.vars) {
            return Some(Atom::Var(ix(i)?));
        }
        if let Some(i) = plain(&n.integrals) {
            return Some(Atom::ModalIntegral(ix(i)?));
        }
        if name == "t" {
            return Some(Atom::Time);
        }
        let (head, rest) = name.split_at(name.char_indices().nth(1)?.0);
        let i = fallback_index(rest)?;
        // a fallback name stands only for an index the table has no name for
        let beyond = |len: usize| (i as usize >= len).then_some(i);
        match head {
            "p" => beyond(n.params.len()).map(Atom::Param),
            "q" => beyond(n.coords.len()).map(|index| Atom::Coord { index, order: 0 }),
            "u" => beyond(n.prescribed.len()).map(|index| Atom::Prescribed { index, order: 0 }),
            "x" => beyond(n.vars.len()).map(Atom::Var),
            "I" => beyond(n.integrals.len()).map(Atom::ModalIntegral),
            _ => None,
        }
    }

    /// The basis family printed as `name`.
    fn resolve_family(&self, name: &str) -> Option<u32> {
        let bases = &self.ctx.names.bases;
        if let Some(i) = bases.iter().position(|b| b == name) {
            return u32::try_from(i).ok();
        }
        let i = fallback_index(name.strip_prefix('b')?)?;
        (i as usize >= bases.len()).then_some(i)
    }
}

impl Ctx {
    /// Reads the text form (module [`text`](self)) into this arena, resolving names against
    /// [`Ctx::names`]: the inverse of [`Ctx::text`]. On an error, nodes built before it
    /// stay interned (harmless: they are canonical and unreferenced).
    pub fn parse(&mut self, text: &str) -> Result<ExprId, ParseError> {
        let mut p = Parser {
            src: text,
            pos: 0,
            depth: 0,
            ctx: self,
        };
        let e = p.sum()?;
        match p.peek() {
            (Tok::End, _, _) => Ok(e),
            _ => Err(p.expected("an operator (`+ - * / ^`) or the end")),
        }
    }

    /// `e` as a [`fmt::Display`] value: its text form, as [`Ctx::text`].
    pub fn display(&self, e: ExprId) -> Shown<'_> {
        Shown { ctx: self, id: e }
    }

    /// Whether `a` (in `self`) and `b` (in `other`) are the same canonical expression; names
    /// are not compared, only the tables' indices.
    pub fn same_as(&self, a: ExprId, other: &Ctx, b: ExprId) -> bool {
        let mut seen = HashSet::new();
        let mut stack = vec![(a, b)];
        while let Some((x, y)) = stack.pop() {
            if !seen.insert((x, y)) {
                continue;
            }
            let (nx, ny) = (self.node(x), other.node(y));
            let same_kind = match (nx, ny) {
                (Node::Num(r), Node::Num(s)) => r == s,
                (Node::Atom(p), Node::Atom(q)) => p == q,
                (Node::Add(u), Node::Add(v)) | (Node::Mul(u), Node::Mul(v)) => u.len() == v.len(),
                (Node::Pow(_, m), Node::Pow(_, n)) => m == n,
                (Node::Func(f, _), Node::Func(g, _)) => f == g,
                (
                    Node::Basis {
                        family: f1,
                        mode: m1,
                        deriv: d1,
                        ..
                    },
                    Node::Basis {
                        family: f2,
                        mode: m2,
                        deriv: d2,
                        ..
                    },
                ) => (f1, m1, d1) == (f2, m2, d2),
                (Node::Integral { var: v1, .. }, Node::Integral { var: v2, .. }) => v1 == v2,
                _ => false,
            };
            if !same_kind {
                return false;
            }
            let (kx, ky) = (self.children(x), other.children(y));
            stack.extend(kx.into_iter().zip(ky));
        }
        true
    }
}

/// The text form of one expression of a [`Ctx`] ([`Ctx::display`]).
#[derive(Clone, Copy)]
pub struct Shown<'a> {
    ctx: &'a Ctx,
    id: ExprId,
}

impl fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.ctx.text(self.id))
    }
}

/// An expression with its own arena: the self-contained text form, as egg's `RecExpr`.
///
/// `"p0*der(q0, 2) + p1*q0".parse::<Expr>()` reads with the numbered fallback names (an
/// arena without a names table); `to_string` prints the same way. Equality is structural
/// ([`Ctx::same_as`]), so two expressions in different arenas compare by what they are.
/// Expressions over a model's names are read with [`Ctx::parse`] on that model's arena.
#[derive(Clone, Debug)]
pub struct Expr {
    ctx: Ctx,
    root: ExprId,
}

impl Expr {
    /// `root` of `ctx`, as one value.
    pub fn new(ctx: Ctx, root: ExprId) -> Expr {
        Expr { ctx, root }
    }

    /// The arena.
    pub fn ctx(&self) -> &Ctx {
        &self.ctx
    }

    /// The expression's id in [`Expr::ctx`].
    pub fn root(&self) -> ExprId {
        self.root
    }

    /// Arena and id, to keep building.
    pub fn into_parts(self) -> (Ctx, ExprId) {
        (self.ctx, self.root)
    }
}

impl FromStr for Expr {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Expr, ParseError> {
        let mut ctx = Ctx::new();
        let root = ctx.parse(s)?;
        Ok(Expr { ctx, root })
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.ctx.display(self.root).fmt(f)
    }
}

impl PartialEq for Expr {
    fn eq(&self, other: &Expr) -> bool {
        self.ctx.same_as(self.root, &other.ctx, other.root)
    }
}

impl Eq for Expr {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_exactly() {
        let mut c = Ctx::new();
        for (text, n, d) in [
            ("12", 12, 1),
            ("0.25", 1, 4),
            ("3/4", 3, 4),
            ("-6/4", -3, 2),
        ] {
            let e = c.parse(text).expect(text);
            assert_eq!(e, c.rational(n, d), "{text}");
        }
    }

    #[test]
    fn fallback_names_only_beyond_the_table() {
        let mut c = Ctx::new();
        c.names.params.push(super::super::Name::new("a", &[]));
        assert!(matches!(
            c.parse("p0").map_err(|e| e.kind),
            Err(ParseErrorKind::UnknownName(_))
        ));
        assert_eq!(c.parse("p1"), Ok(c.atom(Atom::Param(1))));
        assert_eq!(c.parse("a"), Ok(c.atom(Atom::Param(0))));
        assert!(c.parse("p01").is_err(), "non-canonical digits");
    }
}
