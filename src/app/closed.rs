//! Closed chains in the application: a configuration of a model with constraints (the
//! 3-RPR stage with its rigid motion free, `compliant_3rpr_free`) becomes a run of the
//! runtime's constrained solver, [`constrained::simulate`] (RKF45 on `[q q̇ w]` with the
//! inputs set by a controller before every evaluation and projection onto the constraints at
//! every output time), with the controller of `[control]`: the runtime's
//! [`PdTracking`] on the inverse kinematics of (5.4), or no inputs at all.
//!
//! The run starts assembled at the trajectory's pose at `t = 0` (the platform pose and the
//! link modes are the free coordinates, `u_i`, `β_i` follow by Newton), and keeps beside
//! the modal coordinates what matters for a closed chain: the multipliers λ by constraint
//! name, the inputs and their work against the change of `T + V` (the energy balance: the
//! models have no damping), the constraint drift one output interval builds up before its
//! projection, and the platform's tracking error along (5.4).
//!
//! [`linearize`] takes the same chain, controller and independent coordinates to the
//! runtime's linearisation on the constraint manifold (`linearize_constrained`), about the
//! state assembled on the trajectory at the requested time.

use std::collections::BTreeMap;
use std::time::Instant;

use flexdyn_runtime::GeneratedModel;
use flexdyn_runtime::constrained::{self, Constraints, Control, InputLaw};
use flexdyn_runtime::control::{PdGains, PdTracking};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::Rkf45Options;
use flexdyn_runtime::trajectory::{Drive, Paper54, Trajectory};

use super::config::{Config, ControlLaw, ModelKind, SolverKind};
use super::sim::{self, Run, Settings};
use super::{AppError, ModelError};

/// Where a closed chain keeps its run-time inputs (the generated `Model::inputs`): the
/// slot the runtime's [`Control`] writes before every evaluation.
pub trait Actuated<const NI: usize> {
    /// The inputs' names (the generated `INPUTS`).
    const INPUTS: [&'static str; NI];
    /// The inputs, in the model's `INPUTS` order.
    fn inputs_mut(&mut self) -> &mut [f64; NI];
}

/// Implements [`Actuated`] for every closed chain of `with_configured_models!`.
macro_rules! actuated {
    ($($m:ident => $toml:literal $(: $kind:ident)?),* $(,)?) => {
        $(actuated!(@ $m $($kind)?);)*
    };
    (@ $m:ident) => {};
    (@ $m:ident closed) => {
        impl Actuated<{ crate::models::$m::NI }> for crate::models::$m::Model {
            const INPUTS: [&'static str; crate::models::$m::NI] = crate::models::$m::INPUTS;
            fn inputs_mut(&mut self) -> &mut [f64; crate::models::$m::NI] {
                &mut self.inputs
            }
        }
    };
}

// An anonymous constant, because the list's macro expands where an expression may stand.
const _: () = {
    flexdyn_models::with_configured_models!(actuated);
};

fn slot<M: Actuated<NI>, const NI: usize>(m: &mut M) -> &mut [f64; NI] {
    m.inputs_mut()
}

/// The projection's tolerance on |φ|, m: the constraints close loops of metres, so this is
/// a few ulps of the coordinates (~0.04 m).
pub const PROJECTION_TOL: f64 = 1e-15;

/// The controller of a run, as the summary reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlSettings {
    /// The law.
    pub law: ControlLaw,
    /// Its gains and feed-forward (for `pd`).
    pub gains: Option<PdGains>,
}

/// What a closed chain's run adds to [`Run`].
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedChain {
    /// The controller.
    pub control: ControlSettings,
    /// Constraint names, in the order of λ.
    pub constraints: Vec<String>,
    /// `lambda[k][c]`: multiplier of constraint `c` at time `k` (N for the loop closures).
    pub lambda: Vec<Vec<f64>>,
    /// Input names (`F_i`).
    pub inputs: Vec<String>,
    /// `input[k][i]`: input `i` at time `k` (N).
    pub input: Vec<Vec<f64>>,
    /// Work of the inputs from the start, J.
    pub work: Vec<f64>,
    /// `T + V` minus its initial value, J.
    pub energy_change: Vec<f64>,
    /// The largest |φ| met before a projection, m (the drift of one output interval).
    pub max_drift: f64,
    /// The largest |φ| after the projections, m.
    pub max_residual: f64,
    /// max_k |ΔE_k − W_k| / max_k (|T_k| + |V_k|): the energy balance's relative error.
    pub energy_balance: f64,
    /// max_k (|T_k| + |V_k|), J: the scale of the balance.
    pub energy_scale: f64,
    /// Platform tracking error along (5.4) at each time: `x_p − x*`, `y_p − y*` (m),
    /// `θ_p − θ*` (rad).
    pub tracking: [Vec<f64>; 3],
}

impl ClosedChain {
    /// The largest platform position error, max_k max(|x_p − x*|, |y_p − y*|), m.
    pub fn max_tracking_error(&self) -> f64 {
        sim::max_abs(&self.tracking[0]).max(sim::max_abs(&self.tracking[1]))
    }

    /// The largest orientation error |θ_p − θ*|, rad.
    pub fn max_rotation_error(&self) -> f64 {
        sim::max_abs(&self.tracking[2])
    }
}

/// The feed-forward of the tracking controller, from the model's own parameters: the first
/// hinge's spring `kx` and the actuated coordinate's mass `m_u = ρ0 Lf + ρ1 L`.
fn gains<const N: usize, const P: usize, M: GeneratedModel<N, P>>(
    cfg: &Config,
    model: &M,
) -> Result<PdGains, AppError> {
    let param = |name: &str| {
        M::param(model.params(), name).ok_or_else(|| AppError::ClosedChain {
            model: cfg.model,
            what: format!(
                "the pd controller's feed-forward reads the parameter `{name}` (k_x u* + (ρ0 Lf + ρ1 L) ü*), which the model does not declare; use control.law = \"none\""
            ),
        })
    };
    let gains = PdGains {
        kp: cfg.get("control.kp"),
        kd: cfg.get("control.kd"),
        k_ff: param("kx")?,
        m_ff: param("rho0")? * param("Lf")? + param("rho1")? * param("L")?,
    };
    gains
        .validate()
        .map_err(|e| AppError::in_model::<ModelError>(cfg.model)(e.into()))?;
    Ok(gains)
}

/// The PD tracking law of the configuration's gains (see [`gains`]) on `drive`, for a model
/// with the three actuator forces it sets; `simulate` and `linearize` share it.
fn pd_law<'d, const N: usize, const P: usize, const NI: usize, M: GeneratedModel<N, P>>(
    cfg: &Config,
    model: &M,
    drive: &'d Drive<Paper54>,
    kind: ModelKind,
) -> Result<(ThreeInputs<PdTracking<'d, Paper54>>, PdGains), AppError> {
    let g = gains::<N, P, M>(cfg, model)?;
    if NI != 3 {
        return Err(AppError::ClosedChain {
            model: kind,
            what: format!(
                "the pd controller sets three actuator forces (on u_1, u_2, u_3), but the model has {NI} inputs; use control.law = \"none\""
            ),
        });
    }
    let law = PdTracking::new(drive, &M::COORDINATES, g)
        .map_err(|e| AppError::in_model::<ModelError>(kind)(ModelError::Control(e)))?;
    Ok((ThreeInputs(law), g))
}

/// The index of coordinate `name` of `M`.
fn index<const N: usize, const P: usize, M: GeneratedModel<N, P>>(
    kind: ModelKind,
    name: &str,
) -> Result<usize, AppError> {
    M::COORDINATES
        .iter()
        .position(|c| *c == name)
        .ok_or_else(|| AppError::Model {
            model: kind,
            error: ModelError::NoCoordinate {
                name: name.to_string(),
            },
        })
}

/// The independent coordinates of the 3-RPR closed chain: the platform pose and the link
/// modes (everything but `u_i`, `β_i`, which the constraints then determine). `simulate`
/// assembles its initial state from them and `linearize` keeps them as its states.
pub fn independent<const N: usize, const P: usize, M: GeneratedModel<N, P>>() -> Vec<usize> {
    (0..N)
        .filter(|&k| {
            let c = M::COORDINATES[k];
            !(c.starts_with("u_") || c.starts_with("beta_"))
        })
        .collect()
}

/// The assembled state on the trajectory at time `t`: the platform pose and rate of (5.4)
/// at `t`, link modes at rest; `u_i`, `β_i` and their rates solved from the constraints
/// (Newton's iteration from the home configuration).
fn assembled_at<const N: usize, const P: usize, const C: usize, M>(
    kind: ModelKind,
    model: &M,
    drive: &Drive<Paper54>,
    t: f64,
) -> Result<(SVector<f64, N>, SVector<f64, N>), AppError>
where
    M: GeneratedModel<N, P> + Constraints<N, P, C>,
{
    let motion = drive.trajectory().motion(t);
    let (mut q, mut qd) = (SVector::<f64, N>::zeros(), SVector::<f64, N>::zeros());
    for (name, x, v) in [
        ("xp", motion.pose.x, motion.rate.x),
        ("yp", motion.pose.y, motion.rate.y),
        ("thp", motion.pose.theta, motion.rate.theta),
    ] {
        let k = index::<N, P, M>(kind, name)?;
        q[k] = x;
        qd[k] = v;
    }
    let free = independent::<N, P, M>();
    let p = flexdyn_runtime::Prescribed::<P>::zero();
    constrained::assemble(model, t, &q, &qd, &p, &free, PROJECTION_TOL).map_err(|e| {
        AppError::Model {
            model: kind,
            error: ModelError::Constrained(e.into()),
        }
    })
}

/// Simulates a closed chain (see the module docs); the dispatch of [`sim::simulate`] calls
/// it for the models marked `: closed`.
pub fn simulate<const N: usize, const P: usize, const C: usize, const NI: usize, M>(
    cfg: &Config,
    settings: &Settings,
    overrides: &BTreeMap<&'static str, f64>,
) -> Result<Run, AppError>
where
    M: GeneratedModel<N, P> + Constraints<N, P, C> + Actuated<NI> + Clone + Sync,
{
    let kind = sim::kind_of::<N, P, M>()?;
    if settings.solver != SolverKind::Rkf45 {
        return Err(AppError::ClosedChain {
            model: kind,
            what: format!(
                "the solver {} is not supported for it; the application solves closed chains by rkf45 only (RKF45 with the constraint forces by a Schur complement and projection onto the constraints at every output time)",
                settings.solver
            ),
        });
    }
    let err = AppError::in_model::<ModelError>(kind);
    let (model, shapes) = sim::build_model::<N, P, M>(cfg, overrides)?;
    let drive = sim::drive(cfg)?;
    let times = settings.times();
    let law_kind = cfg.control.unwrap_or(ControlLaw::Pd);
    let (q0, qd0) = assembled_at::<N, P, C, M>(kind, &model, &drive, 0.0)?;
    let options = Rkf45Options::with_tolerances(settings.rtol, settings.atol);
    let none = |_t: f64, _q: &SVector<f64, N>, _qd: &SVector<f64, N>| [0.0; NI];
    let zero = |_t: f64| flexdyn_runtime::Prescribed::<P>::zero();
    let started = Instant::now();
    let (run, control) = match law_kind {
        ControlLaw::Pd => {
            let (law, g) = pd_law::<N, P, NI, M>(cfg, &model, &drive, kind)?;
            (
                run::<N, P, C, NI, M, _>(&model, &law, (&q0, &qd0), &times, &options, &zero),
                ControlSettings {
                    law: law_kind,
                    gains: Some(g),
                },
            )
        }
        ControlLaw::None => (
            run::<N, P, C, NI, M, _>(&model, &none, (&q0, &qd0), &times, &options, &zero),
            ControlSettings {
                law: law_kind,
                gains: None,
            },
        ),
    };
    let run = run.map_err(|e| err(ModelError::Constrained(e)))?;
    let wall_time = started.elapsed().as_secs_f64();

    let p = flexdyn_runtime::Prescribed::<P>::zero();
    let energies: Vec<(f64, f64)> = (0..times.len())
        .map(|k| model.energy(times[k], &run.q[k], &run.qd[k], &p))
        .collect();
    let e0 = energies.first().map_or(0.0, |(t, v)| t + v);
    let energy_change: Vec<f64> = energies.iter().map(|(t, v)| t + v - e0).collect();
    let energy_scale = energies
        .iter()
        .map(|(t, v)| t.abs() + v.abs())
        .fold(0.0, f64::max);
    let energy_balance = energy_change
        .iter()
        .zip(&run.work)
        .map(|(de, w)| (de - w).abs())
        .fold(0.0, f64::max)
        / energy_scale.max(f64::MIN_POSITIVE);
    let max_residual = (0..times.len())
        .map(|k| model.constraint_residual(times[k], &run.q[k], &p).amax())
        .fold(0.0, f64::max);
    let pose = [
        index::<N, P, M>(kind, "xp")?,
        index::<N, P, M>(kind, "yp")?,
        index::<N, P, M>(kind, "thp")?,
    ];
    let mut tracking: [Vec<f64>; 3] = Default::default();
    for (k, &t) in times.iter().enumerate() {
        let m = drive.trajectory().motion(t).pose;
        for (c, target) in [m.x, m.y, m.theta].into_iter().enumerate() {
            tracking[c].push(run.q[k][pose[c]] - target);
        }
    }
    let closed = ClosedChain {
        control,
        constraints: M::CONSTRAINTS.iter().map(|s| s.to_string()).collect(),
        lambda: run
            .lambda
            .iter()
            .map(|l| l.iter().copied().collect())
            .collect(),
        inputs: M::INPUTS.iter().map(|s| s.to_string()).collect(),
        input: run.inputs.iter().map(|u| u.to_vec()).collect(),
        work: run.work.clone(),
        energy_change,
        max_drift: run.max_drift,
        max_residual,
        energy_balance,
        energy_scale,
        tracking,
    };
    let mut out = sim::run_of(
        kind,
        settings.solver,
        cfg,
        &shapes,
        &M::COORDINATES,
        times,
        &run.q,
        Some(run.stats),
        None,
        wall_time,
    );
    out.closed = Some(closed);
    Ok(out)
}

/// A law of three inputs as a law of `NI` (checked to be 3 before use; any other count
/// gives NaN, which the constrained solver reports as a typed error).
struct ThreeInputs<L>(L);

impl<L: InputLaw<N, 3>, const N: usize, const NI: usize> InputLaw<N, NI> for ThreeInputs<L> {
    fn inputs(&self, t: f64, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> [f64; NI] {
        let u = self.0.inputs(t, q, qd);
        std::array::from_fn(|i| if NI == 3 { u[i] } else { f64::NAN })
    }
}

/// One constrained run with the given law.
fn run<const N: usize, const P: usize, const C: usize, const NI: usize, M, L>(
    model: &M,
    law: &L,
    (q0, qd0): (&SVector<f64, N>, &SVector<f64, N>),
    times: &[f64],
    options: &Rkf45Options,
    prescription: &impl flexdyn_runtime::Prescription<P>,
) -> Result<constrained::Run<N, C, NI>, constrained::RunError>
where
    M: Constraints<N, P, C> + Actuated<NI> + Clone,
    L: InputLaw<N, NI>,
{
    constrained::simulate(
        model,
        prescription,
        Control {
            slot: slot::<M, NI>,
            law,
        },
        (0.0, q0, qd0),
        times,
        options,
        PROJECTION_TOL,
    )
}

/// A closed chain's linearisation, beyond the state-space model: the controller folded into
/// it, the dependent coordinates and the multipliers at the operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLinearization {
    /// The controller: with `pd` its feedback is in `A` (closed loop) and the inputs are
    /// forces added to the controller's; with `none` `A` is open loop and the inputs are the
    /// actuator forces themselves.
    pub control: ControlSettings,
    /// The dependent coordinates (`u_i`, `β_i`), which follow the states through the
    /// constraints.
    pub dependent: Vec<String>,
    /// `(constraint, λ)` at the operating point, N.
    pub lambda: Vec<(String, f64)>,
    /// `(input, value)` at the operating point: what the controller gives, N.
    pub inputs: Vec<(String, f64)>,
    /// The largest relative error Ridders' extrapolation estimated for the constraint
    /// curvature, input and control-law derivatives.
    pub derivative_error: f64,
}

/// The relative constraint violation a closed chain's operating point may have: it is
/// assembled to [`PROJECTION_TOL`].
const CONSISTENCY_TOL: f64 = 1e-10;

/// `flexdyn linearize` of a closed chain (the dispatch of [`super::linearize::linearize`]
/// calls it for the models marked `: closed`): the runtime's
/// [`linearize_on_manifold`](flexdyn_runtime::linearize_constrained::linearize_on_manifold)
/// about the state assembled on (5.4) at `request.t` (the platform's pose and rate there,
/// the links undeformed and at rest), with the independent coordinates of `simulate` as the
/// states and the configuration's controller folded in.
pub fn linearize<const N: usize, const P: usize, const C: usize, const NI: usize, M>(
    cfg: &Config,
    request: &super::linearize::Request,
) -> Result<super::linearize::Linearization, AppError>
where
    M: GeneratedModel<N, P> + Constraints<N, P, C> + Actuated<NI> + Clone + Sync,
{
    use flexdyn_runtime::linearize::modes;
    use flexdyn_runtime::linearize_constrained::{Point, Setup, linearize_on_manifold};

    super::linearize::check_time(request.t)?;
    let kind = sim::kind_of::<N, P, M>()?;
    if let Some(o) = request.overrides.first() {
        return Err(AppError::ClosedChain {
            model: kind,
            what: format!(
                "`{}` is not a prescribed coordinate: its rigid motion is free (linearize takes the operating point from the trajectory at --t)",
                o.coordinate
            ),
        });
    }
    let err = AppError::in_model::<ModelError>(kind);
    let (model, shapes) = sim::build_model::<N, P, M>(cfg, &BTreeMap::new())?;
    let drive = sim::drive(cfg)?;
    let t = request.t;
    let (q, qd) = assembled_at::<N, P, C, M>(kind, &model, &drive, t)?;
    let rows = super::linearize::deflection_rows(&M::COORDINATES, &shapes, cfg.get("link.L"));
    let free = independent::<N, P, M>();
    let setup = Setup {
        independent: &free,
        input_names: &M::INPUTS,
        inputs: request.inputs,
        extra: &rows,
        tolerance: CONSISTENCY_TOL,
    };
    let point = Point {
        t,
        q,
        qd,
        p: flexdyn_runtime::Prescribed::<P>::zero(),
    };
    let law_kind = cfg.control.unwrap_or(ControlLaw::Pd);
    let (lin, control) = match law_kind {
        ControlLaw::Pd => {
            let (law, g) = pd_law::<N, P, NI, M>(cfg, &model, &drive, kind)?;
            let control = Control {
                slot: slot::<M, NI>,
                law: &law,
            };
            (
                linearize_on_manifold(&model, control, &point, &setup),
                ControlSettings {
                    law: law_kind,
                    gains: Some(g),
                },
            )
        }
        ControlLaw::None => {
            let none = |_t: f64, _q: &SVector<f64, N>, _qd: &SVector<f64, N>| [0.0; NI];
            let control = Control {
                slot: slot::<M, NI>,
                law: &none,
            };
            (
                linearize_on_manifold(&model, control, &point, &setup),
                ControlSettings {
                    law: law_kind,
                    gains: None,
                },
            )
        }
    };
    let lin = lin.map_err(|e| err(ModelError::Manifold(e)))?;
    let modes = modes(&lin.ss.a).map_err(|e| err(e.into()))?;
    let closed = ClosedLinearization {
        control,
        dependent: lin
            .dependent
            .iter()
            .map(|&k| M::COORDINATES[k].to_string())
            .collect(),
        lambda: M::CONSTRAINTS
            .iter()
            .zip(&lin.lambda)
            .map(|(c, l)| (c.to_string(), *l))
            .collect(),
        inputs: M::INPUTS
            .iter()
            .zip(&lin.inputs)
            .map(|(c, u)| (c.to_string(), *u))
            .collect(),
        derivative_error: lin.derivative_error,
    };
    Ok(super::linearize::Linearization {
        model: kind,
        ss: lin.ss,
        modes,
        prescribed: Vec::new(),
        closed: Some(closed),
    })
}
