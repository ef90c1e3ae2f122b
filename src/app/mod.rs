//! The paper end to end: configurations, simulations, sweeps and the reproduction of
//! Figures 4–10, with CSV data, SVG plots and an HTML report.
//!
//! | module | what it provides |
//! | --- | --- |
//! | [`config`] | Tables 1 and 2, geometry, trajectory, solver settings; `--config`/`--set` |
//! | [`table`] | column tables and their CSV text |
//! | [`plot`] | SVG line plots (plotters, no system fonts needed) |
//! | [`report`] | the HTML report `index.html` |
//! | [`sim`] | a configuration → generated model, prescribed motion, solved time series |
//! | [`series`] | the perturbation solver on a generated model |
//! | [`sweep`] | parameter sweeps in parallel, with a progress bar |
//! | [`reproduce`] | Figures 4–10: data, plots, report |
//!
//! Everything here returns [`AppError`]; nothing that user input reaches panics. Files are
//! written whole or not at all by [`crate::output::write_atomic`].

pub mod config;
pub mod plot;
pub mod report;
pub mod reproduce;
pub mod series;
pub mod sim;
pub mod sweep;
pub mod table;

pub use config::{Config, ModelKind, SolverKind};

use std::path::PathBuf;

use crate::output::readable;

/// "write `G = …` under [link] (the dotted key `link.G`)", for each dotted key meant.
fn top_level_hint(dotted: &[String]) -> String {
    let places: Vec<String> = dotted
        .iter()
        .map(|d| {
            let (table, name) = d.split_once('.').unwrap_or(("", d));
            format!("`{name} = …` under [{table}] (the dotted key `{d}`)")
        })
        .collect();
    if places.is_empty() {
        String::new()
    } else {
        format!(": write {}", places.join(" or "))
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit == "1" {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Why a command of the application failed.
#[derive(Debug, thiserror::Error, miette::Diagnostic)]
pub enum AppError {
    /// A name (configuration key, model, solver, metric) that does not exist.
    #[error(
        "unknown {what} `{name}`{} Valid: {}",
        suggestion.as_ref().map(|s| format!(" — did you mean `{s}`?")).unwrap_or_else(|| ".".into()),
        valid.join(", ")
    )]
    UnknownName {
        /// What kind of name it is.
        what: &'static str,
        /// The name given.
        name: String,
        /// The nearest valid name, if one is close.
        suggestion: Option<String>,
        /// Every valid name.
        valid: Vec<String>,
    },
    /// A bare key name that matches several dotted keys.
    #[error("`{name}` is ambiguous: write one of {}", candidates.join(", "))]
    AmbiguousKey {
        /// The bare name given.
        name: String,
        /// The dotted keys it could mean.
        candidates: Vec<String>,
    },
    /// A value that is not of the expected form.
    #[error("`{key}` = `{value}`: expected {expected}")]
    BadValue {
        /// The key.
        key: String,
        /// The value as given.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A value outside its physical range.
    #[error("`{key}` = {}{} is out of range {range}", readable(*value), unit_suffix(unit))]
    OutOfRange {
        /// The key.
        key: String,
        /// The value given.
        value: f64,
        /// The valid range, in words or interval notation.
        range: String,
        /// The key's unit.
        unit: &'static str,
    },
    /// A key at the top level of a configuration file, where only `model` belongs.
    #[error(
        "{origin}: `{key}` is at the top level, but configuration keys live in tables ([link], \
         [hinge], [platform], [geometry], [trajectory], [solver]){}",
        top_level_hint(dotted)
    )]
    TopLevelKey {
        /// The file.
        origin: String,
        /// The key as written.
        key: String,
        /// The dotted keys it may mean (the same short name, or the nearest one).
        dotted: Vec<String>,
    },
    /// A `NAME=VALUE` argument that is not one.
    #[error(transparent)]
    Assignment(#[from] crate::input::AssignmentError),
    /// Required keys without a value.
    #[error("missing configuration values: {}", keys.join(", "))]
    MissingKeys {
        /// The keys.
        keys: Vec<String>,
    },
    /// A configuration file that is not valid TOML.
    #[error("{origin}: not valid TOML: {message}")]
    Toml {
        /// The file (or other source) the text came from.
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// Reading or writing a file failed. The cause is part of the message and deliberately
    /// not a `source`: a report that also printed the source chain would say it twice.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// Writing an output file failed (it was written through [`crate::output::write_atomic`],
    /// so no partial file is left).
    #[error(transparent)]
    Write(#[from] crate::output::WriteError),
    /// Drawing a plot failed.
    #[error("plot `{name}`: {message}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// What went wrong.
        message: String,
    },
    /// Building or solving a model failed.
    #[error("{model}: {message}")]
    Model {
        /// The model's name.
        model: String,
        /// What went wrong, with where (time, mode, coordinate) when known.
        message: String,
    },
}
