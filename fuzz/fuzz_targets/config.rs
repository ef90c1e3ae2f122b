//! Fuzzes the configuration files `flexdyn` reads (`--config FILE.toml`, the `models/*.toml`
//! defaults): arbitrary bytes as TOML over a model's defaults, as
//! `Config::from_toml_over_defaults` reads them. A configuration that is accepted must be
//! complete and valid (`validate`), and everything a run derives from it before solving
//! (`model_params`: the hinge stiffness by A.1–A.4, the areas, the geometry) must be finite
//! or a typed error. A panic, a hang, an accepted configuration that fails its own validation,
//! a non-finite derived value or an error whose message is empty is a finding.
#![no_main]

use flexdyn::app::Config;
use libfuzzer_sys::fuzz_target;

/// Configuration files are short; beyond this the input is skipped.
const MAX_LEN: usize = 4096;

fuzz_target!(|data: &[u8]| {
    if data.len() > MAX_LEN {
        return;
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return; // the CLI reads files as UTF-8 and reports a non-UTF-8 one as an I/O error
    };
    match Config::from_toml_over_defaults(text, "fuzz.toml", None) {
        Err(e) => assert!(!e.to_string().is_empty(), "an error without a message"),
        Ok(cfg) => {
            cfg.validate()
                .unwrap_or_else(|e| panic!("an accepted configuration fails validation: {e}"));
            match cfg.model_params() {
                Err(e) => assert!(!e.to_string().is_empty(), "an error without a message"),
                Ok(params) => {
                    for (name, v) in params {
                        assert!(v.is_finite(), "parameter {name} = {v} from an accepted file");
                    }
                }
            }
        }
    }
});
