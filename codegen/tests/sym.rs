//! The engine, data-driven: canonical forms, expansion, derivatives, printing, integrals,
//! and the diagnostics of the derivation.

mod sym_support;

use flexdyn_codegen::classify::Options;
use flexdyn_codegen::sym::{Atom, Ctx, ExprId, Linearizer, Name, SymError};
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

fn atom(c: &Ctx, name: &str) -> Atom {
    let n = &c.names;
    if let Some(i) = n.params.iter().position(|x| x.flat == name) {
        return Atom::Param(i as u32);
    }
    if let Some(i) = n.coords.iter().position(|x| x.flat == name) {
        return Atom::Coord {
            index: i as u32,
            order: 0,
        };
    }
    if let Some(i) = n.prescribed.iter().position(|x| x.flat == name) {
        return Atom::Prescribed {
            index: i as u32,
            order: 0,
        };
    }
    if name == "x" {
        return Atom::Var(0);
    }
    panic!("{name}")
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
}

/// `∂input/∂wrt` equals `expected`.
fn check_diff(input: &str, wrt: &str, expected: &str) {
    let mut c = ctx();
    let e = expr(&mut c, input);
    let a = atom(&c, wrt);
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

#[test]
fn integrals_linearise() {
    let mut c = ctx();
    let x = c.atom(Atom::Var(0));
    let l = expr(&mut c, "a");
    let zero = c.zero();
    let p1 = c.basis(0, 1, 0, x);
    let p2 = c.basis(0, 2, 0, x);
    let dp2 = c.basis(0, 2, 1, x);
    let mut lin = Linearizer::default();
    // ∫ x^2 dx over 0..a = a^3/3, exactly
    let x2 = c.pow(x, 2);
    let i = c.integral(0, zero, l, x2);
    let v = lin.linearize(&mut c, i).expect("linearise");
    assert_eq!(c.text(v), "1/3*a^3");
    // ∫ (b φ1 φ2 + φ2 φ1 x) = b I12 + I12x; ∫ φ2 φ1 is the same integral as ∫ φ1 φ2
    let b = expr(&mut c, "b");
    let t1 = c.mul(vec![b, p1, p2]);
    let t2 = c.mul(vec![p2, p1, x]);
    let t3 = c.mul(vec![dp2, p1]);
    let body = c.add(vec![t1, t2, t3]);
    let i = c.integral(0, zero, l, body);
    let v = lin.linearize(&mut c, i).expect("linearise");
    assert_eq!(
        c.text(v),
        "b*i_phi_1_phi_2 + i_phi_1_phi_2_x1 + i_phi_1_dphi_2"
    );
    let m21 = c.mul(vec![p2, p1]);
    let i2 = c.integral(0, zero, l, m21);
    let v2 = lin.linearize(&mut c, i2).expect("linearise");
    assert_eq!(c.text(v2), "i_phi_1_phi_2");
    assert_eq!(lin.integrals.len(), 3);
    assert_eq!(lin.integrals[0].text, "∫_0^a phi_1 phi_2 dx");
    // sin(x) cannot be integrated
    let s = c.func(flexdyn_codegen::sym::Func::Sin, x);
    let sp = c.mul(vec![s, p1]);
    let bad = c.integral(0, zero, l, sp);
    match lin.linearize(&mut c, bad) {
        Err(SymError::NotIntegrable { var, factor }) => {
            assert_eq!((var.as_str(), factor.as_str()), ("x", "sin(x)"));
        }
        other => panic!("{other:?}"),
    }
    // bounds must be constant
    let q = expr(&mut c, "q");
    let moving = c.integral(0, zero, q, p1);
    assert!(matches!(
        lin.linearize(&mut c, moving),
        Err(SymError::BoundNotConstant { .. })
    ));
}

#[test]
fn moving_bound_differentiates_by_leibniz() {
    let mut c = ctx();
    let x = c.atom(Atom::Var(0));
    let zero = c.zero();
    let q = expr(&mut c, "q");
    let x2 = c.pow(x, 2);
    let i = c.integral(0, zero, q, x2);
    let d = c.dt(i);
    let want = expr(&mut c, "q^2*der(q)");
    assert_eq!(d, want, "{}", c.text(d));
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
    let a = c.atom(atom(&c, "a"));
    let b = c.atom(atom(&c, "b"));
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
