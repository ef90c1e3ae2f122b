//! `flexdyn fmu MODEL.lag [-o OUT.fmu] [--config FILE.toml] [--set NAME=VALUE]… [--drive
//! trajectory|inputs] [--free NAME,…]`: an FMI 2.0 FMU (Model Exchange and Co-Simulation;
//! Co-Simulation only for a closed chain) of any model.

use std::path::PathBuf;

use flexdyn::embed::fmu::{FmuRequest, build_fmu};
use flexdyn_fmi::DriveKind;

use super::parse_assignment;

/// Where the prescribed coordinates of the FMU come from.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Drive {
    /// The model's own drive: the 3-RPR inverse kinematics of the trajectory (5.4), its
    /// settings as FMU parameters (the default for the 3-RPR models).
    Trajectory,
    /// Every prescribed value, rate and acceleration is an FMU input (the default otherwise).
    Inputs,
}

/// Options of `flexdyn fmu`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model file (`.lag`), in `models/` or anywhere else.
    pub file: PathBuf,
    /// The FMU to write (default: `<model name>.fmu` in the current folder).
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
    /// A TOML file of start values (the keys of models/compliant_3rpr.toml); by default the
    /// TOML beside the model file, or the shipped one of a 3-RPR model.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A start value: an FMU parameter (`m=1.5`, `EI=0.95`, `solver.rtol=1e-9`) or a
    /// configuration key (`G=2.67e10`); repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Where the prescribed coordinates come from.
    #[arg(long, value_enum)]
    pub drive: Option<Drive>,
    /// A closed chain's independent coordinates, one per degree of freedom (coordinates
    /// minus constraints): their start values are kept when initialization ends, the others
    /// are solved for from the constraints (`--free theta`).
    #[arg(long, value_name = "NAME,…", value_delimiter = ',')]
    pub free: Vec<String>,
    /// Where the FMU's crate is built (default: target/embed-build of the flexdyn checkout,
    /// shared by every build so dependencies compile once).
    #[arg(long, value_name = "DIR")]
    pub build_dir: Option<PathBuf>,
}

/// Builds the FMU and says what it wrote.
pub fn run(args: Args) -> miette::Result<()> {
    let set = args
        .set
        .iter()
        .map(|s| parse_assignment(s))
        .collect::<miette::Result<Vec<_>>>()?;
    let req = FmuRequest {
        model: args.file,
        out: args.out,
        config: args.config,
        set,
        drive: args.drive.map(|d| match d {
            Drive::Trajectory => DriveKind::Trajectory,
            Drive::Inputs => DriveKind::Inputs,
        }),
        build_dir: args.build_dir,
        free: args.free,
    };
    let report = build_fmu(&req)?;
    let drive = report.drive.map_or(String::new(), |d| {
        format!(", prescribed motion from {}", d.name())
    });
    let kinds = if report.co_simulation_only {
        "Co-Simulation only: a closed chain"
    } else {
        "Model Exchange + Co-Simulation"
    };
    flexdyn::output::print(format!(
        "wrote {} (FMI 2.0 {kinds}, modelIdentifier {}, {} variables{drive})\n",
        report.path.display(),
        report.model_identifier,
        report.variables,
    ))?;
    Ok(())
}
