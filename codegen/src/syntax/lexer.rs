//! The lexer: source text → tokens with byte spans. It never fails: malformed text becomes
//! a diagnostic and lexing goes on, so that the parser can report every error of a file.

use crate::diagnostics::messages;
use crate::diagnostics::{Diagnostic, Diagnostics, Span};

/// Largest decimal exponent accepted in a number literal (`1e400` is refused), so that the
/// exact numerator/denominator stay a reasonable size.
pub const MAX_EXPONENT: u32 = 400;

/// The kinds of token.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Tok {
    /// A name (also the declaration keywords, which the parser recognises by text).
    Ident(String),
    /// A number literal, already exact: numerator and denominator digit strings.
    Number {
        /// Numerator digits.
        numer: String,
        /// Denominator digits (`1` for integers).
        denom: String,
        /// Whether it was written as a plain integer (no `.`, no exponent).
        integer: bool,
    },
    /// A string literal, unescaped.
    Str(String),
    /// `(`
    LParen,
    /// `)`
    RParen,
    /// `[`
    LBracket,
    /// `]`
    RBracket,
    /// `,`
    Comma,
    /// `=`
    Eq,
    /// `+`
    Plus,
    /// `-`
    Minus,
    /// `*`
    Star,
    /// `/`
    Slash,
    /// `^`
    Caret,
    /// `..`
    DotDot,
    /// Characters that start no token; already diagnosed, so the parser stays silent on it.
    Error,
    /// End of input.
    Eof,
}

impl Tok {
    /// How the token is named in "expected …, found …" messages.
    pub fn describe(&self) -> String {
        match self {
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Number { .. } => "a number".into(),
            Tok::Str(_) => "a string".into(),
            Tok::LParen => "`(`".into(),
            Tok::RParen => "`)`".into(),
            Tok::LBracket => "`[`".into(),
            Tok::RBracket => "`]`".into(),
            Tok::Comma => "`,`".into(),
            Tok::Eq => "`=`".into(),
            Tok::Plus => "`+`".into(),
            Tok::Minus => "`-`".into(),
            Tok::Star => "`*`".into(),
            Tok::Slash => "`/`".into(),
            Tok::Caret => "`^`".into(),
            Tok::DotDot => "`..`".into(),
            Tok::Error => "invalid characters".into(),
            Tok::Eof => "the end of the file".into(),
        }
    }
}

impl messages::Found for Token {
    fn describe(&self) -> String {
        self.tok.describe()
    }
    fn span(&self) -> Span {
        self.span
    }
}

/// A token with its span and layout facts the parser uses.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Token {
    /// What it is.
    pub tok: Tok,
    /// Where it is.
    pub span: Span,
    /// Whether it is the first token on its line (used to resynchronise after an error).
    pub line_start: bool,
    /// Whether whitespace or a comment separates it from the previous token (`delta[i]`
    /// indexes, `L [m]` gives a unit).
    pub spaced: bool,
    /// Whether it starts in the first column (an unindented line).
    pub column0: bool,
}

/// Splits `source` into tokens, ending with [`Tok::Eof`]; errors go to `diags`.
pub fn lex(source: &str, diags: &mut Diagnostics) -> Vec<Token> {
    let bytes = source.as_bytes();
    let mut toks = Vec::new();
    // A UTF-8 byte-order mark is skipped (offsets stay those of the file).
    let mut i = if source.starts_with('\u{feff}') { 3 } else { 0 };
    let mut line_start = true;
    let mut spaced = true;
    // Start of a run of invalid characters, reported as one diagnostic.
    let mut bad_run: Option<usize> = None;
    let mut bad_line_start = false;
    let flush_bad = |bad_run: &mut Option<usize>,
                     end: usize,
                     diags: &mut Diagnostics,
                     toks: &mut Vec<Token>,
                     line_start: bool| {
        if let Some(start) = bad_run.take() {
            diags.push(messages::invalid_character(
                &source[start..end],
                Span::new(start, end),
            ));
            toks.push(Token {
                tok: Tok::Error,
                span: Span::new(start, end),
                line_start,
                spaced: true,
                column0: false,
            });
        }
    };
    while i < bytes.len() {
        let c = bytes[i];
        // Whitespace and comments.
        if c == b'\n' {
            flush_bad(&mut bad_run, i, diags, &mut toks, bad_line_start);
            line_start = true;
            spaced = true;
            i += 1;
            continue;
        }
        if c == b' ' || c == b'\t' || c == b'\r' {
            flush_bad(&mut bad_run, i, diags, &mut toks, bad_line_start);
            spaced = true;
            i += 1;
            continue;
        }
        if c == b'/' && bytes.get(i + 1) == Some(&b'/') {
            flush_bad(&mut bad_run, i, diags, &mut toks, bad_line_start);
            while i < bytes.len() && bytes[i] != b'\n' {
                i += 1;
            }
            spaced = true;
            continue;
        }
        if c == b'/' && bytes.get(i + 1) == Some(&b'*') {
            flush_bad(&mut bad_run, i, diags, &mut toks, bad_line_start);
            let start = i;
            let mut depth = 0usize;
            let mut closed = false;
            while i < bytes.len() {
                if bytes[i] == b'/' && bytes.get(i + 1) == Some(&b'*') {
                    depth += 1;
                    i += 2;
                } else if bytes[i] == b'*' && bytes.get(i + 1) == Some(&b'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        closed = true;
                        break;
                    }
                } else {
                    if bytes[i] == b'\n' {
                        line_start = true;
                    }
                    i += 1;
                }
            }
            if !closed {
                diags.push(messages::unterminated_comment(Span::new(start, start + 2)));
            }
            spaced = true;
            continue;
        }
        let start = i;
        let tok = if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            // `r#name`: a raw identifier, kept whole so the checker can refuse it by name.
            if &source[start..i] == "r"
                && bytes.get(i) == Some(&b'#')
                && bytes
                    .get(i + 1)
                    .is_some_and(|b| b.is_ascii_alphabetic() || *b == b'_')
            {
                i += 1;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
            }
            Some(Tok::Ident(source[start..i].to_string()))
        } else if c.is_ascii_digit() {
            let (tok, end) = number(source, start, diags);
            i = end;
            tok
        } else if c == b'"' {
            let (tok, end) = string(source, start, diags);
            i = end;
            Some(tok)
        } else {
            let single = match c {
                b'(' => Some(Tok::LParen),
                b')' => Some(Tok::RParen),
                b'[' => Some(Tok::LBracket),
                b']' => Some(Tok::RBracket),
                b',' => Some(Tok::Comma),
                b'=' => Some(Tok::Eq),
                b'+' => Some(Tok::Plus),
                b'-' => Some(Tok::Minus),
                b'*' => Some(Tok::Star),
                b'/' => Some(Tok::Slash),
                b'^' => Some(Tok::Caret),
                b'.' if bytes.get(i + 1) == Some(&b'.') => {
                    i += 1;
                    Some(Tok::DotDot)
                }
                _ => None,
            };
            match single {
                Some(t) => {
                    i += 1;
                    Some(t)
                }
                None => {
                    // An invalid character (possibly multi-byte): extend the current run.
                    let len = source[i..].chars().next().map_or(1, char::len_utf8);
                    if bad_run.is_none() {
                        bad_run = Some(i);
                        bad_line_start = line_start;
                    }
                    line_start = false;
                    i += len;
                    continue;
                }
            }
        };
        flush_bad(&mut bad_run, start, diags, &mut toks, bad_line_start);
        if let Some(tok) = tok {
            toks.push(Token {
                tok,
                span: Span::new(start, i),
                line_start,
                spaced,
                column0: start == 0 || bytes[start - 1] == b'\n',
            });
        }
        line_start = false;
        spaced = false;
    }
    flush_bad(&mut bad_run, bytes.len(), diags, &mut toks, bad_line_start);
    toks.push(Token {
        tok: Tok::Eof,
        span: Span::new(bytes.len(), bytes.len()),
        line_start: true,
        spaced: true,
        column0: true,
    });
    toks
}

/// Lexes a number at `start`: `3`, `0.83`, `7.1e10`, `1.35e-11`, kept exact. A `.` is part
/// of the number only when a digit follows, so `1..3` is `1`, `..`, `3`.
fn number(source: &str, start: usize, diags: &mut Diagnostics) -> (Option<Tok>, usize) {
    let bytes = source.as_bytes();
    let mut i = start;
    let mut int_digits = String::new();
    while i < bytes.len() && bytes[i].is_ascii_digit() {
        int_digits.push(bytes[i] as char);
        i += 1;
    }
    let mut frac_digits = String::new();
    if bytes.get(i) == Some(&b'.') && bytes.get(i + 1).is_some_and(u8::is_ascii_digit) {
        i += 1;
        while i < bytes.len() && bytes[i].is_ascii_digit() {
            frac_digits.push(bytes[i] as char);
            i += 1;
        }
    }
    let mut exponent: i64 = 0;
    let mut has_exp = false;
    if matches!(bytes.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        let negative = match bytes.get(j) {
            Some(b'-') => {
                j += 1;
                true
            }
            Some(b'+') => {
                j += 1;
                false
            }
            _ => false,
        };
        let digits_start = j;
        while j < bytes.len() && bytes[j].is_ascii_digit() {
            j += 1;
        }
        if j == digits_start {
            // `2e` or `2e+`: malformed.
            let end = j;
            diags.push(messages::bad_number(
                &source[start..end],
                Span::new(start, end),
                "the exponent after `e` needs digits, e.g. `7.1e10` or `1.35e-11`",
            ));
            return (Some(placeholder()), end);
        }
        let text = &source[digits_start..j];
        let value: u32 = match text.parse::<u32>() {
            Ok(v) if v <= MAX_EXPONENT => v,
            _ => {
                diags.push(messages::bad_number(
                    &source[start..j],
                    Span::new(start, j),
                    &format!("decimal exponents are limited to ±{MAX_EXPONENT}"),
                ));
                return (Some(placeholder()), j);
            }
        };
        exponent = if negative {
            -i64::from(value)
        } else {
            i64::from(value)
        };
        has_exp = true;
        i = j;
    }
    // A letter or digit glued to the number (`3x`, `1.2.3` is handled by the parser).
    if i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
        let mut j = i;
        while j < bytes.len() && (bytes[j].is_ascii_alphanumeric() || bytes[j] == b'_') {
            j += 1;
        }
        diags.push(messages::bad_number(
            &source[start..j],
            Span::new(start, j),
            "separate a number from a name with `*`, e.g. `3 * x`",
        ));
        return (Some(placeholder()), j);
    }
    let integer = frac_digits.is_empty() && !has_exp;
    let mut numer = format!("{int_digits}{frac_digits}");
    let mut denom_zeros = frac_digits.len() as i64 - exponent;
    if denom_zeros < 0 {
        numer.push_str(&"0".repeat(denom_zeros.unsigned_abs() as usize));
        denom_zeros = 0;
    }
    let denom = format!("1{}", "0".repeat(denom_zeros as usize));
    let (numer, denom) = reduce(&numer, &denom);
    (
        Some(Tok::Number {
            numer,
            denom,
            integer,
        }),
        i,
    )
}

/// The token that stands for a malformed number once it is diagnosed, so that the parser
/// does not report the same mistake again.
fn placeholder() -> Tok {
    Tok::Number {
        numer: "0".into(),
        denom: "1".into(),
        integer: true,
    }
}

/// Reduces a fraction of decimal digit strings to lowest terms.
fn reduce(numer: &str, denom: &str) -> (String, String) {
    use num_bigint::BigUint;
    use num_traits::{One, Zero};
    let (Some(n), Some(d)) = (
        BigUint::parse_bytes(numer.as_bytes(), 10),
        BigUint::parse_bytes(denom.as_bytes(), 10),
    ) else {
        return (numer.to_string(), denom.to_string());
    };
    if n.is_zero() {
        return ("0".into(), "1".into());
    }
    let g = num_integer_gcd(&n, &d);
    if g.is_one() {
        return (n.to_string(), d.to_string());
    }
    ((&n / &g).to_string(), (&d / &g).to_string())
}

fn num_integer_gcd(a: &num_bigint::BigUint, b: &num_bigint::BigUint) -> num_bigint::BigUint {
    use num_traits::Zero;
    let (mut a, mut b) = (a.clone(), b.clone());
    while !b.is_zero() {
        let r = &a % &b;
        a = b;
        b = r;
    }
    a
}

/// Lexes a string literal at `start` (the opening quote). Escapes: `\"`, `\\`, `\n`, `\t`.
/// A string ends at its closing quote; an unterminated one ends at the end of its line.
fn string(source: &str, start: usize, diags: &mut Diagnostics) -> (Tok, usize) {
    let mut out = String::new();
    let mut chars = source[start + 1..].char_indices();
    while let Some((k, c)) = chars.next() {
        let at = start + 1 + k;
        match c {
            '"' => return (Tok::Str(out), at + 1),
            '\n' => {
                diags.push(messages::unterminated_string(Span::new(start, at)));
                return (Tok::Str(out), at);
            }
            '\\' => match chars.next() {
                Some((_, '"')) => out.push('"'),
                Some((_, '\\')) => out.push('\\'),
                Some((_, 'n')) => out.push('\n'),
                Some((_, 't')) => out.push('\t'),
                Some((k2, other)) => {
                    let at2 = start + 1 + k2;
                    diags.push(
                        Diagnostic::error(
                            "bad-escape",
                            format!("unknown escape `\\{other}` in a string"),
                            Span::new(at, at2 + other.len_utf8()),
                            "unknown escape",
                        )
                        .with_help("the escapes are `\\\"`, `\\\\`, `\\n` and `\\t`"),
                    );
                }
                None => {}
            },
            c => out.push(c),
        }
    }
    diags.push(messages::unterminated_string(Span::new(
        start,
        source.len(),
    )));
    (Tok::Str(out), source.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Lexes and prints tokens compactly: names, `n/d` numbers, strings, punctuation.
    fn show(source: &str) -> String {
        let mut diags = Diagnostics::new();
        let toks = lex(source, &mut diags);
        let mut parts: Vec<String> = toks
            .iter()
            .filter(|t| t.tok != Tok::Eof)
            .map(|t| match &t.tok {
                Tok::Ident(s) => s.clone(),
                Tok::Number { numer, denom, .. } => format!("{numer}/{denom}"),
                Tok::Str(s) => format!("{s:?}"),
                other => other.describe().trim_matches('`').to_string(),
            })
            .collect();
        for d in diags.into_vec() {
            parts.push(format!("!{}@{}", d.code, d.span.start));
        }
        parts.join(" ")
    }

    fn check(source: &str, expected: &str) {
        assert_eq!(show(source), expected, "lexing {source:?}");
    }

    #[test]
    fn tokens() {
        check("model m \"doc\"", "model m \"doc\"");
        check("1..modes", "1/1 .. modes");
        check(
            "0.83 7.1e10 1.35e-11",
            "83/100 71000000000/1 27/2000000000000",
        );
        check("2.50E+1", "25/1");
        check("0.0", "0/1");
        check("a // comment\nb /* x /* nested */ y */ c", "a b c");
        check("x^-2*(y)/[kg]", "x ^ - 2/1 * ( y ) / [ kg ]");
        check(
            "r#type r#",
            "r#type r invalid characters !invalid-character@8",
        );
        check("\"a\\\"b\\n\"", "\"a\\\"b\\n\"");
    }

    #[test]
    fn errors() {
        check("a @ b", "a invalid characters b !invalid-character@2");
        check("a µ§ b", "a invalid characters b !invalid-character@2");
        check("3x", "0/1 !bad-number@0");
        check("2e", "0/1 !bad-number@0");
        check("1e401", "0/1 !bad-number@0");
        check("\"open\nx", "\"open\" x !unterminated-string@0");
        check("a /* never closed", "a !unterminated-comment@2");
        check("\"\\q\"", "\"\" !bad-escape@1");
    }

    #[test]
    fn layout_flags() {
        let mut diags = Diagnostics::new();
        let toks = lex("a[i] b [m]\n  c", &mut diags);
        let flags: Vec<(bool, bool)> = toks.iter().map(|t| (t.line_start, t.spaced)).collect();
        assert_eq!(
            flags,
            [
                (true, true),   // a
                (false, false), // [
                (false, false), // i
                (false, false), // ]
                (false, true),  // b
                (false, true),  // [
                (false, false), // m
                (false, false), // ]
                (true, true),   // c
                (true, true),   // eof
            ]
        );
    }
}
