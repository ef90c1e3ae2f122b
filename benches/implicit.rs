//! The implicit integrators on the default simulation (compliant 3-RPR, trajectory (5.4),
//! t ∈ [0, 1 ms], 1001 output times, from rest), side by side with RKF45 at the same
//! tolerance, each with its error against Dop853 at rtol 1e-13 and its statistics (printed
//! once, outside the timing loop). The tangents are the finite-difference fallback of
//! `Dynamics::tangent`: the generated Jacobians of issue 11 do not exist yet.

mod common;

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Stats, Tolerances, simulate};
use flexdyn_runtime::{Dynamics, Prescription};

const METHODS: [Method; 4] = [
    Method::Rkf45,
    Method::GeneralizedAlpha,
    Method::Bdf,
    Method::Esdirk34,
];

fn run<S: Dynamics<N, 9>, const N: usize>(
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
    method: Method,
    rtol: f64,
) -> (Vec<SVector<f64, N>>, Stats) {
    let z = SVector::<f64, N>::zeros();
    let sol = simulate(
        model,
        pr,
        &z,
        &z,
        times,
        method,
        Tolerances::new(rtol, rtol * 1e-6),
    )
    .unwrap_or_else(|e| panic!("{method} at rtol {rtol:e}: {e}"));
    (sol.q, sol.stats)
}

fn implicit(c: &mut Criterion) {
    let cfg = common::config();
    let model = common::generated(&cfg);
    let drive = common::drive(&cfg);
    let pr = common::prescription(&drive);
    let n = cfg.samples();
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
    let (reference, _) = run(&model, &pr, &times, Method::Dop853, 1e-13);
    let flat = |q: &[SVector<f64, 9>]| q.iter().flat_map(|v| v.iter().copied()).collect::<Vec<_>>();
    let rtol = 1e-6;
    println!(
        "| solver | rtol | rel. error vs reference | steps (rejected) | RHS evals | Jacobians | Newton | LU |"
    );
    println!("| --- | --: | --: | --: | --: | --: | --: | --: |");
    for method in METHODS {
        let (q, s) = run(&model, &pr, &times, method, rtol);
        println!(
            "| {method} | {rtol:.0e} | {:.2e} | {} ({}) | {} | {} | {} | {} |",
            common::rel_diff(&flat(&q), &flat(&reference)),
            s.accepted,
            s.rejected,
            s.evaluations,
            s.jacobian_evaluations,
            s.newton_iterations,
            s.factorizations
        );
    }
    let mut g = c.benchmark_group("implicit");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for method in METHODS {
        g.bench_with_input(
            BenchmarkId::new(method.to_string(), format!("{rtol:.0e}")),
            &rtol,
            |b, &rtol| b.iter(|| run(&model, &pr, &times, method, rtol).1),
        );
    }
    g.finish();
}

criterion_group!(benches, implicit);
criterion_main!(benches);
