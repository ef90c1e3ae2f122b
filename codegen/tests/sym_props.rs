//! Property tests of the engine on random expressions:
//! - a derivative matches a central finite difference of `eval`;
//! - expansion preserves the value;
//! - canonicalisation is idempotent (rebuilding a node from its children gives the same id)
//!   and independent of the order in which terms and factors are given.

use flexdyn_codegen::{Atom, Ctx, ExprId, Func};
use proptest::prelude::*;

/// A random expression over three parameters a, b, c.
#[derive(Clone, Debug)]
enum E {
    Var(u32),
    Int(i64),
    Add(Box<E>, Box<E>),
    Sub(Box<E>, Box<E>),
    Mul(Box<E>, Box<E>),
    Pow(Box<E>, i64),
    F(Func, Box<E>),
}

fn arb() -> impl Strategy<Value = E> {
    let leaf = prop_oneof![(0u32..3).prop_map(E::Var), (-3i64..4).prop_map(E::Int)];
    leaf.prop_recursive(4, 24, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| E::Add(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| E::Sub(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| E::Mul(Box::new(a), Box::new(b))),
            (inner.clone(), prop_oneof![2i64..4, -2i64..0])
                .prop_map(|(a, n)| E::Pow(Box::new(a), n)),
            (inner.clone(), prop::sample::select(Func::ALL.to_vec()))
                .prop_map(|(a, f)| E::F(f, Box::new(a))),
        ]
    })
}

fn build(c: &mut Ctx, e: &E) -> ExprId {
    match e {
        E::Var(i) => c.atom(Atom::Param(*i)),
        E::Int(n) => c.int(*n),
        E::Add(a, b) => {
            let (x, y) = (build(c, a), build(c, b));
            c.add2(x, y)
        }
        E::Sub(a, b) => {
            let (x, y) = (build(c, a), build(c, b));
            c.sub(x, y)
        }
        E::Mul(a, b) => {
            let (x, y) = (build(c, a), build(c, b));
            c.mul2(x, y)
        }
        E::Pow(a, n) => {
            let x = build(c, a);
            c.pow(x, *n)
        }
        E::F(f, a) => {
            let mut x = build(c, a);
            if matches!(f, Func::Ln | Func::Sqrt) {
                // a positive argument, 1 + x², so most cases have a real value
                let (one, sq) = (c.one(), c.pow(x, 2));
                x = c.add2(one, sq);
            }
            c.func(*f, x)
        }
    }
}

fn at(p: [f64; 3]) -> impl Fn(Atom) -> f64 {
    move |a| match a {
        Atom::Param(i) => p[i as usize],
        _ => f64::NAN,
    }
}

fn close(x: f64, y: f64, tol: f64) -> bool {
    (x - y).abs() <= tol * (1.0 + x.abs().max(y.abs()))
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200)
}

proptest! {
    // Constant expressions (about a quarter) are rejected by the derivative test; every
    // test still needs `cases` accepted cases.
    #![proptest_config(ProptestConfig { cases: cases(), max_global_rejects: 4 * cases(), ..ProptestConfig::default() })]

    #[test]
    fn derivative_matches_finite_difference(e in arb(), p in prop::array::uniform3(-1.0f64..1.0)) {
        let mut c = Ctx::new();
        let x = build(&mut c, &e);
        // with respect to a parameter that occurs (else both sides are trivially 0)
        let atoms = c.atoms(x);
        let Some(&wrt @ Atom::Param(k)) = atoms.first() else {
            return Err(TestCaseError::reject("a constant"));
        };
        let (k, name) = (k as usize, c.atom_name(wrt));
        let d = c.diff(x, wrt);
        let f = |v: f64| {
            let mut q = p;
            q[k] = v;
            c.eval(x, &at(q))
        };
        let fd = |h: f64| (f(p[k] + h) - f(p[k] - h)) / (2.0 * h);
        let (coarse, fine) = (fd(2e-5), fd(1e-5));
        let exact = c.eval(d, &at(p));
        // The finite difference is a truth only where it is trustworthy: a moderate value (no
        // cancellation in f(a + h) - f(a - h)) and two step sizes that agree (a small h^2
        // error term; `sin(u^9)` or `x + exp(64)` fail one of the two and are skipped).
        prop_assume!(fine.is_finite() && exact.is_finite() && f(p[k]).abs() < 1e6);
        prop_assume!(close(coarse, fine, 1e-6));
        prop_assert!(close(exact, fine, 1e-4), "d/d{name} {} = {} ({exact}) vs fd {fine}", c.text(x), c.text(d));
    }

    #[test]
    fn expansion_preserves_value(e in arb(), p in prop::array::uniform3(-1.0f64..1.0)) {
        let mut c = Ctx::new();
        let x = build(&mut c, &e);
        let y = c.expand(x).expect("small");
        let (vx, vy) = (c.eval(x, &at(p)), c.eval(y, &at(p)));
        prop_assume!(vx.is_finite() && vx.abs() < 1e8);
        prop_assert!(close(vx, vy, 1e-9), "{} = {vx} vs expanded {} = {vy}", c.text(x), c.text(y));
        prop_assert_eq!(c.expand(y).expect("small"), y);
    }

    #[test]
    fn canonicalisation_is_idempotent(e in arb()) {
        let mut c = Ctx::new();
        let x = build(&mut c, &e);
        // every node rebuilt from its own children is itself
        let mut stack = vec![x];
        while let Some(n) = stack.pop() {
            let node = c.node(n).clone();
            let kids = c.children(n);
            let again = c.rebuild(&node, &kids);
            prop_assert_eq!(again, n, "rebuilding {} changed it", c.text(n));
            stack.extend(kids);
        }
    }

    #[test]
    fn order_of_terms_and_factors_does_not_matter(
        es in prop::collection::vec(arb(), 2..6),
        seed in any::<u64>(),
    ) {
        let mut c = Ctx::new();
        let ids: Vec<ExprId> = es.iter().map(|e| build(&mut c, e)).collect();
        let mut shuffled = ids.clone();
        // Fisher–Yates with a fixed LCG
        let mut s = seed;
        for i in (1..shuffled.len()).rev() {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            shuffled.swap(i, (s >> 33) as usize % (i + 1));
        }
        let a = c.add(ids.clone());
        let b = c.add(shuffled.clone());
        prop_assert_eq!(a, b);
        let m = c.mul(ids.clone());
        let n = c.mul(shuffled.clone());
        prop_assert_eq!(m, n);
        // and independent of the arena's creation order: a fresh arena that builds the
        // shuffled list first prints the same canonical text
        let mut c2 = Ctx::new();
        let rev: Vec<ExprId> = es.iter().rev().map(|e| build(&mut c2, e)).collect();
        let a2 = c2.add(rev.clone());
        let m2 = c2.mul(rev);
        prop_assert_eq!(c.text(a), c2.text(a2));
        prop_assert_eq!(c.text(m), c2.text(m2));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    /// The merge-based product of two terms is the canonical product.
    #[test]
    fn merged_product_of_terms_is_canonical(a in arb(), b in arb()) {
        let mut c = Ctx::new();
        let x = build(&mut c, &a);
        let y = build(&mut c, &b);
        let x = c.expand(x).expect("small");
        let y = c.expand(y).expect("small");
        for s in c.terms(x) {
            for t in c.terms(y) {
                let merged = c.mul_terms(s, t);
                let general = c.mul(vec![s, t]);
                prop_assert_eq!(merged, general, "{} * {}", c.text(s), c.text(t));
            }
        }
    }
}
