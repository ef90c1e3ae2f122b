//! `flexdyn emit-c MODEL.lag -o DIR`: a C library (shared and static) of any model, and
//! its header.

use std::path::PathBuf;

use flexdyn::embed::c::{CLibRequest, emit_c};

use super::count;

/// Options of `flexdyn emit-c`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`.lag`), in `models/` or anywhere else.
    pub file: PathBuf,
    /// The folder to write `<model>.h`, the libraries and `crate/` into (created if missing).
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: PathBuf,
    /// Where the library's crate is built (default: target/embed-build of the flexdyn
    /// checkout, shared by every build so dependencies compile once).
    #[arg(long, value_name = "DIR")]
    pub build_dir: Option<PathBuf>,
}

/// Builds the library and says what it wrote.
pub fn run(args: Args) -> miette::Result<()> {
    let report = emit_c(&CLibRequest {
        model: args.file,
        out: args.out,
        build_dir: args.build_dir,
    })?;
    let i = &report.info;
    flexdyn::output::print(format!(
        "wrote {}, {} and {} (C library of model `{}`: {}, {} prescribed, {}, {})\n",
        report.header.display(),
        report.shared.display(),
        report.static_lib.display(),
        i.name,
        count(i.coords.len(), "coordinate"),
        i.prescribed.len(),
        count(i.params.len(), "parameter"),
        count(i.integrals.len(), "modal integral"),
    ))?;
    Ok(())
}
