//! Fuzzes the whole generator on arbitrary bytes, as `flexdyn emit` runs it: non-UTF-8
//! input takes the `parse_bytes` path (one positioned `invalid-utf8` diagnostic), text goes
//! through `flexdyn_codegen::derive` (parse, check with dimensions, lower, Lagrange,
//! classify), and every model that derives is emitted (`flexdyn_codegen::emit`: constant
//! hoisting, CSE, blocks, tangents, constraints, the contract, prettyplease). A panic, a hang
//! (libFuzzer's `-timeout`), a rejection without a diagnostic, a diagnostic outside the input,
//! or an emission error on a model that derived is a finding.
#![no_main]

use flexdyn_codegen::parse_bytes;
use flexdyn_codegen::{GenerateOptions, Options, derive, emit};
use libfuzzer_sys::fuzz_target;

/// Inputs beyond this are skipped: models are small, and the work of a derivation grows
/// quickly with the text.
const MAX_LEN: usize = 4096;

fn in_input(spans: impl Iterator<Item = (usize, usize)>, len: usize) {
    let mut any = false;
    for (a, b) in spans {
        any = true;
        assert!(a <= b && b <= len, "diagnostic span {a}..{b} outside 0..{len}");
    }
    assert!(any, "a rejection without a diagnostic");
}

fuzz_target!(|data: &[u8]| {
    if data.len() > MAX_LEN {
        return;
    }
    match parse_bytes(data) {
        Err(d) => in_input(d.iter().map(|d| (d.span.start, d.span.end)), data.len()),
        Ok(_) => {
            let Ok(text) = std::str::from_utf8(data) else {
                panic!("non-UTF-8 input parsed");
            };
            // Bound the expansion so that each input's work stays small.
            let opts = GenerateOptions {
                limits: Options { max_terms: 20_000 },
                ..Default::default()
            };
            match derive("fuzz.lag", text, &opts) {
                Err(f) => in_input(
                    f.diagnostics.iter().map(|d| (d.span.start, d.span.end)),
                    data.len(),
                ),
                Ok(derived) => {
                    let code = emit(&derived, "fuzz.lag")
                        .unwrap_or_else(|e| panic!("a derived model failed to emit: {e}"));
                    assert!(
                        code.contains("pub struct Model"),
                        "emitted module without its Model"
                    );
                }
            }
        }
    }
});
