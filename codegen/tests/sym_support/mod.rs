//! Test support: a minimal stand-in for the checking pass (numbers, constants, index ranges,
//! symbol tables) so that the symbolic passes can be tested on parsed sources.
#![allow(dead_code)]

use std::collections::BTreeMap;

use flexdyn_codegen::ast::{BinOp, Decl, Expr, ExprKind, Item};
use flexdyn_codegen::derive_checked as derive;
use flexdyn_codegen::{Checked, IndexRange, Symbol, SymbolKind};
use flexdyn_codegen::{Derived, Options};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{ToPrimitive, Zero};

fn value(e: &Expr, consts: &BTreeMap<String, BigRational>) -> BigRational {
    match &e.kind {
        ExprKind::Number { numer, denom } => BigRational::new(
            numer.parse::<BigInt>().expect("numerator"),
            denom.parse::<BigInt>().expect("denominator"),
        ),
        ExprKind::Name { name, .. } => consts.get(&name.name).cloned().expect("known const"),
        ExprKind::Neg(a) => -value(a, consts),
        ExprKind::Binary(op, a, b) => {
            let (x, y) = (value(a, consts), value(b, consts));
            match op {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => {
                    assert!(!y.is_zero());
                    x / y
                }
                BinOp::Pow => {
                    let n = y.to_integer().to_i32().expect("small exponent");
                    num_traits::pow::Pow::pow(x, n)
                }
            }
        }
        ExprKind::Call { .. } => panic!("calls are not constant"),
    }
}

fn symbol(d: &Decl, kind: SymbolKind, order: usize) -> Symbol {
    Symbol {
        name: d.name.name.clone(),
        kind,
        indices: d.indices.iter().map(|i| i.name.clone()).collect(),
        args: d.args.iter().map(|a| a.name.clone()).collect(),
        unit: d.unit.clone(),
        doc: d.doc.clone(),
        span: d.span,
        order,
    }
}

/// Parses and checks `src` with the real checking pass (valid sources only).
pub fn checked(src: &str) -> Checked {
    let ast = match flexdyn_codegen::parse_syntax(src) {
        Ok(m) => m,
        Err(d) => panic!("parse errors: {d:?}"),
    };
    match flexdyn_codegen::check_model(&ast) {
        Ok(c) => c,
        Err(d) => panic!("check errors: {d:?}"),
    }
}

/// Parses `src` and builds its checked model with a minimal stand-in for the checking pass,
/// so that the derivation's own diagnostics can be tested on models the checker would
/// already reject.
pub fn checked_raw(src: &str) -> Checked {
    let ast = match flexdyn_codegen::parse_syntax(src) {
        Ok(m) => m,
        Err(d) => panic!("parse errors: {d:?}"),
    };
    let mut consts = BTreeMap::new();
    let mut indices = BTreeMap::new();
    let mut symbols = BTreeMap::new();
    let mut counts: BTreeMap<&'static str, usize> = BTreeMap::new();
    let mut next = |k: &'static str| {
        let c = counts.entry(k).or_insert(0);
        *c += 1;
        *c - 1
    };
    for item in &ast.items {
        if let Item::Const { name, value: v, .. } = item {
            let r = value(v, &consts);
            consts.insert(name.name.clone(), r);
        }
    }
    for item in &ast.items {
        match item {
            Item::Index { names, lo, hi, .. } => {
                let lo = value(lo, &consts).to_integer().to_i64().expect("lo");
                let hi = value(hi, &consts).to_integer().to_i64().expect("hi");
                for n in names {
                    indices.insert(n.name.clone(), IndexRange { lo, hi });
                }
            }
            Item::Param(ds) => {
                for d in ds {
                    symbols.insert(
                        d.name.name.clone(),
                        symbol(d, SymbolKind::Param, next("param")),
                    );
                }
            }
            Item::Coord(ds) => {
                for d in ds {
                    symbols.insert(
                        d.name.name.clone(),
                        symbol(d, SymbolKind::Coord, next("coord")),
                    );
                }
            }
            Item::Prescribed(ds) => {
                for d in ds {
                    symbols.insert(
                        d.name.name.clone(),
                        symbol(d, SymbolKind::Prescribed, next("presc")),
                    );
                }
            }
            Item::Basis {
                decls, var, lo, hi, ..
            } => {
                for d in decls {
                    symbols.insert(
                        d.name.name.clone(),
                        symbol(
                            d,
                            SymbolKind::Basis {
                                var: var.name.clone(),
                            },
                            next("basis"),
                        ),
                    );
                }
                let vd = Decl {
                    name: var.clone(),
                    indices: Vec::new(),
                    args: Vec::new(),
                    unit: None,
                    doc: None,
                    span: var.span,
                };
                symbols.insert(
                    var.name.clone(),
                    symbol(
                        &vd,
                        SymbolKind::Var {
                            lo: lo.clone(),
                            hi: hi.clone(),
                        },
                        next("var"),
                    ),
                );
            }
            Item::Field { decl, value: v, .. } => {
                symbols.insert(
                    decl.name.name.clone(),
                    symbol(decl, SymbolKind::Field { value: v.clone() }, next("field")),
                );
            }
            _ => {}
        }
    }
    Checked {
        ast,
        consts,
        indices,
        symbols,
    }
}

/// Parses, checks and derives `src` with the default options.
pub fn derive_src(src: &str) -> Derived {
    match derive(&checked(src), &Options::default()) {
        Ok(d) => d,
        Err(e) => panic!("derivation failed: {e:?}"),
    }
}

/// Derivation errors of `src`.
pub fn derive_err(src: &str, opts: &Options) -> Vec<flexdyn_codegen::Diagnostic> {
    match derive(&checked_raw(src), opts) {
        Ok(_) => panic!("derivation of {src:?} unexpectedly succeeded"),
        Err(e) => e,
    }
}

use flexdyn_codegen::{Ctx, ExprId};

/// Reads `text` in the engine's text form (over the flat names of `ctx.names`: `delta_1_2`,
/// `der(q, 2)`, `t`, modal integrals by table name, functions, numbers, operators) with the
/// library's reader, [`Ctx::parse`].
pub fn expr(ctx: &mut Ctx, text: &str) -> ExprId {
    ctx.parse(text)
        .unwrap_or_else(|e| panic!("{text:?} does not read: {e}"))
}
