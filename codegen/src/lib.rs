//! flexdyn's generator: the `.lag` energy DSL → symbolic Lagrange equations → Rust.
//!
//! The pipeline is a sequence of small passes, each in its own module, with an error barrier
//! between phases (a phase reports all of its diagnostics, and the next phase runs only on a
//! clean result); [`pipeline`](generate) calls them in this order:
//!
//! ```text
//! syntax (parse) → check (resolve names, indices, uses) → lower (symbolic T, V, Q)
//!   → lagrange (one residual per coordinate) → classify (M, K0, K(t), N, C, F) → emit (Rust)
//! ```
//!
//! # API
//!
//! The entry points are the functions at the root: [`generate`] / [`generate_path`] (what
//! the build script and `flexdyn emit` call), [`derive`] (`flexdyn check`, `derive`, `eval`,
//! the tests and benches), [`check`], [`parse`], [`read_model`], with [`GenerateOptions`].
//! Their results are [`RustModule`], [`Derived`] (the classified equations) and [`Failure`]
//! (the rendered diagnostics). Beside them, public modules for what reads a [`Derived`]:
//! [`classify`] (its types and renderings), [`interp`] (evaluation), [`jacobian`] (the
//! symbolic Jacobians a [`Derived`] holds), [`emit`] (Rust from a
//! `Derived`), [`sym`] (the expression arena `Derived` points into), [`diagnostics`], and
//! the front end's [`syntax`] and [`check`](mod@check) for the tests of those passes. The
//! passes in between (lowering, Lagrange's equations) and the pipeline itself are private.
#![warn(missing_docs)]

pub mod check;
pub mod classify;
pub mod constraints;
pub mod diagnostics;
pub mod emit;
pub mod interp;
pub mod jacobian;
mod lagrange;
mod lower;
mod pipeline;
pub mod sym;
pub mod syntax;
mod tables;

pub use classify::{Derived, Options};
pub use pipeline::{
    Failure, GenerateOptions, RustModule, check, derive, derive_checked, generate, generate_path,
    parse, read_model,
};
pub use tables::TableEntry;
