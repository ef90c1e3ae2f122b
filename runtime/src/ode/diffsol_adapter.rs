//! diffsol's BDF and ESDIRK3(4) on the first-order form of a model, fed its tangent Jacobian.
//!
//! diffsol (0.20) works on its own containers over nalgebra 0.35 (and always builds faer),
//! while flexdyn's models use nalgebra 0.34, the version `ode_solvers` shares. The two meet
//! only through slices: diffsol's closures receive `&[f64]`, which are copied into the
//! models' fixed-size vectors (what [`FirstOrder`] does for every solver), so no conversion
//! between the nalgebra versions is needed and no type of one crosses into the other.
//!
//! diffsol asks for the Jacobian as products `J v` and builds the dense matrix from `2 N` of
//! them (one per unit vector). The Jacobian of `[q̇; q̈]` is evaluated once per point
//! (`[[0, I], [−M⁻¹ K_t, −M⁻¹ C_t]]` from [`Dynamics::tangent`], see
//! [`first_order_jacobian`]) and kept while the products ask for the same state and time.

use std::cell::{Cell, RefCell};

use diffsol::error::OdeSolverError;
use diffsol::{
    DiffsolError, NalgebraLU, NalgebraMat, OdeBuilder, OdeSolverMethod, OdeSolverStopReason, Vector,
};
use nalgebra::SVector;

use super::adapter::{FirstOrder, Method, Solution};
use super::initial_time;
use super::{OdeError, Stats, Tolerances, acceleration_jacobian, first_order_jacobian};
use crate::dynamics::{Dynamics, DynamicsError, Prescription};

/// The factor between the tolerances asked of [`diffsol_simulate`] and those given to
/// diffsol.
///
/// diffsol's tolerances bound each step's local error, and over an oscillatory response of
/// hundreds of steps the global error adds up to 20–40 times `rtol` (BDF on a forced
/// oscillator, measured in `tests/ode_diffsol.rs`); flexdyn's tolerances are read as bounds on
/// the error of the response (generalized-α controls the error per unit step for that
/// reason). Tightened by this factor, BDF's global error on the tested problems is 0.2–0.6×
/// the requested tolerance and ESDIRK34's 0.6–6× (`tests/ode_diffsol.rs`); a calibration,
/// not a guarantee.
pub const DIFFSOL_TOLERANCE_FACTOR: f64 = 0.01;

/// Which of diffsol's implicit methods [`diffsol_simulate`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiffsolMethod {
    /// Variable-order BDF (NDF formulas, as Matlab's ode15s).
    Bdf,
    /// ESDIRK3(4) of Jørgensen, Kristensen & Thomsen (2018).
    Esdirk34,
}

impl DiffsolMethod {
    fn method(self) -> Method {
        match self {
            DiffsolMethod::Bdf => Method::Bdf,
            DiffsolMethod::Esdirk34 => Method::Esdirk34,
        }
    }
}

/// Settings of [`diffsol_simulate`]; diffsol chooses the first step and controls the rest
/// (with the tolerances scaled by [`DIFFSOL_TOLERANCE_FACTOR`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DiffsolOptions {
    /// Local error tolerances over `[q; q̇]`; `rtol` must be a scalar (diffsol's own rule),
    /// `atol` may have one value per component.
    pub tolerances: Tolerances,
    /// Budget of accepted steps.
    pub max_steps: usize,
}

impl Default for DiffsolOptions {
    fn default() -> Self {
        Self {
            tolerances: Tolerances::default(),
            max_steps: 500_000,
        }
    }
}

/// The first-order Jacobian at the latest point asked for, row-major.
struct JacobianCache {
    t: f64,
    y: Vec<f64>,
    j: Vec<f64>,
}

/// Integrates a model by diffsol's BDF or ESDIRK34 from `q(times[0]) = q0`,
/// `q̇(times[0]) = qd0` and returns `q`, `q̇` at every time of `times` (interpolated by
/// diffsol's dense output).
///
/// # Errors
/// [`OdeError::InvalidTimes`], [`OdeError::ScalarToleranceRequired`] for a per-component
/// `rtol`, [`OdeError::Dynamics`] when the model fails, [`OdeError::TooManySteps`],
/// [`OdeError::StepSizeUnderflow`], and [`OdeError::External`] for diffsol's other failures.
pub fn diffsol_simulate<S, Pr, const N: usize, const P: usize>(
    sys: &S,
    prescription: &Pr,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    times: &[f64],
    method: DiffsolMethod,
    options: &DiffsolOptions,
) -> Result<Solution<N>, OdeError>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    let t0 = initial_time(times, q0, qd0, &S::COORDINATES)?;
    let n2 = 2 * N;
    options.tolerances.validate(n2)?;
    let Some(rtol) = options.tolerances.rtol.scalar() else {
        return Err(OdeError::ScalarToleranceRequired {
            method: method.method(),
        });
    };
    if options.max_steps == 0 {
        return Err(OdeError::InvalidOption {
            name: "max_steps",
            value: 0.0,
            expected: "at least 1",
        });
    }
    let rtol = rtol * DIFFSOL_TOLERANCE_FACTOR;
    let atol: Vec<f64> = (0..n2)
        .map(|i| options.tolerances.atol.at(i) * DIFFSOL_TOLERANCE_FACTOR)
        .collect();
    let drive = FirstOrder::<S, Pr, N, P>::new(sys, prescription);
    let y0: Vec<f64> = q0.iter().chain(qd0.iter()).copied().collect();
    let rhs_calls = Cell::new(0usize);
    let jac_evals = Cell::new(0usize);
    let cache = RefCell::new(JacobianCache {
        t: f64::NAN,
        y: vec![f64::NAN; n2],
        j: vec![0.0; n2 * n2],
    });
    let rhs = |x: &[f64], _p: &[f64], t: f64, dy: &mut [f64]| {
        rhs_calls.set(rhs_calls.get() + 1);
        drive.eval_slices(t, x, dy);
    };
    let jac = |x: &[f64], _p: &[f64], t: f64, v: &[f64], out: &mut [f64]| {
        let mut c = cache.borrow_mut();
        if c.t != t || c.y != x {
            jac_evals.set(jac_evals.get() + 1);
            c.t = t;
            c.y.copy_from_slice(x);
            if !evaluate_jacobian(&drive, t, x, &mut c.j) {
                c.t = f64::NAN;
                c.j.fill(0.0);
            }
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = c.j[i * n2..(i + 1) * n2]
                .iter()
                .zip(v)
                .map(|(a, b)| a * b)
                .sum();
        }
    };
    let init = |_p: &[f64], _t: f64, y: &mut [f64]| y.copy_from_slice(&y0);
    let mut problem = OdeBuilder::<NalgebraMat<f64>>::new()
        .t0(t0)
        .rtol(rtol)
        .atol(atol)
        .rhs_implicit(rhs, jac)
        .init(init, n2)
        .build()
        .map_err(|e| external(method, t0, e))?;
    problem.ode_options.max_number_timesteps = options.max_steps;
    let result = match method {
        DiffsolMethod::Bdf => {
            let solver = problem
                .bdf::<NalgebraLU<f64>>()
                .map_err(|e| external(method, t0, e))?;
            drive_solver::<_, _, S, Pr, N, P>(solver, &drive, times, method)
        }
        DiffsolMethod::Esdirk34 => {
            let solver = problem
                .esdirk34::<NalgebraLU<f64>>()
                .map_err(|e| external(method, t0, e))?;
            drive_solver::<_, _, S, Pr, N, P>(solver, &drive, times, method)
        }
    };
    if let Some(e) = drive.error() {
        return Err(e);
    }
    let (q, qd, mut stats) = result?;
    let per_jacobian = if S::EXACT_TANGENT { 1 } else { 1 + 4 * N };
    stats.evaluations = rhs_calls.get() + per_jacobian * jac_evals.get();
    stats.jacobian_evaluations = jac_evals.get();
    Ok(Solution {
        times: times.to_vec(),
        q,
        qd,
        stats,
        method: method.method(),
    })
}

/// Fills `out` (row-major, `(2N)²`) with the first-order Jacobian at `[q; q̇] = x`; `false`
/// (the error recorded in `drive` when it is the model's) when it cannot be evaluated.
fn evaluate_jacobian<S, Pr, const N: usize, const P: usize>(
    drive: &FirstOrder<'_, S, Pr, N, P>,
    t: f64,
    x: &[f64],
    out: &mut [f64],
) -> bool
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    if drive.has_error() || !x.iter().all(|v| v.is_finite()) {
        return false;
    }
    let q = SVector::<f64, N>::from_column_slice(&x[..N]);
    let qd = SVector::<f64, N>::from_column_slice(&x[N..]);
    let sys = drive.system();
    let jac = drive.with_prescribed(t, |p| {
        let qdd = sys.accelerations(t, &q, &qd, p)?;
        let tangent = sys.tangent(t, &q, &qd, &qdd, p);
        acceleration_jacobian(&tangent).ok_or(DynamicsError::SingularMass { t })
    });
    match jac {
        Some(Ok((dq, dqd))) if dq.iter().chain(dqd.iter()).all(|v| v.is_finite()) => {
            first_order_jacobian(&dq, &dqd, out);
            true
        }
        Some(Err(source)) => {
            drive.record(OdeError::Dynamics { t, source });
            false
        }
        _ => false,
    }
}

type Run<const N: usize> = (Vec<SVector<f64, N>>, Vec<SVector<f64, N>>, Stats);

fn drive_solver<'a, Eqn, Solver, S, Pr, const N: usize, const P: usize>(
    mut solver: Solver,
    drive: &FirstOrder<'_, S, Pr, N, P>,
    times: &[f64],
    method: DiffsolMethod,
) -> Result<Run<N>, OdeError>
where
    Eqn: diffsol::OdeEquations<T = f64> + 'a,
    Solver: OdeSolverMethod<'a, Eqn>,
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    let t0 = times[0];
    let t_end = *times.last().unwrap_or(&t0);
    let mut q = Vec::with_capacity(times.len());
    let mut qd = Vec::with_capacity(times.len());
    let mut push = |y: &[f64]| {
        q.push(SVector::<f64, N>::from_column_slice(&y[..N]));
        qd.push(SVector::<f64, N>::from_column_slice(&y[N..2 * N]));
    };
    if t_end > t0 {
        solver
            .set_stop_time(t_end)
            .map_err(|e| external(method, t0, e))?;
    }
    for &t in times {
        if t <= t0 {
            push(&solver.state().y.clone_as_vec());
            continue;
        }
        while solver.state().t < t {
            let now = solver.state().t;
            let reason = solver.step();
            if let Some(e) = drive.error() {
                return Err(e);
            }
            match reason.map_err(|e| external(method, now, e))? {
                OdeSolverStopReason::TstopReached => break,
                OdeSolverStopReason::InternalTimestep | OdeSolverStopReason::RootFound(..) => {}
            }
        }
        let y = solver
            .interpolate(t)
            .map_err(|e| external(method, solver.state().t, e))?;
        push(&y.clone_as_vec());
    }
    let s = solver.get_statistics();
    let stats = Stats {
        accepted: s.number_of_steps,
        rejected: s.number_of_error_test_failures + s.number_of_nonlinear_solver_fails,
        evaluations: 0,
        jacobian_evaluations: 0,
        newton_iterations: s.number_of_nonlinear_solver_iterations,
        factorizations: s.number_of_linear_solver_setups,
    };
    Ok((q, qd, stats))
}

/// diffsol's error as an [`OdeError`], with the time reached.
fn external(method: DiffsolMethod, t: f64, e: DiffsolError) -> OdeError {
    match e {
        DiffsolError::OdeSolverError(OdeSolverError::TooManyTimesteps { time, num_steps }) => {
            OdeError::TooManySteps {
                t: time,
                max_steps: num_steps,
            }
        }
        DiffsolError::OdeSolverError(OdeSolverError::StepSizeTooSmall { time }) => {
            OdeError::StepSizeUnderflow {
                t: time,
                h: f64::EPSILON,
                h_min: f64::EPSILON,
            }
        }
        other => OdeError::External {
            method: method.method(),
            t,
            message: other.to_string(),
        },
    }
}
