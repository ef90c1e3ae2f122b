//! The generated models: one module per `models/*.lag` file, written by `build.rs` at build
//! time and re-exported as `flexdyn::models`.
//!
//! A crate of its own so that editing or touching a model recompiles only this crate (small,
//! non-incremental, fully optimised: the right-hand sides are the hot code) and then,
//! incrementally, the crates that depend on it (see `ARCHITECTURE.md`).
#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/models/index.rs"));

/// The folder `build.rs` writes the generated sources into (`OUT_DIR/models`), so that tests
/// can compare them with the generator's output.
pub const GENERATED_DIR: &str = concat!(env!("OUT_DIR"), "/models");
