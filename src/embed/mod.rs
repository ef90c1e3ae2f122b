//! Embedding generated models in other tools: the generated Rust compiled into a library
//! that another program loads.
//!
//! | module | what it provides |
//! | --- | --- |
//! | [`cargo`] | writes a library crate (emitted model + wrapper) and builds it with cargo: the machinery every route shares |
//! | [`c`] | `flexdyn emit-c`: a shared and a static C library of any model, with its header |
//! | [`fmu`] | `flexdyn fmu`: an FMI 2.0 FMU (Model Exchange and Co-Simulation) of any model; Co-Simulation only for a closed chain |

pub mod c;
pub mod cargo;
pub mod fmu;

/// Refuses a model that an embedded route (`route`: "the C library") would run wrongly
/// without saying so: its library evaluates the open-chain equations `M q̈ = rhs` through
/// the `GeneratedModel` contract, without constraint forces, and its C functions have no
/// port for the model's run-time inputs (they would stay zero). The FMU handles both
/// (`fmu.rs`: inputs as FMI inputs, closed chains through the runtime's `constrained`).
///
/// # Errors
/// The model has constraints or `input`s; the message names them and the route that works.
pub fn refuse_unsupported(d: &flexdyn_codegen::Derived, route: &str) -> Result<(), String> {
    let names = |list: Vec<&str>| list.join(", ");
    let mut what = Vec::new();
    if !d.constraints.is_empty() {
        what.push(format!(
            "constraints ({})",
            names(
                d.constraints
                    .iter()
                    .map(|c| c.entry.name.as_str())
                    .collect()
            )
        ));
    }
    if !d.inputs.is_empty() {
        what.push(format!(
            "run-time inputs ({})",
            names(d.inputs.iter().map(|i| i.name.as_str()).collect())
        ));
    }
    if what.is_empty() {
        return Ok(());
    }
    Err(format!(
        "model `{}` has {}: {route} of it would integrate M q̈ = rhs without constraint forces \
         and with every run-time input at zero, so its results would be wrong; it is not \
         built. Use its FMU (`flexdyn fmu`: inputs as FMI inputs, closed chains as \
         Co-Simulation) or the model from Rust (`flexdyn emit`), solving closed chains with \
         `flexdyn_runtime::constrained`",
        d.name,
        what.join(" and ")
    ))
}
