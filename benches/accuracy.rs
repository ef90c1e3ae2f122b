//! Time to a given accuracy: for the 3-RPR stage at r = 3 and every `FLEXDYN_BENCH_MODES` r
//! (`FLEXDYN_BENCH_DAMPED_MODES` for the damped one),
//! undamped (`compliant_3rpr_r{r}`) and with Rayleigh damping of 1 % at the first mode
//! (`compliant_3rpr_damped_r{r}`), each solver's run that reaches 1e-6 and 1e-9 of the peak
//! against Dop853 at rtol 1e-13 (default trajectory (5.4), from rest, 101 outputs over 1 ms).
//!
//! "Reaches" is measured, not assumed: for each solver and target the tolerance is the loosest
//! of a ladder (1e-3, 3e-4, 1e-4, … 1e-13) whose error is within the target, found before
//! timing and printed with its error and statistics as a Markdown table; criterion then times
//! that run. Generalized-α is second order, so below rtol 1e-8 (about 10⁶ steps) it is not
//! tried; the perturbation series does not apply to the damped model (its damping depends on
//! the velocities, so the model is not linear-parametric), and the table says so.
//!
//! ```sh
//! FLEXDYN_BENCH_MODES=8,16,32 FLEXDYN_BENCH_DAMPED_MODES=8,16,32 cargo bench --bench accuracy
//! ```
//!
//! `FLEXDYN_BENCH_SOLVERS=RKF45,perturbation` (names as the table prints them, any case)
//! runs only those solvers, e.g. to time two of them side by side without the implicit ones'
//! minutes at r = 32.

mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main,
};
use flexdyn_runtime::linearize::{Inputs, linearize, modes};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Stats, Tolerances, simulate};
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_dynamics};
use flexdyn_runtime::{Dynamics, Prescribed, Prescription};

/// The accuracies to reach, relative to the peak deflection amplitude.
const TARGETS: [f64; 2] = [1e-6, 1e-9];

/// The tolerances tried, loosest first.
const LADDER: [f64; 21] = [
    1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10,
    3e-11, 1e-11, 3e-12, 1e-12, 3e-13, 1e-13,
];

/// Damping ratio of the first mode in the damped models.
const ZETA_1: f64 = 0.01;

/// A way of solving the equations.
#[derive(Clone, Copy)]
enum Solver {
    Ode(Method),
    Perturbation,
}

impl Solver {
    const ALL: [Solver; 6] = [
        Solver::Ode(Method::Rkf45),
        Solver::Ode(Method::Dop853),
        Solver::Ode(Method::Bdf),
        Solver::Ode(Method::Esdirk34),
        Solver::Ode(Method::GeneralizedAlpha),
        Solver::Perturbation,
    ];

    /// The solvers `FLEXDYN_BENCH_SOLVERS` names (all when it is unset); a name that is not
    /// a solver stops the bench with the valid names.
    fn selected() -> Vec<Solver> {
        let Ok(list) = std::env::var("FLEXDYN_BENCH_SOLVERS") else {
            return Solver::ALL.to_vec();
        };
        let names: Vec<String> = Solver::ALL.iter().map(|s| s.name()).collect();
        list.split(',')
            .map(|w| {
                let pos = names.iter().position(|n| n.eq_ignore_ascii_case(w.trim()));
                pos.map(|i| Solver::ALL[i]).unwrap_or_else(|| {
                    panic!(
                        "FLEXDYN_BENCH_SOLVERS: `{w}` is not a solver; the solvers are {}",
                        names.join(", ")
                    )
                })
            })
            .collect()
    }

    fn name(self) -> String {
        match self {
            Solver::Ode(m) => m.to_string(),
            Solver::Perturbation => "perturbation".into(),
        }
    }

    /// The tightest tolerance worth trying.
    fn floor(self) -> f64 {
        match self {
            Solver::Ode(Method::GeneralizedAlpha) => 1e-8,
            _ => 1e-13,
        }
    }
}

/// One solve: the deflections at the output times and the statistics.
fn solve<S: Dynamics<N, 9>, const N: usize>(
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
    solver: Solver,
    tol: f64,
) -> Result<(Vec<f64>, Stats), String> {
    let z = SVector::<f64, N>::zeros();
    let flat = |q: &[SVector<f64, N>]| q.iter().flat_map(|v| v.iter().copied()).collect();
    match solver {
        Solver::Ode(method) => {
            let tols = Tolerances::new(tol, tol * 1e-6);
            let sol =
                simulate(model, pr, &z, &z, times, method, tols).map_err(|e| e.to_string())?;
            Ok((flat(&sol.q), sol.stats))
        }
        Solver::Perturbation => {
            let options = PerturbationOptions {
                tol,
                ..PerturbationOptions::default()
            };
            let sol =
                solve_dynamics(model, pr, &z, &z, times, &options).map_err(|e| e.to_string())?;
            Ok((flat(&sol.q), Stats::default()))
        }
    }
}

/// The loosest tolerance of [`LADDER`] at which `solver` is within `target` of `reference`,
/// with its error and statistics; or why there is none.
fn loosest<S: Dynamics<N, 9>, const N: usize>(
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
    reference: &[f64],
    solver: Solver,
    target: f64,
) -> Result<(f64, f64, Stats), String> {
    let mut last = None;
    for &tol in LADDER.iter().filter(|&&t| t >= solver.floor()) {
        let (q, stats) = solve(model, pr, times, solver, tol)?;
        let err = common::rel_diff(&q, reference);
        if err <= target {
            return Ok((tol, err, stats));
        }
        last = Some((tol, err));
    }
    Err(match last {
        Some((tol, err)) => format!("not reached: {err:.1e} at {tol:.0e}"),
        None => "no tolerance tried".into(),
    })
}

/// Finds and times, for every solver and target, the loosest run that reaches the target.
fn at<S: Dynamics<N, 9>, const N: usize>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    label: &str,
    model: &S,
    pr: &impl Prescription<9>,
    times: &[f64],
) {
    let (reference, _) =
        solve(model, pr, times, Solver::Ode(Method::Dop853), 1e-13).expect("Dop853 reference");
    for target in TARGETS {
        for solver in Solver::selected() {
            match loosest(model, pr, times, &reference, solver, target) {
                Ok((tol, err, s)) => {
                    println!(
                        "| {label} | {} | {target:.0e} | {tol:.0e} | {err:.2e} | {} ({}) | {} | {} | {} |",
                        solver.name(),
                        s.accepted,
                        s.rejected,
                        s.evaluations,
                        s.jacobian_evaluations,
                        s.factorizations
                    );
                    g.bench_with_input(
                        BenchmarkId::new(
                            format!("{label}/{}", solver.name()),
                            format!("{target:.0e}"),
                        ),
                        &tol,
                        |b, &tol| {
                            b.iter(|| solve(model, pr, times, solver, tol).map(|r| r.0.len()))
                        },
                    );
                }
                Err(why) => println!(
                    "| {label} | {} | {target:.0e} | – | {why} | – | – | – | – |",
                    solver.name()
                ),
            }
        }
    }
}

/// The first undamped frequency of a model (its modes at rest, where `K(t)` vanishes).
fn first_frequency<S: Dynamics<N, 9>, const N: usize>(model: &S) -> f64 {
    let z = SVector::<f64, N>::zeros();
    let ss = linearize(
        model,
        0.0,
        &z,
        &z,
        &Prescribed::zero(),
        Inputs::Accelerations,
        &[],
    )
    .expect("linearisation at rest");
    modes(&ss.a)
        .expect("modes")
        .iter()
        .map(|m| m.re.hypot(m.im))
        .fold(f64::INFINITY, f64::min)
}

/// The parameters by name with the damping coefficient `bR`.
fn with_damping(params: &BTreeMap<&'static str, f64>, b_r: f64) -> impl Fn(&str) -> Option<f64> {
    move |k| {
        if k == "bR" {
            Some(b_r)
        } else {
            params.get(k).copied()
        }
    }
}

fn accuracy(c: &mut Criterion) {
    let cfg = common::config();
    let params = cfg.model_params().expect("model parameters");
    let drive = common::drive(&cfg);
    let pr = common::prescription(&drive);
    let n = 101;
    let t_end = cfg.t_end();
    let times: Vec<f64> = (0..n).map(|k| t_end * k as f64 / (n - 1) as f64).collect();
    let mut g = c.benchmark_group("accuracy");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    println!(
        "| model | solver | target / peak | tolerance | error / peak | steps (rejected) | RHS evals | Jacobians | LU |"
    );
    println!("| --- | --- | --: | --: | --: | --: | --: | --: | --: |");
    // `FLEXDYN_BENCH_MODES=3,…` also generates `compliant_3rpr_r3`, the shipped model again:
    // each label is timed once.
    let mut seen = std::collections::BTreeSet::new();
    macro_rules! undamped {
        ($m:ident, $r:literal) => {{
            use flexdyn::models::$m as m;
            if seen.insert(format!("r{}", $r)) {
                let shapes = common::basis(&cfg, $r);
                let p = m::Params::from_lookup(|k| params.get(k).copied()).expect("parameters");
                let i = m::Integrals::compute(&p, &shapes).expect("modal integrals");
                let model = m::Model::new(p, i).expect("model");
                at::<m::Model, { m::N }>(&mut g, &format!("r{}", $r), &model, &pr, &times);
            }
        }};
    }
    macro_rules! damped {
        ($m:ident, $r:literal) => {{
            use flexdyn::models::$m as m;
            if seen.insert(format!("damped r{}", $r)) {
                let shapes = common::basis(&cfg, $r);
                let build = |b_r: f64| {
                    let p = m::Params::from_lookup(with_damping(&params, b_r)).expect("parameters");
                    let i = m::Integrals::compute(&p, &shapes).expect("modal integrals");
                    m::Model::new(p, i).expect("model")
                };
                let omega_1 = first_frequency::<m::Model, { m::N }>(&build(0.0));
                let b_r = 2.0 * ZETA_1 / omega_1;
                println!(
                    "<!-- r = {}: ω1 = {omega_1:.6e} rad/s, bR = {b_r:.6e} s -->",
                    $r
                );
                let model = build(b_r);
                at::<m::Model, { m::N }>(&mut g, &format!("damped r{}", $r), &model, &pr, &times);
            }
        }};
    }
    undamped!(compliant_3rpr, 3);
    damped!(compliant_3rpr_damped, 3);
    flexdyn::for_each_bench_model!(undamped);
    flexdyn::for_each_damped_bench_model!(damped);
    g.finish();
}

criterion_group!(benches, accuracy);
criterion_main!(benches);
