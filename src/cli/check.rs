//! `flexdyn check FILE`: every diagnostic of a model, without generating code.

use std::path::PathBuf;

use super::{GeneratorArgs, Reported, load_model};

/// Options of `flexdyn check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`.lag`).
    pub file: PathBuf,
    #[command(flatten)]
    pub generator: GeneratorArgs,
}

/// Parses, checks and derives the model (the derivation has diagnostics of its own, such as
/// a kinetic energy that is not quadratic in the velocities); prints a one-line summary or
/// every diagnostic.
pub fn run(args: Args) -> miette::Result<()> {
    let (shown, source) = load_model(&args.file)?;
    match flexdyn_codegen::derive(&shown, &source, &args.generator.options()) {
        Ok(d) => {
            println!(
                "{shown}: ok — model `{}`: {} coordinates, {} prescribed coordinates, {} parameters, {} modal integrals",
                d.name,
                d.coords.len(),
                d.prescribed.len(),
                d.params.len(),
                d.integrals.len()
            );
            Ok(())
        }
        Err(failure) => {
            eprint!("{}", failure.rendered);
            Err(Reported.into())
        }
    }
}
