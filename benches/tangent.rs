//! One Jacobian against one right-hand side, for the compliant 3-RPR model: the generated
//! `Model::tangent` (M, ∂R/∂q, ∂R/∂q̇ from the symbolic derivatives) and
//! `Model::prescribed_tangent` beside `Model::rhs`, `Model::accelerations` and the
//! finite-difference tangent the runtime falls back on (`4 N` right-hand sides). At r = 3
//! (the shipped model) and at every r of `FLEXDYN_BENCH_MODES` (e.g. `FLEXDYN_BENCH_MODES=8`).
//!
//! Before timing, the generated and finite-difference tangents are checked to agree (1e-6
//! relative, max norm: the difference quotients' own accuracy at these states).

mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId, Criterion, criterion_group, criterion_main};
use flexdyn_runtime::Dynamics;
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{finite_difference_prescribed_tangent, finite_difference_tangent};

fn at<M: Dynamics<N, 9>, const N: usize>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    model: &M,
    r: usize,
) {
    let cfg = common::config();
    let drive = common::drive(&cfg);
    let t = 4e-4;
    let p = common::prescribed(&drive, t);
    let (q, qd) = common::state::<N>();
    let qdd: SVector<f64, N> = model.accelerations(t, &q, &qd, &p).expect("accelerations");
    let exact = model.tangent(t, &q, &qd, &qdd, &p);
    let fd = finite_difference_tangent(model, t, &q, &qd, &qdd, &p);
    let pe = model.prescribed_tangent(t, &q, &qd, &qdd, &p);
    let pf = finite_difference_prescribed_tangent(model, t, &q, &qd, &qdd, &p);
    let ds = common::rel_diff(exact.stiffness.as_slice(), fd.stiffness.as_slice());
    let dv = common::rel_diff(pe.value.as_slice(), pf.value.as_slice());
    let dr = common::rel_diff(pe.rate.as_slice(), pf.rate.as_slice());
    let da = common::rel_diff(pe.accel.as_slice(), pf.accel.as_slice());
    let nz = exact.stiffness.iter().filter(|v| **v != 0.0).count();
    println!(
        "r = {r} (N = {N}): generated vs finite-difference tangent: ∂R/∂q {ds:.1e}, ∂R/∂p {dv:.1e}, \
         ∂R/∂ṗ {dr:.1e}, ∂R/∂p̈ {da:.1e}; ∂R/∂q has {nz} non-zero entries of {}",
        N * N
    );
    assert!(
        ds < 1e-6 && dv < 1e-6 && dr < 1e-6 && da < 1e-6,
        "tangents disagree"
    );
    assert!(M::EXACT_TANGENT);
    g.bench_with_input(BenchmarkId::new("rhs", r), &r, |b, _| {
        b.iter(|| model.rhs(black_box(t), black_box(&q), black_box(&qd), black_box(&p)))
    });
    g.bench_with_input(BenchmarkId::new("accelerations", r), &r, |b, _| {
        b.iter(|| model.accelerations(black_box(t), black_box(&q), black_box(&qd), black_box(&p)))
    });
    g.bench_with_input(BenchmarkId::new("tangent_generated", r), &r, |b, _| {
        b.iter(|| {
            model.tangent(
                black_box(t),
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
                black_box(&p),
            )
        })
    });
    g.bench_with_input(
        BenchmarkId::new("tangent_finite_difference", r),
        &r,
        |b, _| {
            b.iter(|| {
                finite_difference_tangent(
                    model,
                    black_box(t),
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qdd),
                    black_box(&p),
                )
            })
        },
    );
    g.bench_with_input(
        BenchmarkId::new("prescribed_tangent_generated", r),
        &r,
        |b, _| {
            b.iter(|| {
                model.prescribed_tangent(
                    black_box(t),
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qdd),
                    black_box(&p),
                )
            })
        },
    );
}

fn tangent(c: &mut Criterion) {
    let cfg = common::config();
    let params = cfg.model_params().expect("model parameters");
    let mut g = c.benchmark_group("tangent");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    let model = common::generated(&cfg);
    at::<_, 9>(&mut g, &model, 3);
    #[allow(unused_macros)] // without FLEXDYN_BENCH_MODES there is no model to call it on
    macro_rules! bench_r {
        ($name:ident, $r:literal) => {{
            use flexdyn::models::$name as m;
            let shapes = common::basis(&cfg, $r);
            let p = m::Params::from_lookup(|k| params.get(k).copied()).expect("parameters");
            let i = m::Integrals::compute(&p, &shapes).expect("modal integrals");
            let model = m::Model::new(p, i).expect("model");
            at::<m::Model, { m::N }>(&mut g, &model, $r);
        }};
    }
    flexdyn::for_each_bench_model!(bench_r);
    let _ = &params; // used only by the models FLEXDYN_BENCH_MODES adds
    g.finish();
}

criterion_group!(benches, tangent);
criterion_main!(benches);
