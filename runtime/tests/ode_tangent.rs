//! The finite-difference tangent (the fallback of `Dynamics::tangent`) against tangents
//! derived by hand, and the first-order Jacobian built from it.

mod support;

use flexdyn_runtime::dynamics::{Dynamics, Prescribed};
use flexdyn_runtime::nalgebra::{Matrix2, Vector2};
use flexdyn_runtime::ode::{FD_RELATIVE_STEP, acceleration_jacobian, first_order_jacobian};
use support::CartPendulum;

fn rel(a: &Matrix2<f64>, b: &Matrix2<f64>) -> f64 {
    (a - b).abs().max() / b.abs().max().max(1e-300)
}

/// Points spread over the state space, including a large angle and fast rates.
fn points() -> Vec<(Vector2<f64>, Vector2<f64>, Vector2<f64>)> {
    let mut out = Vec::new();
    for k in 0..12 {
        let s = k as f64;
        let q = Vector2::new(0.05 * (1.3 * s).sin(), 2.5 * (0.7 * s + 0.3).sin());
        let qd = Vector2::new(0.4 * (2.1 * s).cos(), 6.0 * (0.9 * s).sin());
        let qdd = Vector2::new(3.0 * (1.7 * s).cos(), -20.0 * (1.1 * s).sin());
        out.push((q, qd, qdd));
    }
    out
}

#[test]
fn finite_difference_tangent_matches_the_analytic_one() {
    let sys = CartPendulum::new();
    let p = Prescribed::<0>::zero();
    let mut worst: f64 = 0.0;
    for (q, qd, qdd) in points() {
        let fd = sys.tangent(0.0, &q, &qd, &qdd, &p);
        let (m, k, c) = sys.analytic_tangent(&q, &qd, &qdd);
        assert_eq!(fd.mass, m);
        let (ek, ec) = (rel(&fd.stiffness, &k), rel(&fd.damping, &c));
        worst = worst.max(ek).max(ec);
        assert!(ek < 1e-9 && ec < 1e-9, "K {ek:e}, C {ec:e} at q = {q:?}");
    }
    println!("worst relative error of the central-difference tangent: {worst:.1e}");
}

/// The step choice: at `ε^(1/3)` the central difference is within a small factor of the best
/// over a range of steps, while a much larger or much smaller step is clearly worse
/// (truncation error ∝ h², rounding ∝ 1/h).
#[test]
fn the_finite_difference_step_balances_truncation_and_rounding() {
    let sys = CartPendulum::new();
    let p = Prescribed::<0>::zero();
    let (q, qd, qdd) = points()[5];
    let (_, k, _) = sys.analytic_tangent(&q, &qd, &qdd);
    // Column θ of ∂R/∂q by a central difference of step h.
    let err = |h: f64| {
        let mut qp = q;
        qp[1] += h;
        let mut qm = q;
        qm[1] -= h;
        let r = |x: &Vector2<f64>| sys.mass(0.0, x, &p) * qdd - sys.rhs(0.0, x, &qd, &p);
        let col = (r(&qp) - r(&qm)) / ((q[1] + h) - (q[1] - h));
        (col - k.column(1)).abs().max() / k.column(1).abs().max()
    };
    let chosen = err(FD_RELATIVE_STEP * q[1].abs().max(1.0));
    let best = (-12..=-1)
        .map(|e| err(10f64.powi(e)))
        .fold(f64::INFINITY, f64::min);
    println!(
        "chosen {chosen:.1e}, best over decades {best:.1e}, 1e-2: {:.1e}, 1e-12: {:.1e}",
        err(1e-2),
        err(1e-12)
    );
    assert!(
        chosen < 30.0 * best.max(1e-15),
        "{chosen:e} vs best {best:e}"
    );
    assert!(err(1e-2) > 100.0 * chosen);
    assert!(err(1e-12) > 100.0 * chosen);
}

/// `−M⁻¹ K_t`, `−M⁻¹ C_t` against central differences of the accelerations themselves.
#[test]
fn acceleration_jacobian_is_the_derivative_of_the_accelerations() {
    let sys = CartPendulum::new();
    let p = Prescribed::<0>::zero();
    for (q, qd, _) in points() {
        let qdd = sys.accelerations(0.0, &q, &qd, &p).unwrap();
        let (m, k, c) = sys.analytic_tangent(&q, &qd, &qdd);
        let t = flexdyn_runtime::ode::TangentMatrices {
            mass: m,
            stiffness: k,
            damping: c,
        };
        let (dq, dqd) = acceleration_jacobian(&t).unwrap();
        let h = 1e-6;
        for j in 0..2 {
            let mut a = q;
            a[j] += h;
            let mut b = q;
            b[j] -= h;
            let col = (sys.accelerations(0.0, &a, &qd, &p).unwrap()
                - sys.accelerations(0.0, &b, &qd, &p).unwrap())
                / (2.0 * h);
            assert!((col - dq.column(j)).abs().max() < 1e-6 * (1.0 + col.abs().max()));
            let mut a = qd;
            a[j] += h;
            let mut b = qd;
            b[j] -= h;
            let col = (sys.accelerations(0.0, &q, &a, &p).unwrap()
                - sys.accelerations(0.0, &q, &b, &p).unwrap())
                / (2.0 * h);
            assert!((col - dqd.column(j)).abs().max() < 1e-6 * (1.0 + col.abs().max()));
        }
        let mut full = [0.0; 16];
        first_order_jacobian(&dq, &dqd, &mut full);
        // Rows 0, 1: d(q̇)/d[q; q̇] = [0 I].
        assert_eq!(&full[0..4], &[0.0, 0.0, 1.0, 0.0]);
        assert_eq!(&full[4..8], &[0.0, 0.0, 0.0, 1.0]);
        assert_eq!(full[8 + 1], dq[(0, 1)]);
        assert_eq!(full[12 + 3], dqd[(1, 1)]);
    }
}

/// A made-up system whose mass and right-hand side read every prescribed value, rate and
/// acceleration nonlinearly, with its derivatives written out by hand:
/// `M = 2 + sin(p₀) q²`, `rhs = −q³ ṗ₁² − cos(q) p̈₀ + p₁ q̇ p̈₁`.
struct Synthetic;

impl Dynamics<1, 2> for Synthetic {
    const COORDINATES: [&'static str; 1] = ["q"];
    const PRESCRIBED: [&'static str; 2] = ["p0", "p1"];
    fn mass(
        &self,
        _t: f64,
        q: &flexdyn_runtime::nalgebra::Vector1<f64>,
        p: &Prescribed<2>,
    ) -> flexdyn_runtime::nalgebra::Matrix1<f64> {
        flexdyn_runtime::nalgebra::Matrix1::new(2.0 + p.value[0].sin() * q[0] * q[0])
    }
    fn rhs(
        &self,
        _t: f64,
        q: &flexdyn_runtime::nalgebra::Vector1<f64>,
        qd: &flexdyn_runtime::nalgebra::Vector1<f64>,
        p: &Prescribed<2>,
    ) -> flexdyn_runtime::nalgebra::Vector1<f64> {
        let (q, v) = (q[0], qd[0]);
        flexdyn_runtime::nalgebra::Vector1::new(
            -q.powi(3) * p.rate[1].powi(2) - q.cos() * p.accel[0] + p.value[1] * v * p.accel[1],
        )
    }
    fn energy(
        &self,
        _t: f64,
        _q: &flexdyn_runtime::nalgebra::Vector1<f64>,
        _qd: &flexdyn_runtime::nalgebra::Vector1<f64>,
        _p: &Prescribed<2>,
    ) -> (f64, f64) {
        (0.0, 0.0)
    }
}

#[test]
fn finite_difference_prescribed_tangent_matches_the_hand_derived_one() {
    use flexdyn_runtime::nalgebra::{Matrix1x2, Vector1, Vector2 as V2};
    use flexdyn_runtime::ode::prescribed_acceleration_jacobian;
    for k in 0..8 {
        let s = k as f64;
        let (q, v, a) = (
            0.8 * (1.3 * s).sin() + 0.1,
            2.0 * s.cos(),
            -3.0 * (0.4 * s).sin(),
        );
        let p = Prescribed {
            value: V2::new(1.1 * s.sin(), 0.5 + 0.3 * s),
            rate: V2::new(0.7 * s.cos(), 1.5 - 0.2 * s),
            accel: V2::new(4.0 * (2.0 * s).sin(), -1.0 + s),
        };
        let (qv, vv, av) = (Vector1::new(q), Vector1::new(v), Vector1::new(a));
        let fd = Synthetic.prescribed_tangent(0.0, &qv, &vv, &av, &p);
        // R = M a − rhs.
        let value = Matrix1x2::new(p.value[0].cos() * q * q * a, -v * p.accel[1]);
        let rate = Matrix1x2::new(0.0, 2.0 * q.powi(3) * p.rate[1]);
        let accel = Matrix1x2::new(q.cos(), -p.value[1] * v);
        let close = |x: &Matrix1x2<f64>, y: &Matrix1x2<f64>| {
            (x - y).abs().max() <= 1e-9 * (1.0 + y.abs().max())
        };
        assert!(close(&fd.value, &value), "{} vs {value}", fd.value);
        assert!(close(&fd.rate, &rate), "{} vs {rate}", fd.rate);
        assert!(close(&fd.accel, &accel), "{} vs {accel}", fd.accel);
        // ∂q̈/∂p = −M⁻¹ ∂R/∂p, against a central difference of the accelerations.
        let tangent = Synthetic.tangent(0.0, &qv, &vv, &av, &p);
        let d = prescribed_acceleration_jacobian(&tangent, &fd).unwrap();
        let m = 2.0 + p.value[0].sin() * q * q;
        assert!(close(&d.accel, &(-accel / m)));
        let qdd = |pp: &Prescribed<2>| Synthetic.accelerations(0.0, &qv, &vv, pp).unwrap()[0];
        let h = 1e-6;
        let (mut pp, mut pm) = (p, p);
        pp.value[0] += h;
        pm.value[0] -= h;
        // At the point where q̈ is the actual acceleration the two agree.
        let at = Vector1::new(qdd(&p));
        let t2 = Synthetic.tangent(0.0, &qv, &vv, &at, &p);
        let fd2 = Synthetic.prescribed_tangent(0.0, &qv, &vv, &at, &p);
        let d2 = prescribed_acceleration_jacobian(&t2, &fd2).unwrap();
        let num = (qdd(&pp) - qdd(&pm)) / (2.0 * h);
        assert!(
            (d2.value[0] - num).abs() < 1e-6 * (1.0 + num.abs()),
            "{} vs {num}",
            d2.value[0]
        );
    }
}
