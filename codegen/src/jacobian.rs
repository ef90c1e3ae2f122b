//! The symbolic Jacobians of the classified equations: the tangent stiffness and damping and
//! the derivatives with respect to the prescribed motion, which the emitter prints and the
//! interpreter evaluates.
//!
//! They are derivatives of the residual per coordinate,
//!
//! ```text
//! R_k = d/dt ∂L/∂q̇_k − ∂L/∂q_k − Q_k = Σ_j M_kj q̈_j + Σ_j (K0 + K(t))_kj q_j + Σ_m N_km p̈_m + C_k − F_k,
//! ```
//!
//! which equals `M q̈ − rhs` exactly (classification's add-back invariant), so they are the
//! exact derivatives of what the generated `mass` and `rhs` compute. `∂R/∂q` keeps the
//! accelerations `q̈` where the mass depends on the coordinates (the `∂(M q̈)/∂q` term), and
//! `∂R/∂p` where it depends on a prescribed value; the emitted functions take `q̈` as an
//! argument. Entries are differentiated term by term, and only with respect to the atoms a
//! term contains, so a structurally zero entry is the exact `0` and is never emitted (the
//! 3-RPR models' equations of one chain read only that chain's coordinates: `∂R/∂q` is
//! block-diagonal, `r × r` per chain, by this alone).

use crate::classify::Equation;
use crate::sym::{Atom, Ctx, ExprId, TermMap};

/// The Jacobians of every residual, row `k` for the equation of coordinate `k`; columns are
/// coordinates (`dq`, `dqd`) or prescribed coordinates (`value`, `rate`, `accel`), in
/// declaration order. Structural zeros are the arena's `0`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Jacobians {
    /// `∂R/∂q`, the tangent stiffness (with `∂(M q̈)/∂q`, so it may contain `q̈`).
    pub dq: Vec<Vec<ExprId>>,
    /// `∂R/∂q̇`, the tangent damping.
    pub dqd: Vec<Vec<ExprId>>,
    /// `∂R/∂p` for each prescribed value (may contain `q̈` if the mass reads a value).
    pub value: Vec<Vec<ExprId>>,
    /// `∂R/∂ṗ` for each prescribed rate.
    pub rate: Vec<Vec<ExprId>>,
    /// `∂R/∂p̈` for each prescribed acceleration (the coupling `N`, when it is linear).
    pub accel: Vec<Vec<ExprId>>,
}

/// Which column an atom's derivative goes to, if it is one the Jacobians are taken over.
fn column(a: Atom) -> Option<(usize, usize)> {
    match a {
        Atom::Coord { index, order } if order <= 1 => Some((order as usize, index as usize)),
        Atom::Prescribed { index, order } if order <= 2 => {
            Some((2 + order as usize, index as usize))
        }
        _ => None,
    }
}

/// Differentiates every residual (see the module docs).
pub(crate) fn jacobians(ctx: &mut Ctx, equations: &[Equation], n: usize, np: usize) -> Jacobians {
    let zero = ctx.zero();
    let mut out = Jacobians::default();
    for eq in equations {
        // The five blocks of this row, as sums being built: [dq, dqd, value, rate, accel].
        let widths = [n, n, np, np, np];
        let mut acc: Vec<Vec<Option<TermMap>>> = widths
            .iter()
            .map(|&w| (0..w).map(|_| None).collect())
            .collect();
        for t in ctx.terms(eq.residual) {
            let atoms = ctx.atoms(t);
            for &a in atoms.iter() {
                let Some((block, j)) = column(a) else {
                    continue;
                };
                let d = ctx.diff(t, a);
                if ctx.is_zero(d) {
                    continue;
                }
                acc[block][j]
                    .get_or_insert_with(TermMap::default)
                    .push_one(ctx, d);
            }
        }
        let mut rows = acc.into_iter().map(|block| {
            block
                .into_iter()
                .map(|m| m.map_or(zero, |m| m.build(ctx)))
                .collect::<Vec<_>>()
        });
        let mut next = || rows.next().unwrap_or_default();
        out.dq.push(next());
        out.dqd.push(next());
        out.value.push(next());
        out.rate.push(next());
        out.accel.push(next());
    }
    out
}
