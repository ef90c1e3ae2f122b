//! Lagrange's equations: `residual_k = d/dt ∂L/∂q̇_k − ∂L/∂q_k − Q_k` with `L = T − V`.
//!
//! The integrals of T and V are linearised first, so that T is a polynomial in the
//! velocities with modal-integral coefficients; the derivatives then touch only the terms
//! that contain the coordinate (an index from coordinate to terms keeps the cost
//! proportional to the number of distinct terms).

use std::collections::HashMap;

use num_rational::BigRational;
use num_traits::One;

use crate::diagnostics::{Diagnostic, Span, messages};
use crate::lower::Lowered;
use crate::sym::{Atom, ExprId, Linearizer, ModalIntegral, SymError, TermMap};

/// The model after Lagrange's equations, before classification.
#[derive(Clone, Debug)]
pub struct Equations {
    /// The lowered model (its arena now also holds the equations).
    pub lowered: Lowered,
    /// The kinetic energy, linearised.
    pub kinetic: ExprId,
    /// The potential energy, linearised.
    pub potential: ExprId,
    /// The generalized forces, linearised.
    pub forces: Vec<ExprId>,
    /// The constraints φ, linearised, in the order of `lowered.constraints`.
    pub constraints: Vec<ExprId>,
    /// One expanded residual per coordinate.
    pub residuals: Vec<ExprId>,
    /// The modal-integral table.
    pub integrals: Vec<ModalIntegral>,
}

/// Linearises the energies and forms one residual per coordinate.
pub fn lagrange(mut lowered: Lowered) -> Result<Equations, Vec<Diagnostic>> {
    let mut lin = Linearizer::default();
    let ctx = &mut lowered.ctx;
    let kinetic = lin
        .linearize(ctx, lowered.kinetic)
        .map_err(|e| vec![sym_error(e, lowered.kinetic_span)])?;
    let potential = lin
        .linearize(ctx, lowered.potential)
        .map_err(|e| vec![sym_error(e, lowered.potential_span)])?;
    let mut forces = Vec::with_capacity(lowered.forces.len());
    for (&f, &span) in lowered.forces.iter().zip(&lowered.force_spans) {
        forces.push(
            lin.linearize(ctx, f)
                .map_err(|e| vec![sym_error(e, span)])?,
        );
    }
    let mut constraints = Vec::with_capacity(lowered.constraints.len());
    for (_, phi, span) in &lowered.constraints {
        constraints.push(
            lin.linearize(ctx, *phi)
                .map_err(|e| vec![sym_error(e, *span)])?,
        );
    }
    for (e, span, what) in [
        (kinetic, lowered.kinetic_span, "kinetic"),
        (potential, lowered.potential_span, "potential"),
    ] {
        if ctx.depends_on_any(e, |a| matches!(a, Atom::Coord { order, .. } if order >= 2)) {
            return Err(vec![messages::acceleration_in_energy(what, span)]);
        }
    }
    // T and V are expanded: L = T − V is their term-by-term combination (what expanding
    // `T − V` gives, without distributing −1 over a second copy of V).
    let m1 = -BigRational::one();
    let mut l = TermMap::default();
    l.push_one(ctx, kinetic);
    l.push(ctx, potential, &m1);
    let l = l.build(ctx);

    // coordinate atom → the terms of L that contain it
    let mut by_atom: HashMap<Atom, Vec<ExprId>> = HashMap::new();
    for t in ctx.terms(l) {
        for a in ctx.atoms(t).iter() {
            if let Atom::Coord { order, .. } = a
                && *order <= 1
            {
                by_atom.entry(*a).or_default().push(t);
            }
        }
    }
    let n = lowered.coords.len();
    let mut residuals = Vec::with_capacity(n);
    for (k, &force) in forces.iter().enumerate().take(n) {
        let q = Atom::Coord {
            index: k as u32,
            order: 0,
        };
        let v = Atom::Coord {
            index: k as u32,
            order: 1,
        };
        let mut p = TermMap::default();
        for &t in by_atom.get(&v).map(Vec::as_slice).unwrap_or(&[]) {
            let d = ctx.diff(t, v);
            p.push_one(ctx, d);
        }
        let p = p.build(ctx);
        let dp = ctx.dt(p);
        let mut r = TermMap::default();
        r.push_one(ctx, dp);
        for &t in by_atom.get(&q).map(Vec::as_slice).unwrap_or(&[]) {
            let d = ctx.diff(t, q);
            r.push(ctx, d, &m1);
        }
        r.push(ctx, force, &m1);
        let r = r.build(ctx);
        let r = match ctx.expand(r) {
            Ok(r) => r,
            Err(e) => {
                // Blame the force when it alone does not expand; the energies otherwise.
                let span = match ctx.expand(force) {
                    Err(_) => lowered.force_spans[k],
                    Ok(_) => lowered.kinetic_span,
                };
                return Err(vec![sym_error(e, span)]);
            }
        };
        residuals.push(r);
    }
    Ok(Equations {
        lowered,
        kinetic,
        potential,
        forces,
        constraints,
        residuals,
        integrals: lin.integrals,
    })
}

/// Turns an engine error into a diagnostic at `span`.
pub(crate) fn sym_error(e: SymError, span: Span) -> Diagnostic {
    let message = e.to_string();
    match e {
        SymError::TooLarge { .. } => messages::too_large(message, span),
        SymError::NotIntegrable { .. } => messages::not_integrable(message, span),
        SymError::BoundNotConstant { .. } => messages::bounds_not_constant(message, span),
        SymError::DivisionByZero => messages::divided_by_zero(message, span, "division by zero"),
    }
}
