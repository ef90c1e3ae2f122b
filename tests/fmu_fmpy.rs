//! FMUs built by `flexdyn fmu`, checked in FMPy (pinned, in the virtual environment
//! `scripts/fmpy-venv.sh` makes under target/): `fmpy.validate_fmu` reports nothing, and the
//! simulations as Model Exchange (FMPy's CVode) and as Co-Simulation (`fmi2DoStep`'s RKF45)
//! match an independent solution — the interpreter's equations (`flexdyn_codegen::evaluate`,
//! not the generated code) integrated by classic RK4 for the lumped models, the
//! application's simulation for the 3-RPR stage.
//!
//! Without the environment these tests say so loudly and pass; `.ci/run` always makes it and
//! sets `FLEXDYN_REQUIRE_FMPY=1`, under which a missing environment fails.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::{Value, json};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn python() -> Option<PathBuf> {
    let p = repo().join("target/fmpy-venv/bin/python");
    if p.is_file() {
        return Some(p);
    }
    if std::env::var_os("FLEXDYN_REQUIRE_FMPY").is_some() {
        panic!(
            "FMPy's environment {} is missing; run scripts/fmpy-venv.sh",
            p.display()
        );
    }
    eprintln!(
        "\n########## SKIPPED: FMPy environment {} missing — run scripts/fmpy-venv.sh (CI does) ##########\n",
        p.display()
    );
    None
}

/// Runs `flexdyn fmu` and returns its output (panics with its stderr on failure).
fn flexdyn_fmu(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .arg("fmu")
        .args(args)
        .output()
        .expect("flexdyn runs")
}

fn build(model: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![model.to_str().unwrap(), "-o", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = flexdyn_fmu(&args);
    assert!(
        o.status.success(),
        "flexdyn fmu {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs the FMPy driver on one FMU.
fn fmpy(py: &Path, dir: &Path, request: Value) -> Value {
    let req = dir.join(format!(
        "request-{}.json",
        request["tag"].as_str().unwrap_or("x")
    ));
    let res = req.with_extension("result.json");
    std::fs::write(&req, request.to_string()).unwrap();
    let o = Command::new(py)
        .arg(repo().join("tests/fmpy/run_fmu.py"))
        .arg(&req)
        .arg(&res)
        .output()
        .expect("python runs");
    assert!(
        o.status.success(),
        "FMPy driver failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&res).unwrap()).unwrap()
}

fn column(run: &Value, name: &str) -> Vec<f64> {
    run[name]
        .as_array()
        .unwrap_or_else(|| panic!("no column {name} in {run}"))
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// The interpreter's accelerations integrated by classic RK4 with step `h`, sampled at
/// `times` (multiples of `h`), from the state `y0 = [q, q̇]`. `prescribed(t)` gives
/// `(name, value, rate, accel)`.
fn reference(
    d: &flexdyn_codegen::Derived,
    params: &BTreeMap<String, f64>,
    y0: &[f64],
    prescribed: &dyn Fn(f64) -> Vec<(String, f64, f64, f64)>,
    times: &[f64],
    h: f64,
) -> Vec<Vec<f64>> {
    let n = d.coords.len();
    let accel = |t: f64, y: &[f64]| -> Vec<f64> {
        let mut v = params.clone();
        v.insert("t".into(), t);
        for (k, c) in d.coords.iter().enumerate() {
            v.insert(c.name.clone(), y[k]);
            v.insert(format!("{}_dot", c.name), y[n + k]);
        }
        for (name, x, r, a) in prescribed(t) {
            v.insert(name.clone(), x);
            v.insert(format!("{name}_dot"), r);
            v.insert(format!("{name}_ddot"), a);
        }
        let e = flexdyn_codegen::evaluate(d, &v).expect("interpreter");
        let mut dy = y[n..].to_vec();
        dy.extend(e.qddot.iter());
        dy
    };
    let mut y: Vec<f64> = y0.to_vec();
    assert_eq!(y.len(), 2 * n, "the initial state is [q, q̇]");
    let mut t = 0.0;
    let mut out = Vec::new();
    for &target in times {
        let steps = ((target - t) / h).round() as usize;
        for _ in 0..steps {
            let k1 = accel(t, &y);
            let y2: Vec<f64> = y.iter().zip(&k1).map(|(a, b)| a + 0.5 * h * b).collect();
            let k2 = accel(t + 0.5 * h, &y2);
            let y3: Vec<f64> = y.iter().zip(&k2).map(|(a, b)| a + 0.5 * h * b).collect();
            let k3 = accel(t + 0.5 * h, &y3);
            let y4: Vec<f64> = y.iter().zip(&k3).map(|(a, b)| a + h * b).collect();
            let k4 = accel(t + h, &y4);
            for (i, yi) in y.iter_mut().enumerate() {
                *yi += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += h;
        }
        out.push(y[..n].to_vec());
    }
    out
}

fn derive(path: &Path) -> flexdyn_codegen::Derived {
    let text = std::fs::read_to_string(path).unwrap();
    flexdyn_codegen::derive(&path.display().to_string(), &text, &Default::default())
        .expect("the model derives")
}

/// The largest difference of FMU coordinates from the reference, over all samples.
fn max_error(run: &Value, names: &[String], truth: &[Vec<f64>]) -> f64 {
    let mut err = 0.0_f64;
    for (k, name) in names.iter().enumerate() {
        let got = column(run, name);
        assert_eq!(got.len(), truth.len(), "samples of {name}");
        for (g, row) in got.iter().zip(truth) {
            err = err.max((g - row[k]).abs());
        }
    }
    err
}

struct Lumped<'a> {
    tag: &'a str,
    model: PathBuf,
    set: Vec<(&'a str, f64)>,
    q0: Vec<(&'a str, f64)>,
    stop: f64,
    /// A prescribed coordinate given through the FMU's inputs, `z0 + v t`: (name, z0, v).
    /// Co-Simulation gets the ramp (value, rate and acceleration inputs, which the FMU's
    /// second-order hold extends exactly over a step); Model Exchange the constant `z0`,
    /// since FMPy sets ME inputs only at communication points, not in CVode's right-hand
    /// side (a ramp there is a staircase, and CVode stops just after the first
    /// communication point, its error test failing at the jump).
    input: Option<(&'a str, f64, f64)>,
    /// A run-time input of the model (`input` statement) held at a constant value, given
    /// through the FMU's input of that name in both ME and CS: (name, value).
    force: Option<(&'a str, f64)>,
    /// A parameter changed through FMI (a start value), checked against the reference with
    /// that value, as `--set` would build it.
    change: Option<(&'a str, f64)>,
    /// A finite parameter value that makes the mass matrix singular (a zero mass): the FMU
    /// must answer fmi2Error, not a NaN or a crash — when initialization ends if the mass
    /// matrix is constant (`true`, it is factored once there), else at the first evaluation.
    singular: Option<(&'a str, f64, bool)>,
}

/// A bad call sequence, what FMPy's low-level API is asked to do, and where it must fail.
struct Bad {
    name: &'static str,
    steps: Value,
    /// The step that must fail (the steps before it succeed), and its FMI function.
    fails_at: usize,
    call: &'static str,
    /// Words the logger must have been told.
    says: &'static str,
}

/// The bad call sequences every FMU is put through: each returns fmi2Error (3) at the step
/// named, with a logger message, and the instance can still be reset and freed.
fn bad_sequences(param: &str, singular: Option<(&str, f64, bool)>) -> Vec<Bad> {
    let me = json!(["instantiate", "ModelExchange"]);
    let cs = json!(["instantiate", "CoSimulation"]);
    let mut bad = vec![
        Bad {
            name: "derivatives_before_init",
            steps: json!([me, ["derivatives"]]),
            fails_at: 1,
            call: "fmi2GetDerivatives",
            says: "fmi2GetDerivatives is not allowed in the Instantiated state",
        },
        Bad {
            name: "derivatives_in_init",
            steps: json!([me, ["setup"], ["enter"], ["derivatives"]]),
            fails_at: 3,
            call: "fmi2GetDerivatives",
            says: "fmi2GetDerivatives is not allowed in the Initialization state",
        },
        Bad {
            name: "nan_parameter",
            steps: json!([me, ["setup"], ["set", param, "nan"]]),
            fails_at: 2,
            call: "fmi2SetReal",
            says: "is not finite; nothing was set",
        },
        Bad {
            name: "step_before_init",
            steps: json!([cs, ["step", 0.0, 0.01]]),
            fails_at: 1,
            call: "fmi2DoStep",
            says: "fmi2DoStep is not allowed in the Instantiated state",
        },
        Bad {
            name: "negative_step",
            steps: json!([cs, ["setup"], ["enter"], ["exit"], ["step", 0.0, -0.01]]),
            fails_at: 4,
            call: "fmi2DoStep",
            says: "communication step -0.01 must be finite and non-negative",
        },
    ];
    if let Some((p, v, constant)) = singular {
        let (fails_at, call) = if constant {
            (4, "fmi2ExitInitializationMode")
        } else {
            (5, "fmi2GetDerivatives")
        };
        bad.push(Bad {
            name: "singular_mass",
            steps: json!([
                me,
                ["setup"],
                ["set", p, v],
                ["enter"],
                ["exit"],
                ["derivatives"]
            ]),
            fails_at,
            call,
            says: "mass matrix is not symmetric positive definite",
        });
    }
    bad
}

/// Checks the FMPy driver's answers to [`bad_sequences`].
fn check_bad(tag: &str, result: &Value, bad: &[Bad]) {
    for b in bad {
        let got = &result["bad_sequences"][b.name];
        assert_eq!(got["status"], json!(3), "{tag} {}: {got}", b.name);
        assert_eq!(
            got["failed_at"],
            json!(b.fails_at),
            "{tag} {}: {got}",
            b.name
        );
        assert_eq!(got["call"], json!(b.call), "{tag} {}: {got}", b.name);
        let said: Vec<&str> = got["messages"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m[0] == json!(3))
            .filter_map(|m| m[1].as_str())
            .collect();
        assert!(
            said.iter()
                .any(|m| m.starts_with(b.call) && m.contains(b.says)),
            "{tag} {}: the logger was told {said:?}",
            b.name
        );
        assert_eq!(
            got["reset"],
            json!(0),
            "{tag} {}: fmi2Reset after it",
            b.name
        );
    }
}

/// Builds, validates and simulates a lumped model as ME and CS; both match the reference to
/// 1e-8 (absolute, the coordinates being of order one).
fn check_lumped(py: &Path, dir: &Path, case: &Lumped<'_>) -> f64 {
    let d = derive(&case.model);
    let fmu = dir.join(format!("{}.fmu", case.tag));
    let sets: Vec<String> = case.set.iter().map(|(k, v)| format!("{k}={v:?}")).collect();
    let mut extra = Vec::new();
    for s in &sets {
        extra.extend(["--set", s.as_str()]);
    }
    build(&case.model, &fmu, &extra);
    let names: Vec<String> = d.coords.iter().map(|c| c.name.clone()).collect();
    let mut start = serde_json::Map::new();
    for (k, v) in &case.q0 {
        start.insert(k.to_string(), json!(v));
    }
    // The CS tolerance of fmi2DoStep's RKF45, set through FMI like any parameter.
    let mut cs_start = start.clone();
    cs_start.insert("solver.rtol".into(), json!(1e-12));
    cs_start.insert("solver.atol".into(), json!(1e-14));
    let interval = 0.01;
    let signal = |rate: f64| {
        let mut s = serde_json::Map::new();
        if let Some((name, z0, _)) = case.input {
            s.insert(name.into(), json!([z0, z0 + rate * case.stop]));
            s.insert(format!("{name}_dot"), json!([rate, rate]));
            s.insert(format!("{name}_ddot"), json!([0.0, 0.0]));
        }
        if let Some((name, f)) = case.force {
            s.insert(name.into(), json!([f, f]));
        }
        (!s.is_empty()).then(|| {
            s.insert("time".into(), json!([0.0, case.stop]));
            Value::Object(s)
        })
    };
    let me_inputs = signal(0.0);
    let cs_inputs = signal(case.input.map_or(0.0, |(_, _, v)| v));
    let me_run = |name: &str, start: &serde_json::Map<String, Value>| {
        json!({"name": name, "fmi_type": "ModelExchange", "stop_time": case.stop,
               "output_interval": interval, "relative_tolerance": 1e-12,
               "start_values": start, "outputs": names, "inputs": me_inputs})
    };
    let mut runs = vec![
        me_run("me", &start),
        json!({"name": "cs", "fmi_type": "CoSimulation", "stop_time": case.stop,
               "output_interval": interval, "start_values": cs_start, "outputs": names,
               "inputs": cs_inputs}),
    ];
    if let Some((p, v)) = case.change {
        let mut changed = start.clone();
        changed.insert(p.to_string(), json!(v));
        runs.push(me_run("changed", &changed));
    }
    let bad = bad_sequences(case.set[0].0, case.singular);
    let sequences: serde_json::Map<String, Value> = bad
        .iter()
        .map(|b| (b.name.to_string(), b.steps.clone()))
        .collect();
    let result = fmpy(
        py,
        dir,
        json!({"tag": case.tag, "fmu": fmu, "runs": runs, "bad_sequences": sequences}),
    );
    assert_eq!(result["problems"], json!([]), "{}: validate_fmu", case.tag);
    // The reference reads a model input by name, like a parameter.
    let params: BTreeMap<String, f64> = case
        .set
        .iter()
        .chain(&case.force)
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    // The initial state [q, q̇] from the start values by name (0 where none is given).
    let given = |n: &str| {
        case.q0
            .iter()
            .find(|(k, _)| *k == n)
            .map_or(0.0, |(_, v)| *v)
    };
    let mut q0: Vec<f64> = d.coords.iter().map(|c| given(&c.name)).collect();
    q0.extend(d.coords.iter().map(|c| given(&format!("{}_dot", c.name))));
    let times = column(&result["runs"]["me"], "time");
    let drive = |rate: f64| {
        move |t: f64| {
            case.input
                .map(|(name, z0, _)| vec![(name.to_string(), z0 + rate * t, rate, 0.0)])
                .unwrap_or_default()
        }
    };
    let (me_drive, cs_drive) = (drive(0.0), drive(case.input.map_or(0.0, |(_, _, v)| v)));
    let truth = reference(&d, &params, &q0, &me_drive, &times, 5e-4);
    let cs_truth = match case.input {
        Some(_) => reference(&d, &params, &q0, &cs_drive, &times, 5e-4),
        None => truth.clone(),
    };
    let me = max_error(&result["runs"]["me"], &names, &truth);
    let cs = max_error(&result["runs"]["cs"], &names, &cs_truth);
    eprintln!(
        "{}: max |FMU − reference|: ME {me:.2e}, CS {cs:.2e}",
        case.tag
    );
    assert!(me < 1e-8, "{}: ME error {me:e}", case.tag);
    assert!(cs < 1e-8, "{}: CS error {cs:e}", case.tag);
    if let Some((p, v)) = case.change {
        let mut changed = params.clone();
        changed.insert(p.to_string(), v);
        let truth2 = reference(&d, &changed, &q0, &me_drive, &times, 5e-4);
        let err = max_error(&result["runs"]["changed"], &names, &truth2);
        let moved = max_error(&result["runs"]["changed"], &names, &truth);
        eprintln!(
            "{}: {p} = {v} through FMI: error {err:.2e}, change {moved:.2e}",
            case.tag
        );
        assert!(err < 1e-8, "{}: changed {p}: error {err:e}", case.tag);
        assert!(
            moved > 1e-3,
            "{}: changing {p} changed nothing ({moved:e})",
            case.tag
        );
        // The same value given to `flexdyn fmu --set` instead: the run is the same.
        let set_fmu = dir.join(format!("{}-set.fmu", case.tag));
        let mut extra = Vec::new();
        let resets: Vec<String> = case
            .set
            .iter()
            .map(|(k, x)| format!("{k}={:?}", if *k == p { v } else { *x }))
            .collect();
        for s in &resets {
            extra.extend(["--set", s.as_str()]);
        }
        build(&case.model, &set_fmu, &extra);
        let tag = format!("{}-set", case.tag);
        let by_set = fmpy(
            py,
            dir,
            json!({"tag": tag, "fmu": set_fmu, "runs": [me_run("me", &start)]}),
        );
        assert_eq!(by_set["problems"], json!([]), "{tag}: validate_fmu");
        let by_set: Vec<Vec<f64>> = {
            let cols: Vec<Vec<f64>> = names
                .iter()
                .map(|n| column(&by_set["runs"]["me"], n))
                .collect();
            (0..times.len())
                .map(|i| cols.iter().map(|c| c[i]).collect())
                .collect()
        };
        let same = max_error(&result["runs"]["changed"], &names, &by_set);
        eprintln!("{}: {p} through FMI vs --set {p}={v}: {same:.2e}", case.tag);
        assert!(same < 1e-12, "{}: FMI {p} vs --set: {same:e}", case.tag);
    }
    check_bad(case.tag, &result, &bad);
    me.max(cs)
}

#[test]
fn lumped_models_match_the_interpreter_in_fmpy() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    // A model nobody shipped, outside models/: a double pendulum (state-dependent mass).
    let unseen = dir.path().join("double_pendulum.lag");
    std::fs::write(
        &unseen,
        "model double_pendulum \"two point masses on massless rods\"\n\
         param m1 [kg] \"first mass\"\nparam m2 [kg] \"second mass\"\n\
         param l1 [m] \"first rod\"\nparam l2 [m] \"second rod\"\n\
         param g [m/s^2] \"gravity\"\n\
         coord a [rad] \"first rod from the downward vertical\"\n\
         coord b [rad] \"second rod from the downward vertical\"\n\
         kinetic = 1/2*(m1 + m2)*l1^2*der(a)^2 + 1/2*m2*l2^2*der(b)^2 \
                   + m2*l1*l2*der(a)*der(b)*cos(a - b)\n\
         potential = -(m1 + m2)*g*l1*cos(a) - m2*g*l2*cos(b)\n",
    )
    .unwrap();
    // Without values, the error lists every missing parameter.
    let o = flexdyn_fmu(&[
        unseen.to_str().unwrap(),
        "-o",
        dir.path().join("x.fmu").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("m1, m2, l1, l2, g"), "{err}");
    assert!(!dir.path().join("x.fmu").exists(), "no FMU on error");

    // Another, with a run-time input (an `input`, no constraint): a force on a damped mass.
    let forced = dir.path().join("forced_mass.lag");
    std::fs::write(
        &forced,
        "model forced_mass \"a damped mass on a spring, pushed by a run-time force\"\n\
         param m [kg] \"mass\"\nparam k [N/m] \"stiffness\"\nparam c [N s/m] \"damping\"\n\
         input f [N] \"applied force\"\n\
         coord q [m] \"position\"\n\
         kinetic = 1/2*m*der(q)^2\npotential = 1/2*k*q^2\n\
         force q = f - c*der(q)\n",
    )
    .unwrap();
    let models = repo().join("models");
    // Every shipped lumped model, and the unseen ones.
    let cases = [
        Lumped {
            tag: "spring_pendulum",
            model: models.join("spring_pendulum.lag"),
            set: vec![("m", 1.0), ("k", 40.0), ("l0", 1.0), ("g", 9.81)],
            q0: vec![("r", 1.2), ("theta", 0.6), ("theta_dot", 0.3)],
            stop: 2.0,
            input: None,
            force: None,
            change: Some(("k", 60.0)),
            singular: Some(("m", 0.0, false)),
        },
        Lumped {
            tag: "driven_oscillator",
            model: models.join("driven_oscillator.lag"),
            set: vec![("m", 0.5), ("k", 20.0), ("c", 0.3)],
            q0: vec![("q", 0.05), ("q_dot", -0.2)],
            stop: 2.0,
            // The base: 0.02 m off, moving at 0.1 m/s in Co-Simulation.
            input: Some(("z", 0.02, 0.1)),
            force: None,
            change: Some(("c", 1.5)),
            singular: Some(("m", 0.0, true)),
        },
        Lumped {
            tag: "cart_pendulum",
            model: models.join("cart_pendulum.lag"),
            set: vec![
                ("M", 2.0),
                ("m", 0.5),
                ("l", 0.8),
                ("g", 9.81),
                ("F0", 1.5),
                ("w", 3.0),
            ],
            q0: vec![("x", 0.1), ("theta", 0.7), ("x_dot", -0.1)],
            stop: 2.0,
            input: None,
            force: None,
            change: Some(("w", 5.0)),
            singular: Some(("m", 0.0, false)),
        },
        Lumped {
            tag: "double_pendulum",
            model: unseen.clone(),
            set: vec![
                ("m1", 1.0),
                ("m2", 0.7),
                ("l1", 1.0),
                ("l2", 0.6),
                ("g", 9.81),
            ],
            q0: vec![("a", 0.9), ("b", -0.4), ("b_dot", 0.5)],
            stop: 2.0,
            input: None,
            force: None,
            change: Some(("g", 3.7)),
            singular: Some(("m2", 0.0, false)),
        },
        Lumped {
            tag: "forced_mass",
            model: forced.clone(),
            set: vec![("m", 0.4), ("k", 25.0), ("c", 0.2)],
            q0: vec![("q", 0.01)],
            stop: 2.0,
            input: None,
            force: Some(("f", 0.7)),
            change: None,
            singular: Some(("m", 0.0, true)),
        },
    ];
    for case in &cases {
        check_lumped(&py, dir.path(), case);
    }
}

/// The 3-RPR stage with Timoshenko links and its own drive: deflections match the
/// application's simulation (RKF45 at tight tolerance) to 1e-6 of their peak, as ME and as
/// CS; changing the shear stiffness through FMI changes them as `--set G=…` does.
#[test]
fn stage_3rpr_matches_the_application_in_fmpy() {
    use flexdyn::app::sim::{Settings, simulate};
    use flexdyn::app::{Config, ModelKind, SolverKind};
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("compliant_3rpr.fmu");
    build(&repo().join("models/compliant_3rpr.lag"), &fmu, &[]);
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let mut stiff = cfg.clone();
    stiff.set_value("link.G", 2.67e10).unwrap();
    let kag = stiff.model_params().unwrap()["KAG"];
    let (stop, samples) = (cfg.t_end(), 101);
    let interval = stop / (samples - 1) as f64;
    let w: Vec<String> = ["mid", "l5"]
        .iter()
        .flat_map(|at| (1..=3).map(move |i| format!("w{i}_{at}")))
        .collect();
    let cs_start = json!({"solver.rtol": 1e-10, "solver.atol": 1e-16});
    // The call sequences every FMU must refuse, and a link length the mode shapes refuse
    // when initialization ends.
    let mut bad = bad_sequences("L", None);
    bad.push(Bad {
        name: "negative_length",
        steps: json!([
            ["instantiate", "ModelExchange"],
            ["setup"],
            ["set", "L", -0.1],
            ["enter"],
            ["exit"]
        ]),
        fails_at: 4,
        call: "fmi2ExitInitializationMode",
        says: "initialization failed: mode shapes: invalid link parameter",
    });
    let sequences: serde_json::Map<String, Value> = bad
        .iter()
        .map(|b| (b.name.to_string(), b.steps.clone()))
        .collect();
    let result = fmpy(
        &py,
        dir.path(),
        json!({"tag": "3rpr", "fmu": fmu, "runs": [
            {"name": "me", "fmi_type": "ModelExchange", "stop_time": stop,
             "output_interval": interval, "relative_tolerance": 1e-10,
             "start_values": {}, "outputs": w},
            {"name": "cs", "fmi_type": "CoSimulation", "stop_time": stop,
             "output_interval": interval, "start_values": cs_start, "outputs": w},
            {"name": "stiff", "fmi_type": "ModelExchange", "stop_time": stop,
             "output_interval": interval, "relative_tolerance": 1e-10,
             "start_values": {"KAG": kag}, "outputs": w},
        ], "bad_sequences": sequences}),
    );
    assert_eq!(result["problems"], json!([]), "validate_fmu");
    check_bad("3-RPR", &result, &bad);
    let settings = Settings {
        solver: SolverKind::Rkf45,
        rtol: 1e-11,
        atol: 1e-17,
        t_end: stop,
        samples,
        rho_inf: 0.8,
    };
    for (run, c) in [("me", &cfg), ("cs", &cfg), ("stiff", &stiff)] {
        let truth = simulate(c, &settings).unwrap();
        let columns: Vec<&Vec<f64>> = truth.w_mid.iter().chain(truth.w_l5.iter()).collect();
        for (name, want) in w.iter().zip(columns) {
            let got = column(&result["runs"][run], name);
            let peak = want.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let err = got
                .iter()
                .zip(want)
                .fold(0.0_f64, |m, (g, t)| m.max((g - t).abs()));
            eprintln!(
                "3-RPR {run} {name}: peak {peak:.3e} m, error {:.2e} of peak",
                err / peak
            );
            assert!(peak > 1e-9, "{name}: no deflection");
            assert!(
                err <= 1e-6 * peak,
                "{run} {name}: error {err:e} vs peak {peak:e}"
            );
        }
    }
    let base = column(&result["runs"]["me"], "w1_mid");
    let moved = column(&result["runs"]["stiff"], "w1_mid");
    let peak = base.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let change = base
        .iter()
        .zip(&moved)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        change > 1e-3 * peak,
        "KAG through FMI changed w1_mid by only {change:e}"
    );
}

/// The code block of docs/embedding.md after the marker `<!-- example: LANG -->`.
fn doc_example(doc: &str, lang: &str) -> String {
    let marker = format!("<!-- example: {lang} -->");
    let rest = &doc[doc.find(&marker).expect("marker") + marker.len()..];
    let start = rest.find("```").expect("a code block") + 3;
    let body = &rest[start..];
    let body = &body[body.find('\n').unwrap() + 1..];
    body[..body.find("```").expect("end of block")].to_string()
}

/// The worked example of docs/embedding.md, as written: the shell command builds the FMU,
/// the Python simulates it and prints an energy drift at the solver's tolerance.
#[test]
fn the_documented_example_runs() {
    let Some(py) = python() else { return };
    let doc = std::fs::read_to_string(repo().join("docs/embedding.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_flexdyn"), bin.join("flexdyn")).unwrap();
    std::os::unix::fs::symlink(repo().join("models"), dir.path().join("models")).unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let sh = Command::new("bash")
        .args(["-euc", &doc_example(&doc, "sh")])
        .current_dir(dir.path())
        .env("PATH", &path)
        .output()
        .unwrap();
    assert!(
        sh.status.success(),
        "{}",
        String::from_utf8_lossy(&sh.stderr)
    );
    std::fs::write(dir.path().join("example.py"), doc_example(&doc, "python")).unwrap();
    let run = Command::new(&py)
        .arg("example.py")
        .current_dir(dir.path())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{out}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let drift: f64 = out
        .split("energy drift ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no drift in {out}"));
    assert!(drift < 1e-6, "energy drift {drift:e}:\n{out}");
    assert!(out.contains("CS with k = 60: r(2) = "), "{out}");
}

/// The largest |x| of a column.
fn peak(xs: &[f64]) -> f64 {
    xs.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

/// `--set NAME=VALUE` arguments, each value printed to read back exactly.
fn set_args(values: &[(String, f64)]) -> Vec<String> {
    values
        .iter()
        .flat_map(|(k, v)| ["--set".to_string(), format!("{k}={v:?}")])
        .collect()
}

/// The slider-crank closed chain as a Co-Simulation FMU (Model Exchange refused): driven by
/// a torque ramp that FMPy sets at every communication point (the FMU holds it over the
/// step), from a start where only θ and θ̇ are given (ψ, x and their rates assembled when
/// initialization ends), it matches the runtime's `constrained::simulate` run directly
/// with each interval's torque held, at a tighter tolerance; its constraint residuals and
/// drift outputs stay at rounding; bad call sequences and failed solves are fmi2Error with
/// a message naming the constraint and the time.
#[test]
fn slider_crank_co_simulation_matches_the_runtime_in_fmpy() {
    use flexdyn::models::slider_crank as sc;
    use flexdyn::runtime::constrained;
    use flexdyn::runtime::nalgebra::SVector;
    use flexdyn::runtime::ode::Rkf45Options;
    use flexdyn::runtime::{Prescribed, dynamics::Dynamics};
    use std::f64::consts::FRAC_PI_2;
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let model = repo().join("models/slider_crank.lag");
    let params: Vec<(String, f64)> = [
        ("r", 0.1),
        ("l", 0.35),
        ("m1", 0.8),
        ("m2", 1.3),
        ("m3", 0.6),
        ("g", 9.81),
        ("k", 120.0),
        ("x0", 0.38),
        ("c", 0.05),
    ]
    .iter()
    .map(|(k, v)| (k.to_string(), *v))
    .collect();
    let fmu = dir.path().join("slider_crank.fmu");
    let mut extra = set_args(&params);
    extra.extend(["--free".to_string(), "theta".to_string()]);
    let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
    // Without `--free` the FMU is refused, saying what to name; nothing is written.
    let o = flexdyn_fmu(&[model.to_str().unwrap(), "-o", fmu.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(!o.status.success() && !fmu.exists(), "{err}");
    assert!(
        err.contains("so 1 coordinate(s) are independent: name them with `--free"),
        "{err}"
    );
    build(&model, &fmu, &extra);

    let (stop, h) = (1.0, 0.01);
    let tau = |t: f64| 0.2 + 0.3 * t;
    let (th0, thd0) = (0.3, 6.0);
    let outputs = [
        "theta",
        "psi",
        "x",
        "pin_x",
        "pin_y",
        "lambda_pin_x",
        "lambda_pin_y",
        "constraint_drift",
        "tau",
    ];
    let cs = json!({"name": "cs", "fmi_type": "CoSimulation", "stop_time": stop,
        "output_interval": h,
        // ψ, x: deliberately rough first guesses for the assembly
        "start_values": {"theta": th0, "theta_dot": thd0, "psi": 0.0, "x": 0.5,
                         "solver.rtol": 1e-10, "solver.atol": 1e-12},
        "outputs": outputs,
        "inputs": {"time": [0.0, stop], "tau": [tau(0.0), tau(stop)]}});
    let cs_seq = |rest: Value| {
        let mut steps = vec![json!(["instantiate", "CoSimulation"]), json!(["setup"])];
        steps.extend(rest.as_array().unwrap().iter().cloned());
        Value::Array(steps)
    };
    let sequences = json!({
        "model_exchange": [["instantiate", "ModelExchange"]],
        "step_before_init": [["instantiate", "CoSimulation"], ["step", 0.0, 0.01]],
        "nan_input": cs_seq(json!([["set", "tau", "nan"]])),
        "negative_step": cs_seq(json!([["enter"], ["exit"], ["step", 0.0, -0.01]])),
        // a rod shorter than r sin θ: the chain cannot be assembled
        "no_assembly": cs_seq(json!([["set", "l", 0.05], ["set", "theta", 1.2], ["enter"],
                                     ["exit"]])),
        // r = l with crank and rod upright (θ = ψ = π/2, x = 0): a consistent state where
        // both constraints' rows lose rank (a dead point), so the first step's solve fails
        "dead_point": cs_seq(json!([["set", "l", 0.1], ["set", "theta", FRAC_PI_2],
                                    ["set", "psi", FRAC_PI_2], ["set", "x", 0.0], ["enter"],
                                    ["exit"], ["step", 0.0, 0.01]])),
    });
    let result = fmpy(
        &py,
        dir.path(),
        json!({"tag": "slider_crank", "fmu": fmu, "runs": [cs], "bad_sequences": sequences}),
    );
    assert_eq!(result["problems"], json!([]), "validate_fmu");
    let run = &result["runs"]["cs"];

    // The runtime directly: the same assembly, then one run per communication interval with
    // that interval's torque, at a tighter tolerance.
    let lookup: BTreeMap<String, f64> = params.iter().cloned().collect();
    let params = sc::Params::from_lookup(|n| lookup.get(n).copied()).unwrap();
    let m = sc::Model::with_params(params).unwrap();
    let p = Prescribed::<0>::zero();
    let (mut q, mut qd) = constrained::assemble(
        &m,
        0.0,
        &SVector::<f64, 3>::new(th0, 0.0, 0.5),
        &SVector::<f64, 3>::new(thd0, 0.0, 0.0),
        &p,
        &[0],
        1e-15,
    )
    .unwrap();
    let times = column(run, "time");
    let options = Rkf45Options::with_tolerances(1e-13, 1e-15);
    let mut truth = vec![(q, f64::NAN, f64::NAN)];
    for k in 1..times.len() {
        let held = tau(times[k - 1]);
        let law = move |_: f64, _: &SVector<f64, 3>, _: &SVector<f64, 3>| [held];
        let control = constrained::Control {
            slot: |m: &mut sc::Model| &mut m.inputs,
            law: &law,
        };
        let r = constrained::simulate(
            &m,
            &|_t: f64| Prescribed::<0>::zero(),
            control,
            (times[k - 1], &q, &qd),
            &[times[k]],
            &options,
            1e-15,
        )
        .unwrap();
        (q, qd) = (r.q[0], r.qd[0]);
        truth.push((q, r.lambda[0][0], r.lambda[0][1]));
    }
    let mut worst = [0.0_f64; 3];
    let mut worst_lambda = 0.0_f64;
    for (i, (qt, lx, ly)) in truth.iter().enumerate() {
        for (k, name) in sc::Model::COORDINATES.iter().enumerate() {
            worst[k] = worst[k].max((column(run, name)[i] - qt[k]).abs());
        }
        if i > 0 {
            let got = (
                column(run, "lambda_pin_x")[i],
                column(run, "lambda_pin_y")[i],
            );
            worst_lambda = worst_lambda.max((got.0 - lx).abs().max((got.1 - ly).abs()));
        }
    }
    let drift = peak(&column(run, "constraint_drift"));
    let residual = peak(&column(run, "pin_x")).max(peak(&column(run, "pin_y")));
    let lambda_peak = peak(&column(run, "lambda_pin_x")).max(peak(&column(run, "lambda_pin_y")));
    eprintln!(
        "slider-crank CS vs runtime: θ {:.2e} rad, ψ {:.2e} rad, x {:.2e} m, λ {:.2e} of \
         {lambda_peak:.2e} N; drift before projection ≤ {drift:.2e} m, residuals ≤ \
         {residual:.2e} m",
        worst[0], worst[1], worst[2], worst_lambda
    );
    // θ moves by 0.7 rad, slowing and turning back against the spring: not a trivial run
    let theta = column(run, "theta");
    let swing = theta.iter().fold(f64::NEG_INFINITY, |m, x| m.max(*x)) - theta[0];
    let turns = theta.windows(2).any(|w| w[1] < w[0]);
    assert!(swing > 0.5 && turns, "{theta:?}");
    // the input recorded at a communication point is the one held over the step before it
    let tau50 = column(run, "tau")[50];
    assert!(
        (tau50 - tau(times[49])).abs() < 1e-12,
        "{tau50} {} {}",
        tau(times[49]),
        tau(times[50])
    );
    assert!(worst.iter().all(|&e| e < 1e-8), "{worst:?}");
    assert!(worst_lambda < 1e-7 * lambda_peak, "λ {worst_lambda:e}");
    assert!(drift > 0.0 && drift < 1e-9, "drift {drift:e}");
    assert!(residual < 1e-13, "residual {residual:e}");

    let bad = &result["bad_sequences"];
    let said = |name: &str| -> String {
        bad[name]["messages"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|m| m[1].as_str())
            .collect::<Vec<_>>()
            .join(" | ")
    };
    let me = &bad["model_exchange"];
    assert_eq!(me["failed_at"], json!(0), "{me}");
    assert!(
        said("model_exchange").contains(
            "is a closed chain (constraints pin_x, pin_y): this FMU is Co-Simulation only"
        ),
        "{me}"
    );
    for (name, at, call, says) in [
        (
            "step_before_init",
            1,
            "fmi2DoStep",
            "not allowed in the Instantiated state",
        ),
        ("nan_input", 2, "fmi2SetReal", "`tau` = NaN is not finite"),
        (
            "negative_step",
            4,
            "fmi2DoStep",
            "must be finite and non-negative",
        ),
        (
            "no_assembly",
            5,
            "fmi2ExitInitializationMode",
            "initialization failed: Newton's iteration onto the constraints did not converge at t = 0 s",
        ),
        (
            "dead_point",
            8,
            "fmi2DoStep",
            "fmi2DoStep from t = 0 s: the constraints are redundant or singular at t = 0 s: `pin_y`",
        ),
    ] {
        let got = &bad[name];
        assert_eq!(got["status"], json!(3), "{name}: {got}");
        assert_eq!(got["failed_at"], json!(at), "{name}: {got}");
        assert_eq!(got["call"], json!(call), "{name}: {got}");
        let text = said(name);
        assert!(text.contains(call) && text.contains(says), "{name}: {text}");
        if name == "no_assembly" {
            // the message names the constraint left unsatisfied
            assert!(text.contains("of `pin_"), "{name}: {text}");
        }
        assert_eq!(got["reset"], json!(0), "{name}: fmi2Reset after it");
    }
}

/// The free 3-RPR stage (18 coordinates, 6 loop closures, actuator forces F_i on u_i) as a
/// Co-Simulation FMU: from a platform pose off home (u_i, β_i assembled when
/// initialization ends) under constant actuator forces given as FMI inputs, a short run
/// matches the runtime's `constrained::simulate` of the generated model built with the
/// application's mode shapes (the FMU computes its own from the parameters), coordinates
/// and link deflections to 1e-6 of their peaks; the constraints hold to rounding.
#[test]
fn free_3rpr_co_simulation_matches_the_runtime_in_fmpy() {
    use flexdyn::app::sim;
    use flexdyn::app::{Config, ModelKind};
    use flexdyn::models::compliant_3rpr_free as free;
    use flexdyn::runtime::Prescribed;
    use flexdyn::runtime::basis::recipe::{chain_mode, deflection_shapes};
    use flexdyn::runtime::constrained;
    use flexdyn::runtime::kinematics::StageGeometry;
    use flexdyn::runtime::nalgebra::SVector;
    use flexdyn::runtime::ode::Rkf45Options;
    const N: usize = free::N;
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    // The prescribed model's parameter values, plus the geometry its drive uses.
    let cfg = Config::defaults(ModelKind::TIMOSHENKO).unwrap();
    let mut values: BTreeMap<String, f64> = cfg
        .model_params()
        .unwrap()
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    let angles = StageGeometry::default().joint_angles;
    for (k, x) in [
        ("C1", cfg.get("trajectory.C1")),
        ("C2", cfg.get("trajectory.C2")),
        ("Rb", cfg.get("geometry.Rb")),
        ("thb_1", angles[0]),
        ("thb_2", angles[1]),
        ("thb_3", angles[2]),
    ] {
        values.insert(k.to_string(), x);
    }
    let values: BTreeMap<String, f64> = values
        .into_iter()
        .filter(|(k, _)| free::Params::NAMES.contains(&k.as_str()))
        .collect();
    let free_names: Vec<&str> = free::COORDINATES
        .iter()
        .copied()
        .filter(|c| !c.starts_with("u_") && !c.starts_with("beta_"))
        .collect();
    let fmu = dir.path().join("compliant_3rpr_free.fmu");
    let mut extra = set_args(
        &values
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect::<Vec<_>>(),
    );
    extra.extend(["--free".to_string(), free_names.join(",")]);
    let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
    build(&repo().join("models/compliant_3rpr_free.lag"), &fmu, &extra);

    let (c1, c2) = (values["C1"], values["C2"]);
    // off home by 20 µm, −10 µm and 1 mrad; forces of a few newtons
    let pose = [("xp", c1 + 2e-5), ("yp", c2 - 1e-5), ("thp", 1e-3)];
    let forces = [2.0, -1.0, 1.5];
    let (stop, h) = (2e-4, 2e-5);
    let w: Vec<String> = ["mid", "l5"]
        .iter()
        .flat_map(|at| (1..=3).map(move |i| format!("w{i}_{at}")))
        .collect();
    let mut outputs: Vec<String> = free::COORDINATES.iter().map(|s| s.to_string()).collect();
    outputs.extend(w.iter().cloned());
    outputs.push("constraint_drift".into());
    outputs.extend(free::CONSTRAINTS.iter().map(|s| s.to_string()));
    let mut start = serde_json::Map::new();
    for (k, v) in pose {
        start.insert(k.into(), json!(v));
    }
    start.insert("solver.rtol".into(), json!(1e-10));
    start.insert("solver.atol".into(), json!(1e-16));
    let mut inputs = serde_json::Map::new();
    inputs.insert("time".into(), json!([0.0, stop]));
    for (i, f) in forces.iter().enumerate() {
        inputs.insert(format!("F_{}", i + 1), json!([f, f]));
    }
    let result = fmpy(
        &py,
        dir.path(),
        json!({"tag": "3rpr_free", "fmu": fmu, "runs": [
            {"name": "cs", "fmi_type": "CoSimulation", "stop_time": stop,
             "output_interval": h, "start_values": start, "outputs": outputs,
             "inputs": inputs}]}),
    );
    assert_eq!(result["problems"], json!([]), "validate_fmu");
    let run = &result["runs"]["cs"];

    // The runtime: the generated model with the application's Timoshenko shapes.
    let shapes = sim::basis(&cfg, ModelKind::TIMOSHENKO, 3).unwrap();
    let params = free::Params::from_lookup(|n| values.get(n).copied()).unwrap();
    let integrals = free::Integrals::compute(&params, &shapes).unwrap();
    let model = free::Model::new(params, integrals).unwrap();
    let index = |name: &str| free::COORDINATES.iter().position(|c| *c == name).unwrap();
    let mut q0 = SVector::<f64, N>::zeros();
    for (k, v) in pose {
        q0[index(k)] = v;
    }
    let free_idx: Vec<usize> = free_names.iter().map(|n| index(n)).collect();
    let p = Prescribed::<0>::zero();
    let (q0, qd0) =
        constrained::assemble(&model, 0.0, &q0, &SVector::zeros(), &p, &free_idx, 1e-15).unwrap();
    let law = move |_: f64, _: &SVector<f64, N>, _: &SVector<f64, N>| forces;
    let times = column(run, "time");
    let truth = constrained::simulate(
        &model,
        &|_t: f64| Prescribed::<0>::zero(),
        constrained::Control {
            slot: |m: &mut free::Model| &mut m.inputs,
            law: &law,
        },
        (0.0, &q0, &qd0),
        &times,
        &Rkf45Options::with_tolerances(1e-12, 1e-18),
        1e-15,
    )
    .unwrap();
    let (phi_mid, phi_l5) = deflection_shapes(&shapes, values["L"]);
    let deflection = |q: &SVector<f64, N>, chain: usize, weights: &[f64]| -> f64 {
        free::COORDINATES
            .iter()
            .enumerate()
            .filter_map(|(k, c)| {
                let (i, j) = chain_mode(c)?;
                (i == chain).then(|| q[k] * weights[j - 1])
            })
            .sum()
    };
    // The largest difference over the samples, relative to the reference's peak.
    let relative = |name: &str, got: &[f64], want: &[f64]| -> f64 {
        let scale = peak(want);
        assert!(scale > 0.0, "{name}: nothing moved");
        let err = got
            .iter()
            .zip(want)
            .fold(0.0_f64, |m, (g, t)| m.max((g - t).abs()));
        err / scale
    };
    let mut errors = Vec::new();
    for (k, name) in free::COORDINATES.iter().enumerate() {
        // the motion from the start (the assembled start itself checked apart), so that
        // the home offsets C1, C2 do not hide errors of the motion
        let got = column(run, name);
        assert!(
            (got[0] - truth.q[0][k]).abs() <= 1e-12 * (1.0 + got[0].abs()),
            "{name} at the start: {} vs {}",
            got[0],
            truth.q[0][k]
        );
        let got: Vec<f64> = got.iter().map(|g| g - got[0]).collect();
        let want: Vec<f64> = truth.q.iter().map(|q| q[k] - truth.q[0][k]).collect();
        errors.push((name.to_string(), relative(name, &got, &want)));
    }
    for (n, name) in w.iter().enumerate() {
        let (chain, weights) = (n % 3 + 1, if n < 3 { &phi_mid } else { &phi_l5 });
        let want: Vec<f64> = truth
            .q
            .iter()
            .map(|q| deflection(q, chain, weights))
            .collect();
        errors.push((name.clone(), relative(name, &column(run, name), &want)));
    }
    let worst = errors.iter().fold(0.0_f64, |m, (_, e)| m.max(*e));
    let report: Vec<String> = errors.iter().map(|(n, e)| format!("{n} {e:.1e}")).collect();
    let drift = peak(&column(run, "constraint_drift"));
    let residual = free::CONSTRAINTS
        .iter()
        .map(|c| peak(&column(run, c)))
        .fold(0.0_f64, f64::max);
    eprintln!(
        "free 3-RPR CS vs runtime: worst coordinate or deflection error {worst:.2e} of its \
         peak ({}); w1_mid peak {:.2e} m; drift before projection ≤ {drift:.2e} m, \
         residuals ≤ {residual:.2e} m",
        report.join(", "),
        peak(&column(run, "w1_mid"))
    );
    assert!(worst <= 1e-6, "worst {worst:e}");
    assert!(drift < 1e-12, "drift {drift:e}");
    assert!(residual < 1e-14, "residual {residual:e}");
}
