//! First-order views of generated models, and [`simulate`].

use std::cell::RefCell;
use std::fmt;

use nalgebra::allocator::Allocator;
use nalgebra::{DVector, DefaultAllocator, Dim, OMatrix, OVector, SMatrix, SVector};
use ode_solvers::dop_shared::{IntegrationError, OutputType};
use ode_solvers::{Dop853, Dopri5, System};

#[cfg(feature = "diffsol")]
use super::{DiffsolMethod, DiffsolOptions, diffsol_simulate};
use super::{
    GeneralizedAlphaOptions, OdeError, Output, Rkf45Options, Stats, Tolerances, generalized_alpha,
    initial_time, rkf45,
};
use crate::dynamics::{Dynamics, DynamicsError, Prescribed, Prescription};

/// The integration method of [`simulate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Method {
    /// flexdyn's own Runge–Kutta–Fehlberg 4(5), the paper's method.
    Rkf45,
    /// `ode_solvers`' Dormand–Prince 5(4), a cross-check.
    Dopri5,
    /// `ode_solvers`' Dormand–Prince 8(5,3), the high-accuracy cross-check.
    Dop853,
    /// flexdyn's generalized-α on the second-order form ([`generalized_alpha`](super::generalized_alpha)).
    GeneralizedAlpha,
    /// diffsol's variable-order BDF on the first-order form.
    Bdf,
    /// diffsol's ESDIRK3(4) on the first-order form.
    Esdirk34,
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::Rkf45 => "RKF45",
            Method::Dopri5 => "Dopri5",
            Method::Dop853 => "Dop853",
            Method::GeneralizedAlpha => "generalized-α",
            Method::Bdf => "BDF",
            Method::Esdirk34 => "ESDIRK34",
        })
    }
}

/// A [`Dynamics`] model driven by a [`Prescription`], seen as the first-order system
/// `y = [q; q̇]`, `y' = [q̇; q̈(t, q, q̇)]` of `2 N` components.
///
/// It implements [`ode_solvers::System`] for any nalgebra matrix of `2 N` components taken in
/// storage order (a `DVector`, an `SVector<f64, S>` with `S = 2 N`, or the `SMatrix<f64, N, 2>`
/// `[q q̇]` that [`simulate`] integrates with RKF45), by value and by reference, so it runs
/// under [`rkf45`] and under `ode_solvers`' `Dopri5`/`Dop853`. The evaluation itself copies
/// into fixed-size vectors and allocates nothing.
///
/// The prescription is a function of time only, and a step evaluates it twice at the time it
/// lands on (its `c = 1` stage and the derivative at the new point; for RKF45 the `c = 1/2`
/// stage comes between them), so the two latest values are kept and reused when the same
/// time comes again.
///
/// `System::system` cannot fail, so the first model error (singular mass, non-finite
/// acceleration or prescribed value, wrong state length) is recorded with its time, the
/// derivative is frozen at zero from then on, and `solout` returns `true` to stop the
/// integration; [`FirstOrder::error`] then reports it. A non-finite *state* (a trial stage
/// of a too-long step) is not recorded: the derivative is NaN and the solver rejects the step.
pub struct FirstOrder<'a, S, Pr, const N: usize, const P: usize> {
    sys: &'a S,
    prescription: &'a Pr,
    error: RefCell<Option<OdeError>>,
    /// The two latest prescribed motions with their times (NaN before the first), borrowed
    /// in place by the evaluation (no copy of the struct on a hit).
    last: RefCell<PrescribedCache<P>>,
}

/// Two entries; a miss overwrites the older one.
struct PrescribedCache<const P: usize> {
    entries: [(f64, Prescribed<P>); 2],
    newest: usize,
}

impl<'a, S, Pr, const N: usize, const P: usize> FirstOrder<'a, S, Pr, N, P>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    /// The first-order view of `sys` driven by `prescription`.
    pub fn new(sys: &'a S, prescription: &'a Pr) -> Self {
        Self {
            sys,
            prescription,
            error: RefCell::new(None),
            last: RefCell::new(PrescribedCache {
                entries: [(f64::NAN, Prescribed::zero()); 2],
                newest: 0,
            }),
        }
    }

    /// The state `[q; q̇]` as a `DVector` of length `2 N`.
    pub fn state(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> DVector<f64> {
        DVector::from_iterator(2 * N, q.iter().chain(qd.iter()).copied())
    }

    /// Splits a state `[q; q̇]` into `q` and `q̇`.
    ///
    /// # Errors
    /// [`OdeError::StateLength`] when `y` does not have `2 N` components.
    pub fn split<D: Dim>(
        &self,
        y: &OVector<f64, D>,
    ) -> Result<(SVector<f64, N>, SVector<f64, N>), OdeError>
    where
        DefaultAllocator: Allocator<D>,
    {
        if y.len() != 2 * N {
            return Err(OdeError::StateLength {
                len: y.len(),
                expected: 2 * N,
            });
        }
        Ok(split_slice::<N>(y.as_slice()))
    }

    /// The first error the model raised during an integration, if any.
    pub fn error(&self) -> Option<OdeError> {
        self.error.borrow().clone()
    }

    /// Forgets a recorded error, so the adapter can be used for another integration.
    pub fn clear_error(&self) {
        *self.error.borrow_mut() = None;
    }

    pub(crate) fn record(&self, e: OdeError) {
        let mut slot = self.error.borrow_mut();
        if slot.is_none() {
            *slot = Some(e);
        }
    }

    fn eval<R: Dim, C: Dim>(&self, t: f64, y: &OMatrix<f64, R, C>, dy: &mut OMatrix<f64, R, C>)
    where
        DefaultAllocator: Allocator<R, C>,
    {
        self.eval_slices(t, y.as_slice(), dy.as_mut_slice());
    }

    pub(crate) fn has_error(&self) -> bool {
        self.error.borrow().is_some()
    }

    /// Calls `f` with the prescribed motion at `t`, from the two-entry cache when `t` was one
    /// of the latest times (checked once, when computed). Only what the model reads
    /// ([`Dynamics::PRESCRIBED_USE`]) is asked for, and checked: the rest may be NaN. `None`
    /// (with the error recorded) when a used value is not finite.
    pub(crate) fn with_prescribed<R>(
        &self,
        t: f64,
        f: impl FnOnce(&Prescribed<P>) -> R,
    ) -> Option<R> {
        let mut cache = self.last.borrow_mut();
        let slot = match cache.entries.iter().position(|e| e.0 == t) {
            Some(k) => k,
            None => {
                let k = 1 - cache.newest;
                cache.newest = k;
                cache.entries[k].0 = t;
                cache.entries[k].1 = self.prescription.at_used(t, &S::PRESCRIBED_USE);
                let (used, p) = (&S::PRESCRIBED_USE, &cache.entries[k].1);
                let bad = |i: usize| {
                    (used.value[i] && !p.value[i].is_finite())
                        || (used.rate[i] && !p.rate[i].is_finite())
                        || (used.accel[i] && !p.accel[i].is_finite())
                };
                // The common case without a branch per slot: `x · 0` is 0 for every finite
                // `x` and NaN otherwise, so the sum is 0 exactly when every used value is
                // finite; the culprit is looked for only when it is not.
                let zero = (0..P).fold(0.0, |acc, i| {
                    let pick = |on: bool, x: f64| if on { x * 0.0 } else { 0.0 };
                    acc + pick(used.value[i], p.value[i])
                        + pick(used.rate[i], p.rate[i])
                        + pick(used.accel[i], p.accel[i])
                });
                let bad_p = if zero == 0.0 {
                    None
                } else {
                    (0..P).find(|&i| bad(i))
                };
                if let Some(i) = bad_p {
                    cache.entries[k].0 = f64::NAN;
                    drop(cache);
                    self.record(OdeError::Dynamics {
                        t,
                        source: DynamicsError::NonFinite {
                            t,
                            what: format!("prescribed {} (or its derivatives)", S::PRESCRIBED[i]),
                        },
                    });
                    return None;
                }
                k
            }
        };
        Some(f(&cache.entries[slot].1))
    }

    /// The model being viewed.
    pub(crate) fn system(&self) -> &'a S {
        self.sys
    }

    pub(crate) fn eval_slices(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        if self.has_error() {
            dy.fill(0.0);
            return;
        }
        if y.len() != 2 * N || dy.len() != 2 * N {
            self.record(OdeError::StateLength {
                len: y.len(),
                expected: 2 * N,
            });
            dy.fill(0.0);
            return;
        }
        if !t.is_finite() {
            dy.fill(f64::NAN);
            return;
        }
        let (q, qd) = split_slice::<N>(y);
        let Some(result) = self.with_prescribed(t, |p| self.sys.accelerations(t, &q, &qd, p))
        else {
            dy.fill(0.0);
            return;
        };
        match result {
            // The hot path: one scan of the accelerations, none of the state.
            Ok(a) if all_finite(a.as_slice()) => {
                dy[..N].copy_from_slice(qd.as_slice());
                dy[N..].copy_from_slice(a.as_slice());
            }
            // A non-finite state (a trial stage of a too-long step) is not the model's
            // fault: NaN, so the solver rejects the step. Looked at only when the
            // accelerations are not finite (a finite result from a non-finite `q̇` still
            // carries it into `dy`).
            _ if !all_finite(y) => dy.fill(f64::NAN),
            Ok(a) => {
                let i = a.iter().position(|v| !v.is_finite()).unwrap_or(0);
                self.record(OdeError::Dynamics {
                    t,
                    source: DynamicsError::NonFinite {
                        t,
                        what: format!("the acceleration of {}", S::COORDINATES[i]),
                    },
                });
                dy.fill(0.0);
            }
            Err(source) => {
                self.record(OdeError::Dynamics { t, source });
                dy.fill(0.0);
            }
        }
    }
}

/// The system made autonomous, `[y; τ]' = [f(τ, y); 1]`, for ode_solvers' Dop853: in
/// ode_solvers 0.6.2 its node `c12` is 0 instead of 1, so the 12th stage is evaluated at the
/// wrong time and non-autonomous problems go wrong (y' = cos t fails with a spurious stiffness
/// error). With time carried in the state the stage times come from the coupling
/// coefficients, which are right.
struct Autonomous<'b, 'a, S, Pr, const N: usize, const P: usize>(&'b FirstOrder<'a, S, Pr, N, P>);

impl<S, Pr, const N: usize, const P: usize> System<f64, DVector<f64>>
    for Autonomous<'_, '_, S, Pr, N, P>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    fn system(&self, _x: f64, y: &DVector<f64>, dy: &mut DVector<f64>) {
        let n = y.len().saturating_sub(1);
        let tau = y.as_slice().get(n).copied().unwrap_or(f64::NAN);
        self.0
            .eval_slices(tau, &y.as_slice()[..n], &mut dy.as_mut_slice()[..n]);
        if let Some(last) = dy.as_mut_slice().get_mut(n) {
            *last = 1.0;
        }
    }

    fn solout(&mut self, _x: f64, _y: &DVector<f64>, _dy: &DVector<f64>) -> bool {
        self.0.has_error()
    }
}

impl<S, Pr, R, C, const N: usize, const P: usize> System<f64, OMatrix<f64, R, C>>
    for FirstOrder<'_, S, Pr, N, P>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
    R: Dim,
    C: Dim,
    DefaultAllocator: Allocator<R, C>,
{
    fn system(&self, t: f64, y: &OMatrix<f64, R, C>, dy: &mut OMatrix<f64, R, C>) {
        self.eval(t, y, dy);
    }

    fn solout(&mut self, _t: f64, _y: &OMatrix<f64, R, C>, _dy: &OMatrix<f64, R, C>) -> bool {
        self.has_error()
    }
}

impl<S, Pr, R, C, const N: usize, const P: usize> System<f64, OMatrix<f64, R, C>>
    for &FirstOrder<'_, S, Pr, N, P>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
    R: Dim,
    C: Dim,
    DefaultAllocator: Allocator<R, C>,
{
    fn system(&self, t: f64, y: &OMatrix<f64, R, C>, dy: &mut OMatrix<f64, R, C>) {
        self.eval(t, y, dy);
    }

    fn solout(&mut self, _t: f64, _y: &OMatrix<f64, R, C>, _dy: &OMatrix<f64, R, C>) -> bool {
        self.has_error()
    }
}

/// Whether every value is finite, without branching per value (the common case is a clean
/// scan of the whole slice; the caller looks for the culprit only when this says no).
#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// `[q; q̇]` from a slice of length `2 N` (kept outside the generic `D` bounds, which would
/// otherwise hide nalgebra's allocator for `Const<N>`).
fn split_slice<const N: usize>(y: &[f64]) -> (SVector<f64, N>, SVector<f64, N>) {
    let q = SVector::<f64, N>::from_column_slice(&y[..N]);
    let qd = SVector::<f64, N>::from_column_slice(&y[N..2 * N]);
    (q, qd)
}

/// Coordinates and velocities of a model at the requested times.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution<const N: usize> {
    /// The requested times, in seconds (the first is the initial time).
    pub times: Vec<f64>,
    /// `q` at each time.
    pub q: Vec<SVector<f64, N>>,
    /// `q̇` at each time.
    pub qd: Vec<SVector<f64, N>>,
    /// Cost of the integration.
    pub stats: Stats,
    /// The method used.
    pub method: Method,
}

/// Integrates a model from `q(times[0]) = q0`, `q̇(times[0]) = qd0` and returns `q`, `q̇` at
/// every time of `times` (non-decreasing; the first is the initial time).
///
/// Default step settings ([`Rkf45Options::default`]) with the given tolerances, except that
/// RKF45 takes the steps its error control chooses and interpolates the outputs between them
/// ([`Output::SecondOrderHermite`]) instead of shortening a step onto every output time; see
/// [`simulate_with`] for the rest.
///
/// # Errors
/// See [`simulate_with`].
pub fn simulate<S, Pr, const N: usize, const P: usize>(
    sys: &S,
    prescription: &Pr,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    times: &[f64],
    method: Method,
    tolerances: Tolerances,
) -> Result<Solution<N>, OdeError>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    let options = Rkf45Options {
        tolerances,
        output: Output::SecondOrderHermite,
        ..Rkf45Options::default()
    };
    simulate_with(sys, prescription, q0, qd0, times, method, &options)
}

/// [`simulate`] with every step setting.
///
/// The implicit methods take the tolerances, `h_init`, `max_steps` (and for generalized-α
/// `h_min`, `h_max`) from `options`, with their own defaults otherwise (ρ∞ = 0.8); call
/// [`generalized_alpha`] or [`diffsol_simulate`] for their other settings.
///
/// For `Dopri5` and `Dop853` (run with `Sparse` output: in ode_solvers 0.6.2 Dop853's `Dense`
/// output returns wrong values) the tolerances must be scalars; `h_max` and `max_steps` are passed
/// on (the step budget applies per output interval, as the integration is restarted at each
/// output time so that their outputs, too, are steps onto the requested times rather than
/// interpolations); the other settings are theirs.
///
/// # Errors
/// [`OdeError::InvalidTimes`] for an empty, unsorted or non-finite `times`; the integrator's
/// errors; [`OdeError::Dynamics`] with the time when the model fails.
pub fn simulate_with<S, Pr, const N: usize, const P: usize>(
    sys: &S,
    prescription: &Pr,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    times: &[f64],
    method: Method,
    options: &Rkf45Options,
) -> Result<Solution<N>, OdeError>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    let t0 = initial_time(times, q0, qd0, &S::COORDINATES)?;
    let adapter = FirstOrder::<S, Pr, N, P>::new(sys, prescription);
    let (states, stats) = match method {
        Method::Rkf45 => {
            // A fixed-size state `[q q̇]` (N × 2, column-major: the same component order as the
            // vector `[q; q̇]`), so that the step loop works on the stack.
            let y0 = SMatrix::<f64, N, 2>::from_columns(&[*q0, *qd0]);
            let mut by_ref = &adapter;
            let out = rkf45(&mut by_ref, t0, &y0, times, options);
            if let Some(e) = adapter.error() {
                return Err(e);
            }
            let out = out?;
            if let Some(t) = out.stopped_at {
                return Err(OdeError::Stopped { t });
            }
            return Ok(Solution {
                times: times.to_vec(),
                q: out
                    .states
                    .iter()
                    .map(|y| y.column(0).into_owned())
                    .collect(),
                qd: out
                    .states
                    .iter()
                    .map(|y| y.column(1).into_owned())
                    .collect(),
                stats: out.stats,
                method,
            });
        }
        Method::Dopri5 | Method::Dop853 => {
            let y0 = adapter.state(q0, qd0);
            options.tolerances.validate(2 * N)?;
            let (Some(rtol), Some(atol)) = (
                options.tolerances.rtol.scalar(),
                options.tolerances.atol.scalar(),
            ) else {
                return Err(OdeError::ScalarToleranceRequired { method });
            };
            run_dormand_prince(&adapter, method, &y0, times, rtol, atol, options)?
        }
        Method::GeneralizedAlpha => {
            let opts = GeneralizedAlphaOptions {
                tolerances: options.tolerances.clone(),
                h_init: options.h_init,
                h_min: options.h_min,
                h_max: options.h_max,
                max_steps: options.max_steps,
                ..GeneralizedAlphaOptions::default()
            };
            return generalized_alpha(sys, prescription, q0, qd0, times, &opts);
        }
        #[cfg(not(feature = "diffsol"))]
        Method::Bdf | Method::Esdirk34 => return Err(OdeError::NotCompiled { method }),
        #[cfg(feature = "diffsol")]
        Method::Bdf | Method::Esdirk34 => {
            let which = if method == Method::Bdf {
                DiffsolMethod::Bdf
            } else {
                DiffsolMethod::Esdirk34
            };
            let opts = DiffsolOptions {
                tolerances: options.tolerances.clone(),
                max_steps: options.max_steps,
            };
            return diffsol_simulate(sys, prescription, q0, qd0, times, which, &opts);
        }
    };
    let mut q = Vec::with_capacity(states.len());
    let mut qd = Vec::with_capacity(states.len());
    for y in &states {
        let (a, b) = adapter.split(y)?;
        q.push(a);
        qd.push(b);
    }
    Ok(Solution {
        times: times.to_vec(),
        q,
        qd,
        stats,
        method,
    })
}

fn map_external(method: Method, e: IntegrationError, max_steps: usize) -> OdeError {
    match e {
        IntegrationError::MaxNumStepReached { x, .. } => OdeError::TooManySteps { t: x, max_steps },
        IntegrationError::StepSizeUnderflow { x } => OdeError::StepSizeUnderflow {
            t: x,
            h: 10.0 * f64::EPSILON * x.abs(),
            h_min: 10.0 * f64::EPSILON * x.abs(),
        },
        IntegrationError::StiffnessDetected { x } => OdeError::StiffnessDetected { method, t: x },
    }
}

#[allow(clippy::too_many_arguments)]
fn run_dormand_prince<S, Pr, const N: usize, const P: usize>(
    adapter: &FirstOrder<'_, S, Pr, N, P>,
    method: Method,
    y0: &DVector<f64>,
    times: &[f64],
    rtol: f64,
    atol: f64,
    options: &Rkf45Options,
) -> Result<(Vec<DVector<f64>>, Stats), OdeError>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    let n_max = u32::try_from(options.max_steps).unwrap_or(u32::MAX);
    let mut stats = Stats::default();
    let mut states = Vec::with_capacity(times.len());
    let mut y = y0.clone();
    states.push(y.clone());
    for w in times.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b > a {
            let h_max = options.h_max.min(b - a);
            let (result, last) = if method == Method::Dopri5 {
                let mut st = Dopri5::from_param(
                    adapter,
                    a,
                    b,
                    b - a,
                    y.clone(),
                    rtol,
                    atol,
                    0.9,
                    0.04,
                    0.2,
                    10.0,
                    h_max,
                    0.0,
                    n_max,
                    1000,
                    OutputType::Sparse,
                );
                let r = st.integrate();
                (r, st.y_out().last().cloned())
            } else {
                let y_aug = y.clone().insert_row(y.len(), a);
                let mut st = Dop853::from_param(
                    Autonomous(adapter),
                    a,
                    b,
                    b - a,
                    y_aug,
                    rtol,
                    atol,
                    0.9,
                    0.0,
                    0.333,
                    6.0,
                    h_max,
                    0.0,
                    n_max,
                    1000,
                    OutputType::Sparse,
                );
                let r = st.integrate();
                let n = y.len();
                (r, st.y_out().last().map(|v| v.rows(0, n).into_owned()))
            };
            if let Some(e) = adapter.error() {
                return Err(e);
            }
            let s = result.map_err(|e| map_external(method, e, options.max_steps))?;
            stats.add(s.into());
            y = last.ok_or(OdeError::Stopped { t: a })?;
        }
        states.push(y.clone());
    }
    Ok((states, stats))
}
