//! Stock messages of the checking pass, with their help sentences (codes are listed in
//! [`crate::syntax::messages::CODES`]).

use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::ast::{Decl, Expr, Ident};

use super::{IndexRange, Symbol};

fn did_you_mean(d: Diagnostic, s: Option<&str>, otherwise: &str) -> Diagnostic {
    match s {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None => d.with_help(otherwise.to_string()),
    }
}

/// `delta[i, j]` as declared.
fn shape(sym: &Symbol) -> String {
    let mut s = sym.name.clone();
    if !sym.indices.is_empty() {
        s.push_str(&format!("[{}]", sym.indices.join(", ")));
    }
    if !sym.args.is_empty() {
        s.push_str(&format!("({})", sym.args.join(", ")));
    }
    s
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        return "none is declared".into();
    }
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub fn raw_identifier(id: &Ident, rest: &str) -> Diagnostic {
    Diagnostic::error(
        "rust-keyword",
        format!("raw identifier `{}` cannot be a name", id.name),
        id.span,
        "raw identifier",
    )
    .with_help(format!(
        "names become Rust identifiers; rename it, e.g. `{rest}_`"
    ))
}

pub fn rust_keyword(id: &Ident) -> Diagnostic {
    Diagnostic::error(
        "rust-keyword",
        format!("`{}` is a Rust keyword and cannot be a name", id.name),
        id.span,
        "Rust keyword",
    )
    .with_help(format!(
        "names become Rust identifiers; rename it, e.g. `{}_`",
        id.name.trim_matches('_').to_lowercase() + if id.name == "_" { "x" } else { "" }
    ))
}

pub fn reserved_name(id: &Ident) -> Diagnostic {
    let what = if id.name == "t" {
        "the time"
    } else {
        "a builtin function"
    };
    Diagnostic::error(
        "reserved-word",
        format!("`{}` is {what} and cannot be declared", id.name),
        id.span,
        "reserved",
    )
    .with_help(format!("rename it, e.g. `{}_`", id.name))
}

pub fn duplicate_name(id: &Ident, first: Span) -> Diagnostic {
    Diagnostic::error(
        "duplicate-name",
        format!("`{}` is declared more than once", id.name),
        id.span,
        "declared again",
    )
    .with_help("every name in a model is declared once; rename one of them")
    .with_note(first, "first declared here")
}

pub fn conflicting_interval(var: &Ident, span: Span, first: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-declaration",
        format!(
            "the basis variable `{}` is declared again on a different interval",
            var.name
        ),
        span,
        "different interval",
    )
    .with_help("bases on one variable share its interval; give the other bases their own variable")
    .with_note(first, "first interval given here")
}

pub fn recursive_const(name: &str, span: Span) -> Diagnostic {
    Diagnostic::error(
        "recursive-const",
        format!("the constant `{name}` is defined in terms of itself"),
        span,
        "recursive",
    )
    .with_help("give the constant a value that does not depend on itself")
}

pub fn not_exact(span: Span, what: &str, name: &str, kind: Option<&str>) -> Diagnostic {
    let is = match kind {
        Some(k) => format!("`{name}` is {k}"),
        None => format!("`{name}` is not a declared constant"),
    };
    Diagnostic::error(
        "not-exact",
        format!("{what} must be an exact number, but {is}"),
        span,
        "not an exact constant",
    )
    .with_help("use numbers and `const` names only, e.g. `const modes = 3`; parameters are known only at run time")
}

pub fn division_by_zero(span: Span) -> Diagnostic {
    Diagnostic::error(
        "not-exact",
        "division by zero in an exact constant",
        span,
        "zero",
    )
    .with_help("change the constant expression so that it does not divide by zero")
}

pub fn const_too_large(span: Span) -> Diagnostic {
    Diagnostic::error(
        "not-exact",
        "this exact power is too large to compute",
        span,
        "too large",
    )
    .with_help("use a smaller base or exponent")
}

pub fn const_exponent(span: Span, max: u32) -> Diagnostic {
    Diagnostic::error(
        "not-exact",
        "an exponent in an exact constant must be an integer",
        span,
        "not an integer",
    )
    .with_help(format!("use an integer exponent between -{max} and {max}"))
}

pub fn range_not_integer(span: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-range",
        "index bounds must be integers",
        span,
        "not integers",
    )
    .with_help("write integer bounds such as `1..3` or `1..modes` with an integer `const`")
}

pub fn empty_range(span: Span, lo: i64, hi: i64) -> Diagnostic {
    Diagnostic::error(
        "bad-range",
        format!("the index range {lo}..{hi} is empty"),
        span,
        "empty range",
    )
    .with_help("ranges are inclusive and need `lo <= hi`, e.g. `1..3`")
}

pub fn too_many_instances(span: Span, n: u128, max: usize, what: &str) -> Diagnostic {
    Diagnostic::error(
        "too-many-instances",
        format!("{what} {n} instances, more than the limit of {max}"),
        span,
        "too many",
    )
    .with_help(format!(
        "reduce the index ranges; the limit of {max} is set by `CheckOptions::max_instances`"
    ))
}

pub fn unknown_unit(f: &Ident, s: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-unit",
        format!("unknown unit `{}`", f.name),
        f.span,
        "unknown unit",
    );
    let known = "the known units are m, kg, s, N, J, Pa, rad, W, Hz and 1";
    match s {
        Some(s) => d.with_help(format!("did you mean `{s}`? ({known})")),
        None => d.with_help(known.to_string()),
    }
}

pub fn repeated_in_decl(id: &Ident, first: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        "bad-declaration",
        format!("the {what} `{}` appears twice in one declaration", id.name),
        id.span,
        "repeated",
    )
    .with_help(format!("use a different {what} name for each position"))
    .with_note(first, "first here")
}

pub fn unknown_index(id: &Ident, s: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-name",
        format!("unknown index `{}`", id.name),
        id.span,
        "not a declared index",
    );
    did_you_mean(
        d,
        s,
        &format!("declare it, e.g. `index {} in 1..3`", id.name),
    )
}

pub fn args_not_allowed(decl: &Decl, arg: &Ident, what: &str) -> Diagnostic {
    Diagnostic::error(
        "bad-declaration",
        format!("`{}` is {what} and cannot have arguments", decl.name.name),
        arg.span,
        "argument",
    )
    .with_help(format!(
        "remove the `(…)`; {what} depends on time only, and functions of `x` are declared with `basis` or `field`"
    ))
}

pub fn basis_decl_args(decl: &Decl, var: &Ident) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "the basis `{}` must be a function of its variable `{}` only",
            decl.name.name, var.name
        ),
        decl.span,
        "wrong arguments",
    )
    .with_help(
        format!(
            "declare it as `{}(…)({})`, with the variable named after `on`",
            decl.name.name, var.name
        )
        .replace(
            "(…)",
            &if decl.indices.is_empty() {
                String::new()
            } else {
                format!(
                    "[{}]",
                    decl.indices
                        .iter()
                        .map(|i| i.name.clone())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
        ),
    )
}

pub fn field_arg_not_var(a: &Ident, vars: Vec<String>) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "a field's arguments must be basis variables, but `{}` is not one",
            a.name
        ),
        a.span,
        "not a basis variable",
    )
    .with_help(format!(
        "use a variable declared by `basis … on x in a..b` (declared: {})",
        list(&vars)
    ))
}

pub fn no_coordinates(name: &Ident) -> Diagnostic {
    Diagnostic::error(
        "no-coordinates",
        format!("the model `{}` has no generalized coordinates", name.name),
        name.span,
        "no `coord`",
    )
    .with_help("declare at least one, e.g. `coord q [m]`")
}

pub fn missing_kinetic(name: &Ident) -> Diagnostic {
    Diagnostic::error(
        "missing-kinetic",
        format!("the model `{}` has no kinetic energy", name.name),
        name.span,
        "no `kinetic`",
    )
    .with_help("add a line `kinetic = …`; without it the mass matrix is zero")
}

pub fn duplicate_statement(what: &str, span: Span, first: Span) -> Diagnostic {
    Diagnostic::error(
        "duplicate-statement",
        format!("the {what} energy is given twice"),
        span,
        "second definition",
    )
    .with_help(format!("write one `{what} = …` with the sum of the terms"))
    .with_note(first, "first given here")
}

pub fn bad_bound(span: Span, what: &str, name: &str, kind: Option<&str>) -> Diagnostic {
    let is = match kind {
        Some(k) => format!("`{name}` is {k}"),
        None => format!("`{name}` is not a constant or parameter"),
    };
    Diagnostic::error(
        "integral-bounds",
        format!("{what} must be made of numbers, constants and parameters, but {is}"),
        span,
        "not constant",
    )
    .with_help("modal integrals are evaluated once per parameter set; use numbers, `const`s and unindexed `param`s")
}

pub fn recursive_field(name: &str, dep: &str, span: Span, decl: Span) -> Diagnostic {
    let msg = if name == dep {
        format!("the field `{name}` is defined in terms of itself")
    } else {
        format!("the fields `{name}` and `{dep}` are defined in terms of each other")
    };
    Diagnostic::error("recursive-field", msg, span, "used in its own definition")
        .with_help(
            "fields are substituted where used, so a definition must not refer back to itself",
        )
        .with_note(decl, format!("`{dep}` is declared here"))
}

pub fn unknown_name(id: &Ident, s: Option<String>) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-name",
        format!("unknown name `{}`", id.name),
        id.span,
        "not declared",
    );
    did_you_mean(
        d,
        s.as_deref(),
        &format!(
            "declare it, e.g. `param {} [1]` or `coord {} [m]`",
            id.name, id.name
        ),
    )
}

pub fn force_target(id: &Ident, kind: &str, decl: Span) -> Diagnostic {
    Diagnostic::error(
        "force-target",
        format!(
            "a force acts on a generalized coordinate, but `{}` is {kind}",
            id.name
        ),
        id.span,
        "not a coordinate",
    )
    .with_help("write `force q = …` where `q` is declared with `coord`")
    .with_note(decl, "declared here")
}

pub fn index_count(span: Span, sym: &Symbol) -> Diagnostic {
    let n = sym.indices.len();
    Diagnostic::error(
        "index-count",
        match n {
            0 => format!("`{}` takes no indices", sym.name),
            1 => format!(
                "`{}` takes 1 index but is used with a different number",
                sym.name
            ),
            _ => format!(
                "`{}` takes {n} indices but is used with a different number",
                sym.name
            ),
        },
        span,
        format!("expected {n}"),
    )
    .with_help(format!("write it as declared: `{}`", shape(sym)))
    .with_note(sym.span, "declared here")
}

pub fn rebound_index(id: &Ident) -> Diagnostic {
    Diagnostic::error(
        "rebound-index",
        format!("the index `{}` is already bound here", id.name),
        id.span,
        "bound twice",
    )
    .with_help(format!(
        "use another index with the same range, e.g. `index {}2 in …`",
        id.name
    ))
}

pub fn index_range_mismatch(
    span: Span,
    iname: &str,
    r: IndexRange,
    sym: &Symbol,
    k: usize,
    d: IndexRange,
) -> Diagnostic {
    Diagnostic::error(
        "index-range",
        format!(
            "index `{iname}` runs over {}..{}, outside the range {}..{} of position {} of `{}`",
            r.lo,
            r.hi,
            d.lo,
            d.hi,
            k + 1,
            sym.name
        ),
        span,
        "range does not fit",
    )
    .with_help(format!(
        "use an index whose range lies within {}..{}",
        d.lo, d.hi
    ))
}

pub fn index_out_of_range(span: Span, v: i64, sym: &Symbol, k: usize, d: IndexRange) -> Diagnostic {
    Diagnostic::error(
        "index-range",
        format!(
            "index {v} is out of the range {}..{} of position {} of `{}`",
            d.lo,
            d.hi,
            k + 1,
            sym.name
        ),
        span,
        "out of range",
    )
    .with_help(format!("use a value from {} to {}", d.lo, d.hi))
}

pub fn bad_index(span: Span, is_const: bool) -> Diagnostic {
    let d = Diagnostic::error(
        "bad-index",
        "an index must be an index name or an integer literal",
        span,
        "not an index",
    );
    if is_const {
        d.with_help("write the constant's value as a literal, e.g. `u[3]`")
    } else {
        d.with_help("write e.g. `delta[i, j]` or `u[1]`")
    }
}

pub fn not_scalar(id: &Ident, what: &str) -> Diagnostic {
    Diagnostic::error(
        "not-scalar",
        format!(
            "{what} must be a scalar, but the index `{}` is free here",
            id.name
        ),
        id.span,
        "free index",
    )
    .with_help(format!("sum over it: `sum({}, …)`", id.name))
}

pub fn unbound_index(id: &Ident, what: &str, help: &str) -> Diagnostic {
    Diagnostic::error(
        "unbound-index",
        format!("the index `{}` is not bound in {what}", id.name),
        id.span,
        "unbound index",
    )
    .with_help(help.to_string())
}

pub fn indexed_scalar(span: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        "index-count",
        format!("{what} takes no indices"),
        span,
        "unexpected indices",
    )
    .with_help("remove the `[…]`")
}

pub fn index_as_value(id: &Ident) -> Diagnostic {
    Diagnostic::error(
        "index-as-value",
        format!("the index `{}` is used as a value", id.name),
        id.span,
        "index",
    )
    .with_help(format!(
        "indices select instances, as in `u[{}]`; for a number that varies with the index, declare an indexed `param`",
        id.name
    ))
}

pub fn function_without_args(span: Span, sym: &Symbol) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "`{}` is a function of `{}` and needs its argument",
            sym.name,
            sym.args.join(", ")
        ),
        span,
        "missing argument",
    )
    .with_help(format!("write `{}`", shape(sym)))
}

pub fn var_outside_integral(id: &Ident) -> Diagnostic {
    Diagnostic::error(
        "basis-outside-integral",
        format!(
            "the variable `{}` is used outside an integral over it",
            id.name
        ),
        id.span,
        "outside its integral",
    )
    .with_help(format!("use it inside `integral({}, a, b, …)`", id.name))
}

pub fn arity(span: Span, name: &str, n: usize, usage: &str) -> Diagnostic {
    Diagnostic::error(
        "arity",
        format!(
            "`{name}` called with {n} argument{}",
            if n == 1 { "" } else { "s" }
        ),
        span,
        "wrong number of arguments",
    )
    .with_help(format!("call it as {usage}"))
}

pub fn not_a_var(span: Span, what: &str, hint: Option<&str>, vars: Vec<String>) -> Diagnostic {
    let d = Diagnostic::error(
        "not-a-variable",
        format!("{what} needs a basis variable here"),
        span,
        "not a basis variable",
    );
    match hint {
        Some(h) => d.with_help(h.to_string()),
        None => d.with_help(format!(
            "name a variable declared by `basis … on x in a..b` (declared: {})",
            list(&vars)
        )),
    }
}

pub fn derivative_order(span: Span) -> Diagnostic {
    Diagnostic::error(
        "derivative-order",
        "the order of a derivative must be an integer literal from 1 to 16",
        span,
        "not an order",
    )
    .with_help("write e.g. `der(q, 2)` for the second time derivative")
}

pub fn constant_derivative(span: Span) -> Diagnostic {
    Diagnostic::error(
        "constant-derivative",
        "time derivative of an expression that does not depend on time",
        span,
        "constant in time",
    )
    .with_help("`der` applies to expressions of coordinates, prescribed coordinates, fields of them, or `t`; its value here would be 0")
}

pub fn unknown_function(id: &Ident, s: Option<String>, vars: &[String]) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-function",
        format!("unknown function `{}`", id.name),
        id.span,
        "not a function",
    );
    let builtins = "the builtins are sin, cos, tan, sinh, cosh, tanh, exp, ln, sqrt, der, diff, integral and sum";
    match s {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None if id.name.starts_with('d') && id.name.len() > 1 => d.with_help(format!(
            "`d{}(e)` is a derivative only if `{}` is a basis variable (declared: {}); {builtins}",
            &id.name[1..],
            &id.name[1..],
            list(vars)
        )),
        None => d.with_help(builtins.to_string()),
    }
}

pub fn not_a_function(id: &Ident, sym: &Symbol, kind: &str) -> Diagnostic {
    Diagnostic::error(
        "unknown-function",
        format!("`{}` is {kind}, not a function", id.name),
        id.span,
        "called",
    )
    .with_help(format!("write `{}` without `(…)`", shape(sym)))
    .with_note(sym.span, "declared here")
}

pub fn basis_argument(span: Span, sym: &Symbol, vars: &[String]) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "`{}` must be called with its variable{} `{}`",
            sym.name,
            if vars.len() == 1 { "" } else { "s" },
            vars.join(", ")
        ),
        span,
        "wrong argument",
    )
    .with_help(format!(
        "write `{}`; evaluation at a point is not supported",
        shape(sym)
    ))
}

pub fn basis_outside_integral(span: Span, name: &str, var: &str) -> Diagnostic {
    Diagnostic::error(
        "basis-outside-integral",
        format!("`{name}` is a function of `{var}` used outside an integral over `{var}`"),
        span,
        "outside its integral",
    )
    .with_help(format!("put the term inside `integral({var}, a, b, …)`"))
}

pub fn derivative_outside_integral(span: Span, var: &str) -> Diagnostic {
    Diagnostic::error(
        "derivative-outside-integral",
        format!("derivative with respect to `{var}` outside an integral over `{var}`"),
        span,
        "outside its integral",
    )
    .with_help(format!("put the term inside `integral({var}, a, b, …)`"))
}

pub fn nested_integral(span: Span, var: &str) -> Diagnostic {
    Diagnostic::error(
        "not-a-variable",
        format!("an integral over `{var}` inside another integral over `{var}`"),
        span,
        "already integrating",
    )
    .with_help("integrate over each variable once")
}

fn show(e: &Expr) -> String {
    e.to_string()
}

pub fn integral_interval(span: Span, var: &str, lo: &Expr, hi: &Expr, decl: Span) -> Diagnostic {
    Diagnostic::error(
        "integral-interval",
        format!(
            "this integral uses a basis of `{var}` but not over its interval {}..{}",
            show(lo),
            show(hi)
        ),
        span,
        "different interval",
    )
    .with_help(format!(
        "integrate a basis over the interval it is declared on: `integral({var}, {}, {}, …)`",
        show(lo),
        show(hi)
    ))
    .with_note(decl, "the interval is declared here")
}

pub fn not_an_index(span: Span, what: Option<&str>, s: Option<&str>) -> Diagnostic {
    let msg = match what {
        Some(k) => format!("`sum` runs over an index, but this is {k}"),
        None => "`sum` runs over an index, but this is not one".to_string(),
    };
    let d = Diagnostic::error("not-an-index", msg, span, "not an index");
    did_you_mean(
        d,
        s,
        "declare an index, e.g. `index i in 1..3`, and write `sum(i, …)`",
    )
}
