//! Generalized-α on the second-order form, with Newton iterations on the tangent matrices and
//! adaptive steps.
//!
//! **Scheme.** Chung & Hulbert's (1993) generalized-α in the form of Arnold & Brüls (2007),
//! the standard of flexible multibody codes: the equations of motion hold at the step's end,
//!
//! ```text
//! M(t₁, q₁) q̈₁ = rhs(t₁, q₁, q̇₁)
//! (1 − α_m) a₁ + α_m a₀ = (1 − α_f) q̈₁ + α_f q̈₀
//! q₁ = q₀ + h q̇₀ + h² ((½ − β) a₀ + β a₁)
//! q̇₁ = q̇₀ + h ((1 − γ) a₀ + γ a₁)
//! ```
//!
//! with an auxiliary acceleration `a`. For a linear system it has the same amplification
//! matrix as Chung and Hulbert's original; its parameters come from the spectral radius at
//! infinity `ρ∞ ∈ [0, 1]`: `α_m = (2ρ∞ − 1)/(ρ∞ + 1)`, `α_f = ρ∞/(ρ∞ + 1)`,
//! `γ = ½ + α_f − α_m`, `β = ¼ (γ + ½)²` — second order, unconditionally stable, with
//! high-frequency dissipation set by `ρ∞` and as little low-frequency dissipation as a
//! second-order one-step method allows (`ρ∞ = 1`: the trapezoidal rule, no dissipation;
//! `ρ∞ = 0`: annihilation of the highest modes in one step).
//!
//! **Newton.** The unknown is `q̈₁`; `a₁`, `q₁`, `q̇₁` are linear in it, so the Newton matrix is
//! `S = M + h γ c C_t + h² β c K_t` with `c = (1 − α_f)/(1 − α_m)` and the tangent matrices of
//! [`Dynamics::tangent`]. It is a modified Newton: the tangents are kept from step to step
//! and re-evaluated only when an iteration converges slowly or fails; `S` is factored (LU)
//! once per step attempt. The iteration stops when the estimated remaining error of
//! `[q₁; q̇₁]`, `η ‖Δ‖` with `η = θ/(1 − θ)` from the observed contraction `θ` (Hairer &
//! Wanner's rule), is below `newton_tol` in the norm of the error test, so it takes at least
//! two iterations (accepting the first on the previous step's `θ`, as RADAU5 does, let
//! unconverged accelerations through and stalled the step control), per unit step
//! like the error itself (what Newton leaves in `q̈₁` stays in `q̇₁` as `h δ` at every step).
//!
//! **Error estimate.** The step is compared with third-order Taylor predictions built from
//! the same accelerations, `q₀ + h q̇₀ + h² (q̈₀/3 + q̈₁/6)` for `q` and the trapezoidal rule
//! `q̇₀ + h (q̈₀ + q̈₁)/2` for `q̇`; the differences are `O(h³)` and, for Newmark's average
//! acceleration, exactly Zienkiewicz & Xie's (1991) estimate `(β − 1/6) h² (q̈₁ − q̈₀)`. The step
//! is accepted when their weighted RMS (the norm of [`Tolerances`]) is at most 1; the next step
//! is `h · clamp(safety · err^(−1/3), fac_min, fac_max)`.
//!
//! **Variable steps.** `a` approximates `q̈(t + (α_m − α_f) h)`, which depends on `h`; when the
//! step changes, its offset from `q̈` is rescaled by the ratio of the steps, and the first `a`
//! is `q̈₀ + (α_m − α_f) h₀ q⃛₀` with `q⃛₀` by one difference, so that changing steps keeps
//! second order.
//!
//! **Output.** Outputs between steps are cubic Hermite interpolants: of `q, q̇` at both ends
//! for `q`, of `q̇, q̈` for `q̇` (local error `O(h⁴)`, below the method's own).

use nalgebra::{SMatrix, SVector};

use super::adapter::{FirstOrder, Method, Solution};
use super::{OdeError, Stats, Tolerances, initial_time};
use crate::dynamics::{Dynamics, DynamicsError, Prescription};

/// The parameters of one generalized-α scheme.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeneralizedAlpha {
    /// Weight of the old auxiliary acceleration, `α_m`.
    pub alpha_m: f64,
    /// Weight of the old acceleration, `α_f`.
    pub alpha_f: f64,
    /// Newmark's `β`.
    pub beta: f64,
    /// Newmark's `γ`.
    pub gamma: f64,
}

impl GeneralizedAlpha {
    /// Chung and Hulbert's optimal parameters for a spectral radius at infinity `rho_inf`.
    ///
    /// # Errors
    /// [`OdeError::InvalidOption`] when `rho_inf` is not in `[0, 1]`.
    pub fn from_rho_inf(rho_inf: f64) -> Result<Self, OdeError> {
        if !(0.0..=1.0).contains(&rho_inf) {
            return Err(OdeError::InvalidOption {
                name: "rho_inf",
                value: rho_inf,
                expected: "a spectral radius at infinity in [0, 1]",
            });
        }
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 + alpha_f - alpha_m;
        let beta = 0.25 * (gamma + 0.5).powi(2);
        Ok(Self {
            alpha_m,
            alpha_f,
            beta,
            gamma,
        })
    }
}

/// Settings of [`generalized_alpha`].
#[derive(Clone, Debug, PartialEq)]
pub struct GeneralizedAlphaOptions {
    /// Local error tolerances, over `[q; q̇]` (`2 N` components for per-component ones).
    pub tolerances: Tolerances,
    /// Spectral radius at infinity, in `[0, 1]`.
    pub rho_inf: f64,
    /// First step; chosen from the initial derivatives when `None`.
    pub h_init: Option<f64>,
    /// With `Some(h)`, every step is `h` (the last one shortened onto the end) and the error
    /// test is skipped: for convergence studies.
    pub fixed_step: Option<f64>,
    /// Smallest step allowed.
    pub h_min: f64,
    /// Largest step allowed.
    pub h_max: f64,
    /// Budget of step attempts, accepted and rejected.
    pub max_steps: usize,
    /// Newton stops when its estimated remaining error is below this fraction of the error
    /// test's unit.
    pub newton_tol: f64,
    /// Newton iterations allowed per step attempt.
    pub max_newton: usize,
    /// Safety factor of the step controller, in (0, 1].
    pub safety: f64,
    /// Smallest factor by which one step may shrink the next, in (0, 1).
    pub fac_min: f64,
    /// Largest factor by which one step may grow the next, > 1.
    pub fac_max: f64,
}

impl Default for GeneralizedAlphaOptions {
    fn default() -> Self {
        Self {
            tolerances: Tolerances::default(),
            rho_inf: 0.8,
            h_init: None,
            fixed_step: None,
            h_min: 0.0,
            h_max: f64::INFINITY,
            max_steps: 500_000,
            newton_tol: 0.03,
            max_newton: 8,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 4.0,
        }
    }
}

impl GeneralizedAlphaOptions {
    fn validate(&self, dim: usize) -> Result<GeneralizedAlpha, OdeError> {
        self.tolerances.validate(dim)?;
        let bad = |name, value, expected| {
            Err(OdeError::InvalidOption {
                name,
                value,
                expected,
            })
        };
        for (name, h) in [("h_init", self.h_init), ("fixed_step", self.fixed_step)] {
            if let Some(h) = h {
                if !(h.is_finite() && h > 0.0) {
                    return bad(name, h, "a finite step > 0");
                }
            }
        }
        if !(self.h_min.is_finite() && self.h_min >= 0.0) {
            return bad("h_min", self.h_min, "a finite step >= 0");
        }
        if !(self.h_max > 0.0 && self.h_max >= self.h_min) {
            return bad("h_max", self.h_max, "a step > 0 and >= h_min");
        }
        if self.max_steps == 0 {
            return bad("max_steps", 0.0, "at least 1");
        }
        if self.max_newton == 0 {
            return bad("max_newton", 0.0, "at least 1");
        }
        if !(self.newton_tol > 0.0 && self.newton_tol <= 1.0) {
            return bad("newton_tol", self.newton_tol, "a fraction in (0, 1]");
        }
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return bad("safety", self.safety, "a factor in (0, 1]");
        }
        if !(self.fac_min > 0.0 && self.fac_min < 1.0) {
            return bad("fac_min", self.fac_min, "a factor in (0, 1)");
        }
        if !(self.fac_max > 1.0 && self.fac_max.is_finite()) {
            return bad("fac_max", self.fac_max, "a finite factor > 1");
        }
        GeneralizedAlpha::from_rho_inf(self.rho_inf)
    }
}

/// One accepted point of the integration.
#[derive(Clone, Copy)]
struct Point<const N: usize> {
    t: f64,
    q: SVector<f64, N>,
    qd: SVector<f64, N>,
    qdd: SVector<f64, N>,
}

/// Why a step attempt's Newton iteration did not converge.
enum NewtonFailure {
    /// Too slow, diverging or non-finite: retry with fresh tangents or a smaller step.
    Retry,
}

/// Integrates a model by generalized-α from `q(times[0]) = q0`, `q̇(times[0]) = qd0` and
/// returns `q`, `q̇` at every time of `times` (non-decreasing; the first is the initial time).
///
/// # Errors
/// [`OdeError::InvalidOption`] for a setting out of range (`rho_inf` outside `[0, 1]`…),
/// [`OdeError::InvalidTimes`], [`OdeError::StepSizeUnderflow`] when neither the error test nor
/// Newton's method can be satisfied, [`OdeError::TooManySteps`], and [`OdeError::Dynamics`] with
/// the time when the model fails (singular mass, non-finite values).
pub fn generalized_alpha<S, Pr, const N: usize, const P: usize>(
    sys: &S,
    prescription: &Pr,
    q0: &SVector<f64, N>,
    qd0: &SVector<f64, N>,
    times: &[f64],
    options: &GeneralizedAlphaOptions,
) -> Result<Solution<N>, OdeError>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    let t0 = initial_time(times, q0, qd0, &S::COORDINATES)?;
    let params = options.validate(2 * N)?;
    let drive = FirstOrder::<S, Pr, N, P>::new(sys, prescription);
    let mut solver = Integrator {
        drive: &drive,
        params,
        options,
        stats: Stats::default(),
        tangent: None,
        span: times.last().copied().unwrap_or(t0) - t0,
    };
    let out = solver.run(q0, qd0, times);
    if let Some(e) = drive.error() {
        return Err(e);
    }
    let (q, qd) = out?;
    Ok(Solution {
        times: times.to_vec(),
        q,
        qd,
        stats: solver.stats,
        method: Method::GeneralizedAlpha,
    })
}

/// The tangent matrices kept between steps: stiffness `K_t`, damping `C_t`, mass `M`.
type Tangents<const N: usize> = (SMatrix<f64, N, N>, SMatrix<f64, N, N>, SMatrix<f64, N, N>);

struct Integrator<'o, 'd, 'a, S, Pr, const N: usize, const P: usize> {
    drive: &'d FirstOrder<'a, S, Pr, N, P>,
    params: GeneralizedAlpha,
    options: &'o GeneralizedAlphaOptions,
    stats: Stats,
    /// The latest tangent matrices and whether they were evaluated in the current step.
    tangent: Option<(Tangents<N>, bool)>,
    /// The whole interval, for the error per unit step.
    span: f64,
}

type Trajectory<const N: usize> = (Vec<SVector<f64, N>>, Vec<SVector<f64, N>>);

impl<S, Pr, const N: usize, const P: usize> Integrator<'_, '_, '_, S, Pr, N, P>
where
    S: Dynamics<N, P>,
    Pr: Prescription<P>,
{
    fn sys(&self) -> &S {
        self.drive.system()
    }

    /// `q̈ = M⁻¹ rhs` at a point, or the model's error (recorded in the drive).
    fn accelerations(
        &mut self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> Result<SVector<f64, N>, OdeError> {
        self.stats.evaluations += 1;
        let sys = self.sys();
        let a = self
            .drive
            .with_prescribed(t, |p| sys.accelerations(t, q, qd, p))
            .ok_or(OdeError::Stopped { t })?
            .map_err(|source| OdeError::Dynamics { t, source })?;
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(OdeError::Dynamics {
                t,
                source: DynamicsError::NonFinite {
                    t,
                    what: format!("the acceleration of {}", S::COORDINATES[i]),
                },
            });
        }
        Ok(a)
    }

    /// The residual `M q̈ − rhs`, `None` when the prescribed motion failed (recorded).
    fn residual(
        &mut self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
    ) -> Option<SVector<f64, N>> {
        self.stats.evaluations += 1;
        let sys = self.sys();
        self.drive
            .with_prescribed(t, |p| sys.mass(t, q, p) * qdd - sys.rhs(t, q, qd, p))
    }

    fn evaluate_tangent(
        &mut self,
        t: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
    ) -> bool {
        self.stats.jacobian_evaluations += 1;
        if !S::EXACT_TANGENT {
            self.stats.evaluations += 4 * N;
        }
        let sys = self.sys();
        match self
            .drive
            .with_prescribed(t, |p| sys.tangent(t, q, qd, qdd, p))
        {
            Some(tm) if tm.is_finite() => {
                self.tangent = Some(((tm.stiffness, tm.damping, tm.mass), true));
                true
            }
            _ => false,
        }
    }

    /// Weighted RMS of `[x; v]` against the scales `atol + rtol · max(|y₀|, |y₁|)`.
    fn norm(
        &self,
        x: &SVector<f64, N>,
        v: &SVector<f64, N>,
        a: &Point<N>,
        b: (&SVector<f64, N>, &SVector<f64, N>),
    ) -> f64 {
        let tol = &self.options.tolerances;
        let mut sum = 0.0;
        for i in 0..N {
            let s = tol.atol.at(i) + tol.rtol.at(i) * a.q[i].abs().max(b.0[i].abs());
            sum += (x[i] / s).powi(2);
            let k = N + i;
            let s = tol.atol.at(k) + tol.rtol.at(k) * a.qd[i].abs().max(b.1[i].abs());
            sum += (v[i] / s).powi(2);
        }
        (sum / (2 * N) as f64).sqrt()
    }

    fn run(
        &mut self,
        q0: &SVector<f64, N>,
        qd0: &SVector<f64, N>,
        times: &[f64],
    ) -> Result<Trajectory<N>, OdeError> {
        let opts = self.options;
        let t0 = times[0];
        let t_end = *times.last().unwrap_or(&t0);
        let qdd0 = self.accelerations(t0, q0, qd0)?;
        let mut cur = Point {
            t: t0,
            q: *q0,
            qd: *qd0,
            qdd: qdd0,
        };
        let mut out_q = Vec::with_capacity(times.len());
        let mut out_qd = Vec::with_capacity(times.len());
        let mut next_out = 0;
        while next_out < times.len() && times[next_out] <= t0 {
            out_q.push(*q0);
            out_qd.push(*qd0);
            next_out += 1;
        }
        if next_out == times.len() {
            return Ok((out_q, out_qd));
        }
        let span = t_end - t0;
        let mut h = match (opts.fixed_step, opts.h_init) {
            (Some(h), _) | (None, Some(h)) => h,
            (None, None) => {
                // 1 % of the time over which the state changes by its own size (Hairer,
                // Nørsett & Wanner's first guess, in the error test's norm).
                let zero = SVector::<f64, N>::zeros();
                let d0 = self.norm(&cur.q, &cur.qd, &cur, (&zero, &zero));
                let d1 = self.norm(&cur.qd, &cur.qdd, &cur, (&zero, &zero));
                if d0 < 1e-5 || d1 < 1e-5 {
                    1e-6 * span
                } else {
                    0.01 * d0 / d1
                }
            }
        }
        .min(opts.h_max)
        .min(span);
        // The auxiliary acceleration, consistent with the first step (module docs).
        let delta = self.params.alpha_m - self.params.alpha_f;
        let probe_t = t0 + h;
        let probe_q = cur.q + cur.qd * h + cur.qdd * (0.5 * h * h);
        let probe_qd = cur.qd + cur.qdd * h;
        let jerk = (self.accelerations(probe_t, &probe_q, &probe_qd)? - cur.qdd) / h;
        let mut aux = cur.qdd + jerk * (delta * h);
        let mut h_aux = h;
        let mut last_rejected = false;
        let mut attempts = 0usize;
        while next_out < times.len() {
            attempts += 1;
            if attempts > opts.max_steps {
                return Err(OdeError::TooManySteps {
                    t: cur.t,
                    max_steps: opts.max_steps,
                });
            }
            let h_floor = opts
                .h_min
                .max(16.0 * f64::EPSILON * cur.t.abs().max(1e-300));
            if t_end - cur.t <= 16.0 * f64::EPSILON * cur.t.abs() {
                // The end, up to the rounding of sums of steps: the rest of the outputs.
                while next_out < times.len() {
                    out_q.push(cur.q);
                    out_qd.push(cur.qd);
                    next_out += 1;
                }
                break;
            }
            // Land on the end exactly rather than leave a sliver.
            if cur.t + 1.01 * h >= t_end {
                h = t_end - cur.t;
            }
            if h < h_floor {
                return Err(OdeError::StepSizeUnderflow {
                    t: cur.t,
                    h,
                    h_min: h_floor,
                });
            }
            if h != h_aux {
                aux = cur.qdd + (aux - cur.qdd) * (h / h_aux);
                h_aux = h;
            }
            let step = match self.attempt(&cur, &aux, h) {
                Ok(s) => s,
                Err(NewtonFailure::Retry) => {
                    if self.drive.has_error() {
                        return Err(self.drive.error().unwrap_or(OdeError::Stopped { t: cur.t }));
                    }
                    self.stats.rejected += 1;
                    last_rejected = true;
                    h *= 0.25;
                    continue;
                }
            };
            let (next, aux_next) = step;
            let err = if opts.fixed_step.is_some() {
                0.0
            } else {
                let h2 = h * h;
                let eq = next.q - cur.q - cur.qd * h - (cur.qdd / 3.0 + next.qdd / 6.0) * h2;
                let ev = next.qd - cur.qd - (cur.qdd + next.qdd) * (0.5 * h);
                // Error per unit step: this step's share of the tolerance is h / span.
                self.norm(&eq, &ev, &cur, (&next.q, &next.qd)) * (span / h)
            };
            if err > 1.0 || !err.is_finite() {
                self.stats.rejected += 1;
                let fac = if err.is_finite() {
                    (opts.safety * err.powf(-0.5)).clamp(opts.fac_min, 1.0)
                } else {
                    opts.fac_min
                };
                h *= fac;
                last_rejected = true;
                continue;
            }
            self.stats.accepted += 1;
            while next_out < times.len() && times[next_out] <= next.t {
                let (q, qd) = hermite(&cur, &next, times[next_out]);
                out_q.push(q);
                out_qd.push(qd);
                next_out += 1;
            }
            if opts.fixed_step.is_none() {
                let fac_max = if last_rejected { 1.0 } else { opts.fac_max };
                let fac = if err == 0.0 {
                    fac_max
                } else {
                    (opts.safety * err.powf(-0.5)).clamp(opts.fac_min, fac_max)
                };
                h = (h * fac).min(opts.h_max);
            }
            last_rejected = false;
            cur = next;
            aux = aux_next;
            // The tangents are now from an earlier step.
            if let Some((_, fresh)) = self.tangent.as_mut() {
                *fresh = false;
            }
        }
        Ok((out_q, out_qd))
    }

    /// One step of size `h` from `cur`: the new point and auxiliary acceleration.
    fn attempt(
        &mut self,
        cur: &Point<N>,
        aux: &SVector<f64, N>,
        h: f64,
    ) -> Result<(Point<N>, SVector<f64, N>), NewtonFailure> {
        let GeneralizedAlpha {
            alpha_m,
            alpha_f,
            beta,
            gamma,
        } = self.params;
        let t1 = cur.t + h;
        let c = (1.0 - alpha_f) / (1.0 - alpha_m);
        let dq_da = h * h * beta * c;
        let dv_da = h * gamma * c;
        let base_q = cur.q + cur.qd * h + aux * ((0.5 - beta) * h * h);
        let base_v = cur.qd + aux * ((1.0 - gamma) * h);
        let aux_of = |qdd: &SVector<f64, N>| {
            (qdd * (1.0 - alpha_f) + cur.qdd * alpha_f - aux * alpha_m) / (1.0 - alpha_m)
        };
        let state_of = |qdd: &SVector<f64, N>| {
            let a1 = aux_of(qdd);
            (base_q + a1 * (h * h * beta), base_v + a1 * (h * gamma))
        };
        // Two tries: with the kept tangents, then (if they were stale) with fresh ones.
        loop {
            let mut qdd = cur.qdd;
            let (mut q1, mut v1) = state_of(&qdd);
            if self.tangent.is_none() && !self.evaluate_tangent(t1, &q1, &v1, &qdd) {
                return Err(NewtonFailure::Retry);
            }
            let Some(((k, cd, m), fresh)) = self.tangent else {
                return Err(NewtonFailure::Retry);
            };
            let s = m + cd * dv_da + k * dq_da;
            self.stats.factorizations += 1;
            let Some(lu) = Lu::new(s) else {
                // A singular Newton matrix: retry with fresh tangents or a smaller step.
                if fresh {
                    self.tangent = None;
                    return Err(NewtonFailure::Retry);
                }
                self.tangent = None;
                continue;
            };
            let mut converged = false;
            let mut slow = false;
            let mut prev = f64::NAN;
            let mut eta = 1.0;
            for it in 0..self.options.max_newton {
                self.stats.newton_iterations += 1;
                let Some(r) = self.residual(t1, &q1, &v1, &qdd) else {
                    return Err(NewtonFailure::Retry);
                };
                let d = lu.solve(&(-r));
                if !d.iter().all(|x| x.is_finite()) {
                    break;
                }
                qdd += d;
                let dq = d * dq_da;
                let dv = d * dv_da;
                (q1, v1) = state_of(&qdd);
                // In the units of the error test, per unit step (see `run`): what Newton
                // leaves in q̈₁ stays in q̇₁ as h·δ at every step, span/h steps in all.
                let norm = self.norm(&dq, &dv, cur, (&q1, &v1)) * (self.span / h);
                if it > 0 {
                    let theta = norm / prev;
                    if theta.is_nan() || theta >= 0.99 {
                        break;
                    }
                    slow |= theta > 0.3 || it >= 3;
                    eta = theta / (1.0 - theta);
                }
                // Corrections at the rounding of the state itself end the iteration too
                // (a tight tolerance over many steps asks for more than f64 holds).
                let rounding = (0..N).all(|i| {
                    dq[i].abs() <= 64.0 * f64::EPSILON * q1[i].abs()
                        && dv[i].abs() <= 64.0 * f64::EPSILON * v1[i].abs()
                });
                if (it > 0 && eta * norm <= self.options.newton_tol) || norm == 0.0 || rounding {
                    converged = true;
                    break;
                }
                prev = norm;
            }
            if converged {
                if slow {
                    // Converged, but slowly: fresh tangents at the next step.
                    self.tangent = None;
                }
                let a1 = aux_of(&qdd);
                return Ok((
                    Point {
                        t: t1,
                        q: q1,
                        qd: v1,
                        qdd,
                    },
                    a1,
                ));
            }
            if fresh {
                self.tangent = None;
                return Err(NewtonFailure::Retry);
            }
            // Stale tangents: evaluate at the predictor and try again.
            let qdd = cur.qdd;
            let (q1, v1) = state_of(&qdd);
            if !self.evaluate_tangent(t1, &q1, &v1, &qdd) {
                return Err(NewtonFailure::Retry);
            }
        }
    }
}

/// An LU factorization with partial pivoting of a fixed-size matrix. (nalgebra's `lu` on
/// `SMatrix<f64, N, N>` needs `Const<N>: DimMin<Const<N>>`, a bound a solver generic over
/// `const N` cannot state.)
struct Lu<const N: usize> {
    lu: SMatrix<f64, N, N>,
    perm: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// `None` when a pivot is zero or not finite.
    fn new(mut a: SMatrix<f64, N, N>) -> Option<Self> {
        let mut perm = [0; N];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        for k in 0..N {
            let (piv, big) = (k..N)
                .map(|i| (i, a[(i, k)].abs()))
                .fold((k, -1.0), |m, x| if x.1 > m.1 { x } else { m });
            if !(big > 0.0 && big.is_finite()) {
                return None;
            }
            if piv != k {
                a.swap_rows(piv, k);
                perm.swap(piv, k);
            }
            let d = a[(k, k)];
            for i in k + 1..N {
                let f = a[(i, k)] / d;
                a[(i, k)] = f;
                for j in k + 1..N {
                    a[(i, j)] -= f * a[(k, j)];
                }
            }
        }
        Some(Self { lu: a, perm })
    }

    fn solve(&self, b: &SVector<f64, N>) -> SVector<f64, N> {
        let mut x = SVector::<f64, N>::from_fn(|i, _| b[self.perm[i]]);
        for i in 0..N {
            for j in 0..i {
                x[i] -= self.lu[(i, j)] * x[j];
            }
        }
        for i in (0..N).rev() {
            for j in i + 1..N {
                x[i] -= self.lu[(i, j)] * x[j];
            }
            x[i] /= self.lu[(i, i)];
        }
        x
    }
}

/// `q`, `q̇` at `t` in `[a.t, b.t]` by cubic Hermite interpolation (of `q, q̇` for `q`, of
/// `q̇, q̈` for `q̇`).
fn hermite<const N: usize>(
    a: &Point<N>,
    b: &Point<N>,
    t: f64,
) -> (SVector<f64, N>, SVector<f64, N>) {
    let h = b.t - a.t;
    if t >= b.t || h <= 0.0 {
        return (b.q, b.qd);
    }
    let s = (t - a.t) / h;
    let h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s);
    let h10 = s * (1.0 - s) * (1.0 - s);
    let h01 = s * s * (3.0 - 2.0 * s);
    let h11 = s * s * (s - 1.0);
    let q = a.q * h00 + a.qd * (h10 * h) + b.q * h01 + b.qd * (h11 * h);
    let qd = a.qd * h00 + a.qdd * (h10 * h) + b.qd * h01 + b.qdd * (h11 * h);
    (q, qd)
}
