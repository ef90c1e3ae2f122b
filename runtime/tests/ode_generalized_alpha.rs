//! Generalized-α: second-order convergence, the dissipation its theory predicts, error control
//! against exact solutions, and a nonlinear case against a tight Dop853 reference.

mod support;

use flexdyn_runtime::dynamics::Prescribed;
use flexdyn_runtime::nalgebra::{Matrix3, Vector1, Vector2};
use flexdyn_runtime::ode::{
    GeneralizedAlpha, GeneralizedAlphaOptions, Method, OdeError, Tolerances, generalized_alpha,
    simulate,
};
use support::{BaseExcited, CartPendulum, Oscillator, base_motion, times};

fn fixed(h: f64, rho_inf: f64) -> GeneralizedAlphaOptions {
    GeneralizedAlphaOptions {
        tolerances: Tolerances::new(1e-13, 1e-18),
        rho_inf,
        fixed_step: Some(h),
        max_steps: 10_000_000,
        ..GeneralizedAlphaOptions::default()
    }
}

/// Max error over the outputs of the base-excited oscillator, relative to its peak.
fn base_excited_error(sys: &BaseExcited, opts: &GeneralizedAlphaOptions, ts: &[f64]) -> f64 {
    let sol = generalized_alpha(
        sys,
        &base_motion,
        &Vector1::zeros(),
        &Vector1::zeros(),
        ts,
        opts,
    )
    .unwrap();
    ts.iter()
        .enumerate()
        .map(|(i, &t)| (sol.q[i][0] - sys.exact(t).0).abs())
        .fold(0.0, f64::max)
        / sys.peak()
}

#[test]
fn fixed_steps_converge_at_second_order() {
    let sys = BaseExcited::new();
    let ts = times(9, 2.0);
    for rho in [0.0, 0.5, 0.8, 1.0] {
        let errs: Vec<f64> = (0..5)
            .map(|k| base_excited_error(&sys, &fixed(0.02 / 2f64.powi(k), rho), &ts))
            .collect();
        let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        println!("rho_inf {rho}: errors {errs:?}, observed orders {orders:.3?}");
        for p in &orders[1..] {
            assert!((p - 2.0).abs() < 0.1, "rho_inf {rho}: order {p}");
        }
    }
}

/// The amplification matrix of the scheme for q̈ = −ω² q, derived here from the scheme's
/// equations (not from the integrator): state (q, h q̇, h² a), Ω = ω h.
fn amplification(p: &GeneralizedAlpha, big_omega: f64) -> Matrix3<f64> {
    let w2 = big_omega * big_omega;
    #[rustfmt::skip]
    let lhs = Matrix3::new(
        (1.0 - p.alpha_f) * w2, 0.0, 1.0 - p.alpha_m,
        1.0, 0.0, -p.beta,
        0.0, 1.0, -p.gamma,
    );
    #[rustfmt::skip]
    let rhs = Matrix3::new(
        -p.alpha_f * w2, 0.0, -p.alpha_m,
        1.0, 1.0, 0.5 - p.beta,
        0.0, 1.0, 1.0 - p.gamma,
    );
    lhs.try_inverse().unwrap() * rhs
}

fn spectral_radius(a: &Matrix3<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

#[test]
fn spectral_radius_is_rho_inf_at_high_frequency_and_one_at_low() {
    for rho in [0.0, 0.3, 0.5, 0.8, 1.0] {
        let p = GeneralizedAlpha::from_rho_inf(rho).unwrap();
        let hi = spectral_radius(&amplification(&p, 1e7));
        let lo = spectral_radius(&amplification(&p, 1e-3));
        println!(
            "rho_inf {rho}: rho(Ωh = 1e7) = {hi:.6}, 1 − rho(Ωh = 1e-3) = {:.1e}",
            1.0 - lo
        );
        // A triple root at infinity: its numerical eigenvalues split by ~ (1/Ω²)^(1/3).
        assert!((hi - rho).abs() < 2e-4, "rho_inf {rho}: {hi}");
        assert!((1.0 - lo).abs() < 1e-9, "rho_inf {rho}: {lo}");
        // Unconditional stability over the range between.
        for k in -30..=60 {
            let r = spectral_radius(&amplification(&p, 10f64.powf(k as f64 / 10.0)));
            assert!(
                r <= 1.0 + 2e-5,
                "rho_inf {rho}: rho = {r} at log Ω = {}",
                k as f64 / 10.0
            );
        }
    }
}

/// Per-step amplitude decay of the integrator on q̈ = −ω² q at fixed Ω = ω h, measured over
/// many steps (geometric mean), against the spectral radius of the amplification matrix.
fn measured_decay(rho: f64, big_omega: f64, n1: usize, n2: usize) -> f64 {
    let omega = 1.0;
    let h = big_omega / omega;
    let ts: Vec<f64> = (0..=n2).map(|k| k as f64 * h).collect();
    // Fixed steps: the tolerance only stops Newton (on this linear problem one iteration is
    // exact). At Ω = 1e4 the Newton matrix amplifies rounding in q by Ω², to ~1e-8 relative,
    // so a much tighter stop could not be met.
    let opts = GeneralizedAlphaOptions {
        tolerances: Tolerances::new(1e-2, 0.0),
        ..fixed(h, rho)
    };
    let sol = generalized_alpha(
        &Oscillator { omega },
        &|_t: f64| Prescribed::<0>::zero(),
        // Linear and scale-free (atol = 0): a large start keeps 0.5¹⁵⁰⁰ out of underflow.
        &Vector1::new(1e250),
        &Vector1::new(0.0),
        &ts,
        &opts,
    )
    .unwrap();
    // The amplitude over a block of steps (a rotating pair does not have a constant norm).
    let amp = |k: usize| {
        (k.saturating_sub(10)..=k)
            .map(|j| sol.q[j][0].hypot(sol.qd[j][0] / omega))
            .fold(0.0, f64::max)
    };
    (amp(n2) / amp(n1)).powf(1.0 / (n2 - n1) as f64)
}

#[test]
fn measured_dissipation_matches_the_spectral_radius() {
    for rho in [0.0, 0.5, 0.8] {
        let p = GeneralizedAlpha::from_rho_inf(rho).unwrap();
        // ρ∞ = 0 annihilates a high mode at once: nothing left to measure at large Ω.
        let cases: &[(f64, usize, usize)] = if rho == 0.0 {
            &[(1.0, 100, 300), (0.3, 500, 2500)]
        } else {
            &[(1e4, 500, 1500), (1.0, 300, 900), (0.3, 500, 2500)]
        };
        for &(w, n1, n2) in cases {
            let measured = measured_decay(rho, w, n1, n2);
            let theory = spectral_radius(&amplification(&p, w));
            println!("rho_inf {rho}, Ω = {w}: measured {measured:.6}, spectral radius {theory:.6}");
            assert!(
                (measured - theory).abs() < 3e-3 * theory,
                "rho_inf {rho}, Ω = {w}: {measured} vs {theory}"
            );
            if w > 100.0 {
                assert!((measured - rho).abs() < 5e-3, "{measured} vs rho_inf {rho}");
            }
        }
        // Ω → 0: no dissipation to the precision measurable. (At Ω = 1e4 the near-triple
        // root makes the amplitude ∝ n² ρⁿ: over steps 500–1500 that is 3^(1/500) ≈ 1.002.)
        let low = measured_decay(rho, 0.01, 1000, 5000);
        println!("rho_inf {rho}, Ω = 0.01: measured {low:.9}");
        assert!((low - 1.0).abs() < 1e-6, "{low}");
    }
}

#[test]
fn error_control_meets_the_requested_tolerance() {
    let sys = BaseExcited::new();
    let ts = times(201, 4.0);
    for rtol in [1e-4, 1e-6, 1e-8] {
        let opts = GeneralizedAlphaOptions {
            tolerances: Tolerances::new(rtol, rtol * 1e-3),
            ..GeneralizedAlphaOptions::default()
        };
        let sol = generalized_alpha(
            &sys,
            &base_motion,
            &Vector1::zeros(),
            &Vector1::zeros(),
            &ts,
            &opts,
        )
        .unwrap();
        let err = ts
            .iter()
            .enumerate()
            .map(|(i, &t)| (sol.q[i][0] - sys.exact(t).0).abs())
            .fold(0.0, f64::max)
            / sys.peak();
        let s = sol.stats;
        println!("rtol {rtol:e}: error/peak {err:.2e}, {s:?}");
        // Error per unit step bounds the sum of the local errors; the estimate is of leading
        // order only, so the global error lands near the tolerance (1.5× measured at 1e-4).
        assert!(err < 2.0 * rtol, "rtol {rtol:e}: error {err:e}");
        assert!(
            err > 1e-3 * rtol,
            "suspiciously small error: the control is not what it seems"
        );
        assert!(s.newton_iterations >= s.accepted && s.factorizations >= s.accepted);
        assert!(s.jacobian_evaluations >= 1 && s.evaluations > s.newton_iterations);
    }
}

#[test]
fn nonlinear_cart_pendulum_matches_dop853() {
    let sys = CartPendulum::new();
    let (q0, qd0) = CartPendulum::START;
    let (q0, qd0) = (Vector2::from(q0), Vector2::from(qd0));
    let ts = times(101, 3.0);
    let zero = |_t: f64| Prescribed::<0>::zero();
    let reference = sys.reference(&ts);
    for rtol in [1e-5, 1e-7] {
        let opts = GeneralizedAlphaOptions {
            tolerances: Tolerances::new(rtol, rtol * 1e-3),
            ..GeneralizedAlphaOptions::default()
        };
        let sol = generalized_alpha(&sys, &zero, &q0, &qd0, &ts, &opts).unwrap();
        let err = CartPendulum::error(&sol.q, &reference);
        println!("rtol {rtol:e}: error {err:.2e}, {:?}", sol.stats);
        assert!(err < 10.0 * rtol, "rtol {rtol:e}: {err:e}");
        // The energy is conserved by the system: the solver's drift stays of the tolerance's order.
        let e = |i: usize| {
            let (t, v) = flexdyn_runtime::Dynamics::energy(
                &sys,
                0.0,
                &sol.q[i],
                &sol.qd[i],
                &Prescribed::zero(),
            );
            t + v
        };
        assert!(((e(ts.len() - 1) - e(0)) / e(0)).abs() < 100.0 * rtol);
    }
}

#[test]
fn invalid_rho_inf_is_an_error_that_names_it() {
    let sys = BaseExcited::new();
    for rho in [-0.1, 1.5, f64::NAN] {
        let opts = GeneralizedAlphaOptions {
            rho_inf: rho,
            ..GeneralizedAlphaOptions::default()
        };
        let e = generalized_alpha(
            &sys,
            &base_motion,
            &Vector1::zeros(),
            &Vector1::zeros(),
            &[0.0, 1.0],
            &opts,
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                OdeError::InvalidOption {
                    name: "rho_inf",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("[0, 1]"));
    }
}

#[test]
fn simulate_runs_generalized_alpha_by_name() {
    let sys = BaseExcited::new();
    let ts = times(41, 2.0);
    let sol = simulate(
        &sys,
        &base_motion,
        &Vector1::zeros(),
        &Vector1::zeros(),
        &ts,
        Method::GeneralizedAlpha,
        Tolerances::new(1e-7, 1e-12),
    )
    .unwrap();
    assert_eq!(sol.method, Method::GeneralizedAlpha);
    let err = (0..ts.len())
        .map(|i| (sol.q[i][0] - sys.exact(ts[i]).0).abs())
        .fold(0.0, f64::max)
        / sys.peak();
    assert!(err < 1e-6, "{err:e}");
}
