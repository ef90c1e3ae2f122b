//! `flexdyn linearize` of a closed chain (`compliant_3rpr_free`) on its constraint manifold,
//! against independent truths:
//!
//! - a second method: central differences of the constrained accelerations `q̈_i(q_i, q̇_i)`
//!   that `simulate` integrates (each perturbed state assembled by Newton's iteration on the
//!   constraints, then the KKT solve with the controller's inputs), open and closed loop,
//!   at a point of (5.4) where the platform moves;
//! - a known limit: under stiffer PD gains the actuated coordinates are held to their targets
//!   and the link modes approach those of the prescribed-motion model `compliant_3rpr` at the
//!   same time (for the modes the actuators can hold; see the test for the ones they cannot);
//! - an exact reference away from rest: the generated slider-crank against its hand-written
//!   minimal-coordinate equation;
//! - the refusal is gone, and bad operating points and partitions are typed errors.

mod support;

use std::collections::BTreeMap;

use support::flexdyn;

use flexdyn::app::linearize::{self as app_lin, Request};
use flexdyn::app::sim;
use flexdyn::app::{Config, ControlLaw, ModelKind};
use flexdyn::models::compliant_3rpr_free as free;
use flexdyn_runtime::GeneratedModel;
use flexdyn_runtime::Prescribed;
use flexdyn_runtime::constrained::{self, ConstraintError, Control};
use flexdyn_runtime::control::{PdGains, PdTracking};
use flexdyn_runtime::linearize::Inputs;
use flexdyn_runtime::linearize_constrained::{ManifoldError, Point, Setup, linearize_on_manifold};
use flexdyn_runtime::nalgebra::SVector;
use flexdyn_runtime::trajectory::Trajectory;

const N: usize = free::N;
const T_MOVING: f64 = 5e-4;

fn json(args: &[&str]) -> serde_json::Value {
    let (ok, out, err) = flexdyn(args);
    assert!(ok, "flexdyn {args:?}: {err}");
    serde_json::from_str(&out).unwrap()
}

fn free_config() -> Config {
    Config::defaults(ModelKind::parse("compliant_3rpr_free").unwrap()).unwrap()
}

fn index(name: &str) -> usize {
    free::COORDINATES.iter().position(|c| *c == name).unwrap()
}

/// The independent coordinates as `simulate` assembles them: the pose and the link modes.
fn independent() -> Vec<usize> {
    (0..N)
        .filter(|&k| {
            let c = free::COORDINATES[k];
            !(c.starts_with("u_") || c.starts_with("beta_"))
        })
        .collect()
}

/// The model, the drive, and the state assembled on (5.4) at `t` (pose and rate, links at rest).
fn setup_at(
    cfg: &Config,
    t: f64,
) -> (
    free::Model,
    flexdyn_runtime::trajectory::Drive<flexdyn_runtime::trajectory::Paper54>,
    SVector<f64, N>,
    SVector<f64, N>,
) {
    let (model, _) =
        sim::build_model::<{ free::N }, { free::P }, free::Model>(cfg, &BTreeMap::new()).unwrap();
    let drive = sim::drive(cfg).unwrap();
    let motion = drive.trajectory().motion(t);
    let (mut q, mut qd) = (SVector::zeros(), SVector::zeros());
    for (name, x, v) in [
        ("xp", motion.pose.x, motion.rate.x),
        ("yp", motion.pose.y, motion.rate.y),
        ("thp", motion.pose.theta, motion.rate.theta),
    ] {
        q[index(name)] = x;
        qd[index(name)] = v;
    }
    let p = Prescribed::<0>::zero();
    let (q, qd) = constrained::assemble(&model, t, &q, &qd, &p, &independent(), 1e-15).unwrap();
    (model, drive, q, qd)
}

/// The pd controller as the application builds it from the configuration.
fn gains(cfg: &Config, model: &free::Model) -> PdGains {
    let param = |n: &str| free::Model::param(model.params(), n).unwrap();
    PdGains {
        kp: cfg.get("control.kp"),
        kd: cfg.get("control.kd"),
        k_ff: param("kx"),
        m_ff: param("rho0") * param("Lf") + param("rho1") * param("L"),
    }
}

fn slot(m: &mut free::Model) -> &mut [f64; 3] {
    &mut m.inputs
}

#[test]
fn a_agrees_with_differences_of_the_constrained_accelerations() {
    for law in [ControlLaw::None, ControlLaw::Pd] {
        let mut cfg = free_config();
        cfg.set(&format!("control.law={}", law.name())).unwrap();
        let lin = app_lin::linearize(
            &cfg,
            &Request {
                t: T_MOVING,
                ..Request::at_rest()
            },
        )
        .unwrap();
        let a = &lin.ss.a;
        let (model, drive, q0, qd0) = setup_at(&cfg, T_MOVING);
        let g = gains(&cfg, &model);
        let pd = PdTracking::new(&drive, &free::COORDINATES, g).unwrap();
        let none = |_: f64, _: &SVector<f64, N>, _: &SVector<f64, N>| [0.0; 3];
        let free_idx = independent();
        let n = free_idx.len();
        // q̈_i at z = [q_i; q̇_i]: assembled by Newton from the operating point, then KKT
        let accel = |z: &[f64]| -> Vec<f64> {
            let (mut q, mut qd) = (q0, qd0);
            for (r, &k) in free_idx.iter().enumerate() {
                q[k] = z[r];
                qd[k] = z[n + r];
            }
            let p = Prescribed::<0>::zero();
            let (q, qd) =
                constrained::assemble(&model, T_MOVING, &q, &qd, &p, &free_idx, 1e-16).unwrap();
            let mut m = model.clone();
            let s = match law {
                ControlLaw::Pd => constrained::controlled(
                    &mut m,
                    Control { slot, law: &pd },
                    T_MOVING,
                    &q,
                    &qd,
                    &p,
                ),
                ControlLaw::None => constrained::controlled(
                    &mut m,
                    Control { slot, law: &none },
                    T_MOVING,
                    &q,
                    &qd,
                    &p,
                ),
            }
            .unwrap();
            free_idx.iter().map(|&k| s.solution.qdd[k]).collect()
        };
        let z0: Vec<f64> = free_idx
            .iter()
            .map(|&k| q0[k])
            .chain(free_idx.iter().map(|&k| qd0[k]))
            .collect();
        let block_max = |cols: std::ops::Range<usize>| {
            cols.flat_map(|j| (0..n).map(move |r| (r, j)))
                .map(|(r, j)| a[(n + r, j)].abs())
                .fold(0.0, f64::max)
        };
        let (position_block, rate_block) = (block_max(0..n), block_max(n..2 * n));
        let mut worst = 0.0_f64;
        for j in 0..2 * n {
            let name = &lin.ss.state[j];
            // steps: the pose in m or rad, the modes in m (deflections are ~1e-7 m); q̈_i is
            // quadratic in the rates (γ and the Coriolis terms), so a central difference in
            // them is exact for any step, and a large one keeps the rounding small
            let h = if j >= n {
                0.1
            } else if name.starts_with("delta") {
                1e-9
            } else {
                1e-6
            };
            let (mut zp, mut zm) = (z0.clone(), z0.clone());
            zp[j] += h;
            zm[j] -= h;
            let (fp, fm) = (accel(&zp), accel(&zm));
            let fd: Vec<f64> = fp
                .iter()
                .zip(&fm)
                .map(|(a, b)| (a - b) / (2.0 * h))
                .collect();
            // relative to the column's largest entry, or to 1e-3 of its block's when the
            // column is (to rounding) zero: a link's symmetric mode does not couple
            let scale = (0..n).map(|r| a[(n + r, j)].abs()).fold(0.0, f64::max);
            let block = if j >= n { rate_block } else { position_block };
            let err = (0..n)
                .map(|r| (a[(n + r, j)] - fd[r]).abs())
                .fold(0.0, f64::max)
                / scale.max(1e-3 * block);
            worst = worst.max(err);
            // the upper blocks are [0, I]
            for r in 0..n {
                assert_eq!(a[(r, j)], if j == n + r { 1.0 } else { 0.0 });
            }
        }
        println!(
            "{}: A against differences of the constrained accelerations, worst column error {worst:e} (Ridders' estimate {:e})",
            law.name(),
            lin.closed.as_ref().unwrap().derivative_error
        );
        assert!(worst < 1e-6, "{}: {worst:e}", law.name());
    }
}

fn oscillations(v: &serde_json::Value) -> Vec<f64> {
    v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["damping_ratio"].as_f64().unwrap() < 0.999)
        .map(|m| m["omega_rad_s"].as_f64().unwrap())
        .collect()
}

/// Stiffer PD gains hold the actuated u_i to their targets, so the stage's rigid motion
/// follows the inverse kinematics and the link modes approach those of the prescribed model
/// `compliant_3rpr` (three identical links: each frequency three times). Two of each three do,
/// by about a factor 10 per factor 10 of kp. The third of each — the links' symmetric
/// combination — does not, and must not: near home the three legs point at the platform's
/// centre, so a rotation of the platform does not change any u_i to first order (the rows of
/// u_i in C over thp vanish) and no actuator gain holds it. That family swings with the
/// platform's rotation on the second hinges (the mode near 2.9e3 rad/s) and its frequencies
/// stay put; checked here too.
#[test]
fn under_stiffer_gains_the_link_modes_approach_the_prescribed_models() {
    let t = T_MOVING.to_string();
    let prescribed = oscillations(&json(&[
        "linearize",
        "--model",
        "compliant_3rpr",
        "--t",
        &t,
        "--json",
    ]));
    assert_eq!(prescribed.len(), 9);
    // the three families (each frequency three times in the prescribed model)
    let families: Vec<f64> = (0..3).map(|f| prescribed[3 * f + 1]).collect();
    let (kp, kd) = (3.8e7_f64, 650.0_f64);
    let mut previous = f64::INFINITY;
    let mut symmetric: Vec<Vec<f64>> = Vec::new();
    for factor in [1.0_f64, 10.0, 100.0, 1000.0] {
        let (kpf, kdf) = ((kp * factor).to_string(), (kd * factor.sqrt()).to_string());
        let v = json(&[
            "linearize",
            "--model",
            "compliant_3rpr_free",
            "--t",
            &t,
            "--kp",
            &kpf,
            "--kd",
            &kdf,
            "--json",
        ]);
        assert_eq!(v["closed_chain"]["loop"], "closed");
        let w = oscillations(&v);
        let mut worst = 0.0_f64;
        let mut sym = Vec::new();
        for &fam in &families {
            let mut near: Vec<f64> = w.clone();
            near.sort_by(|a, b| (a - fam).abs().total_cmp(&(b - fam).abs()));
            for x in &near[..2] {
                worst = worst.max((x - fam).abs() / fam);
            }
            sym.push(near[2]);
        }
        println!(
            "kp ×{factor}: the link modes against the prescribed model's, worst relative difference {worst:e}; the symmetric family {sym:?}"
        );
        assert!(worst < previous, "×{factor}: {worst:e} after {previous:e}");
        previous = worst;
        symmetric.push(sym);
    }
    assert!(previous < 2e-5, "{previous:e}");
    // the symmetric family does not move with the gains
    // (from ×10 on: at ×1 the actuators' own modes, near 1.1e5 rad/s, are nearer the third)
    for s in &symmetric[2..] {
        for (x, y) in s.iter().zip(&symmetric[1]) {
            assert!((x / y - 1.0).abs() < 1e-4, "{s:?} vs {:?}", symmetric[1]);
        }
    }
    // and the reason: the platform's rotation moves no u_i to first order (C's rows of u_i
    // over the state thp, against the rows of u_i over xp)
    let v = json(&[
        "linearize",
        "--model",
        "compliant_3rpr_free",
        "--t",
        &t,
        "--json",
    ]);
    let state: Vec<&str> = v["state"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    let outputs: Vec<&str> = v["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    let col = |s: &str| state.iter().position(|x| *x == s).unwrap();
    let c = &v["C"];
    for i in 1..=3 {
        let r = outputs.iter().position(|x| *x == format!("u_{i}")).unwrap();
        let by_thp = c[r][col("thp")].as_f64().unwrap();
        let by_x = c[r][col("xp")]
            .as_f64()
            .unwrap()
            .abs()
            .max(c[r][col("yp")].as_f64().unwrap().abs());
        println!("∂u_{i}/∂thp = {by_thp:e} m/rad, against ∂u_{i}/∂(xp, yp) up to {by_x:e}");
        // a leg's length, 0.0645 m, times a rotation of the platform near home: 1e-3 of it
        assert!(by_thp.abs() < 1e-3 * 0.0645 * by_x.max(1.0), "{by_thp:e}");
    }
}

#[test]
fn linearize_runs_for_the_closed_chain_and_names_its_states_and_inputs() {
    let v = json(&["linearize", "--model", "compliant_3rpr_free", "--json"]);
    let state: Vec<&str> = v["state"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert_eq!(state.len(), 24);
    assert_eq!(&state[..4], &["xp", "yp", "thp", "delta_1_1"]);
    assert_eq!(state[12], "xp_dot");
    assert_eq!(v["inputs"], serde_json::json!(["F_1", "F_2", "F_3"]));
    assert_eq!(v["closed_chain"]["loop"], "closed");
    assert_eq!(
        v["closed_chain"]["dependent"],
        serde_json::json!(["u_1", "u_2", "u_3", "beta_1", "beta_2", "beta_3"])
    );
    // at t = 0 the stage rests at home, an equilibrium: no force, no constraint force
    for (_, l) in v["closed_chain"]["lambda"].as_object().unwrap() {
        assert!(l.as_f64().unwrap().abs() < 1e-6, "{l}");
    }
    let open = json(&[
        "linearize",
        "--model",
        "compliant_3rpr_free",
        "--control",
        "none",
        "--json",
    ]);
    assert_eq!(open["closed_chain"]["loop"], "open");
    assert!(
        open["closed_chain"]["inputs_are"]
            .as_str()
            .unwrap()
            .contains("open loop")
    );
    // open loop the PD's damping is gone: every mode undamped
    for m in open["modes"].as_array().unwrap() {
        assert!(m["damping_ratio"].as_f64().unwrap().abs() < 1e-6, "{m}");
    }
    let (ok, text, err) = flexdyn(&["linearize", "--model", "compliant_3rpr_free"]);
    assert!(ok, "{err}");
    for want in [
        "constraint manifold",
        "closed loop",
        "u_1, u_2, u_3, beta_1, beta_2, beta_3",
        "F_1",
    ] {
        assert!(text.contains(want), "`{want}` not in {text}");
    }
    // a prescribed-motion override has nothing to act on
    let (ok, _, err) = flexdyn(&[
        "linearize",
        "--model",
        "compliant_3rpr_free",
        "--set",
        "beta_1_dot=5",
    ]);
    assert!(!ok && err.contains("beta_1_dot"), "{err}");
}

#[test]
fn bad_operating_points_and_partitions_are_typed_errors() {
    let cfg = free_config();
    let (model, _, q, qd) = setup_at(&cfg, T_MOVING);
    let none = |_: f64, _: &SVector<f64, N>, _: &SVector<f64, N>| [0.0; 3];
    let free_idx = independent();
    fn setup(independent: &[usize]) -> Setup<'_> {
        Setup {
            independent,
            input_names: &free::INPUTS,
            inputs: Inputs::Accelerations,
            extra: &[],
            tolerance: 1e-10,
        }
    }
    // u_1 moved off the constraints by 1 µm
    let mut bad = q;
    bad[index("u_1")] += 1e-6;
    let e = linearize_on_manifold(
        &model,
        Control { slot, law: &none },
        &Point {
            t: T_MOVING,
            q: bad,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&free_idx),
    )
    .unwrap_err();
    match &e {
        ManifoldError::Constraint(ConstraintError::Violated { constraint, .. }) => {
            assert!(constraint.ends_with("_1"), "{constraint}");
        }
        other => panic!("{other:?}"),
    }
    // a link mode among the dependent coordinates: no constraint involves it
    let partition: Vec<usize> = (0..N)
        .filter(|&k| {
            let c = free::COORDINATES[k];
            !(c == "delta_1_1" || c == "u_2" || c == "u_3" || c.starts_with("beta_"))
        })
        .collect();
    let e = linearize_on_manifold(
        &model,
        Control { slot, law: &none },
        &Point {
            t: T_MOVING,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&partition),
    )
    .unwrap_err();
    match &e {
        ManifoldError::SingularPartition { dependent, .. } => {
            assert_eq!(dependent, &["delta_1_1"], "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("`delta_1_1`"), "{e}");
    // the application: an operating time outside the motion
    let (ok, _, err) = flexdyn(&["linearize", "--model", "compliant_3rpr_free", "--t", "-1"]);
    assert!(!ok && err.contains("`--t`"), "{err}");
}

/// The slider-crank (`models/slider_crank.lag`, θ, ψ, x with two pin constraints) with θ
/// independent, away from rest and from equilibrium (gravity, spring, damping and a torque),
/// against the same mechanism in its one minimal coordinate: the closed-form kinematics
/// ψ = asin(r sin θ / l), x = r cos θ + l cos ψ and Lagrange's equation in θ written out by
/// hand (the reference of `tests/slider_crank.rs`, repeated here), differentiated by a
/// five-point stencil. This exercises the generated model's exact tangents with the
/// constraint curvature and the velocity terms.
#[test]
fn the_slider_crank_matches_its_minimal_coordinate_equation() {
    use flexdyn::models::slider_crank as sc;
    let (r, l, m1, m2, m3, g, k, x0, c) = (0.1, 0.35, 0.8, 1.3, 0.6, 9.81, 120.0, 0.38, 0.7);
    let params = sc::Params::from_lookup(|n| {
        Some(match n {
            "r" => r,
            "l" => l,
            "m1" => m1,
            "m2" => m2,
            "m3" => m3,
            "g" => g,
            "k" => k,
            "x0" => x0,
            "c" => c,
            _ => return None,
        })
    })
    .unwrap();
    let model = sc::Model::with_params(params).unwrap();
    // the minimal model: m(θ) θ̈ + ½ m'(θ) θ̇² + V'(θ) = τ − c x'² θ̇
    let kin = |th: f64| {
        let psi = (r * th.sin() / l).asin();
        let (sp, cp) = psi.sin_cos();
        let psi1 = r * th.cos() / (l * cp);
        let psi2 = (-r * th.sin() + l * sp * psi1 * psi1) / (l * cp);
        let x = r * th.cos() + l * cp;
        let x1 = -r * th.sin() - l * sp * psi1;
        let x2 = -r * th.cos() - l * (cp * psi1 * psi1 + sp * psi2);
        let cx1 = -r * th.sin() - l / 2.0 * sp * psi1;
        let cx2 = -r * th.cos() - l / 2.0 * (cp * psi1 * psi1 + sp * psi2);
        let cy1 = r * th.cos() - l / 2.0 * cp * psi1;
        let cy2 = -r * th.sin() - l / 2.0 * (-sp * psi1 * psi1 + cp * psi2);
        (psi, x, psi1, psi2, x1, x2, cx1, cx2, cy1, cy2)
    };
    let theta_dd = |th: f64, thd: f64, tau: f64| {
        let (_, x, psi1, psi2, x1, x2, cx1, cx2, cy1, cy2) = kin(th);
        let (j1, jc) = (m1 * r * r / 3.0, m2 * l * l / 12.0);
        let meff = j1 + m2 * (cx1 * cx1 + cy1 * cy1) + jc * psi1 * psi1 + m3 * x1 * x1;
        let half_dm = m2 * (cx1 * cx2 + cy1 * cy2) + jc * psi1 * psi2 + m3 * x1 * x2;
        let dv = m1 * g * r / 2.0 * th.cos() + m2 * g * cy1 + k * (x - x0) * x1;
        (tau - c * x1 * x1 * thd - half_dm * thd * thd - dv) / meff
    };
    let d5 = |f: &dyn Fn(f64) -> f64, h: f64| {
        (f(-2.0 * h) - 8.0 * f(-h) + 8.0 * f(h) - f(2.0 * h)) / (12.0 * h)
    };
    let mut worst = 0.0_f64;
    for (th, thd, tau) in [(0.7, 2.5, 1.3), (-1.9, -4.0, -0.4), (2.8, 1.0, 0.0)] {
        let (psi, x, psi1, _, x1, ..) = kin(th);
        let q = SVector::<f64, 3>::new(th, psi, x);
        let qd = SVector::<f64, 3>::new(thd, psi1 * thd, x1 * thd);
        let law = move |_: f64, _: &SVector<f64, 3>, _: &SVector<f64, 3>| [tau];
        let lin = linearize_on_manifold(
            &model,
            Control {
                slot: |m: &mut sc::Model| &mut m.inputs,
                law: &law,
            },
            &Point {
                t: 0.0,
                q,
                qd,
                p: Prescribed::zero(),
            },
            &Setup {
                independent: &[0],
                input_names: &sc::INPUTS,
                inputs: Inputs::Accelerations,
                extra: &[],
                tolerance: 1e-12,
            },
        )
        .unwrap();
        let want = [
            d5(&|e| theta_dd(th + e, thd, tau), 1e-3),
            d5(&|e| theta_dd(th, thd + e, tau), 1e-2),
            d5(&|e| theta_dd(th, thd, tau + e), 1e-2),
        ];
        let got = [lin.ss.a[(1, 0)], lin.ss.a[(1, 1)], lin.ss.b[(1, 0)]];
        let scale = want[0].abs().max(want[1].abs());
        let errs: Vec<f64> = got
            .iter()
            .zip(&want)
            .enumerate()
            .map(|(i, (a, b))| (a - b).abs() / if i < 2 { scale } else { b.abs() })
            .collect();
        println!(
            "slider-crank at θ = {th}, θ̇ = {thd}, τ = {tau}: A, B {got:?}, minimal {want:?}, errors {errs:?}"
        );
        worst = errs.iter().fold(worst, |w, e| w.max(*e));
        // ψ and x follow θ: the rows of C are the kinematics' first derivatives
        assert!((lin.ss.c[(1, 0)] - psi1).abs() < 1e-12 && (lin.ss.c[(2, 0)] - x1).abs() < 1e-12);
    }
    assert!(worst < 1e-9, "{worst:e}");
}
