//! The perturbation solver against closed forms, against RKF45, and on what it must refuse.

use flexdyn_runtime::dynamics::{
    Dynamics, LinearParametric, NotLinearParametric, Prescribed, Prescription,
};
use flexdyn_runtime::nalgebra::{DMatrix, DVector, Matrix2, SMatrix, SVector, Vector1, Vector2};
use flexdyn_runtime::ode::{Method, Rkf45Options, rkf45, simulate};
use flexdyn_runtime::perturbation::{
    PerturbationError, PerturbationOptions, Scheme, solve, solve_dynamics, solve_matrices,
};
use ode_solvers::System;

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

fn m1(v: f64) -> DMatrix<f64> {
    DMatrix::from_element(1, 1, v)
}

fn v1(v: f64) -> DVector<f64> {
    DVector::from_element(1, v)
}

/// The grid scheme at `steps_per_period`.
fn opts(steps_per_period: usize) -> PerturbationOptions {
    PerturbationOptions {
        steps_per_period,
        scheme: Scheme::Grid,
        ..PerturbationOptions::default()
    }
}

/// Max over times of |q − exact(t)|, for a 1-DOF problem without parametric stiffness.
fn oscillator_error(
    omega: f64,
    f: &dyn Fn(f64) -> DVector<f64>,
    q0: f64,
    qd0: f64,
    exact: &dyn Fn(f64) -> (f64, f64),
    times: &[f64],
    o: &PerturbationOptions,
) -> f64 {
    let sol = solve_matrices(
        &m1(2.0),
        &m1(2.0 * omega * omega),
        &|_| m1(0.0),
        &|t| f(t) * 2.0,
        &v1(q0),
        &v1(qd0),
        times,
        o,
    )
    .unwrap();
    assert_eq!(sol.epsilon, 0.0);
    // Without K(t) order 1 is zero: the grid scheme computes it to see that, the Chebyshev
    // scheme's bound on it is zero, so it stops at order 0.
    let (order, bound) = match o.scheme {
        Scheme::Grid => (1, None),
        Scheme::Chebyshev => (0, Some(0.0)),
    };
    assert_eq!((sol.order, sol.next_order_bound), (order, bound));
    assert_eq!(sol.truncation, 0.0);
    assert!((sol.frequencies[0] - omega).abs() < 1e-12 * omega);
    times
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            let (q, qd) = exact(t);
            (sol.q[i][0] - q)
                .abs()
                .max((sol.qd[i][0] - qd).abs() / omega.max(1.0))
        })
        .fold(0.0, f64::max)
}

#[test]
fn linear_forcing_is_integrated_exactly_even_on_a_coarse_grid() {
    // q̈ + ω² q = a + b t: the interpolation is exact, so 8 steps per period suffice.
    let (w, a, b, q0, v0) = (3.0_f64, 0.7, -0.4, 0.2, -1.1);
    let exact = |t: f64| {
        let (s, c) = (w * t).sin_cos();
        (
            q0 * c + v0 / w * s + a / (w * w) * (1.0 - c) + b / (w * w) * (t - s / w),
            -q0 * w * s + v0 * c + a / w * s + b / (w * w) * (1.0 - c),
        )
    };
    let times = linspace(0.0, 7.0, 15);
    let err = oscillator_error(w, &|t| v1(a + b * t), q0, v0, &exact, &times, &opts(8));
    println!("linear forcing, 8 steps per period: max error {err:.2e}");
    assert!(err < 1e-13, "{err:e}");
    let d = PerturbationOptions::default();
    let err = oscillator_error(w, &|t| v1(a + b * t), q0, v0, &exact, &times, &d);
    println!("linear forcing, Chebyshev scheme: max error {err:.2e}");
    assert!(err < 1e-13, "{err:e}");
    // Low frequencies take the series branch of the step coefficients: still exact. The
    // reference is the exact solution's power series in ω² (the closed form above would lose
    // eight digits to cancellation here); its first omitted term is below 1e-20.
    let w: f64 = 1e-3;
    let w2 = w * w;
    let exact = |t: f64| {
        let p = |k: i32| t.powi(k);
        (
            a * (p(2) / 2.0 - w2 * p(4) / 24.0 + w2 * w2 * p(6) / 720.0)
                + b * (p(3) / 6.0 - w2 * p(5) / 120.0 + w2 * w2 * p(7) / 5040.0),
            a * (t - w2 * p(3) / 6.0 + w2 * w2 * p(5) / 120.0)
                + b * (p(2) / 2.0 - w2 * p(4) / 24.0 + w2 * w2 * p(6) / 720.0),
        )
    };
    for o in [opts(8), PerturbationOptions::default()] {
        let err = oscillator_error(w, &|t| v1(a + b * t), 0.0, 0.0, &exact, &times, &o);
        println!(
            "ω = 1e-3 ({:?}): max error {err:.2e} on a solution of size ~17",
            o.scheme
        );
        assert!(err < 1e-13, "low frequency: {err:e}");
    }
}

#[test]
fn harmonic_forcing_converges_at_second_order_in_the_grid_step() {
    // q̈ + ω² q = F sin νt from rest: q = F/(ω² − ν²) (sin νt − (ν/ω) sin ωt).
    let (w, nu, force) = (2.0_f64, 3.3_f64, 1.5);
    let amp = force / (w * w - nu * nu);
    let exact = |t: f64| {
        (
            amp * ((nu * t).sin() - nu / w * (w * t).sin()),
            amp * nu * ((nu * t).cos() - (w * t).cos()),
        )
    };
    let times = linspace(0.0, 10.0, 11);
    let f = |t: f64| v1(force * (nu * t).sin());
    let mut errs = Vec::new();
    println!("steps per period, max error, ratio");
    for spp in [40, 80, 160, 320, 640] {
        let e = oscillator_error(w, &f, 0.0, 0.0, &exact, &times, &opts(spp));
        let ratio = errs.last().map(|p: &f64| p / e).unwrap_or(f64::NAN);
        println!("  {spp:4} {e:.3e} {ratio:.3}");
        errs.push(e);
    }
    for p in errs.windows(2) {
        let order = (p[0] / p[1]).log2();
        assert!((order - 2.0).abs() < 0.1, "observed order {order}");
    }
}

#[test]
fn richardson_extrapolation_converges_at_fourth_order() {
    // The same harmonic problem; with two grids combined the h² term cancels.
    let (w, nu, force) = (2.0_f64, 3.3_f64, 1.5);
    let amp = force / (w * w - nu * nu);
    let exact = |t: f64| {
        (
            amp * ((nu * t).sin() - nu / w * (w * t).sin()),
            amp * nu * ((nu * t).cos() - (w * t).cos()),
        )
    };
    let times = linspace(0.0, 10.0, 11);
    let f = |t: f64| v1(force * (nu * t).sin());
    let mut errs = Vec::new();
    println!("Richardson: steps per period, max error, grid-error estimate of the fine grid");
    for spp in [40, 80, 160, 320] {
        let o = PerturbationOptions {
            richardson: true,
            ..opts(spp)
        };
        let sol = solve_matrices(
            &m1(1.0),
            &m1(w * w),
            &|_| m1(0.0),
            &f,
            &v1(0.0),
            &v1(0.0),
            &times,
            &o,
        )
        .unwrap();
        let err = times
            .iter()
            .zip(&sol.q)
            .map(|(&t, q)| (q[0] - exact(t).0).abs())
            .fold(0.0, f64::max);
        let est = sol.grid_error.unwrap();
        // The estimate is that of the fine (unextrapolated) grid: of the size of its h² error.
        let plain = oscillator_error(w, &f, 0.0, 0.0, &exact, &times, &opts(2 * spp));
        println!("  {spp:4} {err:.3e} {est:.3e} (fine grid alone {plain:.3e})");
        assert!(
            est > 0.5 * plain && est < 2.0 * plain,
            "estimate {est:e} vs {plain:e}"
        );
        errs.push(err);
    }
    for p in errs.windows(2) {
        let order = (p[0] / p[1]).log2();
        assert!((order - 4.0).abs() < 0.3, "observed order {order}");
    }
}

// ---------------------------------------------------------------------------------------------
// Mathieu: q̈ + ω²(1 + ε cos Ωt) q = f(t), against RKF45 at rtol 1e-11.

const W: f64 = 1.0;
const BIG_OMEGA: f64 = 1.45;

struct Mathieu {
    eps: f64,
}

impl Mathieu {
    fn force(t: f64) -> f64 {
        0.3 * (0.5 * t).sin()
    }
}

impl System<f64, Vector2<f64>> for Mathieu {
    fn system(&self, t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>) {
        dy[0] = y[1];
        dy[1] = Self::force(t) - W * W * (1.0 + self.eps * (BIG_OMEGA * t).cos()) * y[0];
    }
}

#[test]
fn mathieu_error_falls_geometrically_with_the_order() {
    let times = linspace(0.0, 12.0, 25);
    let (q0, qd0) = (0.5, 0.0);
    for eps in [0.01, 0.1, 0.3] {
        let reference = rkf45(
            &mut Mathieu { eps },
            0.0,
            &Vector2::new(q0, qd0),
            &times,
            &Rkf45Options::with_tolerances(1e-11, 1e-13),
        )
        .unwrap();
        let k_t = move |t: f64| m1(W * W * eps * (BIG_OMEGA * t).cos());
        let f = |t: f64| v1(Mathieu::force(t));
        let error_at = |order: usize| {
            let o = PerturbationOptions {
                fixed_order: Some(order),
                ..PerturbationOptions::default()
            };
            let sol = solve_matrices(
                &m1(1.0),
                &m1(W * W),
                &k_t,
                &f,
                &v1(q0),
                &v1(qd0),
                &times,
                &o,
            )
            .unwrap();
            assert!(
                (sol.epsilon - eps).abs() < 1e-12 * eps,
                "ε = {}",
                sol.epsilon
            );
            assert_eq!(sol.order, order);
            let err = sol
                .q
                .iter()
                .zip(&reference.states)
                .map(|(a, b)| (a[0] - b[0]).abs())
                .fold(0.0, f64::max);
            (err, sol.terms[order])
        };
        println!("ε = {eps}: order, max |q − q_RKF45|, size of the last term, error ratio");
        let mut errs = Vec::new();
        // The floor: RKF45 at rtol 1e-11 is good to ~1e-10 here.
        let floor = 1e-9;
        for order in 0..12 {
            let (err, term) = error_at(order);
            let ratio = errs.last().map(|p: &f64| err / p).unwrap_or(f64::NAN);
            println!("  {order:2} {err:.3e} {term:.3e} {ratio:.3}");
            errs.push(err);
            if err < floor {
                break;
            }
        }
        // Geometric decrease: every ratio above the floor is below a bound proportional to ε
        // (measured: at most 1.14 ε over this horizon).
        let above: Vec<f64> = errs
            .iter()
            .copied()
            .take_while(|&e| e > 10.0 * floor)
            .collect();
        assert!(
            above.len() >= 2,
            "ε = {eps}: too few orders above the floor"
        );
        for p in above.windows(2) {
            let ratio = p[1] / p[0];
            assert!(ratio < 2.0 * eps, "ε = {eps}: ratio {ratio}");
        }
        // And the automatic stop meets the RKF45 reference to the grid accuracy.
        let o = PerturbationOptions {
            tol: 1e-10,
            ..PerturbationOptions::default()
        };
        let sol = solve_matrices(
            &m1(1.0),
            &m1(W * W),
            &k_t,
            &f,
            &v1(q0),
            &v1(qd0),
            &times,
            &o,
        )
        .unwrap();
        let err = sol
            .q
            .iter()
            .zip(&reference.states)
            .map(|(a, b)| (a[0] - b[0]).abs())
            .fold(0.0, f64::max);
        println!(
            "  automatic: order {}, truncation {:.2e}, error {err:.2e}",
            sol.order, sol.truncation
        );
        assert!(err < 1e-9, "ε = {eps}: {err:e}");
        assert!(sol.truncation <= 1e-10 * sol.scale);
    }
}

// ---------------------------------------------------------------------------------------------
// Two degrees of freedom, non-diagonal mass, through the traits, against RKF45.

struct TwoDof {
    eps: f64,
}

impl TwoDof {
    fn m() -> Matrix2<f64> {
        Matrix2::new(2.0, 0.5, 0.5, 1.0)
    }
    fn k0() -> Matrix2<f64> {
        Matrix2::new(30.0, -10.0, -10.0, 10.0)
    }
    fn kt(&self, p: &Prescribed<1>) -> Matrix2<f64> {
        // K(t) from the prescribed "angle" p: a modulated, coupled stiffness.
        Matrix2::new(3.0, 1.0, 1.0, 2.0) * (self.eps * p.value[0].cos())
    }
    fn f(p: &Prescribed<1>) -> Vector2<f64> {
        Vector2::new(p.accel[0], -0.5 * p.rate[0])
    }
}

impl LinearParametric<2, 1> for TwoDof {
    fn mass_matrix(&self) -> Matrix2<f64> {
        Self::m()
    }
    fn stiffness(&self) -> Matrix2<f64> {
        Self::k0()
    }
    fn parametric_stiffness(&self, _t: f64, p: &Prescribed<1>) -> Matrix2<f64> {
        self.kt(p)
    }
    fn excitation(&self, _t: f64, p: &Prescribed<1>) -> Vector2<f64> {
        Self::f(p)
    }
}

impl Dynamics<2, 1> for TwoDof {
    const COORDINATES: [&'static str; 2] = ["a", "b"];
    const PRESCRIBED: [&'static str; 1] = ["theta"];
    fn mass(&self, _t: f64, _q: &Vector2<f64>, _p: &Prescribed<1>) -> Matrix2<f64> {
        Self::m()
    }
    fn rhs(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        _qd: &Vector2<f64>,
        p: &Prescribed<1>,
    ) -> Vector2<f64> {
        Self::f(p) - Self::k0() * q - self.kt(p) * q
    }
    fn energy(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        _p: &Prescribed<1>,
    ) -> (f64, f64) {
        (
            0.5 * qd.dot(&(Self::m() * qd)),
            0.5 * q.dot(&(Self::k0() * q)),
        )
    }
    fn linear_parametric(&self) -> Result<&dyn LinearParametric<2, 1>, NotLinearParametric> {
        Ok(self)
    }
}

fn drive(t: f64) -> Prescribed<1> {
    Prescribed {
        value: SVector::<f64, 1>::new(1.7 * t + 0.3 * (2.1 * t).sin()),
        rate: SVector::<f64, 1>::new(1.7 + 0.63 * (2.1 * t).cos()),
        accel: SVector::<f64, 1>::new(-1.323 * (2.1 * t).sin()),
    }
}

#[test]
fn two_dof_non_diagonal_mass_matches_rkf45() {
    let sys = TwoDof { eps: 0.1 };
    let times = linspace(0.0, 6.0, 31);
    let q0 = Vector2::new(0.01, -0.02);
    let qd0 = Vector2::new(0.0, 0.05);
    let reference = simulate(
        &sys,
        &drive,
        &q0,
        &qd0,
        &times,
        Method::Rkf45,
        flexdyn_runtime::ode::Tolerances::new(1e-11, 1e-14),
    )
    .unwrap();
    for scheme in [Scheme::Chebyshev, Scheme::Grid] {
        let o = PerturbationOptions {
            tol: 1e-10,
            steps_per_period: 4000,
            scheme,
            ..PerturbationOptions::default()
        };
        let sol = solve(&sys, &drive, &q0, &qd0, &times, &o).unwrap();
        let via_dynamics = solve_dynamics(&sys, &drive, &q0, &qd0, &times, &o).unwrap();
        assert_eq!(sol, via_dynamics);
        // Grid scheme: re-evaluating K(t) at every order instead of caching Φᵀ K changes only
        // rounding.
        let uncached = solve(
            &sys,
            &drive,
            &q0,
            &qd0,
            &times,
            &PerturbationOptions {
                cache_parametric: false,
                ..o.clone()
            },
        )
        .unwrap();
        assert_eq!(uncached.order, sol.order);
        for (a, b) in sol.q.iter().zip(&uncached.q) {
            assert!((a - b).amax() < 1e-14, "{:e}", (a - b).amax());
        }
        let scale = reference.q.iter().map(|q| q.amax()).fold(0.0, f64::max);
        let err_q = sol
            .q
            .iter()
            .zip(&reference.q)
            .map(|(a, b)| (a - b).amax())
            .fold(0.0, f64::max);
        let vscale = reference.qd.iter().map(|q| q.amax()).fold(0.0, f64::max);
        let err_v = sol
            .qd
            .iter()
            .zip(&reference.qd)
            .map(|(a, b)| (a - b).amax())
            .fold(0.0, f64::max);
        println!(
            "2-DOF, {scheme:?}: ε = {:.4}, order {}, terms {:?}, frequencies {:?}",
            sol.epsilon, sol.order, sol.terms, sol.frequencies
        );
        println!(
            "  relative error q {:.2e}, q̇ {:.2e}",
            err_q / scale,
            err_v / vscale
        );
        assert!(err_q < 1e-6 * scale, "{:e}", err_q / scale);
        assert!(err_v < 1e-6 * vscale, "{:e}", err_v / vscale);
        // The frequencies are those of (K0, M): det(K0 − ω² M) = 0.
        for w in &sol.frequencies {
            let d = (TwoDof::k0() - TwoDof::m() * (w * w)).determinant();
            assert!(d.abs() < 1e-9 * TwoDof::k0().norm_squared(), "det {d}");
        }
        // ε is the largest relative modal perturbation: check against the generalized eigenvalues
        // of (K(t), K0) — for this K(t) ∝ cos, max |λ(Ω⁻¹ΦᵀKΦΩ⁻¹)| = max |λ(K, K0)|.
        let k0_chol = TwoDof::k0().cholesky().unwrap();
        let li = k0_chol.l().try_inverse().unwrap();
        let base = li * Matrix2::new(3.0, 1.0, 1.0, 2.0) * li.transpose();
        let expected = 0.1 * base.symmetric_eigenvalues().amax();
        assert!(
            (sol.epsilon - expected).abs() < 1e-3 * expected,
            "ε {} vs {expected}",
            sol.epsilon
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Refusals and failures.

fn run(
    m: DMatrix<f64>,
    k0: DMatrix<f64>,
    kt: &dyn Fn(f64) -> DMatrix<f64>,
    f: &dyn Fn(f64) -> DVector<f64>,
    t_end: f64,
) -> Result<(), PerturbationError> {
    run_with(m, k0, kt, f, t_end, &PerturbationOptions::default())
}

fn run_with(
    m: DMatrix<f64>,
    k0: DMatrix<f64>,
    kt: &dyn Fn(f64) -> DMatrix<f64>,
    f: &dyn Fn(f64) -> DVector<f64>,
    t_end: f64,
    o: &PerturbationOptions,
) -> Result<(), PerturbationError> {
    let n = m.nrows();
    solve_matrices(
        &m,
        &k0,
        kt,
        f,
        &DVector::from_element(n, 0.1),
        &DVector::zeros(n),
        &linspace(0.0, t_end, 5),
        o,
    )
    .map(|_| ())
}

#[test]
fn a_mass_that_is_not_spd_is_refused() {
    let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let err = run(
        m,
        DMatrix::identity(2, 2),
        &|_| DMatrix::zeros(2, 2),
        &|_| DVector::zeros(2),
        1.0,
    )
    .unwrap_err();
    assert_eq!(err, PerturbationError::MassNotPositiveDefinite);
    let m = DMatrix::from_row_slice(2, 2, &[1.0, 0.1, 0.0, 1.0]);
    let err = run(
        m,
        DMatrix::identity(2, 2),
        &|_| DMatrix::zeros(2, 2),
        &|_| DVector::zeros(2),
        1.0,
    )
    .unwrap_err();
    assert!(
        matches!(err, PerturbationError::NotSymmetric { which: "mass", .. }),
        "{err:?}"
    );
}

#[test]
fn a_stiffness_without_a_positive_mode_is_refused_naming_the_mode() {
    // K0 = [[1, −1], [−1, 1]]: a rigid-body mode, the first in ascending order.
    let k0 = DMatrix::from_row_slice(2, 2, &[1.0, -1.0, -1.0, 1.0]);
    let err = run(
        DMatrix::identity(2, 2),
        k0,
        &|_| DMatrix::zeros(2, 2),
        &|_| DVector::zeros(2),
        1.0,
    )
    .unwrap_err();
    match &err {
        PerturbationError::NonPositiveStiffness { mode, largest, .. } => {
            assert_eq!(*mode, 1);
            assert!((largest - 2.0).abs() < 1e-12);
        }
        other => panic!("expected NonPositiveStiffness, got {other:?}"),
    }
    assert!(err.to_string().contains("mode 1"), "{err}");
}

#[test]
fn a_large_perturbation_is_reported_as_not_converged() {
    // ε = 3 over 40 time units: the Neumann series of this Volterra problem converges only
    // in the factorial limit, far beyond max_order.
    let err = run(
        m1(1.0),
        m1(1.0),
        &|t| m1(3.0 * (1.45 * t).cos()),
        &|_| v1(1.0),
        40.0,
    )
    .unwrap_err();
    match &err {
        PerturbationError::NotConverged {
            order,
            term,
            scale,
            epsilon,
            ..
        } => {
            assert!(*order >= 2 && *order <= 30, "order {order}");
            assert!(term > &(1e-8 * scale));
            assert!((epsilon - 3.0).abs() < 1e-9);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    println!("{err}");
}

#[test]
fn non_finite_forcing_and_stiffness_are_reported_with_their_time() {
    // The first sample past the bad time: within a grid step (64 per period) for the grid
    // scheme, within the node spacing of one degree-16 panel over [0, 2] (0.2) for Chebyshev.
    for (o, within) in [(opts(64), 0.1), (PerturbationOptions::default(), 0.2)] {
        let f = |t: f64| v1(if t > 1.0 { f64::NAN } else { 1.0 });
        match run_with(m1(1.0), m1(1.0), &|_| m1(0.1), &f, 2.0, &o).unwrap_err() {
            PerturbationError::NonFiniteForcing { t, coordinate } => {
                assert_eq!(coordinate, 0);
                assert!(t > 1.0 && t < 1.0 + within, "t = {t}");
            }
            other => panic!("expected NonFiniteForcing, got {other:?}"),
        }
        let kt = |t: f64| m1(if t > 1.5 { f64::INFINITY } else { 0.1 });
        match run_with(m1(1.0), m1(1.0), &kt, &|_| v1(1.0), 2.0, &o).unwrap_err() {
            PerturbationError::NonFiniteStiffness { t } => {
                assert!(t > 1.5 && t < 1.5 + within, "t = {t}")
            }
            other => panic!("expected NonFiniteStiffness, got {other:?}"),
        }
    }
}

#[test]
fn bad_sizes_times_and_options_are_typed_errors() {
    let check = |r: Result<(), PerturbationError>, expected: &str| {
        let msg = r.unwrap_err().to_string();
        assert!(
            msg.contains(expected),
            "`{msg}` should mention `{expected}`"
        );
    };
    check(
        run(
            m1(1.0),
            DMatrix::identity(2, 2),
            &|_| m1(0.0),
            &|_| v1(0.0),
            1.0,
        ),
        "the stiffness matrix K0 has size 2×2, expected 1×1",
    );
    check(
        run(
            m1(1.0),
            m1(1.0),
            &|_| DMatrix::zeros(2, 2),
            &|_| v1(0.0),
            1.0,
        ),
        "K(t) has size 2×2",
    );
    check(
        run(m1(1.0), m1(1.0), &|_| m1(0.0), &|_| DVector::zeros(3), 1.0),
        "the forcing f(t) has size 3×1",
    );
    check(
        run(
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            &|_| DMatrix::zeros(0, 0),
            &|_| DVector::zeros(0),
            1.0,
        ),
        "the mass matrix has size 0×0, expected at least 1×1",
    );
    let solve1 = |times: &[f64], o: &PerturbationOptions| {
        solve_matrices(
            &m1(1.0),
            &m1(1.0),
            &|_| m1(0.0),
            &|_| v1(0.0),
            &v1(0.0),
            &v1(0.0),
            times,
            o,
        )
        .map(|_| ())
    };
    let d = PerturbationOptions::default;
    check(solve1(&[], &d()), "no output times");
    check(solve1(&[0.0, 2.0, 1.0], &d()), "times[2] = 1 is before");
    check(solve1(&[0.0, f64::NAN], &d()), "not finite");
    check(
        solve1(&[0.0, 1.0], &PerturbationOptions { tol: 0.0, ..d() }),
        "tol",
    );
    check(
        solve1(
            &[0.0, 1.0],
            &PerturbationOptions {
                steps_per_period: 2,
                ..d()
            },
        ),
        "steps_per_period",
    );
    check(
        solve1(
            &[0.0, 1.0],
            &PerturbationOptions {
                max_step: Some(-1.0),
                ..d()
            },
        ),
        "max_step",
    );
    check(
        solve1(
            &[0.0, 1e9],
            &PerturbationOptions {
                max_grid_points: 1000,
                scheme: Scheme::Grid,
                ..d()
            },
        ),
        "max_grid_points",
    );
    check(
        solve1(&[0.0, 1.0], &PerturbationOptions { degree: 4, ..d() }),
        "invalid degree = 4",
    );
    check(
        solve1(
            &[0.0, 1.0],
            &PerturbationOptions {
                max_panels: 0,
                ..d()
            },
        ),
        "invalid max_panels = 0",
    );
    let nan_q0 = solve_matrices(
        &m1(1.0),
        &m1(1.0),
        &|_| m1(0.0),
        &|_| v1(0.0),
        &v1(f64::NAN),
        &v1(0.0),
        &[0.0, 1.0],
        &d(),
    );
    check(nan_q0.map(|_| ()), "q0[0] is not finite");
}

/// A model that does not offer the linear parametric form.
struct Nonlinear;

impl Dynamics<1, 0> for Nonlinear {
    const COORDINATES: [&'static str; 1] = ["x"];
    const PRESCRIBED: [&'static str; 0] = [];
    fn mass(&self, _t: f64, _q: &Vector1<f64>, _p: &Prescribed<0>) -> SMatrix<f64, 1, 1> {
        SMatrix::<f64, 1, 1>::new(1.0)
    }
    fn rhs(
        &self,
        _t: f64,
        q: &Vector1<f64>,
        _qd: &Vector1<f64>,
        _p: &Prescribed<0>,
    ) -> Vector1<f64> {
        Vector1::new(-q[0].powi(3))
    }
    fn energy(
        &self,
        _t: f64,
        q: &Vector1<f64>,
        qd: &Vector1<f64>,
        _p: &Prescribed<0>,
    ) -> (f64, f64) {
        (0.5 * qd[0] * qd[0], 0.25 * q[0].powi(4))
    }
}

#[test]
fn a_model_not_in_linear_parametric_form_is_refused() {
    let still = |_t: f64| Prescribed::<0>::zero();
    let _: &dyn Prescription<0> = &still;
    let err = solve_dynamics(
        &Nonlinear,
        &still,
        &Vector1::new(0.1),
        &Vector1::zeros(),
        &[0.0, 1.0],
        &PerturbationOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, PerturbationError::NotLinearParametric(_)),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("M q̈ + K0 q + K(t) q = f(t)"),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// The Chebyshev scheme: each order exact, panels independent of the highest frequency.

/// `q̈ + ω² q = −κ q` from `q = 1` at rest (exactly `cos(√(ω² + κ) t)`), by the series.
fn shifted_oscillator(
    w: f64,
    kappa: f64,
    times: &[f64],
    options: &PerturbationOptions,
) -> flexdyn_runtime::perturbation::PerturbationSolution<DVector<f64>> {
    solve_matrices(
        &m1(1.0),
        &m1(w * w),
        &|_| m1(kappa),
        &|_| v1(0.0),
        &v1(1.0),
        &v1(0.0),
        times,
        options,
    )
    .unwrap()
}

#[test]
fn constant_parametric_stiffness_each_order_is_the_exact_frequency_shift_term() {
    // q̈ + ω² q = −κ q, q(0) = 1: q = cos(√(ω² + κ) t). Its expansion in κ gives each term
    // exactly: p0 = cos ωt, p1 = −κ t sin ωt / 2ω, p2 = κ² (t sin ωt / ω − t² cos ωt) / 8ω².
    // The scheme integrates these secular (polynomial × cosine) terms in closed form.
    let (w, kappa) = (3.0_f64, 0.3_f64);
    let times = linspace(0.0, 20.0, 81);
    let exact = |k: usize, t: f64| {
        let (s, c) = (w * t).sin_cos();
        match k {
            0 => c,
            1 => -kappa * t * s / (2.0 * w),
            2 => kappa * kappa * (t * s / w - t * t * c) / (8.0 * w * w),
            _ => unreachable!(),
        }
    };
    let at_order = |k: usize| {
        let options = PerturbationOptions {
            fixed_order: Some(k),
            ..PerturbationOptions::default()
        };
        shifted_oscillator(w, kappa, &times, &options)
    };
    let sols: Vec<_> = (0..=2).map(at_order).collect();
    for k in 0..=2 {
        let err = times
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let term = sols[k].q[i][0] - if k > 0 { sols[k - 1].q[i][0] } else { 0.0 };
                (term - exact(k, t)).abs()
            })
            .fold(0.0, f64::max);
        let size = times.iter().map(|&t| exact(k, t).abs()).fold(0.0, f64::max);
        println!("order {k}: max |term − exact| = {err:.2e} (term size {size:.2e})");
        assert!(err < 1e-12 * size.max(1.0), "order {k}: {err:e}");
    }
    // The automatic series meets the exact solution to its tolerance.
    let options = PerturbationOptions {
        tol: 1e-10,
        ..PerturbationOptions::default()
    };
    let sol = shifted_oscillator(w, kappa, &times, &options);
    let shifted = (w * w + kappa).sqrt();
    let err = times
        .iter()
        .zip(&sol.q)
        .map(|(&t, q)| (q[0] - (shifted * t).cos()).abs())
        .fold(0.0, f64::max);
    let err_v = times
        .iter()
        .zip(&sol.qd)
        .map(|(&t, v)| (v[0] + shifted * (shifted * t).sin()).abs())
        .fold(0.0, f64::max);
    println!(
        "automatic: order {}, terms {:?}, error q {err:.2e}, q̇ {err_v:.2e}",
        sol.order, sol.terms
    );
    assert!(err < 1e-9 && err_v < 1e-9 * shifted, "{err:e} {err_v:e}");
}

/// The bound on the next order (Duhamel's integral) against that order, computed: it must
/// bound it, and where the forcing is resonant (a constant `K`, whose order 1 is the secular
/// `−κ t sin ωt / 2ω`) it is within a small factor of it. And when the bound stops the series
/// at order 0, the answer is still within the tolerance of the exact one.
#[test]
fn the_next_order_bound_bounds_the_next_order() {
    let (w, kappa) = (3.0_f64, 0.3_f64);
    let times = linspace(0.0, 20.0, 81);
    let solve_k = |kappa: f64, fixed: Option<usize>, tol: f64| {
        let options = PerturbationOptions {
            fixed_order: fixed,
            tol,
            ..PerturbationOptions::default()
        };
        shifted_oscillator(w, kappa, &times, &options)
    };
    for k in 0..4 {
        let this = solve_k(kappa, Some(k), 1e-8);
        let next = solve_k(kappa, Some(k + 1), 1e-8);
        let bound = this.next_order_bound.unwrap();
        let size = next.terms[k + 1];
        println!("order {}: bound {bound:.3e}, size {size:.3e}", k + 1);
        assert!(size <= bound, "order {}: {size:e} > {bound:e}", k + 1);
    }
    // Order 1 exactly: max |κ t sin ωt / 2ω| ≈ κ T / 2ω = 1.0; the bound is κ T / ω = 2.0.
    let b1 = solve_k(kappa, Some(0), 1e-8).next_order_bound.unwrap();
    assert!((b1 - kappa * 20.0 / w).abs() < 1e-9 * b1, "{b1}");
    // A weak perturbation: the bound (κ T / ω = 6.7e-9) is below tol, so order 0 alone is
    // summed and its error, against cos(√(ω² + κ) t), is within the tolerance.
    let weak = 1e-9;
    let sol = solve_k(weak, None, 1e-8);
    assert_eq!(sol.order, 0);
    assert_eq!(sol.truncation, sol.next_order_bound.unwrap());
    let shifted = (w * w + weak).sqrt();
    let err = times
        .iter()
        .zip(&sol.q)
        .map(|(&t, q)| (q[0] - (shifted * t).cos()).abs())
        .fold(0.0, f64::max);
    println!(
        "weak: error {err:.2e}, truncation estimate {:.2e}",
        sol.truncation
    );
    assert!(err <= sol.truncation && err <= 1e-8, "{err:e}");
}

/// Three independent chains of 4 modes (500, 1000, 1500 rad/s and `top`), a slow forcing
/// and a slow parametric stiffness; as a `Dynamics` model for Dop853.
struct Chains {
    m: SMatrix<f64, 12, 12>,
    k0: SMatrix<f64, 12, 12>,
    b: SMatrix<f64, 12, 12>,
}

impl Chains {
    fn new(top: f64) -> Self {
        let r = 4;
        let mut m = SMatrix::<f64, 12, 12>::zeros();
        let mut k0 = m;
        let mut b = m;
        for c in 0..3 {
            for i in 0..r {
                for j in 0..r {
                    let (gi, gj) = (c * r + i, c * r + j);
                    let near = if i == j {
                        1.0
                    } else {
                        0.1 / (1.0 + (i + j) as f64)
                    };
                    m[(gi, gj)] = near * (1.0 + 0.1 * c as f64);
                    let wi = if i + 1 == r {
                        top
                    } else {
                        500.0 * (i + 1) as f64
                    };
                    k0[(gi, gj)] = if i == j { wi * wi } else { 0.0 };
                    b[(gi, gj)] = 5e3 / (1.0 + (i as f64 - j as f64).abs());
                }
            }
        }
        Chains { m, k0, b }
    }
    fn kt(&self, t: f64) -> SMatrix<f64, 12, 12> {
        self.b * (1.0 + (40.0 * t).sin())
    }
    fn f(t: f64) -> SVector<f64, 12> {
        SVector::from_fn(|i, _| {
            (1.0 + i as f64).recip() * (1.0 - (2.0 * std::f64::consts::PI * t / 0.1).cos())
        })
    }
    /// The perturbation series from rest.
    fn series(
        &self,
        times: &[f64],
        options: &PerturbationOptions,
    ) -> flexdyn_runtime::perturbation::PerturbationSolution<DVector<f64>> {
        let to_d = |m: SMatrix<f64, 12, 12>| DMatrix::from_column_slice(12, 12, m.as_slice());
        solve_matrices(
            &to_d(self.m),
            &to_d(self.k0),
            &|t| to_d(self.kt(t)),
            &|t| DVector::from_column_slice(Chains::f(t).as_slice()),
            &DVector::zeros(12),
            &DVector::zeros(12),
            times,
            options,
        )
        .unwrap()
    }
}

impl Dynamics<12, 0> for Chains {
    const COORDINATES: [&'static str; 12] = ["q"; 12];
    const PRESCRIBED: [&'static str; 0] = [];
    fn mass(&self, _t: f64, _q: &SVector<f64, 12>, _p: &Prescribed<0>) -> SMatrix<f64, 12, 12> {
        self.m
    }
    fn rhs(
        &self,
        t: f64,
        q: &SVector<f64, 12>,
        _qd: &SVector<f64, 12>,
        _p: &Prescribed<0>,
    ) -> SVector<f64, 12> {
        Self::f(t) - self.k0 * q - self.kt(t) * q
    }
    fn energy(
        &self,
        _t: f64,
        q: &SVector<f64, 12>,
        qd: &SVector<f64, 12>,
        _p: &Prescribed<0>,
    ) -> (f64, f64) {
        (0.5 * qd.dot(&(self.m * qd)), 0.5 * q.dot(&(self.k0 * q)))
    }
}

/// Pruning leaves out forcing pairs whose effect is bounded below a share of the tolerance:
/// the answer with it and without it differ by no more than the bound it reports, which is
/// within a fifth of the tolerance, and it does leave some out.
#[test]
fn pruning_small_forcing_pairs_costs_no_more_than_its_bound() {
    let times = linspace(0.0, 0.1, 51);
    let sys = Chains::new(1.0e5);
    let run = |prune: bool, tol: f64| {
        let options = PerturbationOptions {
            tol,
            prune,
            ..PerturbationOptions::default()
        };
        sys.series(&times, &options)
    };
    for tol in [1e-4, 1e-6, 1e-9] {
        let (on, off) = (run(true, tol), run(false, tol));
        assert_eq!(off.pruned, 0.0);
        assert_eq!((on.order, on.grid_points), (off.order, off.grid_points));
        let diff =
            on.q.iter()
                .zip(&off.q)
                .map(|(a, b)| (a - b).amax())
                .fold(0.0, f64::max);
        println!(
            "tol {tol:e}: order {}, pruned bound {:.2e}, |q(pruned) − q| = {diff:.2e} \
             ({:.2e} of the solution)",
            on.order,
            on.pruned,
            diff / on.scale
        );
        assert!(on.pruned > 0.0, "nothing pruned at tol {tol:e}");
        assert!(diff <= on.pruned, "{diff:e} > {:e}", on.pruned);
        assert!(on.pruned <= 0.2 * tol * on.scale, "{:e}", on.pruned);
    }
}

#[test]
fn chains_match_dop853_and_their_panels_do_not_grow_with_the_highest_frequency() {
    let times = linspace(0.0, 0.1, 51);
    let mut panels = Vec::new();
    for top in [2.0e3, 1.0e5] {
        let sys = Chains::new(top);
        let options = PerturbationOptions {
            tol: 1e-9,
            ..PerturbationOptions::default()
        };
        let sol = sys.series(&times, &options);
        let z = SVector::<f64, 12>::zeros();
        let still = |_t: f64| Prescribed::<0>::zero();
        let reference = simulate(
            &sys,
            &still,
            &z,
            &z,
            &times,
            Method::Dop853,
            flexdyn_runtime::ode::Tolerances::new(1e-13, 1e-20),
        )
        .unwrap();
        let peak = reference.q.iter().map(|q| q.amax()).fold(0.0, f64::max);
        let err = sol
            .q
            .iter()
            .zip(&reference.q)
            .map(|(a, b)| (0..12).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
            .fold(0.0, f64::max);
        println!(
            "ω_max = {top:.0e}: {} panel nodes, order {}, ε = {:.3e}, error {:.2e} of the peak \
             ({peak:.2e}), interpolation bound {:.2e}",
            sol.grid_points,
            sol.order,
            sol.epsilon,
            err / peak,
            sol.interpolation / sol.scale
        );
        assert!(err < 1e-9 * peak, "ω_max {top}: {:e}", err / peak);
        panels.push(sol.grid_points);
    }
    assert_eq!(
        panels[0], panels[1],
        "the panels should not depend on ω_max"
    );
}

/// One block of ten modes (100 … 10 000 rad/s) whose `K(t) = ε (B cos 30t + C t/T)` is a
/// combination of two constant matrices, not one factor times one: the Chebyshev scheme's
/// general path. Ten fast modes make order 1 take the product over its few non-zero
/// amplitudes and the later orders the dense one; both must agree with Dop853.
struct TenModes {
    m: SMatrix<f64, 10, 10>,
    k0: SMatrix<f64, 10, 10>,
    b: SMatrix<f64, 10, 10>,
    c: SMatrix<f64, 10, 10>,
}

impl TenModes {
    const T: f64 = 0.05;
    fn new() -> Self {
        let m = SMatrix::<f64, 10, 10>::from_fn(|i, j| {
            if i == j {
                1.0
            } else {
                0.05 / (1.0 + (i + j) as f64)
            }
        });
        let k0 = SMatrix::<f64, 10, 10>::from_fn(|i, j| {
            if i == j {
                (100.0 * ((i + 1) * (i + 1)) as f64).powi(2)
            } else {
                0.0
            }
        });
        // Symmetric, of the size of the first mode's stiffness.
        let b = SMatrix::<f64, 10, 10>::from_fn(|i, j| 1e4 / (1.0 + (i as f64 - j as f64).abs()));
        let c = SMatrix::<f64, 10, 10>::from_fn(|i, j| 1e4 * ((i + j) % 3) as f64 - 5e3);
        TenModes { m, k0, b, c }
    }
    fn kt(&self, t: f64) -> SMatrix<f64, 10, 10> {
        (self.b * (30.0 * t).cos() + self.c * (t / Self::T)) * 0.02
    }
    fn f(t: f64) -> SVector<f64, 10> {
        SVector::from_fn(|i, _| (1.0 + i as f64).recip() * (1.0 - (60.0 * t).cos()))
    }
}

impl Dynamics<10, 0> for TenModes {
    const COORDINATES: [&'static str; 10] = ["q"; 10];
    const PRESCRIBED: [&'static str; 0] = [];
    fn mass(&self, _t: f64, _q: &SVector<f64, 10>, _p: &Prescribed<0>) -> SMatrix<f64, 10, 10> {
        self.m
    }
    fn rhs(
        &self,
        t: f64,
        q: &SVector<f64, 10>,
        _qd: &SVector<f64, 10>,
        _p: &Prescribed<0>,
    ) -> SVector<f64, 10> {
        Self::f(t) - self.k0 * q - self.kt(t) * q
    }
    fn energy(
        &self,
        _t: f64,
        q: &SVector<f64, 10>,
        qd: &SVector<f64, 10>,
        _p: &Prescribed<0>,
    ) -> (f64, f64) {
        (0.5 * qd.dot(&(self.m * qd)), 0.5 * q.dot(&(self.k0 * q)))
    }
}

#[test]
fn a_parametric_stiffness_of_two_time_functions_matches_dop853() {
    let sys = TenModes::new();
    let times = linspace(0.0, TenModes::T, 26);
    let to_d = |m: SMatrix<f64, 10, 10>| DMatrix::from_column_slice(10, 10, m.as_slice());
    let q0 = DVector::from_fn(10, |i, _| 1e-6 * (i as f64 - 4.5));
    let sol = solve_matrices(
        &to_d(sys.m),
        &to_d(sys.k0),
        &|t| to_d(sys.kt(t)),
        &|t| DVector::from_column_slice(TenModes::f(t).as_slice()),
        &q0,
        &DVector::zeros(10),
        &times,
        &PerturbationOptions {
            tol: 1e-10,
            ..PerturbationOptions::default()
        },
    )
    .unwrap();
    let z = SVector::<f64, 10>::zeros();
    let still = |_t: f64| Prescribed::<0>::zero();
    let reference = simulate(
        &sys,
        &still,
        &SVector::from_column_slice(q0.as_slice()),
        &z,
        &times,
        Method::Dop853,
        flexdyn_runtime::ode::Tolerances::new(1e-13, 1e-22),
    )
    .unwrap();
    let peak = reference.q.iter().map(|q| q.amax()).fold(0.0, f64::max);
    let err = sol
        .q
        .iter()
        .zip(&reference.q)
        .map(|(a, b)| (0..10).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    // ε against its definition at the output times: the reported bound holds it from above
    // (the output times are not the nodes, so this is a check of size, not of the bound).
    let chol = to_d(sys.m).cholesky().unwrap();
    let l_inv = chol.l().try_inverse().unwrap();
    let k0_hat = &l_inv * to_d(sys.k0) * l_inv.transpose();
    let eig = k0_hat.clone().symmetric_eigen();
    let omega_inv = DMatrix::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.sqrt()));
    let phi = l_inv.transpose() * &eig.eigenvectors;
    let exact = times
        .iter()
        .map(|&t| {
            let s = &omega_inv * phi.transpose() * to_d(sys.kt(t)) * &phi * &omega_inv;
            s.symmetric_eigenvalues().amax()
        })
        .fold(0.0, f64::max);
    println!(
        "ten modes, K(t) of two functions: order {}, terms {:?}, ε {:.3e} (max at the outputs \
         {exact:.3e}), error {:.2e} of the peak, interpolation bound {:.2e}",
        sol.order,
        sol.terms,
        sol.epsilon,
        err / peak,
        sol.interpolation / sol.scale
    );
    assert!(sol.order >= 2, "order {}", sol.order);
    assert!(err < 1e-10 * peak, "{:e}", err / peak);
    assert!(
        sol.epsilon >= 0.9 * exact && sol.epsilon < 3.0 * exact,
        "ε {} against {exact}",
        sol.epsilon
    );
}
