//! Parser tests, data driven: one line per case.

use flexdyn_codegen::ast::{Item, Model};
use flexdyn_codegen::{parse_bytes, parse_syntax as parse};

/// Parses `model m` + `kinetic = <src>` and prints the expression fully parenthesised.
fn expr(src: &str) -> String {
    let text = format!("model m\nkinetic = {src}\n");
    match parse(&text) {
        Ok(m) => match &m.items[..] {
            [Item::Kinetic { value, .. }] => value.to_string(),
            other => format!("unexpected items {other:?}"),
        },
        Err(d) => format!("error {}: {}", d[0].code, d[0].message),
    }
}

fn check(src: &str, expected: &str) {
    assert_eq!(expr(src), expected, "parsing {src:?}");
}

/// Error codes of a whole file, each with its `line:column` (1-based).
fn errors(text: &str) -> Vec<String> {
    match parse(text) {
        Ok(_) => vec![],
        Err(ds) => ds
            .iter()
            .map(|d| {
                let before = &text[..d.span.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
                format!("{}@{line}:{col}", d.code)
            })
            .collect(),
    }
}

fn check_err(text: &str, expected: &[&str]) {
    assert_eq!(errors(text), expected, "errors of {text:?}");
}

fn model(text: &str) -> Model {
    match parse(text) {
        Ok(m) => m,
        Err(d) => panic!("{text:?} should parse: {d:?}"),
    }
}

#[test]
fn precedence_and_associativity() {
    check("a + b * c", "(a + (b * c))");
    check("a - b - c", "((a - b) - c)");
    check("a / b / c", "((a / b) / c)");
    check("a * b / c", "((a * b) / c)");
    check("a ^ b ^ c", "(a ^ (b ^ c))");
    check("-x^2", "(-(x ^ 2))");
    check("x^-2", "(x ^ (-2))");
    check("-a * b", "((-a) * b)");
    check("+a", "a");
    check("2 * -a", "(2 * (-a))");
    check("(a + b) * c", "((a + b) * c)");
    check("a*(b+c)^2", "(a * ((b + c) ^ 2))");
    check("1/2 * m * der(x)^2", "(((1 / 2) * m) * (der(x) ^ 2))");
    check("x^(1/2)", "(x ^ (1 / 2))");
}

#[test]
fn numbers_are_exact() {
    check("3", "3");
    check("0.83", "(83 / 100)");
    check("7.1e10", "71000000000");
    check("1.35e-11", "(27 / 2000000000000)");
    check("2.6E9", "2600000000");
    check("0.5", "(1 / 2)");
    check("00012", "12");
    check("1e0", "1");
}

#[test]
fn names_indices_and_calls() {
    check("delta[i, j]", "delta[i, j]");
    check("u[1]", "u[1]");
    check("phi[j](x)", "phi[j](x)");
    check("sin(theta)", "sin(theta)");
    check("der(q, 2)", "der(q, 2)");
    check(
        "integral(x, 0, L, rho * der(W[i](x))^2)",
        "integral(x, 0, L, (rho * (der(W[i](x)) ^ 2)))",
    );
    check(
        "sum(i, sum(j, delta[i, j]^2))",
        "sum(i, sum(j, (delta[i, j] ^ 2)))",
    );
    check("dx(dx(W[i](x)))", "dx(dx(W[i](x)))");
    check("f()", "f()");
    check("a\n  + b", "(a + b)");
    check("a /* inline */ * b // trailing", "(a * b)");
}

#[test]
fn declarations() {
    let m = model(
        "model demo \"a demo\"\n\
         const modes = 3\n\
         const half = 1/2\n\
         index i in 1..3\n\
         index j, k in 1..modes\n\
         param rho1 [kg/m] \"mass per unit length\", EI [N m^2]\n\
         param L [m]\n\
         coord delta[i, j] [m]\n\
         coord theta [rad]\n\
         prescribed u[i] [m], beta[i] [rad]\n\
         basis phi[j](x) [1], psi[j](x) [1/m] on x [m] in 0..L\n\
         field W[i](x) = sum(j, delta[i, j] * phi[j](x))\n\
         field r2 = theta^2\n\
         kinetic = 1\n\
         potential = 2\n\
         force delta[i, j] = 0\n\
         force theta = -der(theta)\n",
    );
    assert_eq!(m.name.name, "demo");
    assert_eq!(m.description.as_deref(), Some("a demo"));
    assert_eq!(m.items.len(), 16);
    let Item::Param(ps) = &m.items[4] else {
        panic!("{:?}", m.items[4])
    };
    assert_eq!(ps.len(), 2);
    assert_eq!(ps[0].name.name, "rho1");
    assert_eq!(ps[0].doc.as_deref(), Some("mass per unit length"));
    let unit = ps[0].unit.as_ref().map(|u| {
        (
            u.text.clone(),
            u.factors
                .iter()
                .map(|(n, e)| (n.name.clone(), *e))
                .collect::<Vec<_>>(),
        )
    });
    assert_eq!(
        unit,
        Some((
            "kg/m".to_string(),
            vec![("kg".to_string(), 1), ("m".to_string(), -1)]
        ))
    );
    let Item::Coord(cs) = &m.items[6] else {
        panic!()
    };
    let idx: Vec<_> = cs[0].indices.iter().map(|i| i.name.as_str()).collect();
    assert_eq!(idx, ["i", "j"]);
    let Item::Basis {
        decls,
        var,
        var_unit,
        lo,
        hi,
        ..
    } = &m.items[9]
    else {
        panic!()
    };
    assert_eq!(decls.len(), 2);
    assert_eq!(decls[1].args[0].name, "x");
    assert_eq!(var.name, "x");
    assert!(var_unit.is_some());
    assert_eq!(
        (lo.to_string(), hi.to_string()),
        ("0".to_string(), "L".to_string())
    );
    let Item::Field { decl, value, .. } = &m.items[10] else {
        panic!()
    };
    assert_eq!(decl.args.len(), 1);
    assert_eq!(value.to_string(), "sum(j, (delta[i, j] * phi[j](x)))");
    let Item::Force { target, .. } = &m.items[14] else {
        panic!()
    };
    assert_eq!(target.to_string(), "delta[i, j]");
}

#[test]
fn units() {
    let factors = |u: &str| {
        let m = model(&format!("model m\nparam p [{u}]\n"));
        let Item::Param(ps) = &m.items[0] else {
            panic!()
        };
        ps[0].unit.as_ref().map(|u| {
            u.factors
                .iter()
                .map(|(n, e)| format!("{}^{e}", n.name))
                .collect::<Vec<_>>()
                .join(" ")
        })
    };
    assert_eq!(factors("kg m^2 / s^2").as_deref(), Some("kg^1 m^2 s^-2"));
    assert_eq!(factors("N*m").as_deref(), Some("N^1 m^1"));
    assert_eq!(factors("1/m").as_deref(), Some("m^-1"));
    assert_eq!(factors("1").as_deref(), Some(""));
    assert_eq!(factors("s^-1").as_deref(), Some("s^-1"));
    assert_eq!(factors("kg / m s").as_deref(), Some("kg^1 m^-1 s^-1"));
}

#[test]
fn syntax_errors_are_all_reported() {
    check_err("param a\n", &["missing-model@1:1"]);
    check_err("model m\nkinetic = \n", &["syntax@3:1"]);
    check_err("model m\nkinetic = (a + b\n", &["unclosed-delimiter@3:1"]);
    check_err("model m\nkinetic = a b\n", &["syntax@2:13"]);
    check_err(
        "model m\nkinetc = 1\nparam\npotential = )\n",
        &["unknown-declaration@2:1", "syntax@4:1", "syntax@4:13"],
    );
    check_err("model m\nparam type_ [kg m / s / s]\n", &["bad-unit@2:23"]);
    check_err("model m\nparam a [m^x]\n", &["bad-unit@2:12"]);
    check_err("model m\ncoord d [i, j]\n", &["bad-unit@2:11"]);
    check_err("model m\nparam param\n", &["reserved-word@2:7"]);
    check_err("model m\nmodel n\n", &["duplicate-model@2:1"]);
    check_err("model m\nconst a = 3x\n", &["bad-number@2:11"]);
    check_err("model m \"open\nparam a\n", &["unterminated-string@1:9"]);
    check_err("model m\nparam a @ b\n", &["invalid-character@2:9"]);
    check_err(
        "model m\nindex i 1..3\nindex j in 1...3\n",
        &["syntax@2:9", "invalid-character@3:15"],
    );
    check_err("model m\nbasis phi[j](x) in 0..L\n", &["syntax@2:17"]);
}

#[test]
fn nesting_is_limited() {
    let ok = format!("{}x{}", "(".repeat(250), ")".repeat(250));
    assert_eq!(expr(&ok), "x");
    let deep = format!("{}x{}", "(".repeat(5000), ")".repeat(5000));
    assert!(expr(&deep).starts_with("error too-deep"), "{}", expr(&deep));
    let negs = format!("{}x", "-".repeat(5000));
    assert!(expr(&negs).starts_with("error too-deep"));
    let pows = vec!["x"; 5000].join("^");
    assert!(expr(&pows).starts_with("error too-deep"));
    // A long flat sum builds a deep left-leaning tree: limited too.
    let long = vec!["x"; 5000].join(" + ");
    assert!(expr(&long).starts_with("error too-deep"));
    let fine = vec!["x"; 100].join(" + ");
    assert!(expr(&fine).starts_with("((((("));
}

#[test]
fn junk_and_bytes() {
    let junk: Vec<u8> = (0..=255u8).cycle().take(4000).collect();
    let errs = parse_bytes(&junk).expect_err("junk must be rejected");
    assert_eq!(errs[0].code, "invalid-utf8");
    assert_eq!(errs[0].span.start, 128);
    let text: String = (0..3000)
        .map(|k| char::from(b"@#$%{}|~`!?;:'"[k % 14]))
        .collect();
    let errs = parse(&text).expect_err("junk must be rejected");
    assert!(errs.len() <= 52, "{}", errs.len());
    assert!(parse_bytes(b"model m\ncoord q\nkinetic = der(q)^2\n").is_ok());
    assert_eq!(parse("").map_err(|e| e[0].code), Err("missing-model"));
}

#[test]
fn printed_expressions_parse_back() {
    for src in [
        "a + b * c - -d / e ^ -f ^ g",
        "sum(i, 1/2 * integral(x, 0, L, rho1 * der(W[i](x))^2))",
        "0.25 * (a - (b - c)) ^ (1/3)",
    ] {
        let once = expr(src);
        assert_eq!(expr(&once), once, "{src}");
    }
}

#[test]
fn crlf_and_byte_order_mark() {
    let text = "\u{feff}model m\r\ncoord q [m]\r\nkinetic = der(q)^2\r\n";
    assert!(parse(text).is_ok());
    assert!(parse_bytes(text.as_bytes()).is_ok());
    // Columns after CRLF lines are still right, and the echoed line has no `\r`.
    let bad = "model m\r\ncoord q [m]\r\nkinetic = der(qq)^2\r\n";
    let model = parse(bad).map_err(|d| d[0].code);
    let Ok(model) = model else {
        panic!("{model:?}")
    };
    let diags = flexdyn_codegen::check_model(&model)
        .err()
        .unwrap_or_default();
    let text = flexdyn_codegen::render(&diags, "m.lag", bad);
    assert!(text.contains("m.lag:3:15"), "{text}");
    assert!(text.contains("3 | kinetic = der(qq)^2\n"), "{text}");
}

/// The span of an expression covers exactly its text (parentheses included).
fn span_text(src: &str) -> String {
    let text = format!("model m\nkinetic = {src}   \n");
    match parse(&text) {
        Ok(m) => match &m.items[..] {
            [Item::Kinetic { value, span }] => {
                format!(
                    "{}|{}",
                    &text[value.span.start..value.span.end],
                    &text[span.start..span.end]
                )
            }
            _ => "?".into(),
        },
        Err(d) => format!("error {}", d[0].code),
    }
}

#[test]
fn spans_cover_the_text() {
    for src in [
        "a + b",
        "(a + b)",
        "-x^2",
        "delta[i, j]",
        "sin(x) * (y)",
        "sum(i, u[i])",
        "x^-2",
        "1.5e3",
    ] {
        assert_eq!(span_text(src), format!("{src}|kinetic = {src}"), "{src}");
    }
    // Sub-expressions too: the operands of a binary node.
    let text = "model m\nkinetic = (a + b) * c[1]\n";
    let m = model(text);
    let [Item::Kinetic { value, .. }] = &m.items[..] else {
        panic!()
    };
    let flexdyn_codegen::ast::ExprKind::Binary(_, l, r) = &value.kind else {
        panic!()
    };
    assert_eq!(&text[l.span.start..l.span.end], "(a + b)");
    assert_eq!(&text[r.span.start..r.span.end], "c[1]");
}
