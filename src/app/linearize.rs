//! `flexdyn linearize`: a configuration's model linearised about its motion at one time.
//!
//! The operating point is the rigid motion of the configuration at time `t` — the prescribed
//! coordinates from the inverse kinematics of the trajectory, optionally overridden by name
//! (`beta_1_dot = 2000` spins link 1 at a constant rate) — with the links undeformed
//! (`q = q̇ = 0`). The 3-RPR equations are linear in the modal coordinates with a constant
//! mass, so `A` and `B` do not depend on the deflection about which they are taken. The
//! numerics are the runtime's ([`flexdyn_runtime::linearize`]); this module builds the model,
//! the drive and the deflection outputs `w{i}_mid`, `w{i}_l5` (the same `W_i = Σ_j φ_j δ_ij`
//! that `simulate` writes).

use std::collections::BTreeMap;

use flexdyn_runtime::basis::Basis;
use flexdyn_runtime::basis::recipe::{chain_mode, deflection_shapes};
use flexdyn_runtime::linearize::{self as lin, Inputs, Mode, OutputRow, StateSpace};
use flexdyn_runtime::nalgebra::{DMatrix, SVector};
use flexdyn_runtime::{GeneratedModel, Prescribed};

use super::config::{Config, ModelKind};
use super::sim::{self, build_model, kind_of};
use super::{AppError, ModelError};
use crate::input;
use crate::output::readable;

/// Latest operating time accepted, s: the range of `solver.t_end` (after the trajectory's
/// `t_f` the platform rests at its end pose).
pub const T_MAX: f64 = 1e3;

/// One prescribed quantity set by name at the operating point.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The prescribed coordinate, as the model names it (`beta_1`).
    pub coordinate: String,
    /// 0 for the value (`beta_1`), 1 for the rate (`beta_1_dot`), 2 for the acceleration
    /// (`beta_1_ddot`).
    pub derivative: usize,
    /// The value, in the coordinate's unit (per second, per second squared).
    pub value: f64,
}

/// What to linearise: the time, the inputs and the prescribed overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// Time of the operating point, s.
    pub t: f64,
    /// Which prescribed quantities are inputs.
    pub inputs: Inputs,
    /// Prescribed values, rates or accelerations replacing the drive's at `t`.
    pub overrides: Vec<Override>,
}

impl Request {
    /// At rest: t = 0, the accelerations as inputs, no overrides.
    pub fn at_rest() -> Self {
        Self {
            t: 0.0,
            inputs: Inputs::Accelerations,
            overrides: Vec::new(),
        }
    }
}

/// A linearised model and its modes.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization {
    /// The model.
    pub model: ModelKind,
    /// The state-space matrices and their names.
    pub ss: StateSpace,
    /// The modes of `A`, sorted by frequency.
    pub modes: Vec<Mode>,
    /// The prescribed coordinates' names and their value, rate and acceleration at the
    /// operating point (after the overrides).
    pub prescribed: Vec<(String, [f64; 3])>,
    /// For a closed chain: the controller folded in, the dependent coordinates, λ and the
    /// inputs at the operating point (`None` for the other models).
    pub closed: Option<super::closed::ClosedLinearization>,
}

/// `linearize_model` of one model type, as a function pointer (see [`LINEARIZE`]).
type LinearizeFn = fn(&Config, &Request) -> Result<Linearization, AppError>;

macro_rules! linearize_table {
    ($($m:ident => $toml:literal $(: $kind:ident)?),* $(,)?) => {
        &[$(linearize_table!(@ $m $($kind)?)),*]
    };
    (@ $m:ident) => {
        linearize_model::<{ crate::models::$m::N }, { crate::models::$m::P }, crate::models::$m::Model> as LinearizeFn
    };
    // a closed chain: on its constraint manifold, with its controller (`app::closed`)
    (@ $m:ident closed) => {
        super::closed::linearize::<
            { crate::models::$m::N },
            { crate::models::$m::P },
            { crate::models::$m::C },
            { crate::models::$m::NI },
            crate::models::$m::Model,
        > as LinearizeFn
    };
}

macro_rules! prescribed_table {
    ($($m:ident => $toml:literal $(: $kind:ident)?),* $(,)?) => {
        &[$(&<crate::models::$m::Model as flexdyn_runtime::Dynamics<
            { crate::models::$m::N },
            { crate::models::$m::P },
        >>::PRESCRIBED),*]
    };
}

/// [`linearize_model`] of every model the application runs, in the order of
/// [`ModelKind::all`] (the same list as `simulate`'s table).
const LINEARIZE: &[LinearizeFn] = flexdyn_models::with_configured_models!(linearize_table);

/// The prescribed coordinates of every model the application runs, in the same order.
const PRESCRIBED: &[&[&str]] = flexdyn_models::with_configured_models!(prescribed_table);

/// The prescribed coordinates of a model, in its order.
pub fn prescribed_names(kind: ModelKind) -> &'static [&'static str] {
    PRESCRIBED[kind.index()]
}

/// The names a `--set` may give a prescribed quantity of `kind`: `<p>`, `<p>_dot`,
/// `<p>_ddot` for each prescribed coordinate `p`.
pub fn override_names(kind: ModelKind) -> Vec<String> {
    let names = prescribed_names(kind);
    ["", "_dot", "_ddot"]
        .iter()
        .flat_map(|suffix| names.iter().map(move |n| format!("{n}{suffix}")))
        .collect()
}

/// Applies `--set NAME=VALUE` assignments: a prescribed name (see [`override_names`])
/// becomes an [`Override`], anything else is a configuration key. An unknown name suggests
/// the nearest of both kinds.
pub fn apply_sets(cfg: &mut Config, sets: &[String]) -> Result<Vec<Override>, AppError> {
    let mut out = Vec::new();
    for s in sets {
        let (name, value) = input::split_assignment(s, "beta_1_dot=2000")?;
        let names = override_names(cfg.model);
        if names.iter().any(|n| n == name) {
            let v = input::parse_number(name, value).map_err(|_| AppError::BadValue {
                key: name.to_string(),
                value: input::shown(value),
                expected: "a finite number (a prescribed value, rate or acceleration in SI units)"
                    .into(),
            })?;
            let (coordinate, derivative) = if let Some(c) = name.strip_suffix("_ddot") {
                (c, 2)
            } else if let Some(c) = name.strip_suffix("_dot") {
                (c, 1)
            } else {
                (name, 0)
            };
            out.push(Override {
                coordinate: coordinate.to_string(),
                derivative,
                value: v,
            });
            continue;
        }
        match cfg.set(s) {
            Err(AppError::UnknownName {
                what: "configuration key",
                name,
                mut valid,
                ..
            }) => {
                // As the configuration suggests: dotted keys and their bare names, and here
                // the prescribed names too.
                let bare = valid
                    .iter()
                    .map(|k| k.rsplit_once('.').map_or(k.as_str(), |(_, b)| b));
                let suggestion = input::nearest(
                    &name,
                    valid
                        .iter()
                        .map(String::as_str)
                        .chain(bare)
                        .chain(names.iter().map(String::as_str)),
                )
                .map(str::to_string);
                valid.extend(names);
                return Err(AppError::UnknownName {
                    what: "configuration key or prescribed coordinate",
                    name,
                    suggestion,
                    valid,
                });
            }
            other => other?,
        }
    }
    Ok(out)
}

/// Checks an operating time: finite and in `[0, T_MAX]` s.
pub fn check_time(t: f64) -> Result<(), AppError> {
    if t.is_finite() && (0.0..=T_MAX).contains(&t) {
        return Ok(());
    }
    Err(AppError::OutOfRange {
        key: "--t".into(),
        value: t,
        range: format!(
            "[0, {T_MAX:e}]: the motion starts at t = 0 and after the trajectory's t_f the \
             platform rests at its end pose"
        ),
        unit: "s",
    })
}

/// The deflection outputs `w{i}_mid`, `w{i}_l5` as rows over the coordinates: φ_j(L/2) and
/// φ_j(L/5) on each `delta_i_j` of chain i (the same sums `simulate` evaluates).
pub fn deflection_rows(coordinates: &[&str], shapes: &Basis, length: f64) -> Vec<OutputRow> {
    let (phi_mid, phi_l5) = deflection_shapes(shapes, length);
    let mut rows = Vec::new();
    for (suffix, phi) in [("mid", &phi_mid), ("l5", &phi_l5)] {
        for i in 1..=3 {
            let coefficients = coordinates
                .iter()
                .map(|c| match chain_mode(c) {
                    Some((ci, j)) if ci == i && (1..=phi.len()).contains(&j) => phi[j - 1],
                    _ => 0.0,
                })
                .collect();
            rows.push(OutputRow {
                name: format!("w{i}_{suffix}"),
                coefficients,
            });
        }
    }
    // Order as `simulate`'s CSV: w1_mid, w2_mid, w3_mid, w1_l5, w2_l5, w3_l5.
    rows
}

/// Linearises a configuration's model as `request` says.
pub fn linearize(cfg: &Config, request: &Request) -> Result<Linearization, AppError> {
    // Both tables are expanded from the same list as `ModelKind::all`, so the index is in range.
    LINEARIZE[cfg.model.index()](cfg, request)
}

/// [`linearize`] for one model type.
pub fn linearize_model<const N: usize, const P: usize, M: GeneratedModel<N, P>>(
    cfg: &Config,
    request: &Request,
) -> Result<Linearization, AppError> {
    check_time(request.t)?;
    let kind = kind_of::<N, P, M>()?;
    let (model, shapes) = build_model::<N, P, M>(cfg, &BTreeMap::new())?;
    let drive = sim::drive(cfg)?;
    let mut p: Prescribed<P> = sim::prescribed_at::<N, P, M>(&drive, kind, request.t)?;
    for o in &request.overrides {
        let k = M::PRESCRIBED
            .iter()
            .position(|n| *n == o.coordinate)
            .ok_or_else(|| AppError::UnknownName {
                what: "prescribed coordinate",
                name: input::shown(&o.coordinate),
                suggestion: input::nearest(&o.coordinate, M::PRESCRIBED).map(str::to_string),
                valid: M::PRESCRIBED.iter().map(|s| s.to_string()).collect(),
            })?;
        match o.derivative {
            0 => p.value[k] = o.value,
            1 => p.rate[k] = o.value,
            _ => p.accel[k] = o.value,
        }
    }
    let rows = deflection_rows(&M::COORDINATES, &shapes, cfg.get("link.L"));
    let zero = SVector::<f64, N>::zeros();
    let err = AppError::in_model::<ModelError>(kind);
    let ss = lin::linearize(&model, request.t, &zero, &zero, &p, request.inputs, &rows)
        .map_err(|e| err(e.into()))?;
    let modes = lin::modes(&ss.a).map_err(|e| err(e.into()))?;
    let prescribed = M::PRESCRIBED
        .iter()
        .enumerate()
        .map(|(k, n)| (n.to_string(), [p.value[k], p.rate[k], p.accel[k]]))
        .collect();
    Ok(Linearization {
        model: kind,
        ss,
        modes,
        prescribed,
        closed: None,
    })
}

/// The frequencies of a model whose links all spin at `rate` (rad/s, every `beta_i_dot`) about
/// the configuration's pose at t = 0: the modes of the linearisation, rad/s, with the signed
/// smallest signed square ([`Mode::signed_omega_squared`]) of them.
pub fn spinning(cfg: &Config, rate: f64) -> Result<(Vec<Mode>, f64), AppError> {
    let overrides = prescribed_names(cfg.model)
        .iter()
        .filter(|n| n.starts_with("beta_"))
        .map(|n| Override {
            coordinate: n.to_string(),
            derivative: 1,
            value: rate,
        })
        .collect();
    let l = linearize(
        cfg,
        &Request {
            overrides,
            ..Request::at_rest()
        },
    )?;
    // The most negative (or least positive) signed square: past a critical speed the mode
    // that diverges need not have the smallest |λ|.
    let lowest = l
        .modes
        .iter()
        .map(Mode::signed_omega_squared)
        .fold(f64::INFINITY, f64::min);
    Ok((l.modes, lowest))
}

/// The critical spin rate of a configuration's links: the smallest `β̇` at which the lowest
/// frequency of [`spinning`] reaches zero (rad/s), searched up to `100 ω₁` and to 1e-12
/// relative by the runtime's [`lin::critical_rate`]. `None` if there is none below that.
pub fn critical_spin(cfg: &Config) -> Result<Option<f64>, AppError> {
    let (at_rest, _) = spinning(cfg, 0.0)?;
    let w1 = at_rest.first().map_or(1.0, |m| m.omega_rad_s);
    lin::critical_rate(
        |r| spinning(cfg, r).map(|(_, s)| s),
        0.5 * w1,
        100.0 * w1,
        1e-12,
    )
}

/// Rows of a matrix, for JSON.
fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

impl Linearization {
    /// The `--json` document: `model`, `t`, `state`, `inputs`, `outputs`, `A`, `B`, `C`,
    /// `D` (as rows), `modes` (`omega_rad_s`, `freq_hz`, `damping_ratio`, by frequency) and
    /// the prescribed motion at the operating point.
    pub fn to_json(&self) -> serde_json::Value {
        let modes: Vec<serde_json::Value> = self
            .modes
            .iter()
            .map(|m| {
                serde_json::json!({
                    "omega_rad_s": m.omega_rad_s,
                    "freq_hz": m.freq_hz,
                    "damping_ratio": m.damping_ratio,
                })
            })
            .collect();
        let prescribed: serde_json::Map<String, serde_json::Value> = self
            .prescribed
            .iter()
            .map(|(n, [v, r, a])| {
                (
                    n.clone(),
                    serde_json::json!({"value": v, "rate": r, "accel": a}),
                )
            })
            .collect();
        let closed = self.closed.as_ref().map(|c| {
            serde_json::json!({
                "control_law": c.control.law.name(),
                "kp_n_per_m": c.control.gains.map(|g| g.kp),
                "kd_n_s_per_m": c.control.gains.map(|g| g.kd),
                "loop": if c.control.gains.is_some() { "closed" } else { "open" },
                "inputs_are": self.inputs_meaning(),
                "dependent": c.dependent,
                "lambda": c.lambda.iter().map(|(n, l)| (n.clone(), serde_json::json!(l))).collect::<serde_json::Map<_, _>>(),
                "inputs_at_point": c.inputs.iter().map(|(n, u)| (n.clone(), serde_json::json!(u))).collect::<serde_json::Map<_, _>>(),
                "derivative_error": c.derivative_error,
            })
        });
        serde_json::json!({
            "model": self.model.name(),
            "t": self.ss.t,
            "state": self.ss.state,
            "inputs": self.ss.inputs,
            "outputs": self.ss.outputs,
            "A": rows(&self.ss.a),
            "B": rows(&self.ss.b),
            "C": rows(&self.ss.c),
            "D": rows(&self.ss.d),
            "modes": modes,
            "prescribed": prescribed,
            "closed_chain": closed,
        })
    }

    /// What the inputs `u` are, in words: the prescribed accelerations (and values and
    /// rates) of an open model; for a closed chain the actuator forces (no control) or forces
    /// added to the PD controller's, whose feedback is then in `A`.
    pub fn inputs_meaning(&self) -> &'static str {
        match &self.closed {
            None => "the prescribed motion's quantities named in `inputs`",
            Some(c) if c.control.gains.is_some() => {
                "actuator forces added to the pd controller's (its feedback on u_i, u_i_dot is folded into A: closed loop)"
            }
            Some(_) => "the actuator forces (no controller: A is open loop)",
        }
    }

    /// A MATLAB/Octave script defining `A`, `B`, `C`, `D`, the names `state`, `inputs`,
    /// `outputs` (cell arrays), `model`, `t` and the modes `omega_rad_s`, `freq_hz`,
    /// `damping_ratio` (column vectors): `run('ss.m')` or `source ss.m`, then `ss(A, B, C, D)`.
    /// Every number is written in the shortest form that reads back to the same double.
    pub fn to_matlab(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        match &self.closed {
            None => {
                let _ = writeln!(
                    s,
                    "% flexdyn linearize: {} about its motion at t = {} s, undeformed links.\n\
                     % x' = A x + B u, y = C x + D u; x = [q; q_dot], u = the inputs below.",
                    self.model.name(),
                    self.ss.t
                );
            }
            Some(c) => {
                let _ = writeln!(
                    s,
                    "% flexdyn linearize: {} (a closed chain) on its constraint manifold about the motion at t = {} s, undeformed links.\n\
                     % x' = A x + B u, y = C x + D u; x = [q_i; q_i_dot], the independent coordinates below\n\
                     % (the dependent {} follow through the constraints); u = {}.",
                    self.model.name(),
                    self.ss.t,
                    c.dependent.join(", "),
                    self.inputs_meaning()
                );
            }
        }
        let _ = writeln!(s, "model = '{}';", self.model.name());
        let _ = writeln!(s, "t = {:e};", self.ss.t);
        for (name, list) in [
            ("state", &self.ss.state),
            ("inputs", &self.ss.inputs),
            ("outputs", &self.ss.outputs),
        ] {
            let quoted: Vec<String> = list.iter().map(|n| format!("'{n}'")).collect();
            let _ = writeln!(s, "{name} = {{{}}};", quoted.join(", "));
        }
        for (name, m) in [
            ("A", &self.ss.a),
            ("B", &self.ss.b),
            ("C", &self.ss.c),
            ("D", &self.ss.d),
        ] {
            let _ = writeln!(s, "{name} = [");
            for r in m.row_iter() {
                let v: Vec<String> = r.iter().map(|x| format!("{x:e}")).collect();
                let _ = writeln!(s, "  {}", v.join(" "));
            }
            let _ = writeln!(s, "];");
        }
        for (name, f) in [
            (
                "omega_rad_s",
                (|m: &Mode| m.omega_rad_s) as fn(&Mode) -> f64,
            ),
            ("freq_hz", |m: &Mode| m.freq_hz),
            ("damping_ratio", |m: &Mode| m.damping_ratio),
        ] {
            let v: Vec<String> = self.modes.iter().map(|m| format!("{:e}", f(m))).collect();
            let _ = writeln!(s, "{name} = [{}]';", v.join(" "));
        }
        s
    }

    /// One CSV per matrix, `(file name, text)`: `A.csv`, `B.csv`, `C.csv`, `D.csv` with the
    /// column names in the header and each row's name in the first column, and `modes.csv`.
    pub fn to_csv(&self) -> Result<Vec<(&'static str, String)>, AppError> {
        let ss = &self.ss;
        let mut out = Vec::new();
        for (file, m, row_names, col_names) in [
            ("A.csv", &ss.a, &ss.state, &ss.state),
            ("B.csv", &ss.b, &ss.state, &ss.inputs),
            ("C.csv", &ss.c, &ss.outputs, &ss.state),
            ("D.csv", &ss.d, &ss.outputs, &ss.inputs),
        ] {
            let mut header = vec!["row".to_string()];
            header.extend(col_names.iter().cloned());
            let body = m.row_iter().zip(row_names).map(|(r, name)| {
                let mut rec = vec![name.clone()];
                rec.extend(r.iter().map(|x| format!("{x:e}")));
                rec
            });
            out.push((file, csv_text(std::iter::once(header).chain(body))?));
        }
        let header = ["mode", "omega_rad_s", "freq_hz", "damping_ratio"].map(String::from);
        let body = self.modes.iter().enumerate().map(|(k, m)| {
            vec![
                (k + 1).to_string(),
                format!("{:e}", m.omega_rad_s),
                format!("{:e}", m.freq_hz),
                format!("{:e}", m.damping_ratio),
            ]
        });
        out.push((
            "modes.csv",
            csv_text(std::iter::once(header.to_vec()).chain(body))?,
        ));
        Ok(out)
    }

    /// The human-readable summary: the operating point, the sizes, the modes.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let ss = &self.ss;
        let mut s = String::new();
        let sizes = format!(
            "{} states; u: {} inputs ({} … {}); y: {} outputs ({} … {})",
            ss.state.len(),
            ss.inputs.len(),
            ss.inputs.first().map_or("", String::as_str),
            ss.inputs.last().map_or("", String::as_str),
            ss.outputs.len(),
            ss.outputs.first().map_or("", String::as_str),
            ss.outputs.last().map_or("", String::as_str),
        );
        match &self.closed {
            None => {
                let _ = writeln!(
                    s,
                    "{} linearised at t = {} s about the undeformed links\n\
                     x = [q; q_dot]: {sizes}\n",
                    self.model.name(),
                    readable(ss.t),
                );
                let _ = writeln!(s, "prescribed motion at the operating point:");
                let _ = writeln!(
                    s,
                    "{:>8}  {:>14}  {:>14}  {:>14}",
                    "", "value", "rate (/s)", "accel (/s²)"
                );
                for (n, [v, r, a]) in &self.prescribed {
                    // `+ 0.0` prints a negative zero as 0.
                    let (v, r, a) = (v + 0.0, r + 0.0, a + 0.0);
                    let _ = writeln!(s, "{n:>8}  {v:>14.6e}  {r:>14.6e}  {a:>14.6e}");
                }
            }
            Some(c) => {
                let control = match c.control.gains {
                    Some(g) => format!(
                        "pd (kp = {} N/m, kd = {} N s/m), folded into A: closed loop",
                        readable(g.kp),
                        readable(g.kd)
                    ),
                    None => "none: open loop".to_string(),
                };
                let _ = writeln!(
                    s,
                    "{} (a closed chain) linearised on its constraint manifold at t = {} s, \
                     the platform on the trajectory, the links undeformed\n\
                     x = [q_i; q_i_dot], the independent coordinates: {sizes}\n\
                     dependent coordinates (through the constraints): {}\n\
                     control: {control}\n\
                     u: {}\n",
                    self.model.name(),
                    readable(ss.t),
                    c.dependent.join(", "),
                    self.inputs_meaning(),
                );
                let _ = writeln!(s, "at the operating point:");
                for (n, v) in c.inputs.iter().chain(&c.lambda) {
                    let v = v + 0.0;
                    let _ = writeln!(s, "{n:>10}  {v:>14.6e}");
                }
            }
        }
        let _ = writeln!(s, "\nmodes (eigenvalues of A, by frequency):");
        let _ = writeln!(
            s,
            "{:>4}  {:>18}  {:>16}  {:>14}",
            "k", "omega (rad/s)", "f (Hz)", "damping ratio"
        );
        for (k, m) in self.modes.iter().enumerate() {
            // Six decimals of the damping ratio; the rounding noise of an undamped mode
            // (about 1e-17) prints as 0 (the JSON has the value itself).
            let zeta = format!("{:.6}", m.damping_ratio);
            let zeta = if zeta == "-0.000000" {
                "0.000000".into()
            } else {
                zeta
            };
            let _ = writeln!(
                s,
                "{:>4}  {:>18.6}  {:>16.6}  {:>14}",
                k + 1,
                m.omega_rad_s,
                m.freq_hz,
                zeta
            );
        }
        s
    }
}

/// CSV text of records (the csv crate's quoting).
fn csv_text(records: impl Iterator<Item = Vec<String>>) -> Result<String, AppError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in records {
        w.write_record(&r)
            .map_err(|error| AppError::Csv { error })?;
    }
    let bytes = w.into_inner().map_err(|e| AppError::Csv {
        error: e.into_error().into(),
    })?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn override_names_cover_values_rates_and_accelerations() {
        let n = override_names(ModelKind::TIMOSHENKO);
        for want in ["beta_1", "beta_1_dot", "u_3_ddot", "thp_dot", "xp"] {
            assert!(n.iter().any(|x| x == want), "{want} in {n:?}");
        }
    }

    #[test]
    fn sets_split_into_configuration_and_overrides() {
        let mut cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
        let o = apply_sets(
            &mut cfg,
            &[
                "beta_2_dot=1500".into(),
                "G=2.67e10".into(),
                "u_1=1e-6".into(),
            ],
        )
        .unwrap();
        assert_eq!(cfg.get("link.G"), 2.67e10);
        assert_eq!(
            o,
            [
                Override {
                    coordinate: "beta_2".into(),
                    derivative: 1,
                    value: 1500.0
                },
                Override {
                    coordinate: "u_1".into(),
                    derivative: 0,
                    value: 1e-6
                }
            ]
        );
        let e = apply_sets(&mut cfg, &["beta_1_dto=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `beta_1_dot`"), "{e}");
        assert!(
            e.contains("configuration key or prescribed coordinate"),
            "{e}"
        );
        let e = apply_sets(&mut cfg, &["beta_1_dot=abc".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("`beta_1_dot`") && e.contains("abc"), "{e}");
        let e = apply_sets(&mut cfg, &["Gg=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `G`"), "{e}");
    }

    #[test]
    fn times_outside_the_motion_are_refused() {
        for t in [-1e-3, f64::NAN, f64::INFINITY, 2e3] {
            let e = check_time(t).unwrap_err().to_string();
            assert!(e.contains("`--t`") && e.contains("[0, 1e3]"), "{e}");
        }
        check_time(0.0).unwrap();
        check_time(5e-4).unwrap();
    }
}
