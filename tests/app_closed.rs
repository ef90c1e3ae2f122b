//! The application's closed chain (`flexdyn simulate|sweep --model compliant_3rpr_free`):
//! the command line's run against a direct call of the runtime's constrained solver built
//! here from the TOML's values by hand (the same states to rounding), the energy balance
//! recomputed from the CSV's states with the model's own `T + V`, the drift, the sweep's
//! points against single runs, and the errors of bad controller settings and unsupported
//! solvers. Runs are 0.1 ms of (5.4) with a few samples, so the file costs seconds.

mod support;

use std::collections::BTreeMap;

use flexdyn::app::sim;
use flexdyn::app::table::Table;
use flexdyn::app::{Config, ModelKind};
use flexdyn::models::compliant_3rpr_free as free;
use flexdyn::runtime::Prescribed;
use flexdyn::runtime::constrained::{self, Control};
use flexdyn::runtime::control::{PdGains, PdTracking};
use flexdyn::runtime::hinge::CircularHinge;
use flexdyn::runtime::kinematics::StageGeometry;
use flexdyn::runtime::nalgebra::SVector;
use flexdyn::runtime::ode::Rkf45Options;
use flexdyn::runtime::trajectory::Trajectory;
use support::flexdyn;

const N: usize = free::N;
const T_END: f64 = 1e-4;
const SAMPLES: usize = 5;

fn run_cli(extra: &[&str]) -> (Table, serde_json::Value) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let csv = dir.path().join("free.csv");
    let mut args: Vec<String> = [
        "simulate",
        "--model",
        "compliant_3rpr_free",
        "--t-end",
        "1e-4",
        "--samples",
        "5",
        "--json",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(csv.display().to_string());
    args.extend(extra.iter().map(|s| s.to_string()));
    let (ok, out, err) = flexdyn(&args);
    assert!(ok, "{err}");
    let table = Table::from_csv(&std::fs::read_to_string(&csv).expect("the CSV")).expect("CSV");
    (table, serde_json::from_str(&out).expect("JSON summary"))
}

/// The free model from models/compliant_3rpr_free.toml's values, by hand: Table 1's link
/// (A = b h, I = b h³/12), Lobontiu's hinge stiffness, the geometry of the drive.
fn model_by_hand() -> free::Model {
    let text = include_str!("../models/compliant_3rpr_free.toml");
    let t: toml::Table = text.parse().expect("TOML");
    let get = |table: &str, key: &str| -> f64 {
        let v = &t[table][key];
        v.as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .expect("a number")
    };
    let (b, h, rho) = (get("link", "b"), get("link", "h"), get("link", "rho"));
    let (a, i) = (b * h, b * h.powi(3) / 12.0);
    let k = CircularHinge {
        t: get("hinge", "t"),
        radius: get("hinge", "R"),
        width: get("hinge", "b"),
        modulus: get("link", "E"),
    }
    .lobontiu()
    .expect("hinge");
    let angles = StageGeometry::default().joint_angles;
    let values: BTreeMap<&str, f64> = BTreeMap::from([
        ("rho0", rho * get("hinge", "b") * get("hinge", "H")),
        ("rho1", rho * a),
        ("rhoI", rho * i),
        ("EI", get("link", "E") * i),
        ("KAG", get("link", "K") * a * get("link", "G")),
        ("L", get("link", "L")),
        ("Lf", get("hinge", "Lf")),
        ("mp", get("platform", "mp")),
        ("Ip", get("platform", "Ip")),
        ("kx", k.k_x),
        ("kth1", k.k_theta),
        ("kth2", k.k_theta),
        ("C1", get("trajectory", "C1")),
        ("C2", get("trajectory", "C2")),
        ("Rb", get("geometry", "Rb")),
        ("thb_1", angles[0]),
        ("thb_2", angles[1]),
        ("thb_3", angles[2]),
    ]);
    let cfg = Config::defaults(ModelKind::FREE).expect("defaults");
    let shapes = sim::basis(&cfg, ModelKind::FREE, 3).expect("basis");
    let params = free::Params::from_lookup(|n| values.get(n).copied()).expect("params");
    let integrals = free::Integrals::compute(&params, &shapes).expect("integrals");
    free::Model::new(params, integrals).expect("model")
}

/// An error as one line: miette wraps long messages and marks the continuation lines.
fn flat(err: &str) -> String {
    err.split_whitespace()
        .filter(|w| *w != "│" && *w != "×")
        .collect::<Vec<_>>()
        .join(" ")
}

fn column(t: &Table, name: &str) -> Vec<f64> {
    t.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .to_vec()
}

#[test]
fn simulate_is_the_runtimes_constrained_solver_and_balances_the_energy() {
    let (table, json) = run_cli(&["--kp", "7.6e7", "--kd", "900"]);
    // the direct call: gains as given, feed-forward kx and m_u = ρ0 Lf + ρ1 L, from the
    // trajectory's pose at t = 0 assembled with u_i, β_i dependent
    let model = model_by_hand();
    let pr = &model.params;
    let gains = PdGains {
        kp: 7.6e7,
        kd: 900.0,
        k_ff: pr.kx,
        m_ff: pr.rho0 * pr.Lf + pr.rho1 * pr.L,
    };
    let cfg = Config::defaults(ModelKind::FREE).expect("defaults");
    let drive = sim::drive(&cfg).expect("drive");
    let law = PdTracking::new(&drive, &free::COORDINATES, gains).expect("controller");
    let p = Prescribed::<0>::zero();
    let m = drive.trajectory().motion(0.0);
    let (mut q0, mut qd0) = (SVector::<f64, N>::zeros(), SVector::<f64, N>::zeros());
    let at = |name: &str| free::COORDINATES.iter().position(|c| *c == name).unwrap();
    for (name, x, v) in [
        ("xp", m.pose.x, m.rate.x),
        ("yp", m.pose.y, m.rate.y),
        ("thp", m.pose.theta, m.rate.theta),
    ] {
        q0[at(name)] = x;
        qd0[at(name)] = v;
    }
    let indep: Vec<usize> = (0..N)
        .filter(|&k| {
            !free::COORDINATES[k].starts_with("u_") && !free::COORDINATES[k].starts_with("beta_")
        })
        .collect();
    let (q0, qd0) =
        constrained::assemble(&model, 0.0, &q0, &qd0, &p, &indep, 1e-15).expect("assembled");
    let times: Vec<f64> = (0..SAMPLES)
        .map(|k| T_END * k as f64 / (SAMPLES - 1) as f64)
        .collect();
    let direct = constrained::simulate(
        &model,
        &|_t: f64| Prescribed::<0>::zero(),
        Control {
            slot: |m: &mut free::Model| &mut m.inputs,
            law: &law,
        },
        (0.0, &q0, &qd0),
        &times,
        &Rkf45Options::with_tolerances(1e-8, 1e-14),
        1e-15,
    )
    .expect("direct run");
    assert_eq!(column(&table, "t"), times);
    let mut worst = 0.0_f64;
    for (c, name) in free::COORDINATES.iter().enumerate() {
        for (v, q) in column(&table, name).iter().zip(&direct.q) {
            worst = worst.max((v - q[c]).abs() / q[c].abs().max(1e-9));
        }
    }
    assert!(worst <= 1e-12, "CLI vs direct call: {worst:e} relative");
    for (i, name) in ["F_1", "F_2", "F_3"].iter().enumerate() {
        for (v, u) in column(&table, name).iter().zip(&direct.inputs) {
            assert!(
                (v - u[i]).abs() <= 1e-9 * u[i].abs().max(1.0),
                "{name}: {v} vs {}",
                u[i]
            );
        }
    }
    // the energy balance from the CSV's states with the model's own T + V
    let work = column(&table, "work_inputs_j");
    let state = |k: usize| -> (SVector<f64, N>, SVector<f64, N>) {
        let q = SVector::from_fn(|c, _| column(&table, free::COORDINATES[c])[k]);
        let qd = direct.qd[k];
        (q, qd)
    };
    let e = |k: usize| {
        let (q, qd) = state(k);
        let (t, v) = model.energy(times[k], &q, &qd);
        (t + v, t.abs() + v.abs())
    };
    let (e0, _) = e(0);
    let scale = (0..SAMPLES).map(|k| e(k).1).fold(0.0, f64::max);
    let balance = (0..SAMPLES)
        .map(|k| (e(k).0 - e0 - work[k]).abs())
        .fold(0.0, f64::max)
        / scale;
    let cc = &json["closed_chain"];
    println!("CLI vs direct {worst:e}; energy balance {balance:e} of {scale:e} J; summary {cc}");
    assert!(scale > 1e-5, "the inputs did work: {scale:e} J");
    assert!(balance <= 1e-9, "energy balance {balance:e}");
    let num = |k: &str| cc[k].as_f64().unwrap_or_else(|| panic!("{k} in {cc}"));
    assert!(num("energy_balance_relative") <= 1e-9);
    assert!(num("max_drift_before_projection_m") <= 1e-12);
    assert!(num("max_constraint_residual_m") <= 1e-12);
    // (serde_json reads floats to within an ulp)
    let drift = num("max_drift_before_projection_m");
    assert!(
        (drift - direct.max_drift).abs() <= 1e-15 * direct.max_drift,
        "{drift:e}"
    );
    assert_eq!(cc["gains"]["kp_n_per_m"].as_f64(), Some(7.6e7));
    // the tracking error is the pose against (5.4)
    let xp = column(&table, "xp");
    let ex = column(&table, "xp_error");
    for k in 0..SAMPLES {
        let target = drive.trajectory().motion(times[k]).pose.x;
        assert_eq!(ex[k], xp[k] - target);
    }
    for name in free::CONSTRAINTS {
        assert!(cc["max_abs_lambda"][name].as_f64().is_some(), "λ of {name}");
    }
}

#[test]
fn no_control_leaves_the_stage_at_its_home_equilibrium() {
    let (table, json) = run_cli(&["--control", "none"]);
    for name in free::COORDINATES.iter().filter(|c| c.starts_with("delta_")) {
        assert!(
            column(&table, name).iter().all(|v| v.abs() < 1e-15),
            "{name}"
        );
    }
    // the trajectory moves away, the platform does not: the error is the trajectory's travel
    let ex = column(&table, "xp_error");
    assert!(ex[SAMPLES - 1] < -1e-7, "{ex:?}");
    assert_eq!(json["closed_chain"]["control_law"], "none");
    assert!(json["closed_chain"]["gains"].is_null());
}

#[test]
fn sweep_of_the_free_model_is_its_single_runs() {
    let common = [
        "--model",
        "compliant_3rpr_free",
        "--set",
        "t_end=1e-4",
        "--set",
        "samples=3",
    ];
    let mut args = vec!["sweep", "hinge.t", "4e-4", "6e-4", "2"];
    args.extend(common);
    let (ok, out, err) = flexdyn(&args);
    assert!(ok, "{err}");
    let sweep = Table::from_csv(&out).expect("CSV");
    let values = column(&sweep, "hinge.t");
    let metric = column(&sweep, "max_w_mid_m");
    assert_eq!(values, [4e-4, 6e-4]);
    for (t, m) in values.iter().zip(&metric) {
        let mut a = vec!["simulate", "--json"];
        a.extend(common);
        let set = format!("hinge.t={t}");
        a.extend(["--set", &set]);
        let (ok, out, err) = flexdyn(&a);
        assert!(ok, "{err}");
        let json: serde_json::Value = serde_json::from_str(&out).expect("JSON");
        let single = json["max_abs_w_mid_m"]
            .as_array()
            .expect("per link")
            .iter()
            .filter_map(|v| v.as_f64())
            .fold(0.0, f64::max);
        assert_eq!(*m, single, "t = {t}");
    }
    // with the rigid motion free the hinge stiffness enters the link deflection
    assert!(metric[0] != metric[1], "{metric:?}");
}

#[test]
fn bad_controller_settings_and_unsupported_commands_are_clear_errors() {
    let base = [
        "simulate",
        "--model",
        "compliant_3rpr_free",
        "--samples",
        "2",
        "--t-end",
        "1e-5",
    ];
    let fails = |extra: &[&str], expect: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend(extra);
        let (ok, out, err) = flexdyn(&a);
        let err = flat(&err);
        assert!(!ok && out.is_empty(), "{extra:?}: {out}");
        for e in expect {
            assert!(err.contains(e), "{extra:?}: `{e}` not in {err}");
        }
    };
    fails(
        &["--kp", "-1"],
        &["`control.kp` = -1 N/m is out of range [0, 1e12]"],
    );
    fails(&["--kd", "1e9"], &["`control.kd`", "[0, 1e8]"]);
    fails(&["--set", "control.kp=nan"], &["`control.kp`"]);
    fails(
        &["--set", "kp=-5"],
        &["`control.kp` = -5 N/m is out of range"],
    );
    fails(
        &["--control", "pid"],
        &["unknown control law `pid`", "did you mean `pd`"],
    );
    fails(
        &["--solver", "dop853"],
        &[
            "compliant_3rpr_free is a closed chain",
            "dop853 is not supported",
            "rkf45 only",
        ],
    );
    // the prescribed model has no inputs to control
    let (ok, _, err) = flexdyn(&["simulate", "--kp", "1e7", "--samples", "2"]);
    let err = flat(&err);
    assert!(
        !ok && err.contains("`control.kp`") && err.contains("no run-time inputs"),
        "{err}"
    );
    // linearize accepts the same controller options (tests/linearize_closed.rs)
    let (ok, _, err) = flexdyn(&["linearize", "--model", "compliant_3rpr_free", "--kp", "-1"]);
    let err = flat(&err);
    assert!(
        !ok && err.contains("`control.kp` = -1 N/m is out of range"),
        "{err}"
    );
    // --set control.kp works like any key
    let (ok, out, err) = flexdyn(&[&base[..], &["--set", "control.kp=1e7", "--json"]].concat());
    assert!(ok, "{err}");
    let json: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(
        json["closed_chain"]["gains"]["kp_n_per_m"].as_f64(),
        Some(1e7)
    );
}
