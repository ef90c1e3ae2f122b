//! The generated and the interpreted Jacobians against ones derived by hand, for two small
//! models: the elastic pendulum (state-dependent mass, Coriolis terms, gravity) and the
//! oscillator with a moving base (prescribed value and rate).

use std::collections::BTreeMap;

use flexdyn::models::{driven_oscillator, spring_pendulum};
use flexdyn::runtime::Prescribed;
use flexdyn::runtime::nalgebra::{Matrix2, Vector1, Vector2};
use flexdyn::runtime::ode::{acceleration_jacobian, prescribed_acceleration_jacobian};

fn derived(name: &str) -> flexdyn_codegen::Derived {
    let path = format!("{}/models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("model file");
    flexdyn_codegen::derive(&format!("models/{name}.lag"), &source, &Default::default())
        .unwrap_or_else(|f| panic!("{f}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

/// `q̈_r = r θ̇² − (k/m)(r − l0) + g cos θ`, `q̈_θ = −(2 ṙ θ̇ + g sin θ) / r`, so
///
/// ```text
/// ∂q̈/∂q = [[θ̇² − k/m, −g sin θ], [(2 ṙ θ̇ + g sin θ)/r², −(g/r) cos θ]]
/// ∂q̈/∂q̇ = [[0, 2 r θ̇], [−2 θ̇/r, −2 ṙ/r]]
/// ```
#[test]
fn spring_pendulum_jacobian_is_the_hand_derived_one() {
    let (m, k, l0, g) = (1.3, 40.0, 0.8, 9.81);
    let model = spring_pendulum::Model::with_params(spring_pendulum::Params { m, k, l0, g })
        .expect("model");
    let d = derived("spring_pendulum");
    for s in 0..6 {
        let s = s as f64;
        let (r, th) = (0.9 + 0.1 * s, -1.0 + 0.4 * s);
        let (rd, thd) = (0.5 * s.cos(), 2.0 * s.sin() - 0.3);
        let dq = Matrix2::new(
            thd * thd - k / m,
            -g * th.sin(),
            (2.0 * rd * thd + g * th.sin()) / (r * r),
            -g / r * th.cos(),
        );
        let dqd = Matrix2::new(0.0, 2.0 * r * thd, -2.0 * thd / r, -2.0 * rd / r);

        let (q, qd) = (Vector2::new(r, th), Vector2::new(rd, thd));
        let qdd = model.accelerations(0.0, &q, &qd).expect("accelerations");
        let (gq, gqd) =
            acceleration_jacobian(&model.tangent(0.0, &q, &qd, &qdd)).expect("SPD mass");

        let values: BTreeMap<String, f64> = [
            ("m", m),
            ("k", k),
            ("l0", l0),
            ("g", g),
            ("r", r),
            ("theta", th),
            ("r_dot", rd),
            ("theta_dot", thd),
        ]
        .into_iter()
        .map(|(n, v)| (n.to_string(), v))
        .collect();
        let ev = flexdyn_codegen::evaluate(&d, &values).expect("evaluate");
        let jac = flexdyn_codegen::evaluate_jacobian(&d, &values, &ev).expect("jacobian");
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    close(gq[(i, j)], dq[(i, j)]),
                    "generated ∂q̈/∂q {gq} vs {dq}"
                );
                assert!(
                    close(gqd[(i, j)], dqd[(i, j)]),
                    "generated ∂q̈/∂q̇ {gqd} vs {dqd}"
                );
                assert!(
                    close(jac.dqddot_dq[(i, j)], dq[(i, j)]),
                    "interpreted ∂q̈/∂q"
                );
                assert!(
                    close(jac.dqddot_dqdot[(i, j)], dqd[(i, j)]),
                    "interpreted ∂q̈/∂q̇"
                );
            }
        }
        // The structural zero ∂q̈_r/∂ṙ is exactly zero in both.
        assert_eq!(gqd[(0, 0)], 0.0);
        assert_eq!(jac.dqddot_dqdot[(0, 0)], 0.0);
    }
}

/// `m q̈ = −k (q − z) − c (q̇ − ż)`: `∂q̈/∂z = k/m`, `∂q̈/∂ż = c/m`, `∂q̈/∂z̈ = 0`,
/// `∂q̈/∂q = −k/m`, `∂q̈/∂q̇ = −c/m`.
#[test]
fn driven_oscillator_prescribed_jacobian_is_the_hand_derived_one() {
    let (m, k, c) = (2.0, 50.0, 0.3);
    let model = driven_oscillator::Model::with_params(driven_oscillator::Params { m, k, c })
        .expect("model");
    let (q, qd) = (Vector1::new(0.1), Vector1::new(-0.4));
    let p = Prescribed {
        value: Vector1::new(0.05),
        rate: Vector1::new(1.0),
        accel: Vector1::new(3.0),
    };
    let qdd = model
        .accelerations(0.0, &q, &qd, &p)
        .expect("accelerations");
    let tangent = model.tangent(0.0, &q, &qd, &qdd, &p);
    let (dq, dqd) = acceleration_jacobian(&tangent).expect("SPD");
    let pj = model.prescribed_tangent(0.0, &q, &qd, &qdd, &p);
    let dp = prescribed_acceleration_jacobian(&tangent, &pj).expect("SPD");
    assert!(close(dq[0], -k / m) && close(dqd[0], -c / m));
    assert!(close(dp.value[0], k / m), "{}", dp.value);
    assert!(close(dp.rate[0], c / m), "{}", dp.rate);
    assert_eq!(dp.accel[0], 0.0);
}
