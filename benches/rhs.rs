//! One right-hand-side evaluation of the compliant 3-RPR model (r = 3): the generated
//! `Model::rhs` and `Model::accelerations`, a hand-written (3.17) written in
//! `benches/common`, and the interpreter on the same derived equations.
//!
//! Before timing, the three are checked to agree to 1e-12 (relative, max norm).

mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use flexdyn_runtime::{Dynamics, Prescription};

fn rhs(c: &mut Criterion) {
    let cfg = common::config();
    let params = cfg.model_params().expect("model parameters");
    let shapes = common::basis(&cfg, 3);
    let model = common::generated(&cfg);
    let hand = common::Hand::<3, 9>::new(&params, &shapes);
    let d = common::derive(3);
    let table = common::integral_table(&d, &params, &shapes);

    let drive = common::drive(&cfg);
    let t = 4e-4;
    let p = common::prescribed(&drive, t);
    let (q, qd) = common::state::<9>();
    let values = common::interp_values(&d, &params, &table, t, &q, &qd, &p);

    // Agreement, before any timing.
    let gen_rhs = model.rhs(t, &q, &qd, &p);
    let hand_rhs = hand.rhs_of(&q, &p);
    let ev = flexdyn_codegen::evaluate(&d, &values).expect("interpreter");
    let gen_acc = Dynamics::accelerations(&model, t, &q, &qd, &p).expect("accelerations");
    let hand_acc = Dynamics::accelerations(&hand, t, &q, &qd, &p).expect("accelerations");
    let d_gh = common::rel_diff(gen_rhs.as_slice(), hand_rhs.as_slice());
    let d_gi = common::rel_diff(gen_rhs.as_slice(), ev.rhs.as_slice());
    let d_acc = common::rel_diff(gen_acc.as_slice(), hand_acc.as_slice());
    let d_acc_i = common::rel_diff(gen_acc.as_slice(), ev.qddot.as_slice());
    println!(
        "rhs agreement at t = {t} s: generated vs hand {d_gh:.1e}, generated vs interpreter {d_gi:.1e}; \
         accelerations: generated vs hand {d_acc:.1e}, vs interpreter {d_acc_i:.1e}"
    );
    assert!(
        d_gh < 1e-12,
        "generated rhs differs from the hand-written (3.17) by {d_gh:e}"
    );
    assert!(
        d_gi < 1e-12,
        "generated rhs differs from the interpreter by {d_gi:e}"
    );
    assert!(
        d_acc < 1e-12,
        "generated accelerations differ from hand by {d_acc:e}"
    );
    assert!(
        d_acc_i < 1e-12,
        "generated accelerations differ from the interpreter by {d_acc_i:e}"
    );

    let mut g = c.benchmark_group("rhs");
    g.sample_size(30)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("generated_rhs", |b| {
        b.iter(|| model.rhs(black_box(t), black_box(&q), black_box(&qd), black_box(&p)))
    });
    g.bench_function("hand_rhs", |b| {
        b.iter(|| hand.rhs_of(black_box(&q), black_box(&p)))
    });
    g.bench_function("generated_accelerations", |b| {
        b.iter(|| model.accelerations(black_box(t), black_box(&q), black_box(&qd), black_box(&p)))
    });
    g.bench_function("hand_accelerations", |b| {
        b.iter(|| {
            Dynamics::accelerations(
                &hand,
                black_box(t),
                black_box(&q),
                black_box(&qd),
                black_box(&p),
            )
        })
    });
    g.bench_function("interpreter_evaluate", |b| {
        b.iter(|| flexdyn_codegen::evaluate(black_box(&d), black_box(&values)).is_ok())
    });
    // The prescribed motion itself (inverse kinematics of (5.4)), paid once per RHS call
    // inside a simulation.
    g.bench_function("prescribed_motion", |b| {
        b.iter(|| common::prescribed(&drive, black_box(t)))
    });
    // What a solve asks for: the user path's prescription, only the parts the model reads
    // (no β angles).
    let pr = common::prescription(&drive);
    let used = <flexdyn::models::compliant_3rpr::Model as Dynamics<9, 9>>::PRESCRIBED_USE;
    g.bench_function("prescribed_motion_used", |b| {
        b.iter(|| pr.at_used(black_box(t), &used))
    });
    // `accelerations` with the dense 9×9 `M⁻¹` product it used before the per-block one, for
    // the side-by-side.
    let m_inv = model
        .mass_matrix(0.0, &q, &p)
        .try_inverse()
        .expect("invertible mass");
    g.bench_function("generated_accelerations_dense_inverse", |b| {
        b.iter(|| m_inv * model.rhs(black_box(t), black_box(&q), black_box(&qd), black_box(&p)))
    });
    g.finish();
}

/// One right-hand side of the generated `compliant_3rpr_r{r}` at every `FLEXDYN_BENCH_MODES`
/// r (none without it) beside the hand-written dense block (3.17) (`common::Hand`: per chain,
/// the r × r blocks of `ρ1 Q¹ β̇²` and `K0` times `δ_i`, plus the forcing), checked to agree to
/// 1e-12 first. From r = 8 the generated code multiplies constant blocks with nalgebra.
fn rhs_r(c: &mut Criterion) {
    let cfg = common::config();
    let params = cfg.model_params().expect("model parameters");
    let drive = common::drive(&cfg);
    let t = 4e-4;
    let p = common::prescribed(&drive, t);
    let mut g = c.benchmark_group("rhs_r");
    g.sample_size(30);
    #[allow(unused_macros)] // without FLEXDYN_BENCH_MODES there is no model to call it on
    macro_rules! at {
        ($name:ident, $r:literal) => {{
            use flexdyn::models::$name as m;
            let shapes = common::basis(&cfg, $r);
            let mp = m::Params::from_lookup(|k| params.get(k).copied()).expect("parameters");
            let i = m::Integrals::compute(&mp, &shapes).expect("modal integrals");
            let model = m::Model::new(mp, i).expect("model");
            let hand = common::Hand::<$r, { 3 * $r }>::new(&params, &shapes);
            let (q, qd) = common::state::<{ 3 * $r }>();
            let gen_rhs = model.rhs(t, &q, &qd, &p);
            let hand_rhs = hand.rhs_of(&q, &p);
            let diff = common::rel_diff(gen_rhs.as_slice(), hand_rhs.as_slice());
            println!("r = {}: generated vs hand-written rhs {diff:.1e}", $r);
            assert!(
                diff < 1e-12,
                "r = {}: generated rhs differs from the hand-written by {diff:e}",
                $r
            );
            g.bench_with_input(criterion::BenchmarkId::new("generated", $r), &$r, |b, _| {
                b.iter(|| model.rhs(black_box(t), black_box(&q), black_box(&qd), black_box(&p)))
            });
            g.bench_with_input(criterion::BenchmarkId::new("hand", $r), &$r, |b, _| {
                b.iter(|| hand.rhs_of(black_box(&q), black_box(&p)))
            });
        }};
    }
    flexdyn::for_each_bench_model!(at);
    let _ = (&params, &p); // used only by the models FLEXDYN_BENCH_MODES adds
    g.finish();
}

criterion_group!(benches, rhs, rhs_r);
criterion_main!(benches);
