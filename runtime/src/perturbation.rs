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
//! equation `q̈ + ω²(1 + ε cos Ωt) q = f` it is exactly ε). The maximum is taken over the grid
//! nodes, subsampled to at most 512 of them.
//!
//! **Each order, exactly.** In the modal basis every order is a set of undamped oscillators
//! `η̈_i + ω_i² η_i = g_i(t)`. The forcing is sampled on a fine grid (every interval between
//! requested times is cut into equal sub-steps of at most `1/steps_per_period` of the shortest
//! period, or `max_step`), interpolated piecewise linearly, and the oscillator is integrated
//! exactly over each sub-step (the Duhamel integral of a linear forcing, in closed form, with
//! series for small `ω h` to avoid cancellation). The result is exact for piecewise-linear
//! forcing and second-order accurate in the grid step otherwise; with
//! [`PerturbationOptions::richardson`] the solutions on two grids are combined to cancel the
//! `h²` term (fourth order, measured in the tests).
//!
//! **Stopping.** Orders are added until the last one's max norm over the grid is at most
//! `tol` times the max norm of the sum; the last term's norm is the reported truncation
//! estimate. If `max_order` is reached first, or a term grows beyond a thousand times the
//! solution (the sum would then be ruined by cancellation), the series is reported as not
//! converged — RKF45 is the tool for such a model.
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
//! println!("{} orders, q(10) = {}", sol.order, sol.q[10][0]);
//! # Ok::<(), flexdyn_runtime::perturbation::PerturbationError>(())
//! ```

use nalgebra::{DMatrix, DMatrixView, DVector, DVectorView, SMatrix, SVector};

use crate::dynamics::{Dynamics, LinearParametric, NotLinearParametric, Prescription};

/// Largest cache of `K(t_j)` over the grid, in f64 (32 MB); beyond it `K(t)` is
/// re-evaluated at every order.
const CACHE_LIMIT: usize = 1 << 22;

/// Number of grid nodes at which ε is evaluated, at most.
const EPSILON_SAMPLES: usize = 512;

/// Settings of the perturbation solver.
#[derive(Clone, Debug, PartialEq)]
pub struct PerturbationOptions {
    /// Stop when the last term is at most `tol` times the solution (max norms over the grid).
    pub tol: f64,
    /// The highest order tried.
    pub max_order: usize,
    /// Grid sub-steps per period of the highest modal frequency.
    pub steps_per_period: usize,
    /// An upper bound on the grid step, in seconds, if the forcing varies faster than the modes.
    pub max_step: Option<f64>,
    /// Refuse grids of more nodes than this (memory: a few vectors of `N` per node).
    pub max_grid_points: usize,
    /// Keep `K(t_j)` from order 1 for the higher orders instead of re-evaluating `K(t)`
    /// (memory `nodes · N²` f64; skipped beyond 32 MB).
    pub cache_parametric: bool,
    /// Richardson extrapolation in the grid step: solve on the grid and on one of half the
    /// step, and combine `(4 q_fine − q_coarse)/3`, which cancels the `h²` error term (fourth
    /// order; three times the work). The orders are chosen on the fine grid.
    pub richardson: bool,
    /// Sum exactly the orders `0 ..= k` and skip the tolerance test (the paper's Figure 6
    /// uses order 1); `None` adds orders until the tolerance is met.
    pub fixed_order: Option<usize>,
}

impl Default for PerturbationOptions {
    /// `tol = 1e-8`, up to order 30, 1000 steps per shortest period (a relative error of
    /// about 1e-6 from the interpolation of oscillating forcing), at most 10⁷ grid nodes.
    fn default() -> Self {
        Self {
            tol: 1e-8,
            max_order: 30,
            steps_per_period: 1000,
            max_step: None,
            max_grid_points: 10_000_000,
            cache_parametric: true,
            richardson: false,
            fixed_order: None,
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
    /// Max norm over the grid of the last term included: the truncation estimate.
    pub truncation: f64,
    /// Max norm over the grid of each term `εᵏ q_k`, `k = 0 ..= order`.
    pub terms: Vec<f64>,
    /// Max norm over the grid of the solution.
    pub scale: f64,
    /// Circular frequencies of `(K0, M)`, ascending, rad/s.
    pub frequencies: Vec<f64>,
    /// The largest grid step used, in seconds.
    pub grid_step: f64,
    /// Number of grid nodes.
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

/// Exact propagation of `x'' + ω² x = g` over one step `h` with `g` linear from `g0` to `g1`:
/// `x1 = c x0 + sw v0 + p g0 + q g1`, `v1 = −ws x0 + c v0 + r g0 + s g1`.
#[derive(Clone, Copy, Debug)]
struct Step {
    c: f64,
    sw: f64,
    ws: f64,
    p: f64,
    q: f64,
    r: f64,
    s: f64,
}

impl Step {
    fn new(omega: f64, h: f64) -> Self {
        let x = omega * h;
        let (sin, c) = x.sin_cos();
        // (1 − cos x)/x² and (x − sin x)/x³, by series where cancellation would cost digits.
        let (one_minus_cos, x_minus_sin) = if x.abs() < 0.1 {
            let x2 = x * x;
            (
                0.5 - x2 / 24.0 + x2 * x2 / 720.0 - x2 * x2 * x2 / 40320.0,
                1.0 / 6.0 - x2 / 120.0 + x2 * x2 / 5040.0 - x2 * x2 * x2 / 362_880.0,
            )
        } else {
            ((1.0 - c) / (x * x), (x - sin) / (x * x * x))
        };
        let a = h * h * one_minus_cos; // (1 − cos ωh)/ω²
        let b = h * h * x_minus_sin; // (ωh − sin ωh)/(h ω³)
        let sw = if x.abs() < 1e-300 { h } else { sin / omega };
        Step {
            c,
            sw,
            ws: omega * sin,
            p: a - b,
            q: b,
            r: sw - a / h,
            s: a / h,
        }
    }
}

fn validate_options(o: &PerturbationOptions) -> Result<(), PerturbationError> {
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
    Ok(())
}

fn validate_times(times: &[f64]) -> Result<(), PerturbationError> {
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

fn symmetric(a: &DMatrix<f64>, which: &'static str) -> Result<DMatrix<f64>, PerturbationError> {
    if a.iter().any(|v| !v.is_finite()) {
        return Err(PerturbationError::NonFiniteInput {
            what: format!("the {which} matrix"),
        });
    }
    let scale = a.amax();
    let asym = (a - a.transpose()).amax();
    if scale > 0.0 && asym > 1e-9 * scale {
        return Err(PerturbationError::NotSymmetric {
            which,
            asymmetry: asym / scale,
        });
    }
    Ok((a + a.transpose()) * 0.5)
}

fn check_dim(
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
    if !options.richardson {
        return run(
            mass, stiffness, parametric, forcing, q0, qd0, times, options, 1,
        );
    }
    // Fine grid (half steps) decides the order; the coarse one repeats it.
    let mut fine = run(
        mass, stiffness, parametric, forcing, q0, qd0, times, options, 2,
    )?;
    let coarse_options = PerturbationOptions {
        fixed_order: Some(fine.order),
        ..options.clone()
    };
    let coarse = run(
        mass,
        stiffness,
        parametric,
        forcing,
        q0,
        qd0,
        times,
        &coarse_options,
        1,
    )?;
    let mut grid_error: f64 = 0.0;
    for (f, c) in fine.q.iter_mut().zip(&coarse.q) {
        grid_error = grid_error.max((&*f - c).amax() / 3.0);
        *f = (&*f * 4.0 - c) / 3.0;
    }
    for (f, c) in fine.qd.iter_mut().zip(&coarse.qd) {
        *f = (&*f * 4.0 - c) / 3.0;
    }
    fine.grid_error = Some(grid_error);
    Ok(fine)
}

/// The series on a grid of `refine × steps_per_period` steps per shortest period.
#[allow(clippy::too_many_arguments)]
fn run(
    mass: &DMatrix<f64>,
    stiffness: &DMatrix<f64>,
    parametric: &dyn Fn(f64) -> DMatrix<f64>,
    forcing: &dyn Fn(f64) -> DVector<f64>,
    q0: &DVector<f64>,
    qd0: &DVector<f64>,
    times: &[f64],
    options: &PerturbationOptions,
    refine: usize,
) -> Result<PerturbationSolution<DVector<f64>>, PerturbationError> {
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

    // Modes: M = L Lᵀ, A = L⁻¹ K0 L⁻ᵀ = V Λ Vᵀ, Φ = L⁻ᵀ V, Φᵀ M Φ = I, Φᵀ K0 Φ = Λ.
    let chol = m
        .clone()
        .cholesky()
        .ok_or(PerturbationError::MassNotPositiveDefinite)?;
    let l = chol.l();
    let linv_k = l
        .solve_lower_triangular(&k0)
        .ok_or(PerturbationError::MassNotPositiveDefinite)?;
    let a = l
        .solve_lower_triangular(&linv_k.transpose())
        .ok_or(PerturbationError::MassNotPositiveDefinite)?;
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
    let lambda: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let largest = lambda.last().copied().unwrap_or(0.0);
    for (i, &lam) in lambda.iter().enumerate() {
        if lam.is_nan() || lam <= 0.0 || lam <= 1e-12 * largest.abs() {
            return Err(PerturbationError::NonPositiveStiffness {
                mode: i + 1,
                eigenvalue: lam,
                largest,
            });
        }
    }
    let v = DMatrix::from_fn(n, n, |r, c| eig.eigenvectors[(r, order[c])]);
    let phi = l
        .transpose()
        .solve_upper_triangular(&v)
        .ok_or(PerturbationError::MassNotPositiveDefinite)?;
    let phi_t = phi.transpose();
    let omega: Vec<f64> = lambda.iter().map(|l| l.sqrt()).collect();
    let omega_max = omega.last().copied().unwrap_or(1.0);

    // The grid: each output interval in equal sub-steps of at most h_target.
    let mut h_target = 2.0 * std::f64::consts::PI / omega_max / options.steps_per_period as f64;
    if let Some(h) = options.max_step {
        h_target = h_target.min(h);
    }
    let mut node_t = vec![times[0]];
    let mut out_node = vec![0usize];
    let mut steps: Vec<(usize, usize, f64)> = Vec::new(); // (first node, last node, h)
    for w in times.windows(2) {
        let span = w[1] - w[0];
        if span > 0.0 {
            let sub = (span / h_target).ceil().max(1.0) * refine as f64;
            if node_t.len() as f64 + sub > options.max_grid_points as f64 {
                return Err(PerturbationError::InvalidOption {
                    name: "max_grid_points",
                    value: options.max_grid_points as f64,
                    expected: "enough nodes for the time span at steps_per_period (raise it, \
                               or lower steps_per_period)",
                });
            }
            let sub = sub as usize;
            let h = span / sub as f64;
            let first = node_t.len() - 1;
            for j in 1..sub {
                node_t.push(w[0] + h * j as f64);
            }
            node_t.push(w[1]);
            steps.push((first, node_t.len() - 1, h));
        }
        out_node.push(node_t.len() - 1);
    }
    let nodes = node_t.len();
    let grid_step = steps.iter().map(|s| s.2).fold(0.0, f64::max);

    // ε over (a subsample of) the grid.
    let stride = nodes.div_ceil(EPSILON_SAMPLES).max(1);
    let mut epsilon: f64 = 0.0;
    let inv_omega =
        DMatrix::from_diagonal(&DVector::from_iterator(n, omega.iter().map(|w| 1.0 / w)));
    for j in (0..nodes).step_by(stride).chain(std::iter::once(nodes - 1)) {
        let t = node_t[j];
        let kt = eval_parametric(parametric, t, n)?;
        let scaled = &inv_omega * (&phi_t * kt * &phi) * &inv_omega;
        let asym = (&scaled - scaled.transpose()).amax();
        let norm = if asym <= 1e-12 * scaled.amax() {
            scaled.symmetric_eigenvalues().amax()
        } else {
            scaled.singular_values().max()
        };
        epsilon = epsilon.max(norm);
    }

    let step_tables: Vec<Vec<Step>> = steps
        .iter()
        .map(|&(_, _, h)| omega.iter().map(|&w| Step::new(w, h)).collect())
        .collect();

    // Per-order state: the previous term at every node (physical), and the running sums.
    let mut prev = vec![0.0; nodes * n];
    let mut term = vec![0.0; nodes * n];
    let mut total = vec![0.0; nodes * n];
    let mut total_v = vec![0.0; nodes * n];
    let mut eta = DVector::zeros(n);
    let mut eta_v = DVector::zeros(n);
    let mut g0 = DVector::zeros(n);
    let mut g1 = DVector::zeros(n);
    let mut phys = DVector::zeros(n);
    let mut kq = DVector::zeros(n);
    let mut terms = Vec::new();

    // K(t_j) at every node, kept from order 1 for the higher orders when it fits.
    let use_cache = options.cache_parametric && nodes.saturating_mul(n * n) <= CACHE_LIMIT;
    let mut cache: Vec<f64> = Vec::new();
    if use_cache {
        cache.reserve_exact(nodes * n * n);
    }
    let mut modal_forcing = |k: usize,
                             j: usize,
                             prev: &[f64],
                             g: &mut DVector<f64>,
                             kq: &mut DVector<f64>|
     -> Result<(), PerturbationError> {
        let t = node_t[j];
        if k == 0 {
            let f = forcing(t);
            check_dim("the forcing f(t)", f.shape(), (n, 1))?;
            if let Some(c) = f.iter().position(|x| !x.is_finite()) {
                return Err(PerturbationError::NonFiniteForcing { t, coordinate: c });
            }
            g.gemv(1.0, &phi_t, &f, 0.0);
        } else {
            let qprev = DVectorView::from_slice(&prev[j * n..(j + 1) * n], n);
            if use_cache && k >= 2 {
                let kt = DMatrixView::from_slice(&cache[j * n * n..(j + 1) * n * n], n, n);
                kq.gemv(1.0, &kt, &qprev, 0.0);
            } else {
                let kt = eval_parametric(parametric, t, n)?;
                if use_cache {
                    // Order 1 visits the nodes in order, so node j lands at offset j n².
                    cache.extend_from_slice(kt.as_slice());
                }
                kq.gemv(1.0, &kt, &qprev, 0.0);
            }
            g.gemv(-1.0, &phi_t, kq, 0.0);
        }
        Ok(())
    };

    let mut k = 0;
    loop {
        // Initial modal state of this order.
        if k == 0 {
            eta.copy_from(&(&phi_t * (&m * q0)));
            eta_v.copy_from(&(&phi_t * (&m * qd0)));
        } else {
            eta.fill(0.0);
            eta_v.fill(0.0);
        }
        phys.gemv(1.0, &phi, &eta, 0.0);
        term[..n].copy_from_slice(phys.as_slice());
        phys.gemv(1.0, &phi, &eta_v, 0.0);
        for i in 0..n {
            total_v[i] += phys[i];
        }
        modal_forcing(k, 0, &prev, &mut g0, &mut kq)?;
        for (si, &(first, last, _)) in steps.iter().enumerate() {
            let table = &step_tables[si];
            for j in first..last {
                modal_forcing(k, j + 1, &prev, &mut g1, &mut kq)?;
                for i in 0..n {
                    let st = &table[i];
                    let x = eta[i];
                    let v = eta_v[i];
                    eta[i] = st.c * x + st.sw * v + st.p * g0[i] + st.q * g1[i];
                    eta_v[i] = -st.ws * x + st.c * v + st.r * g0[i] + st.s * g1[i];
                }
                std::mem::swap(&mut g0, &mut g1);
                phys.gemv(1.0, &phi, &eta, 0.0);
                term[(j + 1) * n..(j + 2) * n].copy_from_slice(phys.as_slice());
            }
            // Velocities are needed at the output times only, which end each segment.
            phys.gemv(1.0, &phi, &eta_v, 0.0);
            for i in 0..n {
                total_v[last * n + i] += phys[i];
            }
        }
        for (t, d) in total.iter_mut().zip(&term) {
            *t += d;
        }
        let size = term.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let scale = total.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        terms.push(size);
        if !size.is_finite() {
            return Err(PerturbationError::NotConverged {
                order: k,
                term: size,
                scale,
                tol: options.tol,
                epsilon,
                reason: "the term overflowed",
            });
        }
        let done = match options.fixed_order {
            Some(kf) => k >= kf,
            None => k >= 1 && size <= options.tol * scale,
        };
        if done {
            let q = out_node
                .iter()
                .map(|&j| DVector::from_column_slice(&total[j * n..(j + 1) * n]))
                .collect();
            let qd = out_node
                .iter()
                .map(|&j| DVector::from_column_slice(&total_v[j * n..(j + 1) * n]))
                .collect();
            return Ok(PerturbationSolution {
                times: times.to_vec(),
                q,
                qd,
                epsilon,
                order: k,
                truncation: size,
                terms,
                scale,
                frequencies: omega,
                grid_step,
                grid_points: nodes,
                grid_error: None,
            });
        }
        let reason = if options.fixed_order.is_some() {
            None
        } else if k >= options.max_order {
            Some("max_order reached")
        } else if k >= 2 && size > 1e3 * scale {
            Some("its terms grow beyond a thousand times the solution")
        } else {
            None
        };
        if let Some(reason) = reason {
            return Err(PerturbationError::NotConverged {
                order: k,
                term: size,
                scale,
                tol: options.tol,
                epsilon,
                reason,
            });
        }
        std::mem::swap(&mut prev, &mut term);
        k += 1;
    }
}

fn eval_parametric(
    parametric: &dyn Fn(f64) -> DMatrix<f64>,
    t: f64,
    n: usize,
) -> Result<DMatrix<f64>, PerturbationError> {
    let kt = parametric(t);
    check_dim("the parametric stiffness K(t)", kt.shape(), (n, n))?;
    if kt.iter().any(|v| !v.is_finite()) {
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
    let f = |t: f64| DVector::from_column_slice(sys.forcing(t, &prescription.at(t)).as_slice());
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
        terms: sol.terms,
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
