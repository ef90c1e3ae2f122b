//! The grid scheme: each order's forcing sampled on a fine uniform grid (1 000 steps per
//! shortest period by default), interpolated piecewise linearly, each oscillator propagated
//! exactly over each sub-step. Second order in the step (fourth with Richardson). Its cost grows
//! with the highest frequency; it stays as an independent check of the Chebyshev scheme (a
//! different discretisation of the same series), selected by [`Scheme::Grid`](super::Scheme).

use nalgebra::{DMatrix, DMatrixView, DVector, DVectorView};

use super::{
    PerturbationError, PerturbationOptions, PerturbationSolution, check_dim, eval_parametric,
    validate_problem,
};

/// Largest cache of `K(t_j)` over the grid, in f64 (32 MB); beyond it `K(t)` is
/// re-evaluated at every order.
const CACHE_LIMIT: usize = 1 << 22;

/// Number of grid nodes at which ε is evaluated, at most.
const EPSILON_SAMPLES: usize = 512;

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

/// [`super::solve_matrices`] by the grid scheme, with Richardson extrapolation if asked.
#[allow(clippy::too_many_arguments)]
pub(super) fn solve(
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
    let (n, m, k0) = validate_problem(mass, stiffness, q0, qd0, times, options)?;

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
                next_order_bound: None,
                pruned: 0.0,
                terms,
                interpolation: 0.0,
                interpolation_terms: Vec::new(),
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
