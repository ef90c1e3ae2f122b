//! `flexdyn linearize`: the state-space model of a compliant 3-RPR model about its motion at
//! one time (a closed chain on its constraint manifold), and its modes. See
//! `docs/cli/linearize.md`.

use std::path::PathBuf;

use miette::IntoDiagnostic;

use flexdyn::app::linearize::{self, Request};
use flexdyn::app::{Config, ModelKind};
use flexdyn::output;
use flexdyn_runtime::linearize::Inputs;

/// Which prescribed quantities are inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InputsArg {
    /// The prescribed accelerations, `<p>_ddot`.
    Accel,
    /// The prescribed values, rates and accelerations, `<p>`, `<p>_dot`, `<p>_ddot`.
    All,
}

/// The file format of `--output`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A MATLAB/Octave script defining A, B, C, D, the names and the modes.
    Mat,
    /// A folder with A.csv, B.csv, C.csv, D.csv and modes.csv.
    Csv,
}

/// Options of `flexdyn linearize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model: compliant_3rpr (Timoshenko, (3.17)), compliant_3rpr_eb (Euler–Bernoulli,
    /// (3.20)), compliant_3rpr_full ((3.17) with the complete rotary inertia) or
    /// compliant_3rpr_free (the closed chain, linearised on its constraint manifold with its
    /// controller).
    #[arg(long)]
    model: Option<String>,
    /// A TOML file with any subset of the keys of models/compliant_3rpr.toml.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Override a configuration value (`--set G=2.67e10`) or a prescribed value, rate or
    /// acceleration at the operating point (`--set beta_1_dot=2000` spins link 1 at
    /// 2000 rad/s; names `<p>`, `<p>_dot`, `<p>_ddot` for p = u_i, beta_i, xp, yp, thp).
    /// Repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Time of the operating point on the configured motion, s, in [0, 1000].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    t: f64,
    /// The inputs u: the prescribed accelerations, or all of values, rates and accelerations
    /// (a closed chain: its actuator forces, added to the controller's with pd).
    #[arg(long, value_enum, default_value_t = InputsArg::Accel)]
    inputs: InputsArg,
    #[command(flatten)]
    control: super::simulate::ControlArgs,
    /// Print the whole model as JSON (names, A, B, C, D as rows, modes).
    #[arg(long)]
    json: bool,
    /// Write the matrices to `--output` in this format.
    #[arg(long, value_enum, requires = "output")]
    format: Option<Format>,
    /// The file (`--format mat`) or folder (`--format csv`) to write.
    #[arg(long, value_name = "PATH", requires = "format")]
    output: Option<PathBuf>,
}

/// Runs `flexdyn linearize`.
pub fn run(args: Args) -> miette::Result<()> {
    let kind = args.model.as_deref().map(ModelKind::parse).transpose()?;
    let mut cfg = match &args.config {
        Some(path) => Config::from_file(path, kind)?,
        None => Config::defaults(kind.unwrap_or_default())?,
    };
    let overrides = linearize::apply_sets(&mut cfg, &args.set)?;
    args.control.apply(&mut cfg)?;
    let request = Request {
        t: args.t,
        inputs: match args.inputs {
            InputsArg::Accel => Inputs::Accelerations,
            InputsArg::All => Inputs::All,
        },
        overrides,
    };
    let l = linearize::linearize(&cfg, &request)?;
    match (args.format, &args.output) {
        (Some(Format::Mat), Some(path)) => output::write_atomic(path, l.to_matlab().as_bytes())?,
        (Some(Format::Csv), Some(dir)) => {
            std::fs::create_dir_all(dir).map_err(|cause| flexdyn::app::AppError::Io {
                path: dir.clone(),
                cause,
            })?;
            for (name, text) in l.to_csv()? {
                output::write_atomic(&dir.join(name), text.as_bytes())?;
            }
        }
        _ => {}
    }
    if args.json {
        let text = serde_json::to_string_pretty(&l.to_json()).into_diagnostic()?;
        output::print(text + "\n")?;
    } else if args.output.is_none() {
        output::print(l.to_text())?;
    }
    Ok(())
}
