//! The FMU's variables and their value references, computed from a model's names alone.
//!
//! One function, [`Layout::new`], decides every variable of an FMU: the command that writes
//! `modelDescription.xml` (from the generator's tables) and the FMU itself (from the
//! [`GeneratedModel`] constants) call it with the same [`ModelInfo`], so the value references
//! in the description and in the binary cannot disagree. A variable's value reference is its
//! position in [`Layout::vars`]; its `ModelVariables` index is that plus one.

use flexdyn_runtime::{GeneratedModel, Quantity, SiUnit};

use flexdyn_runtime::basis::recipe::ShapeRecipe;

/// A named quantity with owned strings (from the generator or from a compiled model).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Named {
    /// Flattened name: `delta_1_2`.
    pub name: String,
    /// Unit as written in the model, empty when none.
    pub unit: String,
    /// The unit in SI base units.
    pub si: SiUnit,
    /// Documentation string, empty when none.
    pub doc: String,
}

impl From<&Quantity> for Named {
    fn from(q: &Quantity) -> Self {
        Self {
            name: q.name.to_string(),
            unit: q.unit.to_string(),
            si: q.si,
            doc: q.doc.to_string(),
        }
    }
}

/// What the layout needs to know of a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelInfo {
    /// The model's name, the FMU's `modelIdentifier`.
    pub name: String,
    /// The model's description.
    pub description: String,
    /// Parameters, in declaration order.
    pub params: Vec<Named>,
    /// Generalized coordinates.
    pub coords: Vec<Named>,
    /// Prescribed coordinates.
    pub prescribed: Vec<Named>,
    /// Basis family names.
    pub families: Vec<String>,
    /// The run-time inputs (`input` statements), in the order of the model's inputs.
    pub inputs: Vec<Named>,
    /// The holonomic constraints' names, in the order of φ and λ (empty: an open chain).
    pub constraints: Vec<String>,
}

impl ModelInfo {
    /// The information of a compiled model.
    pub fn of<const N: usize, const P: usize, M: GeneratedModel<N, P>>() -> Self {
        Self {
            name: M::NAME.to_string(),
            description: M::DESCRIPTION.to_string(),
            params: M::PARAMETERS.iter().map(Named::from).collect(),
            coords: M::COORDINATE_QUANTITIES.iter().map(Named::from).collect(),
            prescribed: M::PRESCRIBED_QUANTITIES.iter().map(Named::from).collect(),
            families: M::BASIS_FAMILIES.iter().map(|s| s.to_string()).collect(),
            inputs: M::INPUT_QUANTITIES.iter().map(Named::from).collect(),
            constraints: M::CONSTRAINT_NAMES.iter().map(|s| s.to_string()).collect(),
        }
    }
}

/// Where the prescribed coordinates come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DriveKind {
    /// The model's own drive inside the FMU: the inverse kinematics of the platform
    /// trajectory (5.4), its settings as parameters (3-RPR models only).
    Trajectory,
    /// Every prescribed value, rate and acceleration is an FMI input.
    Inputs,
}

impl DriveKind {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Trajectory => "trajectory",
            Self::Inputs => "inputs",
        }
    }
}

/// A setting of the FMU that is not a model parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Setting {
    /// Relative tolerance of `fmi2DoStep`'s RKF45.
    Rtol,
    /// Absolute tolerance of `fmi2DoStep`'s RKF45.
    Atol,
    /// Trajectory (5.4): home x, `trajectory.C1`.
    C1,
    /// Home y, `trajectory.C2`.
    C2,
    /// Travel, `trajectory.xf` (in x and in y).
    Xf,
    /// Duration, `trajectory.tf`.
    Tf,
    /// Platform orientation, `trajectory.thp`.
    Thp,
    /// Base-joint radius, `geometry.Rb`.
    Rb,
}

impl Setting {
    /// The settings of the trajectory drive, in layout order.
    pub const DRIVE: [Setting; 6] = [
        Setting::C1,
        Setting::C2,
        Setting::Xf,
        Setting::Tf,
        Setting::Thp,
        Setting::Rb,
    ];

    /// The variable's name: the configuration key of the application (`--set` takes it).
    pub fn name(self) -> &'static str {
        match self {
            Self::Rtol => "solver.rtol",
            Self::Atol => "solver.atol",
            Self::C1 => "trajectory.C1",
            Self::C2 => "trajectory.C2",
            Self::Xf => "trajectory.xf",
            Self::Tf => "trajectory.tf",
            Self::Thp => "trajectory.thp",
            Self::Rb => "geometry.Rb",
        }
    }

    fn unit(self) -> (&'static str, SiUnit) {
        let m = SiUnit {
            m: 1,
            ..SiUnit::ONE
        };
        match self {
            Self::Rtol => ("", SiUnit::ONE),
            Self::Atol => ("", SiUnit::ONE),
            Self::C1 | Self::C2 | Self::Xf | Self::Rb => ("m", m),
            Self::Tf => (
                "s",
                SiUnit {
                    s: 1,
                    ..SiUnit::ONE
                },
            ),
            Self::Thp => (
                "rad",
                SiUnit {
                    rad: 1,
                    ..SiUnit::ONE
                },
            ),
        }
    }

    fn doc(self) -> &'static str {
        match self {
            Self::Rtol => "relative tolerance of the RKF45 steps of fmi2DoStep (Co-Simulation)",
            Self::Atol => {
                "absolute tolerance of the RKF45 steps of fmi2DoStep, in the units of each state"
            }
            Self::C1 => "trajectory (5.4): home position x of the platform",
            Self::C2 => "trajectory (5.4): home position y of the platform",
            Self::Xf => "trajectory (5.4): travel in x and in y",
            Self::Tf => "trajectory (5.4): duration of the motion",
            Self::Thp => "trajectory (5.4): constant platform orientation",
            Self::Rb => "radius of the circle of the base joints",
        }
    }

    /// The default start value when neither the model's TOML nor `--set` gives one.
    pub fn default_start(self) -> Option<f64> {
        match self {
            Self::Rtol => Some(1e-10),
            Self::Atol => Some(1e-12),
            _ => None,
        }
    }
}

/// What a variable stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Model parameter `k` (declaration order).
    Param(usize),
    /// An FMU setting.
    Setting(Setting),
    /// Coordinate `k`, a continuous state and an output.
    Q(usize),
    /// The rate of coordinate `k`, a continuous state.
    Qd(usize),
    /// `der(q_k)`.
    DerQ(usize),
    /// `der(q̇_k)`, the acceleration.
    DerQd(usize),
    /// A run-time input of the model (`input` statement) `k`: an actuator force, a
    /// controller's output; held constant over a Co-Simulation step.
    ModelInput(usize),
    /// The residual φ of constraint `k` (zero on the constraint).
    Residual(usize),
    /// The multiplier λ of constraint `k` (`Gᵀλ` is the constraint force on the left of
    /// `M q̈ + Gᵀλ = f`).
    Multiplier(usize),
    /// The largest |φ| the last communication step built up before its projection.
    Drift,
    /// Input: prescribed coordinate `slot`, derivative `order` (0 value, 1 rate, 2 accel).
    Input {
        /// Prescribed slot.
        slot: usize,
        /// 0, 1 or 2.
        order: u8,
    },
    /// Kinetic energy T.
    Kinetic,
    /// Potential energy V.
    Potential,
    /// Deflection `W_chain(L/2)` (`at_l5 = false`) or `W_chain(L/5)` of a 3-RPR link.
    Deflection {
        /// Chain 1..3.
        chain: usize,
        /// At L/5 rather than L/2.
        at_l5: bool,
    },
}

/// FMI causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Causality {
    /// `parameter`.
    Parameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `local`.
    Local,
}

impl Causality {
    /// The attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Self::Parameter => "parameter",
            Self::Input => "input",
            Self::Output => "output",
            Self::Local => "local",
        }
    }
}

/// One scalar variable of the FMU (all are `Real`).
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Name in `modelDescription.xml`.
    pub name: String,
    /// What it stands for.
    pub role: Role,
    /// Causality.
    pub causality: Causality,
    /// Unit as written (the `Unit` name), empty for none.
    pub unit: String,
    /// The unit in SI base units.
    pub si: SiUnit,
    /// Description.
    pub doc: String,
}

impl Variable {
    /// Whether the importer sets its value (parameters, inputs, states' start values).
    pub fn has_start(&self) -> bool {
        matches!(
            self.role,
            Role::Param(_)
                | Role::Setting(_)
                | Role::Q(_)
                | Role::Qd(_)
                | Role::Input { .. }
                | Role::ModelInput(_)
        )
    }
}

/// Which coordinates are independent: all for an open chain; for a closed one, the names
/// `free`, one fewer than the coordinates per constraint.
fn independent(info: &ModelInfo, free: &[String]) -> Result<Vec<bool>, String> {
    let (n, c) = (info.coords.len(), info.constraints.len());
    let names = || {
        info.coords
            .iter()
            .map(|x| x.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if c == 0 {
        if !free.is_empty() {
            return Err(format!(
                "model `{}` has no constraints, so every coordinate is independent: \
                 `--free` is for closed chains",
                info.name
            ));
        }
        return Ok(vec![true; n]);
    }
    let mut out = vec![false; n];
    for f in free {
        let k = info
            .coords
            .iter()
            .position(|x| x.name == *f)
            .ok_or_else(|| {
                format!(
                    "`{f}` (in `--free`) is not a coordinate of model `{}`; its coordinates \
                     are: {}",
                    info.name,
                    names()
                )
            })?;
        out[k] = true;
    }
    let given = out.iter().filter(|&&x| x).count();
    if given + c != n {
        return Err(format!(
            "model `{}` has {n} coordinates and {c} constraints ({}), so {} coordinate(s) are \
             independent: name them with `--free NAME,…` (their start values are kept when \
             initialization ends; the other {c} are solved for from the constraints); {} \
             named; the coordinates are: {}",
            info.name,
            info.constraints.join(", "),
            n - c,
            if given == 0 {
                "none is".to_string()
            } else {
                format!("{given} distinct are")
            },
            names()
        ));
    }
    Ok(out)
}

/// Every variable of one FMU, in value-reference order.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// The model.
    pub info: ModelInfo,
    /// How the prescribed coordinates are given.
    pub drive: Option<DriveKind>,
    /// How mode shapes and the drive follow from the parameters.
    pub recipe: ShapeRecipe,
    /// Which coordinates are independent (a closed chain: their start values are kept
    /// when initialization ends, the others are solved for from the constraints); all of
    /// them for an open chain.
    pub free: Vec<bool>,
    /// The variables; the value reference is the position.
    pub vars: Vec<Variable>,
}

fn rate_unit(unit: &str, order: u8) -> String {
    let per = if order == 1 { "s" } else { "s^2" };
    match unit {
        "" | "1" => format!("1/{per}"),
        u if u.contains('/') => format!("({u})/{per}"),
        u => format!("{u}/{per}"),
    }
}

fn rate_si(si: SiUnit, order: u8) -> SiUnit {
    SiUnit {
        s: si.s - i32::from(order),
        ..si
    }
}

impl Layout {
    /// The variables of `info`'s FMU with prescribed coordinates from `drive` (ignored
    /// when the model has none) and, for a closed chain, the independent coordinates
    /// `free` (one fewer than the coordinates per constraint).
    ///
    /// # Errors
    /// A model with bases but no known recipe for its mode shapes, `--drive trajectory`
    /// for a model the 3-RPR drive does not fit, or independent coordinates that are
    /// unknown, of the wrong number, or given for an open chain; the message says why and
    /// what to do.
    pub fn new(info: ModelInfo, drive: DriveKind, free: &[String]) -> Result<Self, String> {
        let drive = (!info.prescribed.is_empty()).then_some(drive);
        let recipe = crate::recipe::detect(&info, drive)?;
        let free = independent(&info, free)?;
        let mut vars = Vec::new();
        let mut push = |name: String, role, causality, unit: &str, si, doc: &str| {
            vars.push(Variable {
                name,
                role,
                causality,
                unit: unit.to_string(),
                si,
                doc: doc.to_string(),
            })
        };
        for (k, p) in info.params.iter().enumerate() {
            push(
                p.name.clone(),
                Role::Param(k),
                Causality::Parameter,
                &p.unit,
                p.si,
                &p.doc,
            );
        }
        let mut settings = vec![Setting::Rtol, Setting::Atol];
        if drive == Some(DriveKind::Trajectory) {
            settings.extend(Setting::DRIVE);
        }
        for s in settings {
            let (unit, si) = s.unit();
            push(
                s.name().to_string(),
                Role::Setting(s),
                Causality::Parameter,
                unit,
                si,
                s.doc(),
            );
        }
        for (k, u) in info.inputs.iter().enumerate() {
            push(
                u.name.clone(),
                Role::ModelInput(k),
                Causality::Input,
                &u.unit,
                u.si,
                &u.doc,
            );
        }
        if drive == Some(DriveKind::Inputs) {
            for (slot, p) in info.prescribed.iter().enumerate() {
                for order in 0..3u8 {
                    let (name, unit, doc) = match order {
                        0 => (p.name.clone(), p.unit.clone(), p.doc.clone()),
                        1 => (
                            format!("{}_dot", p.name),
                            rate_unit(&p.unit, 1),
                            format!("rate of {}", p.name),
                        ),
                        _ => (
                            format!("{}_ddot", p.name),
                            rate_unit(&p.unit, 2),
                            format!("acceleration of {}", p.name),
                        ),
                    };
                    push(
                        name,
                        Role::Input { slot, order },
                        Causality::Input,
                        &unit,
                        rate_si(p.si, order),
                        &doc,
                    );
                }
            }
        }
        let closed = !info.constraints.is_empty();
        // A closed chain's start values: kept (independent) or a first guess (dependent).
        let start_role = |k: usize, rate: bool| match (closed, free[k], rate) {
            (false, _, _) => "",
            (true, true, _) => " (independent: its start value is kept when initialization ends)",
            (true, false, false) => {
                " (dependent: solved for from the constraints when initialization ends; its \
                 start value is the first guess)"
            }
            (true, false, true) => {
                " (dependent: solved for from the velocity constraints when initialization \
                 ends; its start value is not used)"
            }
        };
        for (k, c) in info.coords.iter().enumerate() {
            push(
                c.name.clone(),
                Role::Q(k),
                Causality::Output,
                &c.unit,
                c.si,
                &format!("{}{}", c.doc, start_role(k, false)),
            );
        }
        for (k, c) in info.coords.iter().enumerate() {
            push(
                format!("{}_dot", c.name),
                Role::Qd(k),
                Causality::Local,
                &rate_unit(&c.unit, 1),
                rate_si(c.si, 1),
                &format!("rate of {}{}", c.name, start_role(k, true)),
            );
        }
        for (k, c) in info.coords.iter().enumerate() {
            push(
                format!("der({})", c.name),
                Role::DerQ(k),
                Causality::Local,
                &rate_unit(&c.unit, 1),
                rate_si(c.si, 1),
                &format!("time derivative of {}", c.name),
            );
        }
        for (k, c) in info.coords.iter().enumerate() {
            push(
                format!("der({}_dot)", c.name),
                Role::DerQd(k),
                Causality::Local,
                &rate_unit(&c.unit, 2),
                rate_si(c.si, 2),
                &format!("acceleration of {}", c.name),
            );
        }
        let joule = SiUnit {
            kg: 1,
            m: 2,
            s: -2,
            rad: 0,
        };
        push(
            "T".into(),
            Role::Kinetic,
            Causality::Output,
            "J",
            joule,
            "kinetic energy",
        );
        push(
            "V".into(),
            Role::Potential,
            Causality::Output,
            "J",
            joule,
            "potential energy",
        );
        for (k, name) in info.constraints.iter().enumerate() {
            push(
                name.clone(),
                Role::Residual(k),
                Causality::Output,
                "",
                SiUnit::ONE,
                &format!("residual φ of the constraint {name} (zero on it)"),
            );
        }
        for (k, name) in info.constraints.iter().enumerate() {
            push(
                format!("lambda_{name}"),
                Role::Multiplier(k),
                Causality::Output,
                "",
                SiUnit::ONE,
                &format!(
                    "multiplier λ of the constraint {name} (G^T λ is the constraint force on \
                     the left of M q'' + G^T λ = f)"
                ),
            );
        }
        if closed {
            push(
                "constraint_drift".into(),
                Role::Drift,
                Causality::Output,
                "",
                SiUnit::ONE,
                "largest |φ| over the constraints that the last communication step built up \
                 before its projection onto them (0 before the first step)",
            );
        }
        if let ShapeRecipe::Link { .. } = recipe {
            for at_l5 in [false, true] {
                for chain in 1..=3 {
                    let (name, doc) = if at_l5 {
                        (
                            format!("w{chain}_l5"),
                            format!("deflection W_{chain}(L/5) of link {chain}"),
                        )
                    } else {
                        (
                            format!("w{chain}_mid"),
                            format!("deflection W_{chain}(L/2) of link {chain}"),
                        )
                    };
                    push(
                        name,
                        Role::Deflection { chain, at_l5 },
                        Causality::Output,
                        "m",
                        SiUnit {
                            m: 1,
                            ..SiUnit::ONE
                        },
                        &doc,
                    );
                }
            }
        }
        Ok(Self {
            info,
            drive,
            recipe,
            free,
            vars,
        })
    }

    /// Whether the model is a closed chain (its FMU is Co-Simulation only).
    pub fn closed(&self) -> bool {
        !self.info.constraints.is_empty()
    }

    /// The indices of the independent coordinates.
    pub fn free_indices(&self) -> Vec<usize> {
        (0..self.free.len()).filter(|&k| self.free[k]).collect()
    }

    /// The value reference of the variable with role `role`.
    pub fn vr(&self, role: Role) -> Option<usize> {
        self.vars.iter().position(|v| v.role == role)
    }

    /// Names of the variables whose start value the importer may leave out only if the FMU
    /// has one: parameters and settings (states and inputs default to 0).
    pub fn needs_start(&self) -> impl Iterator<Item = &Variable> {
        self.vars
            .iter()
            .filter(|v| matches!(v.role, Role::Param(_) | Role::Setting(_)))
    }
}
