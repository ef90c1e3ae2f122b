//! Random three-degree-of-freedom problems: the perturbation series against RKF45.

use flexdyn_runtime::nalgebra::{DMatrix, DVector, Matrix3, SVector, Vector3};
use flexdyn_runtime::ode::{Rkf45Options, rkf45};
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_matrices};
use ode_solvers::System;
use proptest::prelude::*;

/// M q̈ + K0 q + ε B cos(Ωt) q = f0 sin(νt), as a first-order system for RKF45.
struct Problem {
    m_inv: Matrix3<f64>,
    k0: Matrix3<f64>,
    b: Matrix3<f64>,
    eps: f64,
    big_omega: f64,
    f0: Vector3<f64>,
    nu: f64,
}

impl Problem {
    fn kt(&self, t: f64) -> Matrix3<f64> {
        self.b * (self.eps * (self.big_omega * t).cos())
    }
    fn f(&self, t: f64) -> Vector3<f64> {
        self.f0 * (self.nu * t).sin()
    }
}

impl System<f64, SVector<f64, 6>> for Problem {
    fn system(&self, t: f64, y: &SVector<f64, 6>, dy: &mut SVector<f64, 6>) {
        let q = y.fixed_rows::<3>(0).into_owned();
        let a = self.m_inv * (self.f(t) - self.k0 * q - self.kt(t) * q);
        for i in 0..3 {
            dy[i] = y[3 + i];
            dy[3 + i] = a[i];
        }
    }
}

/// A symmetric positive definite matrix from a random one: A Aᵀ + shift·I.
fn spd(entries: &[f64], shift: f64) -> Matrix3<f64> {
    let a = Matrix3::from_row_slice(entries);
    a * a.transpose() + Matrix3::identity() * shift
}

fn to_d(m: &Matrix3<f64>) -> DMatrix<f64> {
    DMatrix::from_column_slice(3, 3, m.as_slice())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn perturbation_matches_rkf45_on_random_problems(
        m in prop::collection::vec(-1.0..1.0f64, 9),
        k in prop::collection::vec(-3.0..3.0f64, 9),
        b in prop::collection::vec(-1.0..1.0f64, 9),
        eps in 0.0..0.05f64,
        big_omega in 0.3..4.0f64,
        f0 in prop::collection::vec(-1.0..1.0f64, 3),
        nu in 0.2..3.0f64,
        q0 in prop::collection::vec(-0.1..0.1f64, 3),
    ) {
        let mass = spd(&m, 0.5);
        let k0 = spd(&k, 1.0);
        let bsym = {
            let b = Matrix3::from_row_slice(&b);
            (b + b.transpose()) * 0.5
        };
        let p = Problem {
            m_inv: mass.try_inverse().unwrap(),
            k0,
            b: bsym * k0.norm(),
            eps,
            big_omega,
            f0: Vector3::from_column_slice(&f0),
            nu,
        };
        let times: Vec<f64> = (0..=20).map(|i| 0.25 * i as f64).collect();
        let q0 = Vector3::from_column_slice(&q0);
        let mut y0 = SVector::<f64, 6>::zeros();
        y0.fixed_rows_mut::<3>(0).copy_from(&q0);
        let mut p = p;
        let reference = rkf45(&mut p, 0.0, &y0, &times, &Rkf45Options::with_tolerances(1e-11, 1e-13)).unwrap();
        let opts = PerturbationOptions { tol: 1e-10, ..PerturbationOptions::default() };
        let kt = |t: f64| to_d(&p.kt(t));
        let f = |t: f64| DVector::from_column_slice(p.f(t).as_slice());
        let result = solve_matrices(
            &to_d(&mass), &to_d(&k0), &kt, &f,
            &DVector::from_column_slice(q0.as_slice()), &DVector::zeros(3), &times, &opts,
        );
        match result {
            Ok(sol) => {
                let scale = reference.states.iter().map(|y| y.fixed_rows::<3>(0).amax()).fold(0.0, f64::max);
                let err = sol.q.iter().zip(&reference.states)
                    .map(|(q, y)| (0..3).map(|i| (q[i] - y[i]).abs()).fold(0.0, f64::max))
                    .fold(0.0, f64::max);
                prop_assert!(err <= 1e-9 * scale.max(1e-3), "error {err:e}, scale {scale:e}, ε {:e}, order {}", sol.epsilon, sol.order);
            }
            // A strong perturbation over this horizon may legitimately fail to converge; it
            // must then say so with sizes, never return a wrong answer.
            Err(flexdyn_runtime::perturbation::PerturbationError::NotConverged { epsilon, .. }) => {
                prop_assert!(epsilon > 0.05, "no convergence at ε = {epsilon}");
            }
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}
