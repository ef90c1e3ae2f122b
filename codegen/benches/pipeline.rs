//! The generator alone, phase by phase, on the compliant 3-RPR model at r modes per link:
//! parse, check, derive (lower, Lagrange, classify; includes parse and check) and emit
//! (a derived model to formatted source), and the whole `generate`.
//!
//! This bench depends on `flexdyn-codegen` only, so it builds in seconds; the root crate's
//! `benches/derivation.rs` measures the same `generate` beside the compiled model.
//! `cargo bench -p flexdyn-codegen --bench pipeline -- 'generate/3$'` runs one case.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use flexdyn_codegen::GenerateOptions;

/// The shipped model; a generator option sets its `const modes` to vary r.
const MODEL: &str = include_str!("../../models/compliant_3rpr.lag");

/// The generator options for r modes per link.
fn at(r: i64) -> GenerateOptions {
    GenerateOptions::default().with_const("modes", r)
}

fn pipeline(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for r in [1, 2, 3, 4, 8, 16, 32] {
        let opts = at(r);
        g.bench_with_input(BenchmarkId::from_parameter(r), &opts, |b, opts| {
            b.iter(|| {
                flexdyn_codegen::generate("m.lag", black_box(MODEL), opts).map(|g| g.code.len())
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("phase");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    // r = 8, 16, 32 give the growth exponent of each phase.
    for r in [3, 8, 16, 32] {
        let opts = at(r);
        g.bench_with_input(BenchmarkId::new("parse", r), &opts, |b, _| {
            b.iter(|| flexdyn_codegen::parse("m.lag", black_box(MODEL)).is_ok())
        });
        g.bench_with_input(BenchmarkId::new("check", r), &opts, |b, opts| {
            b.iter(|| flexdyn_codegen::check("m.lag", black_box(MODEL), opts).is_ok())
        });
        g.bench_with_input(BenchmarkId::new("derive", r), &opts, |b, opts| {
            b.iter(|| flexdyn_codegen::derive("m.lag", black_box(MODEL), opts).is_ok())
        });
        let d = match flexdyn_codegen::derive("m.lag", MODEL, &opts) {
            Ok(d) => d,
            Err(f) => panic!("derive at r = {r}:\n{f}"),
        };
        g.bench_with_input(BenchmarkId::new("emit", r), &d, |b, d| {
            b.iter(|| flexdyn_codegen::emit(black_box(d), "m.lag").map(|s| s.len()))
        });
    }
    g.finish();
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
