//! Classification of each Lagrange residual into mass M, constant stiffness K0, parametric
//! stiffness K(t), coupling N, Coriolis C and forcing F — the [`Derived`] model that
//! emission, the interpreter and the printers consume.
//!
//! Rules, applied term by term to the expanded residual:
//!
//! | the term … | goes to |
//! | --- | --- |
//! | contains q̈_k (linearly) | `mass[k]` (its coefficient) |
//! | contains p̈_m (linearly) | `coupling[m]` |
//! | is `c · q_k` with `c` free of every q and q̇, and of t and prescribed values | `k0[k]` |
//! | is `c · q_k` with `c` free of every q and q̇ but not of t / prescribed values | `kt[k]` |
//! | contains a product of two or more velocities (q̇ or ṗ) | `coriolis` |
//! | anything else (gravity, forces, nonlinear terms) | `forcing`, sign flipped |
//!
//! so that, exactly and symbolically,
//! `residual ≡ Σ_k mass_k q̈_k + Σ_k (k0_k + kt_k) q_k + Σ_m coupling_m p̈_m + coriolis − forcing`.

use num_rational::BigRational;
use num_traits::One;

use crate::constraints::Constraint;
use crate::diagnostics::{Diagnostic, messages};
use crate::lagrange::Equations;
pub use crate::tables::TableEntry;

use crate::sym::{Atom, Ctx, ExprId, Node, TermMap};
pub use crate::sym::{Factor, ModalIntegral};

/// One Lagrange equation, classified.
#[derive(Clone, Debug, PartialEq)]
pub struct Equation {
    /// The coordinate whose equation this is (index into `Derived::coords`).
    pub coord: usize,
    /// `d/dt ∂L/∂q̇ − ∂L/∂q − Q`, expanded.
    pub residual: ExprId,
    /// Length N: the coefficient of q̈_k.
    pub mass: Vec<ExprId>,
    /// Length N: constant stiffness (no t, no prescribed, no q, no velocities).
    pub k0: Vec<ExprId>,
    /// Length N: parametric stiffness (the coefficient depends on prescribed values or t).
    pub kt: Vec<ExprId>,
    /// Length P: the coefficient of the prescribed acceleration p̈_m.
    pub coupling: Vec<ExprId>,
    /// Velocity products (q̇ or ṗ) not already in `kt`.
    pub coriolis: ExprId,
    /// Everything else, moved to the right-hand side (sign flipped).
    pub forcing: ExprId,
}

/// A model derived and classified: the contract between the symbolic passes and emission.
#[derive(Clone, Debug)]
pub struct Derived {
    /// The arena every `ExprId` below points into.
    pub ctx: Ctx,
    /// The model name.
    pub name: String,
    /// The model description.
    pub description: Option<String>,
    /// Parameters, in declaration order (indexed ones row-major); `Atom::Param(i)` is
    /// `params[i]`.
    pub params: Vec<TableEntry>,
    /// Generalized coordinates; `Atom::Coord { index: i, .. }` is `coords[i]`.
    pub coords: Vec<TableEntry>,
    /// Prescribed coordinates; `Atom::Prescribed { index: i, .. }` is `prescribed[i]`.
    pub prescribed: Vec<TableEntry>,
    /// Basis families, in declaration order (the family number).
    pub bases: Vec<TableEntry>,
    /// Run-time inputs, in declaration order (indexed ones row-major); `Atom::Input(i)` is
    /// `inputs[i]`.
    pub inputs: Vec<TableEntry>,
    /// The holonomic constraints with their Jacobian rows, ν and γ (empty: an open chain).
    pub constraints: Vec<Constraint>,
    /// The modal-integral table, deduplicated, in a deterministic order;
    /// `Atom::ModalIntegral(i)` is `integrals[i]`.
    pub integrals: Vec<ModalIntegral>,
    /// Kinetic energy, linearised: only Num/Atom/Add/Mul/Pow/Func nodes.
    pub kinetic: ExprId,
    /// Potential energy, linearised.
    pub potential: ExprId,
    /// The generalized force on each coordinate (0 if none).
    pub forces: Vec<ExprId>,
    /// One classified equation per coordinate, in coordinate order.
    pub equations: Vec<Equation>,
    /// Whether the mass matrix is constant (no q, no t, no prescribed values).
    pub mass_constant: bool,
    /// Whether the model has the form `M q̈ + K0 q + K(t) q = F(t)` with constant M and K0 and
    /// C, F free of q and q̇ — the form the perturbation solver needs.
    pub linear_parametric: bool,
    /// Why the two flags above are what they are, in one or two sentences.
    pub form_reason: String,
    /// The derivatives of every residual with respect to the coordinates, velocities and
    /// prescribed values, rates and accelerations ([`crate::jacobian`]).
    pub jacobians: crate::jacobian::Jacobians,
}

/// Classifies the residuals of [`crate::lagrange::lagrange`] (see the module docs).
pub(crate) fn classify(eqs: Equations) -> Result<Derived, Vec<Diagnostic>> {
    let Equations {
        lowered,
        kinetic,
        potential,
        forces,
        constraints,
        residuals,
        integrals,
    } = eqs;
    let mut ctx = lowered.ctx;
    let n = lowered.coords.len();
    let np = lowered.prescribed.len();
    let mut equations = Vec::with_capacity(n);
    let m1 = -BigRational::one();
    for (k, &residual) in residuals.iter().enumerate() {
        let mut mass: Vec<TermMap> = (0..n).map(|_| TermMap::default()).collect();
        let mut k0: Vec<TermMap> = (0..n).map(|_| TermMap::default()).collect();
        let mut kt: Vec<TermMap> = (0..n).map(|_| TermMap::default()).collect();
        let mut coupling: Vec<TermMap> = (0..np).map(|_| TermMap::default()).collect();
        let mut coriolis = TermMap::default();
        let mut forcing = TermMap::default();
        for t in ctx.terms(residual) {
            let atoms = ctx.atoms(t);
            let accel: Vec<Atom> = atoms
                .iter()
                .copied()
                .filter(|a| matches!(a, Atom::Coord { order, .. } if *order >= 2))
                .collect();
            if !accel.is_empty() {
                let split = if accel.len() == 1 {
                    ctx.degree_in(t, accel[0])
                } else {
                    None
                };
                let split = split.filter(|(deg, rest)| {
                    *deg == 1
                        && !ctx.depends_on_any(*rest, |a| {
                            matches!(
                                a,
                                Atom::Coord { order: 1, .. } | Atom::Prescribed { order: 1, .. }
                            )
                        })
                });
                match (accel[0], split) {
                    (Atom::Coord { index, order: 2 }, Some((1, rest))) => {
                        mass[index as usize].push_one(&mut ctx, rest);
                    }
                    _ => {
                        return Err(vec![messages::not_quadratic_in_velocities(
                            &lowered.coords[k].name,
                            &ctx.text(t),
                            lowered.kinetic_span,
                        )]);
                    }
                }
                continue;
            }
            let paccel: Vec<Atom> = atoms
                .iter()
                .copied()
                .filter(|a| matches!(a, Atom::Prescribed { order, .. } if *order == 2))
                .collect();
            if paccel.len() == 1
                && let Some((1, rest)) = ctx.degree_in(t, paccel[0])
                && let Atom::Prescribed { index, .. } = paccel[0]
            {
                coupling[index as usize].push_one(&mut ctx, rest);
                continue;
            }
            // Inputs change from one evaluation to the next: never a stiffness, always F.
            if atoms.iter().any(|a| matches!(a, Atom::Input(_))) {
                forcing.push(&mut ctx, t, &m1);
                continue;
            }
            let qs: Vec<Atom> = atoms
                .iter()
                .copied()
                .filter(|a| matches!(a, Atom::Coord { order: 0, .. }))
                .collect();
            let has_qdot = atoms
                .iter()
                .any(|a| matches!(a, Atom::Coord { order: 1, .. }));
            if qs.len() == 1
                && !has_qdot
                && let Some((1, rest)) = ctx.degree_in(t, qs[0])
                && let Atom::Coord { index, .. } = qs[0]
            {
                let parametric = atoms
                    .iter()
                    .any(|a| matches!(a, Atom::Prescribed { .. } | Atom::Time));
                let target = if parametric { &mut kt } else { &mut k0 };
                target[index as usize].push_one(&mut ctx, rest);
                continue;
            }
            if velocity_degree(&ctx, t) >= 2 {
                coriolis.push_one(&mut ctx, t);
            } else {
                forcing.push(&mut ctx, t, &m1);
            }
        }
        let build = |v: Vec<TermMap>, ctx: &mut Ctx| {
            v.into_iter().map(|m| m.build(ctx)).collect::<Vec<_>>()
        };
        let mass = build(mass, &mut ctx);
        let k0 = build(k0, &mut ctx);
        let kt = build(kt, &mut ctx);
        let coupling = build(coupling, &mut ctx);
        let coriolis = coriolis.build(&mut ctx);
        let forcing = forcing.build(&mut ctx);
        equations.push(Equation {
            coord: k,
            residual,
            mass,
            k0,
            kt,
            coupling,
            coriolis,
            forcing,
        });
    }
    let phis: Vec<_> = lowered
        .constraints
        .iter()
        .zip(&constraints)
        .map(|((entry, _, span), &phi)| (entry.clone(), phi, *span))
        .collect();
    let constraints = crate::constraints::derive(&mut ctx, n, &phis, &lowered.coords)?;
    if constraints.is_empty() {
        no_inertia(&ctx, &equations, &lowered.coords, lowered.kinetic_span)?;
    }
    let (mass_constant, mut linear_parametric, mut form_reason) =
        model_form(&mut ctx, &equations, &lowered.coords);
    let jacobians = crate::jacobian::jacobians(&mut ctx, &equations, n, np);
    if linear_parametric && !(constraints.is_empty() && lowered.inputs.is_empty()) {
        linear_parametric = false;
        form_reason = if constraints.is_empty() {
            "not linear-parametric: the forces depend on run-time inputs".to_string()
        } else {
            "not linear-parametric: the model has constraints".to_string()
        };
    }
    Ok(Derived {
        ctx,
        name: lowered.name,
        description: lowered.description,
        params: lowered.params,
        coords: lowered.coords,
        prescribed: lowered.prescribed,
        bases: lowered.bases,
        inputs: lowered.inputs,
        constraints,
        integrals,
        kinetic,
        potential,
        forces,
        equations,
        mass_constant,
        linear_parametric,
        form_reason,
        jacobians,
    })
}

/// In a model without constraints every coordinate needs inertia: a mass row that is
/// identically zero makes M singular for every state.
fn no_inertia(
    ctx: &Ctx,
    eqs: &[Equation],
    coords: &[TableEntry],
    kinetic_span: crate::diagnostics::Span,
) -> Result<(), Vec<Diagnostic>> {
    let errors: Vec<Diagnostic> = eqs
        .iter()
        .filter(|eq| eq.mass.iter().all(|&m| ctx.is_zero(m)))
        .map(|eq| messages::no_inertia(&coords[eq.coord].name, kinetic_span))
        .collect();
    if errors.is_empty() {
        Ok(())
    } else {
        Err(errors)
    }
}

/// The total degree of a term in velocities (q̇ and ṗ) appearing as direct factors.
fn velocity_degree(ctx: &Ctx, t: ExprId) -> i64 {
    let mut d = 0;
    for f in ctx.factors(t) {
        let (b, e) = match ctx.node(f) {
            Node::Pow(b, e) => (*b, *e),
            _ => (f, 1),
        };
        if let Some(Atom::Coord { order: 1, .. } | Atom::Prescribed { order: 1, .. }) =
            ctx.as_atom(b)
            && e > 0
        {
            d += e;
        }
    }
    d
}

fn model_form(ctx: &mut Ctx, eqs: &[Equation], coords: &[TableEntry]) -> (bool, bool, String) {
    let mut mass_issue = None;
    let mut rhs_issue = None;
    for eq in eqs {
        for (j, &m) in eq.mass.iter().enumerate() {
            if mass_issue.is_none()
                && ctx.depends_on_any(m, |a| {
                    matches!(a, Atom::Coord { .. } | Atom::Prescribed { .. } | Atom::Time)
                })
            {
                mass_issue = Some(format!(
                    "the mass coefficient of {} in the equation of {} is `{}`, which is not constant",
                    coords[j].name,
                    coords[eq.coord].name,
                    ctx.text(m)
                ));
            }
        }
        for (what, e) in [("Coriolis", eq.coriolis), ("forcing", eq.forcing)] {
            if rhs_issue.is_none()
                && ctx.depends_on_any(e, |a| matches!(a, Atom::Coord { order: 0 | 1, .. }))
            {
                rhs_issue = Some(format!(
                    "the {what} term of the equation of {} depends on the coordinates or their velocities",
                    coords[eq.coord].name
                ));
            }
        }
    }
    let mass_constant = mass_issue.is_none();
    let linear = mass_constant && rhs_issue.is_none();
    let reason = match (&mass_issue, &rhs_issue) {
        (None, None) => "the mass matrix is constant and the Coriolis and forcing terms are free of the coordinates and velocities, so the model has the form M q̈ + (K0 + K(t)) q = F(t) − C(t)".to_string(),
        (Some(m), None) => format!("not linear-parametric: {m}"),
        (None, Some(r)) => format!("the mass matrix is constant, but the model is not linear-parametric: {r}"),
        (Some(m), Some(r)) => format!("not linear-parametric: {m}; and {r}"),
    };
    (mass_constant, linear, reason)
}

mod render;
pub use render::{
    ConstraintSummary, EntrySummary, EquationSummary, IntegralSummary, Summary, render_latex,
    render_text, summary,
};
