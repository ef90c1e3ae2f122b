//! Tangent matrices of the second-order residual, and their finite-difference fallback.
//!
//! The implicit integrators solve the residual
//!
//! ```text
//! R(q̈, q̇, q, t) = M(t, q) q̈ − rhs(t, q, q̇) = 0
//! ```
//!
//! by Newton's method, which needs its tangent matrices: `∂R/∂q̈ = M`, the tangent damping
//! `∂R/∂q̇ = −∂rhs/∂q̇`, and the tangent stiffness `∂R/∂q = ∂(M q̈)/∂q − ∂rhs/∂q`, whose first
//! term is non-zero when the mass depends on the state. [`Dynamics::tangent`] gives them;
//! for a hand-written model its default is [`finite_difference_tangent`] (generated models
//! override it with their symbolic Jacobians),
//! so every model already runs under the implicit solvers. A model that overrides
//! `tangent` with exact matrices sets [`Dynamics::EXACT_TANGENT`] so the solvers do not count
//! the finite-difference evaluations.
//!
//! The first-order form `y = [q; q̇]`, `y' = [q̇; q̈]` has the Jacobian
//! `[[0, I], [−M⁻¹ K_t, −M⁻¹ C_t]]` (differentiate `R(q̈(q, q̇), q̇, q, t) = 0`), which
//! [`first_order_jacobian`] builds for the BDF and SDIRK solvers.
//!
//! The derivatives of `R` with respect to each prescribed value, rate and acceleration
//! ([`PrescribedTangent`], [`Dynamics::prescribed_tangent`]) are the input matrices of a
//! linearisation: `∂q̈/∂p = −M⁻¹ ∂R/∂p` and likewise for `ṗ`, `p̈`
//! ([`prescribed_acceleration_jacobian`]).

use nalgebra::{SMatrix, SVector};

use crate::dynamics::{Dynamics, Prescribed};

/// The tangent matrices of `R(q̈, q̇, q, t) = M q̈ − rhs` at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentMatrices<const N: usize> {
    /// `∂R/∂q̈ = M(t, q)`.
    pub mass: SMatrix<f64, N, N>,
    /// `∂R/∂q = ∂(M q̈)/∂q − ∂rhs/∂q`, the tangent stiffness.
    pub stiffness: SMatrix<f64, N, N>,
    /// `∂R/∂q̇ = −∂rhs/∂q̇`, the tangent damping.
    pub damping: SMatrix<f64, N, N>,
}

impl<const N: usize> TangentMatrices<N> {
    /// Whether every entry of the three matrices is finite.
    pub fn is_finite(&self) -> bool {
        self.mass.iter().all(|v| v.is_finite())
            && self.stiffness.iter().all(|v| v.is_finite())
            && self.damping.iter().all(|v| v.is_finite())
    }
}

/// The derivatives of `R(q̈, q̇, q, t) = M q̈ − rhs` with respect to the prescribed
/// coordinates at one point; column `k` is prescribed coordinate `k` (in
/// [`Dynamics::PRESCRIBED`] order). [`prescribed_acceleration_jacobian`] turns them into the
/// derivatives of `q̈`, with the same layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrescribedTangent<const N: usize, const P: usize> {
    /// `∂R/∂p`, with `∂(M q̈)/∂p` when the mass depends on a prescribed value.
    pub value: SMatrix<f64, N, P>,
    /// `∂R/∂ṗ`.
    pub rate: SMatrix<f64, N, P>,
    /// `∂R/∂p̈` (`N` of the classified equations, the coupling to the prescribed accelerations).
    pub accel: SMatrix<f64, N, P>,
}

impl<const N: usize, const P: usize> PrescribedTangent<N, P> {
    /// Whether every entry of the three matrices is finite.
    pub fn is_finite(&self) -> bool {
        self.value.iter().all(|v| v.is_finite())
            && self.rate.iter().all(|v| v.is_finite())
            && self.accel.iter().all(|v| v.is_finite())
    }
}

/// The relative step of [`finite_difference_tangent`]: `ε^(1/3)` ≈ 6.06e-6.
///
/// A central difference of step `h` has truncation error `h² |f'''| / 6` and rounding error
/// about `ε |f| / h`; their sum is smallest at `h = (3 ε |f| / |f'''|)^(1/3)`, i.e. `ε^(1/3)`
/// times the length over which the function changes. Both errors are then `O(ε^(2/3))`,
/// about 1e-11 relative, far below what Newton's method needs (tested against analytic
/// Jacobians in `tests/ode_tangent.rs`).
pub const FD_RELATIVE_STEP: f64 = 6.055_454_452_393_343e-6;

/// The tangent matrices by central differences of [`Dynamics::mass`] and [`Dynamics::rhs`]:
/// the fallback of [`Dynamics::tangent`] for models without exact Jacobians (generated
/// models have them).
///
/// Column `j` of `∂R/∂q` is `(R(q + h e_j) − R(q − h e_j)) / 2h` with `q̈`, `q̇`, `t` held;
/// likewise for `q̇` (the mass does not depend on `q̇`, so only `rhs` is differenced there).
/// The step is `h_j = FD_RELATIVE_STEP · max(|x_j|, 1)` (see [`FD_RELATIVE_STEP`]): the unit
/// floor is the length over which the models' equations change in SI units — link lengths and
/// angles of order 0.1–1 m or rad — not the micrometre size of a deflection, which for the
/// modal coordinates (on which the 3-RPR equations depend linearly) would only add rounding
/// error. Each step is made exactly representable (`h = (x + h) − x`).
///
/// Cost: `4 N` evaluations of `rhs` and `2 N` of `mass`.
pub fn finite_difference_tangent<S, const N: usize, const P: usize>(
    sys: &S,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    qdd: &SVector<f64, N>,
    p: &Prescribed<P>,
) -> TangentMatrices<N>
where
    S: Dynamics<N, P> + ?Sized,
{
    let step = |x: f64| {
        let h = FD_RELATIVE_STEP * x.abs().max(1.0);
        ((x + h) - x, (x - (x - h)))
    };
    let mut stiffness = SMatrix::<f64, N, N>::zeros();
    let mut damping = SMatrix::<f64, N, N>::zeros();
    let residual_q = |qq: &SVector<f64, N>| sys.mass(t, qq, p) * qdd - sys.rhs(t, qq, qd, p);
    for j in 0..N {
        let (hp, hm) = step(q[j]);
        let mut qp = *q;
        qp[j] += hp;
        let mut qm = *q;
        qm[j] -= hm;
        let col = (residual_q(&qp) - residual_q(&qm)) / (hp + hm);
        stiffness.set_column(j, &col);

        let (hp, hm) = step(qd[j]);
        let mut vp = *qd;
        vp[j] += hp;
        let mut vm = *qd;
        vm[j] -= hm;
        let col = (sys.rhs(t, q, &vm, p) - sys.rhs(t, q, &vp, p)) / (hp + hm);
        damping.set_column(j, &col);
    }
    TangentMatrices {
        mass: sys.mass(t, q, p),
        stiffness,
        damping,
    }
}

/// [`PrescribedTangent`] by central differences of [`Dynamics::mass`] and [`Dynamics::rhs`]:
/// the default of [`Dynamics::prescribed_tangent`] for models without exact Jacobians.
///
/// Column `k` of `∂R/∂p` is `(R(p + h e_k) − R(p − h e_k)) / 2h` with `q̈`, `q̇`, `q`, `t`
/// held, and likewise for the rates and accelerations, with the step of
/// [`finite_difference_tangent`]. Cost: `6 P` evaluations of `rhs` and of `mass`.
pub fn finite_difference_prescribed_tangent<S, const N: usize, const P: usize>(
    sys: &S,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    qdd: &SVector<f64, N>,
    p: &Prescribed<P>,
) -> PrescribedTangent<N, P>
where
    S: Dynamics<N, P> + ?Sized,
{
    let residual = |pp: &Prescribed<P>| sys.mass(t, q, pp) * qdd - sys.rhs(t, q, qd, pp);
    let mut out = PrescribedTangent {
        value: SMatrix::<f64, N, P>::zeros(),
        rate: SMatrix::<f64, N, P>::zeros(),
        accel: SMatrix::<f64, N, P>::zeros(),
    };
    // s = 0, 1, 2: the values, rates, accelerations.
    for s in 0..3 {
        for k in 0..P {
            let (mut pp, mut pm) = (*p, *p);
            fn get<const P: usize>(pp: &mut Prescribed<P>, s: usize, k: usize) -> &mut f64 {
                match s {
                    0 => &mut pp.value[k],
                    1 => &mut pp.rate[k],
                    _ => &mut pp.accel[k],
                }
            }
            let x = *get(&mut pp, s, k);
            let h = FD_RELATIVE_STEP * x.abs().max(1.0);
            let (hp, hm) = ((x + h) - x, x - (x - h));
            *get(&mut pp, s, k) += hp;
            *get(&mut pm, s, k) -= hm;
            let col = (residual(&pp) - residual(&pm)) / (hp + hm);
            match s {
                0 => out.value.set_column(k, &col),
                1 => out.rate.set_column(k, &col),
                _ => out.accel.set_column(k, &col),
            }
        }
    }
    out
}

/// The derivatives of the accelerations `q̈ = M⁻¹ rhs` with respect to the prescribed values,
/// rates and accelerations, `−M⁻¹ ∂R/∂p` and so on, from tangents evaluated at that `q̈`.
/// `None` when `M` has no Cholesky factor.
pub fn prescribed_acceleration_jacobian<const N: usize, const P: usize>(
    tangent: &TangentMatrices<N>,
    prescribed: &PrescribedTangent<N, P>,
) -> Option<PrescribedTangent<N, P>> {
    let chol = tangent.mass.cholesky()?;
    Some(PrescribedTangent {
        value: -chol.solve(&prescribed.value),
        rate: -chol.solve(&prescribed.rate),
        accel: -chol.solve(&prescribed.accel),
    })
}

/// The Jacobian `∂q̈/∂q`, `∂q̈/∂q̇` of the accelerations `q̈ = M⁻¹ rhs`, from tangent matrices
/// evaluated at that `q̈`: `−M⁻¹ K_t` and `−M⁻¹ C_t`. `None` when `M` has no Cholesky factor.
pub fn acceleration_jacobian<const N: usize>(
    tangent: &TangentMatrices<N>,
) -> Option<(SMatrix<f64, N, N>, SMatrix<f64, N, N>)> {
    let chol = tangent.mass.cholesky()?;
    Some((
        -chol.solve(&tangent.stiffness),
        -chol.solve(&tangent.damping),
    ))
}

/// The Jacobian of the first-order form `[q̇; q̈]` with respect to `[q; q̇]`, row-major
/// in a slice of `(2N)²` values: `[[0, I], [∂q̈/∂q, ∂q̈/∂q̇]]` (see [`acceleration_jacobian`]).
pub fn first_order_jacobian<const N: usize>(
    dq: &SMatrix<f64, N, N>,
    dqd: &SMatrix<f64, N, N>,
    out: &mut [f64],
) {
    let n2 = 2 * N;
    debug_assert_eq!(out.len(), n2 * n2);
    out.fill(0.0);
    for i in 0..N {
        out[i * n2 + N + i] = 1.0;
        for j in 0..N {
            out[(N + i) * n2 + j] = dq[(i, j)];
            out[(N + i) * n2 + N + j] = dqd[(i, j)];
        }
    }
}
