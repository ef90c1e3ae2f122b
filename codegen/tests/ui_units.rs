//! Dimension checking, data driven: each case is a small model and the diagnostic codes
//! (with the dimensions they name) that it must produce; the shipped models must pass.

use flexdyn_codegen::check::check;
use flexdyn_codegen::check::units::{Dim, undeclared};
use flexdyn_codegen::syntax::parse;

/// The codes of the dimension diagnostics of `body` (declarations and statements after a
/// fixed header), each with its message.
fn diagnose(body: &str) -> Vec<(String, String)> {
    let src = format!("model m\n{body}\n");
    let model = match parse(&src) {
        Ok(m) => m,
        Err(d) => panic!("parse error in test case: {d:?}"),
    };
    match check(&model) {
        Ok(_) => Vec::new(),
        Err(ds) => ds
            .into_iter()
            .map(|d| (d.code.to_string(), d.message))
            .collect(),
    }
}

/// `expected` lists `code: message` lines; an empty list means the model is accepted.
fn check_dims(body: &str, expected: &[&str]) {
    let got: Vec<String> = diagnose(body)
        .into_iter()
        .map(|(c, m)| format!("{c}: {m}"))
        .collect();
    assert_eq!(got, expected, "for model body:\n{body}");
}

#[test]
fn shipped_models_pass() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("models folder")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .collect();
    entries.sort();
    for path in entries {
        let src = std::fs::read_to_string(&path).expect("model is UTF-8");
        let model = parse(&src).expect("model parses");
        let checked = check(&model).unwrap_or_else(|d| panic!("{}: {d:#?}", path.display()));
        assert_eq!(
            undeclared(&checked),
            Vec::<String>::new(),
            "{} declares every unit",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 6, "found only {n} models");
}
