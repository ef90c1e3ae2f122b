//! `linearize` and `modes` on a model whose linearisation is known: a spring pendulum of
//! radius `r` and angle `θ` hanging from a pivot whose horizontal position `s(t)` is
//! prescribed, with viscous damping `c ṙ` on the spring. Its mass `diag(m, m r²)` depends on
//! the state, so the tangent's `∂(M q̈)/∂q` term is exercised.
//!
//! Equations (Lagrange, θ from the downward vertical):
//! `m (r̈ − r θ̇² + s̈ sin θ) = m g cos θ − k (r − l) − c ṙ`,
//! `m (r² θ̈ + 2 r ṙ θ̇ + r s̈ cos θ) = −m g r sin θ`.
//! At the equilibrium `r0 = l + m g / k`, `θ = 0`, the linear model is
//! `δr̈ = −(k/m) δr − (c/m) δṙ`, `δθ̈ = −(g/r0) δθ − s̈ / r0`.

use flexdyn_runtime::linearize::{Inputs, OutputRow, linearize, modes};
use flexdyn_runtime::nalgebra::{DMatrix, Matrix2, Vector1, Vector2};
use flexdyn_runtime::{Dynamics, Prescribed};

const G: f64 = 9.81;

struct SpringPendulum {
    m: f64,
    k: f64,
    l: f64,
    c: f64,
}

impl Dynamics<2, 1> for SpringPendulum {
    const COORDINATES: [&'static str; 2] = ["r", "theta"];
    const PRESCRIBED: [&'static str; 1] = ["s"];

    fn mass(&self, _t: f64, q: &Vector2<f64>, _p: &Prescribed<1>) -> Matrix2<f64> {
        Matrix2::new(self.m, 0.0, 0.0, self.m * q[0] * q[0])
    }

    fn rhs(&self, _t: f64, q: &Vector2<f64>, qd: &Vector2<f64>, p: &Prescribed<1>) -> Vector2<f64> {
        let (r, th) = (q[0], q[1]);
        let (rd, thd) = (qd[0], qd[1]);
        let sdd = p.accel[0];
        let m = self.m;
        Vector2::new(
            m * r * thd * thd - m * sdd * th.sin() + m * G * th.cos()
                - self.k * (r - self.l)
                - self.c * rd,
            -2.0 * m * r * rd * thd - m * r * sdd * th.cos() - m * G * r * th.sin(),
        )
    }

    fn energy(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        p: &Prescribed<1>,
    ) -> (f64, f64) {
        let (r, th) = (q[0], q[1]);
        let (rd, thd) = (qd[0], qd[1]);
        let sd = p.rate[0];
        let vx = sd + rd * th.sin() + r * thd * th.cos();
        let vy = rd * th.cos() - r * thd * th.sin();
        (
            0.5 * self.m * (vx * vx + vy * vy),
            -self.m * G * r * th.cos() + 0.5 * self.k * (r - self.l).powi(2),
        )
    }
}

fn model() -> SpringPendulum {
    SpringPendulum {
        m: 0.5,
        k: 200.0,
        l: 0.3,
        c: 0.4,
    }
}

#[test]
fn the_equilibrium_gives_the_derived_matrices_and_modes() {
    let sys = model();
    let r0 = sys.l + sys.m * G / sys.k;
    let q = Vector2::new(r0, 0.0);
    let ss = linearize(
        &sys,
        0.0,
        &q,
        &Vector2::zeros(),
        &Prescribed::zero(),
        Inputs::Accelerations,
        &[OutputRow {
            name: "x_bob".into(),
            coefficients: vec![0.0, r0],
        }],
    )
    .unwrap();
    assert_eq!(ss.state, ["r", "theta", "r_dot", "theta_dot"]);
    assert_eq!(ss.inputs, ["s_ddot"]);
    assert_eq!(ss.outputs, ["r", "theta", "x_bob"]);
    #[rustfmt::skip]
    let a = DMatrix::from_row_slice(4, 4, &[
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
        -sys.k / sys.m, 0.0, -sys.c / sys.m, 0.0,
        0.0, -G / r0, 0.0, 0.0,
    ]);
    assert!((&ss.a - &a).amax() < 1e-8 * a.amax(), "{}", ss.a);
    let b = DMatrix::from_row_slice(4, 1, &[0.0, 0.0, 0.0, -1.0 / r0]);
    assert!((&ss.b - &b).amax() < 1e-9, "{}", ss.b);
    #[rustfmt::skip]
    let c = DMatrix::from_row_slice(3, 4, &[
        1.0, 0.0, 0.0, 0.0,
        0.0, 1.0, 0.0, 0.0,
        0.0, r0, 0.0, 0.0,
    ]);
    assert_eq!(ss.c, c);
    assert_eq!(ss.d, DMatrix::zeros(3, 1));

    let m = modes(&ss.a).unwrap();
    assert_eq!(m.len(), 2, "{m:?}");
    let pendulum = (G / r0).sqrt();
    let spring = (sys.k / sys.m).sqrt();
    assert!(pendulum < spring);
    assert!((m[0].omega_rad_s / pendulum - 1.0).abs() < 1e-8, "{m:?}");
    assert!(m[0].damping_ratio.abs() < 1e-8);
    assert!((m[1].omega_rad_s / spring - 1.0).abs() < 1e-8);
    let zeta = sys.c / (2.0 * (sys.k * sys.m).sqrt());
    assert!((m[1].damping_ratio - zeta).abs() < 1e-8, "{m:?}");
    assert!((m[1].freq_hz * 2.0 * std::f64::consts::PI / spring - 1.0).abs() < 1e-8);
}

/// Away from equilibrium (moving, accelerating, a prescribed acceleration), the matrices
/// against central differences of the accelerations `q̈ = M⁻¹ rhs` themselves: a different
/// route from the residual's tangent matrices that `linearize` uses.
#[test]
fn away_from_equilibrium_the_matrices_are_the_derivatives_of_the_accelerations() {
    let sys = model();
    let q = Vector2::new(0.37, 0.6);
    let qd = Vector2::new(-0.2, 1.3);
    let p = Prescribed {
        value: Vector1::new(0.1),
        rate: Vector1::new(0.5),
        accel: Vector1::new(2.0),
    };
    let ss = linearize(&sys, 0.0, &q, &qd, &p, Inputs::All, &[]).unwrap();
    assert_eq!(ss.inputs, ["s", "s_dot", "s_ddot"]);
    let acc = |q: &Vector2<f64>, qd: &Vector2<f64>, p: &Prescribed<1>| {
        sys.accelerations(0.0, q, qd, p).unwrap()
    };
    let h = 1e-5;
    for j in 0..2 {
        let e = Vector2::ith(j, h);
        let dq = (acc(&(q + e), &qd, &p) - acc(&(q - e), &qd, &p)) / (2.0 * h);
        let dqd = (acc(&q, &(qd + e), &p) - acc(&q, &(qd - e), &p)) / (2.0 * h);
        for i in 0..2 {
            assert!((ss.a[(2 + i, j)] - dq[i]).abs() < 1e-6 * (1.0 + dq[i].abs()));
            assert!((ss.a[(2 + i, 2 + j)] - dqd[i]).abs() < 1e-6 * (1.0 + dqd[i].abs()));
        }
    }
    let mut pp = p;
    pp.accel[0] += h;
    let mut pm = p;
    pm.accel[0] -= h;
    let da = (acc(&q, &qd, &pp) - acc(&q, &qd, &pm)) / (2.0 * h);
    for i in 0..2 {
        assert!((ss.b[(2 + i, 2)] - da[i]).abs() < 1e-6, "{}", ss.b);
        // The equations read neither the value nor the rate of s.
        assert!(ss.b[(2 + i, 0)].abs() < 1e-9 && ss.b[(2 + i, 1)].abs() < 1e-9);
    }
    // The first half of A is the kinematic identity.
    assert_eq!(
        ss.a.view((0, 0), (2, 4)),
        DMatrix::from_row_slice(2, 4, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    );
}

#[test]
fn a_wrong_output_row_is_an_error() {
    let sys = model();
    let e = linearize(
        &sys,
        0.0,
        &Vector2::new(0.3, 0.0),
        &Vector2::zeros(),
        &Prescribed::zero(),
        Inputs::Accelerations,
        &[OutputRow {
            name: "w".into(),
            coefficients: vec![1.0],
        }],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "output `w` has 1 coefficients for 2 coordinates"
    );
    // A singular mass (r = 0) is the runtime's typed error, not a panic.
    let e = linearize(
        &sys,
        0.0,
        &Vector2::new(0.0, 0.0),
        &Vector2::zeros(),
        &Prescribed::zero(),
        Inputs::Accelerations,
        &[],
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("not symmetric positive definite"),
        "{e}"
    );
}
