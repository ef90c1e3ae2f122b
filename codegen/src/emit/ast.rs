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

/// What a cached literal is: the same bits print differently as an integer, a float or a
/// suffixed float.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum LitKind {
    Usize,
    F64,
    F64Suffixed,
}

thread_local! {
    /// Literals already built: `Lit::new` re-parses the literal's text, which cost a tenth
    /// of the emission; a clone is cheaper. The cache only saves work: a literal's tree is a
    /// function of its kind and value.
    static LITS: std::cell::RefCell<crate::sym::FxMap<(LitKind, u64), Lit>> =
        Default::default();
}

fn cached(kind: LitKind, bits: u64, make: impl FnOnce() -> Literal) -> Expr {
    let lit = LITS.with(|c| {
        c.borrow_mut()
            .entry((kind, bits))
            .or_insert_with(|| Lit::new(make()))
            .clone()
    });
    Expr::Lit(syn::ExprLit {
        attrs: Vec::new(),
        lit,
    })
}

/// An unsuffixed integer literal.
pub fn usize_lit(n: usize) -> Expr {
    cached(LitKind::Usize, n as u64, || Literal::usize_unsuffixed(n))
}

/// An unsuffixed float literal (`Literal::f64_unsuffixed`).
pub fn f64_lit(v: f64) -> Expr {
    cached(LitKind::F64, v.to_bits(), || Literal::f64_unsuffixed(v))
}

/// A float literal with the `f64` suffix.
pub fn f64_suffixed_lit(v: f64) -> Expr {
    cached(LitKind::F64Suffixed, v.to_bits(), || {
        Literal::f64_suffixed(v)
    })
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
    let init = unparen(init);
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
    let value = unparen(value);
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

/// The expression without outer parentheses: the right side of `=` needs none, and
/// `v[0] = (a - b);` would trip the `unused_parens` lint in the generated code.
fn unparen(mut e: Expr) -> Expr {
    while let Expr::Paren(p) = e {
        e = *p.expr;
    }
    e
}

/// `a::b(args)`.
pub fn call(path: &[&str], args: Vec<Expr>) -> Expr {
    let segments = path
        .iter()
        .map(|s| syn::PathSegment::from(Ident::new(s, Span::call_site())))
        .collect();
    let func = Expr::Path(syn::ExprPath {
        attrs: Vec::new(),
        qself: None,
        path: syn::Path {
            leading_colon: None,
            segments,
        },
    });
    Expr::Call(syn::ExprCall {
        attrs: Vec::new(),
        func: Box::new(func),
        paren_token: Default::default(),
        args: args.into_iter().collect(),
    })
}

/// `&e`.
pub fn reference(e: Expr) -> Expr {
    Expr::Reference(syn::ExprReference {
        attrs: Vec::new(),
        and_token: Default::default(),
        mutability: None,
        expr: Box::new(e),
    })
}

/// A string literal.
pub fn str_lit(s: &str) -> Expr {
    Expr::Lit(syn::ExprLit {
        attrs: Vec::new(),
        lit: Lit::Str(syn::LitStr::new(s, Span::call_site())),
    })
}

/// `Self { a: values[0], … }` from `(field, value)` pairs.
pub fn self_struct(fields: impl IntoIterator<Item = (Ident, Expr)>) -> Expr {
    Expr::Struct(syn::ExprStruct {
        attrs: Vec::new(),
        qself: None,
        path: syn::Path::from(Ident::new("Self", Span::call_site())),
        brace_token: Default::default(),
        fields: fields
            .into_iter()
            .map(|(name, expr)| syn::FieldValue {
                attrs: Vec::new(),
                member: Member::Named(name),
                colon_token: Some(Default::default()),
                expr,
            })
            .collect(),
        dot2_token: None,
        rest: None,
    })
}

/// `match name { "a" => Some(self.a), …, _ => None, }` over field names.
pub fn get_by_name(names: &[&str]) -> Expr {
    let arm = |pat: syn::Pat, body: Expr| syn::Arm {
        attrs: Vec::new(),
        pat,
        fat_arrow_token: Default::default(),
        body: Box::new(body),
        comma: Some(Default::default()),
    };
    let mut arms: Vec<syn::Arm> = names
        .iter()
        .map(|n| {
            let pat = syn::Pat::Lit(syn::ExprLit {
                attrs: Vec::new(),
                lit: Lit::Str(syn::LitStr::new(n, Span::call_site())),
            });
            let value = field(var("self"), n);
            arm(pat, call(&["Some"], vec![value]))
        })
        .collect();
    let wild = syn::Pat::Wild(syn::PatWild {
        attrs: Vec::new(),
        underscore_token: Default::default(),
    });
    arms.push(arm(wild, var("None")));
    Expr::Match(syn::ExprMatch {
        attrs: Vec::new(),
        match_token: Default::default(),
        expr: Box::new(var("name")),
        brace_token: Default::default(),
        arms,
    })
}

/// `#[doc = "…"] pub name: f64` fields.
pub fn f64_fields(fields: impl IntoIterator<Item = (String, String)>) -> syn::Fields {
    let f64_ty = syn::Type::Path(syn::TypePath {
        attrs: Vec::new(),
        qself: None,
        path: syn::Path::from(Ident::new("f64", Span::call_site())),
    });
    let named = fields
        .into_iter()
        .map(|(name, doc)| syn::Field {
            attrs: vec![syn::Attribute {
                pound_token: Default::default(),
                style: syn::AttrStyle::Outer,
                bracket_token: Default::default(),
                meta: syn::Meta::NameValue(syn::MetaNameValue {
                    path: syn::Path::from(Ident::new("doc", Span::call_site())),
                    eq_token: Default::default(),
                    value: str_lit(&doc),
                }),
            }],
            vis: syn::Visibility::Public(Default::default()),
            modifiers: Default::default(),
            ident: Some(Ident::new(&name, Span::call_site())),
            colon_token: Some(Default::default()),
            ty: f64_ty.clone(),
            default: None,
        })
        .collect();
    syn::Fields::Named(syn::FieldsNamed {
        brace_token: Default::default(),
        named,
    })
}
