//! Holonomic constraints φ(q, p(t), t) = 0 at the levels the runtime needs: the constraint
//! Jacobian `G = ∂φ/∂q`, the velocity right-hand side `ν` (so that `G q̇ = ν`) and the
//! acceleration right-hand side `γ` (so that `G q̈ = γ`).
//!
//! Both are read off the total time derivatives, which the arena computes with the
//! prescribed coordinates entering through t (`ṗ`, `p̈` are atoms of their own):
//! `φ̇ = G q̇ + φ_t`, so `ν = −φ̇|_{q̇=0}`; `φ̈ = G q̈ + Ġ q̇ + 2 φ_qt q̇ + φ_tt`, so
//! `γ = −φ̈|_{q̈=0} = −(Ġ q̇ + 2 ∂²φ/∂q∂t q̇ + ∂²φ/∂t²)`, where ∂/∂t is the derivative along
//! the prescribed motion.

use std::collections::BTreeMap;

use crate::diagnostics::{Diagnostic, Span, messages};
use crate::sym::{Atom, Ctx, ExprId, SymError};
use crate::tables::TableEntry;

/// One holonomic constraint, derived.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// Its flat name (`loop_x_1`), the name of its multiplier and residual in the output.
    pub entry: TableEntry,
    /// φ, which vanishes on the constraint.
    pub phi: ExprId,
    /// Length N: ∂φ/∂q_k, the constraint's row of G.
    pub jacobian: Vec<ExprId>,
    /// ν with `G q̇ = ν` (0 unless φ depends on t or on prescribed coordinates).
    pub velocity_rhs: ExprId,
    /// γ with `G q̈ = γ`.
    pub gamma: ExprId,
}

/// Derives every constraint's row of G, ν and γ; `phis` are linearised (no integrals left).
pub(crate) fn derive(
    ctx: &mut Ctx,
    n: usize,
    phis: &[(TableEntry, ExprId, Span)],
    coords: &[TableEntry],
) -> Result<Vec<Constraint>, Vec<Diagnostic>> {
    let mut out = Vec::with_capacity(phis.len());
    let mut errors = Vec::new();
    for (entry, phi, span) in phis {
        match one(ctx, n, *phi) {
            Ok(c) if c.jacobian.iter().all(|&g| ctx.is_zero(g)) => {
                let names: Vec<&str> = coords.iter().map(|c| c.name.as_str()).collect();
                errors.push(messages::constraint_without_coordinates(
                    &entry.name,
                    *span,
                    &names,
                ));
            }
            Ok(mut c) => {
                c.entry = entry.clone();
                out.push(c);
            }
            Err(e) => errors.push(crate::lagrange::sym_error(e, *span)),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

fn one(ctx: &mut Ctx, n: usize, phi: ExprId) -> Result<Constraint, SymError> {
    let phi = ctx.expand(phi)?;
    let mut jacobian = Vec::with_capacity(n);
    for k in 0..n {
        let g = ctx.diff(
            phi,
            Atom::Coord {
                index: k as u32,
                order: 0,
            },
        );
        jacobian.push(ctx.expand(g)?);
    }
    let zero = ctx.zero();
    let order = |o: u8| -> BTreeMap<Atom, ExprId> {
        (0..n as u32)
            .map(|index| (Atom::Coord { index, order: o }, zero))
            .collect()
    };
    let d1 = ctx.dt(phi);
    let d1 = ctx.expand(d1)?;
    let nu = ctx.subs_map(d1, &order(1));
    let nu = ctx.neg(nu);
    let velocity_rhs = ctx.expand(nu)?;
    let d2 = ctx.dt(d1);
    let d2 = ctx.expand(d2)?;
    let gamma = ctx.subs_map(d2, &order(2));
    let gamma = ctx.neg(gamma);
    let gamma = ctx.expand(gamma)?;
    Ok(Constraint {
        entry: TableEntry {
            name: String::new(),
            base: String::new(),
            indices: Vec::new(),
            unit: None,
            doc: None,
        },
        phi,
        jacobian,
        velocity_rhs,
        gamma,
    })
}
