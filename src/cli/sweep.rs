//! `flexdyn sweep NAME FROM TO STEPS`, `--param NAME=FROM:TO:STEPS[:log]…` (a grid) or
//! `--points FILE.csv`, with `--shard K/N`: a parameter sweep, in parallel, written as CSV;
//! `flexdyn sweep merge SHARD.csv…` joins the shards into the file one run writes.

use std::path::PathBuf;

use flexdyn::app::AppError;
use flexdyn::app::points::{Axis, Points, SHARD_COLUMNS, Shard, Spacing, merge};
use flexdyn::app::sim::Settings;
use flexdyn::app::sweep::{Metric, progress, sweep_points};
use flexdyn::app::table::Table;
use flexdyn::output;

use super::simulate::ConfigArgs;

/// Options of `flexdyn sweep`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    merge: Option<Merge>,
    /// The configuration key to vary, e.g. `link.h`, `hinge.Lf`, `G`.
    #[arg(required_unless_present_any = ["param", "points"])]
    name: Option<String>,
    /// First value (SI units; may be negative, e.g. `-0.1`).
    #[arg(allow_hyphen_values = true, required_unless_present_any = ["param", "points"])]
    from: Option<String>,
    /// Last value (SI units; equal to FROM when STEPS is 1).
    #[arg(allow_hyphen_values = true, required_unless_present_any = ["param", "points"])]
    to: Option<String>,
    /// Number of values, evenly spaced, both ends included: 1 to 100000.
    #[arg(allow_hyphen_values = true, required_unless_present_any = ["param", "points"])]
    steps: Option<String>,
    /// One axis of a grid over several keys, e.g. `--param h=0.001:0.005:9` or
    /// `--param E=1e9:1e11:5:log` (repeatable; the last one given varies fastest; at most
    /// 1000000 points in all).
    #[arg(
        long,
        value_name = "NAME=FROM:TO:STEPS[:log]",
        allow_hyphen_values = true,
        conflicts_with_all = ["name", "points"]
    )]
    param: Vec<String>,
    /// The points from a CSV file: a header of keys (e.g. `link.h,G`), one row of values per
    /// point.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "name")]
    points: Option<PathBuf>,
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
    let cfg = args.config.load()?;
    let metric = Metric::parse(&args.metric)?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose()?;
    let all = point_set(&args)?;
    let indices: Vec<usize> = match shard {
        Some(s) => s.points(all.len()),
        None => (0..all.len()).collect(),
    };
    let points = all.select(&indices);
    let bar = progress(
        points.len() as u64,
        &format!("sweep {}", all.keys().join(", ")),
    );
    let table = sweep_points(&cfg, &points, metric, &Settings::from_config(&cfg), &bar)?;
    bar.finish_and_clear();
    if let Some((column, row)) = table.first_non_finite() {
        return Err(miette::miette!(
            "{column} is not finite at {}: the solution overflowed there",
            points.describe(row)
        ));
    }
    let table = match shard {
        None => table,
        Some(_) => {
            let mut t = Table::new()
                .with(
                    SHARD_COLUMNS[0],
                    indices.iter().map(|&k| k as f64).collect(),
                )?
                .with(SHARD_COLUMNS[1], vec![all.len() as f64; indices.len()])?;
            for n in table.names() {
                t.push(n.clone(), table.column(n).unwrap_or_default().to_vec())?;
            }
            t
        }
    };
    write(&table, args.out.as_ref())
}

/// The whole sweep's points, before any shard is taken: the positional range, the grid of
/// `--param`s, or the rows of `--points`.
fn point_set(args: &Args) -> Result<Points, AppError> {
    if let Some(path) = &args.points {
        let text = std::fs::read_to_string(path).map_err(|cause| AppError::Io {
            path: path.clone(),
            cause,
        })?;
        return Points::from_csv(&text, &path.display().to_string());
    }
    if !args.param.is_empty() {
        let axes: Vec<Axis> = args
            .param
            .iter()
            .map(|p| Axis::parse(p))
            .collect::<Result<_, _>>()?;
        return Points::grid(&axes);
    }
    fn text(a: &Option<String>) -> &str {
        a.as_deref().unwrap_or_default()
    }
    let axis = Axis::new(
        text(&args.name),
        (text(&args.from), text(&args.to), text(&args.steps)),
        Spacing::Linear,
        "",
    )?;
    Points::grid(&[axis])
}

fn write(table: &Table, out: Option<&PathBuf>) -> miette::Result<()> {
    match out {
        Some(path) => table.write_csv(path)?,
        None => output::to_stdout(|w| table.write_csv_to(w))?,
    }
    Ok(())
}
