//! Numeric faults below the command line: a generated model with a non-positive-definite
//! constant mass, a non-finite state handed to the integrator, and a perturbation series that
//! cannot converge. Each is a typed error that says what and where.

use std::collections::BTreeMap;

use flexdyn::app::sim::{build_model, prescribed_at};
use flexdyn::app::{AppError, Config, ModelError, ModelKind};
use flexdyn::models::compliant_3rpr as m;
use flexdyn_runtime::DynamicsError;
use flexdyn_runtime::nalgebra::{DMatrix, DVector, SVector};
use flexdyn_runtime::ode::{Method, OdeError, Tolerances};
use flexdyn_runtime::perturbation::{PerturbationError, PerturbationOptions, solve_matrices};

fn defaults() -> Config {
    Config::defaults(ModelKind::TIMOSHENKO).unwrap()
}

#[test]
fn model_new_rejects_a_non_spd_constant_mass() {
    let cfg = defaults();
    let (_, shapes) = build_model::<{ m::N }, { m::P }, m::Model>(&cfg, &BTreeMap::new()).unwrap();
    let mut params = cfg.model_params().unwrap();
    // A negative line density (config validation forbids a negative `link.rho`; here the
    // generated constructor is handed one directly).
    params.insert("rho1", -params["rho1"]);
    params.insert("rhoI", -params["rhoI"]);
    let p = m::Params::from_lookup(|n| params.get(n).copied()).unwrap();
    let i = m::Integrals::compute(&p, &shapes).unwrap();
    match m::Model::new(p, i) {
        Err(e @ DynamicsError::ConstantMassNotPositiveDefinite) => {
            assert!(e.to_string().contains("densities"), "{e}");
        }
        Err(other) => panic!("expected ConstantMassNotPositiveDefinite, got {other:?}"),
        Ok(_) => panic!("a negative-density model was accepted"),
    }
    // The same through the application layer: a typed AppError naming the model.
    let bad = BTreeMap::from([("rho1", -1.0), ("rhoI", -1.0)]);
    match build_model::<{ m::N }, { m::P }, m::Model>(&cfg, &bad) {
        // The runtime's own error, kept typed through the application layer.
        Err(
            e @ AppError::Model {
                model: ModelKind::TIMOSHENKO,
                error: ModelError::Dynamics(DynamicsError::ConstantMassNotPositiveDefinite),
            },
        ) => {
            let text = e.to_string();
            assert!(
                text.starts_with("compliant_3rpr: ")
                    && text.contains("not symmetric positive definite"),
                "{text}"
            );
        }
        Err(other) => panic!("expected AppError::Model, got {other}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn a_non_finite_state_is_reported_with_time_and_coordinate() {
    let cfg = defaults();
    let (model, _) = build_model::<{ m::N }, { m::P }, m::Model>(&cfg, &BTreeMap::new()).unwrap();
    let drive = flexdyn::app::sim::drive(&cfg).unwrap();
    let prescription = |t: f64| {
        prescribed_at::<{ m::N }, { m::P }, m::Model>(&drive, ModelKind::TIMOSHENKO, t).unwrap()
    };
    let mut q0 = SVector::<f64, { m::N }>::zeros();
    q0[4] = f64::NAN;
    let times = [0.0, 1e-4];
    let err = flexdyn_runtime::ode::simulate(
        &model,
        &prescription,
        &q0,
        &SVector::zeros(),
        &times,
        Method::Rkf45,
        Tolerances::new(1e-8, 1e-14),
    )
    .unwrap_err();
    let text = err.to_string();
    assert!(!matches!(err, OdeError::StepSizeUnderflow { .. }), "{text}");
    assert!(text.contains("not finite"), "{text}");
    assert!(text.contains("t = 0"), "{text}");
    // Before the fix this said only "state component 4".
    let name = <m::Model as flexdyn_runtime::Dynamics<{ m::N }, { m::P }>>::COORDINATES[4];
    assert!(
        text.contains(&format!("the initial q[{name}] = NaN")),
        "{text}"
    );
}

#[test]
fn a_large_epsilon_series_does_not_converge_and_says_so() {
    // M = I, K0 = I, K(t) = 3 cos(1.45 t) I over 40 s: ε = 3, far outside the series' reach.
    let one = DMatrix::<f64>::identity(2, 2);
    let err = solve_matrices(
        &one,
        &one,
        &|t| DMatrix::identity(2, 2) * (3.0 * (1.45 * t).cos()),
        &|_| DVector::from_element(2, 1.0),
        &DVector::zeros(2),
        &DVector::zeros(2),
        &(0..=40).map(f64::from).collect::<Vec<_>>(),
        &PerturbationOptions::default(),
    )
    .unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, PerturbationError::NotConverged { .. }),
        "{text}"
    );
    assert!(text.contains("did not converge"), "{text}");
    assert!(text.contains("ε = 3.000e0"), "{text}");
    assert!(text.contains("use RKF45"), "{text}");
}

#[test]
fn a_failed_solve_keeps_the_runtimes_error_and_its_time() {
    // Tolerances far below f64 resolution: the step underflows at the start. The application
    // wraps the runtime's OdeError whole, with its time and step, and the method it came from.
    let mut cfg = defaults();
    cfg.set_value("solver.rtol", 1e-30).unwrap();
    cfg.set_value("solver.atol", 1e-300).unwrap();
    cfg.set_value("solver.samples", 11.0).unwrap();
    let settings = flexdyn::app::sim::Settings::from_config(&cfg);
    match flexdyn::app::sim::simulate(&cfg, &settings) {
        Err(
            e @ AppError::Model {
                model: ModelKind::TIMOSHENKO,
                error:
                    ModelError::Ode {
                        method: Method::Rkf45,
                        error: OdeError::StepSizeUnderflow { t, h, h_min },
                    },
            },
        ) => {
            assert_eq!(t, 0.0);
            assert!(h < h_min && h > 0.0, "h = {h:e}, h_min = {h_min:e}");
            let text = e.to_string();
            assert!(
                text.starts_with("compliant_3rpr: RKF45: step size underflow at t = 0 s"),
                "{text}"
            );
        }
        Err(other) => panic!("expected a typed step size underflow, got {other:?}"),
        Ok(_) => panic!("a solve at rtol 1e-30 succeeded"),
    }
}
