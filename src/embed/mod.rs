//! Embedding generated models in other tools: the generated Rust compiled into a library
//! that another program loads.
//!
//! | module | what it provides |
//! | --- | --- |
//! | [`cargo`] | writes a library crate (emitted model + wrapper) and builds it with cargo: the machinery every route shares |
//! | [`c`] | `flexdyn emit-c`: a shared and a static C library of any model, with its header |
//! | [`fmu`] | `flexdyn fmu`: an FMI 2.0 FMU (Model Exchange and Co-Simulation) of any model |

pub mod c;
pub mod cargo;
pub mod fmu;
