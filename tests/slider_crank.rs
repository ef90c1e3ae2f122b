//! The slider-crank (`models/slider_crank.lag`), a closed chain in the redundant coordinates
//! (θ, ψ, x) with two loop-closure constraints, against an independent reference: the same
//! mechanism in its one minimal coordinate θ, with the closed-form kinematics
//! ψ = asin(r sin θ / l), x = r cos θ + l cos ψ and Lagrange's equation in θ written out by
//! hand below (no generator, no constraint solver), integrated by Dop853.
//!
//! Checked: the KKT accelerations and the slider's pin force at random states; consistent
//! initial conditions from θ alone; a run by RKF45 with projection against the reference
//! trajectory, with the energy balance (work of the input torque = change of T + V,
//! undamped) and the constraint drift.

use flexdyn::models::slider_crank as sc;
use flexdyn::runtime::Prescribed;
use flexdyn::runtime::constrained::{self, ConstraintError, Constraints};
use flexdyn::runtime::nalgebra::SVector;
use flexdyn::runtime::ode::Rkf45Options;

/// The parameters, with the reference's copy of them.
#[derive(Clone, Copy)]
struct Mech {
    r: f64,
    l: f64,
    m1: f64,
    m2: f64,
    m3: f64,
    g: f64,
    k: f64,
    x0: f64,
    c: f64,
}

const MECH: Mech = Mech {
    r: 0.1,
    l: 0.35,
    m1: 0.8,
    m2: 1.3,
    m3: 0.6,
    g: 9.81,
    k: 120.0,
    x0: 0.38,
    c: 0.0,
};

fn model(m: Mech, tau: f64) -> sc::Model {
    let params = sc::Params::from_lookup(|n| {
        Some(match n {
            "r" => m.r,
            "l" => m.l,
            "m1" => m.m1,
            "m2" => m.m2,
            "m3" => m.m3,
            "g" => m.g,
            "k" => m.k,
            "x0" => m.x0,
            "c" => m.c,
            _ => return None,
        })
    })
    .expect("params");
    let mut model = sc::Model::with_params(params).expect("model");
    model.inputs[0] = tau;
    model
}

/// The closed-form kinematics at θ: ψ, x and the derivatives with respect to θ of ψ, x and
/// of the rod's midpoint (cx, cy).
struct Kin {
    psi: f64,
    x: f64,
    psi1: f64,
    psi2: f64,
    x1: f64,
    x2: f64,
    cx1: f64,
    cx2: f64,
    cy: f64,
    cy1: f64,
    cy2: f64,
}

impl Mech {
    fn kin(&self, th: f64) -> Kin {
        let (r, l) = (self.r, self.l);
        let psi = (r * th.sin() / l).asin();
        let (sp, cp) = psi.sin_cos();
        // l sin ψ = r sin θ, differentiated once and twice in θ
        let psi1 = r * th.cos() / (l * cp);
        let psi2 = (-r * th.sin() + l * sp * psi1 * psi1) / (l * cp);
        let x = r * th.cos() + l * cp;
        let x1 = -r * th.sin() - l * sp * psi1;
        let x2 = -r * th.cos() - l * (cp * psi1 * psi1 + sp * psi2);
        let cx1 = -r * th.sin() - l / 2.0 * sp * psi1;
        let cx2 = -r * th.cos() - l / 2.0 * (cp * psi1 * psi1 + sp * psi2);
        let cy = r * th.sin() - l / 2.0 * sp;
        let cy1 = r * th.cos() - l / 2.0 * cp * psi1;
        let cy2 = -r * th.sin() - l / 2.0 * (-sp * psi1 * psi1 + cp * psi2);
        Kin {
            psi,
            x,
            psi1,
            psi2,
            x1,
            x2,
            cx1,
            cx2,
            cy,
            cy1,
            cy2,
        }
    }

    /// θ̈ from `m(θ) θ̈ + ½ m'(θ) θ̇² + V'(θ) = τ − c x'² θ̇`, with
    /// `m = J1 + m2 (cx'² + cy'²) + Jc ψ'² + m3 x'²`.
    fn theta_dd(&self, th: f64, thd: f64, tau: f64) -> f64 {
        let k = self.kin(th);
        let j1 = self.m1 * self.r * self.r / 3.0;
        let jc = self.m2 * self.l * self.l / 12.0;
        let meff = j1
            + self.m2 * (k.cx1 * k.cx1 + k.cy1 * k.cy1)
            + jc * k.psi1 * k.psi1
            + self.m3 * k.x1 * k.x1;
        let half_dm = self.m2 * (k.cx1 * k.cx2 + k.cy1 * k.cy2)
            + jc * k.psi1 * k.psi2
            + self.m3 * k.x1 * k.x2;
        let dv = self.m1 * self.g * self.r / 2.0 * th.cos()
            + self.m2 * self.g * k.cy1
            + self.k * (k.x - self.x0) * k.x1;
        (tau - self.c * k.x1 * k.x1 * thd - half_dm * thd * thd - dv) / meff
    }

    /// The consistent state of the redundant model at (θ, θ̇).
    fn state(&self, th: f64, thd: f64) -> (SVector<f64, 3>, SVector<f64, 3>) {
        let k = self.kin(th);
        (
            SVector::<f64, 3>::new(th, k.psi, k.x),
            SVector::<f64, 3>::new(thd, k.psi1 * thd, k.x1 * thd),
        )
    }

    /// T + V of the minimal model.
    fn energy(&self, th: f64, thd: f64) -> f64 {
        let k = self.kin(th);
        let j1 = self.m1 * self.r * self.r / 3.0;
        let jc = self.m2 * self.l * self.l / 12.0;
        let meff = j1
            + self.m2 * (k.cx1 * k.cx1 + k.cy1 * k.cy1)
            + jc * k.psi1 * k.psi1
            + self.m3 * k.x1 * k.x1;
        0.5 * meff * thd * thd
            + self.m1 * self.g * self.r / 2.0 * th.sin()
            + self.m2 * self.g * k.cy
            + 0.5 * self.k * (k.x - self.x0).powi(2)
    }
}

/// A small deterministic generator (xorshift), so the states are the same on every run.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

#[test]
fn kkt_accelerations_and_pin_force_match_the_minimal_coordinate_equation() {
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let p = Prescribed::<0>::zero();
    let mut worst = 0.0_f64;
    for _ in 0..200 {
        let mech = Mech {
            c: rng.uniform(0.0, 2.0),
            ..MECH
        };
        let tau = rng.uniform(-3.0, 3.0);
        let (th, thd) = (
            rng.uniform(0.0, std::f64::consts::TAU),
            rng.uniform(-20.0, 20.0),
        );
        let m = model(mech, tau);
        let (q, qd) = mech.state(th, thd);
        let s = constrained::accelerations(&m, 0.0, &q, &qd, &p).expect("solve");
        let k = mech.kin(th);
        let thdd = mech.theta_dd(th, thd, tau);
        let want = SVector::<f64, 3>::new(
            thdd,
            k.psi2 * thd * thd + k.psi1 * thdd,
            k.x2 * thd * thd + k.x1 * thdd,
        );
        let scale = want.amax().max(1.0);
        let err = (s.qdd - want).amax() / scale;
        worst = worst.max(err);
        assert!(err < 1e-10, "q̈ {:?} vs {want:?} at θ = {th}", s.qdd);
        // The slider's own equation: m3 ẍ = −k (x − x0) − c ẋ + λ_x (G's x column is (−1, 0)).
        let lx = mech.m3 * want[2] + mech.k * (k.x - mech.x0) + mech.c * qd[2];
        assert!(
            (s.lambda[0] - lx).abs() <= 1e-9 * lx.abs().max(1.0),
            "λ_pin_x {} vs {lx}",
            s.lambda[0]
        );
        // and the state is consistent to rounding
        constrained::check_consistent(&m, 0.0, &q, &qd, &p, 1e-12).expect("consistent");
    }
    println!("largest relative error of q̈: {worst:e}");
}

/// The generated constraint pieces, right-hand side (with the input) and the runtime's Schur
/// solution against the interpreter (the symbolic DAG walked, the KKT system by full-pivot
/// LU) at random consistent states.
#[test]
fn generated_code_and_runtime_match_the_interpreter() {
    let path = format!("{}/models/slider_crank.lag", env!("CARGO_MANIFEST_DIR"));
    let source = std::fs::read_to_string(&path).expect("model file");
    let d = flexdyn_codegen::derive("models/slider_crank.lag", &source, &Default::default())
        .unwrap_or_else(|f| panic!("{f}"));
    let mut rng = Rng(0x0dd_ba11);
    let p = Prescribed::<0>::zero();
    for _ in 0..50 {
        let mech = Mech {
            c: rng.uniform(0.0, 2.0),
            ..MECH
        };
        let tau = rng.uniform(-3.0, 3.0);
        let m = model(mech, tau);
        let (q, qd) = mech.state(rng.uniform(-4.0, 4.0), rng.uniform(-10.0, 10.0));
        let mut values = std::collections::BTreeMap::new();
        for (n, v) in [
            ("r", mech.r),
            ("l", mech.l),
            ("m1", mech.m1),
            ("m2", mech.m2),
            ("m3", mech.m3),
            ("g", mech.g),
            ("k", mech.k),
            ("x0", mech.x0),
            ("c", mech.c),
            ("tau", tau),
            ("t", 0.0),
        ] {
            values.insert(n.to_string(), v);
        }
        for k in 0..3 {
            values.insert(sc::COORDINATES[k].to_string(), q[k]);
            values.insert(format!("{}_dot", sc::COORDINATES[k]), qd[k]);
        }
        let ev = flexdyn_codegen::evaluate(&d, &values).expect("interpreter");
        let c = ev.constraints.as_ref().expect("constraint pieces");
        let close = |what: &str, a: &[f64], b: &[f64], tol: f64| {
            let scale = b.iter().fold(1.0_f64, |s, x| s.max(x.abs()));
            let err = a
                .iter()
                .zip(b)
                .fold(0.0_f64, |e, (x, y)| e.max((x - y).abs()));
            assert!(err <= tol * scale, "{what}: {a:?} vs {b:?}");
        };
        let g = m.constraint_jacobian(0.0, &q);
        // the interpreter's matrices are column-major like nalgebra's
        close("G", g.as_slice(), c.jacobian.as_slice(), 1e-13);
        close(
            "φ",
            m.constraint_residual(0.0, &q).as_slice(),
            c.phi.as_slice(),
            1e-13,
        );
        close(
            "γ",
            m.constraint_gamma(0.0, &q, &qd).as_slice(),
            c.gamma.as_slice(),
            1e-13,
        );
        close(
            "ν",
            m.constraint_velocity_rhs(0.0, &q).as_slice(),
            c.velocity_rhs.as_slice(),
            1e-13,
        );
        close(
            "f",
            m.rhs(0.0, &q, &qd).as_slice(),
            ev.rhs.as_slice(),
            1e-13,
        );
        let s = constrained::accelerations(&m, 0.0, &q, &qd, &p).expect("solve");
        close("q̈", s.qdd.as_slice(), ev.qddot.as_slice(), 1e-10);
        close("λ", s.lambda.as_slice(), c.lambda.as_slice(), 1e-10);
    }
    // and the interpreter refuses an inconsistent state by the constraint's name
    let mut values: std::collections::BTreeMap<String, f64> = [
        ("r", 0.1),
        ("l", 0.35),
        ("m1", 1.0),
        ("m2", 1.0),
        ("m3", 1.0),
        ("g", 9.81),
        ("k", 1.0),
        ("x0", 0.4),
        ("c", 0.0),
        ("tau", 0.0),
        ("t", 0.0),
    ]
    .into_iter()
    .map(|(n, v)| (n.to_string(), v))
    .collect();
    let (q, _) = MECH.state(1.0, 0.0);
    for k in 0..3 {
        values.insert(sc::COORDINATES[k].to_string(), q[k]);
        values.insert(format!("{}_dot", sc::COORDINATES[k]), 0.0);
    }
    values.insert("psi".into(), q[1] + 1e-6);
    let err = flexdyn_codegen::evaluate(&d, &values).expect_err("inconsistent");
    assert!(err.to_string().contains("`pin_x`"), "{err}");
}

#[test]
fn inconsistent_states_and_redundant_constraints_are_refused_by_name() {
    let m = model(MECH, 0.0);
    let p = Prescribed::<0>::zero();
    let (mut q, qd) = MECH.state(0.7, 1.0);
    q[2] += 1e-6;
    match constrained::check_consistent(&m, 0.0, &q, &qd, &p, 1e-9) {
        Err(ConstraintError::Violated { constraint, .. }) => assert_eq!(constraint, "pin_x"),
        other => panic!("{other:?}"),
    }
    // The dead point l = r: at θ = π/2 the rod stands vertical, cos ψ = 0 and G loses rank.
    let dead = model(Mech { l: MECH.r, ..MECH }, 0.0);
    let q = SVector::<f64, 3>::new(
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_2,
        0.0,
    );
    let g = dead.constraint_jacobian(0.0, &q);
    assert!(g[(1, 0)].abs() < 1e-15 && g[(1, 1)].abs() < 1e-15, "{g}");
    match constrained::accelerations(&dead, 2.5, &q, &SVector::zeros(), &p) {
        Err(ConstraintError::Redundant { t, constraint, .. }) => {
            assert_eq!((t, constraint.as_str()), (2.5, "pin_y"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn assembly_from_the_crank_angle_finds_the_closed_form_configuration() {
    let m = model(MECH, 0.0);
    let p = Prescribed::<0>::zero();
    let (th, thd) = (2.1, -3.0);
    let guess_q = SVector::<f64, 3>::new(th, 0.0, MECH.l + MECH.r);
    let guess_qd = SVector::<f64, 3>::new(thd, 0.0, 0.0);
    let (q, qd) =
        constrained::assemble(&m, 0.0, &guess_q, &guess_qd, &p, &[0], 1e-14).expect("assemble");
    let (wq, wqd) = MECH.state(th, thd);
    assert!((q - wq).amax() < 1e-13, "{q} vs {wq}");
    assert!((qd - wqd).amax() < 1e-12, "{qd} vs {wqd}");
    // one free coordinate, not two
    assert!(matches!(
        constrained::assemble(&m, 0.0, &guess_q, &guess_qd, &p, &[0, 1], 1e-14),
        Err(ConstraintError::FreeCount {
            given: 2,
            n: 3,
            c: 2,
            ..
        })
    ));
}

/// The reference: θ'' of the minimal model by Dop853 (on the autonomous form, as the
/// runtime's adapter does for ode_solvers 0.6.2).
struct Minimal {
    mech: Mech,
    tau: f64,
}

impl ode_solvers::System<f64, flexdyn::runtime::nalgebra::Vector3<f64>> for Minimal {
    fn system(
        &self,
        _x: f64,
        y: &flexdyn::runtime::nalgebra::Vector3<f64>,
        dy: &mut flexdyn::runtime::nalgebra::Vector3<f64>,
    ) {
        dy[0] = y[1];
        dy[1] = self.mech.theta_dd(y[0], y[1], self.tau);
        dy[2] = 1.0;
    }
}

#[test]
fn a_driven_run_matches_the_minimal_model_conserves_energy_and_does_not_drift() {
    let tau = 0.4;
    let m = model(MECH, tau);
    let p = Prescribed::<0>::zero();
    let (th0, thd0) = (0.3, 6.0);
    let (q0, qd0) = constrained::assemble(
        &m,
        0.0,
        &SVector::<f64, 3>::new(th0, 0.0, MECH.l + MECH.r),
        &SVector::<f64, 3>::new(thd0, 0.0, 0.0),
        &p,
        &[0],
        1e-14,
    )
    .expect("assemble");
    let dt = 1e-3;
    let times: Vec<f64> = (1..=2000).map(|i| i as f64 * dt).collect();
    let options = Rkf45Options::with_tolerances(1e-12, 1e-13);
    // the constant torque as a law of (t, q, q̇); the run integrates its work too
    let torque = |_t: f64, _q: &SVector<f64, 3>, _qd: &SVector<f64, 3>| [tau];
    let run = constrained::simulate(
        &m,
        &|_t: f64| Prescribed::<0>::zero(),
        constrained::Control {
            slot: |m: &mut sc::Model| &mut m.inputs,
            law: &torque,
        },
        (0.0, &q0, &qd0),
        &times,
        &options,
        1e-14,
    )
    .expect("run");

    let mut reference = ode_solvers::Dop853::new(
        Minimal { mech: MECH, tau },
        0.0,
        2.0,
        dt,
        flexdyn::runtime::nalgebra::Vector3::new(th0, thd0, 0.0),
        1e-13,
        1e-14,
    );
    reference.integrate().expect("reference");
    let (rt, ry) = (reference.x_out(), reference.y_out());

    let e0 = {
        let (t, v) = m.energy(0.0, &q0, &qd0);
        t + v
    };
    assert!((e0 - MECH.energy(th0, thd0)).abs() < 1e-12 * e0.abs());
    let (mut worst_theta, mut worst_energy, mut worst_work) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (i, &t) in run.times.iter().enumerate() {
        let j = rt
            .iter()
            .position(|&x| (x - t).abs() < 1e-9)
            .expect("reference time");
        let theta_ref = ry[j][0];
        worst_theta = worst_theta.max((run.q[i][0] - theta_ref).abs());
        // the work of the constant torque is τ Δθ
        let (tk, vk) = m.energy(t, &run.q[i], &run.qd[i]);
        let balance = tk + vk - e0 - tau * (run.q[i][0] - th0);
        worst_energy = worst_energy.max(balance.abs() / e0.abs().max(tk + vk.abs()));
        // the work the run integrated from the inputs' power is that τ Δθ
        let integrated = run.work[i] - tau * (run.q[i][0] - th0);
        worst_work = worst_work.max(integrated.abs() / e0.abs().max(tk + vk.abs()));
        assert_eq!(run.inputs[i], [tau]);
        // ψ and x are the closed-form ones of the run's θ
        let k = MECH.kin(run.q[i][0]);
        assert!((run.q[i][1] - k.psi).abs() < 1e-12 && (run.q[i][2] - k.x).abs() < 1e-12);
    }
    println!(
        "θ vs minimal model: {worst_theta:e} rad; energy balance: {worst_energy:e} relative; integrated work vs τ Δθ: {worst_work:e} relative; drift before projection: {:e} m; {} evaluations",
        run.max_drift, run.stats.evaluations
    );
    assert!(worst_theta < 1e-8, "θ differs by {worst_theta:e}");
    assert!(worst_energy < 1e-9, "energy balance {worst_energy:e}");
    assert!(worst_work < 1e-9, "integrated work {worst_work:e}");
    assert!(run.max_drift <= 1e-12, "drift {:e}", run.max_drift);
    // the crank turned several times: the run is not a small oscillation
    assert!(run.q.last().map_or(0.0, |q| q[0]) - th0 > 4.0 * std::f64::consts::PI);
}

#[test]
fn the_generated_model_names_its_constraints_and_input() {
    assert_eq!(sc::CONSTRAINTS, ["pin_x", "pin_y"]);
    assert_eq!(sc::INPUTS, ["tau"]);
    assert_eq!(
        <sc::Model as Constraints<3, 0, 2>>::CONSTRAINTS,
        ["pin_x", "pin_y"]
    );
}
