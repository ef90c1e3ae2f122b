//! Dimension checking, data driven: each case is a small model and the diagnostic codes
//! (with the dimensions they name) that it must produce; the shipped models must pass.

use flexdyn_codegen::ast::Unit;
use flexdyn_codegen::check_model as check;
use flexdyn_codegen::parse_syntax as parse;
use flexdyn_codegen::{Dim, undeclared_units as undeclared};

/// The codes of the dimension diagnostics of `body` (declarations and statements after a
/// fixed header), each with its message.
fn diagnose(body: &str) -> Vec<(String, String)> {
    let src = format!("model m\n{body}\n");
    let model = match parse(&src) {
        Ok(m) => m,
        Err(d) => panic!("parse error in test case: {d:?}"),
    };
    match check(&model) {
        Ok(_) => Vec::new(),
        Err(ds) => ds
            .into_iter()
            .map(|d| (d.code.to_string(), d.message))
            .collect(),
    }
}

/// `expected` lists `code: message` lines; an empty list means the model is accepted.
fn check_dims(body: &str, expected: &[&str]) {
    let got: Vec<String> = diagnose(body)
        .into_iter()
        .map(|(c, m)| format!("{c}: {m}"))
        .collect();
    assert_eq!(got, expected, "for model body:\n{body}");
}

#[test]
fn shipped_models_pass() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("models folder")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "lag"))
        .collect();
    entries.sort();
    for path in entries {
        let src = std::fs::read_to_string(&path).expect("model is UTF-8");
        let model = parse(&src).expect("model parses");
        let checked = check(&model).unwrap_or_else(|d| panic!("{}: {d:#?}", path.display()));
        assert_eq!(
            undeclared(&checked),
            Vec::<String>::new(),
            "{} declares every unit",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 6, "found only {n} models");
}

const OSC: &str =
    "param m [kg], k [N/m], c [N s/m], L [m], w [rad/s], g [m/s^2]\ncoord q [m]\ncoord th [rad]\n";

fn osc(rest: &str, expected: &[&str]) {
    check_dims(&format!("{OSC}{rest}"), expected);
}

#[test]
fn energies() {
    osc("kinetic = 1/2*m*der(q)^2 + 1/2*m*L^2*der(th)^2", &[]);
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = 1/2*k*q^2 - m*g*L*cos(th)",
        &[],
    );
    // A missing square on the velocity.
    osc(
        "kinetic = 1/2*m*der(q)",
        &["energy-dimension: this term is kg·m/s, but energy is kg·m²/s²"],
    );
    // The wrong side of a sum is found, not the `+`.
    osc(
        "kinetic = 1/2*m*(der(q)^2 + der(th)^2)",
        &[
            "energy-dimension: this term is 1/s², but it must be m²/s² here, since energy is kg·m²/s²",
        ],
    );
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = 1/2*k*q",
        &["energy-dimension: this term is kg·m/s², but energy is kg·m²/s²"],
    );
    // Each term of a sum on its own; `sum` keeps the dimension.
    osc(
        "kinetic = 1/2*m*der(q)^2 + k + 1/2*m*L^2*der(th)^2",
        &["energy-dimension: this term is kg/s², but energy is kg·m²/s²"],
    );
    // A literal zero fits anything; other numbers are dimensionless.
    osc("kinetic = 1/2*m*(der(q) - 0)^2", &[]);
    osc(
        "kinetic = 1/2*m*(der(q) - 1)^2",
        &[
            "energy-dimension: this term is dimensionless, but it must be m/s here, since energy is kg·m²/s²",
        ],
    );
    // Time: `t` is s, `der(e, 2)` divides by s².
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = m*q*der(q, 2) * (t/t)",
        &[],
    );
    osc(
        "kinetic = 1/2*m*der(q)^2 * t",
        &["energy-dimension: this term is kg·m²/s, but energy is kg·m²/s²"],
    );
}

#[test]
fn functions_and_powers() {
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = k*L^2*(1 - cos(q/L)) + k*L^2*exp(w*t)",
        &[],
    );
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = k*L^2*cos(q)",
        &["dimensioned-argument: this is m, but the argument of `cos` must be dimensionless"],
    );
    // sqrt halves the exponents, rational powers scale them.
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = k*sqrt(q^2)^2 + k*(q^4)^(1/2)",
        &[],
    );
    osc("kinetic = 1/2*m*der(q)^2 * sqrt(k/m)^0 * (m/k)*(k/m)", &[]);
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = sqrt(k*m)",
        &["energy-dimension: this term is kg/s, but energy is kg·m²/s²"],
    );
    // A function of a sum: the wrong side of the sum inside the argument.
    osc(
        "kinetic = 1/2*m*der(q)^2\npotential = k*L^2*sin(th + q)",
        &["dimensioned-argument: this is m, but the argument of `sin` must be dimensionless"],
    );
}

#[test]
fn forces() {
    osc(
        "kinetic = 1/2*m*der(q)^2\nforce q = -c*der(q) + k*L*cos(w*t)",
        &[],
    );
    osc(
        "kinetic = 1/2*m*der(q)^2\nforce q = -c*q",
        &[
            "force-dimension: this term is kg·m/s, but a generalized force on `q` is kg·m/s² (energy per [m])",
        ],
    );
    // A force on an angle is a torque (rad is dimensionless).
    osc("kinetic = 1/2*m*L^2*der(th)^2\nforce th = -k*L^2*th", &[]);
    osc(
        "kinetic = 1/2*m*L^2*der(th)^2\nforce th = -k*L*th",
        &[
            "force-dimension: this term is kg·m/s², but a generalized force on `th` is kg·m²/s² (energy per [rad])",
        ],
    );
}

#[test]
fn sums_of_different_dimensions() {
    // Inside a product of two sums nothing says which side is meant: the `+` is reported.
    osc(
        "kinetic = 1/2*m*der(q)^2 * (q + th)*(th + q)/L^2",
        &[
            "dimension-mismatch: the two sides of `+` have different dimensions: m and dimensionless",
            "dimension-mismatch: the two sides of `+` have different dimensions: dimensionless and m",
        ],
    );
    // With one sum, the other factors say what it must be.
    osc(
        "kinetic = 1/2*m*der(q)^2 * (q + th)*q/L^2",
        &[
            "energy-dimension: this term is dimensionless, but it must be m here, since energy is kg·m²/s²",
        ],
    );
    osc(
        "field r = q - th\nkinetic = 1/2*m*der(q)^2",
        &[
            "dimension-mismatch: the two sides of `-` have different dimensions: m and dimensionless",
        ],
    );
}

const BEAM: &str =
    "const n = 2\nindex j in 1..n\nparam rho [kg/m], EI [N m^2], KAG [N], L [m]\ncoord d[j] [m]\n";

fn beam(rest: &str, expected: &[&str]) {
    check_dims(&format!("{BEAM}{rest}"), expected);
}

#[test]
fn beams() {
    let ok_kin = "kinetic = 1/2*integral(x, 0, L, rho*der(W(x))^2)";
    beam(
        &format!(
            "basis phi[j](x) [1], psi[j](x) [1/m] on x in 0..L\nfield W(x) = sum(j, d[j]*phi[j](x))\nfield g(x) = sum(j, d[j]*psi[j](x))\n{ok_kin}\npotential = 1/2*integral(x, 0, L, EI*dx(g(x))^2 + KAG*(dx(W(x)) - g(x))^2)"
        ),
        &[],
    );
    // The variable's unit comes from the bounds (0..L is m); a declared unit must agree.
    beam(
        &format!(
            "basis phi[j](x) [1] on x [s] in 0..L\nfield W(x) = sum(j, d[j]*phi[j](x))\n{ok_kin}"
        ),
        // Which of the two is meant is unknown, so the integrals over `x` are not checked.
        &["interval-dimension: this bound is m, but the variable `x` is s"],
    );
    // The bending energy with dx once instead of twice.
    beam(
        &format!(
            "basis phi[j](x) [1] on x in 0..L\nfield W(x) = sum(j, d[j]*phi[j](x))\n{ok_kin}\npotential = 1/2*integral(x, 0, L, EI*dx(W(x))^2)"
        ),
        &["energy-dimension: this term is kg·m⁴/s², but energy is kg·m²/s²"],
    );
    // The shear term: the wrong side of the `-` inside the square is found.
    beam(
        &format!(
            "basis phi[j](x) [1], psi[j](x) [1] on x in 0..L\nfield W(x) = sum(j, d[j]*phi[j](x))\nfield g(x) = sum(j, d[j]*psi[j](x))\n{ok_kin}\npotential = 1/2*integral(x, 0, L, KAG*(dx(W(x)) - g(x))^2)"
        ),
        &[
            "energy-dimension: this term is m, but it must be dimensionless here, since energy is kg·m²/s²",
        ],
    );
    // An integral's bounds have the variable's unit.
    beam(
        "basis phi[j](x) [1] on x in 0..L\nfield W(x) = sum(j, d[j]*phi[j](x))\nkinetic = 1/2*integral(x, 0, L, rho*der(W(x))^2) + integral(x, 0, 1, rho*der(d[1])^2)",
        &["interval-dimension: this bound is dimensionless, but the variable `x` is m"],
    );
    // Bounds of different dimensions leave the variable without a unit.
    beam(
        "param T [s]\nbasis phi[j](x) [1] on x in L..T\nfield W(x) = sum(j, d[j]*phi[j](x))\nkinetic = 1/2*integral(x, L, T, rho*der(W(x))^2)",
        &["interval-dimension: the bounds of the interval of `x` differ in dimension: m and s"],
    );
    // A field's declared unit is checked against its definition.
    beam(
        &format!(
            "basis phi[j](x) [1/m] on x in 0..L\nfield W(x) [m] = sum(j, d[j]*phi[j](x))\n{ok_kin}"
        ),
        &[
            "field-dimension: this term is dimensionless, but the field `W` is declared [m], which is m",
        ],
    );
}

#[test]
fn undeclared_units_skip_the_check() {
    // `k` has no unit: the term with it is not checked, the others are.
    check_dims(
        "param m [kg], k\ncoord q [m]\nkinetic = 1/2*m*der(q)^2\npotential = k*q^3 + m*q",
        &["energy-dimension: this term is kg·m, but energy is kg·m²/s²"],
    );
    let src = "model m\nparam m [kg], k\ncoord q, r [m]\nkinetic = 1/2*m*der(r)^2 + k*der(q)^2\n";
    let checked = check(&parse(src).expect("parses")).expect("checks");
    assert_eq!(undeclared(&checked), ["k", "q"]);
}

fn unit(text: &str) -> Dim {
    let src = format!("model m\nparam p [{text}]\n");
    let model = parse(&src).expect("unit parses");
    let Some(flexdyn_codegen::ast::Item::Param(ds)) = model.items.first() else {
        panic!("no param")
    };
    let u: &Unit = ds[0].unit.as_ref().expect("has a unit");
    Dim::of_unit(u).expect("known unit")
}

#[test]
fn unit_display() {
    for (text, shown) in [
        ("kg m^2 / s^2", "kg·m²/s²"),
        ("J", "kg·m²/s²"),
        ("N m / rad", "kg·m²/s²"),
        ("N", "kg·m/s²"),
        ("Pa", "kg/(m·s²)"),
        ("W", "kg·m²/s³"),
        ("Hz", "1/s"),
        ("rad", "dimensionless"),
        ("1", "dimensionless"),
        ("1/m", "1/m"),
        ("m^-12", "1/m¹²"),
        ("N s/m", "kg/s"),
    ] {
        assert_eq!(unit(text).to_string(), shown, "[{text}]");
    }
    let half = unit("m")
        .pow(num_rational::Rational64::new(1, 2))
        .expect("small");
    assert_eq!(half.to_string(), "m^(1/2)");
}

#[test]
fn every_known_unit_has_a_dimension() {
    for name in flexdyn_codegen::KNOWN_UNITS {
        assert!(Dim::of_name(name).is_some(), "`{name}` has no dimension");
    }
    assert_eq!(Dim::of_name("g"), None, "no prefixes or grams");
}
