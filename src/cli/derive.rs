//! `flexdyn derive FILE [--format text|latex|json]`: the derived equations, their classified
//! pieces and the modal-integral table, straight from the generator (no rebuild).

use std::path::PathBuf;

use super::{GeneratorArgs, Reported, load_model};

/// Output formats of `flexdyn derive`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Readable text: each equation, its pieces M, K0, K(t), N, C, F, and the integral table.
    Text,
    /// LaTeX `align*` environments.
    Latex,
    /// A JSON summary (documented in docs/cli.md).
    Json,
}

/// Options of `flexdyn derive`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`.lag`).
    pub file: PathBuf,
    #[command(flatten)]
    pub generator: GeneratorArgs,
    /// The output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// Derives and prints.
pub fn run(args: Args) -> miette::Result<()> {
    let (shown, source) = load_model(&args.file)?;
    let d = match flexdyn_codegen::derive(&shown, &source, &args.generator.options()) {
        Ok(d) => d,
        Err(failure) => {
            eprint!("{}", failure.rendered);
            return Err(Reported.into());
        }
    };
    let text = match args.format {
        Format::Text => flexdyn_codegen::render_text(&d),
        Format::Latex => flexdyn_codegen::render_latex(&d),
        Format::Json => {
            let s = flexdyn_codegen::summary(&d);
            serde_json::to_string_pretty(&s).map_err(|e| miette::miette!("{e}"))? + "\n"
        }
    };
    flexdyn::output::print(text)?;
    Ok(())
}
