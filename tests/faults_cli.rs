//! Numeric faults and bad input, end to end through the built `flexdyn` binary: each must exit
//! non-zero with a message that names the offending thing, never a panic or a backtrace, and a
//! failed run must leave no output file and no temporary file behind.

use std::path::Path;
use std::process::Command;

/// Runs `flexdyn args…` and returns (exit code, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the flexdyn binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts that `flexdyn args…` fails cleanly and that its message contains every one of
/// `expected`.
fn check(args: &[&str], expected: &[&str]) {
    let (code, err) = run(args);
    assert_ne!(code, Some(0), "{args:?} succeeded; stderr: {err}");
    assert!(code.is_some(), "{args:?} was killed by a signal");
    for e in expected {
        assert!(
            err.contains(e),
            "{args:?}: `{e}` missing from stderr:\n{err}"
        );
    }
    for bad in ["panicked", "RUST_BACKTRACE", "unwrap"] {
        assert!(!err.contains(bad), "{args:?}: `{bad}` in stderr:\n{err}");
    }
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn numeric_faults_are_typed_errors_that_say_where() {
    // A negative density would make the mass matrix indefinite: the configuration rejects it
    // first, naming the key, its unit and the valid range.
    check(
        &["simulate", "--set", "link.rho=-2700", "--samples", "11"],
        &["link.rho", "-2700", "kg/m^3", "out of range (0, 1e5]"],
    );
    // Tolerances far below f64 resolution: the step underflows, at a stated time.
    check(
        &[
            "simulate",
            "--rtol",
            "1e-30",
            "--atol",
            "1e-300",
            "--samples",
            "11",
        ],
        &["step size underflow at t = 0 s", "tolerances are too tight"],
    );
    // A vanishing shear modulus: the frequency-equation root finder finds no roots.
    check(
        &["simulate", "--set", "link.G=1e-300", "--samples", "11"],
        &["mode shapes", "found only 0 of 3 roots", "check L, I, A, G"],
    );
    // An absurd number of modes is refused before the root finder runs.
    check(
        &["modes", "--count", "100000"],
        &["--count 100000", "1..=1000"],
    );
}

#[test]
fn huge_values_are_printed_readably() {
    // Before the fix, 1e300 was printed as three hundred digits.
    check(
        &["simulate", "--set", "link.G=1e300", "--samples", "11"],
        &["`link.G` = 1e300 Pa is out of range (0, 1e12]"],
    );
}

#[test]
fn bad_command_lines_are_clear_errors() {
    check(&["simulate", "--bogus"], &["unexpected argument '--bogus'"]);
    check(&["frobnicate"], &["unrecognized subcommand 'frobnicate'"]);
    check(&["simulate", "--set", "foo"], &["`foo`", "NAME=VALUE"]);
    check(&["simulate", "--set", "G=abc"], &["`abc`", "G"]);
    check(
        &["simulate", "--set", "nosuchkey=1"],
        &["unknown", "`nosuchkey`"],
    );
    check(
        &["simulate", "--model", "nope"],
        &["unknown model `nope`", "compliant_3rpr_eb"],
    );
    check(&["simulate", "--solver", "euler"], &["`euler`", "rkf45"]);
    check(&["simulate", "--samples", "many"], &["'many'", "--samples"]);
    check(
        &["simulate", "--config", "/no/such/file.toml"],
        &["/no/such/file.toml", "No such file"],
    );
    check(&["check", "/no/such/model.lag"], &["/no/such/model.lag"]);
    // The cause of an I/O error is said once, not once in the message and again as its source.
    let (_, err) = run(&["simulate", "--config", "/no/such/file.toml"]);
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

#[test]
fn a_malformed_config_file_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bad.toml");
    std::fs::write(&cfg, "[link\nG = ").unwrap();
    let cfg = cfg.to_str().unwrap();
    check(
        &["simulate", "--config", cfg],
        &["bad.toml", "not valid TOML"],
    );
}

#[test]
fn a_failed_simulation_leaves_no_partial_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let out_s = out.to_str().unwrap();
    check(
        &[
            "simulate",
            "--rtol",
            "1e-30",
            "--atol",
            "1e-300",
            "--samples",
            "11",
            "--out",
            out_s,
        ],
        &["step size underflow"],
    );
    assert!(!out.exists());
    assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
}

#[test]
fn an_unwritable_output_is_an_error_and_leaves_no_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    // The output path is an existing directory: the final rename must fail.
    let out = dir.path().join("x.csv");
    std::fs::create_dir(&out).unwrap();
    let out_s = out.to_str().unwrap();
    check(&["simulate", "--samples", "11", "--out", out_s], &["x.csv"]);
    assert!(out.is_dir());
    assert_eq!(names(dir.path()), vec!["x.csv".to_string()]);
    // A folder that does not exist.
    let missing = dir.path().join("no/such/x.csv");
    check(
        &[
            "simulate",
            "--samples",
            "11",
            "--out",
            missing.to_str().unwrap(),
        ],
        &["no/such/x.csv"],
    );
    assert_eq!(names(dir.path()), vec!["x.csv".to_string()]);
}
