//! UI tests: every `tests/ui/*.lag` is a malformed model. Its first line,
//! `// expect: code code …`, lists the diagnostic codes it must produce (as a multiset), and
//! the rendered diagnostics are pinned by an insta snapshot per file.

use flexdyn_codegen::check::check;
use flexdyn_codegen::diagnostics::messages::CODES;
use flexdyn_codegen::diagnostics::{Diagnostic, render};
use flexdyn_codegen::syntax::parse_bytes;

fn diagnose(bytes: &[u8]) -> Vec<Diagnostic> {
    match parse_bytes(bytes) {
        Ok(model) => check(&model).err().unwrap_or_default(),
        Err(d) => d,
    }
}

#[test]
fn ui() {
    let failures = std::cell::RefCell::new(Vec::new());
    let seen = std::cell::RefCell::new(std::collections::BTreeSet::new());
    insta::glob!("ui/*.lag", |path| {
        let bytes = std::fs::read(path).unwrap_or_default();
        let text = String::from_utf8_lossy(&bytes);
        let file = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let shown = format!("tests/ui/{file}");
        let diags = diagnose(&bytes);
        assert!(!diags.is_empty(), "{shown} must be rejected");
        for d in &diags {
            assert!(
                d.help.is_some(),
                "{shown}: `{}` has no help sentence",
                d.code
            );
            assert!(
                d.span.start <= bytes.len()
                    && d.span.end <= bytes.len()
                    && d.span.start <= d.span.end,
                "{shown}: span {:?} outside the input",
                d.span
            );
        }
        let expect_line = text.lines().next().unwrap_or_default();
        let mut expected: Vec<&str> = expect_line
            .strip_prefix("// expect:")
            .unwrap_or_else(|| panic!("{shown}: first line must be `// expect: codes`"))
            .split_whitespace()
            .collect();
        let mut got: Vec<&str> = diags.iter().map(|d| d.code).collect();
        seen.borrow_mut().extend(got.iter().copied());
        expected.sort_unstable();
        got.sort_unstable();
        let rendered = render(&diags, &shown, &text);
        if got != expected {
            failures.borrow_mut().push(format!(
                "{shown}: expected {expected:?}, got {got:?}\n{rendered}"
            ));
        }
        insta::assert_snapshot!(rendered);
    });
    let failures = failures.into_inner();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Every code emitted is in the table, and every code in the table has a fixture.
    let seen = seen.into_inner();
    let table: std::collections::BTreeSet<&str> = CODES.iter().map(|(c, _)| *c).collect();
    let unlisted: Vec<&&str> = seen.iter().filter(|c| !table.contains(**c)).collect();
    assert!(
        unlisted.is_empty(),
        "codes missing from CODES: {unlisted:?}"
    );
    let untested: Vec<&&str> = table.iter().filter(|c| !seen.contains(**c)).collect();
    assert!(
        untested.is_empty(),
        "codes without a ui fixture: {untested:?}"
    );
}
