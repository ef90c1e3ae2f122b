//! The stock messages of every phase in one place: the table of diagnostic codes, and the
//! constructors that the lexer, the parser, the checking pass and the derive passes (lower,
//! lagrange, classify) build their diagnostics with, each with its help sentence, so the
//! wording is consistent and each code is defined once (`docs/dsl.md` lists the same table,
//! and a test keeps them in step).
//!
//! This module imports no pass's types: the constructors take names, spans and numbers, or
//! one of the small traits below ([`Named`], [`Declared`], [`Found`], [`Dimension`]), which
//! the passes implement for their own types. So the passes depend on the diagnostics, never
//! the other way round.

use std::fmt;

use crate::diagnostics::{Diagnostic, Span};

/// Something named in the source: an identifier as written.
pub(crate) trait Named {
    /// The name as written.
    fn name(&self) -> &str;
    /// Where it was written.
    fn span(&self) -> Span;
}

/// A declared symbol, for messages that show how it was declared (`delta[i, j]`, `W[i](x)`).
pub(crate) trait Declared {
    /// The declared name.
    fn name(&self) -> &str;
    /// The index names of the declaration.
    fn indices(&self) -> &[String];
    /// The argument names of a basis or field.
    fn args(&self) -> &[String];
    /// Where it was declared.
    fn span(&self) -> Span;
}

/// The token the parser found where it expected something else.
pub(crate) trait Found {
    /// The token described for a reader (`` `+` ``, "the end of the file").
    fn describe(&self) -> String;
    /// Where it is.
    fn span(&self) -> Span;
}

/// A physical dimension, for the messages of the dimension check.
pub(crate) trait Dimension: fmt::Display + Copy {
    /// `self / other`, if the exponents stay representable.
    fn over(self, other: Self) -> Option<Self>;
    /// For a dimension of time alone (`s^k`, k ≠ 0): whether k is positive.
    fn time_only(self) -> Option<bool>;
    /// Whether this is a pure power of length.
    fn length_only(self) -> bool;
}

/// Every diagnostic code the front end emits, with a one-line summary; `docs/dsl.md` lists
/// the same table.
pub const CODES: &[(&str, &str)] = &[
    ("invalid-utf8", "the file is not UTF-8 text"),
    ("invalid-character", "a character that no token starts with"),
    ("unterminated-comment", "a `/*` comment without `*/`"),
    ("unterminated-string", "a string without its closing quote"),
    ("bad-escape", "an unknown `\\` escape in a string"),
    ("bad-number", "a malformed number literal"),
    ("syntax", "the text does not follow the grammar"),
    (
        "unclosed-delimiter",
        "a `(` or `[` without its closing partner",
    ),
    ("missing-model", "the file does not start with `model name`"),
    ("duplicate-model", "a second `model` line"),
    (
        "unknown-declaration",
        "a line that starts with no declaration keyword",
    ),
    (
        "reserved-word",
        "a declaration keyword, builtin or `t` used as a name",
    ),
    ("rust-keyword", "a name that is not a valid Rust identifier"),
    ("too-deep", "expressions nested deeper than the limit"),
    (
        "too-many-errors",
        "the file has so many errors that reporting stopped",
    ),
    ("bad-unit", "a malformed unit"),
    ("unknown-unit", "a unit name flexdyn does not know"),
    ("unknown-name", "a name that is not declared"),
    (
        "unknown-function",
        "a call of something that is not a function",
    ),
    ("duplicate-name", "a name declared twice"),
    ("duplicate-statement", "a second `kinetic` or `potential`"),
    (
        "unbound-index",
        "an index used outside a sum or declaration that binds it",
    ),
    ("not-scalar", "an energy or force with free indices"),
    ("index-count", "the wrong number of indices"),
    (
        "index-range",
        "an index literal or index outside the declared range",
    ),
    (
        "bad-index",
        "something other than an index name or literal in `[…]`",
    ),
    ("index-as-value", "an index used as a number"),
    ("not-an-index", "`sum` over something that is not an index"),
    ("rebound-index", "a sum over an index that is already bound"),
    (
        "constant-derivative",
        "a time derivative of something time-independent",
    ),
    (
        "derivative-outside-integral",
        "a spatial derivative outside an integral over its variable",
    ),
    (
        "basis-argument",
        "a basis or field called with the wrong argument",
    ),
    (
        "basis-outside-integral",
        "a basis used outside an integral over its variable",
    ),
    (
        "integral-bounds",
        "integral bounds that are not constants or parameters",
    ),
    (
        "integral-interval",
        "an integral over a basis whose interval differs",
    ),
    ("no-coordinates", "a model without generalized coordinates"),
    ("missing-kinetic", "a model without kinetic energy"),
    (
        "not-exact",
        "a `const` or exponent that is not an exact number",
    ),
    (
        "bad-range",
        "an index range that is empty or not of integers",
    ),
    ("too-many-instances", "index ranges with too many instances"),
    ("recursive-field", "a field defined in terms of itself"),
    (
        "force-target",
        "a `force` on something that is not a coordinate",
    ),
    (
        "arity",
        "a builtin called with the wrong number of arguments",
    ),
    (
        "bad-declaration",
        "a declaration of the wrong shape for its kind",
    ),
    ("recursive-const", "a constant defined in terms of itself"),
    (
        "derivative-order",
        "a derivative order that is not a small positive integer",
    ),
    (
        "not-a-variable",
        "`diff` or `integral` over something that is not a basis variable",
    ),
    (
        "energy-dimension",
        "a kinetic or potential term that is not an energy",
    ),
    (
        "force-dimension",
        "a generalized force that is not energy per unit of its coordinate",
    ),
    (
        "dimension-mismatch",
        "`+` or `-` of quantities of different dimensions",
    ),
    (
        "dimensioned-argument",
        "an elementary function of a quantity that is not dimensionless",
    ),
    (
        "interval-dimension",
        "interval or integral bounds of the wrong or of different dimensions",
    ),
    (
        "field-dimension",
        "a field whose definition does not have its declared unit",
    ),
    (
        "non-holonomic",
        "a constraint with velocities (non-holonomic constraints are not supported)",
    ),
    (
        "input-outside-force",
        "an input used outside a `force` expression",
    ),
    ("input-derivative", "a time derivative of an input"),
    ("constraint-as-value", "a constraint's name used as a value"),
    // The derive phase (`lower`, `lagrange`, `classify`); its constructors are at the end.
    (
        "not-quadratic",
        "energies that Lagrange's equations or the classification cannot use",
    ),
    ("too-large", "an expansion beyond `Options::max_terms`"),
    (
        "no-inertia",
        "a coordinate without inertia in a model without constraints",
    ),
    (
        "constraint-without-coordinates",
        "a constraint that does not depend on any coordinate",
    ),
    (
        "not-integrable",
        "an integrand that is not a polynomial in the basis functions",
    ),
    (
        "division-by-zero",
        "a division by something that simplifies to zero",
    ),
    (
        "log-of-zero",
        "a logarithm of something that simplifies to zero",
    ),
    (
        "bad-exponent",
        "an exponent the symbolic engine does not support",
    ),
];

/// How alike two names are, in [0, 1], ignoring case: the better of Jaro–Winkler (good at
/// typos late in a word and at prefixes) and normalised Damerau–Levenshtein (good at
/// transpositions such as `roh` for `rho`).
fn similarity(a: &str, b: &str) -> f64 {
    let (a, b) = (a.to_lowercase(), b.to_lowercase());
    strsim::jaro_winkler(&a, &b).max(strsim::normalized_damerau_levenshtein(&a, &b))
}

/// Below this similarity a suggestion misleads more than it helps (`zzzz` for `rho`); the
/// transposition `roh` for `rho` scores 0.67.
const CLOSE_ENOUGH: f64 = 0.6;

/// Did you mean …? The candidate most like `name`, if one is close enough; ties go to the
/// earlier candidate, so the answer is the same on every run. The one rule for every
/// suggestion: the generator's diagnostics and the command line's names.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(f64, &str)> = None;
    for c in candidates {
        let score = similarity(name, c);
        if score >= CLOSE_ENOUGH && best.is_none_or(|(b, _)| score > b) {
            best = Some((score, c));
        }
    }
    best.map(|(_, c)| c)
}

/// The file is not UTF-8.
pub(crate) fn invalid_utf8(offset: usize, len: usize) -> Diagnostic {
    Diagnostic::error(
        "invalid-utf8",
        "the model file is not valid UTF-8 text",
        Span::new(offset, offset + len.max(1)),
        "invalid UTF-8 here",
    )
    .with_help("save the model as UTF-8 text; non-ASCII characters may appear only in comments and strings")
}

/// A run of characters that start no token.
pub(crate) fn invalid_character(text: &str, span: Span) -> Diagnostic {
    let shown: String = text
        .chars()
        .take(12)
        .collect::<String>()
        .escape_debug()
        .to_string();
    let help = if text.starts_with('#') {
        "raw identifiers and attributes are not part of the language; names are ASCII letters, digits and `_`"
    } else if text.is_ascii() {
        "names are ASCII letters, digits and `_`; operators are `+ - * / ^`; comments start with `//`"
    } else {
        "names are ASCII letters, digits and `_`; non-ASCII text may appear only in comments and strings"
    };
    Diagnostic::error(
        "invalid-character",
        format!(
            "unexpected character{} `{shown}`",
            if text.chars().count() > 1 { "s" } else { "" }
        ),
        span,
        "not part of the language",
    )
    .with_help(help)
}

/// `/*` with no `*/`.
pub(crate) fn unterminated_comment(span: Span) -> Diagnostic {
    Diagnostic::error(
        "unterminated-comment",
        "this block comment is never closed",
        span,
        "comment starts here",
    )
    .with_help("close it with `*/` (block comments nest)")
}

/// A string with no closing quote on its line.
pub(crate) fn unterminated_string(span: Span) -> Diagnostic {
    Diagnostic::error(
        "unterminated-string",
        "this string is never closed",
        span,
        "string starts here",
    )
    .with_help("end the string with `\"` on the same line")
}

/// A malformed number literal.
pub(crate) fn bad_number(text: &str, span: Span, help: &str) -> Diagnostic {
    Diagnostic::error(
        "bad-number",
        format!("malformed number `{}`", text.escape_debug()),
        span,
        "not a number",
    )
    .with_help(help)
}

/// "expected X, found Y".
pub(crate) fn expected(what: &str, found: &impl Found, help: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "syntax",
        format!("expected {what}, found {}", found.describe()),
        found.span(),
        format!("expected {what}"),
    );
    match help {
        Some(h) => d.with_help(h),
        None => d,
    }
}

/// `(` or `[` not closed where the list ends.
pub(crate) fn unclosed(open: &str, close: &str, open_span: Span, found: &impl Found) -> Diagnostic {
    Diagnostic::error(
        "unclosed-delimiter",
        format!("expected `{close}` or `,`, found {}", found.describe()),
        found.span(),
        format!("expected `{close}`"),
    )
    .with_help(format!("close the `{open}` with `{close}`"))
    .with_note(open_span, format!("the `{open}` opened here"))
}

/// A declaration keyword used as a name.
pub(crate) fn reserved_keyword(name: &str, span: Span) -> Diagnostic {
    Diagnostic::error(
        "reserved-word",
        format!("`{name}` is a keyword of the language and cannot be a name"),
        span,
        "keyword",
    )
    .with_help(format!("rename it, e.g. `{name}_`"))
}

/// The file does not begin with `model`.
pub(crate) fn missing_model_header(found: &impl Found) -> Diagnostic {
    Diagnostic::error(
        "missing-model",
        format!(
            "a model file must begin with `model name \"description\"`, found {}",
            found.describe()
        ),
        found.span(),
        "expected `model`",
    )
    .with_help("start the file with a line like `model my_model \"what it describes\"`")
}

/// A second `model` line.
pub(crate) fn second_model_header(span: Span, first: Span) -> Diagnostic {
    Diagnostic::error(
        "duplicate-model",
        "a file holds exactly one model, but this is a second `model` line",
        span,
        "second model",
    )
    .with_help("put each model in its own `.lag` file")
    .with_note(first, "the model is named here")
}

/// A line that starts with an unknown word.
pub(crate) fn unknown_item(word: &str, span: Span, keywords: &[&str]) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-declaration",
        format!("`{word}` does not begin a declaration"),
        span,
        "unknown declaration",
    );
    match nearest(word, keywords.iter().copied()) {
        Some(k) => d.with_help(format!("did you mean `{k}`?")),
        None => d.with_help("a declaration starts with `const`, `index`, `param`, `coord`, `prescribed`, `basis`, `field`, `kinetic`, `potential` or `force`"),
    }
}

/// Too many errors.
pub(crate) fn too_many_errors(limit: usize, span: Span) -> Diagnostic {
    Diagnostic::error(
        "too-many-errors",
        format!("more than {limit} errors; stopping here"),
        span,
        "stopped here",
    )
    .with_help("fix the errors above (is this a model file at all?) and run again")
}

/// Nesting beyond the limit.
pub(crate) fn too_deep(limit: usize, span: Span) -> Diagnostic {
    Diagnostic::error(
        "too-deep",
        format!("expression nested more than {limit} levels deep"),
        span,
        "too deep",
    )
    .with_help("split the expression with `field` definitions")
}

/// Two `/` in a unit.
pub(crate) fn unit_two_slashes(span: Span, first: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-unit",
        "a unit may have only one `/`",
        span,
        "second `/`",
    )
    .with_help("everything after the `/` is in the denominator: write `[kg / m s]` or use negative exponents `[kg m^-1 s^-1]`")
    .with_note(first, "the first `/`")
}

/// A unit exponent that is not an integer.
pub(crate) fn unit_exponent(span: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-unit",
        "a unit exponent must be an integer",
        span,
        "expected an integer",
    )
    .with_help("write e.g. `m^2` or `s^-1`")
}

/// A comma inside a unit, usually indices written after a space.
pub(crate) fn unit_comma(span: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-unit",
        "unexpected `,` in a unit",
        span,
        "`,` in a unit",
    )
    .with_help("index brackets must touch the name, as in `delta[i, j] [m]`; a bracket after a space is read as the unit")
}

// ---- the checking pass ------------------------------------------------------------------

fn did_you_mean(d: Diagnostic, s: Option<&str>, otherwise: &str) -> Diagnostic {
    match s {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None => d.with_help(otherwise.to_string()),
    }
}

/// `delta[i, j]` as declared.
fn shape(sym: &impl Declared) -> String {
    let mut s = sym.name().to_string();
    if !sym.indices().is_empty() {
        s.push_str(&format!("[{}]", sym.indices().join(", ")));
    }
    if !sym.args().is_empty() {
        s.push_str(&format!("({})", sym.args().join(", ")));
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

pub(crate) fn raw_identifier(id: &impl Named, rest: &str) -> Diagnostic {
    Diagnostic::error(
        "rust-keyword",
        format!("raw identifier `{}` cannot be a name", id.name()),
        id.span(),
        "raw identifier",
    )
    .with_help(format!(
        "names become Rust identifiers; rename it, e.g. `{rest}_`"
    ))
}

pub(crate) fn rust_keyword(id: &impl Named) -> Diagnostic {
    Diagnostic::error(
        "rust-keyword",
        format!("`{}` is a Rust keyword and cannot be a name", id.name()),
        id.span(),
        "Rust keyword",
    )
    .with_help(format!(
        "names become Rust identifiers; rename it, e.g. `{}_`",
        id.name().trim_matches('_').to_lowercase() + if id.name() == "_" { "x" } else { "" }
    ))
}

pub(crate) fn reserved_name(id: &impl Named) -> Diagnostic {
    let what = if id.name() == "t" {
        "the time"
    } else {
        "a builtin function"
    };
    Diagnostic::error(
        "reserved-word",
        format!("`{}` is {what} and cannot be declared", id.name()),
        id.span(),
        "reserved",
    )
    .with_help(format!("rename it, e.g. `{}_`", id.name()))
}

pub(crate) fn duplicate_name(id: &impl Named, first: Span) -> Diagnostic {
    Diagnostic::error(
        "duplicate-name",
        format!("`{}` is declared more than once", id.name()),
        id.span(),
        "declared again",
    )
    .with_help("every name in a model is declared once; rename one of them")
    .with_note(first, "first declared here")
}

pub(crate) fn conflicting_interval(var: &impl Named, span: Span, first: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-declaration",
        format!(
            "the basis variable `{}` is declared again on a different interval",
            var.name()
        ),
        span,
        "different interval",
    )
    .with_help("bases on one variable share its interval; give the other bases their own variable")
    .with_note(first, "first interval given here")
}

pub(crate) fn recursive_const(name: &str, span: Span) -> Diagnostic {
    Diagnostic::error(
        "recursive-const",
        format!("the constant `{name}` is defined in terms of itself"),
        span,
        "recursive",
    )
    .with_help("give the constant a value that does not depend on itself")
}

pub(crate) fn not_exact(span: Span, what: &str, name: &str, kind: Option<&str>) -> Diagnostic {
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

pub(crate) fn division_by_zero(span: Span) -> Diagnostic {
    Diagnostic::error(
        "not-exact",
        "division by zero in an exact constant",
        span,
        "zero",
    )
    .with_help("change the constant expression so that it does not divide by zero")
}

pub(crate) fn const_too_large(span: Span) -> Diagnostic {
    Diagnostic::error(
        "not-exact",
        "this exact power is too large to compute",
        span,
        "too large",
    )
    .with_help("use a smaller base or exponent")
}

pub(crate) fn const_exponent(span: Span, max: u32) -> Diagnostic {
    Diagnostic::error(
        "not-exact",
        "an exponent in an exact constant must be an integer",
        span,
        "not an integer",
    )
    .with_help(format!("use an integer exponent between -{max} and {max}"))
}

pub(crate) fn range_not_integer(span: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-range",
        "index bounds must be integers",
        span,
        "not integers",
    )
    .with_help("write integer bounds such as `1..3` or `1..modes` with an integer `const`")
}

pub(crate) fn empty_range(span: Span, lo: i64, hi: i64) -> Diagnostic {
    Diagnostic::error(
        "bad-range",
        format!("the index range {lo}..{hi} is empty"),
        span,
        "empty range",
    )
    .with_help("ranges are inclusive and need `lo <= hi`, e.g. `1..3`")
}

pub(crate) fn too_many_instances(span: Span, n: u128, max: usize, what: &str) -> Diagnostic {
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

pub(crate) fn unknown_unit(f: &impl Named, s: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-unit",
        format!("unknown unit `{}`", f.name()),
        f.span(),
        "unknown unit",
    );
    let known = "the known units are m, kg, s, N, J, Pa, rad, W, Hz and 1";
    match s {
        Some(s) => d.with_help(format!("did you mean `{s}`? ({known})")),
        None => d.with_help(known.to_string()),
    }
}

pub(crate) fn repeated_in_decl(id: &impl Named, first: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        "bad-declaration",
        format!(
            "the {what} `{}` appears twice in one declaration",
            id.name()
        ),
        id.span(),
        "repeated",
    )
    .with_help(format!("use a different {what} name for each position"))
    .with_note(first, "first here")
}

pub(crate) fn unknown_index(id: &impl Named, s: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-name",
        format!("unknown index `{}`", id.name()),
        id.span(),
        "not a declared index",
    );
    did_you_mean(
        d,
        s,
        &format!("declare it, e.g. `index {} in 1..3`", id.name()),
    )
}

pub(crate) fn args_not_allowed(decl: &impl Named, arg: &impl Named, what: &str) -> Diagnostic {
    Diagnostic::error(
        "bad-declaration",
        format!("`{}` is {what} and cannot have arguments", decl.name()),
        arg.span(),
        "argument",
    )
    .with_help(format!(
        "remove the `(…)`; {what} depends on time only, and functions of `x` are declared with `basis` or `field`"
    ))
}

pub(crate) fn basis_decl_args(
    decl: &impl Named,
    span: Span,
    indices: &[String],
    var: &impl Named,
) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "the basis `{}` must be a function of its variable `{}` only",
            decl.name(),
            var.name()
        ),
        span,
        "wrong arguments",
    )
    .with_help(
        format!(
            "declare it as `{}(…)({})`, with the variable named after `on`",
            decl.name(),
            var.name()
        )
        .replace(
            "(…)",
            &if indices.is_empty() {
                String::new()
            } else {
                format!("[{}]", indices.join(", "))
            },
        ),
    )
}

pub(crate) fn field_arg_not_var(a: &impl Named, vars: Vec<String>) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "a field's arguments must be basis variables, but `{}` is not one",
            a.name()
        ),
        a.span(),
        "not a basis variable",
    )
    .with_help(format!(
        "use a variable declared by `basis … on x in a..b` (declared: {})",
        list(&vars)
    ))
}

pub(crate) fn no_coordinates(name: &impl Named) -> Diagnostic {
    Diagnostic::error(
        "no-coordinates",
        format!("the model `{}` has no generalized coordinates", name.name()),
        name.span(),
        "no `coord`",
    )
    .with_help("declare at least one, e.g. `coord q [m]`")
}

pub(crate) fn missing_kinetic(name: &impl Named) -> Diagnostic {
    Diagnostic::error(
        "missing-kinetic",
        format!("the model `{}` has no kinetic energy", name.name()),
        name.span(),
        "no `kinetic`",
    )
    .with_help("add a line `kinetic = …`; without it the mass matrix is zero")
}

pub(crate) fn duplicate_statement(what: &str, span: Span, first: Span) -> Diagnostic {
    Diagnostic::error(
        "duplicate-statement",
        format!("the {what} energy is given twice"),
        span,
        "second definition",
    )
    .with_help(format!("write one `{what} = …` with the sum of the terms"))
    .with_note(first, "first given here")
}

pub(crate) fn bad_bound(span: Span, what: &str, name: &str, kind: Option<&str>) -> Diagnostic {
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

pub(crate) fn recursive_field(name: &str, dep: &str, span: Span, decl: Span) -> Diagnostic {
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

pub(crate) fn unknown_name(id: &impl Named, s: Option<String>) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-name",
        format!("unknown name `{}`", id.name()),
        id.span(),
        "not declared",
    );
    did_you_mean(
        d,
        s.as_deref(),
        &format!(
            "declare it, e.g. `param {} [1]` or `coord {} [m]`",
            id.name(),
            id.name()
        ),
    )
}

pub(crate) fn force_target(id: &impl Named, kind: &str, decl: Span) -> Diagnostic {
    Diagnostic::error(
        "force-target",
        format!(
            "a force acts on a generalized coordinate, but `{}` is {kind}",
            id.name()
        ),
        id.span(),
        "not a coordinate",
    )
    .with_help("write `force q = …` where `q` is declared with `coord`")
    .with_note(decl, "declared here")
}

pub(crate) fn index_count(span: Span, sym: &impl Declared) -> Diagnostic {
    let n = sym.indices().len();
    Diagnostic::error(
        "index-count",
        match n {
            0 => format!("`{}` takes no indices", sym.name()),
            1 => format!(
                "`{}` takes 1 index but is used with a different number",
                sym.name()
            ),
            _ => format!(
                "`{}` takes {n} indices but is used with a different number",
                sym.name()
            ),
        },
        span,
        format!("expected {n}"),
    )
    .with_help(format!("write it as declared: `{}`", shape(sym)))
    .with_note(sym.span(), "declared here")
}

pub(crate) fn rebound_index(id: &impl Named) -> Diagnostic {
    Diagnostic::error(
        "rebound-index",
        format!("the index `{}` is already bound here", id.name()),
        id.span(),
        "bound twice",
    )
    .with_help(format!(
        "use another index with the same range, e.g. `index {}2 in …`",
        id.name()
    ))
}

pub(crate) fn index_range_mismatch(
    span: Span,
    iname: &str,
    (r_lo, r_hi): (i64, i64),
    sym: &impl Declared,
    k: usize,
    (d_lo, d_hi): (i64, i64),
) -> Diagnostic {
    Diagnostic::error(
        "index-range",
        format!(
            "index `{iname}` runs over {}..{}, outside the range {}..{} of position {} of `{}`",
            r_lo,
            r_hi,
            d_lo,
            d_hi,
            k + 1,
            sym.name()
        ),
        span,
        "range does not fit",
    )
    .with_help(format!(
        "use an index whose range lies within {}..{}",
        d_lo, d_hi
    ))
}

pub(crate) fn index_out_of_range(
    span: Span,
    v: i64,
    sym: &impl Declared,
    k: usize,
    (d_lo, d_hi): (i64, i64),
) -> Diagnostic {
    Diagnostic::error(
        "index-range",
        format!(
            "index {v} is out of the range {}..{} of position {} of `{}`",
            d_lo,
            d_hi,
            k + 1,
            sym.name()
        ),
        span,
        "out of range",
    )
    .with_help(format!("use a value from {d_lo} to {d_hi}"))
}

pub(crate) fn bad_index(span: Span, is_const: bool) -> Diagnostic {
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

pub(crate) fn not_scalar(id: &impl Named, what: &str) -> Diagnostic {
    Diagnostic::error(
        "not-scalar",
        format!(
            "{what} must be a scalar, but the index `{}` is free here",
            id.name()
        ),
        id.span(),
        "free index",
    )
    .with_help(format!("sum over it: `sum({}, …)`", id.name()))
}

pub(crate) fn unbound_index(id: &impl Named, what: &str, help: &str) -> Diagnostic {
    Diagnostic::error(
        "unbound-index",
        format!("the index `{}` is not bound in {what}", id.name()),
        id.span(),
        "unbound index",
    )
    .with_help(help.to_string())
}

pub(crate) fn indexed_scalar(span: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        "index-count",
        format!("{what} takes no indices"),
        span,
        "unexpected indices",
    )
    .with_help("remove the `[…]`")
}

pub(crate) fn index_as_value(id: &impl Named) -> Diagnostic {
    Diagnostic::error(
        "index-as-value",
        format!("the index `{}` is used as a value", id.name()),
        id.span(),
        "index",
    )
    .with_help(format!(
        "indices select instances, as in `u[{}]`; for a number that varies with the index, declare an indexed `param`",
        id.name()
    ))
}

pub(crate) fn function_without_args(span: Span, sym: &impl Declared) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "`{}` is a function of `{}` and needs its argument",
            sym.name(),
            sym.args().join(", ")
        ),
        span,
        "missing argument",
    )
    .with_help(format!("write `{}`", shape(sym)))
}

pub(crate) fn var_outside_integral(id: &impl Named) -> Diagnostic {
    Diagnostic::error(
        "basis-outside-integral",
        format!(
            "the variable `{}` is used outside an integral over it",
            id.name()
        ),
        id.span(),
        "outside its integral",
    )
    .with_help(format!("use it inside `integral({}, a, b, …)`", id.name()))
}

pub(crate) fn arity(span: Span, name: &str, n: usize, usage: &str) -> Diagnostic {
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

pub(crate) fn not_a_var(
    span: Span,
    what: &str,
    hint: Option<&str>,
    vars: Vec<String>,
) -> Diagnostic {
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

pub(crate) fn derivative_order(span: Span) -> Diagnostic {
    Diagnostic::error(
        "derivative-order",
        "the order of a derivative must be an integer literal from 1 to 16",
        span,
        "not an order",
    )
    .with_help("write e.g. `der(q, 2)` for the second time derivative")
}

pub(crate) fn non_holonomic(span: Span, field: Option<Span>) -> Diagnostic {
    let d = Diagnostic::error(
        "non-holonomic",
        "a constraint must not depend on velocities: non-holonomic constraints are not supported",
        span,
        if field.is_some() {
            "this field contains a time derivative"
        } else {
            "a velocity"
        },
    )
    .with_help("write the constraint on positions, `constraint c = f(q, t)` with no `der`; a velocity constraint that integrates to one on positions can be written as that position constraint");
    match field {
        Some(decl) => d.with_note(decl, "the field is declared here"),
        None => d,
    }
}

pub(crate) fn input_outside_force(id: &impl Named, decl: Span) -> Diagnostic {
    Diagnostic::error(
        "input-outside-force",
        format!(
            "the input `{}` is used outside a `force` expression",
            id.name()
        ),
        id.span(),
        "an input",
    )
    .with_help("inputs are values supplied at run time and enter the equations only as generalized forces: write `force q = …` with the input there; a known function of time that enters an energy is a `prescribed` coordinate")
    .with_note(decl, "declared here")
}

pub(crate) fn input_derivative(span: Span) -> Diagnostic {
    Diagnostic::error(
        "input-derivative",
        "time derivative of an input",
        span,
        "an input",
    )
    .with_help("an input is a value supplied at each evaluation, without derivatives; declare a second input for its rate if the force needs one")
}

pub(crate) fn constraint_as_value(id: &impl Named, decl: Span) -> Diagnostic {
    Diagnostic::error(
        "constraint-as-value",
        format!(
            "`{}` is the name of a constraint, which is not a value",
            id.name()
        ),
        id.span(),
        "a constraint",
    )
    .with_help("a constraint's name labels its multiplier and residual in the output; use the expression it constrains, or a `field` of it")
    .with_note(decl, "the constraint is declared here")
}

pub(crate) fn no_inertia(coord: &str, kinetic: Span) -> Diagnostic {
    Diagnostic::error(
        "no-inertia",
        format!("the coordinate `{coord}` has no inertia: its row of the mass matrix is identically zero, so the equations cannot be solved for its acceleration"),
        kinetic,
        "the kinetic energy does not contain its velocity",
    )
    .with_help(format!("give `{coord}` a kinetic energy term with `der({coord})`, or determine it by a `constraint`, or make it a `prescribed` coordinate if its motion is known"))
}

pub(crate) fn constraint_without_coordinates(
    name: &str,
    span: Span,
    coords: &[&str],
) -> Diagnostic {
    Diagnostic::error(
        "constraint-without-coordinates",
        format!("the constraint `{name}` does not depend on any coordinate, so it cannot be enforced (its row of the constraint Jacobian is zero)"),
        span,
        "free of the coordinates",
    )
    .with_help(format!("a constraint relates coordinates ({}); a condition on parameters, prescribed coordinates or t alone holds or fails regardless of the motion", coords.join(", ")))
}

pub(crate) fn constant_derivative(span: Span) -> Diagnostic {
    Diagnostic::error(
        "constant-derivative",
        "time derivative of an expression that does not depend on time",
        span,
        "constant in time",
    )
    .with_help("`der` applies to expressions of coordinates, prescribed coordinates, fields of them, or `t`; its value here would be 0")
}

pub(crate) fn unknown_function(id: &impl Named, s: Option<String>, vars: &[String]) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-function",
        format!("unknown function `{}`", id.name()),
        id.span(),
        "not a function",
    );
    let builtins = "the builtins are sin, cos, tan, sinh, cosh, tanh, exp, ln, sqrt, der, diff, integral and sum";
    match s {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None if id.name().starts_with('d') && id.name().len() > 1 => d.with_help(format!(
            "`d{}(e)` is a derivative only if `{}` is a basis variable (declared: {}); {builtins}",
            &id.name()[1..],
            &id.name()[1..],
            list(vars)
        )),
        None => d.with_help(builtins.to_string()),
    }
}

pub(crate) fn not_a_function(id: &impl Named, sym: &impl Declared, kind: &str) -> Diagnostic {
    Diagnostic::error(
        "unknown-function",
        format!("`{}` is {kind}, not a function", id.name()),
        id.span(),
        "called",
    )
    .with_help(format!("write `{}` without `(…)`", shape(sym)))
    .with_note(sym.span(), "declared here")
}

pub(crate) fn basis_argument(span: Span, sym: &impl Declared, vars: &[String]) -> Diagnostic {
    Diagnostic::error(
        "basis-argument",
        format!(
            "`{}` must be called with its variable{} `{}`",
            sym.name(),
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

pub(crate) fn basis_outside_integral(span: Span, name: &str, var: &str) -> Diagnostic {
    Diagnostic::error(
        "basis-outside-integral",
        format!("`{name}` is a function of `{var}` used outside an integral over `{var}`"),
        span,
        "outside its integral",
    )
    .with_help(format!("put the term inside `integral({var}, a, b, …)`"))
}

pub(crate) fn derivative_outside_integral(span: Span, var: &str) -> Diagnostic {
    Diagnostic::error(
        "derivative-outside-integral",
        format!("derivative with respect to `{var}` outside an integral over `{var}`"),
        span,
        "outside its integral",
    )
    .with_help(format!("put the term inside `integral({var}, a, b, …)`"))
}

pub(crate) fn nested_integral(span: Span, var: &str) -> Diagnostic {
    Diagnostic::error(
        "not-a-variable",
        format!("an integral over `{var}` inside another integral over `{var}`"),
        span,
        "already integrating",
    )
    .with_help("integrate over each variable once")
}

fn show(e: &impl fmt::Display) -> String {
    e.to_string()
}

pub(crate) fn integral_interval(
    span: Span,
    var: &str,
    lo: &impl fmt::Display,
    hi: &impl fmt::Display,
    decl: Span,
) -> Diagnostic {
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

pub(crate) fn not_an_index(span: Span, what: Option<&str>, s: Option<&str>) -> Diagnostic {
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

// ---- dimensions ----------------------------------------------------------------------------

/// A term of an energy, force, field or function argument whose dimension is not the one
/// required. `top` says whether `want` is the whole's dimension (else it was carried down
/// through known factors); `suspect` is a factor whose dimension is exactly the excess
/// (`true`) or the lack (`false`).
pub(crate) fn dimension_of_term<D: Dimension>(
    code: &'static str,
    span: Span,
    got: D,
    want: D,
    phrase: &str,
    top: bool,
    suspect: Option<(Span, D, bool)>,
) -> Diagnostic {
    let suspect = suspect.filter(|(s, _, _)| *s != span);
    let message = if top && code == "dimensioned-argument" {
        format!("this is {got}, but {phrase}")
    } else if top {
        format!("this term is {got}, but {phrase}")
    } else {
        format!("this term is {got}, but it must be {want} here, since {phrase}")
    };
    let ratio = got.over(want);
    let off = ratio.map_or(String::new(), |r| format!("it is off by a factor of {r}"));
    let mut help = match (code, ratio) {
        ("dimensioned-argument", _) => "elementary functions take dimensionless arguments (`rad` counts as dimensionless): divide by a quantity of the same dimension, as in `sin(x / L)`, or declare an angle in [rad]".to_string(),
        (_, Some(_)) if suspect.is_some_and(|(_, _, excess)| excess) => format!(
            "{off}, exactly the dimension of the factor marked below: is that factor extra here, or is its declared unit wrong?"
        ),
        (_, Some(_)) if suspect.is_some() => format!(
            "{off}, the inverse of the dimension of the factor marked below: is a second such factor (a square) missing, or is its declared unit wrong?"
        ),
        (_, Some(r)) if r.time_only().is_some() => format!(
            "{off}: is a time derivative `der(…)` {} here?",
            if r.time_only() == Some(true) { "missing" } else { "too many" }
        ),
        (_, Some(r)) if r.length_only() => format!(
            "{off}: is an `integral(x, …)` (which multiplies by the unit of x) or a `dx(…)` (which divides by it) missing or extra, or a length declared with the wrong unit?"
        ),
        _ => format!(
            "{off}; check the declared units of its parameters and coordinates (a unit is written in brackets after the name, as in `param EI [N m^2]`)"
        ),
    };
    if code == "field-dimension" {
        help.push_str(" If the definition is right, change the field's declared unit.");
    }
    let mut d = Diagnostic::error(code, message, span, format!("this is {got}")).with_help(help);
    if let Some((s, dim, _)) = suspect {
        d = d.with_note(s, format!("this factor is {dim}"));
    }
    d
}

/// `a + b` (or `a - b`) with sides of different dimensions and nothing known of which is meant.
pub(crate) fn sum_dimensions(
    span: Span,
    op: char,
    left: Span,
    x: impl Dimension,
    right: Span,
    y: impl Dimension,
) -> Diagnostic {
    Diagnostic::error(
        "dimension-mismatch",
        format!("the two sides of `{op}` have different dimensions: {x} and {y}"),
        span,
        format!("{x} {op} {y}"),
    )
    .with_help("only quantities of the same dimension can be added or subtracted: check the units of the factors, or a missing `der`, `dx` or `integral`")
    .with_note(left, format!("this is {x}"))
    .with_note(right, format!("this is {y}"))
}

/// An interval or integral bound whose dimension is not the unit of its variable.
pub(crate) fn bound_dimension(
    span: Span,
    got: impl Dimension,
    var: &str,
    want: impl Dimension,
) -> Diagnostic {
    Diagnostic::error(
        "interval-dimension",
        format!("this bound is {got}, but the variable `{var}` is {want}"),
        span,
        format!("this is {got}"),
    )
    .with_help(format!(
        "the bounds of an interval over `{var}` have the unit of `{var}`: declare the variable's unit to match (`on {var} [m] in 0..L`), or fix the bound"
    ))
}

/// The two bounds of a basis interval differ in dimension (so its variable has no unit).
pub(crate) fn interval_dimension(
    span: Span,
    a: impl Dimension,
    b: impl Dimension,
    var: &str,
) -> Diagnostic {
    Diagnostic::error(
        "interval-dimension",
        format!("the bounds of the interval of `{var}` differ in dimension: {a} and {b}"),
        span,
        format!("{a} and {b}"),
    )
    .with_help(format!(
        "both bounds must have the same unit, which is the unit of `{var}` unless one is declared (`on {var} [m] in 0..L`)"
    ))
}

// ---- the derive phase (lower, lagrange, classify) ------------------------------------------

/// An error of lowering that the checking pass normally rules out (an index, a force target,
/// an arity): `code` from the table, with the help that code's other messages give.
pub(crate) fn lowering(code: &'static str, message: String, span: Span, label: &str) -> Diagnostic {
    let help = match code {
        "unknown-name" => "declare the name, or check its spelling against the declarations",
        "force-target" => "write `force q = …` where `q` is declared with `coord`",
        "bad-index" => "write each index as an index name or an integer literal within its range",
        "bad-number" => "write a decimal number such as `2`, `0.5` or `1e-3`",
        "arity" => "call the builtin with the arguments `docs/dsl.md` lists for it",
        "recursive-field" => "define the field without referring to itself",
        _ => "check this expression against `docs/dsl.md`",
    };
    Diagnostic::error(code, message, span, label).with_help(help)
}

/// A division by something that simplifies to zero.
pub(crate) fn divided_by_zero(message: impl Into<String>, span: Span, label: &str) -> Diagnostic {
    Diagnostic::error("division-by-zero", message, span, label)
        .with_help("remove the division or make the divisor a non-zero parameter or number")
}

/// `ln` of something that simplifies to zero.
pub(crate) fn log_of_zero(span: Span) -> Diagnostic {
    Diagnostic::error(
        "log-of-zero",
        "the logarithm of zero",
        span,
        "this is zero",
    )
    .with_help("`ln` needs an argument that is positive for every state of the model; check the argument, or remove the logarithm")
}

/// An exponent the symbolic engine does not support.
pub(crate) fn bad_exponent(message: String, span: Span, label: &str) -> Diagnostic {
    Diagnostic::error("bad-exponent", message, span, label).with_help(
        "use an integer or half-integer number as the exponent (`x^2`, `x^-1`, `x^(1/2)`); write other powers with exp and ln",
    )
}

/// An expansion past `Options::max_terms`.
pub(crate) fn too_large(message: String, span: Span) -> Diagnostic {
    Diagnostic::error("too-large", message, span, "expanding this exceeds the size limit")
        .with_help("raise the limit with `--max-terms N` (or `Options::max_terms`), or reduce the number of modes")
}

/// An integrand that is not a polynomial in the basis functions.
pub(crate) fn not_integrable(message: String, span: Span) -> Diagnostic {
    Diagnostic::error("not-integrable", message, span, "this integral cannot be linearised")
        .with_help("write the integrand as a polynomial in the basis functions and powers of the variable; move other x-dependence into a basis")
}

/// Integral bounds that did not simplify to constants.
pub(crate) fn bounds_not_constant(message: String, span: Span) -> Diagnostic {
    Diagnostic::error(
        "integral-bounds",
        message,
        span,
        "integral bound is not constant",
    )
    .with_help("integrals must run over a fixed interval given by numbers and parameters")
}

/// An energy that depends on an acceleration.
pub(crate) fn acceleration_in_energy(what: &str, span: Span) -> Diagnostic {
    Diagnostic::error(
        "not-quadratic",
        format!("the {what} energy may depend on coordinates and their first derivatives only, not on accelerations"),
        span,
        "depends on an acceleration",
    )
    .with_help("remove `der(q, 2)` from the energy; Lagrange's equations need L(q, q̇, t)")
}

/// A term of an equation that is not linear in the accelerations with a velocity-free
/// coefficient: T was not quadratic in the velocities.
pub(crate) fn not_quadratic_in_velocities(coord: &str, term: &str, span: Span) -> Diagnostic {
    Diagnostic::error(
        "not-quadratic",
        format!(
            "the kinetic energy must be quadratic in the velocities: the equation of `{coord}` contains `{term}`, which is not linear in the accelerations with a velocity-free coefficient"
        ),
        span,
        "not quadratic in the velocities",
    )
    .with_help("write T as a quadratic form in der(q), with coefficients that may depend on q and t")
}
