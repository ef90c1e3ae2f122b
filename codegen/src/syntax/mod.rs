//! The front end: source text → [`ast::Model`], with spans for diagnostics.

pub mod ast;
