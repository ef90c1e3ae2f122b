//! The generated Rust of every model: byte-identical from run to run, identical to what
//! `build.rs` wrote into `OUT_DIR`, and pinned by an insta snapshot (review changes with
//! `cargo insta review`).

use std::path::Path;

fn models() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
        .expect("models folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .map(|p| {
            let stem = p.file_stem().expect("stem").to_string_lossy().into_owned();
            (stem, std::fs::read_to_string(&p).expect("model text"))
        })
        .collect();
    v.sort();
    v
}

fn generate(name: &str, source: &str) -> String {
    flexdyn_codegen::generate(&format!("models/{name}.lag"), source, &Default::default())
        .unwrap_or_else(|f| panic!("{f}"))
        .code
}

#[test]
fn generation_is_deterministic_and_matches_the_build_script() {
    let models = models();
    assert!(
        models.len() >= 5,
        "expected the shipped models, found {}",
        models.len()
    );
    for (name, source) in &models {
        let first = generate(name, source);
        for _ in 0..3 {
            assert_eq!(
                first,
                generate(name, source),
                "{name}: generation differs between runs"
            );
        }
        let built = Path::new(flexdyn::models::GENERATED_DIR).join(format!("{name}.rs"));
        let built = std::fs::read_to_string(&built).expect("build.rs output");
        assert_eq!(first, built, "{name}: `flexdyn emit` and build.rs disagree");
    }
}

#[test]
fn generated_rust_snapshots() {
    for (name, source) in models() {
        insta::assert_snapshot!(format!("generated_{name}"), generate(&name, &source));
    }
}

#[test]
fn generated_code_has_no_unsafe_and_no_heap_types_in_the_hot_path() {
    for (name, source) in models() {
        let code = generate(&name, &source);
        assert!(
            !code.contains("unsafe"),
            "{name}: generated code contains `unsafe`"
        );
        // Vectors appear only in the error paths of the parameter lookups and in the
        // non-finite check; none may appear in the numeric methods.
        for f in [
            "pub fn rhs(",
            "pub fn mass_matrix(",
            "pub fn coupling(",
            "pub fn energy(",
        ] {
            let start = code.find(f).unwrap_or_else(|| panic!("{name}: no {f}"));
            let body = &code[start..];
            let end = body.find("\n    }\n").expect("end of function");
            let body = &body[..end];
            for heap in [
                "Vec<", "vec!", "Box<", "String", "format!", "DMatrix", "DVector",
            ] {
                assert!(!body.contains(heap), "{name}: {f} uses {heap}");
            }
        }
    }
}
