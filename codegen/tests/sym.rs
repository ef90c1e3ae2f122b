//! The engine, data-driven: canonical forms, expansion, derivatives, printing, integrals,
//! and the diagnostics of the derivation.

mod sym_support;

use flexdyn_codegen::Options;
use flexdyn_codegen::{Atom, Ctx, ExprId, Linearizer, Name, SymError};
use sym_support::{derive_err, expr};

/// A context with parameters a, b, c, coordinates q, delta_1_1, prescribed u, variable x,
/// and bases phi, psi.
fn ctx() -> Ctx {
    let mut c = Ctx::new();
    for p in ["a", "b", "c", "rho1"] {
        c.names.params.push(Name::new(p, &[]));
    }
    c.names.coords.push(Name::new("q", &[]));
    c.names.coords.push(Name::new("delta", &[1, 1]));
    c.names.prescribed.push(Name::new("u", &[]));
    c.names.vars.push("x".into());
    c.names.bases.push("phi".into());
    c.names.bases.push("psi".into());
    c
}

/// The atom named `name` (read through the text form: `a`, `q`, `der(q)`, `x`).
fn atom(c: &mut Ctx, name: &str) -> Atom {
    let e = expr(c, name);
    c.as_atom(e)
        .unwrap_or_else(|| panic!("{name} is not an atom"))
}

/// Building `input` gives the canonical text `expected`.
fn check(input: &str, expected: &str) {
    let mut c = ctx();
    let e = expr(&mut c, input);
    assert_eq!(c.text(e), expected, "canonical form of {input}");
}

#[test]
fn canonical_forms() {
    check("b + a", "a + b");
    check("a*a", "a^2");
    check("a*a^2*b*a^-3", "b");
    check("2*a + 3*a", "5*a");
    check("a - a", "0");
    check("1/2*a*2", "a");
    check("(a*b)^2", "a^2*b^2");
    check("(a^2)^3", "a^6");
    check("a/b", "a/b");
    check("a/(b*c^2)", "a/(b*c^2)");
    check("-a", "-a");
    check("b - a", "-a + b");
    check("a + 1 + 2", "3 + a");
    check("1/2*rho1*der(delta_1_1)^2", "1/2*rho1*der(delta_1_1)^2");
    check("der(q, 2)*3/4", "3/4*der(q, 2)");
    check("sin(0) + cos(0) + exp(0) + ln(1)", "2");
    check("sqrt(4/9)", "2/3");
    check("(a + b)*(b + a)", "(a + b)^2");
    check("2^-2", "1/4");
    check("a*b + b*a", "2*a*b");
    check("c*b*a", "a*b*c");
    check("q + a*q + a", "a + a*q + q");
}

/// `expand(input)` is identical to the canonical `expected`.
fn check_expand(input: &str, expected: &str) {
    let mut c = ctx();
    let e = expr(&mut c, input);
    let x = c.expand(e).expect("expand");
    let want = expr(&mut c, expected);
    assert_eq!(
        x,
        want,
        "expand({input}) = {}, expected {}",
        c.text(x),
        c.text(want)
    );
    let again = c.expand(x).expect("expand");
    assert_eq!(again, x, "expansion is idempotent");
}

#[test]
fn expansion() {
    check_expand("(a + b)^2", "a^2 + 2*a*b + b^2");
    check_expand("(a - b)*(a + b)", "a^2 - b^2");
    check_expand("(a + b)^3", "a^3 + 3*a^2*b + 3*a*b^2 + b^3");
    check_expand("a*(b + c) - a*b", "a*c");
    check_expand("sin(a*(b + c))", "sin(a*b + a*c)");
    check_expand("(a + 1)^2/b", "a^2/b + 2*a/b + 1/b");
    check_expand("(1/a + b)^2", "1/a^2 + 2*b/a + b^2");
    check_expand("phi_1(a*(x + 1))", "phi_1(a*x + a)");
    check_expand(
        "integral(x, 0, a, (x + 1)^2)",
        "integral(x, 0, a, x^2 + 2*x + 1)",
    );
}

/// `∂input/∂wrt` equals `expected`.
fn check_diff(input: &str, wrt: &str, expected: &str) {
    let mut c = ctx();
    let e = expr(&mut c, input);
    let a = atom(&mut c, wrt);
    let d = c.diff(e, a);
    let d = c.expand(d).expect("expand");
    let want = expr(&mut c, expected);
    let want = c.expand(want).expect("expand");
    assert_eq!(
        d,
        want,
        "d/d{wrt} {input} = {}, expected {}",
        c.text(d),
        c.text(want)
    );
}

#[test]
fn derivatives() {
    check_diff("a^3", "a", "3*a^2");
    check_diff("a*b", "a", "b");
    check_diff("a*b", "c", "0");
    check_diff("sin(a)", "a", "cos(a)");
    check_diff("cos(2*a)", "a", "-2*sin(2*a)");
    check_diff("tan(a)", "a", "1 + tan(a)^2");
    check_diff("sinh(a)*cosh(b)", "a", "cosh(a)*cosh(b)");
    check_diff("tanh(a)", "a", "1 - tanh(a)^2");
    check_diff("exp(a^2)", "a", "2*a*exp(a^2)");
    check_diff("ln(a)", "a", "1/a");
    check_diff("sqrt(a)", "a", "1/2/sqrt(a)");
    check_diff("1/a", "a", "-1/a^2");
    check_diff("q*der(q)", "q", "der(q)");
    check_diff("(a + b)^2", "a", "2*a + 2*b");
    check_diff("phi_1(x)^2", "x", "2*phi_1(x)*phi_1'(x)");
    check_diff("phi_1(2*x)", "x", "2*phi_1'(2*x)");
    check_diff("psi_2'''(a*x)", "x", "a*psi_2^(4)(a*x)");
    check_diff("integral(x, 0, a, x^2)", "x", "0");
    // Leibniz: d/da ∫_0^a a x φ(x) dx = ∫_0^a x φ(x) dx + a·a φ(a)
    check_diff(
        "integral(x, 0, a, a*x*phi_1(x))",
        "a",
        "integral(x, 0, a, x*phi_1(x)) + a^2*phi_1(a)",
    );
}

/// `d/dt input` equals `expected`.
fn check_dt(input: &str, expected: &str) {
    let mut c = ctx();
    let e = expr(&mut c, input);
    let d = c.dt(e);
    let d = c.expand(d).expect("expand");
    let want = expr(&mut c, expected);
    let want = c.expand(want).expect("expand");
    assert_eq!(
        d,
        want,
        "d/dt {input} = {}, expected {}",
        c.text(d),
        c.text(want)
    );
}

#[test]
fn time_derivatives() {
    check_dt("q^2", "2*q*der(q)");
    check_dt("a*q", "a*der(q)");
    check_dt("sin(u)", "cos(u)*der(u)");
    check_dt("der(q)", "der(q, 2)");
    check_dt("t^2*a", "2*a*t");
    check_dt("a*b", "0");
    check_dt("u*q", "der(u)*q + u*der(q)");
    check_dt("der(u, 2)", "der(u, 3)");
    check_dt("phi_1(q)", "phi_1'(q)*der(q)");
    // a moving bound differentiates by Leibniz: d/dt ∫_0^q x^2 dx = q^2 q̇
    check_dt("integral(x, 0, q, x^2)", "q^2*der(q)");
    check_dt("integral(x, 0, a, q*x)", "integral(x, 0, a, x*der(q))");
}

#[test]
fn latex() {
    let mut c = ctx();
    let cases = [
        ("der(delta_1_1)", "\\dot{\\delta}_{1,1}"),
        ("der(delta_1_1, 2)", "\\ddot{\\delta}_{1,1}"),
        ("1/2*rho1*der(q)^2", "\\frac{1}{2} \\rho_{1} \\dot{q}^{2}"),
        ("a/b", "\\frac{a}{b}"),
        ("-a + sin(u)", "-a + \\sin\\left(u\\right)"),
        ("sqrt(a)", "\\sqrt{a}"),
    ];
    for (input, want) in cases {
        let e = expr(&mut c, input);
        assert_eq!(c.latex(e), want, "{input}");
    }
}

#[test]
fn input_order_does_not_matter() {
    // Build the same sum and product in two orders, in two fresh arenas whose nodes were
    // created in different orders: the printed canonical forms agree, and within one arena
    // the ids agree.
    let terms = [
        "a*b",
        "c",
        "q^2",
        "sin(u)",
        "der(q)*a",
        "b^3",
        "2*delta_1_1",
    ];
    let mut c1 = ctx();
    let ids: Vec<ExprId> = terms.iter().map(|t| expr(&mut c1, t)).collect();
    let fwd = c1.add(ids.clone());
    let rev = c1.add(ids.iter().rev().copied().collect());
    assert_eq!(fwd, rev);
    let pf = c1.mul(ids.clone());
    let pr = c1.mul(ids.iter().rev().copied().collect());
    assert_eq!(pf, pr);
    let mut c2 = ctx();
    let ids2: Vec<ExprId> = terms.iter().rev().map(|t| expr(&mut c2, t)).collect();
    let s2 = c2.add(ids2.clone());
    let p2 = c2.mul(ids2);
    assert_eq!(c1.text(fwd), c2.text(s2));
    assert_eq!(c1.text(pf), c2.text(p2));
}

/// Linearising `input` gives the canonical `expected` (read after linearisation, so it may
/// name the modal integrals the linearisation created).
fn check_linear(input: &str, expected: &str) {
    let mut c = ctx();
    let e = expr(&mut c, input);
    let v = Linearizer::default()
        .linearize(&mut c, e)
        .unwrap_or_else(|err| panic!("linearise {input}: {err}"));
    let want = expr(&mut c, expected);
    assert_eq!(
        v,
        want,
        "linearise({input}) = {}, expected {expected}",
        c.text(v)
    );
}

#[test]
fn integrals_linearise() {
    check_linear("integral(x, 0, a, x^2)", "1/3*a^3");
    check_linear("integral(x, b, a, 3*x^2)", "a^3 - b^3");
    check_linear("integral(x, 0, a, phi_1(x)*phi_2(x))", "i_phi_1_phi_2");
    check_linear("integral(x, 0, a, phi_2(x)*phi_1(x))", "i_phi_1_phi_2");
    check_linear(
        "integral(x, 0, a, b*phi_1(x)*phi_2(x) + x*phi_2(x)*phi_1(x) + phi_2'(x)*phi_1(x))",
        "b*i_phi_1_phi_2 + i_phi_1_phi_2_x1 + i_phi_1_dphi_2",
    );
    check_linear("q*integral(x, 0, a, b*phi_1(x))", "b*q*i_phi_1");
    check_linear("integral(x, 0, a, 0*phi_1(x))", "0");
}

#[test]
fn modal_integrals_are_shared_and_named() {
    let mut c = ctx();
    let mut lin = Linearizer::default();
    // ∫ φ2 φ1 is the same integral as ∫ φ1 φ2: one table entry
    for text in [
        "integral(x, 0, a, phi_1(x)*phi_2(x))",
        "integral(x, 0, a, phi_2(x)*phi_1(x))",
        "integral(x, 0, a, x*phi_2(x)*phi_1(x))",
    ] {
        let e = expr(&mut c, text);
        lin.linearize(&mut c, e).expect("linearise");
    }
    assert_eq!(lin.integrals.len(), 2);
    assert_eq!(lin.integrals[0].text, "∫_0^a phi_1 phi_2 dx");
    assert_eq!(lin.integrals[1].text, "∫_0^a phi_1 phi_2 x dx");
}

#[test]
fn integrals_that_cannot_be_linearised() {
    let mut c = ctx();
    let mut lin = Linearizer::default();
    // sin(x) cannot be integrated
    let bad = expr(&mut c, "integral(x, 0, a, sin(x)*phi_1(x))");
    match lin.linearize(&mut c, bad) {
        Err(SymError::NotIntegrable { var, factor }) => {
            assert_eq!((var.as_str(), factor.as_str()), ("x", "sin(x)"));
        }
        other => panic!("{other:?}"),
    }
    // bounds must be constant
    let moving = expr(&mut c, "integral(x, 0, q, phi_1(x))");
    match lin.linearize(&mut c, moving) {
        Err(SymError::BoundNotConstant { var, bound }) => {
            assert_eq!((var.as_str(), bound.as_str()), ("x", "q"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn too_large_is_an_error_not_a_hang() {
    let mut c = ctx();
    c.max_terms = 100;
    let e = expr(&mut c, "(a + b + c + q + u)^12");
    match c.expand(e) {
        Err(e @ SymError::TooLarge { .. }) => assert!(e.to_string().contains("max-terms")),
        other => panic!("{other:?}"),
    }
}

/// Each bad model gives a diagnostic with this code whose message contains `text`.
fn check_err(src: &str, opts: &Options, code: &str, text: &str) {
    let errs = derive_err(src, opts);
    assert!(
        errs.iter()
            .any(|e| e.code == code && e.message.contains(text)),
        "expected {code} containing {text:?}, got {errs:?}"
    );
}

#[test]
fn derivation_diagnostics() {
    let o = Options::default();
    check_err(
        "model m\nparam a\ncoord q\nkinetic = a*der(q)^4\n",
        &o,
        "not-quadratic",
        "must be quadratic in the velocities",
    );
    check_err(
        "model m\nparam L\ncoord q\nbasis phi[j](x) on x in 0..L\nindex j in 1..2\nkinetic = integral(x, 0, L, der(q)^2*sin(x))\n",
        &o,
        "not-integrable",
        "sin(x)",
    );
    check_err(
        "model m\nparam a\ncoord q\nkinetic = a*der(q)^2\npotential = q^a\n",
        &o,
        "bad-exponent",
        "exponents must be numbers",
    );
    check_err(
        "model m\ncoord q\nkinetic = der(q)^2/0\n",
        &o,
        "division-by-zero",
        "division by zero",
    );
    check_err(
        "model m\nparam a, b, c\ncoord q\nkinetic = (a + b + c + der(q))^2\npotential = (a + b + c + q)^40\n",
        &Options { max_terms: 50 },
        "too-large",
        "max-terms",
    );
    check_err(
        "model m\ncoord q\nkinetic = der(q)^2 + der(q, 2)*q\n",
        &o,
        "not-quadratic",
        "accelerations",
    );
}

/// The machine-integer fast path of the coefficients falls back to exact big rationals on
/// overflow: every result here leaves `i64` and is compared with `BigRational` arithmetic.
#[test]
fn coefficients_overflowing_i64_stay_exact() {
    use num_bigint::BigInt;
    use num_rational::BigRational;
    let big = |n: i128, d: i128| BigRational::new(BigInt::from(n), BigInt::from(d));
    let mut c = ctx();
    let a = expr(&mut c, "a");
    let b = expr(&mut c, "b");
    let p62 = 1i128 << 62;
    // products: (2^62 a) (3 · 2^62 b) = 3 · 2^124 a b
    let x = c.int(p62 as i64);
    let ax = c.mul2(x, a);
    let y = c.int(3 * (p62 as i64 / 2));
    let by = c.mul2(y, b);
    let two = c.int(2);
    let by = c.mul2(by, two);
    let prod = c.mul_terms(ax, by);
    let (coef, _) = c.split_coeff(prod);
    assert_eq!(coef, big(3 * p62, 1) * big(p62, 1));
    // sums: 2^62 a + 2^62 a + 2^62 a = 3 · 2^62 a (past i64::MAX), and back down exactly
    let s = c.add(vec![ax, ax, ax]);
    let (coef, _) = c.split_coeff(s);
    assert_eq!(coef, big(3 * p62, 1));
    let m = c.int(-(p62 as i64));
    let ma = c.mul2(m, a);
    let back = c.add(vec![s, ma, ma, ma]);
    assert_eq!(back, c.zero());
    // fractions whose cross products leave i64: 1/(2^62 - 1) + 1/(2^62 - 3)
    let (d1, d2) = (p62 - 1, p62 - 3);
    let f1 = c.rational(1, d1 as i64);
    let f2 = c.rational(1, d2 as i64);
    let f = c.add2(f1, f2);
    assert_eq!(c.as_num(f), Some(&(big(1, d1) + big(1, d2))));
    // and a product of such fractions with a big numerator collapses back to a small one
    let g = c.mul2(f, f1);
    let g = c.div(g, f1);
    assert_eq!(g, f);
    // i64::MIN survives negation through the big path
    let min = c.int(i64::MIN);
    let neg = c.neg(min);
    assert_eq!(c.as_num(neg), Some(&big(-(i64::MIN as i128), 1)));
}
