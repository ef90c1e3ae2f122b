//! `flexdyn sweep NAME FROM TO STEPS [--shard K/N]`: a parameter sweep, in parallel, written as
//! CSV; `flexdyn sweep merge SHARD.csv…` joins the shards into the file one run writes.

use std::path::PathBuf;

use flexdyn::app::AppError;
use flexdyn::app::sim::Settings;
use flexdyn::app::sweep::{Metric, SHARD_COLUMNS, Shard, linspace, merge, progress, sweep};
use flexdyn::app::table::Table;
use flexdyn::{input, output};

use super::simulate::ConfigArgs;

/// Options of `flexdyn sweep`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    merge: Option<Merge>,
    /// The configuration key to vary, e.g. `link.h`, `hinge.Lf`, `G`.
    #[arg(required = true)]
    name: Option<String>,
    /// First value (SI units; may be negative, e.g. `-0.1`).
    #[arg(allow_hyphen_values = true, required = true)]
    from: Option<String>,
    /// Last value (SI units; equal to FROM when STEPS is 1).
    #[arg(allow_hyphen_values = true, required = true)]
    to: Option<String>,
    /// Number of values, evenly spaced, both ends included: 1 to 100000.
    #[arg(allow_hyphen_values = true, required = true)]
    steps: Option<String>,
    #[command(flatten)]
    config: ConfigArgs,
    /// max_w_mid, max_w1_mid, max_w_l5 (m) or freq1, freq2, freq3 (Hz).
    #[arg(long, default_value = "max_w_mid")]
    metric: String,
    /// Run only shard K of N (points k with k mod N = K − 1), for a batch scheduler's array
    /// job; the CSV gains the columns point and points, and `flexdyn sweep merge` joins the
    /// shards.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Write the table to this CSV file (default: print it on standard output).
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
}

/// `flexdyn sweep merge`.
#[derive(Debug, clap::Subcommand)]
enum Merge {
    /// Join the CSV files of `sweep --shard K/N` (in any order) into the file one run writes.
    Merge {
        /// The shards' CSV files.
        #[arg(required = true, value_name = "SHARD.csv")]
        shards: Vec<PathBuf>,
        /// Write the table to this CSV file (default: print it on standard output).
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
    },
}

/// Runs `flexdyn sweep`.
pub fn run(args: Args) -> miette::Result<()> {
    if let Some(Merge::Merge { shards, out }) = args.merge {
        let mut tables = Vec::new();
        for path in &shards {
            let text = std::fs::read_to_string(path).map_err(|cause| AppError::Io {
                path: path.clone(),
                cause,
            })?;
            tables.push((path.display().to_string(), Table::from_csv(&text)?));
        }
        return write(&merge(&tables)?, out.as_ref());
    }
    let text = |a: &Option<String>| a.clone().unwrap_or_default();
    let (name, from_s, to_s) = (text(&args.name), text(&args.from), text(&args.to));
    let cfg = args.config.load()?;
    let metric = Metric::parse(&args.metric)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let from = input::parse_number("FROM", &from_s)?;
    let to = input::parse_number("TO", &to_s)?;
    let steps = input::parse_number("STEPS", &text(&args.steps))?;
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
            input::shown(&to_s),
            input::shown(&from_s)
        ));
    }
    let grid = linspace(from, to, steps);
    let points: Vec<usize> = match shard {
        Some(s) => s.points(steps),
        None => (0..steps).collect(),
    };
    let values: Vec<f64> = points.iter().map(|&k| grid[k]).collect();
    let bar = progress(values.len() as u64, &format!("sweep {name}"));
    let table = sweep(
        &cfg,
        &name,
        &values,
        metric,
        &Settings::from_config(&cfg),
        &bar,
    )?;
    bar.finish_and_clear();
    if let Some((column, row)) = table.first_non_finite() {
        return Err(miette::miette!(
            "{column} is not finite at {name} = {}: the solution overflowed there",
            values[row]
        ));
    }
    let table = match shard {
        None => table,
        Some(_) => {
            let mut t = Table::new()
                .with(SHARD_COLUMNS[0], points.iter().map(|&k| k as f64).collect())?
                .with(SHARD_COLUMNS[1], vec![steps as f64; points.len()])?;
            for n in table.names() {
                t.push(n.clone(), table.column(n).unwrap_or_default().to_vec())?;
            }
            t
        }
    };
    write(&table, args.out.as_ref())
}

fn write(table: &Table, out: Option<&PathBuf>) -> miette::Result<()> {
    match out {
        Some(path) => table.write_csv(path)?,
        None => output::to_stdout(|w| table.write_csv_to(w))?,
    }
    Ok(())
}
