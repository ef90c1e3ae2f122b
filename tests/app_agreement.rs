//! Agreement of the solvers on the paper's default simulation, convergence of the midpoint
//! deflection with the tolerance, and the mass matrix of every model.
//!
//! The references are independent: Dop853 (ode_solvers' 8th-order Dormand–Prince) checks
//! flexdyn's RKF45, and the perturbation series (each order in closed form in the modal basis,
//! no time stepping of the ODE) checks both.

mod support;

use flexdyn::app::sim::{self, Run};
use flexdyn::app::{Config, SolverKind};
use flexdyn::runtime::nalgebra::{DMatrix, SVector};
use support::default_run;

fn run(solver: SolverKind, rtol: f64, atol: f64) -> Run {
    default_run(solver, rtol, atol).unwrap()
}

/// The reference: Dop853 at rtol 1e-12, computed once for all tests of this file.
fn reference() -> &'static Run {
    static REF: std::sync::OnceLock<Run> = std::sync::OnceLock::new();
    REF.get_or_init(|| run(SolverKind::Dop853, 1e-12, 1e-18))
}

/// Largest difference of the midpoint deflections of all three links, relative to the
/// largest deflection of `reference`.
fn rel_diff(a: &Run, reference: &Run) -> f64 {
    let mut worst = 0.0_f64;
    let mut peak = 0.0_f64;
    for i in 0..3 {
        for (x, y) in a.w_mid[i].iter().zip(&reference.w_mid[i]) {
            worst = worst.max((x - y).abs());
            peak = peak.max(y.abs());
        }
    }
    worst / peak
}

#[test]
fn rkf45_dop853_and_perturbation_agree_on_the_default_simulation() {
    let dop = reference();
    let rk = run(SolverKind::Rkf45, 1e-10, 1e-18);
    let pt = run(SolverKind::Perturbation, 1e-10, 1e-18);
    // The motion deflects the links: a test of agreement on zero would prove nothing.
    let peak = dop.max_w_mid().into_iter().fold(0.0, f64::max);
    assert!(peak > 1e-9, "peak midpoint deflection {peak:e} m");
    // RKF45 at rtol 1e-10 against Dop853 at 1e-12. Measured: 2.3e-11 of the peak (the
    // global error of a 4(5) pair run at rtol 1e-10 over ~20 periods of the fastest mode);
    // the bound leaves a factor of 40.
    let e_rk = rel_diff(&rk, dop);
    let e_pt = rel_diff(&pt, dop);
    eprintln!("RKF45 vs Dop853: {e_rk:e}; perturbation vs Dop853: {e_pt:e} (of the peak)");
    assert!(e_rk < 1e-9, "RKF45 vs Dop853: {e_rk:e}");
    // The perturbation series, asked for 1e-10, must be within 1e-10 of the peak (its error
    // is the truncation of the series and the interpolation of the forcing by Chebyshev
    // panels, both controlled). Measured: 8.4e-13.
    assert!(e_pt < 1e-10, "perturbation vs Dop853: {e_pt:e}");
    let info = pt.series.as_ref().unwrap();
    assert!(info.epsilon.is_finite() && info.orders >= 1, "{info:?}");
}

#[test]
fn midpoint_deflection_converges_as_the_tolerance_tightens() {
    let reference = reference();
    let errs: Vec<f64> = [1e-4, 1e-6, 1e-8, 1e-10]
        .iter()
        .map(|&r| rel_diff(&run(SolverKind::Rkf45, r, 1e-18), reference))
        .collect();
    eprintln!("RKF45 error vs Dop853 at rtol 1e-4, 1e-6, 1e-8, 1e-10: {errs:?}");
    for w in errs.windows(2) {
        assert!(w[1] < w[0], "errors must fall as rtol tightens: {errs:?}");
    }
    // Measured: 1.3e-5, 1.7e-7, 1.9e-9, 2.3e-11 — the global error follows rtol with a
    // factor of about 0.1–0.2. Each tightening by 100 must buy at least a factor of 30.
    for w in errs.windows(2) {
        assert!(w[1] < w[0] / 30.0, "{errs:?}");
    }
    assert!(errs[3] < 1e-9, "{errs:?}");
}

fn check_mass<const N: usize, const P: usize, M: flexdyn::runtime::GeneratedModel<N, P>>() {
    let kind = sim::kind_of::<N, P, M>().unwrap();
    let cfg = Config::defaults(kind).unwrap();
    let (model, _) = sim::build_model::<N, P, M>(&cfg, &std::collections::BTreeMap::new()).unwrap();
    let drive = sim::drive(&cfg).unwrap();
    for k in 0..=10 {
        let t = 1e-4 * k as f64;
        let p = sim::prescribed_at::<N, P, M>(&drive, kind, t).unwrap();
        // A deterministic spread of states of deflection size (micrometres).
        let q = SVector::<f64, N>::from_fn(|i, _| 1e-6 * ((i * 7 + k * 3) as f64).sin());
        let m = model.mass(t, &q, &p);
        let scale = m.amax();
        let asym = (m - m.transpose()).amax();
        assert!(
            asym <= 1e-14 * scale,
            "{}: asymmetry {asym:e} at t = {t}",
            kind
        );
        let eig = DMatrix::from_column_slice(N, N, m.as_slice()).symmetric_eigenvalues();
        let min = eig.min();
        assert!(
            min > 0.0,
            "{}: smallest eigenvalue {min:e} at t = {t}",
            kind
        );
        assert!(m.cholesky().is_some(), "{}", kind);
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_for_every_model() {
    macro_rules! check {
        ($($m:ident => $toml:literal $(: $kind:ident)?),*) => {
            $(check_mass::<{ flexdyn::models::$m::N }, { flexdyn::models::$m::P }, flexdyn::models::$m::Model>();)*
        };
    }
    flexdyn::models::with_configured_models!(check);
}
