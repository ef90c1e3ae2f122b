//! Linearisation of a closed chain on its constraint manifold, by coordinate partitioning.
//!
//! A model with holonomic constraints φ(q, p, t) = 0 (a [`Constraints`] implementation) moves
//! by `M q̈ + Gᵀλ = f(q, q̇, u)`, `G q̈ = γ(q, q̇)`. Split the coordinates into `n = N − C`
//! independent ones `q_i` (named by the caller: the ones [`constrained::assemble`] keeps) and
//! `C` dependent ones `q_d`. Near a consistent point the dependent positions are functions
//! of the independent ones (φ(q_i, q_d) = 0, Newton's iteration) and their rates follow from
//! `G q̇ = ν`, so the motion is the ODE `ż = [q̇_i; q̈_i(q_i, q̇_i, u)]` on `z = [q_i; q̇_i]`,
//! and its linearisation is
//!
//! ```text
//! ż = A z + B u,   y = C z,   A = [[0, I], [∂q̈_i/∂q_i, ∂q̈_i/∂q̇_i]],   B = [0; ∂q̈_i/∂u]
//! ```
//!
//! (the states keep their names: the independent coordinates, then `<q>_dot`).
//!
//! How the derivatives are taken. A change `δz` moves the whole state along the manifold:
//! `δq = T δq_i` with `T = [I; −G_d⁻¹ G_i]` (in the model's coordinate order), and
//! `δq̇ = T δq̇_i + S δq_i`, where `S = [0; −G_d⁻¹ ∂(G q̇ − ν)/∂q · T]` is how the dependent
//! rates turn when the configuration does (zero at rest). Differentiating the KKT system along
//! such a change gives, for `δq̈` and `δλ`,
//!
//! ```text
//! M δq̈ + Gᵀ δλ = −K_t δq − C_t δq̇ − ∂(Gᵀλ)/∂q δq + ∂f/∂u δu
//! G δq̈        = ∂γ/∂q δq + ∂γ/∂q̇ δq̇ − ∂(G q̈)/∂q δq
//! ```
//!
//! with `K_t = ∂(M q̈ − f)/∂q`, `C_t = −∂f/∂q̇` the model's tangent matrices
//! ([`Dynamics::tangent`], exact for generated models) at the constrained `q̈`;
//! `∂(Gᵀλ)/∂q = Σ_k λ_k ∇²φ_k` is the constraint forces' stiffness, which is what makes a
//! pendulum in Cartesian coordinates oscillate at all. The rows of `δq̈` of the independent
//! coordinates are the columns of `A`'s lower blocks and of `B`; each is one KKT solve
//! ([`constrained::solve`], the runtime's Schur complement).
//!
//! **Finite differences.** The [`Constraints`] trait gives `φ`, `G`, `ν`, `γ` but not the
//! second derivatives of φ, so the directional derivatives of the constraint pieces above
//! (`∂(Gᵀλ)/∂q δq`, `∂(G q̈)/∂q δq`, `∂(G q̇ − ν)/∂q δq`, `∂γ/∂q δq`, `∂γ/∂q̇ δq̇`), the
//! derivative of the right-hand side with respect to the model's run-time inputs (which
//! enter the forces only, so the model's tangent does not have them) and the control law's
//! derivatives are taken by Ridders' extrapolation of central differences (two tableaux
//! from different steps, as the generator's Jacobian tests do), each along the manifold's
//! directions `T e_j`, `S e_j`. The dynamics' own derivatives — the large, stiff part, `K_t`
//! of order 1e10 for the 3-RPR links — are the model's exact tangents. The largest relative
//! error Ridders estimates is returned ([`ManifoldStateSpace::derivative_error`]); the
//! constraint pieces of the shipped models are trigonometric polynomials, on which it is
//! 1e-11 or less (the 3-RPR stage; 1e-14 for the pendulum of the tests). The result is
//! checked in `runtime/tests/linearize_constrained.rs` against exact frequencies (a pendulum
//! in Cartesian coordinates, `ω² = g/L`) and the analytic projected form
//! `(Tᵀ M T, Tᵀ (K_t + Σ λ_k ∇²φ_k) T)` at an equilibrium, and in
//! `tests/linearize_closed.rs` against differences of the constrained simulation's
//! accelerations and a minimal-coordinate reference.
//!
//! Inputs. The model's run-time inputs (`INPUTS`, e.g. actuator forces), and, when the model
//! has prescribed coordinates, their accelerations `<p>_ddot` (prescribed values and rates
//! move the manifold itself and are refused as inputs: [`ManifoldError::PrescribedValues`]).
//! With a control law `u = law(t, q, q̇)` the feedback is folded into `A` (closed loop):
//! `A = A_open + B [∂u/∂q_i, ∂u/∂q̇_i]` (the law's derivatives along the manifold, returned
//! as [`ManifoldStateSpace::feedback`]), and the inputs of `B` are then forces added to the
//! law's; a law that returns constants (no control) leaves `A` open loop.

use nalgebra::{DMatrix, DVector, SVector};

use crate::constrained::{self, ConstraintError, Constraints, Control, InputLaw};
use crate::dynamics::{DynamicsError, Prescribed};
use crate::linearize::{Inputs, LinearizeError, OutputRow, StateSpace};

/// The operating point: time, a consistent state and the prescribed motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point<const N: usize, const P: usize> {
    /// Time, s.
    pub t: f64,
    /// Positions (on the constraints).
    pub q: SVector<f64, N>,
    /// Velocities (satisfying `G q̇ = ν`).
    pub qd: SVector<f64, N>,
    /// The prescribed motion at `t`.
    pub p: Prescribed<P>,
}

/// Why a linearisation on the constraint manifold failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ManifoldError {
    /// The operating point is inconsistent (named constraint and violation), the
    /// independent coordinates are not `N − C`, or the KKT system is singular there.
    #[error(transparent)]
    Constraint(#[from] ConstraintError),
    /// An output row of the wrong length, a non-finite tangent.
    #[error(transparent)]
    Linearize(#[from] LinearizeError),
    /// The dependent coordinates cannot be solved for: their block `G_d` of the constraint
    /// Jacobian is singular at the point.
    #[error(
        "at t = {t} s the dependent coordinates cannot be solved for from the constraints: the block of the constraint Jacobian G over {} is singular (smallest singular value {ratio:e} of the largest); the constraints involved are {}. Name other independent coordinates, or linearise away from this singular configuration",
        dependent.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", "),
        constraints.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ")
    )]
    SingularPartition {
        /// Time, s.
        t: f64,
        /// The dependent coordinates that the singular direction moves.
        dependent: Vec<String>,
        /// The constraints whose combination loses rank.
        constraints: Vec<String>,
        /// Smallest over largest singular value of `G_d`.
        ratio: f64,
    },
    /// Prescribed values or rates as inputs of a constrained model.
    #[error(
        "prescribed values and rates cannot be inputs of a linearisation on the constraint manifold (they move the manifold itself); use the prescribed accelerations as inputs"
    )]
    PrescribedValues,
    /// The input names do not match the model's inputs.
    #[error("{got} input names are given for the model's {expected} inputs")]
    InputNames {
        /// Names given.
        got: usize,
        /// Inputs of the model.
        expected: usize,
    },
    /// A derivative taken by differences was not finite.
    #[error(
        "the derivative of {what} at t = {t} s is not finite; check the operating point and the control law"
    )]
    NonFinite {
        /// Which derivative.
        what: String,
        /// Time, s.
        t: f64,
    },
}

/// What to linearise about a point: the partition, the inputs' names, the outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup<'a> {
    /// Indices of the independent coordinates (`N − C` of them), in the order of the states.
    pub independent: &'a [usize],
    /// Names of the model's run-time inputs, in its `INPUTS` order (`NI` of them).
    pub input_names: &'a [&'a str],
    /// Which prescribed quantities are inputs: the accelerations only (values and rates move
    /// the manifold; [`Inputs::All`] is refused for a model with prescribed coordinates).
    pub inputs: Inputs,
    /// Outputs beyond the coordinates, as rows over the full `q`.
    pub extra: &'a [OutputRow],
    /// The relative constraint violation the point may have
    /// ([`constrained::check_consistent`]).
    pub tolerance: f64,
}

/// A closed chain's linearisation on its constraint manifold.
#[derive(Clone, Debug, PartialEq)]
pub struct ManifoldStateSpace {
    /// `A, B, C, D` over `z = [q_i; q̇_i]`: states the independent coordinates and their
    /// `<q>_dot`, inputs the model's `INPUTS` (then `<p>_ddot`), outputs every coordinate
    /// and the caller's rows (each over the full `q`, times `T`).
    pub ss: StateSpace,
    /// Indices of the independent coordinates, in the order of the states.
    pub independent: Vec<usize>,
    /// Indices of the dependent coordinates.
    pub dependent: Vec<usize>,
    /// `T = ∂q/∂q_i`, `N × n`.
    pub tangent_basis: DMatrix<f64>,
    /// `S = ∂q̇/∂q_i` at constant `q̇_i`, `N × n` (zero at rest).
    pub velocity_basis: DMatrix<f64>,
    /// The multipliers at the point, in the order of `CONSTRAINTS`.
    pub lambda: Vec<f64>,
    /// The inputs the law gives at the point.
    pub inputs: Vec<f64>,
    /// `∂u/∂z`, `NI × 2n`: the law's feedback folded into `A` (zero without control).
    pub feedback: DMatrix<f64>,
    /// The largest error Ridders' extrapolation estimated, relative to the largest entry of
    /// the derivative it belongs to.
    pub derivative_error: f64,
}

/// The derivative at 0 of `f` by Ridders' method: central differences at steps `h0 / 1.4^k`
/// extrapolated in a Neville tableau, run from `h0` and from `h0 / 3.7`; the result with the
/// smaller estimated error, and as its error the larger estimate or the distance between
/// the two results, whichever is larger (relative to the result's largest entry).
fn ridders(f: &dyn Fn(f64) -> DVector<f64>, h0: f64) -> (DVector<f64>, f64) {
    let (a, ea) = tableau(f, h0);
    let (b, eb) = tableau(f, h0 / 3.7);
    let apart = (&a - &b).amax();
    let (best, err) = (if ea <= eb { a } else { b }, ea.max(eb).max(apart));
    let scale = best.amax();
    let rel = if scale > 0.0 { err / scale } else { err };
    (best, rel)
}

fn tableau(f: &dyn Fn(f64) -> DVector<f64>, h0: f64) -> (DVector<f64>, f64) {
    const SHRINK: f64 = 1.4;
    const STEPS: usize = 10;
    let central = |h: f64| (f(h) - f(-h)) / (2.0 * h);
    let mut h = h0;
    let mut table: Vec<Vec<DVector<f64>>> = vec![vec![central(h)]];
    let (mut best, mut best_err) = (table[0][0].clone(), f64::INFINITY);
    for i in 1..STEPS {
        h /= SHRINK;
        let mut row = vec![central(h)];
        let mut fac = SHRINK * SHRINK;
        for j in 1..=i {
            let next = (&row[j - 1] * fac - &table[i - 1][j - 1]) / (fac - 1.0);
            fac *= SHRINK * SHRINK;
            let err = (&next - &row[j - 1])
                .amax()
                .max((&next - &table[i - 1][j - 1]).amax());
            if err <= best_err {
                best_err = err;
                best = next.clone();
            }
            row.push(next);
        }
        let stalled = (&row[i] - &table[i - 1][i - 1]).amax() >= 2.0 * best_err;
        table.push(row);
        if stalled || best_err == 0.0 {
            break;
        }
    }
    (best, best_err)
}

fn dynamic<const K: usize>(v: &SVector<f64, K>) -> DVector<f64> {
    DVector::from_column_slice(v.as_slice())
}

fn fixed<const K: usize>(v: &DVector<f64>) -> SVector<f64, K> {
    SVector::<f64, K>::from_fn(|i, _| v[i])
}

/// The state-space model of a constrained `model` on its constraint manifold about the
/// consistent `point`, with `setup.independent` as its coordinates and the inputs set by
/// `control` (see the module docs; a law of constants gives the open-loop model).
///
/// Cost: one KKT solve per state and input, and Ridders' differences of the constraint
/// pieces along each independent direction (about 40 evaluations of `G` and `γ` each).
///
/// # Errors
/// An inconsistent point (the constraint and its violation named), a wrong number of
/// independent coordinates, a singular block `G_d` (the coordinates and constraints named),
/// a singular KKT system, prescribed values as inputs, a non-finite derivative.
pub fn linearize_on_manifold<
    M,
    L,
    const N: usize,
    const P: usize,
    const C: usize,
    const NI: usize,
>(
    model: &M,
    control: Control<'_, M, L, NI>,
    point: &Point<N, P>,
    setup: &Setup<'_>,
) -> Result<ManifoldStateSpace, ManifoldError>
where
    M: Constraints<N, P, C> + Clone,
    L: InputLaw<N, NI>,
{
    let Point { t, q, qd, p } = *point;
    let Setup {
        independent,
        input_names,
        inputs,
        extra,
        tolerance,
    } = *setup;
    if input_names.len() != NI {
        return Err(ManifoldError::InputNames {
            got: input_names.len(),
            expected: NI,
        });
    }
    for row in extra {
        if row.coefficients.len() != N {
            return Err(LinearizeError::OutputLength {
                name: row.name.clone(),
                got: row.coefficients.len(),
                expected: N,
            }
            .into());
        }
    }
    let dependent: Vec<usize> = (0..N).filter(|k| !independent.contains(k)).collect();
    let mut seen = independent.to_vec();
    seen.sort_unstable();
    seen.dedup();
    if dependent.len() != C || seen.len() != independent.len() || seen.iter().any(|&k| k >= N) {
        return Err(ConstraintError::FreeCount {
            given: independent.len(),
            n: N,
            c: C,
            names: M::COORDINATES.iter().map(|s| s.to_string()).collect(),
        }
        .into());
    }
    if inputs == Inputs::All && P > 0 {
        return Err(ManifoldError::PrescribedValues);
    }
    let n = N - C;
    constrained::check_consistent(model, t, &q, &qd, &p, tolerance)?;

    // the model with the law's inputs set
    let mut m = model.clone();
    let u0 = control.law.inputs(t, &q, &qd);
    if !u0.iter().all(|u| u.is_finite()) {
        return Err(ConstraintError::from(DynamicsError::NonFinite {
            what: "an input given by the control law".to_string(),
            t,
        })
        .into());
    }
    *(control.slot)(&mut m) = u0;

    // the partition: G_d, and T = [I; −G_d⁻¹ G_i]
    let g = m.constraint_jacobian(t, &q, &p);
    let gd = DMatrix::from_fn(C, C, |i, j| g[(i, dependent[j])]);
    let gi = DMatrix::from_fn(C, n, |i, j| g[(i, independent[j])]);
    if C > 0 {
        let svd = gd.clone().svd(true, true);
        let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
        let ratio = if smax > 0.0 { smin / smax } else { 0.0 };
        if ratio.is_nan() || ratio <= 1e-10 {
            let k = svd.singular_values.imin();
            let pick = |v: Vec<f64>, names: Vec<String>| -> Vec<String> {
                let big = v.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
                names
                    .into_iter()
                    .zip(v)
                    .filter(|(_, x)| x.abs() >= 0.1 * big)
                    .map(|(s, _)| s)
                    .collect()
            };
            let (dep_names, con_names) = match (&svd.v_t, &svd.u) {
                (Some(vt), Some(u)) => (
                    pick(
                        vt.row(k).iter().copied().collect(),
                        dependent
                            .iter()
                            .map(|&j| M::COORDINATES[j].to_string())
                            .collect(),
                    ),
                    pick(
                        u.column(k).iter().copied().collect(),
                        M::CONSTRAINTS.iter().map(|s| s.to_string()).collect(),
                    ),
                ),
                _ => (
                    dependent
                        .iter()
                        .map(|&j| M::COORDINATES[j].to_string())
                        .collect(),
                    M::CONSTRAINTS.iter().map(|s| s.to_string()).collect(),
                ),
            };
            return Err(ManifoldError::SingularPartition {
                t,
                dependent: dep_names,
                constraints: con_names,
                ratio,
            });
        }
    }
    let lu = gd.lu();
    let solve_d = |r: &DVector<f64>| -> DVector<f64> {
        if C == 0 {
            DVector::zeros(0)
        } else {
            lu.solve(r)
                .unwrap_or_else(|| DVector::from_element(C, f64::NAN))
        }
    };
    let x = if C == 0 {
        DMatrix::zeros(0, n)
    } else {
        lu.solve(&gi)
            .unwrap_or_else(|| DMatrix::from_element(C, n, f64::NAN))
    };
    let mut tb = DMatrix::<f64>::zeros(N, n);
    for (j, &k) in independent.iter().enumerate() {
        tb[(k, j)] = 1.0;
    }
    for (r, &k) in dependent.iter().enumerate() {
        for j in 0..n {
            tb[(k, j)] = -x[(r, j)];
        }
    }

    // q̈, λ and the tangents at the point
    let sol = constrained::accelerations(&m, t, &q, &qd, &p)?;
    let (qdd, lambda) = (sol.qdd, sol.lambda);
    let tangent = m.tangent(t, &q, &qd, &qdd, &p);
    if !tangent.is_finite() {
        return Err(LinearizeError::NonFinite {
            which: "tangent stiffness or damping",
            t,
        }
        .into());
    }
    let mass = tangent.mass;

    let mut worst_error = 0.0_f64;
    let mut derivative = |what: &str,
                          f: &dyn Fn(f64) -> DVector<f64>,
                          h0: f64|
     -> Result<DVector<f64>, ManifoldError> {
        let (d, e) = ridders(f, h0);
        if !d.iter().all(|x| x.is_finite()) {
            return Err(ManifoldError::NonFinite {
                what: what.to_string(),
                t,
            });
        }
        if e.is_finite() {
            worst_error = worst_error.max(e);
        }
        Ok(d)
    };
    let step =
        |d: &SVector<f64, N>, scale: f64| 0.1 * scale.max(1.0) / d.amax().max(f64::MIN_POSITIVE);

    // Along δq = d: [∂(Gᵀλ)/∂q d; ∂(G q̈ − γ)/∂q d; ∂(G q̇ − ν)/∂q d], N + 2C entries.
    let along_q = |d: &SVector<f64, N>| -> Box<dyn Fn(f64) -> DVector<f64> + '_> {
        let (d, m, p) = (*d, &m, p);
        Box::new(move |e: f64| {
            let qe = q + d * e;
            let g = m.constraint_jacobian(t, &qe, &p);
            let force = g.transpose() * lambda;
            let accel = g * qdd - m.constraint_gamma(t, &qe, &qd, &p);
            let vel = g * qd - m.constraint_velocity_rhs(t, &qe, &p);
            let mut out = DVector::zeros(N + 2 * C);
            out.rows_mut(0, N).copy_from(&force);
            out.rows_mut(N, C).copy_from(&accel);
            out.rows_mut(N + C, C).copy_from(&vel);
            out
        })
    };
    // Along δq̇ = d: ∂γ/∂q̇ d.
    let along_qd = |d: &SVector<f64, N>| -> Box<dyn Fn(f64) -> DVector<f64> + '_> {
        let (d, m, p) = (*d, &m, p);
        Box::new(move |e: f64| dynamic(&m.constraint_gamma(t, &q, &(qd + d * e), &p)))
    };

    let kkt =
        |rf: &SVector<f64, N>, rg: &SVector<f64, C>| -> Result<SVector<f64, N>, ManifoldError> {
            Ok(constrained::solve(&mass, rf, &g, rg, &M::CONSTRAINTS, t)?.qdd)
        };

    let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    let mut sb = DMatrix::<f64>::zeros(N, n);
    let qd_scale = qd.amax();
    // columns of q_i
    for j in 0..n {
        let dq: SVector<f64, N> = fixed(&tb.column(j).into_owned());
        let dd = derivative(
            "the constraint pieces along the manifold",
            &*along_q(&dq),
            step(&dq, q.amax()),
        )?;
        let force: SVector<f64, N> = fixed(&dd.rows(0, N).into_owned());
        let accel: SVector<f64, C> = fixed(&dd.rows(N, C).into_owned());
        let vel: DVector<f64> = dd.rows(N + C, C).into_owned();
        // the dependent rates' turn: G_d δq̇_d = −∂(G q̇ − ν)/∂q δq
        let turn = solve_d(&(-vel));
        let mut dqd = SVector::<f64, N>::zeros();
        for (r, &k) in dependent.iter().enumerate() {
            dqd[k] = turn[r];
            sb[(k, j)] = turn[r];
        }
        let gamma_v: SVector<f64, C> = if dqd.amax() > 0.0 {
            fixed(&derivative(
                "γ along the rates",
                &*along_qd(&dqd),
                step(&dqd, qd_scale),
            )?)
        } else {
            SVector::zeros()
        };
        let rf = -(tangent.stiffness * dq) - tangent.damping * dqd - force;
        let rg = gamma_v - accel;
        let col = kkt(&rf, &rg)?;
        for (r, &k) in independent.iter().enumerate() {
            a[(n + r, j)] = col[k];
        }
    }
    // columns of q̇_i
    for j in 0..n {
        let dqd: SVector<f64, N> = fixed(&tb.column(j).into_owned());
        let gamma_v: SVector<f64, C> = fixed(&derivative(
            "γ along the rates",
            &*along_qd(&dqd),
            step(&dqd, qd_scale),
        )?);
        let rf = -(tangent.damping * dqd);
        let col = kkt(&rf, &gamma_v)?;
        for (r, &k) in independent.iter().enumerate() {
            a[(n + r, n + j)] = col[k];
        }
    }

    // inputs: the model's run-time inputs, then the prescribed accelerations
    let mut bu = DMatrix::<f64>::zeros(2 * n, NI);
    for k in 0..NI {
        let h0 = 0.1 * u0[k].abs().max(1.0);
        let mut mk = m.clone();
        let f = move |e: f64| {
            let mut u = u0;
            u[k] += e;
            *(control.slot)(&mut mk) = u;
            dynamic(&mk.rhs(t, &q, &qd, &p))
        };
        // `rhs` takes `&self`, but the slot needs `&mut`: a cell keeps the closure `Fn`.
        let cell = std::cell::RefCell::new(f);
        let dfdu: SVector<f64, N> = fixed(&derivative(
            "the forces by an input",
            &|e| (cell.borrow_mut())(e),
            h0,
        )?);
        let col = kkt(&dfdu, &SVector::zeros())?;
        for (r, &i) in independent.iter().enumerate() {
            bu[(n + r, k)] = col[i];
        }
    }
    let mut names: Vec<String> = input_names.iter().map(|s| s.to_string()).collect();
    let mut b = DMatrix::<f64>::zeros(2 * n, NI + P);
    b.columns_mut(0, NI).copy_from(&bu);
    if P > 0 {
        let pt = m.prescribed_tangent(t, &q, &qd, &qdd, &p);
        if !pt.is_finite() {
            return Err(LinearizeError::NonFinite {
                which: "derivative with respect to the prescribed motion",
                t,
            }
            .into());
        }
        for k in 0..P {
            let h0 = 0.1 * p.accel[k].abs().max(1.0);
            let mm = &m;
            let f = move |e: f64| {
                let mut pe = p;
                pe.accel[k] += e;
                dynamic(&mm.constraint_gamma(t, &q, &qd, &pe))
            };
            let gp: SVector<f64, C> = fixed(&derivative("γ by a prescribed acceleration", &f, h0)?);
            let rf: SVector<f64, N> = -pt.accel.column(k).into_owned();
            let col = kkt(&rf, &gp)?;
            for (r, &i) in independent.iter().enumerate() {
                b[(n + r, NI + k)] = col[i];
            }
            names.push(format!("{}_ddot", M::PRESCRIBED[k]));
        }
    }

    // the law's feedback along the manifold, folded into A
    let mut feedback = DMatrix::<f64>::zeros(NI, 2 * n);
    if NI > 0 {
        for j in 0..n {
            let dq: SVector<f64, N> = fixed(&tb.column(j).into_owned());
            let dv: SVector<f64, N> = fixed(&sb.column(j).into_owned());
            let fq = |e: f64| {
                DVector::from_column_slice(&control.law.inputs(t, &(q + dq * e), &(qd + dv * e)))
            };
            let col = derivative("the control law", &fq, step(&dq, q.amax()))?;
            feedback.column_mut(j).copy_from(&col);
            let fv =
                |e: f64| DVector::from_column_slice(&control.law.inputs(t, &q, &(qd + dq * e)));
            let col = derivative("the control law", &fv, step(&dq, qd_scale))?;
            feedback.column_mut(n + j).copy_from(&col);
        }
        a += &bu * &feedback;
    }

    // outputs: every coordinate and the caller's rows, over q = T q_i
    let mut outputs: Vec<String> = M::COORDINATES.iter().map(|s| s.to_string()).collect();
    outputs.extend(extra.iter().map(|r| r.name.clone()));
    let mut c_full = DMatrix::<f64>::zeros(outputs.len(), N);
    for i in 0..N {
        c_full[(i, i)] = 1.0;
    }
    for (r, row) in extra.iter().enumerate() {
        for (j, v) in row.coefficients.iter().enumerate() {
            c_full[(N + r, j)] = *v;
        }
    }
    let mut c = DMatrix::<f64>::zeros(outputs.len(), 2 * n);
    c.columns_mut(0, n).copy_from(&(&c_full * &tb));
    let d = DMatrix::zeros(outputs.len(), names.len());

    let mut state: Vec<String> = independent
        .iter()
        .map(|&k| M::COORDINATES[k].to_string())
        .collect();
    state.extend(
        independent
            .iter()
            .map(|&k| format!("{}_dot", M::COORDINATES[k])),
    );
    if !a.iter().chain(b.iter()).all(|x| x.is_finite()) {
        return Err(ManifoldError::NonFinite {
            what: "the state-space matrices".to_string(),
            t,
        });
    }
    Ok(ManifoldStateSpace {
        ss: StateSpace {
            t,
            state,
            inputs: names,
            outputs,
            a,
            b,
            c,
            d,
        },
        independent: independent.to_vec(),
        dependent,
        tangent_basis: tb,
        velocity_basis: sb,
        lambda: lambda.iter().copied().collect(),
        inputs: u0.to_vec(),
        feedback,
        derivative_error: worst_error,
    })
}
