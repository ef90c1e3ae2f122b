//! Fuzzes the command line's `--set NAME=VALUE` overrides: the first byte picks a model's
//! defaults, the rest (as UTF-8) is a list of assignments, one per line, applied in order
//! with `Config::set` as `flexdyn simulate --set …` applies them. Each assignment is accepted
//! or refused with a typed error; after every accepted one the configuration is still valid
//! and everything derived from it before a solve (`model_params`) is finite or a typed error.
//! A panic, a hang, an accepted assignment that leaves an invalid configuration, a
//! non-finite derived value or an error whose message is empty is a finding.
#![no_main]

use flexdyn::app::{Config, ModelKind};
use libfuzzer_sys::fuzz_target;

/// A command line has a handful of overrides; beyond this the input is skipped.
const MAX_LEN: usize = 2048;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    if rest.len() > MAX_LEN {
        return;
    }
    let Ok(text) = std::str::from_utf8(rest) else {
        return; // arguments reach `set` as UTF-8 strings (clap refuses others)
    };
    let kinds: Vec<ModelKind> = ModelKind::all().collect();
    let kind = kinds[usize::from(pick) % kinds.len()];
    let mut cfg = Config::defaults(kind).expect("every model's defaults are valid");
    for assignment in text.lines() {
        match cfg.set(assignment) {
            Err(e) => assert!(!e.to_string().is_empty(), "an error without a message"),
            Ok(()) => {
                cfg.validate()
                    .unwrap_or_else(|e| panic!("`--set {assignment}` was accepted: {e}"));
                match cfg.model_params() {
                    Err(e) => assert!(!e.to_string().is_empty(), "an error without a message"),
                    Ok(params) => {
                        for (name, v) in params {
                            assert!(v.is_finite(), "{name} = {v} after `--set {assignment}`");
                        }
                    }
                }
            }
        }
    }
});
