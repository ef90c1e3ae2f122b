//! The clamped–clamped Timoshenko basis against independent truths: the Euler–Bernoulli
//! limit, the full frequency equation (`docs/errata.md` §3.15) and the paper's printed (3.15),
//! the boundary conditions, the differential equations (B.1), the Rayleigh quotient (5.5),
//! weighted orthogonality (§3.17) and the truncation shifts of §3.15.

use flexdyn_runtime::ModeShapes;
use flexdyn_runtime::basis::{
    BasisError, FrequencyEquation, LinkProperties, Normalisation, TimoshenkoBasis,
    euler_bernoulli_beta_l, timoshenko_p_roots, truncation_shift,
};
use flexdyn_runtime::quadrature::{Factor, modal_integral};

const MODES: usize = 32;
const GS: [f64; 2] = [2.6e9, 2.6e10];

fn link_with_g(g: f64) -> LinkProperties {
    let mut link = LinkProperties::table1();
    link.shear_modulus = g;
    link
}

fn basis(g: f64, eq: FrequencyEquation, norm: Normalisation) -> TimoshenkoBasis {
    TimoshenkoBasis::new(&link_with_g(g), MODES, eq, norm).unwrap()
}

fn phi(mode: usize, deriv: u8) -> Factor {
    Factor {
        family: 0,
        mode,
        deriv,
    }
}

fn psi(mode: usize, deriv: u8) -> Factor {
    Factor {
        family: 1,
        mode,
        deriv,
    }
}

#[test]
fn euler_bernoulli_limit() {
    // Shear and rotary terms off: G → ∞ and a slender section (r² ≈ 1e-14).
    let mut link = LinkProperties::table1();
    link.shear_modulus = 1e30;
    link.second_moment = 1e-22;
    let p = timoshenko_p_roots(&link, MODES, FrequencyEquation::Full).unwrap();
    let eb = euler_bernoulli_beta_l(MODES);
    for j in 0..MODES {
        let d = (p[j].sqrt() - eb[j]) / eb[j];
        assert!(d.abs() < 1e-9, "mode {}: {d:e}", j + 1);
    }
    let t = timoshenko_p_roots(&link, 3, FrequencyEquation::Truncated).unwrap();
    for j in 0..3 {
        assert!(((t[j].sqrt() - eb[j]) / eb[j]).abs() < 1e-9);
    }
}

/// The full frequency equation of `docs/errata.md` §3.15, in its real form continuous through the
/// cut-off, written out independently of the crate.
fn errata_full(p: f64, r2: f64, b2: f64) -> f64 {
    let inner = ((r2 - b2).powi(2) + 4.0 / (p * p)).sqrt();
    let s1sq = -(r2 + b2) / 2.0 + inner / 2.0;
    let s2 = ((r2 + b2) / 2.0 + inner / 2.0).sqrt();
    let (ch, sh_over_s1) = if s1sq > 0.0 {
        let s1 = s1sq.sqrt();
        ((p * s1).cosh(), (p * s1).sinh() / s1)
    } else {
        let s1 = (-s1sq).sqrt();
        ((p * s1).cos(), (p * s1).sin() / s1)
    };
    let coef = (p * p * b2 * (r2 - b2).powi(2) + 3.0 * b2 - r2) / (2.0 * s2);
    ch * (p * s2).cos() - 1.0 - coef * sh_over_s1 * (p * s2).sin()
}

/// The paper's (3.15) as printed, with the truncated-model wave numbers (B.5 with 4/p²).
fn paper_3_15(p: f64, r2: f64, b2: f64) -> f64 {
    let inner = ((r2 + b2).powi(2) + 4.0 / (p * p)).sqrt();
    let s1 = (-(r2 + b2) / 2.0 + inner / 2.0).sqrt();
    let s2 = ((r2 + b2) / 2.0 + inner / 2.0).sqrt();
    let coef = p * (3.0 * b2 - r2 + p * p * b2 * b2 * (b2 + r2)) / (2.0 * (1.0 + p * p * b2 * r2));
    (p * s1).cosh() * (p * s2).cos() - coef * (p * s1).sinh() * (p * s2).sin() - 1.0
}

fn check_sign_change(f: impl Fn(f64) -> f64, p: f64, what: &str) {
    let (lo, hi) = (f(p * (1.0 - 1e-10)), f(p * (1.0 + 1e-10)));
    assert!(
        lo * hi < 0.0,
        "{what}: no sign change at p = {p} ({lo}, {hi})"
    );
}

#[test]
fn roots_are_roots_of_the_printed_equations() {
    for g in GS {
        let link = link_with_g(g);
        let (r2, b2) = (link.r2(), link.b2());
        let full = timoshenko_p_roots(&link, 10, FrequencyEquation::Full).unwrap();
        for (j, &p) in full.iter().enumerate() {
            check_sign_change(
                |p| errata_full(p, r2, b2),
                p,
                &format!("full, mode {}", j + 1),
            );
        }
        let trunc = timoshenko_p_roots(&link, 10, FrequencyEquation::Truncated).unwrap();
        for (j, &p) in trunc.iter().enumerate() {
            check_sign_change(
                |p| paper_3_15(p, r2, b2),
                p,
                &format!("(3.15), mode {}", j + 1),
            );
        }
    }
    // Above the cut-off too (G = 2.6e9: modes 20.. lie above p = 640.5).
    let link = link_with_g(2.6e9);
    let full = timoshenko_p_roots(&link, MODES, FrequencyEquation::Full).unwrap();
    for (j, &p) in full.iter().enumerate().skip(18) {
        check_sign_change(
            |p| errata_full(p, link.r2(), link.b2()),
            p,
            &format!("full, mode {}", j + 1),
        );
    }
}

#[test]
fn truncation_shift_reproduces_the_errata_table() {
    // docs/errata.md §3.15: (ω_truncated − ω_full)/ω_full in percent, modes 1–5.
    let table = [
        (2.6e9, [-0.029, -0.117, -0.258, -0.43, -0.60]),
        (2.6e10, [-0.0056, -0.038, -0.125, -0.29, -0.54]),
    ];
    for (g, expected) in table {
        let shift = truncation_shift(&link_with_g(g), 5).unwrap();
        for j in 0..5 {
            let pct = 100.0 * shift[j];
            // The table is printed to two significant figures.
            assert!(
                (pct - expected[j]).abs() < 0.05 * expected[j].abs() + 5e-4,
                "G = {g}, mode {}: {pct:.4} % vs {} %",
                j + 1,
                expected[j]
            );
        }
    }
}

#[test]
fn boundary_conditions_to_1e_10() {
    for g in GS {
        for eq in [FrequencyEquation::Full, FrequencyEquation::Truncated] {
            let b = basis(g, eq, Normalisation::MaxPhi);
            let len = b.link().length;
            for j in 1..=MODES {
                for x in [0.0, len] {
                    // φ is dimensionless with max|φ| = 1; ψ·L is dimensionless.
                    assert!(
                        b.phi(j, 0, x).abs() < 1e-10,
                        "G {g} {eq:?} mode {j}: φ({x})"
                    );
                    assert!(
                        (b.psi(j, 0, x) * len).abs() < 1e-10,
                        "G {g} {eq:?} mode {j}: ψ({x}) = {}",
                        b.psi(j, 0, x)
                    );
                }
            }
        }
    }
}

#[test]
fn both_equations_of_b1_hold_at_interior_points() {
    for g in GS {
        let link = link_with_g(g);
        let b = basis(g, FrequencyEquation::Full, Normalisation::MaxPhi);
        let (ei, kag, ra, ri) = (link.ei(), link.kag(), link.rho_a(), link.rho_i());
        for j in 1..=MODES {
            let w2 = b.omega(j).powi(2);
            let xs: Vec<f64> = (1..20).map(|i| i as f64 / 20.0 * link.length).collect();
            let (mut r1, mut s1, mut r2, mut s2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for &x in &xs {
                let (f1, f2) = (b.phi(j, 1, x), b.phi(j, 2, x));
                let (g0, g1, g2) = (b.psi(j, 0, x), b.psi(j, 1, x), b.psi(j, 2, x));
                let f0 = b.phi(j, 0, x);
                // EI ψ″ + KAG(φ′ − ψ) + ρIω²ψ = 0
                r1 = r1.max((ei * g2 + kag * (f1 - g0) + ri * w2 * g0).abs());
                s1 = s1.max((ei * g2).abs() + kag * (f1.abs() + g0.abs()) + ri * w2 * g0.abs());
                // KAG(φ″ − ψ′) + ρAω²φ = 0
                r2 = r2.max((kag * (f2 - g1) + ra * w2 * f0).abs());
                s2 = s2.max(kag * (f2.abs() + g1.abs()) + ra * w2 * f0.abs());
            }
            assert!(
                r1 < 1e-8 * s1,
                "G {g} mode {j}: first equation {:e}",
                r1 / s1
            );
            assert!(
                r2 < 1e-8 * s2,
                "G {g} mode {j}: second equation {:e}",
                r2 / s2
            );
        }
    }
}

#[test]
fn rayleigh_quotient_5_5_equals_omega_squared() {
    for g in GS {
        let link = link_with_g(g);
        let b = basis(g, FrequencyEquation::Full, Normalisation::MaxPhi);
        let l = link.length;
        for j in 1..=MODES {
            let i = |f: &[Factor]| modal_integral(&b, f, 0, 0.0, l).unwrap();
            let q1_cap = link.rho_a() * i(&[phi(j, 0), phi(j, 0)]);
            let q1 = i(&[psi(j, 0), psi(j, 0)]);
            let q2 = i(&[psi(j, 1), psi(j, 1)]);
            let m = i(&[phi(j, 1), psi(j, 0)]);
            let q5 = i(&[phi(j, 1), phi(j, 1)]);
            let w2 =
                (link.ei() * q2 + link.kag() * (-2.0 * m + q5 + q1)) / (q1_cap + link.rho_i() * q1);
            let exact = b.omega(j).powi(2);
            assert!(
                ((w2 - exact) / exact).abs() < 1e-8,
                "G {g} mode {j}: {:e}",
                (w2 - exact) / exact
            );
        }
    }
}

#[test]
fn weighted_orthogonality_errata_3_17() {
    let n = 24; // through the cut-off at G = 2.6e9 (between modes 19 and 20)
    for g in GS {
        let link = link_with_g(g);
        let b =
            TimoshenkoBasis::new(&link, n, FrequencyEquation::Full, Normalisation::Mass).unwrap();
        let l = link.length;
        let i = |f: &[Factor]| modal_integral(&b, f, 0, 0.0, l).unwrap();
        let mass = |j, k| {
            link.rho_a() * i(&[phi(j, 0), phi(k, 0)]) + link.rho_i() * i(&[psi(j, 0), psi(k, 0)])
        };
        let stiff = |j, k| {
            link.ei() * i(&[psi(j, 1), psi(k, 1)])
                + link.kag()
                    * (i(&[phi(j, 1), phi(k, 1)])
                        - i(&[phi(j, 1), psi(k, 0)])
                        - i(&[psi(j, 0), phi(k, 1)])
                        + i(&[psi(j, 0), psi(k, 0)]))
        };
        let mdiag: Vec<f64> = (1..=n).map(|j| mass(j, j)).collect();
        let kdiag: Vec<f64> = (1..=n).map(|j| stiff(j, j)).collect();
        for j in 1..=n {
            assert!((mdiag[j - 1] - 1.0).abs() < 1e-12, "mass normalisation {j}");
            let w2 = b.omega(j).powi(2);
            assert!(((kdiag[j - 1] - w2) / w2).abs() < 1e-9, "K_jj = ω² ({j})");
            for k in (j + 1)..=n {
                let m = mass(j, k) / (mdiag[j - 1] * mdiag[k - 1]).sqrt();
                let s = stiff(j, k) / (kdiag[j - 1] * kdiag[k - 1]).sqrt();
                assert!(m.abs() < 1e-12, "G {g}: mass ({j},{k}) = {m:e}");
                assert!(s.abs() < 1e-12, "G {g}: stiffness ({j},{k}) = {s:e}");
            }
        }
    }
    // docs/errata.md §3.17: the individual ∫φ₁φ₃/√(∫φ₁²∫φ₃²) is not zero: 1.9e-3 at G = 2.6e9, 2.7e-3
    // at 2.6e10.
    for (g, expected) in [(2.6e9, 1.9e-3), (2.6e10, 2.7e-3)] {
        let b = basis(g, FrequencyEquation::Full, Normalisation::MaxPhi);
        let l = b.link().length;
        let i = |f: &[Factor]| modal_integral(&b, f, 0, 0.0, l).unwrap();
        let c = i(&[phi(1, 0), phi(3, 0)])
            / (i(&[phi(1, 0), phi(1, 0)]) * i(&[phi(3, 0), phi(3, 0)])).sqrt();
        assert!((c.abs() - expected).abs() < 0.06 * expected, "G {g}: {c:e}");
    }
}

#[test]
fn normalisations_and_sign_convention() {
    let g = 2.6e9;
    let bm = basis(g, FrequencyEquation::Full, Normalisation::MaxPhi);
    let bs = basis(g, FrequencyEquation::Full, Normalisation::Mass);
    let link = link_with_g(g);
    let len = link.length;
    for j in 1..=MODES {
        let n = 20000;
        let mut mx = 0.0f64;
        let mut first = None;
        for i in 0..=n {
            let v = bm.phi(j, 0, len * i as f64 / n as f64);
            mx = mx.max(v.abs());
            if first.is_none() && v.abs() > 1e-2 {
                first = Some(v);
            }
        }
        assert!(mx <= 1.0 + 1e-13 && mx > 1.0 - 1e-5, "mode {j}: max {mx}");
        assert!(first.unwrap() > 0.0, "mode {j}: first lobe negative");
        // The mass-normalised shape is a positive multiple of the max-normalised one.
        let ratio = bs.phi(j, 0, 0.37 * len) / bm.phi(j, 0, 0.37 * len);
        assert!(ratio > 0.0);
        for t in [0.1, 0.5, 0.8] {
            for fam in 0..2 {
                let a = bs.shape(fam, j, 1, t * len);
                let b = ratio * bm.shape(fam, j, 1, t * len);
                let scale = ratio.abs() * (bm.p(j) / len).powi(1 + fam as i32);
                assert!((a - b).abs() < 1e-12 * scale, "mode {j} family {fam}");
            }
        }
        let i = |f: &[Factor]| modal_integral(&bs, f, 0, 0.0, len).unwrap();
        let m =
            link.rho_a() * i(&[phi(j, 0), phi(j, 0)]) + link.rho_i() * i(&[psi(j, 0), psi(j, 0)]);
        assert!((m - 1.0).abs() < 1e-12, "mode {j}: modal mass {m}");
    }
}

#[test]
fn derivatives_of_every_order_are_consistent() {
    let b = basis(2.6e9, FrequencyEquation::Full, Normalisation::MaxPhi);
    let len = b.link().length;
    for j in [1, 3, 20, 21, 32] {
        for fam in 0..2 {
            for t in [0.13, 0.5, 0.91] {
                let x = t * len;
                let h = 1e-7 * len;
                for d in 0..6u8 {
                    let fd = (b.shape(fam, j, d, x + h) - b.shape(fam, j, d, x - h)) / (2.0 * h);
                    let exact = b.shape(fam, j, d + 1, x);
                    let scale = (b.p(j) / len).powi(i32::from(d) + 1)
                        * if fam == 1 { b.p(j) / len } else { 1.0 };
                    assert!(
                        (fd - exact).abs() < 1e-5 * scale,
                        "mode {j} family {fam} deriv {d}: {fd} vs {exact}"
                    );
                }
            }
        }
    }
}

#[test]
fn accessors_and_cutoff() {
    let b = basis(2.6e9, FrequencyEquation::Full, Normalisation::MaxPhi);
    let link = link_with_g(2.6e9);
    assert_eq!((b.modes(), b.families()), (MODES, 2));
    assert!(b.p(0).is_nan() && b.p(MODES + 1).is_nan());
    assert!(b.shape(2, 1, 0, 0.0).is_nan());
    let expected_omega = b.p(1) * (link.ei() / link.rho_a()).sqrt() / link.length.powi(2);
    assert!(((b.omega(1) - expected_omega) / expected_omega).abs() < 1e-15);
    // p² = ρAω²L⁴/(EI)
    let p_back = (link.rho_a() * b.omega(5).powi(2) * link.length.powi(4) / link.ei()).sqrt();
    assert!(((p_back - b.p(5)) / b.p(5)).abs() < 1e-14);
    // G = 2.6e9: the cut-off p = 1/(rb) = 640.5 lies between modes 19 and 20.
    assert!(!b.above_cutoff(19) && b.above_cutoff(20));
    let pc = 1.0 / (link.r2() * link.b2()).sqrt();
    assert!(b.p(19) < pc && b.p(20) > pc);
}

fn check_invalid(name: &'static str, value: f64) {
    let mut link = LinkProperties::table1();
    link.set("L", 0.05).unwrap();
    let err = link.set(name, value).unwrap_err();
    match &err {
        BasisError::InvalidParameter {
            name: n,
            value: v,
            range,
        } => {
            assert_eq!((*n, *range), (name, "finite and > 0"));
            assert!(v.to_bits() == value.to_bits());
        }
        other => panic!("unexpected error {other:?}"),
    }
    assert!(err.to_string().contains(name) && err.to_string().contains("> 0"));
}

#[test]
fn invalid_parameters_are_named() {
    check_invalid("L", 0.0);
    check_invalid("E", -7.1e10);
    check_invalid("G", f64::NAN);
    check_invalid("K", f64::INFINITY);
    check_invalid("A", -1.0);
    check_invalid("I", 0.0);
    check_invalid("rho", f64::NEG_INFINITY);
    let mut link = LinkProperties::table1();
    link.shear_coefficient = -0.83;
    assert!(matches!(
        TimoshenkoBasis::new(&link, 3, FrequencyEquation::Full, Normalisation::MaxPhi),
        Err(BasisError::InvalidParameter { name: "K", .. })
    ));
    assert!(matches!(
        TimoshenkoBasis::new(
            &LinkProperties::table1(),
            0,
            FrequencyEquation::Full,
            Normalisation::MaxPhi
        ),
        Err(BasisError::InvalidModeCount { requested: 0 })
    ));
    assert!(matches!(
        LinkProperties::table1().set("Gx", 1.0),
        Err(BasisError::UnknownParameter { .. })
    ));
}
