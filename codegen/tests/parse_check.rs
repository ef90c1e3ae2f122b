//! The checking pass, data driven: `accept` states a model that must check cleanly, `reject`
//! one that must fail with exactly the given codes. Each case adds a few lines to a small
//! common prelude. The prelude's coordinates have no units, so the dimension check (whose
//! cases are in `ui_units.rs`) skips the terms with them and these cases test names,
//! indices and uses only.

use flexdyn_codegen::parse_syntax as parse;
use flexdyn_codegen::render;
use flexdyn_codegen::{CheckOptions, Checked, check_model as check, check_with};

const PRELUDE: &str = "model m \"test\"
const modes = 2
index i in 1..3
index j, k in 1..modes
param m [kg], L [m], Lf [m], EI [N m^2]
coord q, delta[i, j]
prescribed u[i], beta[i]
basis phi[j](x) [1], psi[j](x) [1/m] on x in 0..L
field W[i](x) = sum(j, delta[i, j] * phi[j](x))
";

fn run(body: &str) -> (String, Result<Checked, Vec<String>>) {
    let text = format!("{PRELUDE}{body}\n");
    let result = match parse(&text) {
        Err(d) => Err(d),
        Ok(model) => check(&model),
    };
    let shown = match &result {
        Err(d) => render(d, "case.lag", &text),
        Ok(_) => String::new(),
    };
    (
        shown,
        result.map_err(|d| d.iter().map(|d| d.code.to_string()).collect()),
    )
}

fn accept(body: &str) {
    let (shown, r) = run(body);
    assert!(r.is_ok(), "should check:\n{body}\n{shown}");
}

fn reject(body: &str, codes: &[&str]) {
    let (shown, r) = run(body);
    match r {
        Ok(_) => panic!("should be rejected with {codes:?}:\n{body}"),
        Err(got) => assert_eq!(got, codes, "{body}\n{shown}"),
    }
}

const K: &str = "kinetic = 1/2 * m * der(q)^2\n";

#[test]
fn accepted_models() {
    accept(K);
    accept(&format!(
        "{K}potential = sum(i, 1/2 * integral(x, 0, L, EI * dx(dx(W[i](x)))^2))"
    ));
    // `diff(e, x)` is the long form of `dx(e)`.
    accept(&format!(
        "{K}potential = sum(i, integral(x, 0, L, EI * diff(diff(W[i](x), x), x)^2))"
    ));
    // An integral over another interval is fine when the body uses no basis.
    accept(&format!(
        "{K}potential = sum(i, integral(x, 0, Lf, m * der(u[i])^2 * x))"
    ));
    // The bounds may be written differently if they are the same exact number.
    accept(
        "const half = 1/2\nparam c [1]\nbasis chi(s) on s in 0..1\nkinetic = integral(s, 0, 2*half, der(q)^2 * chi(s)^2)",
    );
    accept(&format!(
        "{K}force delta[i, j] = -der(delta[i, j])\nparam T [s]\nforce q = -der(q) + sin(t / T)"
    ));
    accept(&format!(
        "{K}force delta[1, 2] = 0\nforce delta[i, 1] = u[i]"
    ));
    // Sub-ranges fit: k runs over 1..2, inside delta's j range and inside i's 1..3.
    accept(&format!("{K}potential = sum(k, delta[k, k]^2 + u[k])"));
    accept(&format!(
        "{K}potential = q^(1/2) + q^-2 + q^modes + der(q, 2) * q"
    ));
    accept("field e = q^2 + u[1]\nkinetic = der(e)^2 + der(t) * der(e)");
    // Declarations may come in any order.
    accept("kinetic = n * der(p)^2\ncoord p [m]\nparam n [kg]");
    accept(&format!(
        "{K}potential = sum(i, integral(x, 0, L, dx(W[i](x)) * psi[1](x)))"
    ));
    accept("const big = 10000\nindex n in 1..big\nkinetic = der(q)^2");
}

#[test]
fn rejected_models() {
    reject(
        &format!("{K}potential = dx(q)"),
        &["derivative-outside-integral"],
    );
    reject(
        &format!("{K}param dx [1]\npotential = sum(i, integral(x, 0, L, dx(W[i](x))))"),
        &["unknown-function"],
    );
    reject(&format!("{K}potential = dy(q)"), &["unknown-function"]);
    reject(
        &format!("{K}potential = sum(i, integral(x, 0, Lf, W[i](x)))"),
        &["integral-interval"],
    );
    reject(
        &format!("{K}potential = integral(x, 0, L, integral(x, 0, L, q))"),
        &["not-a-variable"],
    );
    reject(&format!("{K}potential = diff(q, t)"), &["not-a-variable"]);
    reject(
        &format!("{K}potential = integral(q, 0, L, q)"),
        &["not-a-variable"],
    );
    reject(
        &format!("{K}potential = sum(j, phi[j](x))"),
        &["basis-outside-integral"],
    );
    reject(
        &format!("{K}potential = sum(i, integral(x, 0, L, W[i](L)))"),
        &["basis-argument"],
    );
    reject(
        &format!("{K}potential = sum(j, integral(x, 0, L, phi[j]))"),
        &["basis-argument"],
    );
    reject(&format!("{K}potential = q^q"), &["not-exact"]);
    reject(&format!("{K}potential = delta[1, 3]"), &["index-range"]);
    reject(
        &format!("{K}potential = sum(i, delta[i, i])"),
        &["index-range"],
    );
    reject(&format!("{K}potential = delta[modes, 1]"), &["bad-index"]);
    reject(&format!("{K}potential = delta[1 + 1, 1]"), &["bad-index"]);
    reject(&format!("{K}potential = u"), &["index-count"]);
    reject(&format!("{K}potential = q[1]"), &["index-count"]);
    reject(
        &format!("{K}potential = t[1] + modes[1]"),
        &["index-count", "index-count"],
    );
    reject(&format!("{K}force u[i] = 0"), &["force-target"]);
    reject(&format!("{K}force delta[i, i] = 0"), &["rebound-index"]);
    reject(&format!("{K}force q = u[i]"), &["unbound-index"]);
    reject(&format!("{K}field F[i] = u[j]"), &["unbound-index"]);
    reject(
        &format!("{K}potential = der(m) + der(L, 2)"),
        &["constant-derivative", "constant-derivative"],
    );
    reject(
        &format!("{K}potential = der(q, 1/2)"),
        &["derivative-order"],
    );
    reject(
        &format!("{K}potential = sin(q, q) + der() + exp()"),
        &["arity", "arity", "arity"],
    );
    reject(
        &format!("{K}potential = sum(i, sum(i, u[i]))"),
        &["rebound-index"],
    );
    reject(&format!("{K}potential = sum(m, q)"), &["not-an-index"]);
    reject(
        &format!("{K}potential = integral(x, 0, u[1], q)"),
        &["integral-bounds"],
    );
    reject(&format!("{K}kinetic = 0"), &["duplicate-statement"]);
    reject("potential = q^2", &["missing-kinetic"]);
    reject(&format!("{K}param L [m]"), &["duplicate-name"]);
    reject(&format!("{K}param p [furlong]"), &["unknown-unit"]);
    reject(&format!("{K}const c = m"), &["not-exact"]);
    // Chains of definitions are limited like nesting: 300 fields or constants each defined
    // by the next.
    let fields: String = (0..300)
        .map(|k| format!("field f{k} = f{} + q\n", k + 1))
        .collect();
    reject(&format!("{K}{fields}field f300 = q"), &["too-deep"]);
    let consts: String = (0..300)
        .map(|k| format!("const c{k} = c{} + 1\n", k + 1))
        .collect();
    reject(&format!("{K}{consts}const c300 = 0"), &["too-deep"]);
    let short: String = (0..100)
        .map(|k| format!("field f{k} = f{} + q\n", k + 1))
        .collect();
    accept(&format!("{K}{short}field f100 = q\npotential = f0"));
    // Exact arithmetic is bounded: 2^4096 is fine, its 16th power is refused, and so is a
    // chain of squarings.
    accept(&format!("{K}const c = 2^4096"));
    reject(&format!("{K}const c = (2^4096)^16"), &["not-exact"]);
    reject(
        &format!(
            "{K}const c0 = 2^4000\nconst c1 = c0*c0\nconst c2 = c1*c1\nconst c3 = c2*c2\nconst c4 = c3*c3\nconst c5 = c4*c4\nconst c6 = c5*c5"
        ),
        &["not-exact"],
    );
    reject(&format!("{K}index n in 1..0"), &["bad-range"]);
    reject(&format!("{K}index n in 0.5..2"), &["bad-range"]);
    reject(
        &format!("{K}field a = b\nfield b = a"),
        &["recursive-field"],
    );
    reject(
        &format!("{K}param loop [1], Self [1], _ [1]"),
        &["rust-keyword", "rust-keyword", "rust-keyword"],
    );
    reject(&format!("{K}param der [1]"), &["reserved-word"]);
}

#[test]
fn index_subsets_and_suggestions() {
    // u's index i is 1..3 and j is 1..2: summing u over j fits, so this one is accepted.
    accept(&format!("{K}potential = sum(j, u[j])"));
    let (shown, _) = run(&format!("{K}potential = dleta[1, 1] + sum(ii, q)"));
    assert!(shown.contains("did you mean `delta`?"), "{shown}");
    assert!(shown.contains("did you mean `i`?"), "{shown}");
}

#[test]
fn instance_limit_is_configurable() {
    let text = "model m\nindex n in 1..50\nindex p in 1..50\ncoord q[n, p]\nkinetic = sum(n, sum(p, der(q[n, p])^2))\n";
    let model = parse(text).map_err(|d| render(&d, "m.lag", text));
    let Ok(model) = model else {
        panic!("{model:?}")
    };
    assert!(
        check(&model).is_ok(),
        "2500 instances are under the default 10000"
    );
    let tight = CheckOptions {
        max_instances: 1000,
    };
    let codes: Vec<&str> = check_with(&model, &tight)
        .err()
        .unwrap_or_default()
        .iter()
        .map(|d| d.code)
        .collect();
    assert_eq!(codes, ["too-many-instances", "too-many-instances"]);
}

#[test]
fn checked_contract_contents() {
    let (_, r) = run("const half = 1/2\nkinetic = half * m * der(q)^2");
    let Ok(c) = r else { panic!("{r:?}") };
    assert_eq!(c.consts["half"].to_string(), "1/2");
    assert_eq!(c.consts["modes"].to_string(), "2");
    assert_eq!((c.indices["k"].lo, c.indices["k"].hi), (1, 2));
    assert_eq!(c.symbols["phi"].order, 0);
    assert_eq!(c.symbols["psi"].order, 1);
    assert_eq!(
        c.symbols["delta"].order, 1,
        "second coordinate in source order"
    );
    assert_eq!(c.symbols["W"].indices, ["i"]);
    assert_eq!(
        c.symbols["m"].unit.as_ref().map(|u| u.text.as_str()),
        Some("kg")
    );
}
