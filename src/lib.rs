//! flexdyn: energy descriptions of flexible mechanisms compiled to specialised Rust dynamics.
//!
//! Each `models/<name>.lag` becomes the module [`models`]`::<name>` at build time.
#![warn(missing_docs)]

pub use flexdyn_runtime as runtime;

pub mod app;
pub mod embed;
pub mod input;
pub mod output;

/// The generated models, one module per `models/*.lag` file (the crate `flexdyn-models`).
pub use flexdyn_models as models;
pub use flexdyn_models::{
    for_each_bench_model, for_each_damped_bench_model, for_each_model, with_configured_models,
};
