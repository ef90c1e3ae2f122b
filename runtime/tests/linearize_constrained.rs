//! `linearize_on_manifold` on a model whose linearisation is known in closed form: a pendulum
//! (point mass `m` on a massless rod of length `L`, gravity `g` along −y) written in
//! Cartesian coordinates `(x, y)` with the one constraint `φ = x² + y² − L² = 0` and a
//! horizontal force `F` on the mass (the run-time input), linearised with `x` independent.
//!
//! Derivation of the reference. With `x = L sin θ`, `y = −L cos θ` the pendulum obeys
//! `m L θ̈ = −m g sin θ + F cos θ`. Writing `s = x/L`, `c = cos θ = √(1 − s²)` (the lower half,
//! `y < 0`) and `θ̇ = ẋ / (L c)`, the accelerations `ẍ = L c θ̈ − L s θ̇²` of the partitioned
//! ODE are, in `x` and `ẋ` alone,
//!
//! ```text
//! ẍ(x, ẋ, F) = −(g/L) x c + (F/m)(1 − s²) − x ẋ² / (L² − x²)
//! ```
//!
//! so the exact Jacobian is
//!
//! ```text
//! ∂ẍ/∂x = −(g/L)(1 − 2 s²)/c − 2 F x/(m L²) − ẋ² (L² + x²)/(L² − x²)²
//! ∂ẍ/∂ẋ = −2 x ẋ / (L² − x²),        ∂ẍ/∂F = (1 − s²)/m.
//! ```
//!
//! At the bottom at rest `A = [[0, 1], [−g/L, 0]]`: the frequency `√(g/L)`. Under a constant
//! force `F₀` the equilibrium leans to `tan θ = F₀/(m g)`, where the pendulum swings in the
//! effective gravity `√(g² + (F₀/m)²)`; there `λ ≠ 0`, and the analytic projected form
//! `(Tᵀ M T, Tᵀ (K_t + λ ∇²φ) T)` with `∇²φ = 2 I`, `K_t = 0` (gravity is linear in y) is a
//! second, independent route to the same frequency.

use flexdyn_runtime::constrained::{ConstraintError, Constraints, Control};
use flexdyn_runtime::linearize::{Inputs, modes};
use flexdyn_runtime::linearize_constrained::{ManifoldError, Point, Setup, linearize_on_manifold};
use flexdyn_runtime::nalgebra::{Matrix1x2, Matrix2, SVector, Vector1, Vector2};
use flexdyn_runtime::{Dynamics, Prescribed};

const G: f64 = 9.81;

#[derive(Clone)]
struct Pendulum {
    m: f64,
    l: f64,
    force: [f64; 1],
}

impl Dynamics<2, 0> for Pendulum {
    const COORDINATES: [&'static str; 2] = ["x", "y"];
    const PRESCRIBED: [&'static str; 0] = [];

    fn mass(&self, _t: f64, _q: &Vector2<f64>, _p: &Prescribed<0>) -> Matrix2<f64> {
        Matrix2::from_diagonal_element(self.m)
    }

    fn rhs(
        &self,
        _t: f64,
        _q: &Vector2<f64>,
        _qd: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> Vector2<f64> {
        Vector2::new(self.force[0], -self.m * G)
    }

    fn energy(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> (f64, f64) {
        (0.5 * self.m * qd.norm_squared(), self.m * G * q[1])
    }
}

impl Constraints<2, 0, 1> for Pendulum {
    const CONSTRAINTS: [&'static str; 1] = ["length"];

    fn constraint_residual(&self, _t: f64, q: &Vector2<f64>, _p: &Prescribed<0>) -> Vector1<f64> {
        Vector1::new(q.norm_squared() - self.l * self.l)
    }

    fn constraint_jacobian(&self, _t: f64, q: &Vector2<f64>, _p: &Prescribed<0>) -> Matrix1x2<f64> {
        Matrix1x2::new(2.0 * q[0], 2.0 * q[1])
    }

    fn constraint_velocity_rhs(
        &self,
        _t: f64,
        _q: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> Vector1<f64> {
        Vector1::zeros()
    }

    fn constraint_gamma(
        &self,
        _t: f64,
        _q: &Vector2<f64>,
        qd: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> Vector1<f64> {
        Vector1::new(-2.0 * qd.norm_squared())
    }
}

fn slot(m: &mut Pendulum) -> &mut [f64; 1] {
    &mut m.force
}

const PENDULUM: Pendulum = Pendulum {
    m: 0.7,
    l: 1.3,
    force: [0.0],
};

/// The consistent state at angle θ (from the downward vertical) and rate θ̇.
fn state(p: &Pendulum, th: f64, thd: f64) -> (SVector<f64, 2>, SVector<f64, 2>) {
    let l = p.l;
    (
        Vector2::new(l * th.sin(), -l * th.cos()),
        Vector2::new(l * th.cos() * thd, l * th.sin() * thd),
    )
}

fn setup<'a>(independent: &'a [usize]) -> Setup<'a> {
    Setup {
        independent,
        input_names: &["F"],
        inputs: Inputs::Accelerations,
        extra: &[],
        tolerance: 1e-12,
    }
}

/// A law of constant inputs: the open-loop model about `force`.
fn constant(force: f64) -> impl Fn(f64, &SVector<f64, 2>, &SVector<f64, 2>) -> [f64; 1] {
    move |_, _, _| [force]
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

#[test]
fn at_the_bottom_the_frequency_is_sqrt_g_over_l() {
    let (q, qd) = state(&PENDULUM, 0.0, 0.0);
    let law = constant(0.0);
    let lin = linearize_on_manifold(
        &PENDULUM,
        Control { slot, law: &law },
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[0]),
    )
    .expect("linearize");
    let ss = &lin.ss;
    assert_eq!(ss.state, ["x", "x_dot"]);
    assert_eq!(ss.inputs, ["F"]);
    assert_eq!(ss.outputs, ["x", "y"]);
    let w = (G / PENDULUM.l).sqrt();
    let m = modes(&ss.a).expect("modes");
    assert_eq!(m.len(), 1, "{m:?}");
    let e = rel(m[0].omega_rad_s, w);
    println!(
        "pendulum at the bottom: ω = {} rad/s, √(g/L) = {w}, relative error {e:e}",
        m[0].omega_rad_s
    );
    assert!(e < 1e-9, "{m:?} against {w}");
    assert!(m[0].damping_ratio.abs() < 1e-9);
    // B = [0; 1/m]; the outputs: x itself, and y does not move to first order (T = [1; 0])
    assert!(
        ss.b[(0, 0)].abs() < 1e-15 && rel(ss.b[(1, 0)], 1.0 / PENDULUM.m) < 1e-12,
        "{}",
        ss.b
    );
    assert!(
        (ss.c[(0, 0)] - 1.0).abs() < 1e-15 && ss.c[(1, 0)].abs() < 1e-15,
        "{}",
        ss.c
    );
    assert!(ss.c.column(1).amax() == 0.0);
    // λ = m g / (2 L): the rod's tension m g over the constraint's gradient |∇φ| = 2 L
    assert!(
        rel(lin.lambda[0], PENDULUM.m * G / (2.0 * PENDULUM.l)) < 1e-12,
        "{:?}",
        lin.lambda
    );
}

#[test]
fn away_from_rest_the_jacobian_is_the_closed_form_one() {
    let f0 = 1.7;
    let p = Pendulum {
        force: [f0],
        ..PENDULUM
    };
    let (m, l) = (p.m, p.l);
    let mut worst = 0.0_f64;
    for (th, thd) in [(0.4, 1.1), (-0.9, -2.3), (1.2, 0.5), (0.05, 3.0)] {
        let (q, qd) = state(&p, th, thd);
        let law = constant(f0);
        let lin = linearize_on_manifold(
            &p,
            Control { slot, law: &law },
            &Point {
                t: 0.0,
                q,
                qd,
                p: Prescribed::zero(),
            },
            &setup(&[0]),
        )
        .expect("linearize");
        let (x, xd) = (q[0], qd[0]);
        let (s, c) = (x / l, (1.0 - (x / l).powi(2)).sqrt());
        let d = l * l - x * x;
        let dx = -(G / l) * (1.0 - 2.0 * s * s) / c
            - 2.0 * f0 * x / (m * l * l)
            - xd * xd * (l * l + x * x) / (d * d);
        let dxd = -2.0 * x * xd / d;
        let df = (1.0 - s * s) / m;
        let a = &lin.ss.a;
        let scale = dx.abs().max(dxd.abs());
        let errs = [
            (a[(1, 0)] - dx).abs() / scale,
            (a[(1, 1)] - dxd).abs() / scale,
            rel(lin.ss.b[(1, 0)], df),
            (a[(0, 0)]).abs() + (a[(0, 1)] - 1.0).abs(),
        ];
        println!(
            "θ = {th}, θ̇ = {thd}: errors {errs:?}, Ridders' estimate {:e}",
            lin.derivative_error
        );
        for e in errs {
            worst = worst.max(e);
        }
        // the dependent rate turns with the configuration: ẏ = −x ẋ / y, so at constant ẋ
        // S = ∂ẏ/∂x = −ẋ (x² + y²)/y³ = −ẋ L²/y³
        let s_exact = -xd * l * l / q[1].powi(3);
        assert!(
            rel(lin.velocity_basis[(1, 0)], s_exact) < 1e-9,
            "{} vs {s_exact}",
            lin.velocity_basis
        );
    }
    assert!(worst < 1e-9, "worst relative error {worst:e}");
}

#[test]
fn at_a_leaning_equilibrium_the_projected_form_and_the_effective_gravity_agree() {
    let f0 = 4.0;
    let p = Pendulum {
        force: [f0],
        ..PENDULUM
    };
    let (m, l) = (p.m, p.l);
    let th = (f0 / (m * G)).atan();
    let (q, qd) = state(&p, th, 0.0);
    let law = constant(f0);
    let lin = linearize_on_manifold(
        &p,
        Control { slot, law: &law },
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[0]),
    )
    .expect("linearize");
    // an equilibrium: no acceleration to first order in the state
    let w2 = -lin.ss.a[(1, 0)];
    // the analytic projected form: T = [1; −G_x/G_y], λ from M q̈ + Gᵀλ = f at q̈ = 0
    let (x, y) = (q[0], q[1]);
    let t = Vector2::new(1.0, -x / y);
    let lambda = -m * G / (2.0 * y);
    assert!(
        rel(lin.lambda[0], lambda) < 1e-12,
        "λ = {:?}, expected {lambda}",
        lin.lambda
    );
    let m_red = t.dot(&(Matrix2::from_diagonal_element(m) * t));
    let k_red = t.dot(&(Matrix2::from_diagonal_element(2.0 * lambda) * t));
    let projected = k_red / m_red;
    let effective = (G * G + (f0 / m).powi(2)).sqrt() / l;
    println!(
        "leaning equilibrium θ = {th}: ω² = {w2}, projected form {projected}, effective gravity {effective}"
    );
    assert!(rel(w2, projected) < 1e-9, "{w2} vs {projected}");
    assert!(
        rel(projected, effective) < 1e-12,
        "{projected} vs {effective}"
    );
    assert!(lin.ss.a[(1, 1)].abs() < 1e-12 * w2);
}

#[test]
fn a_pd_law_is_folded_into_a() {
    // F = −kp x − kd ẋ at the bottom: ẍ = −(g/L + kp/m) x − (kd/m) ẋ
    let (kp, kd) = (30.0, 2.5);
    let law = move |_: f64, q: &SVector<f64, 2>, qd: &SVector<f64, 2>| [-kp * q[0] - kd * qd[0]];
    let (q, qd) = state(&PENDULUM, 0.0, 0.0);
    let lin = linearize_on_manifold(
        &PENDULUM,
        Control { slot, law: &law },
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[0]),
    )
    .expect("linearize");
    let m = PENDULUM.m;
    let want = [-(G / PENDULUM.l + kp / m), -kd / m];
    assert!(rel(lin.ss.a[(1, 0)], want[0]) < 1e-10, "{}", lin.ss.a);
    assert!(rel(lin.ss.a[(1, 1)], want[1]) < 1e-10, "{}", lin.ss.a);
    assert!(rel(lin.feedback[(0, 0)], -kp) < 1e-12 && rel(lin.feedback[(0, 1)], -kd) < 1e-12);
}

#[test]
fn bad_operating_points_and_partitions_are_typed_errors() {
    let law = constant(0.0);
    let control = || Control { slot, law: &law };
    // off the constraint: x moved without y
    let (mut q, qd) = state(&PENDULUM, 0.3, 0.0);
    q[0] += 1e-3;
    let e = linearize_on_manifold(
        &PENDULUM,
        control(),
        &Point {
            t: 0.5,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[0]),
    )
    .unwrap_err();
    match &e {
        ManifoldError::Constraint(ConstraintError::Violated { constraint, t, .. }) => {
            assert_eq!(constraint, "length");
            assert_eq!(*t, 0.5);
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("`length`"), "{e}");
    // y as the independent coordinate at the bottom leaves x dependent, with G_x = 2x = 0
    let (q, qd) = state(&PENDULUM, 0.0, 0.0);
    let e = linearize_on_manifold(
        &PENDULUM,
        control(),
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[1]),
    )
    .unwrap_err();
    match &e {
        ManifoldError::SingularPartition {
            dependent,
            constraints,
            ..
        } => {
            assert_eq!(dependent, &["x"]);
            assert_eq!(constraints, &["length"]);
        }
        other => panic!("{other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains("`x`") && text.contains("`length`") && text.contains("singular"),
        "{text}"
    );
    // two independent coordinates for one constraint
    let e = linearize_on_manifold(
        &PENDULUM,
        control(),
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[0, 1]),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ManifoldError::Constraint(ConstraintError::FreeCount {
                given: 2,
                n: 2,
                c: 1,
                ..
            })
        ),
        "{e:?}"
    );
    // the input names must match
    let mut s = setup(&[0]);
    s.input_names = &[];
    let e = linearize_on_manifold(
        &PENDULUM,
        control(),
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &s,
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            ManifoldError::InputNames {
                got: 0,
                expected: 1
            }
        ),
        "{e:?}"
    );
    // a law that gives NaN
    let nan = |_: f64, _: &SVector<f64, 2>, _: &SVector<f64, 2>| [f64::NAN];
    let e = linearize_on_manifold(
        &PENDULUM,
        Control { slot, law: &nan },
        &Point {
            t: 0.0,
            q,
            qd,
            p: Prescribed::zero(),
        },
        &setup(&[0]),
    )
    .unwrap_err();
    assert!(e.to_string().contains("control law"), "{e}");
}
