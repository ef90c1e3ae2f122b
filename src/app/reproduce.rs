//! `flexdyn reproduce`: everything behind the paper's Figures 4–10, as CSV data, SVG plots
//! and an HTML report whose every measured sentence is computed from the data it shows.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

use indicatif::ProgressBar;
use rayon::prelude::*;

use super::config::{CONTROL_KEYS, Config, ModelKind, SolverKind};
use super::linearize;
use super::plot::{Mark, Plot, Series};
use super::points::linspace;
use super::report::{FigureReport, Verdict};
use super::sim::{self, Run, Settings, max_abs};
use super::sweep::{progress, with_value};
use super::table::Table;
use super::{AppError, ModelError, report};

/// Sizes of the reproduction: the number of samples and sweep points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// Output samples of each time series.
    pub samples: usize,
    /// Points of each parameter sweep.
    pub sweep_points: usize,
    /// Points of the frequency curves of Figure 4.
    pub frequency_points: usize,
    /// Points of Figure 10b's sweep of the free model (odd, so that Table 2's notch is the
    /// middle one; each is a constrained run, the costliest of the reproduction); 0 leaves
    /// Figure 10b and the tracking figure out.
    pub free_points: usize,
}

impl Default for Plan {
    /// 1001 samples, 13 sweep points, 41 frequency points, 5 points of the free model.
    fn default() -> Self {
        Self {
            samples: 1001,
            sweep_points: 13,
            frequency_points: 41,
            free_points: 5,
        }
    }
}

impl Plan {
    fn jobs(&self) -> u64 {
        // fig4: 2 theories × points; fig5–7: 2 runs; fig8: points; fig9: 3 × points;
        // fig10: 2 × points + 1; fig10b and figtrack: the free model's points + 2;
        // figspin: 2 × (points + 1); assembling the report: 1.
        let free = if self.free_points == 0 {
            0
        } else {
            self.free_points + 2
        };
        (4 * self.frequency_points + 6 * self.sweep_points + 6 + free) as u64
    }
}

/// One figure's output: its data table, plots and report section.
pub struct Figure {
    /// The report section.
    pub report: FigureReport,
    /// The data behind it (written as `<id>.csv`).
    pub table: Table,
    /// The plots (`<id>.svg`, then `<id>b.svg`, …).
    pub plots: Vec<Plot>,
}

fn hz(w: f64) -> f64 {
    w / (2.0 * PI)
}

fn um(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x * 1e6).collect()
}

fn ms(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| x * 1e3).collect()
}

/// Least-squares slope of log|y| against log x: the exponent of a power law.
pub fn log_slope(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| **a > 0.0 && b.abs() > 0.0)
        .map(|(a, b)| (a.ln(), b.abs().ln()))
        .collect();
    let n = pts.len() as f64;
    if n < 2.0 {
        return f64::NAN;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// +1 if `y` never decreases along the vector, −1 if it never increases, 0 otherwise.
pub fn monotonic(y: &[f64]) -> i32 {
    let up = y.windows(2).all(|w| w[1] >= w[0]);
    let down = y.windows(2).all(|w| w[1] <= w[0]);
    match (up, down) {
        (true, false) => 1,
        (false, true) => -1,
        _ => 0,
    }
}

fn trend(y: &[f64]) -> &'static str {
    match monotonic(y) {
        1 => "increases monotonically",
        -1 => "decreases monotonically",
        _ => "is not monotonic",
    }
}

/// What every figure of a reproduction shares: the base configuration, the plan of runs and
/// the progress bar.
struct Figures<'a> {
    base: &'a Config,
    /// The closed chain's configuration (Figure 10b, the tracking figure): the base's values
    /// with the free model's control law and gains.
    free: &'a Config,
    plan: Plan,
    bar: &'a ProgressBar,
}

impl Figures<'_> {
    fn settings(&self, cfg: &Config, solver: SolverKind, samples: usize) -> Settings {
        Settings {
            solver,
            samples,
            ..Settings::from_config(cfg)
        }
    }

    fn run(&self, cfg: &Config, solver: SolverKind) -> Result<Run, AppError> {
        let r = sim::simulate(cfg, &self.settings(cfg, solver, self.plan.samples));
        self.bar.inc(1);
        r
    }

    fn with_model(&self, kind: ModelKind) -> Config {
        let mut c = self.base.clone();
        c.model = kind;
        c
    }
}

fn fig4(cx: &Figures) -> Result<Figure, AppError> {
    let lengths = linspace(0.03, 0.09, cx.plan.frequency_points);
    let kinds = [ModelKind::TIMOSHENKO, ModelKind::EULER_BERNOULLI];
    let rows: Vec<Vec<f64>> = kinds
        .iter()
        .flat_map(|k| lengths.iter().map(move |l| (*k, *l)))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&(k, l)| {
            let c = with_value(cx.base, "link.L", l)?;
            let w = sim::frequencies(&c, k, 3)?;
            cx.bar.inc(1);
            Ok(w.into_iter().map(hz).collect())
        })
        .collect::<Result<_, AppError>>()?;
    let n = lengths.len();
    let col =
        |kind: usize, j: usize| -> Vec<f64> { (0..n).map(|r| rows[kind * n + r][j]).collect() };
    let mut table = Table::new().with("L_m", lengths.clone())?;
    let mut series = Vec::new();
    for (ki, name) in ["tbt", "ebbt"].iter().enumerate() {
        for j in 0..3 {
            let v = col(ki, j);
            table.push(format!("f{}_{name}_hz", j + 1), v.clone())?;
            let label = format!(
                "mode {} {}",
                j + 1,
                if ki == 0 {
                    "Timoshenko"
                } else {
                    "Euler–Bernoulli"
                }
            );
            let s = Series::line(
                label,
                lengths.iter().map(|l| l * 1e3).collect(),
                v.iter().map(|f| f / 1e3).collect(),
            );
            series.push(if ki == 1 {
                s.with_mark(Mark::Dashed)
            } else {
                s
            });
        }
    }
    let eb1 = col(1, 0);
    let tb: Vec<Vec<f64>> = (0..3).map(|j| col(0, j)).collect();
    let eb: Vec<Vec<f64>> = (0..3).map(|j| col(1, j)).collect();
    let slope_eb = log_slope(&lengths, &eb1);
    let slope_tb = log_slope(&lengths, &tb[0]);
    // At the configured link length itself (Table 1), not a grid point.
    let tb0: Vec<f64> = sim::frequencies(cx.base, ModelKind::TIMOSHENKO, 3)?
        .into_iter()
        .map(hz)
        .collect();
    let eb0: Vec<f64> = sim::frequencies(cx.base, ModelKind::EULER_BERNOULLI, 3)?
        .into_iter()
        .map(hz)
        .collect();
    let gaps: Vec<String> = (0..3)
        .map(|j| {
            let lo = (0..n)
                .map(|r| 1.0 - tb[j][r] / eb[j][r])
                .fold(f64::INFINITY, f64::min);
            let hi = (0..n)
                .map(|r| 1.0 - tb[j][r] / eb[j][r])
                .fold(f64::NEG_INFINITY, f64::max);
            format!("mode {}: {:.2} % to {:.2} %", j + 1, 100.0 * lo, 100.0 * hi)
        })
        .collect();
    let all_down = (0..3).all(|j| monotonic(&tb[j]) == -1 && monotonic(&eb[j]) == -1);
    let measured = vec![
        format!(
            "Every frequency decreases as the link gets longer: {} (all three modes, both theories).",
            if all_down { "yes" } else { "no" }
        ),
        format!(
            "Mode 1 scales as L^{slope_eb:.3} (Euler–Bernoulli; the theory says L^-2) and L^{slope_tb:.3} (Timoshenko, shear softens the short links more)."
        ),
        format!(
            "At Table 1's L = {:.2} mm: modes 1, 2, 3 = {:.1}, {:.1}, {:.1} Hz (Timoshenko) and {:.1}, {:.1}, {:.1} Hz (Euler–Bernoulli).",
            cx.base.get("link.L") * 1e3,
            tb0[0],
            tb0[1],
            tb0[2],
            eb0[0],
            eb0[1],
            eb0[2]
        ),
        format!(
            "Timoshenko lies below Euler–Bernoulli by {} over the range (G = {:e} Pa).",
            gaps.join("; "),
            cx.base.get("link.G")
        ),
    ];
    Ok(Figure {
        report: FigureReport {
            id: "fig4".into(),
            title: "Natural frequency versus link length".into(),
            caption: "First three clamped–clamped natural frequencies of a link, full Timoshenko frequency equation (docs/errata.md §3.15) and Euler–Bernoulli, as the link length varies (section 6 mm × 3 mm).".into(),
            claim: "The frequency falls with the link length; the trend is similar to the previous study [20].".into(),
            measured,
            verdict: if all_down { Verdict::Confirmed } else { Verdict::NotConfirmed },
        },
        table,
        plots: vec![Plot {
            title: "Fig. 4 — natural frequency vs link length".into(),
            x_label: "link length L [mm]".into(),
            y_label: "natural frequency [kHz]".into(),
            series,
        }],
    })
}

fn modes_figure(run: &Run, at_l5: bool, rtol: f64) -> Result<Figure, AppError> {
    let (id, where_, xname) = if at_l5 {
        ("fig7", "x = L/5", "l5")
    } else {
        ("fig5", "the midpoint x = L/2", "mid")
    };
    let t = run.times.clone();
    let mut table = Table::new().with("t_s", t.clone())?;
    let mut series = Vec::new();
    let mut peaks = Vec::new();
    for j in 1..=3 {
        let c = run
            .contribution(1, j, at_l5)
            .ok_or_else(|| AppError::Model {
                model: run.model,
                error: ModelError::NoCoordinate {
                    name: format!("delta_1_{j}"),
                },
            })?;
        peaks.push(max_abs(&c));
        table.push(format!("mode{j}_{xname}_m"), c.clone())?;
        series.push(Series::line(format!("mode {j}"), ms(&t), um(&c)));
    }
    let total = if at_l5 {
        run.w_l5[0].clone()
    } else {
        run.w_mid[0].clone()
    };
    table.push(format!("w1_{xname}_m"), total.clone())?;
    series.push(Series::line("sum W1", ms(&t), um(&total)).with_mark(Mark::Dashed));
    let phi = if at_l5 { &run.phi_l5 } else { &run.phi_mid };
    let mut measured = vec![format!(
        "Peak |contribution| of modes 1, 2, 3 at {where_}: {:.4e}, {:.4e}, {:.4e} m (mode shapes scaled to max |φ| = 1; φ_j there = {:.4}, {:.3e}, {:.4}).",
        peaks[0], peaks[1], peaks[2], phi[0], phi[1], phi[2]
    )];
    let first_largest = peaks[0] > peaks[1] && peaks[0] > peaks[2];
    let share = peaks[0] / max_abs(&total).max(f64::MIN_POSITIVE);
    measured.push(format!(
        "Mode 1 is the largest: {}; mode 1 alone reaches {:.2} % of the peak of the full W1 there; mode 2 / mode 1 = {:.3e}, mode 3 / mode 1 = {:.3e}.",
        if first_largest { "yes" } else { "no" },
        100.0 * share,
        peaks[1] / peaks[0],
        peaks[2] / peaks[0]
    ));
    if !at_l5 && phi[1].abs() < 1e-12 {
        measured.push(format!(
            "Mode 2 is antisymmetric about the midpoint (|φ_2(L/2)| = {:.1e}), so at L/2 it contributes nothing whatever its amplitude; Figure 7 (x = L/5) shows it.",
            phi[1].abs()
        ));
    }
    Ok(Figure {
        report: FigureReport {
            id: id.into(),
            title: format!("Contributions of the first three modes at {where_} of link 1"),
            caption: format!(
                "δ_1j(t)·φ_j({}) for j = 1, 2, 3 and their sum W_1, default configuration, RKF45 (rtol = {:e}).",
                if at_l5 { "L/5" } else { "L/2" },
                rtol
            ),
            claim: if at_l5 {
                "At x = L/5 the first mode's amplitude is larger than the second's and the third's."
                    .into()
            } else {
                "At the midpoint the first mode's amplitude is larger than the second's; the first mode is sufficiently accurate.".into()
            },
            measured,
            verdict: if first_largest && share > 0.9 {
                Verdict::Confirmed
            } else if first_largest {
                Verdict::Qualified
            } else {
                Verdict::NotConfirmed
            },
        },
        table,
        plots: vec![Plot {
            title: format!(
                "Fig. {} — modal contributions at {} of link 1",
                if at_l5 { 7 } else { 5 },
                if at_l5 { "L/5" } else { "L/2" }
            ),
            x_label: "time t [ms]".into(),
            y_label: "deflection [µm]".into(),
            series,
        }],
    })
}

fn fig6(cx: &Figures, rk: &Run, pt: &Run) -> Result<Figure, AppError> {
    let t = rk.times.clone();
    let mut table = Table::new().with("t_s", t.clone())?;
    let mut series = Vec::new();
    let mut measured = Vec::new();
    let mut worst = 0.0_f64;
    for j in 1..=2 {
        let name = format!("delta_1_{j}");
        let missing = || AppError::Model {
            model: rk.model,
            error: ModelError::NoCoordinate { name: name.clone() },
        };
        let a = rk.coordinate(&name).ok_or_else(missing)?;
        let b = pt.coordinate(&name).ok_or_else(missing)?;
        let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
        let rel = max_abs(&diff) / max_abs(&a).max(f64::MIN_POSITIVE);
        worst = worst.max(rel);
        measured.push(format!(
            "Mode {j} (δ_1{j}): peak {:.4e} m; largest |RKF45 − perturbation| = {:.3e} m, {:.3e} of the peak.",
            max_abs(&a),
            max_abs(&diff),
            rel
        ));
        table.push(format!("{name}_rkf45_m"), a.clone())?;
        table.push(format!("{name}_perturbation_m"), b.clone())?;
        series.push(Series::line(format!("mode {j} RKF45"), ms(&t), um(&a)));
        series.push(
            Series::line(format!("mode {j} perturbation"), ms(&t), um(&b)).with_mark(Mark::Points),
        );
    }
    if let Some(s) = &pt.series {
        measured.push(format!(
            "The perturbation series: ε = {:.4e}, orders 0 to {} summed, truncation estimate {:.3e} m.",
            s.epsilon, s.orders, s.truncation
        ));
    }
    if let Some(s) = rk.stats {
        measured.push(format!(
            "RKF45: {} accepted, {} rejected steps at rtol = {:e}, atol = {:e}.",
            s.accepted,
            s.rejected,
            cx.base.get("solver.rtol"),
            cx.base.get("solver.atol")
        ));
    }
    Ok(Figure {
        report: FigureReport {
            id: "fig6".into(),
            title: "Perturbation method versus RKF45, modes 1 and 2 of link 1".into(),
            caption: "δ_11(t) and δ_12(t) of the default configuration by flexdyn's RKF45 and by the perturbation series (each order solved exactly in the modal basis by the Duhamel integral).".into(),
            claim: "Excellent agreement between the perturbation method and RKF45.".into(),
            measured,
            verdict: if worst < 1e-3 { Verdict::Confirmed } else { Verdict::NotConfirmed },
        },
        table,
        plots: vec![Plot {
            title: "Fig. 6 — perturbation vs RKF45, link 1".into(),
            x_label: "time t [ms]".into(),
            y_label: "modal amplitude δ_1j [µm]".into(),
            series,
        }],
    })
}

fn max_w1(run: &Run) -> f64 {
    run.max_w_mid()[0]
}

fn fig8(cx: &Figures) -> Result<Figure, AppError> {
    let lengths = linspace(0.03, 0.08, cx.plan.sweep_points);
    let h = cx.base.get("link.h");
    let peaks: Vec<f64> = lengths
        .par_iter()
        .map(|&l| {
            let c = with_value(cx.base, "link.L", l)?;
            Ok(max_w1(&cx.run(&c, SolverKind::Rkf45)?))
        })
        .collect::<Result<_, AppError>>()?;
    let ratio: Vec<f64> = lengths.iter().map(|l| h / l).collect();
    let table = Table::new()
        .with("L_m", lengths.clone())?
        .with("h_over_L", ratio.clone())?
        .with("max_w1_mid_m", peaks.clone())?;
    // Sorted by increasing h/L, i.e. decreasing L.
    let mut by_ratio: Vec<f64> = peaks.clone();
    by_ratio.reverse();
    let falls = monotonic(&by_ratio) == -1;
    let slope = log_slope(&lengths, &peaks);
    let measured = vec![
        format!(
            "As h/L grows from {:.4} to {:.4} (L from {:.0} to {:.0} mm, h = {:.1} mm), the peak midpoint deflection of link 1 {} (from {:.3e} to {:.3e} m).",
            ratio[ratio.len() - 1], ratio[0], lengths[lengths.len() - 1] * 1e3, lengths[0] * 1e3, h * 1e3,
            trend(&by_ratio), peaks[peaks.len() - 1], peaks[0]
        ),
        format!("Over this range the peak deflection scales as L^{slope:.2}."),
        "The base radius grows with L so that the platform stays the same size; the trajectory is the same.".into(),
    ];
    Ok(Figure {
        report: FigureReport {
            id: "fig8".into(),
            title: "Deflection versus link length (height/length ratio)".into(),
            caption: "Peak |W_1(L/2, t)| over the motion, Timoshenko model, RKF45, as the link length varies at fixed height.".into(),
            claim: "The deflection of the intermediate link decreases with increasing height/length ratio.".into(),
            measured,
            verdict: if falls { Verdict::Confirmed } else { Verdict::NotConfirmed },
        },
        table,
        plots: vec![Plot {
            title: "Fig. 8 — peak midpoint deflection vs h/L".into(),
            x_label: "height/length ratio h/L [1]".into(),
            y_label: "max |W1(L/2)| [µm]".into(),
            series: vec![Series::line("Timoshenko, RKF45", ratio, um(&peaks))],
        }],
    })
}

/// Indices `k` where `y[k + 1] > y[k]`.
fn rises(y: &[f64]) -> Vec<usize> {
    y.windows(2)
        .enumerate()
        .filter(|(_, w)| w[1] > w[0])
        .map(|(k, _)| k)
        .collect()
}

/// The aluminium shear modulus the report compares with Table 1's printed value, Pa.
const G_ALUMINIUM: f64 = 2.67e10;

fn fig9(cx: &Figures) -> Result<Figure, AppError> {
    let heights = linspace(0.006, 0.0005, cx.plan.sweep_points);
    // TBT at the configured G, EBBT (independent of G), TBT at aluminium's G.
    let jobs: Vec<(usize, f64)> = (0..3)
        .flat_map(|k| heights.iter().map(move |h| (k, *h)))
        .collect();
    let peaks: Vec<f64> = jobs
        .par_iter()
        .map(|&(k, h)| {
            let kind = if k == 1 {
                ModelKind::EULER_BERNOULLI
            } else {
                ModelKind::TIMOSHENKO
            };
            let mut c = with_value(&cx.with_model(kind), "link.h", h)?;
            if k == 2 {
                c.set_value("link.G", G_ALUMINIUM)?;
            }
            Ok(max_w1(&cx.run(&c, SolverKind::Rkf45)?))
        })
        .collect::<Result<_, AppError>>()?;
    let n = heights.len();
    let (tb, eb, tb_al) = (
        peaks[..n].to_vec(),
        peaks[n..2 * n].to_vec(),
        peaks[2 * n..].to_vec(),
    );
    let g = cx.base.get("link.G");
    let l = cx.base.get("link.L");
    let aspect: Vec<f64> = heights.iter().map(|h| l / h).collect();
    let rel_of = |t: &[f64]| -> Vec<f64> { t.iter().zip(&eb).map(|(a, b)| (a - b) / b).collect() };
    let (rel, rel_al) = (rel_of(&tb), rel_of(&tb_al));
    let slope = log_slope(&heights, &rel);
    let slope_al = log_slope(&heights, &rel_al);
    let table = Table::new()
        .with("h_m", heights.clone())?
        .with("L_over_h", aspect.clone())?
        .with("max_w1_mid_tbt_m", tb.clone())?
        .with("max_w1_mid_ebbt_m", eb.clone())?
        .with("relative_difference", rel.clone())?
        .with("max_w1_mid_tbt_g_aluminium_m", tb_al.clone())?
        .with("relative_difference_g_aluminium", rel_al.clone())?;
    let abs_rel: Vec<f64> = rel.iter().map(|r| r.abs()).collect();
    let abs_al: Vec<f64> = rel_al.iter().map(|r| r.abs()).collect();
    // The trend: a power law with a positive exponent in h, and a tenfold fall over the range.
    let approaches = slope > 0.0 && abs_rel[n - 1] < 0.1 * abs_rel[0];
    let first10 = aspect.iter().position(|a| *a >= 10.0);
    let rise_text = |v: &[f64]| -> String {
        let r = rises(v);
        if r.is_empty() {
            "it shrinks at every step".into()
        } else {
            format!(
                "it shrinks overall but rises at {} step(s) (L/h = {}) — peaks of an oscillation are compared, and the Timoshenko link rings at a lower frequency",
                r.len(),
                r.iter()
                    .map(|&k| format!("{:.1} → {:.1}", aspect[k], aspect[k + 1]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }
    };
    let mut measured = vec![
        format!(
            "G = {g:e} Pa: the relative difference (TBT − EBBT)/EBBT of the peak midpoint deflection falls from {:.2} % to {:.3} % as the height falls from {:.1} to {:.1} mm (L/h from {:.1} to {:.1}); {}.",
            100.0 * rel[0],
            100.0 * rel[n - 1],
            heights[0] * 1e3,
            heights[n - 1] * 1e3,
            aspect[0],
            aspect[n - 1],
            rise_text(&abs_rel)
        ),
        format!(
            "A power-law fit gives a difference ∝ h^{slope:.2} (G = {g:e} Pa) and ∝ h^{slope_al:.2} (G = {G_ALUMINIUM:e} Pa); shear and rotary inertia corrections scale as (h/L)², so an exponent near 2 is expected."
        ),
        format!(
            "G = {G_ALUMINIUM:e} Pa (aluminium): the difference falls from {:.2} % to {:.3} %; {}.",
            100.0 * rel_al[0],
            100.0 * rel_al[n - 1],
            rise_text(&abs_al)
        ),
    ];
    let mut verdict = if approaches {
        Verdict::Confirmed
    } else {
        Verdict::NotConfirmed
    };
    match first10 {
        Some(k) => {
            measured.push(format!(
                "At the first sampled L/h ≥ 10 (L/h = {:.1}) the difference is {:.2} % with G = {g:e} Pa and {:.2} % with G = {G_ALUMINIUM:e} Pa.",
                aspect[k], 100.0 * abs_rel[k], 100.0 * abs_al[k]
            ));
            if approaches && abs_rel[k] > 0.1 {
                verdict = Verdict::Qualified;
                measured.push("So the trend holds, but “EBBT is suitable above L/h ≈ 10” does not hold with the configured G: the difference there exceeds 10 %.".into());
            }
        }
        None => measured.push("No sampled height reaches L/h ≥ 10.".into()),
    }
    measured.push(format!(
        "Timoshenko deflects more than Euler–Bernoulli at every height: {}.",
        if rel.iter().chain(&rel_al).all(|r| *r > 0.0) {
            "yes"
        } else {
            "no"
        }
    ));
    let plots = vec![
        Plot {
            title: "Fig. 9 — Timoshenko vs Euler–Bernoulli as the height falls".into(),
            x_label: "aspect ratio L/h [1]".into(),
            y_label: "(TBT − EBBT)/EBBT of max |W1(L/2)| [%]".into(),
            series: vec![
                Series::line(
                    format!("G = {g:e} Pa"),
                    aspect.clone(),
                    rel.iter().map(|r| r * 100.0).collect(),
                ),
                Series::line(
                    format!("G = {G_ALUMINIUM:e} Pa"),
                    aspect.clone(),
                    rel_al.iter().map(|r| r * 100.0).collect(),
                )
                .with_mark(Mark::Dashed),
            ],
        },
        Plot {
            title: "Fig. 9b — peak midpoint deflection, TBT and EBBT".into(),
            x_label: "aspect ratio L/h [1]".into(),
            y_label: "max |W1(L/2)| [µm]".into(),
            series: vec![
                Series::line(format!("Timoshenko, G = {g:e} Pa"), aspect.clone(), um(&tb)),
                Series::line(
                    format!("Timoshenko, G = {G_ALUMINIUM:e} Pa"),
                    aspect.clone(),
                    um(&tb_al),
                )
                .with_mark(Mark::Dashed),
                Series::line("Euler–Bernoulli", aspect, um(&eb)).with_mark(Mark::Points),
            ],
        },
    ];
    Ok(Figure {
        report: FigureReport {
            id: "fig9".into(),
            title: "Timoshenko versus Euler–Bernoulli midpoint deflection as the link height decreases".into(),
            caption: "Peak |W_1(L/2, t)| of compliant_3rpr (Timoshenko modes; at the configured G and at aluminium's) and compliant_3rpr_eb (Euler–Bernoulli modes), RKF45, as the section height h varies (A = b·h, I = b·h³/12).".into(),
            claim: "As the height decreases (aspect ratio increases) the effects of rotary inertia and shear can be omitted and the beam behaves like EBBT; EBBT is suitable above an aspect ratio of about 10.".into(),
            measured,
            verdict,
        },
        table,
        plots,
    })
}

fn fig10(cx: &Figures) -> Result<Figure, AppError> {
    let lfs = linspace(0.002, 0.012, cx.plan.sweep_points);
    let base_lf = cx.base.get("hinge.Lf");
    // (a) Lf everywhere: model parameter and geometry (longer legs, same platform).
    // (b) Lf only in the model's L_flex Q² β̈ coupling; geometry at the default.
    let jobs: Vec<(bool, f64)> = [true, false]
        .iter()
        .flat_map(|g| lfs.iter().map(move |l| (*g, *l)))
        .collect();
    let peaks: Vec<f64> = jobs
        .par_iter()
        .map(|&(geometry, lf)| {
            let settings = cx.settings(cx.base, SolverKind::Rkf45, cx.plan.samples);
            let run = if geometry {
                sim::simulate(&with_value(cx.base, "hinge.Lf", lf)?, &settings)?
            } else {
                sim::simulate_with_overrides(cx.base, &settings, &BTreeMap::from([("Lf", lf)]))?
            };
            cx.bar.inc(1);
            Ok(max_w1(&run))
        })
        .collect::<Result<_, AppError>>()?;
    let n = lfs.len();
    let (full, coupling) = (peaks[..n].to_vec(), peaks[n..].to_vec());
    // The hinge stiffness by Lobontiu, for each Lf: the formulas do not contain Lf.
    let stiff: Vec<(f64, f64)> = lfs
        .iter()
        .map(|&lf| {
            let (kx, kth, _) = with_value(cx.base, "hinge.Lf", lf)?.hinge_stiffness()?;
            Ok((kx, kth))
        })
        .collect::<Result<_, AppError>>()?;
    let kx: Vec<f64> = stiff.iter().map(|s| s.0).collect();
    let kth: Vec<f64> = stiff.iter().map(|s| s.1).collect();
    // Does the hinge stiffness enter the link equations? Scale it by 10 and compare.
    let settings = cx.settings(cx.base, SolverKind::Rkf45, cx.plan.samples);
    let (kx0, kt0, kt20) = cx.base.hinge_stiffness()?;
    let stiff_run = sim::simulate_with_overrides(
        cx.base,
        &settings,
        &BTreeMap::from([
            ("kx", 10.0 * kx0),
            ("kth1", 10.0 * kt0),
            ("kth2", 10.0 * kt20),
        ]),
    )?;
    let plain_run = cx.run(cx.base, SolverKind::Rkf45)?;
    let stiff_diff = stiff_run.w_mid[0]
        .iter()
        .zip(&plain_run.w_mid[0])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let table = Table::new()
        .with("Lf_m", lfs.clone())?
        .with("max_w1_mid_m", full.clone())?
        .with("max_w1_mid_coupling_only_m", coupling.clone())?
        .with("kx_n_per_m", kx.clone())?
        .with("kth_nm_per_rad", kth.clone())?;
    let spread = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (hi - lo) / hi.abs().max(f64::MIN_POSITIVE)
    };
    let inc = monotonic(&full) == 1;
    let mut measured = vec![
        format!(
            "Peak midpoint deflection of link 1 {} with the hinge length (Lf from {:.0} to {:.0} mm, platform size held, legs longer): {:.4e} to {:.4e} m ({:+.2} %).",
            trend(&full),
            lfs[0] * 1e3,
            lfs[n - 1] * 1e3,
            full[0],
            full[n - 1],
            100.0 * (full[n - 1] / full[0] - 1.0)
        ),
        format!(
            "With Lf changed only in the L_flex Q² β̈ coupling of (3.17) (geometry at Lf = {:.0} mm), the deflection {}: {:.4e} to {:.4e} m ({:+.2} %); the rest of the change comes from the geometry (the legs' rotation β changes with their length).",
            base_lf * 1e3,
            trend(&coupling),
            coupling[0],
            coupling[n - 1],
            100.0 * (coupling[n - 1] / coupling[0] - 1.0)
        ),
    ];
    let k_spread = spread(&kx).max(spread(&kth));
    measured.push(format!(
        "Lobontiu's k_x = {:.4e} N/m and k_θ = {:.4e} N m/rad (A.1, A.2 corrected) vary by {:.1e} (relative) across these Lf{}",
        kx[0],
        kth[0],
        k_spread,
        if k_spread == 0.0 {
            ": the formulas contain t, R, b and E, not the hinge length."
        } else {
            "."
        }
    ));
    let full_change = (full[n - 1] / full[0] - 1.0).abs();
    let coupling_change = (coupling[n - 1] / coupling[0] - 1.0).abs();
    if full_change < 0.1 * coupling_change {
        measured.push("Why the two effects nearly cancel: the forcing of mode j is (Q³_j + (u + Lf) Q²_j) β̈ and β̈ = a⊥ / (u + 2 Lf + L) for a platform acceleration a⊥ across the leg; for a symmetric mode Q³ = (L/2) Q², so the forcing is Q² a⊥ (L/2 + Lf + u)/(L + 2 Lf + u) ≈ Q² a⊥ / 2 whatever Lf.".into());
    }
    let peak = max_abs(&plain_run.w_mid[0]);
    measured.push(if stiff_diff <= 1e-12 * peak {
        format!(
            "Multiplying k_x, k_θ1, k_θ2 by 10 changes W_1(L/2, t) by at most {stiff_diff:.3e} m: with the rigid motion prescribed, the hinge stiffness does not enter the link equations (3.17)."
        )
    } else {
        format!(
            "Multiplying k_x, k_θ1, k_θ2 by 10 changes W_1(L/2, t) by up to {stiff_diff:.3e} m ({:.3e} of its peak): the hinge stiffness enters this model's link equations.",
            stiff_diff / peak
        )
    });
    Ok(Figure {
        report: FigureReport {
            id: "fig10".into(),
            title: "Deflection versus flexure-hinge length".into(),
            caption: "Peak |W_1(L/2, t)|, Timoshenko model, RKF45, as the hinge length Lf = l1 = l2 varies: through both the model and the geometry, and through the model's coupling term only.".into(),
            claim: "When the hinge length increases, the hinge stiffness decreases (A.2) and the deflection of the link increases.".into(),
            measured,
            verdict: if inc { Verdict::Qualified } else { Verdict::NotConfirmed },
        },
        table,
        plots: vec![Plot {
            title: "Fig. 10 — peak midpoint deflection vs hinge length".into(),
            x_label: "hinge length Lf [mm]".into(),
            y_label: "max |W1(L/2)| [µm]".into(),
            series: vec![
                Series::line("Lf in model and geometry", lfs.iter().map(|l| l * 1e3).collect(), um(&full)),
                Series::line("Lf in the coupling term only", lfs.iter().map(|l| l * 1e3).collect(), um(&coupling)).with_mark(Mark::Dashed),
            ],
        }],
    })
}

/// A closed chain's data of a run (every run of `compliant_3rpr_free` has them).
fn closed(r: &Run) -> Result<&super::closed::ClosedChain, AppError> {
    r.closed.as_ref().ok_or_else(|| AppError::ClosedChain {
        model: r.model,
        what: "its run has no closed-chain data".to_string(),
    })
}

/// The notch thickness range of Figure 10b, m: around Table 2's t = 0.5 mm, where Lobontiu's
/// k_θ ∝ about t^2.5 spans a factor of 15.
const FREE_THICKNESS: (f64, f64) = (0.25e-3, 0.75e-3);

/// Figure 10b and the tracking figure: the free model (`compliant_3rpr_free`) under its
/// tracking control (the gains of `Figures::free`), its peak |W_1(L/2)| as the hinge
/// stiffness varies through the notch thickness t (A.1–A.4 depend on t and R, not on the
/// hinge length), against the prescribed model's; and the platform's tracking error along
/// (5.4) at Table 2's hinges.
fn fig10b(cx: &Figures) -> Result<[Figure; 2], AppError> {
    let free = cx.free;
    let t0 = free.get("hinge.t");
    let ts = linspace(
        FREE_THICKNESS.0,
        FREE_THICKNESS.1,
        cx.plan.free_points.max(2),
    );
    let centre = ts.iter().position(|t| (t - t0).abs() <= 1e-12 * t0);
    // the sweep's runs, the base's (unless it is among them) and the prescribed reference
    let mut jobs: Vec<Option<f64>> = ts.iter().map(|t| Some(*t)).collect();
    if centre.is_none() {
        jobs.push(None);
    }
    let runs: Vec<Run> = jobs
        .par_iter()
        .map(|t| {
            let cfg = match t {
                Some(t) => with_value(free, "hinge.t", *t)?,
                None => free.clone(),
            };
            cx.run(&cfg, SolverKind::Rkf45)
        })
        .collect::<Result<_, AppError>>()?;
    let prescribed = cx.run(cx.base, SolverKind::Rkf45)?;
    let base_run = &runs[centre.unwrap_or(ts.len())];
    let n = ts.len();
    let stiff: Vec<(f64, f64, f64)> = ts
        .iter()
        .map(|&t| with_value(free, "hinge.t", t)?.hinge_stiffness())
        .collect::<Result<_, AppError>>()?;
    let kx: Vec<f64> = stiff.iter().map(|s| s.0).collect();
    let kth: Vec<f64> = stiff.iter().map(|s| s.1).collect();
    let peaks: Vec<f64> = runs[..n].iter().map(max_w1).collect();
    let track: Vec<f64> = runs[..n]
        .iter()
        .map(|r| Ok(closed(r)?.max_tracking_error()))
        .collect::<Result<_, AppError>>()?;
    let rot: Vec<f64> = runs[..n]
        .iter()
        .map(|r| Ok(closed(r)?.max_rotation_error()))
        .collect::<Result<_, AppError>>()?;
    let presc_peak = max_w1(&prescribed);
    let rel: Vec<f64> = peaks.iter().map(|p| p / presc_peak - 1.0).collect();
    let table = Table::new()
        .with("hinge_t_m", ts.clone())?
        .with("kx_n_per_m", kx.clone())?
        .with("kth_nm_per_rad", kth.clone())?
        .with("max_w1_mid_free_m", peaks.clone())?
        .with("max_w1_mid_prescribed_m", vec![presc_peak; n])?
        .with("free_over_prescribed_minus_1", rel.clone())?
        .with("max_tracking_error_m", track.clone())?
        .with("max_rotation_error_rad", rot.clone())?;
    let gains = closed(base_run)?.control.gains;
    let gain_text = gains.map_or("no inputs".to_string(), |g| {
        format!(
            "k_p = {:.3e} N/m, k_d = {:.3e} N s/m, feed-forward k_x u* + m_u ü* (m_u = {:.3e} kg)",
            g.kp, g.kd, g.m_ff
        )
    });
    // deflection against stiffness: k_θ grows with t
    let falls = monotonic(&peaks) == -1;
    let change = (peaks[n - 1] / peaks[0] - 1.0).abs();
    let measured = vec![
        format!(
            "With the rigid motion free and the tracking control ({gain_text}), as the notch thickness t grows from {:.2} to {:.2} mm, Lobontiu's k_θ grows from {:.4} to {:.4} N m/rad and k_x from {:.4e} to {:.4e} N/m, and the peak midpoint deflection of link 1 {} with the stiffness: {:.4e} to {:.4e} m ({:+.3} %).",
            ts[0] * 1e3,
            ts[n - 1] * 1e3,
            kth[0],
            kth[n - 1],
            kx[0],
            kx[n - 1],
            trend(&peaks)
                .replace("increases", "rises")
                .replace("decreases", "falls"),
            peaks[0],
            peaks[n - 1],
            100.0 * (peaks[n - 1] / peaks[0] - 1.0)
        ),
        format!(
            "The prescribed-motion model's peak is {presc_peak:.4e} m whatever the hinges (Figure 10): the free model's lies {:+.3} % to {:+.3} % from it across the sweep; the difference is the rigid motion's tracking error, which the links feel through β̈ and u (first order in 1/k_p, tests/compliant_3rpr_free.rs).",
            100.0 * rel.iter().copied().fold(f64::INFINITY, f64::min),
            100.0 * rel.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        ),
        format!(
            "The platform follows (5.4) to {:.3e} … {:.3e} m in position and {:.3e} … {:.3e} rad in orientation across the sweep.",
            track.iter().copied().fold(f64::INFINITY, f64::min),
            track.iter().copied().fold(0.0, f64::max),
            rot.iter().copied().fold(f64::INFINITY, f64::min),
            rot.iter().copied().fold(0.0, f64::max)
        ),
        if falls {
            format!(
                "So the direction of the paper's claim holds once the rigid motion is free (softer hinges, larger deflection), but the effect is small: {:.3} % over a {:.1}-fold range of k_θ, against the {:+.3} % by which the free model differs from the prescribed one at Table 2's hinges. Under tracking control the links are forced by the platform's motion, which the controller holds to (5.4) whatever the springs (the feed-forward compensates k_x, the feedback the rest); the hinges act only through what the controller lets stray, and not through the hinge length (Figure 10).",
                100.0 * change,
                kth[n - 1] / kth[0],
                100.0 * rel[centre.unwrap_or(n / 2)]
            )
        } else {
            format!(
                "The deflection does not fall steadily as the hinges stiffen ({}), against the paper's claim.",
                trend(&peaks)
            )
        },
    ];
    let verdict = if falls {
        Verdict::Qualified
    } else {
        Verdict::NotConfirmed
    };
    let fig_b = Figure {
        report: FigureReport {
            id: "fig10b".into(),
            title: "Deflection versus hinge stiffness, rigid motion free (closed chain)".into(),
            caption: "Peak |W_1(L/2, t)| of compliant_3rpr_free (the closed chain: u_i, β_i and the platform pose free, six loop-closure constraints, actuator forces from PD + feed-forward tracking of (5.4), with the gains the text names: the defaults of models/compliant_3rpr_free.toml unless --kp, --kd change them), RKF45 with projection, as the notch thickness t varies the hinge stiffness (Lobontiu A.1, A.2); dashed: the prescribed-motion model compliant_3rpr.".into(),
            claim: "When the hinge stiffness decreases, the deflection of the link increases.".into(),
            measured,
            verdict,
        },
        table,
        plots: vec![Plot {
            title: "Fig. 10b — peak midpoint deflection vs hinge stiffness (free rigid motion)".into(),
            x_label: "hinge stiffness k_θ [N m/rad]".into(),
            y_label: "max |W1(L/2)| [µm]".into(),
            series: vec![
                Series::line("free rigid motion, tracking control", kth.clone(), um(&peaks)),
                Series::line("prescribed rigid motion (3.17)", kth.clone(), um(&vec![presc_peak; n]))
                    .with_mark(Mark::Dashed),
            ],
        }],
    };

    // the tracking error along (5.4) at the defaults
    let c = closed(base_run)?;
    let times = ms(&base_run.times);
    let xf = free.get("trajectory.xf");
    let err = c.max_tracking_error();
    let table = Table::new()
        .with("t_s", base_run.times.clone())?
        .with("xp_error_m", c.tracking[0].clone())?
        .with("yp_error_m", c.tracking[1].clone())?
        .with("thp_error_rad", c.tracking[2].clone())?
        .with("w1_mid_free_m", base_run.w_mid[0].clone())?
        .with("work_inputs_j", c.work.clone())?
        .with("energy_change_j", c.energy_change.clone())?;
    let follows = err < 0.01 * xf.abs() && c.energy_balance <= 1e-9 && c.max_drift <= 1e-12;
    let nm = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| x * 1e9).collect() };
    let measured = vec![
        format!(
            "Under the tracking control ({gain_text}) the platform's largest position error along (5.4) is {err:.3e} m, {:.3e} of the travel x_f = {xf:e} m; the largest orientation error is {:.3e} rad.",
            err / xf.abs(),
            c.max_rotation_error()
        ),
        format!(
            "The constraints drift by at most {:.3e} m over one output interval before each projection (largest residual after: {:.3e} m).",
            c.max_drift, c.max_residual
        ),
        format!(
            "The work of the actuator forces, {:.6e} J at the end, equals the change of T + V to {:.3e} of max(|T| + |V|) = {:.4e} J (the model has no damping).",
            c.work.last().copied().unwrap_or(0.0),
            c.energy_balance,
            c.energy_scale
        ),
    ];
    let fig_t = Figure {
        report: FigureReport {
            id: "figtrack".into(),
            title: "Platform tracking error along (5.4), rigid motion free".into(),
            caption: "x_p − x*(t) and y_p − y*(t) of compliant_3rpr_free at Table 2's hinges, under PD + feed-forward tracking (the gains the text names) of the inverse kinematics of (5.4); the CSV also has θ_p − θ*, W_1(L/2), the inputs' work and the change of T + V.".into(),
            claim: "The paper prescribes the rigid motion: the platform moves along (5.4) exactly.".into(),
            measured,
            verdict: if follows { Verdict::Confirmed } else { Verdict::Qualified },
        },
        table,
        plots: vec![Plot {
            title: "Fig. 10c — platform tracking error along (5.4)".into(),
            x_label: "time [ms]".into(),
            y_label: "tracking error [nm]".into(),
            series: vec![
                Series::line("x_p − x*", times.clone(), nm(&c.tracking[0])),
                Series::line("y_p − y*", times, nm(&c.tracking[1])).with_mark(Mark::Dashed),
            ],
        }],
    };
    Ok([fig_b, fig_t])
}

/// Frequencies of the links spinning at a constant rate β̇ (every `beta_i_dot`, from the pose
/// at t = 0), by `linearize`, for the Euler–Bernoulli and Timoshenko models, against (3.24)
/// `ω² = ω₀² − β̇²` (with the corrected β_jL, docs/errata.md §3.23); and each model's critical
/// speed, where the first frequency reaches zero.
fn fig_spin(cx: &Figures) -> Result<Figure, AppError> {
    let kinds = [ModelKind::EULER_BERNOULLI, ModelKind::TIMOSHENKO];
    let points = cx.plan.frequency_points.max(2);
    let mut table = Table::new();
    let mut series = Vec::new();
    let mut measured = Vec::new();
    let mut eb_dev = f64::NAN;
    let mut eb_crit_ratio = f64::NAN;
    let mut all_fall = true;
    // Whether the Timoshenko frequencies lie above (3.24) at every spinning point, and its
    // critical speed above ω₀1.
    let mut tbt_slower = true;
    let mut tbt_crit_above = false;
    for (ki, &kind) in kinds.iter().enumerate() {
        let cfg = cx.with_model(kind);
        let crit = linearize::critical_spin(&cfg)?;
        cx.bar.inc(1);
        let (rest, _) = linearize::spinning(&cfg, 0.0)?;
        // All three links spin alike: every frequency comes three times; keep one of each.
        let w0: Vec<f64> = rest.iter().step_by(3).map(|m| m.omega_rad_s).collect();
        let top = 0.98 * crit.unwrap_or(w0[0]);
        let rates = linspace(0.0, top, points);
        let rows: Vec<Vec<f64>> = rates
            .par_iter()
            .map(|&r| {
                let (m, _) = linearize::spinning(&cfg, r)?;
                cx.bar.inc(1);
                Ok(m.iter().step_by(3).map(|m| m.omega_rad_s).collect())
            })
            .collect::<Result<_, AppError>>()?;
        let name = if ki == 0 { "ebbt" } else { "tbt" };
        let label = if ki == 0 {
            "Euler–Bernoulli"
        } else {
            "Timoshenko"
        };
        if ki == 0 {
            table.push("beta_dot_rad_s", rates.clone())?;
        } else {
            table.push("beta_dot_tbt_rad_s", rates.clone())?;
        }
        let mut dev_max: f64 = 0.0;
        for (j, &w0j) in w0.iter().enumerate() {
            let w: Vec<f64> = rows.iter().map(|r| r[j]).collect();
            all_fall &= monotonic(&w) == -1;
            let formula: Vec<f64> = rates
                .iter()
                .map(|r| (w0j * w0j - r * r).max(0.0).sqrt())
                .collect();
            for (a, r) in w.iter().zip(&rates) {
                dev_max = dev_max.max((a * a - (w0j * w0j - r * r)).abs() / (w0j * w0j));
                if ki == 1 && *r > 0.0 {
                    tbt_slower &= a * a > w0j * w0j - r * r;
                }
            }
            table.push(
                format!("f{}_{name}_hz", j + 1),
                w.iter().map(|x| hz(*x)).collect(),
            )?;
            table.push(
                format!("f{}_{name}_3_24_hz", j + 1),
                formula.iter().map(|x| hz(*x)).collect(),
            )?;
            let x: Vec<f64> = rates.iter().map(|r| r / 1e3).collect();
            series.push(Series::line(
                format!("mode {} {label}", j + 1),
                x.clone(),
                w.iter().map(|x| hz(*x) / 1e3).collect(),
            ));
            if j == 0 {
                series.push(
                    Series::line(
                        format!("mode 1 {label}, (3.24)"),
                        x,
                        formula.iter().map(|x| hz(*x) / 1e3).collect(),
                    )
                    .with_mark(Mark::Dashed),
                );
            }
        }
        match crit {
            Some(c) => {
                let ratio = c / w0[0];
                if ki == 0 {
                    eb_crit_ratio = ratio;
                    eb_dev = dev_max;
                } else {
                    tbt_crit_above = ratio > 1.0;
                }
                measured.push(format!(
                    "{label}: the first frequency reaches zero at β̇_c = {c:.1} rad/s = {ratio:.6} ω₀1 (ω₀1 = {:.1} rad/s); over β̇ = 0 … {:.0} rad/s the largest |ω² − (ω₀² − β̇²)| of modes 1–{} is {dev_max:.2e} ω₀².",
                    w0[0],
                    top,
                    w0.len()
                ));
            }
            None => measured.push(format!(
                "{label}: no critical speed below 100 ω₀1 (ω₀1 = {:.1} rad/s).",
                w0[0]
            )),
        }
    }
    measured.insert(
        0,
        format!(
            "Every frequency falls as the spin rate rises: {} (modes 1–3, both models).",
            if all_fall { "yes" } else { "no" }
        ),
    );
    let holds = eb_dev < 1e-6 && (eb_crit_ratio - 1.0).abs() < 1e-6;
    measured.push(format!(
        "(3.24) with the corrected β_jL {} the Euler–Bernoulli model (to {eb_dev:.1e} of ω₀²; its critical speed is ω₀1 to {:.1e}).",
        if holds { "holds for" } else { "does not hold for" },
        (eb_crit_ratio - 1.0).abs()
    ));
    measured.push(if tbt_slower && tbt_crit_above {
        "The Timoshenko frequencies lie above (3.24) at every spinning point and its critical speed above ω₀1: the rotary inertia adds to the mass but not to the centrifugal softening ρA β̇² W² (the derivation in docs/cli/linearize.md).".to_string()
    } else {
        "The Timoshenko frequencies do not lie above (3.24) everywhere, against the derivation in docs/cli/linearize.md.".to_string()
    });
    Ok(Figure {
        report: FigureReport {
            id: "figspin".into(),
            title: "Natural frequency versus spin rate (3.21)–(3.24)".into(),
            caption: "Frequencies of modes 1–3 of links spinning at a constant rate β̇ (hinge at rest), from the eigenvalues of flexdyn linearize's A at the pose of t = 0, for the Euler–Bernoulli model (3.20) and the Timoshenko model (3.17); dashed: (3.24), ω² = ω₀² − β̇², for mode 1.".into(),
            claim: "The link's natural frequency decreases with its angular velocity and reaches zero at the critical value β̇_c = √(EI q²/Q¹); (3.24): ω² = EI(β_jL)⁴/(ρAL⁴) − β̇² (with the corrected β_jL).".into(),
            measured,
            verdict: if holds && all_fall {
                Verdict::Confirmed
            } else {
                Verdict::NotConfirmed
            },
        },
        table,
        plots: vec![Plot {
            title: "Fig. (3.24) — natural frequency vs spin rate".into(),
            x_label: "spin rate β̇ [krad/s]".into(),
            y_label: "natural frequency [kHz]".into(),
            series,
        }],
    })
}

/// Computes every figure from a base configuration (its model is ignored: each figure picks
/// the models it compares).
pub fn figures(
    base: &Config,
    free: &Config,
    plan: Plan,
    bar: &ProgressBar,
) -> Result<Vec<Figure>, AppError> {
    let mut base = base.clone();
    base.model = ModelKind::TIMOSHENKO;
    let free = closed_chain_config(&base, free)?;
    let cx = Figures {
        base: &base,
        free: &free,
        plan,
        bar,
    };
    let (runs, sweeps) = rayon::join(
        || -> Result<(Run, Run), AppError> {
            let (rk, pt) = rayon::join(
                || cx.run(&base, SolverKind::Rkf45),
                || cx.run(&base, SolverKind::Perturbation),
            );
            Ok((rk?, pt?))
        },
        || -> Result<Vec<Figure>, AppError> {
            let (open, free) = rayon::join(
                || -> Result<Vec<Figure>, AppError> {
                    Ok(vec![fig4(&cx)?, fig8(&cx)?, fig9(&cx)?, fig10(&cx)?])
                },
                || -> Result<Vec<Figure>, AppError> {
                    if cx.plan.free_points == 0 {
                        return Ok(Vec::new());
                    }
                    Ok(fig10b(&cx)?.into())
                },
            );
            let mut figs = open?;
            figs.extend(free?);
            Ok(figs)
        },
    );
    let (rk, pt) = runs?;
    let rtol = base.get("solver.rtol");
    let mut sweeps = sweeps?.into_iter();
    let mut out = Vec::new();
    if let Some(f) = sweeps.next() {
        out.push(f);
    }
    out.push(modes_figure(&rk, false, rtol)?);
    out.push(fig6(&cx, &rk, &pt)?);
    out.push(modes_figure(&rk, true, rtol)?);
    out.extend(sweeps);
    out.push(fig_spin(&cx)?);
    bar.inc(1);
    Ok(out)
}

/// Runs the whole reproduction and writes `DIR/fig*.csv`, `DIR/fig*.svg` and `DIR/index.html`.
pub fn reproduce(base: &Config, dir: &Path, plan: Plan) -> Result<Vec<FigureReport>, AppError> {
    reproduce_with_control(base, &base.for_model(ModelKind::FREE)?, dir, plan)
}

/// The closed chain's configuration for Figure 10b and the tracking figure: every value of
/// `base`, with the control law and gains of `control` (a configuration of
/// `compliant_3rpr_free`, e.g. `base.for_model(ModelKind::FREE)` with its `control.*` set).
fn closed_chain_config(base: &Config, control: &Config) -> Result<Config, AppError> {
    if control.model != ModelKind::FREE {
        return Err(AppError::BadValue {
            key: "model".into(),
            value: control.model.name().into(),
            expected: format!(
                "{} (the closed chain whose control the figures take)",
                ModelKind::FREE.name()
            ),
        });
    }
    let mut free = base.for_model(ModelKind::FREE)?;
    free.control = control.control;
    for key in CONTROL_KEYS {
        if let Some(v) = control.get_opt(key) {
            free.set_value(key, v)?;
        }
    }
    free.validate()?;
    Ok(free)
}

/// [`reproduce`] with the closed chain (Figure 10b, the tracking figure) under the control
/// law and gains of `control`, a configuration of `compliant_3rpr_free` (only its
/// `control.*` values are taken; every physical value is `base`'s).
///
/// # Errors
/// As [`reproduce`]; `control` of another model is a [`AppError::BadValue`].
pub fn reproduce_with_control(
    base: &Config,
    control: &Config,
    dir: &Path,
    plan: Plan,
) -> Result<Vec<FigureReport>, AppError> {
    std::fs::create_dir_all(dir).map_err(|cause| AppError::Io {
        path: dir.to_path_buf(),
        cause,
    })?;
    let bar = progress(plan.jobs(), "reproduce");
    let figs = figures(base, control, plan, &bar)?;
    bar.finish_and_clear();
    for f in &figs {
        f.table
            .write_csv(&dir.join(format!("{}.csv", f.report.id)))?;
        for (k, p) in f.plots.iter().enumerate() {
            let suffix = if k == 0 {
                String::new()
            } else {
                ((b'a' + k as u8) as char).to_string()
            };
            p.write_svg(&dir.join(format!("{}{suffix}.svg", f.report.id)))?;
        }
    }
    let g = base.get("link.G");
    let intro = vec![
        format!(
            "Computed by flexdyn from the configuration of Tables 1 and 2 (models/compliant_3rpr.toml) with G = {g:e} Pa{}. Aluminium's shear modulus is about 2.67e10 Pa; rerun with `flexdyn reproduce --set G=2.67e10` to see its effect.",
            if (g - 2.6e9).abs() < 1.0 { ", as Table 1 prints it" } else { "" }
        ),
        format!(
            "Tolerances rtol = {:e}, atol = {:e} m; {} samples per time series; geometry as documented in docs/errata.md (R_b = {} m, base joints at 90°, 210°, 330°), trajectory (5.4) with x_f = {} m over t_f = {} s.",
            base.get("solver.rtol"), base.get("solver.atol"), plan.samples, base.get("geometry.Rb"), base.get("trajectory.xf"), base.get("trajectory.tf")
        ),
        "Every number below is computed from the CSV beside its figure when this report was written.".into(),
    ];
    let reports: Vec<FigureReport> = figs.into_iter().map(|f| f.report).collect();
    report::write(dir, &intro, &reports)?;
    Ok(reports)
}
