//! Property tests: no input makes the front end panic or hang, and every rejection points
//! inside the input.

use flexdyn_codegen::check_model as check;
use flexdyn_codegen::{Diagnostic, render};
use flexdyn_codegen::{parse_bytes, parse_syntax as parse};
use proptest::prelude::*;

mod mutate;

const SEED_MODELS: &[&str] = &[
    include_str!("../../models/compliant_3rpr.lag"),
    include_str!("../../models/cart_pendulum.lag"),
    include_str!("../../models/driven_oscillator.lag"),
];

/// Tokens and fragments a mutation may insert: the language's own pieces, so mutants get
/// past the lexer and exercise the parser and the checker.
const FRAGMENTS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    ",",
    "=",
    "+",
    "-",
    "*",
    "/",
    "^",
    "..",
    "\n",
    " ",
    "\t",
    "0",
    "1",
    "3",
    "0.5",
    "1e-3",
    "x",
    "i",
    "j",
    "t",
    "L",
    "delta",
    "delta[i, j]",
    "phi[j](x)",
    "W[i](x)",
    "der(",
    "diff(",
    "dx(",
    "integral(x, 0, L, ",
    "sum(i, ",
    "sum(j, ",
    "sin(",
    "model",
    "param",
    "coord",
    "index",
    "const",
    "basis",
    "field",
    "kinetic",
    "potential",
    "force",
    "prescribed",
    "in",
    "on",
    "\"",
    "//",
    "/*",
    "*/",
    "[kg m^2/s^2]",
    "µ",
    "type",
    "r#x",
    "@",
];

/// Every diagnostic has a span inside the input, and rendering it works.
fn well_placed(diags: &[Diagnostic], len: usize, text: &str) -> Result<(), TestCaseError> {
    prop_assert!(
        !diags.is_empty(),
        "a rejection carries at least one diagnostic"
    );
    for d in diags {
        prop_assert!(d.help.is_some(), "`{}` has no help sentence", d.code);
        prop_assert!(
            d.span.start <= d.span.end && d.span.end <= len,
            "{} at {:?} outside 0..{len}",
            d.code,
            d.span
        );
    }
    let out = render(diags, "fuzz.lag", text);
    prop_assert!(out.contains("fuzz.lag:"));
    Ok(())
}

fn run(text: &str) -> Result<(), TestCaseError> {
    match parse(text) {
        Err(d) => well_placed(&d, text.len(), text),
        Ok(model) => match check(&model) {
            Err(d) => well_placed(&d, text.len(), text),
            Ok(_) => Ok(()),
        },
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn mutated_models_never_panic(seed in 0..SEED_MODELS.len(), edits in prop::collection::vec(mutate::edit(), 1..6)) {
        let text = mutate::apply(SEED_MODELS[seed], &edits, FRAGMENTS);
        run(&text)?;
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,300}") {
        run(&text)?;
    }

    #[test]
    fn fragment_soup_never_panics(picks in prop::collection::vec(0..FRAGMENTS.len(), 0..120)) {
        let text: String = std::iter::once("model m\n")
            .chain(picks.iter().map(|&k| FRAGMENTS[k]))
            .collect();
        run(&text)?;
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        match parse_bytes(&bytes) {
            Ok(model) => {
                let _ = check(&model);
            }
            Err(d) => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                well_placed(&d, bytes.len(), &text)?;
            }
        }
    }
}

#[test]
fn the_unmutated_seeds_are_accepted() {
    for s in SEED_MODELS {
        let m = parse(s).map_err(|d| render(&d, "seed", s));
        assert!(m.as_ref().is_ok_and(|m| check(m).is_ok()), "{m:?}");
    }
}

/// Random expression text from the grammar.
fn expr_text() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        "[a-z][a-z0-9_]{0,3}",
        "[0-9]{1,3}",
        "[0-9]{1,2}\\.[0-9]{1,2}(e-?[0-9])?",
        "[a-z]\\[[ij], [0-9]\\]",
    ];
    leaf.prop_recursive(6, 64, 4, |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(vec!["+", "-", "*", "/", "^"]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("{a} {op} {b}")),
            inner.clone().prop_map(|a| format!("-{a}")),
            inner.clone().prop_map(|a| format!("({a})")),
            (
                prop::sample::select(vec!["sin", "der", "sum"]),
                prop::collection::vec(inner, 1..3)
            )
                .prop_map(|(f, args)| format!("{f}({})", args.join(", "))),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Printing a parsed expression gives text that parses to the same printed form.
    #[test]
    fn printing_round_trips(src in expr_text()) {
        let first = parse(&format!("model m\nkinetic = {src}\n"));
        // The strategy writes only grammatical text, so every case must parse.
        prop_assert!(first.is_ok(), "{src} did not parse: {:?}", first.as_ref().err());
        if let Ok(m) = first {
            let printed = match &m.items[..] {
                [flexdyn_codegen::ast::Item::Kinetic { value, .. }] => value.to_string(),
                _ => return Err(TestCaseError::fail("one kinetic item expected")),
            };
            let again = parse(&format!("model m\nkinetic = {printed}\n"));
            let reprinted = match again.as_ref().map(|m| &m.items[..]) {
                Ok([flexdyn_codegen::ast::Item::Kinetic { value, .. }]) => value.to_string(),
                other => return Err(TestCaseError::fail(format!("{printed} did not reparse: {other:?}"))),
            };
            prop_assert_eq!(reprinted, printed);
        }
    }
}
