//! Configurations: the physical values of Tables 1 and 2, the geometry, the trajectory and the
//! solver settings, with `--config FILE` and `--set NAME=VALUE` overrides.
//!
//! A configuration is a flat set of dotted keys (`link.G`, `hinge.Lf`, `solver.rtol`, …), each
//! with a unit and a physical range ([`SPECS`]). The defaults of every model are the TOML files
//! in `models/` (compiled into the program, so it runs from any folder). A `--config` file may
//! set any subset of keys; `--set` takes a dotted key or, where it is unambiguous, the bare name
//! (`G` means `link.G`; `b` is ambiguous between `link.b` and `hinge.b`). An unknown name is an
//! error that suggests the nearest valid one, and a value outside its range is an error that
//! names the key and the range.
//!
//! The model's parameters follow from the physical values ([`Config::model_params`]):
//! ρ1 = ρA, ρI = ρI, EI = E·I, KAG = K·A·G with A = b·h and I = b·h³/12 of the link's
//! rectangular section; the hinge stiffnesses from Lobontiu's formulas (A.1, and A.2 with its
//! bracket corrected, `docs/errata.md`), computed by the runtime, unless set explicitly.

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use flexdyn_runtime::hinge::CircularHinge;

use super::AppError;
pub use super::models::ModelKind;
use crate::input;

/// The time integrator (or series solver) of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum SolverKind {
    /// flexdyn's Runge–Kutta–Fehlberg 4(5), the paper's reference method.
    Rkf45,
    /// The perturbation series of section 4, each order by the Duhamel integral.
    Perturbation,
    /// `ode_solvers`' Dormand–Prince 5(4), a cross-check.
    Dopri5,
    /// `ode_solvers`' Dormand–Prince 8(5,3), a high-order cross-check.
    Dop853,
    /// flexdyn's generalized-α on the second-order form (`solver.rho_inf`).
    GeneralizedAlpha,
    /// diffsol's variable-order BDF.
    Bdf,
    /// diffsol's ESDIRK3(4).
    Esdirk34,
}

impl SolverKind {
    /// Every solver, in a fixed order.
    pub const ALL: [SolverKind; 7] = [
        Self::Rkf45,
        Self::Perturbation,
        Self::Dopri5,
        Self::Dop853,
        Self::GeneralizedAlpha,
        Self::Bdf,
        Self::Esdirk34,
    ];

    /// The solver's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rkf45 => "rkf45",
            Self::Perturbation => "perturbation",
            Self::Dopri5 => "dopri5",
            Self::Dop853 => "dop853",
            Self::GeneralizedAlpha => "generalized-alpha",
            Self::Bdf => "bdf",
            Self::Esdirk34 => "esdirk34",
        }
    }

    /// Parses a solver name, suggesting the nearest one when it is unknown.
    pub fn parse(s: &str) -> Result<Self, AppError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| AppError::UnknownName {
                what: "solver",
                name: input::shown(s),
                suggestion: crate::input::nearest(s, Self::ALL.iter().map(|k| k.name()))
                    .map(str::to_string),
                valid: Self::ALL.iter().map(|k| k.name().to_string()).collect(),
            })
    }
}

impl fmt::Display for SolverKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One numeric configuration key: its unit, its physical range and what it means.
#[derive(Clone, Copy, Debug)]
pub struct Spec {
    /// The dotted key, `section.name`.
    pub key: &'static str,
    /// SI unit, as written in the TOML comments.
    pub unit: &'static str,
    /// Smallest valid value.
    pub min: f64,
    /// Whether `min` itself is valid (else the range is open there).
    pub min_inclusive: bool,
    /// Largest valid value (inclusive).
    pub max: f64,
    /// Whether the key may be left out (its value then follows from others).
    pub optional: bool,
    /// Whether the value must be a whole number.
    pub integer: bool,
    /// Whether the value follows from other keys in a configuration (`link.A = b·h`): such a
    /// key is only set directly by commands that take it alone (`modes`), and has this range
    /// there.
    pub derived: bool,
    /// Why the range ends where it does, when that is not plain physics; said in the error.
    pub why: &'static str,
    /// What the key means.
    pub doc: &'static str,
}

const fn pos(key: &'static str, unit: &'static str, max: f64, doc: &'static str) -> Spec {
    Spec {
        key,
        unit,
        min: 0.0,
        min_inclusive: false,
        max,
        optional: false,
        integer: false,
        derived: false,
        why: "",
        doc,
    }
}

const fn opt(s: Spec) -> Spec {
    Spec {
        optional: true,
        ..s
    }
}

const fn range(
    key: &'static str,
    unit: &'static str,
    min: f64,
    max: f64,
    doc: &'static str,
) -> Spec {
    Spec {
        key,
        unit,
        min,
        min_inclusive: true,
        max,
        optional: false,
        integer: false,
        derived: false,
        why: "",
        doc,
    }
}

const fn derived(s: Spec) -> Spec {
    Spec {
        derived: true,
        optional: true,
        ..s
    }
}

/// Every numeric key, its unit and range: the one table of ranges for every command that takes
/// a physical value (`simulate`, `sweep`, `reproduce`, and the link of `modes` and the hinge of
/// `hinge` by their short names). Ranges are physical (a length is positive, a shear
/// coefficient is at most 1), with generous upper limits that catch unit mistakes; the
/// tolerances and the sample count end where results stop being meaningful (see `why`).
pub const SPECS: &[Spec] = &[
    pos(
        "link.L",
        "m",
        1.0,
        "length of each intermediate link (Table 1)",
    ),
    pos(
        "link.G",
        "Pa",
        1e12,
        "shear modulus (Table 1 prints 2.6e9; aluminium is about 2.67e10)",
    ),
    pos("link.K", "1", 1.0, "Timoshenko shear coefficient (Table 1)"),
    pos(
        "link.b",
        "m",
        0.1,
        "width of the link's rectangular section",
    ),
    pos(
        "link.h",
        "m",
        0.1,
        "height (bending depth) of the link's rectangular section",
    ),
    pos("link.rho", "kg/m^3", 1e5, "density (Table 1)"),
    pos("link.E", "Pa", 1e13, "Young's modulus (Table 1)"),
    derived(pos(
        "link.A",
        "m^2",
        1e-2,
        "cross-section area (in a configuration: link.b · link.h)",
    )),
    derived(pos(
        "link.I",
        "m^4",
        1e-5,
        "second moment of area (in a configuration: link.b · link.h³ / 12)",
    )),
    pos(
        "hinge.Lf",
        "m",
        0.1,
        "length of each flexure hinge, l1 = l2 = Lf (Table 2)",
    ),
    pos("hinge.b", "m", 0.1, "hinge width, out of plane (Table 2)"),
    pos("hinge.H", "m", 0.1, "hinge block height (Table 2)"),
    pos(
        "hinge.t",
        "m",
        0.1,
        "minimum thickness of the notch (Table 2)",
    ),
    pos("hinge.R", "m", 0.1, "notch radius (Table 2)"),
    opt(pos(
        "hinge.rho0",
        "kg/m",
        1e3,
        "hinge mass per length (default rho * hinge.b * hinge.H)",
    )),
    opt(pos(
        "hinge.kx",
        "N/m",
        1e15,
        "axial hinge stiffness (default Lobontiu A.2, corrected)",
    )),
    opt(pos(
        "hinge.kth1",
        "N m/rad",
        1e9,
        "first hinge's rotational stiffness (default Lobontiu A.1)",
    )),
    opt(pos(
        "hinge.kth2",
        "N m/rad",
        1e9,
        "second hinge's rotational stiffness (default Lobontiu A.1)",
    )),
    pos("platform.mp", "kg", 1e3, "mass of the moving platform"),
    pos(
        "platform.Ip",
        "kg m^2",
        1e3,
        "moment of inertia of the platform about P",
    ),
    pos(
        "geometry.Rb",
        "m",
        10.0,
        "radius of the base joints A_i about the base centre",
    ),
    range(
        "trajectory.C1",
        "m",
        -10.0,
        10.0,
        "x of the home pose (5.4)",
    ),
    range(
        "trajectory.C2",
        "m",
        -10.0,
        10.0,
        "y of the home pose (5.4)",
    ),
    range(
        "trajectory.xf",
        "m",
        -1.0,
        1.0,
        "travel along x and y (5.4)",
    ),
    pos("trajectory.tf", "s", 1e3, "duration of the motion (5.4)"),
    range(
        "trajectory.thp",
        "rad",
        -std::f64::consts::PI,
        std::f64::consts::PI,
        "constant platform orientation",
    ),
    // Measured on the defaults (docs/cli/simulate.md, "Tolerances"): RKF45's max |w| is off by
    // 0.09 % at rtol = 1e-2 and 0.3 % at 0.3, and at rtol = 1 its error estimate no longer
    // controls the step (2.6e5 m instead of 1.1e-6 m).
    Spec {
        why: "; above 0.01 the error control of RKF45 stops being reliable (at rtol = 1 it \
              reports deflections 1e11 times too large)",
        ..pos(
            "solver.rtol",
            "1",
            1e-2,
            "relative tolerance of the adaptive integrators",
        )
    },
    // The modal coordinates are ~1e-6 m: atol = 1e-6 m changes max |w| by 0.04 %,
    // atol = 1 m by a factor of 180.
    Spec {
        why: "; the modal coordinates are about 1e-6 m, and a larger absolute tolerance \
              stops controlling their error",
        ..pos(
            "solver.atol",
            "m",
            1e-6,
            "absolute tolerance on the modal coordinates",
        )
    },
    opt(range(
        "solver.rho_inf",
        "1",
        0.0,
        1.0,
        "spectral radius at infinity of generalized-alpha (default 0.8)",
    )),
    Spec {
        integer: true,
        min: 2.0,
        min_inclusive: true,
        why: "; a run holds every sample in memory (about 450 bytes each), and 1e6 samples \
              are already far denser than the solver's steps",
        ..pos(
            "solver.samples",
            "1",
            1e6,
            "number of uniformly spaced output times",
        )
    },
    opt(pos(
        "solver.t_end",
        "s",
        1e3,
        "end of the simulated interval (default trajectory.tf)",
    )),
    // The controller of a closed chain ([control], compliant_3rpr_free only). Zero is valid
    // (feed-forward alone); the upper ends catch unit mistakes: kp = 1e12 N/m is 26 000 times
    // the hinge's kx, a loop at 1.9e7 rad/s that RKF45 follows only with steps of ~0.1 ns.
    opt(range(
        "control.kp",
        "N/m",
        0.0,
        1e12,
        "proportional gain of the tracking controller on u_i (closed chains)",
    )),
    opt(range(
        "control.kd",
        "N s/m",
        0.0,
        1e8,
        "derivative gain of the tracking controller on u_i (closed chains)",
    )),
];

/// How a closed chain's inputs are set (`control.law`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlLaw {
    /// PD + feed-forward tracking of the inverse kinematics of (5.4) (the runtime's
    /// `control::PdTracking`), gains `control.kp`, `control.kd`.
    Pd,
    /// No inputs: every actuator force is zero.
    None,
}

impl ControlLaw {
    /// Every law, in a fixed order.
    pub const ALL: [ControlLaw; 2] = [Self::Pd, Self::None];

    /// The law's name on the command line and in a configuration.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pd => "pd",
            Self::None => "none",
        }
    }

    /// Parses a law's name, suggesting the nearest one when it is unknown.
    pub fn parse(s: &str) -> Result<Self, AppError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| AppError::UnknownName {
                what: "control law",
                name: input::shown(s),
                suggestion: input::nearest(s, Self::ALL.iter().map(|k| k.name()))
                    .map(str::to_string),
                valid: Self::ALL.iter().map(|k| k.name().to_string()).collect(),
            })
    }
}

/// The numeric keys of `[control]`: only a closed chain's configuration has them.
pub const CONTROL_KEYS: [&str; 2] = ["control.kp", "control.kd"];

/// Generalized-α's spectral radius at infinity when `solver.rho_inf` is not set: it damps
/// the modes a step does not resolve a little, and keeps second order.
pub const DEFAULT_RHO_INF: f64 = 0.8;

/// Keys whose values are words, not numbers.
pub const TEXT_KEYS: &[&str] = &["model", "solver.method", "control.law"];

/// The range of a numeric key (for commands that check one value at a time).
pub fn spec(key: &str) -> Option<&'static Spec> {
    SPECS.iter().find(|s| s.key == key)
}

/// A complete configuration: the model, the solver and every numeric value.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// The model the values are for.
    pub model: ModelKind,
    /// The default solver of `simulate`.
    pub method: SolverKind,
    /// The control law of a closed chain (`control.law`; `None` for the other models).
    pub control: Option<ControlLaw>,
    values: BTreeMap<&'static str, f64>,
}

impl Config {
    /// The defaults of a model: its TOML file in `models/`.
    pub fn defaults(model: ModelKind) -> Result<Self, AppError> {
        let mut c = Config {
            model,
            method: SolverKind::Rkf45,
            control: None,
            values: BTreeMap::new(),
        };
        c.apply_toml(
            model.default_toml(),
            &format!("models/{}.toml", model.name()),
        )?;
        c.model = model;
        c.validate()?;
        Ok(c)
    }

    /// Reads a configuration file over a model's defaults. When the file names a `model` and
    /// `model` is `None`, the file's model supplies the defaults.
    pub fn from_file(path: &Path, model: Option<ModelKind>) -> Result<Self, AppError> {
        let text = std::fs::read_to_string(path).map_err(|cause| AppError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::from_toml_over_defaults(&text, &path.display().to_string(), model)
    }

    /// [`Config::from_file`] on text already read; `origin` names it in errors.
    pub fn from_toml_over_defaults(
        text: &str,
        origin: &str,
        model: Option<ModelKind>,
    ) -> Result<Self, AppError> {
        let table = parse_toml(text, origin)?;
        let file_model = match table.get("model") {
            Some(toml::Value::String(s)) => Some(ModelKind::parse(s)?),
            Some(other) => {
                return Err(AppError::BadValue {
                    key: "model".into(),
                    value: other.to_string(),
                    expected: "a model name in quotes".into(),
                });
            }
            None => None,
        };
        let kind = model.or(file_model).unwrap_or(ModelKind::TIMOSHENKO);
        let mut c = Self::defaults(kind)?;
        c.apply_table(&table, origin)?;
        c.model = kind;
        c.validate()?;
        Ok(c)
    }

    fn apply_toml(&mut self, text: &str, origin: &str) -> Result<(), AppError> {
        let table = parse_toml(text, origin)?;
        self.apply_table(&table, origin)
    }

    fn apply_table(&mut self, table: &toml::Table, origin: &str) -> Result<(), AppError> {
        let mut flat = Vec::new();
        flatten("", table, &mut flat);
        for (key, value) in flat {
            // Only `model` lives at the top level; `G = 1e9` there means `[link] G = 1e9`.
            if !key.contains('.') && key != "model" {
                let mut dotted: Vec<String> = all_keys()
                    .filter(|k| short(k) == key)
                    .map(str::to_string)
                    .collect();
                if dotted.is_empty() {
                    let shorts: Vec<&str> = all_keys().map(short).collect();
                    if let Some(near) = input::nearest(&key, shorts) {
                        dotted = all_keys()
                            .filter(|k| short(k) == near)
                            .map(str::to_string)
                            .collect();
                    }
                }
                return Err(AppError::TopLevelKey {
                    origin: origin.to_string(),
                    key: input::shown(&key),
                    dotted,
                });
            }
            let word = TEXT_KEYS.contains(&key.as_str());
            let text = match &value {
                toml::Value::String(s) if word => s.clone(),
                toml::Value::Integer(i) if !word => i.to_string(),
                toml::Value::Float(f) if !word => format!("{f:e}"),
                other => {
                    let expected = match spec(&key) {
                        _ if word => "a name in quotes".to_string(),
                        Some(s) if s.unit == "1" => "a number, without quotes".to_string(),
                        Some(s) => format!("a number in {}, without quotes", s.unit),
                        None => return Err(unknown_key(&key)),
                    };
                    return Err(AppError::BadValue {
                        key,
                        value: input::shown(&other.to_string()),
                        expected: format!("{expected} (in {origin})"),
                    });
                }
            };
            self.set_exact(&key, &text)?;
        }
        Ok(())
    }

    /// Applies one `NAME=VALUE` override; NAME is a dotted key or an unambiguous bare name.
    pub fn set(&mut self, assignment: &str) -> Result<(), AppError> {
        let (name, value) = input::split_assignment(assignment, "G=2.67e10")?;
        let key = resolve_key(name)?;
        self.set_exact(&key, value)?;
        self.validate()
    }

    /// Sets a numeric key to a value, checking its range (used by sweeps).
    pub fn set_value(&mut self, name: &str, value: f64) -> Result<(), AppError> {
        let key = resolve_key(name)?;
        let s = spec(&key).ok_or_else(|| AppError::BadValue {
            key: key.clone(),
            value: value.to_string(),
            expected: "a numeric key".into(),
        })?;
        refuse_derived(s)?;
        check_range(s, value)?;
        self.values.insert(s.key, value);
        self.validate()
    }

    fn set_exact(&mut self, key: &str, value: &str) -> Result<(), AppError> {
        if key == "solver.method" {
            self.method = SolverKind::parse(value)?;
            return Ok(());
        }
        if key == "model" {
            self.model = ModelKind::parse(value)?;
            return Ok(());
        }
        if key == "control.law" {
            self.control = Some(ControlLaw::parse(value)?);
            return Ok(());
        }
        let s = spec(key).ok_or_else(|| unknown_key(key))?;
        let v: f64 = value.parse().map_err(|_| AppError::BadValue {
            key: key.to_string(),
            value: input::shown(value),
            expected: format!("a number in {}", s.unit),
        })?;
        refuse_derived(s)?;
        check_range(s, v)?;
        self.values.insert(s.key, v);
        Ok(())
    }

    /// Checks that every required key has a value and that the geometry closes.
    pub fn validate(&self) -> Result<(), AppError> {
        let missing: Vec<String> = SPECS
            .iter()
            .filter(|s| !s.optional && !self.values.contains_key(s.key))
            .map(|s| s.key.to_string())
            .collect();
        if !missing.is_empty() {
            return Err(AppError::MissingKeys { keys: missing });
        }
        self.validate_control()?;
        let leg = 2.0 * self.get("hinge.Lf") + self.get("link.L");
        let rb = self.get("geometry.Rb");
        if rb <= leg {
            return Err(AppError::OutOfRange {
                key: "geometry.Rb".into(),
                value: rb,
                range: format!(
                    "({leg}, 10]: it must exceed the leg length 2·hinge.Lf + link.L, so that \
                     the platform radius Rb − leg is positive"
                ),
                unit: "m",
            });
        }
        Ok(())
    }

    /// A closed chain needs its controller's keys; any other model has no inputs, so a
    /// `[control]` key there is a mistake, not something to ignore.
    fn validate_control(&self) -> Result<(), AppError> {
        let given: Vec<&str> = CONTROL_KEYS
            .into_iter()
            .filter(|k| self.values.contains_key(k))
            .chain(self.control.map(|_| "control.law"))
            .collect();
        if self.model.is_closed() {
            let missing: Vec<String> = CONTROL_KEYS
                .into_iter()
                .chain(["control.law"])
                .filter(|k| !given.contains(k))
                .map(str::to_string)
                .collect();
            if !missing.is_empty() {
                return Err(AppError::MissingKeys { keys: missing });
            }
        } else if let Some(key) = given.first() {
            let closed: Vec<&str> = ModelKind::closed_chains().map(ModelKind::name).collect();
            return Err(AppError::BadValue {
                key: key.to_string(),
                value: match *key {
                    "control.law" => self.control.map_or("", ControlLaw::name).to_string(),
                    k => crate::output::readable(self.get(k)),
                },
                expected: format!(
                    "no value: {} has no run-time inputs (its rigid motion is prescribed); the [control] keys apply to the closed chains ({})",
                    self.model,
                    closed.join(", ")
                ),
            });
        }
        Ok(())
    }

    /// The same values for another model: a closed chain's `[control]` keys are taken from
    /// its defaults where this configuration has none, and an open model drops them.
    pub fn for_model(&self, kind: ModelKind) -> Result<Config, AppError> {
        let mut c = self.clone();
        c.model = kind;
        if kind.is_closed() {
            let d = Config::defaults(kind)?;
            c.control = c.control.or(d.control);
            for k in CONTROL_KEYS {
                if let (None, Some(v)) = (c.values.get(k), d.get_opt(k)) {
                    c.values.insert(spec(k).map_or(k, |s| s.key), v);
                }
            }
        } else {
            c.control = None;
            for k in CONTROL_KEYS {
                c.values.remove(k);
            }
        }
        c.validate()?;
        Ok(c)
    }

    /// The value of a numeric key (a required key always has one after validation; an
    /// optional key without a value reads as NaN — use [`Config::get_opt`] for those).
    pub fn get(&self, key: &str) -> f64 {
        self.values.get(key).copied().unwrap_or(f64::NAN)
    }

    /// The value of a key, if it was given.
    pub fn get_opt(&self, key: &str) -> Option<f64> {
        self.values.get(key).copied()
    }

    /// End of the simulated interval: `solver.t_end`, or the trajectory's `tf`.
    pub fn t_end(&self) -> f64 {
        self.get_opt("solver.t_end")
            .unwrap_or_else(|| self.get("trajectory.tf"))
    }

    /// Spectral radius at infinity of generalized-α: `solver.rho_inf`, else 0.8.
    pub fn rho_inf(&self) -> f64 {
        self.get_opt("solver.rho_inf").unwrap_or(DEFAULT_RHO_INF)
    }

    /// Number of output samples.
    pub fn samples(&self) -> usize {
        self.get("solver.samples") as usize
    }

    /// The link's cross-section area A = b·h, in m².
    pub fn area(&self) -> f64 {
        self.get("link.b") * self.get("link.h")
    }

    /// The link's second moment of area I = b·h³/12, in m⁴.
    pub fn second_moment(&self) -> f64 {
        self.get("link.b") * self.get("link.h").powi(3) / 12.0
    }

    /// The hinge stiffnesses `(kx, kth1, kth2)`: given values, else Lobontiu's closed forms
    /// (A.1, and A.2 corrected; the runtime's [`CircularHinge::lobontiu`]).
    ///
    /// # Errors
    /// A hinge geometry the formulas reject (not reachable through a validated configuration),
    /// or a stiffness that overflows or underflows at extreme (each in range) values.
    pub fn hinge_stiffness(&self) -> Result<(f64, f64, f64), AppError> {
        let hinge = CircularHinge {
            t: self.get("hinge.t"),
            radius: self.get("hinge.R"),
            width: self.get("hinge.b"),
            modulus: self.get("link.E"),
        };
        let k = hinge.lobontiu().map_err(AppError::in_model(self.model))?;
        let stiffness = (
            self.get_opt("hinge.kx").unwrap_or(k.k_x),
            self.get_opt("hinge.kth1").unwrap_or(k.k_theta),
            self.get_opt("hinge.kth2").unwrap_or(k.k_theta),
        );
        // Each value is in range, but (A.1), (A.2) can still overflow (a notch radius of
        // 1e-300 m) or underflow: an error naming the inputs, not an infinite spring.
        for (key, v) in [
            ("hinge.kx", stiffness.0),
            ("hinge.kth1", stiffness.1),
            ("hinge.kth2", stiffness.2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(AppError::BadValue {
                    key: key.into(),
                    value: crate::output::readable(v),
                    expected: format!(
                        "a finite, positive stiffness: Lobontiu's (A.1), (A.2) {} for hinge.t = \
                         {:e} m, hinge.R = {:e} m, hinge.b = {:e} m, link.E = {:e} Pa",
                        if v == 0.0 { "underflow" } else { "overflow" },
                        hinge.t,
                        hinge.radius,
                        hinge.width,
                        hinge.modulus
                    ),
                });
            }
        }
        Ok(stiffness)
    }

    /// The model parameters by name: ρ0, ρ1 = ρA, ρI, EI, KAG, L, Lf, mp, Ip, kx, kth1, kth2,
    /// and the geometry C1, C2, Rb, thb_1..3 (the base joints' angles of the drive).
    /// A model takes the names it declares from this superset.
    ///
    /// # Errors
    /// See [`hinge_stiffness`](Self::hinge_stiffness).
    pub fn model_params(&self) -> Result<BTreeMap<&'static str, f64>, AppError> {
        let (a, i) = (self.area(), self.second_moment());
        let rho = self.get("link.rho");
        let (kx, kth1, kth2) = self.hinge_stiffness()?;
        let angles = flexdyn_runtime::kinematics::StageGeometry::default().joint_angles;
        let rho0 = self
            .get_opt("hinge.rho0")
            .unwrap_or_else(|| rho * self.get("hinge.b") * self.get("hinge.H"));
        Ok(BTreeMap::from([
            ("rho0", rho0),
            ("rho1", rho * a),
            ("rhoI", rho * i),
            ("EI", self.get("link.E") * i),
            ("KAG", self.get("link.K") * a * self.get("link.G")),
            ("L", self.get("link.L")),
            ("Lf", self.get("hinge.Lf")),
            ("mp", self.get("platform.mp")),
            ("Ip", self.get("platform.Ip")),
            ("kx", kx),
            ("kth1", kth1),
            ("kth2", kth2),
            // the geometry, for models that close the loops themselves (compliant_3rpr_free)
            ("C1", self.get("trajectory.C1")),
            ("C2", self.get("trajectory.C2")),
            ("Rb", self.get("geometry.Rb")),
            ("thb_1", angles[0]),
            ("thb_2", angles[1]),
            ("thb_3", angles[2]),
        ]))
    }

    /// Every key and its current value, sorted, for summaries.
    pub fn values(&self) -> &BTreeMap<&'static str, f64> {
        &self.values
    }
}

fn parse_toml(text: &str, origin: &str) -> Result<toml::Table, AppError> {
    text.parse::<toml::Table>().map_err(|error| AppError::Toml {
        origin: origin.to_string(),
        error,
    })
}

fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            other => out.push((key, other.clone())),
        }
    }
}

fn all_keys() -> impl Iterator<Item = &'static str> {
    SPECS.iter().map(|s| s.key).chain(TEXT_KEYS.iter().copied())
}

fn unknown_key(name: &str) -> AppError {
    let shorts: Vec<&str> = all_keys().map(short).collect();
    AppError::UnknownName {
        what: "configuration key",
        name: input::shown(name),
        suggestion: input::nearest(name, all_keys().chain(shorts.iter().copied()))
            .map(str::to_string),
        valid: all_keys()
            .filter(|k| spec(k).is_none_or(|s| !s.derived))
            .map(str::to_string)
            .collect(),
    }
}

fn short(key: &str) -> &str {
    key.rsplit_once('.').map_or(key, |(_, s)| s)
}

/// Resolves a dotted key or an unambiguous bare name to its dotted key.
pub fn resolve_key(name: &str) -> Result<String, AppError> {
    if all_keys().any(|k| k == name) {
        return Ok(name.to_string());
    }
    let matches: Vec<&str> = all_keys().filter(|k| short(k) == name).collect();
    match matches.as_slice() {
        [one] => Ok(one.to_string()),
        [] => Err(unknown_key(name)),
        many => Err(AppError::AmbiguousKey {
            name: name.to_string(),
            candidates: many.iter().map(|s| s.to_string()).collect(),
        }),
    }
}

/// A bound as people write it: `0.1`, `1e12`, `-3.141592653589793`.
fn num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Checks `v` against the range of `s`: an error names the key, the value, the range and,
/// where the range is not plain physics, why it ends there.
pub fn check_range(s: &Spec, v: f64) -> Result<(), AppError> {
    let low_ok = if s.min_inclusive {
        v >= s.min
    } else {
        v > s.min
    };
    let open = if s.min_inclusive { "[" } else { "(" };
    let interval = format!("{open}{}, {}]", num(s.min), num(s.max));
    if !(v.is_finite() && low_ok && v <= s.max) {
        let whole = if s.integer { ", a whole number" } else { "" };
        return Err(AppError::OutOfRange {
            key: s.key.to_string(),
            value: v,
            range: format!("{interval}{whole}{}", s.why),
            unit: s.unit,
        });
    }
    if s.integer && v.fract() != 0.0 {
        return Err(AppError::BadValue {
            key: s.key.to_string(),
            value: v.to_string(),
            expected: format!("a whole number in {interval}"),
        });
    }
    Ok(())
}

/// A key that a configuration computes from others cannot be set in it.
fn refuse_derived(s: &Spec) -> Result<(), AppError> {
    if !s.derived {
        return Ok(());
    }
    Err(AppError::BadValue {
        key: s.key.to_string(),
        value: "a value".into(),
        expected: format!(
            "no value: a configuration computes it ({}); only `flexdyn modes` takes it directly",
            s.doc
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Config {
        Config::defaults(ModelKind::TIMOSHENKO).unwrap()
    }

    /// Applies `assignment` to the defaults and returns the error text, or "ok" and the
    /// resulting value of the assigned key.
    fn check(assignment: &str, expected: &str) {
        let mut c = base();
        let got = match c.set(assignment) {
            Ok(()) => {
                let name = assignment.split('=').next().unwrap_or_default().trim();
                let key = resolve_key(name).unwrap();
                format!("ok {key}={}", c.get(&key))
            }
            Err(e) => e.to_string(),
        };
        assert!(
            got.contains(expected),
            "`{assignment}`: expected `{expected}` in `{got}`"
        );
    }

    #[test]
    fn overrides() {
        check("G=2.67e10", "ok link.G=26700000000");
        check("link.G=2.67e10", "ok link.G=26700000000");
        check("h=0.002", "ok link.h=0.002");
        check("hinge.b=0.004", "ok hinge.b=0.004");
        check("samples=11", "ok solver.samples=11");
        check("Lf = 0.008", "ok hinge.Lf=0.008");
        check("b=0.004", "ambiguous");
        check("b=0.004", "link.b, hinge.b");
        check("Gg=1", "did you mean `G`");
        check("link.rhoo=1", "did you mean `link.rho`");
        check("solver.rtl=1e-6", "did you mean `solver.rtol`");
        check("G=-1", "`link.G` = -1 Pa is out of range (0, 1e12]");
        check("K=1.5", "`link.K` = 1.5 is out of range (0, 1]");
        check(
            "samples=2.5",
            "`solver.samples` = `2.5`: expected a whole number in [2, 1e6]",
        );
        check(
            "samples=1e7",
            "is out of range [2, 1e6], a whole number; a run holds",
        );
        check("rtol=1", "`solver.rtol` = 1 is out of range (0, 0.01]");
        check(
            "atol=1e-3",
            "`solver.atol` = 0.001 m is out of range (0, 1e-6]",
        );
        check("A=1e-5", "a configuration computes it");
        check("samples=1", "`solver.samples`");
        check("G=abc", "expected a number in Pa");
        check("G", "NAME=VALUE");
        check("Rb=0.05", "geometry.Rb");
        check("method=dop853", "ok solver.method");
        check("method=dop85", "did you mean `dop853`");
    }

    #[test]
    fn defaults_are_tables_1_and_2() {
        let c = base();
        // Table 1: A = 0.18e-4 m², I = 1.35e-11 m⁴ from b = 6 mm, h = 3 mm.
        assert!((c.area() - 1.8e-5).abs() < 1e-18);
        assert!((c.second_moment() - 1.35e-11).abs() < 1e-22);
        assert_eq!(c.get("link.L"), 0.05249);
        assert_eq!(c.get("link.G"), 2.6e9);
        assert_eq!(c.get("hinge.Lf"), 0.006);
        assert_eq!(c.t_end(), 1e-3);
        assert_eq!(c.samples(), 1001);
        let p = c.model_params().unwrap();
        assert!((p["rho1"] - 2770.0 * 1.8e-5).abs() < 1e-12);
        assert!((p["EI"] - 7.1e10 * 1.35e-11).abs() < 1e-9);
        assert!((p["KAG"] - 0.83 * 1.8e-5 * 2.6e9).abs() < 1e-6);
        for m in ModelKind::all() {
            let d = Config::defaults(m).unwrap();
            assert_eq!(d.model, m);
            assert_eq!(d.model_params().unwrap(), p, "{m}: same physical defaults");
        }
    }

    #[test]
    fn the_values_quoted_in_the_toml_comments_are_the_computed_ones() {
        let p = base().model_params().unwrap();
        for (name, quoted) in [
            ("kx", 3.8234e7),
            ("kth1", 1.5713),
            ("kth2", 1.5713),
            ("rho0", 0.02493),
        ] {
            let rel = (p[name] / quoted - 1.0).abs();
            assert!(
                rel < 5e-5,
                "{name}: computed {} vs quoted {quoted}",
                p[name]
            );
        }
    }

    #[test]
    fn config_files_override_defaults_and_name_their_errors() {
        let c = Config::from_toml_over_defaults(
            "model = \"compliant_3rpr_eb\"\n[link]\nG = 2.67e10\n[solver]\nmethod = \"dop853\"\nsamples = 21\n",
            "test.toml",
            None,
        )
        .unwrap();
        assert_eq!(c.model, ModelKind::EULER_BERNOULLI);
        assert_eq!(c.get("link.G"), 2.67e10);
        assert_eq!(c.samples(), 21);
        assert_eq!(c.method, SolverKind::Dop853);
        assert_eq!(c.get("link.L"), 0.05249, "untouched keys keep defaults");

        let e = Config::from_toml_over_defaults("[link]\nGG = 1.0\n", "x.toml", None).unwrap_err();
        assert!(e.to_string().contains("link.G"), "{e}");
        let e = Config::from_toml_over_defaults("[link\n", "x.toml", None).unwrap_err();
        assert!(e.to_string().contains("x.toml"), "{e}");
        let e = Config::from_toml_over_defaults("[link]\nh = 0.0\n", "x.toml", None).unwrap_err();
        assert!(e.to_string().contains("link.h"), "{e}");
        // Keys live in tables: a top-level `G` is `link.G` misplaced, not an unknown `G`.
        let e = Config::from_toml_over_defaults("G = 1e9\n", "x.toml", None).unwrap_err();
        let e = e.to_string();
        assert!(e.contains("x.toml: `G` is at the top level"), "{e}");
        assert!(e.contains("under [link] (the dotted key `link.G`)"), "{e}");
        assert!(!e.contains("did you mean `G`"), "{e}");
        // A number in quotes is not a number.
        let e = Config::from_toml_over_defaults("[solver]\nsamples = \"11\"\n", "x.toml", None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`solver.samples`") && e.contains("without quotes"),
            "{e}"
        );
        let e = Config::from_toml_over_defaults("[solver]\nmethod = 3\n", "x.toml", None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`solver.method`") && e.contains("in quotes"),
            "{e}"
        );
    }
}
