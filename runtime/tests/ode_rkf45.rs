//! RKF45 against exact solutions, against Dop853, and on its failure modes.

use flexdyn_runtime::nalgebra::{DVector, Dim, Matrix4, OVector, SVector, Vector2, Vector4};
use flexdyn_runtime::nalgebra::{DefaultAllocator, allocator::Allocator};
use flexdyn_runtime::ode::{
    FEHLBERG, OdeError, Output, Propagate, Rkf45Options, Stats, Tolerance, Tolerances, rkf45,
};
use ode_solvers::{Dop853, OutputType, System};

// ---------------------------------------------------------------------------------------------
// Test problems, each with its exact solution.

/// x'' = −ω² x as y = [x, v].
struct Oscillator {
    omega: f64,
}

impl<D: Dim> System<f64, OVector<f64, D>> for Oscillator
where
    DefaultAllocator: Allocator<D>,
{
    fn system(&self, _t: f64, y: &OVector<f64, D>, dy: &mut OVector<f64, D>) {
        dy[0] = y[1];
        dy[1] = -self.omega * self.omega * y[0];
    }
}

impl Oscillator {
    fn exact(&self, t: f64) -> Vector2<f64> {
        let w = self.omega;
        Vector2::new((w * t).cos(), -w * (w * t).sin())
    }
}

/// y' = A y with a 4×4 A of two damped rotations coupled (complex eigenvalues); exact by expm.
struct Linear4 {
    a: Matrix4<f64>,
}

impl Linear4 {
    fn new() -> Self {
        #[rustfmt::skip]
        let a = Matrix4::new(
            -0.1,  2.0,  0.3,  0.0,
            -2.0, -0.1,  0.0,  0.2,
             0.1,  0.0, -0.3,  5.0,
             0.0, -0.4, -5.0, -0.2,
        );
        Self { a }
    }
    fn y0() -> Vector4<f64> {
        Vector4::new(1.0, -0.5, 0.25, 2.0)
    }
    fn exact(&self, t: f64) -> Vector4<f64> {
        (self.a * t).exp() * Self::y0()
    }
}

impl<D: Dim> System<f64, OVector<f64, D>> for Linear4
where
    DefaultAllocator: Allocator<D>,
{
    fn system(&self, _t: f64, y: &OVector<f64, D>, dy: &mut OVector<f64, D>) {
        for i in 0..4 {
            dy[i] = (0..4).map(|j| self.a[(i, j)] * y[j]).sum();
        }
    }
}

/// Any closure as a system, for the one-off cases below.
struct Closure<F>(F);

impl<D: Dim, F: Fn(f64, &OVector<f64, D>, &mut OVector<f64, D>)> System<f64, OVector<f64, D>>
    for Closure<F>
where
    DefaultAllocator: Allocator<D>,
{
    fn system(&self, t: f64, y: &OVector<f64, D>, dy: &mut OVector<f64, D>) {
        (self.0)(t, y, dy)
    }
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Least-squares slope of log(err) against log(tol).
fn loglog_slope(tols: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = tols.iter().map(|v| v.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|v| v.ln()).collect();
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

const TOLS: [f64; 7] = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];

// ---------------------------------------------------------------------------------------------
// The tableau.

#[test]
fn fehlberg_tableau_satisfies_its_order_conditions() {
    let t = &FEHLBERG;
    for i in 0..6 {
        let row: f64 = t.a[i].iter().sum();
        assert!(
            (row - t.c[i]).abs() < 1e-15,
            "row {i} sums to {row}, c = {}",
            t.c[i]
        );
    }
    // Σ b_i Φ_i = 1/γ for the rooted trees up to order 4 (both weights) and the bushy and
    // tall trees of order 5 (5th-order weights only).
    let ac = |i: usize| (0..i).map(|j| t.a[i][j] * t.c[j]).sum::<f64>();
    let ac2 = |i: usize| (0..i).map(|j| t.a[i][j] * t.c[j] * t.c[j]).sum::<f64>();
    let aac = |i: usize| (0..i).map(|j| t.a[i][j] * ac(j)).sum::<f64>();
    let sum = |b: &[f64; 6], f: &dyn Fn(usize) -> f64| (0..6).map(|i| b[i] * f(i)).sum::<f64>();
    let check = |b: &[f64; 6], name: &str, f: &dyn Fn(usize) -> f64, expected: f64| {
        let got = sum(b, f);
        assert!(
            (got - expected).abs() < 1e-14,
            "{name}: {got} != {expected}"
        );
    };
    for b in [&t.b4, &t.b5] {
        check(b, "b", &|_| 1.0, 1.0);
        check(b, "bc", &|i| t.c[i], 1.0 / 2.0);
        check(b, "bc2", &|i| t.c[i].powi(2), 1.0 / 3.0);
        check(b, "bac", &ac, 1.0 / 6.0);
        check(b, "bc3", &|i| t.c[i].powi(3), 1.0 / 4.0);
        check(b, "bcac", &|i| t.c[i] * ac(i), 1.0 / 8.0);
        check(b, "bac2", &ac2, 1.0 / 12.0);
        check(b, "baac", &aac, 1.0 / 24.0);
    }
    check(&t.b5, "bc4", &|i| t.c[i].powi(4), 1.0 / 5.0);
    check(
        &t.b5,
        "baaac",
        &|i| (0..i).map(|j| t.a[i][j] * aac(j)).sum(),
        1.0 / 120.0,
    );
    // The 4th-order weights are not 5th order: the estimate b5 − b4 is a real estimate.
    assert!((sum(&t.b4, &|i| t.c[i].powi(4)) - 0.2).abs() > 1e-4);
}

// ---------------------------------------------------------------------------------------------
// Exact solutions.

/// Max over outputs of the error of the oscillator on [0, 10] (1.6 periods at ω = 1).
fn oscillator_error(tol: f64, propagate: Propagate) -> (f64, Stats) {
    let sys = Oscillator { omega: 1.0 };
    let times = linspace(0.0, 10.0, 21);
    let opts = Rkf45Options {
        propagate,
        ..Rkf45Options::with_tolerances(tol, tol)
    };
    let out = rkf45(
        &mut Oscillator { omega: 1.0 },
        0.0,
        &Vector2::new(1.0, 0.0),
        &times,
        &opts,
    )
    .expect("oscillator integrates");
    assert_eq!(out.times, times);
    let err = times
        .iter()
        .zip(&out.states)
        .map(|(&t, y)| (y - sys.exact(t)).amax())
        .fold(0.0, f64::max);
    (err, out.stats)
}

#[test]
fn oscillator_error_falls_with_the_tolerance() {
    for (propagate, band) in [
        (Propagate::Fifth, (0.8, 1.2)),
        (Propagate::Fourth, (0.65, 1.05)),
    ] {
        let mut errs = Vec::new();
        println!("{propagate:?}: tol, max error, accepted, rejected, evaluations");
        for &tol in &TOLS {
            let (err, s) = oscillator_error(tol, propagate);
            println!(
                "  {tol:e} {err:.3e} {} {} {}",
                s.accepted, s.rejected, s.evaluations
            );
            // Error per step is controlled: the global error is at most about one tolerance
            // per step (sc ≤ 2 tol, RMS ≤ 1), and with local extrapolation far less.
            assert!(
                err < 3.0 * s.accepted as f64 * tol,
                "error {err:e} at tol {tol:e}"
            );
            if propagate == Propagate::Fifth {
                assert!(err < 30.0 * tol, "error {err:e} at tol {tol:e}");
            }
            assert!(
                err > 1e-3 * tol,
                "error {err:e} suspiciously small at tol {tol:e}"
            );
            errs.push(err);
        }
        let slope = loglog_slope(&TOLS, &errs);
        println!("  log-log slope {slope:.3}");
        assert!(
            slope > band.0 && slope < band.1,
            "{propagate:?}: slope {slope}"
        );
    }
}

#[test]
fn linear_4x4_error_falls_with_the_tolerance_static_and_dynamic_agree() {
    let sys = Linear4::new();
    let times = linspace(0.0, 5.0, 11);
    let mut errs = Vec::new();
    for &tol in &TOLS {
        let opts = Rkf45Options::with_tolerances(tol, tol);
        let out = rkf45(&mut Linear4::new(), 0.0, &Linear4::y0(), &times, &opts).unwrap();
        let err = times
            .iter()
            .zip(&out.states)
            .map(|(&t, y)| (y - sys.exact(t)).amax() / sys.exact(t).amax())
            .fold(0.0, f64::max);
        // The same integration on a heap vector gives bit-identical results.
        let y0 = DVector::from_column_slice(Linear4::y0().as_slice());
        let dynamic = rkf45(&mut Linear4::new(), 0.0, &y0, &times, &opts).unwrap();
        for (a, b) in out.states.iter().zip(&dynamic.states) {
            assert_eq!(a.as_slice(), b.as_slice());
        }
        assert_eq!(out.stats, dynamic.stats);
        println!("tol {tol:e}: relative error {err:.3e}, {:?}", out.stats);
        assert!(
            err < 30.0 * tol && err > 1e-3 * tol,
            "error {err:e} at tol {tol:e}"
        );
        errs.push(err);
    }
    let slope = loglog_slope(&TOLS, &errs);
    println!("log-log slope {slope:.3}");
    assert!(slope > 0.8 && slope < 1.2, "slope {slope}");
}

#[test]
fn statistics_are_consistent_and_pinned() {
    // Pinned by snapshot: a change in the controller or the initial step shows here first.
    let mut table =
        String::from("problem       propagate  tol     accepted rejected evaluations\n");
    for propagate in [Propagate::Fifth, Propagate::Fourth] {
        for &tol in &TOLS {
            let (_, s) = oscillator_error(tol, propagate);
            // 1 evaluation at t0, 1 for the initial step, 6 per accepted step, 5 per rejected.
            assert_eq!(s.evaluations, 2 + 6 * s.accepted + 5 * s.rejected);
            table += &format!(
                "oscillator    {:<9}  {tol:.0e}  {:8} {:8} {:11}\n",
                format!("{propagate:?}"),
                s.accepted,
                s.rejected,
                s.evaluations
            );
        }
    }
    let times = linspace(0.0, 5.0, 11);
    for &tol in &TOLS {
        let opts = Rkf45Options::with_tolerances(tol, tol);
        let s = rkf45(&mut Linear4::new(), 0.0, &Linear4::y0(), &times, &opts)
            .unwrap()
            .stats;
        assert_eq!(s.evaluations, 2 + 6 * s.accepted + 5 * s.rejected);
        table += &format!(
            "linear 4x4    Fifth      {tol:.0e}  {:8} {:8} {:11}\n",
            s.accepted, s.rejected, s.evaluations
        );
    }
    insta::assert_snapshot!(table);
}

#[test]
fn many_output_times_cost_no_accuracy() {
    // Stepping onto 2001 outputs instead of 2: every output is exact to the tolerance.
    let sys = Oscillator { omega: 3.0 };
    let times = linspace(0.0, 4.0, 2001);
    let opts = Rkf45Options::with_tolerances(1e-9, 1e-9);
    let out = rkf45(
        &mut Oscillator { omega: 3.0 },
        0.0,
        &Vector2::new(1.0, 0.0),
        &times,
        &opts,
    )
    .unwrap();
    let err = times
        .iter()
        .zip(&out.states)
        .map(|(&t, y)| (y - sys.exact(t)).amax())
        .fold(0.0, f64::max);
    assert!(err < 3e-8, "max error over 2001 outputs {err:e}");
    // Repeated times and the initial time are returned as they are.
    let times = [0.0, 0.0, 1.0, 1.0, 2.5];
    let out = rkf45(
        &mut Oscillator { omega: 3.0 },
        0.0,
        &Vector2::new(1.0, 0.0),
        &times,
        &opts,
    )
    .unwrap();
    assert_eq!(out.times, times);
    assert_eq!(out.states[0], Vector2::new(1.0, 0.0));
    assert_eq!(out.states[1], Vector2::new(1.0, 0.0));
    assert_eq!(out.states[2], out.states[3]);
    let e4 = (out.states[4] - sys.exact(2.5)).amax();
    println!("error at 2.5 with 5 outputs: {e4:e}");
    assert!(e4 < 3e-8, "{e4:e}");
}

#[test]
fn hermite_output_takes_the_free_steps_and_keeps_the_accuracy() {
    // The same 2001 outputs, interpolated: the steps are exactly those of a run asked for the
    // end time only, and every output is as accurate as when stepping onto it.
    let sys = Oscillator { omega: 3.0 };
    let times = linspace(0.0, 4.0, 2001);
    let step = Rkf45Options::with_tolerances(1e-9, 1e-9);
    let hermite = Rkf45Options {
        output: Output::SecondOrderHermite,
        ..step.clone()
    };
    let y0 = Vector2::new(1.0, 0.0);
    let mut osc = Oscillator { omega: 3.0 };
    let out = rkf45(&mut osc, 0.0, &y0, &times, &hermite).unwrap();
    let free = rkf45(&mut osc, 0.0, &y0, &[0.0, 4.0], &step).unwrap();
    let stepped = rkf45(&mut osc, 0.0, &y0, &times, &step).unwrap();
    assert_eq!(out.times, times);
    assert_eq!(out.stats, free.stats);
    assert_eq!(out.states.last(), free.states.last());
    assert!(out.stats.evaluations * 3 < stepped.stats.evaluations);
    let worst = |states: &[Vector2<f64>]| {
        times
            .iter()
            .zip(states)
            .map(|(&t, y)| (y - sys.exact(t)).amax())
            .fold(0.0, f64::max)
    };
    let (e_h, e_s) = (worst(&out.states), worst(&stepped.states));
    println!("max error over 2001 outputs: interpolated {e_h:e}, stepped onto {e_s:e}");
    assert!(e_h < 3e-8, "interpolated {e_h:e}");
    // Between the steps the interpolant is as good as the steps themselves: at the
    // interpolated times the error is no worse than at the step ends nearby.
    let e_free = (free.states[1] - sys.exact(4.0)).amax();
    assert!(
        e_h < 2.0 * e_free.max(1e-12),
        "{e_h:e} vs {e_free:e} at the steps"
    );
    // Repeated and initial times, as in step mode.
    let times = [0.0, 0.0, 1.0, 1.0, 2.5];
    let out = rkf45(&mut osc, 0.0, &y0, &times, &hermite).unwrap();
    assert_eq!(out.states[0], y0);
    assert_eq!(out.states[1], y0);
    assert_eq!(out.states[2], out.states[3]);
    assert!((out.states[4] - sys.exact(2.5)).amax() < 3e-8);
}

#[test]
fn hermite_output_refuses_a_state_that_is_not_q_and_its_rate() {
    // y' = −y on two components: y'[0] is not y[1], so interpolating q from q̇ would be wrong.
    let opts = Rkf45Options {
        output: Output::SecondOrderHermite,
        ..Rkf45Options::with_tolerances(1e-8, 1e-10)
    };
    let mut decay = Closure(|_t: f64, y: &Vector2<f64>, dy: &mut Vector2<f64>| {
        *dy = -y;
    });
    let err = rkf45(&mut decay, 0.0, &Vector2::new(1.0, 2.0), &[0.0, 1.0], &opts).unwrap_err();
    assert!(
        matches!(err, OdeError::InvalidOption { name: "output", .. }),
        "{err}"
    );
}

#[test]
fn per_component_tolerances_control_small_components() {
    // Two uncoupled oscillators, amplitudes 1 and 1e-7. A scalar atol of 1e-6 lets the small
    // one go nearly uncontrolled; a per-component atol fixes it.
    let f = |_t: f64, y: &Vector4<f64>, dy: &mut Vector4<f64>| {
        dy[0] = y[1];
        dy[1] = -y[0];
        dy[2] = y[3];
        dy[3] = -4.0 * y[2];
    };
    let y0 = Vector4::new(1.0, 0.0, 1e-7, 0.0);
    let times = [0.0, 20.0];
    let small_err = |tol: Tolerances| {
        let opts = Rkf45Options {
            tolerances: tol,
            ..Rkf45Options::default()
        };
        let out = rkf45(&mut Closure(f), 0.0, &y0, &times, &opts).unwrap();
        (out.states[1][2] - 1e-7 * (2.0 * 20.0_f64).cos()).abs() / 1e-7
    };
    let scalar = small_err(Tolerances::new(1e-3, 1e-6));
    let vector = small_err(Tolerances {
        rtol: Tolerance::Scalar(1e-3),
        atol: Tolerance::PerComponent(vec![1e-6, 1e-6, 1e-13, 1e-13]),
    });
    println!("relative error of the small component: scalar {scalar:e}, vector {vector:e}");
    assert!(vector < 1e-2, "{vector}");
    assert!(
        scalar > 30.0 * vector,
        "scalar {scalar:e} vs vector {vector:e}"
    );
}

// ---------------------------------------------------------------------------------------------
// A second method.

/// Van der Pol, μ = 1: no closed form, so Dop853 at 1e-13 is the reference. (Its `Sparse`
/// output: in ode_solvers 0.6.2 the default `Dense` output of Dop853 returns wrong values,
/// v = −31 instead of 0.03 at t = 10 here, which is why flexdyn never uses it.)
struct VanDerPol;

impl<D: Dim> System<f64, OVector<f64, D>> for VanDerPol
where
    DefaultAllocator: Allocator<D>,
{
    fn system(&self, _t: f64, y: &OVector<f64, D>, dy: &mut OVector<f64, D>) {
        dy[0] = y[1];
        dy[1] = (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
}

#[test]
fn agrees_with_dop853_at_tight_tolerance() {
    let y0 = Vector2::new(2.0, 0.0);
    let times = linspace(0.0, 10.0, 11);
    let ours = rkf45(
        &mut VanDerPol,
        0.0,
        &y0,
        &times,
        &Rkf45Options::with_tolerances(1e-11, 1e-11),
    )
    .unwrap();
    let mut worst = 0.0_f64;
    for (i, w) in times.windows(2).enumerate() {
        // Dop853 restarted from the reference at each output, so each interval is compared.
        let start = if i == 0 { y0 } else { ours.states[i] };
        let mut st = Dop853::new(VanDerPol, w[0], w[1], w[1] - w[0], start, 1e-13, 1e-13);
        st.set_output(OutputType::Sparse);
        st.integrate().unwrap();
        let reference: SVector<f64, 2> = *st.y_out().last().unwrap();
        let mine = rkf45(
            &mut VanDerPol,
            w[0],
            &start,
            &[w[1]],
            &Rkf45Options::with_tolerances(1e-11, 1e-11),
        )
        .unwrap();
        worst = worst.max((mine.states[0] - reference).amax());
    }
    // And the whole run against a whole Dop853 run.
    let mut st = Dop853::new(VanDerPol, 0.0, 10.0, 1.0, y0, 1e-13, 1e-13);
    st.set_output(OutputType::Sparse);
    st.integrate().unwrap();
    let whole = (ours.states[10] - st.y_out().last().unwrap()).amax();
    println!("per-interval worst {worst:e}, whole-run difference {whole:e}");
    assert!(worst < 1e-9, "{worst:e}");
    assert!(whole < 1e-8, "{whole:e}");
}

// ---------------------------------------------------------------------------------------------
// Failures.

fn run1(
    f: impl Fn(f64, &SVector<f64, 1>, &mut SVector<f64, 1>),
    y0: f64,
    t_end: f64,
    opts: &Rkf45Options,
) -> Result<SVector<f64, 1>, OdeError> {
    let out = rkf45(
        &mut Closure(f),
        0.0,
        &SVector::<f64, 1>::new(y0),
        &[t_end],
        opts,
    )?;
    Ok(out.states[0])
}

#[test]
fn blow_up_is_a_step_size_underflow_at_the_singularity() {
    // y' = y², y(0) = 1: y = 1/(1 − t), singular at t = 1.
    let err = run1(
        |_, y, dy| dy[0] = y[0] * y[0],
        1.0,
        2.0,
        &Rkf45Options::default(),
    )
    .unwrap_err();
    match err {
        OdeError::StepSizeUnderflow { t, h, h_min } => {
            assert!((t - 1.0).abs() < 1e-3 && t < 1.0, "t = {t}");
            assert!(h < h_min);
        }
        other => panic!("expected StepSizeUnderflow, got {other:?}"),
    }
    // A user h_min stops it earlier, where the step falls below it.
    let opts = Rkf45Options {
        h_min: 1e-4,
        ..Rkf45Options::default()
    };
    match run1(|_, y, dy| dy[0] = y[0] * y[0], 1.0, 2.0, &opts).unwrap_err() {
        OdeError::StepSizeUnderflow { t, h_min, .. } => {
            assert_eq!(h_min, 1e-4);
            assert!(t < 1.0 && t > 0.9, "t = {t}");
        }
        other => panic!("expected StepSizeUnderflow, got {other:?}"),
    }
}

#[test]
fn non_finite_derivatives_are_reported_where_they_start() {
    let nan_after_half = |t: f64, _: &SVector<f64, 1>, dy: &mut SVector<f64, 1>| {
        dy[0] = if t < 0.5 { 1.0 } else { f64::NAN };
    };
    match run1(nan_after_half, 0.0, 1.0, &Rkf45Options::default()).unwrap_err() {
        OdeError::NonFiniteDerivative { t, component } => {
            assert_eq!(component, 0);
            assert!((t - 0.5).abs() < 1e-6, "t = {t}");
        }
        other => panic!("expected NonFiniteDerivative, got {other:?}"),
    }
    match run1(
        |_, _, dy| dy[0] = f64::INFINITY,
        0.0,
        1.0,
        &Rkf45Options::default(),
    )
    .unwrap_err()
    {
        OdeError::NonFiniteDerivative { t, .. } => assert_eq!(t, 0.0),
        other => panic!("expected NonFiniteDerivative, got {other:?}"),
    }
}

#[test]
fn the_step_budget_is_enforced() {
    let opts = Rkf45Options {
        max_steps: 10,
        ..Rkf45Options::with_tolerances(1e-10, 1e-10)
    };
    let f = |_: f64, y: &SVector<f64, 2>, dy: &mut SVector<f64, 2>| {
        dy[0] = y[1];
        dy[1] = -y[0];
    };
    let err = rkf45(
        &mut Closure(f),
        0.0,
        &SVector::<f64, 2>::new(1.0, 0.0),
        &[100.0],
        &opts,
    )
    .unwrap_err();
    match err {
        OdeError::TooManySteps { t, max_steps } => {
            assert_eq!(max_steps, 10);
            assert!(t > 0.0 && t < 100.0);
        }
        other => panic!("expected TooManySteps, got {other:?}"),
    }
}

#[test]
fn bad_options_and_times_are_typed_errors() {
    let f = |_: f64, _: &SVector<f64, 1>, dy: &mut SVector<f64, 1>| dy[0] = 1.0;
    let check = |opts: Rkf45Options, times: &[f64], expected: &str| {
        let err = rkf45(
            &mut Closure(f),
            0.0,
            &SVector::<f64, 1>::new(0.0),
            times,
            &opts,
        )
        .unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains(expected),
            "`{msg}` should mention `{expected}`"
        );
    };
    let d = Rkf45Options::default;
    check(Rkf45Options::with_tolerances(-1.0, 1e-9), &[1.0], "rtol");
    check(
        Rkf45Options::with_tolerances(1e-6, f64::NAN),
        &[1.0],
        "atol",
    );
    check(
        Rkf45Options::with_tolerances(0.0, 0.0),
        &[1.0],
        "rtol or atol > 0",
    );
    check(
        Rkf45Options {
            tolerances: Tolerances {
                rtol: Tolerance::PerComponent(vec![1e-6, 1e-6]),
                atol: Tolerance::Scalar(1e-9),
            },
            ..d()
        },
        &[1.0],
        "rtol has 2 components but the state has 1",
    );
    check(
        Rkf45Options {
            h_init: Some(0.0),
            ..d()
        },
        &[1.0],
        "h_init",
    );
    check(Rkf45Options { h_min: -1.0, ..d() }, &[1.0], "h_min");
    check(Rkf45Options { h_max: 0.0, ..d() }, &[1.0], "h_max");
    check(
        Rkf45Options {
            max_steps: 0,
            ..d()
        },
        &[1.0],
        "max_steps",
    );
    check(Rkf45Options { safety: 1.5, ..d() }, &[1.0], "safety");
    check(
        Rkf45Options {
            fac_min: 1.0,
            ..d()
        },
        &[1.0],
        "fac_min",
    );
    check(
        Rkf45Options {
            fac_max: 0.5,
            ..d()
        },
        &[1.0],
        "fac_max",
    );
    check(d(), &[1.0, 0.5], "times[1] = 0.5 is before 1");
    check(d(), &[-1.0], "times[0] = -1 is before 0");
    check(d(), &[f64::NAN], "not finite");
}

#[test]
fn solout_stops_the_integration() {
    struct StopAt(f64);
    impl System<f64, SVector<f64, 1>> for StopAt {
        fn system(&self, _t: f64, _y: &SVector<f64, 1>, dy: &mut SVector<f64, 1>) {
            dy[0] = 1.0;
        }
        fn solout(&mut self, t: f64, _y: &SVector<f64, 1>, _dy: &SVector<f64, 1>) -> bool {
            t >= self.0
        }
    }
    let times = linspace(0.0, 1.0, 11);
    let out = rkf45(
        &mut StopAt(0.45),
        0.0,
        &SVector::<f64, 1>::new(0.0),
        &times,
        &Rkf45Options::default(),
    )
    .unwrap();
    let stop = out.stopped_at.expect("stopped");
    assert!((0.45..=1.0).contains(&stop));
    assert!(out.times.len() < times.len());
    for (t, y) in out.times.iter().zip(&out.states) {
        assert!((y[0] - t).abs() < 1e-12);
    }
}
