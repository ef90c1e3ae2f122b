//! The yardstick of the default simulation: the 3-RPR stage at r = 3 driven along (5.4),
//! integrated by RKF45, written by hand the way a careful programmer would, with nothing
//! general about it — to say how far the product's general path (drive, adapter, generated
//! model, generic RKF45) is from the cost of the arithmetic itself.
//!
//! - **Equations** (3.17) with `M⁻¹` folded into every constant: per chain
//!   `δ̈ = (B1 β̇² − B0) δ − (u B2 + B3) β̈ − B4 u̇ β̇`, with `B1 = M⁻¹ ρ1 Q¹`, `B0 = M⁻¹ K0`,
//!   `B2 = M⁻¹ ρ1 Q²`, `B3 = M⁻¹ ρ1 (Q³ + L_f Q²)`, `B4 = 2 M⁻¹ ρ1 Q²` (the mass block is
//!   the same for the three chains), all computed once from [`Hand`]'s integrals.
//! - **Prescribed motion** in closed form: (5.4) at constant orientation moves every leg
//!   vector by the same `(x_f, y_f) f(t)`, so per evaluation there is one `sin_cos`, and per
//!   chain one `sqrt` (the leg length) and one division; only what (3.17) reads is formed
//!   (`u`, `u̇`, `β̇`, `β̈`).
//! - **RKF45**: the runtime's tableau, initial step (Hairer, Nørsett & Wanner II.4), error
//!   norm (four partial sums), step controller and quintic Hermite output, on `[f64; 18]`,
//!   so the step sequence is the runtime's and the time per evaluation is comparable.
//!
//! Checked against the generated model before any timing ([`check`]).

use flexdyn_runtime::nalgebra::{SMatrix, SVector};
use flexdyn_runtime::ode::{FEHLBERG, Method, Tolerances, simulate};
use flexdyn_runtime::trajectory::{Drive, Paper54, Trajectory};
use flexdyn_runtime::{Dynamics, Prescription};

use super::Hand;

/// Modes per link, coordinates, state length.
const R: usize = 3;
const N: usize = 9;
const S: usize = 2 * N;

/// The hand-written model and drive, constants folded.
#[derive(Clone, Debug)]
pub struct Yardstick {
    /// `M⁻¹ ρ1 Q¹` (multiplies β̇² δ).
    b1: [[f64; R]; R],
    /// `M⁻¹ K0`.
    b0: [[f64; R]; R],
    /// `M⁻¹ ρ1 Q²` (multiplies u β̈).
    b2: [f64; R],
    /// `M⁻¹ ρ1 (Q³ + L_f Q²)` (multiplies β̈).
    b3: [f64; R],
    /// `2 M⁻¹ ρ1 Q²` (multiplies u̇ β̇).
    b4: [f64; R],
    /// Leg vectors `P_i − A_i` at the start pose.
    d0: [[f64; 2]; 3],
    /// Strokes, duration, `2π / t_f`, `1 / t_f`, `1 / 2π`, the legs' rest length.
    x_f: f64,
    y_f: f64,
    t_f: f64,
    w: f64,
    inv_tf: f64,
    inv_2pi: f64,
    rest: f64,
}

impl Yardstick {
    /// Folds the constants of `hand` (the paper's (3.17), r = 3) and of the drive.
    pub fn new(hand: &Hand<R, N>, drive: &Drive<Paper54>) -> Self {
        let block = SMatrix::<f64, R, R>::from_fn(|j, k| hand.mass[(j, k)]);
        let minv = block.try_inverse().expect("mass block invertible");
        let mat = |a: &[[f64; R]; R]| -> [[f64; R]; R] {
            std::array::from_fn(|j| {
                std::array::from_fn(|k| (0..R).map(|l| minv[(j, l)] * a[l][k]).sum())
            })
        };
        let vec = |a: &[f64; R]| -> [f64; R] {
            std::array::from_fn(|j| (0..R).map(|l| minv[(j, l)] * a[l]).sum())
        };
        let tr = drive.trajectory();
        let geometry = drive.kinematics().geometry();
        let start = tr.start();
        let (base, joints) = (geometry.base_joints(), geometry.platform_joints(&start));
        let w = 2.0 * std::f64::consts::PI / tr.t_f;
        Self {
            b1: mat(&hand.q1),
            b0: mat(&hand.k0),
            b2: vec(&hand.q2),
            b3: vec(&hand.q3),
            b4: vec(&hand.q2x2),
            d0: std::array::from_fn(|i| [joints[i].x - base[i].x, joints[i].y - base[i].y]),
            x_f: tr.x_f,
            y_f: tr.y_f,
            t_f: tr.t_f,
            w,
            inv_tf: 1.0 / tr.t_f,
            inv_2pi: 1.0 / (2.0 * std::f64::consts::PI),
            rest: geometry.rest_length(),
        }
    }

    /// `(u, u̇, β̇, β̈)` of every chain at `t`.
    #[inline(always)]
    pub fn drive(&self, t: f64) -> [[f64; 4]; 3] {
        let tc = t.clamp(0.0, self.t_f);
        let (s, c) = (self.w * tc).sin_cos();
        let held = t != tc;
        let f = tc * self.inv_tf - s * self.inv_2pi;
        let (fd, fdd) = if held {
            (0.0, 0.0)
        } else {
            ((1.0 - c) * self.inv_tf, self.w * s * self.inv_tf)
        };
        let (vx, vy, ax, ay) = (self.x_f * fd, self.y_f * fd, self.x_f * fdd, self.y_f * fdd);
        std::array::from_fn(|i| {
            let dx = self.d0[i][0] + self.x_f * f;
            let dy = self.d0[i][1] + self.y_f * f;
            let len = (dx * dx + dy * dy).sqrt();
            let inv = 1.0 / len;
            let (ex, ey) = (dx * inv, dy * inv);
            let ud = ex * vx + ey * vy;
            let bd = (ex * vy - ey * vx) * inv;
            let bdd = ((ex * ay - ey * ax) - 2.0 * ud * bd) * inv;
            [len - self.rest, ud, bd, bdd]
        })
    }

    /// `y' = [q̇; q̈]` for `y = [q; q̇]`.
    #[inline(always)]
    pub fn derivative(&self, t: f64, y: &[f64; S], dy: &mut [f64; S]) {
        let p = self.drive(t);
        dy[..N].copy_from_slice(&y[N..]);
        for (i, [u, ud, bd, bdd]) in p.into_iter().enumerate() {
            let (b2, s) = (bd * bd, ud * bd);
            let q = &y[i * R..i * R + R];
            for j in 0..R {
                let mut a = -(u * self.b2[j] + self.b3[j]) * bdd - self.b4[j] * s;
                for ((b1, b0), qk) in self.b1[j].iter().zip(&self.b0[j]).zip(q) {
                    a += (b1 * b2 - b0) * qk;
                }
                dy[N + i * R + j] = a;
            }
        }
    }

    /// The accelerations at `(t, q, q̇)` (q̇ is not read by (3.17)).
    pub fn accelerations(&self, t: f64, q: &[f64; N], qd: &[f64; N]) -> [f64; N] {
        let mut y = [0.0; S];
        y[..N].copy_from_slice(q);
        y[N..].copy_from_slice(qd);
        let mut dy = [0.0; S];
        self.derivative(t, &y, &mut dy);
        std::array::from_fn(|k| dy[N + k])
    }

    /// RKF45 from rest at `times[0]` to every time of `times` at `rtol`, `atol`: the states
    /// `[q; q̇]` and the number of evaluations. The runtime's algorithm with its default
    /// options (5th order propagated, safety 0.9, factors in [0.2, 5], interpolated output).
    pub fn simulate(&self, times: &[f64], rtol: f64, atol: f64) -> (Vec<[f64; S]>, usize) {
        let tab = &FEHLBERG;
        let e: [f64; 6] = std::array::from_fn(|j| tab.b5[j] - tab.b4[j]);
        let t0 = times[0];
        let t_end = times[times.len() - 1];
        let span = t_end - t0;
        let mut y = [0.0; S];
        let mut out = Vec::with_capacity(times.len());
        out.push(y);
        let mut idx = 1;
        let mut t = t0;
        let mut f_cur = [0.0; S];
        self.derivative(t, &y, &mut f_cur);
        let mut evals = 1;
        let norm = |v: &[f64; S], y: &[f64; S]| -> f64 {
            let s: f64 = (0..S)
                .map(|i| (v[i] / (atol + rtol * y[i].abs())).powi(2))
                .sum();
            (s / S as f64).sqrt()
        };
        let mut k = [[0.0; S]; 6];
        let mut y_stage = [0.0; S];
        let mut h = {
            let (d0, d1) = (norm(&y, &y), norm(&f_cur, &y));
            let h0 = if d0 < 1e-5 || d1 < 1e-5 {
                1e-6 * span
            } else {
                0.01 * d0 / d1
            }
            .min(span);
            for ((ys, yi), fi) in y_stage.iter_mut().zip(&y).zip(&f_cur) {
                *ys = yi + h0 * fi;
            }
            self.derivative(t + h0, &y_stage, &mut k[1]);
            evals += 1;
            for (k1, fi) in k[1].iter_mut().zip(&f_cur) {
                *k1 -= fi;
            }
            let d2 = norm(&k[1], &y) / h0;
            let m = d1.max(d2);
            let h1 = if m <= 1e-15 {
                (h0 * 1e-3).max(1e-6 * span)
            } else {
                (0.01 / m).powf(0.2)
            };
            (100.0 * h0).min(h1).min(span)
        };
        let mut rejected_last = false;
        let mut y_new = [0.0; S];
        while idx < times.len() {
            let mut h_try = h;
            let mut lands = false;
            if t + 1.01 * h_try >= t_end {
                h_try = t_end - t;
                lands = true;
            }
            let t_new = if lands { t_end } else { t + h_try };
            k[0] = f_cur;
            for s in 1..6 {
                let w: [f64; 5] = std::array::from_fn(|j| h_try * tab.a[s][j]);
                for (i, (o, yi)) in y_stage.iter_mut().zip(&y).enumerate() {
                    let mut d = 0.0;
                    for j in 0..s {
                        d += w[j] * k[j][i];
                    }
                    *o = yi + d;
                }
                let ts = if s == 4 { t_new } else { t + tab.c[s] * h_try };
                self.derivative(ts, &y_stage, &mut k[s]);
            }
            evals += 5;
            let wb: [f64; 6] = std::array::from_fn(|j| h_try * tab.b5[j]);
            let we: [f64; 6] = std::array::from_fn(|j| h_try * e[j]);
            let mut part = [0.0; 4];
            for i in 0..S {
                let (mut db, mut de) = (0.0, 0.0);
                for j in 0..6 {
                    db += wb[j] * k[j][i];
                    de += we[j] * k[j][i];
                }
                y_new[i] = y[i] + db;
                let sc = y[i].abs().max(y_new[i].abs()) * rtol + atol;
                let r = de / sc;
                part[i % 4] += r * r;
            }
            let err = (((part[0] + part[1]) + (part[2] + part[3])) / S as f64).sqrt();
            if err <= 1.0 {
                let mut f_new = [0.0; S];
                self.derivative(t_new, &y_new, &mut f_new);
                evals += 1;
                while idx < times.len() && times[idx] < t_new {
                    let theta = (times[idx] - t) / (t_new - t);
                    out.push(hermite(&y, &f_cur, &y_new, &f_new, t_new - t, theta));
                    idx += 1;
                }
                (y, f_cur, t) = (y_new, f_new, t_new);
                while idx < times.len() && times[idx] <= t {
                    out.push(y);
                    idx += 1;
                }
                let mut fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                if rejected_last {
                    fac = fac.min(1.0);
                }
                rejected_last = false;
                let proposed = h_try * fac;
                h = if lands { proposed.max(h) } else { proposed };
            } else {
                rejected_last = true;
                h = h_try * (0.9 * err.powf(-0.2)).clamp(0.2, 1.0);
            }
        }
        (out, evals)
    }
}

/// The quintic Hermite interpolant of `q` through `q, q̇, q̈` at both ends of a step, and
/// its derivative for `q̇` (the runtime's `Output::SecondOrderHermite`).
fn hermite(y0: &[f64; S], f0: &[f64; S], y1: &[f64; S], f1: &[f64; S], h: f64, t: f64) -> [f64; S] {
    let t2 = t * t;
    let (t3, t4, t5) = (t2 * t, t2 * t2, t2 * t2 * t);
    let w = [
        1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5,
        t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5,
        0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5),
        0.5 * (t3 - 2.0 * t4 + t5),
        -4.0 * t3 + 7.0 * t4 - 3.0 * t5,
        10.0 * t3 - 15.0 * t4 + 6.0 * t5,
    ];
    let d = [
        -30.0 * t2 + 60.0 * t3 - 30.0 * t4,
        1.0 - 18.0 * t2 + 32.0 * t3 - 15.0 * t4,
        0.5 * (2.0 * t - 9.0 * t2 + 12.0 * t3 - 5.0 * t4),
        0.5 * (3.0 * t2 - 8.0 * t3 + 5.0 * t4),
        -12.0 * t2 + 28.0 * t3 - 15.0 * t4,
        30.0 * t2 - 60.0 * t3 + 30.0 * t4,
    ];
    let mut out = [0.0; S];
    for i in 0..N {
        let (p0, v0, a0) = (y0[i], y0[i + N], f0[i + N]);
        let (p1, v1, a1) = (y1[i], y1[i + N], f1[i + N]);
        let (hv0, hv1, hha0, hha1) = (h * v0, h * v1, h * h * a0, h * h * a1);
        out[i] = w[0] * p0 + w[1] * hv0 + w[2] * hha0 + w[3] * hha1 + w[4] * hv1 + w[5] * p1;
        out[i + N] =
            (d[0] * p0 + d[1] * hv0 + d[2] * hha0 + d[3] * hha1 + d[4] * hv1 + d[5] * p1) / h;
    }
    out
}

/// What [`check`] found: the largest relative differences from the generated path.
#[derive(Clone, Copy, Debug)]
pub struct Agreement {
    /// Accelerations at many times and states, each relative to its largest component.
    pub accelerations: f64,
    /// The run's `q` at every output time, relative to the peak of `|q|`.
    pub trajectory: f64,
    /// RHS evaluations of the yardstick's run and of the runtime's.
    pub evaluations: (usize, usize),
}

/// Checks the yardstick against the generated model and the runtime's RKF45 on the default
/// run at `rtol` (atol = 1e-6 m × rtol): accelerations at 401 times × 4 states, then the
/// trajectory at every output time. Panics when either differs by more than 1e-13, or when
/// the step sequences differ (different evaluation counts).
pub fn check<M: Dynamics<N, N>>(
    yard: &Yardstick,
    model: &M,
    pr: &impl Prescription<N>,
    times: &[f64],
    rtol: f64,
) -> Agreement {
    let (q0, qd0) = super::state::<N>();
    let t_end = times[times.len() - 1];
    let mut acc = 0.0_f64;
    for k in 0..=400 {
        let t = t_end * k as f64 / 400.0;
        for scale in [0.0, 1.0, -30.0, 1e3] {
            let q = q0 * scale * (1.0 + (k as f64 * 0.37).sin());
            let qd = qd0 * scale;
            let generated = model
                .accelerations(t, &q, &qd, &pr.at(t))
                .expect("generated accelerations");
            let hand = yard.accelerations(t, &q.into(), &qd.into());
            let peak = generated.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            let diff = (0..N).fold(0.0_f64, |m, i| m.max((generated[i] - hand[i]).abs()));
            acc = acc.max(diff / peak);
        }
    }
    let z = SVector::<f64, N>::zeros();
    let sol = simulate(
        model,
        pr,
        &z,
        &z,
        times,
        Method::Rkf45,
        Tolerances::new(rtol, rtol * 1e-6),
    )
    .expect("generated run");
    let (states, evals) = yard.simulate(times, rtol, rtol * 1e-6);
    let peak = sol
        .q
        .iter()
        .flat_map(|v| v.iter())
        .fold(0.0_f64, |m, x| m.max(x.abs()));
    let mut traj = 0.0_f64;
    for (q, y) in sol.q.iter().zip(&states) {
        for (a, b) in q.iter().zip(y) {
            traj = traj.max((a - b).abs() / peak);
        }
    }
    let found = Agreement {
        accelerations: acc,
        trajectory: traj,
        evaluations: (evals, sol.stats.evaluations),
    };
    assert!(
        states.len() == sol.q.len()
            && acc <= 1e-13
            && traj <= 1e-13
            && evals == sol.stats.evaluations,
        "the yardstick disagrees with the generated model: {found:?}"
    );
    found
}
