//! The 3-RPR stage with its rigid motion free (`models/compliant_3rpr_free.lag`): a closed
//! chain of 18 coordinates (u_i, β_i, the platform pose, 3 × 3 link modes) and 6 loop-closure
//! constraints, driven by actuator forces on u_i from the PD + feed-forward tracking
//! controller (`runtime::control::PdTracking`) along trajectory (5.4).
//!
//! Checked against independent truths: the assembled configuration and velocities against the
//! runtime's closed-form inverse kinematics; the generated constraint pieces and the KKT
//! accelerations against the interpreter at consistent states; along the paper's 1 ms run, the
//! constraint drift, and the energy balance (the work of the inputs, integrated from their
//! power, against the change of T + V; the model has no damping); and, as the feedback gains
//! grow, the link deflection against the prescribed-motion model `compliant_3rpr`, which the
//! free model must approach when it follows the inverse kinematics exactly.

use flexdyn::app::sim::{self, Settings};
use flexdyn::app::{Config, ModelKind, SolverKind};
use flexdyn::models::compliant_3rpr_free as free;
use flexdyn::runtime::Prescribed;
use flexdyn::runtime::basis::Basis;
use flexdyn::runtime::constrained::{self, Control, Run};
use flexdyn::runtime::control::{PdGains, PdTracking};
use flexdyn::runtime::kinematics::{PlatformMotion, Pose, StageGeometry};
use flexdyn::runtime::nalgebra::SVector;
use flexdyn::runtime::ode::Rkf45Options;
use flexdyn::runtime::trajectory::{Drive, Paper54, Trajectory};

const N: usize = free::N;

/// The default configuration of `compliant_3rpr` (Tables 1 and 2, the geometry, (5.4)).
fn config() -> Config {
    Config::defaults(ModelKind::TIMOSHENKO).expect("default configuration")
}

/// The parameter values of the free model from the configuration: the prescribed model's,
/// plus the geometry the drive uses.
fn values(cfg: &Config) -> std::collections::BTreeMap<&'static str, f64> {
    let mut v = cfg.model_params().expect("parameters");
    let angles = StageGeometry::default().joint_angles;
    for (k, x) in [
        ("C1", cfg.get("trajectory.C1")),
        ("C2", cfg.get("trajectory.C2")),
        ("Rb", cfg.get("geometry.Rb")),
        ("thb_1", angles[0]),
        ("thb_2", angles[1]),
        ("thb_3", angles[2]),
    ] {
        v.insert(k, x);
    }
    v
}

/// The free model, its basis and the drive of the default configuration.
fn setup() -> (free::Model, Basis, Drive<Paper54>) {
    let cfg = config();
    let shapes = sim::basis(&cfg, ModelKind::TIMOSHENKO, 3).expect("basis");
    let v = values(&cfg);
    let params = free::Params::from_lookup(|n| v.get(n).copied()).expect("params");
    let integrals = free::Integrals::compute(&params, &shapes).expect("integrals");
    let model = free::Model::new(params, integrals).expect("model");
    let drive = sim::drive(&cfg).expect("drive");
    (model, shapes, drive)
}

fn index(name: &str) -> usize {
    free::COORDINATES
        .iter()
        .position(|c| *c == name)
        .unwrap_or_else(|| panic!("no coordinate {name}"))
}

/// The pose and its rate, and the modes, are free; u_i, β_i are solved for.
fn free_coordinates() -> Vec<usize> {
    (0..N)
        .filter(|&k| {
            !free::COORDINATES[k].starts_with("u_") && !free::COORDINATES[k].starts_with("beta_")
        })
        .collect()
}

/// A state with the platform at `motion` (pose and rate), the legs guessed at rest.
fn guess(motion: &PlatformMotion) -> (SVector<f64, N>, SVector<f64, N>) {
    let (mut q, mut qd) = (SVector::zeros(), SVector::zeros());
    for (name, x, v) in [
        ("xp", motion.pose.x, motion.rate.x),
        ("yp", motion.pose.y, motion.rate.y),
        ("thp", motion.pose.theta, motion.rate.theta),
    ] {
        q[index(name)] = x;
        qd[index(name)] = v;
    }
    (q, qd)
}

#[test]
fn assembly_at_home_and_off_home_is_the_inverse_kinematics() {
    let (model, _, drive) = setup();
    let p = Prescribed::<0>::zero();
    let ik = drive.kinematics();
    let home = PlatformMotion::at_rest(ik.geometry().home());
    let off = PlatformMotion {
        pose: Pose::new(0.039 + 1.5e-4, 0.041 - 0.7e-4, 2e-3),
        rate: Pose::new(0.3, -0.2, 4.0),
        accel: Pose::default(),
    };
    for (what, motion) in [("home", home), ("off home", off)] {
        let (q0, qd0) = guess(&motion);
        let (q, qd) = constrained::assemble(&model, 0.0, &q0, &qd0, &p, &free_coordinates(), 1e-15)
            .expect("assemble");
        let chains = ik.solve(&motion).expect("inverse kinematics");
        let (mut dq, mut dv) = (0.0_f64, 0.0_f64);
        for (i, c) in chains.iter().enumerate() {
            let (u, b) = (
                index(&format!("u_{}", i + 1)),
                index(&format!("beta_{}", i + 1)),
            );
            dq = dq
                .max((q[u] - c.u).abs())
                .max((q[b] - c.beta).abs() * 0.064);
            dv = dv
                .max((qd[u] - c.u_dot).abs())
                .max((qd[b] - c.beta_dot).abs() * 0.064);
        }
        println!("{what}: assembled u, β vs inverse kinematics: {dq:e} m, rates {dv:e} m/s");
        assert!(dq < 1e-14, "{what}: positions differ by {dq:e} m");
        assert!(dv < 1e-12, "{what}: rates differ by {dv:e} m/s");
        constrained::check_consistent(&model, 0.0, &q, &qd, &p, 1e-13).expect("consistent");
        if what == "home" {
            // home at rest is the springs' equilibrium: nothing moves without inputs
            assert!(q.iter().zip(&q0).all(|(a, b)| (a - b).abs() < 1e-15), "{q}");
            let s = constrained::accelerations(&model, 0.0, &q, &qd, &p).expect("solve");
            assert!(s.qdd.amax() < 1e-9 && s.lambda.amax() < 1e-9, "{}", s.qdd);
        }
    }
}

/// The generated constraint pieces, right-hand side with the inputs and the runtime's Schur
/// solution against the interpreter (full-pivot LU on the KKT system) at consistent states.
#[test]
fn generated_code_and_runtime_match_the_interpreter_at_consistent_states() {
    let (mut model, _, drive) = setup();
    let path = format!(
        "{}/models/compliant_3rpr_free.lag",
        env!("CARGO_MANIFEST_DIR")
    );
    let source = std::fs::read_to_string(&path).expect("model file");
    let d = flexdyn_codegen::derive(
        "models/compliant_3rpr_free.lag",
        &source,
        &Default::default(),
    )
    .unwrap_or_else(|f| panic!("{f}"));
    let cfg = config();
    let p = Prescribed::<0>::zero();
    for (k, t) in [0.1e-3, 0.35e-3, 0.6e-3, 0.9e-3].into_iter().enumerate() {
        let motion = drive.trajectory().motion(t);
        let (mut q0, mut qd0) = guess(&motion);
        // some link deflection and rate, so the modal terms are exercised
        for (n, name) in free::COORDINATES.iter().enumerate() {
            if name.starts_with("delta_") {
                q0[n] = 1e-7 * (n as f64 - 11.0 + k as f64);
                qd0[n] = 1e-3 * (7.0 - n as f64);
            }
        }
        let (q, qd) = constrained::assemble(&model, t, &q0, &qd0, &p, &free_coordinates(), 1e-15)
            .expect("assemble");
        let forces = [120.0 * k as f64 - 50.0, 30.0, -75.0];
        model.inputs = forces;
        let mut values: std::collections::BTreeMap<String, f64> = values(&cfg)
            .into_iter()
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        for name in free::Integrals::NAMES {
            values.insert(
                name.to_string(),
                model.integrals.get(name).expect("integral"),
            );
        }
        for (i, f) in forces.iter().enumerate() {
            values.insert(format!("F_{}", i + 1), *f);
        }
        values.insert("t".into(), t);
        for n in 0..N {
            values.insert(free::COORDINATES[n].to_string(), q[n]);
            values.insert(format!("{}_dot", free::COORDINATES[n]), qd[n]);
        }
        let ev = flexdyn_codegen::evaluate(&d, &values).expect("interpreter");
        let c = ev.constraints.as_ref().expect("constraint pieces");
        let close = |what: &str, a: &[f64], b: &[f64], tol: f64| {
            let scale = b.iter().fold(0.0_f64, |s, x| s.max(x.abs())).max(1e-300);
            let err = a
                .iter()
                .zip(b)
                .fold(0.0_f64, |e, (x, y)| e.max((x - y).abs()));
            assert!(err <= tol * scale, "{what}: {err:e} of {scale:e}");
        };
        let g = model.constraint_jacobian(t, &q);
        close("G", g.as_slice(), c.jacobian.as_slice(), 1e-13);
        close(
            "γ",
            model.constraint_gamma(t, &q, &qd).as_slice(),
            c.gamma.as_slice(),
            1e-12,
        );
        close(
            "f",
            model.rhs(t, &q, &qd).as_slice(),
            ev.rhs.as_slice(),
            1e-12,
        );
        let s = constrained::accelerations(&model, t, &q, &qd, &p).expect("solve");
        close("q̈", s.qdd.as_slice(), ev.qddot.as_slice(), 1e-8);
        close("λ", s.lambda.as_slice(), c.lambda.as_slice(), 1e-8);
    }
}

/// The base gains: k_p = k_x (the loop doubles the hinge's axial stiffness), k_d critical
/// about the actuated coordinate's own mass m_u = ρ0 Lf + ρ1 L; feed-forward k_x u* + m_u ü*.
fn base_gains(model: &free::Model) -> PdGains {
    let pr = &model.params;
    let m_u = pr.rho0 * pr.Lf + pr.rho1 * pr.L;
    PdGains {
        kp: pr.kx,
        kd: 2.0 * (pr.kx * m_u).sqrt(),
        k_ff: pr.kx,
        m_ff: m_u,
    }
}

/// The paper's 1 ms of (5.4) under the tracking controller, from the home pose at rest.
fn tracked(
    model: &free::Model,
    drive: &Drive<Paper54>,
    gains: PdGains,
    times: &[f64],
    (rtol, atol): (f64, f64),
) -> Run<N, { free::C }, { free::NI }> {
    let law = PdTracking::new(drive, &free::COORDINATES, gains).expect("controller");
    let p = Prescribed::<0>::zero();
    let (q0, qd0) = guess(&drive.trajectory().motion(0.0));
    let (q0, qd0) = constrained::assemble(model, 0.0, &q0, &qd0, &p, &free_coordinates(), 1e-15)
        .expect("assemble");
    constrained::simulate(
        model,
        &|_t: f64| Prescribed::<0>::zero(),
        Control {
            slot: |m: &mut free::Model| &mut m.inputs,
            law: &law,
        },
        (0.0, &q0, &qd0),
        times,
        &Rkf45Options::with_tolerances(rtol, atol),
        1e-15,
    )
    .expect("tracked run")
}

fn times(samples: usize, t_end: f64) -> Vec<f64> {
    (0..samples)
        .map(|k| t_end * k as f64 / (samples - 1) as f64)
        .collect()
}

#[test]
fn tracking_along_5_4_keeps_the_constraints_and_balances_the_energy() {
    let (model, _, drive) = setup();
    let tf = drive.trajectory().t_f;
    let ts = times(201, tf);
    let run = tracked(&model, &drive, base_gains(&model), &ts, (1e-9, 1e-15));
    // energy balance: T + V − E0 = work of the inputs (no damping in the model)
    let energy = |k: usize| {
        let (t, v) = model.energy(ts[k], &run.q[k], &run.qd[k]);
        (t, v)
    };
    let (t0, v0) = energy(0);
    let e0 = t0 + v0;
    let scale = (0..ts.len())
        .map(|k| {
            let (t, v) = energy(k);
            t.abs() + v.abs()
        })
        .fold(0.0, f64::max);
    let mut worst = 0.0_f64;
    for k in 0..ts.len() {
        let (t, v) = energy(k);
        worst = worst.max((t + v - e0 - run.work[k]).abs() / scale);
    }
    // tracking: the platform along (5.4)
    let end = drive.trajectory().end();
    let last = run.q.last().expect("states");
    let track = (0..ts.len())
        .map(|k| {
            let m = drive.trajectory().motion(ts[k]);
            (run.q[k][index("xp")] - m.pose.x)
                .abs()
                .max((run.q[k][index("yp")] - m.pose.y).abs())
        })
        .fold(0.0, f64::max);
    println!(
        "base gains: drift before projection {:e} m; energy balance {worst:e} of max(|T| + |V|) = {scale:e} J; work at the end {:e} J; platform tracking error {track:e} m; {} evaluations",
        run.max_drift,
        run.work.last().copied().unwrap_or_default(),
        run.stats.evaluations
    );
    assert!(run.max_drift <= 1e-12, "drift {:e} m", run.max_drift);
    assert!(worst <= 1e-9, "energy balance {worst:e}");
    // the run did something: the platform moved its 0.2 mm and the inputs did work
    assert!(
        (last[index("xp")] - end.x).abs() < 0.05 * 2e-4,
        "xp = {}",
        last[index("xp")]
    );
    assert!(
        scale > 1e-3 && track < 0.05 * 2e-4,
        "{scale:e} J, {track:e} m"
    );
}

/// Largest |W_i(L/2)| difference between a free run and the prescribed model's run, over the
/// chains and the output times, relative to the prescribed model's peak.
fn deflection_difference(free_run: &Run<N, { free::C }, { free::NI }>, presc: &sim::Run) -> f64 {
    let mut worst = 0.0_f64;
    let mut peak = 0.0_f64;
    for i in 0..3 {
        for (k, w) in presc.w_mid[i].iter().enumerate() {
            let wf: f64 = (0..presc.phi_mid.len())
                .map(|j| {
                    free_run.q[k][index(&format!("delta_{}_{}", i + 1, j + 1))] * presc.phi_mid[j]
                })
                .sum();
            worst = worst.max((wf - w).abs());
            peak = peak.max(w.abs());
        }
    }
    worst / peak
}

#[test]
fn stiff_tracking_approaches_the_prescribed_models_deflection() {
    let (model, _, drive) = setup();
    let cfg = config();
    let samples = 101;
    let presc = sim::simulate(
        &cfg,
        &Settings {
            solver: SolverKind::Rkf45,
            rtol: 1e-10,
            atol: 1e-18,
            t_end: cfg.t_end(),
            samples,
            rho_inf: 0.8,
        },
    )
    .expect("prescribed run");
    let peak = presc.max_w_mid().into_iter().fold(0.0, f64::max);
    assert!(peak > 1e-9, "the prescribed links deflect: {peak:e} m");
    let base = base_gains(&model);
    let factors = [1.0, 10.0, 100.0, 1000.0];
    // the four runs are independent: one thread each
    let runs: Vec<_> = std::thread::scope(|scope| {
        let jobs: Vec<_> = factors
            .iter()
            .map(|&factor| {
                let (model, drive, times) = (&model, &drive, &presc.times);
                // rtol 1e-7: the integration error (~1e-7 of the peak) is far below the
                // differences measured, and the stiff loops' steps stay near the stability
                // limit
                scope.spawn(move || {
                    tracked(model, drive, base.stiffened(factor), times, (1e-7, 1e-13))
                })
            })
            .collect();
        jobs.into_iter()
            .map(|j| j.join().expect("a tracked run"))
            .collect()
    });
    let mut table = Vec::new();
    for (&factor, run) in factors.iter().zip(&runs) {
        let d = deflection_difference(run, &presc);
        println!(
            "gains x{factor:>6}: kp = {:.3e} N/m, kd = {:.3e} N s/m: W(L/2) differs from the prescribed model's by {d:.3e} of its peak {peak:.3e} m ({} evaluations)",
            base.stiffened(factor).kp,
            base.stiffened(factor).kd,
            run.stats.evaluations
        );
        table.push((factor, d));
    }
    // Measured (rtol 1e-7): 1.74e-2, 3.15e-3, 3.44e-4, 3.28e-5 of the peak: shrinking at
    // every step, and from ×10 on first order in 1/k_p (the rigid motion's tracking error
    // falls as 1/k_p, and the links feel the rigid motion through β̈, β̇² and u).
    for w in table.windows(2) {
        assert!(
            w[1].1 < w[0].1,
            "the difference must shrink as the gains grow: {table:?}"
        );
    }
    for w in table.windows(2).skip(1) {
        assert!(w[1].1 < w[0].1 / 5.0, "not first order in 1/k_p: {table:?}");
    }
    let last = table.last().map_or(f64::INFINITY, |r| r.1);
    assert!(
        last < 1e-4,
        "at x1000 the deflections agree to 1e-4 of the peak: {table:?}"
    );
}

#[test]
fn bad_controller_settings_and_failing_laws_are_clear_errors() {
    use flexdyn::runtime::constrained::ConstraintError;
    use flexdyn::runtime::control::ControlError;
    let (mut model, _, drive) = setup();
    let gains = base_gains(&model);
    let bad = PdGains { kp: -1.0, ..gains };
    match PdTracking::new(&drive, &free::COORDINATES, bad) {
        Err(e @ ControlError::InvalidParameter { name: "kp", .. }) => {
            assert!(e.to_string().contains("kp = -1"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    let names = ["xp", "yp", "u_2", "u_3"];
    match PdTracking::new(&drive, &names, gains) {
        Err(e @ ControlError::MissingCoordinate { .. }) => {
            assert!(e.to_string().contains("`u_1`"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // a law that fails (NaN) is a typed error at its time, not a panic or a NaN state
    let p = Prescribed::<0>::zero();
    let (q, qd) = guess(&drive.trajectory().motion(0.0));
    let nan = |_t: f64, _q: &SVector<f64, N>, _qd: &SVector<f64, N>| [f64::NAN, 0.0, 0.0];
    let control = Control {
        slot: |m: &mut free::Model| &mut m.inputs,
        law: &nan,
    };
    match constrained::controlled(&mut model, control, 2e-4, &q, &qd, &p) {
        Err(ConstraintError::Dynamics(e)) => {
            let text = e.to_string();
            assert!(
                text.contains("input") && text.contains("t = 0.0002 s"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
}
