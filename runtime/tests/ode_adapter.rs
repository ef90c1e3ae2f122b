//! The first-order adapter and `simulate`, on models with exact solutions and failing models.

use flexdyn_runtime::dynamics::{Dynamics, DynamicsError, Prescribed};
use flexdyn_runtime::nalgebra::{Matrix2, SVector, Vector1, Vector2};
mod support;

use flexdyn_runtime::ode::{
    FirstOrder, Method, OdeError, Rkf45Options, Tolerance, Tolerances, rkf45, simulate,
    simulate_with,
};
use support::{BaseExcited, U, base_motion, times};

#[test]
fn every_method_matches_the_exact_base_excited_response() {
    let sys = BaseExcited::new();
    let ts = times(41, 4.0);
    for method in [Method::Rkf45, Method::Dopri5, Method::Dop853] {
        let sol = simulate(
            &sys,
            &base_motion,
            &Vector1::zeros(),
            &Vector1::zeros(),
            &ts,
            method,
            Tolerances::new(1e-10, 1e-14),
        )
        .unwrap();
        assert_eq!(sol.method, method);
        assert_eq!(sol.times, ts);
        let mut worst: f64 = 0.0;
        for (i, &t) in ts.iter().enumerate() {
            let (q, qd) = sys.exact(t);
            worst = worst
                .max((sol.q[i][0] - q).abs() / U)
                .max((sol.qd[i][0] - qd).abs() / (U * 5.0));
        }
        println!(
            "{method}: worst relative error {worst:.2e}, {:?}",
            sol.stats
        );
        assert!(worst < 1e-7, "{method}: {worst:e}");
        assert!(sol.stats.accepted > 0 && sol.stats.evaluations > sol.stats.accepted);
    }
}

/// Two masses with a non-diagonal mass matrix, free vibration: the exact solution is modal.
struct TwoDof {
    m: Matrix2<f64>,
    k: Matrix2<f64>,
}

impl Dynamics<2, 0> for TwoDof {
    const COORDINATES: [&'static str; 2] = ["a", "b"];
    const PRESCRIBED: [&'static str; 0] = [];
    fn mass(&self, _t: f64, _q: &Vector2<f64>, _p: &Prescribed<0>) -> Matrix2<f64> {
        self.m
    }
    fn rhs(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        _qd: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> Vector2<f64> {
        -self.k * q
    }
    fn energy(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> (f64, f64) {
        (0.5 * qd.dot(&(self.m * qd)), 0.5 * q.dot(&(self.k * q)))
    }
}

#[test]
fn non_diagonal_mass_free_vibration_is_modal() {
    let sys = TwoDof {
        m: Matrix2::new(2.0, 0.5, 0.5, 1.0),
        k: Matrix2::new(30.0, -10.0, -10.0, 10.0),
    };
    let q0 = Vector2::new(0.01, -0.02);
    let qd0 = Vector2::new(0.0, 0.1);
    // Exact: with M = L Lᵀ, z = Lᵀ q obeys z̈ = −L⁻¹ K L⁻ᵀ z, a symmetric problem.
    let l = sys.m.cholesky().unwrap().l();
    let li = l.try_inverse().unwrap();
    let a = li * sys.k * li.transpose();
    let eig = a.symmetric_eigen();
    let exact = |t: f64| {
        let z0 = eig.eigenvectors.transpose() * (l.transpose() * q0);
        let v0 = eig.eigenvectors.transpose() * (l.transpose() * qd0);
        let mut z = Vector2::zeros();
        for i in 0..2 {
            let w = eig.eigenvalues[i].sqrt();
            z[i] = z0[i] * (w * t).cos() + v0[i] / w * (w * t).sin();
        }
        li.transpose() * (eig.eigenvectors * z)
    };
    let ts = times(21, 3.0);
    let sol = simulate(
        &sys,
        &|_t: f64| Prescribed::<0>::zero(),
        &q0,
        &qd0,
        &ts,
        Method::Rkf45,
        Tolerances::new(1e-10, 1e-14),
    )
    .unwrap();
    let worst = ts
        .iter()
        .zip(&sol.q)
        .map(|(&t, q)| (q - exact(t)).amax())
        .fold(0.0, f64::max);
    println!("2-DOF worst error {worst:.2e} (amplitude ~0.03)");
    assert!(worst < 1e-9, "{worst:e}");
    // Deterministic: a second run is bit-identical.
    let again = simulate(
        &sys,
        &|_t: f64| Prescribed::<0>::zero(),
        &q0,
        &qd0,
        &ts,
        Method::Rkf45,
        Tolerances::new(1e-10, 1e-14),
    )
    .unwrap();
    assert_eq!(sol, again);
}

#[test]
fn static_and_dynamic_states_give_the_same_run() {
    let sys = BaseExcited::new();
    let ts = times(11, 2.0);
    let opts = Rkf45Options::with_tolerances(1e-9, 1e-13);
    let mut adapter = FirstOrder::<_, _, 1, 1>::new(&sys, &base_motion);
    let y0 = adapter.state(&Vector1::zeros(), &Vector1::zeros());
    assert_eq!(y0.len(), 2);
    let dynamic = rkf45(&mut adapter, 0.0, &y0, &ts, &opts).unwrap();
    let fixed = rkf45(&mut adapter, 0.0, &SVector::<f64, 2>::zeros(), &ts, &opts).unwrap();
    assert!(adapter.error().is_none());
    // The split is the inverse of the state, and refuses a state of the wrong length.
    let (q, qd) = adapter.split(&dynamic.states[5]).unwrap();
    assert_eq!(adapter.state(&q, &qd), dynamic.states[5]);
    assert_eq!(
        adapter.split(&SVector::<f64, 3>::zeros()),
        Err(OdeError::StateLength {
            len: 3,
            expected: 2
        })
    );
    // A state of the wrong length given to the integrator is recorded, not a panic.
    let out = rkf45(&mut adapter, 0.0, &SVector::<f64, 3>::zeros(), &ts, &opts).unwrap();
    assert!(out.stopped_at.is_some());
    assert_eq!(
        adapter.error(),
        Some(OdeError::StateLength {
            len: 3,
            expected: 2
        })
    );
    adapter.clear_error();
    assert!(adapter.error().is_none());
    for (a, b) in dynamic.states.iter().zip(&fixed.states) {
        assert_eq!(a.as_slice(), b.as_slice());
    }
}

#[test]
fn a_failing_mass_is_reported_with_its_time_by_every_method() {
    let sys = BaseExcited {
        fail_after: 0.3,
        ..BaseExcited::new()
    };
    for method in [Method::Rkf45, Method::Dopri5, Method::Dop853] {
        let err = simulate(
            &sys,
            &base_motion,
            &Vector1::zeros(),
            &Vector1::zeros(),
            &times(5, 1.0),
            method,
            Tolerances::new(1e-8, 1e-12),
        )
        .unwrap_err();
        match err {
            OdeError::Dynamics {
                t,
                source: DynamicsError::SingularMass { t: t2 },
            } => {
                assert_eq!(t, t2);
                assert!(t > 0.3 && t < 0.5, "{method}: t = {t}");
            }
            other => panic!("{method}: expected a singular mass, got {other:?}"),
        }
    }
}

#[test]
fn a_non_finite_acceleration_names_the_coordinate() {
    let sys = BaseExcited {
        nan_after: 0.5,
        ..BaseExcited::new()
    };
    for method in [Method::Rkf45, Method::Dopri5, Method::Dop853] {
        let err = simulate(
            &sys,
            &base_motion,
            &Vector1::zeros(),
            &Vector1::zeros(),
            &times(3, 1.0),
            method,
            Tolerances::new(1e-8, 1e-12),
        )
        .unwrap_err();
        let msg = err.to_string();
        match err {
            OdeError::Dynamics {
                t,
                source: DynamicsError::NonFinite { what, .. },
            } => {
                assert!(t > 0.5 && t < 0.7, "{method}: t = {t}");
                assert!(what.contains('x'), "{what}");
                assert!(msg.contains("the acceleration of x"), "{msg}");
            }
            other => panic!("{method}: expected NonFinite, got {other:?}"),
        }
    }
    // A prescription that fails is named too.
    let bad = |t: f64| {
        let mut p = base_motion(t);
        if t > 0.25 {
            p.accel[0] = f64::NAN;
        }
        p
    };
    let err = simulate(
        &BaseExcited::new(),
        &bad,
        &Vector1::zeros(),
        &Vector1::zeros(),
        &times(3, 1.0),
        Method::Rkf45,
        Tolerances::new(1e-8, 1e-12),
    )
    .unwrap_err();
    assert!(err.to_string().contains("prescribed u"), "{err}");
}

#[test]
fn simulate_rejects_bad_input_with_typed_errors() {
    let sys = BaseExcited::new();
    let z = Vector1::zeros();
    let err = simulate(
        &sys,
        &base_motion,
        &z,
        &z,
        &[],
        Method::Rkf45,
        Tolerances::default(),
    )
    .unwrap_err();
    assert!(matches!(err, OdeError::InvalidTimes { .. }), "{err:?}");
    let err = simulate(
        &sys,
        &base_motion,
        &z,
        &z,
        &[0.0, 1.0, 0.5],
        Method::Dop853,
        Tolerances::default(),
    )
    .unwrap_err();
    assert!(matches!(err, OdeError::InvalidTimes { .. }), "{err:?}");
    let vector = Tolerances {
        rtol: Tolerance::PerComponent(vec![1e-6, 1e-6]),
        atol: Tolerance::Scalar(1e-12),
    };
    let err = simulate(
        &sys,
        &base_motion,
        &z,
        &z,
        &[0.0, 1.0],
        Method::Dopri5,
        vector.clone(),
    )
    .unwrap_err();
    assert_eq!(
        err,
        OdeError::ScalarToleranceRequired {
            method: Method::Dopri5
        }
    );
    // ...which RKF45 accepts.
    assert!(
        simulate(
            &sys,
            &base_motion,
            &z,
            &z,
            &[0.0, 1.0],
            Method::Rkf45,
            vector
        )
        .is_ok()
    );
    // The step budget reaches ode_solvers too.
    let opts = Rkf45Options {
        max_steps: 3,
        ..Rkf45Options::with_tolerances(1e-10, 1e-14)
    };
    for method in [Method::Rkf45, Method::Dopri5, Method::Dop853] {
        let err =
            simulate_with(&sys, &base_motion, &z, &z, &[0.0, 10.0], method, &opts).unwrap_err();
        assert!(
            matches!(err, OdeError::TooManySteps { max_steps: 3, .. }),
            "{method}: {err:?}"
        );
    }
}
