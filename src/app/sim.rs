//! Simulation glue: a configuration becomes a generated model (parameters, basis, modal
//! integrals), a prescribed motion (inverse kinematics of the trajectory) and a solved time
//! series of the modal coordinates and of the deflections `W_i(L/2, t)`, `W_i(L/5, t)`.
//!
//! The prescribed coordinates are mapped *by name* from the model's `PRESCRIBED` list
//! (`u_i`, `beta_i`, `xp`, `yp`, `thp`), and the modal coordinates are read by name from
//! `COORDINATES` (`delta_i_j`), so a model may declare them in any order.

use std::collections::BTreeMap;
use std::time::Instant;

use flexdyn_runtime::basis::{Basis, LinkProperties, Normalisation, Theory};
use flexdyn_runtime::kinematics::StageGeometry;
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::ode::{Method, Stats, Tolerances};
use flexdyn_runtime::trajectory::{Drive, DriveState, Paper54, Trajectory};
use flexdyn_runtime::{Dynamics, ModeShapes, Prescribed, PrescribedUse, Prescription};

use super::AppError;
use super::config::{Config, ModelKind, SolverKind};
use super::table::Table;

/// A generated model that the application can build from a configuration.
pub trait Generated<const N: usize, const P: usize>: Dynamics<N, P> + Sync + Sized {
    /// Which model this is.
    const KIND: ModelKind;
    /// Builds the model from parameter values by name and a basis.
    fn build(params: &BTreeMap<&'static str, f64>, shapes: &Basis) -> Result<Self, AppError>;
}

macro_rules! generated {
    ($kind:expr, $m:ident) => {
        impl Generated<{ crate::models::$m::N }, { crate::models::$m::P }>
            for crate::models::$m::Model
        {
            const KIND: ModelKind = $kind;
            fn build(
                params: &BTreeMap<&'static str, f64>,
                shapes: &Basis,
            ) -> Result<Self, AppError> {
                use crate::models::$m as m;
                let err = |e: String| AppError::Model {
                    model: stringify!($m).into(),
                    message: e,
                };
                let p = m::Params::from_lookup(|n| params.get(n).copied())
                    .map_err(|e| err(e.to_string()))?;
                let i = m::Integrals::compute(&p, shapes)
                    .map_err(|e| err(format!("modal integrals: {e}")))?;
                m::Model::new(p, i).map_err(|e| err(e.to_string()))
            }
        }
    };
}

generated!(ModelKind::Timoshenko, compliant_3rpr);
generated!(ModelKind::EulerBernoulli, compliant_3rpr_eb);
generated!(ModelKind::Full, compliant_3rpr_full);

/// Runs `$body` with `$m` naming the generated module of `$kind`.
#[macro_export]
#[doc(hidden)]
macro_rules! with_model {
    ($kind:expr, $m:ident => $body:expr) => {
        match $kind {
            $crate::app::ModelKind::Timoshenko => {
                use $crate::models::compliant_3rpr as $m;
                $body
            }
            $crate::app::ModelKind::EulerBernoulli => {
                use $crate::models::compliant_3rpr_eb as $m;
                $body
            }
            $crate::app::ModelKind::Full => {
                use $crate::models::compliant_3rpr_full as $m;
                $body
            }
        }
    };
}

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

/// The basis of a model kind: Timoshenko modes, or Euler–Bernoulli modes for `_eb`.
pub fn basis(cfg: &Config, kind: ModelKind, modes: usize) -> Result<Basis, AppError> {
    let theory = if kind.euler_bernoulli_modes() {
        Theory::EulerBernoulli
    } else {
        Theory::Timoshenko
    };
    Basis::new(&link_properties(cfg), theory, modes, Normalisation::MaxPhi).map_err(|e| {
        AppError::Model {
            model: kind.name().into(),
            message: format!("mode shapes: {e}"),
        }
    })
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
    Drive::new(traj, geometry).map_err(|e| AppError::Model {
        model: cfg.model.name().into(),
        message: format!("prescribed motion: {e}"),
    })
}

/// Which slot of the drive a prescribed name reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    U(usize),
    Beta(usize),
    X,
    Y,
    Theta,
}

fn source_of(name: &str) -> Option<Source> {
    let chain = |rest: &str| rest.parse::<usize>().ok().filter(|c| (1..=3).contains(c));
    if let Some(r) = name.strip_prefix("u_") {
        return chain(r).map(Source::U);
    }
    if let Some(r) = name.strip_prefix("beta_") {
        return chain(r).map(Source::Beta);
    }
    match name {
        "xp" => Some(Source::X),
        "yp" => Some(Source::Y),
        "thp" => Some(Source::Theta),
        _ => None,
    }
}

/// Maps the model's prescribed names to drive slots, or says which name is not known.
fn sources<const P: usize>(names: &[&str; P], model: ModelKind) -> Result<[Source; P], AppError> {
    let mut out = [Source::X; P];
    for (slot, name) in names.iter().enumerate() {
        out[slot] = source_of(name).ok_or_else(|| AppError::Model {
            model: model.name().into(),
            message: format!(
                "prescribed coordinate `{name}` has no source in the drive; known: u_1..u_3, \
                 beta_1..beta_3, xp, yp, thp"
            ),
        })?;
    }
    Ok(out)
}

fn fill<const P: usize>(s: &DriveState, src: &[Source; P]) -> Prescribed<P> {
    let (m, chains) = (&s.platform, &s.chains);
    let mut p = Prescribed::<P>::zero();
    for (k, source) in src.iter().enumerate() {
        let (v, r, a) = match *source {
            Source::U(i) => {
                let c = &chains[i - 1];
                (c.u, c.u_dot, c.u_ddot)
            }
            Source::Beta(i) => {
                let c = &chains[i - 1];
                (c.beta, c.beta_dot, c.beta_ddot)
            }
            Source::X => (m.pose.x, m.rate.x, m.accel.x),
            Source::Y => (m.pose.y, m.rate.y, m.accel.y),
            Source::Theta => (m.pose.theta, m.rate.theta, m.accel.theta),
        };
        p.value[k] = v;
        p.rate[k] = r;
        p.accel[k] = a;
    }
    p
}

/// The prescribed motion of a model at time `t`, mapped by name.
pub fn prescribed_at<const N: usize, const P: usize, M: Dynamics<N, P>>(
    drive: &Drive<Paper54>,
    model: ModelKind,
    t: f64,
) -> Result<Prescribed<P>, AppError> {
    let src = sources(&M::PRESCRIBED, model)?;
    let s = drive.at(t).map_err(|e| AppError::Model {
        model: model.name().into(),
        message: format!("prescribed motion: {e}"),
    })?;
    Ok(fill(&s, &src))
}

/// A drive seen through a model's prescribed names: the [`Prescription`] the solvers read.
///
/// [`Prescription::at`] gives every slot; [`Prescription::at_used`] (what the solvers call
/// during a solve) skips the β_i angles (one `atan` each) when no slot the model reads needs
/// them. A time where the drive fails gives NaN in every slot, which the solvers report as a
/// typed error at that time.
#[derive(Clone, Copy, Debug)]
pub struct DrivePrescription<'a, const P: usize> {
    drive: &'a Drive<Paper54>,
    /// Where each slot reads in the drive's channels `u_1..u_3, β_1..β_3, x, y, θ`.
    flat: [usize; P],
    /// Which slots are a β_i.
    beta: [bool; P],
}

impl<'a, const P: usize> DrivePrescription<'a, P> {
    /// Maps the model `M`'s prescribed names onto `drive`.
    ///
    /// # Errors
    /// A prescribed name with no source in the drive.
    pub fn new<const N: usize, M: Dynamics<N, P>>(
        drive: &'a Drive<Paper54>,
        model: ModelKind,
    ) -> Result<Self, AppError> {
        let src = sources(&M::PRESCRIBED, model)?;
        let flat = src.map(|s| match s {
            Source::U(i) => i - 1,
            Source::Beta(i) => 2 + i,
            Source::X => 6,
            Source::Y => 7,
            Source::Theta => 8,
        });
        let beta = src.map(|s| matches!(s, Source::Beta(_)));
        Ok(Self { drive, flat, beta })
    }

    /// [`Drive::at_used`] without building the `DriveState` (what the solve reads is copied
    /// straight from the chains).
    #[inline(always)]
    fn eval(&self, t: f64, beta: bool) -> Prescribed<P> {
        let platform = self.drive.trajectory().motion(t);
        let chains = t
            .is_finite()
            .then(|| self.drive.kinematics().solve_used(&platform, beta).ok())
            .flatten();
        match chains {
            Some([c1, c2, c3]) => {
                let (m, flat) = (&platform, &self.flat);
                let value = [
                    c1.u,
                    c2.u,
                    c3.u,
                    c1.beta,
                    c2.beta,
                    c3.beta,
                    m.pose.x,
                    m.pose.y,
                    m.pose.theta,
                ];
                let rate = [
                    c1.u_dot,
                    c2.u_dot,
                    c3.u_dot,
                    c1.beta_dot,
                    c2.beta_dot,
                    c3.beta_dot,
                    m.rate.x,
                    m.rate.y,
                    m.rate.theta,
                ];
                let accel = [
                    c1.u_ddot,
                    c2.u_ddot,
                    c3.u_ddot,
                    c1.beta_ddot,
                    c2.beta_ddot,
                    c3.beta_ddot,
                    m.accel.x,
                    m.accel.y,
                    m.accel.theta,
                ];
                Prescribed {
                    value: SVector::from_fn(|k, _| value[flat[k]]),
                    rate: SVector::from_fn(|k, _| rate[flat[k]]),
                    accel: SVector::from_fn(|k, _| accel[flat[k]]),
                }
            }
            None => {
                let nan = SVector::<f64, P>::from_element(f64::NAN);
                Prescribed {
                    value: nan,
                    rate: nan,
                    accel: nan,
                }
            }
        }
    }
}

impl<const P: usize> Prescription<P> for DrivePrescription<'_, P> {
    fn at(&self, t: f64) -> Prescribed<P> {
        self.eval(t, true)
    }

    #[inline]
    fn at_used(&self, t: f64, used: &PrescribedUse<P>) -> Prescribed<P> {
        let beta = used.value.iter().zip(&self.beta).any(|(&u, &b)| u & b);
        self.eval(t, beta)
    }
}

/// `(chain, mode)` of a coordinate name `delta_i_j`, both from 1.
pub fn chain_mode(name: &str) -> Option<(usize, usize)> {
    let rest = name.strip_prefix("delta_")?;
    let (i, j) = rest.split_once('_')?;
    Some((i.parse().ok()?, j.parse().ok()?))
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
    /// Size of the last correction (the truncation estimate), m.
    pub truncation: f64,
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
        Ok(t)
    }

    /// The `--json` summary.
    pub fn summary(&self) -> serde_json::Value {
        let stats = self.stats.map(|s| {
            serde_json::json!({
                "accepted_steps": s.accepted,
                "rejected_steps": s.rejected,
                "evaluations": s.evaluations,
            })
        });
        let series = self.series.as_ref().map(|s| {
            serde_json::json!({
                "epsilon": s.epsilon,
                "orders": s.orders,
                "truncation_estimate_m": s.truncation,
                "order_terms_m": s.terms,
                "interpolation_estimate_m": s.interpolation,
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
            "wall_time_s": self.wall_time,
        })
    }
}

/// The largest absolute value of a series (0 for an empty one).
pub fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// Builds a model of kind `M::KIND` from a configuration, with `overrides` replacing model
/// parameters by name (used to separate the effects of one parameter from the geometry).
pub fn build_model<const N: usize, const P: usize, M: Generated<N, P>>(
    cfg: &Config,
    overrides: &BTreeMap<&'static str, f64>,
) -> Result<(M, Basis), AppError> {
    let modes = M::COORDINATES
        .iter()
        .filter_map(|n| chain_mode(n))
        .map(|(_, j)| j)
        .max()
        .unwrap_or(1);
    let shapes = basis(cfg, M::KIND, modes)?;
    let mut params = cfg.model_params();
    for (k, v) in overrides {
        params.insert(k, *v);
    }
    let model = M::build(&params, &shapes)?;
    Ok((model, shapes))
}

/// Simulates a configuration with one model type (see [`simulate`] for the dispatch).
pub fn simulate_model<const N: usize, const P: usize, M: Generated<N, P>>(
    cfg: &Config,
    settings: &Settings,
    overrides: &BTreeMap<&'static str, f64>,
) -> Result<Run, AppError> {
    let kind = M::KIND;
    let merr = |message: String| AppError::Model {
        model: kind.name().into(),
        message,
    };
    let (model, shapes) = build_model::<N, P, M>(cfg, overrides)?;
    let drive = drive(cfg)?;
    let prescription = DrivePrescription::new::<N, M>(&drive, kind)?;
    let times = settings.times();
    // Check the drive over the whole interval before solving, so that a kinematic failure is
    // reported with its time rather than as a non-finite value inside the solver.
    for &t in [0.0, settings.t_end].iter() {
        drive
            .at(t)
            .map_err(|e| merr(format!("prescribed motion: {e}")))?;
    }
    let q0 = SVector::<f64, N>::zeros();
    let started = Instant::now();
    let (qs, stats, series) = match settings.solver {
        SolverKind::Rkf45 | SolverKind::Dopri5 | SolverKind::Dop853 => {
            let method = match settings.solver {
                SolverKind::Dopri5 => Method::Dopri5,
                SolverKind::Dop853 => Method::Dop853,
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
            .map_err(|e| merr(format!("{method}: {e}")))?;
            (sol.q, Some(sol.stats), None)
        }
        SolverKind::Perturbation => {
            let (qs, info) =
                super::series::solve::<N, P, M>(&model, &|t| prescription.at(t), &times, settings)
                    .map_err(merr)?;
            (qs, None, Some(info))
        }
    };
    let wall_time = started.elapsed().as_secs_f64();

    let l = cfg.get("link.L");
    let modes = shapes.modes();
    let phi_mid: Vec<f64> = (1..=modes)
        .map(|j| shapes.shape(0, j, 0, l / 2.0))
        .collect();
    let phi_l5: Vec<f64> = (1..=modes)
        .map(|j| shapes.shape(0, j, 0, l / 5.0))
        .collect();
    let cm: Vec<Option<(usize, usize)>> = M::COORDINATES.iter().map(|n| chain_mode(n)).collect();
    let mut w_mid: [Vec<f64>; 3] = Default::default();
    let mut w_l5: [Vec<f64>; 3] = Default::default();
    for q in &qs {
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
    Ok(Run {
        model: kind,
        solver: settings.solver,
        times,
        coordinates: M::COORDINATES.iter().map(|s| s.to_string()).collect(),
        q: qs.iter().map(|q| q.iter().copied().collect()).collect(),
        w_mid,
        w_l5,
        phi_mid,
        phi_l5,
        omega: (1..=modes).map(|j| shapes.omega(j)).collect(),
        stats,
        series,
        wall_time,
    })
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
    crate::with_model!(cfg.model, m => simulate_model::<{ m::N }, { m::P }, m::Model>(cfg, settings, overrides))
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
    fn names_map_to_sources() {
        for (name, s) in [
            ("u_1", Some(Source::U(1))),
            ("u_3", Some(Source::U(3))),
            ("beta_2", Some(Source::Beta(2))),
            ("xp", Some(Source::X)),
            ("yp", Some(Source::Y)),
            ("thp", Some(Source::Theta)),
            ("u_4", None),
            ("beta", None),
            ("zp", None),
        ] {
            assert_eq!(source_of(name), s, "{name}");
        }
        assert_eq!(chain_mode("delta_2_3"), Some((2, 3)));
        assert_eq!(chain_mode("delta_2"), None);
        assert_eq!(chain_mode("gamma_1_1"), None);
    }

    #[test]
    fn output_times_are_uniform_and_end_at_t_end() {
        let s = Settings {
            solver: SolverKind::Rkf45,
            rtol: 1e-6,
            atol: 1e-12,
            t_end: 1e-3,
            samples: 11,
        };
        let t = s.times();
        assert_eq!(t.len(), 11);
        assert_eq!(t[0], 0.0);
        assert_eq!(t[10], 1e-3);
        assert!((t[5] - 5e-4).abs() < 1e-18);
    }
}
