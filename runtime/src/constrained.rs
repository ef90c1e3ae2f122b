//! Closed kinematic chains: the equations of motion with holonomic constraints,
//!
//! ```text
//! M q̈ + Gᵀ λ = f,    G q̈ = γ        (f = rhs: F − K0 q − K(t) q − N a_p − C)
//! ```
//!
//! solved for q̈ and the multipliers λ at every evaluation by the Schur complement on a
//! Cholesky factor of `M` (of `M + GᵀG` when `M` alone is singular: a coordinate without
//! inertia that the constraints determine; `G q̈ = γ` makes the two systems equivalent);
//! projection of a state onto the constraint manifold (position by Newton on φ, velocity
//! onto `G q̇ = ν`, both in the kinetic metric `M`, so the correction is the one of least
//! kinetic energy); consistent initial conditions from the named independent coordinates;
//! the inputs (actuator forces) given by an [`InputLaw`] of `(t, q, q̇)` — a controller,
//! such as `control::PdTracking` — set in the model before every evaluation, with their
//! work integrated beside the state (the energy balance of a driven run).
//! Everything is on fixed-size nalgebra types: no allocation per evaluation.

use nalgebra::{SMatrix, SVector};

use crate::dynamics::{Dynamics, DynamicsError, Prescribed};

/// The constraint pieces of a model with holonomic constraints φ(q, p, t) = 0 (generated
/// models with `constraint` statements implement it).
pub trait Constraints<const N: usize, const P: usize, const C: usize>: Dynamics<N, P> {
    /// Names of the constraints, in the order of λ and φ.
    const CONSTRAINTS: [&'static str; C];
    /// φ(q, p, t), zero on the constraints.
    fn constraint_residual(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> SVector<f64, C>;
    /// The constraint Jacobian `G = ∂φ/∂q`.
    fn constraint_jacobian(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> SMatrix<f64, C, N>;
    /// ν with `G q̇ = ν` (the velocity constraint).
    fn constraint_velocity_rhs(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> SVector<f64, C>;
    /// γ with `G q̈ = γ` (the acceleration constraint).
    fn constraint_gamma(
        &self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> SVector<f64, C>;
}

/// Why a constrained evaluation, projection or initialisation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    /// The constraint Jacobian does not have full row rank: a constraint repeats others.
    #[error(
        "the constraints are redundant or singular at t = {t} s: `{constraint}` is (to rounding) a combination of {}; remove it or fix the mechanism's geometry (a singular position, such as a crank and rod in line, also makes the Jacobian lose rank)",
        if others.is_empty() { "nothing (its Jacobian row is zero)".to_string() } else { others.iter().map(|o| format!("`{o}`")).collect::<Vec<_>>().join(", ") }
    )]
    Redundant {
        /// Time of the evaluation, in seconds.
        t: f64,
        /// The constraint found dependent.
        constraint: String,
        /// The earlier constraints it depends on.
        others: Vec<String>,
    },
    /// Neither `M` nor `M + GᵀG` is positive definite.
    #[error(
        "the mass matrix is singular at t = {t} s and the constraints do not determine the coordinates without inertia; check the kinetic energy and the parameter values"
    )]
    SingularMass {
        /// Time of the evaluation, in seconds.
        t: f64,
    },
    /// Newton's iteration onto the constraints did not converge.
    #[error(
        "Newton's iteration onto the constraints did not converge at t = {t} s: after {iterations} iterations the largest residual is {residual:e}, of `{constraint}`; start closer to an assembled configuration (or check that the independent coordinates can be assembled at all)"
    )]
    Newton {
        /// Time, in seconds.
        t: f64,
        /// Iterations made.
        iterations: usize,
        /// The largest |φ| left.
        residual: f64,
        /// The constraint with that residual.
        constraint: String,
    },
    /// A state that violates a constraint by more than the tolerance.
    #[error(
        "the state violates the constraint `{constraint}` at t = {t} s: |φ| = {residual:e} > {tolerance:e} (relative to the state's scale); give a consistent state, e.g. from the independent coordinates"
    )]
    Violated {
        /// Time, in seconds.
        t: f64,
        /// The constraint.
        constraint: String,
        /// Its |φ|.
        residual: f64,
        /// The bound it exceeds.
        tolerance: f64,
    },
    /// The independent coordinates named do not leave one dependent coordinate per
    /// constraint.
    #[error(
        "{given} independent coordinates are named, but the model has {n} coordinates and {c} constraints, so {} must be: name them among {}",
        n - c, names.join(", ")
    )]
    FreeCount {
        /// How many were named.
        given: usize,
        /// Coordinates.
        n: usize,
        /// Constraints.
        c: usize,
        /// The coordinate names.
        names: Vec<String>,
    },
    /// The model's unconstrained parts failed.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

/// q̈ and λ at one state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution<const N: usize, const C: usize> {
    /// The accelerations.
    pub qdd: SVector<f64, N>,
    /// The multipliers, one per constraint (`Gᵀ λ` is the constraint force on the left).
    pub lambda: SVector<f64, C>,
}

/// A factor of the kinetic metric: `M`, or `M + GᵀG` when `M` is singular.
fn metric<const N: usize, const C: usize>(
    m: &SMatrix<f64, N, N>,
    g: &SMatrix<f64, C, N>,
    t: f64,
) -> Result<(nalgebra::Cholesky<f64, nalgebra::Const<N>>, bool), ConstraintError> {
    if let Some(ch) = m.cholesky() {
        return Ok((ch, false));
    }
    // scale GᵀG to M so that the sum is well conditioned
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let gtg = g.transpose() * g;
    let w = m + gtg * (scale / gtg.amax().max(f64::MIN_POSITIVE));
    w.cholesky()
        .map(|ch| (ch, true))
        .ok_or(ConstraintError::SingularMass { t })
}

/// Names the first constraint whose row of `g` is (to rounding) a combination of the rows
/// before it, by Gram–Schmidt with reorthogonalisation.
fn redundant<const N: usize, const C: usize>(
    g: &SMatrix<f64, C, N>,
    names: &[&str; C],
    t: f64,
) -> ConstraintError {
    let mut basis: SMatrix<f64, C, N> = SMatrix::zeros();
    let largest = (0..C).map(|k| g.row(k).norm()).fold(0.0, f64::max);
    for k in 0..C {
        let row = g.row(k).transpose();
        let norm = row.norm();
        if norm <= 1e-9 * largest || norm == 0.0 {
            return ConstraintError::Redundant {
                t,
                constraint: names[k].to_string(),
                others: Vec::new(),
            };
        }
        let mut r = row;
        let mut coef = [0.0; C];
        for _ in 0..2 {
            for (j, c) in coef.iter_mut().enumerate().take(k) {
                let b = basis.row(j).transpose();
                let d = b.dot(&r);
                *c += d;
                r -= b * d;
            }
        }
        if r.norm() <= 1e-9 * norm {
            let others = (0..k)
                .filter(|&j| coef[j].abs() > 1e-9 * norm)
                .map(|j| names[j].to_string())
                .collect();
            return ConstraintError::Redundant {
                t,
                constraint: names[k].to_string(),
                others,
            };
        }
        basis.set_row(k, &(r / r.norm()).transpose());
    }
    // full rank by this test but the Schur complement failed: blame the last constraint
    ConstraintError::Redundant {
        t,
        constraint: names[C.saturating_sub(1)].to_string(),
        others: names[..C.saturating_sub(1)]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    }
}

/// Solves `M q̈ + Gᵀ λ = f`, `G q̈ = γ` by the Schur complement `(G W⁻¹ Gᵀ) λ = G W⁻¹ f − γ`
/// on a Cholesky factor of `W = M` (or `M + s GᵀG`, with f + s Gᵀγ, when `M` is singular).
pub fn solve<const N: usize, const C: usize>(
    m: &SMatrix<f64, N, N>,
    f: &SVector<f64, N>,
    g: &SMatrix<f64, C, N>,
    gamma: &SVector<f64, C>,
    names: &[&str; C],
    t: f64,
) -> Result<Solution<N, C>, ConstraintError> {
    let (w, augmented) = metric(m, g, t)?;
    let f = if augmented {
        let scale = m.amax().max(f64::MIN_POSITIVE);
        let gtg_max = (g.transpose() * g).amax().max(f64::MIN_POSITIVE);
        f + g.transpose() * gamma * (scale / gtg_max)
    } else {
        *f
    };
    let wf = w.solve(&f);
    let wg: SMatrix<f64, N, C> = w.solve(&g.transpose());
    let schur: SMatrix<f64, C, C> = g * wg;
    // a relative pivot test: Cholesky succeeds on a nearly singular Schur complement
    let chol = schur
        .cholesky()
        .filter(|ch| {
            let d = ch.l_dirty().diagonal();
            let (lo, hi) = (d.min(), d.max());
            lo > 1e-7 * hi
        })
        .ok_or_else(|| redundant(g, names, t))?;
    let lambda = chol.solve(&(g * wf - gamma));
    let qdd = wf - wg * lambda;
    if !(qdd.iter().chain(lambda.iter()).all(|x| x.is_finite())) {
        return Err(DynamicsError::NonFinite {
            what: "the constrained acceleration".to_string(),
            t,
        }
        .into());
    }
    Ok(Solution { qdd, lambda })
}

/// q̈ and λ of a constrained model at a state.
pub fn accelerations<M, const N: usize, const P: usize, const C: usize>(
    model: &M,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<P>,
) -> Result<Solution<N, C>, ConstraintError>
where
    M: Constraints<N, P, C>,
{
    let m = model.mass(t, q, p);
    let f = model.rhs(t, q, qd, p);
    let g = model.constraint_jacobian(t, q, p);
    let gamma = model.constraint_gamma(t, q, qd, p);
    solve(&m, &f, &g, &gamma, &M::CONSTRAINTS, t)
}

/// The relative violation of each constraint at a state: |φ_i| over the scale
/// `max(1, |q|∞ · max_j |G_ij|)` (φ_i changes by about |G_i| |q| when the state does), and of
/// each velocity constraint |G q̇ − ν|_i over `max(1, |q̇|∞ · max_j |G_ij|)`.
pub fn violations<M, const N: usize, const P: usize, const C: usize>(
    model: &M,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<P>,
) -> (SVector<f64, C>, SVector<f64, C>)
where
    M: Constraints<N, P, C>,
{
    let phi = model.constraint_residual(t, q, p);
    let g = model.constraint_jacobian(t, q, p);
    let vel = g * qd - model.constraint_velocity_rhs(t, q, p);
    let (qs, vs) = (q.amax(), qd.amax());
    let pos = SVector::<f64, C>::from_fn(|i, _| {
        let gi = g.row(i).amax();
        phi[i].abs() / (qs * gi).max(1.0)
    });
    let velr = SVector::<f64, C>::from_fn(|i, _| {
        let gi = g.row(i).amax();
        vel[i].abs() / (vs * gi).max(1.0)
    });
    (pos, velr)
}

/// Refuses a state that violates a constraint (position or velocity level) by more than
/// `tolerance` relative (see [`violations`]), naming the worst constraint.
pub fn check_consistent<M, const N: usize, const P: usize, const C: usize>(
    model: &M,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<P>,
    tolerance: f64,
) -> Result<(), ConstraintError>
where
    M: Constraints<N, P, C>,
{
    let (pos, vel) = violations(model, t, q, qd, p);
    for (v, level) in [(pos, ""), (vel, " (velocity level)")] {
        if let Some((i, &r)) = v
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .filter(|(_, r)| r.is_nan() || **r > tolerance)
        {
            return Err(ConstraintError::Violated {
                t,
                constraint: format!("{}{level}", M::CONSTRAINTS[i]),
                residual: r,
                tolerance,
            });
        }
    }
    Ok(())
}

/// Most Newton iterations of a projection or initialisation.
pub const MAX_NEWTON: usize = 50;

fn worst<const C: usize>(phi: &SVector<f64, C>, names: &[&str; C]) -> (f64, String) {
    let (i, r) = phi
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.abs()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    (r, names.get(i).map_or(String::new(), |s| s.to_string()))
}

/// Projects a state onto the constraints: positions by Newton's iteration
/// `q ← q − W⁻¹Gᵀ (G W⁻¹ Gᵀ)⁻¹ φ(q)` until |φ| ≤ `tol` (absolute), then velocities onto
/// `G q̇ = ν` in one step of the same form (exact: the velocity constraint is linear). `W`
/// is the kinetic metric at the start.
pub fn project<M, const N: usize, const P: usize, const C: usize>(
    model: &M,
    t: f64,
    q: &mut SVector<f64, N>,
    qd: &mut SVector<f64, N>,
    p: &Prescribed<P>,
    tol: f64,
) -> Result<(), ConstraintError>
where
    M: Constraints<N, P, C>,
{
    let m = model.mass(t, q, p);
    let g0 = model.constraint_jacobian(t, q, p);
    let (w, _) = metric(&m, &g0, t)?;
    let step =
        |g: &SMatrix<f64, C, N>, r: &SVector<f64, C>| -> Result<SVector<f64, N>, ConstraintError> {
            let wg: SMatrix<f64, N, C> = w.solve(&g.transpose());
            let s: SMatrix<f64, C, C> = g * wg;
            let ch = s
                .cholesky()
                .ok_or_else(|| redundant(g, &M::CONSTRAINTS, t))?;
            Ok(wg * ch.solve(r))
        };
    let mut phi = model.constraint_residual(t, q, p);
    let mut it = 0;
    while phi.amax() > tol {
        if it == MAX_NEWTON || !phi.iter().all(|x| x.is_finite()) {
            let (residual, constraint) = worst(&phi, &M::CONSTRAINTS);
            return Err(ConstraintError::Newton {
                t,
                iterations: it,
                residual,
                constraint,
            });
        }
        let g = model.constraint_jacobian(t, q, p);
        *q -= step(&g, &phi)?;
        phi = model.constraint_residual(t, q, p);
        it += 1;
    }
    let g = model.constraint_jacobian(t, q, p);
    let r = g * *qd - model.constraint_velocity_rhs(t, q, p);
    *qd -= step(&g, &r)?;
    Ok(())
}

/// Consistent initial conditions: the coordinates whose indices are in `free` keep the
/// values (and rates) given in `q0`, `qd0`; the others — one per constraint — are solved
/// for by Newton's iteration on φ = 0 from their values in `q0` (the starting guess), and
/// their rates from `G q̇ = ν`.
pub fn assemble<M, const N: usize, const P: usize, const C: usize>(
    model: &M,
    t: f64,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    p: &Prescribed<P>,
    free: &[usize],
    tol: f64,
) -> Result<(SVector<f64, N>, SVector<f64, N>), ConstraintError>
where
    M: Constraints<N, P, C>,
{
    let dependent: Vec<usize> = (0..N).filter(|k| !free.contains(k)).collect();
    if dependent.len() != C || free.iter().any(|&k| k >= N) {
        return Err(ConstraintError::FreeCount {
            given: free.len(),
            n: N,
            c: C,
            names: M::COORDINATES.iter().map(|s| s.to_string()).collect(),
        });
    }
    // not on the hot path: a dynamic LU (nalgebra's fixed-size LU needs typenum bounds that a
    // const-generic C does not carry)
    let columns = |g: &SMatrix<f64, C, N>| -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_fn(C, C, |i, j| g[(i, dependent[j])])
    };
    let dynamic = |v: &SVector<f64, C>| nalgebra::DVector::from_fn(C, |i, _| v[i]);
    let mut q = *q0;
    let mut phi = model.constraint_residual(t, &q, p);
    let mut it = 0;
    while phi.amax() > tol {
        let g = model.constraint_jacobian(t, &q, p);
        let lu = columns(&g).lu();
        let dx = match lu.solve(&dynamic(&phi)) {
            Some(dx) if it < MAX_NEWTON && dx.iter().all(|x| x.is_finite()) => dx,
            _ => {
                let (residual, constraint) = worst(&phi, &M::CONSTRAINTS);
                return Err(ConstraintError::Newton {
                    t,
                    iterations: it,
                    residual,
                    constraint,
                });
            }
        };
        for (j, &k) in dependent.iter().enumerate() {
            q[k] -= dx[j];
        }
        phi = model.constraint_residual(t, &q, p);
        it += 1;
    }
    let g = model.constraint_jacobian(t, &q, p);
    let mut qd = *qd0;
    for &k in &dependent {
        qd[k] = 0.0;
    }
    let r = model.constraint_velocity_rhs(t, &q, p) - g * qd;
    let v = columns(&g)
        .lu()
        .solve(&dynamic(&r))
        .ok_or_else(|| redundant(&g, &M::CONSTRAINTS, t))?;
    for (j, &k) in dependent.iter().enumerate() {
        qd[k] = v[j];
    }
    Ok((q, qd))
}

/// Run-time inputs as a function of time and state: a controller. The values are in the
/// order of the model's `INPUTS`; closures `|t, q, q̇| [..]` implement it.
pub trait InputLaw<const N: usize, const NI: usize> {
    /// The inputs at time `t` (s) and state `(q, q̇)`.
    fn inputs(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> [f64; NI];
}

impl<F, const N: usize, const NI: usize> InputLaw<N, NI> for F
where
    F: Fn(f64, &SVector<f64, N>, &SVector<f64, N>) -> [f64; NI],
{
    fn inputs(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> [f64; NI] {
        self(t, q, qd)
    }
}

/// A model's inputs driven by a law: where the model keeps them (for a generated model,
/// `|m| &mut m.inputs`) and the law that sets them before every evaluation.
pub struct Control<'a, M, L, const NI: usize> {
    /// The model's slot of inputs, in `INPUTS` order.
    pub slot: fn(&mut M) -> &mut [f64; NI],
    /// The law that gives them.
    pub law: &'a L,
}

/// The law of [`Control::held`]: no inputs of its own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Held;

impl<const N: usize> InputLaw<N, 0> for Held {
    fn inputs(&self, _t: f64, _q: &SVector<f64, N>, _qd: &SVector<f64, N>) -> [f64; 0] {
        []
    }
}

impl<M> Control<'static, M, Held, 0> {
    /// No law: the model's inputs stay as the caller set them in the model (a generated
    /// model's `inputs`, or `GeneratedModel::inputs_mut`), held constant over the run —
    /// an FMU's inputs over one communication step. Their work is not integrated (the work
    /// column stays zero).
    pub fn held() -> Self {
        Self {
            slot: |_| &mut [],
            law: &Held,
        }
    }
}

impl<M, L, const NI: usize> Clone for Control<'_, M, L, NI> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M, L, const NI: usize> Copy for Control<'_, M, L, NI> {}

/// One controlled evaluation: the law's inputs set in the model, q̈ and λ, and the power of
/// the inputs, `(f(u) − f(0)) · q̇`, their generalized force (the right-hand side's change
/// when they are switched on; inputs enter forces only) times the velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controlled<const N: usize, const C: usize, const NI: usize> {
    /// q̈ and λ.
    pub solution: Solution<N, C>,
    /// The inputs the law gave.
    pub inputs: [f64; NI],
    /// Their power, W.
    pub power: f64,
}

/// q̈, λ and the inputs' power at a state, with the inputs set by `control` (they stay set in
/// `model` afterwards).
pub fn controlled<M, L, const N: usize, const P: usize, const C: usize, const NI: usize>(
    model: &mut M,
    control: Control<'_, M, L, NI>,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<P>,
) -> Result<Controlled<N, C, NI>, ConstraintError>
where
    M: Constraints<N, P, C>,
    L: InputLaw<N, NI>,
{
    let inputs = control.law.inputs(t, q, qd);
    if !inputs.iter().all(|u| u.is_finite()) {
        return Err(DynamicsError::NonFinite {
            what: "an input given by the control law".to_string(),
            t,
        }
        .into());
    }
    *(control.slot)(model) = [0.0; NI];
    let f0 = model.rhs(t, q, qd, p);
    *(control.slot)(model) = inputs;
    let m = model.mass(t, q, p);
    let f = model.rhs(t, q, qd, p);
    let g = model.constraint_jacobian(t, q, p);
    let gamma = model.constraint_gamma(t, q, qd, p);
    let solution = solve(&m, &f, &g, &gamma, &M::CONSTRAINTS, t)?;
    Ok(Controlled {
        solution,
        inputs,
        power: (f - f0).dot(qd),
    })
}

/// The constrained equations as a first-order system on `[q q̇ w]` (three columns: the
/// third holds, in its first row, the work of the inputs) for the runtime's RKF45; the
/// first error of an evaluation is kept and stops the integration.
struct Kkt<'a, M, Pr, L, const N: usize, const P: usize, const C: usize, const NI: usize> {
    model: std::cell::RefCell<M>,
    prescription: &'a Pr,
    control: Control<'a, M, L, NI>,
    error: std::cell::RefCell<Option<ConstraintError>>,
}

impl<M, Pr, L, const N: usize, const P: usize, const C: usize, const NI: usize>
    ode_solvers::System<f64, SMatrix<f64, N, 3>> for Kkt<'_, M, Pr, L, N, P, C, NI>
where
    M: Constraints<N, P, C>,
    Pr: crate::dynamics::Prescription<P>,
    L: InputLaw<N, NI>,
{
    fn system(&self, t: f64, y: &SMatrix<f64, N, 3>, dy: &mut SMatrix<f64, N, 3>) {
        let q = y.column(0).into_owned();
        let qd = y.column(1).into_owned();
        let p = self.prescription.at(t);
        let mut model = self.model.borrow_mut();
        match controlled(&mut *model, self.control, t, &q, &qd, &p) {
            Ok(s) => {
                dy.set_column(0, &qd);
                dy.set_column(1, &s.solution.qdd);
                dy.column_mut(2).fill(0.0);
                dy[(0, 2)] = s.power;
            }
            Err(e) => {
                self.error.borrow_mut().get_or_insert(e);
                dy.fill(f64::NAN);
            }
        }
    }

    fn solout(&mut self, _t: f64, _y: &SMatrix<f64, N, 3>, _dy: &SMatrix<f64, N, 3>) -> bool {
        self.error.borrow().is_some()
    }
}

/// A constrained run: the state, the multipliers and the inputs at every output time.
#[derive(Clone, Debug, PartialEq)]
pub struct Run<const N: usize, const C: usize, const NI: usize> {
    /// The output times.
    pub times: Vec<f64>,
    /// Positions at each time (projected onto the constraints).
    pub q: Vec<SVector<f64, N>>,
    /// Velocities at each time (projected).
    pub qd: Vec<SVector<f64, N>>,
    /// Multipliers at each time.
    pub lambda: Vec<SVector<f64, C>>,
    /// The inputs the law gives at each time.
    pub inputs: Vec<[f64; NI]>,
    /// The work of the inputs from the start to each time, J (integrated with the state:
    /// the integral of their power `(f(u) − f(0)) · q̇`).
    pub work: Vec<f64>,
    /// The largest |φ| met before a projection (the drift one output interval builds up).
    pub max_drift: f64,
    /// Cost of the integration, summed over the intervals.
    pub stats: crate::ode::Stats,
}

/// Why a constrained run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// An evaluation, projection or the initial state.
    #[error(transparent)]
    Constraint(#[from] ConstraintError),
    /// The integrator.
    #[error(transparent)]
    Ode(#[from] crate::ode::OdeError),
}

/// Integrates a constrained model by RKF45 from one output time to the next, projecting
/// position and velocity onto the constraints at each (so the drift never accumulates over
/// more than one output interval), with the inputs set by `control` before every
/// evaluation (constant inputs: a law that returns them); the initial state must be
/// consistent (see [`assemble`]), `start = (t0, q0, q̇0)`; it is projected once more to
/// `tol`. The integrated state is `[q q̇ w]`, column by column (so per-component tolerances
/// have `3 N` entries; the work column has one non-zero entry).
pub fn simulate<M, Pr, L, const N: usize, const P: usize, const C: usize, const NI: usize>(
    model: &M,
    prescription: &Pr,
    control: Control<'_, M, L, NI>,
    start: (f64, &SVector<f64, N>, &SVector<f64, N>),
    times: &[f64],
    options: &crate::ode::Rkf45Options,
    tol: f64,
) -> Result<Run<N, C, NI>, RunError>
where
    M: Constraints<N, P, C> + Clone,
    Pr: crate::dynamics::Prescription<P>,
    L: InputLaw<N, NI>,
{
    let mut sys = Kkt::<M, Pr, L, N, P, C, NI> {
        model: std::cell::RefCell::new(model.clone()),
        prescription,
        control,
        error: std::cell::RefCell::new(None),
    };
    let (t0, q0, qd0) = start;
    let (mut q, mut qd) = (*q0, *qd0);
    let mut work = 0.0;
    let p0 = prescription.at(t0);
    project(model, t0, &mut q, &mut qd, &p0, tol)?;
    let mut run = Run {
        times: Vec::with_capacity(times.len()),
        q: Vec::with_capacity(times.len()),
        qd: Vec::with_capacity(times.len()),
        lambda: Vec::with_capacity(times.len()),
        inputs: Vec::with_capacity(times.len()),
        work: Vec::with_capacity(times.len()),
        max_drift: 0.0,
        stats: crate::ode::Stats::default(),
    };
    let mut t = t0;
    for &tk in times {
        if tk > t {
            let mut y = SMatrix::<f64, N, 3>::zeros();
            y.set_column(0, &q);
            y.set_column(1, &qd);
            y[(0, 2)] = work;
            let out = crate::ode::rkf45(&mut sys, t, &y, &[tk], options);
            if let Some(e) = sys.error.borrow_mut().take() {
                return Err(e.into());
            }
            let out = out?;
            run.stats.add(out.stats);
            let y = out.states[0];
            q = y.column(0).into_owned();
            qd = y.column(1).into_owned();
            work = y[(0, 2)];
            t = tk;
            let p = prescription.at(t);
            run.max_drift = run
                .max_drift
                .max(model.constraint_residual(t, &q, &p).amax());
            project(model, t, &mut q, &mut qd, &p, tol)?;
        }
        let p = prescription.at(t);
        let s = controlled(&mut *sys.model.borrow_mut(), control, t, &q, &qd, &p)?;
        run.times.push(tk);
        run.q.push(q);
        run.qd.push(qd);
        run.lambda.push(s.solution.lambda);
        run.inputs.push(s.inputs);
        run.work.push(work);
    }
    Ok(run)
}
