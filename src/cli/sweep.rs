//! `flexdyn sweep NAME FROM TO STEPS`: a parameter sweep, in parallel, written as CSV.

use std::path::PathBuf;

use flexdyn::app::AppError;
use flexdyn::app::sim::Settings;
use flexdyn::app::sweep::{Metric, linspace, progress, sweep};
use flexdyn::output;

use super::simulate::ConfigArgs;

/// Options of `flexdyn sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration key to vary, e.g. `link.h`, `hinge.Lf`, `G`.
    name: String,
    /// First value (SI units).
    from: f64,
    /// Last value (SI units).
    to: f64,
    /// Number of values, evenly spaced, both ends included.
    steps: usize,
    #[command(flatten)]
    config: ConfigArgs,
    /// max_w_mid, max_w1_mid, max_w_l5 (m) or freq1, freq2, freq3 (Hz).
    #[arg(long, default_value = "max_w_mid")]
    metric: String,
    /// Write the table to this CSV file (default: print it on standard output).
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
}

/// Runs `flexdyn sweep`.
pub fn run(args: Args) -> miette::Result<()> {
    let cfg = args.config.load()?;
    let metric = Metric::parse(&args.metric)?;
    if !(1..=100_000).contains(&args.steps) {
        return Err(AppError::OutOfRange {
            key: "STEPS".into(),
            value: args.steps as f64,
            range: "[1, 100000]".into(),
            unit: "1",
        }
        .into());
    }
    let values = linspace(args.from, args.to, args.steps);
    let bar = progress(values.len() as u64, &format!("sweep {}", args.name));
    let table = sweep(
        &cfg,
        &args.name,
        &values,
        metric,
        &Settings::from_config(&cfg),
        &bar,
    )?;
    bar.finish_and_clear();
    match &args.out {
        Some(path) => table.write_csv(path)?,
        None => output::to_stdout(|w| table.write_csv_to(w))?,
    }
    Ok(())
}
