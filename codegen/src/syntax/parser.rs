//! Hand-written recursive-descent parser: tokens → [`crate::syntax::ast::Model`].
//!
//! It collects every syntax error of a file: after an error it skips to the next declaration
//! keyword that starts a line and goes on. Nesting is limited to [`MAX_DEPTH`] (both the
//! parser's recursion and the height of the expression tree), so no input can overflow the
//! stack of this or of a later pass.

use crate::diagnostics::messages;
use crate::diagnostics::{Diagnostic, Diagnostics, Span};
use crate::syntax::ast::{BinOp, Decl, Expr, ExprKind, Ident, Item, Model, Unit};
use crate::syntax::lexer::{Tok, Token};

/// Deepest nesting of an expression (parentheses, calls, operators) the parser accepts.
pub const MAX_DEPTH: usize = 256;

/// Most diagnostics reported for one file; beyond that the parser stops (binary junk).
pub const MAX_ERRORS: usize = 50;

/// The words that begin a declaration or statement. They are reserved: no name may be one.
pub const ITEM_KEYWORDS: &[&str] = &[
    "model",
    "const",
    "index",
    "param",
    "coord",
    "prescribed",
    "basis",
    "field",
    "kinetic",
    "potential",
    "force",
    "constraint",
    "input",
];

/// Marker: an error has been recorded; the caller resynchronises.
struct Failed;

type PResult<T> = Result<T, Failed>;

struct Parser<'a> {
    source: &'a str,
    toks: &'a [Token],
    pos: usize,
    depth: usize,
    diags: &'a mut Diagnostics,
}

/// Parses a token stream (ending in `Eof`) into a model; errors go to `diags`. Returns `None`
/// when there is no usable `model` header.
pub fn parse_tokens(source: &str, toks: &[Token], diags: &mut Diagnostics) -> Option<Model> {
    let mut p = Parser {
        source,
        toks,
        pos: 0,
        depth: 0,
        diags,
    };
    p.model()
}

impl Parser<'_> {
    fn peek(&self) -> &Token {
        &self.toks[self.pos.min(self.toks.len() - 1)]
    }

    fn bump(&mut self) -> Token {
        let t = self.peek().clone();
        if self.pos < self.toks.len() - 1 {
            self.pos += 1;
        }
        t
    }

    fn prev_end(&self) -> usize {
        if self.pos == 0 {
            0
        } else {
            self.toks[self.pos - 1].span.end
        }
    }

    fn at(&self, tok: &Tok) -> bool {
        &self.peek().tok == tok
    }

    fn eat(&mut self, tok: &Tok) -> bool {
        if self.at(tok) {
            self.bump();
            true
        } else {
            false
        }
    }

    fn at_keyword(&self, kw: &str) -> bool {
        matches!(&self.peek().tok, Tok::Ident(s) if s == kw)
    }

    fn error(&mut self, d: Diagnostic) -> Failed {
        // At an invalid-character token the lexer has already said what is wrong.
        if self.peek().tok != Tok::Error && self.diags.len() < MAX_ERRORS {
            self.diags.push(d);
        }
        Failed
    }

    /// "expected X, found Y" at the current token.
    fn expected(&mut self, what: &str, help: Option<&str>) -> Failed {
        let t = self.peek().clone();
        self.error(messages::expected(what, &t, help))
    }

    fn expect(&mut self, tok: &Tok, what: &str, help: Option<&str>) -> PResult<Token> {
        if self.at(tok) {
            Ok(self.bump())
        } else {
            Err(self.expected(what, help))
        }
    }

    /// An identifier that is not a declaration keyword.
    fn ident(&mut self, what: &str) -> PResult<Ident> {
        let t = self.peek().clone();
        match &t.tok {
            Tok::Ident(name) if ITEM_KEYWORDS.contains(&name.as_str()) && t.line_start => {
                // Most likely the next declaration: something is missing before it.
                Err(self.expected(
                    what,
                    Some("the line above ends before it is complete; finish it"),
                ))
            }
            Tok::Ident(name) if ITEM_KEYWORDS.contains(&name.as_str()) => {
                Err(self.error(messages::reserved_keyword(name, t.span)))
            }
            Tok::Ident(name) => {
                self.bump();
                Ok(Ident {
                    name: name.clone(),
                    span: t.span,
                })
            }
            _ => Err(self.expected(
                what,
                Some("names start with a letter or `_` and go on with letters, digits and `_`"),
            )),
        }
    }

    /// Skips to the next declaration keyword at the start of a line (or the end).
    fn recover(&mut self) {
        // Always make progress past the offending token, unless it is itself a good restart.
        if !self.at_item_start() {
            self.bump();
        }
        while !self.at(&Tok::Eof) && !self.at_item_start() {
            self.bump();
        }
    }

    /// A declaration keyword first on its line, or any word at the start of an unindented
    /// line (probably a misspelt keyword; continuation lines are indented).
    fn at_item_start(&self) -> bool {
        let t = self.peek();
        match &t.tok {
            Tok::Ident(s) => t.line_start && (ITEM_KEYWORDS.contains(&s.as_str()) || t.column0),
            _ => false,
        }
    }

    fn model(&mut self) -> Option<Model> {
        let mut header: Option<(Ident, Option<String>)> = None;
        if self.at_keyword("model") {
            self.bump();
            match self.ident("the model name") {
                Ok(name) => {
                    let description = match &self.peek().tok {
                        Tok::Str(s) => {
                            let s = s.clone();
                            self.bump();
                            Some(s)
                        }
                        _ => None,
                    };
                    header = Some((name, description));
                    self.end_of_item();
                }
                Err(Failed) => self.recover(),
            }
        } else {
            let t = self.peek().clone();
            self.error(messages::missing_model_header(&t));
            // Resynchronise at the first declaration; a later `model` line is still honoured.
            if !self.at_item_start() {
                self.recover();
            }
        }
        let mut items = Vec::new();
        while !self.at(&Tok::Eof) && self.diags.len() < MAX_ERRORS {
            if self.at_keyword("model") {
                let t = self.bump();
                match &header {
                    Some((first, _)) => {
                        let first = first.span;
                        self.error(messages::second_model_header(t.span, first));
                        self.recover();
                    }
                    None => match self.ident("the model name") {
                        Ok(name) => {
                            let description = match &self.peek().tok {
                                Tok::Str(s) => {
                                    let s = s.clone();
                                    self.bump();
                                    Some(s)
                                }
                                _ => None,
                            };
                            header = Some((name, description));
                            self.end_of_item();
                        }
                        Err(Failed) => self.recover(),
                    },
                }
                continue;
            }
            let before = self.pos;
            match self.item() {
                Ok(item) => {
                    items.push(item);
                    self.end_of_item();
                }
                Err(Failed) => {
                    self.recover();
                    // Never stand still: skip at least the token the item failed on.
                    if self.pos == before {
                        self.bump();
                        self.recover();
                    }
                }
            }
        }
        if self.diags.len() >= MAX_ERRORS {
            let t = self.peek().span;
            self.diags.push(messages::too_many_errors(MAX_ERRORS, t));
        }
        let (name, description) = header?;
        Some(Model {
            name,
            description,
            items,
        })
    }

    /// After a complete item, the next token must begin another item (or end the file).
    fn end_of_item(&mut self) {
        if self.at(&Tok::Eof) {
            return;
        }
        let t = self.peek();
        let is_kw = matches!(&t.tok, Tok::Ident(s) if ITEM_KEYWORDS.contains(&s.as_str()));
        // A word at the start of a line begins the next item; `item` diagnoses unknown ones.
        let next_line_word = t.line_start && matches!(t.tok, Tok::Ident(_));
        if !is_kw && !next_line_word {
            let t = t.clone();
            self.error(messages::expected(
                "a declaration (`param`, `coord`, `kinetic = …`, …) or the end of the item",
                &t,
                Some("each declaration starts with a keyword; an expression that continues on the next line must continue with an operator"),
            ));
            self.recover();
        }
    }

    fn item(&mut self) -> PResult<Item> {
        let kw_tok = self.peek().clone();
        let start = kw_tok.span.start;
        let Tok::Ident(kw) = &kw_tok.tok else {
            return Err(self.expected(
                "a declaration keyword",
                Some("a model is a list of `const`, `index`, `param`, `coord`, `prescribed`, `basis`, `field`, `kinetic`, `potential`, `force`, `constraint` and `input` lines"),
            ));
        };
        let kw = kw.clone();
        match kw.as_str() {
            "const" => {
                self.bump();
                let name = self.ident("the constant's name")?;
                self.expect(&Tok::Eq, "`=`", Some("write `const name = value`"))?;
                let value = self.expr()?;
                Ok(Item::Const {
                    name,
                    value,
                    span: Span::new(start, self.prev_end()),
                })
            }
            "index" => {
                self.bump();
                let mut names = vec![self.ident("an index name")?];
                while self.eat(&Tok::Comma) {
                    names.push(self.ident("an index name")?);
                }
                self.expect_in("write `index i in 1..3`")?;
                let (lo, hi) = self.range("write `index i in 1..3`")?;
                Ok(Item::Index {
                    names,
                    lo,
                    hi,
                    span: Span::new(start, self.prev_end()),
                })
            }
            "param" => {
                self.bump();
                Ok(Item::Param(self.decls()?))
            }
            "coord" => {
                self.bump();
                Ok(Item::Coord(self.decls()?))
            }
            "prescribed" => {
                self.bump();
                Ok(Item::Prescribed(self.decls()?))
            }
            "input" => {
                self.bump();
                Ok(Item::Input(self.decls()?))
            }
            "constraint" => {
                self.bump();
                let help =
                    "write `constraint name = expression` or `constraint loop_x[i] = expression`";
                let name = self.ident("the constraint's name")?;
                let mut indices = Vec::new();
                if self.at(&Tok::LBracket) {
                    self.bump();
                    loop {
                        indices.push(self.ident("an index name")?);
                        if !self.eat(&Tok::Comma) {
                            break;
                        }
                    }
                    self.expect(&Tok::RBracket, "`]`", Some(help))?;
                }
                self.expect(&Tok::Eq, "`=`", Some(help))?;
                let value = self.expr()?;
                Ok(Item::Constraint {
                    name,
                    indices,
                    value,
                    span: Span::new(start, self.prev_end()),
                })
            }
            "basis" => {
                self.bump();
                let decls = self.decls()?;
                if !self.at_keyword("on") {
                    return Err(self.expected("`on`", Some("write `basis phi[j](x) on x in 0..L`")));
                }
                self.bump();
                let var = self.ident("the basis variable")?;
                let var_unit = if self.at(&Tok::LBracket) {
                    Some(self.unit()?)
                } else {
                    None
                };
                self.expect_in("write `basis phi[j](x) on x in 0..L`")?;
                let (lo, hi) = self.range("write `basis phi[j](x) on x in 0..L`")?;
                Ok(Item::Basis {
                    decls,
                    var,
                    var_unit,
                    lo,
                    hi,
                    span: Span::new(start, self.prev_end()),
                })
            }
            "field" => {
                self.bump();
                let decl = self.decl()?;
                self.expect(&Tok::Eq, "`=`", Some("write `field W[i](x) = expression`"))?;
                let value = self.expr()?;
                Ok(Item::Field {
                    decl,
                    value,
                    span: Span::new(start, self.prev_end()),
                })
            }
            "kinetic" | "potential" => {
                self.bump();
                self.expect(&Tok::Eq, "`=`", Some(&format!("write `{kw} = expression`")))?;
                let value = self.expr()?;
                let span = Span::new(start, self.prev_end());
                Ok(if kw == "kinetic" {
                    Item::Kinetic { value, span }
                } else {
                    Item::Potential { value, span }
                })
            }
            "force" => {
                self.bump();
                let target = self.target()?;
                self.expect(
                    &Tok::Eq,
                    "`=`",
                    Some("write `force q = expression` or `force delta[i, j] = expression`"),
                )?;
                let value = self.expr()?;
                Ok(Item::Force {
                    target,
                    value,
                    span: Span::new(start, self.prev_end()),
                })
            }
            _ => Err(self.error(messages::unknown_item(&kw, kw_tok.span, ITEM_KEYWORDS))),
        }
    }

    fn expect_in(&mut self, help: &str) -> PResult<()> {
        if self.at_keyword("in") {
            self.bump();
            Ok(())
        } else {
            Err(self.expected("`in`", Some(help)))
        }
    }

    /// `lo .. hi`.
    fn range(&mut self, help: &str) -> PResult<(Expr, Expr)> {
        let lo = self.expr()?;
        self.expect(&Tok::DotDot, "`..`", Some(help))?;
        let hi = self.expr()?;
        Ok((lo, hi))
    }

    /// The target of a `force`: a name with optional indices.
    fn target(&mut self) -> PResult<Expr> {
        let name = self.ident("the coordinate the force acts on")?;
        let mut span = name.span;
        let indices = if self.at(&Tok::LBracket) {
            let open = self.bump();
            let (list, _) = self.expr_list_h(&Tok::RBracket, "]", open.span)?;
            span = span.to(Span::new(span.start, self.prev_end()));
            list
        } else {
            Vec::new()
        };
        Ok(Expr {
            kind: ExprKind::Name { name, indices },
            span,
        })
    }

    fn decls(&mut self) -> PResult<Vec<Decl>> {
        let mut out = vec![self.decl()?];
        while self.eat(&Tok::Comma) {
            out.push(self.decl()?);
        }
        Ok(out)
    }

    /// `name[i, j](x) [unit] "doc"`. Index brackets must touch the name; a bracket after a
    /// space is the unit.
    fn decl(&mut self) -> PResult<Decl> {
        let name = self.ident("a name to declare")?;
        let start = name.span.start;
        let mut indices = Vec::new();
        if self.at(&Tok::LBracket) && !self.peek().spaced {
            self.bump();
            loop {
                indices.push(self.ident("an index name")?);
                if self.eat(&Tok::Comma) {
                    continue;
                }
                self.expect(&Tok::RBracket, "`,` or `]`", Some("separate the index names with `,` and close the list with `]`, as in `delta[i, j]`"))?;
                break;
            }
        }
        let mut args = Vec::new();
        if self.at(&Tok::LParen) {
            self.bump();
            loop {
                args.push(self.ident("a variable name")?);
                if self.eat(&Tok::Comma) {
                    continue;
                }
                self.expect(&Tok::RParen, "`,` or `)`", Some("separate the variables with `,` and close the list with `)`, as in `phi[j](x)`"))?;
                break;
            }
        }
        let unit = if self.at(&Tok::LBracket) {
            Some(self.unit()?)
        } else {
            None
        };
        let doc = match &self.peek().tok {
            Tok::Str(s) => {
                let s = s.clone();
                self.bump();
                Some(s)
            }
            _ => None,
        };
        Ok(Decl {
            name,
            indices,
            args,
            unit,
            doc,
            span: Span::new(start, self.prev_end()),
        })
    }

    /// `[kg m^2 / s^2]`, `[N*m]`, `[1/m]`, `[1]`, `[s^-1]`.
    fn unit(&mut self) -> PResult<Unit> {
        let open = self.expect(
            &Tok::LBracket,
            "`[`",
            Some("write a unit in brackets, e.g. `[kg m^2 / s^2]`"),
        )?;
        let mut factors: Vec<(Ident, i32)> = Vec::new();
        let mut denominator = false;
        let mut slash: Option<Span> = None;
        loop {
            let t = self.peek().clone();
            match &t.tok {
                Tok::RBracket => {
                    self.bump();
                    break;
                }
                Tok::Star => {
                    self.bump();
                }
                Tok::Slash => {
                    if let Some(first) = slash {
                        return Err(self.error(messages::unit_two_slashes(t.span, first)));
                    }
                    slash = Some(t.span);
                    denominator = true;
                    self.bump();
                }
                Tok::Number { numer, denom, .. } if numer == "1" && denom == "1" => {
                    self.bump();
                }
                Tok::Ident(name) => {
                    self.bump();
                    let ident = Ident {
                        name: name.clone(),
                        span: t.span,
                    };
                    let mut exp: i32 = 1;
                    if self.eat(&Tok::Caret) {
                        let negative = self.eat(&Tok::Minus);
                        let e = self.peek().clone();
                        match &e.tok {
                            Tok::Number {
                                numer,
                                denom,
                                integer: true,
                            } if denom == "1" => {
                                self.bump();
                                let Ok(v) = numer.parse::<i32>() else {
                                    return Err(self.error(messages::unit_exponent(e.span)));
                                };
                                exp = if negative { -v } else { v };
                            }
                            _ => return Err(self.error(messages::unit_exponent(e.span))),
                        }
                    }
                    if denominator {
                        exp = -exp;
                    }
                    factors.push((ident, exp));
                }
                Tok::Comma => {
                    return Err(self.error(messages::unit_comma(t.span)));
                }
                _ => {
                    return Err(self.expected(
                        "a unit name, `*`, `/`, `^` or `]`",
                        Some("write units like `[kg m^2 / s^2]`, `[N*m]`, `[1/m]` or `[1]`"),
                    ));
                }
            }
        }
        let span = Span::new(open.span.start, self.prev_end());
        let text = self
            .source
            .get(span.start + 1..span.end.saturating_sub(1))
            .unwrap_or("")
            .trim()
            .to_string();
        Ok(Unit {
            factors,
            text,
            span,
        })
    }

    // ---- expressions -------------------------------------------------------------------

    fn enter(&mut self) -> PResult<()> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            let t = self.peek().span;
            self.depth -= 1;
            return Err(self.error(messages::too_deep(MAX_DEPTH, t)));
        }
        Ok(())
    }

    fn leave(&mut self) {
        self.depth -= 1;
    }

    /// Checks the height of a tree being built; `h` is its height.
    fn height(&mut self, h: usize, span: Span) -> PResult<usize> {
        if h > MAX_DEPTH {
            Err(self.error(messages::too_deep(MAX_DEPTH, span)))
        } else {
            Ok(h)
        }
    }

    fn expr(&mut self) -> PResult<Expr> {
        self.sum().map(|(e, _)| e)
    }

    /// `term (('+' | '-') term)*`, left associative.
    fn sum(&mut self) -> PResult<(Expr, usize)> {
        let (mut lhs, mut h) = self.product()?;
        loop {
            let op = match self.peek().tok {
                Tok::Plus => BinOp::Add,
                Tok::Minus => BinOp::Sub,
                _ => return Ok((lhs, h)),
            };
            self.bump();
            let (rhs, rh) = self.product()?;
            let span = lhs.span.to(rhs.span);
            h = self.height(h.max(rh) + 1, span)?;
            lhs = binary(op, lhs, rhs);
        }
    }

    /// `unary (('*' | '/') unary)*`, left associative.
    fn product(&mut self) -> PResult<(Expr, usize)> {
        let (mut lhs, mut h) = self.unary()?;
        loop {
            let op = match self.peek().tok {
                Tok::Star => BinOp::Mul,
                Tok::Slash => BinOp::Div,
                _ => return Ok((lhs, h)),
            };
            self.bump();
            let (rhs, rh) = self.unary()?;
            let span = lhs.span.to(rhs.span);
            h = self.height(h.max(rh) + 1, span)?;
            lhs = binary(op, lhs, rhs);
        }
    }

    /// `'-' unary | '+' unary | power`: unary minus binds looser than `^`.
    fn unary(&mut self) -> PResult<(Expr, usize)> {
        self.enter()?;
        let r = self.unary_inner();
        self.leave();
        r
    }

    fn unary_inner(&mut self) -> PResult<(Expr, usize)> {
        let t = self.peek().clone();
        match t.tok {
            Tok::Minus => {
                self.bump();
                let (e, h) = self.unary()?;
                let span = t.span.to(e.span);
                let h = self.height(h + 1, span)?;
                Ok((
                    Expr {
                        kind: ExprKind::Neg(Box::new(e)),
                        span,
                    },
                    h,
                ))
            }
            Tok::Plus => {
                self.bump();
                self.unary()
            }
            _ => self.power(),
        }
    }

    /// `primary ('^' unary)?`: right associative, the exponent may be negative.
    fn power(&mut self) -> PResult<(Expr, usize)> {
        let (base, bh) = self.primary()?;
        if self.eat(&Tok::Caret) {
            let (exp, eh) = self.unary()?;
            let span = base.span.to(exp.span);
            let h = self.height(bh.max(eh) + 1, span)?;
            Ok((binary(BinOp::Pow, base, exp), h))
        } else {
            Ok((base, bh))
        }
    }

    fn primary(&mut self) -> PResult<(Expr, usize)> {
        let t = self.peek().clone();
        match &t.tok {
            Tok::Number { numer, denom, .. } => {
                self.bump();
                Ok((
                    Expr {
                        kind: ExprKind::Number {
                            numer: numer.clone(),
                            denom: denom.clone(),
                        },
                        span: t.span,
                    },
                    1,
                ))
            }
            Tok::LParen => {
                self.bump();
                let (e, h) = self.sum()?;
                if !self.eat(&Tok::RParen) {
                    let here = self.peek().clone();
                    return Err(self.error(messages::unclosed(
                        "(",
                        ")",
                        t.span,
                        &here,
                    )));
                }
                // The parentheses widen the span but add no node.
                Ok((
                    Expr {
                        kind: e.kind,
                        span: Span::new(t.span.start, self.prev_end()),
                    },
                    h,
                ))
            }
            Tok::Ident(kw) if t.line_start && ITEM_KEYWORDS.contains(&kw.as_str()) => {
                Err(self.expected(
                    "an expression",
                    Some("the statement above ends before its expression is complete"),
                ))
            }
            Tok::Ident(_) => {
                let name = self.ident("an expression")?;
                let mut h = 1;
                let mut indices = Vec::new();
                if self.at(&Tok::LBracket) {
                    let open = self.bump();
                    let (list, lh) = self.expr_list_h(&Tok::RBracket, "]", open.span)?;
                    indices = list;
                    h = h.max(lh + 1);
                }
                if self.at(&Tok::LParen) {
                    let open = self.bump();
                    let (args, ah) = self.expr_list_h(&Tok::RParen, ")", open.span)?;
                    let span = Span::new(name.span.start, self.prev_end());
                    let h = self.height(h.max(ah + 1), span)?;
                    return Ok((
                        Expr {
                            kind: ExprKind::Call {
                                func: name,
                                indices,
                                args,
                            },
                            span,
                        },
                        h,
                    ));
                }
                let span = Span::new(name.span.start, self.prev_end());
                Ok((
                    Expr {
                        kind: ExprKind::Name { name, indices },
                        span,
                    },
                    h,
                ))
            }
            _ => Err(self.expected(
                "an expression",
                Some("an expression is a number, a name, a call like `sin(x)`, or a parenthesised expression"),
            )),
        }
    }

    /// A comma-separated list of expressions up to `close` (already past the opener at
    /// `open`), with the greatest height among them.
    fn expr_list_h(
        &mut self,
        close: &Tok,
        close_text: &str,
        open: Span,
    ) -> PResult<(Vec<Expr>, usize)> {
        let mut list = Vec::new();
        let mut h = 0;
        if self.eat(close) {
            return Ok((list, h));
        }
        loop {
            let (e, eh) = self.sum()?;
            h = h.max(eh);
            list.push(e);
            if self.eat(&Tok::Comma) {
                continue;
            }
            if self.eat(close) {
                return Ok((list, h));
            }
            let open_text = if close_text == "]" { "[" } else { "(" };
            let here = self.peek().clone();
            return Err(self.error(messages::unclosed(open_text, close_text, open, &here)));
        }
    }
}

fn binary(op: BinOp, lhs: Expr, rhs: Expr) -> Expr {
    let span = lhs.span.to(rhs.span);
    Expr {
        kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
        span,
    }
}
