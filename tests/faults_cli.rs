//! Numeric faults and bad input, end to end through the built `flexdyn` binary: each must exit
//! non-zero with a message that names the offending thing, never a panic or a backtrace, and a
//! failed run must leave no output file and no temporary file behind.

mod support;

use std::path::Path;
use std::process::Command;

/// Runs `flexdyn args…` and returns (exit code, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let (code, _, err) = support::flexdyn_exit(args);
    (code, err)
}

/// Asserts that `flexdyn args…` fails cleanly and that its message contains every one of
/// `expected`.
fn check(args: &[&str], expected: &[&str]) {
    let (code, err) = run(args);
    let err = unwrapped(&err);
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

/// A report with miette's line wrapping undone (`│` continuation lines joined by a space), so
/// that a sentence can be looked for whole.
fn unwrapped(report: &str) -> String {
    report
        .lines()
        .map(|l| l.trim_start().trim_start_matches(['│', '×']).trim())
        .collect::<Vec<_>>()
        .join(" ")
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
    // A notch radius in range but 1e-310 m: Lobontiu's k_x overflows; the hinge springs of the
    // closed chain are refused, naming the key, rather than reaching the controller as inf.
    // (At 1e-33 m, where the printed (A.2) cancelled to k_x = inf, the stiffness is now
    // finite, runtime/tests/hinge.rs; the run then fails as a typed step-size error.)
    check(
        &[
            "simulate",
            "--model",
            "compliant_3rpr_free",
            "--set",
            "hinge.R=1e-310",
            "--samples",
            "11",
        ],
        &["hinge.kx", "overflow", "hinge.R = 1e-310 m"],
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

/// A reader that goes away (`flexdyn simulate | head -1`) ends the run quietly with status 0,
/// as ripgrep and the coreutils do; before, it was a panic with a backtrace and status 101.
#[test]
fn a_closed_pipe_ends_the_run_quietly() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    // Far more than a pipe's buffer (64 KiB), so the writes after the reader left fail.
    let args = ["simulate", "--samples", "200000"];
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader is dropped here: the pipe is closed with most of the output unread.
    assert!(first.starts_with("t,"), "{first}");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.is_empty(), "stderr not empty:\n{err}");
}

/// A full disk behind standard output is a plain error that names standard output.
#[test]
#[cfg(target_os = "linux")]
fn a_full_standard_output_is_a_plain_error() {
    for args in [
        &["simulate", "--samples", "11"][..],
        &["modes"][..],
        &["check", "models/compliant_3rpr.lag"][..],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
            .args(args)
            .env_remove("RUST_BACKTRACE")
            .stdout(full)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("cannot write standard output: No space left on device"),
            "{args:?}: {err}"
        );
        for bad in ["panicked", "RUST_BACKTRACE"] {
            assert!(!err.contains(bad), "{args:?}: {err}");
        }
    }
}

/// The temporaries `.NAME.*.tmp` of `name` in `dir`.
fn temporaries(dir: &Path, name: &str) -> Vec<String> {
    names(dir)
        .into_iter()
        .filter(|n| n.starts_with(&format!(".{name}.")) && n.ends_with(".tmp"))
        .collect()
}

/// SIGINT or SIGTERM while a large CSV is being written removes the temporary file and exits
/// 128 + the signal (130, 143), as shells report; before, each interrupt left a temporary of
/// up to hundreds of MB behind.
#[test]
#[cfg(target_os = "linux")]
fn an_interrupt_while_writing_leaves_no_file_behind() {
    use std::time::{Duration, Instant};
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<_> = [("INT", "int.csv", 130), ("TERM", "term.csv", 143)]
        .into_iter()
        .map(|(signal, name, code)| {
            let child = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
                .args(["simulate", "--samples", "300000", "--out", name])
                .current_dir(dir.path())
                .spawn()
                .unwrap();
            (signal, name, code, child)
        })
        .collect();
    for (signal, name, code, mut child) in runs {
        // Wait until the output is being written, then interrupt.
        let start = Instant::now();
        while temporaries(dir.path(), name).is_empty() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "{name}: the run ended before its output was being written"
            );
            assert!(
                start.elapsed() < Duration::from_secs(300),
                "{name}: no temporary"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        let pid = child.id().to_string();
        let sent = Command::new("kill")
            .args([format!("-{signal}"), pid])
            .status()
            .unwrap();
        assert!(sent.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "{name}: {status:?}");
        assert!(
            temporaries(dir.path(), name).is_empty(),
            "{name}: {:?}",
            names(dir.path())
        );
    }
    // Both were interrupted while writing: no final file either (outputs are whole or absent).
    assert!(names(dir.path()).is_empty(), "{:?}", names(dir.path()));
}

/// A temporary left by a killed run (SIGKILL cannot be caught) is swept by the next run that
/// writes the same output; another output's temporary, and a running process's, stay.
#[test]
#[cfg(target_os = "linux")]
fn the_next_run_sweeps_stale_temporaries_of_its_output() {
    let dir = tempfile::tempdir().unwrap();
    // pid_max is at most 2^22 on Linux: no process has this id.
    let stale = ".s.csv.4194305.tmp";
    let other = ".t.csv.4194305.tmp";
    let running = format!(".s.csv.{}.tmp", std::process::id());
    for f in [stale, other, &running] {
        std::fs::write(dir.path().join(f), b"partial").unwrap();
    }
    let out = dir.path().join("s.csv");
    let (code, err) = run(&[
        "simulate",
        "--samples",
        "11",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");
    let mut expected = vec![other.to_string(), running, "s.csv".to_string()];
    expected.sort();
    assert_eq!(names(dir.path()), expected);
}

/// Runs `flexdyn args…` and returns (exit code, stdout, stderr).
fn run_out(args: &[&str]) -> (Option<i32>, String, String) {
    support::flexdyn_exit(args)
}

/// No nonsense with exit 0: one table of ranges for every command, tolerances that give
/// meaningful results, and results that overflow are errors that say what overflowed.
#[test]
fn no_nonsense_with_exit_zero() {
    // `modes` accepted K = 2 that `simulate` refuses: the same range now.
    check(
        &["modes", "--set", "K=2"],
        &["`link.K` = 2 is out of range (0, 1]"],
    );
    check(
        &["simulate", "--set", "K=2", "--samples", "11"],
        &["`link.K` = 2 is out of range (0, 1]"],
    );
    check(
        &["hinge", "--set", "t=1"],
        &["`hinge.t` = 1 m is out of range (0, 0.1]"],
    );
    // In range, but the stiffness overflows: an error naming it, not `inf` with exit 0.
    check(
        &["hinge", "--set", "R=1e-310"],
        &["by Lobontiu's formula is inf: the parameters overflow it"],
    );
    // Valid but extreme values: what overflows or underflows is named, not printed as inf, 0
    // or three hundred digits.
    check(
        &["modes", "--set", "rho=1e-300"],
        &["the second-spectrum cut-off ω_c is inf: the parameters overflow it"],
    );
    // A frequency that underflows to zero is named as an underflow, not an overflow.
    check(
        &["modes", "--set", "E=1e-300", "--set", "I=1e-300"],
        &["ω of mode 1 is 0: the parameters underflow it"],
    );
    // A tiny but representable I is a valid answer, not an error: the Timoshenko frequencies
    // approach Euler–Bernoulli's, p₁ → (4.7300…)², with ω = p √(EI/ρA) / L².
    let (code, out, err) = run_out(&["modes", "--set", "I=1e-300", "--json"]);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (p1, omega1) = (
        v["modes"][0]["p"].as_f64().unwrap(),
        v["modes"][0]["omega_rad_s"].as_f64().unwrap(),
    );
    let beta_l = 4.730_040_744_862_704_f64;
    assert!((p1 - beta_l * beta_l).abs() < 1e-8, "p₁ = {p1}");
    let (l, e, a, rho) = (0.05249_f64, 7.1e10_f64, 1.8e-5_f64, 2770.0_f64);
    let expected = p1 * (e * 1e-300 / (rho * a)).sqrt() / (l * l);
    assert!(
        (omega1 / expected - 1.0).abs() < 1e-9,
        "ω₁ = {omega1}, expected {expected}"
    );
    check(
        &["hinge", "--set", "E=1e-300"],
        &["by Lobontiu's formula is 0: the parameters underflow it"],
    );
    let (code, out, err) = run_out(&["simulate", "--t-end", "1e-300", "--samples", "3"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.lines().all(|l| l.len() < 300), "{out}");
    assert!(out.lines().nth(2).unwrap().starts_with("5e-301,"), "{out}");
    // rtol = 1 reported a 2.8e5 m deflection: out of the range the measurement supports.
    check(
        &["simulate", "--rtol", "1", "--samples", "11"],
        &[
            "`solver.rtol` = 1 is out of range (0, 0.01]",
            "error control",
        ],
    );
    check(
        &["simulate", "--atol", "1", "--samples", "11"],
        &["`solver.atol` = 1 m is out of range (0, 1e-6]"],
    );
    // At the edge of the range the answer is still the right one (within 0.2 % of rtol 1e-8).
    let max_w = |rtol: &str| -> f64 {
        let (code, out, err) = run_out(&["simulate", "--rtol", rtol, "--samples", "11", "--json"]);
        assert_eq!(code, Some(0), "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        v["max_abs_w_mid_m"][0].as_f64().unwrap()
    };
    let (edge, tight) = (max_w("1e-2"), max_w("1e-8"));
    assert!((edge / tight - 1.0).abs() < 2e-3, "{edge} vs {tight}");
}

/// Options do what they say, or are refused.
#[test]
fn options_do_what_they_say() {
    // `reproduce --model …` changed nothing: refused before any work.
    for args in [
        &["reproduce", "--model", "compliant_3rpr_eb"][..],
        &["reproduce", "--set", "model=compliant_3rpr_eb"][..],
    ] {
        check(args, &["reproduce takes no model"]);
    }
    // STEPS = 1 ignored TO silently.
    check(
        &["sweep", "h", "0.001", "0.002", "1"],
        &[
            "STEPS = 1 evaluates FROM alone",
            "TO (0.002) would be ignored",
        ],
    );
    // `inf` was reported as "`link.h` = NaN".
    check(
        &["sweep", "h", "0.001", "inf", "3"],
        &["TO is `inf`, which is not a finite number"],
    );
    // Negative numbers are values, then checked against their range, not a parser hint
    // about `--`.
    check(
        &["simulate", "--rtol", "-1e-8"],
        &["`solver.rtol` = -1e-8 is out of range"],
    );
    check(
        &["simulate", "--t-end", "-1"],
        &["`solver.t_end` = -1 s is out of range (0, 1000]"],
    );
    let (code, out, err) = run_out(&["sweep", "thp", "-0.1", "0.1", "5", "--metric", "freq1"]);
    assert_eq!(code, Some(0), "{err}");
    let keys: Vec<&str> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(keys, ["-0.1", "-0.05", "0", "0.05", "0.1"], "{out}");
}

/// Configuration files: keys live in tables, numbers are numbers.
#[test]
fn configuration_files_say_where_keys_go() {
    let dir = tempfile::tempdir().unwrap();
    let file = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let top = file("top.toml", "G = 1e9\n");
    check(
        &["simulate", "--config", &top],
        &["`G` is at the top level", "keys live in tables", "`link.G`"],
    );
    let (_, err) = run(&["simulate", "--config", &top]);
    assert!(!err.contains("did you mean `G`"), "{err}");
    let quoted = file("quoted.toml", "[solver]\nsamples = \"11\"\n");
    check(
        &["simulate", "--config", &quoted],
        &["`solver.samples`", "without quotes", "quoted.toml"],
    );
}

/// Output a person reads.
#[test]
fn output_a_person_reads() {
    // Grid keys are the decimals of the grid, not 0.0045000000000000005.
    let (code, out, err) = run_out(&["sweep", "h", "0.001", "0.005", "9", "--metric", "freq1"]);
    assert_eq!(code, Some(0), "{err}");
    let keys: Vec<&str> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(
        keys,
        [
            "0.001", "0.0015", "0.002", "0.0025", "0.003", "0.0035", "0.004", "0.0045", "0.005"
        ]
    );
    // "1 coordinate", not "1 coordinates".
    let (code, out, err) = run_out(&["check", "models/driven_oscillator.lag"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        out.contains("1 coordinate, 1 prescribed coordinate, 3 parameters, 0 modal integrals"),
        "{out}"
    );
    // A whole number, said as a sentence.
    check(
        &["simulate", "--samples", "2.5"],
        &["`solver.samples` = `2.5`: expected a whole number in [2, 1e6]"],
    );
    // A 100 KB argument is not echoed back whole.
    let x = "x".repeat(100_000);
    let (value, name, hinge) = (format!("G={x}"), format!("{x}=1"), format!("t={x}"));
    for args in [
        &["simulate", "--set", &value][..],
        &["simulate", "--set", &name][..],
        &["simulate", "--solver", &x][..],
        &["modes", "--set", &name][..],
        &["hinge", "--set", &hinge][..],
        &[x.as_str()][..],
    ] {
        let (code, err) = run(args);
        assert!(matches!(code, Some(1 | 2)), "{code:?}");
        assert!(err.len() < 1000, "{} bytes of error", err.len());
        assert!(unwrapped(&err).contains("(100000 bytes)"), "{err}");
    }
    // The sample count has a limit that says why (1e7 samples took 4.5 GB for a summary).
    check(
        &["simulate", "--samples", "10000000", "--json"],
        &["[2, 1e6]", "in memory"],
    );
}
