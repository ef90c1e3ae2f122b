//! diffsol's BDF and ESDIRK34 on flexdyn models: exact solutions, a nonlinear reference, and
//! their statistics.

mod support;

use flexdyn_runtime::dynamics::Prescribed;
use flexdyn_runtime::nalgebra::{Vector1, Vector2};
use flexdyn_runtime::ode::{
    DiffsolMethod, DiffsolOptions, Method, OdeError, Tolerance, Tolerances, diffsol_simulate,
    simulate,
};
use support::{BaseExcited, CartPendulum, base_motion, times};

#[test]
fn bdf_and_esdirk34_match_the_exact_base_excited_response() {
    let sys = BaseExcited::new();
    let ts = times(201, 4.0);
    for method in [DiffsolMethod::Bdf, DiffsolMethod::Esdirk34] {
        for rtol in [1e-5, 1e-8] {
            let opts = DiffsolOptions {
                tolerances: Tolerances::new(rtol, rtol * 1e-3),
                ..DiffsolOptions::default()
            };
            let sol = diffsol_simulate(
                &sys,
                &base_motion,
                &Vector1::zeros(),
                &Vector1::zeros(),
                &ts,
                method,
                &opts,
            )
            .unwrap();
            let err = ts
                .iter()
                .enumerate()
                .map(|(i, &t)| (sol.q[i][0] - sys.exact(t).0).abs())
                .fold(0.0, f64::max)
                / sys.peak();
            let s = sol.stats;
            println!("{method:?} rtol {rtol:e}: error/peak {err:.2e}, {s:?}");
            // BDF lands below the tolerance, ESDIRK34 within a few times it (the calibration of
            // DIFFSOL_TOLERANCE_FACTOR).
            let allowed = if method == DiffsolMethod::Bdf {
                1.0
            } else {
                10.0
            };
            assert!(err < allowed * rtol, "{method:?} rtol {rtol:e}: {err:e}");
            assert!(
                err > 1e-4 * rtol,
                "{method:?}: suspiciously small error {err:e}"
            );
            assert!(s.accepted > 0 && s.newton_iterations > 0 && s.factorizations > 0);
            assert!(s.jacobian_evaluations > 0 && s.evaluations > s.accepted);
        }
    }
}

#[test]
fn bdf_and_esdirk34_match_dop853_on_the_nonlinear_cart_pendulum() {
    let sys = CartPendulum::new();
    let (q0, qd0) = CartPendulum::START;
    let (q0, qd0) = (Vector2::from(q0), Vector2::from(qd0));
    let ts = times(61, 3.0);
    let zero = |_t: f64| Prescribed::<0>::zero();
    let reference = sys.reference(&ts);
    for method in [Method::Bdf, Method::Esdirk34] {
        let rtol = 1e-7;
        let sol = simulate(
            &sys,
            &zero,
            &q0,
            &qd0,
            &ts,
            method,
            Tolerances::new(rtol, 1e-10),
        )
        .unwrap();
        assert_eq!(sol.method, method);
        let err = CartPendulum::error(&sol.q, &reference);
        println!("{method}: error {err:.2e}, {:?}", sol.stats);
        assert!(err < 10.0 * rtol, "{method}: {err:e}");
    }
}

#[test]
fn per_component_rtol_and_step_budget_are_clear_errors() {
    let sys = BaseExcited::new();
    let opts = DiffsolOptions {
        tolerances: Tolerances {
            rtol: Tolerance::PerComponent(vec![1e-6, 1e-6]),
            atol: Tolerance::Scalar(1e-9),
        },
        ..DiffsolOptions::default()
    };
    let e = diffsol_simulate(
        &sys,
        &base_motion,
        &Vector1::zeros(),
        &Vector1::zeros(),
        &[0.0, 1.0],
        DiffsolMethod::Bdf,
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            OdeError::ScalarToleranceRequired {
                method: Method::Bdf
            }
        ),
        "{e}"
    );
    let opts = DiffsolOptions {
        max_steps: 5,
        ..DiffsolOptions::default()
    };
    let e = diffsol_simulate(
        &sys,
        &base_motion,
        &Vector1::zeros(),
        &Vector1::zeros(),
        &[0.0, 10.0],
        DiffsolMethod::Bdf,
        &opts,
    )
    .unwrap_err();
    assert!(matches!(e, OdeError::TooManySteps { .. }), "{e}");
}
