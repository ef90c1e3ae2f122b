//! Not a criterion bench: the default run (RKF45 at rtol 1e-8, 1001 outputs) a given number of
//! times, through the product's path or the hand-written yardstick, for instruction counts
//! under valgrind, which are repeatable where wall-clock times on a loaded machine are not:
//!
//! ```sh
//! cargo bench --bench callgrind --no-run
//! valgrind --tool=callgrind --toggle-collect='*run_product*' target/release/deps/callgrind-* product 5
//! valgrind --tool=callgrind --toggle-collect='*run_yardstick*' target/release/deps/callgrind-* yardstick 5
//! ```
//!
//! The perturbation series on the generated `compliant_3rpr_r{R}` models (101 outputs over the
//! default run, as the `accuracy` bench times them) at tolerance `TOL`, counted the same way:
//!
//! ```sh
//! FLEXDYN_BENCH_MODES=32 cargo bench --bench callgrind --no-run
//! valgrind --tool=callgrind --toggle-collect='*run_perturbation*' target/release/deps/callgrind-* perturbation 5 32 1e-3
//! ```
//!
//! Each run is checked (the yardstick against the generated model, as in `simulation`'s
//! `per_evaluation` group) before counting starts; the evaluation count is printed, so the
//! counts divide into instructions per evaluation.

mod common;

use std::hint::black_box;

use common::yardstick::{self, Yardstick};
use flexdyn_runtime::dynamics::Dynamics;
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Tolerances, simulate};
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_dynamics};
use flexdyn_runtime::trajectory::{DrivePrescription, Paper54};

#[inline(never)]
fn run_product(
    model: &flexdyn::models::compliant_3rpr::Model,
    pr: &DrivePrescription<'_, Paper54, 9>,
    times: &[f64],
) -> usize {
    run_rkf45(model, pr, times, Tolerances::new(1e-8, 1e-14))
}

#[inline(never)]
fn run_yardstick(yard: &Yardstick, times: &[f64]) -> usize {
    let (states, evals) = yard.simulate(times, 1e-8, 1e-14);
    black_box(&states);
    evals
}

#[inline(never)]
fn run_perturbation<M: Dynamics<N, 9>, const N: usize>(
    model: &M,
    pr: &DrivePrescription<'_, Paper54, 9>,
    times: &[f64],
    tol: f64,
) -> (usize, f64) {
    let z = SVector::<f64, N>::zeros();
    let options = PerturbationOptions {
        tol,
        ..PerturbationOptions::default()
    };
    let sol = solve_dynamics(model, pr, &z, &z, times, &options).expect("perturbation");
    black_box(&sol.q);
    (sol.order, sol.pruned)
}

#[inline(never)]
fn run_rkf45<M: Dynamics<N, 9>, const N: usize>(
    model: &M,
    pr: &DrivePrescription<'_, Paper54, 9>,
    times: &[f64],
    tolerances: Tolerances,
) -> usize {
    let z = SVector::<f64, N>::zeros();
    let sol = simulate(model, pr, &z, &z, times, Method::Rkf45, tolerances).expect("RKF45");
    black_box(&sol.q);
    sol.stats.evaluations
}

/// `perturbation RUNS R TOL` (or `rkf45 RUNS R RTOL`, the same run by RKF45 at the absolute
/// tolerance the `accuracy` bench uses): the series on the generated model at `R` modes.
fn perturbation(runs: usize, r: usize, tol: f64, rkf45: bool) {
    let cfg = common::config();
    let params = cfg.model_params().expect("model parameters");
    let drive = common::drive(&cfg);
    let pr = common::prescription(&drive);
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..101).map(|k| t_end * k as f64 / 100.0).collect();
    let mut found = false;
    macro_rules! at {
        ($m:ident, $r:literal) => {{
            use flexdyn::models::$m as m;
            if !found && $r == r {
                found = true;
                let shapes = common::basis(&cfg, $r);
                let p = m::Params::from_lookup(|k| params.get(k).copied()).expect("parameters");
                let i = m::Integrals::compute(&p, &shapes).expect("modal integrals");
                let model = m::Model::new(p, i).expect("model");
                for _ in 0..runs {
                    if rkf45 {
                        let tolerances = Tolerances::new(tol, tol * 1e-6);
                        let evals = run_rkf45(&model, &pr, &times, tolerances);
                        println!("r = {r}, RKF45 at rtol {tol:e}: {evals} evaluations");
                    } else {
                        let (order, pruned) = run_perturbation(&model, &pr, &times, tol);
                        println!(
                            "r = {r}, tol {tol:e}: orders 0 to {order}, pruned bound {pruned:.2e} m"
                        );
                    }
                }
            }
        }};
    }
    at!(compliant_3rpr, 3);
    flexdyn::for_each_bench_model!(at);
    assert!(found, "r = {r} is not built: set FLEXDYN_BENCH_MODES={r}");
}

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let which = args.next().unwrap_or_else(|| "product".into());
    let runs: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(3);
    if which == "perturbation" || which == "rkf45" {
        let r = args.next().and_then(|s| s.parse().ok()).unwrap_or(3);
        let tol = args.next().and_then(|s| s.parse().ok()).unwrap_or(1e-8);
        return perturbation(runs, r, tol, which == "rkf45");
    }
    let cfg = common::config();
    let model = common::generated(&cfg);
    let drive = common::drive(&cfg);
    let pr = common::prescription(&drive);
    let params = cfg.model_params().expect("model parameters");
    let hand = common::Hand::<3, 9>::new(&params, &common::basis(&cfg, 3));
    let yard = Yardstick::new(&hand, &drive);
    let n = cfg.samples();
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
    let found = yardstick::check(&yard, &model, &pr, &times, 1e-8);
    let mut evals = 0;
    for _ in 0..runs {
        evals += match which.as_str() {
            "product" => run_product(&model, &pr, &times),
            "yardstick" => run_yardstick(&yard, &times),
            other => panic!("unknown run {other}: product or yardstick"),
        };
    }
    println!(
        "{which}: {runs} runs, {evals} evaluations ({} per run); check: {found:?}",
        evals / runs.max(1)
    );
}
