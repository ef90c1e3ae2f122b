//! Flexure-hinge formulas checked against each other and against the exact integrals.
//!
//! Run with `--nocapture` to see Table 2's values and the thin-limit convergence table.

use flexdyn_runtime::hinge::{CircularHinge, HingeError, Notch};

fn hinge(t_over_r: f64) -> CircularHinge {
    let r = 3e-3;
    CircularHinge::new(t_over_r * r, r, 3e-3, 7.1e10).expect("valid hinge")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Lobontiu's closed forms (A.1, corrected A.2) equal the exact integrals of the full notch.
#[test]
fn lobontiu_equals_exact_integrals() {
    let check = |t_over_r: f64| {
        let h = hinge(t_over_r);
        let lob = h.lobontiu().unwrap();
        let exact = h.exact(Notch::Full).unwrap();
        let (dt, dx) = (rel(lob.k_theta, exact.k_theta), rel(lob.k_x, exact.k_x));
        println!("t/R = {t_over_r:<8.1e} Lobontiu vs exact: k_θ {dt:.1e}, k_x {dx:.1e}");
        assert!(
            dt < 1e-10,
            "t/R = {t_over_r}: k_θ {} vs {}",
            lob.k_theta,
            exact.k_theta
        );
        assert!(
            dx < 1e-10,
            "t/R = {t_over_r}: k_x {} vs {}",
            lob.k_x,
            exact.k_x
        );
    };
    check(1e-7);
    check(1e-5);
    check(1e-3);
    check(0.01);
    check(1.0 / 6.0);
    check(0.3);
    check(1.0);
    check(3.0);
}

/// (A.2) as printed is negative; the corrected bracket gives a positive k_x.
#[test]
fn printed_a2_is_negative() {
    let h = CircularHinge::TABLE_2;
    let (t, r, eb) = (h.t, h.radius, h.modulus * h.width);
    let root = (t * (4.0 * r + t)).sqrt();
    let atan = (1.0 + 4.0 * r / t).sqrt().atan();
    let printed = 2.0 * (2.0 * r + t) / root * (atan - std::f64::consts::FRAC_PI_2) / eb;
    assert!(printed < 0.0, "printed (A.2) compliance = {printed}");
    assert!(h.lobontiu().unwrap().k_x > 0.0);
}

/// Paros–Weisbord's full equations equal the exact integrals, for the full notch (γ = 1 + β)
/// and for notches truncated at several block heights (γ = H/(2R)).
#[test]
fn paros_weisbord_equals_exact_integrals() {
    let check = |t_over_r: f64, notch: Notch| {
        let h = hinge(t_over_r);
        let pw = h.paros_weisbord(notch).unwrap();
        let exact = h.exact(notch).unwrap();
        println!(
            "t/R = {t_over_r:<8.1e} {notch:?}: PW vs exact k_θ {:.1e}, k_x {:.1e}",
            rel(pw.k_theta, exact.k_theta),
            rel(pw.k_x, exact.k_x)
        );
        assert!(
            rel(pw.k_theta, exact.k_theta) < 1e-10,
            "t/R = {t_over_r}, {notch:?}: k_θ {} vs {}",
            pw.k_theta,
            exact.k_theta
        );
        assert!(
            rel(pw.k_x, exact.k_x) < 1e-10,
            "t/R = {t_over_r}, {notch:?}: k_x {} vs {}",
            pw.k_x,
            exact.k_x
        );
    };
    let r = 3e-3;
    let truncated = |h_over_r: f64| Notch::Truncated {
        block_height: h_over_r * r,
    };
    check(1e-3, Notch::Full);
    check(1.0 / 6.0, Notch::Full);
    check(1.0, Notch::Full);
    check(1.0 / 6.0, truncated(1.0)); // Table 2: H = 3 mm, γ = 0.5
    check(1.0 / 6.0, truncated(0.2));
    check(1.0 / 6.0, truncated(2.0));
    check(1.0 / 6.0, truncated(1.0 / 6.0 + 2.0)); // H = t + 2R: the full notch
    check(0.01, truncated(0.05));
    check(0.5, truncated(1.5));
}

/// A notch truncated at H = t + 2R is the full notch, by every route.
#[test]
fn truncation_at_full_height_is_the_full_notch() {
    let h = CircularHinge::TABLE_2;
    let top = Notch::Truncated {
        block_height: h.t + 2.0 * h.radius,
    };
    assert!(rel(h.gamma(top).unwrap(), h.gamma(Notch::Full).unwrap()) < 1e-15);
    assert!(rel(h.notch_length(top).unwrap(), 2.0 * h.radius) < 1e-15);
    let (a, b) = (h.exact(top).unwrap(), h.exact(Notch::Full).unwrap());
    assert!(rel(a.k_theta, b.k_theta) < 1e-12 && rel(a.k_x, b.k_x) < 1e-12);
}

/// PW simplified → Lobontiu as t/R → 0. The ratio's distance from 1 is first order in t/R,
/// with the coefficient 1/8 that the table exhibits (and the next correction O((t/R)²)).
#[test]
fn paros_weisbord_simplified_thin_limit() {
    println!("t/R        k_θ PW simplified / Lobontiu   ratio − 1     (ratio − 1)/(t/R)");
    let mut previous = f64::INFINITY;
    for k in 1..=7 {
        let t_over_r = 10f64.powi(-k);
        let h = hinge(t_over_r);
        let ratio = h.paros_weisbord_simplified_k_theta().unwrap() / h.lobontiu().unwrap().k_theta;
        let d = (ratio - 1.0).abs();
        println!(
            "{t_over_r:<10.0e} {ratio:<30.15} {d:<13.3e} {:.6}",
            d / t_over_r
        );
        assert!(d < previous, "not converging at t/R = {t_over_r}");
        assert!(ratio < 1.0, "the simplified formula underestimates k_θ");
        // First-order convergence, 1 − ratio = (t/R)/8 + O((t/R)²).
        assert!(
            (d / t_over_r - 0.125).abs() < t_over_r,
            "t/R = {t_over_r}: (1 − ratio)/(t/R) = {}",
            d / t_over_r
        );
        previous = d;
    }
    assert!(previous < 1e-6);
}

/// Table 2: every formula, full and truncated notch, printed; the figures of `docs/errata.md` §Table 2 for the
/// truncated notch (k_θ up about 0.2 %, k_x up about 5 %, notch 4.873 mm, γ = 0.5) checked.
#[test]
fn table_2_values() {
    let h = CircularHinge::TABLE_2;
    let full = h.report(Notch::Full).unwrap();
    let truncated = h
        .report(Notch::Truncated {
            block_height: CircularHinge::TABLE_2_BLOCK_HEIGHT,
        })
        .unwrap();
    for (name, r) in [("full", &full), ("truncated at H = 3 mm", &truncated)] {
        println!(
            "Table 2, {name} notch (γ = {:.6}, length {:.6} mm)",
            r.gamma,
            r.notch_length * 1e3
        );
        println!("  formula                     k_θ [N·m/rad]        k_x [N/m]");
        println!(
            "  Lobontiu (full notch)       {:<20.12e} {:.12e}",
            r.lobontiu.k_theta, r.lobontiu.k_x
        );
        println!(
            "  Paros–Weisbord              {:<20.12e} {:.12e}",
            r.paros_weisbord.k_theta, r.paros_weisbord.k_x
        );
        println!(
            "  PW simplified (full notch)  {:<20.12e}",
            r.paros_weisbord_simplified_k_theta
        );
        println!(
            "  exact integrals             {:<20.12e} {:.12e}",
            r.exact.k_theta, r.exact.k_x
        );
    }
    assert!(rel(truncated.gamma, 0.5) < 1e-15);
    assert!((truncated.notch_length - 4.873e-3).abs() < 0.5e-6);
    let dk_theta = truncated.exact.k_theta / full.exact.k_theta - 1.0;
    let dk_x = truncated.exact.k_x / full.exact.k_x - 1.0;
    println!(
        "truncation raises k_θ by {:.3} %, k_x by {:.3} %",
        dk_theta * 100.0,
        dk_x * 100.0
    );
    assert!((0.001..0.003).contains(&dk_theta), "Δk_θ = {dk_theta}");
    assert!((0.04..0.06).contains(&dk_x), "Δk_x = {dk_x}");
    // Independent order-of-magnitude anchor: the simplified formula is within its O(t/R)
    // error of the exact value.
    assert!(rel(full.paros_weisbord_simplified_k_theta, full.exact.k_theta) < 0.3);
}

/// Invalid geometry is a named error that states the valid range.
#[test]
fn invalid_parameters_are_named() {
    let check = |result: Result<CircularHinge, HingeError>, expected: &str| match result {
        Err(HingeError::InvalidParameter { name, range, .. }) => {
            assert_eq!(name, expected);
            assert!(range.contains("> 0"), "{range}");
        }
        other => panic!("expected an error naming {expected}, got {other:?}"),
    };
    check(CircularHinge::new(0.0, 3e-3, 3e-3, 7e10), "t");
    check(CircularHinge::new(-1e-3, 3e-3, 3e-3, 7e10), "t");
    check(CircularHinge::new(f64::NAN, 3e-3, 3e-3, 7e10), "t");
    check(CircularHinge::new(1e-3, 0.0, 3e-3, 7e10), "R");
    check(CircularHinge::new(1e-3, f64::INFINITY, 3e-3, 7e10), "R");
    check(CircularHinge::new(1e-3, 3e-3, -3e-3, 7e10), "b");
    check(CircularHinge::new(1e-3, 3e-3, 3e-3, 0.0), "E");
    check(CircularHinge::new(1e-3, 3e-3, 3e-3, f64::NEG_INFINITY), "E");
    // A hinge whose public fields were set out of range is caught by every method.
    let mut bad = CircularHinge::TABLE_2;
    bad.width = -1.0;
    assert!(matches!(
        bad.lobontiu(),
        Err(HingeError::InvalidParameter { name: "b", .. })
    ));
    assert!(matches!(
        bad.exact(Notch::Full),
        Err(HingeError::InvalidParameter { name: "b", .. })
    ));
}

#[test]
fn invalid_block_height_is_named() {
    let h = CircularHinge::TABLE_2;
    for block_height in [0.4e-3, 0.5e-3, 6.6e-3, f64::NAN, f64::INFINITY] {
        let notch = Notch::Truncated { block_height };
        match h.exact(notch) {
            Err(HingeError::InvalidParameter {
                name: "H", range, ..
            }) => {
                assert!(range.contains("t < H ≤ t + 2R"), "{range}")
            }
            other => panic!("H = {block_height}: expected an H error, got {other:?}"),
        }
        assert!(h.paros_weisbord(notch).is_err());
    }
    let message = h
        .gamma(Notch::Truncated { block_height: 1e-4 })
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("H = 0.0001") && message.contains("must be"),
        "{message}"
    );
}

/// A notch whose radius is far below its thickness: Lobontiu's axial compliance tends to
/// `(1/Eb) (u/2 + (π/16 − 1/4) u² + O(u³))`, `u = 4R/t` (the bracket's expansion, worked by
/// hand), and stays finite and positive however small R is. Its printed form subtracts π/2
/// from a number that tends to π/2: it lost every digit and gave `k_x = inf` at R/t ≈ 1e-17.
/// Where the exact integral still resolves the notch (R/t down to 1e-5), it agrees too.
#[test]
fn lobontiu_axial_stiffness_of_a_vanishing_notch() {
    let (t, b, e) = (5e-4, 3e-3, 7.1e10);
    for r_over_t in [1e-5, 1e-8, 1e-12, 1e-17, 1e-25, 1e-33, 1e-100] {
        let h = CircularHinge::new(t, r_over_t * t, b, e).expect("valid hinge");
        let k = h.lobontiu().unwrap();
        assert!(
            k.k_x.is_finite() && k.k_x > 0.0,
            "R/t = {r_over_t:e}: k_x = {}",
            k.k_x
        );
        assert!(
            k.k_theta.is_finite() && k.k_theta > 0.0,
            "R/t = {r_over_t:e}"
        );
        let u = 4.0 * r_over_t;
        let series = (u / 2.0 + (std::f64::consts::PI / 16.0 - 0.25) * u * u) / (e * b);
        let d = rel(1.0 / k.k_x, series);
        println!("R/t = {r_over_t:<7.0e} 1/k_x against its expansion: {d:.1e}");
        assert!(d < 1e-14 + 4.0 * u * u, "R/t = {r_over_t:e}: {d:e}");
        if r_over_t >= 1e-5 {
            let exact = h.exact(Notch::Full).unwrap();
            assert!(
                rel(k.k_x, exact.k_x) < 1e-10,
                "R/t = {r_over_t:e}: against the integral"
            );
        }
    }
}
