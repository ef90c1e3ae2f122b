//! A text form of the tree that parses back: expressions fully parenthesised, so tests can
//! state a parse in one line and the printer and parser can be checked against each other.

use std::fmt;

use crate::syntax::ast::{BinOp, Expr, ExprKind};

impl fmt::Display for BinOp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        })
    }
}

fn list(f: &mut fmt::Formatter<'_>, open: &str, items: &[Expr], close: &str) -> fmt::Result {
    f.write_str(open)?;
    for (k, e) in items.iter().enumerate() {
        if k > 0 {
            f.write_str(", ")?;
        }
        write!(f, "{e}")?;
    }
    f.write_str(close)
}

/// Numbers print as `n` or `(n / d)`, binary operations as `(a op b)`, negation as `(-a)`.
impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ExprKind::Number { numer, denom } if denom == "1" => f.write_str(numer),
            ExprKind::Number { numer, denom } => write!(f, "({numer} / {denom})"),
            ExprKind::Name { name, indices } => {
                f.write_str(&name.name)?;
                if !indices.is_empty() {
                    list(f, "[", indices, "]")?;
                }
                Ok(())
            }
            ExprKind::Call {
                func,
                indices,
                args,
            } => {
                f.write_str(&func.name)?;
                if !indices.is_empty() {
                    list(f, "[", indices, "]")?;
                }
                list(f, "(", args, ")")
            }
            ExprKind::Neg(e) => write!(f, "(-{e})"),
            ExprKind::Binary(op, a, b) => write!(f, "({a} {op} {b})"),
        }
    }
}
