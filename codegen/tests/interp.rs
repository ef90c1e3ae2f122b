//! The interpreter against closed forms (spring pendulum, cart–pendulum) and against the
//! residual itself (compliant_3rpr at random values).

mod sym_support;

use std::collections::BTreeMap;

use flexdyn_codegen::Atom;
use flexdyn_codegen::{InterpError, Solver, evaluate, required_names, value_name};
use sym_support::derive_src;

fn model(name: &str) -> String {
    let path = format!("{}/../models/{name}.lag", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn values(pairs: &[(&str, f64)]) -> BTreeMap<String, f64> {
    pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}

#[test]
fn spring_pendulum_accelerations_match_closed_form() {
    let d = derive_src(&model("spring_pendulum"));
    for (r, th, rd, thd) in [
        (1.2, 0.3, -0.4, 2.0),
        (0.7, -1.1, 0.9, -0.5),
        (2.0, 3.0, 0.0, 0.1),
    ] {
        let (m, k, l0, g) = (1.5, 40.0, 1.0, 9.81);
        let v = values(&[
            ("m", m),
            ("k", k),
            ("l0", l0),
            ("g", g),
            ("r", r),
            ("theta", th),
            ("r_dot", rd),
            ("theta_dot", thd),
        ]);
        let e = evaluate(&d, &v).expect("evaluate");
        let rdd = r * thd * thd - k / m * (r - l0) + g * th.cos();
        let thdd = -(2.0 * rd * thd + g * th.sin()) / r;
        assert!(
            (e.qddot[0] - rdd).abs() < 1e-12 * (1.0 + rdd.abs()),
            "{} vs {rdd}",
            e.qddot[0]
        );
        assert!(
            (e.qddot[1] - thdd).abs() < 1e-12 * (1.0 + thdd.abs()),
            "{} vs {thdd}",
            e.qddot[1]
        );
        assert_eq!(e.solver, Solver::Cholesky);
        assert!((e.mass[(1, 1)] - m * r * r).abs() < 1e-12);
    }
}

#[test]
fn cart_pendulum_accelerations_match_closed_form() {
    let d = derive_src(&model("cart_pendulum"));
    let (mc, m, l, g, f0, w) = (2.0, 0.5, 0.8, 9.81, 3.0, 1.7);
    let (x, th, xd, thd, t) = (0.1, 0.4, -0.2, 1.3, 0.6);
    let v = values(&[
        ("M", mc),
        ("m", m),
        ("l", l),
        ("g", g),
        ("F0", f0),
        ("w", w),
        ("x", x),
        ("theta", th),
        ("x_dot", xd),
        ("theta_dot", thd),
        ("t", t),
    ]);
    let e = evaluate(&d, &v).expect("evaluate");
    // (M+m) ẍ + m l cosθ θ̈ = F + m l sinθ θ̇²;  m l cosθ ẍ + m l² θ̈ = −m g l sinθ
    let f = f0 * (w * t).cos();
    let a = nalgebra::Matrix2::new(mc + m, m * l * th.cos(), m * l * th.cos(), m * l * l);
    let b = nalgebra::Vector2::new(f + m * l * th.sin() * thd * thd, -m * g * l * th.sin());
    let want = a.lu().solve(&b).expect("solvable");
    for k in 0..2 {
        assert!(
            (e.qddot[k] - want[k]).abs() < 1e-12 * (1.0 + want[k].abs()),
            "{k}: {} vs {}",
            e.qddot[k],
            want[k]
        );
    }
}

#[test]
fn missing_values_are_all_listed() {
    let d = derive_src(&model("spring_pendulum"));
    let err = evaluate(&d, &values(&[("m", 1.0), ("r", 1.0)])).expect_err("missing");
    match &err {
        InterpError::Missing { names } => {
            assert_eq!(names, &["g", "k", "l0", "r_dot", "theta", "theta_dot"]);
        }
        other => panic!("{other:?}"),
    }
    assert!(
        err.to_string()
            .contains("g, k, l0, r_dot, theta, theta_dot"),
        "{err}"
    );
}

#[test]
fn singular_mass_is_an_error() {
    // at r = 0 the θ row of the mass matrix vanishes
    let d = derive_src(&model("spring_pendulum"));
    let v = values(&[
        ("m", 1.0),
        ("k", 1.0),
        ("l0", 1.0),
        ("g", 1.0),
        ("r", 0.0),
        ("theta", 0.2),
        ("r_dot", 0.0),
        ("theta_dot", 0.0),
    ]);
    assert_eq!(
        evaluate(&d, &v).expect_err("singular"),
        InterpError::Singular
    );
}

/// A tiny deterministic generator (no dependency on the order tests run in).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
}

#[test]
fn compliant_3rpr_rhs_and_accelerations_satisfy_the_residual() {
    let d = derive_src(&model("compliant_3rpr"));
    let mut rng = Lcg(7);
    let mut v = BTreeMap::new();
    for name in required_names(&d) {
        v.insert(name, 0.2 + rng.next());
    }
    // diagonal-dominant modal integrals of squares keep M positive definite
    for m in &d.integrals {
        if m.factors.len() == 2 && m.factors[0] == m.factors[1] {
            v.insert(m.name.clone(), 5.0 + rng.next());
        }
    }
    let e = evaluate(&d, &v).expect("evaluate");
    assert_eq!(e.solver, Solver::Cholesky);
    // the residual with q̈ = the solution must vanish; with q̈ = 0 it must be −f
    let n = d.coords.len();
    for (k, eq) in d.equations.iter().enumerate() {
        let at = |a: Atom, qdd: &dyn Fn(usize) -> f64| match a {
            Atom::Coord { index, order: 2 } => qdd(index as usize),
            _ => v[&value_name(&d, a)],
        };
        let r0 = d.ctx.eval(eq.residual, &|a| at(a, &|_| 0.0));
        assert!(
            (r0 + e.rhs[k]).abs() < 1e-12 * (1.0 + r0.abs()),
            "{k}: {r0} vs {}",
            e.rhs[k]
        );
        let r = d.ctx.eval(eq.residual, &|a| at(a, &|j| e.qddot[j]));
        assert!(r.abs() < 1e-11 * (1.0 + r0.abs()), "{k}: residual {r}");
    }
    assert_eq!(e.mass.nrows(), n);
    assert!((&e.mass - e.mass.transpose()).amax() < 1e-14, "M symmetric");
    assert!(
        (&e.k0 - e.k0.transpose()).amax() < 1e-14,
        "K0 symmetric (M_jk symmetrised)"
    );
}
