//! The interpreter: a [`Derived`] model evaluated at named numbers, without generating code.
//!
//! It serves `flexdyn eval` and is the reference the generated code is compared against.
//! Values are looked up by name:
//!
//! | name | meaning |
//! | --- | --- |
//! | `rho1`, `k_1` | parameters (flat names) |
//! | `delta_1_2`, `delta_1_2_dot` | coordinates and velocities |
//! | `u_1`, `u_1_dot`, `u_1_ddot` | prescribed values and their derivatives |
//! | `t` | time |
//! | `i_phi_1_phi_2` | modal integrals, by table name |
//!
//! The result holds every classified piece as numbers, the mass matrix, the right-hand side
//! `f` of `M q̈ = f` and the accelerations `q̈`; [`jacobian`] adds their derivatives.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{DMatrix, DVector};

use crate::classify::Derived;
use crate::sym::{Atom, ExprId};

/// Why an evaluation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InterpError {
    /// Values the equations need were not given.
    #[error("missing values for {}: give every one of them (e.g. `--set {}=…`)", .names.join(", "), .names[0])]
    Missing {
        /// Every missing name, sorted.
        names: Vec<String>,
    },
    /// A piece evaluated to NaN or infinity.
    #[error(
        "the {piece} of the equation of `{coord}` is not finite ({value}); check the values given"
    )]
    NotFinite {
        /// Which piece (mass, stiffness, …).
        piece: &'static str,
        /// The equation's coordinate.
        coord: String,
        /// The value obtained.
        value: f64,
    },
    /// The mass matrix cannot be inverted.
    #[error("the mass matrix is singular at these values, so the accelerations are undetermined")]
    Singular,
    /// The state violates a constraint.
    #[error(
        "the state violates the constraint `{constraint}`: |φ| = {residual:e}, more than {tolerance:e} relative to the state's scale; give a consistent state (every constraint's residual is 0 to rounding)"
    )]
    Violated {
        /// The constraint (with "(velocity level)" when G q̇ ≠ ν).
        constraint: String,
        /// Its relative residual.
        residual: f64,
        /// The bound.
        tolerance: f64,
    },
    /// The KKT system is singular.
    #[error(
        "the constrained equations are singular at these values: the constraints are redundant (a constraint repeats others) or the mechanism is at a singular position, or a coordinate has neither inertia nor a constraint that fixes it"
    )]
    SingularConstraints,
}

/// Largest relative constraint violation `evaluate` accepts (see [`InterpError::Violated`]).
pub const CONSTRAINT_TOLERANCE: f64 = 1e-9;

/// The constraint pieces at a state and the constrained solution.
#[derive(Clone, Debug)]
pub struct ConstraintEvaluation {
    /// φ (C).
    pub phi: DVector<f64>,
    /// G = ∂φ/∂q (C × N).
    pub jacobian: DMatrix<f64>,
    /// ν with `G q̇ = ν` (C).
    pub velocity_rhs: DVector<f64>,
    /// γ with `G q̈ = γ` (C).
    pub gamma: DVector<f64>,
    /// G q̇ − ν (C).
    pub velocity_residual: DVector<f64>,
    /// The multipliers λ of `M q̈ + Gᵀ λ = f` (C).
    pub lambda: DVector<f64>,
}

/// How the accelerations were solved for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Solver {
    /// Cholesky: the mass matrix is symmetric positive definite, as it must be physically.
    Cholesky,
    /// LU with partial pivoting: the mass matrix was not SPD (worth a look).
    Lu,
}

/// Every classified piece of a model, as numbers.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// M (N × N).
    pub mass: DMatrix<f64>,
    /// K0 (N × N).
    pub k0: DMatrix<f64>,
    /// K(t) (N × N).
    pub kt: DMatrix<f64>,
    /// N (N × P), the coupling to prescribed accelerations.
    pub coupling: DMatrix<f64>,
    /// C (N).
    pub coriolis: DVector<f64>,
    /// F (N).
    pub forcing: DVector<f64>,
    /// The right-hand side `f = F − C − (K0 + K(t)) q − N p̈` of `M q̈ = f`.
    pub rhs: DVector<f64>,
    /// The accelerations `q̈ = M⁻¹ f`.
    pub qddot: DVector<f64>,
    /// How `q̈` was solved for.
    pub solver: Solver,
    /// With constraints: their pieces and multipliers; `qddot` is then the constrained
    /// acceleration, solved from the KKT system `[M Gᵀ; G 0] [q̈; λ] = [f; γ]` by LU with
    /// full pivoting (a method independent of the runtime's Schur complement).
    pub constraints: Option<ConstraintEvaluation>,
}

impl Evaluation {
    /// A JSON form: `{ "mass": [[…]], "k0", "kt", "coupling": rows, "coriolis": […],
    /// "forcing", "rhs", "qddot", "solver": "Cholesky" | "Lu" }`.
    pub fn to_json(&self) -> serde_json::Value {
        let m = |a: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..a.nrows())
                .map(|i| (0..a.ncols()).map(|j| a[(i, j)]).collect())
                .collect()
        };
        let v = |a: &DVector<f64>| -> Vec<f64> { a.iter().copied().collect() };
        let mut json = serde_json::json!({
            "mass": m(&self.mass),
            "k0": m(&self.k0),
            "kt": m(&self.kt),
            "coupling": m(&self.coupling),
            "coriolis": v(&self.coriolis),
            "forcing": v(&self.forcing),
            "rhs": v(&self.rhs),
            "qddot": v(&self.qddot),
            "solver": self.solver,
        });
        if let (Some(c), Some(obj)) = (&self.constraints, json.as_object_mut()) {
            obj.insert("phi".into(), serde_json::json!(v(&c.phi)));
            obj.insert("jacobian".into(), serde_json::json!(m(&c.jacobian)));
            obj.insert("nu".into(), serde_json::json!(v(&c.velocity_rhs)));
            obj.insert("gamma".into(), serde_json::json!(v(&c.gamma)));
            obj.insert(
                "velocity_residual".into(),
                serde_json::json!(v(&c.velocity_residual)),
            );
            obj.insert("lambda".into(), serde_json::json!(v(&c.lambda)));
        }
        json
    }
}

/// The name under which the interpreter looks an atom up (see the module docs).
pub fn value_name(d: &Derived, a: Atom) -> String {
    let suffix = |order: u8| match order {
        0 => String::new(),
        1 => "_dot".to_string(),
        2 => "_ddot".to_string(),
        n => format!("_d{n}"),
    };
    let get = |v: &[crate::tables::TableEntry], i: u32| {
        v.get(i as usize)
            .map(|x| x.name.clone())
            .unwrap_or_else(|| format!("?{i}"))
    };
    match a {
        Atom::Param(i) => get(&d.params, i),
        Atom::Coord { index, order } => get(&d.coords, index) + &suffix(order),
        Atom::Prescribed { index, order } => get(&d.prescribed, index) + &suffix(order),
        Atom::Time => "t".to_string(),
        Atom::Input(i) => get(&d.inputs, i),
        Atom::Var(i) => format!("?var{i}"),
        Atom::ModalIntegral(i) => d
            .integrals
            .get(i as usize)
            .map(|m| m.name.clone())
            .unwrap_or_else(|| format!("?I{i}")),
    }
}

/// Every value name the equations of `d` need (accelerations of coordinates excluded),
/// sorted.
pub fn required_names(d: &Derived) -> Vec<String> {
    let mut atoms = BTreeSet::new();
    for eq in &d.equations {
        d.ctx.collect_atoms(eq.residual, &mut atoms);
    }
    for c in &d.constraints {
        d.ctx.collect_atoms(c.phi, &mut atoms);
        d.ctx.collect_atoms(c.gamma, &mut atoms);
        d.ctx.collect_atoms(c.velocity_rhs, &mut atoms);
    }
    let mut names: Vec<String> = atoms
        .into_iter()
        .filter(|a| !matches!(a, Atom::Coord { order, .. } if *order >= 2))
        .map(|a| value_name(d, a))
        .collect();
    names.sort();
    names.dedup();
    names
}

/// Evaluates every classified piece at `values` and solves for the accelerations.
pub fn evaluate(d: &Derived, values: &BTreeMap<String, f64>) -> Result<Evaluation, InterpError> {
    let missing: Vec<String> = required_names(d)
        .into_iter()
        .filter(|n| !values.contains_key(n))
        .collect();
    if !missing.is_empty() {
        return Err(InterpError::Missing { names: missing });
    }
    let lookup = |a: Atom| values.get(&value_name(d, a)).copied().unwrap_or(f64::NAN);
    let ev = |e: ExprId| d.ctx.eval(e, &lookup);
    let n = d.coords.len();
    let np = d.prescribed.len();
    let mut mass = DMatrix::zeros(n, n);
    let mut k0 = DMatrix::zeros(n, n);
    let mut kt = DMatrix::zeros(n, n);
    let mut coupling = DMatrix::zeros(n, np);
    let mut coriolis = DVector::zeros(n);
    let mut forcing = DVector::zeros(n);
    let finite = |piece: &'static str, k: usize, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(InterpError::NotFinite {
                piece,
                coord: d.coords[k].name.clone(),
                value: v,
            })
        }
    };
    for (k, eq) in d.equations.iter().enumerate() {
        for j in 0..n {
            mass[(k, j)] = finite("mass", k, ev(eq.mass[j]))?;
            k0[(k, j)] = finite("constant stiffness", k, ev(eq.k0[j]))?;
            kt[(k, j)] = finite("parametric stiffness", k, ev(eq.kt[j]))?;
        }
        for m in 0..np {
            coupling[(k, m)] = finite("coupling", k, ev(eq.coupling[m]))?;
        }
        coriolis[k] = finite("Coriolis term", k, ev(eq.coriolis))?;
        forcing[k] = finite("forcing", k, ev(eq.forcing))?;
    }
    let q = DVector::from_fn(n, |k, _| {
        lookup(Atom::Coord {
            index: k as u32,
            order: 0,
        })
    });
    let pdd = DVector::from_fn(np, |m, _| {
        // a prescribed acceleration is needed only where its coupling column is non-zero
        let v = lookup(Atom::Prescribed {
            index: m as u32,
            order: 2,
        });
        if v.is_nan() { 0.0 } else { v }
    });
    let stiff = &k0 + &kt;
    let q = q.map(|v| if v.is_nan() { 0.0 } else { v });
    let rhs = &forcing - &coriolis - stiff * &q - &coupling * &pdd;
    let (qddot, solver, constraints) = if d.constraints.is_empty() {
        let (qddot, solver) = match mass.clone().cholesky() {
            Some(ch) => (ch.solve(&rhs), Solver::Cholesky),
            None => match mass.clone().lu().solve(&rhs) {
                Some(x) => (x, Solver::Lu),
                None => return Err(InterpError::Singular),
            },
        };
        if qddot.iter().any(|v| !v.is_finite()) {
            return Err(InterpError::Singular);
        }
        (qddot, solver, None)
    } else {
        let qd = DVector::from_fn(n, |k, _| {
            lookup(Atom::Coord {
                index: k as u32,
                order: 1,
            })
        });
        let qd = qd.map(|v| if v.is_nan() { 0.0 } else { v });
        let (c, qddot) = constrained(d, &ev, &q, &qd, &mass, &rhs)?;
        (qddot, Solver::Lu, Some(c))
    };
    Ok(Evaluation {
        mass,
        k0,
        kt,
        coupling,
        coriolis,
        forcing,
        rhs,
        qddot,
        solver,
        constraints,
    })
}

/// The Jacobians of a model at one point, as numbers: the derivatives of the residual
/// `R = M q̈ − f` (evaluated at the accelerations `q̈` of the same point) and of the
/// accelerations `q̈ = M⁻¹ f` themselves, `∂q̈/∂x = −M⁻¹ ∂R/∂x`. Rows are coordinates;
/// columns coordinates (`…_dq`, `…_dqdot`) or prescribed coordinates.
#[derive(Clone, Debug)]
pub struct JacobianEvaluation {
    /// `∂R/∂q`, the tangent stiffness, with `∂(M q̈)/∂q`.
    pub dr_dq: DMatrix<f64>,
    /// `∂R/∂q̇`, the tangent damping.
    pub dr_dqdot: DMatrix<f64>,
    /// `∂R/∂p`, `∂R/∂ṗ`, `∂R/∂p̈` (N × P each).
    pub dr_dprescribed: [DMatrix<f64>; 3],
    /// `∂q̈/∂q`.
    pub dqddot_dq: DMatrix<f64>,
    /// `∂q̈/∂q̇`.
    pub dqddot_dqdot: DMatrix<f64>,
    /// `∂q̈/∂p`, `∂q̈/∂ṗ`, `∂q̈/∂p̈` (N × P each).
    pub dqddot_dprescribed: [DMatrix<f64>; 3],
}

impl JacobianEvaluation {
    /// A JSON form: `{ "dqddot_dq": rows, "dqddot_dqdot": rows, "dqddot_dprescribed":
    /// { "value": rows, "rate": rows, "accel": rows } }`.
    pub fn to_json(&self) -> serde_json::Value {
        // `+ 0.0` turns the `−0.0` of `−M⁻¹ 0` into `0`.
        let m = |a: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..a.nrows())
                .map(|i| (0..a.ncols()).map(|j| a[(i, j)] + 0.0).collect())
                .collect()
        };
        let [value, rate, accel] = &self.dqddot_dprescribed;
        serde_json::json!({
            "dqddot_dq": m(&self.dqddot_dq),
            "dqddot_dqdot": m(&self.dqddot_dqdot),
            "dqddot_dprescribed": {
                "value": m(value),
                "rate": m(rate),
                "accel": m(accel),
            },
        })
    }
}

/// Evaluates the symbolic Jacobians of `d` ([`crate::jacobian`]) at `values`, with the
/// accelerations of `ev` (the evaluation at the same values) where `∂(M q̈)/∂·` needs them.
pub fn jacobian(
    d: &Derived,
    values: &BTreeMap<String, f64>,
    ev: &Evaluation,
) -> Result<JacobianEvaluation, InterpError> {
    let lookup = |a: Atom| match a {
        Atom::Coord { index, order: 2 } => ev.qddot[index as usize],
        _ => values.get(&value_name(d, a)).copied().unwrap_or(f64::NAN),
    };
    let n = d.coords.len();
    let np = d.prescribed.len();
    let eval = |rows: &[Vec<ExprId>], cols: usize, piece: &'static str| {
        let mut out = DMatrix::zeros(n, cols);
        for (k, row) in rows.iter().enumerate() {
            for (j, &e) in row.iter().enumerate() {
                if d.ctx.is_zero(e) {
                    continue;
                }
                let v = d.ctx.eval(e, &lookup);
                if !v.is_finite() {
                    return Err(InterpError::NotFinite {
                        piece,
                        coord: d.coords[k].name.clone(),
                        value: v,
                    });
                }
                out[(k, j)] = v;
            }
        }
        Ok(out)
    };
    let j = &d.jacobians;
    let dr_dq = eval(&j.dq, n, "tangent stiffness")?;
    let dr_dqdot = eval(&j.dqd, n, "tangent damping")?;
    let dr_dprescribed = [
        eval(&j.value, np, "derivative in the prescribed values")?,
        eval(&j.rate, np, "derivative in the prescribed rates")?,
        eval(&j.accel, np, "derivative in the prescribed accelerations")?,
    ];
    // −M⁻¹ X, with the factorisation `evaluate` used.
    let solve = |x: &DMatrix<f64>| -> Result<DMatrix<f64>, InterpError> {
        let s = match ev.solver {
            Solver::Cholesky => ev.mass.clone().cholesky().map(|c| c.solve(x)),
            Solver::Lu => ev.mass.clone().lu().solve(x),
        };
        match s {
            Some(s) if s.iter().all(|v| v.is_finite()) => Ok(-s),
            _ => Err(InterpError::Singular),
        }
    };
    Ok(JacobianEvaluation {
        dqddot_dq: solve(&dr_dq)?,
        dqddot_dqdot: solve(&dr_dqdot)?,
        dqddot_dprescribed: [
            solve(&dr_dprescribed[0])?,
            solve(&dr_dprescribed[1])?,
            solve(&dr_dprescribed[2])?,
        ],
        dr_dq,
        dr_dqdot,
        dr_dprescribed,
    })
}

/// The constraint pieces, the consistency check, and q̈, λ from the KKT system.
fn constrained(
    d: &Derived,
    ev: &dyn Fn(ExprId) -> f64,
    q: &DVector<f64>,
    qd: &DVector<f64>,
    mass: &DMatrix<f64>,
    rhs: &DVector<f64>,
) -> Result<(ConstraintEvaluation, DVector<f64>), InterpError> {
    let n = d.coords.len();
    let nc = d.constraints.len();
    let phi = DVector::from_fn(nc, |i, _| ev(d.constraints[i].phi));
    let jacobian = DMatrix::from_fn(nc, n, |i, j| ev(d.constraints[i].jacobian[j]));
    let velocity_rhs = DVector::from_fn(nc, |i, _| ev(d.constraints[i].velocity_rhs));
    let gamma = DVector::from_fn(nc, |i, _| ev(d.constraints[i].gamma));
    let velocity_residual = &jacobian * qd - &velocity_rhs;
    let (qs, vs) = (q.amax(), qd.amax());
    for (res, scale, level) in [
        (&phi, qs, ""),
        (&velocity_residual, vs, " (velocity level)"),
    ] {
        for i in 0..nc {
            let r = res[i].abs() / (scale * jacobian.row(i).amax()).max(1.0);
            if r.is_nan() || r > CONSTRAINT_TOLERANCE {
                return Err(InterpError::Violated {
                    constraint: format!("{}{level}", d.constraints[i].entry.name),
                    residual: r,
                    tolerance: CONSTRAINT_TOLERANCE,
                });
            }
        }
    }
    let mut kkt = DMatrix::zeros(n + nc, n + nc);
    kkt.view_mut((0, 0), (n, n)).copy_from(mass);
    kkt.view_mut((0, n), (n, nc))
        .copy_from(&jacobian.transpose());
    kkt.view_mut((n, 0), (nc, n)).copy_from(&jacobian);
    let mut b = DVector::zeros(n + nc);
    b.rows_mut(0, n).copy_from(rhs);
    b.rows_mut(n, nc).copy_from(&gamma);
    let lu = kkt.full_piv_lu();
    // a relative pivot test: LU "succeeds" on a numerically singular matrix
    let u = lu.u();
    let diag: Vec<f64> = (0..n + nc).map(|i| u[(i, i)].abs()).collect();
    let hi = diag.iter().copied().fold(0.0, f64::max);
    if diag.iter().any(|&x| x.is_nan() || x <= 1e-12 * hi) {
        return Err(InterpError::SingularConstraints);
    }
    let x = lu.solve(&b).ok_or(InterpError::SingularConstraints)?;
    if x.iter().any(|v| !v.is_finite()) {
        return Err(InterpError::SingularConstraints);
    }
    Ok((
        ConstraintEvaluation {
            phi,
            jacobian,
            velocity_rhs,
            gamma,
            velocity_residual,
            lambda: x.rows(n, nc).into_owned(),
        },
        x.rows(0, n).into_owned(),
    ))
}
