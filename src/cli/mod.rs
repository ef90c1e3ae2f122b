//! Subcommands of the `flexdyn` program, one module each.

use clap::{Parser, Subcommand};

mod hinge;
mod modes;

/// flexdyn: derive, generate and solve the dynamics of flexible mechanisms.
#[derive(Debug, Parser)]
#[command(name = "flexdyn", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Natural frequencies and mode-shape roots of a clamped–clamped link.
    Modes(modes::Args),
    /// Flexure-hinge stiffness by each formula.
    Hinge(hinge::Args),
    /// Reproduce the paper's Figures 4–10 (not yet available).
    Reproduce,
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> miette::Result<()> {
    match cli.command {
        Command::Modes(args) => modes::run(args),
        Command::Hinge(args) => hinge::run(args),
        Command::Reproduce => Err(miette::miette!(
            "`flexdyn reproduce` is not available yet: it lands with the paper end-to-end work"
        )),
    }
}
