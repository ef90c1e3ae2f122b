//! Subcommands of the `flexdyn` program, one module each.

use clap::{Parser, Subcommand};

mod check;
mod derive;
mod emit;
mod emit_c;
mod eval;
mod fmu;
mod hinge;
mod linearize;
mod modes;
mod reproduce;
mod simulate;
mod sweep;

/// flexdyn: derive, generate and solve the dynamics of flexible mechanisms.
#[derive(Debug, Parser)]
#[command(name = "flexdyn", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Report every diagnostic of a model (no code is generated).
    Check(check::Args),
    /// Evaluate a model's equations at one point through the interpreter (no rebuild).
    Eval(eval::Args),
    /// Print the derived equations, their classified pieces and the modal-integral table.
    Derive(derive::Args),
    /// Print the generated Rust module of a model (the bytes build.rs writes).
    Emit(emit::Args),
    /// Build an FMI 2.0 FMU (Model Exchange and Co-Simulation) of any model; a closed chain's
    /// is Co-Simulation only.
    Fmu(fmu::Args),
    /// Build a C library (shared and static) of any model, with its header.
    #[command(name = "emit-c")]
    EmitC(emit_c::Args),
    /// Natural frequencies and mode-shape roots of a clamped–clamped link.
    Modes(modes::Args),
    /// Linearise a compliant 3-RPR model about its motion (a closed chain on its constraint manifold): A, B, C, D and the modes.
    Linearize(linearize::Args),
    /// Flexure-hinge stiffness by each formula.
    Hinge(hinge::Args),
    /// Simulate a compliant 3-RPR model and write the time series as CSV.
    Simulate(simulate::Args),
    /// Sweep parameters (a range, a grid over several, or points from a CSV file), in parallel, and write a metric per point as CSV.
    Sweep(sweep::Args),
    /// Reproduce the paper's Figures 4–10: CSV data, SVG plots and an HTML report.
    Reproduce(reproduce::Args),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> miette::Result<()> {
    match cli.command {
        Command::Check(args) => check::run(args),
        Command::Derive(args) => derive::run(args),
        Command::Emit(args) => emit::run(args),
        Command::EmitC(args) => emit_c::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Fmu(args) => fmu::run(args),
        Command::Modes(args) => modes::run(args),
        Command::Hinge(args) => hinge::run(args),
        Command::Linearize(args) => linearize::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Reproduce(args) => reproduce::run(args),
    }
}

/// An error whose message has already been printed (a model's rendered diagnostics): the
/// program exits non-zero without printing more.
#[derive(Debug, thiserror::Error)]
#[error("errors were reported above")]
pub struct Reported;

impl miette::Diagnostic for Reported {}

/// Reads a model file for a subcommand: the path as shown in diagnostics, and its text. A
/// file that cannot be read, or is not UTF-8, is reported as a diagnostic.
pub fn load_model(path: &std::path::Path) -> miette::Result<(String, String)> {
    let shown = path.display().to_string();
    match flexdyn_codegen::read_model(path, &shown) {
        Ok(source) => Ok((shown, source)),
        Err(failure) => {
            eprintln!("{}", failure.rendered.trim_end());
            Err(Reported.into())
        }
    }
}

/// `n` and the noun, plural unless `n` is 1: "1 coordinate", "3 coordinates".
pub fn count(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// Splits a `NAME=VALUE` argument; the value must be a finite number.
pub fn parse_assignment(arg: &str) -> miette::Result<(String, f64)> {
    let (name, value) = flexdyn::input::split_assignment(arg, "m=1.5")?;
    let v = flexdyn::input::parse_number(&format!("the value of `{name}`"), value)?;
    Ok((name.to_string(), v))
}

/// Generator options shared by `check`, `derive`, `eval` and `emit`.
#[derive(Debug, Clone, clap::Args)]
pub struct GeneratorArgs {
    /// The largest number of terms one symbolic expansion may produce before the derivation
    /// stops with a diagnostic (a guard against models whose expansion explodes).
    #[arg(long, value_name = "N", default_value_t = flexdyn_codegen::Options::default().max_terms)]
    pub max_terms: usize,
}

impl GeneratorArgs {
    /// The generator's options.
    pub fn options(&self) -> flexdyn_codegen::GenerateOptions {
        flexdyn_codegen::GenerateOptions {
            limits: flexdyn_codegen::Options {
                max_terms: self.max_terms,
            },
            ..Default::default()
        }
    }
}
