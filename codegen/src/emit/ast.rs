//! Builders of `syn` expression trees, so that the large generated bodies are never printed
//! to tokens and parsed back (that round trip was half of the emission time).
//!
//! The trees are exactly those `syn` would parse from the token text the emitter used to
//! write: binary operators associate to the left, and a leading `-` binds to the leftmost
//! operand ([`neg`], [`join`]), so the printed source is unchanged.

use proc_macro2::{Ident, Literal, Span};
use syn::punctuated::Punctuated;
use syn::{BinOp, Expr, Lit, Member, Stmt, UnOp};

/// A literal (`Lit::new` classifies it as an integer or a float from its text).
pub fn lit(l: Literal) -> Expr {
    Expr::Lit(syn::ExprLit {
        attrs: Vec::new(),
        lit: Lit::new(l),
    })
}

/// An unsuffixed integer literal.
pub fn usize_lit(n: usize) -> Expr {
    lit(Literal::usize_unsuffixed(n))
}

/// A one-segment path: a local variable such as `q` or `t3`.
pub fn var(name: &str) -> Expr {
    ident_expr(Ident::new(name, Span::call_site()))
}

/// A path of one identifier.
pub fn ident_expr(id: Ident) -> Expr {
    Expr::Path(syn::ExprPath {
        attrs: Vec::new(),
        qself: None,
        path: syn::Path::from(id),
    })
}

/// `base.name`.
pub fn field(base: Expr, name: &str) -> Expr {
    Expr::Field(syn::ExprField {
        attrs: Vec::new(),
        base: Box::new(base),
        dot_token: Default::default(),
        member: Member::Named(Ident::new(name, Span::call_site())),
    })
}

/// `base[index]`.
pub fn index(base: Expr, index: Expr) -> Expr {
    Expr::Index(syn::ExprIndex {
        attrs: Vec::new(),
        expr: Box::new(base),
        bracket_token: Default::default(),
        index: Box::new(index),
    })
}

/// `base[(i, j)]`.
pub fn index2(base: Expr, i: usize, j: usize) -> Expr {
    let mut elems = Punctuated::new();
    elems.push(usize_lit(i));
    elems.push(usize_lit(j));
    let tuple = Expr::Tuple(syn::ExprTuple {
        attrs: Vec::new(),
        paren_token: Default::default(),
        elems,
    });
    index(base, tuple)
}

/// `(e)`.
pub fn paren(e: Expr) -> Expr {
    Expr::Paren(syn::ExprParen {
        attrs: Vec::new(),
        paren_token: Default::default(),
        expr: Box::new(e),
    })
}

/// `receiver.method(args)`.
pub fn method(receiver: Expr, name: &str, args: Vec<Expr>) -> Expr {
    Expr::MethodCall(syn::ExprMethodCall {
        attrs: Vec::new(),
        receiver: Box::new(receiver),
        dot_token: Default::default(),
        method: Ident::new(name, Span::call_site()),
        turbofish: None,
        paren_token: Default::default(),
        args: args.into_iter().collect(),
    })
}

/// `[a, b, …]`.
pub fn array(elems: Vec<Expr>) -> Expr {
    Expr::Array(syn::ExprArray {
        attrs: Vec::new(),
        bracket_token: Default::default(),
        elems: elems.into_iter().collect(),
    })
}

/// The binary operators the emitter writes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Op {
    Add,
    Sub,
    Mul,
    Div,
}

impl Op {
    fn syn(self) -> BinOp {
        match self {
            Op::Add => BinOp::Add(Default::default()),
            Op::Sub => BinOp::Sub(Default::default()),
            Op::Mul => BinOp::Mul(Default::default()),
            Op::Div => BinOp::Div(Default::default()),
        }
    }
}

/// Precedence of a binary operator the emitter writes (higher binds tighter), or `None`.
fn precedence(op: &BinOp) -> Option<u8> {
    match op {
        BinOp::Add(_) | BinOp::Sub(_) => Some(1),
        BinOp::Mul(_) | BinOp::Div(_) => Some(2),
        _ => None,
    }
}

/// `l op r` as `syn` parses the tokens of `l`, `op`, `r` written one after the other: where
/// `r` is itself a binary expression of no higher precedence, `op` takes its leftmost operand
/// (`a * -b * c` is `(a * -b) * c`).
pub fn join(l: Expr, op: Op, r: Expr) -> Expr {
    let p = if matches!(op, Op::Add | Op::Sub) {
        1
    } else {
        2
    };
    match r {
        Expr::Binary(mut b) if precedence(&b.op).is_some_and(|q| q <= p) => {
            let left = std::mem::replace(&mut *b.left, Expr::Verbatim(Default::default()));
            *b.left = join(l, op, left);
            Expr::Binary(b)
        }
        r => Expr::Binary(syn::ExprBinary {
            attrs: Vec::new(),
            left: Box::new(l),
            op: op.syn(),
            right: Box::new(r),
        }),
    }
}

/// `-e` as `syn` parses a `-` written before the tokens of `e`: the minus binds to the
/// leftmost operand of a binary expression (`-a * b` is `(-a) * b`).
pub fn neg(e: Expr) -> Expr {
    match e {
        Expr::Binary(mut b) if precedence(&b.op).is_some() => {
            let left = std::mem::replace(&mut *b.left, Expr::Verbatim(Default::default()));
            *b.left = neg(left);
            Expr::Binary(b)
        }
        e => Expr::Unary(syn::ExprUnary {
            attrs: Vec::new(),
            op: UnOp::Neg(Default::default()),
            expr: Box::new(e),
        }),
    }
}

/// `let name = init;`.
pub fn let_stmt(name: &str, init: Expr) -> Stmt {
    Stmt::Local(syn::Local {
        attrs: Vec::new(),
        let_token: Default::default(),
        modifiers: Default::default(),
        pat: syn::Pat::Ident(syn::PatIdent {
            attrs: Vec::new(),
            by_ref: None,
            mutability: None,
            ident: Ident::new(name, Span::call_site()),
            subpat: None,
        }),
        init: Some(syn::LocalInit {
            eq_token: Default::default(),
            expr: Box::new(init),
            diverge: None,
        }),
        semi_token: Default::default(),
    })
}

/// `place = value;`.
pub fn assign_stmt(place: Expr, value: Expr) -> Stmt {
    Stmt::Expr(
        Expr::Assign(syn::ExprAssign {
            attrs: Vec::new(),
            left: Box::new(place),
            eq_token: Default::default(),
            right: Box::new(value),
        }),
        Some(Default::default()),
    )
}
