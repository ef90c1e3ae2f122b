//! The implicit integrators through the app on the default 3-RPR Timoshenko simulation: each
//! meets the tolerance it was given against an independent solve, Dop853 at rtol 1e-13
//! (midpoint deflections of the three links, relative to the peak), and reports its
//! statistics in the JSON summary.

mod support;

use flexdyn::app::sim::{Run, Settings};
use flexdyn::app::{Config, ModelKind, SolverKind};
use support::default_run;

fn run(solver: SolverKind, rtol: f64, atol: f64) -> Run {
    default_run(solver, rtol, atol).unwrap_or_else(|e| panic!("{solver}: {e}"))
}

/// Largest difference of the midpoint deflections over the largest deflection of `reference`.
fn rel_diff(a: &Run, reference: &Run) -> f64 {
    let (mut worst, mut peak) = (0.0_f64, 0.0_f64);
    for i in 0..3 {
        for (x, y) in a.w_mid[i].iter().zip(&reference.w_mid[i]) {
            worst = worst.max((x - y).abs());
            peak = peak.max(y.abs());
        }
    }
    worst / peak
}

#[test]
fn generalized_alpha_bdf_and_esdirk34_meet_their_tolerance_on_the_timoshenko_stage() {
    let reference = run(SolverKind::Dop853, 1e-13, 1e-20);
    let peak = reference.max_w_mid().into_iter().fold(0.0, f64::max);
    assert!(peak > 1e-9, "peak midpoint deflection {peak:e} m");
    for (solver, rtol) in [
        (SolverKind::GeneralizedAlpha, 1e-4),
        (SolverKind::GeneralizedAlpha, 1e-6),
        (SolverKind::Bdf, 1e-4),
        (SolverKind::Bdf, 1e-6),
        (SolverKind::Esdirk34, 1e-4),
        (SolverKind::Esdirk34, 1e-6),
    ] {
        // atol = rtol × 1e-6 m: the deflections are about 1e-6 m, so both tolerances
        // bound the same relative error.
        let r = run(solver, rtol, rtol * 1e-6);
        let err = rel_diff(&r, &reference);
        let s = r.stats.unwrap();
        eprintln!("{solver} rtol {rtol:e}: error {err:.2e} of the peak, {s:?}");
        assert!(err < rtol, "{solver} rtol {rtol:e}: {err:e}");
        assert!(s.newton_iterations > 0 && s.factorizations > 0 && s.jacobian_evaluations > 0);
        let json = r.summary();
        let stats = &json["solver_statistics"];
        assert_eq!(stats["newton_iterations"], s.newton_iterations);
        assert_eq!(stats["jacobian_evaluations"], s.jacobian_evaluations);
        assert_eq!(stats["factorizations"], s.factorizations);
        assert_eq!(json["solver"], solver.name());
    }
}

#[test]
fn rho_inf_out_of_range_is_refused_with_its_range() {
    let mut cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let e = cfg.set("solver.rho_inf=1.5").unwrap_err().to_string();
    assert!(e.contains("solver.rho_inf"), "{e}");
    cfg.set("solver.rho_inf=0.5").unwrap();
    assert_eq!(Settings::from_config(&cfg).rho_inf, 0.5);
}
