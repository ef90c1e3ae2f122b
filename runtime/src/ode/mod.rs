//! Explicit Runge–Kutta integration: RKF45, and first-order views of generated models.
//!
//! - [`rkf45`] integrates anything that implements [`ode_solvers::System`] with the
//!   Fehlberg 4(5) pair ([`Rkf45Options`] sets tolerances, step limits, step budget), stepping
//!   exactly onto every requested output time, or, for a `[q q̇]` state, taking its own steps
//!   and interpolating the outputs ([`Output`]).
//! - [`FirstOrder`] turns a [`Dynamics`](crate::Dynamics) model and a
//!   [`Prescription`](crate::Prescription) into the first-order system `y = [q; q̇]`, so the
//!   same model runs under [`rkf45`] and under `ode_solvers`' `Dopri5` and `Dop853`.
//! - [`simulate`] does both in one call and returns `q`, `q̇` at the requested times (RKF45 on
//!   a fixed-size `[q q̇]` state with interpolated outputs).
//!
//! Every failure is an [`OdeError`] that says where (the time) and why.
//!
//! ```
//! use flexdyn_runtime::nalgebra::Vector2;
//! use flexdyn_runtime::ode::{Rkf45Options, rkf45};
//!
//! // x'' = −x from x = 1, ẋ = 0: x(π) = −1.
//! struct Oscillator;
//! impl ode_solvers::System<f64, Vector2<f64>> for Oscillator {
//!     fn system(&self, _t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
//!         dy[0] = y[1];
//!         dy[1] = -y[0];
//!     }
//! }
//! let times = [0.0, std::f64::consts::PI];
//! let opts = Rkf45Options::with_tolerances(1e-10, 1e-12);
//! let out = rkf45(&mut Oscillator, 0.0, &Vector2::new(1.0, 0.0), &times, &opts)?;
//! assert!((out.states[1][0] + 1.0).abs() < 1e-9);
//! assert_eq!(out.stats.evaluations, 2 + 6 * out.stats.accepted + 5 * out.stats.rejected);
//! # Ok::<(), flexdyn_runtime::ode::OdeError>(())
//! ```

mod adapter;
#[cfg(feature = "diffsol")]
mod diffsol_adapter;
mod generalized_alpha;
mod rkf45;
mod tangent;

pub(crate) use adapter::all_finite;
pub use adapter::{FirstOrder, Method, Solution, simulate, simulate_with};
#[cfg(feature = "diffsol")]
pub use diffsol_adapter::{
    DIFFSOL_TOLERANCE_FACTOR, DiffsolMethod, DiffsolOptions, diffsol_simulate,
};
pub use generalized_alpha::{GeneralizedAlpha, GeneralizedAlphaOptions, generalized_alpha};
pub use rkf45::{FEHLBERG, OdeOutput, Output, Propagate, Rkf45Options, Tableau, rkf45};
pub use tangent::{
    FD_RELATIVE_STEP, PrescribedTangent, TangentMatrices, acceleration_jacobian,
    finite_difference_prescribed_tangent, finite_difference_tangent, first_order_jacobian,
    prescribed_acceleration_jacobian,
};

use nalgebra::SVector;

use crate::dynamics::DynamicsError;

/// A relative or absolute tolerance: one value for every component, or one per component.
///
/// Per-component tolerances let one state hold quantities of very different size (metres of
/// deflection next to metres per second of velocity).
#[derive(Clone, Debug, PartialEq)]
pub enum Tolerance {
    /// The same tolerance for every component.
    Scalar(f64),
    /// One tolerance per component of the state, in state order.
    PerComponent(Vec<f64>),
}

impl Tolerance {
    /// The tolerance of component `i` (callers have checked the length).
    #[inline]
    pub fn at(&self, i: usize) -> f64 {
        match self {
            Tolerance::Scalar(v) => *v,
            Tolerance::PerComponent(v) => v[i],
        }
    }

    /// The single value, if this tolerance is a scalar.
    pub fn scalar(&self) -> Option<f64> {
        match self {
            Tolerance::Scalar(v) => Some(*v),
            Tolerance::PerComponent(_) => None,
        }
    }

    /// Checks every value is finite and non-negative and that a vector has `dim` entries.
    pub(crate) fn validate(&self, name: &'static str, dim: usize) -> Result<(), OdeError> {
        let check = |v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(OdeError::InvalidOption {
                    name,
                    value: v,
                    expected: "a finite value >= 0",
                })
            }
        };
        match self {
            Tolerance::Scalar(v) => check(*v),
            Tolerance::PerComponent(vs) => {
                if vs.len() != dim {
                    return Err(OdeError::ToleranceLength {
                        name,
                        len: vs.len(),
                        dim,
                    });
                }
                vs.iter().try_for_each(|v| check(*v))
            }
        }
    }
}

impl From<f64> for Tolerance {
    fn from(v: f64) -> Self {
        Tolerance::Scalar(v)
    }
}

impl From<Vec<f64>> for Tolerance {
    fn from(v: Vec<f64>) -> Self {
        Tolerance::PerComponent(v)
    }
}

/// Relative and absolute tolerances of the local error: a step is accepted when the RMS over
/// components of `err_i / (atol_i + rtol_i · max(|y_i|, |y_new_i|))` is at most 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: Tolerance,
    /// Absolute tolerance, in the units of each component.
    pub atol: Tolerance,
}

impl Tolerances {
    /// Scalar tolerances, the common case.
    pub fn new(rtol: f64, atol: f64) -> Self {
        Self {
            rtol: Tolerance::Scalar(rtol),
            atol: Tolerance::Scalar(atol),
        }
    }

    /// Checks both tolerances against a state of `dim` components; at least one of `rtol_i`,
    /// `atol_i` must be positive for every component, or no error could ever pass.
    pub(crate) fn validate(&self, dim: usize) -> Result<(), OdeError> {
        self.rtol.validate("rtol", dim)?;
        self.atol.validate("atol", dim)?;
        for i in 0..dim {
            if self.rtol.at(i) == 0.0 && self.atol.at(i) == 0.0 {
                return Err(OdeError::InvalidOption {
                    name: "rtol + atol",
                    value: 0.0,
                    expected: "rtol or atol > 0 for every component",
                });
            }
        }
        Ok(())
    }
}

impl Default for Tolerances {
    /// `rtol = 1e-6`, `atol = 1e-12`: absolute errors matter only for components much smaller
    /// than the micrometre-scale deflections flexdyn's models produce.
    fn default() -> Self {
        Self::new(1e-6, 1e-12)
    }
}

/// What an integration cost: the numbers to compare methods and tolerances by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Steps whose error passed the test.
    pub accepted: usize,
    /// Steps whose error failed the test and were retried with a smaller step.
    pub rejected: usize,
    /// Evaluations of the right-hand side (including those for the initial step; for the
    /// implicit solvers also the `4 N` of each finite-difference tangent).
    pub evaluations: usize,
    /// Evaluations of the tangent matrices (Jacobians); 0 for the explicit methods.
    pub jacobian_evaluations: usize,
    /// Newton iterations, summed over every step attempt; 0 for the explicit methods.
    pub newton_iterations: usize,
    /// LU factorizations of the Newton matrix; 0 for the explicit methods.
    pub factorizations: usize,
}

impl Stats {
    /// Adds another run's counts (used when an integration is done in pieces).
    pub fn add(&mut self, other: Stats) {
        self.accepted += other.accepted;
        self.rejected += other.rejected;
        self.evaluations += other.evaluations;
        self.jacobian_evaluations += other.jacobian_evaluations;
        self.newton_iterations += other.newton_iterations;
        self.factorizations += other.factorizations;
    }
}

impl From<ode_solvers::dop_shared::Stats> for Stats {
    fn from(s: ode_solvers::dop_shared::Stats) -> Self {
        Stats {
            accepted: s.accepted_steps as usize,
            rejected: s.rejected_steps as usize,
            evaluations: s.num_eval as usize,
            ..Stats::default()
        }
    }
}

/// Why an integration failed, with the time at which it did.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The step size controller asked for a step too small to make progress.
    #[error(
        "step size underflow at t = {t} s: the step {h:e} s reached the floor {h_min:e} s; \
         the solution may blow up there, or the tolerances are too tight for f64"
    )]
    StepSizeUnderflow {
        /// Time reached, in seconds.
        t: f64,
        /// The step the controller asked for (for `Dopri5`/`Dop853`, which do not report it,
        /// the floor itself).
        h: f64,
        /// The smallest step allowed there (`h_min`, or the f64 resolution of `t`).
        h_min: f64,
    },
    /// The step budget ran out.
    #[error(
        "too many steps at t = {t} s: the limit of {max_steps} steps (accepted and rejected) \
         was reached; raise max_steps or loosen the tolerances"
    )]
    TooManySteps {
        /// Time reached, in seconds.
        t: f64,
        /// The budget.
        max_steps: usize,
    },
    /// The right-hand side returned NaN or an infinity that smaller steps did not avoid.
    #[error(
        "the derivative is not finite at t = {t} s (state component {component}); check the \
         model and its parameters near that time"
    )]
    NonFiniteDerivative {
        /// Time of the evaluation, in seconds.
        t: f64,
        /// Index of the first non-finite component.
        component: usize,
    },
    /// `ode_solvers` reported stiffness (its Dopri5/Dop853 test), so an explicit method is a
    /// poor choice there.
    #[error("{method} detected stiffness at t = {t} s; an explicit method is a poor choice here")]
    StiffnessDetected {
        /// The method that gave up.
        method: Method,
        /// Time reached, in seconds.
        t: f64,
    },
    /// An option is out of its valid range.
    #[error("invalid {name} = {value}: expected {expected}")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The valid range, in words.
        expected: &'static str,
    },
    /// A per-component tolerance has the wrong length.
    #[error("{name} has {len} components but the state has {dim}")]
    ToleranceLength {
        /// `rtol` or `atol`.
        name: &'static str,
        /// Its length.
        len: usize,
        /// The state's length.
        dim: usize,
    },
    /// `Dopri5` and `Dop853` accept only scalar tolerances.
    #[error("{method} accepts only scalar tolerances; use Method::Rkf45 for per-component ones")]
    ScalarToleranceRequired {
        /// The method asked for.
        method: Method,
    },
    /// The output times are not usable.
    #[error("invalid output times: {reason}")]
    InvalidTimes {
        /// What is wrong with them.
        reason: String,
    },
    /// The initial state does not fit the model.
    #[error("the initial state has {len} components but the system needs {expected}")]
    StateLength {
        /// Components given.
        len: usize,
        /// Components needed (`2 N` for a first-order view of `N` coordinates).
        expected: usize,
    },
    /// The model itself failed (singular mass, non-finite values) during the integration.
    #[error("the model failed at t = {t} s: {source}")]
    Dynamics {
        /// Time of the failing evaluation, in seconds.
        t: f64,
        /// The model's error.
        #[source]
        source: DynamicsError,
    },
    /// An external solver (diffsol) failed for a reason of its own.
    #[error("{method} failed at t = {t} s: {message}")]
    External {
        /// The method that failed.
        method: Method,
        /// Time reached, in seconds.
        t: f64,
        /// diffsol's message.
        message: String,
    },
    /// The method is one of diffsol's, and this build of the runtime was compiled without
    /// its feature `diffsol` (the embedded libraries and FMUs leave it out).
    #[error(
        "{method} is not available in this build: flexdyn-runtime was compiled without its \
         feature `diffsol`; use RKF45, Dopri5, Dop853 or generalized-α, or enable the feature"
    )]
    NotCompiled {
        /// The method asked for.
        method: Method,
    },
    /// The system's `solout` asked to stop before the last output time.
    #[error("the system stopped the integration at t = {t} s, before the last output time")]
    Stopped {
        /// Time of the stop, in seconds.
        t: f64,
    },
}

/// The prologue every solver shares: the initial time (the first output time) after checking
/// the output times ([`validate_times`]) and that the initial state is finite, naming the
/// coordinate that is not (rather than letting an integrator report a bare component later).
pub(crate) fn initial_time<const N: usize>(
    times: &[f64],
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    coordinates: &[&'static str; N],
) -> Result<f64, OdeError> {
    let Some(&t0) = times.first() else {
        return Err(OdeError::InvalidTimes {
            reason: "no output times: the first one is the initial time".into(),
        });
    };
    validate_times(t0, times)?;
    for (what, v) in [("q", q0), ("rate q'", qd0)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(OdeError::Dynamics {
                t: t0,
                source: DynamicsError::NonFinite {
                    t: t0,
                    what: format!("the initial {what}[{}] = {}", coordinates[i], v[i]),
                },
            });
        }
    }
    Ok(t0)
}

/// Checks output times: finite, non-decreasing, none before `t0`.
pub(crate) fn validate_times(t0: f64, times: &[f64]) -> Result<(), OdeError> {
    if !t0.is_finite() {
        return Err(OdeError::InvalidTimes {
            reason: format!("the initial time {t0} is not finite"),
        });
    }
    let mut prev = t0;
    for (i, &t) in times.iter().enumerate() {
        if !t.is_finite() {
            return Err(OdeError::InvalidTimes {
                reason: format!("times[{i}] = {t} is not finite"),
            });
        }
        if t < prev {
            return Err(OdeError::InvalidTimes {
                reason: format!(
                    "times[{i}] = {t} is before {prev}; output times must be non-decreasing and \
                     not before the initial time (integration runs forward only)"
                ),
            });
        }
        prev = t;
    }
    Ok(())
}
