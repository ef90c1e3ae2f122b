//! The paper end to end: configurations, simulations, sweeps and the reproduction of
//! Figures 4–10, with CSV data, SVG plots and an HTML report.
//!
//! | module | what it provides |
//! | --- | --- |
//! | [`config`] | Tables 1 and 2, geometry, trajectory, solver settings; `--config`/`--set` |
//! | [`models`] | the models the application runs ([`ModelKind`]): every generated model with a default configuration, listed by the build script |
//! | [`table`] | column tables and their CSV text |
//! | [`plot`] | SVG line plots (plotters, no system fonts needed) |
//! | [`report`] | the HTML report `index.html` |
//! | [`linearize`] | a configuration's model linearised about its motion at one time: A, B, C, D and the modes |
//! | [`closed`] | closed chains: the constrained solver with a controller's inputs, λ, drift, energy balance, tracking error |
//! | [`sim`] | a configuration → generated model, prescribed motion, solved time series (RKF45, Dopri5, Dop853, generalized-α, BDF, ESDIRK34, perturbation) |
//! | [`points`] | a sweep's points (grids over keys, CSV files), shards and their merge |
//! | [`sweep`] | parameter sweeps in parallel, with a progress bar |
//! | [`reproduce`] | Figures 4–10: data, plots, report |
//!
//! Everything here returns [`AppError`]; nothing that user input reaches panics. Files are
//! written whole or not at all by [`crate::output::write_atomic`]. A failure of the numerics
//! is the runtime's own typed error (with its time, step or component), wrapped in a
//! [`ModelError`] that says which stage it came from.

pub mod closed;
pub mod config;
pub mod linearize;
pub mod models;
pub mod plot;
pub mod points;
pub mod report;
pub mod reproduce;
pub mod sim;
pub mod sweep;
pub mod table;

pub use config::{Config, ControlLaw, ModelKind, SolverKind};

use std::path::PathBuf;

use crate::output::readable;
use flexdyn_runtime::basis::BasisError;
use flexdyn_runtime::hinge::HingeError;
use flexdyn_runtime::linearize::LinearizeError;
use flexdyn_runtime::ode::{Method, OdeError};
use flexdyn_runtime::perturbation::PerturbationError;
use flexdyn_runtime::quadrature::QuadratureError;
use flexdyn_runtime::trajectory::DriveError;
use flexdyn_runtime::{DynamicsError, ParamError};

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
         [hinge], [platform], [geometry], [trajectory], [solver], [control]){}",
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
    #[error("{origin}: not valid TOML: {error}")]
    Toml {
        /// The file (or other source) the text came from.
        origin: String,
        /// The parser's error, with its line and column.
        error: toml::de::Error,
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
    /// A CSV table that cannot be read.
    #[error("not a CSV table: {error}")]
    Csv {
        /// The reader's error, with its position.
        error: csv::Error,
    },
    /// Drawing a plot failed.
    #[error("plot `{name}`: {error}")]
    Plot {
        /// The plot's file name.
        name: String,
        /// What went wrong.
        error: PlotError,
    },
    /// A typed number that is not a finite number.
    #[error(transparent)]
    Number(#[from] crate::input::NumberError),
    /// Arguments that contradict each other, said in a sentence that tells what to give.
    #[error("{0}")]
    Usage(String),
    /// An error at one place: a line of a points file, or one point of a sweep.
    #[error("{at}: {error}")]
    At {
        /// Where, in words (`points.csv, line 3`, `at link.h = 0.002, link.G = 1e10`).
        at: String,
        /// What went wrong there.
        error: Box<AppError>,
    },
    /// A closed chain asked for what the application does not do with one.
    #[error("{model} is a closed chain: {what}")]
    ClosedChain {
        /// The model.
        model: ModelKind,
        /// What is not supported, and what is.
        what: String,
    },
    /// Building or solving a model failed. As for [`AppError::Io`], the cause is part of the
    /// message and not a `source`, so a report says it once; match on `error` for the
    /// runtime's typed error.
    #[error("{model}: {error}")]
    Model {
        /// The model.
        model: ModelKind,
        /// What went wrong, with where (time, mode, coordinate) when known.
        error: ModelError,
    },
}

impl AppError {
    /// Wraps an error of building or solving `model`: `.map_err(AppError::in_model(kind))`.
    pub fn in_model<E: Into<ModelError>>(model: ModelKind) -> impl Fn(E) -> AppError + Copy {
        move |e| AppError::Model {
            model,
            error: e.into(),
        }
    }
}

/// Why building or solving a model failed: the runtime's typed error, kept whole (its time,
/// step, mode or component), and the stage it failed in. Each message includes its cause.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The parameter values do not fit the model's parameters.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The link's mode shapes could not be computed.
    #[error("mode shapes: {0}")]
    Basis(#[from] BasisError),
    /// The modal integrals could not be computed.
    #[error("modal integrals: {0}")]
    Integrals(#[from] QuadratureError),
    /// The hinge stiffnesses could not be computed.
    #[error("hinge stiffness: {0}")]
    Hinge(#[from] HingeError),
    /// The model's constant parts are unusable (a mass matrix that is not positive definite).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The prescribed motion (trajectory through the inverse kinematics) failed.
    #[error("prescribed motion: {0}")]
    Drive(#[from] DriveError),
    /// A time-stepping solver failed.
    #[error("{method}: {error}")]
    Ode {
        /// The method.
        method: Method,
        /// Why, and at which time.
        #[source]
        error: OdeError,
    },
    /// The linearisation or its eigen-analysis failed.
    #[error("linearize: {0}")]
    Linearize(#[from] LinearizeError),
    /// The perturbation solver refused the model or failed.
    #[error("perturbation: {0}")]
    Perturbation(#[from] PerturbationError),
    /// The constrained solver (an evaluation, the projection, the assembly, the integrator).
    #[error("closed chain: {0}")]
    Constrained(#[from] flexdyn_runtime::constrained::RunError),
    /// A closed chain's linearisation on its constraint manifold.
    #[error("linearize on the constraint manifold: {0}")]
    Manifold(#[from] flexdyn_runtime::linearize_constrained::ManifoldError),
    /// The controller's settings.
    #[error("controller: {0}")]
    Control(#[from] flexdyn_runtime::control::ControlError),
    /// A coordinate the application reads is not one of the model's.
    #[error("no coordinate `{name}`")]
    NoCoordinate {
        /// The coordinate's name.
        name: String,
    },
}

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A series with different numbers of x and y values.
    #[error("series `{label}` has {x} x and {y} y values")]
    Lengths {
        /// The series' label.
        label: String,
        /// Number of x values.
        x: usize,
        /// Number of y values.
        y: usize,
    },
    /// Nothing finite to plot.
    #[error("no finite data to plot")]
    NoData,
    /// The drawing backend failed.
    #[error("drawing failed: {0}")]
    Draw(#[from] plotters::drawing::DrawingAreaErrorKind<std::io::Error>),
}
