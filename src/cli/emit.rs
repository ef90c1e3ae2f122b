//! `flexdyn emit FILE [-o OUT.rs]`: the generated Rust module of a model — the same bytes
//! `build.rs` writes — for use in another crate without this build script.

use std::path::PathBuf;

use super::{GeneratorArgs, Reported, load_model};

/// Options of `flexdyn emit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`.lag`).
    pub file: PathBuf,
    #[command(flatten)]
    pub generator: GeneratorArgs,
    /// Write the module here (atomically) instead of to standard output.
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
}

/// Generates the module and prints or writes it.
pub fn run(args: Args) -> miette::Result<()> {
    let (shown, source) = load_model(&args.file)?;
    let generated = match flexdyn_codegen::generate(&shown, &source, &args.generator.options()) {
        Ok(g) => g,
        Err(failure) => {
            eprint!("{}", failure.rendered);
            return Err(Reported.into());
        }
    };
    match args.out {
        None => flexdyn::output::print(&generated.code)?,
        Some(path) => flexdyn::output::write_atomic(&path, generated.code.as_bytes())?,
    }
    Ok(())
}
