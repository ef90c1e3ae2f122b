//! Simulation glue: a configuration becomes a generated model (parameters, basis, modal
//! integrals), a prescribed motion (inverse kinematics of the trajectory) and a solved time
//! series of the modal coordinates and of the deflections `W_i(L/2, t)`, `W_i(L/5, t)`.
//!
//! The prescribed coordinates are mapped *by name* from the model's `PRESCRIBED` list
//! (`u_i`, `beta_i`, `xp`, `yp`, `thp`) by the runtime's
//! [`Drive::prescription_named`], and the modal coordinates are read by name from
//! `COORDINATES` (`delta_i_j`), so a model may declare them in any order.
//!
//! The solvers are the runtime's: RKF45, Dopri5 and Dop853 through
//! [`flexdyn_runtime::ode::simulate`], and the perturbation series of section 4 through
//! [`flexdyn_runtime::perturbation::solve_dynamics`], whose tolerance follows the
//! configuration's `rtol`. Every failure is the runtime's typed error inside a [`ModelError`].

use std::collections::BTreeMap;
use std::time::Instant;

use flexdyn_runtime::basis::recipe::{chain_mode, deflection_shapes};
use flexdyn_runtime::basis::{Basis, LinkProperties, Normalisation};
use flexdyn_runtime::kinematics::StageGeometry;
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{GeneralizedAlphaOptions, Method, Stats, Tolerances, generalized_alpha};
use flexdyn_runtime::perturbation::{PerturbationOptions, solve_dynamics};
use flexdyn_runtime::trajectory::{Drive, Paper54};
use flexdyn_runtime::{Dynamics, GeneratedModel, ModeShapes, Prescribed, Prescription};

use super::closed::ClosedChain;
use super::config::{Config, ModelKind, SolverKind};
use super::table::Table;
use super::{AppError, ModelError};

/// `simulate_model` of one model type, as a function pointer (see [`SIMULATE`]).
type SimulateFn = fn(&Config, &Settings, &BTreeMap<&'static str, f64>) -> Result<Run, AppError>;

macro_rules! simulate_table {
    ($($m:ident => $toml:literal $(: $kind:ident)?),* $(,)?) => {
        &[$(simulate_table!(@ $m $($kind)?)),*]
    };
    (@ $m:ident) => {
        simulate_model::<{ crate::models::$m::N }, { crate::models::$m::P }, crate::models::$m::Model> as SimulateFn
    };
    // a closed chain: the constrained solver with a controller (`app::closed`)
    (@ $m:ident closed) => {
        super::closed::simulate::<
            { crate::models::$m::N },
            { crate::models::$m::P },
            { crate::models::$m::C },
            { crate::models::$m::NI },
            crate::models::$m::Model,
        > as SimulateFn
    };
}

/// [`simulate_model`] of every model the application runs, in the order of
/// [`ModelKind::all`] (both tables come from the build script's one list, so adding a model
/// with a default configuration needs no edit here).
const SIMULATE: &[SimulateFn] = flexdyn_models::with_configured_models!(simulate_table);

/// The link's properties for the runtime's basis, from a configuration.
pub fn link_properties(cfg: &Config) -> LinkProperties {
    LinkProperties {
        length: cfg.get("link.L"),
        youngs_modulus: cfg.get("link.E"),
        shear_modulus: cfg.get("link.G"),
        shear_coefficient: cfg.get("link.K"),
        area: cfg.area(),
        second_moment: cfg.second_moment(),
        density: cfg.get("link.rho"),
    }
}

/// The basis of a model kind: link modes of the theory its basis families name.
pub fn basis(cfg: &Config, kind: ModelKind, modes: usize) -> Result<Basis, AppError> {
    Basis::new(
        &link_properties(cfg),
        kind.theory(),
        modes,
        Normalisation::MaxPhi,
    )
    .map_err(AppError::in_model(kind))
}

/// The stage geometry and trajectory of a configuration, joined as a drive.
pub fn drive(cfg: &Config) -> Result<Drive<Paper54>, AppError> {
    let lf = cfg.get("hinge.Lf");
    let geometry = StageGeometry {
        base_center: [cfg.get("trajectory.C1"), cfg.get("trajectory.C2")],
        base_radius: cfg.get("geometry.Rb"),
        l1: lf,
        l2: lf,
        link_length: cfg.get("link.L"),
        ..StageGeometry::default()
    };
    let xf = cfg.get("trajectory.xf");
    let traj = Paper54 {
        c1: cfg.get("trajectory.C1"),
        c2: cfg.get("trajectory.C2"),
        x_f: xf,
        y_f: xf,
        t_f: cfg.get("trajectory.tf"),
        theta_p: cfg.get("trajectory.thp"),
    };
    Drive::new(traj, geometry).map_err(AppError::in_model(cfg.model))
}

/// The prescribed motion of a model at time `t`, mapped by name (the solvers' mapping,
/// checked: a failure says why instead of giving NaN).
pub fn prescribed_at<const N: usize, const P: usize, M: Dynamics<N, P>>(
    drive: &Drive<Paper54>,
    model: ModelKind,
    t: f64,
) -> Result<Prescribed<P>, AppError> {
    drive
        .prescription_named(&M::PRESCRIBED)
        .and_then(|p| p.try_at(t))
        .map_err(AppError::in_model(model))
}

/// Solver settings of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// The solver.
    pub solver: SolverKind,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance, m (and m/s for the rates).
    pub atol: f64,
    /// End time, s.
    pub t_end: f64,
    /// Number of output samples over `[0, t_end]`.
    pub samples: usize,
    /// Spectral radius at infinity of generalized-α, in [0, 1].
    pub rho_inf: f64,
}

impl Settings {
    /// The settings a configuration names.
    pub fn from_config(cfg: &Config) -> Self {
        Self {
            solver: cfg.method,
            rtol: cfg.get("solver.rtol"),
            atol: cfg.get("solver.atol"),
            t_end: cfg.t_end(),
            samples: cfg.samples(),
            rho_inf: cfg.rho_inf(),
        }
    }

    /// The uniformly spaced output times.
    pub fn times(&self) -> Vec<f64> {
        let n = self.samples.max(2);
        (0..n)
            .map(|k| self.t_end * k as f64 / (n - 1) as f64)
            .collect()
    }
}

/// What the perturbation solver reports about its series.
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesInfo {
    /// The perturbation parameter ε.
    pub epsilon: f64,
    /// Orders summed.
    pub orders: usize,
    /// The truncation estimate, m: the bound on the first order left out when that bound
    /// stopped the series, else the size of the last correction.
    pub truncation: f64,
    /// The bound on the first order left out (Duhamel's integral), m.
    pub next_order_bound: Option<f64>,
    /// Size of every order's term, the estimate per order, m.
    pub terms: Vec<f64>,
    /// Bound on the error from interpolating the forcing and K(t), summed over the orders, m.
    pub interpolation: f64,
}

/// A solved simulation.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The model.
    pub model: ModelKind,
    /// The solver.
    pub solver: SolverKind,
    /// Output times, s.
    pub times: Vec<f64>,
    /// Coordinate names, in the model's order.
    pub coordinates: Vec<String>,
    /// `q[k][c]`: coordinate `c` at time `k`, m.
    pub q: Vec<Vec<f64>>,
    /// `w_mid[i][k]` = W_{i+1}(L/2, t_k), m.
    pub w_mid: [Vec<f64>; 3],
    /// `w_l5[i][k]` = W_{i+1}(L/5, t_k), m.
    pub w_l5: [Vec<f64>; 3],
    /// φ_j(L/2) and φ_j(L/5) for modes j = 1.. (index j − 1).
    pub phi_mid: Vec<f64>,
    /// φ_j(L/5).
    pub phi_l5: Vec<f64>,
    /// Natural frequencies ω_j of the basis, rad/s.
    pub omega: Vec<f64>,
    /// Integrator statistics (time-stepping solvers).
    pub stats: Option<Stats>,
    /// Series information (perturbation solver).
    pub series: Option<SeriesInfo>,
    /// Wall time of the solve, s.
    pub wall_time: f64,
    /// A closed chain's multipliers, inputs, energy balance, drift and tracking error.
    pub closed: Option<ClosedChain>,
}

impl Run {
    /// The column of coordinate `name` over time.
    pub fn coordinate(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.coordinates.iter().position(|n| n == name)?;
        Some(self.q.iter().map(|row| row[c]).collect())
    }

    /// Mode `j`'s contribution δ_ij(t)·φ_j(x) to W_i at x = L/2 (`at_l5 = false`) or L/5.
    pub fn contribution(&self, chain: usize, mode: usize, at_l5: bool) -> Option<Vec<f64>> {
        let phi = if at_l5 { &self.phi_l5 } else { &self.phi_mid };
        let f = *phi.get(mode.checked_sub(1)?)?;
        let d = self.coordinate(&format!("delta_{chain}_{mode}"))?;
        Some(d.into_iter().map(|v| v * f).collect())
    }

    /// max over time of |W_i(L/2, t)| for each link, m.
    pub fn max_w_mid(&self) -> [f64; 3] {
        self.w_mid.each_ref().map(|w| max_abs(w))
    }

    /// max over time of |W_i(L/5, t)| for each link, m.
    pub fn max_w_l5(&self) -> [f64; 3] {
        self.w_l5.each_ref().map(|w| max_abs(w))
    }

    /// The CSV table: `t`, every `delta_i_j`, `w{i}_mid`, `w{i}_l5`.
    pub fn table(&self) -> Result<Table, AppError> {
        let mut t = Table::new().with("t", self.times.clone())?;
        for (c, name) in self.coordinates.iter().enumerate() {
            t.push(name.clone(), self.q.iter().map(|row| row[c]).collect())?;
        }
        for i in 0..3 {
            t.push(format!("w{}_mid", i + 1), self.w_mid[i].clone())?;
        }
        for i in 0..3 {
            t.push(format!("w{}_l5", i + 1), self.w_l5[i].clone())?;
        }
        if let Some(c) = &self.closed {
            for (j, name) in c.constraints.iter().enumerate() {
                t.push(
                    format!("lambda_{name}"),
                    c.lambda.iter().map(|l| l[j]).collect(),
                )?;
            }
            for (j, name) in c.inputs.iter().enumerate() {
                t.push(name.clone(), c.input.iter().map(|u| u[j]).collect())?;
            }
            t.push("work_inputs_j", c.work.clone())?;
            t.push("energy_change_j", c.energy_change.clone())?;
            for (j, name) in ["xp", "yp", "thp"].iter().enumerate() {
                t.push(format!("{name}_error"), c.tracking[j].clone())?;
            }
        }
        Ok(t)
    }

    /// The `--json` summary.
    pub fn summary(&self) -> serde_json::Value {
        let stats = self.stats.map(|s| {
            serde_json::json!({
                "accepted_steps": s.accepted,
                "rejected_steps": s.rejected,
                "evaluations": s.evaluations,
                "jacobian_evaluations": s.jacobian_evaluations,
                "newton_iterations": s.newton_iterations,
                "factorizations": s.factorizations,
            })
        });
        let series = self.series.as_ref().map(|s| {
            serde_json::json!({
                "epsilon": s.epsilon,
                "orders": s.orders,
                "truncation_estimate_m": s.truncation,
                "next_order_bound_m": s.next_order_bound,
                "order_terms_m": s.terms,
                "interpolation_estimate_m": s.interpolation,
            })
        });
        let closed = self.closed.as_ref().map(|c| {
            let lambda: serde_json::Map<String, serde_json::Value> = c
                .constraints
                .iter()
                .enumerate()
                .map(|(j, name)| {
                    let col: Vec<f64> = c.lambda.iter().map(|l| l[j]).collect();
                    (name.clone(), max_abs(&col).into())
                })
                .collect();
            serde_json::json!({
                "control_law": c.control.law.name(),
                "gains": c.control.gains.map(|g| serde_json::json!({
                    "kp_n_per_m": g.kp,
                    "kd_n_s_per_m": g.kd,
                    "feed_forward_stiffness_n_per_m": g.k_ff,
                    "feed_forward_mass_kg": g.m_ff,
                })),
                "max_abs_lambda": lambda,
                "max_drift_before_projection_m": c.max_drift,
                "max_constraint_residual_m": c.max_residual,
                "work_of_inputs_j": c.work.last().copied().unwrap_or(0.0),
                "energy_change_j": c.energy_change.last().copied().unwrap_or(0.0),
                "energy_balance_relative": c.energy_balance,
                "energy_scale_j": c.energy_scale,
                "max_tracking_error_m": c.max_tracking_error(),
                "max_rotation_error_rad": c.max_rotation_error(),
            })
        });
        serde_json::json!({
            "model": self.model.name(),
            "solver": self.solver.name(),
            "samples": self.times.len(),
            "t_end_s": self.times.last().copied().unwrap_or(0.0),
            "max_abs_w_mid_m": self.max_w_mid(),
            "max_abs_w_l5_m": self.max_w_l5(),
            "natural_frequencies_hz": self.omega.iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect::<Vec<_>>(),
            "solver_statistics": stats,
            "perturbation": series,
            "closed_chain": closed,
            "wall_time_s": self.wall_time,
        })
    }
}

/// The largest absolute value of a series (0 for an empty one).
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// The application's name of a generated model type (an error for a model without a
/// default configuration, which the application does not run).
pub fn kind_of<const N: usize, const P: usize, M: GeneratedModel<N, P>>()
-> Result<ModelKind, AppError> {
    ModelKind::parse(M::NAME)
}

/// Builds a model of type `M` from a configuration, with `overrides` replacing model
/// parameters by name (used to separate the effects of one parameter from the geometry),
/// through the runtime's [`GeneratedModel`] contract.
pub fn build_model<const N: usize, const P: usize, M: GeneratedModel<N, P>>(
    cfg: &Config,
    overrides: &BTreeMap<&'static str, f64>,
) -> Result<(M, Basis), AppError> {
    let kind = kind_of::<N, P, M>()?;
    let shapes = basis(cfg, kind, M::MODES.max(1))?;
    let mut params = cfg.model_params()?;
    for (k, v) in overrides {
        params.insert(k, *v);
    }
    let p = M::params_from_lookup(|n| params.get(n).copied()).map_err(AppError::in_model(kind))?;
    let i = M::integrals_compute(&p, &shapes).map_err(AppError::in_model(kind))?;
    let model = M::build(p, i).map_err(AppError::in_model(kind))?;
    Ok((model, shapes))
}

/// Simulates a configuration with one model type (see [`simulate`] for the dispatch).
pub fn simulate_model<const N: usize, const P: usize, M: GeneratedModel<N, P> + Sync>(
    cfg: &Config,
    settings: &Settings,
    overrides: &BTreeMap<&'static str, f64>,
) -> Result<Run, AppError> {
    let kind = kind_of::<N, P, M>()?;
    let drive_err = AppError::in_model::<flexdyn_runtime::trajectory::DriveError>(kind);
    let err = AppError::in_model::<ModelError>(kind);
    let (model, shapes) = build_model::<N, P, M>(cfg, overrides)?;
    let drive = drive(cfg)?;
    let prescription = drive
        .prescription_named(&M::PRESCRIBED)
        .map_err(drive_err)?;
    let times = settings.times();
    // Check the drive at both ends before solving, so that a kinematic failure is reported
    // with its time rather than as a non-finite value inside the solver.
    for t in [0.0, settings.t_end] {
        prescription.try_at(t).map_err(drive_err)?;
    }
    let q0 = SVector::<f64, N>::zeros();
    let started = Instant::now();
    let (qs, stats, series) = match settings.solver {
        SolverKind::GeneralizedAlpha => {
            let options = GeneralizedAlphaOptions {
                tolerances: Tolerances::new(settings.rtol, settings.atol),
                rho_inf: settings.rho_inf,
                ..GeneralizedAlphaOptions::default()
            };
            let method = Method::GeneralizedAlpha;
            let sol = generalized_alpha(&model, &prescription, &q0, &q0, &times, &options)
                .map_err(|error| err(ModelError::Ode { method, error }))?;
            (sol.q, Some(sol.stats), None)
        }
        SolverKind::Rkf45
        | SolverKind::Dopri5
        | SolverKind::Dop853
        | SolverKind::Bdf
        | SolverKind::Esdirk34 => {
            let method = match settings.solver {
                SolverKind::Dopri5 => Method::Dopri5,
                SolverKind::Dop853 => Method::Dop853,
                SolverKind::Bdf => Method::Bdf,
                SolverKind::Esdirk34 => Method::Esdirk34,
                _ => Method::Rkf45,
            };
            let sol = flexdyn_runtime::ode::simulate(
                &model,
                &prescription,
                &q0,
                &q0,
                &times,
                method,
                Tolerances::new(settings.rtol, settings.atol),
            )
            .map_err(|error| err(ModelError::Ode { method, error }))?;
            (sol.q, Some(sol.stats), None)
        }
        SolverKind::Perturbation => {
            let (qs, info) = perturbation(&model, &prescription, &times, settings).map_err(err)?;
            (qs, None, Some(info))
        }
    };
    let wall_time = started.elapsed().as_secs_f64();
    Ok(run_of(
        kind,
        settings.solver,
        cfg,
        &shapes,
        &M::COORDINATES,
        times,
        &qs,
        stats,
        series,
        wall_time,
    ))
}

/// A [`Run`] from solved coordinates: the deflections `W_i(L/2)`, `W_i(L/5)` from the
/// `delta_i_j` (read by name) and the basis.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_of<const N: usize>(
    kind: ModelKind,
    solver: SolverKind,
    cfg: &Config,
    shapes: &Basis,
    coordinates: &[&str; N],
    times: Vec<f64>,
    qs: &[SVector<f64, N>],
    stats: Option<Stats>,
    series: Option<SeriesInfo>,
    wall_time: f64,
) -> Run {
    let modes = shapes.modes();
    let (phi_mid, phi_l5) = deflection_shapes(shapes, cfg.get("link.L"));
    let cm: Vec<Option<(usize, usize)>> = coordinates.iter().map(|n| chain_mode(n)).collect();
    let mut w_mid: [Vec<f64>; 3] = Default::default();
    let mut w_l5: [Vec<f64>; 3] = Default::default();
    for q in qs {
        let (mut m, mut f) = ([0.0; 3], [0.0; 3]);
        for (c, slot) in cm.iter().enumerate() {
            if let Some((i, j)) = *slot
                && (1..=3).contains(&i)
                && j >= 1
                && j <= modes
            {
                m[i - 1] += q[c] * phi_mid[j - 1];
                f[i - 1] += q[c] * phi_l5[j - 1];
            }
        }
        for i in 0..3 {
            w_mid[i].push(m[i]);
            w_l5[i].push(f[i]);
        }
    }
    Run {
        model: kind,
        solver,
        times,
        coordinates: coordinates.iter().map(|s| s.to_string()).collect(),
        q: qs.iter().map(|q| q.iter().copied().collect()).collect(),
        w_mid,
        w_l5,
        phi_mid,
        phi_l5,
        omega: (1..=modes).map(|j| shapes.omega(j)).collect(),
        stats,
        series,
        wall_time,
        closed: None,
    }
}

/// Solves `model` by the perturbation series of section 4 at `times`, from rest: the series
/// tolerance follows `rtol`, and ε, the orders summed, the truncation estimate, the size of
/// every order and the interpolation bound are kept for the `--json` summary and the report.
fn perturbation<const N: usize, const P: usize, M: Dynamics<N, P>>(
    model: &M,
    prescription: &impl Prescription<P>,
    times: &[f64],
    settings: &Settings,
) -> Result<(Vec<SVector<f64, N>>, SeriesInfo), ModelError> {
    let options = PerturbationOptions {
        tol: settings.rtol.max(1e-14),
        ..PerturbationOptions::default()
    };
    let zero = SVector::<f64, N>::zeros();
    let sol = solve_dynamics(model, prescription, &zero, &zero, times, &options)?;
    let info = SeriesInfo {
        epsilon: sol.epsilon,
        orders: sol.order,
        truncation: sol.truncation,
        next_order_bound: sol.next_order_bound,
        terms: sol.terms,
        interpolation: sol.interpolation,
    };
    Ok((sol.q, info))
}

/// Simulates a configuration with its model and the given settings.
pub fn simulate(cfg: &Config, settings: &Settings) -> Result<Run, AppError> {
    simulate_with_overrides(cfg, settings, &BTreeMap::new())
}

/// [`simulate`] with model parameters replaced by name.
pub fn simulate_with_overrides(
    cfg: &Config,
    settings: &Settings,
    overrides: &BTreeMap<&'static str, f64>,
) -> Result<Run, AppError> {
    // Both tables are expanded from the same list (tested below), so the index is in range.
    SIMULATE[cfg.model.index()](cfg, settings, overrides)
}

/// The natural frequencies ω_j (rad/s) of a configuration's link, for `modes` modes.
pub fn frequencies(cfg: &Config, kind: ModelKind, modes: usize) -> Result<Vec<f64>, AppError> {
    let b = basis(cfg, kind, modes)?;
    Ok((1..=modes).map(|j| b.omega(j)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_the_application_runs_is_simulated_by_its_own_entry() {
        assert_eq!(SIMULATE.len(), ModelKind::all().count());
        for kind in ModelKind::all() {
            let cfg = Config::defaults(kind).unwrap();
            let settings = Settings {
                t_end: 1e-4,
                samples: 2,
                ..Settings::from_config(&cfg)
            };
            let run = simulate(&cfg, &settings).unwrap();
            assert_eq!(run.model, kind);
        }
    }

    #[test]
    fn output_times_are_uniform_and_end_at_t_end() {
        let s = Settings {
            solver: SolverKind::Rkf45,
            rtol: 1e-6,
            atol: 1e-12,
            t_end: 1e-3,
            samples: 11,
            rho_inf: 0.8,
        };
        let t = s.times();
        assert_eq!(t.len(), 11);
        assert_eq!(t[0], 0.0);
        assert_eq!(t[10], 1e-3);
        assert!((t[5] - 5e-4).abs() < 1e-18);
    }
}
