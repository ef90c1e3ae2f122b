//! Linearisation of a model about one point of its motion, and the modes of the result.
//!
//! About a state `(q, q̇)` and the prescribed motion `p(t)` at time `t`, the first-order form
//! `x = [q; q̇]`, `ẋ = [q̇; q̈(q, q̇, p)]` has the state-space model
//!
//! ```text
//! ẋ = A x + B u,   y = C x + D u,
//! A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]],   B = [0; ∂q̈/∂u]
//! ```
//!
//! with the inputs `u` the prescribed accelerations `p̈` (and, for [`Inputs::All`], also the
//! values `p` and rates `ṗ`). The derivatives of `q̈ = M⁻¹ rhs` come from the model's tangent
//! matrices ([`Dynamics::tangent`], [`Dynamics::prescribed_tangent`]) evaluated at the
//! acceleration of the operating point, so a state-dependent mass is differentiated too;
//! whether those are exact or finite differences is the model's business.
//!
//! The outputs are the coordinates and any linear combinations of them the caller names (for
//! the 3-RPR stage, the deflections `W_i(x) = Σ_j φ_j(x) δ_ij`); they read no input, so
//! `D = 0`.
//!
//! [`modes`] finds the eigenvalues of `A` (after a diagonal balancing, exact in binary, which
//! keeps the accuracy of a matrix whose stiffness block is 1e10 times its identity block) and
//! reports each oscillation once: natural frequency `|λ|`, and damping ratio `−Re λ / |λ|`.

use nalgebra::{DMatrix, SVector};

use crate::dynamics::{Dynamics, DynamicsError, Prescribed};
use crate::ode::{acceleration_jacobian, prescribed_acceleration_jacobian};

/// Which prescribed quantities are inputs of the linear model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inputs {
    /// The prescribed accelerations `p̈` (named `<p>_ddot`): the way a drive acts on the
    /// flexible coordinates through `N a_p`.
    Accelerations,
    /// The values `p`, the rates `ṗ` (`<p>_dot`) and the accelerations `p̈` (`<p>_ddot`),
    /// in that order, each in the model's prescribed order.
    All,
}

/// An output of the linear model that is a linear combination of the coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputRow {
    /// The output's name.
    pub name: String,
    /// Its coefficient on each coordinate, in the model's coordinate order.
    pub coefficients: Vec<f64>,
}

/// The linear state-space model `ẋ = A x + B u`, `y = C x + D u` about one point.
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpace {
    /// The time of the operating point, s.
    pub t: f64,
    /// State names: the coordinates, then their rates `<q>_dot`.
    pub state: Vec<String>,
    /// Input names: `<p>_ddot` (and, with [`Inputs::All`], `<p>` and `<p>_dot` first).
    pub inputs: Vec<String>,
    /// Output names: the coordinates, then the caller's [`OutputRow`]s.
    pub outputs: Vec<String>,
    /// `A`, `2N × 2N`.
    pub a: DMatrix<f64>,
    /// `B`, `2N × inputs`.
    pub b: DMatrix<f64>,
    /// `C`, `outputs × 2N`.
    pub c: DMatrix<f64>,
    /// `D`, `outputs × inputs` (zero: no output reads an input).
    pub d: DMatrix<f64>,
}

/// One mode of a linear model: a complex-conjugate pair of eigenvalues of `A`, or one real
/// eigenvalue.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Real part of the eigenvalue (of the one with positive imaginary part, for a pair), 1/s.
    pub re: f64,
    /// Imaginary part, rad/s (zero for a real eigenvalue).
    pub im: f64,
    /// Natural frequency `|λ|`, rad/s.
    pub omega_rad_s: f64,
    /// `|λ| / 2π`, Hz.
    pub freq_hz: f64,
    /// Damping ratio `−Re λ / |λ|`: 0 for an undamped oscillation, 1 for a decaying and −1
    /// for a growing real eigenvalue (and −1 for λ = 0, as MATLAB's `damp` has it).
    pub damping_ratio: f64,
}

impl Mode {
    /// The signed square of the frequency: `ω²` for an oscillation, `−|λ|²` for a real
    /// eigenvalue (a divergent or decaying motion, beyond a critical speed). It passes
    /// through zero where a frequency falls to zero.
    pub fn signed_omega_squared(&self) -> f64 {
        if self.im > 0.0 {
            self.omega_rad_s * self.omega_rad_s
        } else {
            -self.omega_rad_s * self.omega_rad_s
        }
    }
}

/// Why a linearisation or its eigen-analysis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    /// The model could not be evaluated at the operating point.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A tangent matrix has a NaN or infinite entry.
    #[error("the {which} at t = {t} s has a non-finite entry; check the operating point")]
    NonFinite {
        /// Which matrix.
        which: &'static str,
        /// Time of the operating point, s.
        t: f64,
    },
    /// An output row does not have one coefficient per coordinate.
    #[error("output `{name}` has {got} coefficients for {expected} coordinates")]
    OutputLength {
        /// The output.
        name: String,
        /// Coefficients given.
        got: usize,
        /// Coordinates of the model.
        expected: usize,
    },
    /// The eigenvalue iteration did not converge.
    #[error("the eigenvalues of the {n} × {n} matrix A did not converge")]
    Eigenvalues {
        /// Size of A.
        n: usize,
    },
    /// A matrix with NaN or infinite entries has no eigenvalues to report.
    #[error("A has a non-finite entry; no modes")]
    NonFiniteA,
}

/// The state-space model of `sys` about `(q, q̇)` at time `t` with the prescribed motion `p`.
///
/// `extra` adds outputs beyond the coordinates. Cost: one acceleration, one
/// [`Dynamics::tangent`] and one [`Dynamics::prescribed_tangent`].
///
/// # Errors
/// A singular mass matrix or a non-finite tangent at the operating point, or an output row
/// of the wrong length.
pub fn linearize<S, const N: usize, const P: usize>(
    sys: &S,
    t: f64,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
    p: &Prescribed<P>,
    inputs: Inputs,
    extra: &[OutputRow],
) -> Result<StateSpace, LinearizeError>
where
    S: Dynamics<N, P> + ?Sized,
{
    for row in extra {
        if row.coefficients.len() != N {
            return Err(LinearizeError::OutputLength {
                name: row.name.clone(),
                got: row.coefficients.len(),
                expected: N,
            });
        }
    }
    let qdd = sys.accelerations(t, q, qd, p)?;
    let tangent = sys.tangent(t, q, qd, &qdd, p);
    if !tangent.is_finite() {
        return Err(LinearizeError::NonFinite {
            which: "tangent stiffness or damping",
            t,
        });
    }
    let prescribed = sys.prescribed_tangent(t, q, qd, &qdd, p);
    if !prescribed.is_finite() {
        return Err(LinearizeError::NonFinite {
            which: "derivative with respect to the prescribed motion",
            t,
        });
    }
    let singular = LinearizeError::Dynamics(DynamicsError::SingularMass { t });
    let (dq, dqd) = acceleration_jacobian(&tangent).ok_or_else(|| singular.clone())?;
    let dp = prescribed_acceleration_jacobian(&tangent, &prescribed).ok_or(singular)?;

    let n2 = 2 * N;
    let mut a = DMatrix::zeros(n2, n2);
    for i in 0..N {
        a[(i, N + i)] = 1.0;
        for j in 0..N {
            a[(N + i, j)] = dq[(i, j)];
            a[(N + i, N + j)] = dqd[(i, j)];
        }
    }

    let mut input_names = Vec::new();
    let mut blocks = Vec::new();
    if inputs == Inputs::All {
        input_names.extend(S::PRESCRIBED.iter().map(|s| s.to_string()));
        blocks.push(&dp.value);
        input_names.extend(S::PRESCRIBED.iter().map(|s| format!("{s}_dot")));
        blocks.push(&dp.rate);
    }
    input_names.extend(S::PRESCRIBED.iter().map(|s| format!("{s}_ddot")));
    blocks.push(&dp.accel);
    let mut b = DMatrix::zeros(n2, input_names.len());
    for (k, block) in blocks.iter().enumerate() {
        for i in 0..N {
            for j in 0..P {
                b[(N + i, k * P + j)] = block[(i, j)];
            }
        }
    }

    let mut outputs: Vec<String> = S::COORDINATES.iter().map(|s| s.to_string()).collect();
    outputs.extend(extra.iter().map(|r| r.name.clone()));
    let mut c = DMatrix::zeros(outputs.len(), n2);
    for i in 0..N {
        c[(i, i)] = 1.0;
    }
    for (r, row) in extra.iter().enumerate() {
        for (j, v) in row.coefficients.iter().enumerate() {
            c[(N + r, j)] = *v;
        }
    }
    let d = DMatrix::zeros(outputs.len(), input_names.len());

    let mut state: Vec<String> = S::COORDINATES.iter().map(|s| s.to_string()).collect();
    state.extend(S::COORDINATES.iter().map(|s| format!("{s}_dot")));
    Ok(StateSpace {
        t,
        state,
        inputs: input_names,
        outputs,
        a,
        b,
        c,
        d,
    })
}

/// Scales `m` by a diagonal similarity `D⁻¹ m D` with powers of two (so exactly) until each
/// row and column have comparable norms (Parlett and Reinsch's balancing, as LAPACK's
/// `dgebal` does without permutations). The eigenvalues are unchanged; their rounding error,
/// about `ε ‖m‖`, shrinks with the norm.
fn balance(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    let mut done = false;
    while !done {
        done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / 2.0;
            while c < g {
                f *= 2.0;
                c *= 4.0;
            }
            g = r * 2.0;
            while c > g {
                f /= 2.0;
                c /= 4.0;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 0..n {
                    m[(i, j)] /= f;
                    m[(j, i)] *= f;
                }
            }
        }
    }
}

/// The modes of a state matrix `A`: each complex-conjugate pair of eigenvalues once (the one
/// with positive imaginary part), each real eigenvalue once, sorted by natural frequency
/// (then by damping ratio).
///
/// # Errors
/// A non-finite `A`, or an eigenvalue iteration that does not converge.
pub fn modes(a: &DMatrix<f64>) -> Result<Vec<Mode>, LinearizeError> {
    let n = a.nrows();
    if a.iter().any(|v| !v.is_finite()) {
        return Err(LinearizeError::NonFiniteA);
    }
    let mut m = a.clone();
    balance(&mut m);
    let schur = nalgebra::Schur::try_new(m, f64::EPSILON, 1000 * n.max(1))
        .ok_or(LinearizeError::Eigenvalues { n })?;
    let mut out: Vec<Mode> = schur
        .complex_eigenvalues()
        .iter()
        .filter(|l| l.im >= 0.0)
        .map(|l| {
            let omega = l.norm();
            Mode {
                re: l.re,
                im: l.im,
                omega_rad_s: omega,
                freq_hz: omega / (2.0 * std::f64::consts::PI),
                damping_ratio: if omega > 0.0 { -l.re / omega } else { -1.0 },
            }
        })
        .collect();
    out.sort_by(|x, y| {
        x.omega_rad_s
            .total_cmp(&y.omega_rad_s)
            .then(x.damping_ratio.total_cmp(&y.damping_ratio))
    });
    Ok(out)
}

/// The first rate `r ≥ 0` at which `f(r)` — the signed squared frequency of the lowest mode,
/// [`Mode::signed_omega_squared`], of a model spinning at `r` — reaches zero: the critical
/// speed of a spinning link. `f` is searched on `[0, r_max]` by doubling from `r_guess`,
/// then the zero is refined in `r²` by the Illinois variant of regula falsi (exact in one
/// step when `f` is linear in `r²`, as `ω² = ω₀² − r²` is) to `rtol` relative.
///
/// `Ok(None)` when `f` does not change sign on `[0, r_max]`.
///
/// # Errors
/// Whatever `f` returns.
pub fn critical_rate<E>(
    mut f: impl FnMut(f64) -> Result<f64, E>,
    r_guess: f64,
    r_max: f64,
    rtol: f64,
) -> Result<Option<f64>, E> {
    let mut lo = 0.0_f64;
    let mut f_lo = f(lo)?;
    if f_lo <= 0.0 {
        return Ok(Some(0.0));
    }
    let mut hi = r_guess.min(r_max);
    let mut f_hi = f(hi)?;
    while f_hi > 0.0 {
        if hi >= r_max {
            return Ok(None);
        }
        lo = hi;
        f_lo = f_hi;
        hi = (2.0 * hi).min(r_max);
        f_hi = f(hi)?;
    }
    // Regula falsi in s = r², Illinois: halve the weight of an end kept twice in a row.
    let (mut s_lo, mut s_hi) = (lo * lo, hi * hi);
    let mut side = 0;
    for _ in 0..200 {
        let s = (s_lo * f_hi - s_hi * f_lo) / (f_hi - f_lo);
        let fs = f(s.sqrt())?;
        if fs > 0.0 {
            s_lo = s;
            f_lo = fs;
            if side == -1 {
                f_hi /= 2.0;
            }
            side = -1;
        } else {
            s_hi = s;
            f_hi = fs;
            if side == 1 {
                f_lo /= 2.0;
            }
            side = 1;
        }
        if fs == 0.0 || (s_hi - s_lo) <= rtol * s_hi {
            break;
        }
    }
    // The zero lies in [s_lo, s_hi]; the interpolated point is the best estimate.
    let s = if f_hi == f_lo {
        0.5 * (s_lo + s_hi)
    } else {
        (s_lo * f_hi - s_hi * f_lo) / (f_hi - f_lo)
    };
    Ok(Some(s.clamp(s_lo, s_hi).sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_keeps_the_eigenvalues_of_a_badly_scaled_oscillator() {
        // ẍ = −ω² x with ω = 1e5: A = [[0, 1], [−1e10, 0]], eigenvalues ±1e5 i.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1e10, 0.0]);
        let m = modes(&a).unwrap();
        assert_eq!(m.len(), 1);
        assert!((m[0].omega_rad_s / 1e5 - 1.0).abs() < 1e-14, "{m:?}");
        assert!(m[0].damping_ratio.abs() < 1e-14);
    }

    #[test]
    fn damped_and_real_modes_follow_matlab_damp() {
        // ẍ + 2ζω ẋ + ω² x = 0 with ζ = 0.1, ω = 3; and a real pair ẍ = 4 x (λ = ±2).
        let (z, w) = (0.1, 3.0);
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0,
                1.0,
                0.0,
                0.0,
                -w * w,
                -2.0 * z * w,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                1.0,
                0.0,
                0.0,
                4.0,
                0.0,
            ],
        );
        let m = modes(&a).unwrap();
        assert_eq!(m.len(), 3, "{m:?}");
        // Sorted by ω, then ζ: λ = 2 (ζ = −1), λ = −2 (ζ = 1), then the damped pair.
        assert!((m[0].omega_rad_s - 2.0).abs() < 1e-14 && m[0].damping_ratio == -1.0);
        assert!((m[1].omega_rad_s - 2.0).abs() < 1e-14 && m[1].damping_ratio == 1.0);
        assert!((m[2].omega_rad_s - w).abs() < 1e-14);
        assert!((m[2].damping_ratio - z).abs() < 1e-14);
        assert!((m[2].im - w * (1.0 - z * z).sqrt()).abs() < 1e-13);
        assert!(m[0].signed_omega_squared() < 0.0 && m[2].signed_omega_squared() > 0.0);
    }

    #[test]
    fn critical_rate_finds_the_zero_of_a_falling_frequency() {
        // ω² = ω0² − r² vanishes at r = ω0, found in one interpolation.
        let mut calls = 0;
        let r = critical_rate(
            |r| {
                calls += 1;
                Ok::<_, ()>(3.0e4f64.powi(2) - r * r)
            },
            1e3,
            1e6,
            1e-12,
        )
        .unwrap()
        .unwrap();
        assert!((r / 3.0e4 - 1.0).abs() < 1e-12, "{r}");
        assert!(calls < 12, "{calls}");
        // A curve that is not linear in r² converges too; one without a zero gives None.
        let r = critical_rate(|r| Ok::<_, ()>(1.0 - r.powi(4)), 0.1, 10.0, 1e-12)
            .unwrap()
            .unwrap();
        assert!((r - 1.0).abs() < 1e-10, "{r}");
        assert_eq!(
            critical_rate(|r| Ok::<_, ()>(1.0 + r), 0.1, 10.0, 1e-12).unwrap(),
            None
        );
    }
}
