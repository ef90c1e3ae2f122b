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
            "pub fn tangent(",
            "pub fn prescribed_tangent(",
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

/// Every generated module implements `GeneratedModel`, with the names its own tables use, the
/// units as written in the model file, and a constructor that agrees with `Model::new`.
#[test]
fn every_model_fulfils_the_contract() {
    use flexdyn::runtime::{GeneratedModel, NoShapes, SiUnit};
    fn names<const N: usize, const P: usize, M: GeneratedModel<N, P>>() -> Vec<&'static str> {
        M::PARAMETERS.iter().map(|q| q.name).collect()
    }
    macro_rules! check {
        ($m:ident) => {{
            use flexdyn::models::$m as m;
            assert_eq!(
                <m::Model as GeneratedModel<{ m::N }, { m::P }>>::NAME,
                m::NAME
            );
            assert_eq!(
                names::<{ m::N }, { m::P }, m::Model>(),
                m::Params::NAMES.to_vec()
            );
            let c = <m::Model as GeneratedModel<{ m::N }, { m::P }>>::COORDINATE_QUANTITIES;
            assert_eq!(c.map(|q| q.name), m::COORDINATES, stringify!($m));
            let pq = <m::Model as GeneratedModel<{ m::N }, { m::P }>>::PRESCRIBED_QUANTITIES;
            assert_eq!(pq.map(|q| q.name), m::PRESCRIBED, stringify!($m));
            assert_eq!(
                <m::Model as GeneratedModel<{ m::N }, { m::P }>>::INTEGRALS,
                &m::Integrals::NAMES[..]
            );
        }};
    }
    flexdyn::for_each_model!(check);

    // Units, in the file's text and in SI base units, of a model read by hand.
    use flexdyn::models::driven_oscillator as d;
    let params = <d::Model as GeneratedModel<{ d::N }, { d::P }>>::PARAMETERS;
    let c = params
        .iter()
        .find(|q| q.name == "c")
        .expect("c is a parameter");
    assert_eq!(c.unit, "N s/m");
    assert_eq!(
        c.si,
        SiUnit {
            kg: 1,
            m: 0,
            s: -1,
            rad: 0
        }
    );
    assert_eq!(c.doc, "viscous damping coefficient");
    let z = <d::Model as GeneratedModel<{ d::N }, { d::P }>>::PRESCRIBED_QUANTITIES[0];
    assert_eq!((z.name, z.unit), ("z", "m"));

    // The generic constructor builds what `Model::new` builds.
    let values = [("m", 2.0), ("k", 3.0), ("c", 0.5)];
    let lookup = |n: &str| values.iter().find(|(k, _)| *k == n).map(|(_, v)| *v);
    let generic = d::Model::from_lookup(lookup, &NoShapes).expect("all values given");
    let direct = d::Model::new(
        d::Params::from_lookup(lookup).expect("all values given"),
        d::Integrals::from_lookup(|_| None).expect("no integrals"),
    )
    .expect("a positive mass");
    assert_eq!(generic.params, direct.params);
    let missing = d::Model::from_lookup(|_| None, &NoShapes).expect_err("no values");
    assert!(missing.to_string().contains("m, k, c"), "{missing}");
    let basis = <flexdyn::models::compliant_3rpr::Model as GeneratedModel<9, 9>>::BASIS_FAMILIES;
    assert_eq!(basis, &["phi", "psi"]);
    assert_eq!(
        <flexdyn::models::compliant_3rpr::Model as GeneratedModel<9, 9>>::MODES,
        3
    );
}
