//! Gauss–Legendre rules and `modal_integral` against exact integrals.

use flexdyn_runtime::ModeShapes;
use flexdyn_runtime::basis::{FrequencyEquation, LinkProperties, Normalisation, TimoshenkoBasis};
use flexdyn_runtime::quadrature::{
    Factor, GaussLegendre, QuadratureError, composite, modal_integral, modal_panels,
};

/// ∫_a^b x^k dx.
fn monomial(k: i32, a: f64, b: f64) -> f64 {
    (b.powi(k + 1) - a.powi(k + 1)) / f64::from(k + 1)
}

#[test]
fn exact_for_polynomials_up_to_degree_2n_minus_1() {
    for n in 1..=40usize {
        let rule = GaussLegendre::new(n).unwrap();
        for k in 0..(2 * n as i32) {
            let (a, b) = (-0.3, 1.1);
            let exact = monomial(k, a, b);
            let got = rule.integrate(|x| x.powi(k), a, b);
            let scale = monomial(k, 0.0, 1.1).abs() + monomial(k, 0.0, 0.3).abs();
            assert!(
                (got - exact).abs() < 1e-14 * scale,
                "n = {n}, degree {k}: {got} vs {exact}"
            );
        }
        // ... and not for degree 2n: the error is the known nonzero remainder.
        let k = 2 * n as i32;
        let err = rule.integrate(|x| x.powi(k), -1.0, 1.0) - monomial(k, -1.0, 1.0);
        assert!(
            err.abs() > 1e-3 * monomial(k, -1.0, 1.0) * 0.5f64.powi(k),
            "n = {n}"
        );
    }
}

#[test]
fn high_order_rules_stay_accurate() {
    // ∫_{-1}^{1} cos(30x) dx = sin(30)/15; a 60-point rule resolves it to rounding.
    for n in [60usize, 200, 500] {
        let rule = GaussLegendre::new(n).unwrap();
        let got = rule.integrate(|x| (30.0 * x).cos(), -1.0, 1.0);
        assert!((got - 30f64.sin() / 15.0).abs() < 1e-14, "n = {n}");
        let s: f64 = rule.weights().iter().sum();
        assert!((s - 2.0).abs() < 1e-13);
    }
}

#[test]
fn composite_rule_converges_at_order_2n() {
    // Two-point composite rule: error ∝ h⁴ for a smooth integrand.
    let f = |x: f64| (3.0 * x).exp() * (5.0 * x).sin();
    // ∫_0^1 e^{3x} sin 5x dx = e^{3}(3 sin 5 − 5 cos 5)/34 + 5/34
    let exact = (3f64.exp() * (3.0 * 5f64.sin() - 5.0 * 5f64.cos()) + 5.0) / 34.0;
    let e1 = composite(f, 0.0, 1.0, 2, 16).unwrap() - exact;
    let e2 = composite(f, 0.0, 1.0, 2, 32).unwrap() - exact;
    let rate = (e1 / e2).log2();
    assert!((rate - 4.0).abs() < 0.05, "observed rate {rate}");
    // And a 20-point rule over 4 panels is exact to rounding.
    let e = composite(f, 0.0, 1.0, 20, 4).unwrap() - exact;
    assert!(e.abs() < 1e-14 * exact.abs());
}

/// Shapes `cos(k_j x + α_j)` whose products integrate in closed form.
struct Cosines {
    k: Vec<f64>,
    alpha: Vec<f64>,
}

impl ModeShapes for Cosines {
    fn shape(&self, family: usize, mode: usize, deriv: u8, x: f64) -> f64 {
        // Family 1 is the family-0 shape shifted by a quarter period.
        let shift = if family == 1 {
            -std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        let (k, a) = (self.k[mode - 1], self.alpha[mode - 1] + shift);
        k.powi(i32::from(deriv))
            * (k * x + a + f64::from(deriv) * std::f64::consts::FRAC_PI_2).cos()
    }
    fn modes(&self) -> usize {
        self.k.len()
    }
    fn families(&self) -> usize {
        2
    }
}

/// ∫_a^b x^power Π k_i^{d_i} cos(k_i x + θ_i) by the product-to-sum expansion.
fn exact_product(s: &Cosines, factors: &[Factor], power: u32, a: f64, b: f64) -> f64 {
    let mut terms = vec![(0.0f64, 0.0f64, 1.0f64)]; // (Ω, θ, coefficient)
    for f in factors {
        let k = s.k[f.mode - 1];
        let shift = if f.family == 1 {
            -std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        let th = s.alpha[f.mode - 1] + shift + f64::from(f.deriv) * std::f64::consts::FRAC_PI_2;
        let amp = k.powi(i32::from(f.deriv));
        terms = terms
            .iter()
            .flat_map(|&(w, t, c)| {
                [
                    (w + k, t + th, 0.5 * c * amp),
                    (w - k, t - th, 0.5 * c * amp),
                ]
            })
            .collect();
    }
    let (m, h) = ((a + b) / 2.0, (b - a) / 2.0);
    terms
        .iter()
        .map(|&(w, t, c)| {
            // ∫_a^b cos(wx + t) = 2h cos(wm + t) sinc(wh), stable as w → 0.
            let wh = w * h;
            let sinc = if wh.abs() < 1e-4 {
                1.0 - wh * wh / 6.0
            } else {
                wh.sin() / wh
            };
            let s0 = 2.0 * h * (w * m + t).cos() * sinc;
            let v = match power {
                0 => s0,
                1 => {
                    // ∫_{-h}^{h} u cos(wu + wm + t) du = −2 sin(wm + t) ∫_0^h u sin(wu) du.
                    let j = if wh.abs() < 0.1 {
                        let z = wh * wh;
                        w * h.powi(3) * (1.0 / 3.0 - z / 30.0 + z * z / 840.0 - z * z * z / 45360.0)
                    } else {
                        (wh.sin() - wh * wh.cos()) / (w * w)
                    };
                    m * s0 - 2.0 * (w * m + t).sin() * j
                }
                _ => unreachable!("test uses powers 0 and 1"),
            };
            c * v
        })
        .sum()
}

/// (family, mode, deriv) of one factor.
type Spec = (usize, usize, u8);

#[test]
fn modal_integral_of_four_factors_up_to_mode_32_to_1e_13() {
    // Wave numbers like a clamped–clamped link's: (j + ½)π/L, up to mode 32.
    let len = 0.05249;
    let s = Cosines {
        k: (1..=32)
            .map(|j| (j as f64 + 0.5) * std::f64::consts::PI / len)
            .collect(),
        alpha: (1..=32).map(|j| 0.3 * j as f64).collect(),
    };
    let cases: &[(&[Spec], u32)] = &[
        (&[(0, 1, 0), (0, 1, 0)], 0),
        (&[(0, 32, 0), (0, 32, 0)], 0),
        (&[(0, 32, 2), (1, 31, 1)], 0),
        (&[(0, 29, 0), (0, 30, 1), (1, 31, 0), (0, 32, 2)], 0),
        (&[(0, 32, 0), (0, 32, 0), (0, 32, 0), (0, 32, 0)], 0),
        (&[(0, 32, 3), (1, 32, 0), (0, 17, 1), (1, 3, 0)], 1),
        (&[(0, 5, 0)], 1),
        (&[], 1),
    ];
    for &(fs, power) in cases {
        let factors: Vec<Factor> = fs
            .iter()
            .map(|&(family, mode, deriv)| Factor {
                family,
                mode,
                deriv,
            })
            .collect();
        let got = modal_integral(&s, &factors, power, 0.0, len).unwrap();
        let exact = exact_product(&s, &factors, power, 0.0, len);
        // Relative to ∫|integrand| (the integral itself may vanish), bounded by the product of
        // amplitudes × L^{power+1}.
        let amp: f64 = factors
            .iter()
            .map(|f| s.k[f.mode - 1].powi(i32::from(f.deriv)))
            .product();
        let scale = amp * len.powi(power as i32 + 1);
        assert!(
            (got - exact).abs() < 1e-13 * scale,
            "{fs:?} x^{power}: {got} vs {exact} ({:e})",
            (got - exact) / scale
        );
    }
}

#[test]
fn modal_integral_on_a_real_basis_matches_a_finer_rule() {
    let link = LinkProperties::table1();
    let b =
        TimoshenkoBasis::new(&link, 32, FrequencyEquation::Full, Normalisation::MaxPhi).unwrap();
    let len = link.length;
    let f = |family, mode, deriv| Factor {
        family,
        mode,
        deriv,
    };
    for factors in [
        vec![f(0, 32, 0), f(0, 32, 0), f(1, 31, 1), f(0, 30, 2)],
        vec![f(0, 1, 0), f(1, 20, 0), f(0, 21, 1), f(1, 32, 0)],
        vec![f(0, 3, 0)],
    ] {
        let got = modal_integral(&b, &factors, 1, 0.0, len).unwrap();
        let reference = composite(
            |x| {
                x * factors
                    .iter()
                    .map(|g| b.shape(g.family, g.mode, g.deriv, x))
                    .product::<f64>()
            },
            0.0,
            len,
            40,
            4 * modal_panels(&factors),
        )
        .unwrap();
        let abs_scale = composite(
            |x| {
                x * factors
                    .iter()
                    .map(|g| b.shape(g.family, g.mode, g.deriv, x))
                    .product::<f64>()
                    .abs()
            },
            0.0,
            len,
            40,
            4 * modal_panels(&factors),
        )
        .unwrap();
        assert!(
            (got - reference).abs() < 1e-13 * abs_scale,
            "{factors:?}: {:e}",
            (got - reference) / abs_scale
        );
    }
}

struct Broken;

impl ModeShapes for Broken {
    fn shape(&self, _: usize, _: usize, _: u8, x: f64) -> f64 {
        1.0 / (x - 0.5)
    }
    fn modes(&self) -> usize {
        2
    }
    fn families(&self) -> usize {
        1
    }
}

#[test]
fn bad_requests_are_typed_errors() {
    let f = |family, mode| Factor {
        family,
        mode,
        deriv: 0,
    };
    assert_eq!(
        modal_integral(&Broken, &[f(0, 3)], 0, 0.0, 1.0),
        Err(QuadratureError::ModeOutOfRange {
            mode: 3,
            available: 2
        })
    );
    assert_eq!(
        modal_integral(&Broken, &[f(0, 0)], 0, 0.0, 1.0),
        Err(QuadratureError::ModeOutOfRange {
            mode: 0,
            available: 2
        })
    );
    assert_eq!(
        modal_integral(&Broken, &[f(1, 1)], 0, 0.0, 1.0),
        Err(QuadratureError::FamilyOutOfRange {
            family: 1,
            available: 1
        })
    );
    assert!(matches!(
        modal_integral(&Broken, &[f(0, 1)], 0, 0.0, f64::INFINITY),
        Err(QuadratureError::NonFiniteBound { .. })
    ));
    // The integrand of Broken over [0.5, 0.5] is 0 · ∞ at a node: not finite.
    assert!(matches!(
        modal_integral(&Broken, &[f(0, 1)], 0, 0.5, 0.5),
        Err(QuadratureError::NonFiniteResult { .. })
    ));
    let dynamic: &dyn ModeShapes = &Broken;
    assert!(modal_integral(dynamic, &[f(0, 1)], 0, 0.0, 0.25).is_ok());
}
