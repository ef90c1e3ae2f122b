//! `flexdyn simulate`: one simulation of a compliant 3-RPR model, written as CSV.

use std::path::PathBuf;

use miette::IntoDiagnostic;

use flexdyn::app::sim::{self, Settings};
use flexdyn::app::{Config, ModelKind, SolverKind};
use flexdyn::output;

/// Options shared by `simulate`, `sweep` and `reproduce`: which model, which configuration
/// file and which overrides.
#[derive(Debug, Clone, clap::Args)]
pub struct ConfigArgs {
    /// The model: compliant_3rpr (Timoshenko, (3.17)), compliant_3rpr_eb (Euler–Bernoulli,
    /// (3.20)), compliant_3rpr_full ((3.17) with the complete rotary inertia) or
    /// compliant_3rpr_free (the closed chain, rigid motion free, driven by a controller).
    #[arg(long)]
    pub model: Option<String>,
    /// A TOML file with any subset of the keys of models/compliant_3rpr.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one value, e.g. `--set G=2.67e10` or `--set link.h=0.002` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
}

impl ConfigArgs {
    /// The configuration these options describe: defaults, then the file, then `--set`.
    pub fn load(&self) -> Result<Config, flexdyn::app::AppError> {
        let kind = self.model.as_deref().map(ModelKind::parse).transpose()?;
        let mut cfg = match &self.config {
            Some(path) => Config::from_file(path, kind)?,
            None => Config::defaults(kind.unwrap_or(ModelKind::TIMOSHENKO))?,
        };
        for s in &self.set {
            cfg.set(s)?;
        }
        Ok(cfg)
    }
}

/// A closed chain's controller, shared by `simulate`, `linearize` and `reproduce`.
#[derive(Debug, Clone, clap::Args)]
pub struct ControlArgs {
    /// A closed chain's controller: pd (PD + feed-forward tracking of (5.4)) or none (no
    /// inputs) (default: control.law).
    #[arg(long)]
    pub control: Option<String>,
    /// Proportional gain of the pd controller, N/m, in [0, 1e12] (default: control.kp).
    #[arg(long, allow_hyphen_values = true)]
    pub kp: Option<f64>,
    /// Derivative gain of the pd controller, N s/m, in [0, 1e8] (default: control.kd).
    #[arg(long, allow_hyphen_values = true)]
    pub kd: Option<f64>,
}

impl ControlArgs {
    /// Sets `control.law`, `control.kp`, `control.kd` in `cfg` from the options given.
    pub fn apply(&self, cfg: &mut Config) -> Result<(), flexdyn::app::AppError> {
        if let Some(law) = &self.control {
            cfg.set(&format!("control.law={law}"))?;
        }
        for (key, v) in [("control.kp", self.kp), ("control.kd", self.kd)] {
            if let Some(v) = v {
                cfg.set_value(key, v)?;
            }
        }
        Ok(())
    }
}

/// Options of `flexdyn simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    config: ConfigArgs,
    /// rkf45, perturbation, dopri5, dop853, generalized-alpha, bdf or esdirk34 (default: the
    /// configuration's solver.method).
    #[arg(long)]
    solver: Option<String>,
    /// Relative tolerance (default: solver.rtol).
    #[arg(long, allow_hyphen_values = true)]
    rtol: Option<f64>,
    /// Absolute tolerance on the modal coordinates, m (default: solver.atol).
    #[arg(long, allow_hyphen_values = true)]
    atol: Option<f64>,
    /// End time, s (default: the trajectory's t_f).
    #[arg(long = "t-end", allow_hyphen_values = true)]
    t_end: Option<f64>,
    /// Spectral radius at infinity of generalized-alpha, in [0, 1] (default: solver.rho_inf,
    /// 0.8).
    #[arg(long = "rho-inf", allow_hyphen_values = true)]
    rho_inf: Option<f64>,
    /// Number of uniformly spaced output times (default: solver.samples, 1001).
    #[arg(long, allow_hyphen_values = true)]
    samples: Option<f64>,
    #[command(flatten)]
    control: ControlArgs,
    /// Write the time series to this CSV file (default: print it on standard output).
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Print a JSON summary (solver statistics, max |w| per link, ε, wall time; for a closed
    /// chain also λ, drift, energy balance and tracking error).
    #[arg(long)]
    json: bool,
}

/// Runs `flexdyn simulate`.
pub fn run(args: Args) -> miette::Result<()> {
    let mut cfg = args.config.load()?;
    if let Some(s) = &args.solver {
        cfg.method = SolverKind::parse(s)?;
    }
    args.control.apply(&mut cfg)?;
    for (key, v) in [
        ("solver.rtol", args.rtol),
        ("solver.atol", args.atol),
        ("solver.t_end", args.t_end),
        ("solver.samples", args.samples),
        ("solver.rho_inf", args.rho_inf),
    ] {
        if let Some(v) = v {
            cfg.set_value(key, v)?;
        }
    }
    let run = sim::simulate(&cfg, &Settings::from_config(&cfg))?;
    let table = run.table()?;
    if let Some((column, row)) = table.first_non_finite() {
        let t = table.column("t").map_or(f64::NAN, |t| t[row]);
        return Err(miette::miette!(
            "the solution overflowed: {column} is {} at t = {t:e} s (check the parameters \
             and tolerances)",
            table.column(column).map_or(f64::NAN, |c| c[row])
        ));
    }
    match &args.out {
        Some(path) => table.write_csv(path)?,
        None if !args.json => output::to_stdout(|w| table.write_csv_to(w))?,
        None => {}
    }
    if args.json {
        let text = serde_json::to_string_pretty(&run.summary()).into_diagnostic()?;
        output::print(text + "\n")?;
    }
    Ok(())
}
