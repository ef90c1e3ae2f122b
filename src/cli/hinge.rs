//! `flexdyn hinge` (under construction).

/// Options of `flexdyn hinge`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `flexdyn hinge`.
pub fn run(_args: Args) -> miette::Result<()> {
    Err(miette::miette!("`flexdyn hinge` is not available yet"))
}
