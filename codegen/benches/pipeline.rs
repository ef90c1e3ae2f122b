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
use flexdyn_codegen::Options;

/// The shipped model; its `const modes = 3` is replaced to vary r.
const MODEL: &str = include_str!("../../models/compliant_3rpr.lag");

fn model_text(r: usize) -> String {
    let from = "const modes = 3";
    assert!(
        MODEL.contains(from),
        "models/compliant_3rpr.lag lost `{from}`"
    );
    MODEL.replacen(from, &format!("const modes = {r}"), 1)
}

fn pipeline(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for r in [1, 2, 3, 4, 8, 16, 32] {
        let text = model_text(r);
        g.bench_with_input(BenchmarkId::from_parameter(r), &text, |b, text| {
            b.iter(|| {
                flexdyn_codegen::generate("m.lag", black_box(text), &Options::default())
                    .map(|g| g.code.len())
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
        let text = model_text(r);
        g.bench_with_input(BenchmarkId::new("parse", r), &text, |b, text| {
            b.iter(|| flexdyn_codegen::parse("m.lag", black_box(text)).is_ok())
        });
        g.bench_with_input(BenchmarkId::new("check", r), &text, |b, text| {
            b.iter(|| flexdyn_codegen::check("m.lag", black_box(text)).is_ok())
        });
        g.bench_with_input(BenchmarkId::new("derive", r), &text, |b, text| {
            b.iter(|| {
                flexdyn_codegen::derive("m.lag", black_box(text), &Options::default()).is_ok()
            })
        });
        let d = match flexdyn_codegen::derive("m.lag", &text, &Options::default()) {
            Ok(d) => d,
            Err(f) => panic!("derive at r = {r}:\n{f}"),
        };
        g.bench_with_input(BenchmarkId::new("emit", r), &d, |b, d| {
            b.iter(|| flexdyn_codegen::emit::emit(black_box(d), "m.lag").map(|s| s.len()))
        });
    }
    g.finish();
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
