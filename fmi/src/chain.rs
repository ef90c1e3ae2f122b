//! How an FMU's model moves: an open chain, `M q̈ = rhs`, through the runtime's ODE solvers
//! (Model Exchange and Co-Simulation), or a closed one, `M q̈ + Gᵀλ = f`, `G q̈ = γ`, through
//! the runtime's `constrained` module (Co-Simulation only; `docs/embedding.md` says why).
//!
//! The instance is generic over a [`Chain`]; the FMU crate that `flexdyn fmu` writes picks
//! [`Open`] or [`Closed<C>`] (`export_fmi2!`'s `constraints = C`) from the model. Nothing
//! numeric is done here: the accelerations, the consistent start, the step and its
//! projection are the runtime's, and their typed errors (which name the constraint and the
//! time) become the logger's message.

use flexdyn_runtime::constrained::{self, Constraints, Control};
use flexdyn_runtime::dynamics::Prescription;
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Rkf45Options, Tolerances};
use flexdyn_runtime::{GeneratedModel, Prescribed};

/// The motion at one state: accelerations and, for a closed chain, the multipliers.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion<const N: usize> {
    /// q̈.
    pub qdd: SVector<f64, N>,
    /// λ, one per constraint (empty for an open chain).
    pub lambda: Vec<f64>,
}

/// The state at the end of one communication step.
#[derive(Clone, Debug, PartialEq)]
pub struct Stepped<const N: usize> {
    /// Positions.
    pub q: SVector<f64, N>,
    /// Velocities.
    pub qd: SVector<f64, N>,
    /// The largest |φ| the step built up before its projection (0 for an open chain).
    pub drift: f64,
}

/// Open or closed: what an instance integrates, and how it starts.
pub trait Chain<M: GeneratedModel<N, P>, const N: usize, const P: usize> {
    /// Whether the model has constraints (and the FMU is Co-Simulation only).
    const CLOSED: bool;

    /// q̈ (and λ) at a state.
    ///
    /// # Errors
    /// The runtime's error, as text (a singular mass, redundant constraints, a non-finite
    /// value; with the time and, for constraints, their names).
    fn motion(
        model: &M,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> Result<Motion<N>, String>;

    /// φ(q, p, t), one per constraint (empty for an open chain).
    fn residuals(model: &M, t: f64, q: &SVector<f64, N>, p: &Prescribed<P>) -> Vec<f64>;

    /// A consistent initial state: the coordinates of `free` keep their values and rates,
    /// the others are solved for (an open chain returns the state as given).
    ///
    /// # Errors
    /// Newton's failure or singular constraints, naming the constraint and the time.
    fn assemble(
        model: &M,
        t: f64,
        state: (&SVector<f64, N>, &SVector<f64, N>),
        p: &Prescribed<P>,
        free: &[usize],
    ) -> Result<(SVector<f64, N>, SVector<f64, N>), String>;

    /// One communication step `span = (t, h)`, `[t, t + h]`, by RKF45 at `tol = (rtol,
    /// atol)`, from `state = (q, q̇)`, the model's inputs as set in `model` (held over the
    /// step).
    ///
    /// # Errors
    /// The integrator's or the constraint solve's failure, with the time.
    fn step<Pr: Prescription<P>>(
        model: &M,
        prescription: &Pr,
        span: (f64, f64),
        state: (&SVector<f64, N>, &SVector<f64, N>),
        tol: (f64, f64),
    ) -> Result<Stepped<N>, String>;
}

/// An open chain: `M q̈ = rhs`.
#[derive(Clone, Copy, Debug)]
pub struct Open;

impl<M: GeneratedModel<N, P>, const N: usize, const P: usize> Chain<M, N, P> for Open {
    const CLOSED: bool = false;

    fn motion(
        model: &M,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> Result<Motion<N>, String> {
        let qdd = model
            .accelerations(t, q, qd, p)
            .map_err(|e| e.to_string())?;
        Ok(Motion {
            qdd,
            lambda: Vec::new(),
        })
    }

    fn residuals(_: &M, _: f64, _: &SVector<f64, N>, _: &Prescribed<P>) -> Vec<f64> {
        Vec::new()
    }

    fn assemble(
        _: &M,
        _: f64,
        (q, qd): (&SVector<f64, N>, &SVector<f64, N>),
        _: &Prescribed<P>,
        _: &[usize],
    ) -> Result<(SVector<f64, N>, SVector<f64, N>), String> {
        Ok((*q, *qd))
    }

    fn step<Pr: Prescription<P>>(
        model: &M,
        prescription: &Pr,
        (t, h): (f64, f64),
        (q, qd): (&SVector<f64, N>, &SVector<f64, N>),
        (rtol, atol): (f64, f64),
    ) -> Result<Stepped<N>, String> {
        let sol = flexdyn_runtime::ode::simulate(
            model,
            prescription,
            q,
            qd,
            &[t, t + h],
            Method::Rkf45,
            Tolerances::new(rtol, atol),
        )
        .map_err(|e| e.to_string())?;
        Ok(Stepped {
            q: sol.q[1],
            qd: sol.qd[1],
            drift: 0.0,
        })
    }
}

/// A closed chain with `C` holonomic constraints.
#[derive(Clone, Copy, Debug)]
pub struct Closed<const C: usize>;

/// The absolute tolerance on φ of the projections and of the assembly, `1e-14 (1 + |q|∞)`:
/// near what rounding allows at the state's scale, far below the integrator's tolerance
/// (Newton's iteration converges quadratically, so the projection after a step costs one
/// or two iterations whatever the bound).
fn projection_tolerance<const N: usize>(q: &SVector<f64, N>) -> f64 {
    1e-14 * (1.0 + q.amax())
}

impl<M, const N: usize, const P: usize, const C: usize> Chain<M, N, P> for Closed<C>
where
    M: GeneratedModel<N, P> + Constraints<N, P, C> + Clone,
{
    const CLOSED: bool = true;

    fn motion(
        model: &M,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        p: &Prescribed<P>,
    ) -> Result<Motion<N>, String> {
        let s = constrained::accelerations(model, t, q, qd, p).map_err(|e| e.to_string())?;
        Ok(Motion {
            qdd: s.qdd,
            lambda: s.lambda.iter().copied().collect(),
        })
    }

    fn residuals(model: &M, t: f64, q: &SVector<f64, N>, p: &Prescribed<P>) -> Vec<f64> {
        model.constraint_residual(t, q, p).iter().copied().collect()
    }

    fn assemble(
        model: &M,
        t: f64,
        (q, qd): (&SVector<f64, N>, &SVector<f64, N>),
        p: &Prescribed<P>,
        free: &[usize],
    ) -> Result<(SVector<f64, N>, SVector<f64, N>), String> {
        let tol = projection_tolerance(q);
        constrained::assemble(model, t, q, qd, p, free, tol).map_err(|e| e.to_string())
    }

    fn step<Pr: Prescription<P>>(
        model: &M,
        prescription: &Pr,
        (t, h): (f64, f64),
        (q, qd): (&SVector<f64, N>, &SVector<f64, N>),
        (rtol, atol): (f64, f64),
    ) -> Result<Stepped<N>, String> {
        let run = constrained::simulate(
            model,
            prescription,
            Control::held(),
            (t, q, qd),
            &[t + h],
            &Rkf45Options::with_tolerances(rtol, atol),
            projection_tolerance(q),
        )
        .map_err(|e| e.to_string())?;
        Ok(Stepped {
            q: run.q[0],
            qd: run.qd[0],
            drift: run.max_drift,
        })
    }
}
