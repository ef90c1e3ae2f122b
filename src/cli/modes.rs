//! `flexdyn modes` (under construction).

/// Options of `flexdyn modes`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `flexdyn modes`.
pub fn run(_args: Args) -> miette::Result<()> {
    Err(miette::miette!("`flexdyn modes` is not available yet"))
}
