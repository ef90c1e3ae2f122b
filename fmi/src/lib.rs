//! FMI 2.0 export of flexdyn's generated models: one generic wrapper over the
//! [`GeneratedModel`](flexdyn_runtime::GeneratedModel) contract serves every model, as Model
//! Exchange and as Co-Simulation in one FMU (a closed chain: Co-Simulation only).
//!
//! | module | what |
//! | --- | --- |
//! | [`layout`] | the FMU's variables and value references, from a model's names alone |
//! | [`chain`] | open chain (`M q̈ = rhs`) or closed (the runtime's `constrained`): what `fmi2DoStep` integrates |
//! | [`description`] | `modelDescription.xml` and the GUID |
//! | [`recipe`] | parameters → mode shapes (3-RPR link) and the platform drive |
//! | [`instance`] | one instance in safe Rust: values, FMI state machine, evaluation, `fmi2DoStep` |
//! | [`abi`] | the C boundary, all of the crate's `unsafe`; [`export_fmi2!`] |
//!
//! `flexdyn fmu MODEL.lag` writes a `cdylib` crate that includes the generated model and
//! calls [`export_fmi2!`]; see `docs/embedding.md`.
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod abi;
pub mod chain;
pub mod description;
pub mod instance;
pub mod layout;
pub mod recipe;

pub use description::{DescriptionOptions, guid, model_description};
pub use layout::{DriveKind, Layout, ModelInfo, Named};
