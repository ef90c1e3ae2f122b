//! `flexdyn reproduce [--out DIR]`: the data, plots and report behind Figures 4–10.

use std::path::PathBuf;

use flexdyn::app::ModelKind;
use flexdyn::app::reproduce::{Plan, reproduce_with_control};

use super::simulate::{ConfigArgs, ControlArgs};

/// Options of `flexdyn reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Folder for the CSV files, SVG plots and index.html (created if needed).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// A TOML file with any subset of the keys of models/compliant_3rpr.toml (its `model`, if
    /// any, must be compliant_3rpr: each figure picks the models it compares).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Override one value, e.g. `--set G=2.67e10` or `--set link.h=0.002` (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// The closed chain's controller in Figure 10b and the tracking figure (the defaults of
    /// models/compliant_3rpr_free.toml otherwise).
    #[command(flatten)]
    control: ControlArgs,
    /// Refused: each figure picks the models it compares (kept only to say so).
    #[arg(long, hide = true)]
    model: Option<String>,
}

/// Runs `flexdyn reproduce`.
pub fn run(args: Args) -> miette::Result<()> {
    let config = ConfigArgs {
        model: None,
        config: args.config,
        set: args.set,
    };
    let cfg = config.load()?;
    if args.model.is_some() || cfg.model != ModelKind::TIMOSHENKO {
        return Err(miette::miette!(
            help = "drop --model, and `model` from --set and the configuration file; the \
                    physical values of every figure come from the configuration",
            "reproduce takes no model: each figure runs the models it compares (compliant_3rpr, \
             compliant_3rpr_eb in Figures 4 and 9, compliant_3rpr_free in Figure 10b)"
        ));
    }
    let mut free = cfg.for_model(ModelKind::FREE)?;
    args.control.apply(&mut free)?;
    let reports = reproduce_with_control(&cfg, &free, &args.out, Plan::default())?;
    let mut text = String::new();
    for r in &reports {
        text += &format!("{}: {} — {}\n", r.id, r.title, r.verdict.word());
    }
    text += &format!("wrote {}\n", args.out.join("index.html").display());
    flexdyn::output::print(text)?;
    Ok(())
}
