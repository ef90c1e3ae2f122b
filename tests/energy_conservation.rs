//! A conservative lumped model, solved by the generated code and RKF45, conserves its energy
//! to the solver's tolerance, and the drift falls as the tolerance tightens.
//!
//! The spring pendulum (`models/spring_pendulum.lag`) has no prescribed motion, no forces and
//! no explicit time: `T + V` is an exact invariant, so its drift measures only the
//! integration error.

use flexdyn::models::spring_pendulum as m;
use flexdyn::runtime::NoMotion;
use flexdyn::runtime::nalgebra::SVector;
use flexdyn::runtime::ode::{Method, Tolerances, simulate};

fn drift(method: Method, rtol: f64) -> f64 {
    let params = m::Params::from_lookup(|n| match n {
        "m" => Some(0.7),
        "k" => Some(40.0),
        "l0" => Some(0.5),
        "g" => Some(9.81),
        _ => None,
    })
    .expect("params");
    let integrals = m::Integrals::from_lookup(|_| None).expect("no integrals");
    let model = m::Model::new(params, integrals).expect("model");
    let idx = |name: &str| {
        m::COORDINATES
            .iter()
            .position(|c| *c == name)
            .expect("coordinate")
    };
    let mut q0 = SVector::<f64, { m::N }>::zeros();
    let mut qd0 = SVector::<f64, { m::N }>::zeros();
    q0[idx("r")] = 0.65;
    q0[idx("theta")] = 0.9;
    qd0[idx("theta")] = -0.4;
    qd0[idx("r")] = 0.3;
    // About ten swing periods (2π√(l/g) ≈ 1.6 s) and many spring periods (0.83 s).
    let times: Vec<f64> = (0..=400).map(|k| k as f64 * 0.04).collect();
    let sol = simulate(
        &model,
        &NoMotion,
        &q0,
        &qd0,
        &times,
        method,
        Tolerances::new(rtol, rtol * 1e-3),
    )
    .expect("solves");
    let energy = |k: usize| {
        let (t, v) = model.energy(times[k], &sol.q[k], &sol.qd[k]);
        t + v
    };
    let e0 = energy(0);
    let scale = {
        let (t, v) = model.energy(0.0, &q0, &qd0);
        t.abs() + v.abs()
    };
    (0..times.len())
        .map(|k| (energy(k) - e0).abs() / scale)
        .fold(0.0, f64::max)
}

#[test]
fn spring_pendulum_conserves_energy_to_the_tolerance() {
    let mut last = f64::INFINITY;
    for rtol in [1e-6, 1e-8, 1e-10] {
        let d = drift(Method::Rkf45, rtol);
        println!("RKF45 rtol {rtol:e}: relative energy drift {d:.3e}");
        assert!(d < 100.0 * rtol, "drift {d:e} at rtol {rtol:e}");
        assert!(d < last, "the drift must fall with the tolerance");
        last = d;
    }
    let d = drift(Method::Dop853, 1e-10);
    println!("Dop853 rtol 1e-10: relative energy drift {d:.3e}");
    assert!(d < 1e-8);
}
