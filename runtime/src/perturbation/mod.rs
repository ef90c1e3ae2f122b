//! The perturbation-series solver for `M q̈ + K0 q = f(t) − K(t) q` (the paper's section 4).
//!
//! **The series.** Writing the model's parametric stiffness as `K(t) = ε K̃(t)`, the solution
//! is sought as `q = q0 + ε q1 + ε² q2 + …`: order 0 solves `M q̈0 + K0 q0 = f(t)` with the
//! initial conditions, order `k ≥ 1` solves `M q̈k + K0 qk = −K̃(t) q_{k−1}` from rest. The
//! solver works with the scaled terms `p_k = εᵏ q_k` (`M p̈_k + K0 p_k = −K(t) p_{k−1}`), so it
//! never divides by ε; ε is a reported measure of the perturbation:
//!
//! ```text
//! ε = max over t of ‖Ω⁻¹ Φᵀ K(t) Φ Ω⁻¹‖₂
//! ```
//!
//! with `Φ` the mass-normalised modes of `(K0, M)` and `Ω` the diagonal of their circular
//! frequencies: the size of `K(t)` relative to each mode's own stiffness (for the Mathieu
//! equation `q̈ + ω²(1 + ε cos Ωt) q = f` it is exactly ε). The maximum is taken over the
//! nodes where `K(t)` is sampled. The Chebyshev scheme computes it exactly where a block's
//! `K(t)` is one time-varying factor times a constant matrix (the 3-RPR chains, the Mathieu
//! equation); where it is a combination `Σ_a c_a(t) K_a` of several, it reports the upper
//! bound `Σ_a |c_a(t)| ‖Ω⁻¹ Φᵀ K_a Φ Ω⁻¹‖₂`.
//!
//! **Each order, exactly.** In the modal basis every order is a set of undamped oscillators
//! `η̈_i + ω_i² η_i = g_i(t)`. Two schemes ([`Scheme`]) integrate them:
//!
//! - [`Scheme::Chebyshev`] (the default, [`chebyshev`]): the time span is cut into a few
//!   panels that resolve the *forcing* (`f(t)` and `K(t)`, sampled at Chebyshev points and
//!   interpolated by polynomials), and every order is kept as slowly varying polynomial
//!   amplitudes times `exp(iω_j t)`. The product `K(t) q_{k−1}` of a polynomial and such a
//!   sum is again such a sum, and each oscillator driven by `P(t) exp(iω_j t)` is solved in
//!   closed form (a polynomial particular solution, secular at resonance, plus the
//!   homogeneous cosines) — the paper's (4.6)–(4.8), piecewise, to any order, with the
//!   coupling between modes. No step resolves `ω_max`, so the cost does not grow with it.
//!   Independent blocks of `(M, K0, K(t))` (one per chain of the 3-RPR models) are found from
//!   the zero pattern and solved separately.
//! - [`Scheme::Grid`] ([`grid`]): the forcing on a fine uniform grid (1 000 steps per
//!   shortest period), piecewise linear, each oscillator propagated exactly per step; second
//!   order in the step (fourth with Richardson). Kept as an independent check.
//!
//! **Stopping and error estimates.** Orders are added until the last one's size is at most
//! `tol` times the size of the sum; the last term's size is the reported truncation estimate
//! and every order's size is reported ([`PerturbationSolution::terms`]). The Chebyshev scheme
//! also bounds the next order before computing it, by Duhamel's integral
//! ([`PerturbationSolution::next_order_bound`]), and stops as soon as that bound is below
//! `tol` times the solution — then the bound is the truncation estimate, and a weakly
//! perturbed model needs no order it cannot feel (order 0 alone when `30 ε` is below `tol`
//! for the 3-RPR stage, whose span is 30 periods of its first mode). The Chebyshev scheme
//! also bounds the error of its interpolation ([`PerturbationSolution::interpolation`]) and
//! doubles the panels until that bound is below `tol` as well. If `max_order` is reached
//! first, or a term grows beyond a thousand times the solution (the sum would then be ruined
//! by cancellation), the series is reported as not converged — RKF45 is the tool for such a
//! model.
//!
//! ```
//! use flexdyn_runtime::nalgebra::{DMatrix, DVector};
//! use flexdyn_runtime::perturbation::{PerturbationOptions, solve_matrices};
//!
//! // Mathieu: q̈ + (1 + 0.05 cos 1.3t) q = 0 from q = 1.
//! let one = |v: f64| DMatrix::from_element(1, 1, v);
//! let times: Vec<f64> = (0..=10).map(|i| i as f64).collect();
//! let sol = solve_matrices(
//!     &one(1.0),
//!     &one(1.0),
//!     &|t| one(0.05 * (1.3 * t).cos()),
//!     &|_| DVector::zeros(1),
//!     &DVector::from_element(1, 1.0),
//!     &DVector::zeros(1),
//!     &times,
//!     &PerturbationOptions::default(),
//! )?;
//! assert!((sol.epsilon - 0.05).abs() < 1e-12);
//! assert!(sol.truncation <= 1e-8 * sol.scale);
//! assert!(sol.interpolation <= 1e-8 * sol.scale);
//! println!("{} orders, q(10) = {}", sol.order, sol.q[10][0]);
//! # Ok::<(), flexdyn_runtime::perturbation::PerturbationError>(())
//! ```

pub mod chebyshev;
pub mod grid;

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use crate::dynamics::{Dynamics, LinearParametric, NotLinearParametric, Prescription};

/// How each order's oscillators are integrated (see the module documentation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scheme {
    /// Polynomial amplitudes times `exp(iω t)` on panels that resolve the forcing.
    #[default]
    Chebyshev,
    /// Piecewise-linear forcing on a grid of `steps_per_period` steps per shortest period.
    Grid,
}

/// Settings of the perturbation solver.
#[derive(Clone, Debug, PartialEq)]
pub struct PerturbationOptions {
    /// Stop when the last term is at most `tol` times the solution (max norms); the Chebyshev
    /// scheme also refines its panels until the interpolation bound is below `tol` times it.
    pub tol: f64,
    /// The highest order tried.
    pub max_order: usize,
    /// Sum exactly the orders `0 ..= k` and skip the tolerance test (the paper's Figure 6
    /// uses order 1); `None` adds orders until the tolerance is met.
    pub fixed_order: Option<usize>,
    /// The scheme.
    pub scheme: Scheme,
    /// Chebyshev scheme: polynomial degree of the amplitudes on each panel (8 ..= 48).
    pub degree: usize,
    /// Chebyshev scheme: the most panels tried (they are doubled from one).
    pub max_panels: usize,
    /// Chebyshev scheme: leave out of each order's forcing the smallest (mode, slot) pairs
    /// whose effect on `q` is bounded, together, by a fifth of `tol` times the solution (the
    /// bound is added to the interpolation bound). `false` keeps every pair.
    pub prune: bool,
    /// Grid scheme: sub-steps per period of the highest modal frequency.
    pub steps_per_period: usize,
    /// Grid scheme: an upper bound on the step, in seconds, if the forcing varies faster
    /// than the modes.
    pub max_step: Option<f64>,
    /// Grid scheme: refuse grids of more nodes than this (memory: a few vectors of `N` per
    /// node).
    pub max_grid_points: usize,
    /// Grid scheme: keep `K(t_j)` from order 1 for the higher orders instead of
    /// re-evaluating `K(t)` (memory `nodes · N²` f64; skipped beyond 32 MB).
    pub cache_parametric: bool,
    /// Grid scheme: Richardson extrapolation in the step — solve on the grid and on one of
    /// half the step, and combine `(4 q_fine − q_coarse)/3`, which cancels the `h²` error
    /// term (fourth order; three times the work). The orders are chosen on the fine grid.
    pub richardson: bool,
}

impl Default for PerturbationOptions {
    /// `tol = 1e-8`, up to order 30, the Chebyshev scheme at degree 16 with up to 4096
    /// panels; for the grid scheme 1000 steps per shortest period (a relative error of about
    /// 1e-6 from the interpolation of oscillating forcing), at most 10⁷ grid nodes.
    fn default() -> Self {
        Self {
            tol: 1e-8,
            max_order: 30,
            fixed_order: None,
            scheme: Scheme::Chebyshev,
            degree: 16,
            max_panels: 4096,
            prune: true,
            steps_per_period: 1000,
            max_step: None,
            max_grid_points: 10_000_000,
            cache_parametric: true,
            richardson: false,
        }
    }
}

/// The perturbation solution at the requested times, and what it took.
#[derive(Clone, Debug, PartialEq)]
pub struct PerturbationSolution<V> {
    /// The requested times, in seconds (the first is the initial time).
    pub times: Vec<f64>,
    /// `q` at each time: the sum of the orders used.
    pub q: Vec<V>,
    /// `q̇` at each time.
    pub qd: Vec<V>,
    /// The size of the perturbation (see the module documentation).
    pub epsilon: f64,
    /// The highest order included in the sum.
    pub order: usize,
    /// The truncation estimate: for the Chebyshev scheme, when the series stopped because the
    /// next order is bounded below the tolerance, that bound (`next_order_bound`); otherwise
    /// the size of the last term included (its max norm over the nodes and output times for
    /// the Chebyshev scheme, over the grid for the grid one).
    pub truncation: f64,
    /// Chebyshev scheme: a bound on the size of the first order left out, from Duhamel's
    /// integral (`|η_l| ≤ min(T/ω_l, T²/2) max|g_l|`, the maxima over the nodes); `None` for
    /// the grid scheme.
    pub next_order_bound: Option<f64>,
    /// Size of each term `εᵏ q_k`, `k = 0 ..= order`, measured as `truncation` is: the
    /// estimate per order.
    pub terms: Vec<f64>,
    /// Chebyshev scheme: a bound on the error of `q` (max norm) from interpolating the
    /// forcing, `K(t)` and the products by polynomials, summed over the orders; 0 for the
    /// grid scheme (see `grid_error`).
    pub interpolation: f64,
    /// Chebyshev scheme: the part of `interpolation` that bounds what pruning left out
    /// ([`PerturbationOptions::prune`]); 0 for the grid scheme.
    pub pruned: f64,
    /// Chebyshev scheme: the interpolation bound of each order.
    pub interpolation_terms: Vec<f64>,
    /// Max norm of the solution (over the grid, or over the Chebyshev nodes and the output
    /// times).
    pub scale: f64,
    /// Circular frequencies of `(K0, M)`, ascending, rad/s.
    pub frequencies: Vec<f64>,
    /// The largest grid step used (the panel length for the Chebyshev scheme), in seconds.
    pub grid_step: f64,
    /// Number of grid nodes (of Chebyshev nodes, `panels × (degree + 1)`, for that scheme).
    pub grid_points: usize,
    /// With Richardson extrapolation: a third of the largest difference between the fine- and
    /// coarse-grid `q`, the estimated grid error of the fine solution (an upper estimate for
    /// the extrapolated one). `None` without.
    pub grid_error: Option<f64>,
}

/// Why the perturbation solver refused a problem or failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PerturbationError {
    /// The model is not of the form the solver needs.
    #[error(transparent)]
    NotLinearParametric(#[from] NotLinearParametric),
    /// A matrix or vector has the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// Its size.
        got: String,
        /// The size needed.
        expected: String,
    },
    /// `M` or `K0` is not symmetric.
    #[error(
        "the {which} matrix is not symmetric (largest |A − Aᵀ| is {asymmetry:e} of its largest \
         entry); the perturbation solver needs symmetric M and K0"
    )]
    NotSymmetric {
        /// `mass` or `stiffness`.
        which: &'static str,
        /// Relative asymmetry.
        asymmetry: f64,
    },
    /// `M` has no Cholesky factor.
    #[error(
        "the mass matrix is not positive definite (no Cholesky factor); check the kinetic \
         energy and the parameters (densities, lengths)"
    )]
    MassNotPositiveDefinite,
    /// `K0` has a mode without stiffness (or with negative stiffness).
    #[error(
        "mode {mode} of (K0, M) has eigenvalue ω² = {eigenvalue:e} (not positive; largest \
         {largest:e}): a rigid-body or unstable mode has no oscillator solution, so the \
         perturbation series does not apply; use RKF45"
    )]
    NonPositiveStiffness {
        /// The mode, counted from 1 in ascending order.
        mode: usize,
        /// Its eigenvalue ω².
        eigenvalue: f64,
        /// The largest eigenvalue, for scale.
        largest: f64,
    },
    /// The forcing is NaN or infinite somewhere.
    #[error("the forcing f(t) is not finite at t = {t} s (coordinate {coordinate})")]
    NonFiniteForcing {
        /// Time of the evaluation, in seconds.
        t: f64,
        /// Index of the first non-finite coordinate.
        coordinate: usize,
    },
    /// The parametric stiffness is NaN or infinite somewhere.
    #[error("the parametric stiffness K(t) is not finite at t = {t} s")]
    NonFiniteStiffness {
        /// Time of the evaluation, in seconds.
        t: f64,
    },
    /// An input value that must be finite is not.
    #[error("{what} is not finite")]
    NonFiniteInput {
        /// Which input.
        what: String,
    },
    /// The series did not converge.
    #[error(
        "the perturbation series did not converge: order {order} still adds {term:e} against \
         a solution of size {scale:e} (tolerance {tol:e}); ε = {epsilon:.3e}; {reason}; use \
         RKF45 for this model"
    )]
    NotConverged {
        /// The last order computed.
        order: usize,
        /// Max norm of its term.
        term: f64,
        /// Max norm of the sum.
        scale: f64,
        /// The tolerance asked for.
        tol: f64,
        /// The size of the perturbation.
        epsilon: f64,
        /// Why the solver stopped.
        reason: &'static str,
    },
    /// The Chebyshev scheme could not resolve the forcing within `max_panels`.
    #[error(
        "the forcing or K(t) is not resolved by {panels} Chebyshev panels: the interpolation \
         error bound {interpolation:e} exceeds the tolerance {tol:e} times the solution \
         ({scale:e}); raise max_panels or the degree, or use RKF45"
    )]
    Unresolved {
        /// Panels used.
        panels: usize,
        /// The interpolation error bound reached.
        interpolation: f64,
        /// Max norm of the solution.
        scale: f64,
        /// The tolerance asked for.
        tol: f64,
    },
    /// The output times are not usable.
    #[error("invalid output times: {reason}")]
    InvalidTimes {
        /// What is wrong with them.
        reason: String,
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
}

pub(crate) fn validate_options(o: &PerturbationOptions) -> Result<(), PerturbationError> {
    let bad = |name, value, expected| {
        Err(PerturbationError::InvalidOption {
            name,
            value,
            expected,
        })
    };
    if !(o.tol.is_finite() && o.tol > 0.0) {
        return bad("tol", o.tol, "a finite tolerance > 0");
    }
    if o.steps_per_period < 4 {
        return bad(
            "steps_per_period",
            o.steps_per_period as f64,
            "at least 4 steps per period",
        );
    }
    if let Some(h) = o.max_step {
        if !(h.is_finite() && h > 0.0) {
            return bad("max_step", h, "a finite step > 0");
        }
    }
    if o.max_grid_points < 2 {
        return bad("max_grid_points", o.max_grid_points as f64, "at least 2");
    }
    if !(8..=48).contains(&o.degree) {
        return bad("degree", o.degree as f64, "a polynomial degree in 8 ..= 48");
    }
    if o.max_panels < 1 {
        return bad("max_panels", o.max_panels as f64, "at least 1");
    }
    Ok(())
}

pub(crate) fn validate_times(times: &[f64]) -> Result<(), PerturbationError> {
    if times.is_empty() {
        return Err(PerturbationError::InvalidTimes {
            reason: "no output times: the first one is the initial time".into(),
        });
    }
    for (i, &t) in times.iter().enumerate() {
        if !t.is_finite() {
            return Err(PerturbationError::InvalidTimes {
                reason: format!("times[{i}] = {t} is not finite"),
            });
        }
        if i > 0 && t < times[i - 1] {
            return Err(PerturbationError::InvalidTimes {
                reason: format!(
                    "times[{i}] = {t} is before times[{}] = {}; times must be non-decreasing",
                    i - 1,
                    times[i - 1]
                ),
            });
        }
    }
    Ok(())
}

/// The checks every scheme makes of a problem before solving it: the options, the output
/// times, the sizes of `M`, `K0`, `q0`, `qd0` (at least one coordinate), finite initial
/// values, and symmetric finite `M` and `K0`. Returns the size and the symmetrised `M`, `K0`.
pub(crate) fn validate_problem(
    mass: &DMatrix<f64>,
    stiffness: &DMatrix<f64>,
    q0: &DVector<f64>,
    qd0: &DVector<f64>,
    times: &[f64],
    options: &PerturbationOptions,
) -> Result<(usize, DMatrix<f64>, DMatrix<f64>), PerturbationError> {
    validate_options(options)?;
    validate_times(times)?;
    let n = mass.nrows();
    if n == 0 {
        return Err(PerturbationError::Dimension {
            what: "the mass matrix",
            got: "0×0".into(),
            expected: "at least 1×1 (one coordinate)".into(),
        });
    }
    check_dim("the mass matrix", mass.shape(), (n, n))?;
    check_dim("the stiffness matrix K0", stiffness.shape(), (n, n))?;
    check_dim("q0", q0.shape(), (n, 1))?;
    check_dim("qd0", qd0.shape(), (n, 1))?;
    for (what, v) in [("q0", q0), ("qd0", qd0)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(PerturbationError::NonFiniteInput {
                what: format!("{what}[{i}]"),
            });
        }
    }
    let m = symmetric(mass, "mass")?;
    let k0 = symmetric(stiffness, "stiffness")?;
    Ok((n, m, k0))
}

pub(crate) fn symmetric(
    a: &DMatrix<f64>,
    which: &'static str,
) -> Result<DMatrix<f64>, PerturbationError> {
    if !crate::ode::all_finite(a.as_slice()) {
        return Err(PerturbationError::NonFiniteInput {
            what: format!("the {which} matrix"),
        });
    }
    let scale = a.amax();
    let n = a.nrows();
    let mut asym: f64 = 0.0;
    for c in 0..n {
        for r in 0..c {
            asym = asym.max((a[(r, c)] - a[(c, r)]).abs());
        }
    }
    if scale > 0.0 && asym > 1e-9 * scale {
        return Err(PerturbationError::NotSymmetric {
            which,
            asymmetry: asym / scale,
        });
    }
    Ok((a + a.transpose()) * 0.5)
}

pub(crate) fn check_dim(
    what: &'static str,
    got: (usize, usize),
    expected: (usize, usize),
) -> Result<(), PerturbationError> {
    if got != expected {
        return Err(PerturbationError::Dimension {
            what,
            got: format!("{}×{}", got.0, got.1),
            expected: format!("{}×{}", expected.0, expected.1),
        });
    }
    Ok(())
}

/// The perturbation solution of `M q̈ + K0 q = f(t) − K(t) q`, `q(times[0]) = q0`,
/// `q̇(times[0]) = qd0`, on plain matrices and closures: the entry that tests and other tools
/// call directly. `parametric(t)` is the model's whole `K(t)` (that is, `ε K̃(t)`).
///
/// # Errors
/// See [`PerturbationError`]: a non-symmetric or non-definite `M`, a `K0` with a non-positive
/// mode, sizes that do not match, non-finite forcing or stiffness (with the time), a series
/// that does not converge (with the order and the size of its last term).
#[allow(clippy::too_many_arguments)]
pub fn solve_matrices(
    mass: &DMatrix<f64>,
    stiffness: &DMatrix<f64>,
    parametric: &dyn Fn(f64) -> DMatrix<f64>,
    forcing: &dyn Fn(f64) -> DVector<f64>,
    q0: &DVector<f64>,
    qd0: &DVector<f64>,
    times: &[f64],
    options: &PerturbationOptions,
) -> Result<PerturbationSolution<DVector<f64>>, PerturbationError> {
    match options.scheme {
        Scheme::Chebyshev => chebyshev::solve(
            mass, stiffness, parametric, forcing, q0, qd0, times, options,
        ),
        Scheme::Grid => grid::solve(
            mass, stiffness, parametric, forcing, q0, qd0, times, options,
        ),
    }
}

pub(crate) fn eval_parametric(
    parametric: &dyn Fn(f64) -> DMatrix<f64>,
    t: f64,
    n: usize,
) -> Result<DMatrix<f64>, PerturbationError> {
    let kt = parametric(t);
    check_dim("the parametric stiffness K(t)", kt.shape(), (n, n))?;
    if !crate::ode::all_finite(kt.as_slice()) {
        return Err(PerturbationError::NonFiniteStiffness { t });
    }
    Ok(kt)
}

/// The perturbation solution of a model in linear parametric form, driven by `prescription`,
/// from `q(times[0]) = q0`, `q̇(times[0]) = qd0`, at every time of `times`.
///
/// # Errors
/// See [`solve_matrices`].
pub fn solve<const N: usize, const P: usize>(
    sys: &dyn LinearParametric<N, P>,
    prescription: &impl Prescription<P>,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    times: &[f64],
    options: &PerturbationOptions,
) -> Result<PerturbationSolution<SVector<f64, N>>, PerturbationError> {
    let to_d = |m: SMatrix<f64, N, N>| DMatrix::from_column_slice(N, N, m.as_slice());
    let kt = |t: f64| to_d(sys.parametric_stiffness(t, &prescription.at(t)));
    let f = |t: f64| DVector::from_column_slice(sys.excitation(t, &prescription.at(t)).as_slice());
    let sol = solve_matrices(
        &to_d(sys.mass_matrix()),
        &to_d(sys.stiffness()),
        &kt,
        &f,
        &DVector::from_column_slice(q0.as_slice()),
        &DVector::from_column_slice(qd0.as_slice()),
        times,
        options,
    )?;
    let fixed = |v: &DVector<f64>| SVector::<f64, N>::from_column_slice(v.as_slice());
    Ok(PerturbationSolution {
        q: sol.q.iter().map(fixed).collect(),
        qd: sol.qd.iter().map(fixed).collect(),
        times: sol.times,
        epsilon: sol.epsilon,
        order: sol.order,
        truncation: sol.truncation,
        next_order_bound: sol.next_order_bound,
        pruned: sol.pruned,
        terms: sol.terms,
        interpolation: sol.interpolation,
        interpolation_terms: sol.interpolation_terms,
        scale: sol.scale,
        frequencies: sol.frequencies,
        grid_step: sol.grid_step,
        grid_points: sol.grid_points,
        grid_error: sol.grid_error,
    })
}

/// [`solve`] for any [`Dynamics`] model: refuses, with the model's reason, one that is not in
/// linear parametric form.
///
/// # Errors
/// [`PerturbationError::NotLinearParametric`], and those of [`solve_matrices`].
pub fn solve_dynamics<S: Dynamics<N, P>, const N: usize, const P: usize>(
    sys: &S,
    prescription: &impl Prescription<P>,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    times: &[f64],
    options: &PerturbationOptions,
) -> Result<PerturbationSolution<SVector<f64, N>>, PerturbationError> {
    let lp = sys.linear_parametric()?;
    solve(lp, prescription, q0, qd0, times, options)
}
