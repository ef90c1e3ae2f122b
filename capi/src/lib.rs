//! C interface of flexdyn's generated models: one generic wrapper over the
//! [`GeneratedModel`](flexdyn_runtime::GeneratedModel) contract serves every model.
//!
//! | module | what |
//! | --- | --- |
//! | [`wrapper`] | the library's operations in safe Rust: slices in, status codes and messages out |
//! | [`abi`] | the C boundary, all of the crate's `unsafe`: pointers to slices, `catch_unwind`, the thread-local last error; [`export_c!`] |
//! | [`header`] | the C header, written from a model's tables |
//!
//! `flexdyn emit-c MODEL.lag -o DIR` writes a crate that includes the generated model and
//! calls [`export_c!`], builds it as a shared and a static library and writes the header
//! beside them; see `docs/embedding.md`.
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod abi;
pub mod header;
pub mod wrapper;

pub use header::{CModelInfo, Named, header};
pub use wrapper::{CError, Status};
