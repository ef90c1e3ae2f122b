//! Test support shared by the root integration tests: the built `flexdyn` binary, and the
//! default 3-RPR simulation the solver-agreement tests compare.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::process::Command;

use flexdyn::app::sim::{self, Run, Settings};
use flexdyn::app::{AppError, Config, ModelKind, SolverKind};

/// Runs `flexdyn args…` (without `RUST_BACKTRACE`, so an error prints as a user sees it):
/// whether it succeeded, its standard output and its standard error.
pub fn flexdyn<S: AsRef<OsStr>>(args: &[S]) -> (bool, String, String) {
    let (code, out, err) = flexdyn_exit(args);
    (code == Some(0), out, err)
}

/// As [`flexdyn`], with the exit code (`None` when a signal ended the process).
pub fn flexdyn_exit<S: AsRef<OsStr>>(args: &[S]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the flexdyn binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The default Timoshenko 3-RPR simulation (the configuration's end time, 101 samples) with
/// `solver` at the tolerances given.
pub fn default_run(solver: SolverKind, rtol: f64, atol: f64) -> Result<Run, AppError> {
    let cfg = Config::defaults(ModelKind::TIMOSHENKO)?;
    let s = Settings {
        solver,
        rtol,
        atol,
        t_end: cfg.t_end(),
        samples: 101,
        rho_inf: 0.8,
    };
    sim::simulate(&cfg, &s)
}
