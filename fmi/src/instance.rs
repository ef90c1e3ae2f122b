//! One FMU instance, in safe Rust: its values, its state machine (FMI 2.0, sections 3.2.3
//! and 4.2.4) and its evaluation. The C boundary (`abi`) turns pointers into slices, calls
//! these methods and reports their errors through the logger.

use flexdyn_runtime::basis::recipe::{chain_mode, deflection_shapes, model_from_params};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::trajectory::{Drive, Paper54};
use flexdyn_runtime::{GeneratedModel, Prescribed};

use crate::chain::{Chain, Open};
use crate::layout::{DriveKind, Layout, ModelInfo, Role, Setting};
use crate::recipe::{self, DriveSettings};

/// An FMI 2.0 status (`fmi2Status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(i32)]
pub enum Status {
    /// `fmi2OK`.
    Ok = 0,
    /// `fmi2Warning`.
    Warning = 1,
    /// `fmi2Discard`.
    Discard = 2,
    /// `fmi2Error`.
    Error = 3,
    /// `fmi2Fatal`.
    Fatal = 4,
    /// `fmi2Pending`.
    Pending = 5,
}

/// A failed call: the status to return and the message for the logger.
#[derive(Clone, Debug, PartialEq)]
pub struct FmiError {
    /// What the call returns.
    pub status: Status,
    /// What the logger is told.
    pub message: String,
}

impl FmiError {
    /// An `fmi2Error` with a message.
    pub fn error(message: impl Into<String>) -> Self {
        Self {
            status: Status::Error,
            message: message.into(),
        }
    }
}

/// Model Exchange or Co-Simulation (`fmi2Type`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `fmi2ModelExchange`.
    ModelExchange,
    /// `fmi2CoSimulation`.
    CoSimulation,
}

/// Where in its life an instance is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    Initialization,
    /// Model Exchange: event mode.
    Event,
    /// Model Exchange: continuous-time mode.
    ContinuousTime,
    /// Co-Simulation: between steps.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After a failure: only `fmi2Reset`, `fmi2FreeInstance` and getters are allowed.
    Failed,
}

/// What the model needs built once per parameter set.
struct Built<M> {
    model: M,
    drive: Option<Drive<Paper54>>,
    /// φ_j(L/2) and φ_j(L/5), modes from 1 (3-RPR models).
    phi_mid: Vec<f64>,
    phi_l5: Vec<f64>,
}

/// One instance of the FMU of model `M`, an open chain or (`K = Closed<C>`) a closed one.
pub struct Instance<M, const N: usize, const P: usize, K = Open> {
    layout: Layout,
    chain: std::marker::PhantomData<K>,
    /// The largest |φ| the last step built up before its projection.
    drift: f64,
    kind: Kind,
    phase: Phase,
    /// Values by value reference: parameters, settings, inputs and states are stored here.
    values: Vec<f64>,
    /// The start values, for `fmi2Reset`.
    starts: Vec<f64>,
    t: f64,
    built: Option<Built<M>>,
    /// Offsets of the first `q` and the first `q̇` in `values`.
    q0: usize,
    qd0: usize,
}

fn role_names(layout: &Layout) -> String {
    layout
        .vars
        .iter()
        .filter(|v| v.has_start())
        .map(|v| v.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// What an FMU binary was built as: its drive and, for a closed chain, its independent
/// coordinates (the `Spec` that `flexdyn fmu` writes into the FMU crate).
#[derive(Clone, Copy, Debug)]
pub struct Build<'a> {
    /// The drive.
    pub drive: DriveKind,
    /// The independent coordinates of a closed chain (empty for an open one).
    pub free: &'a [&'a str],
}

impl Build<'_> {
    fn layout<M: GeneratedModel<N, P>, const N: usize, const P: usize>(
        &self,
    ) -> Result<Layout, FmiError> {
        let free: Vec<String> = self.free.iter().map(|s| s.to_string()).collect();
        Layout::new(ModelInfo::of::<N, P, M>(), self.drive, &free).map_err(FmiError::error)
    }
}

impl<M, const N: usize, const P: usize, K> Instance<M, N, P, K>
where
    M: GeneratedModel<N, P>,
    K: Chain<M, N, P>,
{
    /// A new instance with the start values `starts` (by value reference; the FMU's
    /// description carries the same).
    ///
    /// # Errors
    /// A layout that cannot be made for `M` as built (the FMU was built for it, so only a
    /// mismatched binary can fail here); Model Exchange of a closed chain.
    pub fn new(kind: Kind, build: &Build<'_>, starts: &[f64]) -> Result<Self, FmiError> {
        let layout = build.layout::<M, N, P>()?;
        if K::CLOSED == layout.info.constraints.is_empty() {
            return Err(FmiError::error(format!(
                "the binary integrates model `{}` as {} chain, but the model has {} \
                 constraints (a mismatched build)",
                M::NAME,
                if K::CLOSED { "a closed" } else { "an open" },
                layout.info.constraints.len()
            )));
        }
        if K::CLOSED && kind == Kind::ModelExchange {
            return Err(FmiError::error(format!(
                "model `{}` is a closed chain (constraints {}): this FMU is Co-Simulation \
                 only, since Model Exchange would let the importer's integrator drift off \
                 the constraints; instantiate it as fmi2CoSimulation",
                M::NAME,
                layout.info.constraints.join(", ")
            )));
        }
        if starts.len() != layout.vars.len() {
            return Err(FmiError::error(format!(
                "the FMU's start values ({}) do not match its {} variables",
                starts.len(),
                layout.vars.len()
            )));
        }
        let q0 = layout.vr(Role::Q(0)).unwrap_or(0);
        let qd0 = layout.vr(Role::Qd(0)).unwrap_or(0);
        Ok(Self {
            layout,
            chain: std::marker::PhantomData,
            drift: 0.0,
            kind,
            phase: Phase::Instantiated,
            values: starts.to_vec(),
            starts: starts.to_vec(),
            t: 0.0,
            built: None,
            q0,
            qd0,
        })
    }

    /// A new instance with the start values of the FMU's `resources/start_values.txt`;
    /// `location` is the `fmuResourceLocation` URI of `fmi2Instantiate`.
    ///
    /// # Errors
    /// A missing or malformed start-value file.
    pub fn from_resources(kind: Kind, build: &Build<'_>, location: &str) -> Result<Self, FmiError> {
        let layout = build.layout::<M, N, P>()?;
        let dir = crate::description::path_of_uri(location).ok_or_else(|| {
            FmiError::error(format!(
                "fmuResourceLocation `{location}` is not a file URI (file:///…)"
            ))
        })?;
        let file = dir.join(crate::description::START_VALUES);
        let text = std::fs::read_to_string(&file).map_err(|e| {
            FmiError::error(format!(
                "cannot read the start values {}: {e}",
                file.display()
            ))
        })?;
        let starts = crate::description::parse_start_values(&text, &layout)
            .map_err(|e| FmiError::error(format!("{}: {e}", file.display())))?;
        Self::new(kind, build, &starts)
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Marks the instance failed and passes the error on.
    fn fail<T>(&mut self, e: FmiError) -> Result<T, FmiError> {
        if e.status >= Status::Error {
            self.phase = Phase::Failed;
        }
        Err(e)
    }

    fn require(&self, allowed: &[Phase], call: &str) -> Result<(), FmiError> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(FmiError::error(format!(
                "{call} is not allowed in the {:?} state (FMI 2.0 allows it in: {})",
                self.phase,
                allowed
                    .iter()
                    .map(|p| format!("{p:?}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )))
        }
    }

    /// `fmi2SetupExperiment`: the start time.
    pub fn setup_experiment(&mut self, start: f64) -> Result<(), FmiError> {
        self.require(&[Phase::Instantiated], "fmi2SetupExperiment")?;
        if !start.is_finite() {
            return Err(FmiError::error(format!("start time {start} is not finite")));
        }
        self.t = start;
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Result<(), FmiError> {
        self.require(&[Phase::Instantiated], "fmi2EnterInitializationMode")?;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: the model, its mode shapes, modal integrals and drive are
    /// built from the parameter values.
    pub fn exit_initialization(&mut self) -> Result<(), FmiError> {
        self.require(&[Phase::Initialization], "fmi2ExitInitializationMode")?;
        if let Err(e) = self.build().and_then(|()| self.assemble()) {
            return self.fail(e);
        }
        self.phase = match self.kind {
            Kind::ModelExchange => Phase::Event,
            Kind::CoSimulation => Phase::StepComplete,
        };
        Ok(())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<(), FmiError> {
        self.require(
            &[Phase::Event, Phase::ContinuousTime, Phase::StepComplete],
            "fmi2Terminate",
        )?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// A closed chain's consistent initial state: the independent coordinates and rates keep
    /// their values, the dependent ones are solved for (the runtime's `assemble`).
    fn assemble(&mut self) -> Result<(), FmiError> {
        if !K::CLOSED {
            return Ok(());
        }
        let (q, qd) = self.state();
        let t = self.t;
        let p = self.prescribed(t)?;
        let free = self.layout.free_indices();
        let b = self.model_with_inputs()?;
        let (q, qd) = K::assemble(&b.model, t, (&q, &qd), &p, &free)
            .map_err(|e| FmiError::error(format!("initialization failed: {e}")))?;
        self.values[self.q0..self.q0 + N].copy_from_slice(q.as_slice());
        self.values[self.qd0..self.qd0 + N].copy_from_slice(qd.as_slice());
        Ok(())
    }

    /// The built model with the FMU's current input values set in it (built first when a
    /// parameter changed).
    fn model_with_inputs(&mut self) -> Result<&Built<M>, FmiError> {
        self.ensure_built()?;
        let inputs: Vec<f64> = self
            .layout
            .vars
            .iter()
            .enumerate()
            .filter(|(_, v)| matches!(v.role, Role::ModelInput(_)))
            .map(|(vr, _)| self.values[vr])
            .collect();
        let b = self
            .built
            .as_mut()
            .ok_or_else(|| FmiError::error("the model is not built"))?;
        let slot = b.model.inputs_mut();
        if slot.len() != inputs.len() {
            return Err(FmiError::error(format!(
                "the model has {} inputs but the FMU {} (a mismatched build)",
                slot.len(),
                inputs.len()
            )));
        }
        slot.copy_from_slice(&inputs);
        Ok(b)
    }

    /// `fmi2Reset`: back to the start values, as after `fmi2Instantiate`.
    pub fn reset(&mut self) {
        self.values.clone_from(&self.starts);
        self.built = None;
        self.drift = 0.0;
        self.t = 0.0;
        self.phase = Phase::Instantiated;
    }

    fn setting(&self, s: Setting) -> f64 {
        self.layout
            .vr(Role::Setting(s))
            .map_or(f64::NAN, |vr| self.values[vr])
    }

    fn param_by_name(&self, name: &str) -> f64 {
        self.layout
            .vars
            .iter()
            .position(|v| matches!(v.role, Role::Param(_)) && v.name == name)
            .map_or(f64::NAN, |vr| self.values[vr])
    }

    /// Builds the model from the current parameter values.
    fn build(&mut self) -> Result<(), FmiError> {
        // Every parameter and setting must be finite; name all that are not.
        let bad: Vec<String> = self
            .layout
            .vars
            .iter()
            .enumerate()
            .filter(|(vr, v)| v.has_start() && !self.values[*vr].is_finite())
            .map(|(vr, v)| format!("{} = {}", v.name, self.values[vr]))
            .collect();
        if !bad.is_empty() {
            return Err(FmiError::error(format!(
                "initialization failed: not finite: {}",
                bad.join(", ")
            )));
        }
        let (rtol, atol) = (self.setting(Setting::Rtol), self.setting(Setting::Atol));
        if !(rtol > 0.0 && rtol < 1.0 && atol > 0.0) {
            return Err(FmiError::error(format!(
                "initialization failed: solver.rtol = {rtol} must be in (0, 1) and \
                 solver.atol = {atol} must be positive"
            )));
        }
        let lookup = |n: &str| {
            let v = self.param_by_name(n);
            (!v.is_nan()).then_some(v)
        };
        let (model, shapes) = model_from_params::<M, N, P>(lookup)
            .map_err(|e| FmiError::error(format!("initialization failed: {e}")))?;
        let (phi_mid, phi_l5) = match &shapes {
            Some(b) => deflection_shapes(b, self.param_by_name("L")),
            None => (Vec::new(), Vec::new()),
        };
        let drive = if self.layout.drive == Some(DriveKind::Trajectory) {
            let s = DriveSettings {
                c1: self.setting(Setting::C1),
                c2: self.setting(Setting::C2),
                xf: self.setting(Setting::Xf),
                tf: self.setting(Setting::Tf),
                thp: self.setting(Setting::Thp),
                rb: self.setting(Setting::Rb),
                lf: self.param_by_name("Lf"),
                l: self.param_by_name("L"),
            };
            let d = recipe::drive(&s)
                .map_err(|e| FmiError::error(format!("initialization failed: {e}")))?;
            d.at(self.t)
                .map_err(|e| FmiError::error(format!("initialization failed: {e}")))?;
            Some(d)
        } else {
            None
        };
        self.built = Some(Built {
            model,
            drive,
            phi_mid,
            phi_l5,
        });
        Ok(())
    }

    /// The model, rebuilt first when a parameter changed.
    fn ensure_built(&mut self) -> Result<(), FmiError> {
        if self.built.is_none() {
            self.build()?;
        }
        Ok(())
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), FmiError> {
        use Phase::*;
        self.require(
            &[
                Instantiated,
                Initialization,
                Event,
                ContinuousTime,
                StepComplete,
            ],
            "fmi2SetReal",
        )?;
        // Every pair is checked before any is stored: a refused call changes nothing.
        for (&vr, &v) in vrs.iter().zip(values) {
            let var = self.layout.vars.get(vr as usize).ok_or_else(|| {
                FmiError::error(format!(
                    "fmi2SetReal: value reference {vr} does not exist (the FMU has {})",
                    self.layout.vars.len()
                ))
            })?;
            let allowed = match var.role {
                Role::Param(_) | Role::Setting(_) => {
                    matches!(
                        self.phase,
                        Instantiated | Initialization | Event | StepComplete
                    )
                }
                Role::Q(_) | Role::Qd(_) => matches!(self.phase, Instantiated | Initialization),
                Role::Input { .. } | Role::ModelInput(_) => true,
                _ => false,
            };
            if !allowed {
                return Err(FmiError::error(format!(
                    "fmi2SetReal: `{}` cannot be set in the {:?} state; settable: {}",
                    var.name,
                    self.phase,
                    role_names(&self.layout)
                )));
            }
            // Refused here, where the importer sees which call and variable was wrong, rather
            // than later as a failed initialization or a NaN state.
            if !v.is_finite() {
                return Err(FmiError::error(format!(
                    "fmi2SetReal: `{}` = {v} is not finite; nothing was set",
                    var.name
                )));
            }
        }
        let mut params_changed = false;
        for (&vr, &v) in vrs.iter().zip(values) {
            let role = self.layout.vars[vr as usize].role;
            params_changed |= matches!(role, Role::Param(_) | Role::Setting(_));
            self.values[vr as usize] = v;
        }
        if params_changed {
            self.built = None;
        }
        Ok(())
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), FmiError> {
        use Phase::*;
        self.require(
            &[
                Initialization,
                Event,
                ContinuousTime,
                StepComplete,
                Terminated,
                Failed,
            ],
            "fmi2GetReal",
        )?;
        let mut eval: Option<Eval<N>> = None;
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            let Some(var) = self.layout.vars.get(vr as usize) else {
                return Err(FmiError::error(format!(
                    "fmi2GetReal: value reference {vr} does not exist (the FMU has {})",
                    self.layout.vars.len()
                )));
            };
            let role = var.role;
            *o = match role {
                Role::Param(_)
                | Role::Setting(_)
                | Role::Input { .. }
                | Role::ModelInput(_)
                | Role::Q(_)
                | Role::Qd(_) => self.values[vr as usize],
                Role::DerQ(k) => self.values[self.qd0 + k],
                Role::Drift => self.drift,
                _ => {
                    if eval.is_none() {
                        eval = Some(self.evaluate()?);
                    }
                    let e = eval
                        .as_ref()
                        .ok_or_else(|| FmiError::error("no evaluation"))?;
                    match role {
                        Role::DerQd(k) => e.accel[k],
                        Role::Residual(k) => e.residuals.get(k).copied().unwrap_or(f64::NAN),
                        Role::Multiplier(k) => e.lambda.get(k).copied().unwrap_or(f64::NAN),
                        Role::Kinetic => e.t,
                        Role::Potential => e.v,
                        Role::Deflection { chain, at_l5 } => self.deflection(chain, at_l5),
                        _ => f64::NAN,
                    }
                }
            };
        }
        Ok(())
    }

    fn deflection(&self, chain: usize, at_l5: bool) -> f64 {
        let Some(b) = &self.built else {
            return f64::NAN;
        };
        let phi = if at_l5 { &b.phi_l5 } else { &b.phi_mid };
        self.layout
            .info
            .coords
            .iter()
            .enumerate()
            .filter_map(|(k, c)| {
                let (i, j) = chain_mode(&c.name)?;
                (i == chain)
                    .then(|| self.values[self.q0 + k] * phi.get(j - 1).copied().unwrap_or(0.0))
            })
            .sum()
    }

    fn state(&self) -> (SVector<f64, N>, SVector<f64, N>) {
        (
            SVector::from_fn(|k, _| self.values[self.q0 + k]),
            SVector::from_fn(|k, _| self.values[self.qd0 + k]),
        )
    }

    /// The prescribed motion at `t`: the drive, the inputs, or nothing.
    fn prescribed(&self, t: f64) -> Result<Prescribed<P>, FmiError> {
        let mut p = Prescribed::<P>::zero();
        match self.layout.drive {
            None => {}
            Some(DriveKind::Inputs) => {
                for (vr, v) in self.layout.vars.iter().enumerate() {
                    if let Role::Input { slot, order } = v.role {
                        let x = self.values[vr];
                        match order {
                            0 => p.value[slot] = x,
                            1 => p.rate[slot] = x,
                            _ => p.accel[slot] = x,
                        }
                    }
                }
            }
            Some(DriveKind::Trajectory) => {
                let drive = self
                    .built
                    .as_ref()
                    .and_then(|b| b.drive.as_ref())
                    .ok_or_else(|| FmiError::error("the drive is not built"))?;
                // The solvers' mapping of names onto the drive's channels.
                p = drive
                    .prescription_named(&M::PRESCRIBED)
                    .and_then(|d| d.try_at(t))
                    .map_err(|e| FmiError::error(format!("at t = {t} s: {e}")))?;
            }
        }
        Ok(p)
    }

    /// Accelerations (and multipliers, residuals) and energies at the current time, state
    /// and inputs.
    fn evaluate(&mut self) -> Result<Eval<N>, FmiError> {
        self.ensure_built()?;
        let (q, qd) = self.state();
        let t = self.t;
        let p = self.prescribed(t)?;
        let b = self.model_with_inputs()?;
        let motion = K::motion(&b.model, t, &q, &qd, &p).map_err(FmiError::error)?;
        let residuals = K::residuals(&b.model, t, &q, &p);
        let (kin, pot) = b.model.energy(t, &q, &qd, &p);
        Ok(Eval {
            accel: motion.qdd,
            lambda: motion.lambda,
            residuals,
            t: kin,
            v: pot,
        })
    }

    // ----- Model Exchange ---------------------------------------------------------------

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> Result<(), FmiError> {
        self.require(&[Phase::Event, Phase::ContinuousTime], "fmi2EnterEventMode")?;
        self.phase = Phase::Event;
        Ok(())
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> Result<(), FmiError> {
        self.require(&[Phase::Event], "fmi2EnterContinuousTimeMode")?;
        self.phase = Phase::ContinuousTime;
        Ok(())
    }

    /// `fmi2NewDiscreteStates`: the model has no events, so nothing changes.
    pub fn new_discrete_states(&mut self) -> Result<(), FmiError> {
        self.require(&[Phase::Event], "fmi2NewDiscreteStates")?;
        // A parameter set in event mode takes effect here.
        self.ensure_built().or_else(|e| self.fail(e))
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, t: f64) -> Result<(), FmiError> {
        self.require(&[Phase::Event, Phase::ContinuousTime], "fmi2SetTime")?;
        if !t.is_finite() {
            return Err(FmiError::error(format!(
                "fmi2SetTime: t = {t} is not finite"
            )));
        }
        self.t = t;
        Ok(())
    }

    fn check_len(&self, call: &str, n: usize) -> Result<(), FmiError> {
        if n == 2 * N {
            Ok(())
        } else {
            Err(FmiError::error(format!(
                "{call}: nx = {n}, but the FMU has {} continuous states",
                2 * N
            )))
        }
    }

    /// `fmi2SetContinuousStates`: `[q, q̇]`.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), FmiError> {
        self.require(
            &[Phase::Event, Phase::ContinuousTime],
            "fmi2SetContinuousStates",
        )?;
        self.check_len("fmi2SetContinuousStates", x.len())?;
        self.values[self.q0..self.q0 + N].copy_from_slice(&x[..N]);
        self.values[self.qd0..self.qd0 + N].copy_from_slice(&x[N..]);
        Ok(())
    }

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&self, x: &mut [f64]) -> Result<(), FmiError> {
        use Phase::*;
        self.require(
            &[Initialization, Event, ContinuousTime, Terminated, Failed],
            "fmi2GetContinuousStates",
        )?;
        self.check_len("fmi2GetContinuousStates", x.len())?;
        x[..N].copy_from_slice(&self.values[self.q0..self.q0 + N]);
        x[N..].copy_from_slice(&self.values[self.qd0..self.qd0 + N]);
        Ok(())
    }

    /// `fmi2GetDerivatives`: `[q̇, q̈]`.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> Result<(), FmiError> {
        self.require(
            &[Phase::Event, Phase::ContinuousTime, Phase::Terminated],
            "fmi2GetDerivatives",
        )?;
        self.check_len("fmi2GetDerivatives", dx.len())?;
        let e = match self.evaluate() {
            Ok(e) => e,
            Err(e) => return self.fail(e),
        };
        dx[..N].copy_from_slice(&self.values[self.qd0..self.qd0 + N]);
        dx[N..].copy_from_slice(e.accel.as_slice());
        Ok(())
    }

    /// `fmi2GetNominalsOfContinuousStates`: `solver.atol / solver.rtol` for every state, so
    /// that an importer that scales its absolute tolerance by the nominal (FMPy's CVode:
    /// `atol = rtol · nominal`) gets the FMU's ratio of absolute to relative tolerance.
    pub fn get_nominals(&self, x: &mut [f64]) -> Result<(), FmiError> {
        self.check_len("fmi2GetNominalsOfContinuousStates", x.len())?;
        let r = self.setting(Setting::Atol) / self.setting(Setting::Rtol);
        let nominal = if r.is_finite() && r > 0.0 { r } else { 1.0 };
        x.fill(nominal);
        Ok(())
    }

    // ----- Co-Simulation ----------------------------------------------------------------

    /// `fmi2DoStep`: integrates `[t, t + h]` with RKF45 to `solver.rtol`, `solver.atol`
    /// (prescribed-motion inputs extended from the start of the step by their rate and
    /// acceleration inputs; the model's own inputs held); a closed chain's state projected
    /// onto the constraints at the end.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), FmiError> {
        self.require(&[Phase::StepComplete], "fmi2DoStep")?;
        if !(h >= 0.0 && h.is_finite()) {
            return Err(FmiError::error(format!(
                "fmi2DoStep: communication step {h} must be finite and non-negative"
            )));
        }
        if (t - self.t).abs() > 1e-9 * (1.0 + t.abs()) {
            return Err(FmiError::error(format!(
                "fmi2DoStep: the step starts at t = {t} but the FMU is at t = {}",
                self.t
            )));
        }
        if h == 0.0 {
            return Ok(());
        }
        if let Err(e) = self.model_with_inputs() {
            return self.fail(e);
        }
        let (q, qd) = self.state();
        let tol = (self.setting(Setting::Rtol), self.setting(Setting::Atol));
        let held = match self.layout.drive {
            Some(DriveKind::Trajectory) => None,
            _ => Some(self.prescribed(t)?),
        };
        let result = {
            let Some(b) = self.built.as_ref() else {
                return self.fail(FmiError::error("the model is not built"));
            };
            let this = &*self;
            // Inputs are extended over the step by their own rate and acceleration (a
            // second-order hold: exact for prescribed motions of degree two or less).
            let prescription = |s: f64| match held {
                Some(p) => {
                    let d = s - t;
                    Prescribed {
                        value: p.value + p.rate * d + p.accel * (0.5 * d * d),
                        rate: p.rate + p.accel * d,
                        accel: p.accel,
                    }
                }
                None => this.prescribed(s).unwrap_or_else(|_| {
                    let nan = SVector::<f64, P>::from_element(f64::NAN);
                    Prescribed {
                        value: nan,
                        rate: nan,
                        accel: nan,
                    }
                }),
            };
            K::step(&b.model, &prescription, (t, h), (&q, &qd), tol)
        };
        match result {
            Ok(s) => {
                self.values[self.q0..self.q0 + N].copy_from_slice(s.q.as_slice());
                self.values[self.qd0..self.qd0 + N].copy_from_slice(s.qd.as_slice());
                self.drift = s.drift;
                self.t = t + h;
                Ok(())
            }
            Err(e) => self.fail(FmiError::error(format!("fmi2DoStep from t = {t} s: {e}"))),
        }
    }
}

struct Eval<const N: usize> {
    accel: SVector<f64, N>,
    lambda: Vec<f64>,
    residuals: Vec<f64>,
    t: f64,
    v: f64,
}
