//! The implicit integrators on the default simulation (compliant 3-RPR, r = 3 modes per link,
//! trajectory (5.4), t ∈ [0, 1 ms], 1001 output times, from rest), side by side with RKF45,
//! Dop853 and the perturbation series at the same tolerance, each with its error against
//! Dop853 at rtol 1e-13 and its statistics (printed once, outside the timing loop); and the
//! cost of one tangent (the Jacobian the implicit solvers and `linearize` use) against one
//! right-hand side. The tangents are the generated model's symbolic `Dynamics::tangent`
//! (`benches/tangent.rs` times it against the finite-difference one, also at larger r).

mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Stats, Tolerances, simulate};
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_dynamics};
use flexdyn_runtime::{Dynamics, Prescription};

/// The time-stepping methods, and the tolerances at which each is timed: generalized-α is
/// second order, so 1e-9 would take about 3 million steps (its steps grow as rtol^(−1/2):
/// 1e5 at 1e-6); it is timed at 1e-6 only.
const METHODS: [(Method, &[f64]); 5] = [
    (Method::Rkf45, &[1e-6, 1e-9]),
    (Method::Dop853, &[1e-6, 1e-9]),
    (Method::GeneralizedAlpha, &[1e-6]),
    (Method::Bdf, &[1e-6, 1e-9]),
    (Method::Esdirk34, &[1e-6, 1e-9]),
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

fn series<S: Dynamics<N, 9>, const N: usize>(
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
    tol: f64,
) -> Vec<SVector<f64, N>> {
    let z = SVector::<f64, N>::zeros();
    let options = PerturbationOptions {
        tol,
        ..PerturbationOptions::default()
    };
    solve_dynamics(model, pr, &z, &z, times, &options)
        .unwrap_or_else(|e| panic!("perturbation at {tol:e}: {e}"))
        .q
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
    let reference = flat(&reference);
    println!(
        "| solver | rtol | error / peak vs Dop853 1e-13 | steps (rejected) | RHS evals | Jacobians | Newton | LU |"
    );
    println!("| --- | --: | --: | --: | --: | --: | --: | --: |");
    for (method, rtols) in METHODS {
        for &rtol in rtols {
            let (q, s) = run(&model, &pr, &times, method, rtol);
            println!(
                "| {method} | {rtol:.0e} | {:.2e} | {} ({}) | {} | {} | {} | {} |",
                common::rel_diff(&flat(&q), &reference),
                s.accepted,
                s.rejected,
                s.evaluations,
                s.jacobian_evaluations,
                s.newton_iterations,
                s.factorizations
            );
        }
    }
    for tol in [1e-6, 1e-9] {
        let q = series(&model, &pr, &times, tol);
        println!(
            "| perturbation | {tol:.0e} | {:.2e} | – | – | – | – | – |",
            common::rel_diff(&flat(&q), &reference)
        );
    }
    let mut g = c.benchmark_group("implicit");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    for (method, rtols) in METHODS {
        for &rtol in rtols {
            g.bench_with_input(
                BenchmarkId::new(method.to_string(), format!("{rtol:.0e}")),
                &rtol,
                |b, &rtol| b.iter(|| run(&model, &pr, &times, method, rtol).1),
            );
        }
    }
    for tol in [1e-6, 1e-9] {
        g.bench_with_input(
            BenchmarkId::new("perturbation", format!("{tol:.0e}")),
            &tol,
            |b, &tol| b.iter(|| series(&model, &pr, &times, tol).len()),
        );
    }
    g.finish();
}

/// One tangent (`M`, `∂R/∂q`, `∂R/∂q̇`) against one right-hand side and one acceleration, at
/// a non-trivial state and the prescribed motion at mid-stroke.
fn jacobian(c: &mut Criterion) {
    let cfg = common::config();
    let model = common::generated(&cfg);
    let drive = common::drive(&cfg);
    let p = common::prescribed(&drive, 5e-4);
    let (q, qd) = common::state::<9>();
    let qdd = model
        .accelerations(5e-4, &q, &qd, &p)
        .expect("accelerations");
    let mut g = c.benchmark_group("jacobian");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("rhs", |b| {
        b.iter(|| {
            model.rhs(
                black_box(5e-4),
                black_box(&q),
                black_box(&qd),
                black_box(&p),
            )
        })
    });
    g.bench_function("accelerations", |b| {
        b.iter(|| {
            model.accelerations(
                black_box(5e-4),
                black_box(&q),
                black_box(&qd),
                black_box(&p),
            )
        })
    });
    g.bench_function("tangent", |b| {
        b.iter(|| {
            model.tangent(
                black_box(5e-4),
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                black_box(&p),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, jacobian, implicit);
criterion_main!(benches);
