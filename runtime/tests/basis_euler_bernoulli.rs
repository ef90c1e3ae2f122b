//! The clamped–clamped Euler–Bernoulli basis against exact truths: tabulated roots, the
//! asymptotic root formula, the textbook shape (where it is still accurate), the differential
//! equation, the boundary conditions, orthogonality and docs/errata.md §3.23.

use flexdyn_runtime::ModeShapes;
use flexdyn_runtime::basis::{
    BasisError, EulerBernoulliBasis, LinkProperties, Normalisation, euler_bernoulli_beta_l,
};
use flexdyn_runtime::quadrature::{Factor, modal_integral};

const MODES: usize = 32;

fn basis(norm: Normalisation) -> EulerBernoulliBasis {
    EulerBernoulliBasis::new(&LinkProperties::table1(), MODES, norm).unwrap()
}

fn check_root(j: usize, expected: f64) {
    let got = euler_bernoulli_beta_l(j)[j - 1];
    assert!(
        ((got - expected) / expected).abs() < 1e-9,
        "β_{j}L = {got}, expected {expected}"
    );
}

#[test]
fn tabulated_roots() {
    // docs/errata.md §3.23 and Thomson, App. D.
    check_root(1, 4.730040745);
    check_root(2, 7.853204624);
    check_root(3, 10.99560784);
    check_root(4, 14.13716549);
    check_root(5, 17.27875966);
}

#[test]
fn roots_satisfy_the_frequency_equation_and_the_asymptote_up_to_mode_32() {
    let roots = euler_bernoulli_beta_l(MODES);
    for (i, &l) in roots.iter().enumerate() {
        let j = i + 1;
        // cos λ cosh λ = 1 in the stable form cos λ = sech λ.
        let sech = 1.0 / l.cosh();
        assert!((l.cos() - sech).abs() <= 2.0 * f64::EPSILON * l, "mode {j}");
        // λ_j = (2j+1)π/2 + (−1)^{j+1}·2e^{−(2j+1)π/2}(1 + O(e^{−λ})).
        let a = (2 * j + 1) as f64 * std::f64::consts::FRAC_PI_2;
        let offset = if j % 2 == 1 { 2.0 } else { -2.0 } * (-a).exp();
        assert!(
            (l - a - offset).abs() < 3.0 * (-a).exp() * offset.abs() + 4.0 * f64::EPSILON * a,
            "mode {j}: λ − (2j+1)π/2 = {} vs {offset}",
            l - a
        );
    }
}

#[test]
fn shapes_match_the_textbook_form_where_it_is_accurate() {
    // Modes 1–6 (cosh λ ≤ 4e8); agreement to 1e-10 or better.
    let b = basis(Normalisation::MaxPhi);
    let len = LinkProperties::table1().length;
    for j in 1..=6 {
        let l = b.beta_l(j);
        let beta = l / len;
        let sigma = (l.cosh() - l.cos()) / (l.sinh() - l.sin());
        let textbook = |x: f64| {
            (beta * x).cosh() - (beta * x).cos() - sigma * ((beta * x).sinh() - (beta * x).sin())
        };
        let ts = [0.1, 0.25, 0.5, 0.66, 0.9];
        let (num, den) = ts.iter().fold((0.0, 0.0), |(n, d), t| {
            let (o, tb) = (b.phi(j, 0, t * len), textbook(t * len));
            (n + o * tb, d + tb * tb)
        });
        let ratio = num / den;
        for t in ts {
            let x = t * len;
            let r = b.phi(j, 0, x) - ratio * textbook(x);
            // The textbook form itself carries an error of about ε·cosh λ.
            let tol = 1e-13 + 10.0 * f64::EPSILON * l.cosh();
            assert!(r.abs() < tol, "mode {j} at {t}L: {r:e}");
        }
    }
}

#[test]
fn boundary_conditions_and_the_beam_equation_up_to_mode_32() {
    let b = basis(Normalisation::MaxPhi);
    let len = LinkProperties::table1().length;
    for j in 1..=MODES {
        let beta = b.beta_l(j) / len;
        for x in [0.0, len] {
            assert!(b.phi(j, 0, x).abs() < 1e-12, "mode {j}: φ({x}) ≠ 0");
            assert!(
                (b.phi(j, 1, x) / beta).abs() < 1e-12,
                "mode {j}: φ′({x}) ≠ 0"
            );
        }
        // φ'''' = β⁴ φ, relative to β⁴·max|φ| = β⁴.
        for t in [0.05, 0.3, 0.5, 0.77, 0.95] {
            let x = t * len;
            let r = b.phi(j, 4, x) - beta.powi(4) * b.phi(j, 0, x);
            assert!(r.abs() < 1e-10 * beta.powi(4), "mode {j} at {t}L: {r}");
        }
    }
}

#[test]
fn max_normalisation_and_sign_convention() {
    let b = basis(Normalisation::MaxPhi);
    let len = LinkProperties::table1().length;
    for j in 1..=MODES {
        let n = 20000;
        let mut mx = 0.0f64;
        let mut first = None;
        for i in 0..=n {
            let v = b.phi(j, 0, len * i as f64 / n as f64);
            mx = mx.max(v.abs());
            if first.is_none() && v.abs() > 1e-2 {
                first = Some(v);
            }
        }
        assert!(mx <= 1.0 + 1e-13 && mx > 1.0 - 1e-5, "mode {j}: max {mx}");
        assert!(first.unwrap() > 0.0, "mode {j}: first lobe negative");
    }
}

#[test]
fn orthogonality_and_errata_3_23() {
    let b = basis(Normalisation::Mass);
    let link = LinkProperties::table1();
    let len = link.length;
    let f = |mode, deriv| Factor {
        family: 0,
        mode,
        deriv,
    };
    for j in 1..=MODES {
        let q1 = modal_integral(&b, &[f(j, 0), f(j, 0)], 0, 0.0, len).unwrap();
        assert!(
            (link.rho_a() * q1 - 1.0).abs() < 1e-12,
            "mode {j}: mass {q1}"
        );
        let q2 = modal_integral(&b, &[f(j, 2), f(j, 2)], 0, 0.0, len).unwrap();
        let expected = (b.beta_l(j) / len).powi(4) * q1;
        assert!(((q2 - expected) / expected).abs() < 1e-10, "mode {j}: q²");
        for k in (j + 1)..=MODES {
            let off = modal_integral(&b, &[f(j, 0), f(k, 0)], 0, 0.0, len).unwrap();
            assert!((link.rho_a() * off).abs() < 1e-12, "modes {j},{k}: {off}");
        }
    }
    // The numbers quoted in docs/errata.md §3.23: q²L⁴/∫φ² = (β_jL)⁴.
    for (j, v) in [(1, 500.5639), (2, 3803.537), (3, 14617.63)] {
        let q1 = modal_integral(&b, &[f(j, 0), f(j, 0)], 0, 0.0, len).unwrap();
        let q2 = modal_integral(&b, &[f(j, 2), f(j, 2)], 0, 0.0, len).unwrap();
        assert!(((q2 * len.powi(4) / q1 - v) / v).abs() < 1e-6);
    }
}

#[test]
fn psi_is_phi_prime_and_omega_follows_from_p() {
    let b = basis(Normalisation::MaxPhi);
    let link = LinkProperties::table1();
    for j in [1, 7, 32] {
        for x in [0.1, 0.5, 0.9].map(|t| t * link.length) {
            for d in 0..3 {
                let (a, e) = (b.shape(1, j, d, x), b.shape(0, j, d + 1, x));
                let scale = (b.beta_l(j) / link.length).powi(i32::from(d) + 1);
                assert!((a - e).abs() < 1e-13 * scale, "mode {j} deriv {d}");
            }
        }
        let omega = b.beta_l(j).powi(2) * (link.ei() / link.rho_a()).sqrt() / link.length.powi(2);
        assert!(((b.omega(j) - omega) / omega).abs() < 1e-15);
    }
    assert!(b.shape(2, 1, 0, 0.1).is_nan());
    assert!(b.shape(0, 0, 0, 0.1).is_nan());
    assert!(b.shape(0, MODES + 1, 0, 0.1).is_nan());
    assert_eq!((b.modes(), b.families()), (MODES, 2));
}

#[test]
fn invalid_input_is_a_typed_error() {
    let mut link = LinkProperties::table1();
    link.density = -1.0;
    assert!(matches!(
        EulerBernoulliBasis::new(&link, 3, Normalisation::MaxPhi),
        Err(BasisError::InvalidParameter { name: "rho", .. })
    ));
    assert!(matches!(
        EulerBernoulliBasis::new(&LinkProperties::table1(), 0, Normalisation::MaxPhi),
        Err(BasisError::InvalidModeCount { requested: 0 })
    ));
}
