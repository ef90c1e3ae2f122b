//! The generated code compiles without a warning: every shipped model, the model variants the
//! benches build (at 1 mode, and at 8, where constant blocks are emitted as matrices), every
//! test-fixture model that generates (`codegen/tests/ui`, `fuzz/corpus/derive`), and the
//! complete models of `docs/dsl.md`, each emitted and included as
//! `mod name { include!("name.rs"); }` (the form `docs/cli.md` recommends, private, so every
//! item is unused) into one scratch crate with `#![deny(warnings)]`, checked once by cargo.
//!
//! The scratch crate lives in `target/generated-warnings/`, with its own target folder there,
//! so its dependencies (`flexdyn-runtime`, nalgebra) are checked once and reused by later runs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use flexdyn_codegen::GenerateOptions;

/// `(module source)` of every model to compile.
fn modules(root: &Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(root.join("models"))
        .expect("models/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .collect();
    paths.sort();
    let mut push = |shown: &str, text: &str, opts: &GenerateOptions| {
        let g = flexdyn_codegen::generate(shown, text, opts).unwrap_or_else(|f| panic!("{f}"));
        out.push((g.module, g.code));
    };
    for p in &paths {
        let text = std::fs::read_to_string(p).expect("a model");
        push(&p.display().to_string(), &text, &GenerateOptions::default());
    }
    let rpr = std::fs::read_to_string(root.join("models/compliant_3rpr.lag")).expect("3-RPR");
    let one = GenerateOptions::default()
        .with_const("modes", 1)
        .with_name("compliant_3rpr_r1");
    push("models/compliant_3rpr.lag", &rpr, &one);
    // At 8 modes the stiffness, mass, `K(t)` and energy blocks are emitted as constant
    // matrices multiplied with nalgebra (codegen/src/emit/blocks.rs).
    let eight = GenerateOptions::default()
        .with_const("modes", 8)
        .with_name("compliant_3rpr_r8");
    push("models/compliant_3rpr.lag", &rpr, &eight);
    // Every test-fixture model that generates (the diagnostic catalogue's and the fuzz
    // corpus's; most of them are bad models, which fail and are left out), under a name of
    // its own so that fixtures copying a shipped model do not clash with it.
    let before = out.len();
    for dir in ["codegen/tests/ui", "fuzz/corpus/derive"] {
        let mut fixtures: Vec<PathBuf> = std::fs::read_dir(root.join(dir))
            .expect("a fixture folder")
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "lag"))
            .collect();
        fixtures.sort();
        for p in fixtures {
            let Ok(text) = std::fs::read_to_string(&p) else {
                continue; // a fixture that is not UTF-8 on purpose
            };
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("fixture");
            let tag = if dir.starts_with("fuzz") {
                "fuzz"
            } else {
                "ui"
            };
            let opts = GenerateOptions::default().with_name(format!("fixture_{tag}_{stem}"));
            if let Ok(g) = flexdyn_codegen::generate(&p.display().to_string(), &text, &opts) {
                out.push((g.module, g.code));
            }
        }
    }
    assert!(out.len() > before, "no test-fixture model generated");
    // The complete models of the DSL reference (the ones that derive; some are fragments).
    let doc = std::fs::read_to_string(root.join("docs/dsl.md")).expect("docs/dsl.md");
    for (k, block) in doc.split("```lag\n").skip(1).enumerate() {
        let text = block.split("```").next().unwrap_or_default();
        if !text.trim_start().starts_with("model ") {
            continue;
        }
        let opts = GenerateOptions::default().with_name(format!("dsl_example_{k}"));
        if let Ok(g) = flexdyn_codegen::generate("docs/dsl.md", text, &opts) {
            out.push((g.module, g.code));
        }
    }
    out
}

#[test]
fn every_generated_module_compiles_without_warnings() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("target/generated-warnings");
    let src = dir.join("src");
    std::fs::create_dir_all(&src).expect("the scratch crate's folder");
    let mut lib = String::from("//! Every generated module, unused.\n#![deny(warnings)]\n");
    for (module, code) in modules(root) {
        std::fs::write(src.join(format!("{module}.rs")), code).expect("a module");
        let _ = writeln!(lib, "mod {module} {{\n    include!(\"{module}.rs\");\n}}");
    }
    std::fs::write(src.join("lib.rs"), lib).expect("lib.rs");
    let manifest = format!(
        "[package]\nname = \"generated-warnings\"\nversion = \"0.0.0\"\nedition = \"2024\"\npublish = false\n\n[dependencies]\nflexdyn-runtime = {{ path = {:?}, default-features = false }}\n\n[workspace]\n",
        root.join("runtime").display().to_string()
    );
    std::fs::write(dir.join("Cargo.toml"), manifest).expect("Cargo.toml");
    // The workspace's lock file, so the scratch crate resolves offline to the same versions.
    std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock")).expect("Cargo.lock");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = Command::new(cargo)
        .args(["check", "--offline", "--quiet", "--lib", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .env_remove("RUSTFLAGS")
        .output()
        .expect("cargo runs");
    assert!(
        output.status.success(),
        "the generated code does not compile cleanly:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
}
