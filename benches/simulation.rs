//! The default simulation (compliant 3-RPR, trajectory (5.4), t ∈ [0, 1 ms], 1001 output
//! times, from rest) with RKF45, Dopri5, Dop853 and the perturbation solver at rtol 1e-6,
//! 1e-8 and 1e-10, each with its error against a tight reference (printed once, outside the
//! timing loop); and the cost of RKF45 and of the perturbation solver as the number of modes
//! per link r grows (hand-written (3.17) at r modes, checked against the interpreter on the
//! derived equations at r modes before timing).

mod common;

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Tolerances, simulate};
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_dynamics};
use flexdyn_runtime::{Dynamics, Prescription};

use common::yardstick::{self, Yardstick};

const RTOLS: [f64; 3] = [1e-6, 1e-8, 1e-10];

/// atol follows rtol with the default configuration's ratio (1e-14 m at rtol 1e-8).
fn tolerances(rtol: f64) -> Tolerances {
    Tolerances::new(rtol, rtol * 1e-6)
}

fn run_ode<S: Dynamics<N, 9>, const N: usize>(
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
    method: Method,
    rtol: f64,
) -> (Vec<SVector<f64, N>>, usize) {
    let z = SVector::<f64, N>::zeros();
    let sol = simulate(model, pr, &z, &z, times, method, tolerances(rtol))
        .unwrap_or_else(|e| panic!("{method} at rtol {rtol:e}: {e}"));
    (sol.q, sol.stats.evaluations)
}

fn run_pert<S: Dynamics<N, 9>, const N: usize>(
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
    rtol: f64,
) -> (Vec<SVector<f64, N>>, usize, usize) {
    let z = SVector::<f64, N>::zeros();
    let opts = PerturbationOptions {
        tol: rtol,
        ..PerturbationOptions::default()
    };
    let sol = solve_dynamics(model, pr, &z, &z, times, &opts)
        .unwrap_or_else(|e| panic!("perturbation at tol {rtol:e}: {e}"));
    (sol.q, sol.order, sol.grid_points)
}

/// max over times and coordinates of |q − ref|, over max |ref|.
fn error<const N: usize>(q: &[SVector<f64, N>], reference: &[SVector<f64, N>]) -> f64 {
    let a: Vec<f64> = q.iter().flat_map(|v| v.iter().copied()).collect();
    let b: Vec<f64> = reference.iter().flat_map(|v| v.iter().copied()).collect();
    common::rel_diff(&a, &b)
}

fn default_simulation(c: &mut Criterion) {
    let cfg = common::config();
    let model = common::generated(&cfg);
    let drive = common::drive(&cfg);
    let pr = common::prescription(&drive);
    // Every slot at every evaluation (the closure has no `at_used`): what the solve cost
    // before the drive learnt to skip what the model does not read.
    let pr_all = |t: f64| common::prescribed(&drive, t);
    let n = cfg.samples();
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();

    // The reference: Dop853 at rtol 1e-13; its own error is estimated against RKF45 at 1e-12.
    let (reference, ref_evals) = run_ode(&model, &pr, &times, Method::Dop853, 1e-13);
    let (check, _) = run_ode(&model, &pr, &times, Method::Rkf45, 1e-12);
    let peak = reference
        .iter()
        .flat_map(|v| v.iter())
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    println!(
        "reference: Dop853 rtol 1e-13 ({ref_evals} evaluations), max |δ| = {peak:.3e} m; \
         RKF45 rtol 1e-12 differs from it by {:.1e} (relative)",
        error(&check, &reference)
    );
    // What the output times cost: the same run with only the end time to report.
    let (_, evals_free) = run_ode(&model, &pr, &[0.0, t_end], Method::Rkf45, 1e-8);
    println!("RKF45 rtol 1e-8 with 2 output times instead of {n}: {evals_free} evaluations");
    println!("| solver | rtol | rel. error vs reference | RHS evaluations / orders (grid) |");
    println!("| --- | --: | --: | --: |");
    for method in [Method::Rkf45, Method::Dopri5, Method::Dop853] {
        for rtol in RTOLS {
            let (q, evals) = run_ode(&model, &pr, &times, method, rtol);
            println!(
                "| {method} | {rtol:.0e} | {:.2e} | {evals} |",
                error(&q, &reference)
            );
        }
    }
    for rtol in RTOLS {
        let (q, order, grid) = run_pert(&model, &pr, &times, rtol);
        println!(
            "| perturbation | {rtol:.0e} | {:.2e} | order {order} ({grid} nodes) |",
            error(&q, &reference)
        );
    }

    let mut g = c.benchmark_group("simulate");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for method in [Method::Rkf45, Method::Dopri5, Method::Dop853] {
        for rtol in RTOLS {
            g.bench_with_input(
                BenchmarkId::new(method.to_string(), format!("{rtol:.0e}")),
                &rtol,
                |b, &rtol| b.iter(|| run_ode(&model, &pr, &times, method, rtol).1),
            );
        }
    }
    for rtol in RTOLS {
        g.bench_with_input(
            BenchmarkId::new("perturbation", format!("{rtol:.0e}")),
            &rtol,
            |b, &rtol| b.iter(|| run_pert(&model, &pr, &times, rtol).1),
        );
    }
    g.bench_function("RKF45_all_prescribed/1e-8", |b| {
        b.iter(|| run_ode(&model, &pr_all, &times, Method::Rkf45, 1e-8).1)
    });
    // The hand-written (3.17) under RKF45 at the default tolerance, for the solver overhead.
    let params = cfg.model_params().expect("model parameters");
    let hand = common::Hand::<3, 9>::new(&params, &common::basis(&cfg, 3));
    g.bench_function("Rkf45_hand/1e-8", |b| {
        b.iter(|| run_ode(&hand, &pr, &times, Method::Rkf45, 1e-8).1)
    });
    g.finish();
}

/// The default run at rtol 1e-8 per RHS evaluation: the product's path (the generated model,
/// the drive's prescription, the first-order adapter, the runtime's RKF45) beside the
/// hand-written yardstick (`benches/common/yardstick.rs`), after checking the two against
/// each other to 1e-13 (accelerations and trajectory) with the same step sequence. Both take
/// the same evaluations, so their time ratio is the ratio per evaluation.
fn per_evaluation(c: &mut Criterion) {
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
    println!(
        "yardstick vs generated: accelerations {:.1e}, trajectory {:.1e} of the peak, \
         {} evaluations each",
        found.accelerations, found.trajectory, found.evaluations.0
    );
    let mut g = c.benchmark_group("per_evaluation");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("generated/1e-8", |b| {
        b.iter(|| run_ode(&model, &pr, &times, Method::Rkf45, 1e-8).1)
    });
    g.bench_function("yardstick/1e-8", |b| {
        b.iter(|| yard.simulate(&times, 1e-8, 1e-14).1)
    });
    g.finish();
}

fn scaling_at<const R: usize, const N: usize>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    cfg: &flexdyn::app::Config,
    times: &[f64],
) {
    let params = cfg.model_params().expect("model parameters");
    let shapes = common::basis(cfg, R);
    let hand = common::Hand::<R, N>::new(&params, &shapes);
    let d = common::derive(R);
    let diff = common::check_hand_against_interp(cfg, &hand, &d, &shapes);
    let drive = common::drive(cfg);
    let pr = |t: f64| common::prescribed(&drive, t);
    let (_, evals) = run_ode(&hand, &pr, times, Method::Rkf45, 1e-8);
    let (_, order, grid) = run_pert(&hand, &pr, times, 1e-8);
    println!(
        "r = {R}: hand (3.17) vs interpreter {diff:.1e}; highest ω = {:.3e} rad/s; RKF45 1e-8: {evals} evaluations; \
         perturbation 1e-8: order {order}, {grid} grid nodes",
        shapes.omega(R)
    );
    g.bench_with_input(BenchmarkId::new("Rkf45", R), &R, |b, _| {
        b.iter(|| run_ode(&hand, &pr, times, Method::Rkf45, 1e-8).1)
    });
    g.bench_with_input(BenchmarkId::new("perturbation", R), &R, |b, _| {
        b.iter(|| run_pert(&hand, &pr, times, 1e-8).1)
    });
}

fn scaling(c: &mut Criterion) {
    let cfg = common::config();
    let n = 101;
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
    let mut g = c.benchmark_group("scaling");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    scaling_at::<1, 3>(&mut g, &cfg, &times);
    scaling_at::<2, 6>(&mut g, &cfg, &times);
    scaling_at::<3, 9>(&mut g, &cfg, &times);
    scaling_at::<4, 12>(&mut g, &cfg, &times);
    scaling_at::<6, 18>(&mut g, &cfg, &times);
    scaling_at::<8, 24>(&mut g, &cfg, &times);
    g.finish();
}

/// One generated `compliant_3rpr_r{r}` model (built with `FLEXDYN_BENCH_MODES`): RKF45 and
/// the perturbation solver at the accuracy target of 1e-8 of the peak, side by side, each
/// error checked against Dop853 at rtol 1e-13 before timing. Unused without bench models.
#[allow(dead_code)]
fn large_at<M: Dynamics<N, 9>, const N: usize>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    model: &M,
    r: usize,
    times: &[f64],
) {
    let cfg = common::config();
    let drive = common::drive(&cfg);
    let pr = |t: f64| common::prescribed(&drive, t);
    let (reference, ref_evals) = run_ode(model, &pr, times, Method::Dop853, 1e-13);
    let (q_rk, evals) = run_ode(model, &pr, times, Method::Rkf45, 1e-8);
    let (q_rk7, evals7) = run_ode(model, &pr, times, Method::Rkf45, 1e-7);
    let z = SVector::<f64, N>::zeros();
    let sol = solve_dynamics(model, &pr, &z, &z, times, &PerturbationOptions::default())
        .unwrap_or_else(|e| panic!("perturbation at r = {r}: {e}"));
    println!(
        "r = {r} (N = {N}): Dop853 1e-13 {ref_evals} evaluations; RKF45 1e-7 error {:.2e} \
         ({evals7} evaluations), RKF45 1e-8 error {:.2e} ({evals} evaluations); perturbation \
         tol 1e-8 error {:.2e}, order {}, {} panel nodes, ε = {:.3e}, terms {:?}, \
         interpolation bound {:.2e} of the peak",
        error(&q_rk7, &reference),
        error(&q_rk, &reference),
        error(&sol.q, &reference),
        sol.order,
        sol.grid_points,
        sol.epsilon,
        sol.terms,
        sol.interpolation / sol.scale,
    );
    g.bench_with_input(BenchmarkId::new("Rkf45", r), &r, |b, _| {
        b.iter(|| run_ode(model, &pr, times, Method::Rkf45, 1e-8).1)
    });
    g.bench_with_input(BenchmarkId::new("perturbation", r), &r, |b, _| {
        b.iter(|| run_pert(model, &pr, times, 1e-8).1)
    });
}

/// The generated 3-RPR models at every `FLEXDYN_BENCH_MODES` r (none without it), with 101
/// output times over the default 1 ms.
fn large_r(c: &mut Criterion) {
    let cfg = common::config();
    let n = 101;
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
    let params = cfg.model_params().expect("model parameters");
    let mut g = c.benchmark_group("generated_r");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    #[allow(unused_macros)] // without FLEXDYN_BENCH_MODES there is no model to call it on
    macro_rules! at {
        ($name:ident, $r:literal) => {{
            use flexdyn::models::$name as m;
            let shapes = common::basis(&cfg, $r);
            let p = m::Params::from_lookup(|k| params.get(k).copied()).expect("parameters");
            let i = m::Integrals::compute(&p, &shapes).expect("modal integrals");
            let model = m::Model::new(p, i).expect("model");
            large_at::<m::Model, { m::N }>(&mut g, &model, $r, &times);
        }};
    }
    flexdyn::for_each_bench_model!(at);
    let _ = (&params, &times); // used only by the models FLEXDYN_BENCH_MODES adds
    g.finish();
}

/// The closed chain `compliant_3rpr_free` (18 coordinates, 6 constraints, the default PD +
/// feed-forward tracking of (5.4)) against the prescribed-motion `compliant_3rpr`, both
/// through the application's `sim::simulate` at their defaults (RKF45 at rtol 1e-8, 1001
/// output times), so each includes building its model (basis, modal integrals) and the free
/// run its assembly at t = 0: the ratio is what a user of `flexdyn simulate` pays.
fn closed_chain(c: &mut Criterion) {
    use flexdyn::app::sim::{Settings, simulate};
    use flexdyn::app::{Config, ModelKind};
    let free = Config::defaults(ModelKind::FREE).expect("defaults");
    let presc = Config::defaults(ModelKind::TIMOSHENKO).expect("defaults");
    let run = |cfg: &Config| simulate(cfg, &Settings::from_config(cfg)).expect("a run");
    let r = run(&free);
    let s = r.stats.unwrap_or_default();
    println!(
        "compliant_3rpr_free: {} accepted steps, {} evaluations; compliant_3rpr: {} evaluations",
        s.accepted,
        s.evaluations,
        run(&presc).stats.unwrap_or_default().evaluations
    );
    let mut g = c.benchmark_group("closed_chain");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("compliant_3rpr_free/RKF45_1e-8", |b| b.iter(|| run(&free)));
    g.bench_function("compliant_3rpr/RKF45_1e-8", |b| b.iter(|| run(&presc)));
    g.finish();
}

criterion_group!(
    benches,
    default_simulation,
    per_evaluation,
    scaling,
    large_r,
    closed_chain
);
criterion_main!(benches);
