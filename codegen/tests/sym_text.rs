//! The engine's text form (`sym::text`): printing and reading are inverse on every node
//! kind, reading errors are typed values with a position, and no input panics the reader.

mod sym_support;

use flexdyn_codegen::{Atom, Ctx, Expr, ExprId, Func, Name, Node, ParseErrorKind};
use num_bigint::BigInt;
use num_rational::BigRational;
use proptest::prelude::*;

/// Names for some indices of every table; the indices past them print (and read) as the
/// numbered fallbacks `p4`, `q2`, `u1`, `x1`, `b2_1(x)`, `I1`.
fn named() -> Ctx {
    let mut c = Ctx::new();
    for p in ["a", "b", "c", "rho1"] {
        c.names.params.push(Name::new(p, &[]));
    }
    c.names.coords.push(Name::new("q", &[]));
    c.names.coords.push(Name::new("delta", &[1, 2]));
    c.names.prescribed.push(Name::new("u", &[]));
    c.names.vars.push("x".into());
    c.names.bases.push("phi".into());
    c.names.bases.push("psi".into());
    c.names.integrals.push("i_phi_1_phi_2".into());
    c
}

/// A random expression covering every node kind, built through the constructors.
#[derive(Clone, Debug)]
enum E {
    Atom(Atom),
    Num(i64, i64),
    /// A rational beyond the machine integers.
    Big(bool),
    Add(Box<E>, Box<E>),
    Sub(Box<E>, Box<E>),
    Mul(Box<E>, Box<E>),
    Div(Box<E>, Box<E>),
    Pow(Box<E>, i64),
    F(Func, Box<E>),
    Basis(u32, i64, u32, Box<E>),
    Integral(u32, Box<E>, Box<E>, Box<E>),
}

fn atom() -> impl Strategy<Value = Atom> {
    prop_oneof![
        (0u32..6).prop_map(Atom::Param),
        (0u32..3, 0u8..4).prop_map(|(index, order)| Atom::Coord { index, order }),
        (0u32..2, 0u8..4).prop_map(|(index, order)| Atom::Prescribed { index, order }),
        Just(Atom::Time),
        (0u32..2).prop_map(Atom::Var),
        (0u32..3).prop_map(Atom::ModalIntegral),
    ]
}

fn arb() -> impl Strategy<Value = E> {
    let leaf = prop_oneof![
        4 => atom().prop_map(E::Atom),
        2 => (-20i64..20, 1i64..8).prop_map(|(n, d)| E::Num(n, d)),
        1 => any::<bool>().prop_map(E::Big),
    ];
    leaf.prop_recursive(4, 32, 3, |inner| {
        let b = |e: E| Box::new(e);
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Add(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Sub(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Mul(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| E::Div(b(x), b(y))),
            (inner.clone(), -3i64..4).prop_map(move |(x, n)| E::Pow(b(x), n)),
            (inner.clone(), prop::sample::select(Func::ALL.to_vec()))
                .prop_map(move |(x, f)| E::F(f, b(x))),
            (0u32..3, -1i64..3, 0u32..6, inner.clone()).prop_map(move |(f, m, d, x)| E::Basis(
                f,
                m,
                d,
                b(x)
            )),
            (0u32..2, inner.clone(), inner.clone(), inner.clone())
                .prop_map(move |(v, lo, hi, body)| E::Integral(v, b(lo), b(hi), b(body))),
        ]
    })
}

fn build(c: &mut Ctx, e: &E) -> ExprId {
    match e {
        E::Atom(a) => c.atom(*a),
        E::Num(n, d) => c.rational(*n, *d),
        E::Big(neg) => {
            let n: BigInt = num_traits::pow(BigInt::from(3u8), 50) + 1;
            let n = if *neg { -n } else { n };
            c.num(BigRational::new(n, num_traits::pow(BigInt::from(7u8), 30)))
        }
        E::Add(x, y) | E::Sub(x, y) | E::Mul(x, y) | E::Div(x, y) => {
            let (x2, y2) = (build(c, x), build(c, y));
            match e {
                E::Add(..) => c.add2(x2, y2),
                E::Sub(..) => c.sub(x2, y2),
                E::Mul(..) => c.mul2(x2, y2),
                _ => c.div(x2, y2),
            }
        }
        E::Pow(x, n) => {
            let x = build(c, x);
            c.pow(x, *n)
        }
        E::F(f, x) => {
            let x = build(c, x);
            c.func(*f, x)
        }
        E::Basis(f, m, d, x) => {
            let x = build(c, x);
            c.basis(*f, *m, *d, x)
        }
        E::Integral(v, lo, hi, body) => {
            let (lo, hi, body) = (build(c, lo), build(c, hi), build(c, body));
            c.integral(*v, lo, hi, body)
        }
    }
}

/// The node kinds present in `e`, as a bit set (so the generator's coverage is checked).
fn kinds(c: &Ctx, e: ExprId, acc: &mut u16) {
    *acc |= 1
        << match c.node(e) {
            Node::Num(_) => 0,
            Node::Atom(_) => 1,
            Node::Add(_) => 2,
            Node::Mul(_) => 3,
            Node::Pow(..) => 4,
            Node::Func(..) => 5,
            Node::Basis { .. } => 6,
            Node::Integral { .. } => 7,
        };
    for k in c.children(e) {
        kinds(c, k, acc);
    }
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(500)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    /// expression → text → the same hash-consed id; text → fresh arena → the same text.
    #[test]
    fn text_reads_back_as_the_same_expression(e in arb()) {
        let mut c = named();
        let x = build(&mut c, &e);
        let text = c.text(x);
        let back = c.parse(&text);
        prop_assert_eq!(back.clone(), Ok(x), "{} read back as {:?}", text, back.map(|y| c.text(y)));
        let mut fresh = named();
        let y = fresh.parse(&text).expect("reads in a fresh arena");
        prop_assert_eq!(fresh.text(y), text.clone());
        prop_assert!(fresh.same_as(y, &c, x));
        prop_assert_eq!(fresh.display(y).to_string(), text);
    }

    /// Without names, the self-contained `Expr` round-trips through `Display` and `FromStr`.
    #[test]
    fn expr_round_trips_through_display_and_from_str(e in arb()) {
        let mut c = Ctx::new();
        let x = build(&mut c, &e);
        let expr = Expr::new(c, x);
        let text = expr.to_string();
        let back: Expr = text.parse().expect("reads");
        prop_assert_eq!(&back, &expr, "{}", text);
        prop_assert_eq!(back.to_string(), text);
    }

    /// Any string: the reader returns (never panics), and whatever it accepts is canonical
    /// text away from itself: printing it and reading that again gives the same id; the
    /// engine then differentiates, evaluates and expands it (idempotently) without a panic.
    #[test]
    fn arbitrary_text_never_panics(s in "[-+*/^(),' .0-9a-z_]{0,40}|\\PC{0,40}") {
        let mut c = named();
        if let Ok(e) = c.parse(&s) {
            let t = c.text(e);
            prop_assert_eq!(c.parse(&t), Ok(e), "{:?} read as {}", s, t);
            c.max_terms = 2000;
            let d = c.diff(e, Atom::Param(0));
            let dt = c.dt(e);
            for x in [e, d, dt] {
                c.eval(x, &|_| 0.5);
                if let Ok(y) = c.expand(x) {
                    prop_assert_eq!(c.expand(y), Ok(y), "expanding {} twice", c.text(x));
                }
            }
        }
    }

    /// Printed expressions with one character changed, dropped or doubled: still no panic.
    #[test]
    fn mutated_text_never_panics(e in arb(), at in any::<prop::sample::Index>(), op in 0u8..3, ch in prop::sample::select(b"()+-*/^,'0_x".to_vec())) {
        let mut c = named();
        let x = build(&mut c, &e);
        let mut bytes = c.text(x).into_bytes();
        if !bytes.is_empty() {
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = ch,
                1 => { bytes.remove(i); }
                _ => bytes.insert(i, ch),
            }
        }
        let s = String::from_utf8(bytes).expect("ascii");
        if let Ok(e) = c.parse(&s) {
            let t = c.text(e);
            prop_assert_eq!(c.parse(&t), Ok(e), "{:?} read as {}", s, t);
        }
    }
}

/// The generator reaches every node kind (so the round trip above covers them all).
#[test]
fn generator_covers_every_node_kind() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let mut seen = 0u16;
    for _ in 0..500 {
        let e = arb().new_tree(&mut runner).expect("tree").current();
        let mut c = named();
        let x = build(&mut c, &e);
        kinds(&c, x, &mut seen);
    }
    assert_eq!(seen, 0xff, "node kinds reached: {seen:#010b}");
}

/// One printed form per node kind, read back.
#[test]
fn every_node_kind_has_a_text_form() {
    let cases = [
        "3/4",
        "-12345678901234567890123/7",
        "rho1",
        "delta_1_2",
        "der(q)",
        "der(u, 3)",
        "t",
        "x",
        "i_phi_1_phi_2",
        "p4 + q2 + u1 + x1 + I1",
        "a^2*b/c^3",
        "1/(a + b)",
        "exp(-b)*sqrt(a)",
        "phi_1(x)",
        "psi_2'(x)",
        "phi_m1'''(x)",
        "phi_2^(4)(x)",
        "b2_1(x1)",
        "integral(x, 0, a, x^2*phi_1(x)*psi_2''(x))",
        "0^-1*a",
    ];
    let mut c = named();
    for text in cases {
        let e = c.parse(text).unwrap_or_else(|err| panic!("{text}: {err}"));
        assert_eq!(c.text(e), text, "prints as written");
    }
}

/// Spellings other than the printer's read as the canonical form.
#[test]
fn other_spellings_read_canonically() {
    let mut c = named();
    for (input, canonical) in [
        ("b+a", "a + b"),
        ("0.25*a", "1/4*a"),
        ("der(q,2)*3/4", "3/4*der(q, 2)"),
        ("a^(-2)", "1/a^2"),
        ("- -a", "a"),
        ("2^-2", "1/4"),
        ("der(q, 0)", "q"),
        ("phi_01(x)", "phi_1(x)"),
        ("(((a)))", "a"),
    ] {
        let e = c
            .parse(input)
            .unwrap_or_else(|err| panic!("{input}: {err}"));
        assert_eq!(c.text(e), canonical, "{input}");
    }
}

/// Each bad text gives this error kind at this byte.
#[test]
fn errors_say_where_and_what_was_expected() {
    let too_deep = format!("{}a{}", "(".repeat(300), ")".repeat(300));
    let expected = |e: &'static str, f: &str| ParseErrorKind::Expected {
        expected: e,
        found: f.to_string(),
    };
    let cases: Vec<(&str, usize, ParseErrorKind)> = vec![
        (
            "",
            0,
            expected("an expression (a number, a name or `(`)", "the end"),
        ),
        (
            "a +",
            3,
            expected("an expression (a number, a name or `(`)", "the end"),
        ),
        ("(a + b", 6, expected("`)` or an operator", "the end")),
        (
            "a b",
            2,
            expected("an operator (`+ - * / ^`) or the end", "`b`"),
        ),
        (
            "a # b",
            2,
            expected("an operator (`+ - * / ^`) or the end", "`#`"),
        ),
        (
            "a * # b",
            4,
            expected("an expression (a number, a name or `(`)", "`#`"),
        ),
        ("a^b", 2, expected("an integer exponent", "`b`")),
        ("a^1.5", 2, expected("an integer exponent", "`1.5`")),
        ("sin a", 4, expected("`(` and the arguments", "`a`")),
        ("der(3)", 4, expected("a coordinate name", "`3`")),
        ("zz + 1", 0, ParseErrorKind::UnknownName("zz".into())),
        ("p0", 0, ParseErrorKind::UnknownName("p0".into())),
        ("der(a)", 4, ParseErrorKind::NotTimeDependent("a".into())),
        (
            "integral(q, 0, 1, q)",
            9,
            ParseErrorKind::NotAVariable("q".into()),
        ),
        ("chi_1(x)", 0, ParseErrorKind::UnknownBasis("chi_1".into())),
        (
            "der(q, 300)",
            7,
            ParseErrorKind::OutOfRange {
                what: "derivative order",
                text: "300".into(),
            },
        ),
        (
            "a^99999999999999999999",
            2,
            ParseErrorKind::OutOfRange {
                what: "exponent",
                text: "99999999999999999999".into(),
            },
        ),
        ("10^100000000", 0, ParseErrorKind::TooLarge),
        ("(a^60000)^2", 0, ParseErrorKind::TooLarge),
        (&too_deep, 200, ParseErrorKind::TooDeep),
    ];
    let mut c = named();
    for (text, pos, kind) in cases {
        let err = c.parse(text).expect_err(text);
        assert_eq!((err.pos, &err.kind), (pos, &kind), "{text}: {err}");
    }
    // the message names the position and the expectation
    let err = c.parse("(a + b").expect_err("unclosed");
    assert_eq!(
        err.to_string(),
        "at byte 6: expected `)` or an operator, found the end"
    );
}

/// The deepest accepted nesting reads (no stack overflow on a test thread's stack).
#[test]
fn deepest_nesting_reads() {
    let n = flexdyn_codegen::TEXT_MAX_DEPTH - 1;
    let mut c = named();
    let text = format!("{}a{}", "sin(".repeat(n), ")".repeat(n));
    let e = c.parse(&text).expect("within the limit");
    assert_eq!(c.text(e), text);
}

/// Every expression of every shipped model's derivation (energies, forces, residuals, every
/// classified piece) reads back as the same id.
#[test]
fn derived_models_read_back() {
    let dir = format!("{}/../models", env!("CARGO_MANIFEST_DIR"));
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("models folder")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 6, "{paths:?}");
    let mut kinds_seen = 0u16;
    for path in paths {
        let src = std::fs::read_to_string(&path).expect("read");
        let mut d = sym_support::derive_src(&src);
        let mut all = vec![d.kinetic, d.potential];
        all.extend(d.forces.iter().copied());
        for eq in &d.equations {
            all.push(eq.residual);
            all.push(eq.coriolis);
            all.push(eq.forcing);
            for v in [&eq.mass, &eq.k0, &eq.kt, &eq.coupling] {
                all.extend(v.iter().copied());
            }
        }
        for e in all {
            kinds(&d.ctx, e, &mut kinds_seen);
            let text = d.ctx.text(e);
            assert_eq!(d.ctx.parse(&text), Ok(e), "{}: {text}", path.display());
        }
    }
    // numbers, atoms, sums, products, powers and functions were read; the derived energies
    // are linearised already (no basis functions or integrals: the generator covers those)
    assert_eq!(kinds_seen, 0x3f, "node kinds: {kinds_seen:#010b}");
}

/// The largest derivative orders the text can state differentiate without an overflow
/// panic (the order saturates at its type's maximum, as the time derivative's does).
#[test]
fn extreme_orders_differentiate() {
    let mut c = named();
    let e = c
        .parse("der(u, 255) + phi_1^(4294967295)(x)")
        .expect("reads");
    let x = c.atom(Atom::Var(0));
    let d = c.diff(e, Atom::Var(0));
    let want = c.basis(0, 1, u32::MAX, x);
    assert_eq!(d, want, "{}", c.text(d));
    let dt = c.dt(e);
    let want = c.parse("der(u, 255)").expect("reads");
    assert_eq!(dt, want, "{}", c.text(dt));
}
