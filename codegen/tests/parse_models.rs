//! Every model shipped in `models/` parses and checks cleanly, and its checked form has the
//! names the model is meant to have.

use std::path::Path;

use flexdyn_codegen::parse_syntax as parse;
use flexdyn_codegen::render;
use flexdyn_codegen::{Checked, SymbolKind, check_model as check};

fn load(name: &str) -> Checked {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let model = parse(&text).unwrap_or_else(|d| panic!("{}", render(&d, name, &text)));
    check(&model).unwrap_or_else(|d| panic!("{}", render(&d, name, &text)))
}

fn names(c: &Checked, pred: fn(&SymbolKind) -> bool) -> Vec<String> {
    let mut v: Vec<(usize, String)> = c
        .symbols
        .values()
        .filter(|s| pred(&s.kind))
        .map(|s| (s.order, s.name.clone()))
        .collect();
    v.sort();
    v.into_iter().map(|(_, n)| n).collect()
}

#[test]
fn every_model_checks() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .expect("models/ exists")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".lag"))
        .collect();
    files.sort();
    assert!(files.len() >= 6, "{files:?}");
    for f in &files {
        let c = load(f);
        let stem = f.trim_end_matches(".lag");
        assert_eq!(c.ast.name.name, stem, "model name matches the file name");
        assert!(
            c.ast
                .items
                .iter()
                .any(|i| matches!(i, flexdyn_codegen::ast::Item::Kinetic { .. }))
        );
    }
}

#[test]
fn compliant_3rpr_declares_the_paper_symbols() {
    let c = load("compliant_3rpr.lag");
    assert_eq!(c.consts["modes"].to_string(), "3");
    assert_eq!((c.indices["i"].lo, c.indices["i"].hi), (1, 3));
    assert_eq!((c.indices["j"].lo, c.indices["j"].hi), (1, 3));
    assert_eq!(
        names(&c, |k| matches!(k, SymbolKind::Param)),
        [
            "rho0", "rho1", "rhoI", "EI", "KAG", "L", "Lf", "mp", "Ip", "kx", "kth1", "kth2"
        ]
    );
    assert_eq!(
        names(&c, |k| matches!(k, SymbolKind::Prescribed)),
        ["u", "beta", "xp", "yp", "thp"]
    );
    assert_eq!(names(&c, |k| matches!(k, SymbolKind::Coord)), ["delta"]);
    assert_eq!(c.symbols["delta"].indices, ["i", "j"]);
    assert_eq!(
        names(&c, |k| matches!(k, SymbolKind::Basis { .. })),
        ["phi", "psi"]
    );
    assert_eq!(
        names(&c, |k| matches!(k, SymbolKind::Field { .. })),
        ["W", "gamma"]
    );
    assert_eq!(c.symbols["W"].args, ["x"]);
    assert!(matches!(&c.symbols["x"].kind, SymbolKind::Var { hi, .. } if hi.to_string() == "L"));
}

#[test]
fn variants_differ_where_the_errata_say() {
    let eb = load("compliant_3rpr_eb.lag");
    assert_eq!(
        names(&eb, |k| matches!(k, SymbolKind::Basis { .. })),
        ["phi"]
    );
    assert!(!eb.symbols.contains_key("KAG") && !eb.symbols.contains_key("rhoI"));
    let full = load("compliant_3rpr_full.lag");
    let text = format!("{:?}", full.ast.items);
    assert!(text.contains("\"beta\""));
    let t = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/compliant_3rpr_full.lag"),
    )
    .unwrap_or_default();
    assert!(t.contains("rhoI * (der(beta[i]) + der(gamma[i](x)))^2"));
}

#[test]
fn lumped_models() {
    let sp = load("spring_pendulum.lag");
    assert_eq!(
        names(&sp, |k| matches!(k, SymbolKind::Coord)),
        ["r", "theta"]
    );
    let cp = load("cart_pendulum.lag");
    assert_eq!(
        names(&cp, |k| matches!(k, SymbolKind::Coord)),
        ["x", "theta"]
    );
    let dr = load("driven_oscillator.lag");
    assert_eq!(names(&dr, |k| matches!(k, SymbolKind::Prescribed)), ["z"]);
}

/// The complete models in `docs/dsl.md` (```lag blocks) parse and check, and its table of
/// diagnostic codes lists every code the front end has.
#[test]
fn documentation_examples_check() {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/dsl.md"))
        .unwrap_or_default();
    let mut blocks = 0;
    for block in doc.split("```lag\n").skip(1) {
        let text = block.split("```").next().unwrap_or_default();
        let model = parse(text).unwrap_or_else(|d| panic!("{}", render(&d, "dsl.md", text)));
        check(&model).unwrap_or_else(|d| panic!("{}", render(&d, "dsl.md", text)));
        blocks += 1;
    }
    assert!(blocks >= 3, "{blocks} lag blocks");
    for (code, _) in flexdyn_codegen::CODES {
        assert!(
            doc.contains(&format!("| `{code}` |")),
            "docs/dsl.md lacks the code {code}"
        );
    }
}
