//! flexdyn's generator: the `.lag` energy DSL → symbolic Lagrange equations → Rust.
//!
//! The pipeline is a sequence of small passes, each in its own module, with an error barrier
//! between phases (a phase reports all of its diagnostics, and the next phase runs only on a
//! clean result):
//!
//! ```text
//! syntax (parse) → check (resolve names, indices, uses) → lower (symbolic T, V, Q)
//!   → lagrange (one residual per coordinate) → classify (M, K0, K(t), N, C, F) → emit (Rust)
//! ```
#![warn(missing_docs)]

pub mod check;
pub mod classify;
pub mod diagnostics;
pub mod emit;
pub mod interp;
pub mod lagrange;
pub mod lower;
pub mod pipeline;
pub mod sym;
pub mod syntax;

pub use classify::{Derived, Options};
pub use pipeline::{Failure, Generated, check, derive, generate, generate_path, parse, read_model};
