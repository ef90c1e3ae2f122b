//! What people type: `NAME=VALUE` assignments, numbers, and the did-you-mean suggestion for a
//! name that does not exist. Every command (`--set` of `simulate`, `sweep`, `reproduce`,
//! `modes`, `hinge`, `eval`, and the keys of `--config` files) goes through these, so they
//! all accept and refuse the same things in the same words.

/// The longest piece of typed text an error message repeats; the rest is elided, so that a
/// 100 KB argument does not come back as a 100 KB error.
const SHOWN: usize = 60;

/// `text` as an error message quotes it: whole when short, else its start and its length.
pub fn shown(text: &str) -> String {
    match text.char_indices().nth(SHOWN) {
        None => text.to_string(),
        Some((cut, _)) => format!("{}… ({} bytes)", &text[..cut], text.len()),
    }
}

/// Why a `NAME=VALUE` argument could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, miette::Diagnostic)]
pub enum AssignmentError {
    /// No `=`.
    #[error("`{}` is not of the form NAME=VALUE (for example `--set {example}`)", shown(.given))]
    NoEquals {
        /// The argument.
        given: String,
        /// An assignment the command accepts.
        example: &'static str,
    },
    /// Nothing before `=`.
    #[error("`{}` has no name before `=`", shown(.given))]
    NoName {
        /// The argument.
        given: String,
    },
}

/// Splits `NAME=VALUE` at the first `=`, trimming both sides; `example` is quoted in the
/// error when there is no `=`.
pub fn split_assignment<'a>(
    given: &'a str,
    example: &'static str,
) -> Result<(&'a str, &'a str), AssignmentError> {
    let Some((name, value)) = given.split_once('=') else {
        return Err(AssignmentError::NoEquals {
            given: given.to_string(),
            example,
        });
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(AssignmentError::NoName {
            given: given.to_string(),
        });
    }
    Ok((name, value.trim()))
}

/// A typed number that is not a finite number.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error, miette::Diagnostic)]
#[error("{what} is `{}`, which is not a finite number (for example `1.5e-3`)", shown(.given))]
pub struct NumberError {
    /// What the number is for (`the value of link.h`, `FROM`).
    pub what: String,
    /// The text typed.
    pub given: String,
}

/// Parses a finite number; `inf`, `NaN` and words are errors that quote what was typed.
pub fn parse_number(what: &str, given: &str) -> Result<f64, NumberError> {
    match given.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(NumberError {
            what: what.to_string(),
            given: given.to_string(),
        }),
    }
}

/// Did you mean …? The generator's one suggestion rule (case-insensitive Jaro–Winkler or
/// Damerau–Levenshtein, whichever is closer), so a model's diagnostics and the command line
/// suggest alike.
pub use flexdyn_codegen::nearest;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignments() {
        assert_eq!(split_assignment(" G = 2e10 ", "G=1"), Ok(("G", "2e10")));
        assert_eq!(split_assignment("a=b=c", "G=1"), Ok(("a", "b=c")));
        let e = split_assignment("G", "G=2.6e10").unwrap_err().to_string();
        assert_eq!(
            e,
            "`G` is not of the form NAME=VALUE (for example `--set G=2.6e10`)"
        );
        assert!(matches!(
            split_assignment("=1", "G=1"),
            Err(AssignmentError::NoName { .. })
        ));
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_number("x", " -1e-8 "), Ok(-1e-8));
        for bad in ["inf", "-inf", "NaN", "abc", ""] {
            let e = parse_number("TO", bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("TO is `{bad}`")), "{e}");
        }
    }

    #[test]
    fn long_text_is_elided() {
        let long = "x".repeat(100_000);
        let e = parse_number("the value of `G`", &long)
            .unwrap_err()
            .to_string();
        assert!(e.len() < 200, "{}", e.len());
        assert!(e.contains("… (100000 bytes)"), "{e}");
        assert_eq!(shown("short"), "short");
        // Cut at a character boundary.
        assert!(shown(&"é".repeat(100)).ends_with("… (200 bytes)"));
    }

    #[test]
    fn suggestions() {
        let names = ["L", "E", "G", "K", "A", "I", "rho"];
        assert_eq!(nearest("roh", names), Some("rho"));
        assert_eq!(nearest("Gx", names), Some("G"));
        assert_eq!(nearest("g", names), Some("G"));
        assert_eq!(nearest("zzzzzz", names), None);
        let keys = ["solver.rtol", "solver.atol", "link.rho"];
        assert_eq!(nearest("solver.rtl", keys), Some("solver.rtol"));
        assert_eq!(nearest("link.rhoo", keys), Some("link.rho"));
        assert_eq!(
            nearest("dop85", ["rkf45", "dopri5", "dop853"]),
            Some("dop853")
        );
    }
}
