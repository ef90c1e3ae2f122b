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
            flexdyn::output::print(format!(
                "{shown}: ok — model `{}`: {}, {}, {}, {}\n",
                d.name,
                super::count(d.coords.len(), "coordinate"),
                super::count(d.prescribed.len(), "prescribed coordinate"),
                super::count(d.params.len(), "parameter"),
                super::count(d.integrals.len(), "modal integral"),
            ))?;
            Ok(())
        }
        Err(failure) => {
            eprint!("{}", failure.rendered);
            Err(Reported.into())
        }
    }
}
