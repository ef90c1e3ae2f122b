//! The generated models: one module per `models/*.lag` file, written by `build.rs` at build
//! time and re-exported as `flexdyn::models`.
//!
//! A crate of its own so that editing or touching a model recompiles only this crate (small,
//! non-incremental, fully optimised: the right-hand sides are the hot code) and then,
//! incrementally, the crates that depend on it (see `ARCHITECTURE.md`).
#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/models/index.rs"));
