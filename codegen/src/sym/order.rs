//! The structural total order on expressions that makes sums and products canonical.
//!
//! It depends only on the structure of the nodes, never on `ExprId` creation order, so the
//! canonical form of a sum does not depend on the order its terms were built in.
//!
//! - An expression is compared as its list of factors (a product) or a one-element list,
//!   lexicographically, shorter first on a common prefix — so `x < x*y < y`.
//! - A factor is compared as `(base, exponent)`: `x < x^2 < y`.
//! - Bases (never a power or product) are ordered by kind — number, atom, basis function,
//!   function, integral, sum — then by their fields.

use std::cmp::Ordering;

use super::{Atom, Ctx, ExprId, Node};

fn atom_key(a: Atom) -> (u8, u32, u8) {
    match a {
        Atom::Param(i) => (0, i, 0),
        Atom::Coord { index, order } => (1, index, order),
        Atom::Prescribed { index, order } => (2, index, order),
        Atom::Time => (3, 0, 0),
        Atom::Var(i) => (4, i, 0),
        Atom::ModalIntegral(i) => (5, i, 0),
        Atom::Input(i) => (6, i, 0),
    }
}

/// Set in a [`head`] whose payload orders its kind exactly (up to the tie-breaking fields).
const EXACT: u64 = 1 << 59;

/// A summary of a base node for fast comparison: the kind's rank in the top 4 bits; for
/// atoms, basis functions, functions and integrals also [`EXACT`] and the leading fields
/// packed in order. Two exact heads that differ order their nodes; anything else is
/// decided by the full comparison.
pub(super) fn head(n: &Node) -> u64 {
    let rank = u64::from(rank(n)) << 60;
    let payload = match n {
        Node::Atom(a) => {
            let (kind, index, order) = atom_key(*a);
            Some((u64::from(kind) << 40) | (u64::from(index) << 8) | u64::from(order))
        }
        Node::Basis {
            family,
            mode,
            deriv,
            ..
        } => match (
            u64::try_from(*mode),
            *family < (1 << 11),
            *deriv < (1 << 16),
        ) {
            (Ok(m), true, true) if m < (1 << 24) => {
                Some((u64::from(*family) << 40) | (m << 16) | u64::from(*deriv))
            }
            _ => None,
        },
        Node::Func(f, _) => Some(*f as u64),
        Node::Integral { var, .. } => Some(u64::from(*var)),
        _ => None,
    };
    match payload {
        Some(p) => rank | EXACT | p,
        None => rank,
    }
}

fn rank(n: &Node) -> u8 {
    match n {
        Node::Num(_) => 0,
        Node::Atom(_) => 1,
        Node::Basis { .. } => 2,
        Node::Func(..) => 3,
        Node::Integral { .. } => 4,
        Node::Add(_) => 5,
        Node::Pow(..) => 6,
        Node::Mul(_) => 7,
    }
}

impl Ctx {
    /// The structural total order on expressions (see the module docs).
    pub fn cmp_expr(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let fa: &[ExprId] = match self.node(a) {
            Node::Mul(fs) => fs,
            _ => std::slice::from_ref(&a),
        };
        let fb: &[ExprId] = match self.node(b) {
            Node::Mul(fs) => fs,
            _ => std::slice::from_ref(&b),
        };
        for (x, y) in fa.iter().zip(fb.iter()) {
            let o = self.cmp_factor(*x, *y);
            if o != Ordering::Equal {
                return o;
            }
        }
        fa.len().cmp(&fb.len())
    }

    /// The order on factors of a product: by base, then exponent.
    pub fn cmp_factor(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let (ba, ea) = match self.node(a) {
            Node::Pow(b, e) => (*b, *e),
            _ => (a, 1),
        };
        let (bb, eb) = match self.node(b) {
            Node::Pow(b, e) => (*b, *e),
            _ => (b, 1),
        };
        self.cmp_base(ba, bb).then(ea.cmp(&eb))
    }

    /// The order on bases (non-power, non-product nodes), for merging factor lists.
    pub(crate) fn cmp_base_pub(&self, a: ExprId, b: ExprId) -> Ordering {
        self.cmp_base(a, b)
    }

    fn cmp_list(&self, a: &[ExprId], b: &[ExprId]) -> Ordering {
        for (x, y) in a.iter().zip(b.iter()) {
            let o = self.cmp_expr(*x, *y);
            if o != Ordering::Equal {
                return o;
            }
        }
        a.len().cmp(&b.len())
    }

    fn cmp_base(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let (ha, hb) = (self.heads[a.index()], self.heads[b.index()]);
        if ha >> 60 != hb >> 60 {
            return ha.cmp(&hb);
        }
        if ha & hb & EXACT != 0 && ha != hb {
            return ha.cmp(&hb);
        }
        let (na, nb) = (self.node(a), self.node(b));
        match (na, nb) {
            (Node::Num(x), Node::Num(y)) => x.cmp(y),
            (Node::Atom(x), Node::Atom(y)) => atom_key(*x).cmp(&atom_key(*y)),
            (
                Node::Basis {
                    family: f1,
                    mode: m1,
                    deriv: d1,
                    arg: a1,
                },
                Node::Basis {
                    family: f2,
                    mode: m2,
                    deriv: d2,
                    arg: a2,
                },
            ) => (f1, m1, d1)
                .cmp(&(f2, m2, d2))
                .then_with(|| self.cmp_expr(*a1, *a2)),
            (Node::Func(f1, a1), Node::Func(f2, a2)) => {
                f1.cmp(f2).then_with(|| self.cmp_expr(*a1, *a2))
            }
            (
                Node::Integral {
                    var: v1,
                    lo: l1,
                    hi: h1,
                    body: b1,
                },
                Node::Integral {
                    var: v2,
                    lo: l2,
                    hi: h2,
                    body: b2,
                },
            ) => v1
                .cmp(v2)
                .then_with(|| self.cmp_expr(*b1, *b2))
                .then_with(|| self.cmp_expr(*l1, *l2))
                .then_with(|| self.cmp_expr(*h1, *h2)),
            (Node::Add(x), Node::Add(y)) | (Node::Mul(x), Node::Mul(y)) => self.cmp_list(x, y),
            (Node::Pow(b1, e1), Node::Pow(b2, e2)) => self.cmp_base(*b1, *b2).then(e1.cmp(e2)),
            _ => Ordering::Equal,
        }
    }
}
