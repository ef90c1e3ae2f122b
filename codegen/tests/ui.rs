//! UI tests: every `tests/ui/*.lag` is a malformed model. Its first line,
//! `// expect: code code …`, lists the diagnostic codes it must produce (as a multiset), and
//! the rendered diagnostics are pinned by an insta snapshot per file. An optional second
//! line `// options: max-terms=N` sets the derivation's limits for that file.
//!
//! Each file goes through the whole front half, as `build.rs` and `flexdyn check` run it:
//! bytes → parse → check (names, indices, dimensions) → derive (lower, Lagrange, classify).

use flexdyn_codegen::CODES;
use flexdyn_codegen::parse_bytes;
use flexdyn_codegen::{Diagnostic, render};
use flexdyn_codegen::{GenerateOptions, derive};

/// The derivation options a fixture asks for on its second line.
fn options(text: &str, shown: &str) -> GenerateOptions {
    let mut opts = GenerateOptions::default();
    if let Some(line) = text
        .lines()
        .nth(1)
        .and_then(|l| l.strip_prefix("// options:"))
    {
        for kv in line.split_whitespace() {
            match kv.split_once('=') {
                Some(("max-terms", n)) => {
                    opts.limits.max_terms = n
                        .parse()
                        .unwrap_or_else(|_| panic!("{shown}: bad max-terms `{n}`"))
                }
                _ => panic!("{shown}: unknown option `{kv}`"),
            }
        }
    }
    opts
}

/// Derive-phase codes that do not carry a help sentence yet (none: every constructor in
/// `diagnostics::messages` gives one).
const DERIVE_WITHOUT_HELP: &[&str] = &[];

fn diagnose(bytes: &[u8], shown: &str) -> Vec<Diagnostic> {
    match (parse_bytes(bytes), std::str::from_utf8(bytes)) {
        (Ok(_), Ok(text)) => derive(shown, text, &options(text, shown))
            .err()
            .map(|f| f.diagnostics)
            .unwrap_or_default(),
        (Err(d), _) => d,
        (Ok(_), Err(_)) => panic!("{shown}: non-UTF-8 input parsed"),
    }
}

#[test]
fn ui() {
    let failures = std::cell::RefCell::new(Vec::new());
    let seen = std::cell::RefCell::new(std::collections::BTreeSet::new());
    let helpless = std::cell::RefCell::new(std::collections::BTreeSet::new());
    insta::glob!("ui/*.lag", |path| {
        let bytes = std::fs::read(path).unwrap_or_default();
        let text = String::from_utf8_lossy(&bytes);
        let file = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let shown = format!("tests/ui/{file}");
        let diags = diagnose(&bytes, &shown);
        assert!(!diags.is_empty(), "{shown} must be rejected");
        for d in &diags {
            if d.help.is_none() {
                if DERIVE_WITHOUT_HELP.contains(&d.code) {
                    helpless.borrow_mut().insert(d.code);
                } else {
                    failures
                        .borrow_mut()
                        .push(format!("{shown}: `{}` has no help sentence", d.code));
                }
            }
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
    // The known gap must stay exact: when the derive phase gains a help sentence, the code
    // leaves the list.
    let helpless = helpless.into_inner();
    let listed: std::collections::BTreeSet<&str> = DERIVE_WITHOUT_HELP.iter().copied().collect();
    assert_eq!(
        helpless, listed,
        "DERIVE_WITHOUT_HELP must list exactly the derive-phase codes seen without help"
    );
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
