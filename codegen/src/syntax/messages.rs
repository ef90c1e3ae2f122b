//! The stock messages of the front end, with their codes and help sentences, in one place
//! (the parser and the checker both build their diagnostics here), so the wording is
//! consistent and each code is defined once.

use crate::diagnostics::{Diagnostic, Span};
use crate::syntax::lexer::Token;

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
        "integral-variable",
        "an integral over something that is not a basis variable",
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
];

/// Did-you-mean: the closest of `candidates` to `name` by Jaro–Winkler similarity, if close.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(f64, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let score = strsim::jaro_winkler(name, c);
        // Strict `>` and sorted candidates keep the choice deterministic.
        if score >= 0.8 && best.is_none_or(|(b, bc)| score > b || (score == b && c < bc)) {
            best = Some((score, c));
        }
    }
    best.map(|(_, c)| c)
}

/// The file is not UTF-8.
pub fn invalid_utf8(offset: usize, len: usize) -> Diagnostic {
    Diagnostic::error(
        "invalid-utf8",
        "the model file is not valid UTF-8 text",
        Span::new(offset, offset + len.max(1)),
        "invalid UTF-8 here",
    )
    .with_help("save the model as UTF-8 text; non-ASCII characters may appear only in comments and strings")
}

/// A run of characters that start no token.
pub fn invalid_character(text: &str, span: Span) -> Diagnostic {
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
pub fn unterminated_comment(span: Span) -> Diagnostic {
    Diagnostic::error(
        "unterminated-comment",
        "this block comment is never closed",
        span,
        "comment starts here",
    )
    .with_help("close it with `*/` (block comments nest)")
}

/// A string with no closing quote on its line.
pub fn unterminated_string(span: Span) -> Diagnostic {
    Diagnostic::error(
        "unterminated-string",
        "this string is never closed",
        span,
        "string starts here",
    )
    .with_help("end the string with `\"` on the same line")
}

/// A malformed number literal.
pub fn bad_number(text: &str, span: Span, help: &str) -> Diagnostic {
    Diagnostic::error(
        "bad-number",
        format!("malformed number `{}`", text.escape_debug()),
        span,
        "not a number",
    )
    .with_help(help)
}

/// "expected X, found Y".
pub fn expected(what: &str, found: &Token, help: Option<&str>) -> Diagnostic {
    let d = Diagnostic::error(
        "syntax",
        format!("expected {what}, found {}", found.tok.describe()),
        found.span,
        format!("expected {what}"),
    );
    match help {
        Some(h) => d.with_help(h),
        None => d,
    }
}

/// `(` or `[` not closed where the list ends.
pub fn unclosed(open: &str, close: &str, open_span: Span, found: &Token) -> Diagnostic {
    Diagnostic::error(
        "unclosed-delimiter",
        format!("expected `{close}` or `,`, found {}", found.tok.describe()),
        found.span,
        format!("expected `{close}`"),
    )
    .with_help(format!("close the `{open}` with `{close}`"))
    .with_note(open_span, format!("the `{open}` opened here"))
}

/// A declaration keyword used as a name.
pub fn reserved_keyword(name: &str, span: Span) -> Diagnostic {
    Diagnostic::error(
        "reserved-word",
        format!("`{name}` is a keyword of the language and cannot be a name"),
        span,
        "keyword",
    )
    .with_help(format!("rename it, e.g. `{name}_`"))
}

/// The file does not begin with `model`.
pub fn missing_model_header(found: &Token) -> Diagnostic {
    Diagnostic::error(
        "missing-model",
        format!(
            "a model file must begin with `model name \"description\"`, found {}",
            found.tok.describe()
        ),
        found.span,
        "expected `model`",
    )
    .with_help("start the file with a line like `model my_model \"what it describes\"`")
}

/// A second `model` line.
pub fn second_model_header(span: Span, first: Span) -> Diagnostic {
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
pub fn unknown_item(word: &str, span: Span) -> Diagnostic {
    let d = Diagnostic::error(
        "unknown-declaration",
        format!("`{word}` does not begin a declaration"),
        span,
        "unknown declaration",
    );
    let kws = crate::syntax::parser::ITEM_KEYWORDS.iter().copied();
    match nearest(word, kws) {
        Some(k) => d.with_help(format!("did you mean `{k}`?")),
        None => d.with_help("a declaration starts with `const`, `index`, `param`, `coord`, `prescribed`, `basis`, `field`, `kinetic`, `potential` or `force`"),
    }
}

/// Too many errors.
pub fn too_many_errors(limit: usize, span: Span) -> Diagnostic {
    Diagnostic::error(
        "too-many-errors",
        format!("more than {limit} errors; stopping here"),
        span,
        "stopped here",
    )
    .with_help("fix the errors above (is this a model file at all?) and run again")
}

/// Nesting beyond the limit.
pub fn too_deep(limit: usize, span: Span) -> Diagnostic {
    Diagnostic::error(
        "too-deep",
        format!("expression nested more than {limit} levels deep"),
        span,
        "too deep",
    )
    .with_help("split the expression with `field` definitions")
}

/// Two `/` in a unit.
pub fn unit_two_slashes(span: Span, first: Span) -> Diagnostic {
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
pub fn unit_exponent(span: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-unit",
        "a unit exponent must be an integer",
        span,
        "expected an integer",
    )
    .with_help("write e.g. `m^2` or `s^-1`")
}

/// A comma inside a unit, usually indices written after a space.
pub fn unit_comma(span: Span) -> Diagnostic {
    Diagnostic::error(
        "bad-unit",
        "unexpected `,` in a unit",
        span,
        "`,` in a unit",
    )
    .with_help("index brackets must touch the name, as in `delta[i, j] [m]`; a bracket after a space is read as the unit")
}
