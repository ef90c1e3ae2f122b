//! `flexdyn reproduce [--out DIR]`: the data, plots and report behind Figures 4–10.

use std::path::PathBuf;

use flexdyn::app::reproduce::{Plan, reproduce};

use super::simulate::ConfigArgs;

/// Options of `flexdyn reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder for the CSV files, SVG plots and index.html (created if needed).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    #[command(flatten)]
    config: ConfigArgs,
}

/// Runs `flexdyn reproduce`.
pub fn run(args: Args) -> miette::Result<()> {
    let cfg = args.config.load()?;
    let reports = reproduce(&cfg, &args.out, Plan::default())?;
    let mut text = String::new();
    for r in &reports {
        text += &format!("{}: {} — {}\n", r.id, r.title, r.verdict.word());
    }
    text += &format!("wrote {}\n", args.out.join("index.html").display());
    flexdyn::output::print(text)?;
    Ok(())
}
