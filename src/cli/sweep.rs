//! `flexdyn sweep NAME FROM TO STEPS`: a parameter sweep, in parallel, written as CSV.

use std::path::PathBuf;

use flexdyn::app::AppError;
use flexdyn::app::sim::Settings;
use flexdyn::app::sweep::{Metric, linspace, progress, sweep};
use flexdyn::{input, output};

use super::simulate::ConfigArgs;

/// Options of `flexdyn sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The configuration key to vary, e.g. `link.h`, `hinge.Lf`, `G`.
    name: String,
    /// First value (SI units; may be negative, e.g. `-0.1`).
    #[arg(allow_hyphen_values = true)]
    from: String,
    /// Last value (SI units; equal to FROM when STEPS is 1).
    #[arg(allow_hyphen_values = true)]
    to: String,
    /// Number of values, evenly spaced, both ends included: 1 to 100000.
    #[arg(allow_hyphen_values = true)]
    steps: String,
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
    let from = input::parse_number("FROM", &args.from)?;
    let to = input::parse_number("TO", &args.to)?;
    let steps = input::parse_number("STEPS", &args.steps)?;
    if !(1.0..=100_000.0).contains(&steps) || steps.fract() != 0.0 {
        return Err(AppError::OutOfRange {
            key: "STEPS".into(),
            value: steps,
            range: "[1, 100000], a whole number".into(),
            unit: "1",
        }
        .into());
    }
    let steps = steps as usize;
    if steps == 1 && to != from {
        return Err(miette::miette!(
            "STEPS = 1 evaluates FROM alone, so TO ({}) would be ignored: give TO equal to \
             FROM ({}), or STEPS of 2 or more",
            input::shown(&args.to),
            input::shown(&args.from)
        ));
    }
    let values = linspace(from, to, steps);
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
    if let Some((column, row)) = table.first_non_finite() {
        return Err(miette::miette!(
            "{column} is not finite at {} = {}: the solution overflowed there",
            args.name,
            values[row]
        ));
    }
    match &args.out {
        Some(path) => table.write_csv(path)?,
        None => output::to_stdout(|w| table.write_csv_to(w))?,
    }
    Ok(())
}
