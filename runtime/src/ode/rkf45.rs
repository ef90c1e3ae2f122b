//! The Runge–Kutta–Fehlberg 4(5) method with adaptive steps.
//!
//! **Which solution is propagated.** Both embedded solutions are computed from the same six
//! stages; their difference estimates the local error of the 4th-order one. By default the
//! 5th-order solution is propagated (local extrapolation, as GSL's `rkf45` does): it costs
//! nothing extra, and the accepted error estimate, being that of the 4th-order solution, is then
//! a conservative bound. [`Propagate::Fourth`] gives Fehlberg's original choice, for which the
//! estimate is the actual local error.
//!
//! **Output.** By default ([`Output::Step`]) the integrator steps exactly onto every requested
//! output time (the step is shortened to land on it), so outputs carry the full accuracy of the
//! method, with no interpolation error; the price is at most one shortened step per output
//! time. For a second-order system seen as `y = [q q̇]`, `y' = [q̇ q̈]`
//! ([`Output::SecondOrderHermite`]) the steps are the error control's own and the outputs
//! between them are interpolated: `q` by the quintic Hermite polynomial through `q, q̇, q̈` at
//! both ends of the step (local error O(h⁶)), `q̇` by its derivative (O(h⁵)), both below the
//! step's own error at the step sizes the tolerance selects.
//!
//! **Cost.** Six stage buffers, four state buffers and the per-component tolerances are
//! allocated once per call; the step loop allocates nothing, so with fixed-size states
//! (`SVector`, or `SMatrix` as [`simulate`](super::simulate) uses for `[q q̇]`) an integration
//! touches the heap only for its output. An accepted step costs 6 evaluations (5 stages and the
//! derivative at the new point, which is the next step's first stage), a rejected one 5. The
//! last stage (`c = 1`) is evaluated at exactly the time the step lands on, so a system that
//! caches its time-only inputs (as [`FirstOrder`](super::FirstOrder) does for the prescribed
//! motion) computes them once for both.

use nalgebra::allocator::Allocator;
use nalgebra::{DefaultAllocator, Dim, OMatrix};
use ode_solvers::System;

use super::{OdeError, Stats, Tolerances, validate_times};

/// An explicit embedded Runge–Kutta pair of six stages, as data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tableau {
    /// Nodes `c_i`.
    pub c: [f64; 6],
    /// Coupling coefficients `a_ij` (row `i` uses `a[i][0..i]`).
    pub a: [[f64; 5]; 6],
    /// Weights of the 5th-order solution.
    pub b5: [f64; 6],
    /// Weights of the 4th-order solution.
    pub b4: [f64; 6],
}

/// Fehlberg's 4(5) tableau (Fehlberg 1969; Hairer, Nørsett & Wanner, Table II.5.1).
pub const FEHLBERG: Tableau = Tableau {
    c: [0.0, 1.0 / 4.0, 3.0 / 8.0, 12.0 / 13.0, 1.0, 1.0 / 2.0],
    a: [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 4.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 32.0, 9.0 / 32.0, 0.0, 0.0, 0.0],
        [1932.0 / 2197.0, -7200.0 / 2197.0, 7296.0 / 2197.0, 0.0, 0.0],
        [439.0 / 216.0, -8.0, 3680.0 / 513.0, -845.0 / 4104.0, 0.0],
        [
            -8.0 / 27.0,
            2.0,
            -3544.0 / 2565.0,
            1859.0 / 4104.0,
            -11.0 / 40.0,
        ],
    ],
    b5: [
        16.0 / 135.0,
        0.0,
        6656.0 / 12825.0,
        28561.0 / 56430.0,
        -9.0 / 50.0,
        2.0 / 55.0,
    ],
    b4: [
        25.0 / 216.0,
        0.0,
        1408.0 / 2565.0,
        2197.0 / 4104.0,
        -1.0 / 5.0,
        0.0,
    ],
};

/// Which of the two embedded solutions becomes the new state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Propagate {
    /// Fehlberg's original: the 4th-order solution, whose error the estimate measures.
    Fourth,
    /// Local extrapolation: the 5th-order solution (more accurate, same cost).
    #[default]
    Fifth,
}

/// How [`rkf45`] obtains the state at the output times.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Output {
    /// Shorten the step to land exactly on every output time (any system).
    #[default]
    Step,
    /// Take the error control's steps and interpolate the outputs (landing only on the last
    /// one). Only for a state of `2 m` components `[q q̇]` whose derivative is `[q̇ q̈]`, i.e.
    /// `y'[i] = y[i + m]` for `i < m`, as [`FirstOrder`](super::FirstOrder) gives; checked at
    /// the initial point ([`OdeError::InvalidOption`] otherwise).
    SecondOrderHermite,
}

/// Settings of [`rkf45`].
#[derive(Clone, Debug, PartialEq)]
pub struct Rkf45Options {
    /// Local error tolerances.
    pub tolerances: Tolerances,
    /// First step; chosen automatically (Hairer, Nørsett & Wanner II.4) when `None`.
    pub h_init: Option<f64>,
    /// Smallest step allowed; a smaller request is a [`OdeError::StepSizeUnderflow`]. The f64
    /// resolution of `t` is always a floor.
    pub h_min: f64,
    /// Largest step allowed (may be infinite).
    pub h_max: f64,
    /// Budget of step attempts, accepted and rejected.
    pub max_steps: usize,
    /// Which embedded solution to propagate.
    pub propagate: Propagate,
    /// Safety factor of the step controller, in (0, 1].
    pub safety: f64,
    /// Smallest factor by which one step may shrink the next, in (0, 1).
    pub fac_min: f64,
    /// Largest factor by which one step may grow the next, > 1.
    pub fac_max: f64,
    /// How the output times are reached.
    pub output: Output,
}

impl Default for Rkf45Options {
    fn default() -> Self {
        Self {
            tolerances: Tolerances::default(),
            h_init: None,
            h_min: 0.0,
            h_max: f64::INFINITY,
            max_steps: 500_000,
            propagate: Propagate::Fifth,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 5.0,
            output: Output::Step,
        }
    }
}

impl Rkf45Options {
    /// Default options with the given scalar tolerances.
    pub fn with_tolerances(rtol: f64, atol: f64) -> Self {
        Self {
            tolerances: Tolerances::new(rtol, atol),
            ..Self::default()
        }
    }

    fn validate(&self, dim: usize) -> Result<(), OdeError> {
        self.tolerances.validate(dim)?;
        let bad = |name, value, expected| {
            Err(OdeError::InvalidOption {
                name,
                value,
                expected,
            })
        };
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return bad("h_init", h, "a finite step > 0");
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
        if !(self.safety > 0.0 && self.safety <= 1.0) {
            return bad("safety", self.safety, "a factor in (0, 1]");
        }
        if !(self.fac_min > 0.0 && self.fac_min < 1.0) {
            return bad("fac_min", self.fac_min, "a factor in (0, 1)");
        }
        if !(self.fac_max > 1.0 && self.fac_max.is_finite()) {
            return bad("fac_max", self.fac_max, "a finite factor > 1");
        }
        Ok(())
    }
}

/// The result of [`rkf45`]: the state at each requested time.
#[derive(Clone, Debug, PartialEq)]
pub struct OdeOutput<V> {
    /// The output times reached (all requested ones unless `stopped_at` is set).
    pub times: Vec<f64>,
    /// The state at each of `times`.
    pub states: Vec<V>,
    /// Cost of the integration.
    pub stats: Stats,
    /// Set when the system's `solout` returned `true`: the time of the stop.
    pub stopped_at: Option<f64>,
}

fn first_non_finite<R: Dim, C: Dim>(v: &OMatrix<f64, R, C>) -> Option<usize>
where
    DefaultAllocator: Allocator<R, C>,
{
    v.iter().position(|x| !x.is_finite())
}

/// `out = y + Σ_{j < S} w_j k_j` over every component, in one pass.
#[inline(always)]
fn combine<const S: usize, R: Dim, C: Dim>(
    out: &mut OMatrix<f64, R, C>,
    y: &OMatrix<f64, R, C>,
    k: &[OMatrix<f64, R, C>; 6],
    w: &[f64; 5],
) where
    DefaultAllocator: Allocator<R, C>,
{
    let ks: [&[f64]; S] = std::array::from_fn(|j| k[j].as_slice());
    for (i, (o, yi)) in out.as_mut_slice().iter_mut().zip(y.as_slice()).enumerate() {
        let mut d = 0.0;
        for j in 0..S {
            d += w[j] * ks[j][i];
        }
        *o = yi + d;
    }
}

/// A tolerance spread over a state's components (once per call, so the step loop reads an
/// array instead of matching the enum per component).
fn spread<R: Dim, C: Dim>(tol: &super::Tolerance, like: &OMatrix<f64, R, C>) -> OMatrix<f64, R, C>
where
    DefaultAllocator: Allocator<R, C>,
{
    let mut out = like.clone();
    for (i, v) in out.iter_mut().enumerate() {
        *v = tol.at(i);
    }
    out
}

/// Integrates `y' = f(t, y)`, `y(t0) = y0`, forward to every time of `times` (non-decreasing,
/// none before `t0`; a time equal to `t0` returns `y0`).
///
/// The state is any nalgebra matrix (a vector, or e.g. `[q q̇]` as two columns); its components
/// are taken in storage order (column-major), which is also the order of per-component
/// tolerances.
///
/// `system.solout` is called after every accepted step; returning `true` stops the
/// integration, and the output then holds the times reached, with `stopped_at` set.
///
/// # Errors
/// Invalid options or times; [`OdeError::StepSizeUnderflow`], [`OdeError::TooManySteps`] and
/// [`OdeError::NonFiniteDerivative`], each with the time reached.
pub fn rkf45<R, C, S>(
    system: &mut S,
    t0: f64,
    y0: &OMatrix<f64, R, C>,
    times: &[f64],
    options: &Rkf45Options,
) -> Result<OdeOutput<OMatrix<f64, R, C>>, OdeError>
where
    R: Dim,
    C: Dim,
    S: System<f64, OMatrix<f64, R, C>>,
    DefaultAllocator: Allocator<R, C>,
{
    let n = y0.len();
    options.validate(n)?;
    validate_times(t0, times)?;
    let tab = &FEHLBERG;
    let b = match options.propagate {
        Propagate::Fifth => tab.b5,
        Propagate::Fourth => tab.b4,
    };
    let e: [f64; 6] = std::array::from_fn(|j| tab.b5[j] - tab.b4[j]);
    let rtol = spread(&options.tolerances.rtol, y0);
    let atol = spread(&options.tolerances.atol, y0);

    let mut stats = Stats::default();
    let mut out = OdeOutput {
        times: Vec::with_capacity(times.len()),
        states: Vec::with_capacity(times.len()),
        stats,
        stopped_at: None,
    };
    let mut y = y0.clone();
    let mut t = t0;
    let mut idx = 0;
    while idx < times.len() && times[idx] <= t0 {
        out.times.push(times[idx]);
        out.states.push(y.clone());
        idx += 1;
    }
    if idx == times.len() {
        return Ok(out);
    }
    if let Some(c) = first_non_finite(&y) {
        return Err(OdeError::NonFiniteDerivative { t, component: c });
    }
    let t_end = times[times.len() - 1];
    let span = t_end - t0;
    let interpolate = options.output == Output::SecondOrderHermite;

    // Buffers, allocated once.
    let mut k: [OMatrix<f64, R, C>; 6] = std::array::from_fn(|_| y0.clone());
    let mut f_cur = y0.clone();
    let mut y_new = y0.clone();
    let mut y_stage = y0.clone();

    system.system(t, &y, &mut f_cur);
    stats.evaluations += 1;
    if let Some(c) = first_non_finite(&f_cur) {
        return Err(OdeError::NonFiniteDerivative { t, component: c });
    }
    if interpolate && !is_second_order(&y, &f_cur) {
        return Err(OdeError::InvalidOption {
            name: "output",
            value: n as f64,
            expected: "Output::Step unless the state is [q q̇] with derivative [q̇ q̈] \
                       (value: the number of components)",
        });
    }

    let mut h = match options.h_init {
        Some(h) => h,
        None => {
            // Hairer, Nørsett & Wanner, Solving ODEs I, II.4, with order 4.
            let norm = |v: &OMatrix<f64, R, C>| -> f64 {
                if n == 0 {
                    return 0.0;
                }
                let s: f64 = (0..n)
                    .map(|i| {
                        let sc = atol[i] + rtol[i] * y[i].abs();
                        (v[i] / sc).powi(2)
                    })
                    .sum();
                (s / n as f64).sqrt()
            };
            let d0 = norm(&y);
            let d1 = norm(&f_cur);
            let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
                1e-6 * span
            } else {
                0.01 * d0 / d1
            };
            h0 = h0.min(span).min(options.h_max);
            for i in 0..n {
                y_stage[i] = y[i] + h0 * f_cur[i];
            }
            system.system(t + h0, &y_stage, &mut k[1]);
            stats.evaluations += 1;
            k[1] -= &f_cur;
            let d2 = norm(&k[1]) / h0;
            if d2.is_finite() {
                let m = d1.max(d2);
                let h1 = if m <= 1e-15 {
                    (h0 * 1e-3).max(1e-6 * span)
                } else {
                    (0.01 / m).powf(0.2)
                };
                (100.0 * h0).min(h1)
            } else {
                h0
            }
        }
    };
    h = h.min(options.h_max).min(span).max(options.h_min);
    if h.is_nan() || h <= 0.0 {
        // A derivative too large for the automatic choice: start small, let the controller grow.
        h = 1e-6 * span;
    }

    let mut rejected_last = false;
    // Where the latest rejection found a non-finite stage, if it did.
    let mut non_finite_stage: Option<(f64, usize)> = None;

    while idx < times.len() {
        // With interpolation only the last output time is a step boundary.
        let target = if interpolate { t_end } else { times[idx] };
        let h_floor = options
            .h_min
            .max(10.0 * f64::EPSILON * t.abs().max(span.abs()));
        let mut h_try = h.min(options.h_max);
        let mut lands = false;
        if t + 1.01 * h_try >= target {
            h_try = target - t;
            lands = true;
            if h_try <= 10.0 * f64::EPSILON * t.abs().max(span.abs()) {
                // The output time lies within f64 resolution of t: it is reached.
                out.times.push(target);
                out.states.push(y.clone());
                idx += 1;
                continue;
            }
        } else if h_try < h_floor {
            return Err(match non_finite_stage {
                Some((ts, c)) => OdeError::NonFiniteDerivative {
                    t: ts,
                    component: c,
                },
                None => OdeError::StepSizeUnderflow {
                    t,
                    h: h_try,
                    h_min: h_floor,
                },
            });
        }
        if stats.accepted + stats.rejected >= options.max_steps {
            return Err(OdeError::TooManySteps {
                t,
                max_steps: options.max_steps,
            });
        }

        // The five new stages (the first is f_cur), each combined in one pass over the
        // components (`y + Σ_j (h a_sj) k_j`, the sum formed first). The last node is c = 1:
        // it is evaluated at t_new itself, the time the step ends on.
        let t_new = if lands { target } else { t + h_try };
        k[0].copy_from(&f_cur);
        for s in 1..6 {
            let w: [f64; 5] = std::array::from_fn(|j| h_try * tab.a[s][j]);
            match s {
                1 => combine::<1, _, _>(&mut y_stage, &y, &k, &w),
                2 => combine::<2, _, _>(&mut y_stage, &y, &k, &w),
                3 => combine::<3, _, _>(&mut y_stage, &y, &k, &w),
                4 => combine::<4, _, _>(&mut y_stage, &y, &k, &w),
                _ => combine::<5, _, _>(&mut y_stage, &y, &k, &w),
            }
            let ts = if tab.c[s] == 1.0 {
                t_new
            } else {
                t + tab.c[s] * h_try
            };
            system.system(ts, &y_stage, &mut k[s]);
        }
        stats.evaluations += 5;

        // New state and the error estimate scaled by atol + rtol · max(|y|, |y_new|), in one
        // pass; squares summed in four partial sums in a fixed order (shorter dependency
        // chain, and the same bits for every storage of the state).
        let wb: [f64; 6] = std::array::from_fn(|j| h_try * b[j]);
        let we: [f64; 6] = std::array::from_fn(|j| h_try * e[j]);
        let mut part = [0.0; 4];
        {
            let ks: [&[f64]; 6] = std::array::from_fn(|j| k[j].as_slice());
            let (ys, rt, at) = (y.as_slice(), rtol.as_slice(), atol.as_slice());
            for (i, yn) in y_new.as_mut_slice().iter_mut().enumerate() {
                let (mut db, mut de) = (0.0, 0.0);
                for j in 0..6 {
                    db += wb[j] * ks[j][i];
                    de += we[j] * ks[j][i];
                }
                *yn = ys[i] + db;
                let sc = ys[i].abs().max(yn.abs()) * rt[i] + at[i];
                let r = de / sc;
                part[i % 4] += r * r;
            }
        }
        let acc = (part[0] + part[1]) + (part[2] + part[3]);
        let err = if n == 0 { 0.0 } else { (acc / n as f64).sqrt() };

        if err.is_finite() && err <= 1.0 {
            system.system(t_new, &y_new, &mut k[0]);
            stats.evaluations += 1;
            if let Some(c) = first_non_finite(&k[0]) {
                return Err(OdeError::NonFiniteDerivative {
                    t: t_new,
                    component: c,
                });
            }
            if interpolate {
                while idx < times.len() && times[idx] < t_new {
                    let theta = (times[idx] - t) / (t_new - t);
                    let mut yo = y_new.clone();
                    second_order_hermite(&y, &f_cur, &y_new, &k[0], t_new - t, theta, &mut yo);
                    out.times.push(times[idx]);
                    out.states.push(yo);
                    idx += 1;
                }
            }
            std::mem::swap(&mut f_cur, &mut k[0]);
            std::mem::swap(&mut y, &mut y_new);
            t = t_new;
            stats.accepted += 1;
            non_finite_stage = None;
            if lands || interpolate {
                while idx < times.len() && times[idx] <= t {
                    out.times.push(times[idx]);
                    out.states.push(y.clone());
                    idx += 1;
                }
            }
            let mut fac = if err == 0.0 {
                options.fac_max
            } else {
                (options.safety * err.powf(-0.2)).clamp(options.fac_min, options.fac_max)
            };
            if rejected_last {
                fac = fac.min(1.0);
            }
            rejected_last = false;
            let proposed = h_try * fac;
            // A step shortened to land on an output time says nothing against the longer one.
            h = if lands { proposed.max(h) } else { proposed };
            h = h.min(options.h_max);
            if system.solout(t, &y, &f_cur) && idx < times.len() {
                out.stopped_at = Some(t);
                break;
            }
        } else {
            stats.rejected += 1;
            rejected_last = true;
            let fac = if err.is_finite() {
                (options.safety * err.powf(-0.2)).clamp(options.fac_min, 1.0)
            } else {
                non_finite_stage =
                    (1..6).find_map(|s| first_non_finite(&k[s]).map(|c| (t + tab.c[s] * h_try, c)));
                options.fac_min
            };
            h = h_try * fac;
            if h < h_floor {
                return Err(match non_finite_stage {
                    Some((ts, c)) => OdeError::NonFiniteDerivative {
                        t: ts,
                        component: c,
                    },
                    None => OdeError::StepSizeUnderflow {
                        t,
                        h,
                        h_min: h_floor,
                    },
                });
            }
        }
    }
    out.stats = stats;
    Ok(out)
}

/// Whether `y'[i] = y[i + m]` for the first half of an even-length state: the `[q q̇]` layout
/// that [`Output::SecondOrderHermite`] relies on.
fn is_second_order<R: Dim, C: Dim>(y: &OMatrix<f64, R, C>, f: &OMatrix<f64, R, C>) -> bool
where
    DefaultAllocator: Allocator<R, C>,
{
    let n = y.len();
    let m = n / 2;
    n % 2 == 0 && (0..m).all(|i| f[i] == y[i + m])
}

/// The state at `t0 + θ h` inside an accepted step from `(y0, f0)` to `(y1, f1)`, for the
/// `[q q̇]` layout: `q` from the quintic Hermite interpolant of `q, q̇ = y[m..], q̈ = f[m..]` at
/// both ends, `q̇` from its derivative.
fn second_order_hermite<R: Dim, C: Dim>(
    y0: &OMatrix<f64, R, C>,
    f0: &OMatrix<f64, R, C>,
    y1: &OMatrix<f64, R, C>,
    f1: &OMatrix<f64, R, C>,
    h: f64,
    theta: f64,
    out: &mut OMatrix<f64, R, C>,
) where
    DefaultAllocator: Allocator<R, C>,
{
    let (t, t2) = (theta, theta * theta);
    let (t3, t4, t5) = (t2 * t, t2 * t2, t2 * t2 * t);
    // Basis for: value at 0, h·slope at 0, h²·curvature at 0 and 1, h·slope at 1, value at 1.
    let w = [
        1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5,
        t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5,
        0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5),
        0.5 * (t3 - 2.0 * t4 + t5),
        -4.0 * t3 + 7.0 * t4 - 3.0 * t5,
        10.0 * t3 - 15.0 * t4 + 6.0 * t5,
    ];
    // Their derivatives in θ.
    let d = [
        -30.0 * t2 + 60.0 * t3 - 30.0 * t4,
        1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
        0.5 * (2.0 * t - 9.0 * t2 + 12.0 * t3 - 5.0 * t4),
        0.5 * (3.0 * t2 - 8.0 * t3 + 5.0 * t4),
        -12.0 * t2 + 28.0 * t3 - 15.0 * t4,
        30.0 * t2 - 60.0 * t3 + 30.0 * t4,
    ];
    let m = y0.len() / 2;
    for i in 0..m {
        let (p0, v0, a0) = (y0[i], y0[i + m], f0[i + m]);
        let (p1, v1, a1) = (y1[i], y1[i + m], f1[i + m]);
        let (hv0, hv1, hha0, hha1) = (h * v0, h * v1, h * h * a0, h * h * a1);
        out[i] = w[0] * p0 + w[1] * hv0 + w[2] * hha0 + w[3] * hha1 + w[4] * hv1 + w[5] * p1;
        out[i + m] =
            (d[0] * p0 + d[1] * hv0 + d[2] * hha0 + d[3] * hha1 + d[4] * hv1 + d[5] * p1) / h;
    }
}
