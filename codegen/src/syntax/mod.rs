//! The front end: source text → [`ast::Model`], with spans for diagnostics.
//!
//! [`parse`] lexes and parses a whole file, collecting every syntax error (it resynchronises
//! at the next declaration keyword that starts a line); it never panics, never loops
//! forever, and limits nesting so that no input can overflow the stack.
//!
//! ```
//! use flexdyn_codegen::{check_model, parse_syntax, render};
//!
//! let source = "model m\ncoord q [m]\nkinetic = 1/2 * der(qq)^2\n";
//! let model = parse_syntax(source).expect("the syntax is fine");
//! let errors = check_model(&model).expect_err("`qq` is not declared");
//! let text = render(&errors, "m.lag", source);
//! assert!(text.contains("error[unknown-name]: unknown name `qq`"));
//! assert!(text.contains(" --> m.lag:3:21"));
//! assert!(text.contains("= help: did you mean `q`?"));
//! ```

pub mod ast;
pub mod lexer;
pub mod parser;
mod print;

use crate::diagnostics::{Diagnostic, Diagnostics, messages};

/// Stack for the parser's thread: recursive descent in an unoptimised build needs about
/// 10 KiB per nesting level, so [`parser::MAX_DEPTH`] levels need more than a default
/// thread's 2 MiB.
const PARSER_STACK: usize = 32 << 20;

/// Parses a model file. On failure, every syntax error found, in source order.
///
/// The parser runs on its own thread with a large stack, so the nesting limit rather than
/// the caller's stack size decides how deep an expression may be.
pub fn parse(source: &str) -> Result<ast::Model, Vec<Diagnostic>> {
    on_big_stack(|| parse_here(source))
}

thread_local! {
    /// Whether this thread is a worker of [`on_big_stack`]: nested calls run in place, so a
    /// whole pipeline pays for one thread, not one per phase.
    static ON_BIG_STACK: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` on a scoped thread with a large stack (on the caller's if no thread can be
/// had, in place if the caller already is such a thread), for the recursive passes over
/// trees up to the nesting limit.
pub(crate) fn on_big_stack<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    if ON_BIG_STACK.with(std::cell::Cell::get) {
        return f();
    }
    // The closure is parked in a cell so that, if no thread can be spawned, it still runs.
    let cell = std::sync::Mutex::new(Some(f));
    let take = || cell.lock().ok().and_then(|mut g| g.take());
    let spawned = std::thread::scope(|scope| {
        let worker = std::thread::Builder::new()
            .name("flexdyn-front".into())
            .stack_size(PARSER_STACK)
            .spawn_scoped(scope, || {
                ON_BIG_STACK.with(|on| on.set(true));
                take().map(|f| f())
            });
        match worker {
            Ok(handle) => match handle.join() {
                Ok(result) => result,
                // The passes do not panic; should one ever, re-raise it here.
                Err(payload) => std::panic::resume_unwind(payload),
            },
            Err(_) => None,
        }
    });
    match spawned {
        Some(result) => result,
        None => match take() {
            Some(f) => f(),
            // Only reachable if the worker took the closure and then vanished.
            None => unreachable!("the front-end worker neither ran nor returned its closure"),
        },
    }
}

fn parse_here(source: &str) -> Result<ast::Model, Vec<Diagnostic>> {
    let mut diags = Diagnostics::new();
    let toks = lexer::lex(source, &mut diags);
    let model = parser::parse_tokens(source, &toks, &mut diags);
    match model {
        Some(m) if diags.is_empty() => Ok(m),
        _ => {
            // A file without a header always has the missing-header diagnostic.
            Err(diags.into_vec())
        }
    }
}

/// Parses raw bytes: input that is not UTF-8 is one positioned diagnostic at the first
/// invalid byte (byte offsets; render it against [`String::from_utf8_lossy`] of the input,
/// which keeps every valid prefix at the same offset).
pub fn parse_bytes(bytes: &[u8]) -> Result<ast::Model, Vec<Diagnostic>> {
    match std::str::from_utf8(bytes) {
        Ok(text) => parse(text),
        Err(e) => {
            let len = e.error_len().unwrap_or(bytes.len() - e.valid_up_to());
            Err(vec![messages::invalid_utf8(e.valid_up_to(), len)])
        }
    }
}
