//! Small models with known answers, and the references they are checked against, shared by
//! the integrator and perturbation tests.
#![allow(dead_code)]

use flexdyn_runtime::dynamics::{Dynamics, Prescribed};
use flexdyn_runtime::nalgebra::{Matrix2, SMatrix, Vector1, Vector2};
use flexdyn_runtime::ode::{Method, Solution, Tolerances, simulate};

/// `n` equally spaced output times over `[0, t_end]`.
pub fn times(n: usize, t_end: f64) -> Vec<f64> {
    (0..n).map(|i| t_end * i as f64 / (n - 1) as f64).collect()
}

/// m q̈ = −k (q − u(t)), `u = U sin νt` prescribed: a mass on a spring whose far end moves.
/// With `fail_after`, the mass turns negative (not SPD) after that time; with `nan_after`,
/// the right-hand side turns NaN (the failure tests).
pub struct BaseExcited {
    pub m: f64,
    pub k: f64,
    pub fail_after: f64,
    pub nan_after: f64,
}

pub const U: f64 = 1e-3;
pub const NU: f64 = 3.0;

impl Dynamics<1, 1> for BaseExcited {
    const COORDINATES: [&'static str; 1] = ["x"];
    const PRESCRIBED: [&'static str; 1] = ["u"];
    fn mass(&self, t: f64, _q: &Vector1<f64>, _p: &Prescribed<1>) -> SMatrix<f64, 1, 1> {
        let m = if t > self.fail_after { -self.m } else { self.m };
        SMatrix::<f64, 1, 1>::new(m)
    }
    fn rhs(&self, t: f64, q: &Vector1<f64>, _qd: &Vector1<f64>, p: &Prescribed<1>) -> Vector1<f64> {
        if t > self.nan_after {
            return Vector1::new(f64::NAN);
        }
        Vector1::new(-self.k * (q[0] - p.value[0]))
    }
    fn energy(
        &self,
        _t: f64,
        q: &Vector1<f64>,
        qd: &Vector1<f64>,
        p: &Prescribed<1>,
    ) -> (f64, f64) {
        (
            0.5 * self.m * qd[0] * qd[0],
            0.5 * self.k * (q[0] - p.value[0]).powi(2),
        )
    }
}

pub fn base_motion(t: f64) -> Prescribed<1> {
    Prescribed {
        value: Vector1::new(U * (NU * t).sin()),
        rate: Vector1::new(U * NU * (NU * t).cos()),
        accel: Vector1::new(-U * NU * NU * (NU * t).sin()),
    }
}

impl BaseExcited {
    /// m = 2 kg, k = 50 N/m (ω = 5 rad/s, away from ν = 3 rad/s), never failing.
    pub fn new() -> Self {
        Self {
            m: 2.0,
            k: 50.0,
            fail_after: f64::INFINITY,
            nan_after: f64::INFINITY,
        }
    }

    /// From rest: q = U ω²/(ω² − ν²) (sin νt − (ν/ω) sin ωt), and its rate.
    pub fn exact(&self, t: f64) -> (f64, f64) {
        let w = (self.k / self.m).sqrt();
        let a = U * w * w / (w * w - NU * NU);
        (
            a * ((NU * t).sin() - NU / w * (w * t).sin()),
            a * NU * ((NU * t).cos() - (w * t).cos()),
        )
    }
    /// The amplitude scale of `exact`, for relative errors.
    pub fn peak(&self) -> f64 {
        let w = (self.k / self.m).sqrt();
        U * w * w / (w * w - NU * NU) * (1.0 + NU / w)
    }
}

/// q̈ = −ω² q: the free oscillator of the dissipation tests.
pub struct Oscillator {
    pub omega: f64,
}

impl Dynamics<1, 0> for Oscillator {
    const COORDINATES: [&'static str; 1] = ["x"];
    const PRESCRIBED: [&'static str; 0] = [];
    fn mass(&self, _t: f64, _q: &Vector1<f64>, _p: &Prescribed<0>) -> SMatrix<f64, 1, 1> {
        SMatrix::<f64, 1, 1>::new(1.0)
    }
    fn rhs(
        &self,
        _t: f64,
        q: &Vector1<f64>,
        _qd: &Vector1<f64>,
        _p: &Prescribed<0>,
    ) -> Vector1<f64> {
        Vector1::new(-self.omega * self.omega * q[0])
    }
    fn energy(
        &self,
        _t: f64,
        q: &Vector1<f64>,
        qd: &Vector1<f64>,
        _p: &Prescribed<0>,
    ) -> (f64, f64) {
        (0.5 * qd[0] * qd[0], 0.5 * (self.omega * q[0]).powi(2))
    }
}

/// A cart (mass `m1`, on a spring `k`) carrying a pendulum (point mass `m2`, length `l`):
/// q = (x, θ), a state-dependent mass matrix and velocity-dependent forces.
pub struct CartPendulum {
    pub m1: f64,
    pub m2: f64,
    pub l: f64,
    pub k: f64,
    pub g: f64,
}

impl CartPendulum {
    /// The start of the nonlinear reference runs: (q0, q̇0), a large swing.
    pub const START: ([f64; 2], [f64; 2]) = ([0.05, 2.0], [0.0, 1.0]);

    /// From [`Self::START`] at `ts`, by Dop853 at rtol 1e-13: the reference of the implicit
    /// integrators.
    pub fn reference(&self, ts: &[f64]) -> Solution<2> {
        let (q0, qd0) = Self::START;
        simulate(
            self,
            &|_t: f64| Prescribed::<0>::zero(),
            &Vector2::from(q0),
            &Vector2::from(qd0),
            ts,
            Method::Dop853,
            Tolerances::new(1e-13, 1e-15),
        )
        .unwrap()
    }

    /// The largest error of `q` against `reference`, each coordinate relative to its start
    /// value's size (0.05 m, 2 rad).
    pub fn error(q: &[Vector2<f64>], reference: &Solution<2>) -> f64 {
        q.iter()
            .zip(&reference.q)
            .map(|(q, r)| {
                ((q - r).component_div(&Vector2::new(0.05, 2.0)))
                    .abs()
                    .max()
            })
            .fold(0.0, f64::max)
    }

    pub fn new() -> Self {
        Self {
            m1: 1.5,
            m2: 0.7,
            l: 0.4,
            k: 20.0,
            g: 9.81,
        }
    }

    /// The tangent matrices of R = M q̈ − rhs, by hand: (M, ∂R/∂q, ∂R/∂q̇).
    pub fn analytic_tangent(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        qdd: &Vector2<f64>,
    ) -> (Matrix2<f64>, Matrix2<f64>, Matrix2<f64>) {
        let (m2, l) = (self.m2, self.l);
        let (s, c) = q[1].sin_cos();
        let mass = self.mass(0.0, q, &Prescribed::zero());
        // ∂(M q̈)/∂θ: only the off-diagonal m2 l cos θ depends on θ.
        // ∂rhs/∂x = (−k, 0); ∂rhs/∂θ = (m2 l θ̇² cos θ, −m2 g l cos θ).
        let stiffness = Matrix2::new(
            self.k,
            -m2 * l * s * qdd[1] - m2 * l * qd[1] * qd[1] * c,
            0.0,
            -m2 * l * s * qdd[0] + m2 * self.g * l * c,
        );
        // ∂rhs/∂θ̇ = (2 m2 l θ̇ sin θ, 0).
        let damping = Matrix2::new(0.0, -2.0 * m2 * l * qd[1] * s, 0.0, 0.0);
        (mass, stiffness, damping)
    }
}

impl Dynamics<2, 0> for CartPendulum {
    const COORDINATES: [&'static str; 2] = ["x", "theta"];
    const PRESCRIBED: [&'static str; 0] = [];
    fn mass(&self, _t: f64, q: &Vector2<f64>, _p: &Prescribed<0>) -> Matrix2<f64> {
        let c = self.m2 * self.l * q[1].cos();
        Matrix2::new(self.m1 + self.m2, c, c, self.m2 * self.l * self.l)
    }
    fn rhs(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        _p: &Prescribed<0>,
    ) -> Vector2<f64> {
        let (m2, l) = (self.m2, self.l);
        let s = q[1].sin();
        Vector2::new(
            m2 * l * qd[1] * qd[1] * s - self.k * q[0],
            -m2 * self.g * l * s,
        )
    }
    fn energy(
        &self,
        _t: f64,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
        p: &Prescribed<0>,
    ) -> (f64, f64) {
        let t = 0.5 * qd.dot(&(self.mass(0.0, q, p) * qd));
        let v = 0.5 * self.k * q[0] * q[0] - self.m2 * self.g * self.l * q[1].cos();
        (t, v)
    }
}
