//! Derivation cost: `flexdyn_codegen::generate` (parse → check → derive → emit → formatted
//! source) of the compliant 3-RPR model at r = 1 … 32 modes per link, its phases, and the
//! modal-integral table a derivation at r modes produces, evaluated by quadrature: one
//! `modal_integral` per entry (`table/r`) and the whole table in one `modal_table` pass
//! (`modal_table/r`, what the generated `Integrals::compute` calls).
//!
//! `FLEXDYN_OPS_ONLY=1 cargo bench --bench derivation` prints the size table (lines and
//! operation counts per generated function, per model and per r) and exits without timing;
//! `scripts/build-loop.sh` uses it.

mod common;

use std::hint::black_box;
use std::time::Duration;

use std::collections::BTreeMap;

use criterion::{BenchmarkId, Criterion, criterion_group};
use flexdyn::models::compliant_3rpr;
use flexdyn_runtime::ModeShapes;
use flexdyn_runtime::quadrature::{
    Factor, MODAL_ORDER, ModalEntry, composite, modal_panels, modal_table,
};

const RS: [usize; 6] = [1, 2, 4, 8, 16, 32];

fn generate(r: usize) -> flexdyn_codegen::RustModule {
    match flexdyn_codegen::generate("compliant_3rpr.lag", common::MODEL, &common::at(r)) {
        Ok(g) => g,
        Err(f) => panic!("generate at r = {r}:\n{f}"),
    }
}

fn derivation(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for r in [1, 2, 3, 4, 8, 16, 32] {
        let opts = common::at(r);
        g.bench_with_input(BenchmarkId::from_parameter(r), &opts, |b, opts| {
            b.iter(|| {
                flexdyn_codegen::generate("compliant_3rpr.lag", black_box(common::MODEL), opts)
                    .map(|g| g.code.len())
            })
        });
    }
    g.finish();

    // The phases, to see where the time goes: derive = parse + check + derive + classify.
    let mut g = c.benchmark_group("phase");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for r in [3, 16] {
        let opts = common::at(r);
        g.bench_with_input(BenchmarkId::new("check", r), &opts, |b, opts| {
            b.iter(|| flexdyn_codegen::check("m.lag", black_box(common::MODEL), opts).is_ok())
        });
        g.bench_with_input(BenchmarkId::new("derive", r), &opts, |b, opts| {
            b.iter(|| flexdyn_codegen::derive("m.lag", black_box(common::MODEL), opts).is_ok())
        });
        let d = common::derive(r);
        g.bench_with_input(BenchmarkId::new("emit", r), &d, |b, d| {
            b.iter(|| flexdyn_codegen::emit(black_box(d), "m.lag").map(|s| s.len()))
        });
    }
    g.finish();
}

fn integrals(c: &mut Criterion) {
    let cfg = common::config();
    let params = cfg.model_params().expect("model parameters");
    let mut g = c.benchmark_group("modal_integrals");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    // The generated table at r = 3 (39 integrals).
    let shapes3 = common::basis(&cfg, 3);
    let p3 = compliant_3rpr::Params::from_lookup(|n| params.get(n).copied()).expect("params");
    let generated = compliant_3rpr::Integrals::compute(&p3, &shapes3).expect("integrals");
    let d3 = common::derive(3);
    let table3 = common::integral_table(&d3, &params, &shapes3);
    let names = compliant_3rpr::Integrals::NAMES;
    let scale3 = abs_scales(&d3, &params, &shapes3);
    let mut worst = 0.0_f64;
    for ((m, v), s) in d3.integrals.iter().zip(&table3).zip(&scale3) {
        assert!(names.contains(&m.name.as_str()), "{} not generated", m.name);
        let g = generated.get(&m.name).expect("generated integral");
        worst = worst.max((g - v).abs() / s);
    }
    println!(
        "modal integrals at r = 3: {} in the table; generated Integrals::compute (one modal_table pass) vs one modal_integral each: max |diff| / ∫|integrand| = {worst:.1e}",
        table3.len()
    );
    assert!(worst < 1e-12, "generated table disagrees: {worst:e}");
    g.bench_function("generated_compute/3", |b| {
        b.iter(|| compliant_3rpr::Integrals::compute(black_box(&p3), &shapes3).is_ok())
    });
    for r in [1, 2, 3, 4, 8, 16, 32] {
        let d = common::derive(r);
        let shapes = common::basis(&cfg, r);
        let (factors, each) = table_of(&d, &params);
        // Entries on the same interval share it, as in generated code.
        let mut bounds: Vec<(f64, f64)> = Vec::new();
        let mut entries: Vec<ModalEntry<'_>> = Vec::with_capacity(factors.len());
        for ((m, f), &iv) in d.integrals.iter().zip(&factors).zip(&each) {
            let k = match bounds.iter().position(|&b| b == iv) {
                Some(k) => k,
                None => {
                    bounds.push(iv);
                    bounds.len() - 1
                }
            };
            entries.push(ModalEntry::new(f, m.x_power, k));
        }
        let mut out = vec![0.0; entries.len()];
        modal_table(&shapes, &entries, &bounds, &mut out).expect("modal table");
        let one_each = common::integral_table(&d, &params, &shapes);
        let scale = abs_scales(&d, &params, &shapes);
        let worst = out
            .iter()
            .zip(&one_each)
            .zip(&scale)
            .map(|((a, b), s)| (a - b).abs() / s)
            .fold(0.0, f64::max);
        println!(
            "modal integrals at r = {r}: {} distinct integrals on {} interval(s); modal_table vs one modal_integral each: max |diff| / ∫|integrand| = {worst:.1e}",
            d.integrals.len(),
            bounds.len()
        );
        assert!(worst < 1e-12, "modal_table disagrees at r = {r}: {worst:e}");
        g.bench_with_input(BenchmarkId::new("table", r), &d, |b, d| {
            b.iter(|| common::integral_table(black_box(d), &params, &shapes).len())
        });
        g.bench_with_input(BenchmarkId::new("modal_table", r), &entries, |b, e| {
            b.iter(|| modal_table(&shapes, black_box(e), &bounds, &mut out).is_ok())
        });
    }
    // Building the basis itself (frequency-equation roots), for comparison.
    for r in [3, 32] {
        g.bench_with_input(BenchmarkId::new("basis", r), &r, |b, &r| {
            b.iter(|| common::basis(&cfg, black_box(r)))
        });
    }
    g.finish();
}

/// Each integral's factors and bounds (evaluated from the derivation's bound expressions).
fn table_of(
    d: &flexdyn_codegen::Derived,
    params: &BTreeMap<&'static str, f64>,
) -> (Vec<Vec<Factor>>, Vec<(f64, f64)>) {
    let lookup = |a: flexdyn_codegen::Atom| {
        params
            .get(flexdyn_codegen::value_name(d, a).as_str())
            .copied()
            .unwrap_or(f64::NAN)
    };
    d.integrals
        .iter()
        .map(|m| {
            let f = m
                .factors
                .iter()
                .map(|f| Factor::new(f.family as usize, f.mode as usize, f.deriv as u8))
                .collect();
            (f, (d.ctx.eval(m.lo, &lookup), d.ctx.eval(m.hi, &lookup)))
        })
        .unzip()
}

/// `∫|x^p Π factors|` of every integral (a finer rule), the scale of its rounding error: an
/// integral that vanishes by symmetry has no relative accuracy to speak of.
fn abs_scales(
    d: &flexdyn_codegen::Derived,
    params: &BTreeMap<&'static str, f64>,
    shapes: &flexdyn_runtime::basis::Basis,
) -> Vec<f64> {
    let (factors, bounds) = table_of(d, params);
    d.integrals
        .iter()
        .zip(factors.iter().zip(&bounds))
        .map(|(m, (fs, &(lo, hi)))| {
            let f = |x: f64| {
                let v: f64 = fs
                    .iter()
                    .map(|f| shapes.shape(f.family, f.mode, f.deriv, x))
                    .product();
                (v * x.powi(m.x_power as i32)).abs()
            };
            composite(f, lo, hi, MODAL_ORDER, 2 * modal_panels(fs)).expect("scale")
        })
        .collect()
}

/// Lines and operation counts per generated function, per model and per r.
fn ops_table() {
    println!("## Generated code size (lines, and +/−, *, powi, calls per function)\n");
    println!("| model | r | function | lines | + − | * | powi | calls |");
    println!("| --- | --: | --- | --: | --: | --: | --: | --: |");
    let mut rows: Vec<(String, usize, String)> = Vec::new();
    let mut models: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/models"))
        .expect("models folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .collect();
    models.sort();
    for path in &models {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let g = flexdyn_codegen::generate_path(
            path,
            &format!("models/{name}.lag"),
            &Default::default(),
        )
        .unwrap_or_else(|f| panic!("{f}"));
        rows.push((name, 0, g.code));
    }
    for r in RS {
        rows.push(("compliant_3rpr (r varied)".into(), r, generate(r).code));
    }
    let keep = [
        "new",
        "compute",
        "rhs",
        "accelerations",
        "parametric_stiffness",
        "coupling",
        "coriolis",
        "excitation",
        "energy",
    ];
    for (model, r, code) in &rows {
        let total_lines = code.lines().count();
        let r_txt = if *r == 0 {
            "ship".to_string()
        } else {
            r.to_string()
        };
        println!("| {model} | {r_txt} | (whole file) | {total_lines} | | | | |");
        for (f, o) in common::count_ops(code) {
            if keep.contains(&f.as_str()) {
                println!(
                    "| {model} | {r_txt} | `{f}` | {} | {} | {} | {} | {} |",
                    o.lines, o.add, o.mul, o.powi, o.calls
                );
            }
        }
    }
}

criterion_group!(benches, derivation, integrals);

fn main() {
    if std::env::var_os("FLEXDYN_OPS_ONLY").is_some() {
        ops_table();
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
